"""The geometry rules of Assumption 1, checked at one grasp or release.

These are the rules DESIGN.md makes concrete; the validator, the planar backend and the
sampling grounder all call them, so a plan that one accepts the others accept too:

- ``hand-clearance``: no hand primitive intersects an object, other than the manipulated one,
  whose top reaches above that primitive's lowest point;
- ``object-overlap``: a released object's footprint intersects no other object's footprint
  that reaches above the released object's base (the object comes down from above, so what
  stands beside it counts, what it stands on does not);
- ``table-region``: a released object lies inside the table region;
- ``covered``: nothing is grasped, or stacked onto, while something stands on it;
- ``stack-pose``: an object stacked onto another is released centred on it.

Heights are 3D: an object's base is the top of what it stands on (``support``), so its top is
base plus height, and the fingertips close ``grasp_depth`` below the grasped object's top,
wherever that top is.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

from tamp_core.grounding import GroundedStep, World, support_in
from tamp_core.model import TOLERANCE_M, Hand, HandPrimitive, Object, Pose, Problem, Rect
from tamp_core.model.geometry import Primitive, intersects, outside_by, transform
from tamp_core.model.problem import stack_bases


@dataclass(frozen=True)
class Violation:
    rule: str
    step: int
    objects: tuple[str, ...]
    message: str

    def __str__(self) -> str:
        return f"step {self.step}: {self.rule}: {self.message}"


def blocking_primitive(
    hand: Hand,
    held: Object,
    hand_pose: Pose,
    other: Object,
    other_pose: Pose,
    held_base: float = 0.0,
    other_base: float = 0.0,
) -> tuple[HandPrimitive, float] | None:
    """The first hand primitive that ``other`` blocks while the hand holds ``held``, if any.

    ``held_base`` and ``other_base`` are the two objects' base heights (0 on the table).
    Returns the primitive and the height of the top of the part of ``other`` that reaches it.
    """
    level = held_base + hand.grasp_level(held)
    for hp in hand.primitives:
        placed = transform(hp.primitive, hand_pose)
        for prim, height in other.footprint(other_pose):
            top = other_base + height
            if top > level + hp.bottom + TOLERANCE_M and intersects(placed, prim):
                return hp, top
    return None


def hand_clearance(
    problem: Problem,
    poses: dict[str, Pose],
    obj: str,
    hand_pose: Pose,
    step: int,
    bases: Mapping[str, float] | None = None,
) -> list[Violation]:
    """Hand primitives at ``hand_pose`` against every other object whose top reaches them.

    ``bases``: base heights by object (absent: on the table), ``obj``'s where it is grasped
    or released.
    """
    bases = bases or {}
    held = problem.by_name[obj]
    level = bases.get(obj, 0.0) + problem.hand.grasp_level(held)
    out = []
    for other in problem.objects:
        if other.name == obj:
            continue
        hit = blocking_primitive(
            problem.hand,
            held,
            hand_pose,
            other,
            poses[other.name],
            bases.get(obj, 0.0),
            bases.get(other.name, 0.0),
        )
        if hit is not None:
            hp, height = hit
            out.append(
                Violation(
                    "hand-clearance",
                    step,
                    (obj, other.name),
                    f"hand {hp.name} over {obj!r} hits {other.name!r} "
                    f"(top at {height:.3f} m, primitive bottom at {level + hp.bottom:.3f} m)",
                )
            )
    return out


def placement(
    problem: Problem,
    poses: dict[str, Pose],
    obj: str,
    pose: Pose,
    step: int,
    bases: Mapping[str, float] | None = None,
) -> list[Violation]:
    """``obj`` at ``pose`` against the table region and the footprint of every other object
    that reaches above ``obj``'s base (``bases``: base heights, absent: on the table)."""
    bases = bases or {}
    target = problem.by_name[obj]
    out = []
    for prim, _ in target.footprint(pose):
        sticking_out = outside_by(prim, problem.table.region)
        if sticking_out > TOLERANCE_M:
            out.append(
                Violation(
                    "table-region",
                    step,
                    (obj,),
                    f"{obj!r} leaves the table by {sticking_out:.4f} m",
                )
            )
            break
    for other in problem.objects:
        if other.name == obj or not reaches_above(problem, other.name, bases, obj):
            continue
        theirs = [p for p, _ in other.footprint(poses[other.name])]
        if any(intersects(mine, p) for mine, _ in target.footprint(pose) for p in theirs):
            out.append(
                Violation(
                    "object-overlap", step, (obj, other.name), f"{obj!r} overlaps {other.name!r}"
                )
            )
    return out


def reaches_above(problem: Problem, other: str, bases: Mapping[str, float], obj: str) -> bool:
    """Whether ``other``'s top is above ``obj``'s base: only then can their footprints clash
    (a block on its support touches it; anything beside it, from the table up, counts)."""
    top = bases.get(other, 0.0) + problem.by_name[other].height
    return top > bases.get(obj, 0.0) + TOLERANCE_M


