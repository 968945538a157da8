"""The example pipeline files under examples/pipelines/ load, and solve a problem to a plan the
independent validator accepts (solve_and_validate asserts both)."""

from __future__ import annotations

from pathlib import Path

import pytest

from tamp_core.testing import solve_and_validate

PIPELINES = sorted((Path(__file__).parents[1] / "examples" / "pipelines").glob("*.yaml"))


def _gurobi_missing() -> bool:
    from tamp_grounder_opt.solve import make_solver

    try:
        make_solver("gurobi")
    except ValueError:
        return True
    return False


def _param(path: Path):
    """A pipeline on the optional Gurobi runs only where gurobipy and a licence are."""
    if "solver: gurobi" not in path.read_text():
        return path
    reason = "gurobipy or its licence is missing"
    return pytest.param(path, marks=pytest.mark.skipif(_gurobi_missing(), reason=reason))


def test_there_are_example_pipelines():
    assert PIPELINES


@pytest.mark.parametrize("path", [_param(p) for p in PIPELINES], ids=[p.stem for p in PIPELINES])
def test_an_example_pipeline_solves_op_4(path, tamp_problem):
    plan = solve_and_validate(tamp_problem("op", 4, seed=1), str(path))
    assert plan.pipeline == path.stem
