"""The TAMP loop of the paper's Fig. 3b: plan a skeleton, ground it, refine its motions, learn.

The loop owns the clock: one overall deadline that every role receives, and the time spent in
each phase (task planning, grounding, IIS, motion planning). It never raises for a planning
outcome: infeasible problems, timeouts and component errors all come back as a :class:`Plan`.

It trusts no component: each result is checked against its role's contract
(:mod:`tamp_core.contracts`) before it is used, and a plan is called solved only once the
independent validator accepts it.

The search is shortest first. On a rearrangement where proving the shorter horizons empty
outlasts the timeout, the loop also holds an *incumbent* (:meth:`_Run.seek_incumbent`, docs:
concepts, Incumbents): a greedy rearrangement's plan, returned if nothing shorter is found.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from traceback import format_exc
from typing import Any, TypeVar

from tamp_core import contracts
from tamp_core.constraints import Feedback, StayConstraint
from tamp_core.contracts import ComponentFailure, ContractError, one_line
from tamp_core.domains import GroundedTask, ground
from tamp_core.greedy import Rearrangement, covers, greedy_rearrangement
from tamp_core.grounding import (
    GroundedStep,
    Grounding,
    GroundingResult,
    GroundingStatus,
    World,
    ee_displacement,
)
from tamp_core.model import Problem
from tamp_core.pipeline import Assembly, PipelineSpec, assemble, load_pipeline
from tamp_core.plan import Learnt, Plan, PlanAction, Stats, Status
from tamp_core.plugins import Registry, load_registry
from tamp_core.roles import Grounder, MotionResult, PlanningTimeout, StepFailure
from tamp_core.skeleton import Skeleton
from tamp_core.supervise import GRACE_S, Died, Overran, supervised
from tamp_core.validate import validate

T = TypeVar("T")

PHASES = ("task_planning", "grounding", "iis", "motion_planning")
Progress = Callable[[str], None]

INCUMBENT_AFTER = 0.1
"""The share of the time to the deadline after which a loop with no plan seeks an incumbent
(docs: concepts, Incumbents): most solves end well before, and pay nothing for it."""
INCUMBENT_SEARCH = 0.2
"""The share of the time left that the greedy rearrangement may search: at 300 s, 54 s for
its four searches (:data:`tamp_core.greedy.SEARCHES`). It ends at its first plan, at once
on most instances; only where it finds none does it take its share from the proofs."""
INCUMBENT_GROUNDING = 0.5
"""The share of the time left that grounding and refining the incumbent may take: the rest
stays with the shortest-first search. A grounder that runs out of it (or a sampler that gives
up) leaves the greedy search's own poses as the grounding."""
PLAN_FIELDS = (
    "makespan",
    "ee_displacement_m",
    "objective",
    "objective_optimal",
    "objective_bound",
    "validation_s",
)
"""The statistics of a plan itself, as opposed to those of the search that returns it."""


class PhaseClock:
    """Wall time per phase; a phase entered inside another pauses the outer one."""

    def __init__(self) -> None:
        self.start = time.monotonic()
        self.end: float | None = None
        self.spent = dict.fromkeys(PHASES, 0.0)
        self._stack: list[str] = []
        self._mark = self.start

    def _charge(self) -> None:
        now = time.monotonic()
        if self._stack:
            self.spent[self._stack[-1]] += now - self._mark
        self._mark = now

    @contextmanager
    def phase(self, name: str) -> Iterator[None]:
        self._charge()
        self._stack.append(name)
        try:
            yield
        finally:
            self._charge()
            self._stack.pop()

    def move(self, seconds: float, source: str, target: str) -> None:
        """Re-attribute time a component reports (e.g. IIS inside grounding)."""
        seconds = min(seconds, self.spent[source])
        self.spent[source] -= seconds
        self.spent[target] += seconds

    def stop(self) -> None:
        """Freeze :meth:`elapsed`: what comes after (validation) is not the loop's time."""
        self.end = time.monotonic()

    def elapsed(self) -> float:
        return (self.end if self.end is not None else time.monotonic()) - self.start

    def so_far(self) -> tuple[dict[str, float], str | None]:
        """The time per phase up to now, the running phase included, and that phase."""
        spent = dict(self.spent)
        if self._stack:
            spent[self._stack[-1]] += time.monotonic() - self._mark
        return spent, self._stack[-1] if self._stack else None


