"""The loop's incumbent (docs: concepts, Incumbents): a greedy rearrangement's plan held while
the shortest-first search goes on, and what the solve returns holding it."""

from __future__ import annotations

import time
from dataclasses import replace
from typing import ClassVar

import numpy
import pytest
from tamp_grounder_opt.grounder import AabbMipGrounder
from tamp_sim_planar.backend import PlanarBackend

import tamp_core.loop as loop
from tamp_core.families.rearrange import RearrangeFamily, makespan_lower_bound
from tamp_core.grounding import GroundingResult, GroundingStatus
from tamp_core.loop import solve, solve_supervised
from tamp_core.pipeline import PipelineSpec
from tamp_core.roles import MotionResult, PlanningTimeout, TaskPlanner
from tamp_core.testing import registry_of
from tamp_core.validate import validate

FAMILY = RearrangeFamily()


@pytest.fixture
def at_once(monkeypatch):
    """The incumbent sought before the first skeleton, not after a tenth of the time."""
    monkeypatch.setattr(loop, "INCUMBENT_AFTER", 0.0)


def _spec(planner: dict, incumbent: str = "greedy") -> PipelineSpec:
    return PipelineSpec.model_validate(
        {
            "task_planner": planner,
            "grounder": {"name": "opt"},
            "feedback": "iis",
            "motion": {"name": "planar"},
            "incumbent": incumbent,
        }
    )


NO_HORIZON = {"name": "smt", "options": {"max_horizon": 0}}
"""A planner that has no skeleton to give: what it says is known at once."""


def test_a_planner_with_no_skeleton_left_returns_the_incumbent_unproven(registry, at_once):
    problem = FAMILY.generate(4, 1, "box", 0.4)
    plan = solve(problem, _spec(NO_HORIZON), registry, timeout_s=120)
    assert plan.status == "solved", plan.message
    assert plan.stats.makespan_optimal is False
    assert plan.message == (
        "makespan not proven optimal: the task planner has no skeleton left with the task "
        "planner at horizon 0; this plan is the greedy rearrangement's"
    )
    assert plan.stats.makespan == len(plan.actions) > makespan_lower_bound(problem)
    assert plan.stats.objective_optimal is True
    assert validate(problem, plan) == []


def test_without_an_incumbent_the_same_solve_is_infeasible(registry, at_once):
    problem = FAMILY.generate(4, 1, "box", 0.4)
    plan = solve(problem, _spec(NO_HORIZON, "none"), registry, timeout_s=120)
    assert plan.status == "infeasible" and not plan.actions


def test_an_incumbent_as_long_as_the_shortest_skeleton_is_proven_optimal(registry, at_once):
    """Box n = 3, D = 0.2, seed 0: no dependencies, the greedy plan is the bound's 6 actions;
    the planner's first skeleton is as long, so the incumbent is returned, its makespan
    proven (nothing was pruned but by proofs, and ``smt`` is complete), and no skeleton of
    the planner's was grounded."""
    problem = FAMILY.generate(3, 0, "box", 0.2)
    assert makespan_lower_bound(problem) == 6
    plan = solve(problem, _spec({"name": "smt"}), registry, timeout_s=120)
    assert plan.status == "solved", plan.message
    assert plan.stats.makespan == 6 and plan.stats.makespan_optimal is True
    assert plan.stats.skeletons == 0
    assert validate(problem, plan) == []


def test_a_shorter_plan_beats_the_incumbent(registry, at_once):
    """Box n = 4, D = 0.4, seed 1: the greedy plan has 12 actions, the shortest 10; the
    search goes on past the incumbent and returns the shorter plan, proven."""
    problem = FAMILY.generate(4, 1, "box", 0.4)
    lines: list[str] = []
    plan = solve(problem, _spec({"name": "smt"}), registry, timeout_s=120, progress=lines.append)
    assert any("incumbent: 12 actions, held" in line for line in lines)
    assert plan.status == "solved", plan.message
    assert plan.stats.makespan == 10 and plan.stats.makespan_optimal is True
    assert validate(problem, plan) == []


