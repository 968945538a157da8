"""Independent replay validation of a plan against its problem.

The validator trusts nothing a solver wrote but the actions' names and hand poses. The symbolic
plan is replayed on the lifted PDDL problem (the tests hold that replay to unified-planning's
plan validator); what each action grasps or releases is re-derived from the domain; the
geometry is replayed step by step under the rules of :mod:`tamp_core.rules` with an explicit tolerance; the stats that follow from
the actions are recomputed. Every violation names the rule, the step and the objects, so a
failing plan says exactly what is wrong with it. ``docs/formats.md`` ("What tamp validate
checks") states each rule and tolerance this module applies, no more and no less.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace

from tamp_core.domains import GroundedTask, ground, interpret, pddl_name, read, strips
from tamp_core.errors import shown
from tamp_core.grounding import (
    GroundedStep,
    World,
    bound_exceeds,
    ee_displacement,
    same_place,
    support_in,
)
from tamp_core.model import TOLERANCE_M, Pose, Problem
from tamp_core.model.geometry import MAX_ANGLE_RAD, quarter_turns
from tamp_core.model.problem import MAX_LENGTH_M, angle_eq
from tamp_core.plan import Plan, PlanAction
from tamp_core.rules import Violation, check_step, outside_goal_region

STATS_TOLERANCE_M = 1e-6
"""How far ``ee_displacement_m`` may be from the recomputed length (it is written rounded to
micrometres)."""


def validate(problem: Problem, plan: Plan, task: GroundedTask | None = None) -> list[Violation]:
    """Every violation of the plan; an empty list means the plan is valid."""
    if plan.status != "solved":
        return [Violation("status", 0, (), f"the plan's status is {plan.status!r}, not 'solved'")]
    if plan.infeasibility_proven is not None:
        return [Violation("status", 0, (), "infeasibility_proven is set, but the plan is solved")]
    task = task or ground(problem)
    for i, action in enumerate(plan.actions):
        why = _pose_defect(action)
        if why is not None:
            return [Violation("action", i, (action.object,), why)]
    out = _symbolic(problem, plan, task)
    if out:
        return out
    world = World.initial(problem)
    for i, action in enumerate(plan.actions):
        try:
            found = _geometry(problem, task, world, i, action)
        except ValueError as err:  # a box landed off a quarter turn: only at the 1e-6 rad edge
            message = f"{action.name} cannot be replayed: {err}"
            return [*out, Violation("hand-orientation", i, (action.object,), message)]
        out += found
        if any(v.rule in _FATAL for v in found):
            return out
        world = world.apply(_replayed(world, action))
    n = len(plan.actions)
    try:
        out += _final(problem, world, n)
    except ValueError as err:  # as above; a guard: _geometry replayed these poses first
        out.append(Violation("hand-orientation", n, (), f"the end cannot be replayed: {err}"))
    return out + _stats(plan)


def _pose_defect(action: PlanAction) -> str | None:
    """What makes the action's poses unusable, if anything: a number that is not finite, an
    x or y beyond MAX_LENGTH_M, a theta beyond MAX_ANGLE_RAD. The plan loader refuses these
    already (exit 2); a plan built in Python (``validate`` is API) gets a violation instead,
    since such an angle would be one quarter turn to the division and another to cos/sin."""
    for pose in (action.hand_pose, action.object_pose):
        if not all(isinstance(v, int | float) and math.isfinite(v) for v in pose):
            return "a pose holds a non-finite number"
        if not (abs(pose[0]) <= MAX_LENGTH_M and abs(pose[1]) <= MAX_LENGTH_M):
            return f"a pose's x or y is beyond {MAX_LENGTH_M:g} m"
        if not abs(pose[2]) <= MAX_ANGLE_RAD:
            return f"a pose's theta {pose[2]:g} is beyond {MAX_ANGLE_RAD:g} rad"
    return None


def _stats(plan: Plan) -> list[Violation]:
    """The stats that follow from the actions: ``makespan`` and ``ee_displacement_m``; and
    ``objective_optimal`` and ``objective_bound`` null without an objective, the bound no
    greater than the objective."""
    s, n = plan.stats, len(plan.actions)
    out = []
    if s.makespan != n:
        out.append(Violation("stats", n, (), f"makespan is {s.makespan}, not the {n} actions"))
    travel = ee_displacement(tuple(a.grounded() for a in plan.actions))
    claimed = s.ee_displacement_m
    if claimed is None or not abs(claimed - travel) <= STATS_TOLERANCE_M:
        out.append(
            Violation(
                "stats",
                n,
                (),
                f"ee_displacement_m is {claimed}, but the hand travels {travel:.6f} m",
            )
        )
    if s.objective is None and s.objective_optimal is not None:
        out.append(Violation("stats", n, (), "objective_optimal is set without an objective"))
    if s.objective_bound is not None:
        if s.objective is None:
            out.append(Violation("stats", n, (), "objective_bound is set without an objective"))
        elif bound_exceeds(s.objective_bound, s.objective):
            out.append(
                Violation(
                    "stats",
                    n,
                    (),
                    f"objective_bound {s.objective_bound} exceeds the objective {s.objective}",
                )
            )
    return out


def _final(problem: Problem, world: World, step: int) -> list[Violation]:
    """The replayed final world: the hand empty, bottoms at their goal poses or inside their
    goal regions. (Stacks in their goal order are the PDDL goal's ``on`` atoms, which
    :func:`_symbolic` has checked on the same actions.)"""
    out = []
    if world.held is not None:
        held = world.held[0]
        out.append(Violation("hand-empty", step, (held,), f"the plan ends holding {held!r}"))
    for goal in problem.goals:
        name = goal.bottom
        if goal.pose is None:
            out += _region_goal(problem, name, world.poses[name], step, "ends")
        elif not same_place(problem, name, world.poses[name], goal.pose):
            out.append(
                Violation(
                    "goal",
                    step,
                    (name,),
                    f"{name!r} ends at {_fmt(world.poses[name])}, not at its goal {_fmt(goal.pose)}",
                )
            )
    return out


def _region_goal(problem: Problem, name: str, pose: Pose, step: int, verb: str) -> list[Violation]:
    """``name`` at ``pose`` inside its goal region, if its goal is one (rule ``goal``)."""
    out = outside_goal_region(problem, name, pose)
    if out is None or out <= TOLERANCE_M:
        return []
    message = f"{name!r} {verb} at {_fmt(pose)}, outside its goal region by {out:.6f} m"
    return [Violation("goal", step, (name,), message)]


_FATAL = {"hand-orientation", "action"}
"""Violations after which the replay cannot go on meaningfully."""


def parse_action(name: str) -> tuple[str, list[str]]:
    """``"pick( b3 )"`` → (``"pick"``, [``"b3"``])."""
    schema, _, rest = name.partition("(")
    args = [a.strip() for a in rest.rstrip().removesuffix(")").split(",") if a.strip()]
    return schema.strip(), args


def canonical(name: str) -> str:
    schema, args = parse_action(name)
    return f"{schema}({', '.join(args)})"


def _symbolic(problem: Problem, plan: Plan, task: GroundedTask) -> list[Violation]:
    """The action sequence is executable and reaches the goal, replayed on the lifted PDDL
    problem (:mod:`tamp_core.domains.strips`: each action's schema on its arguments, not the
    ground actions a planner was given; the tests hold it to unified-planning's validator)."""
    lifted = read(problem)
    schemas = lifted.domain.actions
    state = lifted.init
    for i, action in enumerate(plan.actions):
        if action.step != i:
            return [Violation("action", i, (), f"action {i} is numbered step {action.step}")]
        schema, args = parse_action(action.name)
        known = (
            schema in schemas
            and all(a in problem.by_name for a in args)
            and len(args) == len(schemas[schema].parameters)
            and task.has_action(canonical(action.name))
        )
        if not known:
            fixed = [a for a in args if a in problem.fixed]
            why = f": {fixed[0]!r} is a fixed obstacle (movable: false)" if fixed else ""
            message = f"{shown(action.name)} is not an action of the domain{why}"
            return [Violation("action", i, tuple(args), message)]
        objects = tuple(pddl_name(a) for a in args)
        if not strips.applicable(schemas[schema], objects, state):
            message = f"{action.name} is not applicable in the state reached"
            return [Violation("symbolic", i, tuple(args), message)]
        state = strips.apply(schemas[schema], objects, state)
    if strips.holds(lifted, state):
        return []
    return [Violation("symbolic", len(plan.actions), (), "the actions do not reach the goal")]


def _geometry(
    problem: Problem, task: GroundedTask, world: World, i: int, action: PlanAction
) -> list[Violation]:
    role = interpret(task.action(canonical(action.name)))
    obj = role.object
    if (action.object, action.kind, action.location) != (role.object, role.kind, role.location):
        return [
            Violation(
                "action",
                i,
                (obj,),
                f"{action.name} {role.kind}s {obj!r} at {role.location!r}, but the plan says "
                f"{action.kind} {shown(action.object)} at {shown(action.location)}",
            )
        ]
    if quarter_turns(action.hand_pose[2]) is None:
        theta = action.hand_pose[2]
        return [
            Violation(
                "hand-orientation", i, (obj,), f"hand theta {theta} is not a multiple of pi/2"
            )
        ]
    hand = replay_hand(action.hand_pose)
    out: list[Violation] = []
    current = world.poses[obj]
    if role.kind == "grasp":
        if max(abs(hand[0] - current[0]), abs(hand[1] - current[1])) > TOLERANCE_M:
            out.append(
                Violation(
                    "grasp-pose",
                    i,
                    (obj,),
                    f"hand at {_fmt(hand)} is not over {obj!r} at {_fmt(current)}",
                )
            )
        if not _same_pose(action.object_pose, current):
            out.append(
                Violation(
                    "grasp-pose",
                    i,
                    (obj,),
                    f"{obj!r} is at {_fmt(current)}, not {_fmt(action.object_pose)}",
                )
            )
    else:
        landed = world.released_pose(obj, hand)
        if not _same_pose(action.object_pose, landed):
            out.append(
                Violation(
                    "release-pose",
                    i,
                    (obj,),
                    f"the hand at {_fmt(hand)} puts {obj!r} at {_fmt(landed)}, not {_fmt(action.object_pose)}",
                )
            )
        goal = problem.goal_of(obj)
        if role.location == "goal":
            out += _region_goal(problem, obj, landed, i, "placed")
        if (
            role.location == "goal"
            and goal is not None
            and not same_place(problem, obj, landed, goal)
        ):
            out.append(
                Violation(
                    "goal",
                    i,
                    (obj,),
                    f"{obj!r} placed at {_fmt(landed)}, not at its goal {_fmt(goal)}",
                )
            )
    # the rules are checked where the object really is (a claimed pose may be off)
    pose = current if role.kind == "grasp" else world.released_pose(obj, hand)
    on = support_in(role.location) if role.kind == "release" else None
    out += check_step(problem, world.poses, obj, role.kind, hand, pose, i, world.support, on)
    return out


def replay_hand(hand: Pose) -> Pose:
    """The hand pose the replay uses: its theta (within 1e-6 rad of a multiple of pi/2) as that
    quarter turn, 0 to 3 times pi/2, so that objects turn by whole quarter turns and the
    tolerance does not add up along a plan (a box is never replayed turned by 2e-6). The same
    :func:`quarter_turns` decides the turn here, in the rule checks and in the geometry, and
    the replayed angles stay small whatever the plan's (``theta`` 8 pi counts as 0)."""
    turns = quarter_turns(hand[2])
    assert turns is not None, "replay_hand needs a quarter turn (checked by hand-orientation)"
    return (hand[0], hand[1], turns * (math.pi / 2))


def _replayed(world: World, action: PlanAction) -> GroundedStep:
    """The step as it physically happens: the object goes where the hand puts it."""
    step = replace(action.grounded(), hand_pose=replay_hand(action.hand_pose))
    if step.kind == "release":
        step = replace(step, object_pose=world.released_pose(step.object, step.hand_pose))
    else:
        step = replace(step, object_pose=world.poses[step.object])
    return step


def _same_pose(recorded: Sequence[float], actual: Sequence[float]) -> bool:
    """A pose the plan records is the pose the replay finds: x and y within TOLERANCE_M, theta
    within 1e-6 rad modulo 2 pi, whatever the shape's symmetry (a box turned by pi, or a
    cylinder by 0.3, has the same footprint but not the same pose)."""
    return max(
        abs(recorded[0] - actual[0]), abs(recorded[1] - actual[1])
    ) <= TOLERANCE_M and angle_eq(recorded[2], actual[2])


def _fmt(pose: Sequence[float]) -> str:
    return "(" + ", ".join(f"{v:.4f}" for v in pose) + ")"
