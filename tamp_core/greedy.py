"""A greedy rearrangement: a skeleton that solves a dense tabletop rearrangement, found in
seconds, with no claim that it is shortest.

The loop's search is shortest first. On ten discs at density 0.6 it proves horizon after
horizon empty, one skeleton at a time, for minutes, and holds no plan while it does. This
module gives the loop a plan to hold meanwhile, its *incumbent* (:mod:`tamp_core.loop`). It
builds it the way rearrangement planners do (Gao et al., TRLB): an object whose goal is free
goes there; while none is, an object that blocks goals still to be reached is parked where
it blocks the fewest. The search is best first over such moves, each state scored by the
moves made plus a weight times a bound on the moves left, so it prefers short plans
without promising one; states that differ only by a few centimetres are one. Which dense
instance a search solves is chaotic in its weight and its cells, so several are made in
turn (:data:`SEARCHES`).

Geometry is the validator's footprints, kept :data:`CLEARANCE_M` apart; parking places are
looked for on a grid of :data:`GRID_M`. The skeleton is a proposal: the grounder grounds it
like any other (the buffer poses are its choice, not these) and the plan is validated. Where
the grounder runs out of time first, the search's own poses are a grounding too
(:meth:`Rearrangement.grounding`), feasible and validated like any, optimal in nothing.

It covers rearrangements (:func:`covers`): the ``op`` domain, every movable object with a
pose goal. The hand is ignored: where it would block something, the grounder refuses the
skeleton, and only the guess is lost.
"""

from __future__ import annotations

import heapq
import math
import time
from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass, field
from itertools import chain

import numpy as np

from tamp_core.domains import GroundedTask
from tamp_core.grounding import GroundedStep, Grounding, World
from tamp_core.model import Problem
from tamp_core.model.geometry import Circle, Pose, Primitive, Rect, footprint_bounds, intersects
from tamp_core.skeleton import Skeleton, SkeletonStep

CLEARANCE_M = 1e-4
"""The gap kept between footprints, ten times the optimization grounders' margin (1e-5 m):
a guess that the grounder must refuse for want of room is a guess wasted."""
GRID_M = 0.005
"""The spacing of the parking places tried: 5 mm, a fraction of an object's size."""
STATES = 20_000
"""The states one search expands before it gives up (at ten discs, D = 0.6: about 35 s);
the loop's time share for it (:data:`tamp_core.loop.INCUMBENT_SEARCH`) usually ends it first."""
PLACES = 3
"""The parking places tried for one object, each at least its size from the others."""
SLIDES = 8
"""The directions in which an object is tried slid aside."""
MOVE_M = 0.01
"""The least move a park makes (1 cm): a place nearer where the object stands is that place."""
SEARCHES = ((0.3, 2.0), (0.12, 2.0), (0.3, 5.0), (0.18, 3.0))
"""The searches made in turn, each with an equal share of the time left, until one finds a
plan: its *cell* and its *weight*.

Two states are one where every object stands in the same cell of a grid, the cell this
fraction of the smallest object's size: slides and parks a few centimetres apart are the same
situation, and a search that tells them apart spends its states on near copies. The weight is
how much the bound on the moves left weighs against the moves made: above 1, a greedier
search that finds a plan sooner and a longer one. Which dense instances a search solves is
chaotic in both (at D = 0.6, n = 10, seed 7 falls to weight 5 in 4 s and to no search of
weight 2 in 30 s; seed 108 to cells of 0.12 in 8 s, to none of 0.18 or 0.3), so the
portfolio, chosen on seeds 0-9 and 100-109, found plans on all 20 within 54 s, and on 18
of the fresh seeds 200-219, where the two searches of cells 0.3 and 0.18 of weight 2 found
17 and 15 within 27 s (docs: design notes, greedy-incumbent)."""

OP_ACTIONS = ("pick", "pick-buffer", "place", "place-buffer")

_ANGLES = np.linspace(0.0, 2 * np.pi, SLIDES, endpoint=False)
_COSINES, _SINES = np.cos(_ANGLES), np.sin(_ANGLES)

Poses = tuple[tuple[str, Pose], ...]
"""A state of the search: every object's pose, in the problem's order."""


@dataclass(frozen=True)
class Move:
    """One pick and place: ``obj`` from its start or from a buffer, to its goal or a buffer,
    the pose ``to``."""

    obj: str
    from_start: bool
    to_goal: bool
    to: Pose

    def actions(self) -> tuple[str, str]:
        pick = "pick" if self.from_start else "pick-buffer"
        place = "place" if self.to_goal else "place-buffer"
        return f"{pick}({self.obj})", f"{place}({self.obj})"


