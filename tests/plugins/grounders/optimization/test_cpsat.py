"""``solver: cpsat``: the same optima and conflicts as HiGHS, and honest off the lattice."""

from __future__ import annotations

import logging
import time

import pytest
from tamp_grounder_opt.grounder import AabbMipGrounder, CircleMiqcpGrounder, OptOptions

from tamp_core.domains import ground
from tamp_core.grounding import GroundingStatus
from tamp_core.loop import solve
from tamp_core.pipeline import load_pipeline
from tamp_core.plugins import load_registry
from tamp_core.roles import OptionError
from tamp_core.skeleton import Skeleton
from tamp_core.validate import validate
from tests.conftest import op_problem
from tests.plugins.grounders.optimization.pipelines import opt_iis_with
from tests.plugins.grounders.optimization.test_grounder import TOY_PLAN, cramped, toy

FAR = 1e9


def _ground(problem, names, **options):
    g = AabbMipGrounder(problem, ground(problem), OptOptions(objective="l1", **options), 0)
    return g.ground(Skeleton.from_actions(g.task, names), None, time.monotonic() + FAR)


def _final_skeleton(problem) -> tuple[list[str], float]:
    """The actions and objective of opt-iis's plan (HiGHS)."""
    spec, label = load_pipeline("opt-iis")
    plan = solve(problem, spec, load_registry(), label, timeout_s=300)
    assert plan.status == "solved" and plan.stats.objective_optimal, plan.message
    return [a.name for a in plan.actions], plan.stats.objective


@pytest.mark.parametrize(
    "size, seed",
    [(3, 0), (4, 1), (5, 2), pytest.param(6, 3, marks=pytest.mark.slow), (7, 8107)],
)
def test_cpsat_proves_highs_optimum_on_final_skeletons(size, seed):
    """On the lattice of 1e-5 m, the final programs of OP-3 ... OP-7 are exact (their data are
    on it): CP-SAT proves the optimum HiGHS proves, to 1e-6."""
    problem = op_problem(size, seed)
    names, objective = _final_skeleton(problem)
    result = _ground(problem, names, solver="cpsat")
    assert result.status == GroundingStatus.GROUNDED, result.reason
    assert result.grounding.optimal and result.reason == ""
    assert result.grounding.objective == pytest.approx(objective, abs=1e-6)


def test_a_cpsat_grounding_is_not_polished(caplog):
    """A CP-SAT solution is a lattice point, exact already: it gets no polish solve (which
    CP-SAT could only call optimal on the lattice), and keeps its proven optimum; a HiGHS
    grounding of the same skeleton is polished."""
    problem = op_problem(3, 0)
    names, objective = _final_skeleton(problem)
    polishes = {}
    for solver in ("cpsat", "highs"):
        caplog.clear()
        with caplog.at_level(logging.DEBUG, logger="tamp.grounder.opt"):
            result = _ground(problem, names, solver=solver)
        assert result.grounding.optimal and result.reason == ""
        assert result.grounding.objective == pytest.approx(objective, abs=1e-6)
        polishes[solver] = [m for m in caplog.messages if m.startswith("polish program")]
    assert polishes["cpsat"] == []
    assert len(polishes["highs"]) == 1 and "optimal" in polishes["highs"][0]


def test_opt_iis_on_cpsat_solves_and_validates():
    problem = op_problem(4, 1)
    spec = opt_iis_with(solver="cpsat", workers=1)
    plan = solve(problem, spec, load_registry(), "cpsat", timeout_s=120)
    assert plan.status == "solved" and validate(problem, plan) == []
    assert plan.stats.objective_optimal is True and plan.message == ""
    _, objective = _final_skeleton(problem)
    assert plan.stats.objective == pytest.approx(objective, abs=1e-6)


@pytest.mark.parametrize("iis", ["deletion", "quickxplain"])
def test_cpsat_finds_the_iis_highs_finds(iis):
    a = _ground(cramped(), TOY_PLAN, solver="highs", iis=iis)
    b = _ground(cramped(), TOY_PLAN, solver="cpsat", iis=iis)
    assert a.status == b.status == GroundingStatus.INFEASIBLE
    assert set(a.conflicts) == set(b.conflicts) and len(b.conflicts) == 3


def test_off_the_lattice_a_grounding_is_optimal_on_the_lattice_only():
    """A lattice of 3e-5 m: the margin (1e-5 m) and the sizes are off it. The grounding is
    valid (the grounder replays it), not called optimal, and says so."""
    ours = _ground(toy(), TOY_PLAN, solver="cpsat", lattice_m=3e-5)
    highs = _ground(toy(), TOY_PLAN, solver="highs")
    assert ours.status == GroundingStatus.GROUNDED
    assert not ours.grounding.optimal
    assert "optimal on the 3e-05 m lattice only" in ours.reason
    assert ours.grounding.objective >= highs.grounding.objective - 1e-9


def test_off_the_lattice_infeasible_proves_nothing():
    result = _ground(cramped(), TOY_PLAN, solver="cpsat", lattice_m=3e-5)
    assert result.status == GroundingStatus.ERROR
    assert "infeasible on the 3e-05 m lattice, which proves nothing" in result.reason


def test_cpsat_takes_linear_boxes_only():
    with pytest.raises(ValueError, match="CP-SAT cannot solve"):
        OptOptions(solver="cpsat", objective="squared")
    problem = op_problem(3, 0)
    with pytest.raises(OptionError, match="needs scip"):
        CircleMiqcpGrounder(problem, ground(problem), OptOptions(solver="cpsat", objective="l1"), 0)
