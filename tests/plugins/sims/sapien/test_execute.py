"""Physics execution of plans: a correct plan passes, a tampered one fails; the CLI flags."""

from __future__ import annotations

import pytest
from tamp_sim_sapien.backend import SapienOmplBackend

from tamp_core.cli import main
from tamp_core.loop import solve
from tamp_core.model import save_problem
from tamp_core.pipeline import load_pipeline
from tamp_core.plan import save_plan
from tests.conftest import op_problem

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def solved(registry):
    problem = op_problem(3, 0)
    spec, label = load_pipeline("opt-iis-sapien")
    plan = solve(problem, spec, registry, label, timeout_s=120)
    assert plan.status == "solved", plan.message
    return problem, plan


def execute(problem, plan):
    return SapienOmplBackend.execute(problem, SapienOmplBackend.Options(), plan)


def test_a_correct_plan_passes_in_physics(solved):
    problem, plan = solved
    report = execute(problem, plan)
    assert report.ok, report.details
    assert len(report.details) == len(problem.objects)
    assert all(line.endswith(" ok") for line in report.details)


def test_a_tampered_plan_fails_and_names_the_object(solved):
    problem, plan = solved
    tampered = plan.model_copy(deep=True)
    last = tampered.actions[-1]
    for q in last.trajectory[-12:]:  # the final descent, turned 3 degrees at the shoulder
        q[0] += 0.05
    report = execute(problem, tampered)
    assert not report.ok
    assert "FAILED for target" in report.summary
    assert any(line.startswith("target") and line.endswith("FAIL") for line in report.details)


def test_cli_validate_physics_and_a_backend_without_physics(solved, tmp_path, capsys):
    problem, plan = solved
    save_problem(problem, tmp_path / "p.yaml")
    save_plan(plan, tmp_path / "plan.json")
    assert (
        main(["validate", str(tmp_path / "p.yaml"), str(tmp_path / "plan.json"), "--physics"]) == 0
    )
    assert "physics execution passed" in capsys.readouterr().out
    args = ["validate", str(tmp_path / "p.yaml"), str(tmp_path / "plan.json"), "--physics"]
    assert main([*args, "--pipeline", "opt-iis"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "'planar' has no physics" in err
