"""The Assumption-1 rules in 3D: stacked objects, their heights, and what covers what."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from tamp_core.families.tower import TowerFamily, certificate
from tamp_core.grounding import GroundedStep, World, on_location
from tamp_core.model import Problem
from tamp_core.plan import solved_plan
from tamp_core.rules import check_step, check_world_step, hand_clearance, step_bases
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
