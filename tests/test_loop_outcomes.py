"""The loop's outcomes, exactly: what a solve returns and says for each thing a component does.

Time runs on a fake clock: ``tamp_core.loop`` reads ``time.monotonic`` from :data:`CLOCK`,
which moves only when a component here waits, so every figure a solve reports (its phases,
set-up, total, validation, the elapsed time in its progress lines) is known to the bit. The
components are the real ones (the smt planner, the sampling grounder, the planar backend, the
block policy) with the waits added, or small ones that do one thing a component may do (refuse,
fail once, report an error, raise).
"""

from __future__ import annotations

import dataclasses
import functools
import json
import logging
import math
import os
import pickle
import signal
import time
from typing import ClassVar

import numpy
import pytest
from tamp_grounder_sampling.sampler import SamplingGrounder
from tamp_planner_smt.planner import SmtOptions, SmtPlanner
from tamp_sim_planar.backend import PlanarBackend

import tamp_core.loop
from tamp_core.constraints import Stay, StayConstraint
from tamp_core.errors import InputError
from tamp_core.feedback import BlockPolicy, block_state_action
from tamp_core.grounding import GroundingResult, GroundingStatus, ee_displacement
from tamp_core.loop import Checkpoint, solve, solve_supervised
from tamp_core.pipeline import PipelineSpec
from tamp_core.plan import Learnt, Plan, PlanAction, Stats
from tamp_core.plugins import Registry
from tamp_core.roles import Grounder, MotionResult
from tamp_core.validate import validate
from tests.conftest import core_registry, op_problem

E = 2.0**-22
"""Less than half a microsecond: a figure rounded to 6 decimals drops it, one rounded to 7
keeps it."""


class _Time:
    """Stands in for the ``time`` module in ``tamp_core.loop``: it moves only by :meth:`wait`,
    and remembers how long each wait was and where it was spent."""

    def __init__(self) -> None:
        self.now = 0.0
        self.waits: list[tuple[str, float]] = []

    def monotonic(self) -> float:
        return self.now

    def wait(self, seconds: float, where: str) -> None:
        self.now += seconds
        self.waits.append((where, seconds))

    def spent(self, *where: str) -> float:
        return sum(s for w, s in self.waits if w in where)


CLOCK = _Time()


@pytest.fixture
def clock(monkeypatch: pytest.MonkeyPatch) -> _Time:
    """The fake clock, from a whole second 100 s ahead of the real one: the components' own
    deadline checks read the real clock against the loop's deadline, which is then never
    nearer than the loop's clock says."""
    CLOCK.now = float(math.ceil(time.monotonic())) + 100
    CLOCK.waits = []
    monkeypatch.setattr(tamp_core.loop, "time", CLOCK)
    return CLOCK


class _Planner(SmtPlanner):
    """smt, taking 0.75 s to set up, 1 s per skeleton, 0.5 s to learn, 0.25 s to reject."""

    name = "timed-smt"
    learnt: ClassVar[list[object]] = []

    def __init__(self, *args: object) -> None:
        super().__init__(*args)
        CLOCK.wait(0.75 + E, "setup")

    def next_skeleton(self, deadline: float):
        CLOCK.wait(1 + E, "task_planning")
        return super().next_skeleton(deadline)

    def add_constraints(self, constraints):
        CLOCK.wait(0.5, "task_planning")
        _Planner.learnt.extend(constraints)
        super().add_constraints(constraints)

    def reject(self, skeleton):
        CLOCK.wait(0.25, "task_planning")
        super().reject(skeleton)


class _FailsFirst(SamplingGrounder):
    """smp2's sampler, taking 2 s per skeleton; it gives up on the first one at once (status
    ``failed`` at step 0, after 0.5 s of IIS)."""

    name = "fails-first"
    skeletons: ClassVar[list[object]] = []
    results: ClassVar[list[GroundingResult]] = []

    def ground(self, skeleton, check, deadline):
        CLOCK.wait(2 + E, "grounding")
        _FailsFirst.skeletons.append(skeleton)
        if len(_FailsFirst.skeletons) == 1:
            return GroundingResult(
                GroundingStatus.FAILED, failed_step=0, reason="first try", iis_s=0.5
            )
        result = super().ground(skeleton, check, deadline)
        _FailsFirst.results.append(result)
        return result


class _Planar(PlanarBackend):
    """planar, taking 2^-10 s per step checked and 4 s to refine a grounding."""

    name = "timed-planar"
    checks: ClassVar[list[int]] = []

    def check_step(self, world, step):
        CLOCK.wait(2.0**-10, "motion_planning")
        _Planar.checks.append(step.step)
        return super().check_step(world, step)

    def refine(self, skeleton, grounding, deadline):
        CLOCK.wait(4 + E, "motion_planning")
        return super().refine(skeleton, grounding, deadline)


class _Block(BlockPolicy):
    """block, taking 0.125 s to learn from a failure (time outside every phase)."""

    name = "timed-block"

    def after_grounding(self, skeleton, result):
        CLOCK.wait(0.125, "feedback")
        return super().after_grounding(skeleton, result)


def _spec(grounder: str = "fails-first", motion: str = "timed-planar", **more) -> PipelineSpec:
    return PipelineSpec.model_validate(
        {
            "task_planner": {"name": "timed-smt"},
            "grounder": {"name": grounder},
            "feedback": "timed-block",
            "motion": {"name": motion},
            **more,
        }
    )


def _registry(*_more: object) -> Registry:
    """The registry of every component here and the real ones they build on, their records
    of an earlier solve forgotten."""
    _Planner.learnt, _Planar.checks = [], []
    _FailsFirst.skeletons, _FailsFirst.results = [], []
    return _components()


@functools.cache
def _components() -> Registry:
    """One registry for the module: each component under its distribution's name, without the
    testing kit's look-up of it (seconds per registry)."""
    return core_registry(
        (SmtPlanner, "tamp-planner-smt"),
        (SamplingGrounder, "tamp-grounder-sampling"),
        (PlanarBackend, "tamp-sim-planar"),
        *((cls, "local") for cls in _LOCAL),
    )


def _timed_validate(monkeypatch: pytest.MonkeyPatch) -> None:
    """The validator, taking 0.375 s."""

    def timed(*args):
        CLOCK.wait(0.375 + E, "validation")
        return validate(*args)

    monkeypatch.setattr(tamp_core.loop, "validate", timed)


PLANNER = "task planner 'timed-smt' (local)"
GROUNDER = "grounder 'fails-first' (local)"
MOTION = "motion backend 'timed-planar' (local)"
FEEDBACK = "feedback policy 'timed-block' (local)"


