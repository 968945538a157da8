"""The loop's incumbent (docs: concepts, Incumbents): a greedy rearrangement's plan held while
the shortest-first search goes on, and what the solve returns holding it."""

from __future__ import annotations

import time

import pytest

import tamp_core.loop as loop
from tamp_core.families.rearrange import RearrangeFamily, makespan_lower_bound
from tamp_core.loop import solve, solve_supervised
from tamp_core.pipeline import PipelineSpec
from tamp_core.roles import PlanningTimeout, TaskPlanner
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
    assert plan.message.startswith("makespan not proven optimal: the task planner has no skeleton")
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
