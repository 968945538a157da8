"""Bounds on buffer positions that no grounding cheaper than a given cost can leave; they keep
the grounding program small.

Most binaries of a grounding program come from pairs "buffer placement against an object": a
buffer may stand anywhere on the table, so it may meet everything. But the objective is a sum
over the hand's moves, separable in x and y, and a buffer far from the hand's path costs more
than a good grounding. Each buffer has a *least cost*: the cheapest its own moves can be, with
only the objects that stand still at its step in the way (a relaxation, so a lower bound). In
a grounding of cost at most ``U``, a buffer's moves cost at most ``U`` minus the other buffers'
least costs, which confines it to a small region: the bounds of :func:`implied_boxes`. They cut
off no grounding of cost at most ``U``; a model built with them drops every pair they keep
apart and tightens every big-M.

:func:`search_boxes` guesses ``U`` a little above the total least cost. If the program within
the implied bounds has an optimum no dearer than the guess, it is the optimum over the whole
table (anything cheaper would lie within the bounds). If it is dearer, the bounds its own cost
implies are solved once more, which is exact. If it is infeasible, no grounding costs at most
the guess: the guess grows until the bounds are the whole table.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field

import numpy as np

Anchor = tuple[float, float] | int
"""Where the hand is at a step: a fixed point, or the buffer position placed at step ``k``."""

Interval = tuple[float, float]

SLACK = 1e-7
"""Outward rounding of every bound, so floating point never cuts off the optimum."""


@dataclass(frozen=True)
class Box:
    x: Interval
    y: Interval

    def within(self, other: Box) -> bool:
        return _inside(self.x, other.x) and _inside(self.y, other.y)

    def axis(self, a: int) -> Interval:
        return self.x if a == 0 else self.y

    def meet(self, other: Box) -> Box:
        return Box(
            (max(self.x[0], other.x[0]), min(self.x[1], other.x[1])),
            (max(self.y[0], other.y[0]), min(self.y[1], other.y[1])),
        )


def _inside(a: Interval, b: Interval) -> bool:
    return b[0] - SLACK <= a[0] and a[1] <= b[1] + SLACK


@dataclass(frozen=True)
class Region:
    """Where a buffer's hand position may be for one choice of orientations: inside ``box``
    and outside every open rectangle of ``blocked`` (rows ``x0, y0, x1, y1``): the
    configuration-space images of the objects that stand still at the buffer's step."""

    box: Box
    blocked: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))
    parity: int | None = None
    """The buffer's orientation parity and the releasing hand's turn this region is for."""
    turn: int | None = None


Free = dict[int, list[Region]]
"""Per buffer, its regions (one per orientation choice); a buffer absent has the table."""


def moves(path: Sequence[Anchor]) -> list[tuple[Anchor, Anchor]]:
    """The hand's moves that the program's objective counts: those with a buffer end."""
    pairs = zip(path, path[1:], strict=False)
    return [(a, b) for a, b in pairs if isinstance(a, int) or isinstance(b, int)]


