"""Each rule of ``docs/formats.md`` ("What tamp validate checks"), exactly: a hand-made plan on a
small purpose-built scene that keeps the rule by the smallest margin, and one that breaks it.

The scenes use the OP hand (fingers 12 x 22 mm at x = +-48.5 mm, a 140 x 65 mm palm 55 mm above
the fingertips, fingertips 20 mm below the grasped object's top) on the OP table (x 0.15..0.75,
y -0.3..0.3). Tolerances are checked from both sides: 0.9 and 1.1 times the stated value;
bounds (1e3 m, 1e6 rad) at the bound and at the next double beyond it. ``covered`` cannot be
reached by a plan of the shipped domains (``clear`` refuses it first: ``symbolic``), so its
two sides are also checked as the backends and grounders check it, with ``check_world_step``.
``tests/test_validate.py`` perturbs a real solver's plan; this file pins the letter of the docs.
"""

from __future__ import annotations

import math
from typing import Any

import pytest

from tamp_core.domains import GroundedTask, ground, interpret, problem_pddl
from tamp_core.grounding import GroundedStep, World, ee_displacement, on_location
from tamp_core.model import Pose, Problem
from tamp_core.model.problem import problem_from_dict
from tamp_core.plan import Plan, PlanAction
from tamp_core.rules import check_world_step
from tamp_core.validate import validate
from tests.conftest import op_problem

QUARTER = math.pi / 2
TOL = 1e-6
GOAL_TOL = 1e-5


def box(name: str, size: tuple[float, float, float], start: Pose | None = None, on=None):
    out: dict[str, Any] = {"name": name, "shape": {"type": "box", "size": list(size)}}
    if on is None:
        out["start"] = list(start or (0.45, 0.0, 0.0))
    else:
        out["on"] = on
    return out


def scene(objects: list[dict], goals: list[dict], domain: str = "op") -> Problem:
    """The OP table and hand with these objects and goals."""
    doc = op_problem(3, 0).model_dump(mode="json", exclude_none=True)
    doc.update(name="rules", domain=domain, objects=objects, goals=goals)
    for key in ("family", "size", "seed"):
        doc.pop(key, None)
    return problem_from_dict(doc)


_TASKS: dict[tuple, GroundedTask] = {}


def task_of(problem: Problem) -> GroundedTask:
    """``ground(problem)``, once per PDDL problem: the scenes of a test differ in poses and
    sizes, which the ground task does not depend on (it is the slow part of a validation)."""
    regions = frozenset(g.bottom for g in problem.goals if g.region is not None)
    key = (problem.domain, problem_pddl(problem), problem.fixed, regions)
    if key not in _TASKS:
        _TASKS[key] = ground(problem)
    return _TASKS[key]


def plan_of(problem: Problem, steps: list[tuple[str, Pose]]) -> Plan:
    """A solved plan of these actions at these hand poses, every object pose recorded as the
    rigid grasp puts it and the stats as a solver writes them."""
    task = task_of(problem)
    world, actions = World.initial(problem), []
    for i, (name, hand) in enumerate(steps):
        role = interpret(task.action(name))
        obj = role.object
        pose = world.poses[obj] if role.kind == "grasp" else world.released_pose(obj, hand)
        step = GroundedStep(i, name, obj, role.kind, role.location, hand, pose)
        actions.append(PlanAction.of(step))
        world = world.apply(step)
    plan = Plan(problem=problem.name, pipeline="hand-made", status="solved", actions=actions)
    plan.stats.makespan = len(actions)
    plan.stats.ee_displacement_m = round(ee_displacement([a.grounded() for a in actions]), 6)
    return plan


def rules(problem: Problem, plan: Plan) -> list[tuple[str, int, tuple[str, ...]]]:
    """The violations as (rule, step, objects); each also says what is wrong, in words."""
    found = validate(problem, plan, task_of(problem))
    assert all(isinstance(v.message, str) and v.message.strip() for v in found), found
    return [(v.rule, v.step, v.objects) for v in found]


def said(problem: Problem, plan: Plan) -> list[str]:
    """The violations' messages: each says what is wrong (which figure, for ``stats``, and the
    value claimed; the heights that clash, for ``hand-clearance``)."""
    return [v.message for v in validate(problem, plan, task_of(problem))]


def violations(problem: Problem, plan: Plan) -> list[tuple[str, int, tuple[str, ...], str]]:
    """Each violation whole: rule, step, objects and message."""
    return [
        (v.rule, v.step, v.objects, v.message) for v in validate(problem, plan, task_of(problem))
    ]


A_START, A_GOAL = (0.45, 0.0, 0.0), (0.45, 0.2, 0.0)


@pytest.fixture(scope="module")
def one_box() -> Problem:
    """``a`` (30 mm cube) with a goal 20 cm away, ``b`` far off without a goal."""
    return scene(
        [box("a", (0.03, 0.03, 0.03), A_START), box("b", (0.03, 0.03, 0.03), (0.25, -0.2, 0))],
        [{"object": "a", "pose": list(A_GOAL)}],
    )


def pick_place(hand_at_goal: Pose = A_GOAL) -> list[tuple[str, Pose]]:
    return [("pick(a)", A_START), ("place(a)", hand_at_goal)]


def test_the_base_plan_is_valid(one_box: Problem) -> None:
    """Validated as ``tamp validate`` does, grounding the problem itself."""
    assert validate(one_box, plan_of(one_box, pick_place())) == []


# --------------------------------------------------------------------- status, symbolic


def test_solved_plan_with_infeasibility_proven_is_rejected(one_box: Problem) -> None:
    plan = plan_of(one_box, pick_place())
    plan.infeasibility_proven = False
    assert rules(one_box, plan) == [("status", 0, ())]


def test_symbolic_step_is_the_failing_action_not_its_first_namesake(one_box: Problem) -> None:
    """place-buffer(a) twice: the second one fails (the hand is empty), at step 2; the first
    action of that name is at step 1."""
    steps = [("pick(a)", A_START), ("place-buffer(a)", (0.3, 0.2, 0.0))]
    steps += [("place-buffer(a)", (0.3, 0.2, 0.0)), ("pick-buffer(a)", (0.3, 0.2, 0.0))]
    steps += [("place(a)", A_GOAL)]
    assert rules(one_box, plan_of_unchecked(one_box, steps)) == [("symbolic", 2, ("a",))]


def plan_of_unchecked(problem: Problem, steps: list[tuple[str, Pose]]) -> Plan:
    """Like :func:`plan_of` for a symbolically broken plan: object poses as the hand's."""
    task = task_of(problem)
    actions = []
    for i, (name, hand) in enumerate(steps):
        role = interpret(task.action(name))
        step = GroundedStep(i, name, role.object, role.kind, role.location, hand, hand)
        actions.append(PlanAction.of(step))
    plan = Plan(problem=problem.name, pipeline="hand-made", status="solved", actions=actions)
    plan.stats.makespan = len(actions)
    return plan


# --------------------------------------------------------------------- hand-empty