def test_the_incumbent_is_not_sought_before_its_time(registry):
    """At its due time (a tenth of the timeout), a solve that ends before never seeks it."""
    problem = FAMILY.generate(4, 1, "box", 0.4)
    lines: list[str] = []
    plan = solve(problem, _spec({"name": "smt"}), registry, timeout_s=1000, progress=lines.append)
    assert plan.status == "solved" and plan.stats.makespan == 10
    assert not any("incumbent" in line for line in lines)


class AsleepPlanner(TaskPlanner):
    """A task planner that never returns a skeleton, nor looks at its deadline."""

    name = "asleep"
    complete = True

    def next_skeleton(self, deadline):
        while True:
            time.sleep(3600)

    def add_constraints(self, constraints):
        pass

    def reject(self, skeleton):
        pass

    @property
    def horizon(self) -> int:
        return 0


class WaitingPlanner(AsleepPlanner):
    """A task planner that finds nothing before its deadline, and says so then."""

    name = "waiting"

    def next_skeleton(self, deadline):
        time.sleep(max(0.0, deadline - time.monotonic()))
        raise PlanningTimeout


def test_a_solve_that_times_out_returns_the_incumbent_it_holds(at_once):
    problem = FAMILY.generate(4, 1, "box", 0.4)
    registry = registry_of(WaitingPlanner, "aabb-mip", "planar")
    plan = solve(problem, _spec({"name": "waiting"}), registry, "waiting", 10.0)
    assert plan.status == "solved", plan.message
    assert plan.stats.makespan_optimal is False and plan.stats.makespan == 12
    assert plan.message.startswith(
        "makespan not proven optimal: the overall timeout was reached with the task planner"
    )
    phases = plan.stats.task_planning_s + plan.stats.grounding_s + plan.stats.iis_s
    assert phases + plan.stats.motion_planning_s <= plan.stats.total_s  # the clock ran on
    assert validate(problem, plan) == []


def test_a_stopped_solve_returns_the_incumbent_it_holds(at_once):
    """The child holds an incumbent, then its planner sleeps past the deadline and the child
    is killed: the parent returns the incumbent the child sent, unproven, with the timeout
    and the component that overran in the message."""
    problem = FAMILY.generate(4, 1, "box", 0.4)
    registry = registry_of(AsleepPlanner, "aabb-mip", "planar")
    spec = _spec({"name": "asleep"})
    plan = solve_supervised(problem, spec, registry, "asleep", 10.0, grace_s=0.5)
    assert plan.status == "solved", plan.message
    assert plan.stats.makespan_optimal is False and plan.stats.makespan == 12
    assert "the overall timeout was reached" in plan.message
    assert "'asleep'" in plan.message and "in next_skeleton()" in plan.message
    assert validate(problem, plan) == []


class _FirstCall:
    """Misbehaves on its first call of a solve, the incumbent's when it is sought at once,
    and is the real component after."""

    calls: ClassVar[int] = 0

    def first(self) -> bool:
        type(self).calls += 1
        return type(self).calls == 1


def _wait_for(deadline: float) -> None:
    """Sleep until ``deadline``, or 30 s at most (a mutant's deadline may never come)."""
    time.sleep(max(0.0, min(deadline - time.monotonic(), 30.0)))


class _FirstReturns(_FirstCall, AabbMipGrounder):
    """Returns ``result`` at once on the first skeleton, and grounds the others; records each
    start the loop gives it (:meth:`ground_from`)."""

    result: ClassVar[GroundingResult]
    starts: ClassVar[list] = []

    def ground_from(self, skeleton, start, check, deadline):
        _FirstReturns.starts.append(start)
        return super().ground_from(skeleton, start, check, deadline)

    def ground(self, skeleton, check, deadline):
        if self.first():
            return self.result
        return super().ground(skeleton, check, deadline)


class _FirstErring(_FirstReturns):
    name = "first-erring"
    result = GroundingResult(GroundingStatus.ERROR, reason="licence expired")


class _FirstOutOfTimeSilently(_FirstReturns):
    """Says that it timed out, and not why."""

    name = "first-out-of-time-silently"
    result = GroundingResult(GroundingStatus.TIMEOUT)


