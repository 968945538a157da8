"""The geometry rules of Assumption 1, checked at one grasp or release.

These are the rules DESIGN.md makes concrete; the validator, the planar backend and the
sampling grounder all call them, so a plan that one accepts the others accept too:

- ``hand-clearance``: no hand primitive intersects an object, other than the manipulated one,
  whose top reaches above that primitive's lowest point;
- ``object-overlap``: a released object's footprint intersects no other object's footprint;
- ``table-region``: a released object lies inside the table region.
"""

from __future__ import annotations

from dataclasses import dataclass

from tamp_core.model import TOLERANCE_M, Hand, HandPrimitive, Object, Pose, Problem
from tamp_core.model.geometry import intersects, outside_by, transform


@dataclass(frozen=True)
class Violation:
    rule: str
    step: int
    objects: tuple[str, ...]
    message: str

    def __str__(self) -> str:
        return f"step {self.step}: {self.rule}: {self.message}"


def blocking_primitive(
    hand: Hand, held: Object, hand_pose: Pose, other: Object, other_pose: Pose
) -> tuple[HandPrimitive, float] | None:
    """The first hand primitive that ``other`` blocks while the hand holds ``held``, if any.

    Returns the primitive and the height of the part of ``other`` that reaches it.
    """
    level = hand.grasp_level(held)
    for hp in hand.primitives:
        placed = transform(hp.primitive, hand_pose)
        for prim, height in other.footprint(other_pose):
            if height > level + hp.bottom + TOLERANCE_M and intersects(placed, prim):
                return hp, height
    return None


def hand_clearance(
    problem: Problem, poses: dict[str, Pose], obj: str, hand_pose: Pose, step: int
) -> list[Violation]:
    """Hand primitives at ``hand_pose`` against every other object tall enough to reach them."""
    held = problem.by_name[obj]
    level = problem.hand.grasp_level(held)
    out = []
    for other in problem.objects:
        if other.name == obj:
            continue
        hit = blocking_primitive(problem.hand, held, hand_pose, other, poses[other.name])
        if hit is not None:
            hp, height = hit
            out.append(
                Violation(
                    "hand-clearance",
                    step,
                    (obj, other.name),
                    f"hand {hp.name} over {obj!r} hits {other.name!r} "
                    f"({height:.3f} m tall, primitive bottom at {level + hp.bottom:.3f} m)",
                )
            )
    return out


def placement(
    problem: Problem, poses: dict[str, Pose], obj: str, pose: Pose, step: int
) -> list[Violation]:
    """``obj`` at ``pose`` against the table region and every other object's footprint."""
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
        if other.name == obj:
            continue
        theirs = [p for p, _ in other.footprint(poses[other.name])]
        if any(intersects(mine, p) for mine, _ in target.footprint(pose) for p in theirs):
            out.append(
                Violation(
                    "object-overlap", step, (obj, other.name), f"{obj!r} overlaps {other.name!r}"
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
) -> list[Violation]:
    """Every rule at one grasp (hand only) or release (hand and placement)."""
    violations = hand_clearance(problem, poses, obj, hand_pose, step)
    if kind == "release":
        violations += placement(problem, poses, obj, object_pose, step)
    return violations
