"""Chessboard (Chess): set up the 8 blue back-rank pieces among red ones (paper Sec. VI-A-b).

The blue king, queen, two rooks, two bishops and two knights start on random squares of a
chessboard among red pieces (movable obstacles without goals); each blue piece's goal is its
square in the initial chess position (rank 1). Pieces are cylinders with FIDE/Staunton
proportions (documented in docs/families.md):

- board: 2.25 in (57.15 mm) squares, 457.2 mm across, centred on the OP-X table (0.60 x 0.60 m
  at (0.45, 0) m in front of the robot base), rank 1 on the robot's side, file a to its left;
- heights (FIDE Standards of Chess Equipment 2.3): king 95, queen 85, bishop 70, knight 60,
  rook 55 mm; base diameters (FIDE 2.4: 40-50 % of the height): 44, 40, 33, 30, 27.5 mm;
- hand: the circle hand of OP-X (``HAND_CIRCLES``: fingers 97 mm apart, palm 55 mm above the
  fingertips), closing 43 mm below a piece's top, so the palm passes 12 mm above it;
- red pieces: a queen, a rook and a knight; every piece starts on its own random square of
  ranks 3-8 (the two home ranks are left free, as the goals' neighbourhood).

That grasp depth is what makes Chess Chess. Fingers on a square reach the adjacent squares
along the closing direction, and the palm covers all eight neighbours, 12 mm above the top of
the piece held. So a short piece next to one more than 12 mm taller (a rook, knight or bishop
next to a queen or king) cannot be grasped in either orientation, and a short piece cannot be
placed at its goal once a taller neighbour stands at its own: the bishop c1 must be set up
before the queen, the bishop f1 before the king (paper Sec. VI-A-b, Fig. 1c-d).

Every generated instance is checked to be solvable: :func:`reference_plan` builds a plan by a
greedy rule (place a piece when it can go to its goal without shutting a neighbour out, else
move an obstructing piece to a free buffer spot), and an instance is kept only when it
succeeds. The tests validate those plans with the independent validator.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tamp_core.families.op import HAND_CIRCLES, ROBOT, TABLE
from tamp_core.model import Pose, Problem
from tamp_core.model.geometry import Circle, Primitive, intersects, outside_by
from tamp_core.model.problem import problem_from_dict
from tamp_core.roles import Family
from tamp_core.rules import blocking_primitive, check_step

SQUARE = 0.05715
"""Side of a board square: 2.25 in, the US Chess tournament board for a 95 mm king."""
BOARD_CENTER = tuple(TABLE["center"])
FILES = "abcdefgh"

PIECES: dict[str, tuple[float, float]] = {
    "king": (0.095, 0.022),
    "queen": (0.085, 0.020),
    "bishop": (0.070, 0.0165),
    "knight": (0.060, 0.015),
    "rook": (0.055, 0.01375),
}
"""Height and base radius (m) of each kind of piece: FIDE heights, bases 46-50 % of them."""

BLUE: tuple[tuple[str, str, str], ...] = (
    ("ra", "rook", "a"),
    ("nb", "knight", "b"),
    ("bc", "bishop", "c"),
    ("q", "queen", "d"),
    ("k", "king", "e"),
    ("bf", "bishop", "f"),
    ("ng", "knight", "g"),
    ("rh", "rook", "h"),
)
"""Blue pieces: name (piece letter, and the goal file for the pairs), kind, goal file."""

RED: tuple[tuple[str, str], ...] = (
    ("red-q", "queen"),
    ("red-r", "rook"),
    ("red-n", "knight"),
)
"""Red pieces (movable obstacles without goals): a queen, tall enough to shut a short blue
piece in (the paper's Fig. 1c), and two short pieces that only crowd the board."""

START_RANKS = range(3, 9)
"""Ranks the pieces start on: never the blue goal rank or the rank in front of it."""

GRASP_DEPTH = 0.043
"""Fingertips close this far below a piece's top (a low, secure grasp), so the palm's underside
(55 mm above the fingertips) passes 12 mm above it and is caught by any neighbour more than
12 mm taller. With a shallow 20 mm grasp (OP-X's) the palm would clear every neighbour but the
king, and the goal rank would impose no order at all, unlike the paper's Chess."""
HAND = {**HAND_CIRCLES, "grasp_depth": GRASP_DEPTH}

ORIENTATIONS = (0.0, math.pi / 2)
BUFFER_STEP = 0.01
"""Spacing (m) of the grid of candidate buffer spots searched by :func:`reference_plan`."""


def square_center(file: str, rank: int) -> tuple[float, float]:
    """The table coordinates of a square: ranks run away from the robot (+x), file a at +y."""
    cx, cy = BOARD_CENTER
    return (
        round(cx + (rank - 4.5) * SQUARE, 6),
        round(cy + (3.5 - FILES.index(file)) * SQUARE, 6),
    )


class ChessFamily(Family):
    name = "chess"
    sizes = None
    default_size = None
    shapes = ("circle",)

    def generate(self, size: int | None, seed: int, shape: str = "circle") -> Problem:
        if size is not None:
            raise ValueError("chess has no size parameter")
        if shape not in self.shapes:
            raise ValueError(f"chess shapes are {', '.join(self.shapes)}, got {shape!r}")
        rng = np.random.default_rng([seed, 64])
        for _attempt in range(200):
            problem = _attempt_instance(seed, rng)
            if reference_plan(problem) is not None:
                return problem
        raise RuntimeError(f"could not generate a solvable chess instance for seed {seed}")


def _attempt_instance(seed: int, rng: np.random.Generator) -> Problem:
    """Every piece, blue and red, on its own random square of START_RANKS."""
    squares = [(f, r) for r in START_RANKS for f in FILES]
    chosen = rng.choice(len(squares), size=len(BLUE) + len(RED), replace=False)
    blue_at = [squares[i] for i in chosen[: len(BLUE)]]
    red_at = [squares[i] for i in chosen[len(BLUE) :]]
    objects = [
        _piece(name, kind, square_center(*sq))
        for (name, kind, _), sq in zip(BLUE, blue_at, strict=True)
    ] + [
        _piece(name, kind, square_center(*sq)) for (name, kind), sq in zip(RED, red_at, strict=True)
    ]
    goals = [{"object": name, "pose": [*square_center(file, 1), 0.0]} for name, _, file in BLUE]
    document = {
        "name": f"chess-seed{seed}",
        "domain": "op",
        "family": "chess",
        "seed": seed,
        "table": TABLE,
        "robot": ROBOT,
        "hand": HAND,
        "objects": objects,
        "goals": goals,
    }
    return problem_from_dict(document, "chess generator")


def _piece(name: str, kind: str, xy: tuple[float, float]) -> dict:
    height, radius = PIECES[kind]
    return {
        "name": name,
        "shape": {"type": "cylinder", "radius": radius, "height": height},
        "start": [xy[0], xy[1], 0.0],
    }


# --- a witness plan -----------------------------------------------------------------------------


@dataclass(frozen=True)
class Move:
    """One action of a reference plan, in the terms of a plan file's action."""

    action: str
    object: str
    kind: str
    location: str
    hand_pose: Pose
    object_pose: Pose


def reference_plan(problem: Problem, max_actions: int = 80) -> list[Move] | None:
    """A plan that sets up every goal, found greedily, or None if the greedy rule gets stuck.

    Why greedy is enough as a witness: a piece is placed at its goal only when no pending
    piece's goal placement is shut out by it for good, and an object is buffered only at a spot
    that obstructs nothing still to be done (no grasp, goal or goal release of a piece not yet
    set up), so every step keeps the rest of the task possible; it is not shortest.
    """
    poses: dict[str, Pose] = {o.name: problem.start_pose(o.name) for o in problem.objects}
    where = {o.name: "start" for o in problem.objects}
    pending = [g.bottom for g in problem.goals]
    done: set[str] = set()
    moves: list[Move] = []
    while pending:
        if len(moves) >= max_actions:
            return None
        name = _ready_for_goal(problem, poses, pending, done)
        if name is not None:
            goal = _goal(problem, name)
            release = _release_theta(problem, poses, name, goal)
            assert release is not None
            _transfer(problem, poses, where, moves, name, "goal", goal, release)
            pending.remove(name)
            done.add(name)
            continue
        blocker = _blocker(problem, poses, pending, done)
        if blocker is None:
            return None
        spot = _buffer_spot(problem, poses, blocker, pending, done)
        if spot is None:
            return None
        _transfer(problem, poses, where, moves, blocker, "buffer", spot[0], spot[1])
    return moves


def _transfer(
    problem: Problem,
    poses: dict[str, Pose],
    where: dict[str, str],
    moves: list[Move],
    name: str,
    to: str,
    pose: Pose,
    release_theta: float,
) -> None:
    """Pick ``name`` where it stands and release it at ``pose`` with the hand at
    ``release_theta``; the object turns with the hand (rigid grasp)."""
    grasp_theta = _grasp_theta(problem, poses, name)
    assert grasp_theta is not None
    x, y, ot = poses[name]
    pick = "pick" if where[name] == "start" else "pick-buffer"
    moves.append(
        Move(f"{pick}({name})", name, "grasp", where[name], (x, y, grasp_theta), (x, y, ot))
    )
    landed = (pose[0], pose[1], ot + release_theta - grasp_theta)
    place = "place" if to == "goal" else "place-buffer"
    hand = (pose[0], pose[1], release_theta)
    moves.append(Move(f"{place}({name})", name, "release", to, hand, landed))
    poses[name] = landed
    where[name] = to


def _grasp_theta(problem: Problem, poses, name: str) -> float | None:
    """The first top-down hand orientation that grasps ``name`` where it stands, if any."""
    x, y, _ = poses[name]
    for theta in ORIENTATIONS:
        if not check_step(problem, poses, name, "grasp", (x, y, theta), poses[name], 0):
            return theta
    return None


def _release_theta(problem: Problem, poses, name: str, pose: Pose) -> float | None:
    """The first hand orientation that releases ``name`` at ``pose`` without a violation."""
    for theta in ORIENTATIONS:
        if not check_step(problem, poses, name, "release", (pose[0], pose[1], theta), pose, 0):
            return theta
    return None


def _shuts_out(problem: Problem, name: str, pending, done: set[str]) -> bool:
    """Whether ``name`` at its goal leaves some other pending piece no way to its own goal,
    counting only pieces already set up: those never move again."""
    final = {n: _goal(problem, n) for n in done | {name}}
    hand = problem.hand
    for other in pending:
        if other == name:
            continue
        target, goal = problem.by_name[other], _goal(problem, other)
        free = [
            all(
                blocking_primitive(hand, target, (goal[0], goal[1], th), problem.by_name[n], p)
                is None
                for n, p in final.items()
            )
            for th in ORIENTATIONS
        ]
        if not any(free):
            return True
    return False


def _ready_for_goal(problem: Problem, poses, pending, done: set[str]) -> str | None:
    """A pending piece that can be picked and placed at its goal now, without shutting out
    another pending piece's goal."""
    for name in pending:
        if _grasp_theta(problem, poses, name) is None:
            continue
        goal = _goal(problem, name)
        if _release_theta(problem, poses, name, goal) is None:
            continue
        if not _shuts_out(problem, name, pending, done):
            return name
    return None


def _blocker(problem: Problem, poses, pending, done: set[str]) -> str | None:
    """A graspable object in the way of a pending piece: on its goal, obstructing its grasp,
    or obstructing the hand at its goal. Objects on goals come first (they must move)."""
    hand = problem.hand
    on_goal, in_way = [], []
    for name in pending:
        target, goal = problem.by_name[name], _goal(problem, name)
        for other in problem.objects:
            if other.name == name or other.name in done:
                continue
            pose = poses[other.name]
            mine = [p for p, _ in target.footprint(goal)]
            if any(intersects(m, q) for m in mine for q, _ in other.footprint(pose)):
                on_goal.append(other.name)
                continue
            x, y, _ = poses[name]
            for th in ORIENTATIONS:
                at_start = blocking_primitive(hand, target, (x, y, th), other, pose)
                at_goal = blocking_primitive(hand, target, (goal[0], goal[1], th), other, pose)
                if at_start is not None or at_goal is not None:
                    in_way.append(other.name)
                    break
    for name in on_goal + in_way:
        if _grasp_theta(problem, poses, name) is not None:
            return name
    return None


def _buffer_spot(
    problem: Problem, poses: dict[str, Pose], name: str, pending: list[str], done: set[str]
) -> tuple[Pose, float] | None:
    """A spot for ``name`` that obstructs nothing left to do, searched on a grid over the
    table: it keeps clear of every goal of a pending piece and of every object not set up
    (its grasps, and the hand at its goal), and is itself graspable later."""
    obj, hand = problem.by_name[name], problem.hand
    region = problem.table.region
    x0, y0, x1, y1 = region.bounds()
    reach = _reach(problem)
    goals = {n: _goal(problem, n) for n in pending}
    others = [o for o in problem.objects if o.name != name and o.name not in done]
    nx, ny = int((x1 - x0) / BUFFER_STEP), int((y1 - y0) / BUFFER_STEP)
    # farthest from the goal rank first: buffers there cannot interfere with the set-up
    for i in reversed(range(nx + 1)):
        for j in range(ny + 1):
            spot = (round(x0 + i * BUFFER_STEP, 4), round(y0 + j * BUFFER_STEP, 4), poses[name][2])
            if any(outside_by(p, region) > 0 for p, _ in obj.footprint(spot)):
                continue
            if any(math.dist(spot[:2], g[:2]) < reach for g in goals.values()):
                continue
            near = [o for o in others if math.dist(spot[:2], poses[o.name][:2]) < reach]
            if any(_obstructs(hand, o, poses[o.name], goals.get(o.name), obj, spot) for o in near):
                continue
            theta = _release_theta(problem, poses, name, spot)
            if theta is None:
                continue
            moved = {**poses, name: spot}
            if _grasp_theta(problem, moved, name) is None:
                continue
            return spot, theta
    return None


def _obstructs(hand, other, pose: Pose, goal: Pose | None, obj, spot: Pose) -> bool:
    """``obj`` at ``spot`` blocks some grasp of ``other`` where it stands (or at its goal)."""
    for th in ORIENTATIONS:
        if blocking_primitive(hand, other, (pose[0], pose[1], th), obj, spot) is not None:
            return True
        if (
            goal is not None
            and blocking_primitive(hand, other, (goal[0], goal[1], th), obj, spot) is not None
        ):
            return True
    return False


def _reach(problem: Problem) -> float:
    """How far apart a grasp point and a piece can be and still interact: the hand's extent
    plus the widest piece, with a millimetre to spare."""
    hand = max(math.hypot(*hp.center) + _radius(hp.primitive) for hp in problem.hand.primitives)
    widest = max(_radius(p.primitive) for o in problem.objects for p in o.parts)
    return hand + widest + 0.001


def _radius(prim: Primitive) -> float:
    """The radius of the smallest disc about the primitive's centre that covers it."""
    return prim.r if isinstance(prim, Circle) else math.hypot(prim.w, prim.d) / 2


def _goal(problem: Problem, name: str) -> Pose:
    """The pose a piece must end at: every chess goal is a piece at a pose."""
    goal = problem.goal_of(name)
    assert goal is not None, name
    return goal