class _FirstGivesUp(_FirstReturns):
    """Gives up as a sampler does, at the third step."""

    name = "first-gives-up"
    result = GroundingResult(GroundingStatus.FAILED, failed_step=2, reason="no sample")


class _FirstInfeasible(_FirstReturns):
    """Says that the skeleton has no grounding (as a proof would)."""

    name = "first-infeasible"
    result = GroundingResult(GroundingStatus.INFEASIBLE, reason="no room")


class _FirstOutOfTime(_FirstCall, AabbMipGrounder):
    """Waits for its deadline on the first skeleton (at most 30 s), then says it timed out."""

    name = "first-out-of-time"

    def ground(self, skeleton, check, deadline):
        if self.first():
            _wait_for(deadline)
            return GroundingResult(GroundingStatus.TIMEOUT, reason="the solver's limit")
        return super().ground(skeleton, check, deadline)


class _FirstMisplacing(_FirstCall, AabbMipGrounder):
    """Records the first grounding's first grasp 5e-6 m off the object: within what the
    contracts allow (1e-5 m), beyond the validator's 1e-6 m, which rejects it."""

    name = "first-misplacing"

    def ground(self, skeleton, check, deadline):
        result = super().ground(skeleton, check, deadline)
        if self.first() and result.grounding is not None:
            steps = list(result.grounding.steps)
            x, y, theta = steps[0].object_pose
            steps[0] = replace(steps[0], object_pose=(x + 5e-6, y, theta))
            grounding = replace(result.grounding, steps=tuple(steps))
            result = replace(result, grounding=grounding)
        return result


class _FirstRaisesAtDeadline(_FirstCall, AabbMipGrounder):
    """Waits for its deadline on the first skeleton (at most 30 s), then raises the timeout."""

    name = "first-raises-at-deadline"

    def ground(self, skeleton, check, deadline):
        if self.first():
            _wait_for(deadline)
            raise PlanningTimeout
        return super().ground(skeleton, check, deadline)


class _FirstUnproven(_FirstCall, AabbMipGrounder):
    """Says of its first grounding why its objective is not proven (the grounder's reason)."""

    name = "first-unproven"

    def ground(self, skeleton, check, deadline):
        result = super().ground(skeleton, check, deadline)
        if self.first():
            result = replace(result, reason="time limit")
        return result


class _FirstRecorded(_FirstCall, PlanarBackend):
    """Records the deadline of its first refinement, and gives a trajectory for each step."""

    name = "first-recorded"
    deadlines: ClassVar[list[float]] = []

    def refine(self, skeleton, grounding, deadline):
        result = super().refine(skeleton, grounding, deadline)
        if self.first():
            _FirstRecorded.deadlines.append(deadline)
            paths = tuple(numpy.array([[i, 0.5], [i, 1.5]]) for i in range(len(skeleton)))
            result = replace(result, trajectories=paths)
        return result


class _FirstRefineFails(_FirstCall, PlanarBackend):
    name = "first-refine-fails"

    def refine(self, skeleton, grounding, deadline):
        if self.first():
            return MotionResult(ok=False, failed_step=1, reason="an arm in the way")
        return super().refine(skeleton, grounding, deadline)


class _FirstRefineRaises(_FirstCall, PlanarBackend):
    name = "first-refine-raises"

    def refine(self, skeleton, grounding, deadline):
        if self.first():
            raise RuntimeError("joint limits")
        return super().refine(skeleton, grounding, deadline)


class _FirstRefineBroken(_FirstCall, PlanarBackend):
    name = "first-refine-broken"

    def refine(self, skeleton, grounding, deadline):
        if self.first():
            return MotionResult(ok=False, failed_step=len(skeleton) + 5, reason="?")
        return super().refine(skeleton, grounding, deadline)


FAULTY = (
    _FirstErring,
    _FirstOutOfTime,
    _FirstOutOfTimeSilently,
    _FirstGivesUp,
    _FirstInfeasible,
    _FirstRaisesAtDeadline,
    _FirstMisplacing,
    _FirstUnproven,
    _FirstRecorded,
    _FirstRefineFails,
    _FirstRefineRaises,
    _FirstRefineBroken,
)


