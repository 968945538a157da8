"""The optimal-grounding program of the paper's Eq. 1 over one skeleton, in Pyomo.

Variables: a binary hand orientation ``b[t]`` (θ = b·π/2) at every grasp and release; a
position and an orientation parity for every buffer placement, and for every placement at a
region goal (a buffer confined to the region). Start and goal poses are constants, and so is
every fixed obstacle (``movable: false``): it stands at its start in every group. Every placed primitive is written as an affine function of these variables, which is
Eq. 4 of the paper: a quarter turn swaps a box's extents and turns the primitive's offset.

Constraints come in *groups*, the unit of the IIS: one group per pair of primitives that must
not intersect at one step (1a: the manipulated object against another object; 1b: a hand
primitive against an object that reaches above it), one per buffer placement for the table
region (and per placement at a region goal, for its region), one per goal release whose
orientation is forced. Persistence (1d) is by construction: an object keeps the same variables
until it is moved again.

A pair whose primitives have fixed positions depends on binaries only; it is written exactly as
no-good cuts over the combinations that overlap, which keeps the model small. A pair with a
buffer position becomes a big-M disjunction (AABB, Eq. 2) or a non-convex quadratic constraint
(circles, Eq. 3).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from typing import Literal

import pyomo.environ as pyo
from pyomo.core.expr.numeric_expr import LinearExpression, MonomialTermExpression

from tamp_core.grounding import Conflict, support_in
from tamp_core.model import TOLERANCE_M, Problem
from tamp_core.model.geometry import Circle, Primitive, Rect, intersects, quarter_turns
from tamp_core.model.problem import stack_bases
from tamp_core.rules import reaches_above, tower_regions
from tamp_core.skeleton import Skeleton
from tamp_grounder_opt.formulation.bounds import Anchor, Box

MARGIN_M = 1e-5
"""Clearance the program keeps between primitives, above the validator's 1e-6 m tolerance, so a
solver's feasibility tolerance can never turn into a reported intersection. Not kept from the
table's edge nor a goal region's (:meth:`ModelBuilder._inside`)."""

Shape = Literal["aabb", "circle"]


@dataclass(frozen=True)
class Group:
    """A set of constraints that the IIS keeps or drops as a whole."""

    step: int
    action: str
    object: str
    other: str | None
    rule: str  # object-overlap | hand-clearance | table-region | goal
    part: str = ""  # the hand primitive, for hand-clearance

    def conflict(self) -> Conflict:
        return Conflict(self.step, self.action, self.object, self.other, self.rule)


Scalar = float | pyo.Var | pyo.Expression


@dataclass
class Position:
    """Where an object stands from one step on: constants, or a buffer's variables."""

    x: Scalar
    y: Scalar
    parity: int | pyo.Var  # quarter turns mod 2 of the object's orientation
    location: str
    fixed: bool
    buffer: int | None = None
    """The step whose buffer variables decide this position (None: constants)."""


