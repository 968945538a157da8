"""The TAMP loop of the paper's Fig. 3b: plan a skeleton, ground it, refine its motions, learn.

The loop owns the clock: one overall deadline that every role receives, and the time spent in
each phase (task planning, grounding, IIS, motion planning). It never raises for a planning
outcome: infeasible problems, timeouts and component errors all come back as a :class:`Plan`.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager

from tamp_core.domains import ground
from tamp_core.grounding import (
    GroundedStep,
    Grounding,
    GroundingResult,
    GroundingStatus,
    World,
    ee_displacement,
)
from tamp_core.model import Problem
from tamp_core.pipeline import Assembly, PipelineSpec, assemble
from tamp_core.plan import Plan, PlanAction, Stats
from tamp_core.plugins import Registry
from tamp_core.roles import PlanningTimeout, StepFailure
from tamp_core.skeleton import Skeleton

PHASES = ("task_planning", "grounding", "iis", "motion_planning")
Progress = Callable[[str], None]


class PhaseClock:
    """Wall time per phase; a phase entered inside another pauses the outer one."""

    def __init__(self) -> None:
        self.start = time.monotonic()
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

    def elapsed(self) -> float:
        return time.monotonic() - self.start


class _Run:
    """One solve: the components, the clock and the statistics being gathered."""

    def __init__(self, problem: Problem, parts: Assembly, clock: PhaseClock, deadline: float):
        self.problem, self.parts, self.clock, self.deadline = problem, parts, clock, deadline
        self.stats = Stats()
        self.only_proofs = True  # every skeleton removed so far was proven ungroundable

    def timed_check(self, world: World, step: GroundedStep) -> StepFailure | None:
        with self.clock.phase("motion_planning"):
            return self.parts.motion.check_step(world, step)

    def ground(self, skeleton: Skeleton) -> GroundingResult:
        with self.clock.phase("grounding"):
            result = self.parts.grounder.ground(skeleton, self.timed_check, self.deadline)
            fallback = self.parts.fallback_grounder
            if result.status == GroundingStatus.INFEASIBLE and fallback is not None:
                result = fallback.ground(skeleton, self.timed_check, self.deadline)
        self.clock.move(result.iis_s, "grounding", "iis")
        return result

    def learn(self, skeleton: Skeleton, constraints, proven: bool) -> None:
        """Feed ``constraints`` to the planner and never propose ``skeleton`` again."""
        self.only_proofs &= proven and all(c.proof for c in constraints)
        with self.clock.phase("task_planning"):
            self.parts.task_planner.add_constraints(constraints)
            self.parts.task_planner.reject(skeleton)
        self.stats.constraints_added += len(constraints)


def solve(
    problem: Problem,
    spec: PipelineSpec,
    registry: Registry,
    label: str,
    timeout_s: float | None = None,
    progress: Progress | None = None,
    source: str = "pipeline",
) -> Plan:
    """Run the loop on ``problem`` with the pipeline ``spec``; never raises for an outcome."""
    say = progress or (lambda _msg: None)
    setup_start = time.monotonic()
    task = ground(problem)
    parts = assemble(spec, registry, problem, task, source)
    clock = PhaseClock()
    deadline = setup_start + (timeout_s if timeout_s is not None else spec.timeout_s)
    run = _Run(problem, parts, clock, deadline)
    run.stats.setup_s = round(clock.start - setup_start, 6)
    try:
        plan = _iterate(run, say)
    except PlanningTimeout:
        plan = _finish(run, "timeout", "the overall timeout was reached")
    except Exception as err:  # noqa: BLE001 - a component's crash is an outcome, reported
        plan = _finish(run, "error", f"{type(err).__name__}: {err}")
    plan.problem = problem.name
    plan.pipeline = label
    return plan


def _iterate(run: _Run, say: Progress) -> Plan:
    planner = run.parts.task_planner
    while True:
        if time.monotonic() > run.deadline:
            raise PlanningTimeout
        with run.clock.phase("task_planning"):
            skeleton = planner.next_skeleton(run.deadline)
        run.stats.horizon = planner.horizon
        if skeleton is None:
            return _no_skeleton_left(run, planner.horizon)
        run.stats.skeletons += 1
        grounding_started = time.monotonic()
        result = run.ground(skeleton)
        head = (
            f"[{run.clock.elapsed():7.1f}s] skeleton {run.stats.skeletons} ({len(skeleton)} "
            f"actions, grounding {time.monotonic() - grounding_started:.2f} s)"
        )
        if result.status == GroundingStatus.TIMEOUT:
            raise PlanningTimeout
        if result.status == GroundingStatus.ERROR:
            return _finish(run, "error", f"grounder: {result.reason}")
        if result.status != GroundingStatus.GROUNDED:
            say(f"{head}: grounding {result.status}: {result.reason}")
            proven = result.status == GroundingStatus.INFEASIBLE
            run.learn(skeleton, run.parts.feedback.after_grounding(skeleton, result), proven)
            continue
        assert result.grounding is not None
        with run.clock.phase("motion_planning"):
            motion = run.parts.motion.refine(skeleton, result.grounding, run.deadline)
        if not motion.ok:
            if time.monotonic() > run.deadline:
                raise PlanningTimeout
            say(f"{head}: motion failed at step {motion.failed_step}: {motion.reason}")
            run.learn(skeleton, run.parts.feedback.after_motion(skeleton, motion), False)
            continue
        say(f"{head}: solved")
        return _finish(run, "solved", "", result.grounding, motion.trajectories)


def _no_skeleton_left(run: _Run, horizon: int) -> Plan:
    """Infeasible; a proof only if every constraint learnt on the way was one."""
    proven = run.only_proofs
    message = f"no skeleton up to horizon {horizon}"
    if not proven:
        message += " left after pruning by failures that prove nothing (sampling, motion)"
    plan = _finish(run, "infeasible", message)
    plan.infeasibility_proven = proven
    return plan


def _finish(
    run: _Run,
    status: str,
    message: str,
    grounding: Grounding | None = None,
    trajectories: tuple[object, ...] | None = None,
) -> Plan:
    stats = run.stats
    for phase, seconds in run.clock.spent.items():
        setattr(stats, f"{phase}_s", round(seconds, 6))
    stats.total_s = round(run.clock.elapsed(), 6)
    actions = []
    if grounding is not None:
        stats.makespan = len(grounding.steps)
        stats.ee_displacement_m = round(ee_displacement(grounding.steps), 6)
        stats.objective = grounding.objective
        stats.objective_optimal = grounding.optimal if grounding.objective is not None else None
        for i, step in enumerate(grounding.steps):
            action = PlanAction.of(step)
            if trajectories is not None and trajectories[i] is not None:
                action.trajectory = [list(map(float, q)) for q in trajectories[i]]
            actions.append(action)
    return Plan(
        problem="", pipeline="", status=status, message=message, actions=actions, stats=stats
    )
