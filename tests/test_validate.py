"""The replay validator accepts a real solved plan and rejects each kind of defect precisely.

The real plan (OP-4, seed 7, solved with SMP2) is valid. Every perturbed plan is a deep copy of
it (cut after the target's place) with one thing changed, and must be rejected with a violation
naming the rule, the step and the objects.
The perturbations find their steps by role (b1's buffer release, the target's pick, ...) rather
than by fixed index, and choose free spots from the scene, so they hold for any plan the solver
finds for this problem; the premises each one relies on are asserted, not assumed.

In this scene the target (33 mm tall) is obstructed by b1 and b2; b3 (176 mm, the tallest)
obstructs b1. Blockers are 90-180 mm tall, so a blocker's fingertips pass over the target.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tamp_core.domains import GroundedTask, ground
from tamp_core.grounding import World, ee_displacement
from tamp_core.model import Pose, Problem, Rect
from tamp_core.plan import Plan
from tamp_core.rules import Violation
from tamp_core.validate import validate

QUARTER = math.pi / 2
HYPOTHESIS = settings(max_examples=30, deadline=None)


def clear_m(problem: Problem) -> float:
    """Centre distance beyond which nothing in the scene can touch: the palm's half diagonal
    (77 mm on OP-4) plus the largest half diagonal of an object (35 mm), and 1 cm to spare.
    Computed from the scene: the plan the tests perturb (SMP2's) changes with the task
    planner, and with it how much room there is beside each object."""
    palm = next(p for p in problem.hand.primitives if p.name == "palm")
    assert palm.size is not None
    largest = max(
        math.hypot(part.primitive.w, part.primitive.d)
        for o in problem.objects
        for part in o.parts
        if isinstance(part.primitive, Rect)
    )
    return (math.hypot(*palm.size) + largest) / 2 + 0.01


@dataclass(frozen=True)
class Steps:
    """Where the roles the tests perturb sit in the plan."""

    target_pick: int
    target_place: int
    b1_release: int
    """b1's last buffer release."""
    put_back: tuple[str, int]
    """A blocker that obstructs the target and is moved once, and the index of its pick."""
    grasps: tuple[int, ...]
    buffer_releases: tuple[int, ...]


@pytest.fixture(scope="module")
def problem(op4_seed7: Problem) -> Problem:
    return op4_seed7


@pytest.fixture(scope="module")
def task(problem: Problem) -> GroundedTask:
    return ground(problem)


@pytest.fixture(scope="module")
def solved(op4_seed7_plan: Plan) -> Plan:
    """The real plan, as the solver returned it."""
    return op4_seed7_plan


@pytest.fixture(scope="module")
def plan(solved: Plan) -> Plan:
    """The real plan up to the target's place, which already reaches the goal: the base of
    every perturbation. Some solver versions append actions after it (they cannot undo the
    goal: no action picks from the goal); without them no object is grasped again after its
    last release, so moving a release moves that object for the rest of the plan."""
    names = [a.name for a in solved.actions]
    assert names.count("pick(target)") == names.count("place(target)") == 1
    cut = solved.model_copy(deep=True)
    cut.actions = cut.actions[: names.index("place(target)") + 1]
    return cut


@pytest.fixture(scope="module")
def steps(plan: Plan) -> Steps:
    names = [a.name for a in plan.actions]
    target_pick = names.index("pick(target)")
    assert names[target_pick + 1 :] == ["place(target)"]
    once = [
        b
        for b in ("b1", "b2")
        if names.count(f"pick({b})") == 1 and f"pick-buffer({b})" not in names
    ]
    assert once, f"b1 and b2 are both moved more than once in {names}"
    return Steps(
        target_pick=target_pick,
        target_place=target_pick + 1,
        b1_release=max(i for i, n in enumerate(names) if n == "place-buffer(b1)"),
        put_back=(once[0], names.index(f"pick({once[0]})")),
        grasps=tuple(i for i, a in enumerate(plan.actions) if a.kind == "grasp"),
        buffer_releases=tuple(
            i for i, a in enumerate(plan.actions) if a.kind == "release" and a.location == "buffer"
        ),
    )


def _check(problem: Problem, plan: Plan, task: GroundedTask) -> list[Violation]:
    """Validate ``plan`` with its stats as a solver would write them for its actions, so that
    a perturbed plan breaks only the rule the test is about (the stats rule has its own).
    Every violation also says what is wrong, in words."""
    found = validate(problem, restated(plan), task)
    assert all(isinstance(v.message, str) and v.message.strip() for v in found), found
    return found


def restated(plan: Plan) -> Plan:
    """A copy of ``plan`` whose makespan and end-effector displacement fit its actions."""
    out = plan.model_copy(deep=True)
    out.stats.makespan = len(out.actions)
    out.stats.ee_displacement_m = round(ee_displacement([a.grounded() for a in out.actions]), 6)
    return out


def _keys(violations: list[Violation]) -> list[tuple[str, int, tuple[str, ...]]]:
    return [(v.rule, v.step, v.objects) for v in violations]


def _at(violations: list[Violation], step: int) -> list[tuple[str, int, tuple[str, ...]]]:
    return [k for k in _keys(violations) if k[1] == step]


def _poses_before(problem: Problem, plan: Plan, step: int) -> dict[str, Pose]:
    """Every object's pose just before ``step`` of the (unperturbed) plan."""
    return World.after(problem, (a.grounded() for a in plan.actions[:step])).poses


def _release_at(plan: Plan, step: int, x: float, y: float, hand_theta: float | None = None) -> Plan:
    """A copy of ``plan`` whose release ``step`` happens with the hand at ``(x, y, hand_theta)``.

    The object pose is the one the rigid grasp implies, so only the placement changes.
    """
    out = plan.model_copy(deep=True)
    action = out.actions[step]
    assert action.kind == "release"
    theta = action.hand_pose[2] if hand_theta is None else hand_theta
    turned = action.object_pose[2] + theta - action.hand_pose[2]
    action.hand_pose = (x, y, theta)
    action.object_pose = (x, y, turned)
    return out


def _rect(problem: Problem, name: str, pose: Pose) -> Rect:
    (prim, _), *_ = problem.by_name[name].footprint(pose)
    assert isinstance(prim, Rect)
    return prim


def _clearance(poses: dict[str, Pose], point: tuple[float, float], skip: set[str]) -> float:
    return min(math.dist(point, p[:2]) for name, p in poses.items() if name not in skip)


def _free_spot(
    problem: Problem, poses: dict[str, Pose], obj: str, avoid: list[tuple[float, float]]
) -> tuple[float, float]:
    """The point on a 1 cm grid of the table farthest from every other object and from
    ``avoid``, where ``obj`` (of any orientation) fits inside the table."""
    x0, y0, x1, y1 = problem.table.region.bounds()
    reach = max(_rect(problem, obj, (0, 0, 0)).w, _rect(problem, obj, (0, 0, 0)).d) / 2 + 0.005
    grid = [
        (x0 + reach + 0.01 * i, y0 + reach + 0.01 * j)
        for i in range(int((x1 - x0 - 2 * reach) / 0.01) + 1)
        for j in range(int((y1 - y0 - 2 * reach) / 0.01) + 1)
    ]

    def score(p: tuple[float, float]) -> float:
        return min(_clearance(poses, p, {obj}), *(math.dist(p, a) for a in avoid))

    best = max(grid, key=score)
    assert score(best) > clear_m(problem)
    return best


def test_real_plan_is_valid(problem: Problem, solved: Plan, plan: Plan, task: GroundedTask) -> None:
    """The solver's plan, and its prefix up to the target's place, replay without a single
    violation."""
    assert _check(problem, solved, task) == []
    assert _check(problem, plan, task) == []


def test_validate_grounds_the_task_itself(problem: Problem, solved: Plan) -> None:
    """Without a pre-grounded task the validator grounds one and reaches the same verdict."""
    assert validate(problem, solved) == []


def test_status_other_than_solved_is_rejected(
    problem: Problem, plan: Plan, task: GroundedTask
) -> None:
    """A plan file recording a timeout is never valid, whatever actions it lists."""
    bad = plan.model_copy(deep=True)
    bad.status = "timeout"
    assert [v.rule for v in _check(problem, bad, task)] == ["status"]


# --------------------------------------------------------------------- hand-clearance


def test_blocker_put_back_obstructs_the_target_grasp(
    problem: Problem, plan: Plan, task: GroundedTask, steps: Steps
) -> None:
    """A blocker of the target (b1 or b2, moved once) released exactly where it was picked, with
    the hand as at the pick, so the release itself is as clear as the pick was: the release is
    accepted, and the target's pick fails for hand-clearance naming the target and the blocker."""
    blocker, pick = steps.put_back
    x, y, theta = plan.actions[pick].hand_pose
    bad = _release_at(plan, pick + 1, x, y, theta)
    assert bad.actions[pick + 1].object_pose == pytest.approx(problem.by_name[blocker].start)
    violations = _check(problem, bad, task)
    assert [k for k in _keys(violations) if k[1] <= steps.target_pick] == [
        ("hand-clearance", steps.target_pick, ("target", blocker))
    ]


@pytest.mark.parametrize("palm_overlap", [True, False], ids=["gap-under-palm", "gap-wider"])
def test_placement_beside_a_tall_object(
    problem: Problem, plan: Plan, task: GroundedTask, steps: Steps, palm_overlap: bool
) -> None:
    """b1 set down beside b3 (176 mm, above the palm's underside) with the footprints apart:
    when the gap is narrower than the palm's overhang beyond b1 the palm hits b3, exactly one
    hand-clearance violation at that step naming b1 and b3 (no object-overlap); with a gap
    twice the overhang the placement is accepted."""
    step = steps.b1_release
    poses = _poses_before(problem, plan, step)
    b3 = _rect(problem, "b3", poses["b3"])
    theta = plan.actions[step].hand_pose[2]
    b1 = _rect(problem, "b1", plan.actions[step].object_pose)
    palm = next(p for p in problem.hand.primitives if p.name == "palm")
    assert palm.size is not None
    palm_w, palm_d = palm.size if abs(math.sin(theta)) < 0.5 else palm.size[::-1]
    table = problem.table.region.bounds()
    candidates = []
    for axis, sign in ((0, -1), (0, 1), (1, -1), (1, 1)):
        half_b1, half_b3 = (b1.w / 2, b3.w / 2) if axis == 0 else (b1.d / 2, b3.d / 2)
        overhang = (palm_w if axis == 0 else palm_d) / 2 - half_b1
        gap = overhang / 2 if palm_overlap else overhang * 2
        offset = sign * (half_b3 + half_b1 + gap)
        x, y = (b3.cx + offset, b3.cy) if axis == 0 else (b3.cx, b3.cy + offset)
        inside = (
            table[0] + b1.w / 2 < x < table[2] - b1.w / 2
            and table[1] + b1.d / 2 < y < table[3] - b1.d / 2
        )
        if overhang > 0.002 and inside:
            candidates.append((_clearance(poses, (x, y), {"b1", "b3"}), x, y))
    clearance, x, y = max(candidates)
    assert clearance > clear_m(problem)
    violations = _check(problem, _release_at(plan, step, x, y), task)
    expected = [("hand-clearance", step, ("b1", "b3"))] if palm_overlap else []
    assert _at(violations, step) == expected


# --------------------------------------------------------------------- object-overlap


def test_blocker_set_down_on_the_target(
    problem: Problem, plan: Plan, task: GroundedTask, steps: Steps
) -> None:
    """The blocker released just before the target's pick, set down instead centred on the
    target, with the hand as the target's pick will hold it. A blocker's fingertips (70 mm up
    or more) pass over the 33 mm target, and its footprint lies inside the palm's, which the
    target's pick shows clear, so the release breaks exactly one rule: object-overlap naming
    the blocker and the target. Its consequence, the target unpickable under the blocker, is
    the only other violation up to the target's pick."""
    release = steps.target_pick - 1
    blocker = plan.actions[release].object
    x, y, _ = problem.by_name["target"].start
    theta = plan.actions[steps.target_pick].hand_pose[2]
    violations = _check(problem, _release_at(plan, release, x, y, theta), task)
    assert [k for k in _keys(violations) if k[1] <= steps.target_pick] == [
        ("object-overlap", release, (blocker, "target")),
        ("hand-clearance", steps.target_pick, ("target", blocker)),
    ]


@HYPOTHESIS
@given(data=st.data())
def test_placement_on_any_footprint_is_an_overlap(
    problem: Problem, plan: Plan, task: GroundedTask, steps: Steps, data: st.DataObject
) -> None:
    """Releasing a blocker with its centre anywhere inside another object's footprint (where that
    object stands at the time, with either hand orientation) always yields object-overlap at that
    step naming the released object and the other one."""
    step = data.draw(st.sampled_from(steps.buffer_releases), label="buffer release")
    obj = plan.actions[step].object
    poses = _poses_before(problem, plan, step)
    other = data.draw(st.sampled_from(sorted(set(poses) - {obj})), label="other")
    x0, y0, x1, y1 = _rect(problem, other, poses[other]).bounds()
    x = data.draw(st.floats(x0, x1), label="x")
    y = data.draw(st.floats(y0, y1), label="y")
    theta = data.draw(st.sampled_from([0.0, QUARTER]), label="hand theta")
    violations = _check(problem, _release_at(plan, step, x, y, theta), task)
    assert ("object-overlap", step, (obj, other)) in _keys(violations)


# --------------------------------------------------------------------- table-region


def test_release_beyond_the_table_edge(
    problem: Problem, plan: Plan, task: GroundedTask, steps: Steps
) -> None:
    """b1 released with its centre on an edge of the table (the edge point farthest from every
    other object and from the target's goal) sticks out by half its extent: exactly one table-region violation naming b1,
    with the amount."""
    step = steps.b1_release
    poses = _poses_before(problem, plan, step)
    x0, y0, x1, y1 = problem.table.region.bounds()
    ticks = [i / 20 for i in range(2, 19)]
    edge = [(x0 + t * (x1 - x0), y) for t in ticks for y in (y0, y1)]
    edge += [(x, y0 + t * (y1 - y0)) for t in ticks for x in (x0, x1)]
    goal = problem.goal_of("target")
    assert goal is not None

    def clearance(p: tuple[float, float]) -> float:
        return min(_clearance(poses, p, {"b1"}), math.dist(p, goal[:2]))

    x, y = max(edge, key=clearance)
    assert clearance((x, y)) > clear_m(problem)
    bad = _release_at(plan, step, x, y)
    violations = _check(problem, bad, task)
    assert _keys(violations) == [("table-region", step, ("b1",))]
    b1 = _rect(problem, "b1", bad.actions[step].object_pose)
    half = b1.w / 2 if x in (x0, x1) else b1.d / 2
    assert f"by {half:.4f} m" in violations[0].message


# --------------------------------------------------------------------- grasp-pose


def test_hand_beside_the_object_at_a_grasp(
    problem: Problem, plan: Plan, task: GroundedTask, steps: Steps
) -> None:
    """The hand 1 mm off the target at its pick: exactly grasp-pose at that step naming the
    target (the hand's position is checked, not just the recorded object pose)."""
    bad = plan.model_copy(deep=True)
    x, y, theta = bad.actions[steps.target_pick].hand_pose
    bad.actions[steps.target_pick].hand_pose = (x + 0.001, y, theta)
    assert _keys(_check(problem, bad, task)) == [("grasp-pose", steps.target_pick, ("target",))]


def test_grasp_claims_the_object_elsewhere(
    problem: Problem, plan: Plan, task: GroundedTask, steps: Steps
) -> None:
    """A grasp whose hand and recorded object pose agree with each other but not with where the
    object stands (both 1 mm off) is rejected twice over: hand not over the object, and the
    object not where the plan says."""
    bad = plan.model_copy(deep=True)
    action = bad.actions[steps.target_pick]
    x, y, theta = action.hand_pose
    action.hand_pose = (x, y - 0.001, theta)
    action.object_pose = (x, y - 0.001, action.object_pose[2])
    violations = _check(problem, bad, task)
    assert (
        _at(violations, steps.target_pick) == [("grasp-pose", steps.target_pick, ("target",))] * 2
    )
    assert "not over 'target'" in violations[0].message
    assert "'target' is at" in violations[1].message


@HYPOTHESIS
@given(
    data=st.data(),
    size=st.floats(1e-5, 0.02),
    ratio=st.floats(-1.0, 1.0),
    along_x=st.booleans(),
    sign=st.sampled_from([-1.0, 1.0]),
)
def test_any_hand_offset_at_a_grasp_is_rejected(
    problem: Problem,
    plan: Plan,
    task: GroundedTask,
    steps: Steps,
    data: st.DataObject,
    size: float,
    ratio: float,
    along_x: bool,
    sign: float,
) -> None:
    """Moving the hand off the object at any grasp by 10 micrometres to 2 cm (the larger of the
    x and y offsets) always yields grasp-pose at that step naming the grasped object."""
    step = data.draw(st.sampled_from(steps.grasps), label="grasp")
    dx, dy = (sign * size, ratio * size) if along_x else (ratio * size, sign * size)
    bad = plan.model_copy(deep=True)
    x, y, theta = bad.actions[step].hand_pose
    bad.actions[step].hand_pose = (x + dx, y + dy, theta)
    obj = bad.actions[step].object
    assert ("grasp-pose", step, (obj,)) in _keys(_check(problem, bad, task))


_tiny = st.floats(-1e-7, 1e-7)


@HYPOTHESIS
@given(data=st.data())
def test_offsets_below_tolerance_are_accepted(
    problem: Problem, plan: Plan, task: GroundedTask, data: st.DataObject
) -> None:
    """Every hand pose of the plan moved by at most 0.1 micrometre / 0.1 microradian (far below
    the 1e-6 tolerance) still validates: the tolerance is applied, not exact equality."""
    n = len(plan.actions)
    offsets = data.draw(st.lists(st.tuples(_tiny, _tiny, _tiny), min_size=n, max_size=n))
    moved = plan.model_copy(deep=True)
    for action, (dx, dy, dt) in zip(moved.actions, offsets, strict=True):
        x, y, theta = action.hand_pose
        action.hand_pose = (x + dx, y + dy, theta + dt)
    assert _check(problem, moved, task) == []


# --------------------------------------------------------------------- release-pose


@pytest.mark.parametrize(
    "change", [(0.002, 0.0, 0.0), (0.0, -0.002, 0.0), (0.0, 0.0, QUARTER)], ids=["x", "y", "turn"]
)
def test_object_pose_inconsistent_with_the_hand(
    problem: Problem,
    plan: Plan,
    task: GroundedTask,
    steps: Steps,
    change: tuple[float, float, float],
) -> None:
    """At b1's buffer release, an object pose shifted or turned away from where the hand puts it
    is exactly one release-pose violation at that step naming b1."""
    bad = plan.model_copy(deep=True)
    x, y, theta = bad.actions[steps.b1_release].object_pose
    dx, dy, dt = change
    bad.actions[steps.b1_release].object_pose = (x + dx, y + dy, theta + dt)
    assert _keys(_check(problem, bad, task)) == [("release-pose", steps.b1_release, ("b1",))]


def test_object_pose_turned_off_the_quarter_turns(
    problem: Problem, plan: Plan, task: GroundedTask, steps: Steps
) -> None:
    """An object pose turned by 0.3 rad at a release is a release-pose violation, not a crash."""
    bad = plan.model_copy(deep=True)
    x, y, theta = bad.actions[steps.b1_release].object_pose
    bad.actions[steps.b1_release].object_pose = (x, y, theta + 0.3)
    assert ("release-pose", steps.b1_release, ("b1",)) in _keys(_check(problem, bad, task))


# --------------------------------------------------------------------- goal


def test_target_placed_away_from_its_goal(
    problem: Problem, plan: Plan, task: GroundedTask, steps: Steps
) -> None:
    """The target released at a free spot that is not its goal: a goal violation at the place
    and again for the final state (step = number of actions), both naming the target. Nothing
    else is wrong with the placement."""
    step = steps.target_place
    goal = problem.goal_of("target")
    assert goal is not None
    x, y = _free_spot(problem, _poses_before(problem, plan, step), "target", [goal[:2]])
    bad = _release_at(plan, step, x, y)
    assert _keys(_check(problem, bad, task)) == [
        ("goal", step, ("target",)),
        ("goal", len(plan.actions), ("target",)),
    ]


# --------------------------------------------------------------------- hand-orientation


@pytest.mark.parametrize("where", ["first", "last"])
def test_hand_not_axis_aligned(
    problem: Problem, plan: Plan, task: GroundedTask, where: str
) -> None:
    """A hand turned by 0.3 rad (not a multiple of pi/2), at a grasp or at a release, stops the
    replay with exactly one hand-orientation violation at that step naming the object."""
    step = 0 if where == "first" else len(plan.actions) - 1
    bad = plan.model_copy(deep=True)
    x, y, _ = bad.actions[step].hand_pose
    bad.actions[step].hand_pose = (x, y, 0.3)
    obj = bad.actions[step].object
    assert _keys(_check(problem, bad, task)) == [("hand-orientation", step, (obj,))]


# --------------------------------------------------------------------- symbolic and action


def _swapped(plan: Plan, i: int, j: int) -> Plan:
    out = plan.model_copy(deep=True)
    out.actions[i], out.actions[j] = out.actions[j], out.actions[i]
    for k, action in enumerate(out.actions):
        action.step = k
    return out


@pytest.mark.parametrize("case", ["place-before-pick", "target-before-pick", "held-other"])
def test_swapped_actions_break_a_precondition(
    problem: Problem, plan: Plan, task: GroundedTask, steps: Steps, case: str
) -> None:
    """Swapping two actions (renumbered) so that a precondition fails is one symbolic violation
    at the first inapplicable step: a release before its grasp, or (swapping the picks of b1
    and the target) buffering b1 while the hand holds the target."""
    i, j, failing = {
        "place-before-pick": (0, 1, 0),
        "target-before-pick": (steps.target_pick, steps.target_place, steps.target_pick),
        "held-other": (steps.b1_release - 1, steps.target_pick, steps.b1_release),
    }[case]
    violations = _check(problem, _swapped(plan, i, j), task)
    assert [(v.rule, v.step) for v in violations] == [("symbolic", failing)]


def test_truncated_plan_misses_the_goal(
    problem: Problem, plan: Plan, task: GroundedTask, steps: Steps
) -> None:
    """The plan cut just before the target's place leaves the goal unreached: one symbolic
    violation after the last remaining action (step = number of remaining actions)."""
    bad = plan.model_copy(deep=True)
    bad.actions = bad.actions[: steps.target_place]
    assert [(v.rule, v.step) for v in _check(problem, bad, task)] == [
        ("symbolic", steps.target_place)
    ]


def test_symbolic_violation_names_the_action(
    problem: Problem, plan: Plan, task: GroundedTask
) -> None:
    """The module promises every violation names its objects: a buffer placement before its
    pick should name that object and the inapplicable action."""
    bad = _swapped(plan, 0, 1)
    (violation,) = _check(problem, bad, task)
    assert violation.objects == (bad.actions[0].object,)
    assert bad.actions[0].name in violation.message


def test_action_not_in_the_domain(problem: Problem, plan: Plan, task: GroundedTask) -> None:
    """An action name the domain does not have is one action violation at its step."""
    bad = plan.model_copy(deep=True)
    bad.actions[2].name = "fly(b2)"
    assert _keys(_check(problem, bad, task)) == [("action", 2, ("b2",))]


def test_action_with_an_unknown_object(problem: Problem, plan: Plan, task: GroundedTask) -> None:
    """pick(b9) names no object of the problem: an action violation, not a crash."""
    bad = plan.model_copy(deep=True)
    bad.actions[0].name = "pick(b9)"
    assert _keys(_check(problem, bad, task)) == [("action", 0, ("b9",))]


def test_action_fields_disagree_with_its_name(
    problem: Problem, plan: Plan, task: GroundedTask
) -> None:
    """The first pick recorded as grasping another object: an action violation at step 0 naming
    the object the action really grasps (read from the domain, not trusted from the plan)."""
    bad = plan.model_copy(deep=True)
    real = bad.actions[0].object
    bad.actions[0].object = next(o.name for o in problem.objects if o.name != real)
    assert _keys(_check(problem, bad, task)) == [("action", 0, (real,))]


def test_steps_must_be_numbered_in_order(problem: Problem, plan: Plan, task: GroundedTask) -> None:
    """An action whose ``step`` is not its index is an action violation at that index."""
    bad = plan.model_copy(deep=True)
    bad.actions[3].step = 4
    assert _keys(_check(problem, bad, task)) == [("action", 3, ())]


@pytest.mark.parametrize("arity", [0, 2])
def test_wrong_arity_is_an_action_violation(
    problem: Problem, plan: Plan, task: GroundedTask, arity: int
) -> None:
    """An action name with too few or too many arguments is an 'action' violation at its step."""
    bad = plan.model_copy(deep=True)
    bad.actions[0].name = {0: "pick", 2: "pick(b3, b2)"}[arity]
    expected = {0: (), 2: ("b3", "b2")}[arity]
    assert _keys(_check(problem, bad, task)) == [("action", 0, expected)]


def test_spaced_action_name_does_not_crash(
    problem: Problem, plan: Plan, task: GroundedTask
) -> None:
    """'pick( x )' is the ground action pick(x): spaces around the arguments do not matter,
    so the plan stays valid."""
    bad = plan.model_copy(deep=True)
    bad.actions[0].name = bad.actions[0].name.replace("(", "( ").replace(")", " )")
    assert bad.actions[0].name.endswith(" )")
    assert _check(problem, bad, task) == []


def test_non_finite_hand_pose_is_rejected(
    problem: Problem, plan: Plan, task: GroundedTask, steps: Steps
) -> None:
    """A grasp with the hand at x = NaN is one action violation at that step, naming the
    target, before anything is replayed (a NaN would compare as close to everything)."""
    bad = plan.model_copy(deep=True)
    _, y, theta = bad.actions[steps.target_pick].hand_pose
    bad.actions[steps.target_pick].hand_pose = (math.nan, y, theta)
    assert _keys(_check(problem, bad, task)) == [("action", steps.target_pick, ("target",))]
