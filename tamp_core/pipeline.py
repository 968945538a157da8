"""Pipelines: which component fills each role, with what options; built-in ones by name.

A pipeline file is YAML with a strict schema, so a typo in a key or a wrong type stops the run
with the file, the key and what was expected. Components validate their own ``options`` against
their ``Options`` model when the pipeline is assembled for a problem.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from traceback import format_exc
from typing import Annotated, Any, Literal, TypeVar

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from tamp_core.contracts import ComponentFailure
from tamp_core.domains import GroundedTask
from tamp_core.errors import ComponentError, InputError, field_path, from_validation_error
from tamp_core.files import load_yaml
from tamp_core.model import Problem
from tamp_core.model.problem import Integer, Number
from tamp_core.plugins import Entry, Registry
from tamp_core.roles import FeedbackPolicy, Grounder, MotionBackend, OptionError, TaskPlanner

MAX_TIMEOUT_S = 1_000_000.0
"""The longest timeout (11.6 days): beyond it, deadlines overflow what solvers and the
operating system's waits accept."""

Timeout = Annotated[Number, Field(gt=0, le=MAX_TIMEOUT_S)]


def check_timeout(seconds: float | None, source: str, flag: str) -> None:
    """A timeout given on the command line, held to the pipeline's rule: finite, positive,
    at most :data:`MAX_TIMEOUT_S` (None: not given)."""
    if seconds is not None and not (math.isfinite(seconds) and 0 < seconds <= MAX_TIMEOUT_S):
        raise InputError(
            source,
            flag,
            f"expected a positive number of seconds up to {MAX_TIMEOUT_S:g}, got {seconds!r}",
        )


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


class ComponentRef(_Strict):
    name: str
    options: dict[str, Any] = Field(default_factory=dict)


class PipelineSpec(_Strict):
    task_planner: ComponentRef
    grounder: ComponentRef
    fallback_grounder: ComponentRef | None = Field(
        default=None,
        description="tried on a skeleton the grounder proves infeasible (the paper's OPT)",
    )
    feedback: str = "block"
    motion: ComponentRef
    timeout_s: Timeout = 1000.0
    seed: Integer = 0
    incumbent: Literal["greedy", "none"] = Field(
        default="greedy",
        description="a plan to hold while shorter ones are ruled out: greedy (a greedy "
        "rearrangement's, sought on rearrangements once a tenth of the time is gone) or none",
    )


_SMT = {"name": "smt"}
_PLANAR = {"name": "planar"}

_OPT = {"name": "opt", "options": {}}
_SMP1 = {"name": "sampling", "options": {"mode": "smp1"}}

BUILTIN: dict[str, dict[str, Any]] = {
    "smp1": {
        "task_planner": _SMT,
        "grounder": {"name": "sampling", "options": {"mode": "smp1"}},
        "feedback": "block",
        "motion": _PLANAR,
    },
    "smp2": {
        "task_planner": _SMT,
        "grounder": {"name": "sampling", "options": {"mode": "smp2"}},
        "feedback": "block",
        "motion": _PLANAR,
    },
    "opt": {
        "task_planner": _SMT,
        "grounder": _OPT,
        "fallback_grounder": _SMP1,
        "feedback": "none",
        "motion": _PLANAR,
    },
    "opt-iis": {
        "task_planner": _SMT,
        "grounder": _OPT,
        "feedback": "iis",
        "motion": _PLANAR,
    },
}
for _name in list(BUILTIN):
    BUILTIN[f"{_name}-sapien"] = {**BUILTIN[_name], "motion": {"name": "sapien-ompl"}}

AUTO_OPT = "opt"
"""A grounder name resolved per problem (DESIGN.md: the grounder picks the model from the
problem's primitives): ``circle-miqcp`` on SCIP when any object is round, else ``aabb-mip`` on
HiGHS with the L1 objective, the fastest exact combination for boxes (HiGHS cannot solve the
squared objective with binaries). Options given to ``opt`` override these."""

AUTO_MODELS: dict[str, dict[str, Any]] = {
    "aabb-mip": {"solver": "highs", "objective": "l1"},
    "circle-miqcp": {"solver": "scip", "objective": "squared", "lazy": True},
}


def resolve_grounder(ref: ComponentRef, problem: Problem) -> ComponentRef:
    if ref.name != AUTO_OPT:
        return ref
    name = "circle-miqcp" if any(not o.is_box_model for o in problem.objects) else "aabb-mip"
    return ComponentRef(name=name, options={**AUTO_MODELS[name], **ref.options})


def with_grounder_option(
    spec: PipelineSpec, registry: Registry, problem: Problem, option: str, value: Any, flag: str
) -> PipelineSpec:
    """``spec`` with ``option`` set on its grounder (as resolved for ``problem``); an input error
    naming the command-line ``flag`` when that grounder has no such option."""
    ref = resolve_grounder(spec.grounder, problem)
    cls = registry.get("grounder", ref.name, "pipeline", "grounder.name")
    if option not in cls.Options.model_fields:
        raise InputError(
            "tamp solve",
            flag,
            f"grounder {ref.name!r} has no option {option!r} (the optimization grounders do: "
            "opt, aabb-mip, circle-miqcp)",
        )
    options = {**spec.grounder.options, option: value}
    grounder = ComponentRef(name=spec.grounder.name, options=options)
    return spec.model_copy(update={"grounder": grounder})