def covers(problem: Problem, task: GroundedTask) -> bool:
    """Whether the problem is a rearrangement this module plans: the ``op`` domain's actions,
    every goal a pose, and every movable object with a goal."""
    schemas = {a.name.split("(")[0] for a in task.actions}
    if problem.domain != "op" or not set(OP_ACTIONS) <= schemas:
        return False
    goals = {g.object for g in problem.goals if g.object is not None and g.pose is not None}
    if len(goals) != len(problem.goals):
        return False
    return all(o.name in goals for o in problem.objects if o.movable)


@dataclass(frozen=True)
class Rearrangement:
    """A plan of moves that brings every object to its goal, and its skeleton (two steps a
    move, the pick and the place)."""

    skeleton: Skeleton
    moves: tuple[Move, ...]

    def grounding(self, problem: Problem) -> Grounding:
        """The moves' own poses as a grounding: each object grasped where it stands with the
        hand over it, unturned, and released at the move's pose, the hand turned by the
        quarter turns from the object's turn to the pose's (the nearest: a disc looks the same
        at any). The footprints stay :data:`CLEARANCE_M` apart, so with a hand that blocks
        nothing the validator accepts it; a hand that blocks is the motion check's and the
        validator's to refuse. Nothing was optimized: it has no objective."""
        world = World.initial(problem)
        steps: list[GroundedStep] = []
        picks, places = self.skeleton.steps[::2], self.skeleton.steps[1::2]
        for move, pick, place in zip(self.moves, picks, places, strict=True):
            x, y, theta = world.poses[move.obj]
            steps.append(_step(pick, (x, y, 0.0), world.poses[move.obj]))
            world = world.apply(steps[-1])
            turns = round((move.to[2] - theta) / (math.pi / 2))
            hand = (move.to[0], move.to[1], turns * math.pi / 2)
            steps.append(_step(place, hand, world.released_pose(move.obj, hand)))
            world = world.apply(steps[-1])
        return Grounding(tuple(steps))


def _step(sk: SkeletonStep, hand: Pose, pose: Pose) -> GroundedStep:
    role = sk.role
    return GroundedStep(sk.step, sk.action.name, role.object, role.kind, role.location, hand, pose)


def greedy_rearrangement(
    problem: Problem, task: GroundedTask, until: float
) -> Rearrangement | None:
    """A rearrangement that brings every object to its goal, or None: the problem is not one
    :func:`covers`, or the search ran out of states or of time (``until``, a
    :func:`time.monotonic` time)."""
    if not covers(problem, task):
        return None
    moves = _portfolio(problem, until)
    if moves is None:
        return None
    names = [name for move in moves for name in move.actions()]
    try:
        return Rearrangement(Skeleton.from_actions(task, names), tuple(moves))
    except ValueError:  # a domain named op whose actions do not mean what ours do
        return None


def _portfolio(problem: Problem, until: float) -> list[Move] | None:
    """The moves of the first of the searches of :data:`SEARCHES` that finds a plan, each
    given an equal share of the time left (one that ends early leaves its share to the
    rest); None if none does."""
    size = min(_size(problem, o.name) for o in problem.objects if o.movable)
    for i, (cell, weight) in enumerate(SEARCHES):
        share = (until - time.monotonic()) / (len(SEARCHES) - i)
        moves = _Search(problem, time.monotonic() + share, cell * size, weight).moves()
        if moves is not None:
            return moves
    return None


@dataclass(order=True)
class _Node:
    score: float
    made: int
    tie: int
    poses: Poses = field(compare=False)
    pending: tuple[str, ...] = field(compare=False)
    path: tuple[Move, ...] = field(compare=False)


