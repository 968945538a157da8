"""Every solver of the opt grounder: silent on stdout and stderr, and Gurobi (optional) agreeing
with HiGHS."""

from __future__ import annotations

import time

import pyomo.environ as pyo
import pytest
from tamp_grounder_opt.backends.solve import make_solver, run
from tamp_grounder_opt.grounder import AabbMipGrounder, OptOptions

from tamp_core.domains import ground
from tamp_core.grounding import GroundingStatus
from tamp_core.skeleton import Skeleton
from tests.conftest import op_problem
from tests.plugins.grounders.optimization.test_grounder import TOY_PLAN, cramped, toy

FAR = 1e9


def _gurobi_licence() -> str | None:
    """'FullLicense' or 'LimitedLicense' when gurobipy and a licence are here, else None."""
    try:
        solver = make_solver("gurobi")
    except ValueError:
        return None
    return solver.available().name


GUROBI = _gurobi_licence()
needs_gurobi = pytest.mark.skipif(GUROBI is None, reason="gurobipy or its licence is missing")
SOLVERS = ["highs", "scip", "cpsat", pytest.param("gurobi", marks=needs_gurobi)]


def _ground(problem, names, **options):
    g = AabbMipGrounder(problem, ground(problem), OptOptions(objective="l1", **options), 0)
    return g.ground(Skeleton.from_actions(g.task, names), None, time.monotonic() + FAR)


@pytest.mark.filterwarnings("error")
@pytest.mark.parametrize("solver", SOLVERS)
def test_solvers_print_nothing(solver, capfd):
    """A grounding and an IIS search (whose checks deactivate the objective, where HiGHS used
    to print "Hessian has dimension ... but no nonzeros") write nothing on the process's
    stdout or stderr, and warn of nothing (a warning is printed on stderr): solver output is
    not the user's."""
    capfd.readouterr()
    assert _ground(toy(), TOY_PLAN, solver=solver).status == GroundingStatus.GROUNDED
    result = _ground(cramped(), TOY_PLAN, solver=solver)
    assert result.status == GroundingStatus.INFEASIBLE and result.conflicts
    out, err = capfd.readouterr()
    assert out == "" and err == ""


def test_tamp_solve_prints_only_its_summary(tmp_path, capfd):
    from tamp_core.cli import main

    problem = tmp_path / "op.yaml"
    assert main(["generate", "op", "--size", "4", "--seed", "1", "-o", str(problem)]) == 0
    capfd.readouterr()
    assert main(["solve", str(problem), "--pipeline", "opt-iis", "--out", str(tmp_path)]) == 0
    out, err = capfd.readouterr()
    assert out.splitlines()[0] == "op-4-seed1 with opt-iis: solved" and "Hessian" not in out
    # the status, makespan, times, the set-up the timeout counts, skeletons, the plan's path
    assert len(out.splitlines()) == 6 and err == ""
    assert "the timeout counts set-up" in out.splitlines()[3]


def test_a_missing_gurobi_is_one_clear_line():
    """In a process where gurobipy cannot be imported (as in CI, which never installs it), a
    pipeline asking for gurobi ends with status error naming what to install."""
    import subprocess
    import sys

    script = """
import sys
class NoGurobi:  # any import of gurobipy fails, as when it is not installed
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] == "gurobipy":
            raise ImportError("No module named 'gurobipy'")
sys.meta_path.insert(0, NoGurobi())
from tamp_core.families.op import OpFamily
from tamp_core.loop import solve
from tamp_core.pipeline import PipelineSpec
from tamp_core.plugins import load_registry
spec = PipelineSpec.model_validate({"task_planner": {"name": "smt"}, "grounder": {"name": "opt",
    "options": {"solver": "gurobi"}}, "feedback": "iis", "motion": {"name": "planar"}})
plan = solve(OpFamily().generate(3, 0), spec, load_registry(), "gurobi", timeout_s=60)
print(plan.status, "|", plan.message)
"""
    out = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=300, check=True
    )
    status, message = out.stdout.strip().splitlines()[-1].split(" | ", 1)
    assert status == "error" and "'gurobi' is not available" in message
    assert "pip install 'tamp-grounder-opt[gurobi]'" in message


@needs_gurobi
@pytest.mark.parametrize("size, seed", [(3, 0), (4, 1), (5, 2)])
def test_gurobi_finds_highs_optimum(size, seed):
    from tests.plugins.grounders.optimization.test_cpsat import _final_skeleton

    problem = op_problem(size, seed)
    names, objective = _final_skeleton(problem)
    result = _ground(problem, names, solver="gurobi")
    assert result.status == GroundingStatus.GROUNDED and result.grounding.optimal
    assert result.grounding.objective == pytest.approx(objective, abs=1e-6)