def test_a_plan_ending_with_an_object_in_the_hand_is_invalid(one_box: Problem) -> None:
    """The goal is reached, then ``b`` is picked: hand-empty at step 3 (the number of actions)."""
    plan = plan_of(one_box, [*pick_place(), ("pick(b)", (0.25, -0.2, 0.0))])
    assert rules(one_box, plan) == [("hand-empty", 3, ("b",))]


# --------------------------------------------------------------------- grasp-pose


@pytest.mark.parametrize(("offset", "ok"), [(0.9 * TOL, True), (1.1 * TOL, False)])
def test_the_hand_is_at_the_object_within_1e_6_on_each_axis(one_box, offset, ok) -> None:
    """|dx| and |dy| at most 1e-6 m each (a square, not a disc): dx = dy = 0.9e-6 is over it."""
    hand = (A_START[0] + offset, A_START[1] + (offset if ok else 0.0), 0.0)
    plan = plan_of(one_box, [("pick(a)", A_START), ("place(a)", A_GOAL)])
    plan.actions[0].hand_pose = hand
    plan.stats.ee_displacement_m = round(ee_displacement([a.grounded() for a in plan.actions]), 6)
    assert rules(one_box, plan) == ([] if ok else [("grasp-pose", 0, ("a",))])


@pytest.mark.parametrize(
    ("turn", "ok"), [(math.pi, False), (2 * math.pi, True), (0.9 * TOL, True), (1.1 * TOL, False)]
)
def test_object_pose_at_a_grasp_is_the_pose_modulo_2pi(one_box, turn: float, ok: bool) -> None:
    """A box recorded at a grasp turned by pi has the same footprint but not the same pose."""
    plan = plan_of(one_box, pick_place())
    x, y, theta = plan.actions[0].object_pose
    plan.actions[0].object_pose = (x, y, theta + turn)
    assert rules(one_box, plan) == ([] if ok else [("grasp-pose", 0, ("a",))])


# --------------------------------------------------------------------- release-pose


@pytest.mark.parametrize(("turn", "ok"), [(math.pi, False), (-2 * math.pi, True)])
def test_object_pose_at_a_release_box(one_box: Problem, turn: float, ok: bool) -> None:
    plan = plan_of(one_box, pick_place())
    x, y, theta = plan.actions[1].object_pose
    plan.actions[1].object_pose = (x, y, theta + turn)
    assert rules(one_box, plan) == ([] if ok else [("release-pose", 1, ("a",))])


@pytest.mark.parametrize(("turn", "ok"), [(0.3, False), (2 * math.pi, True)])
def test_object_pose_at_a_release_cylinder(turn: float, ok: bool) -> None:
    """A cylinder turned by 0.3 looks the same from above; its recorded pose is still wrong."""
    cylinder = {"name": "c", "shape": {"type": "cylinder", "radius": 0.015, "height": 0.03}}
    problem = scene(
        [{**cylinder, "start": [0.45, 0.0, 0.2]}], [{"object": "c", "pose": [0.45, 0.2, 0]}]
    )
    plan = plan_of(problem, [("pick(c)", (0.45, 0.0, 0.0)), ("place(c)", (0.45, 0.2, 0.0))])
    assert plan.actions[1].object_pose[2] == pytest.approx(0.2)
    x, y, theta = plan.actions[1].object_pose
    plan.actions[1].object_pose = (x, y, theta + turn)
    assert rules(problem, plan) == ([] if ok else [("release-pose", 1, ("c",))])


# --------------------------------------------------------------------- goal


@pytest.mark.parametrize(("offset", "ok"), [(0.9 * GOAL_TOL, True), (1.1 * GOAL_TOL, False)])
def test_a_goal_is_reached_within_1e_5(one_box: Problem, offset: float, ok: bool) -> None:
    plan = plan_of(one_box, pick_place((A_GOAL[0] + offset, A_GOAL[1], 0.0)))
    expected = [("goal", 1, ("a",)), ("goal", 2, ("a",))]
    assert rules(one_box, plan) == ([] if ok else expected)


def test_a_box_turned_by_pi_is_at_its_goal(one_box: Problem) -> None:
    """The goal is a place: a box turned by pi covers it (object_pose records the turn)."""
    plan = plan_of(one_box, pick_place((*A_GOAL[:2], math.pi)))
    assert plan.actions[1].object_pose[2] == pytest.approx(math.pi)
    assert rules(one_box, plan) == []


COMPOUND = {
    "type": "compound",
    "parts": [
        {"type": "box", "size": [0.02, 0.02], "height": 0.03},
        {"type": "circle", "center": [0.02, 0.0], "radius": 0.008, "height": 0.03},
    ],
}


@pytest.mark.parametrize(("hand_theta", "ok"), [(QUARTER, True), (-QUARTER, False)])
def test_a_compound_turns_about_its_origin(hand_theta: float, ok: bool) -> None:
    """A compound with a box part turns by quarter turns, its parts about the object's origin:
    turned by +pi/2 the disc is north of the box, as the goal (theta = pi/2) asks; by -pi/2
    it is south, and the goal is missed."""
    start, goal = (0.45, 0.0, 0.0), (0.45, 0.2, QUARTER)
    problem = scene(
        [{"name": "k", "shape": COMPOUND, "start": list(start)}],
        [{"object": "k", "pose": list(goal)}],
    )
    plan = plan_of(problem, [("pick(k)", start), ("place(k)", (*goal[:2], hand_theta))])
    expected = [("goal", 1, ("k",)), ("goal", 2, ("k",))]
    assert rules(problem, plan) == ([] if ok else expected)


def test_a_compound_of_discs_starts_at_any_angle() -> None:
    """Only a compound with a box part is held to quarter turns: two discs may start at 0.3, and
    the hand's quarter turn brings them to 0.3 + pi/2."""
    discs = {
        "type": "compound",
        "parts": [
            {"type": "circle", "radius": 0.01, "height": 0.03},
            {"type": "circle", "center": [0.02, 0.0], "radius": 0.008, "height": 0.03},
        ],
    }
    goal = (0.45, 0.2, 0.3 + QUARTER)
    problem = scene(
        [{"name": "d", "shape": discs, "start": [0.45, 0.0, 0.3]}],
        [{"object": "d", "pose": list(goal)}],
    )
    plan = plan_of(problem, [("pick(d)", (0.45, 0.0, 0.0)), ("place(d)", (*goal[:2], QUARTER))])
    assert rules(problem, plan) == []


# --------------------------------------------------------------------- object-overlap


def neighbour_scene(depth: float) -> Problem:
    """``n`` beside ``a``'s goal along y, overlapping its footprint there by ``depth``; both
    30 mm tall, so neither the fingers (y within 11 mm) nor the palm (65 mm up) touch ``n``."""
    n_y = A_GOAL[1] + 0.03 - depth
    return scene(
        [box("a", (0.03, 0.03, 0.03), A_START), box("n", (0.03, 0.03, 0.03), (0.45, n_y, 0))],
        [{"object": "a", "pose": list(A_GOAL)}],
    )