def test_each_phase_is_charged_the_time_its_components_take(clock, monkeypatch) -> None:
    """OP-3, seed 0: the first skeleton fails to ground at once, five more fail in the sampler,
    the seventh is solved. Set-up is the planner's 0.75 s; task planning its 1 s per skeleton
    and 0.75 s per failure learnt from; grounding the grounder's 2 s per skeleton, less the 0.5 s
    of IIS it reports and the steps it had checked; motion planning those checks and the 4 s of
    refinement; the total every phase and the 0.125 s per failure the feedback policy took;
    validation the validator's 0.375 s, outside the total. Every figure to the microsecond."""
    _timed_validate(monkeypatch)
    problem = op_problem(3, 0)
    lines: list[str] = []
    plan = solve(problem, _spec(), _registry(), "timed", 60.0, lines.append)
    assert plan.status == "solved", plan.message
    assert (plan.problem, plan.pipeline, plan.message) == (problem.name, "timed", "")
    assert validate(problem, plan) == []
    s = plan.stats
    assert s.setup_s == round(0.75 + E, 6) == 0.75
    assert (s.skeletons, s.horizon, s.constraints_added) == (7, 6, 6)
    assert s.task_planning_s == round(7 * (1 + E) + 6 * 0.75, 6) == 11.500002
    assert s.grounding_s == round(7 * (2 + E) - 0.5, 6) == 13.500002
    assert s.iis_s == 0.5
    checks = len(_Planar.checks)
    assert s.motion_planning_s == round(4 + E + checks * 2.0**-10, 6)
    phases = 7 * (1 + E) + 6 * 0.75 + 7 * (2 + E) + 4 + E + checks * 2.0**-10
    assert s.total_s == round(phases + 6 * 0.125, 6)
    assert s.validation_s == round(0.375 + E, 6) == 0.375
    assert s.makespan == len(plan.actions) == 6
    assert s.makespan_optimal is False  # sampling failures prove nothing
    (grounded,) = [r.grounding for r in _FailsFirst.results if r.grounding is not None]
    assert s.ee_displacement_m == round(ee_displacement(grounded.steps), 6)
    assert [a.model_dump(exclude={"trajectory"}) for a in plan.actions] == [
        PlanAction.of(step).model_dump(exclude={"trajectory"}) for step in grounded.steps
    ]
    assert (s.objective, s.objective_optimal, s.objective_bound) == (None, None, None)
    assert plan.learnt == [Learnt(component=GROUNDER, constraints=6, proofs=0)]
    assert len(lines) == 7
    assert lines[0] == (
        "[    3.0s] skeleton 1 (2 actions, grounding 2.00 s): grounding failed: first try"
    )
    for i, line in enumerate(lines[1:-1], 2):
        assert f"s] skeleton {i} (" in line and "s): grounding failed: step " in line
    last = max(i for i, (where, _) in enumerate(clock.waits) if where == "grounding")
    checked_7 = clock.waits.index(("motion_planning", 4 + E)) - last - 1
    grounding_7 = 2 + E + checked_7 * 2.0**-10
    elapsed_7 = s.total_s - 4 - E - len(plan.actions) * 2.0**-10  # refine checks each step
    assert lines[-1] == (
        f"[{elapsed_7:7.1f}s] skeleton 7 (6 actions, grounding {grounding_7:.2f} s): solved "
        "(validated in 0.38 s)"
    )


def test_a_checkpoint_precedes_each_call_into_a_component(clock) -> None:
    """The same solve: a checkpoint before each call the loop makes (none for the steps the
    grounder checks: that call is the grounder's), naming the component and its method, the
    running phase, when (on the loop's clock) and the statistics so far, the running phase's
    time included."""
    checkpoints: list[Checkpoint] = []
    start = clock.now + 0.75 + E  # the loop starts after the planner's set-up
    plan = solve(
        op_problem(3, 0), _spec(), _registry(), "timed", 60.0, checkpoint=checkpoints.append
    )
    assert plan.status == "solved", plan.message
    failed = [
        (f"{PLANNER} in next_skeleton()", "task_planning"),
        (f"{PLANNER} in horizon()", "task_planning"),
        (f"{GROUNDER} in ground()", "grounding"),
        (f"{FEEDBACK} in after_grounding()", None),
        (f"{PLANNER} in add_constraints()", "task_planning"),
        (f"{PLANNER} in reject()", "task_planning"),
    ]
    solved = [*failed[:3], (f"{MOTION} in refine()", "motion_planning")]
    assert [(c.component, c.phase) for c in checkpoints] == failed * 6 + solved
    assert {c.loop_started for c in checkpoints} == {start}
    first, horizon, ground, feedback, _, _, second, horizon_2 = checkpoints[:8]
    assert (first.at, first.stats) == (start, Stats(setup_s=0.75))
    assert horizon.at == start + 1 + E
    assert horizon.stats == Stats(
        setup_s=0.75, task_planning_s=1.0
    )  # 1 + E, rounded: the running phase
    assert ground.stats == Stats(setup_s=0.75, task_planning_s=1.0, skeletons=1, horizon=2)
    assert feedback.at == start + 3 + 2 * E
    assert feedback.stats == Stats(
        setup_s=0.75, task_planning_s=1.0, grounding_s=1.5, iis_s=0.5, skeletons=1, horizon=2
    )
    assert second.stats.task_planning_s == round(1 + E + 0.75, 6) == 1.75
    assert horizon_2.stats.task_planning_s == round(2 + 2 * E + 0.75, 6) == 2.75


class _Misplacing(SamplingGrounder):
    """smp2's sampler, recording each grasp's object 1e-5 m off where it stands at the steps
    in ``steps``: within what the contracts and the planar backend allow (1e-5 m), beyond the
    validator's 1e-6 m."""

    name = "misplacing"
    steps: ClassVar[tuple[int, ...]] = ()
    grounding: ClassVar[list[object]] = []

    def ground(self, skeleton, check, deadline):
        result = super().ground(skeleton, check, deadline)
        if result.grounding is None:
            return result
        steps = list(result.grounding.steps)
        for i in _Misplacing.steps:
            x, y, theta = steps[i].object_pose
            steps[i] = dataclasses.replace(steps[i], object_pose=(x + 1e-5, y, theta))
        grounding = dataclasses.replace(result.grounding, steps=tuple(steps))
        _Misplacing.grounding[:] = [grounding]
        return dataclasses.replace(result, grounding=grounding)


