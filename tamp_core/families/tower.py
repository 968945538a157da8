"""Tower assembling (Tower): build a three-block tower at a goal location (paper Sec. VI-A-c).

The scene is OP-X's table and hand (docs/families.md) with eight distinct boxes, no two of the
same height:

- ``t1``, ``t2``, ``t3``: short blocks (30-50 mm tall) that must end stacked at the goal pose,
  ``t1`` at the bottom. ``t3`` starts *on* ``t2``, in the goal's order, so it has to wait in a
  buffer while ``t2`` moves (the paper's "A is on B, and ... A has to be placed at a buffer");
- ``o1`` stands on the tower's goal location, ``o2`` obstructs both top-down grasps of ``t1``
  and ``o3`` both of ``t2``: tall obstacles (90-160 mm) that must each move away;
- ``o4`` with ``o5`` on it: a second initial stack, clutter that need not move.

Why the optimal makespan is 14: each of ``o1``-``o3`` must leave its start (a pick and a buffer
placement: 6); ``t1`` needs a pick and a place, ``t2`` a pick and a stack (4); ``t3`` must come
off ``t2`` before ``t2`` can be picked and can only be stacked once ``t2`` is on ``t1``, so it
needs an unstack, a buffer placement, a pick from the buffer and a stack (4). The generator
also builds such a 14-action plan and replays it under the rules (:func:`certificate`), so every
instance has one; the tests validate it with the independent validator.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from tamp_core.families.op import HAND, ROBOT, TABLE
from tamp_core.grounding import GroundedStep, World, on_location, same_place, support_in
from tamp_core.model import Pose, Problem, Rect
from tamp_core.model.geometry import intersects, outside_by
from tamp_core.model.problem import BoxShape, Hand, Object, Table, problem_from_dict
from tamp_core.roles import Family
from tamp_core.rules import blocking_primitive, check_world_step, in_tower_region

ORIENTATIONS = (0.0, math.pi / 2)
BLOCK_WIDTH = (0.035, 0.045)
BLOCK_HEIGHT = (0.03, 0.05)
OBSTACLE_WIDTH = (0.03, 0.05)
OBSTACLE_HEIGHT = (0.09, 0.16)
CLUTTER_WIDTH = (0.04, 0.06)
CLUTTER_HEIGHT = (0.05, 0.08)
GAP = (0.002, 0.015)
"""Clearance between an obstacle and the block it obstructs."""
MIN_HEIGHT_STEP = 0.002
"""Heights differ by at least this much: every block is distinct."""
TOWER = ("t1", "t2", "t3")
BUFFER_DRAWS = 300


class TowerFamily(Family):
    name = "tower"
    sizes = None
    shapes = ("box",)

    def generate(self, size: int | None, seed: int, shape: str = "box") -> Problem:
        if size is not None:
            raise ValueError("the tower family has no size")
        if shape != "box":
            raise ValueError(f"the tower family has shapes box, got {shape!r}")
        rng = np.random.default_rng([seed, 23])
        for _attempt in range(2000):
            problem = _attempt_instance(seed, rng)
            if problem is not None and certificate(problem, seed) is not None:
                return problem
        raise RuntimeError(f"could not generate a tower problem for seed {seed}")


@dataclass
class _Scene:
    """The objects placed so far (with their base heights) and the tower's goal pose."""

    objects: list[Object]
    bases: dict[str, float]
    goal: Pose


def _box(name: str, size: tuple[float, float, float], pose=None, on: str | None = None):
    """An object built without re-validation (the finished problem is validated whole)."""
    shape = BoxShape.model_construct(type="box", size=size)
    start = None if pose is None else tuple(pose)
    return Object.model_construct(name=name, shape=shape, start=start, on=on)


def _sizes(rng, width, height, taken: list[float]) -> tuple[float, float, float] | None:
    w, d = (round(float(rng.uniform(*width)), 4) for _ in range(2))
    h = round(float(rng.uniform(*height)), 4)
    if any(abs(h - t) < MIN_HEIGHT_STEP for t in taken):
        return None
    taken.append(h)
    return (w, d, h)


def _attempt_instance(seed: int, rng: np.random.Generator) -> Problem | None:
    heights: list[float] = []
    dims = {}
    for name, (width, height) in {
        **{t: (BLOCK_WIDTH, BLOCK_HEIGHT) for t in TOWER},
        **{o: (OBSTACLE_WIDTH, OBSTACLE_HEIGHT) for o in ("o1", "o2", "o3")},
        **{o: (CLUTTER_WIDTH, CLUTTER_HEIGHT) for o in ("o4", "o5")},
    }.items():
        size = _sizes(rng, width, height, heights)
        if size is None:
            return None
        dims[name] = size
    hand = Hand.model_validate(HAND)
    goal = (*_table_point(rng, 0.1), float(ORIENTATIONS[rng.integers(2)]))
    scene = _Scene([], {}, goal)
    steps = (
        lambda: _on_goal(rng, scene, dims["o1"], dims["t1"]),
        lambda: _free(rng, scene, "t1", dims["t1"], away=0.15),
        lambda: _obstructor(rng, scene, hand, "o2", dims["o2"], "t1"),
        lambda: _free(rng, scene, "t2", dims["t2"], away=0.15),
        lambda: _stacked(scene, "t3", dims["t3"], "t2"),
        lambda: _obstructor(rng, scene, hand, "o3", dims["o3"], "t2"),
        lambda: _free(rng, scene, "o4", dims["o4"], away=0.12),
        lambda: _stacked(scene, "o5", dims["o5"], "o4"),
    )
    for place in steps:
        if not place():
            return None
    return problem_from_dict(_document(seed, scene), "tower generator")


