"""Cost-implied bounds on buffers: they never cut off a grounding, and the confined search finds
the same optimum as the program over the whole table."""

from __future__ import annotations

import time
from functools import cache

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from tamp_grounder_opt.formulation.bounds import Convex, implied_boxes, least_total, moves
from tamp_grounder_opt.formulation.freespace import free_space
from tamp_grounder_opt.formulation.model import ModelBuilder
from tamp_grounder_opt.grounder import AabbMipGrounder, OptOptions
from tamp_grounder_sampling.sampler import SamplingGrounder, SamplingOptions
from tamp_sim_planar.backend import PlanarBackend

from tamp_core.domains import ground
from tamp_core.grounding import GroundingStatus
from tamp_core.loop import solve
from tamp_core.pipeline import load_pipeline
from tamp_core.plugins import load_registry
from tamp_core.skeleton import Skeleton
from tests.conftest import op_problem

FAR = 1e9

intervals = st.lists(
    st.tuples(st.floats(-1, 1), st.floats(0, 0.5)).map(lambda t: (t[0], t[0] + t[1])),
    min_size=1,
    max_size=5,
)


@settings(max_examples=200, deadline=None)
@given(ends=intervals, power=st.sampled_from([1, 2]), extra=st.floats(0, 2))
def test_sublevel_sets_hold_every_point_within_the_level(ends, power, extra):
    g = Convex(np.array(ends), power, (-2.0, 2.0))
    grid = np.linspace(-2, 2, 4001)
    values = g(grid)
    assert g(np.array([g.best]))[0] <= values.min() + 1e-9  # the minimiser is one
    level = np.array([values.min() + extra])
    lo, hi = g.reach(level, 0)[0], g.reach(level, 1)[0]
    inside = grid[values <= level[0]]
    assert lo <= inside.min() and inside.max() <= hi
    # and they are tight: just outside them the cost exceeds the level
    for v in (lo - 1e-4, hi + 1e-4):
        if -2 <= v <= 2:
            assert g(np.array([v]))[0] > level[0] - 1e-9


@cache
def _final(size: int, seed: int):
    """An OP instance, its grounded task and the skeleton opt-iis grounds in the end."""
    problem = op_problem(size, seed)
    spec, label = load_pipeline("opt-iis")
    plan = solve(problem, spec, load_registry(), label, timeout_s=120)
    task = ground(problem)
    return problem, task, Skeleton.from_actions(task, [a.name for a in plan.actions])


def _program_cost(path, hand_poses) -> float:
    """The program's objective (L1) of a grounding: its moves with a buffer end."""
    at = {k: hand_poses[i][:2] for i, k in enumerate(path) if isinstance(k, int)}
    total = 0.0
    for a, b in moves(path):
        pa, pb = (at[e] if isinstance(e, int) else e for e in (a, b))
        total += abs(pa[0] - pb[0]) + abs(pa[1] - pb[1])
    return total


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_no_sampled_grounding_lies_outside_the_bounds_its_cost_implies(seed):
    problem, task, skeleton = _final(4, seed)
    builder = ModelBuilder(problem, "aabb", "l1")
    path, table = builder.hand_path(skeleton), builder.table_box()
    # with the hand's turns that fixed poses forbid: the bounds the grounder uses
    free = free_space(problem, skeleton, builder.build(skeleton).turns())
    backend = PlanarBackend(problem, task, None, 0)
    checked = 0
    for s in range(60):
        sampler = SamplingGrounder(problem, task, SamplingOptions(mode="smp2"), s)
        r = sampler.ground(skeleton, backend.check_step, time.monotonic() + FAR)
        if r.status != GroundingStatus.GROUNDED:
            continue
        hand = [step.hand_pose for step in r.grounding.steps]
        cost = _program_cost(path, hand)
        assert least_total(path, table, "l1", free) <= cost + 1e-9
        boxes = implied_boxes(path, table, cost, "l1", free)
        assert boxes is not None
        for k, box in boxes.items():
            x, y = hand[k][:2]
            assert box.x[0] <= x <= box.x[1] and box.y[0] <= y <= box.y[1]
        checked += 1
    assert checked > 5


@pytest.mark.slow
@pytest.mark.parametrize("size,seed", [(4, 0), (4, 1), (4, 2), (5, 0)])
def test_confined_search_finds_the_whole_table_optimum(size, seed):
    problem, task, skeleton = _final(size, seed)
    results = []
    for confine in (False, True):
        options = OptOptions(solver="highs", objective="l1", confine=confine)
        g = AabbMipGrounder(problem, task, options, 0)
        results.append(g.ground(skeleton, None, time.monotonic() + FAR))
    full, confined = results
    assert full.grounding.optimal and confined.grounding.optimal
    assert confined.grounding.objective == pytest.approx(full.grounding.objective, abs=1e-6)
    # and the optimum itself lies within the bounds of its own cost: the tightest case
    builder = ModelBuilder(problem, "aabb", "l1")
    path, table = builder.hand_path(skeleton), builder.table_box()
    hand = [s.hand_pose for s in full.grounding.steps]
    boxes = implied_boxes(
        path, table, _program_cost(path, hand), "l1", free_space(problem, skeleton)
    )
    for k, box in boxes.items():
        x, y = hand[k][:2]
        assert box.x[0] <= x <= box.x[1] and box.y[0] <= y <= box.y[1]


def test_confined_squared_optimum_equals_the_whole_table_one_on_scip():
    problem, task, skeleton = _final(3, 0)
    objectives = []
    for confine in (False, True):
        options = OptOptions(solver="scip", objective="squared", confine=confine)
        g = AabbMipGrounder(problem, task, options, 0)
        r = g.ground(skeleton, None, time.monotonic() + FAR)
        assert r.grounding.optimal
        objectives.append(r.grounding.objective)
    assert objectives[1] == pytest.approx(objectives[0], abs=1e-6)
