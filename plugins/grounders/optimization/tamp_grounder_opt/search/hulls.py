"""Joined lone discs solved exactly by a branch and bound of our own: boxes of the buffers'
centres, each box's feasible region relaxed to its convex hull.

Where buffers are joined (a move from one buffer to another, two buffers that stand at once),
:mod:`.points` leaves one program over all their centres: a convex quadratic cost (the
squared moves), each centre in its box and outside the discs of the objects it meets, coupled
buffers apart. SCIP's spatial branch and bound relaxes each disc on its own, by secants over
the variables' bounds; on the greedy's skeletons of rearrange D = 0.6 (11-20 buffers, 90-140
discs) its bound stayed 5-67 % below the incumbent after minutes.

Here a node gives each buffer a box. The buffer's feasible points in it, the box less its
discs, have a convex hull whose extreme points are the region's vertices (its arcs bulge
inwards), all of them enumerable: corners, edge-circle and circle-circle intersections, as in
:mod:`.points`. A centre confined to that polygon is a relaxation that sees every disc meeting
the box at once; at D = 0.6 the hull of a buffer's whole table is 1-46 % of it. Two coupled
buffers' difference is confined likewise, to the hull of the difference of their boxes less
the disc of their reach. The node's bound is the convex QP over those polygons (HiGHS,
:class:`~tamp_grounder_opt.backends.ConvexQP`). A node whose QP point keeps every disc is
solved; else the box of the most violated disc's buffer is split in two along its longer side
at the point (kept within the middle half of the side), and each half's hull shrinks its box.
Best bound first. Incumbents come from the QP points: every disc replaced by its tangent
half-plane at the point's angle (which lies outside the disc), a convex QP whose point keeps
every disc, repeated from the new point while it improves.

It ends when the least open bound is within :data:`~tamp_grounder_opt.backends.PROVEN_GAP` of
the incumbent (1e-6, relative): a proof within the QP solver's tolerances, as the grounder
takes SCIP's. The tighter :data:`~tamp_grounder_opt.backends.PROOF_GAP` asked of the solvers
is out of reach here: the incumbents keep :data:`TANGENT_MARGIN` from each disc they touch,
and on rearrange D = 0.6 seed 3 that alone cost 1.9e-7 of the cost. A QP the solver cannot
settle leaves its node with its parent's bound, split in the middle of its longest box.
"""

from __future__ import annotations

import heapq
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from tamp_grounder_opt.backends import PROVEN_GAP, ConvexQP, Outcome
from tamp_grounder_opt.search.points import LonePoints, circle_pairs, components, edge_points

FEASIBLE = 1e-9
"""How far a point may enter a disc and still keep it: far below the discs' reach margin
(1e-5 m), as SCIP's feasibility tolerance is set."""
TANGENT_MARGIN = 2e-8
"""The tangent half-planes of :meth:`_Search.restricted` sit this far outside their discs, so
that a point the QP solver puts on one, to its tolerance of 1e-8, is outside the disc."""
HULL_SLACK = 1e-9
"""Each hull's edges are moved out by this much: the vertices are computed in floating point,
and the relaxation must hold every feasible point."""
RESTRICT_EVERY = 5
"""The nodes between tries of :meth:`_Search.restricted` from a QP point; a node whose point
is within :data:`NEAR` of keeping every disc tries it always."""
NEAR = 1e-7
RESTRICT_ROUNDS = 10
"""At most this many tangent restrictions in a row, each from the last one's point."""
MIN_SIDE = 1e-6
"""A box no longer than this is not split: its hull misses its region by a sagitta under
1e-12 m, so a QP point that still enters a disc does so by the solver's tolerance. Such a
node is set aside, its bound kept in the search's (:meth:`_Search.run`), which ends."""
CACHE = 200_000
"""Hulls kept (one per box a buffer or a coupled pair has had); the cache is emptied when
full."""


@dataclass(frozen=True)
class Solved:
    """What the branch and bound came to: the :class:`~tamp_grounder_opt.backends.Outcome`
    (its objective and bound on :meth:`LonePoints.cost`'s scale) and the incumbent's centres,
    one per program (None: no feasible point was found), and the nodes it took."""

    outcome: Outcome
    centres: list[tuple[float, float]] | None
    nodes: int


