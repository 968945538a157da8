"""The example pipeline files under examples/pipelines/ load, and solve a problem to a plan the
independent validator accepts (solve_and_validate asserts both)."""

from __future__ import annotations

from pathlib import Path

import pytest

from tamp_core.testing import solve_and_validate
from tests.plugins.grounders.optimization.test_solvers import needs_gurobi

PIPELINES = sorted((Path(__file__).parents[1] / "examples" / "pipelines").glob("*.yaml"))


def _param(path: Path):
    """A pipeline on the optional Gurobi runs only where gurobipy and a licence are."""
    if "solver: gurobi" not in path.read_text():
        return path
    return pytest.param(path, marks=needs_gurobi)


def test_there_are_example_pipelines():
    assert PIPELINES


@pytest.mark.parametrize("path", [_param(p) for p in PIPELINES], ids=[p.stem for p in PIPELINES])
def test_an_example_pipeline_solves_op_4(path, tamp_problem):
    plan = solve_and_validate(tamp_problem("op", 4, seed=1), str(path))
    assert plan.pipeline == path.stem