@dataclass(frozen=True)
class Checkpoint:
    """Where a solve is, sent before each call into a component: what a supervisor that must
    stop the solve (:func:`solve_supervised`) reports about it."""

    stats: Stats
    loop_started: float
    at: float
    component: str
    phase: str | None


class _Run:
    """One solve: the components, the clock and the statistics being gathered.

    Every call into a component goes through :meth:`call`, and every result through a check of
    :mod:`tamp_core.contracts`, so an exception or a broken result ends the solve as a
    :class:`ComponentFailure` that names the component, never as a wrong answer.
    """

    def __init__(
        self,
        problem: Problem,
        task: GroundedTask,
        parts: Assembly,
        clock: PhaseClock,
        deadline: float,
        checkpoint: Callable[[Checkpoint], None] | None = None,
        incumbent: bool = False,
        held: Callable[[Plan], None] | None = None,
    ):
        self.problem, self.task, self.parts = problem, task, parts
        self.clock, self.deadline = clock, deadline
        self.incumbent: Plan | None = None  # a solved plan held while shorter ones are ruled out
        self.incumbent_due: float | None = None  # when to seek one; None: not (again)
        if incumbent and covers(problem, task):
            self.incumbent_due = clock.start + INCUMBENT_AFTER * (deadline - clock.start)
        self._held = held
        self.stats = Stats()
        self.only_proofs = True  # every skeleton removed so far was proven ungroundable
        self.learnt: dict[str, list[int]] = {}  # component -> [constraints, proofs]
        self.skeleton: Skeleton | None = None  # the one being worked on, for messages
        self._checkpoint = checkpoint
        self._depth = 0  # calls into components in progress (check_step runs inside ground)

    def call(self, field: str, method: str, fn: Callable[..., T], *args: Any) -> T:
        """``fn(*args)``, a method of the component in pipeline field ``field``: an exception
        it raises becomes a :class:`ComponentFailure` that names the component and the call."""
        if self._checkpoint is not None and self._depth == 0:
            self._checkpoint(self._where(field, method))
        self._depth += 1
        try:
            return fn(*args)
        except (PlanningTimeout, ComponentFailure):
            raise
        except Exception as err:  # noqa: BLE001 - a component's crash is reported by name
            message = f"raised {type(err).__name__} in {method}(): {err}"
            raise ComponentFailure(self.parts.labels[field], message, format_exc()) from None
        finally:
            self._depth -= 1

    def _where(self, field: str, method: str) -> Checkpoint:
        spent, phase = self.clock.so_far()
        stats = self.stats.model_copy()
        for name, seconds in spent.items():
            setattr(stats, f"{name}_s", round(seconds, 6))
        component = f"{self.parts.labels[field]} in {method}()"
        return Checkpoint(stats, self.clock.start, time.monotonic(), component, phase)

    def checked(self, field: str, check: Callable[..., T], *args: Any) -> T:
        """``check(*args)`` of :mod:`tamp_core.contracts`, blaming ``field``'s component."""
        try:
            return check(*args)
        except ContractError as err:
            raise ComponentFailure(self.parts.labels[field], str(err)) from None

    def timed_check(self, world: World, step: GroundedStep) -> StepFailure | None:
        with self.clock.phase("motion_planning"):
            failure = self.call("motion", "check_step", self.parts.motion.check_step, world, step)
        return self.checked("motion", contracts.check_step_failure, failure)

    def ground(
        self, skeleton: Skeleton, deadline: float | None = None, start: Grounding | None = None
    ) -> tuple[GroundingResult, str]:
        """The grounding result and the pipeline field of the grounder that produced it; the
        grounder's deadline is the solve's unless ``deadline`` is given, and it searches from
        ``start`` if there is one (:meth:`Grounder.ground_from`). A grounder that reports an
        error ends the solve (:class:`ComponentFailure`)."""
        deadline = self.deadline if deadline is None else deadline
        with self.clock.phase("grounding"):
            field = "grounder"
            result = self._ground_with(field, self.parts.grounder, skeleton, deadline, start)
            fallback = self.parts.fallback_grounder
            if result.status == GroundingStatus.INFEASIBLE and fallback is not None:
                field = "fallback_grounder"
                result = self._ground_with(field, fallback, skeleton, deadline, start)
        self.clock.move(result.iis_s, "grounding", "iis")
        if result.status == GroundingStatus.ERROR:
            raise ComponentFailure(self.parts.labels[field], f"reported an error: {result.reason}")
        return result, field

    def refine(self, skeleton: Skeleton, grounding: Grounding, deadline: float) -> MotionResult:
        """The motion backend's refinement of ``grounding``, checked against its contract."""
        motion = self.parts.motion
        with self.clock.phase("motion_planning"):
            refined = self.call("motion", "refine", motion.refine, skeleton, grounding, deadline)
        return self.checked("motion", contracts.check_motion_result, refined, skeleton)

    def _ground_with(
        self,
        field: str,
        grounder: Grounder[Any],
        skeleton: Skeleton,
        deadline: float,
        start: Grounding | None = None,
    ) -> GroundingResult:
        if start is None:
            result = self.call(
                field, "ground", grounder.ground, skeleton, self.timed_check, deadline
            )
        else:
            result = self.call(
                field,
                "ground_from",
                grounder.ground_from,
                skeleton,
                start,
                self.timed_check,
                deadline,
            )
        return self.checked(field, contracts.check_grounding_result, result, skeleton, self.problem)

    def feedback(
        self, method: str, skeleton: Skeleton, result: GroundingResult | MotionResult
    ) -> Sequence[Feedback]:
        constraints = self.call(
            "feedback", method, getattr(self.parts.feedback, method), skeleton, result
        )
        return self.checked("feedback", contracts.check_constraints, constraints, f"{method}()")

    def learn(
        self, skeleton: Skeleton, constraints: Sequence[Feedback], field: str, proven: bool
    ) -> None:
        """Feed ``constraints``, learnt from a failure of the component in ``field``, to the
        planner and never propose ``skeleton`` again. The failure is a proof only if it says
        so (``proven``) and its component declares that it proves."""
        proven = proven and getattr(type(getattr(self.parts, field)), "proves_infeasibility", False)
        if not getattr(type(self.parts.task_planner), "stays", False):
            constraints = [c.instead if isinstance(c, StayConstraint) else c for c in constraints]
        proofs = sum(c.proof for c in constraints) if proven else 0
        self.only_proofs &= proven and proofs == len(constraints)
        counts = self.learnt.setdefault(self.parts.labels[field], [0, 0])
        counts[0] += len(constraints)
        counts[1] += proofs
        planner = self.parts.task_planner
        with self.clock.phase("task_planning"):
            self.call("task_planner", "add_constraints", planner.add_constraints, constraints)
            self.call("task_planner", "reject", planner.reject, skeleton)
        self.stats.constraints_added += len(constraints)

    def seek_incumbent(self, say: Progress) -> Plan | None:
        """Once, when :attr:`incumbent_due` has come: a greedy rearrangement's skeleton,
        grounded, refined and validated, becomes :attr:`incumbent` (and goes to ``held``, so
        that a supervisor keeps it). A failure on the way, or its own deadline, drops it and
        teaches the planner nothing. Returned is only a plan that ends the solve: the error of
        a plan the validator rejects."""
        self.incumbent_due = None
        with self.clock.phase("task_planning"):
            left = self.deadline - time.monotonic()
            found = greedy_rearrangement(
                self.problem, self.task, time.monotonic() + INCUMBENT_SEARCH * left
            )
        head = f"[{self.clock.elapsed():7.1f}s] incumbent"
        if found is None:
            say(f"{head}: the greedy rearrangement found no plan")
            return None
        until = time.monotonic() + INCUMBENT_GROUNDING * (self.deadline - time.monotonic())
        try:
            plan = self._incumbent(found, until)
        except PlanningTimeout:  # the incumbent's deadline, not necessarily the solve's
            plan = "its deadline passed"
        if time.monotonic() > self.deadline:
            raise PlanningTimeout
        actions = len(found.skeleton)
        if isinstance(plan, str):
            say(f"{head} ({actions} actions) dropped: {plan}")
            return None
        if plan.status != "solved":
            return plan
        self.incumbent = plan
        if self._held is not None:
            self._held(plan)
        say(f"{head}: {actions} actions, held while shorter plans are ruled out")
        return None

    def _incumbent(self, found: Rearrangement, until: float) -> Plan | str:
        """``found``'s skeleton grounded and refined by ``until``, and validated: the plan
        (solved, or the validator's error), or why there is none. A grounder that stops
        short of a grounding without proving there is none (its time ran out, a sampler gave
        up) leaves the greedy search's own poses (:meth:`Rearrangement.grounding`); they are
        the core's choice, so a refusal of them drops the incumbent and blames no component."""
        skeleton = found.skeleton
        start = found.grounding(self.problem)
        result, grounded_by = self.ground(skeleton, until, start)
        own = result.status in (GroundingStatus.TIMEOUT, GroundingStatus.FAILED)
        if own:
            grounding = start
            note = f"its poses are the greedy rearrangement's own ({_grounder_stopped(result)})"
        elif result.status != GroundingStatus.GROUNDED:
            return f"grounding {result.status}: {result.reason}"
        else:
            assert result.grounding is not None  # check_grounding_result guarantees it
            grounding, note = result.grounding, result.reason
        refined = self.refine(skeleton, grounding, until)
        if not refined.ok:
            return f"motion failed at step {refined.failed_step}: {refined.reason}"
        plan = _validated(self, grounding, refined.trajectories, grounded_by, note, final=False)
        if own and plan.status != "solved":
            return f"the validator rejects the greedy rearrangement's own poses: {plan.message}"
        return plan