@pytest.mark.parametrize(("steps", "more"), [((0,), ""), ((0, 2), " (and 1 more)")])
def test_a_plan_the_validator_rejects_is_the_grounders_error(
    clock, monkeypatch, steps, more
) -> None:
    """The message names the grounder, the backend that accepted the plan and the validator's
    first violation, and how many more there are; the plan keeps no actions, and the
    validation's time."""
    _timed_validate(monkeypatch)
    monkeypatch.setattr(_Misplacing, "steps", steps)
    problem = op_problem(3, 0)
    lines: list[str] = []
    spec = _spec("misplacing", "planar")
    plan = solve(problem, spec, _registry(_Misplacing, PlanarBackend), "m", 60.0, lines.append)
    (grounding,) = _Misplacing.grounding
    actions = [PlanAction.of(step) for step in grounding.steps]
    stats = Stats(makespan=6, ee_displacement_m=round(ee_displacement(grounding.steps), 6))
    claimed = Plan(
        problem=problem.name, pipeline="m", status="solved", actions=actions, stats=stats
    )
    violations = validate(problem, claimed)
    assert len(violations) == len(steps)
    assert plan.status == "error" and plan.actions == []
    assert plan.message == (
        "grounder 'misplacing' (local) grounded a plan that motion backend 'planar' "
        f"(tamp-sim-planar) accepted but the validator rejects: {violations[0]}{more}"
    )
    assert plan.stats.validation_s == 0.375
    assert plan.stats.total_s == round(clock.spent("task_planning", "feedback"), 6)  # no 0.375
    assert plan.stats.makespan is None
    assert lines[-1].endswith(": rejected by the validator in 0.38 s")


class _Trajectories(PlanarBackend):
    """planar, giving a trajectory (a numpy array) for every step but the second."""

    name = "trajectories"

    def refine(self, skeleton, grounding, deadline):
        result = super().refine(skeleton, grounding, deadline)
        paths = tuple(
            None if i == 1 else numpy.array([[i, 0.5], [i, 1.5]]) for i in range(len(skeleton))
        )
        return dataclasses.replace(result, trajectories=paths)


def test_a_solved_plan_keeps_the_backends_trajectories_as_lists_of_floats(clock) -> None:
    plan = solve(
        op_problem(3, 0),
        _spec("sampling", "trajectories"),
        _registry(_Trajectories, SamplingGrounder),
    )
    assert plan.status == "solved", plan.message
    paths = [a.trajectory for a in plan.actions]
    assert paths[1] is None
    assert paths[:1] + paths[2:] == [
        [[float(i), 0.5], [float(i), 1.5]] for i in range(len(paths)) if i != 1
    ]
    assert all(type(v) is float for path in paths if path for q in path for v in q)


class _Refuser(Grounder):
    """Calls every skeleton infeasible."""

    name = "refuser"

    def ground(self, skeleton, check, deadline):
        return GroundingResult(GroundingStatus.INFEASIBLE, reason="refused")


class _ProvingRefuser(_Refuser):
    name = "proving-refuser"
    proves_infeasibility = True


class _Incomplete(SmtPlanner):
    """smt, not declaring its search complete."""

    name = "incomplete"
    complete = False


def _refused(grounder: str, planner: str = "smt", feedback: str = "block", horizon: int = 6):
    """OP-3 with a grounder that refuses every skeleton, up to ``horizon``."""
    spec = PipelineSpec.model_validate(
        {
            "task_planner": {"name": planner, "options": {"max_horizon": horizon}},
            "grounder": {"name": grounder},
            "feedback": feedback,
            "motion": {"name": "planar"},
        }
    )
    registry = _registry()
    return solve(op_problem(3, 0), spec, registry, timeout_s=60.0)


@pytest.mark.parametrize(
    ("grounder", "planner", "message", "proven"),
    [
        ("proving-refuser", "smt", "no skeleton up to horizon 6", True),
        (
            "refuser",
            "smt",
            "no skeleton up to horizon 6 left after pruning by failures that prove nothing "
            "(sampling, motion)",
            False,
        ),
        (
            "proving-refuser",
            "incomplete",
            "no skeleton up to horizon 6 from task planner 'incomplete' (local), which does not "
            "declare its search complete",
            False,
        ),
    ],
)
def test_running_out_of_skeletons_says_whether_it_is_a_proof(
    grounder, planner, message, proven
) -> None:
    plan = _refused(grounder, planner)
    assert (plan.status, plan.message, plan.infeasibility_proven) == ("infeasible", message, proven)
    assert plan.stats.horizon == 6
    assert plan.stats.makespan is None and plan.stats.makespan_optimal is None


class _ProvesFirst(SamplingGrounder):
    """smp2's sampler, declaring that it proves: a skeleton it cannot ground it calls
    infeasible (a proof, here falsely), and so nothing is learnt from it."""

    name = "proves-first"
    proves_infeasibility = True

    def ground(self, skeleton, check, deadline):
        result = super().ground(skeleton, check, deadline)
        if result.status == GroundingStatus.FAILED:
            return GroundingResult(GroundingStatus.INFEASIBLE, reason="proven")
        return result


@pytest.mark.parametrize(("planner", "optimal"), [("smt", True), ("incomplete", False)])
def test_a_makespan_is_optimal_after_proofs_only_from_a_complete_planner(planner, optimal) -> None:
    """OP-3: eleven skeletons called infeasible, the twelfth solved. The makespan is the shortest
    only if every skeleton removed was proven ungroundable and the planner declares its search
    complete."""
    spec = _spec("proves-first", "planar", task_planner={"name": planner}, feedback="block")
    plan = solve(op_problem(3, 0), spec, _registry())
    assert plan.status == "solved", plan.message
    assert plan.stats.skeletons == 12 and plan.stats.constraints_added == 0
    row = Learnt(component="grounder 'proves-first' (local)", constraints=0, proofs=0)
    assert plan.learnt == [row]
    assert plan.stats.makespan_optimal is optimal


class _Stays(SmtPlanner):
    """smt, declaring that it enforces stay constraints; it records what it is given (and
    enforces a stay constraint's per-step form)."""

    name = "stays"
    stays = True
    given: ClassVar[list[object]] = []

    def add_constraints(self, constraints):
        type(self).given.extend(constraints)
        super().add_constraints(
            [c.instead if isinstance(c, StayConstraint) else c for c in constraints]
        )


class _NoStays(_Stays):
    name = "no-stays"
    stays = False
    given: ClassVar[list[object]] = []


class _StayPolicy(BlockPolicy):
    """Learns, from any failure, a stay constraint (a proof) and a block (none)."""

    name = "stay-block"

    def after_grounding(self, skeleton, result):
        block = block_state_action(self.task, skeleton.steps[0], horizon=len(skeleton))
        during = sorted(self.task.atoms)[0]
        stay = StayConstraint((Stay(during, frozenset()),), instead=block, proof=True)
        return [stay, block]


