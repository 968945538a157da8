"""Boxes that every grounding keeps pairwise apart, as packings for CP-SAT's NoOverlap2D.

A grounding program keeps two boxes apart pair by pair (Eq. 2, one big-M disjunction per
pair). When the buffers crowd the hand's path, what makes a cost impossible is many boxes
wanting one small area, and pairwise rules see that only by search. CP-SAT's ``NoOverlap2D``
over a set of boxes reasons about them together (energy: the area a region offers against the
boxes that must lie in it). So a set of boxes that the program's groups keep pairwise apart
(a clique of the graph whose edges are those groups) is handed to CP-SAT as one such
constraint, beside the pairwise rows: it is implied by them, so it changes what CP-SAT can
prove quickly, never what is feasible or optimal.

On OP-12 seed 8's last program (11 buffers), showing that nothing costs at most 1.7804
(just below its optimum, 1.78044) took CP-SAT 226 s with the pairwise rows alone and 80 s with
two packings of ten buffers each (docs/design-notes.md).

An *item* is one box that moves: a primitive of one object (or of the hand) at a buffer,
turned by an integer or by one binary. Edges come from groups that keep exactly one pair of
them apart (objects of one box each, AABB model). Fixed boxes stay out: a buffer's rule
against a fixed box is a row of its own that CP-SAT propagates directly, and packings that
also held the fixed boxes (64 of them, 4 to 13 boxes each, 1 to 11 of them moving) made the
proof above 2-3× slower than packings of the moving boxes alone (design-notes.md).
"""

from __future__ import annotations

import math
from collections.abc import Iterable

from tamp_core.model.geometry import Rect
from tamp_grounder_opt.backends import PACKING_MIN, Box, Side
from tamp_grounder_opt.formulation.model import MARGIN_M, GroundingModel, Placed

MAX_CLIQUES = 64
"""Packings handed to CP-SAT at most (the largest first): each is one global constraint."""


def _key(p: Placed) -> tuple:
    """One box: the same position (object), primitive and turn."""
    return (id(p.base), p.local, p.turn if isinstance(p.turn, int) else id(p.turn))


def cliques(gm: GroundingModel) -> list[list[Placed]]:
    """Sets of moving boxes that the active groups of ``gm`` keep pairwise apart (maximal
    cliques of at least ``PACKING_MIN`` boxes, the largest first)."""
    items: dict[tuple, Placed] = {}
    edges: dict[tuple, set[tuple]] = {}
    for group, (a, b) in gm.apart.items():
        if not gm.groups[group].active or a.base.fixed or b.base.fixed:
            continue
        ka, kb = _key(a), _key(b)
        items.setdefault(ka, a)
        items.setdefault(kb, b)
        edges.setdefault(ka, set()).add(kb)
        edges.setdefault(kb, set()).add(ka)
    found = [c for c in _maximal_cliques(edges) if len(c) >= PACKING_MIN]
    found.sort(key=len, reverse=True)
    return [[items[k] for k in c] for c in found[:MAX_CLIQUES]]


def packings(gm: GroundingModel, column: dict[int, int], step: float) -> list[list[Box]]:
    """The packings of ``gm`` as its groups are now set (:func:`cliques`), on the lattice of
    ``step`` (``column``: a Pyomo variable's id to its column in the program solved): what a
    CP-SAT solver is handed (``CpSatSolver.packings``, :mod:`tamp_grounder_opt.backends.cpsat`)."""
    out = []
    for clique in cliques(gm):
        boxes = (lattice_box(p, column, step) for p in clique)
        out.append([b for b in boxes if b is not None])
    return out


def _maximal_cliques(edges: dict[tuple, set[tuple]]) -> Iterable[list[tuple]]:
    """Bron–Kerbosch with a pivot: the maximal cliques of a small graph."""
    stack = [([], set(edges), set())]
    while stack:
        clique, candidates, excluded = stack.pop()
        if not candidates and not excluded:
            yield clique
            continue
        if not candidates:
            continue
        pivot = max(candidates | excluded, key=lambda k: len(edges[k] & candidates))
        for k in list(candidates - edges[pivot]):
            stack.append((clique + [k], candidates & edges[k], excluded & edges[k]))
            candidates = candidates - {k}
            excluded = excluded | {k}


def lattice_box(p: Placed, column: dict[int, int], step: float) -> Box | None:
    """``p`` on the lattice of ``step`` (``column``: a Pyomo variable's id to its column), or
    None when its position or turn is neither a constant nor a column of the program: per
    axis its low and high side rounded inwards, and the high side extended by the margin, so
    that two boxes the program keeps apart are apart on the lattice too."""
    rect = p.local
    if not isinstance(rect, Rect):
        return None
    turn = None if isinstance(p.turn, int) else column.get(id(p.turn))
    if turn is None and not isinstance(p.turn, int):
        return None
    bases = [_base(v, column) for v in (p.base.x, p.base.y)]
    if None in bases:
        return None
    # per axis, the centre's offset and the half extent at turn 0 and at turn 1
    shapes = (
        ((rect.cx, rect.w / 2), (-rect.cy, rect.d / 2)),
        ((rect.cy, rect.d / 2), (rect.cx, rect.w / 2)),
    )
    turns = (0, 1) if turn is not None else (p.turn, p.turn)
    margin = math.floor(MARGIN_M / step + EPS)
    low, high = [], []
    for (col, const), by_turn in zip(bases, shapes, strict=True):
        lo = [math.ceil((const + by_turn[t][0] - by_turn[t][1]) / step - EPS) for t in turns]
        hi = [math.floor((const + by_turn[t][0] + by_turn[t][1]) / step + EPS) for t in turns]
        low.append(Side(col, lo[0], lo[1] - lo[0]))
        high.append(Side(col, hi[0] + margin, hi[1] - hi[0]))
    return Box(turn, (low[0], low[1]), (high[0], high[1]))


EPS = 1e-9
"""Rounding noise of a metre figure divided by the lattice step."""


def _base(v, column: dict[int, int]) -> tuple[int | None, float] | None:
    """A coordinate as (its column, 0) or (None, the constant); None if it is neither."""
    if isinstance(v, int | float):
        return None, float(v)
    j = column.get(id(v))
    return None if j is None else (j, 0.0)