def _grounder_stopped(result: GroundingResult) -> str:
    """Why the grounder's grounding is not the incumbent's, for its message."""
    what = "ran out of its time" if result.status == GroundingStatus.TIMEOUT else "gave up"
    return f"the grounder {what}: {result.reason}" if result.reason else f"the grounder {what}"


def solve(
    problem: Problem,
    spec: PipelineSpec | str | Path = "smp2",
    registry: Registry | None = None,
    label: str | None = None,
    timeout_s: float | None = None,
    progress: Progress | None = None,
    source: str = "pipeline",
    *,
    started: float | None = None,
    checkpoint: Callable[[Checkpoint], None] | None = None,
    held: Callable[[Plan], None] | None = None,
) -> Plan:
    """Run the loop on ``problem`` with a pipeline; never raises for an outcome.

    ``spec`` is a :class:`PipelineSpec`, or a built-in pipeline's name or a pipeline file (read
    with :func:`~tamp_core.pipeline.load_pipeline`). ``registry`` defaults to the installed
    plugins (:func:`~tamp_core.plugins.load_registry`); ``label`` is what the plan records as
    its pipeline; ``timeout_s`` overrides the pipeline's; ``progress`` receives one line per
    event (what ``tamp solve -v`` prints).

    A plan is ``solved`` only once the independent validator (:func:`tamp_core.validate.validate`)
    accepts it; the time that takes is ``stats.validation_s``, outside ``total_s``. A component
    that raises or breaks its contract gives status ``error`` with a one-line message naming it
    and its distribution (its traceback, if it raised, is :attr:`Plan.traceback`). Bad input
    (an unknown component, bad options) raises :class:`~tamp_core.errors.InputError`.

    The timeout counts from ``started`` (a :func:`time.monotonic` time; default: now), so a
    caller can charge its own set-up, such as loading the problem, to it. Every component gets
    the deadline, but in this process it is only as firm as the component makes it:
    :func:`solve_supervised` stops one that overruns. ``checkpoint`` receives a
    :class:`Checkpoint` before each call into a component, and ``held`` each incumbent plan
    when it is found (docs: concepts, Incumbents).
    """
    registry = registry if registry is not None else load_registry()
    spec, label, source = _pipeline(spec, registry, label, source)
    say = progress or (lambda _msg: None)
    setup_start = time.monotonic() if started is None else started
    task = ground(problem)
    try:
        parts = assemble(spec, registry, problem, task, source)
    except ComponentFailure as failure:
        return _failed_setup(problem, label, setup_start, failure, say)
    clock = PhaseClock()
    deadline = setup_start + (timeout_s if timeout_s is not None else spec.timeout_s)
    run = _Run(problem, task, parts, clock, deadline, checkpoint, spec.incumbent != "none", held)
    run.stats.setup_s = round(clock.start - setup_start, 6)
    try:
        plan = _iterate(run, say)
    except PlanningTimeout:
        if run.incumbent is not None:
            plan = _holding(run, _unproven(TIMED_OUT, run.stats.horizon, run.incumbent))
        else:
            plan = _finish(run, "timeout", TIMED_OUT)
    except ComponentFailure as failure:
        _say_failure(run, failure, say)
        plan = _finish(run, "error", str(failure))
        plan.traceback = failure.traceback
    except Exception as err:  # noqa: BLE001 - the loop's own crash is an outcome too
        plan = _finish(run, "error", f"{type(err).__name__}: {one_line(str(err))}")
        plan.traceback = format_exc()
    plan.problem = problem.name
    plan.pipeline = label
    return plan


