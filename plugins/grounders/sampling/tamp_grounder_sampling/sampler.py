"""The sampling baselines of the paper: SMP1 and SMP2.

Both walk the skeleton in order and sample what it leaves open: a hand orientation
θ ∈ {0, π/2} at every grasp and release, a pose on the table for every buffer placement, and
a pose inside the region for every placement at a region goal.
Each sampled step is handed to the motion backend's step check, as the baseline of
Dantam et al. does with its motion planner. On the first step that fails, SMP1 gives up and
reports the step, so the feedback policy blocks that state-action pair. SMP2 first retries the
failed step with the other hand orientation, and gives up only if that fails too.

A buffer pose is drawn uniformly on the table until one passes the check of its own release
(``buffer_samples`` draws at most), as a placement sampler draws collision-free placements;
what sampling cannot see is whether that pose will be in the way of a *later* step, such as
a tower still to be built (``keep_off_towers`` skips draws in a tower goal's region, as the
optimization grounders exclude it; off by default, as in the paper's baselines). A stacking
release has its pose fixed, centred on the support, so only its turn is sampled.

The random stream is seeded once per solve, so a run is reproducible for a pipeline seed.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterator
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from tamp_core.domains import GroundedTask
from tamp_core.grounding import (
    GroundedStep,
    Grounding,
    GroundingResult,
    GroundingStatus,
    World,
    same_place,
    support_in,
)
from tamp_core.model import TOLERANCE_M, Pose, Problem, Rect
from tamp_core.model.geometry import Circle, Primitive, footprint_bounds
from tamp_core.roles import Grounder, StepCheck
from tamp_core.rules import in_tower_region
from tamp_core.skeleton import Skeleton, SkeletonStep

ORIENTATIONS = (0.0, math.pi / 2)


MAX_BUFFER_SAMPLES = 1_000_000_000
"""The most buffer draws per placement an option may ask for (the draws stop at the deadline
anyway: a billion on a full table is a timeout, not a hang)."""


class SamplingOptions(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    mode: Literal["smp1", "smp2"] = "smp2"
    buffer_samples: int = Field(
        default=50,
        ge=1,
        le=MAX_BUFFER_SAMPLES,
        description="buffer poses drawn per placement until one passes the release check",
    )
    keep_off_towers: bool = Field(
        default=False,
        description="skip buffer draws in a tower goal's region, as the optimization "
        "grounders do; off for the paper's baselines, which cannot see that a buffer will "
        "be in the way of a later step",
    )


class SamplingGrounder(Grounder[SamplingOptions]):
    name = "sampling"

    def __init__(self, problem: Problem, task: GroundedTask, options: SamplingOptions, seed: int):
        super().__init__(problem, task, options, seed)
        self.rng = np.random.default_rng(seed)

    def ground(self, skeleton: Skeleton, check: StepCheck, deadline: float) -> GroundingResult:
        world = World.initial(self.problem)
        steps: list[GroundedStep] = []
        for sk in skeleton.steps:
            if time.monotonic() > deadline:
                return GroundingResult(GroundingStatus.TIMEOUT, reason="deadline reached")
            reason = "no candidate"
            for step in self._candidates(world, sk):
                if time.monotonic() > deadline:  # buffer_samples may be huge, the table full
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

    def _orientations(self, allowed: tuple[float, ...] = ORIENTATIONS) -> list[float]:
        """A sampled hand orientation among ``allowed``, then (SMP2 only) the others."""
        order = [allowed[i] for i in self.rng.permutation(len(allowed))]
        return order if self.options.mode == "smp2" else order[:1]

    def _candidates(self, world: World, sk: SkeletonStep) -> Iterator[GroundedStep]:
        obj, role = sk.role.object, sk.role

        def make(hand: Pose, pose: Pose) -> GroundedStep:
            return GroundedStep(sk.step, sk.action.name, obj, role.kind, role.location, hand, pose)

        if role.kind == "grasp":
            x, y, _ = world.poses[obj]
            for theta in self._orientations():
                yield make((x, y, theta), world.poses[obj])
        elif role.location == "goal" and (region := self.problem.goal_region(obj)) is not None:
            # a region goal: drawn as a buffer is, but inside the region
            for _ in range(self.options.buffer_samples):
                for theta in self._orientations():
                    hand = self._region_point(world, obj, theta, region)
                    if hand is not None:
                        yield make(hand, world.released_pose(obj, hand))
        elif role.location == "goal":
            goal = self.problem.goal_of(obj)
            assert goal is not None, f"{obj} has no goal pose"
            # only the orientations that put the object in its goal orientation are choices
            fitting = tuple(
                th
                for th in ORIENTATIONS
                if same_place(
                    self.problem, obj, world.released_pose(obj, (goal[0], goal[1], th)), goal
                )
            )
            for theta in self._orientations(fitting):
                hand = (goal[0], goal[1], theta)
                yield make(hand, world.released_pose(obj, hand))
        elif (support := support_in(role.location)) is not None:
            # stacking: the pose is fixed, centred on the support; only the turn is a choice
            x, y, _ = world.poses[support]
            for theta in self._orientations():
                hand = (x, y, theta)
                yield make(hand, world.released_pose(obj, hand))
        else:
            for _ in range(self.options.buffer_samples):
                x, y = self._table_point(obj)
                for theta in self._orientations():
                    hand = (x, y, theta)
                    pose = world.released_pose(obj, hand)
                    if not self._in_the_way(obj, pose):
                        yield make(hand, pose)

    def _in_the_way(self, obj: str, pose: Pose) -> bool:
        """A buffer draw in a tower's goal region, when told to keep off towers."""
        return self.options.keep_off_towers and in_tower_region(self.problem, obj, pose) is not None

    def _region_point(self, world: World, obj: str, theta: float, region: Rect) -> Pose | None:
        """A uniform hand position at turn ``theta`` whose release puts all of ``obj`` inside
        ``region``; None when it fits there at no position at that turn."""
        x0, y0, x1, y1 = footprint_bounds(
            self.problem.by_name[obj].footprint(world.released_pose(obj, (0.0, 0.0, theta)))
        )
        rx0, ry0, rx1, ry1 = region.bounds()
        (lx, hx), (ly, hy) = (rx0 - x0, rx1 - x1), (ry0 - y0, ry1 - y1)
        if lx > hx + TOLERANCE_M or ly > hy + TOLERANCE_M:
            return None
        # an exact fit may come out a rounding error too tight: the centre is then the place
        (lx, hx), (ly, hy) = _interval(lx, hx), _interval(ly, hy)
        return float(self.rng.uniform(lx, hx)), float(self.rng.uniform(ly, hy)), theta

    def _table_point(self, obj: str) -> tuple[float, float]:
        """A uniform point where the object's bounding disc fits on the table."""
        o = self.problem.by_name[obj]
        reach = max(_extent(p.primitive) for p in o.parts)
        cx, cy = self.problem.table.center
        w, d = self.problem.table.size
        hx, hy = max(w / 2 - reach, 0.0), max(d / 2 - reach, 0.0)
        return float(cx + self.rng.uniform(-hx, hx)), float(cy + self.rng.uniform(-hy, hy))


def _interval(lo: float, hi: float) -> tuple[float, float]:
    """``(lo, hi)``, or its midpoint twice when ``lo`` exceeds ``hi`` (by a tolerance at most)."""
    return (lo, hi) if lo <= hi else ((lo + hi) / 2,) * 2


def _extent(prim: Primitive) -> float:
    """Distance from the object's origin to the farthest point of a primitive."""
    if isinstance(prim, Circle):
        return math.hypot(prim.cx, prim.cy) + prim.r
    return math.hypot(abs(prim.cx) + prim.w / 2, abs(prim.cy) + prim.d / 2)