def branch_and_bound(
    lone: LonePoints, start: Sequence[tuple[float, float]] | None, deadline: float
) -> Solved:
    """The optimum of ``lone``'s whole program (see the module), from the feasible centres
    ``start`` (one per program; None: none known), by ``deadline`` (monotonic).

    The program falls apart into the components that moves and couplings join, each solved on
    its own (a lone buffer exactly, by :meth:`PointProgram.solve`): where two independent
    buffers each have a ring of optima (the mean of its moves' ends at a disc's centre), one
    search over both would cover the product of the rings with boxes (a hypothesis draw: 44 000
    nodes in 60 s, unfinished), two searches cover one ring each."""
    steps_of = [p.step for p in lone.programs]
    at = {} if start is None else dict(zip(steps_of, start, strict=True))
    parts = []
    for steps in _parts(lone):
        part = _part(lone, steps)
        if len(steps) == 1:
            (program,) = part.programs
            centre = program.solve()
            if centre is None:
                return Solved(Outcome("infeasible", reason="a buffer has no place"), None, 0)
            value = program.cost(centre)
            parts.append((steps, Solved(Outcome("optimal", value, value), [centre], 0)))
            continue
        begin = [at[t] for t in steps] if start is not None else None
        solved = _Search(part).run(begin, deadline)
        if solved.outcome.status == "infeasible":
            return solved
        parts.append((steps, solved))
    return _joined(lone, parts)


def _parts(lone: LonePoints) -> list[list[int]]:
    """The steps of the buffers that moves and couplings join, component by component (a
    buffer joined to none alone)."""
    pairs = {c.steps: 0.0 for c in lone.couplings} | {(a, b): 0.0 for a, b, _ in lone.joins}
    joined = components(pairs)
    alone = {p.step for p in lone.programs} - {t for c in joined for t in c}
    return sorted(joined + [[t] for t in alone], key=lambda c: c[0])


def _part(lone: LonePoints, steps: Sequence[int]) -> LonePoints:
    inside = set(steps)
    return LonePoints(
        [p for p in lone.programs if p.step in inside],
        [c for c in lone.couplings if c.steps[0] in inside],
        tuple(j for j in lone.joins if j[0] in inside),
    )


def _joined(lone: LonePoints, parts: list[tuple[Sequence[int], Solved]]) -> Solved:
    """The parts' outcomes as one: optimal if each is, their objectives and bounds summed."""
    nodes = sum(s.nodes for _, s in parts)
    if any(s.centres is None for _, s in parts):
        return Solved(Outcome("timeout", reason="no feasible point found"), None, nodes)
    found = {t: c for steps, s in parts if s.centres for t, c in zip(steps, s.centres, strict=True)}
    centres = [found[p.step] for p in lone.programs]
    value = sum(s.outcome.objective or 0.0 for _, s in parts)
    if all(s.outcome.status == "optimal" for _, s in parts):
        return Solved(Outcome("optimal", value, value), centres, nodes)
    bound = sum(s.outcome.bound or 0.0 for _, s in parts)
    why = next(s.outcome.reason for _, s in parts if s.outcome.status != "optimal")
    return Solved(Outcome("timeout", value, bound, why), centres, nodes)


