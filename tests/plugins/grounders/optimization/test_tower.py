"""The AABB MIP on tower skeletons: stack and unstack steps, heights, the tower's region."""

from __future__ import annotations

import time

import pytest
from tamp_grounder_opt.formulation.model import ModelBuilder
from tamp_grounder_opt.grounder import AabbMipGrounder, OptOptions
from tamp_sim_planar.backend import PlanarBackend

from tamp_core.families.tower import SKELETON
from tamp_core.feedback import IisPolicy
from tamp_core.grounding import GroundingStatus, support_in
from tamp_core.plan import solved_plan
from tamp_core.rules import in_tower_region
from tamp_core.skeleton import Skeleton
from tamp_core.validate import validate

FAR = 1e9
NAMES = [name for name, *_ in SKELETON]


def _ground(problem, task, names):
    grounder = AabbMipGrounder(problem, task, OptOptions(solver="highs", objective="l1"), 0)
    check = PlanarBackend(problem, task, None, 0).check_step
    skeleton = Skeleton.from_actions(task, names)
    return skeleton, grounder.ground(skeleton, check, time.monotonic() + FAR)


def test_the_shortest_skeleton_grounds_to_a_valid_plan(tower3):
    p, task = tower3
    _, result = _ground(p, task, NAMES)
    assert result.status == GroundingStatus.GROUNDED, result.reason
    steps = result.grounding.steps
    plan = solved_plan(p.name, "test", steps)
    assert [str(v) for v in validate(p, plan, task)] == []
    poses = dict(p.start_poses)
    for s in steps:
        below = support_in(s.location)
        if s.kind == "release" and below is not None:
            assert s.hand_pose[:2] == pytest.approx(poses[below][:2], abs=1e-9)
        if s.kind == "release" and s.location == "buffer":
            assert in_tower_region(p, s.object, s.object_pose) is None
        poses[s.object] = s.object_pose


def test_pairs_only_where_heights_meet(tower3):
    """Stacking t2 onto t1 needs no overlap group against t1 (it rests on it, so their
    heights only touch), and every buffer placement has a tower-region group."""
    p, task = tower3
    gm = ModelBuilder(p, "aabb", "l1").build(Skeleton.from_actions(task, NAMES))
    groups = list(gm.groups) + gm.constant_conflicts
    at = {(g.step, g.rule, g.other) for g in groups}
    stack_t2 = NAMES.index("stack(t2, t1)")
    assert (stack_t2, "object-overlap", "t1") not in at
    buffers = [
        i for i, (_, _, kind, loc) in enumerate(SKELETON) if loc == "buffer" and kind == "release"
    ]
    assert all((i, "goal-region", "t1") in at for i in buffers)


def test_an_obstacle_left_in_place_is_a_proven_conflict(tower3):
    """Without moving o3, neither t3 (on t2) nor t2 can be grasped: the IIS names o3 at its
    start, and the feedback constraint it becomes is a proof."""
    p, task = tower3
    names = [n for n in NAMES if "(o3)" not in n]
    skeleton, result = _ground(p, task, names)
    assert result.status == GroundingStatus.INFEASIBLE
    steps = {names.index("unstack(t3, t2)"), names.index("pick(t2)")}
    assert any(c.step in steps and c.other == "o3" for c in result.conflicts), result.reason
    (constraint,) = IisPolicy(task).after_grounding(skeleton, result)
    assert ("at(o3, start)", True) in constraint.literals
    assert constraint.proof
