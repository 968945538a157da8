"""The Assumption-1 rules in 3D: stacked objects, their heights, and what covers what."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from tamp_core.families.tower import TowerFamily, certificate
from tamp_core.grounding import GroundedStep, World, on_location
from tamp_core.model import Problem
from tamp_core.plan import solved_plan
from tamp_core.rules import (
    blocking_primitive,
    check_step,
    check_world_step,
    hand_clearance,
    in_tower_region,
    placement,
    reaches_above,
    step_bases,
    tower_regions,
)
from tamp_core.validate import validate
from tests.conftest import op_problem

QUARTERS = (0.0, math.pi / 2)


def _scene() -> Problem:
    """OP's hand and table; ``target`` (30 mm cube) at (0.45, 0); ``s`` a 140 mm pillar and
    ``d`` a 30 mm cube standing on it, 37 mm from the target on both axes; ``far`` a tall
    box out of the way."""
    data = op_problem(3, 0).model_dump(mode="json", exclude_none=True)
    box = {"type": "box"}
    data["domain"] = "tower"
    data["objects"] = [
        {"name": "target", "shape": {**box, "size": [0.03, 0.03, 0.03]}, "start": [0.45, 0, 0]},
        {"name": "s", "shape": {**box, "size": [0.03, 0.03, 0.14]}, "start": [0.487, 0.037, 0]},
        {"name": "d", "shape": {**box, "size": [0.03, 0.03, 0.03]}, "on": "s"},
        {"name": "far", "shape": {**box, "size": [0.04, 0.04, 0.15]}, "start": [0.25, 0.2, 0]},
    ]
    data["goals"] = [{"object": "target", "pose": [0.3, -0.2, 0.0]}]
    return Problem.model_validate(data)


def _blockers(problem, poses, support, obj, hand) -> set[str]:
    bases = step_bases(problem, support, obj, "grasp", None)
    return {v.objects[1] for v in hand_clearance(problem, poses, obj, hand, 0, bases)}


def test_the_hand_rule_uses_tops_not_heights():
    """``d`` is only 30 mm tall, but on its pillar its top (170 mm) is above the palm."""
    p = _scene()
    poses = dict(p.start_poses)
    stacked = _blockers(p, poses, p.start_supports, "target", (0.45, 0.0, 0.0))
    assert "d" in stacked
    # the same cube on the table, the pillar gone: below the palm, clear of the fingers
    poses["s"] = (0.6, -0.2, 0.0)
    assert "d" not in _blockers(p, poses, {}, "target", (0.45, 0.0, 0.0))


def test_an_elevated_grasp_clears_a_tall_neighbour():
    """Grasped on its pillar, ``d``'s fingertips are at 150 mm: ``far`` (150 mm), moved right
    beside it, no longer reaches the hand; on the table, ``d`` could not be grasped there."""
    p = _scene()
    poses = dict(p.start_poses)
    x, y, _ = poses["s"]
    poses["far"] = (x + 0.047, y + 0.047, 0.0)
    poses["target"] = (0.6, 0.2, 0.0)
    for th in QUARTERS:
        assert _blockers(p, poses, p.start_supports, "d", (x, y, th)) == set()
    poses["s"] = (0.6, -0.2, 0.0)
    for th in QUARTERS:
        assert "far" in _blockers(p, poses, {}, "d", (x, y, th))


def test_footprints_only_clash_where_heights_meet():
    """Released onto ``s``, ``d`` rests on it; put down on the table there, it overlaps it."""
    p = _scene()
    poses = dict(p.start_poses)
    x, y, _ = poses["s"]
    onto = check_step(p, poses, "d", "release", (x, y, 0.0), (x, y, 0.0), 3, {}, on="s")
    assert [v.rule for v in onto] == []
    table = check_step(p, poses, "d", "release", (x, y, 0.0), (x, y, 0.0), 3, {}, on=None)
    assert ("object-overlap", ("d", "s")) in [(v.rule, v.objects) for v in table]


def test_nothing_is_grasped_or_stacked_onto_while_covered():
    p = _scene()
    poses, support = dict(p.start_poses), dict(p.start_supports)
    x, y, _ = poses["s"]
    grasp = check_step(p, poses, "s", "grasp", (x, y, 0.0), poses["s"], 1, support)
    assert ("covered", ("s", "d")) in [(v.rule, v.objects) for v in grasp]
    onto = check_step(p, poses, "target", "release", (x, y, 0.0), (x, y, 0.0), 2, support, "s")
    assert "covered" in {v.rule for v in onto}


def test_a_stack_is_centred_on_its_support():
    p = _scene()
    poses = dict(p.start_poses)
    x, y, _ = poses["s"]
    off = check_step(p, poses, "d", "release", (x + 0.004, y, 0.0), (x + 0.004, y, 0.0), 0, {}, "s")
    assert "stack-pose" in {v.rule for v in off}
    (message,) = [v.message for v in off if v.rule == "stack-pose"]
    assert "released at (0.4910, 0.0370), not centred on 's' at (0.4870, 0.0370)" in message


def test_the_world_carries_the_support_relation():
    p = _scene()
    world = World.initial(p)
    assert world.support == {"d": "s"}
    x, y, _ = world.poses["s"]
    lift = GroundedStep(
        0, "unstack(d, s)", "d", "grasp", on_location("s"), (x, y, 0.0), (x, y, 0.0)
    )
    assert check_world_step(p, world, lift) == []
    world = world.apply(lift)
    assert world.support == {}
    back = GroundedStep(
        1, "stack(d, s)", "d", "release", on_location("s"), (x, y, 0.0), (x, y, 0.0)
    )
    assert check_world_step(p, world, back) == []
    world = world.apply(back)
    assert world.support == {"d": "s"}
    assert world.bases(p)["d"] == pytest.approx(0.14)


@pytest.fixture(scope="module")
def tower0():
    p = TowerFamily().generate(None, 0)
    return p, certificate(p, 0)


def test_validator_rejects_grasping_a_covered_block(tower0):
    """Picking ``t2`` while ``t3`` stands on it: the symbolic replay refuses the action, and
    the geometric rules, replayed on their own, say why."""
    p, steps = tower0
    x, y, _ = p.start_pose("t2")
    pick = GroundedStep(10, "pick(t2)", "t2", "grasp", "start", (x, y, 0.0), p.start_pose("t2"))
    bad = [*steps[:8], pick]
    plan = solved_plan(p.name, "test", [GroundedStep(i, *_fields(s)) for i, s in enumerate(bad)])
    found = validate(p, plan)
    assert [(v.rule, v.step) for v in found] == [("symbolic", 8)]
    world = World.initial(p)
    for s in steps[:8]:
        world = world.apply(s)
    rules = {v.rule for v in check_world_step(p, world, pick)}
    assert "covered" in rules


def test_validator_rejects_a_stack_off_its_support(tower0):
    p, steps = tower0
    x, y, th = steps[-1].hand_pose
    moved = replace(steps[-1], hand_pose=(x + 0.01, y, th), object_pose=(x + 0.01, y, th))
    plan = solved_plan(p.name, "test", [*steps[:-1], moved])
    rules = {v.rule for v in validate(p, plan)}
    assert "stack-pose" in rules


def _fields(s: GroundedStep):
    return (s.action, s.object, s.kind, s.location, s.hand_pose, s.object_pose)


# ----------------------------------------------- base heights: absent means on the table


def _overlap_scene() -> tuple[Problem, dict]:
    """``_scene`` with ``target`` released onto ``far``'s footprint (150 mm tall)."""
    p = _scene()
    poses = dict(p.start_poses)
    poses["s"] = (0.6, -0.2, 0.0)  # the pillar (and d on it) out of the way
    return p, poses


