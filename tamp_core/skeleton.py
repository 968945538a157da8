"""Plan skeletons: the task planner's output, a sequence of ground actions with their states.

A skeleton carries the symbolic state before each step because feedback is phrased in it:
a blocked state-action pair and an IIS constraint ``l_k -> not a`` both name atoms of a state.
"""

from __future__ import annotations

from dataclasses import dataclass

from tamp_core.domains import ActionRole, GroundAction, GroundedTask, interpret


@dataclass(frozen=True)
class SkeletonStep:
    step: int
    action: GroundAction
    role: ActionRole
    state: frozenset[str]
    """Atoms true just before the action."""


@dataclass(frozen=True)
class Skeleton:
    steps: tuple[SkeletonStep, ...]

    def __len__(self) -> int:
        return len(self.steps)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(s.action.name for s in self.steps)

    @classmethod
    def from_actions(cls, task: GroundedTask, names: list[str]) -> Skeleton:
        """Replay ``names`` from the initial state, checking every precondition."""
        state = set(task.init)
        steps = []
        for i, name in enumerate(names):
            action = task.action(name)
            for atom, value in action.pre:
                if (atom in state) != value:
                    raise ValueError(f"step {i}: {name} needs {atom} to be {value}")
            steps.append(SkeletonStep(i, action, interpret(action), frozenset(state)))
            state = apply_effects(state, action)
        for atom, value in task.goal:
            if (atom in state) != value:
                raise ValueError(f"the skeleton does not reach the goal {atom}")
        return cls(tuple(steps))


def apply_effects(state: set[str] | frozenset[str], action: GroundAction) -> set[str]:
    """The state after ``action`` (deletes first, then adds, as in STRIPS)."""
    out = set(state)
    out -= {atom for atom, value in action.effects if not value}
    out |= {atom for atom, value in action.effects if value}
    return out