class _Search:
    """Best first over moves from the start poses; see the module docstring."""

    def __init__(self, problem: Problem, until: float, cell: float, weight: float) -> None:
        self.problem, self.until, self.cell, self.weight = problem, until, cell, weight
        self.starts = problem.start_poses
        self.goals = {g.object: g.pose for g in problem.goals if g.object and g.pose}
        self.movable = [o.name for o in problem.objects if o.movable]
        self._footprints: dict[tuple[str, Pose], list[Primitive]] = {}
        self._masks: dict[tuple[Primitive, Primitive | None], np.ndarray] = {}
        self._blocks: dict[tuple[Primitive, Primitive], np.ndarray] = {}
        self._covering: dict[tuple[str, Pose], frozenset[str]] = {}
        self._coverage: dict[tuple[tuple[Primitive, ...], tuple[Primitive, ...]], np.ndarray] = {}
        x0, y0, x1, y1 = problem.table.region.bounds()
        left, below, right, above = (m - 1e-9 for m in self._insets())
        xs = np.arange(x0, x1 + GRID_M / 2, GRID_M)
        ys = np.arange(y0, y1 + GRID_M / 2, GRID_M)
        xs = xs[(xs - x0 >= left) & (x1 - xs >= right)]
        ys = ys[(ys - y0 >= below) & (y1 - ys >= above)]
        self.gx, self.gy = np.meshgrid(xs, ys, indexing="ij")

    def _insets(self) -> tuple[float, float, float, float]:
        """How far inside the table's left, lower, right and upper edges every object's
        origin stays wherever it stands on the table: per side, the least distance from an
        object's origin out to that side of the box around its footprint (zero where the
        origin lies beyond it). The grid leaves out that rim, where nothing fits: at D = 0.6
        about half of it."""
        boxes = [
            footprint_bounds(self.problem.by_name[obj].footprint((0.0, 0.0, theta)))
            for obj in self.movable
            for theta in {self.starts[obj][2], self.goals[obj][2]}
        ]
        left, below = (max(0.0, min(-b[k] for b in boxes)) for k in (0, 1))
        right, above = (max(0.0, min(b[k] for b in boxes)) for k in (2, 3))
        return left, below, right, above

    def moves(self) -> list[Move] | None:
        """The moves of the first plan found; None when the states or the time ran out."""
        poses = tuple(self.starts.items())
        pending = tuple(o for o in self.movable if self.starts[o] != self.goals[o])
        frontier = [_Node(self._estimate(dict(poses), pending), 0, 0, poses, pending, ())]
        seen: set[tuple[tuple[int, int], ...]] = set()
        ties = 0
        while frontier and len(seen) < STATES and time.monotonic() < self.until:
            node = heapq.heappop(frontier)
            if not node.pending:
                return list(node.path)
            cells = tuple(
                (round(x / self.cell), round(y / self.cell)) for _, (x, y, _) in node.poses
            )
            if cells in seen:
                continue
            seen.add(cells)
            pose = dict(node.poses)
            blocked = self._blocked(pose)
            for obj, target in self._options(pose, node.pending, blocked):
                home = target == self.goals[obj]
                move = Move(obj, pose[obj] == self.starts[obj], home, target)
                after = {**pose, obj: target}
                rest = tuple(o for o in node.pending if o != obj) if home else node.pending
                ties += 1
                left = self._left(blocked, (obj, pose[obj], target), rest)
                score = node.made + 1 + self.weight * left
                heapq.heappush(
                    frontier,
                    _Node(
                        score, node.made + 1, ties, tuple(after.items()), rest, (*node.path, move)
                    ),
                )
        return None

    def _estimate(self, pose: dict[str, Pose], pending: tuple[str, ...]) -> int:
        """Moves still needed at least: one per pending object, and one more for each whose
        goal is covered now (it, or what covers it, must move first)."""
        blocked = self._blocked(pose)
        return len(pending) + sum(blocked[o] > 0 for o in pending)

    def _left(
        self, blocked: Counter[str], move: tuple[str, Pose, Pose], pending: tuple[str, ...]
    ) -> int:
        """:meth:`_estimate` of the state after ``move`` (the object, where it stands, where it
        goes), from ``blocked`` before it: only what the moved object covers changes."""
        obj, was, to = move
        leaves, comes = self._covers(obj, was), self._covers(obj, to)
        return len(pending) + sum(blocked[o] - (o in leaves) + (o in comes) > 0 for o in pending)

    def _options(
        self, pose: dict[str, Pose], pending: tuple[str, ...], blocked: Counter[str]
    ) -> Iterator[tuple[str, Pose]]:
        """Objects whose goal is free, parked ones first (each one home frees a place); then
        parks of the objects that cover pending goals, the parks that free most goals first.
        ``blocked`` is :meth:`_blocked` of ``pose``."""
        homes = [o for o in pending if not blocked[o]]
        homes.sort(key=lambda o: pose[o] == self.starts[o])
        yield from ((o, self.goals[o]) for o in homes)
        goal_parts = {o: self._parts(o, self.goals[o]) for o in pending}
        covering = {
            obj: len(self._covers(obj, pose[obj]).intersection(pending))
            for obj in self.movable
            if obj in pending or obj not in self.goals  # one at its goal stays, for good
        }
        parks = []
        counts: dict[Primitive, np.ndarray] = {}
        for obj in sorted((o for o in covering if covering[o]), key=lambda o: -covering[o]):
            goals = [p for o, parts in goal_parts.items() if o != obj for p in parts]
            places = self._free_places(pose, obj, goals, covering[obj], counts)
            parks += [(obj, place) for place in places]
        parks.sort(key=lambda park: -self._freed(pose, park, pending, blocked))
        yield from parks

    def _freed(
        self,
        pose: dict[str, Pose],
        park: tuple[str, Pose],
        pending: tuple[str, ...],
        blocked: Counter[str],
    ) -> int:
        """How many pending goals are free once ``park`` is made: a look one move ahead, from
        ``blocked`` (:meth:`_blocked` of ``pose``) less what the parked object covers where
        it stands, plus what it covers where it goes."""
        obj, place = park
        leaves, comes = self._covers(obj, pose[obj]), self._covers(obj, place)
        return sum(blocked[o] - (o in leaves) + (o in comes) == 0 for o in pending if o != obj)

    def _parts(self, obj: str, pose: Pose) -> list[Primitive]:
        key = (obj, pose)
        if key not in self._footprints:
            self._footprints[key] = [p for p, _ in self.problem.by_name[obj].footprint(pose)]
        return self._footprints[key]

    def _blocked(self, pose: dict[str, Pose]) -> Counter[str]:
        """How many objects cover each object's goal in ``pose`` (none: its goal is free). A
        count per state, once, where each question of a goal asked every object again: most
        of the search's time at D = 0.6."""
        return Counter(chain.from_iterable(self._covers(o, at) for o, at in pose.items()))

    def _covers(self, other: str, at: Pose) -> frozenset[str]:
        """The objects whose goals ``other`` standing ``at`` covers (its own aside); kept, as
        every state asks it again of the objects that did not move."""
        key = (other, at)
        if key not in self._covering:
            mine = self._parts(other, at)
            self._covering[key] = frozenset(
                o for o, g in self.goals.items() if o != other and _overlap(self._parts(o, g), mine)
            )
        return self._covering[key]

    def _mask(self, part: Primitive, other: Primitive | None) -> np.ndarray:
        """Where ``part``, moved by each grid offset, keeps clear of ``other`` (None: where the
        table holds it); kept, since objects move one at a time and most masks recur."""
        key = (part, other)
        if key not in self._masks:
            if other is None:
                self._masks[key] = _inside(part, self.gx, self.gy, self.problem.table.region)
            else:
                self._masks[key] = _apart(part, self.gx, self.gy, other, CLEARANCE_M)
        return self._masks[key]

    def _covered(self, local: tuple[Primitive, ...], goals: tuple[Primitive, ...]) -> np.ndarray:
        """How many of ``goals`` the object of footprint ``local`` covers at each grid offset;
        kept, since the goals still to be reached change only when an object gets home."""
        key = (local, goals)
        if key not in self._coverage:
            covered = np.zeros(self.gx.shape, dtype=np.int32)
            for part in local:
                for prim in goals:
                    covered += ~self._mask(part, prim)
            self._coverage[key] = covered
        return self._coverage[key]

    def _free_places(
        self,
        pose: dict[str, Pose],
        obj: str,
        goals: list[Primitive],
        covering: int,
        counts: dict[Primitive, np.ndarray],
    ) -> list[Pose]:
        """Where ``obj`` may be parked: up to :data:`PLACES` free places that cover the fewest
        of ``goals``, the nearest first, each at least the object's size from the others;
        and the *slides*, the free place farthest in each of :data:`SLIDES` directions that
        covers no more than the ``covering`` it covers now (in a dense arrangement, room for
        the next park is made by sliding objects aside). None within :data:`MOVE_M` of where
        it stands: that move would change nothing. ``counts`` is :meth:`_free`'s, for
        ``pose``."""
        x0, y0, theta = pose[obj]
        local = self._parts(obj, (0.0, 0.0, theta))
        # the free offsets, few in a dense arrangement
        at = np.flatnonzero(self._free(pose, obj, local, counts))
        dx, dy = self.gx.flat[at] - x0, self.gy.flat[at] - y0
        away = np.hypot(dx, dy)
        keep = away >= MOVE_M
        at, dx, dy, away = at[keep], dx[keep], dy[keep], away[keep]
        if not len(at):
            return []
        covered = self._covered(tuple(local), tuple(goals)).flat[at]
        size = max(max(b[2] - b[0], b[3] - b[1]) for b in map(_bounds, local))
        places: list[Pose] = []

        def add(k: int, apart: float) -> None:
            x, y = x0 + float(dx[k]), y0 + float(dy[k])
            if all(math.hypot(x - px, y - py) >= apart for px, py, _ in places):
                places.append((x, y, theta))

        score = covered * 10.0 + away
        for _ in range(PLACES):
            k = int(np.argmin(score))
            if not np.isfinite(score[k]):
                break
            add(k, 0.0)
            score = np.where(np.hypot(dx - dx[k], dy - dy[k]) >= size, score, np.inf)
        slidable = covered <= covering
        if slidable.any():
            reach = np.outer(_COSINES, dx) + np.outer(_SINES, dy)
            for k in np.argmax(np.where(slidable, reach, -np.inf), axis=1):
                add(int(k), MOVE_M)
        return places

    def _free(
        self,
        pose: dict[str, Pose],
        obj: str,
        local: list[Primitive],
        counts: dict[Primitive, np.ndarray],
    ) -> np.ndarray:
        """The grid offsets where ``obj``, of footprint ``local``, lies on the table and clear
        of every other object in ``pose``. ``counts`` keeps, per part, by how many of all the
        objects' primitives each offset is blocked, so that each object asks only its own
        back out: a sum per state where each object asked all the others again."""
        free = np.ones(self.gx.shape, dtype=bool)
        for part in local:
            if part not in counts:
                prims = (prim for other, at in pose.items() for prim in self._parts(other, at))
                counts[part] = np.add.reduce([self._block(part, prim) for prim in prims])
            own = sum(self._block(part, prim) for prim in self._parts(obj, pose[obj]))
            free &= self._mask(part, None) & (counts[part] == own)
        return free

    def _block(self, part: Primitive, other: Primitive) -> np.ndarray:
        """Where ``part``, moved by each grid offset, comes within the gap of ``other``: 1, else
        0 (:meth:`_mask`, negated and kept for :meth:`_free`'s sums)."""
        key = (part, other)
        if key not in self._blocks:
            self._blocks[key] = (~self._mask(part, other)).astype(np.int16)
        return self._blocks[key]


