"""Where a buffer may stand, as far as the objects that stand still decide: the regions that
give the least costs of :mod:`tamp_grounder_opt.formulation.bounds` (boxes only).

A buffer placed at step ``t`` stays until it is picked again. Meanwhile it must clear every
object standing still at ``t`` (its footprint, and the hand releasing it), every object later
put down at a goal pose (whose footprint is fixed), and the hand at every later grasp or
release at a fixed position, whichever way the hand turns there. A placement at a region goal
is a buffer confined to the region. Each of these is an axis-aligned
rectangle of positions in configuration space. Constraints that involve other buffers are left
out, which only enlarges the regions: the least costs stay lower bounds.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from tamp_core.grounding import support_in
from tamp_core.model import Problem
from tamp_core.model.geometry import Rect
from tamp_core.skeleton import Skeleton, SkeletonStep
from tamp_grounder_opt.formulation.bounds import Box, Free, Region
from tamp_grounder_opt.formulation.model import as_shape, parity_of, place_at

Fixed = tuple[float, float, int]
"""A position that no variable decides: x, y and the parity of the object's orientation."""


Turns = Mapping[int, tuple[int, ...]]
"""The hand's turns (0, 1: quarter turns) that a step may take; a step absent may take both.
Fixed poses alone often forbid one turn (a grasp in clutter): knowing it tightens the regions."""

BOTH = (0, 1)


def free_space(problem: Problem, skeleton: Skeleton, turns: Turns | None = None) -> Free:
    """Per buffer, its regions for each choice of its parity and of the hand's turn that
    ``turns`` allow (a rigid grasp ties the parity to the turns at the grasp and release)."""
    turns = turns or {}
    still = _table_starts(problem)
    grasped: dict[str, set[int]] = {}  # object -> the parities it may have while held
    free: Free = {}
    for i, sk in enumerate(skeleton.steps):
        obj = problem.by_name[sk.role.object]
        here = turns.get(sk.step, BOTH)
        if sk.role.kind == "grasp":
            at = still.get(obj.name)
            grasped[obj.name] = {0, 1} if at is None else {(at[2] + g) % 2 for g in here}
        goal = _fixed_goal(problem, sk)
        if goal is not None:
            still[obj.name] = goal
            continue
        if sk.role.kind == "release" and support_in(sk.role.location) is None:
            later = skeleton.steps[i + 1 :]
            held = grasped.get(obj.name, {0, 1})
            combos = sorted({((h + b) % 2, b) for h in held for b in here})
            # a buffer, or a region goal (a buffer confined to the region)
            area = problem.goal_region(obj.name) if sk.role.location == "goal" else None
            free[sk.step] = [
                Region(
                    _inside(problem, obj, p, area),
                    _blocked(problem, obj, p, b, still, later, turns),
                    p,
                    b,
                )
                for p, b in combos
            ]
        still[obj.name] = None  # held, in a buffer or on another object: not fixed
    return free


def _table_starts(problem: Problem) -> dict[str, Fixed | None]:
    """Start positions of what stands on the table (stacked objects are left out)."""
    on_others = problem.start_supports
    return {
        n: None if n in on_others else (x, y, parity_of(theta))
        for n, (x, y, theta) in problem.start_poses.items()
    }


def _parts(obj, parity: int) -> list[Rect]:
    return [place_at(as_shape(p.primitive, "aabb"), 0.0, 0.0, parity) for p in obj.parts]


def _fixed_goal(problem: Problem, sk: SkeletonStep) -> Fixed | None:
    """Where a release puts its object when that is a goal pose (not a region's choice)."""
    if sk.role.kind != "release" or sk.role.location != "goal":
        return None
    goal = problem.goal_of(sk.role.object)
    return None if goal is None else (goal[0], goal[1], parity_of(goal[2]))