def _document(seed: int, scene: _Scene) -> dict:
    order = {n: i for i, n in enumerate((*TOWER, "o1", "o2", "o3", "o4", "o5"))}
    objects = sorted(scene.objects, key=lambda o: order[o.name])
    return {
        "name": f"tower-seed{seed}",
        "domain": "tower",
        "family": "tower",
        "seed": seed,
        "table": TABLE,
        "robot": ROBOT,
        "hand": HAND,
        "objects": [o.model_dump(mode="json", exclude_none=True) for o in objects],
        "goals": [{"stack": list(TOWER), "pose": list(scene.goal)}],
    }


def _table_point(rng, margin: float) -> tuple[float, float]:
    (cx, cy), (w, d) = TABLE["center"], TABLE["size"]
    return (
        round(float(cx + rng.uniform(-w / 2 + margin, w / 2 - margin)), 4),
        round(float(cy + rng.uniform(-d / 2 + margin, d / 2 - margin)), 4),
    )


def _pose_of(scene: _Scene, name: str) -> Pose:
    o = next(o for o in scene.objects if o.name == name)
    if o.on is not None:
        return (*_pose_of(scene, o.on)[:2], 0.0)
    assert o.start is not None  # an object on no other stands at its start
    return o.start


def _fits(scene: _Scene, obj: Object, pose: Pose, base: float) -> bool:
    """Inside the table, and clear (by 1 mm) of every object whose height range it shares."""
    region = _region()
    mine = [p for p, _ in obj.footprint(pose)]
    if any(outside_by(p, region) > 0 for p in mine):
        return False
    top = base + obj.height
    for other in scene.objects:
        low = scene.bases[other.name]
        if low >= top - 1e-6 or base >= low + other.height - 1e-6:
            continue
        theirs = [p for p, _ in other.footprint(_pose_of(scene, other.name))]
        if any(intersects(p, q, tol=-0.001) for p in mine for q in theirs):
            return False
    return True


def _region() -> Rect:
    return Table.model_validate(TABLE).region


def _add(scene: _Scene, obj: Object, base: float) -> bool:
    scene.objects.append(obj)
    scene.bases[obj.name] = base
    return True


def _on_goal(rng, scene: _Scene, size, bottom_size) -> bool:
    """``o1``: a tall obstacle whose footprint covers part of the tower's goal footprint."""
    bottom = _box("t1", bottom_size, scene.goal)
    for _ in range(200):
        dx, dy = (float(rng.uniform(-0.02, 0.02)) for _ in range(2))
        pose = (round(scene.goal[0] + dx, 4), round(scene.goal[1] + dy, 4), 0.0)
        o1 = _box("o1", size, pose)
        covers = any(
            intersects(p, q) for p, _ in o1.footprint(pose) for q, _ in bottom.footprint(scene.goal)
        )
        if covers and _fits(scene, o1, pose, 0.0):
            return _add(scene, o1, 0.0)
    return False


def _free(rng, scene: _Scene, name: str, size, away: float) -> bool:
    """A block on the table, at least ``away`` from the goal and from the tower's blocks."""
    for _ in range(300):
        pose = (*_table_point(rng, 0.06), float(ORIENTATIONS[rng.integers(2)]))
        obj = _box(name, size, pose)
        anchors = [scene.goal[:2]] + [_pose_of(scene, t)[:2] for t in TOWER if t in scene.bases]
        if any(math.dist(pose[:2], a) < away for a in anchors):
            continue
        if _near_goal(scene, obj, pose) or not _fits(scene, obj, pose, 0.0):
            continue
        return _add(scene, obj, 0.0)
    return False


def _near_goal(scene: _Scene, obj: Object, pose: Pose) -> bool:
    """Whether ``obj`` at ``pose`` comes within 8 cm of the goal (so within the hand's reach
    when the tower is built)."""
    return math.dist(pose[:2], scene.goal[:2]) < 0.08 + max(_size(obj)[:2]) / 2


def _stacked(scene: _Scene, name: str, size, support: str) -> bool:
    """A block ``on`` another, centred on it."""
    base = scene.bases[support] + next(o for o in scene.objects if o.name == support).height
    obj = _box(name, size, on=support)
    pose = (*_pose_of(scene, support)[:2], 0.0)
    return _fits(scene, obj, pose, base) and _add(scene, obj, base)


