"""Planar primitives on the plane of manipulation and the tests between them.

Everything the framework decides about geometry under Assumption 1 reduces to two questions
about footprints in the table plane: do two primitives overlap, and is a primitive inside a
region. Both are answered here, once, with an explicit tolerance, so the validator, the planar
backend and the sampling grounder agree by construction.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

TOLERANCE_M = 1e-6
"""Penetration (metres) below which two footprints are considered touching, not intersecting."""

Pose = tuple[float, float, float]
"""A planar pose ``(x, y, theta)`` in metres and radians."""


@dataclass(frozen=True)
class Rect:
    """An axis-aligned rectangle: centre ``(cx, cy)``, extent ``w`` along x and ``d`` along y."""

    cx: float
    cy: float
    w: float
    d: float

    def bounds(self) -> tuple[float, float, float, float]:
        return (
            self.cx - self.w / 2,
            self.cy - self.d / 2,
            self.cx + self.w / 2,
            self.cy + self.d / 2,
        )


@dataclass(frozen=True)
class Circle:
    """A disc of radius ``r`` centred at ``(cx, cy)``."""

    cx: float
    cy: float
    r: float


Primitive = Rect | Circle


MAX_ANGLE_RAD = 1e6
"""The largest angle magnitude (radians) a pose may hold. Within it a double resolves an angle
to about 2e-10 rad, so the quarter turn an angle stands for is decided exactly enough (the
tolerance is 1e-6 rad); beyond it the division by pi/2 and cos/sin of the raw value part ways
(1e16 rad "is" 2 quarter turns by division, an angle of about 2.25 rad by cos/sin). The loaders
refuse larger angles (exit 2, naming the field), and :func:`quarter_turns` takes none for a
quarter turn."""

_TURNS = ((1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0))
"""``(cos, sin)`` of 0, 1, 2 and 3 quarter turns, exactly."""


def quarter_turns(theta: float) -> int | None:
    """The number of quarter turns (0..3) that ``theta`` is (within 1e-6 rad), or None if it is
    not axis-aligned, or is not finite or beyond :data:`MAX_ANGLE_RAD`."""
    if not abs(theta) <= MAX_ANGLE_RAD:
        return None
    k = round(theta / (math.pi / 2))
    if abs(theta - k * math.pi / 2) > 1e-6:
        return None
    return k % 4


def transform(prim: Primitive, pose: Pose) -> Primitive:
    """Place a primitive given in a local frame at ``pose``.

    Rectangles stay axis-aligned, so they only accept multiples of a quarter turn: that is the
    AABB model of the paper (Eq. 2), where an orientation swaps width and depth. A ``theta``
    that is a quarter turn (:func:`quarter_turns`) turns every primitive by exactly that quarter
    turn, so the one value that decides a box's extents also decides where every centre goes;
    any other ``theta`` (a disc only) turns by ``cos``/``sin`` of it.
    """
    x, y, theta = pose
    turns = quarter_turns(theta)
    if turns is not None:
        c, s = _TURNS[turns]
    elif isinstance(prim, Circle) and abs(theta) <= MAX_ANGLE_RAD:
        c, s = math.cos(theta), math.sin(theta)
    else:
        raise ValueError(
            f"a box can only be turned by multiples of pi/2 (and any angle is at most "
            f"{MAX_ANGLE_RAD:g} rad), got theta={theta}"
        )
    cx = x + c * prim.cx - s * prim.cy
    cy = y + s * prim.cx + c * prim.cy
    if isinstance(prim, Circle):
        return Circle(cx, cy, prim.r)
    assert turns is not None  # a box that turns by no quarter turn was refused above
    w, d = (prim.w, prim.d) if turns % 2 == 0 else (prim.d, prim.w)
    return Rect(cx, cy, w, d)


def penetration(a: Primitive, b: Primitive) -> float:
    """How deep ``a`` and ``b`` overlap (metres); zero or negative means they do not."""
    if isinstance(a, Rect):
        return _box_box(a, b) if isinstance(b, Rect) else _disc_box(b, a)
    return (
        _disc_box(a, b) if isinstance(b, Rect) else a.r + b.r - math.hypot(a.cx - b.cx, a.cy - b.cy)
    )


def _box_box(a: Rect, b: Rect) -> float:
    ax0, ay0, ax1, ay1 = a.bounds()
    bx0, by0, bx1, by1 = b.bounds()
    return min(ax1 - bx0, bx1 - ax0, ay1 - by0, by1 - ay0)


def _disc_box(circle: Circle, rect: Rect) -> float:
    x0, y0, x1, y1 = rect.bounds()
    dx = max(x0 - circle.cx, 0.0, circle.cx - x1)
    dy = max(y0 - circle.cy, 0.0, circle.cy - y1)
    if dx == 0.0 and dy == 0.0:  # centre inside the rectangle
        return circle.r + min(circle.cx - x0, x1 - circle.cx, circle.cy - y0, y1 - circle.cy)
    return circle.r - math.hypot(dx, dy)


def intersects(a: Primitive, b: Primitive, tol: float = TOLERANCE_M) -> bool:
    """True when the two footprints overlap by more than ``tol``."""
    return penetration(a, b) > tol


def bounds_of(prim: Primitive) -> tuple[float, float, float, float]:
    """The smallest axis-aligned rectangle around ``prim``: ``(x0, y0, x1, y1)``."""
    if isinstance(prim, Circle):
        return prim.cx - prim.r, prim.cy - prim.r, prim.cx + prim.r, prim.cy + prim.r
    return prim.bounds()


def footprint_bounds(parts: Iterable[tuple[Primitive, float]]) -> tuple[float, ...]:
    """The bounds (:func:`bounds_of`) around every primitive of a placed footprint."""
    boxes = [bounds_of(prim) for prim, _ in parts]
    return (
        min(b[0] for b in boxes),
        min(b[1] for b in boxes),
        max(b[2] for b in boxes),
        max(b[3] for b in boxes),
    )


def outside_by(prim: Primitive, region: Rect) -> float:
    """How far (metres) ``prim`` sticks out of ``region``; zero or negative when inside."""
    x0, y0, x1, y1 = region.bounds()
    px0, py0, px1, py1 = bounds_of(prim)
    return max(x0 - px0, y0 - py0, px1 - x1, py1 - y1)


def same_footprint(a: Primitive, b: Primitive, tol: float = TOLERANCE_M) -> bool:
    """True when two placed primitives cover the same set (up to ``tol``)."""
    if isinstance(a, Circle) and isinstance(b, Circle):
        return max(abs(a.cx - b.cx), abs(a.cy - b.cy), abs(a.r - b.r)) <= tol
    if isinstance(a, Rect) and isinstance(b, Rect):
        return max(abs(p - q) for p, q in zip(a.bounds(), b.bounds(), strict=True)) <= tol
    return False  # a disc and a box never cover the same set