def step_bases(
    problem: Problem, support: Mapping[str, str], obj: str, kind: str, on: str | None
) -> dict[str, float]:
    """Base heights at a step: ``support`` is the world before it; a released object stands on
    ``on`` (None: the table), a grasped one where it stands."""
    below = dict(support)
    if kind == "release":
        below.pop(obj, None)
        if on is not None:
            below[obj] = on
    return stack_bases(problem, below)


def stacking(
    problem: Problem,
    poses: Mapping[str, Pose],
    support: Mapping[str, str],
    obj: str,
    kind: str,
    hand_pose: Pose,
    on: str | None,
    step: int,
) -> list[Violation]:
    """``covered`` and ``stack-pose``: what stands on what, at a grasp or a release."""
    out = []
    base = obj if kind == "grasp" else on
    for other, below in support.items():
        if base is not None and below == base and other != obj:
            verb = "grasped" if kind == "grasp" else "stacked onto"
            out.append(
                Violation(
                    "covered",
                    step,
                    (obj, other),
                    f"{base!r} cannot be {verb}: {other!r} stands on it",
                )
            )
    if kind == "release" and on is not None:
        x, y, _ = poses[on]
        if max(abs(hand_pose[0] - x), abs(hand_pose[1] - y)) > TOLERANCE_M:
            out.append(
                Violation(
                    "stack-pose",
                    step,
                    (obj, on),
                    f"{obj!r} released at ({hand_pose[0]:.4f}, {hand_pose[1]:.4f}), "
                    f"not centred on {on!r} at ({x:.4f}, {y:.4f})",
                )
            )
    return out


def check_step(
    problem: Problem,
    poses: dict[str, Pose],
    obj: str,
    kind: str,
    hand_pose: Pose,
    object_pose: Pose,
    step: int,
    support: Mapping[str, str] | None = None,
    on: str | None = None,
) -> list[Violation]:
    """Every rule at one grasp (hand only) or release (hand and placement).

    ``support`` is what stands on what before the step (absent: everything on the table);
    ``on`` is the object a release stacks ``obj`` onto (None: the table).
    """
    support = support or {}
    bases = step_bases(problem, support, obj, kind, on)
    violations = stacking(problem, poses, support, obj, kind, hand_pose, on, step)
    violations += hand_clearance(problem, poses, obj, hand_pose, step, bases)
    if kind == "release":
        violations += placement(problem, poses, obj, object_pose, step, bases)
    return violations


def check_world_step(problem: Problem, world: World, step: GroundedStep) -> list[Violation]:
    """:func:`check_step` for ``step`` taken in ``world`` (its support relation included)."""
    return check_step(
        problem,
        world.poses,
        step.object,
        step.kind,
        step.hand_pose,
        step.object_pose,
        step.step,
        support=world.support,
        on=support_in(step.location) if step.kind == "release" else None,
    )


def outside_goal_region(problem: Problem, obj: str, pose: Pose) -> float | None:
    """How far ``obj`` at ``pose`` sticks out of its goal region (zero or less: inside, up to
    :data:`TOLERANCE_M`), or None when its goal is not a region. Every primitive counts, at
    whatever orientation the object has: a region asks for a place, not a turn."""
    region = problem.goal_region(obj)
    if region is None:
        return None
    return max(outside_by(prim, region) for prim, _ in problem.by_name[obj].footprint(pose))


def tower_regions(problem: Problem) -> list[tuple[str, Rect]]:
    """Per stack goal, its bottom object and the rectangle its tower can cover at the goal:
    every member centred at the goal pose, at either quarter turn.

    Buffer placements keep out of these (a grounding choice, not a rule of the plan): a
    buffer there would stand in the way of the tower being built.
    """
    out = []
    for g in problem.goals:
        if g.stack is None:
            continue
        bounds = []
        at = g.pose
        assert at is not None  # a stack goal stands at a pose (checked when it loads)
        for name in g.stack:
            for turn in (0.0, math.pi / 2):
                pose = (at[0], at[1], at[2] + turn)
                bounds += [_bounds(p) for p, _ in problem.by_name[name].footprint(pose)]
        x0, y0 = min(b[0] for b in bounds), min(b[1] for b in bounds)
        x1, y1 = max(b[2] for b in bounds), max(b[3] for b in bounds)
        out.append((g.bottom, Rect((x0 + x1) / 2, (y0 + y1) / 2, x1 - x0, y1 - y0)))
    return out


def in_tower_region(problem: Problem, obj: str, pose: Pose) -> str | None:
    """The bottom of the stack goal whose region ``obj`` at ``pose`` intrudes on, if any."""
    mine = [p for p, _ in problem.by_name[obj].footprint(pose)]
    for bottom, region in tower_regions(problem):
        if any(intersects(p, region) for p in mine):
            return bottom
    return None


def _bounds(prim: Primitive) -> tuple[float, float, float, float]:
    if isinstance(prim, Rect):
        return prim.bounds()
    return (prim.cx - prim.r, prim.cy - prim.r, prim.cx + prim.r, prim.cy + prim.r)