def _faulty(
    grounder: str,
    motion: str = "planar",
    timeout_s: float = 120.0,
    planner: dict | None = None,
):
    """Box n = 4, D = 0.4, seed 1 (greedy 12 actions, shortest 10), the incumbent sought at
    once, with one faulty component; the plan and the progress lines."""
    for cls in FAULTY:
        cls.calls = 0
    _FirstRecorded.deadlines = []
    registry = registry_of(*FAULTY, "aabb-mip", "planar", "smt")
    spec = PipelineSpec.model_validate(
        {
            "task_planner": planner or {"name": "smt"},
            "grounder": {"name": grounder, "options": {"solver": "highs", "objective": "l1"}},
            "feedback": "iis",
            "motion": {"name": motion},
        }
    )
    lines: list[str] = []
    problem = FAMILY.generate(4, 1, "box", 0.4)
    plan = solve(problem, spec, registry, "faulty", timeout_s, lines.append)
    return problem, plan, lines


def test_a_grounder_error_on_the_incumbent_ends_the_solve_naming_it(at_once):
    _problem, plan, _lines = _faulty("first-erring")
    assert plan.status == "error"
    assert "'first-erring'" in plan.message and "reported an error: licence expired" in plan.message


def test_the_incumbent_has_its_own_deadline_and_the_search_goes_on_after_it(at_once):
    """Its grounding gets half the time left (4 s of 8): the grounder that waits for its
    deadline stops then, the greedy search's own poses are held, and the search still has
    the time to find the shortest plan."""
    problem, plan, lines = _faulty("first-out-of-time", timeout_s=8.0)
    assert any("incumbent: 12 actions, held" in line for line in lines)
    assert plan.status == "solved", plan.message
    assert plan.stats.makespan == 10 and validate(problem, plan) == []


@pytest.mark.parametrize(
    ("grounder", "why"),
    [
        ("first-out-of-time", "the grounder ran out of its time: the solver's limit"),
        ("first-out-of-time-silently", "the grounder ran out of its time"),
        ("first-gives-up", "the grounder gave up: no sample"),
    ],
)
def test_a_grounder_that_stops_short_leaves_the_greedy_poses(at_once, grounder, why):
    """Out of time, or a sampler giving up, proves nothing: the incumbent is then the greedy
    search's own poses, validated, with no objective (nothing was optimized) and the reason
    in its message."""
    _FirstReturns.starts = []
    problem, plan, _lines = _faulty(grounder, timeout_s=8.0, planner=NO_HORIZON)
    assert plan.status == "solved", plan.message
    if grounder != "first-out-of-time":  # one of _FirstReturns: the start is what it was given
        [start] = _FirstReturns.starts
        assert start.objective is None
        assert [(s.hand_pose, s.object_pose) for s in start.steps] == [
            (a.hand_pose, a.object_pose) for a in plan.actions
        ]
    assert plan.message == (
        "makespan not proven optimal: the task planner has no skeleton left with the task "
        f"planner at horizon 0; this plan is the greedy rearrangement's; its poses are the "
        f"greedy rearrangement's own ({why})"
    )
    assert plan.stats.makespan == 12 and plan.stats.makespan_optimal is False
    assert plan.stats.objective is None and plan.stats.objective_optimal is None
    assert validate(problem, plan) == []


def test_a_grounder_that_proves_the_greedy_skeleton_infeasible_drops_it(at_once):
    problem, plan, lines = _faulty("first-infeasible")
    assert any(
        "incumbent (12 actions) dropped: grounding infeasible: no room" in line for line in lines
    )
    assert plan.status == "solved" and plan.stats.makespan == 10


def test_greedy_poses_the_validator_rejects_drop_the_incumbent(at_once, monkeypatch):
    """A fault of the core's own (its first grasp recorded 5e-6 m off the object, beyond the
    validator's 1e-6 m): no component is to blame, so the incumbent is dropped, with the
    validator's reason, and the search goes on."""
    from tamp_core.greedy import Rearrangement

    own = Rearrangement.grounding

    def misplaced(self, problem):
        grounding = own(self, problem)
        first = grounding.steps[0]
        x, y, theta = first.object_pose
        moved = replace(first, object_pose=(x + 5e-6, y, theta))
        return replace(grounding, steps=(moved, *grounding.steps[1:]))

    monkeypatch.setattr(Rearrangement, "grounding", misplaced)
    problem, plan, lines = _faulty("first-out-of-time", timeout_s=8.0)
    assert any(
        "dropped: the validator rejects the greedy rearrangement's own poses:" in line
        for line in lines
    )
    assert plan.status == "solved" and plan.stats.makespan == 10
    assert validate(problem, plan) == []


