"""Lone buffers of round objects, placed exactly by enumeration instead of spatial branching.

With a hand that blocks nothing (suction, ``primitives: []``) and objects that are single
discs centred on their pose, a skeleton's circle program falls apart into one small program
per buffer placement: the buffer's centre ``p`` (two variables) must stay inside a box and
outside discs of radius ``reach`` around the fixed poses it meets, and it costs the sum of
the squared hand moves into and out of it, ``Σ |p − a_i|²  =  m·|p − c|² + const`` with ``c``
the anchors' mean. So its optimum is the feasible point nearest to ``c``, a question of plane
geometry.

That point is exact to enumerate. A nearest point of a closed set bounded by circles and
lines is ``c`` itself, or lies on one boundary curve where the gradient is normal to it (the
radial projection of ``c`` on a circle, the foot of ``c`` on an edge), or on two at once (an
intersection of two circles, of a circle and an edge, a corner): finitely many candidates, and
no candidate feasible means the placement is infeasible. On TRLB's discs SCIP needed 0.2–1.5
s per program and up to a minute to prove one buffer infeasible (spatial branching on the
reverse-convex rows); the enumeration takes milliseconds, and a deletion filter on it gives an
IIS of the buffer's groups in as little.

Two buffers that stand at once are coupled (their centres apart). If the programs' optima
keep every coupling they are the whole program's optimum; where they do not, or a move goes
from one buffer to another (its cost joins two programs), the solver decides once.
Infeasibility stays geometric (:meth:`LonePoints.feasible`): two coupled buffers can stand
apart exactly when two of their candidates do, and only components of three or more that no
candidates settle go to SCIP, as a program over their own centres.

It applies only where the decomposition is exact; everything else goes to the solver as
before (:func:`lone_points` returns None): a group over more than two buffers, a hand with
primitives, a box or an off-centre disc, the L1 objective, tower
regions.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np
import pyomo.environ as pyo

from tamp_core.model import Circle, Problem
from tamp_grounder_opt.backends import Point, points_apart
from tamp_grounder_opt.formulation.model import MARGIN_M, GroundingModel, Group

EPS = 1e-9
"""Slack on feasibility of a candidate: far below the program's own clearance (``MARGIN_M``,
1e-5 m), which the discs' ``reach`` already holds."""
DESCENT_ROUNDS = 50
"""At most this many rounds of :meth:`LonePoints.descend` (each moves every buffer once)."""
DESCENT_GAIN = 1e-9
"""A round of the descent that lowers the cost by less than this fraction ends it."""
RULES = {"object-overlap", "table-region", "goal"}
"""The groups a lone buffer has: its region, and the objects it must clear."""


@dataclass(frozen=True)
class Disc:
    """The buffer's centre must stay at least ``reach`` from ``(x, y)`` (``group``'s row)."""

    group: Group
    x: float
    y: float
    reach: float