@pytest.mark.parametrize(
    ("grounder", "planner", "proofs"),
    [("proving-refuser", "stays", 1), ("proving-refuser", "no-stays", 0), ("refuser", "stays", 0)],
)
def test_what_is_learnt_reaches_the_planner_and_is_counted(grounder, planner, proofs) -> None:
    """A planner that declares stays gets the stay constraints; one that does not, each one's
    per-step form (no proof). Each failure teaches two constraints, one of them a proof (the
    stay constraint), which counts as one only from a grounder that declares it proves."""
    _Stays.given, _NoStays.given = [], []
    plan = _refused(grounder, planner, "stay-block", horizon=4)
    given = (_Stays if planner == "stays" else _NoStays).given
    skeletons = plan.stats.skeletons
    assert skeletons > 1 and plan.stats.constraints_added == len(given) == 2 * skeletons
    stays = [c for c in given if isinstance(c, StayConstraint)]
    assert len(stays) == (skeletons if planner == "stays" else 0)
    row = Learnt(
        component=f"grounder {grounder!r} (local)",
        constraints=2 * skeletons,
        proofs=proofs * skeletons,
    )
    assert plan.learnt == [row]
    assert "prove nothing" in plan.message and plan.infeasibility_proven is False


class _Raiser(Grounder):
    name = "raiser"
    seen: ClassVar[list[object]] = []

    def ground(self, skeleton, check, deadline):
        _Raiser.seen[:] = [skeleton]
        raise ValueError("bad pose")


class _Erring(Grounder):
    name = "erring"

    def ground(self, skeleton, check, deadline):
        return GroundingResult(GroundingStatus.ERROR, reason="licence expired")


class _OutOfTime(Grounder):
    name = "out-of-time"

    def ground(self, skeleton, check, deadline):
        return GroundingResult(GroundingStatus.TIMEOUT, reason="the solver's limit")


def _failing(grounder: str, fallback: str | None = None, lines: list[str] | None = None):
    """OP-3 with the timed planner and the planar backend."""
    more = {"fallback_grounder": {"name": fallback}} if fallback else {}
    spec = _spec(grounder, "planar", **more)
    registry = _registry(_Raiser, _Erring, _OutOfTime, _Refuser, PlanarBackend, SamplingGrounder)
    say = lines.append if lines is not None else None
    return solve(op_problem(3, 0), spec, registry, "f", 60.0, say)


def test_a_component_that_raises_is_an_error_naming_it_and_the_skeleton(clock) -> None:
    lines: list[str] = []
    plan = _failing("raiser", lines=lines)
    failure = "grounder 'raiser' (local) raised ValueError in ground(): bad pose"
    assert (plan.status, plan.message) == ("error", failure)
    assert plan.traceback is not None and plan.traceback.rstrip().endswith("ValueError: bad pose")
    assert (plan.problem, plan.pipeline) == ("op-3-seed0", "f")
    assert plan.stats.skeletons == 1 and plan.actions == []
    assert plan.stats.total_s == 1.0  # the planner's 1 s (and 2^-22) for the skeleton
    names = ", ".join(_Raiser.seen[0].names)
    assert lines == [f"[    1.0s] error on skeleton 1: {names}\n  {failure}"]


@pytest.mark.parametrize(
    ("grounder", "fallback", "status", "message"),
    [
        ("erring", None, "error", "grounder 'erring' (local) reported an error: licence expired"),
        (
            "refuser",
            "erring",
            "error",
            "grounder 'erring' (local) reported an error: licence expired",
        ),
        ("out-of-time", None, "timeout", "the overall timeout was reached"),
        ("refuser", "out-of-time", "timeout", "the overall timeout was reached"),
    ],
)
def test_a_grounders_error_or_timeout_ends_the_solve(
    clock, grounder, fallback, status, message
) -> None:
    """An ``error`` names the grounder that reported it (the fallback, when the grounder's
    ``infeasible`` sent the skeleton there); a ``timeout`` is the solve's."""
    plan = _failing(grounder, fallback)
    assert (plan.status, plan.message, plan.stats.skeletons) == (status, message, 1)
    assert plan.traceback is None


def test_a_fallback_grounder_grounds_what_the_grounder_calls_infeasible(clock) -> None:
    """The first skeleton fails in the fallback at once: that is learnt as the fallback's."""
    plan = _failing("refuser", "fails-first")
    assert plan.status == "solved", plan.message
    assert [row.component for row in plan.learnt] == [GROUNDER]
    assert plan.stats.iis_s == 0.5  # the fallback's, within grounding


class _BreaksLater(_Planner):
    """The timed smt, raising when asked for its second skeleton."""

    name = "breaks-later"

    def next_skeleton(self, deadline: float):
        if _FailsFirst.skeletons:
            raise RuntimeError("z3 gone")
        return super().next_skeleton(deadline)


def test_a_failure_between_skeletons_names_none(clock) -> None:
    lines: list[str] = []
    spec = _spec(task_planner={"name": "breaks-later"})
    plan = solve(op_problem(3, 0), spec, _registry(_BreaksLater), "b", 60.0, lines.append)
    failure = "task planner 'breaks-later' (local) raised RuntimeError in next_skeleton(): z3 gone"
    assert (plan.status, plan.message) == ("error", failure)
    assert lines[-1] == f"[    3.9s] error\n  {failure}"


class _Jumpy(PlanarBackend):
    """planar, whose trajectories are numbers, not joint vectors: the loop's own error."""

    name = "jumpy"

    def refine(self, skeleton, grounding, deadline):
        return MotionResult(True, trajectories=(5,) * len(skeleton))


def test_the_loops_own_crash_is_an_error_with_its_traceback(clock) -> None:
    spec = _spec("sampling", "jumpy")
    plan = solve(op_problem(3, 0), spec, _registry(_Jumpy, SamplingGrounder), "j", 60.0)
    assert plan.status == "error"
    assert plan.message.startswith("AssertionError: a trajectory is joint vectors, not 5")
    assert "AssertionError" in plan.traceback
    assert (plan.problem, plan.pipeline) == ("op-3-seed0", "j")


class _StuckOnce(PlanarBackend):
    """planar, failing its first refinement at step 1 (after ``wait`` s; None: exactly at the
    deadline)."""

    name = "stuck-once"
    wait: ClassVar[float | None] = 0.0
    calls: ClassVar[list[int]] = []

    def refine(self, skeleton, grounding, deadline):
        _StuckOnce.calls.append(len(skeleton))
        if len(_StuckOnce.calls) == 1:
            wait = _StuckOnce.wait
            CLOCK.wait(deadline - CLOCK.now if wait is None else wait, "motion_planning")
            assert wait is not None or CLOCK.now == deadline
            return MotionResult(False, failed_step=1, reason="arm stuck", objects=("b1",))
        return super().refine(skeleton, grounding, deadline)


