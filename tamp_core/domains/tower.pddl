; Tower assembling, after Sec. VI-A-c and VI-B of the paper: the op actions (PICK, PLACE,
; PLACE-BUFFER, PICK-BUFFER) plus STACK and UNSTACK. An object stands at an abstract location
; (start, goal, buffer) or on another object.
;
; Two restrictions keep the grounding well posed, without losing any plan worth having:
; - STACK only builds the goal tower: ?o onto ?u when the goal asks for it (goal-on) and ?u is
;   already part of the tower (built). So a stack pose is fixed: centred on its support.
; - UNSTACK only takes apart the initial stacks (init-on), from where they stand.
; Nothing is grasped, or stacked onto, while something is on top of it (clear).
(define (domain tower)
  (:requirements :strips :typing :negative-preconditions)
  (:types item location)
  (:constants start goal buffer - location)
  (:predicates
    (at ?o - item ?l - location)
    (on ?o - item ?u - item)
    (clear ?o - item)
    (built ?o - item)
    (holding ?o - item)
    (handempty)
    (has-goal ?o - item)
    (goal-on ?o - item ?u - item)
    (init-on ?o - item ?u - item))

  (:action pick
    :parameters (?o - item)
    :precondition (and (handempty) (at ?o start) (clear ?o))
    :effect (and (holding ?o) (not (handempty)) (not (at ?o start))))

  (:action place
    :parameters (?o - item)
    :precondition (and (holding ?o) (has-goal ?o))
    :effect (and (at ?o goal) (built ?o) (handempty) (not (holding ?o))))

  (:action place-buffer
    :parameters (?o - item)
    :precondition (holding ?o)
    :effect (and (at ?o buffer) (handempty) (not (holding ?o))))

  (:action pick-buffer
    :parameters (?o - item)
    :precondition (and (handempty) (at ?o buffer) (clear ?o))
    :effect (and (holding ?o) (not (handempty)) (not (at ?o buffer))))

  (:action stack
    :parameters (?o - item ?u - item)
    :precondition (and (holding ?o) (goal-on ?o ?u) (built ?u) (clear ?u))
    :effect (and (on ?o ?u) (built ?o) (not (clear ?u)) (handempty) (not (holding ?o))))

  (:action unstack
    :parameters (?o - item ?u - item)
    :precondition (and (handempty) (init-on ?o ?u) (on ?o ?u) (clear ?o))
    :effect (and (holding ?o) (clear ?u) (not (on ?o ?u)) (not (handempty)))))
