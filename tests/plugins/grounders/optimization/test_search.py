"""The search's lower bound: a grounding whose proof is cut short says how far from the
optimum it may be, and that bound is never above the optimum.

The proofs are cut short by a limit on HiGHS's branch-and-bound nodes in every program (the
real solver, stopped early the same way on every run), and each bound is checked against the
optimum that the same problem reaches without the limit.
"""

from __future__ import annotations

import pytest
import tamp_grounder_opt.backends.solve as solve_module
from hypothesis import assume, event, given, settings
from hypothesis import strategies as st

from tamp_core.loop import solve
from tamp_core.validate import validate
from tests.conftest import op_problem
from tests.plugins.grounders.optimization.pipelines import opt_iis_with

TOLERANCE = 1e-6
"""Between two runs' objectives: each optimum is proven to the solvers' tolerances (a path
may differ by a few nanometres, as in ``test_reference_optima.py``)."""


def _capped(monkeypatch: pytest.MonkeyPatch, nodes: int) -> None:
    """Every HiGHS program of the grounder stops after at most ``nodes`` nodes."""
    options = solve_module._options

    def capped(name: str, gap: float, limit: int | None) -> dict:
        out = options(name, gap, limit)
        if name == "highs":
            out["mip_max_nodes"] = min(limit or nodes, nodes)
        return out

    monkeypatch.setattr(solve_module, "_options", capped)


HIGHS_ONLY = opt_iis_with(decide=None)
"""opt-iis with every proof left to HiGHS: CP-SAT would decide the guesses the cap leaves
unsettled (``decide``, tested in ``test_packing.py``)."""


def _bounded_plan(problem, nodes: int):
    with pytest.MonkeyPatch.context() as monkeypatch:
        _capped(monkeypatch, nodes)
        return solve(problem, HIGHS_ONLY, timeout_s=300)


def _check(problem, nodes: int) -> bool | None:
    """The capped plan's bound against the optimum; whether the cap left it unproven. None
    when the capped solve grounded another skeleton, whose optimum is another: then only the
    plan's validity and its bound against its own objective are checked.

    HiGHS sizes one thread scheduler per process at its first run, and a one-thread
    scheduler settles more in one node: restarting it gives every test the scheduler of a
    fresh ``tamp solve``, whatever ran before it in this worker."""
    import highspy

    highspy.Highs.resetGlobalScheduler(True)
    optimum = solve(problem, "opt-iis", timeout_s=300).stats
    assert optimum.objective_optimal is True
    assert optimum.objective_bound == optimum.objective
    plan = _bounded_plan(problem, nodes)
    assert plan.status == "solved", plan.message
    assert validate(problem, plan) == []
    s = plan.stats
    assert s.objective_bound is not None and s.objective_bound <= s.objective + TOLERANCE
    if s.makespan != optimum.makespan:
        return None  # another skeleton: another optimum
    assert 0 < s.objective_bound <= optimum.objective + TOLERANCE
    assert optimum.objective <= s.objective + TOLERANCE
    return s.objective_optimal is False


def test_a_proof_cut_short_reports_a_bound_below_the_optimum() -> None:
    """One node per program leaves OP-7 seed 0 unproven. (Seed 8107's, which needed some 250
    nodes, is now proven at the root: its proof starts from the incumbent.)"""
    problem = op_problem(7, 0)
    assert _check(problem, nodes=1) is True
    plan = _bounded_plan(problem, nodes=1)
    assert plan.stats.objective_bound < plan.stats.objective


@settings(max_examples=5, deadline=None)
@given(size=st.integers(4, 6), seed=st.integers(0, 500), nodes=st.sampled_from([1, 3]))
def test_no_bound_exceeds_the_optimum(size: int, seed: int, nodes: int) -> None:
    """Every draw counted is one whose bound was compared with its optimum: a draw whose
    capped solve grounded another skeleton checks nothing, and hypothesis draws another."""
    unproven = _check(op_problem(size, seed), nodes)
    assume(unproven is not None)
    event("cut short" if unproven else "proven")