def test_a_motion_failure_is_learnt_from_and_the_loop_goes_on(clock, monkeypatch) -> None:
    monkeypatch.setattr(_StuckOnce, "calls", [])
    lines: list[str] = []
    spec = _spec("sampling", "stuck-once")
    plan = solve(
        op_problem(3, 0), spec, _registry(_StuckOnce, SamplingGrounder), "s", 60.0, lines.append
    )
    assert plan.status == "solved", plan.message
    motion = "motion backend 'stuck-once' (local)"
    assert Learnt(component=motion, constraints=1, proofs=0) in plan.learnt
    stuck = [line for line in lines if "motion failed" in line]
    assert len(stuck) == 1 and stuck[0].endswith(": motion failed at step 1: arm stuck")


def test_a_motion_failure_past_the_deadline_is_a_timeout(clock, monkeypatch) -> None:
    """The backend's first refinement ends 1 s past the deadline."""
    monkeypatch.setattr(_StuckOnce, "calls", [])
    monkeypatch.setattr(_StuckOnce, "wait", 60.0)
    spec = _spec("sampling", "stuck-once")
    plan = solve(op_problem(3, 0), spec, _registry(_StuckOnce, SamplingGrounder), "s", 30.0)
    assert (plan.status, plan.message) == ("timeout", "the overall timeout was reached")
    assert plan.learnt == [] or all(
        r.component != "motion backend 'stuck-once' (local)" for r in plan.learnt
    )


@pytest.mark.parametrize(("timeout_s", "skeletons"), [(0.75, 0), (0.75 + E, 1)])
def test_the_timeout_counts_from_the_start_of_set_up(clock, timeout_s, skeletons) -> None:
    """The planner takes 0.75 s (and 2^-22) to set up: a timeout of 0.75 s has passed when the
    loop starts, one of exactly that long has not (the loop is late only past its deadline),
    and the loop then stops at the first check after its skeleton."""
    plan = solve(op_problem(3, 0), _spec("refuser"), _registry(_Refuser), "t", timeout_s)
    assert (plan.status, plan.message) == ("timeout", "the overall timeout was reached")
    assert (plan.stats.setup_s, plan.stats.skeletons) == (0.75, skeletons)


def test_the_pipelines_timeout_applies_unless_one_is_given(clock) -> None:
    planner = {"name": "timed-smt", "options": {"max_horizon": 4}}
    spec = _spec("refuser", timeout_s=0.5, task_planner=planner)
    plan = solve(op_problem(3, 0), spec, _registry(_Refuser), "t")
    assert (plan.status, plan.stats.skeletons) == ("timeout", 0)
    plan = solve(op_problem(3, 0), spec, _registry(_Refuser), "t", 60.0)
    assert plan.status == "infeasible"


@pytest.mark.parametrize(("timeout_s", "skeletons"), [(10.5, 0), (11.0, 1)])
def test_set_up_counts_from_started(clock, timeout_s, skeletons) -> None:
    """A caller's own set-up (10 s before the call) is charged to set-up, and to the timeout:
    10.75 s of set-up leave none of 10.5 s, and 0.25 s of 11 s (one skeleton)."""
    started = clock.now - 10
    spec, registry = _spec("refuser"), _registry(_Refuser)
    plan = solve(op_problem(3, 0), spec, registry, "t", timeout_s, started=started)
    assert (plan.status, plan.stats.setup_s, plan.stats.skeletons) == ("timeout", 10.75, skeletons)


class _Unlicensed(_Refuser):
    name = "unlicensed"

    def __init__(self, *args: object) -> None:
        raise RuntimeError("no licence")


def test_a_component_that_cannot_be_built_is_an_error_of_the_set_up(clock) -> None:
    """After the planner's 0.75 s of set-up the grounder's constructor raises."""
    lines: list[str] = []
    spec = _spec("unlicensed")
    plan = solve(op_problem(3, 0), spec, _registry(_Unlicensed), "u", 60.0, lines.append)
    message = "grounder 'unlicensed' (local) raised RuntimeError in __init__(): no licence"
    assert (plan.status, plan.message, plan.problem, plan.pipeline) == (
        "error",
        message,
        "op-3-seed0",
        "u",
    )
    assert plan.stats == Stats(setup_s=0.75)
    assert plan.traceback.rstrip().endswith("RuntimeError: no licence")
    assert lines == [f"error: {message}"]


def test_a_solve_takes_a_built_in_pipeline_by_name_with_the_installed_plugins() -> None:
    plan = solve(op_problem(3, 0), "smp2")
    assert (plan.status, plan.pipeline) == ("solved", "smp2")
    assert solve(op_problem(3, 0)).pipeline == "smp2"  # the default
    assert solve(op_problem(3, 0), "smp2", label="mine").pipeline == "mine"


STOPPED_AT = Checkpoint(
    Stats(setup_s=0.5, task_planning_s=1.0, grounding_s=2.0, skeletons=1, horizon=2),
    loop_started=100.0,
    at=103.0,
    component="grounder 'sleepy' (local) in ground()",
    phase="grounding",
)


def test_a_stopped_solve_charges_the_time_since_its_last_checkpoint_to_that_phase(clock) -> None:
    """Killed 7.5 s (and 2^-22) after the grounder was called, 10.5 s into the loop."""
    clock.now = 110.5 + E
    plan = tamp_core.loop._stopped(STOPPED_AT, 99.5, 1.25)
    assert plan.status == "timeout" and plan.actions == []
    assert plan.message == (
        "the overall timeout was reached: grounder 'sleepy' (local) in ground() had not "
        "returned 1.25 s after the deadline, and the solve was stopped"
    )
    assert plan.stats == Stats(
        setup_s=0.5,
        task_planning_s=1.0,
        grounding_s=9.5,
        skeletons=1,
        horizon=2,
        total_s=10.5,
    )
    assert STOPPED_AT.stats.grounding_s == 2.0  # the checkpoint's own stays as it was
    between = Checkpoint(STOPPED_AT.stats, 100.0, 103.0, "feedback policy 'block' (local)", None)
    plan = tamp_core.loop._stopped(between, 99.5, 3.0)
    assert plan.stats == STOPPED_AT.stats.model_copy(update={"total_s": 10.5})
    assert "block' (local) had not returned 3 s after" in plan.message


def test_a_solve_stopped_before_its_loop_began_blames_the_set_up(clock) -> None:
    clock.now = 12.25 + E
    plan = tamp_core.loop._stopped(None, 10.0, 0.5)
    assert plan.stats == Stats(setup_s=2.25)
    assert plan.message == (
        "the overall timeout was reached: the set-up (loading the problem and the components) "
        "had not returned 0.5 s after the deadline, and the solve was stopped"
    )


