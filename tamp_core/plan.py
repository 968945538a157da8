"""The plan file: what ``tamp solve`` writes and ``tamp validate`` / ``tamp show`` read.

A plan records the status of the solve even when there is no plan (``infeasible``, ``timeout``,
``error``), the grounded actions, and the per-phase statistics the benchmark tabulates.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Annotated, Final, Literal

from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    PrivateAttr,
    Strict,
    ValidationError,
)

from tamp_core.errors import InputError, from_validation_error, shown
from tamp_core.files import load_json, write_text
from tamp_core.grounding import GroundedStep, ee_displacement
from tamp_core.model.problem import (
    MAX_LENGTH_M,
    MAX_NAME_LENGTH,
    Angle,
    BoundedText,
    Flag,
    Number,
    integral,
)

MAX_ACTIONS = 10_000
"""The most actions a plan has (the planners' horizons are about 40)."""

Seconds = Annotated[Number, Field(ge=0)]
Count = Annotated[int, Strict(), Field(ge=0), BeforeValidator(integral)]
Coordinate = Annotated[Number, Field(ge=-MAX_LENGTH_M, le=MAX_LENGTH_M)]
PoseField = tuple[Coordinate, Coordinate, Angle]
"""A pose, bounded as a problem's are: beyond them no table can hold it, and a huge angle
would decide a quarter turn and the geometry differently (geometry.MAX_ANGLE_RAD)."""
ActionText = Annotated[str, Field(max_length=4 * MAX_NAME_LENGTH)]

FORMAT: Final = "tamp-plan/1"
Status = Literal["solved", "infeasible", "timeout", "error"]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


class PlanAction(_Strict):
    step: Count
    name: ActionText = Field(description="the ground PDDL action, e.g. 'pick(a)'")
    object: BoundedText
    kind: Literal["grasp", "release"]
    location: ActionText = Field(description="the abstract location symbol: start, goal, buffer")
    hand_pose: PoseField
    object_pose: PoseField = Field(description="the object's pose at this grasp or release")
    trajectory: list[Annotated[list[Number], Field(fail_fast=True)]] | None = Field(
        default=None,
        fail_fast=True,
        description="joint-space waypoints reaching this step, when planned",
    )

    def grounded(self) -> GroundedStep:
        return GroundedStep(
            self.step,
            self.name,
            self.object,
            self.kind,
            self.location,
            self.hand_pose,
            self.object_pose,
        )

    @classmethod
    def of(cls, step: GroundedStep) -> PlanAction:
        return cls(
            step=step.step,
            name=step.action,
            object=step.object,
            kind=step.kind,
            location=step.location,
            hand_pose=step.hand_pose,
            object_pose=step.object_pose,
        )


class Stats(_Strict):
    setup_s: Seconds = Field(
        default=0.0, description="parsing and grounding the PDDL and building the components"
    )
    total_s: Seconds = Field(default=0.0, description="the planning loop, every phase included")
    validation_s: Seconds = Field(
        default=0.0,
        description="re-checking the plan with the independent validator before it is called "
        "solved (not part of total_s)",
    )
    task_planning_s: Seconds = 0.0
    grounding_s: Seconds = 0.0
    iis_s: Seconds = 0.0
    motion_planning_s: Seconds = 0.0
    skeletons: Count = 0
    constraints_added: Count = 0
    horizon: Count = 0
    makespan: Count | None = None
    makespan_optimal: Flag | None = Field(
        default=None,
        description="whether no shorter plan exists: the task planner proposes shortest "
        "skeletons first, declares its search complete, and every skeleton it left behind was "
        "proven ungroundable (every constraint learnt a proof); null unless solved",
    )
    ee_displacement_m: Annotated[Number, Field(ge=0)] | None = None
    objective: Number | None = None
    objective_optimal: Flag | None = Field(
        default=None,
        description="whether the grounder proved the objective optimal (false: e.g. the "
        "solver's time limit came first, and the grounding is only the best found)",
    )
    objective_bound: Number | None = Field(
        default=None,
        description="a proven lower bound on the objective of every grounding of the plan's "
        "skeleton: equal to the objective when it is optimal, lower when the proof was cut "
        "short (the objective is then within objective - objective_bound of the optimum); "
        "null when the grounder proves none",
    )


def relative_gap(objective: float, bound: float | None) -> float | None:
    """How far above the optimum ``objective`` may be, as a share of it, by ``bound`` (a proven
    lower bound); None without a bound or a positive objective."""
    if bound is None or objective <= 0:
        return None
    return (objective - bound) / objective


class Learnt(_Strict):
    """What one component's failures taught the task planner."""

    component: ActionText = Field(
        description="the component, as in messages: role, name, distribution"
    )
    constraints: Count = Field(description="constraints learnt from its failures")
    proofs: Count = Field(
        description="how many of them are proofs: the failure was a proof by a component that "
        "declares it proves (a grounder's proves_infeasibility), and the feedback policy "
        "marked the constraint a proof"
    )


class Plan(_Strict):
    format: Literal["tamp-plan/1"] = FORMAT
    problem: BoundedText = Field(description="the problem's name")
    pipeline: ActionText
    status: Status
    message: str = ""
    infeasibility_proven: Flag | None = Field(
        default=None,
        description="for status infeasible: true when every constraint learnt was a proof "
        "(see learnt) and the task planner declares its end of skeletons a proof; false when "
        "failures that prove nothing pruned the search (the problem may still be solvable)",
    )
    learnt: list[Learnt] = Field(
        default_factory=list,
        max_length=100,
        description="the provenance of the constraints learnt: one entry per component whose "
        "failures removed skeletons",
    )
    actions: list[PlanAction] = Field(default_factory=list, max_length=MAX_ACTIONS, fail_fast=True)
    stats: Stats = Field(default_factory=Stats)
    _traceback: str | None = PrivateAttr(default=None)

    @property
    def traceback(self) -> str | None:
        """For status ``error`` from an exception in a component: its formatted traceback.

        Kept in memory by :func:`tamp_core.loop.solve` for ``tamp ... --traceback``; never
        written to the plan file.
        """
        return self._traceback

    @traceback.setter
    def traceback(self, text: str | None) -> None:
        self._traceback = text


def solved_plan(problem: str, pipeline: str, steps: Sequence[GroundedStep]) -> Plan:
    """A ``solved`` plan of ``steps`` with the stats that follow from them (``makespan``,
    ``ee_displacement_m``, which the validator recomputes): a generator's witness plan, or one
    made by hand."""
    plan = Plan(
        problem=problem,
        pipeline=pipeline,
        status="solved",
        actions=[PlanAction.of(s) for s in steps],
    )
    plan.stats.makespan = len(steps)
    plan.stats.ee_displacement_m = round(ee_displacement(steps), 6)
    return plan


def save_plan(plan: Plan, path: str | Path) -> None:
    write_text(path, plan.model_dump_json(indent=2) + "\n")


def load_plan(path: str | Path) -> Plan:
    path = Path(path)
    try:
        return Plan.model_validate(load_json(path))
    except ValidationError as err:
        raise from_validation_error(str(path), err) from None


def check_plan_for(plan: Plan, problem_name: str, source: str) -> None:
    """Refuse a plan made for another problem (``tamp validate``, ``tamp show``)."""
    if plan.problem != problem_name:
        raise InputError(
            source,
            "problem",
            f"the plan is for {shown(plan.problem)}, not {shown(problem_name)}",
        )