class _Search:
    def __init__(self, lone: LonePoints):
        self.lone = lone
        k = self.k = len(lone.programs)
        index = {p.step: i for i, p in enumerate(lone.programs)}
        lap, lin, const = np.zeros((k, k)), np.zeros((k, 2)), 0.0
        for i, p in enumerate(lone.programs):
            for x, y, w in p.anchors:
                lap[i, i] += w
                lin[i] -= 2 * w * np.array([x, y])
                const += w * (x * x + y * y)
        for a, b, w in lone.joins:
            i, j = index[a], index[b]
            lap[i, i] += w
            lap[j, j] += w
            lap[i, j] -= w
            lap[j, i] -= w
        hessian = np.zeros((2 * k, 2 * k))
        hessian[0::2, 0::2] = hessian[1::2, 1::2] = 2 * lap
        self.qp = ConvexQP(hessian, lin.reshape(-1), const)
        least = float(np.linalg.eigvalsh(lap).min(initial=0.0)) if k else 0.0
        self.reach = np.diag(np.linalg.inv(lap)) if least > 1e-9 else None
        """``(L⁻¹)_ii`` of :meth:`_tightened`; None where the cost is flat in some direction."""
        self.boxes = np.array([p.inner for p in lone.programs], dtype=float)
        self.discs = [
            (
                np.array([(d.x, d.y) for d in p.discs]).reshape(-1, 2),
                np.array([d.reach for d in p.discs]),
            )
            for p in lone.programs
        ]
        self.disc_of = np.array([i for i, p in enumerate(lone.programs) for _ in p.discs], int)
        self.disc_centre = np.concatenate([c for c, _ in self.discs]).reshape(-1, 2)
        self.disc_reach = np.concatenate([r for _, r in self.discs])
        pairs = [(index[c.steps[0]], index[c.steps[1]], c.reach) for c in lone.couplings]
        self.pair_a = np.array([a for a, _, _ in pairs], int)
        self.pair_b = np.array([b for _, b, _ in pairs], int)
        self.pair_reach = np.array([r for _, _, r in pairs], float)
        self.cache: dict[tuple, tuple | np.ndarray | None] = {}

    # ---- the program

    def cost(self, x: np.ndarray) -> float:
        at = {p.step: (float(x[i, 0]), float(x[i, 1])) for i, p in enumerate(self.lone.programs)}
        return self.lone.cost(at)

    def violations(self, x: np.ndarray) -> np.ndarray:
        """How far each disc (then each coupling) is entered at ``x`` (K × 2); ≤ 0 where kept."""
        discs = self.disc_reach - np.linalg.norm(x[self.disc_of] - self.disc_centre, axis=1)
        pairs = self.pair_reach - np.linalg.norm(x[self.pair_a] - x[self.pair_b], axis=1)
        return np.concatenate([discs, pairs])

    def keeps(self, x: np.ndarray) -> bool:
        inner = self.boxes
        inside = (
            (x[:, 0] >= inner[:, 0] - FEASIBLE)
            & (x[:, 0] <= inner[:, 1] + FEASIBLE)
            & (x[:, 1] >= inner[:, 2] - FEASIBLE)
            & (x[:, 1] <= inner[:, 3] + FEASIBLE)
        )
        return bool(inside.all()) and float(self.violations(x).max(initial=-1.0)) <= FEASIBLE

    # ---- the relaxation of a node

    def relax(self, boxes: np.ndarray):
        """The node's QP bounds and rows, its boxes shrunk to their hulls; None when a box
        holds no feasible point."""
        if len(self.cache) > CACHE:
            self.cache.clear()
        boxes = boxes.copy()
        parts: list[tuple[list[int], np.ndarray]] = []
        for i in range(self.k):
            key = (i, *boxes[i])
            if key not in self.cache:
                self.cache[key] = _buffer_hull(boxes[i], *self.discs[i])
            hull = self.cache[key]
            if hull is None:
                return None
            boxes[i], rows = hull
            if len(rows):
                parts.append(([2 * i, 2 * i + 1], rows))
        for k, (a, b, r) in enumerate(zip(self.pair_a, self.pair_b, self.pair_reach, strict=True)):
            key = (-1 - k, *boxes[a], *boxes[b])
            if key not in self.cache:
                self.cache[key] = _apart_rows(boxes[a], boxes[b], r)
            rows = self.cache[key]
            if rows is None:
                return None
            if len(rows):
                parts.append(([2 * a, 2 * a + 1, 2 * b, 2 * b + 1], rows))
        return boxes, _csr(parts)

    def solve(self, boxes: np.ndarray, rows, deadline: float):
        lower, upper = boxes[:, [0, 2]].reshape(-1), boxes[:, [1, 3]].reshape(-1)
        status, value, x = self.qp.solve(lower, upper, rows, deadline - time.monotonic())
        return status, value, None if x is None else x.reshape(-1, 2)

    # ---- incumbents

    def restricted(self, x: np.ndarray, deadline: float) -> tuple[float, np.ndarray] | None:
        """A feasible point from ``x``: each disc and coupling replaced by its tangent
        half-plane at ``x``'s angle, the convex QP solved, again from its point while the cost
        falls; the best point that keeps every rule, or None."""
        best = None
        for _ in range(RESTRICT_ROUNDS):
            if time.monotonic() >= deadline:
                break
            got = self.solve(self.boxes, self._tangents(x), deadline)
            if got[0] != "optimal":
                break
            y = np.clip(got[2], self.boxes[:, [0, 2]], self.boxes[:, [1, 3]])
            if not self.keeps(y):
                break
            value = self.cost(y)
            if best is not None and value >= best[0] - 1e-12 * max(1.0, abs(value)):
                break
            best, x = (value, y), y
        return best

    def _tangents(self, x: np.ndarray):
        d = x[self.disc_of] - self.disc_centre
        p = x[self.pair_a] - x[self.pair_b]
        parts = []
        for q in (d, p):
            norm = np.linalg.norm(q, axis=1)
            flat = norm < 1e-12
            q = np.where(flat[:, None], [1.0, 0.0], q)
            parts.append(q / np.where(flat, 1.0, norm)[:, None])
        nd, npair = parts
        starts = np.concatenate([np.arange(len(d)) * 2, 2 * len(d) + np.arange(len(p)) * 4])
        index = np.concatenate(
            [
                np.stack([2 * self.disc_of, 2 * self.disc_of + 1], 1).reshape(-1),
                np.stack(
                    [2 * self.pair_a, 2 * self.pair_a + 1, 2 * self.pair_b, 2 * self.pair_b + 1], 1
                ).reshape(-1),
            ]
        )
        value = np.concatenate([nd.reshape(-1), np.concatenate([npair, -npair], 1).reshape(-1)])
        lower = np.concatenate(
            [
                self.disc_reach + TANGENT_MARGIN + (nd * self.disc_centre).sum(1),
                self.pair_reach + TANGENT_MARGIN,
            ]
        )
        return starts.astype(np.int32), index.astype(np.int32), value, lower

    # ---- the search

    def run(self, start, deadline: float) -> Solved:
        best: tuple[float, np.ndarray] | None = None
        if start is not None:
            x0 = np.array(start, dtype=float).reshape(-1, 2)
            if self.keeps(x0):
                best = (self.cost(x0), x0)
        root = self.relax(self.boxes)
        if root is None:
            return Solved(Outcome("infeasible", reason="a buffer has no place"), None, 0)
        status, value, x = self.solve(*root, deadline)
        if status == "infeasible":
            return Solved(Outcome("infeasible", reason="no places apart"), None, 0)
        open_: list = []
        aside = math.inf  # the least bound of nodes too small to split (MIN_SIDE)
        count = nodes = 0
        if status == "optimal":
            open_.append((value, 0, root[0], x))
        else:  # the root unsettled: its children are tried (see below)
            open_.append((-math.inf, 0, root[0], None))
        while open_:
            lb, _, boxes, x = open_[0]
            if best is not None and lb >= best[0] - _gap(best[0]):
                open_.clear()
                break
            if time.monotonic() >= deadline:
                break
            heapq.heappop(open_)
            nodes += 1
            if x is None:  # a QP the solver could not settle: split without a point
                children = self._split(boxes, None, -1)
            else:
                viol = self.violations(x)
                worst = int(np.argmax(viol)) if len(viol) else -1
                if self.keeps(x) and (best is None or lb < best[0]):
                    best = (lb, x)
                elif worst < 0 or viol[worst] <= NEAR or nodes % RESTRICT_EVERY == 1:
                    found = self.restricted(x, deadline)
                    if found is not None and (best is None or found[0] < best[0]):
                        best = found
                if worst < 0 or viol[worst] <= FEASIBLE:
                    continue  # the QP point keeps every disc: the node is solved
                if best is not None:
                    boxes = self._tightened(boxes, x, best[0] - lb)
                children = self._split(boxes, x, worst)
                if not children:
                    aside = min(aside, lb)
                    continue
            for child in children:
                relaxed = self.relax(child)
                if relaxed is None:
                    continue
                status, value, y = self.solve(*relaxed, deadline)
                if status == "infeasible":
                    continue
                if status != "optimal":
                    value, y = lb, None  # the parent's bound stands for it
                if best is None or value < best[0] - _gap(best[0]):
                    count += 1
                    heapq.heappush(open_, (value, count, relaxed[0], y))
        return self._solved(best, open_, aside, nodes)

    def _tightened(self, boxes: np.ndarray, x: np.ndarray, slack: float) -> np.ndarray:
        """``boxes`` cut to where a point of the node can cost less than the incumbent.

        ``x`` minimises the convex cost ``f`` over the node's relaxation, so every point ``y``
        of the node has ``f(y) >= f(x) + (y − x)ᵀ L (y − x)`` in each coordinate (``L`` the
        cost's Hessian over one coordinate, halved): within ``slack`` of ``f(x)``, each
        centre lies within ``sqrt(slack · (L⁻¹)_ii)`` of ``x``'s. A box is cut only where it
        shrinks by a fifth (a new box is a new hull to compute)."""
        if self.reach is None:
            return boxes
        rad = np.sqrt(max(slack, 0.0) * (1 + 1e-6) * self.reach + 1e-12)
        cut = np.column_stack(
            [
                np.maximum(boxes[:, 0], x[:, 0] - rad),
                np.minimum(boxes[:, 1], x[:, 0] + rad),
                np.maximum(boxes[:, 2], x[:, 1] - rad),
                np.minimum(boxes[:, 3], x[:, 1] + rad),
            ]
        )
        old = np.maximum(boxes[:, 1] - boxes[:, 0], boxes[:, 3] - boxes[:, 2])
        new = np.maximum(cut[:, 1] - cut[:, 0], cut[:, 3] - cut[:, 2])
        shrink = new < 0.8 * old
        if not shrink.any():
            return boxes
        out = boxes.copy()
        out[shrink] = cut[shrink]
        return out

    def _split(self, boxes: np.ndarray, x: np.ndarray | None, worst: int) -> list[np.ndarray]:
        """The two halves of the box of the buffer that enters disc ``worst`` (of a coupling:
        the one of the two with the longer side), cut at ``x``; without a point, the longest
        box cut in the middle. None when that box is within :data:`MIN_SIDE`."""
        n = len(self.disc_of)
        if x is None:
            i = int(np.argmax([_side(b) for b in boxes]))
        elif worst < n:
            i = int(self.disc_of[worst])
        else:
            a, b = int(self.pair_a[worst - n]), int(self.pair_b[worst - n])
            i = a if _side(boxes[a]) >= _side(boxes[b]) else b
        x0, x1, y0, y1 = boxes[i]
        if _side(boxes[i]) <= MIN_SIDE:
            return []
        axis = 0 if x1 - x0 >= y1 - y0 else 1
        lo, hi = boxes[i][2 * axis], boxes[i][2 * axis + 1]
        at = (lo + hi) / 2 if x is None else x[i, axis]
        cut = min(max(at, lo + 0.25 * (hi - lo)), hi - 0.25 * (hi - lo))
        below, above = boxes.copy(), boxes.copy()
        below[i, 2 * axis + 1] = cut
        above[i, 2 * axis] = cut
        return [below, above]

    def _solved(self, best, open_, aside: float, nodes: int) -> Solved:
        bound = min(aside, open_[0][0] if open_ else math.inf)
        if best is None:
            if math.isinf(bound) and bound > 0:
                return Solved(Outcome("infeasible", reason="every node pruned"), None, nodes)
            return Solved(Outcome("timeout", reason="no feasible point found"), None, nodes)
        value, x = best
        centres = [(float(a), float(b)) for a, b in x]
        bound = min(bound, value)
        if bound >= value - _gap(value):
            return Solved(Outcome("optimal", value, value), centres, nodes)
        why = "time limit" if open_ else "nodes too small to split (the QP solver's tolerance)"
        return Solved(Outcome("timeout", value, max(bound, 0.0), why), centres, nodes)