def test_a_component_log_record_is_handed_over_whole_and_only_once(caplog) -> None:
    """In a supervised solve's child, each record of a logger under ``tamp`` goes to the
    parent as it is, its message formatted (the arguments may not pickle) and its exception
    as text, and to no handler of the child's."""
    logger = logging.getLogger("tamp")
    saved = logger.handlers[:], logger.propagate
    sent: list[logging.LogRecord] = []
    try:
        tamp_core.loop._forward_logs(sent.append)
        try:
            raise KeyError("x")
        except KeyError:
            logging.getLogger("tamp.grounder.opt").warning(
                "%d programs of %s", 3, lambda: 0, exc_info=True
            )
        logging.getLogger("elsewhere").warning("not a component's")
    finally:
        logger.handlers, logger.propagate = saved
    (record,) = sent
    assert record.name == "tamp.grounder.opt"
    assert record.msg.startswith("3 programs of <function ") and record.args is None
    assert record.exc_info is None
    assert record.exc_text.startswith("Traceback") and record.exc_text.endswith("KeyError: 'x'")
    assert pickle.loads(pickle.dumps(record)).getMessage() == record.msg
    assert [r.name for r in caplog.records] == ["elsewhere"]


class _Logging(SamplingGrounder):
    """smp2's sampler, logging a line per skeleton under ``tamp.grounder.logging``."""

    name = "logging"

    def ground(self, skeleton, check, deadline):
        logging.getLogger("tamp.grounder.logging").info("grounding %d actions", len(skeleton))
        return super().ground(skeleton, check, deadline)


class _Records(logging.Handler):
    def __init__(self) -> None:
        super().__init__()
        self.records: list[logging.LogRecord] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.records.append(record)


def test_a_supervised_solve_hands_over_progress_and_component_logs() -> None:
    """Each record reaches the parent's handlers of the logger it was logged under (here one
    on ``tamp`` that keeps them to itself, as ``tamp solve -vv``'s does)."""
    logger, handler = logging.getLogger("tamp"), _Records()
    saved = logger.level, logger.propagate
    logger.addHandler(handler)
    logger.setLevel(logging.DEBUG)
    logger.propagate = False
    lines: list[str] = []
    spec = _spec("logging", "planar", task_planner={"name": "smt"}, feedback="block")
    try:
        plan = solve_supervised(op_problem(3, 0), spec, _registry(), "l", 60.0, lines.append)
    finally:
        logger.removeHandler(handler)
        logger.level, logger.propagate = saved
    assert (plan.status, plan.problem, plan.pipeline) == ("solved", "op-3-seed0", "l")
    logged = [r.getMessage() for r in handler.records if r.name == "tamp.grounder.logging"]
    assert logged[0] == "grounding 2 actions" and len(logged) == plan.stats.skeletons
    assert len(lines) == plan.stats.skeletons and lines[-1].endswith("s)")


class _Suicidal(_Refuser):
    name = "suicidal"

    def ground(self, skeleton, check, deadline):
        os.kill(os.getpid(), signal.SIGKILL)


def test_a_supervised_solve_whose_process_dies_is_an_error(clock) -> None:
    """The solve's process killed by SIGKILL: the plan says so, with the time since the
    start (1.5 s before the call, and 2^-22) as set-up."""
    spec = _spec("suicidal", "planar", task_planner={"name": "smt"}, feedback="block")
    started = clock.now - 1.5 - E
    plan = solve_supervised(op_problem(3, 0), spec, _registry(), "k", 60.0, started=started)
    assert (plan.status, plan.problem, plan.pipeline) == ("error", "op-3-seed0", "k")
    assert "SIGKILL" in plan.message
    assert plan.stats == Stats(setup_s=1.5)


def test_a_supervised_solve_defaults_to_smp2_with_the_installed_plugins() -> None:
    plan = solve_supervised(op_problem(3, 0))
    assert (plan.status, plan.pipeline) == ("solved", "smp2")


@pytest.mark.parametrize("run", [solve, solve_supervised])
def test_bad_options_of_a_pipeline_given_as_a_spec_name_the_pipeline(run) -> None:
    spec = _spec("sampling", "planar", task_planner={"name": "smt"}, feedback="block")
    spec = PipelineSpec.model_validate(
        {**spec.model_dump(), "grounder": {"name": "sampling", "options": {"mode": 1}}}
    )
    with pytest.raises(InputError) as raised:
        run(op_problem(3, 0), spec, _registry())
    assert str(raised.value).startswith("pipeline: grounder.options.mode: ")


def test_a_supervised_solve_reads_a_pipeline_file_against_the_registry_given(tmp_path) -> None:
    """A pipeline file that names a component of the registry given (not installed): its
    label is the file's stem."""
    path = tmp_path / "mine.yaml"
    path.write_text(
        json.dumps(
            {
                "task_planner": {"name": "smt", "options": {"max_horizon": 2}},
                "grounder": {"name": "refuser"},
                "feedback": "block",
                "motion": {"name": "planar"},
            }
        )
    )
    plan = solve_supervised(op_problem(3, 0), path, _registry(), timeout_s=60.0)
    assert (plan.status, plan.pipeline) == ("infeasible", "mine")


class _Slow(_Refuser):
    """Refuses each skeleton after half a second, looking at no deadline."""

    name = "slow"

    def ground(self, skeleton, check, deadline):
        time.sleep(0.5)
        return super().ground(skeleton, check, deadline)


def test_a_supervised_solve_is_stopped_at_the_timeout_given_not_the_pipelines() -> None:
    """The pipeline's timeout, 0.25 s, would stop the slow grounder; the 60 s given do not."""
    spec = _spec("slow", "planar", task_planner={"name": "smt", "options": {"max_horizon": 2}})
    spec = spec.model_copy(update={"feedback": "block", "timeout_s": 0.25})
    plan = solve_supervised(op_problem(3, 0), spec, _registry(), "s", 60.0, grace_s=0.1)
    assert (plan.status, plan.stats.skeletons) == ("infeasible", 1)
    plan = solve_supervised(op_problem(3, 0), spec, _registry(), "s", grace_s=0.1)
    assert plan.status == "timeout"


def test_a_supervised_solve_counts_set_up_from_started() -> None:
    """Started 10 s before the call: at least that much set-up, in the solve's process."""
    spec = _spec("refuser", "planar", task_planner={"name": "smt", "options": {"max_horizon": 2}})
    spec = spec.model_copy(update={"feedback": "block"})
    plan = solve_supervised(op_problem(3, 0), spec, _registry(), started=time.monotonic() - 10)
    assert plan.status == "infeasible" and plan.stats.setup_s >= 10


def test_bad_options_found_in_the_solves_process_name_the_pipeline_file(tmp_path) -> None:
    """smt refuses a min_horizon above its max_horizon when it is built (in the child)."""
    path = tmp_path / "mine.yaml"
    planner = {"name": "smt", "options": {"min_horizon": 5, "max_horizon": 2}}
    doc = {"task_planner": planner, "grounder": {"name": "refuser"}, "feedback": "block"}
    path.write_text(json.dumps({**doc, "motion": {"name": "planar"}}))
    with pytest.raises(InputError) as raised:
        solve_supervised(op_problem(3, 0), path, _registry(), timeout_s=60.0)
    assert str(raised.value) == (
        f"{path}: task_planner.options.min_horizon: 5 is above max_horizon (2)"
    )


