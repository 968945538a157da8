"""The problem model: table, robot, hand, objects, start poses and goals, with its YAML schema.

A problem is what a family generates and what every role reads. Its schema is strict (unknown
keys and wrong types are errors naming the field), and a problem that loads is also *sane*:
start poses inside the table and not overlapping, goals inside the table, boxes axis-aligned.
Units are metres and radians.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Annotated, Any, Final, Literal

import yaml
from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    Strict,
    ValidationError,
    model_validator,
)

from tamp_core.errors import InputError, from_validation_error
from tamp_core.files import load_yaml, write_text
from tamp_core.model.geometry import (
    MAX_ANGLE_RAD,
    Circle,
    Pose,
    Primitive,
    Rect,
    footprint_bounds,
    intersects,
    outside_by,
    quarter_turns,
    transform,
)

FORMAT: Final = "tamp-problem/1"

SHIPPED = ("op", "tower")
"""The domains a problem may name (``tamp_core/domains/*.pddl``)."""

STACKING = ("tower",)
"""Domains with STACK and UNSTACK: only their problems may have ``on:`` starts and stack goals."""


def integral(value: object) -> object:
    """An integral float (``3.0``) as the integer JSON Schema takes it for."""
    return int(value) if isinstance(value, float) and value.is_integer() else value


Number = Annotated[float, Strict()]
"""A JSON number: an integer or a float, never a string (``"3"``) or a boolean (``true``)."""
Integer = Annotated[int, Strict(), BeforeValidator(integral)]
"""A JSON integer: ``3`` or ``3.0``; never ``"3"``, ``true`` or ``3.5``. A bounded one puts
its ``Field`` between the two, ``Annotated[int, Strict(), Field(ge=0),
BeforeValidator(integral)]``, so that the JSON Schema shows the bounds (and type checkers see
an ``int``: the alias is written out, not made by a function)."""
Flag = Annotated[bool, Strict()]
"""A JSON boolean: ``true`` or ``false``, never ``1`` or ``"yes"``."""

MIN_LENGTH_M = 1e-5
"""The smallest length a problem may hold (a size, a radius, a height, the grasp depth): ten
times the validator's 1e-6 m tolerances, so that they stay a tenth of every dimension or less
(a problem scaled by 1e-6 fell inside them whole). See docs/reliability.md, "Scales"."""
MAX_LENGTH_M = 1e3
"""The largest length, and the largest magnitude of a coordinate: a double still resolves
1e-13 m there, and a plan's path length stays finite (a 1e308 table made it ``inf``)."""
MAX_NAME_LENGTH = 100
"""The longest name (of the problem, an object, a hand primitive, the domain, the family):
100,000-character names took ``tamp show`` 38 s and 1.3 GB."""

Length = Annotated[Number, Field(ge=MIN_LENGTH_M, le=MAX_LENGTH_M)]
"""A size, a radius, a height: MIN_LENGTH_M to MAX_LENGTH_M metres."""
Positive = Length
NonNegative = Annotated[Number, Field(ge=0, le=MAX_LENGTH_M)]
Coordinate = Annotated[Number, Field(ge=-MAX_LENGTH_M, le=MAX_LENGTH_M)]
"""An x or y (metres), at most MAX_LENGTH_M from the origin."""
Angle = Annotated[Number, Field(ge=-MAX_ANGLE_RAD, le=MAX_ANGLE_RAD)]
"""A theta (radians), at most MAX_ANGLE_RAD in magnitude (see geometry.MAX_ANGLE_RAD)."""
Point = tuple[Coordinate, Coordinate]
PoseField = tuple[Coordinate, Coordinate, Angle]
BoundedText = Annotated[str, Field(max_length=MAX_NAME_LENGTH)]

MAX_OBJECTS = 100
"""The most objects a problem has (grounding the tower domain is quadratic in them)."""
MAX_PRIMITIVES = 32
"""The most primitives of the hand, and the most parts of a compound shape."""


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class BoxShape(_Strict):
    type: Literal["box"]
    size: tuple[Positive, Positive, Positive] = Field(description="width (x), depth (y), height")


class CylinderShape(_Strict):
    type: Literal["cylinder"]
    radius: Positive
    height: Positive


class BoxPart(_Strict):
    type: Literal["box"]
    center: Point = (0.0, 0.0)
    size: tuple[Positive, Positive] = Field(description="width (x), depth (y)")
    height: Positive


class CirclePart(_Strict):
    type: Literal["circle"]
    center: Point = (0.0, 0.0)
    radius: Positive
    height: Positive


Part = Annotated[BoxPart | CirclePart, Field(discriminator="type")]


class CompoundShape(_Strict):
    type: Literal["compound"]
    parts: list[Part] = Field(min_length=1, max_length=MAX_PRIMITIVES, fail_fast=True)


Shape = Annotated[BoxShape | CylinderShape | CompoundShape, Field(discriminator="type")]


@dataclass(frozen=True)
class Footprint:
    """One planar primitive of an object and the height its top reaches above the table."""

    primitive: Primitive
    height: float


def _part_primitive(part: BoxPart | CirclePart) -> Primitive:
    if isinstance(part, BoxPart):
        return Rect(part.center[0], part.center[1], part.size[0], part.size[1])
    return Circle(part.center[0], part.center[1], part.radius)


Name = Annotated[str, Field(pattern=r"^[a-z][a-z0-9_-]*$", max_length=MAX_NAME_LENGTH)]


class Object(_Strict):
    """An object of the scene: its shape (a box, a cylinder or a list of primitives, each
    with a height) and where it starts: at ``start``, or ``on`` another object."""

    name: Name
    shape: Shape
    start: PoseField | None = Field(
        default=None, description="the pose it stands at initially, on the table"
    )
    on: Name | None = Field(
        default=None,
        description="instead of start: the object it stands on initially, centred on it with "
        "theta 0 (domains that stack only)",
    )
    movable: Flag = Field(
        default=True,
        description="false: a fixed obstacle, never picked and never given a goal, that every "
        "hand and every placed object avoids",
    )

    @cached_property
    def parts(self) -> tuple[Footprint, ...]:
        """The object's primitives in its own frame, each with its height."""
        s = self.shape
        if isinstance(s, BoxShape):
            return (Footprint(primitive=Rect(0, 0, s.size[0], s.size[1]), height=s.size[2]),)
        if isinstance(s, CylinderShape):
            return (Footprint(primitive=Circle(0, 0, s.radius), height=s.height),)
        return tuple(Footprint(primitive=_part_primitive(p), height=p.height) for p in s.parts)

    @property
    def height(self) -> float:
        return max(p.height for p in self.parts)

    @property
    def is_box_model(self) -> bool:
        return all(isinstance(p.primitive, Rect) for p in self.parts)

    @property
    def has_box(self) -> bool:
        """Whether any part is a box, which restricts the object to quarter turns."""
        return any(isinstance(p.primitive, Rect) for p in self.parts)

    def footprint(self, pose: Pose) -> list[tuple[Primitive, float]]:
        """The object's primitives placed at ``pose``, each with its height."""
        return [(transform(p.primitive, pose), p.height) for p in self.parts]


class HandPrimitive(_Strict):
    """A primitive of the hand in its own frame (x: the direction the fingers close along).

    ``bottom`` is the height of its lowest point above the fingertips, so fingers have 0 and the
    palm has the finger length.
    """

    name: BoundedText
    type: Literal["box", "circle"]
    center: Point = (0.0, 0.0)
    size: tuple[Positive, Positive] | None = None
    radius: Positive | None = None
    bottom: NonNegative = 0.0

    @model_validator(mode="after")
    def _one_extent(self) -> HandPrimitive:
        if self.type == "box" and (self.size is None or self.radius is not None):
            raise ValueError("a box primitive needs 'size' [w, d] and no 'radius'")
        if self.type == "circle" and (self.radius is None or self.size is not None):
            raise ValueError("a circle primitive needs 'radius' and no 'size'")
        return self

    @cached_property
    def primitive(self) -> Primitive:
        if self.type == "box":
            assert self.size is not None
            return Rect(self.center[0], self.center[1], self.size[0], self.size[1])
        assert self.radius is not None
        return Circle(self.center[0], self.center[1], self.radius)


class Hand(_Strict):
    grasp_depth: Positive = Field(
        description="how far below the grasped object's top the fingertips close"
    )
    primitives: list[HandPrimitive] = Field(
        max_length=MAX_PRIMITIVES,
        fail_fast=True,
        description="the hand's planar primitives; none: a hand that blocks nothing, such as "
        "an overhand suction cup that stays within the grasped object's footprint",
    )

    def grasp_level(self, obj: Object) -> float:
        """Height of the fingertips above the table when holding ``obj`` on the table."""
        return max(obj.height - self.grasp_depth, 0.0)


class Table(_Strict):
    """The table top: an axis-aligned rectangle, ``size`` along x and y about ``center``.
    Every object stays inside it (``region``)."""

    center: Point = (0.0, 0.0)
    size: tuple[Positive, Positive]

    @cached_property
    def region(self) -> Rect:
        """The table top as a :class:`~tamp_core.model.geometry.Rect`."""
        return Rect(self.center[0], self.center[1], self.size[0], self.size[1])


class Robot(_Strict):
    base: PoseField = Field(description="the arm's base pose beside the table")


class Region(_Strict):
    """An axis-aligned rectangle of the table plane that a goal's object must end inside."""

    center: Point
    size: tuple[Positive, Positive] = Field(description="extent along x and along y")

    @cached_property
    def rect(self) -> Rect:
        return Rect(self.center[0], self.center[1], self.size[0], self.size[1])


class Goal(_Strict):
    """Where some objects must end: one ``object`` at ``pose`` or inside ``region``, or a
    ``stack`` at ``pose``.

    A region goal leaves the pose to the grounder (like a buffer, confined to the rectangle),
    so it is a place the task planner cannot treat as fixed. A stack lists its objects bottom
    first: the first stands at ``pose``, each next one on the one before, centred on it and
    turned by any quarter turn (only the bottom's footprint is prescribed; the others follow
    from it).
    """

    object: BoundedText | None = None
    stack: list[BoundedText] | None = Field(
        default=None,
        min_length=2,
        max_length=MAX_OBJECTS,
        fail_fast=True,
        description="objects bottom first, stacked at pose",
    )
    pose: PoseField | None = None
    region: Region | None = Field(
        default=None,
        description="instead of pose (object goals only): a rectangle the object must end "
        "inside, at any orientation its shape allows",
    )

    @property
    def bottom(self) -> str:
        """The object that stands at ``pose`` (the goal's object, or the stack's first)."""
        name = self.object if self.stack is None else self.stack[0]
        assert name is not None
        return name

    @property
    def members(self) -> list[str]:
        return [self.bottom] if self.stack is None else list(self.stack)


class Problem(_Strict):
    """A problem: the table, the robot's base, the hand, the objects where they start, and
    the goals (the file format: [File formats](formats.md)).

    What a component reads of it: ``objects`` (each one's ``name``, ``shape``, ``start``, or
    ``on`` another object, and ``movable``) and ``by_name``; ``start_pose`` (an
    object that starts ``on`` another has no ``start`` of its own); ``goals`` and, per
    object, ``goal_of`` (the pose it must end at, or None: no goal, an upper object of a
    stack goal, or a region goal) and ``goal_region``; ``fixed``, the obstacles that
    never move; ``table.region``; ``hand``, the primitives the rules check. A problem that
    loads is sane: starts inside the table and apart, goals inside the table.
    """

    format: Literal["tamp-problem/1"] = FORMAT
    name: str = Field(
        pattern=r"^[A-Za-z][A-Za-z0-9_-]*$",
        max_length=MAX_NAME_LENGTH,
        description="also the PDDL problem name",
    )
    domain: BoundedText = Field(description="name of the shipped PDDL domain, e.g. 'op'")
    family: BoundedText | None = None
    size: Integer | None = None
    seed: Integer | None = None
    table: Table
    robot: Robot
    hand: Hand
    objects: list[Object] = Field(min_length=1, max_length=MAX_OBJECTS, fail_fast=True)
    goals: list[Goal] = Field(min_length=1, max_length=MAX_OBJECTS, fail_fast=True)

    @cached_property
    def by_name(self) -> dict[str, Object]:
        """Every object by its name."""
        return {o.name: o for o in self.objects}

    def goal_of(self, name: str) -> Pose | None:
        """The pose ``name`` must end at: its goal's, or its stack goal's when it is the
        bottom; None for the upper objects of a stack goal (they end on another object) and
        for a region goal (its pose is the grounder's choice: see :meth:`goal_region`)."""
        for g in self.goals:
            if g.bottom == name:
                return g.pose
        return None

    def goal_region(self, name: str) -> Rect | None:
        """The rectangle ``name`` must end inside, when its goal is a region."""
        for g in self.goals:
            if g.bottom == name and g.region is not None:
                return g.region.rect
        return None

    @cached_property
    def fixed(self) -> frozenset[str]:
        """The fixed obstacles (``movable: false``): never picked, always where they start."""
        return frozenset(o.name for o in self.objects if not o.movable)

    @cached_property
    def goal_supports(self) -> dict[str, str]:
        """For each upper object of a stack goal, the object it must end on."""
        return {
            upper: lower
            for g in self.goals
            if g.stack is not None
            for lower, upper in zip(g.stack, g.stack[1:], strict=False)
        }

    @cached_property
    def start_supports(self) -> dict[str, str]:
        """For each object that starts ``on`` another, that other object."""
        return {o.name: o.on for o in self.objects if o.on is not None}

    @cached_property
    def start_poses(self) -> dict[str, Pose]:
        """Every object's initial pose; an object ``on`` another is centred on it, theta 0."""
        poses: dict[str, Pose] = {}

        def resolve(o: Object) -> Pose:
            if o.name not in poses:
                if o.on is None:
                    assert o.start is not None
                    x, y, theta = o.start
                    poses[o.name] = (x, y, theta)
                else:
                    x, y, _ = resolve(self.by_name[o.on])
                    poses[o.name] = (x, y, 0.0)
            return poses[o.name]

        for o in self.objects:
            resolve(o)
        return poses

    def start_pose(self, name: str) -> Pose:
        """Where ``name`` stands initially (see :attr:`start_poses`)."""
        return self.start_poses[name]

    @model_validator(mode="after")
    def _check(self) -> Problem:
        _check_problem(self)
        return self


class _FieldError(ValueError):
    """A semantic error located at a field, raised inside validation and re-raised with a path."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(message)
        self.field = field


def _check_problem(p: Problem) -> None:
    names = [o.name for o in p.objects]
    for i, name in enumerate(names):
        if name in names[:i]:
            raise _FieldError(f"objects[{i}].name", f"duplicate object name {name!r}")
    if p.domain not in SHIPPED:
        raise _FieldError("domain", f"unknown domain {p.domain!r}; shipped: {', '.join(SHIPPED)}")
    _check_supports(p, p.domain in STACKING)
    for i, o in enumerate(p.objects):
        if o.start is None or not o.has_box or quarter_turns(o.start[2]) is not None:
            continue
        raise _FieldError(f"objects[{i}].start", "a box can only be turned by multiples of pi/2")
    poses, bases = p.start_poses, stack_bases(p, p.start_supports)
    for i, o in enumerate(p.objects):
        field = f"objects[{i}].{'start' if o.on is None else 'on'}"
        _check_inside(p, o, poses[o.name], field)
        for j in range(i):
            other = p.objects[j]
            apart = not _levels_meet(p, (o.name, bases[o.name]), (other.name, bases[other.name]))
            if not apart and _overlap(o, poses[o.name], other, poses[other.name]):
                raise _FieldError(field, f"{o.name!r} overlaps {other.name!r} at start")
    _check_goals(p, p.domain in STACKING)


def _check_supports(p: Problem, stacking: bool) -> None:
    """Each object has a start pose or stands ``on`` a known object; no cycle, one per support."""
    carried: dict[str, str] = {}
    for i, o in enumerate(p.objects):
        if (o.start is None) == (o.on is None):
            raise _FieldError(
                f"objects[{i}].start", "give either a start pose [x, y, theta] or on: OTHER"
            )
        if o.on is None:
            continue
        field = f"objects[{i}].on"
        if not stacking:
            raise _FieldError(field, f"domain {p.domain!r} cannot stack: use a start pose")
        if o.on not in p.by_name:
            raise _FieldError(field, f"no object named {o.on!r}")
        if not o.movable:
            raise _FieldError(field, "a fixed obstacle (movable: false) needs a start pose")
        if not p.by_name[o.on].movable:
            raise _FieldError(
                field, f"{o.on!r} is a fixed obstacle (movable: false): not a support"
            )
        if o.on in carried:
            raise _FieldError(field, f"{o.on!r} already carries {carried[o.on]!r}")
        carried[o.on] = o.name
    for i, o in enumerate(p.objects):
        chain, below = [o.name], o.on
        while below is not None:
            seen = below in chain
            chain.append(below)
            if seen:
                raise _FieldError(f"objects[{i}].on", f"stacking cycle {' -> '.join(chain)}")
            below = p.by_name[below].on


def _check_goals(p: Problem, stacking: bool) -> None:
    """Each goal names known, movable objects, once each; its place (the footprint at its
    pose, or its region) is sane and overlaps no other goal's place."""
    taken: set[str] = set()
    places: list[tuple[str, list[Primitive]]] = []
    for i, g in enumerate(p.goals):
        if (g.object is None) == (g.stack is None):
            raise _FieldError(f"goals[{i}]", "give either object or stack")
        field = f"goals[{i}].object" if g.stack is None else f"goals[{i}].stack"
        if g.stack is not None and not stacking:
            raise _FieldError(field, f"domain {p.domain!r} cannot stack")
        for k, name in enumerate(g.members):
            where = field if g.stack is None else f"{field}[{k}]"
            if name not in p.by_name:
                raise _FieldError(where, f"no object named {name!r}")
            if name in taken:
                raise _FieldError(where, f"a second goal for {name!r}")
            if not p.by_name[name].movable:
                raise _FieldError(where, f"{name!r} is a fixed obstacle (movable: false): no goal")
            taken.add(name)
        where, place = _goal_place(p, i, g)
        for other, theirs in places:
            if any(intersects(a, b) for a in place for b in theirs):
                raise _FieldError(where, f"overlaps the goal of {other!r}")
        places.append((g.bottom, place))


def _goal_place(p: Problem, i: int, g: Goal) -> tuple[str, list[Primitive]]:
    """The field of the goal's place and what it covers: the bottom's footprint at ``pose``
    (checked inside the table, clear of fixed obstacles), or the ``region`` (checked inside
    the table and large enough for the object)."""
    if (g.pose is None) == (g.region is None):
        field = f"goals[{i}].pose" if g.region is None else f"goals[{i}].region"
        both = "" if g.region is None else ", not both"
        raise _FieldError(field, f"give either pose [x, y, theta] or region {{center, size}}{both}")
    o = p.by_name[g.bottom]
    if g.region is not None:
        field = f"goals[{i}].region"
        if g.stack is not None:
            raise _FieldError(field, "a stack goal needs a pose: its bottom stands at it")
        _check_region(p, o, g.region.rect, field)
        return field, [g.region.rect]
    field, pose = f"goals[{i}].pose", g.pose
    assert pose is not None  # one of pose and region, checked first
    if o.has_box and quarter_turns(pose[2]) is None:
        raise _FieldError(field, "a box can only be turned by multiples of pi/2")
    for name in g.members:  # the upper objects stand centred at the pose too
        _check_inside(p, p.by_name[name], pose, field)
    for other in p.objects:  # a fixed obstacle never makes way
        if not other.movable and _overlap(o, pose, other, p.start_pose(other.name)):
            raise _FieldError(field, f"overlaps the fixed obstacle {other.name!r}")
    return field, [prim for prim, _ in o.footprint(pose)]


def _check_region(p: Problem, o: Object, region: Rect, field: str) -> None:
    """A region lies inside the table and ``o`` fits in it at an orientation it can take:
    its start's turned by quarter turns, the only turns the hand makes."""
    out = outside_by(region, p.table.region)
    if out > 1e-6:
        raise _FieldError(field, f"the region is outside the table by {out:.4f} m")
    theta = p.start_pose(o.name)[2]
    for k in range(4):
        x0, y0, x1, y1 = footprint_bounds(o.footprint((0.0, 0.0, theta + k * math.pi / 2)))
        if x1 - x0 <= region.w + 1e-6 and y1 - y0 <= region.d + 1e-6:
            return
    raise _FieldError(field, f"{o.name!r} fits in the region at no orientation it can take")


def stack_bases(problem: Problem, support: Mapping[str, str]) -> dict[str, float]:
    """Every object's base height: 0 on the table, else the top of what it stands on.

    ``support`` maps an object to the one it stands on (absent: the table); this is where
    heights become 3D: a stacked object's top is its support's top plus its own height.
    """
    bases: dict[str, float] = {}

    def base(name: str) -> float:
        if name not in bases:
            below = support.get(name)
            bases[name] = 0.0 if below is None else base(below) + problem.by_name[below].height
        return bases[name]

    for o in problem.objects:
        base(o.name)
    return bases


def _levels_meet(p: Problem, a: tuple[str, float], b: tuple[str, float]) -> bool:
    """Whether two objects' vertical extents ``[base, base + height]`` overlap (touching, as a
    block on its support does, is not overlapping)."""
    (na, za), (nb, zb) = a, b
    return za < zb + p.by_name[nb].height - 1e-6 and zb < za + p.by_name[na].height - 1e-6


def _check_inside(p: Problem, o: Object, pose: Pose, field: str) -> None:
    for prim, _ in o.footprint(pose):
        out = outside_by(prim, p.table.region)
        if out > 1e-6:
            raise _FieldError(field, f"{o.name!r} is outside the table by {out:.4f} m")


def _overlap(a: Object, pa: Pose, b: Object, pb: Pose) -> bool:
    return any(intersects(x, y) for x, _ in a.footprint(pa) for y, _ in b.footprint(pb))


def problem_from_dict(data: object, source: str = "<problem>") -> Problem:
    """Validate a parsed document as a problem, raising :class:`InputError` on any defect."""
    try:
        return Problem.model_validate(data)
    except ValidationError as err:
        ctx = err.errors()[0].get("ctx", {})
        inner = ctx.get("error") if isinstance(ctx, dict) else None
        if isinstance(inner, _FieldError):
            raise InputError(source, inner.field, str(inner)) from None
        raise from_validation_error(source, err) from None


def load_problem(path: str | Path) -> Problem:
    return problem_from_dict(load_yaml(path), str(path))


def problem_to_dict(problem: Problem) -> dict[str, Any]:
    """The problem as plain data, without what is left at its default by omission: null
    fields, and ``movable: true`` (so a problem without fixed obstacles reads as before)."""
    data = problem.model_dump(mode="json", exclude_none=True)
    for o in data["objects"]:
        if o.get("movable") is True:
            del o["movable"]
    return data


class _Dumper(yaml.SafeDumper):
    """Writes short lists of numbers (poses, sizes) on one line, as a person would."""


def _represent_list(dumper: yaml.SafeDumper, data: list[object]) -> yaml.Node:
    flow = all(isinstance(v, int | float) for v in data)
    return dumper.represent_sequence("tag:yaml.org,2002:seq", data, flow_style=flow)


_Dumper.add_representer(list, _represent_list)


def save_problem(problem: Problem, path: str | Path) -> None:
    text = yaml.dump(problem_to_dict(problem), Dumper=_Dumper, sort_keys=False)
    write_text(path, text)


def angle_eq(a: float, b: float, period: float = 2 * math.pi, tol: float = 1e-6) -> bool:
    d = (a - b) % period
    return min(d, period - d) <= tol