class Convex:
    """One coordinate's cost: the sum over far ends (intervals) of the objective's cost of
    the gap to each, ``|gap|`` or ``gap**2``. Convex and piecewise linear or quadratic, so
    its minimum and its sublevel sets have closed forms, computed for many levels at once."""

    def __init__(self, ends: np.ndarray, power: int, domain: Interval):
        self.lo, self.hi, self.power = ends[:, 0], ends[:, 1], power
        self.domain = domain
        cuts = np.concatenate([self.lo, self.hi, domain])
        self.breaks = np.unique(np.clip(cuts, *domain))
        self.best = self._minimiser()
        self._walks: dict[int, tuple[np.ndarray, ...]] = {}

    def __call__(self, v: np.ndarray) -> np.ndarray:
        v = np.asarray(v, dtype=float)
        gap = np.maximum(0.0, np.maximum(self.lo - v[..., None], v[..., None] - self.hi))
        return (gap**self.power).sum(axis=-1)

    def _pieces(self, b: np.ndarray):
        """Coefficients ``A v^2 + B v + C`` of the cost between consecutive breakpoints."""
        mid = (b[:-1] + b[1:]) / 2
        right = self.hi[None, :] < mid[:, None]  # past the interval: (v - hi)
        left = self.lo[None, :] > mid[:, None]  # before it: (lo - v)
        if self.power == 1:
            a = np.zeros(len(mid))
            bb = right.sum(1) - left.sum(1)
            c = (left * self.lo).sum(1) - (right * self.hi).sum(1)
        else:
            a = (right | left).sum(1).astype(float)
            bb = -2 * ((right * self.hi).sum(1) + (left * self.lo).sum(1))
            c = (right * self.hi**2).sum(1) + (left * self.lo**2).sum(1)
        return a, bb.astype(float), c.astype(float)

    def _minimiser(self) -> float:
        b = self.breaks
        candidates = [b]
        if len(b) > 1 and self.power == 2:
            a, bb, _ = self._pieces(b)
            with np.errstate(divide="ignore", invalid="ignore"):
                stat = np.where(a > 0, -bb / (2 * a), b[:-1])
            candidates.append(np.clip(stat, b[:-1], b[1:]))
        points = np.concatenate(candidates)
        return float(points[np.argmin(self(points))])

    def least(self, cells: np.ndarray) -> np.ndarray:
        """The least cost within each cell ``[lo, hi]`` (at the minimiser clamped to it)."""
        return self(np.clip(self.best, cells[:, 0], cells[:, 1]))

    def reach(self, levels: np.ndarray, side: int) -> np.ndarray:
        """How far from the minimiser towards ``side`` (0: down, 1: up) the cost stays within
        each level (levels below the minimum give the minimiser; round outwards)."""
        b, values, lo, hi, a, bb, c = self._walk(side)
        out = np.full(len(levels), b[-1])
        if len(b) < 2:
            return out
        seg = np.searchsorted(values, levels, side="right") - 1  # values rise along b
        inner = seg < len(b) - 1
        s = np.clip(seg, 0, len(b) - 2)
        with np.errstate(divide="ignore", invalid="ignore"):
            root = self._solve(a[s], bb[s], c[s] - levels, side)
        root = np.where(np.isfinite(root), root, np.where(side == 0, lo[s], hi[s]))
        root = np.clip(root, lo[s], hi[s])
        out = np.where(inner, root, out)
        return out - SLACK if side == 0 else out + SLACK

    def _walk(self, side: int) -> tuple[np.ndarray, ...]:
        """The breakpoints from the minimiser towards ``side``, the cost at each, and each
        segment's ends and coefficients: the part of :meth:`reach` that no level changes,
        computed once per side (a confinement asks for many levels, cell by cell)."""
        if side not in self._walks:
            b = self.breaks
            b = b[b <= self.best] if side == 0 else b[b >= self.best]
            b = np.unique(np.concatenate([b, [self.best]]))
            if side == 0:
                b = b[::-1]  # walk away from the minimiser
            values = self(b)
            lo, hi = np.minimum(b[:-1], b[1:]), np.maximum(b[:-1], b[1:])
            a, bb, c = self._pieces(np.sort(b)) if len(b) >= 2 else (b[:0], b[:0], b[:0])
            if side == 0:
                a, bb, c = a[::-1], bb[::-1], c[::-1]
            self._walks[side] = (b, values, lo, hi, a, bb, c)
        return self._walks[side]

    @staticmethod
    def _solve(a, b, c, side: int) -> np.ndarray:
        """The root of ``a v^2 + b v + c`` on the falling (side 0) or rising (1) branch."""
        disc = np.sqrt(np.maximum(b * b - 4 * a * c, 0.0))
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            quad = (-b - disc) / (2 * a) if side == 0 else (-b + disc) / (2 * a)
            return np.where(a > 0, quad, -c / b)


