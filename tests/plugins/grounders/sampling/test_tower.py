"""SMP1 and SMP2 on tower skeletons: stack poses are fixed, buffers keep off the tower."""

from __future__ import annotations

import time

import pytest
from tamp_grounder_sampling.sampler import SamplingGrounder, SamplingOptions
from tamp_sim_planar.backend import PlanarBackend

from tamp_core.families.tower import SKELETON
from tamp_core.grounding import GroundingStatus, support_in
from tamp_core.plan import solved_plan
from tamp_core.rules import in_tower_region
from tamp_core.skeleton import Skeleton
from tamp_core.validate import validate

FAR = 1e9
NAMES = [name for name, *_ in SKELETON]


def _ground(problem, task, mode, seed, check, keep_off=False):
    options = SamplingOptions(mode=mode, keep_off_towers=keep_off)
    grounder = SamplingGrounder(problem, task, options, seed)
    return grounder.ground(Skeleton.from_actions(task, NAMES), check, time.monotonic() + FAR)


@pytest.mark.parametrize("mode", ["smp1", "smp2"])
def test_every_candidate_stacks_centred_and_buffers_off_the_tower(tower3, mode):
    """With a check that accepts everything, the sampler's choices are what it was given:
    a stack centred on its support, buffers outside the tower's region when told so."""
    p, task = tower3
    seen = []

    def accept(world, step):
        seen.append((dict(world.poses), step))
        return None

    result = _ground(p, task, mode, 0, accept, keep_off=True)
    assert result.status == GroundingStatus.GROUNDED
    for poses, s in seen:
        below = support_in(s.location)
        if s.kind == "release" and below is not None:
            assert s.hand_pose[:2] == poses[below][:2]
        if s.kind == "release" and s.location == "buffer":
            assert in_tower_region(p, s.object, s.object_pose) is None


def test_smp2_grounds_the_shortest_skeleton_validly(tower3):
    """Under the planar backend's checks, a few seeds ground the 14-action skeleton, and what
    they ground, the validator accepts (a sampler may fail: that is recorded, not hidden)."""
    p, task = tower3
    backend = PlanarBackend(p, task, None, 0)
    grounded = 0
    for seed in range(6):
        result = _ground(p, task, "smp2", seed, backend.check_step)
        if result.status != GroundingStatus.GROUNDED:
            assert result.status == GroundingStatus.FAILED and result.failed_step is not None
            continue
        grounded += 1
        plan = solved_plan(p.name, "smp2", result.grounding.steps)
        assert [str(v) for v in validate(p, plan, task)] == []
    assert grounded >= 1


def test_the_baselines_do_not_see_the_tower_coming(tower3):
    """By default (the paper's SMP1/SMP2) buffer draws may land on the tower's region."""
    p, task = tower3
    grounder = SamplingGrounder(p, task, SamplingOptions(), 0)
    draws = [grounder._table_point("o1") for _ in range(2000)]
    inside = [xy for xy in draws if in_tower_region(p, "o1", (*xy, 0.0)) is not None]
    assert inside and not grounder._in_the_way("o1", (*inside[0], 0.0))
    keep_off = SamplingGrounder(p, task, SamplingOptions(keep_off_towers=True), 0)
    assert keep_off._in_the_way("o1", (*inside[0], 0.0))