def _gap(value: float) -> float:
    return PROVEN_GAP * max(1.0, abs(value))


def _side(box: np.ndarray) -> float:
    return float(max(box[1] - box[0], box[3] - box[2]))


def _buffer_hull(box: np.ndarray, centres: np.ndarray, reach: np.ndarray):
    """The hull of ``box`` less the discs: its bounding box and its other edges as rows
    ``(nx, ny, lower)`` (``n·p >= lower``), or None when no point of the box is outside every
    disc."""
    vertices = _vertices(tuple(box), centres, reach)
    if not len(vertices):
        return None
    hull = _hull(vertices)
    tight = np.array([hull[:, 0].min(), hull[:, 0].max(), hull[:, 1].min(), hull[:, 1].max()])
    return tight, _edges(hull)


def _apart_rows(a: np.ndarray, b: np.ndarray, reach: float) -> np.ndarray | None:
    """Rows on ``p_a − p_b`` (its box, the difference of ``a`` and ``b``, less the disc of
    ``reach`` about the origin); none when the disc misses the box, None when it covers it."""
    box = (a[0] - b[1], a[1] - b[0], a[2] - b[3], a[3] - b[2])
    nearest = math.hypot(min(max(0.0, box[0]), box[1]), min(max(0.0, box[2]), box[3]))
    if nearest >= reach:
        return np.zeros((0, 3))
    vertices = _vertices(box, np.zeros((1, 2)), np.array([reach]))
    if not len(vertices):
        return None
    return _edges(_hull(vertices))