def _size(problem: Problem, obj: str) -> float:
    """The larger side of the box around ``obj``'s footprint at its start."""
    boxes = [_bounds(p) for p, _ in problem.by_name[obj].footprint(problem.start_pose(obj))]
    width = max(b[2] for b in boxes) - min(b[0] for b in boxes)
    depth = max(b[3] for b in boxes) - min(b[1] for b in boxes)
    return max(width, depth)


def _overlap(these: list[Primitive], those: list[Primitive]) -> bool:
    return any(intersects(a, b, tol=-CLEARANCE_M) for a in these for b in those)


def _bounds(prim: Primitive) -> tuple[float, float, float, float]:
    if isinstance(prim, Circle):
        return prim.cx - prim.r, prim.cy - prim.r, prim.cx + prim.r, prim.cy + prim.r
    return prim.bounds()


def _inside(part: Primitive, gx: np.ndarray, gy: np.ndarray, table: Rect) -> np.ndarray:
    """Where ``part``, moved by each grid offset, lies on the table."""
    x0, y0, x1, y1 = table.bounds()
    hx, hy = (part.r, part.r) if isinstance(part, Circle) else (part.w / 2, part.d / 2)
    cx, cy = gx + part.cx, gy + part.cy
    inside: np.ndarray = (cx - hx >= x0) & (cx + hx <= x1) & (cy - hy >= y0) & (cy + hy <= y1)
    return inside