def solve_supervised(
    problem: Problem,
    spec: PipelineSpec | str | Path = "smp2",
    registry: Registry | None = None,
    label: str | None = None,
    timeout_s: float | None = None,
    progress: Progress | None = None,
    source: str = "pipeline",
    *,
    started: float | None = None,
    grace_s: float = GRACE_S,
) -> Plan:
    """:func:`solve` with a deadline no component can ignore: the solve runs in a child
    process (:mod:`tamp_core.supervise`) that is killed ``grace_s`` past the deadline.

    A killed solve is status ``timeout``, with the statistics up to the last call into a
    component and a message naming that component. What ``tamp solve`` and the testing kit
    run; the arguments are :func:`solve`'s."""
    started = time.monotonic() if started is None else started
    registry = registry if registry is not None else load_registry()
    spec, label, source = _pipeline(spec, registry, label, source)
    say = progress or (lambda _msg: None)
    deadline = started + (timeout_s if timeout_s is not None else spec.timeout_s)
    last: list[Checkpoint] = []
    incumbent: list[Plan] = []

    def note(message: object) -> None:
        if isinstance(message, Checkpoint):
            last[:] = [message]
        elif isinstance(message, Plan):
            incumbent[:] = [message]
        elif isinstance(message, logging.LogRecord):
            logging.getLogger(message.name).handle(message)
        else:
            say(str(message))

    def work(send: Callable[[object], None]) -> Plan:
        _forward_logs(send)
        return solve(
            problem,
            spec,
            registry,
            label,
            timeout_s,
            send,
            source,
            started=started,
            checkpoint=send,
            held=send,
        )

    try:
        plan = supervised(work, deadline, note, grace_s)
    except Overran:
        plan = _stopped(last[0] if last else None, started, grace_s)
        if incumbent:
            message = _unproven(plan.message, plan.stats.horizon, incumbent[0])
            plan = _held_plan(incumbent[0], plan, message)
    except Died as died:
        plan = Plan(problem="", pipeline="", status="error", message=str(died))
        plan.stats = Stats(setup_s=round(time.monotonic() - started, 6))
    plan.problem, plan.pipeline = problem.name, label
    return plan