class _SleepsInInit(_Refuser):
    """A grounder whose constructor never returns."""

    name = "sleeps-in-init"

    def __init__(self, *args: object) -> None:
        time.sleep(3600)


def test_a_supervised_solve_stopped_in_its_set_up_blames_the_set_up() -> None:
    spec = _spec("sleeps-in-init", "planar", task_planner={"name": "smt"}, feedback="block")
    plan = solve_supervised(op_problem(3, 0), spec, _registry(), "z", 0.5, grace_s=0.25)
    assert (plan.status, plan.problem, plan.pipeline) == ("timeout", "op-3-seed0", "z")
    assert plan.message == (
        "the overall timeout was reached: the set-up (loading the problem and the components) "
        "had not returned 0.25 s after the deadline, and the solve was stopped"
    )
    assert plan.stats.setup_s >= 0.75 and plan.stats.skeletons == 0


class _Costed(SamplingGrounder):
    """smp2's sampler, its grounding given an objective of 2.5 (``optimal``, ``bound``: the
    class's)."""

    name = "costed"
    optimal: ClassVar[bool] = False
    bound: ClassVar[float | None] = None

    def ground(self, skeleton, check, deadline):
        result = super().ground(skeleton, check, deadline)
        if result.grounding is None:
            return result
        grounding = dataclasses.replace(
            result.grounding, objective=2.5, optimal=self.optimal, bound=self.bound
        )
        return dataclasses.replace(result, grounding=grounding)


@pytest.mark.parametrize(
    ("optimal", "bound", "claimed"),
    [
        (True, None, (True, 2.5)),
        (True, 1.25, (True, 2.5)),
        (False, 1.25, (False, 1.25)),
        (False, None, (False, None)),
    ],
)
def test_a_plans_objective_bound_is_the_objective_once_optimal(
    monkeypatch, optimal, bound, claimed
) -> None:
    """``objective_bound``: the objective itself when it is proven optimal, else the
    grounder's bound, if any."""
    monkeypatch.setattr(_Costed, "optimal", optimal)
    monkeypatch.setattr(_Costed, "bound", bound)
    spec = _spec("costed", "planar", task_planner={"name": "smt"}, feedback="block")
    plan = solve(op_problem(3, 0), spec, _registry(), "c", 60.0)
    assert plan.status == "solved", plan.message
    s = plan.stats
    assert (s.objective, (s.objective_optimal, s.objective_bound)) == (2.5, claimed)


class _BadCheck(PlanarBackend):
    """planar, raising when the grounder asks it to check a step."""

    name = "bad-check"

    def check_step(self, world, step):
        raise ValueError("no world")


def test_a_backend_that_raises_checking_a_step_for_the_grounder_is_named() -> None:
    spec = _spec("sampling", "bad-check", task_planner={"name": "smt"}, feedback="block")
    plan = solve(op_problem(3, 0), spec, _registry(), "b", 60.0)
    assert (plan.status, plan.message) == (
        "error",
        "motion backend 'bad-check' (local) raised ValueError in check_step(): no world",
    )


class _NoList(BlockPolicy):
    """Learns None from a failure: no list of constraints."""

    name = "no-list"

    def after_grounding(self, skeleton, result):
        return None


def test_a_feedback_policy_that_breaks_its_contract_is_named() -> None:
    spec = _spec(feedback="no-list")
    plan = solve(op_problem(3, 0), spec, _registry(), "n", 60.0)
    assert (plan.status, plan.message) == (
        "error",
        "feedback policy 'no-list' (local) after_grounding() returned None, expected a list of "
        "Constraint",
    )


class _WrongFailure(PlanarBackend):
    """planar, answering a step check with a string: no StepFailure."""

    name = "wrong-failure"

    def check_step(self, world, step):
        return "blocked"


def test_a_backend_whose_step_check_breaks_its_contract_is_named() -> None:
    spec = _spec("sampling", "wrong-failure", task_planner={"name": "smt"}, feedback="block")
    plan = solve(op_problem(3, 0), spec, _registry(), "w", 60.0)
    assert plan.status == "error"
    assert plan.message.startswith("motion backend 'wrong-failure' (local) check_step() returned")


class _FailsThenProves(_ProvingRefuser):
    """Declares it proves; fails the first skeleton at step 0 (no proof), then calls every
    skeleton infeasible (a proof, and nothing learnt)."""

    name = "fails-then-proves"
    calls: ClassVar[list[int]] = []

    def ground(self, skeleton, check, deadline):
        _FailsThenProves.calls.append(len(skeleton))
        if len(_FailsThenProves.calls) == 1:
            return GroundingResult(GroundingStatus.FAILED, failed_step=0, reason="no sample")
        return super().ground(skeleton, check, deadline)


def test_one_failure_that_proves_nothing_leaves_the_end_of_skeletons_unproven() -> None:
    _FailsThenProves.calls = []
    plan = _refused("fails-then-proves", horizon=4)
    assert len(_FailsThenProves.calls) > 1
    assert (plan.status, plan.infeasibility_proven) == ("infeasible", False)
    assert plan.message.endswith(
        " left after pruning by failures that prove nothing (sampling, motion)"
    )


class _BadSkeleton(_Planner):
    """The timed smt, proposing an action's name instead of a skeleton."""

    name = "bad-skeleton"

    def next_skeleton(self, deadline: float):
        return "pick(target)"


def test_a_planner_whose_skeleton_breaks_its_contract_is_named(clock) -> None:
    spec = _spec(task_planner={"name": "bad-skeleton"})
    plan = solve(op_problem(3, 0), spec, _registry(), "s", 60.0)
    assert plan.status == "error"
    assert plan.message.startswith("task planner 'bad-skeleton' (local) next_skeleton() returned")


class _NoFailedStep(PlanarBackend):
    """planar, failing a refinement without saying at which step."""

    name = "no-failed-step"

    def refine(self, skeleton, grounding, deadline):
        return MotionResult(False, reason="lost")


def test_a_backend_whose_refinement_breaks_its_contract_is_named(clock) -> None:
    spec = _spec("sampling", "no-failed-step")
    plan = solve(op_problem(3, 0), spec, _registry(), "m", 60.0)
    assert (plan.status, plan.message) == (
        "error",
        "motion backend 'no-failed-step' (local) refine() returned a failure without "
        "failed_step: the feedback policy cannot learn from it; set failed_step to the step "
        "whose motion failed",
    )