def _inside(problem: Problem, obj, parity: int, area: Rect | None = None) -> Box:
    """Positions at which ``obj`` lies inside ``area`` (the table when absent)."""
    x0, y0, x1, y1 = (area or problem.table.region).bounds()
    box = Box((x0, x1), (y0, y1))
    for m in _parts(obj, parity):
        box = box.meet(
            Box(
                (x0 + m.w / 2 - m.cx, x1 - m.w / 2 - m.cx),
                (y0 + m.d / 2 - m.cy, y1 - m.d / 2 - m.cy),
            )
        )
    return box


def _grown(fixed: Rect, mover: Rect) -> tuple[float, float, float, float]:
    """Positions at which ``mover`` (placed relative to the position) overlaps ``fixed``."""
    hx, hy = (mover.w + fixed.w) / 2, (mover.d + fixed.d) / 2
    cx, cy = fixed.cx - mover.cx, fixed.cy - mover.cy
    return (cx - hx, cy - hy, cx + hx, cy + hy)


def _blocked(problem, obj, parity: int, turn: int, still, later, turns: Turns) -> np.ndarray:
    mine = _parts(obj, parity)
    level = problem.hand.grasp_level(obj)
    rects = []
    for name, at in still.items():
        if name == obj.name or at is None:
            continue
        for part in problem.by_name[name].parts:
            c = place_at(as_shape(part.primitive, "aabb"), *at)
            rects += [_grown(c, m) for m in mine]
            rects += [_grown(c, h) for h in _hand(problem, turn, level, part.height)]
    rects += _later(problem, obj, mine, dict(still), later, turns)
    return np.array(rects, dtype=float).reshape(-1, 4)


def _hand(problem: Problem, turn: int, level: float, height: float) -> list[Rect]:
    """The hand's primitives at ``turn`` that an object of ``height`` reaches, with the hand
    holding something whose grasp is at ``level``."""
    return [
        place_at(as_shape(hp.primitive, "aabb"), 0.0, 0.0, turn)
        for hp in problem.hand.primitives
        if height > level + hp.bottom + 1e-6
    ]


def _later(
    problem, obj, mine: list[Rect], still, later: tuple[SkeletonStep, ...], turns: Turns
) -> list:
    """Blocks from the steps after the buffer's release, until it is picked again."""
    rects = []
    for sk in later:
        other = problem.by_name[sk.role.object]
        if other.name == obj.name:
            break
        at = still.get(other.name)
        if sk.role.kind == "release":
            goal = _fixed_goal(problem, sk)
            if goal is None:  # a buffer, a support or a region goal: a variable position
                still[other.name] = None
                continue
            at = still[other.name] = goal
            for part in other.parts:
                c = place_at(as_shape(part.primitive, "aabb"), *at)
                rects += [_grown(c, m) for m in mine]
        if at is None:
            continue
        rects += _hand_anyway(problem, obj, mine, other, at[:2], turns.get(sk.step, BOTH))
        if sk.role.kind == "grasp":
            still[other.name] = None
    return rects


def _hand_anyway(
    problem, obj, mine: list[Rect], other, centre: tuple[float, float], turns: tuple[int, ...]
) -> list:
    """Positions where ``obj`` blocks the hand at ``centre`` (holding ``other``) whichever
    of ``turns`` it takes: with both, pairwise overlaps of the rectangles blocked at each."""
    level = problem.hand.grasp_level(other)
    per_turn = []
    for turn in turns:
        turned = []
        for part, m in zip(obj.parts, mine, strict=True):
            for h in _hand(problem, turn, level, part.height):
                placed = Rect(centre[0] + h.cx, centre[1] + h.cy, h.w, h.d)
                turned.append(_grown(placed, m))
        per_turn.append(turned)
    if len(per_turn) == 1:
        return per_turn[0]
    out = []
    for a in per_turn[0]:
        for b in per_turn[1]:
            r = (max(a[0], b[0]), max(a[1], b[1]), min(a[2], b[2]), min(a[3], b[3]))
            if r[0] < r[2] and r[1] < r[3]:
                out.append(r)
    return out