@pytest.mark.parametrize(("depth", "ok"), [(0.9 * TOL, True), (1.1 * TOL, False)])
def test_footprints_overlap_by_a_depth_of_more_than_1e_6(depth: float, ok: bool) -> None:
    """The tolerance is a depth (how far one footprint must move to leave the other), not an
    area: here a 30 mm x 1.1 um overlap is refused."""
    problem = neighbour_scene(depth)
    plan = plan_of(problem, pick_place())
    assert rules(problem, plan) == ([] if ok else [("object-overlap", 1, ("a", "n"))])


def overhang_scene() -> Problem:
    """Tower domain: ``o5`` (60 mm wide) on ``o4`` (30 mm wide, 40 mm tall) overhangs by 15 mm;
    ``x`` (30 mm tall, below ``o5``) stands under the overhang, which the start allows."""
    return scene(
        [
            box("o4", (0.03, 0.03, 0.04), (0.45, 0.0, 0.0)),
            box("o5", (0.06, 0.06, 0.02), on="o4"),
            box("x", (0.02, 0.02, 0.03), (0.476, 0.0, 0.0)),
        ],
        [{"object": "x", "pose": [0.3, 0.2, 0.0]}],
        domain="tower",
    )


def test_nothing_is_released_under_an_overhang_where_a_start_may_be() -> None:
    """The start rule compares height ranges, the release rule the other object's top with the
    released object's base (it comes down from above). ``x`` is picked from under ``o5``'s
    overhang (with the fingers along y, clear of ``o5``; the rules check the hand, not the
    object's way up), but released back there it overlaps ``o5``."""
    problem = overhang_scene()
    start, turned = (0.476, 0.0, QUARTER), (0.3, 0.2, QUARTER)
    assert rules(problem, plan_of(problem, [("pick(x)", start), ("place(x)", turned)])) == []
    back = [("pick(x)", start), ("place-buffer(x)", start), ("pick-buffer(x)", start)]
    plan = plan_of(problem, [*back, ("place(x)", turned)])
    assert rules(problem, plan) == [("object-overlap", 1, ("x", "o5"))]


# --------------------------------------------------------------------- table-region


@pytest.mark.parametrize(("out", "ok"), [(0.9 * TOL, True), (1.1 * TOL, False)])
def test_a_release_sticks_out_of_the_table_by_at_most_1e_6(one_box, out: float, ok) -> None:
    edge = (0.75 - 0.015 + out, 0.0, 0.0)
    steps = [("pick(a)", A_START), ("place-buffer(a)", edge), ("pick-buffer(a)", edge)]
    plan = plan_of(one_box, [*steps, ("place(a)", A_GOAL)])
    assert rules(one_box, plan) == ([] if ok else [("table-region", 1, ("a",))])


# --------------------------------------------------------------------- hand-clearance


@pytest.mark.parametrize(("above", "ok"), [(0.9 * TOL, True), (TOL, True), (1.1 * TOL, False)])
def test_a_top_blocks_a_primitive_when_more_than_1e_6_above_it(above: float, ok: bool) -> None:
    """``n`` beside ``a`` under the palm only; the palm's underside is at 10 + 55 mm when the
    hand holds ``a`` (30 mm tall): ``n``'s top 0.9 um above it passes, 1.1 um above blocks."""
    palm_bottom = (0.03 - 0.02) + 0.055
    problem = scene(
        [
            box("a", (0.03, 0.03, 0.03), A_START),
            box("n", (0.03, 0.03, palm_bottom + above), (0.45, 0.031, 0.0)),
        ],
        [{"object": "a", "pose": list(A_GOAL)}],
    )
    plan = plan_of(problem, pick_place())
    assert rules(problem, plan) == ([] if ok else [("hand-clearance", 0, ("a", "n"))])
    assert all("palm" in m and "bottom at 0.065 m" in m for m in said(problem, plan))


def short_on_support(support_width: float, others: list[dict]) -> Problem:
    """``u`` (15 mm, shorter than the 20 mm grasp depth) on ``s`` (100 mm tall)."""
    return scene(
        [
            box("s", (support_width, support_width, 0.10), (0.45, 0.0, 0.0)),
            box("u", (0.03, 0.03, 0.015), on="s"),
            *others,
        ],
        [{"object": "u", "pose": [0.3, 0.2, 0.0]}],
        domain="tower",
    )


UNSTACK_U = [("unstack(u, s)", (0.45, 0.0, 0.0)), ("place(u)", (0.3, 0.2, 0.0))]


@pytest.mark.parametrize(("n_top", "ok"), [(0.099, True), (0.1015, False)])
def test_fingertips_stop_at_the_base_of_a_short_stacked_object(n_top: float, ok: bool) -> None:
    """The fingertips close at u's base, 100 mm up (not 95 mm, beside ``s``): ``n`` beside
    ``s`` (40 mm wide), under the right finger, blocks them only if its top is above 100 mm."""
    problem = short_on_support(0.04, [box("n", (0.02, 0.02, n_top), (0.498, 0.0, 0.0))])
    plan = plan_of(problem, UNSTACK_U)
    assert rules(problem, plan) == ([] if ok else [("hand-clearance", 0, ("u", "n"))])
    assert all("primitive bottom at 0.100 m" in m for m in said(problem, plan))


def test_the_support_does_not_block_the_fingers() -> None:
    """``s`` 110 mm wide reaches under both fingers; its top is the fingertips' level, not
    above it, so it does not block them."""
    problem = short_on_support(0.11, [])
    assert rules(problem, plan_of(problem, UNSTACK_U)) == []


# --------------------------------------------------------------------- stack-pose


def stack_scene() -> Problem:
    return scene(
        [box("t1", (0.04, 0.04, 0.03), (0.3, -0.2, 0.0)), box("t2", (0.03, 0.03, 0.03), A_START)],
        [{"stack": ["t1", "t2"], "pose": list(A_GOAL)}],
        domain="tower",
    )


def stack_steps(hand_at_stack: Pose) -> list[tuple[str, Pose]]:
    return [
        ("pick(t1)", (0.3, -0.2, 0.0)),
        ("place(t1)", A_GOAL),
        ("pick(t2)", A_START),
        ("stack(t2, t1)", hand_at_stack),
    ]


@pytest.mark.parametrize(("offset", "ok"), [(0.9 * TOL, True), (1.1 * TOL, False)])
def test_a_stacked_object_is_centred_within_1e_6(offset: float, ok: bool) -> None:
    problem = stack_scene()
    plan = plan_of(problem, stack_steps((A_GOAL[0], A_GOAL[1] + offset, 0.0)))
    assert rules(problem, plan) == ([] if ok else [("stack-pose", 3, ("t2", "t1"))])


@pytest.mark.parametrize("turn", [QUARTER, math.pi, -QUARTER])
def test_an_upper_object_may_end_turned_by_any_quarter_turn(turn: float) -> None:
    """What the goal prescribes is the bottom's footprint; an upper object ends at whatever
    orientation the rigid grasp gives it (its start theta plus the hand's quarter turns)."""
    problem = stack_scene()
    plan = plan_of(problem, stack_steps((*A_GOAL[:2], turn)))
    assert plan.actions[3].object_pose[2] == pytest.approx(turn)
    assert rules(problem, plan) == []