@dataclass
class PointProgram:
    """One buffer placement: its centre in ``bounds`` (the variables' bounds), in ``inner``
    too while ``region`` is active, clear of ``discs``; costing ``Σ w |p − a|²`` over
    ``anchors``."""

    step: int
    bounds: tuple[float, float, float, float]
    region: Group
    inner: tuple[float, float, float, float]
    discs: list[Disc] = field(default_factory=list)
    anchors: list[tuple[float, float, float]] = field(default_factory=list)
    """(x, y, weight) of the fixed end of each move into or out of the buffer."""

    def groups(self) -> list[Group]:
        return [self.region, *(d.group for d in self.discs)]

    def solve(self, active: Sequence[Group] | None = None) -> tuple[float, float] | None:
        """The optimal centre with ``active`` groups (all: None), or None: infeasible."""
        found = self.feasible_points(active)
        if found is None:
            return None
        target, cand = found
        best = cand[np.argmin(np.linalg.norm(cand - target, axis=1))]
        x0, x1, y0, y1 = self._box(set(self.groups() if active is None else active))
        return float(np.clip(best[0], x0, x1)), float(np.clip(best[1], y0, y1))

    def _box(self, on: set[Group]) -> tuple[float, float, float, float]:
        return self.inner if self.region in on else self.bounds

    def feasible_points(
        self, active: Sequence[Group] | None = None
    ) -> tuple[np.ndarray, np.ndarray] | None:
        """The target and every feasible candidate point with ``active`` groups (all:
        None); None when there is none, which proves the placement infeasible. The
        candidates are the optimum's (see :func:`_candidates`): the nearest to the target
        is the optimum, and the rest (corners of the feasible region) are spread over it."""
        on = set(self.groups() if active is None else active)
        x0, x1, y0, y1 = self._box(on)
        if x0 > x1 + EPS or y0 > y1 + EPS:
            return None
        discs = [d for d in self.discs if d.group in on]
        target = self._target((x0, x1, y0, y1))
        centres = np.array([(d.x, d.y) for d in discs]).reshape(-1, 2)
        reach = np.array([d.reach for d in discs])
        cand = _candidates(target, centres, reach, (x0, x1, y0, y1))
        inside = (
            (cand[:, 0] >= x0 - EPS)
            & (cand[:, 0] <= x1 + EPS)
            & (cand[:, 1] >= y0 - EPS)
            & (cand[:, 1] <= y1 + EPS)
        )
        cand = cand[inside]
        if len(discs) and len(cand):
            gaps = np.linalg.norm(cand[:, None, :] - centres[None, :, :], axis=2) - reach
            cand = cand[(gaps >= -EPS).all(axis=1)]
        if not len(cand):
            return None
        return target, np.clip(cand, [x0, y0], [x1, y1])

    def _target(self, box) -> np.ndarray:
        """The weighted mean of the anchors (the box's centre when there is none: then any
        feasible point is optimal)."""
        weight = sum(w for _, _, w in self.anchors)
        if weight <= 0:
            return np.array([(box[0] + box[1]) / 2, (box[2] + box[3]) / 2])
        return np.array(
            [
                sum(x * w for x, _, w in self.anchors) / weight,
                sum(y * w for _, y, w in self.anchors) / weight,
            ]
        )

    def cost(self, p: tuple[float, float]) -> float:
        return sum(w * ((p[0] - x) ** 2 + (p[1] - y) ** 2) for x, y, w in self.anchors)

    def iis(self) -> list[Group]:
        """An irreducible infeasible subset of the groups (a deletion filter; the program
        must be infeasible with all of them)."""
        kept = self.groups()
        for g in list(kept):
            trial = [h for h in kept if h != g]
            if self.solve(trial) is None:
                kept = trial
        return kept


def _candidates(target, centres, reach, box) -> np.ndarray:
    """Every point where the distance to ``target`` can be least over the region: the target,
    its projections on each circle and edge, and the pairwise intersections of circles and
    edges (corners included)."""
    x0, x1, y0, y1 = box
    tx, ty = target
    out = [target, (x0, ty), (x1, ty), (tx, y0), (tx, y1)]
    out += [(x, y) for x in (x0, x1) for y in (y0, y1)]
    for (cx, cy), r in zip(centres, reach, strict=True):
        dx, dy = tx - cx, ty - cy
        norm = math.hypot(dx, dy)
        if norm > 1e-12:
            out += [
                (cx + r * dx / norm, cy + r * dy / norm),
                (cx - r * dx / norm, cy - r * dy / norm),
            ]
        else:  # the target at the centre: every point of the circle is as near
            out += [(cx + r, cy), (cx - r, cy), (cx, cy + r), (cx, cy - r)]
    out += edge_points(centres, reach, box)
    out += circle_pairs(centres, reach)
    return np.array(out, dtype=float).reshape(-1, 2)


def edge_points(centres, reach, box) -> list[tuple[float, float]]:
    """Where each circle meets the lines of the box's edges (also the vertices of
    :mod:`.hulls`)."""
    x0, x1, y0, y1 = box
    out: list[tuple[float, float]] = []
    for (cx, cy), r in zip(centres, reach, strict=True):
        for x in (x0, x1):
            h = r * r - (x - cx) ** 2
            if h >= 0:
                out += [(x, cy + math.sqrt(h)), (x, cy - math.sqrt(h))]
        for y in (y0, y1):
            h = r * r - (y - cy) ** 2
            if h >= 0:
                out += [(cx + math.sqrt(h), y), (cx - math.sqrt(h), y)]
    return out