COMPONENT_LOG = "tamp"
"""The logger components log under (``tamp.grounder.opt``, ...); ``tamp solve -vv`` shows it."""


class _Forward(logging.Handler):
    """In a supervised solve's child: hand each component log record to the parent, whose
    handlers (``-vv``'s, a test's capture) then see it as if it had been logged there."""

    def __init__(self, send: Callable[[object], None]) -> None:
        super().__init__()
        self.send = send

    def emit(self, record: logging.LogRecord) -> None:
        record.msg, record.args = record.getMessage(), None  # the arguments may not pickle
        if record.exc_info:
            record.exc_text = logging.Formatter().formatException(record.exc_info)
        record.exc_info = None
        self.send(record)


def _forward_logs(send: Callable[[object], None]) -> None:
    logger = logging.getLogger(COMPONENT_LOG)
    logger.handlers = [_Forward(send)]
    logger.propagate = False


TIMED_OUT = "the overall timeout was reached"


def _unproven(why: str, horizon: int, incumbent: Plan) -> str:
    """The message of an incumbent returned before shorter plans were ruled out."""
    message = (
        f"makespan not proven optimal: {why} with the task planner at horizon {horizon}; "
        "this plan is the greedy rearrangement's"
    )
    return f"{message}; {incumbent.message}" if incumbent.message else message