# --------------------------------------------------------------------- stats


def test_makespan_must_be_the_number_of_actions(one_box: Problem) -> None:
    plan = plan_of(one_box, pick_place())
    plan.stats.makespan = 3
    assert rules(one_box, plan) == [("stats", 2, ())]
    ((message),) = said(one_box, plan)
    assert "makespan" in message and "3" in message


@pytest.mark.parametrize(("error", "ok"), [(0.9 * TOL, True), (2 * TOL, False)])
def test_ee_displacement_is_the_hand_path_within_1e_6(one_box, error: float, ok: bool) -> None:
    plan = plan_of(one_box, pick_place())
    assert plan.stats.ee_displacement_m == pytest.approx(0.2)
    plan.stats.ee_displacement_m = 0.2 + error
    assert rules(one_box, plan) == ([] if ok else [("stats", 2, ())])
    assert all("ee_displacement_m" in m and "0.200002" in m for m in said(one_box, plan))


def test_ee_displacement_may_be_off_by_exactly_1e_6() -> None:
    """A hand that never moves (the goal is where ``a`` stands) travels 0 m: a claimed 1e-6 m
    is within the tolerance, the next double above it is not."""
    problem = scene(
        [box("a", (0.03, 0.03, 0.03), A_START)], [{"object": "a", "pose": list(A_START)}]
    )
    for claimed, ok in ((TOL, True), (math.nextafter(TOL, 1.0), False)):
        plan = plan_of(problem, [("pick(a)", A_START), ("place(a)", A_START)])
        assert plan.stats.ee_displacement_m == 0.0
        plan.stats.ee_displacement_m = claimed
        assert rules(problem, plan) == ([] if ok else [("stats", 2, ())]), claimed


def test_missing_stats_of_a_solved_plan_are_wrong(one_box: Problem) -> None:
    """A solved plan written without stats claims makespan and displacement null."""
    plan = plan_of(one_box, pick_place())
    plan.stats.makespan = plan.stats.ee_displacement_m = None
    assert rules(one_box, plan) == [("stats", 2, ())] * 2
    first, second = said(one_box, plan)
    assert "makespan" in first and "ee_displacement_m" in second


def test_objective_optimal_needs_an_objective(one_box: Problem) -> None:
    plan = plan_of(one_box, pick_place())
    plan.stats.objective_optimal = True
    assert rules(one_box, plan) == [("stats", 2, ())]
    assert ["objective_optimal" in m for m in said(one_box, plan)] == [True]


def test_objective_bound_needs_an_objective(one_box: Problem) -> None:
    plan = plan_of(one_box, pick_place())
    plan.stats.objective_bound = 0.1
    assert rules(one_box, plan) == [("stats", 2, ())]
    assert ["objective_bound" in m for m in said(one_box, plan)] == [True]


@pytest.mark.parametrize(
    ("bound", "ok"), [(0.4, True), (0.5 + 1.4e-9, True), (0.5 + 1.6e-9, False)]
)
def test_objective_bound_is_at_most_the_objective(one_box: Problem, bound: float, ok) -> None:
    """Within 1e-9 relative, plus 1e-9 absolute (1.5e-9 here): both are written to nine
    decimals."""
    plan = plan_of(one_box, pick_place())
    plan.stats.objective, plan.stats.objective_optimal = 0.5, False
    plan.stats.objective_bound = bound
    assert rules(one_box, plan) == ([] if ok else [("stats", 2, ())])
    assert [str(bound) in m and "0.5" in m for m in said(one_box, plan)] == ([] if ok else [True])


@pytest.mark.parametrize(("recorded", "ok"), [(QUARTER, True), (QUARTER + 1.8 * TOL, False)])
def test_hand_turns_count_as_whole_quarter_turns(one_box: Problem, recorded: float, ok) -> None:
    """Found by the fuzz suite: hand thetas each within tolerance (-0.9e-6 at the grasp, pi/2 +
    0.9e-6 at the release) turned the box by pi/2 + 1.8e-6 in the replay, which no box can be (a
    ValueError). A hand theta stands for the quarter turn it is within 1e-6 of, so the box turns
    by exactly pi/2, and that is what its recorded pose must say."""
    steps = [
        ("pick(a)", (*A_START[:2], -0.9 * TOL)),
        ("place-buffer(a)", (0.3, 0.2, QUARTER + 0.9 * TOL)),
    ]
    steps += [("pick-buffer(a)", (0.3, 0.2, QUARTER)), ("place(a)", (*A_GOAL[:2], QUARTER))]
    plan = plan_of_unchecked(one_box, steps)
    plan.actions[0].object_pose = A_START
    plan.actions[1].object_pose = plan.actions[2].object_pose = (0.3, 0.2, recorded)
    plan.actions[3].object_pose = (*A_GOAL[:2], recorded)
    plan.stats.ee_displacement_m = round(ee_displacement([a.grounded() for a in plan.actions]), 6)
    expected = [] if ok else [("release-pose", 1, ("a",)), ("grasp-pose", 2, ("a",))]
    expected += [] if ok else [("release-pose", 3, ("a",))]
    assert rules(one_box, plan) == expected


# --------------------------------------------------------------------- region goals


def region_scene(size: tuple[float, float, float], region_size: tuple[float, float]) -> Problem:
    """``a`` (``size``) at A_START whose goal is a region centred at A_GOAL."""
    region = {"center": list(A_GOAL[:2]), "size": list(region_size)}
    return scene([box("a", size, A_START)], [{"object": "a", "region": region}])


@pytest.mark.parametrize(("out", "ok"), [(0.9 * TOL, True), (1.1 * TOL, False)])
def test_a_region_goal_is_reached_within_1e_6(out: float, ok: bool) -> None:
    """The region spans x 0.425..0.475; ``a`` released with its right side ``out`` beyond."""
    problem = region_scene((0.03, 0.03, 0.03), (0.05, 0.05))
    plan = plan_of(problem, pick_place((0.46 + out, A_GOAL[1], 0.0)))
    expected = [] if ok else [("goal", 1, ("a",)), ("goal", 2, ("a",))]
    assert rules(problem, plan) == expected


@pytest.mark.parametrize(("turn", "ok"), [(QUARTER, True), (-QUARTER, True), (0.0, False)])
def test_a_region_goal_takes_any_orientation_that_fits(turn: float, ok: bool) -> None:
    """A 30 x 20 mm box fits the 21 x 31 mm region turned by a quarter turn either way only."""
    problem = region_scene((0.03, 0.02, 0.03), (0.021, 0.031))
    plan = plan_of(problem, pick_place((*A_GOAL[:2], turn)))
    assert rules(problem, plan) == ([] if ok else [("goal", 1, ("a",)), ("goal", 2, ("a",))])