def test_placement_takes_absent_bases_as_the_table():
    """``placement``'s ``bases`` are base heights by object, an absent one on the table: none
    at all, or only the released object's, is the table for the others. ``target`` released
    on ``far``'s footprint overlaps it from the table, not from above its 150 mm top."""
    p, poses = _overlap_scene()
    at_far = (0.25, 0.2, 0.0)
    found = [placement(p, poses, "target", at_far, 4)]
    found.append(placement(p, poses, "target", at_far, 4, {}))
    found.append(placement(p, poses, "target", at_far, 4, {"far": 0.0}))
    for violations in found:
        assert [(v.rule, v.objects) for v in violations] == [("object-overlap", ("target", "far"))]
    assert placement(p, poses, "target", at_far, 4, {"target": 0.15 + 2e-6}) == []
    assert reaches_above(p, "far", {}, "target")
    assert not reaches_above(p, "far", {"target": 0.15 + 2e-6}, "target")
    assert reaches_above(p, "target", {"far": 0.0}, "far")


def test_hand_clearance_takes_absent_bases_as_the_table():
    """The same for ``hand_clearance``: ``far`` (150 mm) beside ``target`` blocks the hand
    grasping ``target`` on the table, whether the bases say so or leave both out; with
    ``target`` 200 mm up, the fingertips are above ``far``, the palm too."""
    p, poses = _overlap_scene()
    poses["far"] = (0.45 + 0.0485, 0.0, 0.0)  # under the east finger
    hand = (0.45, 0.0, 0.0)
    for bases in (None, {}, {"far": 0.0, "target": 0.0}):
        found = hand_clearance(p, poses, "target", hand, 2, bases)
        assert [(v.rule, v.step, v.objects) for v in found] == [
            ("hand-clearance", 2, ("target", "far"))
        ]
        assert "(top at 0.150 m, primitive bottom at 0.010 m)" in found[0].message
    assert hand_clearance(p, poses, "target", hand, 2, {"target": 0.2}) == []


