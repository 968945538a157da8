"""The TAMP loop end to end with the real planner, grounder and backend."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tamp_core.loop import PHASES, PhaseClock, solve
from tamp_core.pipeline import PipelineSpec, load_pipeline
from tamp_core.validate import validate
from tests.conftest import op_problem


def _solve(problem, registry, method="smp2", timeout=60.0, **changes):
    spec, label = load_pipeline(method)
    if changes:
        spec = PipelineSpec.model_validate({**spec.model_dump(), **changes})
    return solve(problem, spec, registry, label, timeout_s=timeout)


@settings(max_examples=12, deadline=None)
@given(size=st.integers(3, 4), seed=st.integers(0, 500), method=st.sampled_from(["smp1", "smp2"]))
def test_every_solved_plan_validates(registry, size, seed, method):
    """Whatever the loop calls solved passes the independent validator, with makespan >= 2X."""
    problem = op_problem(size, seed)
    plan = _solve(problem, registry, method, timeout=60.0)
    assert plan.status in ("solved", "timeout")
    if plan.status == "solved":
        assert validate(problem, plan) == []
        assert plan.stats.makespan == len(plan.actions) >= 2 * size
        spent = sum(getattr(plan.stats, f"{p}_s") for p in PHASES)
        assert spent <= plan.stats.total_s + 1e-3


def test_same_seed_same_plan(registry):
    """Sampling is seeded: two solves with one pipeline seed give the same plan."""
    problem = op_problem(3, 4)
    a, b = _solve(problem, registry), _solve(problem, registry)
    assert [x.model_dump() for x in a.actions] == [x.model_dump() for x in b.actions]


def test_timeout_is_a_result(registry):
    plan = _solve(op_problem(5, 0), registry, timeout=1e-4)
    assert plan.status == "timeout" and not plan.actions
    assert "timeout" in plan.message


def test_exhausted_horizon_is_infeasible(registry):
    """OP-3 needs 6 actions: with a horizon of 4 the loop proves there is no plan."""
    plan = _solve(
        op_problem(3, 0), registry, task_planner={"name": "smt", "options": {"max_horizon": 4}}
    )
    assert plan.status == "infeasible"
    assert "horizon 4" in plan.message
    assert plan.stats.skeletons >= 1 and plan.stats.constraints_added >= 1


def test_phase_clock_pauses_the_outer_phase():
    clock = PhaseClock()
    with clock.phase("grounding"), clock.phase("motion_planning"):
        pass
    assert clock.spent["grounding"] >= 0 and clock.spent["motion_planning"] >= 0
    assert sum(clock.spent.values()) <= clock.elapsed() + 1e-9


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(3))
def test_op5_solved_by_smp2_or_reported(registry, seed):
    """OP-5 with SMP2: either a valid 10+ action plan or an honest timeout."""
    problem = op_problem(5, seed)
    plan = _solve(problem, registry, timeout=120.0)
    assert plan.status in ("solved", "timeout")
    if plan.status == "solved":
        assert validate(problem, plan) == []