class _Costs:
    """The hand path's moves, the objective's power, and the buffers' regions."""

    def __init__(self, path: Sequence[Anchor], table: Box, objective: str, free: Free | None):
        self.counted = moves(path)
        self.keys = sorted({k for k in path if isinstance(k, int)})
        self.power = 2 if objective == "squared" else 1
        self.free = {k: (free or {}).get(k) or [Region(table)] for k in self.keys}
        self._cells: dict[tuple[int, Box], list[tuple[np.ndarray, np.ndarray]]] = {}
        self._axes: dict[tuple[int, bytes, Box], tuple[Convex, Convex]] = {}
        self.least: dict[tuple[int, bytes, Box], float] = {}
        """:func:`least_cost` by buffer, far ends and box."""

    def ends(
        self, key: int, boxes: dict[int, Box], owned: bool = False, skip: int | None = None
    ) -> np.ndarray:
        """The far ends of ``key``'s moves as intervals, shape (n, 2 axes, 2 bounds). With
        ``owned``, a move between two buffers counts for the earlier one only, so that a sum
        over buffers counts every move once; moves touching ``skip`` are left out."""
        out = []
        for a, b in self.counted:
            if key not in (a, b) or a == b or skip in (a, b):
                continue
            other = b if a == key else a
            if owned and _earlier_buffer(other, key):
                continue
            box = boxes[other] if isinstance(other, int) else Box((other[0],) * 2, (other[1],) * 2)
            out.append((box.x, box.y))
        return np.array(out, dtype=float).reshape(-1, 2, 2)

    def neighbours(self, key: int) -> set[int]:
        return {o for a, b in self.counted if key in (a, b) for o in (a, b) if isinstance(o, int)}

    def cells(self, key: int, box: Box) -> list[tuple[np.ndarray, np.ndarray]]:
        if (key, box) not in self._cells:
            self._cells[key, box] = [c for r in self.free[key] for c in _cells(r, box)]
        return self._cells[key, box]

    def axes(self, key: int, ends: np.ndarray, box: Box) -> tuple[Convex, Convex]:
        """Both coordinates' costs, kept: a confinement round asks for the same buffer's
        costs again wherever its neighbours' boxes did not change."""
        memo = (key, ends.tobytes(), box)
        if memo not in self._axes:
            self._axes[memo] = (
                Convex(ends[:, 0, :], self.power, box.x),
                Convex(ends[:, 1, :], self.power, box.y),
            )
        return self._axes[memo]


def _cells(region: Region, box: Box) -> Iterator[tuple[np.ndarray, np.ndarray]]:
    """The free cells of ``region`` within ``box``: arrays of x and y intervals (n, 2)."""
    b = region.box.meet(box)
    if b.x[0] > b.x[1] or b.y[0] > b.y[1]:
        return
    r = region.blocked
    r = r[(r[:, 0] < b.x[1]) & (r[:, 2] > b.x[0]) & (r[:, 1] < b.y[1]) & (r[:, 3] > b.y[0])]
    xs = np.unique(np.clip(np.concatenate([b.x, r[:, 0], r[:, 2]]), *b.x))
    ys = np.unique(np.clip(np.concatenate([b.y, r[:, 1], r[:, 3]]), *b.y))
    xs = np.repeat(xs, 2) if len(xs) == 1 else xs
    ys = np.repeat(ys, 2) if len(ys) == 1 else ys
    xl, yl = (g.ravel() for g in np.meshgrid(xs[:-1], ys[:-1]))
    xh, yh = (g.ravel() for g in np.meshgrid(xs[1:], ys[1:]))
    cx, cy = (xl + xh) / 2, (yl + yh) / 2
    covered = (
        (r[None, :, 0] < cx[:, None])
        & (cx[:, None] < r[None, :, 2])
        & (r[None, :, 1] < cy[:, None])
        & (cy[:, None] < r[None, :, 3])
    ).any(axis=1)
    if (~covered).any():
        yield np.stack([xl[~covered], xh[~covered]], 1), np.stack([yl[~covered], yh[~covered]], 1)


def least_cost(costs: _Costs, key: int, ends: np.ndarray, boxes: dict[int, Box]) -> float:
    """The least cost of the moves to ``ends`` from anywhere ``key`` may stand (inf: nowhere)."""
    if len(ends) == 0:
        return 0.0
    memo = (key, ends.tobytes(), boxes[key])
    if memo not in costs.least:
        gx, gy = costs.axes(key, ends, boxes[key])
        best = np.inf
        for cx, cy in costs.cells(key, boxes[key]):
            best = min(best, float((gx.least(cx) + gy.least(cy)).min()))
        costs.least[memo] = best
    return costs.least[memo]


