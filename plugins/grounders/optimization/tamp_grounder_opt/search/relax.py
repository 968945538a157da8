"""Relaxations of a grounding program over a few buffer placements at a time.

Every group of the program involves a set of buffer placements: those whose variables it
mentions (none: the group decides binaries and fixed poses only). The *relaxation over S*, for a
set ``S`` of buffers, keeps only the groups over buffers in ``S`` and counts only the moves whose
ends ``S`` decides. Dropping constraints and nonnegative cost terms relaxes the program, so:

- if the relaxation over ``S`` is infeasible, so is the program, and an IIS lies among its
  groups: a skeleton whose conflict involves no buffer, or one or two of them, is refuted by a
  program of a few dozen binaries instead of the whole one;
- its optimum ``R(S)`` is a lower bound on what the moves it counts cost in any grounding, a
  valid inequality (a :class:`Cut`) that the full program may carry.

What makes a grounding program hard is the buffers crowding each other near the hand's path:
each alone has a cheap place, but not all of them at once. The relaxations over single buffers,
and over the pairs whose cheapest single places clash, see that crowding pair by pair. On the
final OP-10 program (seed 8110) the program's LP relaxation bounds the optimum 1.2414 at 1.058,
the single buffers' relaxations at 1.178, and with the pairs' cuts the bound is 1.237: 95 % of
the gap is closed before any branching (docs/design-notes.md).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass

import numpy as np
import pyomo.environ as pyo
from pyomo.core.expr.visitor import identify_variables

from tamp_grounder_opt.backends import Outcome, least_cover, mark_valid, solve_rows
from tamp_grounder_opt.formulation.model import GroundingModel, Group

Solve = Callable[[GroundingModel], Outcome]
"""Solves the model as its groups and weights are set (the grounder's solver and deadline)."""

SAFETY = 1e-9
"""Taken off every bound: a solver's optimum may exceed the true one by its tolerances."""


@dataclass(frozen=True)
class Cut:
    """In every grounding, the moves ``moves`` (indices into the model's moves) cost at least
    ``bound``: the optimum of the relaxation over ``buffers``."""

    buffers: frozenset[int]
    moves: tuple[int, ...]
    bound: float


@dataclass(frozen=True)
class Screening:
    """What the relaxations found: an infeasible one's groups (an IIS lies among them), or
    the cuts of all of them; or the outcome that stopped them (a timeout, an error)."""

    cuts: tuple[Cut, ...] = ()
    infeasible: tuple[Group, ...] | None = None
    stopped: Outcome | None = None


NO_BUFFER: frozenset[int] = frozenset()


def buffers_of(gm: GroundingModel) -> list[int]:
    """Every buffer placement of the program."""
    return sorted(
        {k for bs in gm.buffers.values() for k in bs} | {k for m in gm.moves for k in m.buffers}
    )


def screen(gm: GroundingModel, solve: Solve, sets: Sequence[frozenset[int]]) -> Screening:
    """Solve the relaxations over ``sets`` in turn; stop at the first infeasible one.

    The model is left with every group active and every weight 1.
    """
    cuts: list[Cut] = []
    try:
        for s in sets:
            found = _solve_relaxation(gm, solve, s, cuts)
            if found is not None:
                return found
    finally:
        _relax(gm, None)
    return Screening(cuts=tuple(cuts))


def coupled(gm: GroundingModel) -> list[frozenset[int]]:
    """No buffer, each buffer, and each pair that a group or a move joins: the relaxations
    whose cuts :func:`cuts_of` computes (a pair that nothing joins adds nothing)."""
    pairs = {bs for bs in gm.buffers.values() if len(bs) == 2}
    pairs |= {m.buffers for m in gm.moves if len(m.buffers) == 2}
    singles = [frozenset([k]) for k in buffers_of(gm)]
    return [NO_BUFFER, *singles, *sorted(pairs, key=sorted)]


def cuts_of(gm: GroundingModel, solve: Solve, deadline: float) -> Screening:
    """The cuts of the relaxations of :func:`coupled` (or the first infeasible one).

    A linear program is compiled once into arrays and each relaxation, a subset of its rows,
    goes to HiGHS directly: switching groups through the persistent interface costs more
    than solving these small programs. Other programs switch groups on the Pyomo model.
    """
    try:
        arrays = Rows(gm)
    except ValueError:  # not linear: the circle model's quadratic rows
        return screen(gm, solve, coupled(gm))
    cuts: list[Cut] = []
    for s in coupled(gm):
        moves = tuple(i for i, m in enumerate(gm.moves) if m.buffers <= s)
        outcome = arrays.solve(s, moves, deadline)
        if outcome.status == "infeasible":
            return Screening(infeasible=tuple(g for g in gm.groups if gm.buffers[g] <= s))
        if outcome.status != "optimal":
            return Screening(stopped=outcome)
        if moves:
            bound = outcome.objective - SAFETY * (1 + abs(outcome.objective))
            cuts.append(Cut(s, moves, max(0.0, bound)))
    return Screening(cuts=tuple(cuts))


class Rows:
    """A linear grounding program as arrays, each row tagged with the buffers of its group,
    so that the relaxation over any set of buffers is a choice of rows."""

    def __init__(self, gm: GroundingModel) -> None:
        from pyomo.repn.plugins.standard_form import (
            LinearStandardFormCompiler,
            StandardFormFormat,
        )

        _relax(gm, None)
        info = LinearStandardFormCompiler().write(
            gm.model, format=StandardFormFormat.MIXED_STANDARD_FORM
        )
        self.A = info.A.tocsr()
        self.rhs = np.asarray(info.rhs, dtype=float)
        self.sense = np.array([int(kind) for _, kind in info.rows])  # -1 >=, 0 ==, 1 <=
        owner = {id(block): group for group, block in gm.groups.items()}
        self.buffers = [
            gm.buffers[owner[id(con.parent_block())]]
            if id(con.parent_block()) in owner
            else NO_BUFFER
            for con, _ in info.rows
        ]
        columns = list(info.columns)
        self.lower = np.array([-np.inf if v.lb is None else v.lb for v in columns])
        self.upper = np.array([np.inf if v.ub is None else v.ub for v in columns])
        self.integer = np.array([v.is_integer() for v in columns], dtype=np.int32)
        index = {id(v): j for j, v in enumerate(columns)}
        self.cost_columns = [
            [index[id(v)] for v in identify_variables(cost) if id(v) in index] for cost in gm.costs
        ]

    def solve(self, s: frozenset[int], moves: tuple[int, ...], deadline: float) -> Outcome:
        """The relaxation over ``s`` counting ``moves``, solved to gap 0 by HiGHS."""
        keep = np.array([b <= s for b in self.buffers], dtype=bool)
        rhs, sense = self.rhs[keep], self.sense[keep]
        cost = np.zeros(self.A.shape[1])
        for i in moves:
            cost[self.cost_columns[i]] = 1.0
        lower = np.where(sense <= 0, rhs, -np.inf)
        upper = np.where(sense >= 0, rhs, np.inf)
        return solve_rows(
            self.A[keep], lower, upper, self.lower, self.upper, self.integer, cost, deadline
        )


def _solve_relaxation(gm, solve: Solve, s: frozenset[int], cuts: list[Cut]) -> Screening | None:
    moves = _relax(gm, s)
    outcome = solve(gm)
    if outcome.status == "infeasible":
        return Screening(infeasible=tuple(g for g in gm.groups if gm.buffers[g] <= s))
    if outcome.status == "feasible":
        return None  # feasible, its optimum not proven (e.g. on a lattice only): no cut
    if outcome.status != "optimal":
        return Screening(stopped=outcome)
    if moves:
        bound = outcome.objective - SAFETY * (1 + abs(outcome.objective))
        cuts.append(Cut(s, moves, max(0.0, bound)))
    return None


def _relax(gm: GroundingModel, s: frozenset[int] | None) -> tuple[int, ...]:
    """Set ``gm`` to the relaxation over ``s`` (None: the whole program); the moves counted."""
    for group, block in gm.groups.items():
        block.activate() if s is None or gm.buffers[group] <= s else block.deactivate()
    counted = tuple(i for i, m in enumerate(gm.moves) if s is None or m.buffers <= s)
    on = set(counted)
    for i in range(len(gm.moves)):
        gm.model.weight[i] = 1.0 if i in on else 0.0
    return counted


def lower_bound(n_moves: int, cuts: Iterable[Cut]) -> float:
    """The least total cost of the moves that the cuts allow: an LP over one cost per move."""
    cuts = list(cuts)
    if not cuts:
        return 0.0
    value = least_cover(n_moves, [(c.moves, c.bound) for c in cuts])
    return max(0.0, value - SAFETY * (1 + abs(value)))


def add_cuts(gm: GroundingModel, cuts: Iterable[Cut]) -> None:
    """Give ``gm`` the cuts as constraints on its move costs (valid: see :class:`Cut`)."""
    if gm.model.component("cuts") is None:
        gm.model.cuts = pyo.ConstraintList()
    for c in cuts:
        gm.model.cuts.add(sum(gm.costs[i] for i in c.moves) >= c.bound)
    mark_valid(gm.model.cuts)  # not rules: CP-SAT's lattice proof may leave them out


def others_bounds(gm: GroundingModel, cuts: Iterable[Cut]) -> dict[int, float]:
    """Per buffer, a lower bound on the cost of every move that does not touch it: the least
    cost that the cuts over the other buffers allow."""
    cuts = list(cuts)
    n = len(gm.moves)
    return {k: lower_bound(n, [c for c in cuts if k not in c.buffers]) for k in buffers_of(gm)}
