"""Groundings: the geometric values a grounder gives a skeleton, and the world they produce.

A grounded step fixes the hand pose ``(x, y, theta)`` at a grasp or release; the object's pose
follows from it. The grasp is rigid, so an object released with the hand turned by a quarter
turn more than at its grasp is itself turned by a quarter turn more.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace
from enum import StrEnum
from typing import Literal

from tamp_core.domains import on_location as on_location  # re-exported: the API names both here
from tamp_core.domains import support_in as support_in
from tamp_core.model import Pose, Problem
from tamp_core.model.geometry import same_footprint
from tamp_core.model.problem import stack_bases

SAME_PLACE_TOL_M = 1e-5
"""How close two footprints of one object must be to count as the same place (the validator's
tolerance for "the object is where the plan says")."""


@dataclass(frozen=True)
class GroundedStep:
    step: int
    action: str
    object: str
    kind: Literal["grasp", "release"]
    location: str
    hand_pose: Pose
    object_pose: Pose
    """The object's pose while the hand holds it at this step (where it is grasped or placed)."""


BOUND_TOLERANCE = 1e-9
"""How far (relative, plus absolute) a grounding's bound may exceed its objective: both are
rounded to nine decimals."""


def bound_exceeds(bound: float, objective: float) -> bool:
    """Whether ``bound`` is above ``objective`` by more than :data:`BOUND_TOLERANCE`: then it
    cannot be a lower bound on an optimum that ``objective`` is the cost of a grounding for."""
    return bound > objective + BOUND_TOLERANCE * (1 + abs(objective))


@dataclass(frozen=True)
class Grounding:
    steps: tuple[GroundedStep, ...]
    objective: float | None = None
    optimal: bool = False
    bound: float | None = None
    """A proven lower bound on the objective of every grounding of the skeleton, when the
    objective is not proven optimal (a solver's time limit came first): the objective is then
    within ``objective - bound`` of the optimum. None when nothing is proven."""


@dataclass(frozen=True)
class Conflict:
    """Why a skeleton cannot be grounded: at ``step``, ``object`` against ``other`` under ``rule``."""

    step: int
    action: str
    object: str
    other: str | None
    rule: str


class GroundingStatus(StrEnum):
    GROUNDED = "grounded"
    INFEASIBLE = "infeasible"  # proven: no grounding exists (conflicts say why)
    FAILED = "failed"  # a sampler gave up at ``failed_step``; nothing is proven
    TIMEOUT = "timeout"
    ERROR = "error"


@dataclass(frozen=True)
class GroundingResult:
    status: GroundingStatus
    grounding: Grounding | None = None
    conflicts: tuple[Conflict, ...] = ()
    failed_step: int | None = None
    reason: str = ""
    iis_s: float = 0.0
    """Of the grounding time, how much went into computing an IIS (reported as its own phase)."""


def ee_displacement(steps: Sequence[GroundedStep]) -> float:
    """Planar path length of the hand through its grasp and release positions, in order (the
    plan's ``ee_displacement_m``)."""
    return sum(
        math.dist(a.hand_pose[:2], b.hand_pose[:2]) for a, b in zip(steps, steps[1:], strict=False)
    )


def same_place(problem: Problem, obj: str, a: Pose, b: Pose, tol: float = SAME_PLACE_TOL_M) -> bool:
    """Whether ``obj`` covers the same footprint at pose ``a`` as at pose ``b``.

    A box turned by half a turn is at the same place; a box turned by other than a quarter turn
    never is (its footprint would not be axis-aligned).
    """
    o = problem.by_name[obj]
    try:
        return all(
            same_footprint(p, q, tol=tol)
            for (p, _), (q, _) in zip(o.footprint(a), o.footprint(b), strict=True)
        )
    except ValueError:
        return False


@dataclass
class World:
    """Object poses, what stands on what, and what the hand holds, between two steps.

    A grounder replays its choices with it (``World.initial(problem)``, then
    ``world.apply(step)`` per step kept), and a motion backend's ``check_step`` receives the
    world just before the step. Worlds are not changed in place: ``apply`` returns a new one.
    """

    poses: dict[str, Pose]
    """Every object's pose ``(x, y, theta)`` now; a held object's is where it was grasped."""
    held: tuple[str, float] | None = None
    """What the hand holds: ``(object, theta)``, the object and the hand's turn ``theta`` at
    its grasp (what ``released_pose`` turns the object by at the release); None with the
    hand empty, before a grasp and after a release."""
    history: list[GroundedStep] = field(default_factory=list)
    """The steps applied so far, in order."""
    support: dict[str, str] = field(default_factory=dict)
    """Object -> the object it stands on; an object absent here stands on the table (or is
    held). Heights follow from it: see :meth:`bases`."""

    @classmethod
    def initial(cls, problem: Problem) -> World:
        return cls(dict(problem.start_poses), support=dict(problem.start_supports))

    @classmethod
    def after(cls, problem: Problem, steps: Iterable[GroundedStep]) -> World:
        """The world once ``steps`` are applied from the start, in order."""
        world = cls.initial(problem)
        for step in steps:
            world = world.apply(step)
        return world

    def bases(self, problem: Problem) -> dict[str, float]:
        """Every object's base height above the table in this world."""
        return stack_bases(problem, self.support)

    def released_pose(self, obj: str, hand_pose: Pose) -> Pose:
        """Where ``obj`` lands when the hand, holding it, releases at ``hand_pose``."""
        assert self.held is not None and self.held[0] == obj
        x, y, theta = hand_pose
        return (x, y, self.poses[obj][2] + theta - self.held[1])

    def apply(self, step: GroundedStep) -> World:
        """The world after ``step``; the object's pose is taken from the step."""
        poses = dict(self.poses)
        poses[step.object] = step.object_pose
        held = (step.object, step.hand_pose[2]) if step.kind == "grasp" else None
        support = {k: v for k, v in self.support.items() if k != step.object}
        below = support_in(step.location)
        if step.kind == "release" and below is not None:
            support[step.object] = below
        return replace(self, poses=poses, held=held, history=[*self.history, step], support=support)