def _held_plan(incumbent: Plan, search: Plan, message: str, proven: bool = False) -> Plan:
    """What a solve returns when it ends holding ``incumbent``: its actions and plan
    statistics (:data:`PLAN_FIELDS`), with the statistics and the learnt constraints of the
    whole ``search``."""
    stats = search.stats.model_copy()
    for name in PLAN_FIELDS:
        setattr(stats, name, getattr(incumbent.stats, name))
    stats.makespan_optimal = proven
    return search.model_copy(
        update={
            "status": "solved",
            "message": message,
            "actions": incumbent.actions,
            "stats": stats,
        }
    )


def _holding(run: _Run, message: str, proven: bool = False) -> Plan:
    """The solve's end with :attr:`_Run.incumbent`."""
    assert run.incumbent is not None
    return _held_plan(run.incumbent, _finish(run, "solved", message), message, proven)


def _stopped(where: Checkpoint | None, started: float, grace_s: float) -> Plan:
    """The timeout plan of a solve that was killed: the time since the last checkpoint goes
    to the phase it was in (set-up, if the loop never started)."""
    now = time.monotonic()
    if where is None:
        stats = Stats(setup_s=round(now - started, 6))
        culprit = "the set-up (loading the problem and the components)"
    else:
        stats = where.stats.model_copy()
        if where.phase is not None:  # the phase the component was called in goes on
            phase = f"{where.phase}_s"
            setattr(stats, phase, round(getattr(stats, phase) + now - where.at, 6))
        stats.total_s = round(now - where.loop_started, 6)
        culprit = where.component
    message = (
        f"{TIMED_OUT}: {culprit} had not returned {grace_s:g} s after "
        "the deadline, and the solve was stopped"
    )
    return Plan(problem="", pipeline="", status="timeout", message=message, stats=stats)


def _pipeline(
    spec: PipelineSpec | str | Path, registry: Registry, label: str | None, source: str
) -> tuple[PipelineSpec, str, str]:
    """The pipeline, its label and its source: ``spec`` itself, or the built-in or file it
    names (its options checked against ``registry``)."""
    if isinstance(spec, PipelineSpec):
        return spec, label or "pipeline", source
    source = str(spec)
    loaded, name = load_pipeline(source, registry)
    return loaded, label or name, source


