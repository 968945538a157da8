"""A grounding carried over to a wider program of its skeleton is a solution of that program,
and the solver starts from it."""

from __future__ import annotations

import time

import pyomo.environ as pyo
import pytest
from tamp_grounder_opt.backends.solve import run
from tamp_grounder_opt.formulation.bounds import Bounds
from tamp_grounder_opt.formulation.model import GroundingModel
from tamp_grounder_opt.search.warmstart import carry_over

from tests.plugins.grounders.optimization.test_bounds import _final
from tests.plugins.grounders.optimization.test_relax import _grounder

FAR = 1e9
TOLERANCE = 1e-6
"""How far a row may miss at the carried values: the found program's solver tolerance."""


def _found_within_a_guess(size: int, seed: int):
    """The grounder, the final skeleton, and the cheapest grounding within the boxes of the
    first guessed cost that has one (so the program over the whole table is wider)."""
    problem, _, skeleton = _final(size, seed)
    g = _grounder(problem)
    whole = g.builder.build(skeleton)
    path = g.builder.hand_path(skeleton)
    bounds = Bounds(path, g.builder.table_box(), "l1", g.free_space_of(skeleton, whole.turns()))
    least = bounds.least_total()
    for factor in (1.05, 1.1, 1.2, 1.4, 1.7, 2.0, 3.0, 5.0):
        boxes = bounds.implied(least * factor + 1e-3)
        if boxes is None:
            continue
        found, outcome = g.solve_within(skeleton, boxes, [], time.monotonic() + FAR)
        if outcome.status == "optimal" and not found.violated():
            return g, skeleton, found, outcome.objective
    raise AssertionError("no guess up to 5x the least cost has a grounding")


def _misses(gm: GroundingModel) -> list[str]:
    out = []
    for con in gm.model.component_data_objects(pyo.Constraint, active=True):
        body = pyo.value(con.body)
        if con.lower is not None and body < pyo.value(con.lower) - TOLERANCE:
            out.append(con.name)
        if con.upper is not None and body > pyo.value(con.upper) + TOLERANCE:
            out.append(con.name)
    return out


@pytest.mark.slow
@pytest.mark.parametrize("size,seed", [(5, 0), (6, 1), (7, 2)])
def test_a_grounding_carried_to_the_whole_table_satisfies_every_row_at_the_same_cost(size, seed):
    g, skeleton, found, cost = _found_within_a_guess(size, seed)
    wide = g.builder.build(skeleton)
    assert len(wide.groups) > len(found.groups)  # more pairs: binaries of its own to derive
    carry_over(found, wide)
    assert _misses(wide) == []
    assert pyo.value(wide.model.objective) == pytest.approx(cost, abs=TOLERANCE)


@pytest.mark.slow
def test_the_solver_starts_from_the_carried_grounding():
    """One branch-and-bound node of the program over the whole table, from the start: HiGHS
    reports a solution no dearer than the start's."""
    g, skeleton, found, cost = _found_within_a_guess(7, 2)
    wide = g.builder.build(skeleton)
    carry_over(found, wide)
    solver = g.solver_for(wide, "highs")
    outcome = run(solver, "highs", wide.model, 60, nodes=1, start=True)
    assert outcome.status in ("feasible", "optimal")
    assert outcome.objective <= cost + TOLERANCE
