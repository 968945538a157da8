"""Contract checks: what the loop verifies of every result a component returns.

Components are plugins, often third-party ones, so the loop trusts none of their results. Each
is checked for its type, for agreement between its status and its fields, and a grounding
against the skeleton it grounds, step by step, down to where the hand puts each object. A
result that breaks its role's contract raises :class:`ContractError`; the loop turns that, and
any exception a component raises, into a :class:`ComponentFailure` that names the component and
its distribution, and ends the solve with status ``error``: a broken result is never used, and
never turns into a plan reported as solved.

:func:`check_grounding_result` is also what the testing kit's ``check_grounder`` asserts.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from tamp_core.constraints import Constraint, Feedback, Stay, StayConstraint
from tamp_core.domains import GroundedTask
from tamp_core.grounding import (
    Conflict,
    GroundedStep,
    Grounding,
    GroundingResult,
    GroundingStatus,
    World,
    bound_exceeds,
    same_place,
)
from tamp_core.model import TOLERANCE_M, Pose, Problem
from tamp_core.model.geometry import outside_by, quarter_turns
from tamp_core.roles import MotionResult, StepFailure
from tamp_core.skeleton import Skeleton


class ContractError(Exception):
    """A result that breaks its role's contract; the message says how, in one line."""


class ComponentFailure(Exception):
    """A component raised, or broke its contract: ``component`` names it and its distribution.

    ``traceback`` is the formatted traceback when the component raised an exception (shown by
    ``tamp ... --traceback``), None for a broken contract.
    """

    def __init__(self, component: str, message: str, traceback: str | None = None) -> None:
        self.component, self.message, self.traceback = component, one_line(message), traceback
        super().__init__(f"{component} {self.message}")

    def __reduce__(self) -> tuple[type[ComponentFailure], tuple[str, str, str | None]]:
        return type(self), (self.component, self.message, self.traceback)


def one_line(text: str) -> str:
    """``text`` with its line breaks and runs of spaces collapsed: reasons are one line."""
    return " ".join(str(text).split())


def _kind(value: object) -> str:
    return "None" if value is None else f"a {type(value).__name__}"


def _expect(value: object, cls: type, what: str) -> None:
    if not isinstance(value, cls):
        raise ContractError(f"{what} {_kind(value)}, expected a {cls.__name__}")


def check_skeleton(skeleton: object, task: GroundedTask) -> Skeleton | None:
    """A task planner's ``next_skeleton`` result: None, or a skeleton that is executable from
    the initial state, reaches the goal with the hand empty and carries the states it passes
    through (feedback is phrased in those states)."""
    if skeleton is None:
        return None
    _expect(skeleton, Skeleton, "next_skeleton() returned")
    assert isinstance(skeleton, Skeleton)
    try:
        names = list(skeleton.names)
        replayed = Skeleton.from_actions(task, names)
    except (KeyError, ValueError, AttributeError, TypeError) as err:
        raise ContractError(f"next_skeleton() returned an invalid skeleton: {err}") from None
    if replayed != skeleton:
        raise ContractError(
            "next_skeleton() returned a skeleton whose steps, roles or states are not those of "
            "its actions replayed from the initial state"
        )
    if skeleton.steps and (last := skeleton.steps[-1].role).kind == "grasp":
        raise ContractError(
            f"next_skeleton() returned a skeleton that ends holding {last.object!r}: a plan "
            "ends with the hand empty (the PDDL goal does not say so; the validator does)"
        )
    return skeleton