def _obstructor(rng, scene: _Scene, hand: Hand, name: str, size, anchor: str) -> bool:
    """A tall obstacle right beside ``anchor`` that blocks both of its top-down grasps."""
    target = next(o for o in scene.objects if o.name == anchor)
    at = _pose_of(scene, anchor)
    ax, ay, _ = at
    for _ in range(400):
        theta = float(ORIENTATIONS[rng.integers(2)])
        obj = _box(name, size, (0.0, 0.0, theta))
        (aw, ad), (bw, bd) = (
            _extent(target, at),
            _extent(obj, (0.0, 0.0, theta)),
        )
        angle, gap = rng.uniform(0, 2 * math.pi), rng.uniform(*GAP)
        c, s = abs(math.cos(angle)), abs(math.sin(angle))
        reach = min(
            ((aw + bw) / 2 + gap) / c if c > 1e-9 else math.inf,
            ((ad + bd) / 2 + gap) / s if s > 1e-9 else math.inf,
        )
        pose = (
            round(ax + reach * math.cos(angle), 4),
            round(ay + reach * math.sin(angle), 4),
            theta,
        )
        obj = _box(name, size, pose)
        blocks = all(
            blocking_primitive(hand, target, (ax, ay, th), obj, pose) is not None
            for th in ORIENTATIONS
        )
        if blocks and not _near_goal(scene, obj, pose) and _fits(scene, obj, pose, 0.0):
            return _add(scene, obj, 0.0)
    return False


def _extent(o: Object, pose: Pose) -> tuple[float, float]:
    w, d, _ = _size(o)
    return (d, w) if abs(pose[2]) > 1e-9 else (w, d)


def _size(o: Object) -> tuple[float, float, float]:
    """A tower object's box: the family makes boxes only."""
    assert isinstance(o.shape, BoxShape), o.name
    return o.shape.size


# --- the 14-action certificate -----------------------------------------------------------------

SKELETON: tuple[tuple[str, str, Literal["grasp", "release"], str], ...] = (
    ("pick(o1)", "o1", "grasp", "start"),
    ("place-buffer(o1)", "o1", "release", "buffer"),
    ("pick(o2)", "o2", "grasp", "start"),
    ("place-buffer(o2)", "o2", "release", "buffer"),
    ("pick(o3)", "o3", "grasp", "start"),
    ("place-buffer(o3)", "o3", "release", "buffer"),
    ("pick(t1)", "t1", "grasp", "start"),
    ("place(t1)", "t1", "release", "goal"),
    ("unstack(t3, t2)", "t3", "grasp", on_location("t2")),
    ("place-buffer(t3)", "t3", "release", "buffer"),
    ("pick(t2)", "t2", "grasp", "start"),
    ("stack(t2, t1)", "t2", "release", on_location("t1")),
    ("pick-buffer(t3)", "t3", "grasp", "buffer"),
    ("stack(t3, t2)", "t3", "release", on_location("t2")),
)
"""A shortest plan of every tower instance (see the module's docstring for why)."""


def certificate(problem: Problem, seed: int) -> list[GroundedStep] | None:
    """A grounding of :data:`SKELETON` that passes every rule at every step, or None.

    Buffers are drawn on the table outside the tower's region, grasp turns tried in turn; a
    few whole replays are tried, since a buffer can be in the way of a later step.
    """
    rng = np.random.default_rng([seed, 29])
    for _attempt in range(8):
        steps = _replay(problem, rng)
        if steps is not None:
            return steps
    return None


def _replay(problem: Problem, rng) -> list[GroundedStep] | None:
    world, steps = World.initial(problem), []
    for i, (action, obj, kind, location) in enumerate(SKELETON):
        for hand in _hands(problem, world, rng, obj, kind, location):
            pose = world.poses[obj] if kind == "grasp" else world.released_pose(obj, hand)
            step = GroundedStep(i, action, obj, kind, location, hand, pose)
            in_the_way = location == "buffer" and in_tower_region(problem, obj, pose) is not None
            if kind == "release" and in_the_way:
                continue
            if not check_world_step(problem, world, step):
                break
        else:
            return None
        world = world.apply(step)
        steps.append(step)
    return steps


def _hands(problem: Problem, world: World, rng, obj: str, kind: str, location: str):
    """Candidate hand poses for one step: where the object is (grasp), at its goal or its
    support (both fixed), or at drawn buffer points."""
    turns = ORIENTATIONS if rng.random() < 0.5 else ORIENTATIONS[::-1]
    if kind == "grasp":
        x, y, _ = world.poses[obj]
        yield from ((x, y, th) for th in turns)
    elif location == "goal":
        goal = problem.goal_of(obj)
        assert goal is not None  # the tower's goals are poses (t1's), or stacking "on U"
        for th in turns:
            landed = world.released_pose(obj, (goal[0], goal[1], th))
            if same_place(problem, obj, landed, goal):
                yield (goal[0], goal[1], th)
    elif (support := support_in(location)) is not None:
        x, y, _ = world.poses[support]
        yield from ((x, y, th) for th in turns)
    else:
        for _ in range(BUFFER_DRAWS):
            x, y = _table_point(rng, 0.03)
            yield (x, y, turns[int(rng.integers(2))])