def _vertices(box: tuple, centres: np.ndarray, reach: np.ndarray) -> np.ndarray:
    """The vertices of ``box`` less the discs: the corners and the points where circles meet
    edges or each other, those outside every disc."""
    x0, x1, y0, y1 = box
    if x0 > x1 or y0 > y1:
        return np.zeros((0, 2))
    if len(reach):
        near = (
            np.hypot(
                np.clip(centres[:, 0], x0, x1) - centres[:, 0],
                np.clip(centres[:, 1], y0, y1) - centres[:, 1],
            )
            < reach
        )
        centres, reach = centres[near], reach[near]
        far = np.hypot(
            np.maximum(np.abs(centres[:, 0] - x0), np.abs(centres[:, 0] - x1)),
            np.maximum(np.abs(centres[:, 1] - y0), np.abs(centres[:, 1] - y1)),
        )
        if np.any(far < reach):
            return np.zeros((0, 2))  # one disc covers the box
    out = [(x0, y0), (x0, y1), (x1, y0), (x1, y1)]
    out += edge_points(centres, reach, box)
    out += circle_pairs(centres, reach)
    points = np.array(out, dtype=float)
    inside = (
        (points[:, 0] >= x0 - FEASIBLE)
        & (points[:, 0] <= x1 + FEASIBLE)
        & (points[:, 1] >= y0 - FEASIBLE)
        & (points[:, 1] <= y1 + FEASIBLE)
    )
    points = points[inside]
    if len(reach) and len(points):
        gap = np.linalg.norm(points[:, None, :] - centres[None, :, :], axis=2) - reach
        points = points[(gap >= -1e-12).all(axis=1)]
    return np.clip(points, [x0, y0], [x1, y1])