@dataclass
class Placed:
    """A local primitive placed at ``base`` turned by ``turn`` quarter turns (0/1, or a binary)."""

    base: Position
    local: Primitive
    turn: int | pyo.Var

    def binaries(self) -> list[pyo.Var]:
        return [] if isinstance(self.turn, int) else [self.turn]

    def numeric(self, turn_of: Callable[[pyo.Var], int]) -> Primitive:
        """The primitive in numbers, its binary turn (if any) valued by ``turn_of``: a
        combination being enumerated, or the solution the solver left."""
        turn = self.turn if isinstance(self.turn, int) else turn_of(self.turn)
        return place_at(self.local, _value(self.base.x), _value(self.base.y), turn)

    def centre(self) -> tuple[Scalar, Scalar]:
        p, t = self.local, self.turn
        return (self.base.x + (1 - t) * p.cx - t * p.cy, self.base.y + (1 - t) * p.cy + t * p.cx)

    def centre_range(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """Interval bounds of the centre over every value the variables may take."""
        p = self.local
        turns = (0, 1) if not isinstance(self.turn, int) else (self.turn,)
        ox = [(1 - t) * p.cx - t * p.cy for t in turns]
        oy = [(1 - t) * p.cy + t * p.cx for t in turns]
        (xl, xh), (yl, yh) = _range(self.base.x), _range(self.base.y)
        return (xl + min(ox), xh + max(ox)), (yl + min(oy), yh + max(oy))

    def half_range(self) -> tuple[tuple[float, float], tuple[float, float]]:
        p = self.local
        assert isinstance(p, Rect)
        if isinstance(self.turn, int):
            hx, hy = (p.w / 2, p.d / 2) if self.turn == 0 else (p.d / 2, p.w / 2)
            return (hx, hx), (hy, hy)
        lo, hi = min(p.w, p.d) / 2, max(p.w, p.d) / 2
        return (lo, hi), (lo, hi)

    def edges(self) -> tuple[Affine, Affine, Affine, Affine]:
        """The box's low and high x, low and high y, each affine in the base's position and
        the turn: the centre turns by ``t`` quarter turns and the extents swap."""
        p, t = self.local, self.turn
        assert isinstance(p, Rect)
        hw, hd = p.w / 2, p.d / 2
        x, y = Affine.of(self.base.x), Affine.of(self.base.y)
        turn_x, swap = -p.cx - p.cy, hd - hw  # what a quarter turn adds to x, to the x half
        turn_y = p.cx - p.cy
        return (
            x.plus(t, turn_x - swap, p.cx - hw),
            x.plus(t, turn_x + swap, p.cx + hw),
            y.plus(t, turn_y + swap, p.cy - hd),
            y.plus(t, turn_y - swap, p.cy + hd),
        )


@dataclass(frozen=True)
class Affine:
    """``const + Σ coefficient · variable``, kept in numbers until it becomes a row: Pyomo's
    operators build an expression tree node by node, which made the pairs' half-planes
    much of a program's build time."""

    const: float
    terms: tuple[tuple[pyo.Var, float], ...] = ()

    @staticmethod
    def of(value: float | pyo.Var) -> Affine:
        if isinstance(value, int | float):
            return Affine(float(value))
        return Affine(0.0, ((value, 1.0),))

    def plus(self, var: int | pyo.Var, coefficient: float, const: float = 0.0) -> Affine:
        """This plus ``coefficient · var`` (a 0/1 constant or a variable) plus ``const``."""
        if isinstance(var, int):
            return Affine(self.const + const + coefficient * var, self.terms)
        return Affine(self.const + const, (*self.terms, (var, coefficient)))

    def minus(self, other: Affine) -> Affine:
        negated = tuple((v, -c) for v, c in other.terms)
        return Affine(self.const - other.const, self.terms + negated)

    def expression(self):
        """The linear expression, a variable that appears twice counted once."""
        merged: dict[int, list] = {}
        for var, c in self.terms:
            entry = merged.setdefault(id(var), [var, 0.0])
            entry[1] += c
        args = [self.const] + [
            MonomialTermExpression((c, var)) for var, c in merged.values() if c != 0.0
        ]
        return LinearExpression(args)


def place_at(local: Primitive, x: float, y: float, turn: int) -> Primitive:
    cx = x + (1 - turn) * local.cx - turn * local.cy
    cy = y + (1 - turn) * local.cy + turn * local.cx
    if isinstance(local, Circle):
        return Circle(cx, cy, local.r)
    return Rect(cx, cy, *((local.w, local.d) if turn == 0 else (local.d, local.w)))


def as_shape(prim: Primitive, shape: Shape) -> Primitive:
    """A primitive in the model's shape: boxes exactly, or a conservative cover of the other."""
    if shape == "aabb" and isinstance(prim, Circle):
        return Rect(prim.cx, prim.cy, 2 * prim.r, 2 * prim.r)
    if shape == "circle" and isinstance(prim, Rect):
        return Circle(prim.cx, prim.cy, math.hypot(prim.w, prim.d) / 2)
    return prim


@dataclass(frozen=True)
class Move:
    """A hand move that the objective counts, into step ``step``; ``buffers`` are the buffer
    placements whose variables decide its ends."""

    step: int
    buffers: frozenset[int]


@dataclass
class GroundingModel:
    """The Pyomo model of one skeleton, with its groups and the variables to read back."""

    model: pyo.ConcreteModel
    groups: dict[Group, pyo.Block]
    constant_conflicts: list[Group]
    hand: dict[int, tuple[Scalar, Scalar, int | pyo.Var]] = field(default_factory=dict)
    buffers: dict[Group, frozenset[int]] = field(default_factory=dict)
    """The buffer placements whose variables each group involves (empty: binaries only)."""
    moves: list[Move] = field(default_factory=list)
    costs: list = field(default_factory=list)
    """Each move's cost as an expression (``moves[i]`` costs ``costs[i]``); the objective is
    their sum weighted by the mutable ``model.weight`` (1 each; a relaxation sets some to 0)."""
    solver: object = None
    """The persistent solver interface that holds this model, once it has been solved."""
    solver_name: str | None = None
    """Which solver that is (None: the grounder's ``solver`` option)."""
    hand_at: dict[int, int | None] = field(default_factory=dict)
    """Per step, the buffer placement whose variables decide the hand's position (or None)."""
    start: GroundingModel | None = None
    """A solved model of the same skeleton whose grounding every solve of this one starts
    from (:mod:`tamp_grounder_opt.search.warmstart`)."""
    forbids: dict[tuple[int, int], Group] = field(default_factory=dict)
    """(binary's id, value) -> a group that forbids that value of that binary by itself."""
    boxes: dict[int, Box] | None = None
    """The boxes it was built within (None: the table): the same build again is the same
    program, with the same variables' names (a raced proof's answer is loaded into it)."""

    def turns(self) -> dict[int, tuple[int, ...]]:
        """Per step, the hand's turns that no group over fixed poses forbids by itself."""
        out = {}
        for t in self.hand:
            b = self.model.b[t]
            allowed = tuple(v for v in (0, 1) if (id(b), v) not in self.forbids)
            if len(allowed) < 2:
                out[t] = allowed
        return out

    def unary_conflict(self) -> list[Group] | None:
        """Two groups that forbid both values of one binary: an IIS found without a solve."""
        for (key, value), group in self.forbids.items():
            other = self.forbids.get((key, 1 - value))
            if other is not None:
                return [group, other]
        return None

    empty: list[Group] = field(default_factory=list)
    """Groups that no values within the buffers' bounds satisfy (bounds tighter than the
    table's only: over the whole table they are constant conflicts)."""
    apart: dict[Group, tuple[Placed, Placed]] = field(default_factory=dict)
    """Groups over a variable position that keep exactly two boxes apart, with the boxes:
    what CP-SAT's packings are made of (:mod:`tamp_grounder_opt.search.packing`)."""
    lazy: dict[Group, list[tuple[Placed, Placed]]] = field(default_factory=dict)
    """Groups over variable positions, with their primitive pairs: they can start inactive and
    be switched on when a solution violates them (see :meth:`violated`)."""

    def violated(self) -> list[Group]:
        """Inactive lazy groups that the current solution violates (or comes within half the
        margin of), by direct geometry on the solution's values."""
        out = []
        for group, pairs in self.lazy.items():
            if self.groups[group].active:
                continue
            if any(
                intersects(a.numeric(_solved), b.numeric(_solved), tol=-MARGIN_M / 2)
                for a, b in pairs
            ):
                out.append(group)
        return out

    def hand_pose(self, step: int) -> tuple[float, float, float]:
        x, y, b = self.hand[step]
        return (_value(x), _value(y), round(_value(b)) * math.pi / 2)


def _solved(v: pyo.Var) -> int:
    """A binary's value in the solution the solver left."""
    return round(pyo.value(v))


def _range(v: Scalar) -> tuple[float, float]:
    if isinstance(v, int | float):
        return float(v), float(v)
    return float(v.lb), float(v.ub)


def _value(v: Scalar | int) -> float:
    return float(v) if isinstance(v, int | float) else float(pyo.value(v))


class _Conflict(Exception):
    """A constant conflict that ends a build (:meth:`ModelBuilder.build`'s ``first_conflict``)."""

    def __init__(self, model: GroundingModel) -> None:
        super().__init__()
        self.model = model


class ModelBuilder:
    """Builds :class:`GroundingModel` for a skeleton of a problem."""

    def __init__(self, problem: Problem, shape: Shape, objective: str) -> None:
        self.problem, self.shape, self.objective = problem, shape, objective
        self.region = problem.table.region

    def hand_path(self, skeleton: Skeleton) -> list[Anchor]:
        """Where the hand is at each step, before any model exists: a fixed point, or the
        buffer placed at step ``k`` (the same positions :meth:`build` makes variables of)."""
        starts = self.problem.start_poses
        where: dict[str, Anchor] = {n: (p[0], p[1]) for n, p in starts.items()}
        path: list[Anchor] = []
        for sk in skeleton.steps:
            obj = sk.role.object
            if sk.role.kind == "release":
                if self._fixed_goal(sk):
                    gx, gy, _ = self.problem.goal_of(obj)
                    where[obj] = (gx, gy)
                elif support_in(sk.role.location) is not None:  # centred on its support
                    where[obj] = where[support_in(sk.role.location)]
                else:
                    where[obj] = sk.step
            path.append(where[obj])
        return path

    def table_box(self) -> Box:
        x0, y0, x1, y1 = self.region.bounds()
        return Box((x0, x1), (y0, y1))

    def build(
        self, skeleton: Skeleton, boxes: dict[int, Box] | None = None, first_conflict: bool = False
    ) -> GroundingModel:
        """The program of ``skeleton``; ``boxes`` bound the buffer placed at each step (the
        table's bounds when absent): tighter boxes give fewer pairs and smaller big-Ms.

        With ``first_conflict``, a group that no choice satisfies ends the build: the model
        returned is incomplete and holds that one constant conflict, the first in step order,
        which is what the grounder reports. Most skeletons the task planner proposes first
        end so, at an early step, and building the rest of their programs was a tenth of an
        OP-5 solve."""
        self.boxes = boxes or {}
        self.first_conflict = first_conflict
        try:
            gm = self._build(skeleton)
        except _Conflict as conflict:
            gm = conflict.model
        gm.boxes = boxes
        return gm

    def _build(self, skeleton: Skeleton) -> GroundingModel:
        m = pyo.ConcreteModel()
        # initialised: an orientation no active group mentions keeps 0, and a solver leaves
        # a variable it never saw without a value
        m.b = pyo.Var(range(len(skeleton)), domain=pyo.Binary, initialize=0)
        m.groups = pyo.Block(pyo.Any)
        gm = GroundingModel(m, {}, [])
        where = {o.name: self._start(o) for o in self.problem.objects}
        # what stands on what at each step (the skeleton's symbolic state): heights follow
        support = dict(self.problem.start_supports)
        held_turn: dict[str, pyo.Var] = {}
        hand_at: dict[int, int | None] = {}  # the buffer deciding the hand's position, per step
        for sk in skeleton.steps:
            t, obj, role = sk.step, sk.role.object, sk.role
            b = m.b[t]
            if role.kind == "grasp":
                pos = where[obj]
                gm.hand[t] = (pos.x, pos.y, b)
                hand_at[t] = pos.buffer
                held_turn[obj] = b
                self._hand_groups(gm, sk, where, pos, b, stack_bases(self.problem, support))
                support.pop(obj, None)
                continue
            before, below = where[obj], support_in(role.location)
            if below is None:
                pos = self._release_position(gm, sk, before, held_turn.pop(obj), b)
            else:
                support[obj] = below
                pos = self._stack_position(gm, sk, before, held_turn.pop(obj), b, where[below])
            bases = stack_bases(self.problem, support)
            gm.hand[t] = (pos.x, pos.y, b)
            hand_at[t] = pos.buffer
            self._hand_groups(gm, sk, where, pos, b, bases)
            self._overlap_groups(gm, sk, where, pos, bases)
            if not pos.fixed and role.location != "goal":  # a region goal is where it must be
                self._tower_groups(gm, sk, pos)
            where[obj] = pos
        gm.hand_at = hand_at
        self._objective(gm, skeleton, hand_at)
        return gm

    # ------------------------------------------------------------------ positions
    def _start(self, obj) -> Position:
        x, y, theta = self.problem.start_pose(obj.name)
        return Position(x, y, parity_of(theta), "start", True)

    def _release_position(self, gm, sk, before: Position, grasp_b, b) -> Position:
        m, t, obj = gm.model, sk.step, sk.role.object
        o = self.problem.by_name[obj]
        if self._fixed_goal(sk):
            gx, gy, gtheta = self.problem.goal_of(obj)
            parity = parity_of(gtheta)
            if not _symmetric(o):
                # rigid grasp: parity after = parity before + grasp turn + release turn (mod 2)
                block = self._group(gm, Group(t, sk.action.name, obj, None, "goal"))
                block.k = pyo.Var(domain=pyo.Binary)
                block.parity = pyo.Constraint(
                    expr=before.parity + grasp_b + b == parity + 2 * block.k
                )
            return Position(gx, gy, parity, "goal", True)
        # a buffer, or a region goal: a buffer confined to its region
        region = self.problem.goal_region(obj) if sk.role.location == "goal" else None
        rule = "table-region" if region is None else "goal"
        group = Group(t, sk.action.name, obj, None, rule)
        box = self.boxes.get(t, self.table_box())
        if region is not None:
            box = self._within(gm, group, box, region)
        setattr(m, f"x_{t}", pyo.Var(bounds=box.x))
        setattr(m, f"y_{t}", pyo.Var(bounds=box.y))
        setattr(m, f"p_{t}", pyo.Var(domain=pyo.Binary))
        setattr(m, f"k_{t}", pyo.Var(domain=pyo.Binary))
        x, y, p, k = (getattr(m, f"{n}_{t}") for n in "xypk")
        setattr(m, f"turn_{t}", pyo.Constraint(expr=before.parity + grasp_b + b == p + 2 * k))
        pos = Position(x, y, p, sk.role.location, False, t)
        block = self._group(gm, group, [t])
        block.inside = pyo.ConstraintList()
        for part in o.parts:
            placed = Placed(pos, as_shape(part.primitive, self.shape), p)
            for expr in self._inside(placed, region):
                block.inside.add(expr)
        return pos

    def _fixed_goal(self, sk) -> bool:
        """A release at a goal whose pose is given (not a region's, which is a variable)."""
        return sk.role.location == "goal" and self.problem.goal_of(sk.role.object) is not None

    def _within(self, gm: GroundingModel, group: Group, box: Box, region: Rect) -> Box:
        """``box`` met with ``region``'s bounds; when they do not meet (a guessed cost's
        bounds far from the region), no value satisfies ``group``: the program is empty, and
        the box a point of the region, so that the variables keep valid bounds."""
        x0, y0, x1, y1 = region.bounds()
        met = box.meet(Box((x0, x1), (y0, y1)))
        if met.x[0] <= met.x[1] and met.y[0] <= met.y[1]:
            return met
        gm.empty.append(group)
        return Box((region.cx, region.cx), (region.cy, region.cy))

    def _stack_position(self, gm, sk, before: Position, grasp_b, b, under: Position) -> Position:
        """A stacking release: centred on the support ``under`` (so as fixed as it is), turned
        by any quarter turn (a parity binary, as at a buffer), inside the table."""
        m, t, obj = gm.model, sk.step, sk.role.object
        setattr(m, f"p_{t}", pyo.Var(domain=pyo.Binary))
        setattr(m, f"k_{t}", pyo.Var(domain=pyo.Binary))
        p, k = getattr(m, f"p_{t}"), getattr(m, f"k_{t}")
        setattr(m, f"turn_{t}", pyo.Constraint(expr=before.parity + grasp_b + b == p + 2 * k))
        pos = Position(under.x, under.y, p, sk.role.location, under.fixed, under.buffer)
        group = Group(t, sk.action.name, obj, None, "table-region")
        block = self._group(gm, group, [] if under.buffer is None else [under.buffer])
        block.inside = pyo.ConstraintList()
        for part in self.problem.by_name[obj].parts:
            for expr in self._inside(Placed(pos, as_shape(part.primitive, self.shape), p)):
                block.inside.add(expr)
        return pos

    def _tower_groups(self, gm, sk, pos: Position) -> None:
        """Buffers keep out of every tower's goal region (:func:`tamp_core.rules.tower_regions`):
        a buffer there would stand in the way of the tower being built."""
        obj = sk.role.object
        mine = [
            Placed(pos, as_shape(p.primitive, self.shape), pos.parity)
            for p in self.problem.by_name[obj].parts
        ]
        for bottom, region in tower_regions(self.problem):
            there = Position(region.cx, region.cy, 0, "goal", True)
            zone = Placed(there, as_shape(Rect(0.0, 0.0, region.w, region.d), self.shape), 0)
            group = Group(sk.step, sk.action.name, obj, bottom, "goal-region")
            self._separate(gm, group, mine, [zone])

    def _inside(self, placed: Placed, region: Rect | None = None) -> Iterator:
        """``placed`` inside ``region`` (the table when absent), up to its very edge.

        No margin: an object as deep as the table (PDDLStream's ``blocked``, issue 23, 3) fits
        only exactly, and a margin there "proved" every buffer step infeasible. The validator
        allows 1e-6 m outside (``TOLERANCE_M``), above the solvers' feasibility tolerances
        (HiGHS 1e-7, SCIP 1e-9 here, CP-SAT's lattice exact), so a grounding at the edge
        validates; the edge is where the bounds of :func:`freespace._inside` put it too."""
        x0, y0, x1, y1 = (region or self.region).bounds()
        if isinstance(placed.local, Circle):
            (cx, cy), r = placed.centre(), placed.local.r
            low_x, high_x, low_y, high_y = cx - r, cx + r, cy - r, cy + r
        else:
            low_x, high_x, low_y, high_y = (e.expression() for e in placed.edges())
        yield low_x >= x0
        yield high_x <= x1
        yield low_y >= y0
        yield high_y <= y1

    # ------------------------------------------------------------------ groups
    def _group(self, gm: GroundingModel, group: Group, buffers: Iterable[int] = ()) -> pyo.Block:
        block = gm.model.groups[len(gm.groups)]
        gm.groups[group] = block
        gm.buffers[group] = frozenset(buffers)
        return block

    def _hand_groups(self, gm, sk, where, pos: Position, b, bases=None) -> None:
        """(1b): every hand primitive against every other object whose top reaches above it
        (``bases``: base heights at this step; absent: everything on the table)."""
        obj = sk.role.object
        held = self.problem.by_name[obj]
        bases = bases or {}
        level = bases.get(obj, 0.0) + self.problem.hand.grasp_level(held)
        hand_base = Position(pos.x, pos.y, 0, "hand", pos.fixed, pos.buffer)
        for hp in self.problem.hand.primitives:
            hand = Placed(hand_base, as_shape(hp.primitive, self.shape), b)
            for other in self.problem.objects:
                if other.name == obj:
                    continue
                rel = level - bases.get(other.name, 0.0)  # the hand's level above its base
                parts = [
                    p
                    for p in other.parts
                    if p.height > rel + hp.bottom + 1e-6 and not self._covered(hp, rel, p)
                ]
                if not parts:
                    continue
                group = Group(sk.step, sk.action.name, obj, other.name, "hand-clearance", hp.name)
                there = where[other.name]
                placed = [
                    Placed(there, as_shape(p.primitive, self.shape), there.parity) for p in parts
                ]
                self._separate(gm, group, [hand], placed)

    def _covered(self, hp, level: float, part) -> bool:
        """Another hand primitive that contains ``hp`` (in the hand frame, so at any turn) is
        also blocked by ``part``: its constraint implies this one, which is left out."""
        mine = as_shape(hp.primitive, self.shape)
        for other in self.problem.hand.primitives:
            if other is hp or part.height <= level + other.bottom + 1e-6:
                continue
            if _contains(as_shape(other.primitive, self.shape), mine):
                return True
        return False

    def _overlap_groups(self, gm, sk, where, pos: Position, bases=None) -> None:
        """(1a): the released object against every other object where it stands, if that
        reaches above the released object's base (not its support, nor what is below)."""
        obj = sk.role.object
        bases = bases or {}
        mine = [
            Placed(pos, as_shape(p.primitive, self.shape), pos.parity)
            for p in self.problem.by_name[obj].parts
        ]
        for other in self.problem.objects:
            if other.name == obj or not reaches_above(self.problem, other.name, bases, obj):
                continue
            there = where[other.name]
            theirs = [
                Placed(there, as_shape(p.primitive, self.shape), there.parity) for p in other.parts
            ]
            group = Group(sk.step, sk.action.name, obj, other.name, "object-overlap")
            self._separate(gm, group, mine, theirs)

    def _separate(self, gm, group: Group, a_parts: list[Placed], b_parts: list[Placed]) -> None:
        """All of ``a_parts`` clear of all of ``b_parts``, as one group (none when the bounds
        keep every pair apart whatever the values)."""
        pairs = [(a, b) for a in a_parts for b in b_parts]
        if all(a.base.fixed and b.base.fixed for a, b in pairs):
            self._separate_fixed(gm, group, pairs)
            return
        needed = []
        for a, b in pairs:
            sides = self._sides(a, b)
            if sides is None:
                # no values within the bounds separate them: over the whole table, an IIS
                # by itself; within a confinement, only that confinement is infeasible
                if self.boxes:
                    gm.empty.append(group)
                else:
                    self._constant_conflict(gm, group)
                return
            if sides:
                needed.append((a, b, sides))
        if not needed:
            return
        buffers = {p.base.buffer for a, b in pairs for p in (a, b) if p.base.buffer is not None}
        block = self._group(gm, group, buffers)
        gm.lazy[group] = pairs
        if len(pairs) == 1 and self.shape == "aabb":
            gm.apart[group] = pairs[0]
        block.cons = pyo.ConstraintList()
        for i, (a, b, sides) in enumerate(needed):
            if self.shape == "circle":
                self._circles(block, a, b)
            else:
                self._big_m(block, i, sides)

    def _separate_fixed(self, gm, group: Group, pairs) -> None:
        """Positions fixed: forbid exactly the binary combinations that overlap (no-good cuts).

        Fixed positions are exact numbers, not a solver's values, so an overlap is decided by
        the validator's own rule (deeper than ``TOLERANCE_M``), with no margin either way: a
        looser test (it was half of ``MARGIN_M``) let through hand primitives 1-5 µm deep into
        a neighbour, which the validator rejects (a 1e-3-scaled OP problem hit it)."""
        binaries = {id(v): v for a, b in pairs for v in a.binaries() + b.binaries()}
        keys = list(binaries)
        cuts = []
        for combo in itertools.product((0, 1), repeat=len(keys)):
            values = dict(zip(keys, combo, strict=True))

            def turn_of(v: pyo.Var, values=values) -> int:
                return values[id(v)]

            if any(
                intersects(a.numeric(turn_of), b.numeric(turn_of), tol=TOLERANCE_M)
                for a, b in pairs
            ):
                cuts.append(values)
        if not cuts:
            return
        if len(cuts) == 2 ** len(keys):  # infeasible whatever the binaries: an IIS by itself
            self._constant_conflict(gm, group)
            return
        if len(keys) == 1:  # it forbids one value of one binary
            gm.forbids.setdefault((keys[0], cuts[0][keys[0]]), group)
        block = self._group(gm, group)
        block.cuts = pyo.ConstraintList()
        for values in cuts:
            # at least one binary differs from this overlapping combination
            block.cuts.add(
                sum((1 - binaries[k]) if v else binaries[k] for k, v in values.items()) >= 1
            )

    def _constant_conflict(self, gm: GroundingModel, group: Group) -> None:
        gm.constant_conflicts.append(group)
        if self.first_conflict:
            raise _Conflict(gm)

    def _sides(self, a: Placed, b: Placed) -> list | None:
        """What keeps ``a`` and ``b`` apart within the variables' bounds: None when nothing
        can, an empty list when they are apart whatever the values, else the separating
        half-planes that some values satisfy (for boxes, Eq. 2: as ``(gap, least gap)``, the
        gap an :class:`Affine`)."""
        (axr, ayr), (bxr, byr) = a.centre_range(), b.centre_range()
        if self.shape == "circle":
            reach = a.local.r + b.local.r + MARGIN_M
            apart = max(axr[0] - bxr[1], bxr[0] - axr[1], ayr[0] - byr[1], byr[0] - ayr[1])
            return [] if apart >= reach else [True]
        (ahxr, ahyr), (bhxr, bhyr) = a.half_range(), b.half_range()
        ranges = [
            _gap_range(axr, ahxr, bxr, bhxr),
            _gap_range(bxr, bhxr, axr, ahxr),
            _gap_range(ayr, ahyr, byr, bhyr),
            _gap_range(byr, bhyr, ayr, ahyr),
        ]
        possible = [k for k, (lo, hi) in enumerate(ranges) if hi >= MARGIN_M]
        if not possible:
            return None
        if any(ranges[k][0] >= MARGIN_M for k in possible):
            return []  # some half-plane holds whatever the values: always separated
        (a_x0, a_x1, a_y0, a_y1), (b_x0, b_x1, b_y0, b_y1) = a.edges(), b.edges()
        gaps = (a_x0.minus(b_x1), b_x0.minus(a_x1), a_y0.minus(b_y1), b_y0.minus(a_y1))
        return [(gaps[k], ranges[k][0]) for k in possible]

    def _big_m(self, block, i: int, possible: list) -> None:
        """Eq. 2: one of the separating half-planes holds, chosen by binaries.

        Each half-plane gets the smallest big-M its variables' bounds allow (interval
        arithmetic, in :meth:`_sides`), and a half-plane that no values can satisfy is left
        out: both keep the relaxation tight, which is most of what makes the MIP fast.
        """
        d = pyo.Var(pyo.Any, dense=False, domain=pyo.Binary)  # no index set to build
        block.add_component(f"d{i}", d)
        for k, (gap, lo) in enumerate(possible):
            # gap >= MARGIN_M when d[k] is 1, gap >= lo (true within the bounds) when it is 0
            block.cons.add(gap.plus(d[k], lo - MARGIN_M).expression() >= lo)
        block.cons.add(sum(d[k] for k in range(len(possible))) >= 1)

    def _circles(self, block, a: Placed, b: Placed) -> None:
        """Eq. 3: squared centre distance at least the squared sum of radii (non-convex)."""
        (ax, ay), (bx, by) = a.centre(), b.centre()
        reach = a.local.r + b.local.r + MARGIN_M
        block.cons.add((ax - bx) ** 2 + (ay - by) ** 2 >= reach**2)

    # ------------------------------------------------------------------ objective
    def _objective(self, gm: GroundingModel, skeleton: Skeleton, hand_at) -> None:
        """The sum of the hand's moves that have a buffer end (the others are constants)."""
        m = gm.model
        diffs = []
        for t in range(1, len(skeleton)):
            ends = {hand_at[t - 1], hand_at[t]} - {None}
            if not ends:
                continue
            (x0, y0, _), (x1, y1, _) = gm.hand[t - 1], gm.hand[t]
            gm.moves.append(Move(t, frozenset(ends)))
            diffs.append((x1 - x0, y1 - y0))
        if self.objective == "squared":
            # epigraph variables keep the objective linear: cuts on them are linear too, and
            # SCIP's persistent interface mishandles a quadratic objective whose variables
            # leave and re-enter the model as groups are switched
            m.t = pyo.Var(range(len(diffs)), domain=pyo.NonNegativeReals)
            m.squares = pyo.Constraint(
                range(len(diffs)), rule=lambda m, i: m.t[i] >= diffs[i][0] ** 2 + diffs[i][1] ** 2
            )
            gm.costs = [m.t[i] for i in range(len(diffs))]
        else:
            m.u = pyo.Var(range(len(diffs)), range(2), domain=pyo.NonNegativeReals)
            m.l1 = pyo.ConstraintList()
            for i, (dx, dy) in enumerate(diffs):
                for j, diff in enumerate((dx, dy)):
                    m.l1.add(m.u[i, j] >= diff)
                    m.l1.add(m.u[i, j] >= -diff)
            gm.costs = [m.u[i, 0] + m.u[i, 1] for i in range(len(diffs))]
        m.weight = pyo.Param(range(len(diffs)), mutable=True, initialize=1.0)
        total = sum(m.weight[i] * c for i, c in enumerate(gm.costs)) if diffs else 0.0
        m.objective = pyo.Objective(expr=total)


def path_cost(hand_poses: list[tuple[float, float, float]], objective: str) -> float:
    """The objective over a whole hand path, the moves between fixed poses included (the
    model leaves those out: they are constants)."""
    total = 0.0
    for (x0, y0, _), (x1, y1, _) in zip(hand_poses, hand_poses[1:], strict=False):
        dx, dy = x1 - x0, y1 - y0
        total += dx * dx + dy * dy if objective == "squared" else abs(dx) + abs(dy)
    return total


def parity_of(theta: float) -> int:
    """Quarter turns mod 2: what decides a box's footprint (problems only hold quarter turns)."""
    turns = quarter_turns(theta)
    assert turns is not None, f"not a quarter turn: {theta}"
    return turns % 2


def _gap_range(a_c, a_h, b_c, b_h) -> tuple[float, float]:
    """Bounds of ``(a_centre - a_half) - (b_centre + b_half)`` from the parts' intervals."""
    return (a_c[0] - a_h[1] - b_c[1] - b_h[1], a_c[1] - a_h[0] - b_c[0] - b_h[0])


def _contains(outer: Primitive, inner: Primitive) -> bool:
    if isinstance(outer, Rect) and isinstance(inner, Rect):
        ox0, oy0, ox1, oy1 = outer.bounds()
        ix0, iy0, ix1, iy1 = inner.bounds()
        return ox0 <= ix0 and oy0 <= iy0 and ix1 <= ox1 and iy1 <= oy1
    if isinstance(outer, Circle) and isinstance(inner, Circle):
        return math.hypot(outer.cx - inner.cx, outer.cy - inner.cy) + inner.r <= outer.r
    return False


def _symmetric(obj) -> bool:
    """A quarter turn leaves the footprint unchanged (a square box or a disc at the origin)."""
    parts = [p.primitive for p in obj.parts]
    return all(
        isinstance(p, Circle)
        and p.cx == 0
        and p.cy == 0
        or isinstance(p, Rect)
        and p.w == p.d
        and p.cx == 0
        and p.cy == 0
        for p in parts
    )
