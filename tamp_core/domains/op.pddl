; Obstructed pick (OP-X), after Sec. VI-B of the paper: each object has abstract location symbols
; for its start, its goal and a buffer; the geometry behind `goal` and `buffer` is decided by the
; grounder, not by the task planner.
(define (domain op)
  (:requirements :strips :typing :negative-preconditions)
  (:types item location)
  (:constants start goal buffer - location)
  (:predicates
    (at ?o - item ?l - location)
    (holding ?o - item)
    (handempty)
    (has-goal ?o - item))

  (:action pick
    :parameters (?o - item)
    :precondition (and (handempty) (at ?o start))
    :effect (and (holding ?o) (not (handempty)) (not (at ?o start))))

  (:action place
    :parameters (?o - item)
    :precondition (and (holding ?o) (has-goal ?o))
    :effect (and (at ?o goal) (handempty) (not (holding ?o))))

  (:action place-buffer
    :parameters (?o - item)
    :precondition (holding ?o)
    :effect (and (at ?o buffer) (handempty) (not (holding ?o))))

  (:action pick-buffer
    :parameters (?o - item)
    :precondition (and (handempty) (at ?o buffer))
    :effect (and (holding ?o) (not (handempty)) (not (at ?o buffer)))))
