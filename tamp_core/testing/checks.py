"""Assertions for plugin tests: a grounder's contract, a solve that validates, a small registry.

:func:`check_grounder` is the contract checker of a grounder. It builds the grounder on each
problem of the corpus (:mod:`tamp_core.testing.cases`), grounds each skeleton with the step
check of tamp-core's own rules (what the ``planar`` backend checks), and asserts:

- construction and ``ground`` raise nothing (a :class:`~tamp_core.roles.PlanningTimeout` only
  once the deadline has passed);
- every result passes the loop's contract checks (:func:`tamp_core.contracts.check_grounding_result`):
  its type, its status against its fields, a grounding against the skeleton step by step;
- every grounding is valid: the plan it makes passes the independent validator;
- no proof is false: ``infeasible`` is never returned for a skeleton that has a grounding;
- nothing is ``error`` or ``timeout`` (each skeleton is small, and the deadline generous);
- with a deadline already past, ``ground`` returns (``timeout``, or any result that keeps the
  contract) instead of raising or running on;
- no call runs on past its deadline: each case runs in a child process that is stopped
  :data:`~tamp_core.supervise.GRACE_S` after it, and the overrun is a failure;
- at least one feasible skeleton is grounded (a grounder that grounds nothing keeps the
  contract vacuously).
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pydantic import BaseModel

from tamp_core.contracts import ContractError, check_grounding_result
from tamp_core.grounding import GroundedStep, Grounding, GroundingResult, GroundingStatus, World
from tamp_core.model import Problem
from tamp_core.pipeline import PipelineSpec
from tamp_core.plan import Plan, solved_plan
from tamp_core.plugins import Entry, Registry
from tamp_core.roles import Grounder, PlanningTimeout, StepCheck, StepFailure
from tamp_core.rules import check_world_step
from tamp_core.supervise import GRACE_S, Died, Overran, Send, supervised
from tamp_core.testing.cases import Case, corpus
from tamp_core.validate import validate


def rules_check(problem: Problem) -> StepCheck:
    """The step check a grounder receives, as the ``planar`` backend gives it: the rules of
    Assumption 1 at one grasp or release."""

    def check(world: World, step: GroundedStep) -> StepFailure | None:
        violations = check_world_step(problem, world, step)
        if not violations:
            return None
        first = violations[0]
        return StepFailure(step.step, f"{first.rule}: {first.message}", first.objects)

    return check


@dataclass
class Outcome:
    """What a grounder did with one case."""

    case: Case
    status: str
    reason: str = ""
    seconds: float = 0.0

    def __str__(self) -> str:
        why = f": {self.reason}" if self.reason else ""
        return f"{self.case} -> {self.status} ({self.seconds:.2f} s){why}"


@dataclass
class GrounderReport:
    """Every case's outcome and every breach of the contract found."""

    grounder: str
    outcomes: list[Outcome] = field(default_factory=list)
    failures: list[str] = field(default_factory=list)

    def __str__(self) -> str:
        lines = [f"check_grounder({self.grounder}): {len(self.outcomes)} cases"]
        lines += [f"  {o}" for o in self.outcomes]
        if self.failures:
            lines += [f"{len(self.failures)} breach(es) of the grounder contract:"]
            lines += [f"  - {f}" for f in self.failures]
        return "\n".join(lines)


def check_grounder(
    grounder: type[Grounder[Any]],
    options: Mapping[str, Any] | None = None,
    *,
    cases: Iterable[Case] | None = None,
    seed: int = 0,
    timeout_s: float = 60.0,
    require_grounded: bool = True,
) -> GrounderReport:
    """Run ``grounder`` (with ``options`` for its ``Options`` model) over ``cases`` (default:
    the whole corpus) and raise ``AssertionError`` listing every breach of the contract.

    Returns the report (each case's status and time) when there is none. Pick cases by their
    tags, e.g. ``cases=corpus(exclude={"stacking"})`` for a grounder that does not stack.
    """
    name = f"{grounder.__module__}.{grounder.__qualname__}"
    report = GrounderReport(name)
    chosen = list(corpus() if cases is None else cases)
    if not chosen:
        raise ValueError("check_grounder needs at least one case")
    parsed = grounder.Options.model_validate(dict(options or {}))
    for case in chosen:
        _run_case(grounder, parsed, case, seed, timeout_s, report)
    _run_case(grounder, parsed, chosen[0], seed, -1.0, report)
    feasible = [o for o in report.outcomes if o.case.feasible]
    if require_grounded and not any(o.status == "grounded" for o in feasible):
        report.failures.append("grounded none of the feasible skeletons")
    if report.failures:
        raise AssertionError(str(report))
    return report