def circle_pairs(centres: np.ndarray, reach: np.ndarray) -> list[tuple[float, float]]:
    """The intersection points of every pair of circles (also the vertices of
    :mod:`.hulls`)."""
    n = len(reach)
    if n < 2:
        return []
    i, j = np.triu_indices(n, 1)
    d_vec = centres[j] - centres[i]
    d = np.linalg.norm(d_vec, axis=1)
    ri, rj = reach[i], reach[j]
    ok = (d > 1e-12) & (d <= ri + rj) & (d >= np.abs(ri - rj))
    d_vec, d, ri, rj, base = d_vec[ok], d[ok], ri[ok], rj[ok], centres[i][ok]
    a = (ri**2 - rj**2 + d**2) / (2 * d)
    h = np.sqrt(np.maximum(ri**2 - a**2, 0.0))
    unit = d_vec / d[:, None]
    mid = base + a[:, None] * unit
    normal = np.stack([-unit[:, 1], unit[:, 0]], axis=1)
    points = np.concatenate([mid + h[:, None] * normal, mid - h[:, None] * normal])
    return [tuple(p) for p in points]


def lone_points(problem: Problem, gm: GroundingModel, objective: str) -> LonePoints | None:
    """The programs of ``gm``'s buffers when they are independent discs (see the module),
    else None."""
    if objective != "squared" or problem.hand.primitives:
        return None
    radius: dict[str, float] = {}
    for o in problem.objects:
        if len(o.parts) != 1 or not isinstance(o.parts[0].primitive, Circle):
            return None
        c = o.parts[0].primitive
        if c.cx != 0 or c.cy != 0:
            return None
        radius[o.name] = c.r
    programs: dict[int, PointProgram] = {}
    couplings: list[Coupling] = []
    for group, buffers in gm.buffers.items():
        if group.rule not in RULES or not 1 <= len(buffers) <= 2:
            return None
        if len(buffers) == 2 and group.rule != "object-overlap":
            return None
    for group, buffers in gm.buffers.items():
        if group.rule != "object-overlap":
            (t,) = buffers
            program = _program(gm, problem, group, t, radius)
            if program is None or t in programs:
                return None
            programs[t] = program
    for group, buffers in gm.buffers.items():
        if group.rule != "object-overlap":
            continue
        if len(buffers) == 2:
            coupling = _coupling(gm, group, buffers)
            if coupling is None:
                return None
            couplings.append(coupling)
            continue
        (t,) = buffers
        disc = _disc(gm, group, t)
        if disc is None or t not in programs:
            return None
        programs[t].discs.append(disc)
    joining = _anchors(gm, programs)
    if joining is None or any(t not in programs for c in couplings for t in c.steps):
        return None
    return LonePoints([programs[t] for t in sorted(programs)], couplings, tuple(joining))


@dataclass(frozen=True)
class Coupling:
    """Two buffers that stand at the same time: their centres at least ``reach`` apart."""

    group: Group
    steps: tuple[int, int]
    reach: float


