"""Obstructed Pick (OP-X): a short object hemmed in by X-1 taller ones (paper Sec. VI-A-a).

Dimensions are those of a UR5 with a Robotiq-2F-85-class parallel-jaw gripper beside a small
table (documented in docs/families.md):

- table 0.60 x 0.60 m, centred 0.45 m in front of the robot base;
- hand: two fingers 12 x 22 mm at the 85 mm stroke, a palm 120 x 50 mm whose underside is
  55 mm above the fingertips; fingertips close 20 mm below the grasped object's top;
- target: a box 30-40 mm wide, 30-40 mm tall; blockers: boxes 30-60 mm wide, 100-160 mm tall.

The generator guarantees what makes OP-X OP-X: every blocker obstructs *both* top-down grasps
(θ = 0 and θ = π/2) of the target, or of another blocker that must itself move. So no blocker
can stay where it is, each needs a pick and a buffer placement, the target a pick and a place,
and the optimal makespan is exactly 2X. It also checks that the blockers can be cleared in some
order and that the goal is free, so an instance always has such a plan.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from tamp_core.model import Problem
from tamp_core.model.geometry import Pose, intersects, outside_by
from tamp_core.model.problem import BoxShape, CylinderShape, Hand, Object, Table, problem_from_dict
from tamp_core.roles import Family
from tamp_core.rules import blocking_primitive

TABLE = {"center": [0.45, 0.0], "size": [0.6, 0.6]}
ROBOT = {"base": [0.0, 0.0, 0.0]}
HAND = {
    "grasp_depth": 0.02,
    "primitives": [
        {"name": "finger-left", "type": "box", "center": [-0.0485, 0.0], "size": [0.012, 0.022]},
        {"name": "finger-right", "type": "box", "center": [0.0485, 0.0], "size": [0.012, 0.022]},
        {
            "name": "palm",
            "type": "box",
            "center": [0.0, 0.0],
            "size": [0.14, 0.065],
            "bottom": 0.055,
        },
    ],
}
HAND_CIRCLES = {
    "grasp_depth": 0.02,
    "primitives": [
        {"name": "finger-left", "type": "circle", "center": [-0.0485, 0.0], "radius": 0.0125},
        {"name": "finger-right", "type": "circle", "center": [0.0485, 0.0], "radius": 0.0125},
        # three discs covering the 140 x 65 mm palm (corners included)
        {
            "name": "palm-left",
            "type": "circle",
            "center": [-0.045, 0.0],
            "radius": 0.042,
            "bottom": 0.055,
        },
        {"name": "palm", "type": "circle", "center": [0.0, 0.0], "radius": 0.042, "bottom": 0.055},
        {
            "name": "palm-right",
            "type": "circle",
            "center": [0.045, 0.0],
            "radius": 0.042,
            "bottom": 0.055,
        },
    ],
}
"""The same hand for the circle model (``--shape circle``): discs that cover each box."""
SHAPES = ("box", "circle")
TARGET_WIDTH = (0.03, 0.04)
TARGET_HEIGHT = (0.03, 0.04)
BLOCKER_WIDTH = (0.03, 0.06)
BLOCKER_HEIGHT = (0.09, 0.18)
GAP = (0.002, 0.02)
"""Clearance between a new blocker and the object it obstructs."""
ORIENTATIONS = (0.0, math.pi / 2)


class OpFamily(Family):
    name = "op"
    sizes = range(3, 16)
    default_size = 3

    shapes = SHAPES

    def generate(self, size: int | None, seed: int, shape: str = "box") -> Problem:
        x = self.default_size if size is None else size
        if x not in self.sizes:
            raise ValueError(f"OP-X needs X in {self.sizes.start}..{self.sizes.stop - 1}, got {x}")
        if shape not in SHAPES:
            raise ValueError(f"OP-X shapes are {', '.join(SHAPES)}, got {shape!r}")
        rng = np.random.default_rng([seed, x] if shape == "box" else [seed, x, 1])
        for _attempt in range(1000):
            problem = _attempt_instance(x, seed, rng, shape)
            if problem is not None:
                return problem
        raise RuntimeError(f"could not generate OP-{x} for seed {seed}")


def _sample(rng: np.random.Generator, name: str, width, height, pose, shape: str) -> Object:
    """A box of sampled width, depth and height, or a cylinder of sampled diameter."""
    w, d = (round(float(rng.uniform(*width)), 4) for _ in range(2))
    h = round(float(rng.uniform(*height)), 4)
    dims = (w, d, h) if shape == "box" else (round(w / 2, 4), h)
    return _object(name, dims, pose)


def _object(name: str, dims: tuple[float, ...], pose: Sequence[float]) -> Object:
    """An object built without re-validation: the generator's candidates are many and the
    finished problem is validated as a whole. ``dims``: (w, d, h) for a box, (r, h) else."""
    shape: BoxShape | CylinderShape
    if len(dims) == 3:
        shape = BoxShape.model_construct(type="box", size=dims)
    else:
        shape = CylinderShape.model_construct(type="cylinder", radius=dims[0], height=dims[1])
    return Object.model_construct(name=name, shape=shape, start=tuple(pose))


def _dims(o: Object) -> tuple[float, ...]:
    s = o.shape
    if isinstance(s, BoxShape):
        return s.size
    assert isinstance(s, CylinderShape)  # the generator makes boxes and cylinders only
    return (s.radius, s.height)


def _start(o: Object) -> Pose:
    """Where a generated object stands: the generator puts each one on the table."""
    assert o.start is not None
    return o.start


def _document(x: int, seed: int, objects: list[Object], goal, shape: str) -> dict:
    return {
        "name": f"op-{x}-seed{seed}" + ("" if shape == "box" else f"-{shape}"),
        "domain": "op",
        "family": "op",
        "size": x,
        "seed": seed,
        "table": TABLE,
        "robot": ROBOT,
        "hand": HAND if shape == "box" else HAND_CIRCLES,
        "objects": [o.model_dump(mode="json") for o in objects],
        "goals": [{"object": "target", "pose": goal}],
    }


def _attempt_instance(x: int, seed: int, rng: np.random.Generator, shape: str) -> Problem | None:
    region = Table.model_validate(TABLE).region
    hand = Hand.model_validate(HAND if shape == "box" else HAND_CIRCLES)
    margin = 0.12
    cx, cy = TABLE["center"]
    half = TABLE["size"][0] / 2 - margin
    target_pose = [
        round(float(cx + rng.uniform(-half, half)), 4),
        round(float(cy + rng.uniform(-half, half)), 4),
        float(ORIENTATIONS[rng.integers(2)]),
    ]
    objects = [_sample(rng, "target", TARGET_WIDTH, TARGET_HEIGHT, target_pose, shape)]
    for i in range(1, x):
        placed = _place_blocker(rng, f"b{i}", objects, hand, region, shape)
        if placed is None:
            return None
        objects.append(placed)
    if not _clearable(objects, hand):
        return None
    goal = _free_goal(rng, objects, hand, region)
    if goal is None:
        return None
    return problem_from_dict(_document(x, seed, objects, goal, shape), f"op-{x} generator")


def _obstructs(hand, anchor: Object, other: Object) -> bool:
    """``other`` blocks both top-down grasps of ``anchor`` where they both stand."""
    x, y, _ = _start(anchor)
    return all(
        blocking_primitive(hand, anchor, (x, y, theta), other, _start(other)) is not None
        for theta in ORIENTATIONS
    )


def _fits(obj: Object, objects: list[Object], region) -> bool:
    mine = [p for p, _ in obj.footprint(_start(obj))]
    if any(outside_by(p, region) > 0 for p in mine):
        return False
    return not any(
        intersects(p, q, tol=-0.001)
        for o in objects
        for q, _ in o.footprint(_start(o))
        for p in mine
    )


def _place_blocker(
    rng, name: str, objects: list[Object], hand, region, shape: str
) -> Object | None:
    """A blocker that obstructs the target (preferred) or an earlier blocker."""
    for _ in range(400):
        anchor = objects[0] if rng.random() < 0.5 else objects[rng.integers(len(objects))]
        blocker = _sample(rng, name, BLOCKER_WIDTH, BLOCKER_HEIGHT, [0.0, 0.0, 0.0], shape)
        ax, ay, _ = _start(anchor)
        aw, ad = _extent(anchor)
        bw, bd = _extent(blocker)
        theta = float(ORIENTATIONS[rng.integers(2)])
        if theta:
            bw, bd = bd, bw
        angle = rng.uniform(0, 2 * math.pi)
        gap = rng.uniform(*GAP)
        # distance along the direction at which the two boxes' edges are `gap` apart
        c, s = abs(math.cos(angle)), abs(math.sin(angle))
        reach = min(
            ((aw + bw) / 2 + gap) / c if c > 1e-9 else math.inf,
            ((ad + bd) / 2 + gap) / s if s > 1e-9 else math.inf,
        )
        pose = [
            round(ax + reach * math.cos(angle), 4),
            round(ay + reach * math.sin(angle), 4),
            theta,
        ]
        blocker = _object(name, _dims(blocker), pose)
        if _fits(blocker, objects, region) and _obstructs(hand, anchor, blocker):
            return blocker
    return None


def _extent(o: Object) -> tuple[float, float]:
    """Width and depth of the object's footprint where it stands."""
    if isinstance(o.shape, CylinderShape):
        return (2 * o.shape.radius, 2 * o.shape.radius)
    assert isinstance(o.shape, BoxShape)
    w, d = o.shape.size[0], o.shape.size[1]
    return (d, w) if abs(_start(o)[2]) > 1e-9 else (w, d)


