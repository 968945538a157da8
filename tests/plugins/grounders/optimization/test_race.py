"""Two SCIP settings raced on a circle program (backends/race.py, option ``race``): the same
proof as one solve, whichever side answers; the child's proof ends the parent's search and
its values are the ones loaded; a loser is stopped and collected; and a child killed while
it held Pyomo's capture lock no longer blocks the next solve."""

from __future__ import annotations

import dataclasses
import threading
import time

import numpy as np
import pyomo.environ as pyo
import pytest
from hypothesis import given, settings
from pyomo.common import dependencies
from tamp_grounder_opt.backends import race
from tamp_grounder_opt.backends.outer import read
from tamp_grounder_opt.backends.solve import make_solver, run
from tamp_grounder_opt.grounder import CircleMiqcpGrounder, OptOptions

from tamp_core.domains import ground
from tamp_core.families.op import OpFamily
from tamp_core.grounding import GroundingStatus
from tamp_core.skeleton import Skeleton
from tamp_core.supervise import Forked
from tests.plugins.grounders.optimization.test_outer import SKELETONS, _program, programs
from tests.test_supervise import children

BRANCHING = (
    [((0.0, 0.3), (0.0, 0.3), 0.02), ((0.0, 0.3), (0.0, 0.3), 0.02)],
    [(0, (0.1, 0.1, 0.06)), (1, (0.15, 0.12, 0.07)), (0, (0.2, 0.05, 0.05))],
    [(0, 1, 0.07)],
    [(0.12, 0.1), (0.14, 0.13)],
    True,
    None,
)
"""Two points with quarter turns, each start inside a fixed disc and the two close: a
program SCIP branches on (its root has LPs, so the watcher is asked)."""


def _solve_for(solver, model, child_reason="alternative", parent_wait=0.0, child_wait=0.0):
    """A ``solve(options)`` for :func:`race.raced` over ``run``: the child's outcome says it
    came from the child; either side may wait first (in Python, before SCIP starts)."""

    def solve(extra):
        time.sleep(child_wait if extra else parent_wait)
        outcome = run(solver, "scip", model, 120)
        return dataclasses.replace(outcome, reason=child_reason) if extra else outcome

    return solve


def _feasible(model) -> bool:
    program = read(model)
    return bool(program.feasible(np.array([float(v.value) for v in program.vars])))


@settings(max_examples=8, deadline=None, derandomize=True)
@given(programs())
def test_a_race_proves_what_one_solve_proves(args):
    before = children()
    alone = run(make_solver("scip"), "scip", _program(*args), 120)
    model = _program(*args)
    raced = run(make_solver("scip"), "scip", model, 120, race=True)
    assert alone.status in race.PROOFS
    assert raced.status == alone.status
    if alone.status == "optimal":
        assert raced.objective == pytest.approx(alone.objective, abs=1e-6)
        assert _feasible(model)
        assert pyo.value(model.objective) == pytest.approx(raced.objective, abs=1e-6)
    assert children() <= before


def test_the_childs_proof_ends_the_parents_search_and_its_values_are_loaded():
    before = children()
    alone = run(make_solver("scip"), "scip", _program(*BRANCHING), 120)
    model, solver = _program(*BRANCHING), make_solver("scip")
    # the parent starts SCIP only once the child has long answered: its first LP ends it
    outcome = race.raced(_solve_for(solver, model, parent_wait=2.0), solver, model)
    assert outcome.reason == "alternative"
    assert outcome.status == alone.status == "optimal"
    assert outcome.objective == pytest.approx(alone.objective, abs=1e-6)
    assert _feasible(model)
    assert pyo.value(model.objective) == pytest.approx(outcome.objective, abs=1e-6)
    assert children() <= before
    # the interrupted parent's model solves again, as the next program will
    assert run(solver, "scip", model, 120, race=True).status == "optimal"


def test_a_parent_that_proves_first_stops_the_child():
    before = children()
    model, solver = _program(*BRANCHING), make_solver("scip")
    outcome = race.raced(_solve_for(solver, model, child_wait=3600.0), solver, model)
    assert outcome.status == "optimal" and outcome.reason == ""
    assert children() <= before


def test_a_child_without_a_proof_leaves_the_parents_outcome():
    model, solver = _program(*BRANCHING), make_solver("scip")

    def solve(extra):
        if extra:
            return dataclasses.replace(run(solver, "scip", model, 120), status="timeout")
        time.sleep(2.0)  # the child has ended, without a proof, before SCIP starts here
        return run(solver, "scip", model, 120)

    outcome = race.raced(solve, solver, model)
    assert outcome.status == "optimal" and outcome.reason == ""


def test_a_child_solves_though_another_process_holds_pyomos_capture_lock():
    """The lock a killed loser left taken: Pyomo's capture lock is a semaphore shared across
    fork once multiprocessing is imported, so a child that died holding it blocked every
    later solve (200 s, then "Deadlock starting capture_output"). Every forked child now
    has its own (``solve.own_capture_lock``, registered at fork), a supervised one too. The
    grounder's own process drops Pyomo's semaphore at import, so the shared one here is
    Pyomo's kind, put back as another library that set it would."""
    import multiprocessing

    mine = dependencies.capture_output_lock
    assert isinstance(mine, type(threading.Lock()))  # dropped at import (own_capture_lock)
    shared = multiprocessing.Lock()
    dependencies.capture_output_lock = shared
    assert shared.acquire(timeout=10)
    try:

        def work():
            return run(make_solver("scip"), "scip", _program(*BRANCHING), 60).status

        child = Forked(work)
        deadline = time.monotonic() + 60
        while not child.ready() and time.monotonic() < deadline:
            time.sleep(0.05)
        assert child.ready(), "the child waited for the lock another process held"
        assert child.answer() == "optimal"
        assert dependencies.capture_output_lock is shared  # the parent's is untouched
    finally:
        shared.release()
        dependencies.capture_output_lock = mine


def test_the_circle_grounder_racing_finds_the_optimum_of_one_solve():
    problem = OpFamily().generate(3, 0, "circle")
    names = [*SKELETONS[0], "pick(target)", "place(target)"]
    results = {}
    for raced in (False, True):
        options = OptOptions(solver="scip", objective="squared", lazy=True, race=raced)
        g = CircleMiqcpGrounder(problem, ground(problem), options, 0)
        assert g._races("scip") == (raced and race.available_cores() >= 2)
        skeleton = Skeleton.from_actions(g.task, names)
        results[raced] = g.ground(skeleton, None, time.monotonic() + 1e9)
    one, two = results[False], results[True]
    assert one.status == two.status == GroundingStatus.GROUNDED
    assert one.grounding.optimal and two.grounding.optimal
    assert two.grounding.objective == pytest.approx(one.grounding.objective, abs=1e-6)