def check_grounding_result(result: object, skeleton: Skeleton, problem: Problem) -> GroundingResult:
    """A grounder's ``ground`` result, checked; returns it with its status as a GroundingStatus.

    - ``grounded`` carries a grounding that matches the skeleton step by step
      (:func:`check_grounding`);
    - ``failed`` carries ``failed_step``, the step that could not be grounded: the feedback
      policies block that step's state-action pair, so without it nothing is learnt;
    - only ``grounded`` carries a grounding;
    - ``failed_step`` and every conflict's step lie within the skeleton, and conflicts name
      objects of the problem.
    """
    _expect(result, GroundingResult, "ground() returned")
    assert isinstance(result, GroundingResult)
    try:
        status = GroundingStatus(result.status)
    except ValueError:
        raise ContractError(
            f"ground() returned status {result.status!r}, expected one of "
            f"{', '.join(s.value for s in GroundingStatus)}"
        ) from None
    if status is GroundingStatus.GROUNDED:
        if result.grounding is None:
            raise ContractError("ground() returned status 'grounded' without a grounding")
        check_grounding(result.grounding, skeleton, problem)
    elif result.grounding is not None:
        raise ContractError(
            f"ground() returned status {status.value!r} with a grounding: only 'grounded' has one"
        )
    if status is GroundingStatus.FAILED and result.failed_step is None:
        raise ContractError(
            "ground() returned status 'failed' without failed_step: the feedback policy cannot "
            "learn from it; set failed_step to the step that could not be grounded"
        )
    if result.failed_step is not None:
        _step_index(result.failed_step, skeleton, "failed_step")
    _check_conflicts(result.conflicts, skeleton, problem)
    if not isinstance(result.reason, str):
        raise ContractError(f"ground() returned a reason that is {_kind(result.reason)}, not a str")
    iis_s = result.iis_s
    if not isinstance(iis_s, int | float) or not math.isfinite(iis_s) or iis_s < 0:
        raise ContractError(f"ground() returned iis_s={iis_s!r}, expected seconds >= 0")
    return result if result.status is status else _with_status(result, status)


def _with_status(result: GroundingResult, status: GroundingStatus) -> GroundingResult:
    from dataclasses import replace

    return replace(result, status=status)


def _step_index(step: object, skeleton: Skeleton, what: str) -> int:
    if isinstance(step, bool) or not isinstance(step, int) or not 0 <= step < len(skeleton):
        raise ContractError(
            f"{what}={step!r} is not a step of the skeleton (0..{len(skeleton) - 1})"
        )
    return step


def _check_conflicts(conflicts: object, skeleton: Skeleton, problem: Problem) -> None:
    if not isinstance(conflicts, tuple | list):
        raise ContractError(f"ground() returned conflicts as {_kind(conflicts)}, expected a tuple")
    for c in conflicts:
        _expect(c, Conflict, "ground() returned a conflict that is")
        _step_index(c.step, skeleton, "a conflict's step")
        for name in (c.object, c.other):
            if name is not None and name not in problem.by_name:
                raise ContractError(f"a conflict names {name!r}, which is no object of the problem")


def check_grounding(grounding: object, skeleton: Skeleton, problem: Problem) -> None:
    """A grounding matches its skeleton: one step per action, in order, each with the action's
    name, object, kind and location; finite poses, the hand turned by quarter turns; and each
    ``object_pose`` where the object really is: where it stands at a grasp, where the hand puts
    it at a release (the grasp is rigid), which is on the table (no motion can make a placement
    off it possible, so it is the grounder's error whatever the motion backend would say)."""
    _expect(grounding, Grounding, "ground() returned a grounding that is")
    assert isinstance(grounding, Grounding)
    steps = grounding.steps
    if not isinstance(steps, tuple | list):
        raise ContractError(f"the grounding's steps are {_kind(steps)}, expected a tuple")
    if len(steps) != len(skeleton):
        raise ContractError(
            f"grounded {len(steps)} steps for a skeleton of {len(skeleton)} actions"
        )
    world = World.initial(problem)
    for sk, step in zip(skeleton.steps, steps, strict=True):
        i = sk.step
        _expect(step, GroundedStep, f"step {i} of the grounding is")
        want = (i, sk.action.name, sk.role.object, sk.role.kind, sk.role.location)
        got = (step.step, step.action, step.object, step.kind, step.location)
        if got != want:
            raise ContractError(
                f"step {i}: grounded {_describe(got)}, but the skeleton's step {i} is "
                f"{_describe(want)}"
            )
        hand, pose = (
            _pose(step.hand_pose, i, "hand_pose"),
            _pose(step.object_pose, i, "object_pose"),
        )
        if quarter_turns(hand[2]) is None:
            raise ContractError(f"step {i}: hand theta {hand[2]} is not a multiple of pi/2")
        obj = step.object
        where = world.poses[obj] if step.kind == "grasp" else world.released_pose(obj, hand)
        if not same_place(problem, obj, pose, where):
            verb = "stands" if step.kind == "grasp" else "lands, with the hand at " + _fmt(hand)
            raise ContractError(
                f"step {i} ({step.action}): object_pose {_fmt(pose)} is not where {obj!r} "
                f"{verb}: {_fmt(where)}"
            )
        if step.kind == "release":
            _check_on_table(problem, obj, pose, f"step {i} ({step.action})")
        world = world.apply(step)
    _check_bound(grounding)


