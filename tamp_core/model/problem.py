"""The problem model: table, robot, hand, objects, start poses and goals, with its YAML schema.

A problem is what a family generates and what every role reads. Its schema is strict (unknown
keys and wrong types are errors naming the field), and a problem that loads is also *sane*:
start poses inside the table and not overlapping, goals inside the table, boxes axis-aligned.
Units are metres and radians.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Annotated, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from tamp_core.errors import InputError, from_validation_error
from tamp_core.model.geometry import (
    Circle,
    Pose,
    Primitive,
    Rect,
    intersects,
    outside_by,
    quarter_turns,
    transform,
)

FORMAT = "tamp-problem/1"

Positive = Annotated[float, Field(gt=0)]
NonNegative = Annotated[float, Field(ge=0)]
Point = tuple[float, float]
PoseField = tuple[float, float, float]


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
    parts: list[Part] = Field(min_length=1)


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


class Object(_Strict):
    name: str = Field(pattern=r"^[a-z][a-z0-9_-]*$")
    shape: Shape
    start: PoseField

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

    name: str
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
    primitives: list[HandPrimitive] = Field(min_length=1)

    def grasp_level(self, obj: Object) -> float:
        """Height of the fingertips above the table when holding ``obj`` on the table."""
        return max(obj.height - self.grasp_depth, 0.0)


class Table(_Strict):
    center: Point = (0.0, 0.0)
    size: tuple[Positive, Positive]

    @cached_property
    def region(self) -> Rect:
        return Rect(self.center[0], self.center[1], self.size[0], self.size[1])


class Robot(_Strict):
    base: PoseField = Field(description="the arm's base pose beside the table")


class Goal(_Strict):
    object: str
    pose: PoseField


class Problem(_Strict):
    format: Literal["tamp-problem/1"] = FORMAT
    name: str = Field(pattern=r"^[A-Za-z][A-Za-z0-9_-]*$", description="also the PDDL problem name")
    domain: str = Field(description="name of the shipped PDDL domain, e.g. 'op'")
    family: str | None = None
    size: int | None = None
    seed: int | None = None
    table: Table
    robot: Robot
    hand: Hand
    objects: list[Object] = Field(min_length=1)
    goals: list[Goal] = Field(min_length=1)

    @cached_property
    def by_name(self) -> dict[str, Object]:
        return {o.name: o for o in self.objects}

    def goal_of(self, name: str) -> Pose | None:
        for g in self.goals:
            if g.object == name:
                return g.pose
        return None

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
    from tamp_core.domains import SHIPPED

    if p.domain not in SHIPPED:
        raise _FieldError("domain", f"unknown domain {p.domain!r}; shipped: {', '.join(SHIPPED)}")
    for i, o in enumerate(p.objects):
        if not o.has_box or quarter_turns(o.start[2]) is not None:
            continue
        raise _FieldError(f"objects[{i}].start", "a box can only be turned by multiples of pi/2")
    for i, o in enumerate(p.objects):
        _check_inside(p, o, o.start, f"objects[{i}].start")
        for j in range(i):
            if _overlap(o, o.start, p.objects[j], p.objects[j].start):
                raise _FieldError(
                    f"objects[{i}].start", f"{o.name!r} overlaps {p.objects[j].name!r} at start"
                )
    for i, g in enumerate(p.goals):
        if g.object not in p.by_name:
            raise _FieldError(f"goals[{i}].object", f"no object named {g.object!r}")
        if any(h.object == g.object for h in p.goals[:i]):
            raise _FieldError(f"goals[{i}].object", f"a second goal for {g.object!r}")
        o = p.by_name[g.object]
        if o.has_box and quarter_turns(g.pose[2]) is None:
            raise _FieldError(f"goals[{i}].pose", "a box can only be turned by multiples of pi/2")
        _check_inside(p, o, g.pose, f"goals[{i}].pose")
        for j in range(i):
            other = p.by_name[p.goals[j].object]
            if _overlap(o, g.pose, other, p.goals[j].pose):
                raise _FieldError(f"goals[{i}].pose", f"overlaps the goal of {other.name!r}")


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


def load_yaml(path: str | Path) -> object:
    """Read a YAML file, turning a syntax error into a one-line :class:`InputError`."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as err:
        raise InputError(str(path), "", f"cannot read: {err.strerror}") from None
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f"line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(err, "problem", None) or "malformed YAML"
        raise InputError(str(path), where, f"malformed YAML: {problem}") from None


def load_problem(path: str | Path) -> Problem:
    return problem_from_dict(load_yaml(path), str(path))


def problem_to_dict(problem: Problem) -> dict:
    return problem.model_dump(mode="json", exclude_none=True)


class _Dumper(yaml.SafeDumper):
    """Writes short lists of numbers (poses, sizes) on one line, as a person would."""


def _represent_list(dumper: yaml.SafeDumper, data: list) -> yaml.Node:
    flow = all(isinstance(v, int | float) for v in data)
    return dumper.represent_sequence("tag:yaml.org,2002:seq", data, flow_style=flow)


_Dumper.add_representer(list, _represent_list)


def save_problem(problem: Problem, path: str | Path) -> None:
    text = yaml.dump(problem_to_dict(problem), Dumper=_Dumper, sort_keys=False)
    write_text(path, text)


def write_text(path: str | Path, text: str) -> None:
    """Write a file, turning an unwritable path into a one-line :class:`InputError`."""
    try:
        Path(path).write_text(text)
    except OSError as err:
        raise InputError(str(path), "", f"cannot write: {err.strerror}") from None


def angle_eq(a: float, b: float, period: float = 2 * math.pi, tol: float = 1e-6) -> bool:
    d = (a - b) % period
    return min(d, period - d) <= tol