def _hull(points: np.ndarray) -> np.ndarray:
    """The convex hull's vertices, counter-clockwise (Andrew's monotone chain); one or two
    points where the hull is a point or a segment."""
    pts = sorted({(float(x), float(y)) for x, y in points})
    if len(pts) <= 2:
        return np.array(pts)

    def chain(seq):
        out: list[tuple[float, float]] = []
        for p in seq:
            while len(out) >= 2 and _cross(out[-2], out[-1], p) <= 0:
                out.pop()
            out.append(p)
        return out[:-1]

    return np.array(chain(pts) + chain(reversed(pts)))


def _cross(o, a, b) -> float:
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def _edges(hull: np.ndarray) -> np.ndarray:
    """Rows ``(nx, ny, lower)``, ``n·p >= lower``, of the hull's edges that are not
    axis-aligned (those lie on its bounding box, which the columns' bounds hold), each moved
    out by :data:`HULL_SLACK`. A segment gives its line both ways."""
    if len(hull) < 2:
        return np.zeros((0, 3))
    a, b = hull, np.roll(hull, -1, axis=0)
    normal = np.stack([a[:, 1] - b[:, 1], b[:, 0] - a[:, 0]], axis=1)  # inward, counter-clockwise
    length = np.linalg.norm(normal, axis=1)
    keep = (
        (length > 0)
        & (np.abs(normal[:, 0]) > 1e-12 * length)
        & (np.abs(normal[:, 1]) > 1e-12 * length)
    )
    normal = normal[keep] / length[keep, None]
    lower = (normal * a[keep]).sum(axis=1) - HULL_SLACK
    return np.column_stack([normal, lower])


def _csr(parts: list[tuple[list[int], np.ndarray]]):
    """The node's rows as CSR arrays: each part's rows over its columns (two: a buffer's
    centre; four: a coupled pair's difference, ``n·(p_a − p_b)``)."""
    starts, index, value, lower = [], [], [], []
    at = 0
    for cols, rows in parts:
        m = len(rows)
        starts.append(at + len(cols) * np.arange(m))
        at += len(cols) * m
        index.append(np.tile(cols, m))
        coef = rows[:, :2] if len(cols) == 2 else np.concatenate([rows[:, :2], -rows[:, :2]], 1)
        value.append(coef.reshape(-1))
        lower.append(rows[:, 2])
    if not parts:
        empty = np.zeros(0)
        return np.zeros(0, np.int32), np.zeros(0, np.int32), empty, empty
    return (
        np.concatenate(starts).astype(np.int32),
        np.concatenate(index).astype(np.int32),
        np.concatenate(value),
        np.concatenate(lower),
    )