def _apart(
    part: Primitive, gx: np.ndarray, gy: np.ndarray, other: Primitive, gap: float
) -> np.ndarray:
    """Where ``part``, moved by each grid offset, stays at least ``gap`` clear of ``other``."""
    cx, cy = gx + part.cx, gy + part.cy
    apart: np.ndarray
    if isinstance(part, Circle) and isinstance(other, Circle):
        apart = np.hypot(cx - other.cx, cy - other.cy) >= part.r + other.r + gap
    elif isinstance(part, Rect) and isinstance(other, Rect):
        apart = (np.abs(cx - other.cx) >= (part.w + other.w) / 2 + gap) | (
            np.abs(cy - other.cy) >= (part.d + other.d) / 2 + gap
        )
    else:
        circle, rect = (part, other) if isinstance(part, Circle) else (other, part)
        assert isinstance(circle, Circle) and isinstance(rect, Rect)
        ccx, ccy = (cx, cy) if circle is part else (circle.cx, circle.cy)
        rcx, rcy = (cx, cy) if rect is part else (rect.cx, rect.cy)
        dx = np.maximum(np.abs(ccx - rcx) - rect.w / 2, 0.0)
        dy = np.maximum(np.abs(ccy - rcy) - rect.d / 2, 0.0)
        apart = np.hypot(dx, dy) >= circle.r + gap
    return np.asarray(apart, dtype=bool)
