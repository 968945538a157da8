"""The ``grid`` grounder: every step in order, each choice checked, buffers on a grid.

It walks the skeleton step by step. A grasp or a release at a goal pose or on a support has
its hand position fixed, so only the hand's turn is chosen (0 or a quarter turn); a buffer
placement tries the points of a grid over the table, the most open first (farthest from every
other object and every goal), each at both turns, and a placement at a region goal the
region's centre and the grid points where the object lies inside the region, the same way.
Every candidate goes to the motion backend's ``check``; the first one it accepts is kept. When no candidate of a step is accepted, the skeleton is reported
``failed`` at that step, and the feedback policy blocks that step's state-action pair.

It is greedy: it never revisits an earlier step, so a buffer it chose can stand in the way of
a later step. It proves nothing (it never says ``infeasible``): a finer grid might succeed.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterator

from pydantic import BaseModel, ConfigDict, Field

from tamp_core import (
    GroundedStep,
    GroundedTask,
    Grounder,
    Grounding,
    GroundingResult,
    GroundingStatus,
    OptionError,
    Pose,
    Problem,
    Skeleton,
    SkeletonStep,
    StepCheck,
    World,
    outside_goal_region,
    same_place,
    support_in,
)

EXACT_FIT_M = 1e-9
"""How far a footprint may stick out of a goal region at a candidate: rounding only (an object
exactly as wide as its region, at the region's centre)."""
TURNS = (0.0, math.pi / 2)
"""The hand's turns at a grasp or a release (the hand is symmetric under a half turn)."""
MAX_POINTS = 100_000
"""The most grid points over the table: each buffer step sorts them all (about 0.3 s for
100,000), so a finer grid would overrun the deadline (``spacing: 1e-300`` took 18 GB)."""


class GridOptions(BaseModel):
    """Options of the ``grid`` grounder; an unknown key is an error naming it."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    spacing: float = Field(
        default=0.04,
        gt=0,
        le=1000,
        description=f"distance between grid points (m); at most {MAX_POINTS:,} over the table",
    )


class GridGrounder(Grounder[GridOptions]):
    """Tries buffer positions on a grid, the most open first, checking every step.

    ``Grounder[GridOptions]`` makes ``GridOptions`` its ``Options`` (what the pipeline's
    options are checked against) and ``self.options`` a ``GridOptions`` to type checkers.
    """

    name = "grid"

    def __init__(
        self, problem: Problem, task: GroundedTask, options: GridOptions, seed: int
    ) -> None:
        super().__init__(problem, task, options, seed)
        (w, d), step = problem.table.size, options.spacing
        points = (w / step) * (d / step)  # inf for a tiny spacing: refused too
        if points > MAX_POINTS:  # a bad option: exit 2, naming it
            many = f"{points:,.0f}" if math.isfinite(points) else "too many"
            raise OptionError(
                "spacing",
                f"{step:g} m puts {many} points on the {w:g} x {d:g} m table; at most "
                f"{MAX_POINTS:,}: choose a spacing of at least {_up(math.sqrt(w * d / MAX_POINTS))}",
            )

    def ground(self, skeleton: Skeleton, check: StepCheck, deadline: float) -> GroundingResult:
        world = World.initial(self.problem)
        steps: list[GroundedStep] = []
        for sk in skeleton.steps:
            reason = "no candidate"
            for step in self._candidates(world, sk):
                if time.monotonic() > deadline:
                    return GroundingResult(GroundingStatus.TIMEOUT, reason="deadline reached")
                failure = check(world, step)
                if failure is None:
                    break
                reason = failure.reason
            else:
                return GroundingResult(
                    GroundingStatus.FAILED,
                    failed_step=sk.step,
                    reason=f"step {sk.step} ({sk.action.name}): {reason}",
                )
            world = world.apply(step)
            steps.append(step)
        return GroundingResult(GroundingStatus.GROUNDED, Grounding(tuple(steps)))

    def _candidates(self, world: World, sk: SkeletonStep) -> Iterator[GroundedStep]:
        """The steps to try for ``sk``, in order: its object pose is where the hand puts it."""
        obj, kind, location = sk.role.object, sk.role.kind, sk.role.location
        for hand in self._hand_poses(world, obj, kind, location):
            pose = world.poses[obj] if kind == "grasp" else world.released_pose(obj, hand)
            yield GroundedStep(sk.step, sk.action.name, obj, kind, location, hand, pose)

    def _hand_poses(self, world: World, obj: str, kind: str, location: str) -> Iterator[Pose]:
        if kind == "grasp":  # the hand goes where the object stands
            x, y, _ = world.poses[obj]
            yield from ((x, y, turn) for turn in TURNS)
        elif location == "goal" and (region := self.problem.goal_region(obj)) is not None:
            yield from self._in_region(world, obj, (region.cx, region.cy))
        elif location == "goal":  # the turns that put the object at its goal orientation
            goal = self.problem.goal_of(obj)
            if goal is None:  # an upper object of a stack goal: it goes "on U", never here
                return
            for turn in TURNS:
                hand = (goal[0], goal[1], turn)
                if same_place(self.problem, obj, world.released_pose(obj, hand), goal):
                    yield hand
        elif (support := support_in(location)) is not None:  # stacking: centred on the support
            x, y, _ = world.poses[support]
            yield from ((x, y, turn) for turn in TURNS)
        else:  # a buffer: grid points, the most open first
            taken = [p[:2] for name, p in world.poses.items() if name != obj]
            taken += _goal_points(self.problem)
            points = sorted(self._grid(), key=lambda p: -min(math.dist(p, q) for q in taken))
            yield from ((x, y, turn) for x, y in points for turn in TURNS)

    def _in_region(self, world: World, obj: str, centre: tuple[float, float]) -> Iterator[Pose]:
        """A region goal: the grid points (and the region's ``centre``) at which the object,
        at either turn, lies inside the region; the most open first, as for a buffer."""
        taken = [p[:2] for name, p in world.poses.items() if name != obj]
        points = sorted(
            [centre, *self._grid()],
            key=lambda p: -min((math.dist(p, q) for q in taken), default=0.0),
        )
        for x, y in points:
            for turn in TURNS:
                outside = outside_goal_region(
                    self.problem, obj, world.released_pose(obj, (x, y, turn))
                )
                if outside is not None and outside <= EXACT_FIT_M:
                    yield (x, y, turn)

    def _grid(self) -> list[tuple[float, float]]:
        """Points of a square grid over the table, ``spacing`` apart, none on its edge."""
        (cx, cy), (w, d) = self.problem.table.center, self.problem.table.size
        step = self.options.spacing
        nx, ny = int(w / step), int(d / step)
        x0, y0 = cx - (nx - 1) * step / 2, cy - (ny - 1) * step / 2
        return [(x0 + i * step, y0 + j * step) for i in range(nx) for j in range(ny)]


def _up(x: float) -> str:
    """``x`` rounded up to three significant digits."""
    unit = 10.0 ** (math.floor(math.log10(x)) - 2)
    return f"{math.ceil(x / unit) * unit:.3g}"


def _goal_points(problem: Problem) -> list[tuple[float, float]]:
    """Where the goals are, for keeping buffers away: each one's pose, or its region's
    centre (a goal has one or the other)."""
    points = []
    for goal in problem.goals:
        if goal.pose is not None:
            points.append((goal.pose[0], goal.pose[1]))
        elif goal.region is not None:
            points.append(goal.region.center)
    return points