@dataclass(frozen=True)
class LonePoints:
    """The buffers' programs, and the rows that join two of them (checked, not solved: if
    the programs' optima keep them, those optima are the whole program's)."""

    programs: list[PointProgram]
    couplings: list[Coupling]
    joins: tuple[tuple[int, int, float], ...] = ()
    """Moves from one buffer to another (the two buffers' steps, the move's weight): their
    cost joins two programs, so only the solver can say what is optimal (each program alone
    still says what is infeasible)."""

    @property
    def joining_moves(self) -> int:
        return len(self.joins)

    def least_cost(self) -> float | None:
        """A lower bound on the whole program's optimum: the sum of each program's optimum
        alone, the couplings and the joining moves left out (a relaxation); None when a
        program is infeasible."""
        optima = self._optima()
        if isinstance(optima, PointProgram):
            return None
        return sum(p.cost(c) for p, c in zip(self.programs, optima, strict=True))

    def descend(
        self, centres: Sequence[tuple[float, float]], deadline: float, rounds: int = DESCENT_ROUNDS
    ) -> list[tuple[float, float]]:
        """Better centres from feasible ``centres`` (one per program): each buffer in turn
        moved to its exact optimum with the others where they stand (their centres become
        discs it must clear and anchors of the moves that join them), until a round gains
        less than :data:`DESCENT_GAIN` or ``deadline`` passes. No step is dearer than where
        the buffer stood, which stays feasible, so the cost never rises: a local optimum
        (block coordinate descent), not a proof."""
        at = {p.step: c for p, c in zip(self.programs, centres, strict=True)}
        for _ in range(rounds):
            before = self.cost(at)
            for program in self.programs:
                moved = self._alone(program, at).solve()
                if moved is not None:
                    at[program.step] = moved
                if time.monotonic() >= deadline:
                    return [at[p.step] for p in self.programs]
            if before - self.cost(at) <= DESCENT_GAIN * max(1.0, before):
                break
        return [at[p.step] for p in self.programs]

    def _alone(self, program: PointProgram, at: dict[int, tuple[float, float]]) -> PointProgram:
        """``program`` with the other buffers fixed where ``at`` has them."""
        t = program.step
        discs = list(program.discs)
        for c in self.couplings:
            if t in c.steps:
                other = at[c.steps[1] if c.steps[0] == t else c.steps[0]]
                discs.append(Disc(c.group, other[0], other[1], c.reach))
        anchors = list(program.anchors)
        for a, b, weight in self.joins:
            if t in (a, b) and a != b:
                other = at[b if a == t else a]
                anchors.append((other[0], other[1], weight))
        return replace(program, discs=discs, anchors=anchors)

    def cost(self, at: dict[int, tuple[float, float]]) -> float:
        """The whole program's cost of the centres ``at``: each program's own moves and the
        moves that join two buffers."""
        own = sum(p.cost(at[p.step]) for p in self.programs)
        joined = sum(
            w * ((at[a][0] - at[b][0]) ** 2 + (at[a][1] - at[b][1]) ** 2) for a, b, w in self.joins
        )
        return own + joined

    def _optima(self) -> list[tuple[float, float]] | PointProgram:
        """Each program's optimum alone, or the first program that has none."""
        optima = []
        for program in self.programs:
            centre = program.solve()
            if centre is None:
                return program
            optima.append(centre)
        return optima

    def solve(self) -> tuple[str, list[tuple[float, float]] | PointProgram]:
        """``("optimal", centres)``; ``("infeasible", program)`` for a buffer that has no
        place; or ``("joined", [])`` when the optima break a coupling (the solver decides)."""
        solved = self._optima()
        if isinstance(solved, PointProgram):
            return "infeasible", solved
        if self.joining_moves:
            return "joined", []
        at = {p.step: c for p, c in zip(self.programs, solved, strict=True)}
        for c in self.couplings:
            (ax, ay), (bx, by) = at[c.steps[0]], at[c.steps[1]]
            if math.hypot(ax - bx, ay - by) < c.reach - EPS:
                return "joined", []
        return "optimal", solved

    def feasible(self, active: Sequence[Group], deadline: float | None = None) -> bool | None:
        """Whether the program with exactly the ``active`` groups is feasible, where plane
        geometry can tell (the IIS search asks the solver only where it cannot: None).

        False is exact: a buffer has no place (its enumeration is complete), or two
        coupled buffers have none apart (see :func:`_apart`). True is a certificate: a
        candidate of each buffer that keeps every active coupling. Three or more coupled
        buffers without a certificate are decided by SCIP on their few variables alone
        (:func:`_solve_apart`). None: a group not of these programs, or past ``deadline``."""
        on = set(active)
        known = {g for p in self.programs for g in p.groups()} | {c.group for c in self.couplings}
        if on - known:
            return None
        points: dict[int, np.ndarray] = {}
        for program in self.programs:
            found = program.feasible_points([g for g in program.groups() if g in on])
            if found is None:
                return False
            points[program.step] = found[1]
        couplings = [c for c in self.couplings if c.group in on]
        answer, undecided = _apart(points, couplings)
        if answer is not None:
            return answer
        programs = {p.step: p for p in self.programs}
        for steps in undecided:
            inside = [c for c in couplings if c.steps[0] in steps]
            exact = _solve_apart([programs[t] for t in steps], inside, on, deadline)
            if exact is not True:
                return exact
        return True

    def parts(self, groups: Sequence[Group]) -> list[list[Group]] | None:
        """``groups`` split by the buffers they join (a buffer's own groups, and the
        couplings of a component), fewest first; None when a group is not of these
        programs. The parts are independent programs: an IIS lies within one of them."""
        at = {g: p.step for p in self.programs for g in p.groups()}
        coupled = {c.group: c for c in self.couplings}
        if any(g not in at and g not in coupled for g in groups):
            return None
        reach = {c.steps: c.reach for g in groups if (c := coupled.get(g)) is not None}
        part_of = {t: i for i, ts in enumerate(components(reach)) for t in ts}
        split: dict[object, list[Group]] = {}
        for g in groups:
            t = coupled[g].steps[0] if g in coupled else at[g]
            split.setdefault(part_of.get(t, ("alone", t)), []).append(g)
        return sorted(split.values(), key=len)

    def write(self, gm: GroundingModel, centres: list[tuple[float, float]]) -> float:
        """Set the buffers' variables to ``centres``; the programs' total cost."""
        for program, (x, y) in zip(self.programs, centres, strict=True):
            gm.model.find_component(f"x_{program.step}").set_value(x, skip_validation=True)
            gm.model.find_component(f"y_{program.step}").set_value(y, skip_validation=True)
        return sum(p.cost(c) for p, c in zip(self.programs, centres, strict=True))


