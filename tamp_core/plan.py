"""The plan file: what ``tamp solve`` writes and ``tamp validate`` / ``tamp show`` read.

A plan records the status of the solve even when there is no plan (``infeasible``, ``timeout``,
``error``), the grounded actions, and the per-phase statistics the benchmark tabulates.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, PrivateAttr, ValidationError

from tamp_core.errors import InputError, from_validation_error
from tamp_core.grounding import GroundedStep
from tamp_core.model.problem import write_text

FORMAT = "tamp-plan/1"
Status = Literal["solved", "infeasible", "timeout", "error"]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


class PlanAction(_Strict):
    step: int = Field(ge=0)
    name: str = Field(description="the ground PDDL action, e.g. 'pick(a)'")
    object: str
    kind: Literal["grasp", "release"]
    location: str = Field(description="the abstract location symbol: start, goal, buffer")
    hand_pose: tuple[float, float, float]
    object_pose: tuple[float, float, float] = Field(
        description="the object's pose at this grasp or release"
    )
    trajectory: list[list[float]] | None = Field(
        default=None, description="joint-space waypoints reaching this step, when planned"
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
    setup_s: float = Field(
        default=0.0, description="parsing and grounding the PDDL and building the components"
    )
    total_s: float = Field(default=0.0, description="the planning loop, every phase included")
    validation_s: float = Field(
        default=0.0,
        description="re-checking the plan with the independent validator before it is called "
        "solved (not part of total_s)",
    )
    task_planning_s: float = 0.0
    grounding_s: float = 0.0
    iis_s: float = 0.0
    motion_planning_s: float = 0.0
    skeletons: int = 0
    constraints_added: int = 0
    horizon: int = 0
    makespan: int | None = None
    ee_displacement_m: float | None = None
    objective: float | None = None
    objective_optimal: bool | None = Field(
        default=None,
        description="whether the grounder proved the objective optimal (false: e.g. the "
        "solver's time limit came first, and the grounding is only the best found)",
    )


class Plan(_Strict):
    format: Literal["tamp-plan/1"] = FORMAT
    problem: str = Field(description="the problem's name")
    pipeline: str
    status: Status
    message: str = ""
    infeasibility_proven: bool | None = Field(
        default=None,
        description="for status infeasible: true when every constraint learnt was a proof, "
        "false when sampling failures pruned the search (the problem may still be solvable)",
    )
    actions: list[PlanAction] = Field(default_factory=list)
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


def save_plan(plan: Plan, path: str | Path) -> None:
    write_text(path, plan.model_dump_json(indent=2) + "\n")


def load_plan(path: str | Path) -> Plan:
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except OSError as err:
        raise InputError(str(path), "", f"cannot read: {err.strerror}") from None
    except json.JSONDecodeError as err:
        raise InputError(str(path), f"line {err.lineno}", f"malformed JSON: {err.msg}") from None
    try:
        return Plan.model_validate(data)
    except ValidationError as err:
        raise from_validation_error(str(path), err) from None