def test_a_release_at_a_region_goal_far_from_it_breaks_the_goal_at_the_step_and_the_end() -> None:
    problem = region_scene((0.03, 0.03, 0.03), (0.05, 0.05))
    plan = plan_of(problem, pick_place((0.3, -0.2, 0.0)))
    (at_step, at_end) = validate(problem, plan)
    assert (at_step.rule, at_step.step, at_end.rule, at_end.step) == ("goal", 1, "goal", 2)
    assert "outside its goal region by 0.390000 m" in at_end.message


# --------------------------------------------------------------------- fixed obstacles


def with_wall(height: float, at: tuple[float, float]) -> Problem:
    """``a`` as in ``one_box`` and a fixed 30 mm square obstacle ``w`` of ``height`` at ``at``."""
    wall = {**box("w", (0.03, 0.03, height), (*at, 0.0)), "movable": False}
    return scene(
        [box("a", (0.03, 0.03, 0.03), A_START), wall], [{"object": "a", "pose": list(A_GOAL)}]
    )


def test_an_action_naming_a_fixed_obstacle_is_invalid() -> None:
    problem = with_wall(0.03, (0.3, -0.2))
    plan = plan_of(problem, pick_place())
    plan.actions[0] = plan.actions[0].model_copy(
        update={"name": "pick(w)", "object": "w", "object_pose": (0.3, -0.2, 0.0)}
    )
    (violation,) = validate(problem, plan)
    assert (violation.rule, violation.step, violation.objects) == ("action", 0, ("w",))
    assert "'w' is a fixed obstacle (movable: false)" in violation.message


@pytest.mark.parametrize(("depth", "ok"), [(0.9 * TOL, True), (1.1 * TOL, False)])
def test_a_placed_object_avoids_a_fixed_obstacle_within_1e_6(depth: float, ok: bool) -> None:
    """A buffer release ``depth`` into ``w`` (10 mm tall: under the fingertips of a hand
    holding ``a``, so only the footprints can clash)."""
    problem = with_wall(0.01, (0.3, -0.2))
    buffer = (0.33 - depth, -0.2, 0.0)
    steps = [("pick(a)", A_START), ("place-buffer(a)", buffer), ("pick-buffer(a)", buffer)]
    plan = plan_of(problem, [*steps, ("place(a)", A_GOAL)])
    assert rules(problem, plan) == ([] if ok else [("object-overlap", 1, ("a", "w"))])


@pytest.mark.parametrize(("above", "ok"), [(0.9 * TOL, True), (1.1 * TOL, False)])
def test_a_fixed_obstacle_blocks_the_hand_as_any_object(above: float, ok: bool) -> None:
    """As ``test_a_top_blocks_a_primitive_when_more_than_1e_6_above_it``, ``n`` fixed."""
    palm_bottom = (0.03 - 0.02) + 0.055
    problem = with_wall(palm_bottom + above, (0.45, 0.031))
    plan = plan_of(problem, pick_place())
    assert rules(problem, plan) == ([] if ok else [("hand-clearance", 0, ("a", "w"))])


# --------------------------------------------------------------------- huge angles (issue 24, 4)

BLOCKERS = [  # 40 mm tall: above the fingertips (10 mm up), below the palm (65 mm up)
    box("east", (0.012, 0.012, 0.04), (0.45 + 0.0485, 0.0, 0.0)),
    box("west", (0.012, 0.012, 0.04), (0.45 - 0.0485, 0.0, 0.0)),
    box("north", (0.012, 0.012, 0.04), (0.45, 0.0485, 0.0)),
    box("south", (0.012, 0.012, 0.04), (0.45, -0.0485, 0.0)),
]


@pytest.fixture(scope="module")
def boxed_in() -> Problem:
    """``a`` with a short post where either finger comes down at either orientation: no grasp
    of ``a`` clears the fingers."""
    return scene(
        [box("a", (0.03, 0.03, 0.03), A_START), *BLOCKERS], [{"object": "a", "pose": list(A_GOAL)}]
    )


def _with_hand_theta(plan: Plan, thetas: dict[int, float]) -> Plan:
    """``plan`` with these steps' hand thetas replaced, past the schema (``validate`` is API:
    a plan built in Python is not checked by the loader)."""
    for step, theta in thetas.items():
        x, y, _ = plan.actions[step].hand_pose
        plan.actions[step].hand_pose = (x, y, theta)
    return plan


@pytest.mark.parametrize("theta", [0.0, QUARTER])
def test_the_boxed_in_grasp_is_blocked_at_both_orientations(boxed_in: Problem, theta) -> None:
    steps = [("pick(a)", (*A_START[:2], theta)), ("place(a)", (*A_GOAL[:2], theta))]
    found = rules(boxed_in, plan_of(boxed_in, steps))
    assert {r for r, _, _ in found} == {"hand-clearance"}
    assert {s for _, s, _ in found} == {0}


def test_a_hand_theta_of_1e16_does_not_clear_a_blocked_grasp(boxed_in: Problem) -> None:
    """The report: 1e16 rad counted as 2 quarter turns (by division) while the fingers were
    turned by cos/sin(1e16), about 2.25 rad, clear of every post: the plan validated. Now
    the angle is beyond MAX_ANGLE_RAD: an ``action`` violation at the step, nothing else."""
    plan = _with_hand_theta(plan_of(boxed_in, pick_place()), {0: 1e16, 1: 1e16})
    assert rules(boxed_in, plan) == [("action", 0, ("a",))]
    assert "beyond 1e+06 rad" in validate(boxed_in, plan)[0].message


def test_a_grasp_at_1e16_and_a_release_at_the_next_double_is_a_violation_not_a_crash(
    one_box: Problem,
) -> None:
    """The report: grasp at 1e16, release at 1e16 + 2 (the next double), both "quarter turns"
    by division; the object then landed turned by 2.0 rad and the replay raised
    ``ValueError: a box can only be turned by multiples of pi/2, got theta=2.0``."""
    plan = _with_hand_theta(plan_of(one_box, pick_place()), {0: 1e16, 1: 1e16 + 2})
    assert rules(one_box, plan) == [("action", 0, ("a",))]
    plan = _with_hand_theta(plan_of(one_box, pick_place()), {1: 1e16 + 2})
    assert rules(one_box, plan) == [("action", 1, ("a",))]


@pytest.mark.parametrize("whole_turns", [1, 1000, 10**5])
def test_whole_turns_within_the_bound_change_nothing(boxed_in, one_box, whole_turns) -> None:
    """Within the bound an angle is the quarter turn it stands for, for the replay and the
    rules alike: the blocked grasp stays blocked, the free one stays valid."""
    for theta in (0.0, QUARTER):
        turned = theta + whole_turns * 2 * math.pi
        steps = [("pick(a)", (*A_START[:2], turned)), ("place(a)", (*A_GOAL[:2], turned))]
        plain = [("pick(a)", (*A_START[:2], theta)), ("place(a)", (*A_GOAL[:2], theta))]
        assert rules(boxed_in, plan_of(boxed_in, steps)) == rules(
            boxed_in, plan_of(boxed_in, plain)
        )
        assert rules(one_box, plan_of(one_box, steps)) == []


# --------------------------------------------------------------------- hand-orientation