def confine(costs: _Costs, key: int, boxes: dict[int, Box], budget: float) -> Box | None:
    """The smallest box holding every position of ``key`` whose moves cost at most
    ``budget`` (None when there is none)."""
    box = boxes[key]
    g = costs.axes(key, costs.ends(key, boxes), box)
    spans: list[list[np.ndarray]] = [[], []]
    for cells in costs.cells(key, box):
        least = [g[a].least(cells[a]) for a in (0, 1)]
        fits = least[0] + least[1] <= budget
        for a in (0, 1):
            level = budget - least[1 - a][fits]
            span = np.stack([g[a].reach(level, 0), g[a].reach(level, 1)], 1)
            c = cells[a][fits]
            spans[a].append(
                np.stack([np.maximum(c[:, 0], span[:, 0]), np.minimum(c[:, 1], span[:, 1])], 1)
            )
    x = np.concatenate(spans[0]) if spans[0] else np.zeros((0, 2))
    y = np.concatenate(spans[1]) if spans[1] else np.zeros((0, 2))
    if not len(x):
        return None
    return Box(
        (float(x[:, 0].min()), float(x[:, 1].max())), (float(y[:, 0].min()), float(y[:, 1].max()))
    )


def _earlier_buffer(other: Anchor, key: int) -> bool:
    return isinstance(other, int) and other < key


def _least_costs(costs: _Costs, boxes: dict[int, Box]) -> dict[int, float]:
    return {k: least_cost(costs, k, costs.ends(k, boxes, owned=True), boxes) for k in costs.keys}


def _others(costs: _Costs, boxes, least: dict[int, float], key: int) -> float:
    """A lower bound on the cost of every move that does not touch ``key``."""
    total = 0.0
    near = costs.neighbours(key)
    for k in costs.keys:
        if k == key:
            continue
        if k in near:  # its moves to ``key`` are counted with ``key``'s
            total += least_cost(costs, k, costs.ends(k, boxes, owned=True, skip=key), boxes)
        else:
            total += least[k]
    return max(0.0, total - SLACK)


class Bounds:
    """Least costs and implied boxes of one hand path; the free cells computed for one
    guessed cost are kept for the next (a search tries several)."""

    def __init__(self, path: Sequence[Anchor], table: Box, objective: str, free: Free | None):
        self.costs, self.table = _Costs(path, table, objective, free), table

    def singles(self) -> list[tuple[int, tuple[int, ...], float]]:
        """Per buffer, its own moves (indices among the counted moves; a move between two
        buffers is the earlier one's) and the least they cost: valid inequalities anywhere
        on the table."""
        least = _least_costs(self.costs, {k: self.table for k in self.costs.keys})
        out = []
        for k in self.costs.keys:
            own = tuple(
                i
                for i, (a, b) in enumerate(self.costs.counted)
                if k in (a, b) and a != b and not _earlier_buffer(a if b == k else b, k)
            )
            if own:
                out.append((k, own, least[k]))
        return out

    def least_total(self) -> float:
        """A lower bound on the objective of every grounding of the path."""
        least = _least_costs(self.costs, {k: self.table for k in self.costs.keys})
        return max(0.0, sum(least.values()) - SLACK)

    def implied(
        self, cost: float, rounds: int = 2, others: dict[int, float] | None = None
    ) -> dict[int, Box] | None:
        """Bounds every buffer keeps in any grounding whose program objective is at most
        ``cost``, or None when no grounding can cost that little.

        Each buffer is confined in turn; a confined buffer raises its neighbours' least costs,
        so a second round tightens further. ``others`` may give, per buffer, a lower bound of
        its own on the cost of the moves that do not touch it (the larger bound is used).
        """
        costs = self.costs
        budget = cost + SLACK * (1 + abs(cost))
        boxes = {k: self.table for k in costs.keys}
        given = others or {}
        for _ in range(rounds):
            least = _least_costs(costs, boxes)
            for key in costs.keys:
                rest = max(_others(costs, boxes, least, key), given.get(key, 0.0))
                box = confine(costs, key, boxes, budget - rest)
                if box is None:
                    return None
                boxes[key] = box
                least = _least_costs(costs, boxes) if costs.neighbours(key) - {key} else least
        return boxes


def implied_boxes(
    path: Sequence[Anchor], table: Box, cost: float, objective: str, free: Free | None = None
) -> dict[int, Box] | None:
    """:meth:`Bounds.implied` of one path, for one cost."""
    return Bounds(path, table, objective, free).implied(cost)


def least_total(path: Sequence[Anchor], table: Box, objective: str, free: Free | None) -> float:
    """:meth:`Bounds.least_total` of one path."""
    return Bounds(path, table, objective, free).least_total()