def test_a_released_object_stands_on_what_the_step_says():
    """``step_bases``: a released object stands on ``on`` (the table when None), wherever the
    world had it; a grasped one where it stands; the others where the world says."""
    p = _scene()
    support = dict(p.start_supports)  # d on s
    assert step_bases(p, support, "d", "grasp", None)["d"] == pytest.approx(0.14)
    assert step_bases(p, support, "d", "release", None)["d"] == 0.0
    assert step_bases(p, support, "target", "release", "s")["target"] == pytest.approx(0.14)
    assert step_bases(p, support, "target", "release", "d")["target"] == pytest.approx(0.17)
    assert step_bases(p, support, "target", "release", "d")["d"] == pytest.approx(0.14)
    assert step_bases(p, {}, "d", "release", "s") == {
        "target": 0.0,
        "s": 0.0,
        "d": pytest.approx(0.14),
        "far": 0.0,
    }


# ----------------------------------------------- the tower's region (a grounding choice)


def _tower_goal_scene() -> Problem:
    """Tower domain: the stack goal ``l`` (a compound: a 40 x 20 mm box and an 8 mm disc
    30 mm east of its origin), ``c`` (a 25 mm cylinder) at (0.5, -0.1); ``x`` has a goal of
    its own, which is no tower."""
    data = op_problem(3, 0).model_dump(mode="json", exclude_none=True)
    compound = {
        "type": "compound",
        "parts": [
            {"type": "box", "size": [0.04, 0.02], "height": 0.03},
            {"type": "circle", "center": [0.03, 0.0], "radius": 0.008, "height": 0.03},
        ],
    }
    data["domain"] = "tower"
    data["objects"] = [
        {"name": "l", "shape": compound, "start": [0.3, -0.2, 0]},
        {"name": "c", "shape": {"type": "cylinder", "radius": 0.025, "height": 0.02}},
        {"name": "x", "shape": {"type": "box", "size": [0.03, 0.03, 0.03]}, "start": [0.3, 0.2, 0]},
    ]
    data["objects"][1]["start"] = [0.6, 0.2, 0]
    data["goals"] = [
        {"object": "x", "pose": [0.7, 0.2, 0.0]},
        {"stack": ["l", "c"], "pose": [0.5, -0.1, 0.0]},
    ]
    return Problem.model_validate(data)


def test_the_tower_region_covers_every_member_at_either_quarter_turn():
    """``tower_regions`` (docs/families.md): the rectangle any member of a stack goal, centred
    at the goal pose at either quarter turn (+pi/2: the disc of ``l`` to the north), can
    cover; nothing for a goal that is not a stack. x: 0.475 (``c``) to 0.538 (the disc at 0);
    y: -0.125 (``c``) to -0.062 (the disc at +pi/2)."""
    p = _tower_goal_scene()
    ((bottom, region),) = tower_regions(p)
    assert bottom == "l"
    shown = (region.cx, region.cy, region.w, region.d)
    assert shown == pytest.approx(((0.475 + 0.538) / 2, (-0.125 - 0.062) / 2, 0.063, 0.063))


@pytest.mark.parametrize(
    ("pose", "inside"),
    [((0.5, -0.05, 0.0), True), ((0.5, -0.03, 0.0), False), ((0.56, -0.1, 0.0), False)],
)
def test_an_object_intrudes_on_the_tower_region_where_they_intersect(pose, inside):
    """``x`` (30 mm) 12 mm into the region from the north is in it; 8 mm clear of it, or
    beside it to the east, is not."""
    p = _tower_goal_scene()
    assert in_tower_region(p, "x", pose) == ("l" if inside else None)


def test_blocking_primitive_names_the_primitive_and_the_top_that_reaches_it():
    """``blocking_primitive``: base heights default to the table (0); it returns the first hand
    primitive ``far`` blocks and the height of ``far``'s top (150 mm), from the table or from
    wherever ``far`` stands; a ``target`` held high enough is not blocked."""
    p, poses = _overlap_scene()
    target, far = p.by_name["target"], p.by_name["far"]
    east = (0.45 + 0.0485, 0.0, 0.0)
    hand = (0.45, 0.0, 0.0)
    hp, top = blocking_primitive(p.hand, target, hand, far, east)
    assert (hp.name, top) == ("finger-right", pytest.approx(0.15))
    hp, top = blocking_primitive(p.hand, target, hand, far, east, 0.0, 0.05)
    assert top == pytest.approx(0.2)
    assert blocking_primitive(p.hand, target, hand, far, east, 0.2, 0.0) is None
    assert blocking_primitive(p.hand, target, hand, far, (0.25, 0.2, 0.0)) is None


def test_check_step_without_support_has_everything_on_the_table():
    """``check_step``'s ``support`` absent: everything stands on the table, so nothing stands
    on the pillar ``s`` and grasping it breaks no rule; with the problem's support (``d`` on
    ``s``), it is covered."""
    p = _scene()
    poses = dict(p.start_poses)
    hand = (*poses["s"][:2], 0.0)
    assert check_step(p, poses, "s", "grasp", hand, poses["s"], 0) == []
    covered = check_step(p, poses, "s", "grasp", hand, poses["s"], 0, p.start_supports)
    assert [(v.rule, v.objects) for v in covered] == [("covered", ("s", "d"))]