SEARCH_NODES = 2_000
"""Candidates :func:`_search` tries for three or more coupled buffers before it leaves the
answer to SCIP (:func:`_solve_apart`)."""


def _apart(
    points: dict[int, np.ndarray], couplings: Sequence[Coupling]
) -> tuple[bool | None, list[list[int]]]:
    """Whether the coupled buffers have places that keep every coupling: True with a
    certificate among the candidates, False when proven impossible, None when undecided,
    with the components of three or more buffers left undecided.

    Buffers coupled in pairs only are exact. The feasible region of a buffer is a box less
    discs, whose boundary arcs bulge into it, so the extreme points of its convex hull are
    its vertices, all among the candidates; the distance of two points is convex, so its
    greatest value over two regions is reached at two vertices. Two buffers can stand
    ``reach`` apart, then, exactly when two candidates do; and a pair with no places apart
    proves the whole program infeasible. Three or more buffers in one coupled component,
    each pair of which has places, are searched for a certificate only."""
    reach: dict[tuple[int, int], float] = {}
    for c in couplings:
        key = (min(c.steps), max(c.steps))
        reach[key] = max(reach.get(key, 0.0), c.reach)
    for (a, b), r in reach.items():
        gap = np.linalg.norm(points[a][:, None, :] - points[b][None, :, :], axis=2)
        if not (gap >= r - EPS).any():
            return False, []  # these two alone have no places apart
    larger = [c for c in components(reach) if len(c) > 2]
    undecided = [c for c in larger if not _search(points, reach, c)]
    return (None if undecided else True), undecided


def _solve_apart(
    programs: list[PointProgram], couplings: list[Coupling], on: set[Group], deadline
) -> bool | None:
    """SCIP on the coupled buffers' centres alone: each in its box, clear of its active
    discs, the coupled ones apart (:func:`~tamp_grounder_opt.backends.points_apart`)."""
    points = {
        p.step: Point(p._box(on), [(d.x, d.y, d.reach) for d in p.discs if d.group in on])
        for p in programs
    }
    return points_apart(points, [(*c.steps, c.reach) for c in couplings], deadline)


def components(reach: dict[tuple[int, int], float]) -> list[list[int]]:
    """The connected components of the buffers joined by couplings (by any pairs: the keys;
    also :mod:`.hulls`'s parts)."""
    linked: dict[int, set[int]] = {}
    for a, b in reach:
        linked.setdefault(a, set()).add(b)
        linked.setdefault(b, set()).add(a)
    seen: set[int] = set()
    out = []
    for t in sorted(linked):
        if t in seen:
            continue
        stack, component = [t], []
        seen.add(t)
        while stack:
            u = stack.pop()
            component.append(u)
            for v in linked[u] - seen:
                seen.add(v)
                stack.append(v)
        out.append(sorted(component))
    return out


