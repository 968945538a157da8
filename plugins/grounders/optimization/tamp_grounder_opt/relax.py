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

from tamp_core.model.geometry import intersects
from tamp_grounder_opt.model import MARGIN_M, GroundingModel, Group, Placed, place_at
from tamp_grounder_opt.program import mark_valid
from tamp_grounder_opt.solve import Outcome, quiet_highs

Solve = Callable[[GroundingModel], Outcome]
"""Solves the model as its groups and weights are set (the grounder's solver and deadline)."""

SAFETY = 1e-7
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


def cuts_of(gm: GroundingModel, solve: Solve) -> Screening:
    """The relaxations over no buffer, each buffer, and the pairs that clash: the pairs that
    a move joins, or that a group joins and whose cheapest single places violate it (for the
    others the pair adds little to what the singles prove)."""
    singles = [frozenset([k]) for k in buffers_of(gm)]
    cuts: list[Cut] = []
    places: dict[int, dict[int, float]] = {}
    try:
        for s in [NO_BUFFER, *singles]:
            found = _solve_relaxation(gm, solve, s, cuts)
            if found is not None:
                return found
            if s:
                places[next(iter(s))] = _values(gm)
        for s in _clashing_pairs(gm, places):
            found = _solve_relaxation(gm, solve, s, cuts)
            if found is not None:
                return found
    finally:
        _relax(gm, None)
    return Screening(cuts=tuple(cuts))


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


def _values(gm: GroundingModel) -> dict[int, float]:
    """The values the last solve left, by variable id."""
    return {id(v): v.value for v in gm.model.component_data_objects(pyo.Var) if v.value is not None}


def _clashing_pairs(
    gm: GroundingModel, places: dict[int, dict[int, float]]
) -> list[frozenset[int]]:
    pairs = {m.buffers for m in gm.moves if len(m.buffers) == 2}
    for group, bs in gm.buffers.items():
        if len(bs) == 2 and bs not in pairs and _clash(gm.lazy.get(group, ()), places):
            pairs.add(bs)
    return sorted(pairs, key=sorted)


def _clash(pairs: Iterable[tuple[Placed, Placed]], places: dict[int, dict[int, float]]) -> bool:
    """Whether some pair of primitives overlaps when each stands where its own buffer's
    single relaxation put it (with that relaxation's turns)."""
    for a, b in pairs:
        shapes = [_at(p, places.get(p.base.buffer, {})) for p in (a, b)]
        if None in shapes or intersects(*shapes, tol=-MARGIN_M / 2):
            return True
    return False


def _at(p: Placed, values: dict[int, float]):
    def num(v) -> float | None:
        return float(v) if isinstance(v, int | float) else values.get(id(v))

    x, y, turn = num(p.base.x), num(p.base.y), num(p.turn)
    if x is None or y is None or turn is None:
        return None
    return place_at(p.local, x, y, round(turn))


def lower_bound(n_moves: int, cuts: Iterable[Cut]) -> float:
    """The least total cost of the moves that the cuts allow: an LP over one cost per move."""
    import highspy  # a dependency of the distribution; imported late, as in solve.py

    cuts = list(cuts)
    if not cuts:
        return 0.0
    h = quiet_highs()  # highspy.Highs() prints a banner on stdout
    h.addVars(n_moves, np.zeros(n_moves), np.full(n_moves, highspy.kHighsInf))
    h.changeColsCost(n_moves, np.arange(n_moves, dtype=np.int32), np.ones(n_moves))
    for c in cuts:
        idx = np.array(c.moves, dtype=np.int32)
        h.addRow(c.bound, highspy.kHighsInf, len(idx), idx, np.ones(len(idx)))
    h.run()
    value = h.getInfo().objective_function_value
    return max(0.0, value - SAFETY * (1 + abs(value)))


def add_cuts(gm: GroundingModel, cuts: Iterable[Cut]) -> None:
    """Give ``gm`` the cuts as constraints on its move costs (valid: see :class:`Cut`)."""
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
