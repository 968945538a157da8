"""A hard guess raced (option ``race_decide``): CP-SAT's decision and HiGHS's proof at once,
each in a forked child, the first proof winning.

Whichever side wins, the plan is the one the sequential search proves, proven too, and its
grounding (the winner's values, loaded into the program built again in the parent) replays.
Which side wins is forced by holding the other back: the held side still runs its real solver,
only later, and is stopped once the winner has its proof.
"""

from __future__ import annotations

import math
import time

import pyomo.environ as pyo
import pytest
import tamp_grounder_opt.search.confined as search_module
from tamp_grounder_opt.formulation.bounds import Bounds
from tamp_grounder_opt.grounder import AabbMipGrounder, OptOptions

from tamp_core.domains import ground
from tamp_core.loop import solve
from tamp_core.skeleton import Skeleton
from tamp_core.validate import validate
from tests.conftest import op_problem
from tests.plugins.grounders.optimization.pipelines import opt_iis_with

HELD_S = 3600.0
"""How long the losing side is held back: longer than any test, so only a proof ends it."""


def _every_guess_hard(monkeypatch: pytest.MonkeyPatch) -> None:
    """HiGHS is given no node for the guesses after the pairs, so every one of them is hard
    and goes to the race (as in test_packing.py's decisions)."""
    monkeypatch.setattr(search_module, "RUNG_NODES", 0)
    monkeypatch.setattr(search_module, "PROOF_TRY_NODES", 1)


def _held(monkeypatch: pytest.MonkeyPatch, method: str) -> None:
    real = getattr(search_module.ConfinedSearch, method)

    def later(self, *args):
        time.sleep(HELD_S)
        return real(self, *args)

    monkeypatch.setattr(search_module.ConfinedSearch, method, later)


@pytest.fixture(scope="module")
def reference():
    """OP-6 seed 0 solved by the sequential search (HiGHS's proofs only): the plan a race must
    match."""
    problem = op_problem(6, 0)
    plan = solve(problem, opt_iis_with(decide=None), timeout_s=300)
    assert plan.stats.objective_optimal
    return problem, plan


@pytest.mark.parametrize("winner", ["decision", "proof"])
def test_either_side_of_a_race_gives_the_proven_optimum(winner, reference, monkeypatch):
    problem, expected = reference
    races = []
    real = search_module.ConfinedSearch._race

    def counted(self, *args):
        out = real(self, *args)
        races.append(out[1].status)
        return out

    _every_guess_hard(monkeypatch)
    _held(monkeypatch, "_by_proof_solver" if winner == "decision" else "_decide")
    monkeypatch.setattr(search_module.ConfinedSearch, "_race", counted)
    plan = solve(problem, opt_iis_with(race_decide=True), timeout_s=300)
    assert races and all(status == "optimal" for status in races), races
    assert plan.status == "solved" and validate(problem, plan) == []
    assert plan.stats.objective_optimal is True
    assert plan.stats.makespan == expected.stats.makespan
    assert math.isclose(plan.stats.objective, expected.stats.objective, abs_tol=1e-6)


def test_a_race_with_neither_side_answering_keeps_the_incumbent(monkeypatch):
    """Both sides held past the deadline: the race stops them, and the grounding found before
    it stands, not proven, with the lower bound proven before the race."""
    problem = op_problem(6, 0)
    _every_guess_hard(monkeypatch)
    _held(monkeypatch, "_decide")
    _held(monkeypatch, "_by_proof_solver")
    monkeypatch.setattr(search_module, "RACE_GRACE_S", 0.0)
    plan = solve(problem, opt_iis_with(race_decide=True), timeout_s=12)
    assert plan.status == "solved" and validate(problem, plan) == []
    s = plan.stats
    assert s.objective_optimal is False
    assert s.objective_bound is not None and 0 < s.objective_bound <= s.objective


def test_a_racers_answer_loads_into_the_program_built_again():
    """A solved program's values, sent as a child sends them, fill the same program built
    again in the parent: every variable as solved, so the grounding read back is the same."""
    problem = op_problem(5, 1)
    plan = solve(problem, opt_iis_with(), timeout_s=120)
    assert plan.status == "solved", plan.message
    task = ground(problem)
    grounder = AabbMipGrounder(problem, task, OptOptions(solver="highs", objective="l1"), 0)
    grounder.needed = set()
    skeleton = Skeleton.from_actions(task, [a.name for a in plan.actions])
    builder = grounder.builder
    whole = builder.build(skeleton)
    bounds = Bounds(
        builder.hand_path(skeleton), builder.table_box(), "l1", grounder.free_space_of(skeleton)
    )
    boxes = bounds.implied(bounds.least_total() * 3 + 1)
    assert boxes is not None
    gm, outcome = grounder.solve_within(skeleton, boxes, [], time.monotonic() + 60)
    assert outcome.status == "optimal"
    search = search_module.ConfinedSearch(grounder, skeleton, whole, time.monotonic() + 60)
    search.lower = 0.25 * outcome.objective
    answer = search._portable((gm, outcome), (whole, outcome))
    assert answer is not None and answer[0] == boxes
    again = search_module.ConfinedSearch(grounder, skeleton, whole, time.monotonic() + 60)
    loaded, loaded_outcome = again._loaded(answer, (whole, outcome))
    assert loaded is not gm and loaded_outcome == outcome
    assert again.lower == pytest.approx(0.25 * outcome.objective, rel=1e-6)
    solved = {v.name: v.value for v in gm.model.component_data_objects(pyo.Var)}
    assert {v.name: v.value for v in loaded.model.component_data_objects(pyo.Var)} == solved
    assert pyo.value(sum(loaded.costs)) == pytest.approx(outcome.objective, abs=1e-9)
    # the found grounding's own model is not sent: the parent holds it
    assert search._portable((whole, outcome), (whole, outcome))[2] is None