def _search(points, reach, steps: list[int]) -> bool:
    """A depth-first search for one candidate per buffer of ``steps`` that keeps every
    coupling among them, each choice filtering the next buffer's candidates (at most
    :data:`SEARCH_NODES` tried: False may mean only that the budget ran out)."""
    budget = [SEARCH_NODES]

    def place(i: int, chosen: dict[int, np.ndarray]) -> bool:
        if i == len(steps):
            return True
        t = steps[i]
        cand = points[t]
        for u, p in chosen.items():
            r = reach.get((min(t, u), max(t, u)))
            if r is not None:
                cand = cand[np.linalg.norm(cand - p, axis=1) >= r - EPS]
        for p in cand:
            budget[0] -= 1
            if budget[0] < 0:
                return False
            if place(i + 1, {**chosen, t: p}):
                return True
        return False

    return place(0, {})


def _coupling(gm: GroundingModel, group: Group, buffers: frozenset[int]) -> Coupling | None:
    pairs = gm.lazy.get(group)
    if not pairs or len(pairs) != 1:
        return None
    ((a, b),) = pairs
    if {a.base.buffer, b.base.buffer} != set(buffers):
        return None
    first, second = sorted(buffers)
    return Coupling(group, (first, second), a.local.r + b.local.r + MARGIN_M)


def _program(gm, problem, group: Group, t: int, radius) -> PointProgram | None:
    """The buffer at step ``t``: its variables' bounds, and the box its region's rows give."""
    x, y = gm.model.find_component(f"x_{t}"), gm.model.find_component(f"y_{t}")
    if x is None or y is None or group.step != t:
        return None
    r = radius[group.object]
    if group.rule == "goal":
        region = problem.goal_region(group.object)
        if region is None:
            return None
        rx0, ry0, rx1, ry1 = region.bounds()
    else:
        rx0, ry0, rx1, ry1 = problem.table.region.bounds()
    bounds = (float(x.lb), float(x.ub), float(y.lb), float(y.ub))
    inner = (
        max(bounds[0], rx0 + r),
        min(bounds[1], rx1 - r),
        max(bounds[2], ry0 + r),
        min(bounds[3], ry1 - r),
    )
    return PointProgram(t, bounds, group, inner)


def _disc(gm: GroundingModel, group: Group, t: int) -> Disc | None:
    """The one pair of ``group``: the buffer's disc against a fixed one."""
    pairs = gm.lazy.get(group)
    if not pairs or len(pairs) != 1:
        return None
    ((a, b),) = pairs
    fixed = b if a.base.buffer == t else a
    if fixed.base.buffer is not None or not fixed.base.fixed:
        return None
    (fx, fy) = fixed.centre()
    return Disc(group, float(fx), float(fy), a.local.r + b.local.r + MARGIN_M)


def _anchors(
    gm: GroundingModel, programs: dict[int, PointProgram]
) -> list[tuple[int, int, float]] | None:
    """Give each program the fixed ends of its moves; the moves that join two buffers (left
    to the solver: their buffers' steps and weight), or None when a move's buffer has no
    program."""
    joining = []
    for i, move in enumerate(gm.moves):
        if any(t not in programs for t in move.buffers):
            return None
        weight = float(pyo.value(gm.model.weight[i]))
        if len(move.buffers) != 1:
            a, b = gm.hand_at[move.step - 1], gm.hand_at[move.step]
            assert a is not None and b is not None  # two buffers: both ends are one
            joining.append((a, b, weight))
            continue
        (t,) = move.buffers
        ends = [gm.hand_at[move.step - 1], gm.hand_at[move.step]]
        if ends[0] == ends[1]:
            continue  # from the buffer to itself: no cost
        fixed = gm.hand[move.step - 1] if ends[0] is None else gm.hand[move.step]
        programs[t].anchors.append((float(fixed[0]), float(fixed[1]), weight))
    return joining