class _NoResult(Grounder):
    """Returns nothing from ``ground``."""

    name = "no-result"

    def ground(self, skeleton, check, deadline):
        return None


@pytest.mark.parametrize(("grounder", "fallback"), [("no-result", None), ("refuser", "no-result")])
def test_a_grounder_whose_result_breaks_its_contract_is_named(clock, grounder, fallback) -> None:
    """The grounder, or the fallback the grounder's ``infeasible`` sent the skeleton to."""
    plan = _failing(grounder, fallback)
    assert plan.status == "error"
    assert plan.message.startswith("grounder 'no-result' (local) ground() returned None")


class _SeesDeadline(PlanarBackend):
    """planar, remembering the deadline each refinement is given."""

    name = "sees-deadline"
    deadlines: ClassVar[list[float]] = []

    def refine(self, skeleton, grounding, deadline):
        _SeesDeadline.deadlines.append(deadline)
        return super().refine(skeleton, grounding, deadline)


def test_a_refinement_is_given_the_solves_deadline(clock, monkeypatch) -> None:
    monkeypatch.setattr(_SeesDeadline, "deadlines", [])
    started = clock.now
    plan = solve(op_problem(3, 0), _spec("sampling", "sees-deadline"), _registry(), "d", 60.0)
    assert plan.status == "solved", plan.message
    assert _SeesDeadline.deadlines == [started + 60.0]


def test_a_motion_failure_at_the_deadline_is_learnt_from(clock, monkeypatch) -> None:
    """The loop is late only past its deadline: a failure exactly at it is learnt from (and
    the next skeleton then takes the solve past it)."""
    monkeypatch.setattr(_StuckOnce, "calls", [])
    monkeypatch.setattr(_StuckOnce, "wait", None)
    lines: list[str] = []
    spec = _spec("sampling", "stuck-once")
    plan = solve(op_problem(3, 0), spec, _registry(), "s", 60.0, lines.append)
    assert (plan.status, plan.message) == ("timeout", "the overall timeout was reached")
    motion = "motion backend 'stuck-once' (local)"
    assert Learnt(component=motion, constraints=1, proofs=0) in plan.learnt
    assert [line.endswith("motion failed at step 1: arm stuck") for line in lines][-1:] == [True]


class _ClaimsProofs(_StuckOnce):
    """stuck-once, declaring that it proves infeasibility: a motion failure still proves
    nothing (a motion planner's failure is one attempt)."""

    name = "claims-proofs"
    proves_infeasibility = True


class _ProofsAfterMotion(BlockPolicy):
    """block, calling what it learns from a motion failure a proof."""

    name = "proofs-after-motion"

    def after_motion(self, skeleton, result):
        return [dataclasses.replace(c, proof=True) for c in super().after_motion(skeleton, result)]


def test_a_motion_failure_is_no_proof_even_from_a_backend_that_claims_it(clock, monkeypatch):
    """Neither the backend's claim nor the policy's makes a motion failure a proof."""
    monkeypatch.setattr(_StuckOnce, "calls", [])
    spec = _spec("sampling", "claims-proofs", feedback="proofs-after-motion")
    plan = solve(op_problem(3, 0), spec, _registry(), "c", 60.0)
    assert plan.status == "solved", plan.message
    motion = "motion backend 'claims-proofs' (local)"
    assert Learnt(component=motion, constraints=1, proofs=0) in plan.learnt


class _Unproven(SamplingGrounder):
    """smp2's sampler, saying why its grounding's objective is not proven optimal."""

    name = "unproven"

    def ground(self, skeleton, check, deadline):
        result = super().ground(skeleton, check, deadline)
        return dataclasses.replace(result, reason="the proof ran out of time")


def test_a_grounders_reason_is_the_solved_plans_message_and_in_its_progress_line(clock) -> None:
    lines: list[str] = []
    spec = _spec("unproven", "planar")
    plan = solve(op_problem(3, 0), spec, _registry(), "u", 60.0, lines.append)
    assert (plan.status, plan.message) == ("solved", "the proof ran out of time")
    assert lines[-1].endswith("s; the proof ran out of time)")


class _TunedOptions(SmtOptions):
    tuned: int = 0


class _Tuned(SmtPlanner):
    """An ``smt`` of another distribution, with an option the installed one lacks."""

    Options = _TunedOptions


@pytest.mark.parametrize("run", [solve, solve_supervised])
def test_a_pipeline_files_options_are_checked_against_the_registry_given(run, tmp_path) -> None:
    """The file names ``smt`` with an option that only the given registry's ``smt`` has."""
    registry = core_registry(
        (_Tuned, "tamp-planner-smt"), (_Refuser, "local"), (PlanarBackend, "tamp-sim-planar")
    )
    path = tmp_path / "tuned.yaml"
    planner = {"name": "smt", "options": {"max_horizon": 2, "tuned": 1}}
    pipeline = {"grounder": {"name": "refuser"}, "feedback": "block", "motion": {"name": "planar"}}
    path.write_text(json.dumps({"task_planner": planner, **pipeline}))
    plan = run(op_problem(3, 0), path, registry, timeout_s=60.0)
    assert (plan.status, plan.pipeline) == ("infeasible", "tuned")


def test_a_supervised_solve_is_killed_its_grace_past_the_deadline(monkeypatch) -> None:
    """The grace given reaches the supervisor (which kills the child that long past the
    deadline; tests/test_supervise.py shows that it does)."""
    graces: list[float] = []
    real = tamp_core.loop.supervised

    def spy(work, deadline, note, grace_s):
        graces.append(grace_s)
        return real(work, deadline, note, grace_s)

    monkeypatch.setattr(tamp_core.loop, "supervised", spy)
    spec = _spec("sampling", "planar", task_planner={"name": "smt"}, feedback="block")
    plan = solve_supervised(op_problem(3, 0), spec, _registry(), timeout_s=60.0, grace_s=7.25)
    assert (plan.status, graces) == ("solved", [7.25])


_LOCAL = (
    _Planner,
    _Incomplete,
    _Stays,
    _NoStays,
    _BreaksLater,
    _FailsFirst,
    _Misplacing,
    _ProvesFirst,
    _Refuser,
    _ProvingRefuser,
    _Raiser,
    _Erring,
    _OutOfTime,
    _Unlicensed,
    _Planar,
    _Trajectories,
    _Jumpy,
    _StuckOnce,
    _Block,
    _StayPolicy,
    _Logging,
    _Suicidal,
    _Slow,
    _SleepsInInit,
    _Costed,
    _BadCheck,
    _NoList,
    _WrongFailure,
    _FailsThenProves,
    _BadSkeleton,
    _NoFailedStep,
    _NoResult,
    _SeesDeadline,
    _ClaimsProofs,
    _Unproven,
    _ProofsAfterMotion,
)