def _run_case(
    cls: type[Grounder[Any]],
    options: BaseModel,
    case: Case,
    seed: int,
    timeout_s: float,
    report: GrounderReport,
) -> None:
    """One case, in a child process that is stopped :data:`~tamp_core.supervise.GRACE_S`
    past the deadline (a grounder that ignores its deadline is a failure, not a hang); a
    negative ``timeout_s`` runs it with its deadline already past."""
    expired = timeout_s < 0
    where = f"{case}{' with the deadline past' if expired else ''}"
    case.task, case.skeleton  # noqa: B018 - built here, so the child inherits them ready
    started = time.monotonic()
    deadline = started + timeout_s
    entered: list[object] = ["__init__()"]  # what the child last entered: its notes
    try:
        outcome, failures = supervised(
            lambda send: _case_outcome(cls, options, case, seed, deadline, where, send),
            max(deadline, started),
            entered.append,
        )
    except Overran:
        report.failures.append(
            f"{where}: {entered[-1]} had not returned {GRACE_S:g} s after its deadline "
            "(it was stopped)"
        )
        return
    except Died as died:
        report.failures.append(f"{where}: {died}")
        return
    if outcome is not None and not expired:
        report.outcomes.append(Outcome(case, *outcome))
    report.failures.extend(failures)


def _case_outcome(
    cls: type[Grounder[Any]],
    options: BaseModel,
    case: Case,
    seed: int,
    deadline: float,
    where: str,
    send: Send,
) -> tuple[tuple[str, str, float] | None, list[str]]:
    """The case's (status, reason, seconds), or None, and its failures: what the child
    process sends back (plain data, whatever the grounder's own objects are)."""
    expired = deadline < time.monotonic()
    failures: list[str] = []
    try:
        instance = cls(case.problem, case.task, options, seed)
    except Exception as err:  # noqa: BLE001 - any exception is a breach, reported
        return None, [f"{where}: __init__() raised {type(err).__name__}: {err}"]
    send("ground()")
    started = time.monotonic()
    try:
        raw = instance.ground(case.skeleton, rules_check(case.problem), deadline)
    except PlanningTimeout:
        if not expired:
            failures.append(f"{where}: ground() raised PlanningTimeout before its deadline")
        return None, failures
    except Exception as err:  # noqa: BLE001
        return None, [f"{where}: ground() raised {type(err).__name__}: {err}"]
    seconds = time.monotonic() - started
    try:
        result = check_grounding_result(raw, case.skeleton, case.problem)
    except ContractError as err:
        return None, [f"{where}: {err}"]
    _judge(case, result, expired, where, failures.append)
    return (result.status.value, result.reason, seconds), failures


def _judge(
    case: Case, result: GroundingResult, expired: bool, where: str, fail: Callable[[str], None]
) -> None:
    status = result.status
    if status is GroundingStatus.GROUNDED:
        assert result.grounding is not None
        violations = validate(case.problem, _plan(result.grounding), case.task)
        if violations:
            fail(f"{where}: grounded a plan the validator rejects: {violations[0]}")
        elif not case.feasible:  # the corpus itself would be wrong
            raise AssertionError(f"corpus case {case} is grounded validly, yet marked infeasible")
    elif expired:
        return
    elif status is GroundingStatus.INFEASIBLE and case.feasible:
        fail(f"{where}: claims infeasible, but a grounding exists ({case.why})")
    elif status in (GroundingStatus.ERROR, GroundingStatus.TIMEOUT):
        fail(f"{where}: {status.value}: {result.reason}")


