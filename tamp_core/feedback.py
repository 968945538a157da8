"""Constraints fed back to the task planner, and the built-in feedback policies.

Every constraint has one shape, which the SMT planner enforces at every step ``s``:
``(l_1[s] and ... and l_n[s]) -> not action[s]``. A blocked state-action pair (the baseline of
Dantam et al.) lists the whole state; an IIS conflict (the paper's Sec. V-D) lists the
location of the conflicting object only, so one conflict prunes many skeletons.

A constraint can be limited to the horizon it was learnt at (``horizon``): it then holds at
every step of skeletons of that length only. The baseline blocks a state-action pair "for all
the steps in the horizon" (paper Sec. VI-C) after a *sampling* failure, which proves nothing,
so a longer horizon tries the pair again with new samples. Without that limit, one unlucky
sample at the first step (a state that never recurs) would make the baseline give up on a
solvable problem.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from tamp_core.domains import GroundedTask, Literal_
from tamp_core.grounding import GroundingResult
from tamp_core.roles import FeedbackPolicy, MotionResult
from tamp_core.skeleton import Skeleton, SkeletonStep


@dataclass(frozen=True)
class Constraint:
    """At every step: if all ``literals`` hold, ``action`` is not taken."""

    literals: frozenset[Literal_]
    action: str
    horizon: int | None = None
    """Holds in skeletons of this length only; None: in every skeleton."""

    def __str__(self) -> str:
        lits = " & ".join(sorted(a if v else f"!{a}" for a, v in self.literals)) or "true"
        scope = "" if self.horizon is None else f" (horizon {self.horizon})"
        return f"[{lits}] -> !{self.action}{scope}"


def block_state_action(
    task: GroundedTask, step: SkeletonStep, horizon: int | None = None
) -> Constraint:
    """Forbid ``step.action`` in exactly the state it was tried in."""
    literals = frozenset((atom, atom in step.state) for atom in task.atoms)
    return Constraint(literals, step.action.name, horizon)


class BlockPolicy(FeedbackPolicy):
    """The baseline: a failure at step t blocks the state-action pair of step t at every step
    of the skeleton's horizon."""

    name = "block"
    sound = False

    def _block(self, skeleton: Skeleton, step: int | None) -> Sequence[Constraint]:
        if step is None:
            return []
        return [block_state_action(self.task, skeleton.steps[step], horizon=len(skeleton))]

    def after_grounding(self, skeleton: Skeleton, result: GroundingResult) -> Sequence[Constraint]:
        return self._block(skeleton, result.failed_step)

    def after_motion(self, skeleton: Skeleton, result: MotionResult) -> Sequence[Constraint]:
        return self._block(skeleton, result.failed_step)