@pytest.mark.parametrize("step", [0, 1])
@pytest.mark.parametrize(
    ("off", "ok"), [(0.9 * TOL, True), (-0.9 * TOL, True), (1.1 * TOL, False), (-1.1 * TOL, False)]
)
def test_a_hand_theta_is_a_quarter_turn_within_1e_6(one_box, step: int, off: float, ok) -> None:
    """A hand theta within 1e-6 rad of pi/2 (at the grasp or at the release) is that quarter
    turn; 1.1e-6 off it is one hand-orientation violation at the step, and the replay stops."""
    steps = [("pick(a)", (*A_START[:2], QUARTER)), ("place(a)", (*A_GOAL[:2], QUARTER))]
    plan = _with_hand_theta(plan_of(one_box, steps), {step: QUARTER + off})
    assert rules(one_box, plan) == ([] if ok else [("hand-orientation", step, ("a",))])


# --------------------------------------------------------------------- recorded poses, x and y


@pytest.mark.parametrize("step", [0, 1])
@pytest.mark.parametrize("axis", [0, 1])
@pytest.mark.parametrize(("offset", "ok"), [(0.9 * TOL, True), (-1.1 * TOL, False)])
def test_a_recorded_object_pose_is_the_replayed_one_within_1e_6(
    one_box: Problem, step: int, axis: int, offset: float, ok: bool
) -> None:
    """x and y of ``object_pose`` each within 1e-6 m of where the replay has the object: where
    it stands at a grasp (grasp-pose), where the hand puts it at a release (release-pose)."""
    plan = plan_of(one_box, pick_place())
    pose = list(plan.actions[step].object_pose)
    pose[axis] += offset
    plan.actions[step].object_pose = tuple(pose)
    rule = ("grasp-pose", "release-pose")[step]
    assert rules(one_box, plan) == ([] if ok else [(rule, step, ("a",))])


@pytest.mark.parametrize(("turn", "ok"), [(0.9 * TOL, True), (-1.1 * TOL, False)])
def test_a_released_object_pose_theta_within_1e_6(one_box, turn: float, ok: bool) -> None:
    plan = plan_of(one_box, pick_place())
    x, y, theta = plan.actions[1].object_pose
    plan.actions[1].object_pose = (x, y, theta + turn)
    assert rules(one_box, plan) == ([] if ok else [("release-pose", 1, ("a",))])


# --------------------------------------------------------------------- object-overlap, heights


def overhang_release_scene(above: float) -> Problem:
    """Tower domain: ``t2`` (40 mm wide, 20 mm tall) is stacked onto ``t1`` (20 mm wide, 30 mm
    tall) at A_GOAL and overhangs it by 10 mm; ``n`` (10 mm) stands 0.5 mm beside ``t1``, under
    that overhang, ``above`` higher than ``t1``'s top (``t2``'s base). Neither hand comes near
    ``n``: the fingers are 48.5 mm to the sides, the palm 55 mm above the fingertips."""
    return scene(
        [
            box("t1", (0.02, 0.02, 0.03), (0.3, -0.2, 0.0)),
            box("t2", (0.04, 0.04, 0.02), A_START),
            box("n", (0.01, 0.01, 0.03 + above), (0.45, A_GOAL[1] + 0.0155, 0.0)),
        ],
        [{"stack": ["t1", "t2"], "pose": list(A_GOAL)}],
        domain="tower",
    )


@pytest.mark.parametrize(("above", "ok"), [(0.9 * TOL, True), (TOL, True), (1.1 * TOL, False)])
def test_a_released_object_clashes_with_a_top_more_than_1e_6_above_its_base(above, ok) -> None:
    """The released object comes down from above: another object's footprint counts when its
    top is more than 1e-6 m above the released object's base (here ``t2``'s, on ``t1``);
    exactly 1e-6 m above is not more."""
    problem = overhang_release_scene(above)
    plan = plan_of(problem, stack_steps(A_GOAL))
    assert rules(problem, plan) == ([] if ok else [("object-overlap", 3, ("t2", "n"))])


# --------------------------------------------------------------------- footprint depths, discs


def disc(name: str, radius: float, start: Pose, height: float = 0.03) -> dict:
    return {
        "name": name,
        "shape": {"type": "cylinder", "radius": radius, "height": height},
        "start": list(start),
    }


@pytest.mark.parametrize(("depth", "ok"), [(0.9 * TOL, True), (1.1 * TOL, False)])
@pytest.mark.parametrize("neighbour", ["disc", "box beside", "box corner"])
def test_a_disc_overlaps_by_a_depth_of_more_than_1e_6(neighbour: str, depth, ok) -> None:
    """A 15 mm disc ``c`` released at A_GOAL against ``n``: another disc (r1 + r2 - distance),
    a box beside it (the radius minus the distance to the box's side) or a box whose corner
    points at it (the radius minus the distance to the corner), ``depth`` deep."""
    r = 0.015
    if neighbour == "disc":
        n = disc("n", 0.01, (A_GOAL[0], A_GOAL[1] + r + 0.01 - depth, 0.0))
    elif neighbour == "box beside":
        n = box("n", (0.02, 0.02, 0.03), (A_GOAL[0], A_GOAL[1] + r + 0.01 - depth, 0.0))
    else:
        d = (r - depth) / math.sqrt(2) + 0.01
        n = box("n", (0.02, 0.02, 0.03), (A_GOAL[0] + d, A_GOAL[1] + d, 0.0))
    problem = scene(
        [disc("c", r, A_START), n], [{"object": "c", "pose": list(A_GOAL)}], domain="op"
    )
    plan = plan_of(problem, [("pick(c)", A_START), ("place(c)", A_GOAL)])
    assert rules(problem, plan) == ([] if ok else [("object-overlap", 1, ("c", "n"))])


@pytest.mark.parametrize(("depth", "ok"), [(0.9 * TOL, True), (1.1 * TOL, False)])
def test_a_finger_intersects_an_object_by_a_depth_of_more_than_1e_6(depth, ok) -> None:
    """The east finger of the hand grasping ``a`` (12 mm wide, its inner side at x + 42.5 mm)
    against ``n``, 40 mm tall (above the fingertips, below the palm), ``depth`` under it."""
    inner = A_START[0] + 0.0485 - 0.006
    problem = scene(
        [
            box("a", (0.03, 0.03, 0.03), A_START),
            box("n", (0.01, 0.01, 0.04), (inner - 0.005 + depth, 0.0, 0.0)),
        ],
        [{"object": "a", "pose": list(A_GOAL)}],
    )
    plan = plan_of(problem, pick_place())
    assert rules(problem, plan) == ([] if ok else [("hand-clearance", 0, ("a", "n"))])


# --------------------------------------------------------------------- covered


def covered_scene() -> Problem:
    """Tower domain: ``u`` (30 mm) stands on ``s`` (40 mm wide, 30 mm tall); the goal is the
    tower ``s``, ``u`` at A_GOAL."""
    return scene(
        [box("s", (0.04, 0.04, 0.03), A_START), box("u", (0.03, 0.03, 0.03), on="s")],
        [{"stack": ["s", "u"], "pose": list(A_GOAL)}],
        domain="tower",
    )


