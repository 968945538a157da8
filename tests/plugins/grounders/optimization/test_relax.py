"""Relaxations over a few buffers: valid bounds, and conflicts refuted without the program."""

from __future__ import annotations

import time

import pytest
from tamp_grounder_opt.backends.solve import make_solver, run
from tamp_grounder_opt.formulation.bounds import Bounds
from tamp_grounder_opt.formulation.model import MARGIN_M
from tamp_grounder_opt.grounder import AabbMipGrounder, OptOptions
from tamp_grounder_opt.search.relax import NO_BUFFER, Rows, coupled, cuts_of, lower_bound

from tamp_core.domains import ground
from tamp_core.grounding import GroundingStatus
from tamp_core.model import Problem
from tamp_core.skeleton import Skeleton
from tests.conftest import target_and_blocker
from tests.plugins.grounders.optimization.test_bounds import _final, _program_cost

FAR = 1e9


def _grounder(problem: Problem) -> AabbMipGrounder:
    return AabbMipGrounder(problem, ground(problem), OptOptions(solver="highs", objective="l1"), 0)


@pytest.mark.slow
@pytest.mark.parametrize("size,seed", [(5, 0), (6, 1)])
def test_every_cut_holds_at_the_optimum(size, seed):
    """Each relaxation's bound is at most what its moves cost in the optimal grounding, and the
    bound they give together is at most the optimum (they cut off no grounding)."""
    problem, task, skeleton = _final(size, seed)
    g = _grounder(problem)
    best = g.ground(skeleton, None, time.monotonic() + FAR)
    assert best.status == GroundingStatus.GROUNDED and best.grounding.optimal
    hand = [s.hand_pose for s in best.grounding.steps]
    path = g.builder.hand_path(skeleton)
    optimum = _program_cost(path, hand)
    gm = g.builder.build(skeleton)
    screening = cuts_of(
        gm, lambda m: g.solve_once(m, time.monotonic() + FAR), time.monotonic() + FAR
    )
    assert screening.infeasible is None and screening.stopped is None
    assert {c.buffers for c in screening.cuts} >= {s for s in coupled(gm) if s != NO_BUFFER}
    for cut in screening.cuts:
        cost = sum(_move_cost(hand, gm.moves[i].step) for i in cut.moves)
        assert cut.bound <= cost + 1e-7, cut
    assert lower_bound(len(gm.moves), screening.cuts) <= optimum + 1e-7


def _move_cost(hand, step: int) -> float:
    (x0, y0, _), (x1, y1, _) = hand[step - 1], hand[step]
    return abs(x1 - x0) + abs(y1 - y0)


@pytest.mark.slow
def test_the_free_space_with_forced_turns_gives_the_single_relaxations_optima():
    """The least cost the free space computes for each buffer, with the hand's turns that
    fixed poses forbid, is the optimum of the program over that buffer alone."""
    problem, task, skeleton = _final(6, 0)
    g = _grounder(problem)
    whole = g.builder.build(skeleton)
    bounds = Bounds(
        g.builder.hand_path(skeleton),
        g.builder.table_box(),
        "l1",
        g.free_space_of(skeleton, whole.turns()),
    )
    rows = Rows(whole)
    for k, moves, least in bounds.singles():
        exact = rows.solve(frozenset([k]), moves, time.monotonic() + FAR)
        assert exact.status == "optimal"
        # a lower bound always; equal here but for the program's clearance (MARGIN_M on
        # each side of a move's end), as every constraint of one buffer is in the regions
        assert least <= exact.objective + 1e-7
        assert least == pytest.approx(exact.objective, abs=4 * MARGIN_M * len(moves))


def _hemmed() -> Problem:
    """The target with a box right of it, which blocks a finger of its grasp at theta 0, and
    another above it, which blocks one at theta pi/2 (both too short to reach the palm): no
    grasp of the target is free, and no single group says so."""
    data = target_and_blocker([0.03, 0.03, 0.05], [0.49, 0.0]).model_dump(mode="json")
    data["objects"].append(
        {
            "name": "b2",
            "shape": {"type": "box", "size": [0.03, 0.03, 0.05]},
            "start": [0.45, 0.04, 0.0],
        }
    )
    return Problem.model_validate(data)


def test_a_grasp_both_of_whose_turns_are_blocked_is_an_iis_of_two_found_without_a_solve():
    p = _hemmed()
    g = _grounder(p)
    skeleton = Skeleton.from_actions(g.task, ["pick(target)", "place(target)"])
    gm = g.builder.build(skeleton)
    pair = gm.unary_conflict()
    assert pair is not None and {grp.other for grp in pair} == {"b1", "b2"}
    result = g.ground(skeleton, None, time.monotonic() + FAR)
    assert result.status == GroundingStatus.INFEASIBLE
    assert {(c.step, c.rule, c.other) for c in result.conflicts} == {
        (0, "hand-clearance", "b1"),
        (0, "hand-clearance", "b2"),
    }
    # an IIS: infeasible together, feasible without either
    solver = make_solver("highs")
    gm.model.objective.deactivate()

    def feasible(active) -> bool:
        for grp, block in gm.groups.items():
            block.activate() if grp in active else block.deactivate()
        return run(solver, "highs", gm.model, 60).status != "infeasible"

    assert not feasible(set(pair))
    assert all(feasible(set(pair) - {grp}) for grp in pair)
