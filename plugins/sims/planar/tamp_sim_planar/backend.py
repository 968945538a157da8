"""The ``planar`` motion backend: Assumption 1 only, no arm.

Under Assumption 1 a motion between pre-grasp and grasp exists whenever the hand's projection
is clear of every object that reaches above it; this backend checks exactly that (and the
placement rules) at each grasp and release, and reports the first failing step with the
objects in conflict. It plans no transit or transfer motion.
"""

from __future__ import annotations

from tamp_core.grounding import GroundedStep, Grounding, World
from tamp_core.roles import MotionBackend, MotionResult, NoOptions, StepFailure
from tamp_core.rules import check_world_step
from tamp_core.skeleton import Skeleton


class PlanarBackend(MotionBackend[NoOptions]):
    name = "planar"

    def check_step(self, world: World, step: GroundedStep) -> StepFailure | None:
        violations = check_world_step(self.problem, world, step)
        if not violations:
            return None
        first = violations[0]
        return StepFailure(step.step, f"{first.rule}: {first.message}", first.objects)

    def refine(self, skeleton: Skeleton, grounding: Grounding, deadline: float) -> MotionResult:
        world = World.initial(self.problem)
        for step in grounding.steps:
            failure = self.check_step(world, step)
            if failure is not None:
                return MotionResult(False, failure.step, failure.reason, failure.objects)
            world = world.apply(step)
        return MotionResult(True)