def test_a_grounder_that_raises_at_the_incumbents_deadline_drops_it(at_once):
    problem, plan, lines = _faulty("first-raises-at-deadline", timeout_s=8.0)
    assert any("incumbent (12 actions) dropped: its deadline passed" in line for line in lines)
    assert plan.status == "solved", plan.message
    assert plan.stats.makespan == 10 and validate(problem, plan) == []


def test_the_grounders_reason_stays_in_the_incumbents_message(at_once):
    _problem, plan, _lines = _faulty("first-unproven", planner=NO_HORIZON)
    assert plan.status == "solved", plan.message
    assert plan.message.endswith("; time limit")


def test_the_incumbent_is_refined_by_its_own_deadline_and_keeps_its_trajectories(at_once):
    problem, plan, _lines = _faulty("aabb-mip", "first-recorded", 100.0, NO_HORIZON)
    assert plan.status == "solved", plan.message
    (deadline,) = _FirstRecorded.deadlines
    # half the time left (about 50 s), not the solve's deadline: the solve, which the planner
    # without a horizon ends at once, began about 100 s before that
    assert deadline < time.monotonic() + 75.0
    assert [a.trajectory for a in plan.actions] == [
        [[float(i), 0.5], [float(i), 1.5]] for i in range(len(plan.actions))
    ]
    assert validate(problem, plan) == []


def test_the_greedy_search_stops_at_its_share_of_the_time(at_once):
    """Circle n = 10, D = 0.6, seed 7: the greedy search finds no plan in two minutes; given
    a tenth of 10 s, it gives up within its second, and the planner with no horizon ends the
    solve."""
    problem = FAMILY.generate(10, 7, "circle", 0.6)
    plan = solve(
        problem, _spec(NO_HORIZON), registry_of("circle-miqcp", "planar", "smt"), timeout_s=10.0
    )
    assert plan.status == "infeasible"
    assert plan.stats.total_s < 5.0


def test_a_motion_failure_drops_the_incumbent(at_once):
    problem, plan, lines = _faulty("aabb-mip", "first-refine-fails")
    assert any(
        "incumbent (12 actions) dropped: motion failed at step 1: an arm in the way" in line
        for line in lines
    )
    assert plan.status == "solved" and plan.stats.makespan == 10


def test_a_motion_backend_that_raises_on_the_incumbent_is_named(at_once):
    _problem, plan, _lines = _faulty("aabb-mip", "first-refine-raises")
    assert plan.status == "error"
    assert "'first-refine-raises'" in plan.message
    assert "raised RuntimeError in refine(): joint limits" in plan.message


def test_a_motion_result_that_breaks_its_contract_on_the_incumbent_is_named(at_once):
    _problem, plan, _lines = _faulty("aabb-mip", "first-refine-broken")
    assert plan.status == "error"
    assert "'first-refine-broken'" in plan.message and "failed_step" in plan.message


def test_an_incumbent_the_validator_rejects_ends_the_solve_naming_both(at_once):
    _problem, plan, _lines = _faulty("first-misplacing")
    assert plan.status == "error" and not plan.actions
    assert "'first-misplacing'" in plan.message and "validator rejects" in plan.message
    assert "'planar'" in plan.message


def test_no_time_for_the_greedy_search_means_no_incumbent(at_once, monkeypatch, registry):
    monkeypatch.setattr(loop, "INCUMBENT_SEARCH", 0.0)
    problem = FAMILY.generate(4, 1, "box", 0.4)
    lines: list[str] = []
    plan = solve(problem, _spec(NO_HORIZON), registry, timeout_s=120, progress=lines.append)
    assert any("incumbent: the greedy rearrangement found no plan" in line for line in lines)
    assert plan.status == "infeasible"