BUFFER = (0.3, -0.2, 0.0)
UNCOVER_FIRST = [
    ("unstack(u, s)", A_START),
    ("place-buffer(u)", BUFFER),
    ("pick(s)", A_START),
    ("place(s)", A_GOAL),
    ("pick-buffer(u)", BUFFER),
    ("stack(u, s)", A_GOAL),
]


def test_an_object_is_grasped_once_nothing_stands_on_it() -> None:
    problem = covered_scene()
    assert rules(problem, plan_of(problem, UNCOVER_FIRST)) == []


def test_an_object_is_not_grasped_while_something_stands_on_it() -> None:
    """``pick(s)`` with ``u`` on it. The tower domain's ``clear`` precondition refuses it
    first (the symbolic check comes first, and alone); the geometric rule, as the backends and
    grounders check it (:func:`tamp_core.rules.check_world_step`), is ``covered``, and only
    it: the fingers close beside ``s``, below ``u``, and the palm is above ``u``'s top."""
    problem = covered_scene()
    plan = plan_of_unchecked(problem, [("pick(s)", A_START), ("place(s)", A_GOAL)])
    assert rules(problem, plan) == [("symbolic", 0, ("s",))]
    world = World.initial(problem)
    pick = GroundedStep(0, "pick(s)", "s", "grasp", "start", A_START, A_START)
    found = check_world_step(problem, world, pick)
    assert [(v.rule, v.step, v.objects) for v in found] == [("covered", 0, ("s", "u"))]
    assert "'s' cannot be grasped: 'u' stands on it" in found[0].message


def test_nothing_is_stacked_onto_an_object_something_stands_on() -> None:
    """``v`` stacked onto ``s`` while ``u`` stands on it: ``covered`` naming ``v`` and ``u``
    (the domain cannot even express it: ``stack`` needs ``s`` clear), and ``v`` comes down
    where ``u`` is (object-overlap); onto ``u``, on top, nothing is wrong."""
    problem = scene(
        [
            box("s", (0.04, 0.04, 0.03), A_START),
            box("u", (0.03, 0.03, 0.03), on="s"),
            box("v", (0.02, 0.02, 0.02), (0.3, -0.2, 0.0)),
        ],
        [{"stack": ["s", "u", "v"], "pose": list(A_START)}],
        domain="tower",
    )
    world = World.initial(problem)
    grasp = GroundedStep(0, "pick(v)", "v", "grasp", "start", BUFFER, BUFFER)
    assert check_world_step(problem, world, grasp) == []
    world = world.apply(grasp)
    for onto, expected in (
        ("s", [("covered", 1, ("v", "u")), ("object-overlap", 1, ("v", "u"))]),
        ("u", []),
    ):
        x, y, _ = world.poses[onto]
        release = GroundedStep(
            1, f"stack(v, {onto})", "v", "release", on_location(onto), (x, y, 0.0), (x, y, 0.0)
        )
        found = check_world_step(problem, world, release)
        assert [(v.rule, v.step, v.objects) for v in found] == expected, onto
        assert all("cannot be stacked onto" in v.message for v in found if v.rule == "covered")


# --------------------------------------------------------------------- action


def test_steps_are_numbered_by_their_index(one_box: Problem) -> None:
    plan = plan_of(one_box, pick_place())
    plan.actions[1].step = 2
    assert rules(one_box, plan) == [("action", 1, ())]


@pytest.mark.parametrize(
    ("name", "objects"),
    [
        ("fly(a)", ("a",)),  # no such action in the domain
        ("pick(z)", ("z",)),  # no such object
        ("pick(a, b)", ("a", "b")),  # too many arguments
        ("pick", ()),  # too few
        ("stack(a, b)", ("a", "b")),  # an action of another domain
    ],
)
def test_a_name_that_is_no_ground_action_is_an_action_violation(one_box, name, objects) -> None:
    plan = plan_of(one_box, pick_place())
    plan.actions[0].name = name
    assert rules(one_box, plan) == [("action", 0, objects)]


def test_spaces_inside_an_action_name_do_not_matter(one_box: Problem) -> None:
    """``pick( a )`` is the ground action ``pick(a)``."""
    plan = plan_of(one_box, pick_place())
    plan.actions[0].name = "pick( a )"
    assert rules(one_box, plan) == []


@pytest.mark.parametrize(
    ("field", "value"),
    [("object", "b"), ("kind", "release"), ("location", "goal"), ("location", "buffer")],
)
def test_fields_that_disagree_with_the_name_are_an_action_violation(one_box, field, value) -> None:
    """``object``, ``kind`` and ``location`` are read off the domain; a plan that says
    otherwise is wrong at that step, naming the object the action really moves."""
    plan = plan_of(one_box, pick_place())
    setattr(plan.actions[0], field, value)
    assert rules(one_box, plan) == [("action", 0, ("a",))]


@pytest.mark.parametrize("pose", ["hand_pose", "object_pose"])
@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize("index", [0, 1, 2])
def test_a_pose_with_a_non_finite_number_is_an_action_violation(one_box, pose, value, index):
    plan = plan_of(one_box, pick_place())
    numbers = list(getattr(plan.actions[1], pose))
    numbers[index] = value
    setattr(plan.actions[1], pose, tuple(numbers))
    assert rules(one_box, plan) == [("action", 1, ("a",))]
    assert "non-finite" in validate(one_box, plan, task_of(one_box))[0].message


LIMIT_M, LIMIT_RAD = 1e3, 1e6


@pytest.mark.parametrize("index", [0, 1, 2])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_poses_are_bounded_by_1e3_m_and_1e6_rad(one_box, index: int, sign: float) -> None:
    """An x or y of at most 1e3 m in magnitude, a theta of at most 1e6 rad, are numbers the
    replay takes (here a grasp's recorded pose, so only grasp-pose is wrong); the next double
    beyond is an action violation."""
    limit = LIMIT_RAD if index == 2 else LIMIT_M
    for value, expected in (
        (sign * limit, [("grasp-pose", 0, ("a",))]),
        (sign * math.nextafter(limit, math.inf), [("action", 0, ("a",))]),
    ):
        plan = plan_of(one_box, pick_place())
        numbers = list(plan.actions[0].object_pose)
        numbers[index] = value
        plan.actions[0].object_pose = tuple(numbers)
        assert rules(one_box, plan) == expected, value


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_a_hand_theta_is_bounded_by_1e6_rad(one_box: Problem, sign: float) -> None:
    """1e6 rad is no quarter turn (hand-orientation); the next double beyond is refused before
    anything is replayed (action)."""
    for theta, rule in (
        (sign * LIMIT_RAD, "hand-orientation"),
        (sign * 1.0000000000000002e6, "action"),
    ):
        plan = _with_hand_theta(plan_of(one_box, pick_place()), {1: theta})
        assert rules(one_box, plan) == [(rule, 1, ("a",))], theta


