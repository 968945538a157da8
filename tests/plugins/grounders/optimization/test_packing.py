"""Packings: CP-SAT's NoOverlap2D over boxes that every grounding keeps apart.

The packing constraint is added beside the pairwise rows, so it must be implied by them: the
boxes it is given, on the lattice, are apart at every point the rows allow. These tests check
that on optima (where boxes touch, at exactly the margin: the tightest case) and on the
rounding of single boxes, and that the decisions CP-SAT makes with it prove the optima HiGHS
proves.
"""

from __future__ import annotations

import functools
import math
import time

import pytest
import tamp_grounder_opt.search.confined as search_module
from hypothesis import example, given, settings
from hypothesis import strategies as st
from tamp_grounder_opt.backends.program import from_pyomo
from tamp_grounder_opt.formulation.model import MARGIN_M, ModelBuilder, Placed, Position
from tamp_grounder_opt.grounder import AabbMipGrounder, OptOptions
from tamp_grounder_opt.search.packing import Box, cliques, lattice_box

from tamp_core.domains import ground
from tamp_core.loop import solve
from tamp_core.model.geometry import Rect
from tamp_core.pipeline import load_pipeline
from tamp_core.plugins import load_registry
from tamp_core.skeleton import Skeleton
from tamp_core.validate import validate
from tests.conftest import op_problem
from tests.plugins.grounders.optimization.pipelines import opt_iis_with

STEP = 1e-5
FAR = 1e9

grid = st.integers(-40_000, 40_000).map(lambda k: k * 5e-6)  # 0.005 mm steps, off the lattice too
sizes = st.integers(1, 20_000).map(lambda k: k * 5e-6)


@settings(max_examples=300, deadline=None)
@given(cx=grid, cy=grid, w=sizes, d=sizes, x=grid, y=grid, turn=st.sampled_from([0, 1]))
def test_a_lattice_box_lies_within_its_box_and_reaches_the_margin_beyond(cx, cy, w, d, x, y, turn):
    """Rounded inwards, then the high sides moved out by the margin: a box the program keeps
    the margin away from another is, on the lattice, at most touching it."""
    placed = Placed(Position(x, y, turn, "start", True), Rect(cx, cy, w, d), turn)
    box = lattice_box(placed, {}, STEP)
    assert isinstance(box, Box) and box.turn is None
    true = placed.numeric(int).bounds()
    for axis in (0, 1):
        low, high = box.low[axis], box.high[axis]
        assert low.base is None and low.per_turn == 0 and high.per_turn == 0
        assert low.const * STEP >= true[axis] - 1e-12
        assert (high.const - round(MARGIN_M / STEP)) * STEP <= true[axis + 2] + 1e-12
        assert high.const * STEP >= true[axis + 2] + MARGIN_M - STEP - 1e-12


def _side(side, values) -> float:
    """A side in lattice units at the solution (its turn already in ``const``/``per_turn``)."""
    base = 0.0 if side.base is None else values[side.base] / STEP
    return side.const + base


def _apart(a: tuple, b: tuple) -> bool:
    (alo, ahi), (blo, bhi) = a, b
    return any(ahi[k] <= blo[k] + 1e-6 or bhi[k] <= alo[k] + 1e-6 for k in (0, 1))


def _at(box: Box, values) -> tuple:
    t = 0 if box.turn is None else round(values[box.turn])
    low = tuple(_side(s, values) + s.per_turn * t for s in box.low)
    high = tuple(_side(s, values) + s.per_turn * t for s in box.high)
    return low, high


@functools.cache
def _final(size: int, seed: int):
    """The problem, its task and OPT-IIS's last skeleton (solved once per worker: several
    tests ask for OP-7 seed 8107's)."""
    problem = op_problem(size, seed)
    spec, label = load_pipeline("opt-iis")
    plan = solve(problem, spec, load_registry(), label, timeout_s=300)
    assert plan.status == "solved", plan.message
    task = ground(problem)
    return problem, task, Skeleton.from_actions(task, [a.name for a in plan.actions])


@settings(max_examples=5, deadline=None)
@given(size=st.integers(4, 6), seed=st.integers(0, 300))
@example(size=7, seed=8107)
def test_every_optimum_keeps_the_packed_boxes_apart(size, seed):
    """The whole table's program solved by HiGHS (its optimum, buffers pressed together);
    each packing's boxes at that solution, on the lattice, pairwise apart. Drawn up to OP-6
    (an OP-7 solve costs tens of seconds), and OP-7 seed 8107, the crowded program below."""
    problem, task, skeleton = _final(size, seed)
    g = AabbMipGrounder(problem, task, OptOptions(solver="highs", objective="l1"), 0)
    gm = ModelBuilder(problem, "aabb", "l1").build(skeleton)
    outcome = g.solve_once(gm, time.monotonic() + 300)
    assert outcome.status == "optimal"
    g._polish(gm, time.monotonic() + 300)
    lp = from_pyomo(gm.model)
    column = {id(v): j for j, v in enumerate(lp.columns)}
    values = [v.value for v in lp.columns]
    for clique in cliques(gm):
        boxes = [lattice_box(p, column, STEP) for p in clique]
        placed = [_at(b, values) for b in boxes if b is not None]
        for i, a in enumerate(placed):
            for b in placed[i + 1 :]:
                assert _apart(a, b), (a, b)


def test_a_crowded_program_has_packings_of_its_buffers():
    """OP-7 seed 8107's last skeleton: six of its seven buffers stand on the table together,
    every buffer is in a packing, and the packings hold moving boxes only (fixed ones slow
    CP-SAT down and add nothing)."""
    problem, task, skeleton = _final(7, 8107)
    gm = ModelBuilder(problem, "aabb", "l1").build(skeleton)
    found = cliques(gm)
    assert found and max(len(c) for c in found) >= 6
    assert all(not p.base.fixed for c in found for p in c)
    buffers = {p.base.buffer for c in found for p in c if p.base.buffer is not None}
    assert len(buffers) == sum(1 for s in skeleton.steps if s.role.location == "buffer")


@pytest.mark.parametrize("size, seed", [(6, 0), (7, 8107)])
def test_cpsat_decisions_prove_the_optimum_highs_proves(size, seed, monkeypatch):
    """With HiGHS given no node for the guesses after the pairs (on these two instances that
    leaves one unsettled), the guesses go to CP-SAT: the plan is the one HiGHS proves without
    the cap, proven too."""
    problem = op_problem(size, seed)
    reference = solve(problem, opt_iis_with(decide=None), timeout_s=300)
    assert reference.stats.objective_optimal
    decided = []
    real = search_module.ConfinedSearch._decide

    def counted(self, *args):
        out = real(self, *args)
        decided.append(out is not None)
        return out

    monkeypatch.setattr(search_module, "RUNG_NODES", 0)
    monkeypatch.setattr(search_module, "PROOF_TRY_NODES", 1)
    monkeypatch.setattr(search_module.ConfinedSearch, "_decide", counted)
    # in this process, not raced: the count is this process's (test_decide_race.py races)
    plan = solve(problem, opt_iis_with(race_decide=False), timeout_s=300)
    assert plan.status == "solved" and validate(problem, plan) == []
    assert any(decided), "no guess went to CP-SAT"
    assert plan.stats.objective_optimal is True
    assert "no better solution" not in plan.message  # a proof's plan says nothing of stalls
    assert plan.stats.makespan == reference.stats.makespan
    assert math.isclose(plan.stats.objective, reference.stats.objective, abs_tol=1e-6)