def _plan(grounding: Grounding) -> Plan:
    return solved_plan("", "check_grounder", grounding.steps)


def solve_and_validate(
    problem: Problem,
    pipeline: PipelineSpec | str | Path = "smp2",
    registry: Registry | None = None,
    timeout_s: float = 120.0,
) -> Plan:
    """Solve ``problem`` with ``pipeline`` (a built-in name, a pipeline file, or a
    :class:`~tamp_core.pipeline.PipelineSpec`) and assert that the plan is solved and that the
    independent validator accepts it; returns the plan. The solve is supervised
    (:func:`~tamp_core.loop.solve_supervised`): a component that overruns the timeout is
    stopped, and the assertion names it."""
    from tamp_core.loop import solve_supervised

    plan = solve_supervised(problem, pipeline, registry, timeout_s=timeout_s)
    assert plan.status == "solved", (
        f"{problem.name} with {plan.pipeline}: {plan.status} ({plan.message})"
    )
    violations = validate(problem, plan)
    assert not violations, f"{problem.name} with {plan.pipeline}: invalid plan: " + "; ".join(
        map(str, violations)
    )
    return plan


def registry_of(*components: type[Any] | str, core: bool = True) -> Registry:
    """A registry with only these components (and tamp-core's own: feedback policies and
    families, unless ``core=False``).

    A class is registered as it is (its distribution is the installed one its module comes
    from, or ``local``); a name (``smt``, ``tamp-sim-planar:planar``) is looked up among the
    installed plugins, in whichever role has it.
    """
    from tamp_core import builtin
    from tamp_core.plugins import load_registry
    from tamp_core.roles import ROLES

    registry = Registry()
    if core:
        for cls in builtin.tamp_components():
            registry.add(cls, "tamp-core", _version("tamp-core"), "core")
    installed = None
    for component in components:
        if isinstance(component, str):
            installed = installed or load_registry()
            entry = _find(installed, component, ROLES)
            registry.add(entry.cls, entry.distribution, entry.version, entry.entry_point)
        else:
            dist = _distribution_of(component)
            registry.add(component, dist, _version(dist) if dist != "local" else "0")
    return registry


def _find(installed: Registry, name: str, roles: Iterable[str]) -> Entry:
    """The installed component ``name`` of whichever role has it."""
    from tamp_core.errors import ComponentError

    for role in roles:
        try:
            return installed.entry(role, name, "registry_of", name)
        except ComponentError:
            continue
    raise LookupError(f"no installed component is named {name!r}")


def _distribution_of(cls: type) -> str:
    top = cls.__module__.split(".")[0]
    names = _top_level_distributions().get(top)
    return names[0] if names else "local"


_DISTRIBUTIONS: dict[tuple[tuple[str, float | None], ...], Mapping[str, list[str]]] = {}
"""``packages_distributions()`` per state of ``sys.path`` (see below)."""


def _top_level_distributions() -> Mapping[str, list[str]]:
    """importlib's ``packages_distributions()``, computed once per state of ``sys.path``: it
    reads the file list of every installed distribution (1.4 s with this project's
    environment), and ``registry_of`` asked it once per class, 16 s for one registry of 12
    components in the loop's tests. An installation changes the modification time of the
    directory it writes into, so a plugin installed since is seen."""
    from importlib.metadata import packages_distributions

    key = tuple((entry, _modified(entry)) for entry in sys.path)
    if key not in _DISTRIBUTIONS:
        _DISTRIBUTIONS.clear()
        _DISTRIBUTIONS[key] = packages_distributions()
    return _DISTRIBUTIONS[key]


def _modified(entry: str) -> float | None:
    try:
        return os.stat(entry or ".").st_mtime
    except OSError:
        return None


def _version(dist: str) -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version(dist)
    except PackageNotFoundError:
        return "0"
