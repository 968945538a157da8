"""Constraints fed back to the task planner, and the built-in feedback policies.

Every constraint has one shape, which the SMT planner enforces at every step ``s``:
``(l_1[s] and ... and l_n[s]) -> not action[s]``. A blocked state-action pair (the baseline of
Dantam et al.) lists the whole state; an IIS conflict (the paper's Sec. V-D) lists the
location of the conflicting object only, so one conflict prunes many skeletons.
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

    def __str__(self) -> str:
        lits = " & ".join(sorted(a if v else f"!{a}" for a, v in self.literals)) or "true"
        return f"[{lits}] -> !{self.action}"


def block_state_action(task: GroundedTask, step: SkeletonStep) -> Constraint:
    """Forbid ``step.action`` in exactly the state it was tried in."""
    literals = frozenset((atom, atom in step.state) for atom in task.atoms)
    return Constraint(literals, step.action.name)


class BlockPolicy(FeedbackPolicy):
    """The baseline: a failure at step t blocks the state-action pair of step t."""

    name = "block"

    def after_grounding(self, skeleton: Skeleton, result: GroundingResult) -> Sequence[Constraint]:
        if result.failed_step is None:
            return []
        return [block_state_action(self.task, skeleton.steps[result.failed_step])]

    def after_motion(self, skeleton: Skeleton, result: MotionResult) -> Sequence[Constraint]:
        if result.failed_step is None:
            return []
        return [block_state_action(self.task, skeleton.steps[result.failed_step])]