def _failed_setup(
    problem: Problem, label: str, started: float, failure: ComponentFailure, say: Progress
) -> Plan:
    say(f"error: {failure}")
    stats = Stats(setup_s=round(time.monotonic() - started, 6))
    plan = Plan(problem=problem.name, pipeline=label, status="error", message=str(failure))
    plan.stats = stats
    plan.traceback = failure.traceback
    return plan


def _say_failure(run: _Run, failure: ComponentFailure, say: Progress) -> None:
    """With ``-v``: the component and the skeleton it failed on."""
    where = ""
    if run.skeleton is not None:
        where = f" on skeleton {run.stats.skeletons}: {', '.join(run.skeleton.names)}"
    say(f"[{run.clock.elapsed():7.1f}s] error{where}\n  {failure}")


def _iterate(run: _Run, say: Progress) -> Plan:
    planner = run.parts.task_planner
    complete = type(planner).complete
    while True:
        if time.monotonic() > run.deadline:
            raise PlanningTimeout
        run.skeleton = None
        if run.incumbent_due is not None and time.monotonic() >= run.incumbent_due:
            rejected = run.seek_incumbent(say)
            if rejected is not None:
                return rejected
        with run.clock.phase("task_planning"):
            proposed = run.call(
                "task_planner", "next_skeleton", planner.next_skeleton, run.deadline
            )
            skeleton = run.checked("task_planner", contracts.check_skeleton, proposed, run.task)
            run.stats.horizon = run.call("task_planner", "horizon", lambda: planner.horizon)
        held = run.incumbent
        if skeleton is None:
            if held is not None:
                why = "the task planner has no skeleton left"
                return _holding(run, _unproven(why, run.stats.horizon, held))
            return _no_skeleton_left(run, run.stats.horizon)
        if held is not None and len(skeleton) >= (held.stats.makespan or 0):
            say(f"[{run.clock.elapsed():7.1f}s] every shorter skeleton ruled out: the incumbent")
            return _holding(run, held.message, run.only_proofs and complete)
        run.skeleton = skeleton
        run.stats.skeletons += 1
        grounding_started = time.monotonic()
        result, grounded_by = run.ground(skeleton)
        head = (
            f"[{run.clock.elapsed():7.1f}s] skeleton {run.stats.skeletons} ({len(skeleton)} "
            f"actions, grounding {time.monotonic() - grounding_started:.2f} s)"
        )
        if result.status == GroundingStatus.TIMEOUT:
            raise PlanningTimeout
        if result.status != GroundingStatus.GROUNDED:
            say(f"{head}: grounding {result.status}: {result.reason}")
            proven = result.status == GroundingStatus.INFEASIBLE
            constraints = run.feedback("after_grounding", skeleton, result)
            run.learn(skeleton, constraints, grounded_by, proven)
            continue
        grounding = result.grounding
        assert grounding is not None  # check_grounding_result guarantees it
        refined = run.refine(skeleton, grounding, run.deadline)
        if not refined.ok:
            if time.monotonic() > run.deadline:
                raise PlanningTimeout
            say(f"{head}: motion failed at step {refined.failed_step}: {refined.reason}")
            run.learn(skeleton, run.feedback("after_motion", skeleton, refined), "motion", False)
            continue
        plan = _validated(run, grounding, refined.trajectories, grounded_by, result.reason)
        if plan.status != "solved":  # the validator rejected it: the error says why
            say(f"{head}: rejected by the validator in {plan.stats.validation_s:.2f} s")
            return plan
        note = f"; {result.reason}" if result.reason else ""
        say(f"{head}: solved (validated in {plan.stats.validation_s:.2f} s{note})")
        return plan