def _clearable(objects: list[Object], hand) -> bool:
    """Blockers can be picked one at a time, each with some grasp clear of those left."""
    left = list(objects[1:])
    while left:
        for o in left:
            others = [p for p in objects if p is not o and (p in left or p is objects[0])]
            if any(
                all(
                    blocking_primitive(hand, o, (_start(o)[0], _start(o)[1], th), p, _start(p))
                    is None
                    for p in others
                )
                for th in ORIENTATIONS
            ):
                left.remove(o)
                break
        else:
            return False
    return True


def _free_goal(rng, objects: list[Object], hand, region) -> list[float] | None:
    """A goal for the target clear of every start footprint and of the hand's reach."""
    target = objects[0]
    half_w, half_d = TABLE["size"][0] / 2 - 0.03, TABLE["size"][1] / 2 - 0.03
    cx, cy = TABLE["center"]
    for _ in range(500):
        pose = [
            round(float(cx + rng.uniform(-half_w, half_w)), 4),
            round(float(cy + rng.uniform(-half_d, half_d)), 4),
            _start(target)[2],
        ]
        moved = _object(target.name, _dims(target), pose)
        if not _fits(moved, objects, region):
            continue
        if math.dist(pose[:2], _start(target)[:2]) < 0.15:
            continue
        clear = [
            all(
                blocking_primitive(hand, target, (pose[0], pose[1], th), o, _start(o)) is None
                for o in objects[1:]
            )
            for th in ORIENTATIONS
        ]
        if all(clear):
            return pose
    return None
