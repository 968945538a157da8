"""The TAMP loop end to end with the real planner, grounder and backend."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tamp_core.grounding import GroundingResult, GroundingStatus
from tamp_core.loop import PHASES, PhaseClock, solve
from tamp_core.pipeline import PipelineSpec, load_pipeline
from tamp_core.roles import Grounder
from tamp_core.testing import registry_of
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
    """Every OP-3 and OP-4 draw is solved (each takes under a second of the 60 s), and the
    plan passes the independent validator, with makespan >= 2X."""
    problem = op_problem(size, seed)
    plan = _solve(problem, registry, method, timeout=60.0)
    assert plan.status == "solved", plan.message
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


def test_phase_clock_pauses_the_outer_phase(monkeypatch):
    """On a fake clock: 1 s outside any phase, 2 s in grounding, 4 s in motion planning
    inside it (grounding paused), 8 s in grounding again, 16 s outside. Each phase is charged
    exactly its own time, and the time outside phases is nobody's."""
    import types

    import tamp_core.loop

    now = [0.0]
    monkeypatch.setattr(tamp_core.loop, "time", types.SimpleNamespace(monotonic=lambda: now[0]))

    def wait(seconds: float) -> None:
        now[0] += seconds

    clock = PhaseClock()
    wait(1)
    with clock.phase("grounding"):
        wait(2)
        with clock.phase("motion_planning"):
            wait(4)
        wait(8)
    wait(16)
    assert clock.spent == {**dict.fromkeys(PHASES, 0.0), "grounding": 10.0, "motion_planning": 4.0}
    assert clock.elapsed() == 31.0


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(3))
def test_op5_solved_by_smp2(registry, seed):
    """OP-5 with SMP2, seeds 0-2: a valid plan of at least 10 actions (each solve takes
    about a second of the 120 s)."""
    problem = op_problem(5, seed)
    plan = _solve(problem, registry, timeout=120.0)
    assert plan.status == "solved", plan.message
    assert validate(problem, plan) == []
    assert len(plan.actions) >= 10


_SOLVE_IN_ORDER = """
import json, sys
from tamp_core.families.op import OpFamily
from tamp_core.loop import solve
from tamp_core.pipeline import load_pipeline
from tamp_core.plugins import load_registry
registry = load_registry()
for size, seed in json.loads(sys.argv[1]):
    spec, label = load_pipeline("smp2")
    plan = solve(OpFamily().generate(size, seed), spec, registry, label, timeout_s=120)
print(json.dumps([a.model_dump() for a in plan.actions]))
"""


def _plan_after(order: list[tuple[int, int]]) -> list:
    import json
    import subprocess
    import sys

    out = subprocess.run(
        [sys.executable, "-c", _SOLVE_IN_ORDER, json.dumps(order)],
        capture_output=True,
        text=True,
        check=True,
    )
    return json.loads(out.stdout)


def test_a_plan_does_not_depend_on_earlier_solves_in_the_process():
    """Solving another problem first changes nothing (each planner has its own z3 context):
    the last plan of each fresh process is the same."""
    alone = _plan_after([(4, 123)])
    after_other = _plan_after([(5, 321), (4, 123)])
    assert alone == after_other


class _Refuser(Grounder):
    """Calls every skeleton infeasible: a false proof, unless it declares that it proves."""

    name = "refuser"

    def ground(self, skeleton, check, deadline):
        return GroundingResult(GroundingStatus.INFEASIBLE, reason="refused")


class _DeclaredRefuser(_Refuser):
    name = "declared-refuser"
    proves_infeasibility = True


@pytest.mark.parametrize(("grounder", "proven"), [(_Refuser, False), (_DeclaredRefuser, True)])
def test_only_a_grounder_that_declares_it_proves_makes_a_proof(grounder, proven):
    """OP-3 is solvable; a grounder that refuses every skeleton runs the planner out of them.
    The plan is proven infeasible only if the grounder declares that its ``infeasible`` is a
    proof (here falsely: the declaration is the author's promise, and the plan names who made
    it), and ``learnt`` names the grounder whose failures removed the skeletons."""
    registry = registry_of(grounder, "smt", "planar")
    spec = PipelineSpec.model_validate(
        {
            "task_planner": {"name": "smt", "options": {"max_horizon": 6}},
            "grounder": {"name": grounder.name},
            "feedback": "iis",
            "motion": {"name": "planar"},
        }
    )
    plan = solve(op_problem(3, 0), spec, registry, timeout_s=60.0)
    assert (plan.status, plan.infeasibility_proven) == ("infeasible", proven)
    assert [row.component for row in plan.learnt] == [f"grounder '{grounder.name}' (local)"]
    (row,) = plan.learnt
    assert row.constraints == plan.stats.constraints_added  # none: no conflicts named
    assert row.proofs == (row.constraints if proven else 0)
    if not proven:
        assert "prove nothing" in plan.message