def _check_on_table(problem: Problem, obj: str, pose: Pose, where: str) -> None:
    """``obj`` at ``pose`` lies inside the table region (up to the validator's tolerance)."""
    parts = problem.by_name[obj].footprint(pose)
    out = max(outside_by(prim, problem.table.region) for prim, _ in parts)
    if out > TOLERANCE_M:
        raise ContractError(f"{where}: places {obj!r} at {_fmt(pose)}, {out:.4f} m off the table")


def _check_bound(grounding: Grounding) -> None:
    """A bound is a finite number, comes with an objective and is no greater than it."""
    bound, objective = grounding.bound, grounding.objective
    if bound is None:
        return
    if isinstance(bound, bool) or not isinstance(bound, int | float) or not math.isfinite(bound):
        raise ContractError(f"the grounding's bound is {bound!r}, expected a finite number")
    if objective is None:
        raise ContractError("the grounding has a bound but no objective")
    if bound_exceeds(bound, objective):
        raise ContractError(
            f"the grounding's bound {bound:.9g} exceeds its objective {objective:.9g}: a lower "
            "bound on the optimum is at most the cost of any grounding"
        )


def _describe(fields: tuple[object, ...]) -> str:
    step, action, obj, kind, location = fields
    return f"{action!r} ({kind} {obj!r} at {location!r})"


def _pose(value: object, step: int, what: str) -> tuple[float, float, float]:
    if not (isinstance(value, tuple | list) and len(value) == 3):
        raise ContractError(f"step {step}: {what} {value!r} is not (x, y, theta) of finite numbers")
    x, y, theta = value
    if not all(isinstance(v, int | float) and math.isfinite(v) for v in (x, y, theta)):
        raise ContractError(f"step {step}: {what} {value!r} is not (x, y, theta) of finite numbers")
    return float(x), float(y), float(theta)


def _fmt(pose: Sequence[float]) -> str:
    return "(" + ", ".join(f"{v:.4f}" for v in pose) + ")"


def check_step_failure(result: object) -> StepFailure | None:
    """A motion backend's ``check_step`` result: None (the step is fine) or a StepFailure."""
    if result is None or isinstance(result, StepFailure):
        return result
    raise ContractError(f"check_step() returned {_kind(result)}, expected a StepFailure")


def check_motion_result(result: object, skeleton: Skeleton) -> MotionResult:
    """A motion backend's ``refine`` result: a failure names its step (what the feedback
    policy blocks), a success carries one trajectory (or None) per step, or none at all."""
    _expect(result, MotionResult, "refine() returned")
    assert isinstance(result, MotionResult)
    if not result.ok:
        if result.failed_step is None and not result.timed_out:
            raise ContractError(
                "refine() returned a failure without failed_step: the feedback policy cannot "
                "learn from it; set failed_step to the step whose motion failed"
            )
        if result.failed_step is not None:
            _step_index(result.failed_step, skeleton, "failed_step")
    elif result.trajectories is not None and len(result.trajectories) != len(skeleton):
        raise ContractError(
            f"refine() returned {len(result.trajectories)} trajectories for a skeleton of "
            f"{len(skeleton)} actions"
        )
    return result


def check_constraints(result: object, call: str) -> Sequence[Feedback]:
    """A feedback policy's result: a sequence of constraints (either shape)."""
    if not isinstance(result, tuple | list):
        raise ContractError(f"{call} returned {_kind(result)}, expected a list of Constraint")
    for c in result:
        if not isinstance(c, StayConstraint):
            _expect(c, Constraint, f"{call} returned a constraint that is")
        elif not isinstance(c.instead, Constraint):
            raise ContractError(
                f"{call} returned a stay constraint whose instead is {_kind(c.instead)}, "
                "expected a Constraint"
            )
        elif not c.stays or not all(isinstance(s, Stay) for s in c.stays):
            raise ContractError(
                f"{call} returned a stay constraint whose stays are not a non-empty tuple of Stay"
            )
    return result