def _validated(
    run: _Run,
    grounding: Grounding,
    trajectories: tuple[object, ...] | None,
    grounded_by: str,
    note: str = "",
    final: bool = True,
) -> Plan:
    """The solved plan, once the independent validator accepts it; its message is ``note``,
    the grounder's reason why its objective is not proven optimal, if it is not. ``final``:
    the loop's clock stops before (else the search goes on, as after an incumbent).

    A plan it rejects is the grounder's fault (it chose the poses) and the motion backend's (it
    accepted them): the error names both and the first violation.
    """
    if final:
        run.clock.stop()
    plan = _finish(run, "solved", note, grounding, trajectories)
    started = time.monotonic()
    violations = validate(run.problem, plan, run.task)
    plan.stats.validation_s = round(time.monotonic() - started, 6)
    if not violations:
        return plan
    more = f" (and {len(violations) - 1} more)" if len(violations) > 1 else ""
    failure = ComponentFailure(
        run.parts.labels[grounded_by],
        f"grounded a plan that {run.parts.labels['motion']} accepted but the validator "
        f"rejects: {violations[0]}{more}",
    )
    rejected = _finish(run, "error", str(failure))
    rejected.stats.validation_s = plan.stats.validation_s
    return rejected


def _no_skeleton_left(run: _Run, horizon: int) -> Plan:
    """Infeasible; a proof only if every constraint learnt on the way was one, and the task
    planner declares that its end of skeletons is a proof."""
    complete = type(run.parts.task_planner).complete
    proven = run.only_proofs and complete
    message = f"no skeleton up to horizon {horizon}"
    if not run.only_proofs:
        message += " left after pruning by failures that prove nothing (sampling, motion)"
    elif not complete:
        label = run.parts.labels["task_planner"]
        message += f" from {label}, which does not declare its search complete"
    plan = _finish(run, "infeasible", message)
    plan.infeasibility_proven = proven
    return plan


def _finish(
    run: _Run,
    status: Status,
    message: str,
    grounding: Grounding | None = None,
    trajectories: tuple[object, ...] | None = None,
) -> Plan:
    stats = run.stats.model_copy()
    for phase, seconds in run.clock.spent.items():
        setattr(stats, f"{phase}_s", round(seconds, 6))
    stats.total_s = round(run.clock.elapsed(), 6)
    actions = []
    if grounding is not None:
        stats.makespan = len(grounding.steps)
        stats.makespan_optimal = run.only_proofs and type(run.parts.task_planner).complete
        stats.ee_displacement_m = round(ee_displacement(grounding.steps), 6)
        stats.objective = grounding.objective
        stats.objective_optimal = grounding.optimal if grounding.objective is not None else None
        stats.objective_bound = _bound(grounding)
        for i, step in enumerate(grounding.steps):
            action = PlanAction.of(step)
            if trajectories is not None and trajectories[i] is not None:
                action.trajectory = _joint_values(trajectories[i])
            actions.append(action)
    learnt = [
        Learnt(component=label, constraints=constraints, proofs=proofs)
        for label, (constraints, proofs) in run.learnt.items()
    ]
    return Plan(
        problem="",
        pipeline="",
        status=status,
        message=message,
        actions=actions,
        stats=stats,
        learnt=learnt,
    )


def _joint_values(trajectory: object) -> list[list[float]]:
    """A trajectory as the plan file holds it: joint vectors of floats (a backend may give
    any iterable of iterables of numbers, numpy arrays among them)."""
    assert isinstance(trajectory, Iterable), f"a trajectory is joint vectors, not {trajectory!r}"
    return [[float(v) for v in q] for q in trajectory]


def _bound(grounding: Grounding) -> float | None:
    """The plan's ``objective_bound``: the objective itself once it is proven optimal, else
    the grounder's bound (if it proves one)."""
    if grounding.objective is None:
        return None
    return grounding.objective if grounding.optimal else grounding.bound