def load_pipeline(name_or_file: str, registry: Registry | None = None) -> tuple[PipelineSpec, str]:
    """A built-in pipeline by name, or a pipeline YAML file; returns it and its label.

    A file's component options are checked here, against each component's ``Options`` in
    ``registry`` (default: the installed plugins), so that a bad value is refused before any
    work (:func:`check_options`)."""
    if name_or_file in BUILTIN:
        return PipelineSpec.model_validate(BUILTIN[name_or_file]), name_or_file
    path = Path(name_or_file)
    if not path.exists():
        raise InputError(
            name_or_file,
            "",
            f"no such pipeline: neither a built-in ({', '.join(BUILTIN)}) nor a file",
        )
    try:
        spec = PipelineSpec.model_validate(load_yaml(path))
    except ValidationError as err:
        raise from_validation_error(str(path), err) from None
    if registry is None:
        from tamp_core.plugins import load_registry

        registry = load_registry()
    check_options(spec, registry, str(path))
    return spec, path.stem


def check_options(spec: PipelineSpec, registry: Registry, source: str) -> None:
    """Check every component's options against its ``Options`` model, as :func:`assemble`
    will (:func:`component_options`): an :class:`InputError` naming ``ROLE.options.KEY``.

    The grounder ``opt`` is checked as each model it can resolve to (:data:`AUTO_MODELS`): its
    options are refused when no problem could make them valid. A component the registry does
    not have is left to :func:`assemble`, which says what is missing (a caller may solve with
    a registry of its own)."""
    refs = [
        ("task_planner", spec.task_planner, "task_planner"),
        ("grounder", spec.grounder, "grounder"),
        ("grounder", spec.fallback_grounder, "fallback_grounder"),
        ("motion", spec.motion, "motion"),
    ]
    for role, ref, field_name in refs:
        if ref is None:
            continue
        candidates = [ref]
        if role == "grounder" and ref.name == AUTO_OPT:
            candidates = [
                ComponentRef(name=name, options={**defaults, **ref.options})
                for name, defaults in AUTO_MODELS.items()
            ]
        first: InputError | None = None
        for candidate in candidates:
            try:
                cls = registry.get(role, candidate.name, source, f"{field_name}.name")
            except ComponentError:
                break
            try:
                component_options(cls, candidate, source, field_name)
                break
            except InputError as err:
                first = first or err
        else:
            assert first is not None
            raise first


def component_options(cls: type[Any], ref: ComponentRef, source: str, field: str) -> BaseModel:
    """``ref.options`` validated against the component's ``Options`` model, strictly as JSON
    data: ``"3"`` is no integer and ``1`` no boolean, whatever the model's own mode; every
    number must be finite."""
    for key, value in ref.options.items():
        if isinstance(value, float) and not math.isfinite(value):
            raise InputError(source, f"{field}.options.{key}", "expected a finite number")
    try:
        model: type[BaseModel] = cls.Options
        return model.model_validate_json(json.dumps(ref.options), strict=True)
    except ValidationError as err:
        inner = from_validation_error(source, err)
        key = "" if inner.field == field_path(()) else f".{inner.field}"
        raise InputError(source, f"{field}.options{key}", inner.message) from None


@dataclass
class Assembly:
    """The components of one solve, built from a pipeline for one problem.

    ``labels`` names each one for messages, by pipeline field (``grounder``,
    ``fallback_grounder``, ...): ``grounder 'aabb-mip' (tamp-grounder-opt)``.
    """

    task_planner: TaskPlanner[Any]
    grounder: Grounder[Any]
    fallback_grounder: Grounder[Any] | None
    feedback: FeedbackPolicy
    motion: MotionBackend[Any]
    labels: dict[str, str] = field(default_factory=dict)


T = TypeVar("T")

_BAD_OPTIONS = (OptionError, ValueError)
"""What a constructor raises for options it cannot run with: bad input, not a crash."""


def assemble(
    spec: PipelineSpec, registry: Registry, problem: Problem, task: GroundedTask, source: str
) -> Assembly:
    """Instantiate every role, checking each component's options against its schema.

    Bad options are bad input (:class:`InputError`); any other exception a constructor raises
    is the component's failure (:class:`ComponentFailure`, naming it and its distribution).
    """
    labels: dict[str, str] = {}

    def construct(
        field_name: str,
        entry: Entry,
        make: Callable[[], T],
        bad_options: tuple[type[Exception], ...] = (),
    ) -> T:
        labels[field_name] = entry.label
        passed: tuple[type[Exception], ...] = (InputError, *bad_options)  # bad input, as it is
        try:
            return make()
        except passed:
            raise
        except Exception as err:  # noqa: BLE001 - a crashing constructor is reported by name
            raise ComponentFailure(
                entry.label, f"raised {type(err).__name__} in __init__(): {err}", format_exc()
            ) from None

    def build(role: str, ref: ComponentRef, field_name: str) -> Any:
        ref = resolve_grounder(ref, problem) if role == "grounder" else ref
        entry = registry.entry(role, ref.name, source, f"{field_name}.name")
        cls = entry.cls
        options = component_options(cls, ref, source, field_name)
        try:
            return construct(
                field_name, entry, lambda: cls(problem, task, options, spec.seed), _BAD_OPTIONS
            )
        except OptionError as err:
            raise InputError(source, f"{field_name}.options.{err.option}", str(err)) from None
        except ValueError as err:  # a combination of options the component cannot run
            raise InputError(source, f"{field_name}.options", str(err)) from None

    feedback_entry = registry.entry("feedback", spec.feedback, source, "feedback")
    fallback = spec.fallback_grounder
    return Assembly(
        task_planner=build("task_planner", spec.task_planner, "task_planner"),
        grounder=build("grounder", spec.grounder, "grounder"),
        fallback_grounder=build("grounder", fallback, "fallback_grounder") if fallback else None,
        feedback=construct("feedback", feedback_entry, lambda: feedback_entry.cls(task)),
        motion=build("motion", spec.motion, "motion"),
        labels=labels,
    )