def test_a_box_the_replay_would_turn_off_a_quarter_turn_is_a_violation_not_a_crash() -> None:
    """A box may start 1e-6 rad off a quarter turn (within the tolerance); turned by pi it
    would land 1e-6 rad and a rounding off pi, which no box can be: the replay stops there
    with a hand-orientation violation at the release, as for a hand turned off a quarter."""
    problem = scene(
        [box("a", (0.03, 0.03, 0.03), (*A_START[:2], TOL))],
        [{"object": "a", "pose": list(A_GOAL)}],
    )
    plan = plan_of_unchecked(problem, [("pick(a)", A_START), ("place(a)", (*A_GOAL[:2], math.pi))])
    plan.actions[0].object_pose = (*A_START[:2], TOL)
    plan.actions[1].object_pose = (*A_GOAL[:2], TOL + math.pi)
    plan.stats.ee_displacement_m = 0.2
    assert rules(problem, plan) == [("hand-orientation", 1, ("a",))]
    assert "cannot be replayed" in validate(problem, plan, task_of(problem))[0].message


def test_the_replay_goes_on_from_where_the_object_really_is(one_box: Problem) -> None:
    """A recorded pose that is wrong is one violation at its step: the replay holds the object
    as it stood (a grasp recorded turned by a quarter turn does not turn what is released) and
    puts it where the hand releases it (a release recorded 5 cm off the goal still reaches it,
    at the step and at the end)."""
    plan = plan_of(one_box, pick_place())
    x, y, theta = plan.actions[0].object_pose
    plan.actions[0].object_pose = (x, y, theta + QUARTER)
    assert rules(one_box, plan) == [("grasp-pose", 0, ("a",))]
    plan = plan_of(one_box, pick_place())
    x, y, theta = plan.actions[1].object_pose
    plan.actions[1].object_pose = (x + 0.05, y, theta)
    assert rules(one_box, plan) == [("release-pose", 1, ("a",))]


@pytest.mark.parametrize(
    ("off", "ok"), [(TOL, True), (-TOL, True), (math.nextafter(TOL, 1.0), False)]
)
def test_exactly_1e_6_off_is_within_the_tolerance(one_box: Problem, off: float, ok: bool) -> None:
    """At y = 0 a coordinate can be exactly 1e-6 m off: the hand over ``a`` (grasp-pose), the
    recorded pose at the grasp (grasp-pose), and a stacked object over its support
    (stack-pose) are within the tolerance there, the next double beyond is not."""
    plan = plan_of(one_box, pick_place())
    plan.actions[0].hand_pose = (A_START[0], off, 0.0)
    plan.stats.ee_displacement_m = round(ee_displacement([a.grounded() for a in plan.actions]), 6)
    assert rules(one_box, plan) == ([] if ok else [("grasp-pose", 0, ("a",))])
    plan = plan_of(one_box, pick_place())
    plan.actions[0].object_pose = (A_START[0], off, 0.0)
    assert rules(one_box, plan) == ([] if ok else [("grasp-pose", 0, ("a",))])
    problem = scene(
        [box("t1", (0.04, 0.04, 0.03), (0.3, -0.2, 0.0)), box("t2", (0.03, 0.03, 0.03), A_GOAL)],
        [{"stack": ["t1", "t2"], "pose": [0.6, 0.0, 0.0]}],
        domain="tower",
    )
    steps = [("pick(t1)", (0.3, -0.2, 0.0)), ("place(t1)", (0.6, 0.0, 0.0))]
    steps += [("pick(t2)", A_GOAL), ("stack(t2, t1)", (0.6, off, 0.0))]
    plan = plan_of(problem, steps)
    assert rules(problem, plan) == ([] if ok else [("stack-pose", 3, ("t2", "t1"))])


# --------------------------------------------------------------------- what a violation says


def test_an_unsolved_plan_is_one_status_violation_naming_its_status(one_box: Problem) -> None:
    plan = plan_of(one_box, pick_place())
    plan.status = "timeout"
    expected = ("status", 0, (), "the plan's status is 'timeout', not 'solved'")
    assert violations(one_box, plan) == [expected]


def test_actions_that_miss_the_goal_are_a_symbolic_violation_after_the_last(one_box) -> None:
    plan = plan_of(one_box, [("pick(a)", A_START), ("place-buffer(a)", (0.3, 0.2, 0.0))])
    expected = ("symbolic", 2, (), "the actions do not reach the goal")
    assert violations(one_box, plan) == [expected]


@pytest.mark.parametrize(
    ("field", "value", "says"),
    [
        ("object", "b", "grasp 'b' at 'start'"),
        ("kind", "release", "release 'a' at 'start'"),
        ("location", "goal", "grasp 'a' at 'goal'"),
    ],
)
def test_a_field_that_disagrees_with_the_name_is_said_as_the_plan_says_it(
    one_box: Problem, field: str, value: str, says: str
) -> None:
    plan = plan_of(one_box, pick_place())
    setattr(plan.actions[0], field, value)
    message = f"pick(a) grasps 'a' at 'start', but the plan says {says}"
    assert violations(one_box, plan) == [("action", 0, ("a",), message)]


def test_a_hand_theta_off_a_quarter_turn_is_said_with_its_value(one_box: Problem) -> None:
    plan = _with_hand_theta(plan_of(one_box, pick_place()), {1: 0.3})
    message = "hand theta 0.3 is not a multiple of pi/2"
    assert violations(one_box, plan) == [("hand-orientation", 1, ("a",), message)]


def test_an_unknown_action_is_said_by_its_name(one_box: Problem) -> None:
    plan = plan_of(one_box, pick_place())
    plan.actions[0].name = "fly(a)"
    message = "'fly(a)' is not an action of the domain"
    assert violations(one_box, plan) == [("action", 0, ("a",), message)]


def test_spaces_around_an_action_name_and_its_arguments_do_not_matter(one_box) -> None:
    plan = plan_of(one_box, pick_place())
    plan.actions[0].name = " pick( a ) "
    assert violations(one_box, plan) == []


def test_a_region_goal_missed_is_said_where_the_object_is_placed_and_where_it_ends() -> None:
    """Placed outside its region, then ``b`` picked: the goal at the release and at the end,
    and the hand not empty at the end, each said with the pose to four places."""
    problem = scene(
        [box("a", (0.03, 0.03, 0.03), A_START), box("b", (0.03, 0.03, 0.03), (0.6, -0.2, 0))],
        [{"object": "a", "region": {"center": list(A_GOAL[:2]), "size": [0.05, 0.05]}}],
    )
    plan = plan_of(problem, [*pick_place((0.3, -0.2, 0.0)), ("pick(b)", (0.6, -0.2, 0.0))])
    pose, out = "(0.3000, -0.2000, 0.0000)", "outside its goal region by 0.390000 m"
    assert violations(problem, plan) == [
        ("goal", 1, ("a",), f"'a' placed at {pose}, {out}"),
        ("hand-empty", 3, ("b",), "the plan ends holding 'b'"),
        ("goal", 3, ("a",), f"'a' ends at {pose}, {out}"),
    ]
