"""The ``sapien-ompl`` motion backend: an arm (a UR5 by default, or a Panda) beside the table,
OMPL in joint space.

``check_step`` is what samplers call for every candidate grasp or release: IK for the pre-pose
and the hand pose and a collision check of the straight descent between them (a few ms).
``refine`` plans every step of a grounding (ascent, transit or transfer, descent) and returns
one joint trajectory per step, or the first step that fails with the reason and the objects in
the way, which the loop's feedback policy turns into constraints (``block``: the state-action
pair). The scene is built once per backend, on first use (~0.1 s).

Both remember their results for a step in the world of a given history (``MEMORY`` of them):
the loop grounds skeleton after skeleton, and a new skeleton often shares its first steps, and
the grounding of them, with one refined before; a sampler checks the same steps again in each
new skeleton. Those motions are not planned twice. A result that ran out of time is not kept.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator

from tamp_core.domains import GroundedTask
from tamp_core.grounding import GroundedStep, Grounding, World
from tamp_core.model import Problem
from tamp_core.plan import Plan
from tamp_core.roles import (
    ArmMotion,
    ExecutionReport,
    MotionBackend,
    MotionResult,
    StepFailure,
)
from tamp_core.skeleton import Skeleton
from tamp_sim_sapien.robot import Arm, load_arm

if TYPE_CHECKING:
    # imported where used: they bring SAPIEN and OMPL (0.3 s), which listing the plugins
    # (tamp plugins) does not need
    from tamp_sim_sapien.motions import Approach, Failure, StepMotions

MAX_TIME_LIMIT_S = 3600.0
"""The longest time one motion may be planned for (the solve's deadline bounds it too)."""


class Options(BaseModel):
    """Options of ``sapien-ompl`` (pipeline ``motion: {name: sapien-ompl, options: {...}}``)."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
    robot: str = Field(
        "ur5",
        description="the arm: ur5, panda, or a robot description YAML file (docs/motion.md)",
    )
    planner: str = Field("RRTConnect", description="an OMPL geometric planner by class name")
    time_limit_s: float = Field(
        5.0, gt=0, le=MAX_TIME_LIMIT_S, description="per transit or transfer motion"
    )
    resolution_rad: float = Field(
        0.01, gt=0, le=0.1, description="joint-space distance between collision checks"
    )
    simplify: bool = Field(True, description="shortcut and smooth every planned path")
    approach_m: float = Field(
        0.10, gt=0, le=0.5, description="least height of the pre-grasp above the grasp"
    )
    clearance_m: float = Field(
        0.03, ge=0, le=0.3, description="how far a carried object clears the tallest other one"
    )
    flange_height_m: float = Field(
        0.20, gt=0, le=0.4, description="gripper length: fingertips to the arm's flange"
    )
    table_height_m: float | None = Field(
        None,
        ge=-0.5,
        le=0.5,
        description="table top above the robot base's mounting plane (default: the arm's)",
    )

    @field_validator("robot")
    @classmethod
    def _known_robot(cls, value: str) -> str:
        load_arm(value)  # a ValueError says what is wrong with it
        return value

    @property
    def arm(self) -> Arm:
        return load_arm(self.robot)

    @property
    def table_height(self) -> float:
        return self.arm.table_height if self.table_height_m is None else self.table_height_m

    @field_validator("planner")
    @classmethod
    def _known_planner(cls, value: str) -> str:
        from tamp_sim_sapien.planning import PLANNERS

        if value not in PLANNERS:
            raise ValueError(f"unknown OMPL planner {value!r}; choose one of {', '.join(PLANNERS)}")
        return value


MEMORY = 4096
"""Step results a backend remembers (the oldest are forgotten first)."""


class SapienOmplBackend(MotionBackend[Options]):
    name = "sapien-ompl"

    def __init__(self, problem: Problem, task: GroundedTask, options: Options, seed: int) -> None:
        super().__init__(problem, task, options, seed)
        self.motions = self._motions()  # built here: setup time, not the loop's motion phase
        self._memory: dict[tuple, object] = {}

    def _remember(self, key: tuple, result, timed_out: bool) -> None:
        if not timed_out:
            if len(self._memory) >= MEMORY:
                del self._memory[next(iter(self._memory))]
            self._memory[key] = result

    def _motions(self) -> StepMotions:
        from tamp_sim_sapien.motions import Settings, StepMotions
        from tamp_sim_sapien.scene import ArmScene

        o = self.options
        scene = ArmScene(self.problem, o.arm, o.flange_height_m, o.table_height)
        settings = Settings(
            o.planner,
            o.time_limit_s,
            o.resolution_rad,
            o.simplify,
            o.approach_m,
            o.clearance_m,
            self.seed,
        )
        return StepMotions(scene, settings)

    @classmethod
    def render(
        cls, problem: Problem, options: Options, plan: Plan | None, output: Path, animate: bool
    ) -> Path:
        """Start/goal PNG or plan GIF (see :mod:`tamp_sim_sapien.render`); needs Vulkan."""
        from tamp_sim_sapien.render import animation, start_goal

        draw = animation if animate else start_goal
        if animate and plan is None:
            raise ValueError("an animation needs a plan")
        o = options
        return draw(problem, plan, output, o.arm, o.flange_height_m, o.table_height)

    @classmethod
    def arm_motion(cls, problem: Problem, options: Options, plan: Plan) -> ArmMotion | None:
        """Link poses along the plan's trajectories (:mod:`tamp_sim_sapien.links`): SAPIEN's
        forward kinematics on CPU, no renderer needed."""
        from tamp_sim_sapien.links import arm_motion

        o = options
        return arm_motion(problem, plan, o.arm, o.flange_height_m, o.table_height)

    @classmethod
    def execute(cls, problem: Problem, options: Options, plan: Plan) -> ExecutionReport:
        """Replay ``plan`` in SAPIEN physics (see :mod:`tamp_sim_sapien.execute`)."""
        from tamp_sim_sapien.execute import PLACED_TOL_M, UNTOUCHED_TOL_M, replay

        try:
            run = replay(problem, plan, options.arm, options.flange_height_m, options.table_height)
        except ValueError as err:
            return ExecutionReport(False, f"cannot execute: {err}")
        bad = [e.name for e in run.objects if not e.ok]
        verdict = "passed" if run.ok else f"FAILED for {', '.join(bad)}"
        summary = (
            f"physics execution {verdict}: {len(plan.actions)} actions, {run.simulated_s:.1f} s "
            f"simulated (placed objects within {PLACED_TOL_M * 1000:g} mm, untouched "
            f"within {UNTOUCHED_TOL_M * 1000:g} mm)"
        )
        return ExecutionReport(run.ok, summary, tuple(str(e) for e in run.objects))

    def check_step(self, world: World, step: GroundedStep) -> StepFailure | None:
        from tamp_sim_sapien.motions import Failure

        key = ("check", tuple(world.history), step)
        if key not in self._memory:
            self.motions.enter(world, step)
            result = self.motions.approach(step)
            failure = None
            if isinstance(result, Failure):
                failure = StepFailure(step.step, result.reason, result.objects)
            self._remember(key, failure, False)
            return failure
        return self._memory[key]  # type: ignore[return-value]

    def refine(self, skeleton: Skeleton, grounding: Grounding, deadline: float) -> MotionResult:
        world = World.initial(self.problem)
        previous: Approach | None = None
        trajectories: list[np.ndarray] = []
        for step in grounding.steps:
            if time.monotonic() > deadline:
                return MotionResult(False, step.step, "the deadline passed", timed_out=True)
            key = ("step", tuple(world.history), step)
            result = self._memory.get(key)
            if result is None:
                result = self._step(world, step, previous, deadline)
                timed_out = isinstance(result, _StepFailed) and result.failure.timed_out
                self._remember(key, result, timed_out)
            if isinstance(result, _StepFailed):
                return _failed(result.step, result.failure)
            previous, trajectory = result
            trajectories.append(trajectory)
            world = world.apply(step)
        return MotionResult(True, trajectories=tuple(t.tolist() for t in trajectories))

    def _step(
        self, world: World, step: GroundedStep, previous: Approach | None, deadline: float
    ) -> tuple[Approach, np.ndarray] | _StepFailed:
        """The trajectory reaching ``step`` in ``world``, or (failed step, failure)."""
        from tamp_sim_sapien.motions import Failure

        m = self.motions
        m.enter(world, step)
        prefix = [m.home[None, :]]
        start = m.home
        if previous is None:
            blocked = m.check(prefix[0], "the start of the motion (home) is in collision")
            if blocked is not None:
                return _StepFailed(step.step, blocked)
        else:
            up = previous.line[::-1]
            # the same configurations as the descent, checked in the same (top-down) order
            blocked = m.check_line(previous.line, f"ascent after step {step.step - 1} blocked")
            if blocked is not None:
                return _StepFailed(step.step - 1, blocked)
            prefix, start = [up], previous.pre
        approach = m.approach(step, near=start)
        if isinstance(approach, Failure):
            return _StepFailed(step.step, approach)
        path = m.connect(start, approach.pre, deadline)
        if isinstance(path, Failure):
            return _StepFailed(step.step, path)
        return approach, np.vstack([*prefix, path[1:], approach.line[1:]])


@dataclass(frozen=True)
class _StepFailed:
    step: int
    failure: Failure


def _failed(step: int, failure: Failure) -> MotionResult:
    return MotionResult(False, step, failure.reason, failure.objects, timed_out=failure.timed_out)