@needs_gurobi
def test_gurobi_finds_the_iis_highs_finds():
    a = _ground(cramped(), TOY_PLAN, solver="highs")
    b = _ground(cramped(), TOY_PLAN, solver="gurobi")
    assert set(a.conflicts) == set(b.conflicts) and len(b.conflicts) == 3


@needs_gurobi
def test_gurobi_stays_quiet_through_a_whole_solve(capfd, caplog):
    """Solvers made and dropped unused (as the grounder's check that Gurobi is there) once
    drove Pyomo's count of Gurobi clients below zero: the solvers' ends then warned on stdout
    ("Call to GurobiDirectBase.release_license() with -3 remaining environment clients"),
    and the shared environment was closed under the models still open. (Under pytest the
    warning is a log record, which pytest keeps from stdout.)"""
    import gc
    import logging

    from tamp_core.loop import solve
    from tamp_core.pipeline import PipelineSpec

    spec = PipelineSpec.model_validate(
        {
            "task_planner": {"name": "smt"},
            "grounder": {"name": "opt", "options": {"solver": "gurobi"}},
            "feedback": "iis",
            "motion": {"name": "planar"},
        }
    )
    capfd.readouterr()
    plan = solve(op_problem(5, 0), spec, timeout_s=300)
    gc.collect()
    out, err = capfd.readouterr()
    assert plan.status == "solved" and plan.stats.objective_optimal
    assert out == "" and err == ""
    assert [r.getMessage() for r in caplog.records if r.levelno >= logging.WARNING] == []


@needs_gurobi
def test_the_size_limited_licence_is_a_reported_error():
    if GUROBI != "LimitedLicense":
        pytest.skip("a full Gurobi licence")
    m = pyo.ConcreteModel()
    m.x = pyo.Var(range(2001), bounds=(0, 1))
    m.c = pyo.Constraint(expr=sum(m.x.values()) >= 3)
    m.objective = pyo.Objective(expr=sum(m.x.values()))
    out = run(make_solver("gurobi"), "gurobi", m, 30)
    assert out.status == "error"
    assert "size-limited licence refuses this program (2001 variables, 1 rows" in out.reason


@pytest.mark.parametrize("proof_solver", ["scip", "cpsat"])
def test_a_proof_solver_proves_the_same_optimum(proof_solver):
    """The last program of a skeleton (the proof after the pairs' relaxations) may go to another
    solver: the optimum is the one HiGHS alone proves, and it is still proven (CP-SAT's lattice
    is exact on these data, so its proof is one of the continuous program)."""
    from tests.plugins.grounders.optimization.test_cpsat import _final_skeleton

    problem = op_problem(5, 2)
    names, objective = _final_skeleton(problem)
    result = _ground(problem, names, proof_solver=proof_solver)
    assert result.status == GroundingStatus.GROUNDED and result.grounding.optimal
    assert result.grounding.objective == pytest.approx(objective, abs=1e-6)


def test_a_proof_solver_without_quadratic_objectives_is_a_configuration_error():
    with pytest.raises(ValueError, match="CP-SAT cannot solve"):
        OptOptions(solver="scip", proof_solver="cpsat", objective="squared")


def test_highs_searches_as_the_grounder_sets_it():
    """Every setting of HIGHS_SEARCH is an option of this HiGHS and reaches the solver: a
    renamed option would otherwise leave HiGHS's own search running, unnoticed (HiGHS only
    logs an unknown name)."""
    import highspy
    from tamp_grounder_opt.backends.highs import HIGHS_SEARCH, quiet_highs

    h = quiet_highs()
    for name, value in HIGHS_SEARCH.items():
        assert h.setOptionValue(name, value) == highspy.HighsStatus.kOk, name
    m = pyo.ConcreteModel()
    m.x = pyo.Var(domain=pyo.Binary)
    m.y = pyo.Var(domain=pyo.Binary)
    m.c = pyo.Constraint(expr=m.x + m.y >= 1)
    m.objective = pyo.Objective(expr=m.x + 2 * m.y)
    solver = make_solver("highs")
    assert run(solver, "highs", m, 60).objective == pytest.approx(1.0)
    for name, value in HIGHS_SEARCH.items():
        assert solver._solver_model.getOptionValue(name) == (highspy.HighsStatus.kOk, value)
