"""The greedy rearrangement: what it covers, and that every skeleton it proposes reaches the
goal and grounds into a plan the validator accepts."""

from __future__ import annotations

import time

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tamp_core.domains import ground
from tamp_core.families.rearrange import RearrangeFamily, makespan_lower_bound
from tamp_core.greedy import covers, greedy_rearrangement
from tamp_core.loop import solve
from tamp_core.pipeline import PipelineSpec
from tamp_core.plan import solved_plan
from tamp_core.validate import validate
from tests.conftest import op_problem

FAMILY = RearrangeFamily()


def _soon(seconds: float = 30.0) -> float:
    return time.monotonic() + seconds


def greedy_skeleton(problem, task, until):
    found = greedy_rearrangement(problem, task, until)
    return None if found is None else found.skeleton


def test_it_covers_rearrangements_only():
    """Every movable object with a pose goal: a rearrangement; OP's one goal among obstacles
    is not one."""
    rearrange = FAMILY.generate(4, 0, "box", 0.4)
    op = op_problem(3, 0)
    assert covers(rearrange, ground(rearrange))
    assert not covers(op, ground(op))
    assert greedy_skeleton(op, ground(op), _soon()) is None


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 10_000),
    size=st.integers(2, 6),
    density=st.sampled_from([0.2, 0.3, 0.4]),
    shape=st.sampled_from(["box", "circle"]),
)
def test_a_greedy_skeleton_reaches_the_goal_and_each_object_ends_at_its_goal_once(
    seed, size, density, shape
):
    """Replayed from the start (``Skeleton.from_actions`` checks every precondition and the
    goal): each object that must move is placed at its goal exactly once, as its last move,
    and the skeleton is no shorter than the family's lower bound."""
    problem = FAMILY.generate(size, seed, shape, density)
    skeleton = greedy_skeleton(problem, ground(problem), _soon())
    if skeleton is None:
        return  # the search may give up; what it proposes is what is held to account
    names = skeleton.names
    homes = [n for n in names if n.startswith("place(")]
    goals = {g.object: g.pose for g in problem.goals}
    moving = {o for o, pose in problem.start_poses.items() if pose != goals[o]}
    assert sorted(homes) == sorted(f"place({o})" for o in moving)
    for obj in moving:
        last = max(i for i, n in enumerate(names) if n.endswith(f"({obj})"))
        assert names[last] == f"place({obj})"
    assert len(skeleton) >= makespan_lower_bound(problem)


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 10_000),
    size=st.integers(2, 6),
    density=st.sampled_from([0.2, 0.3, 0.4]),
    shape=st.sampled_from(["box", "circle"]),
)
def test_the_greedy_search_own_poses_are_a_plan_the_validator_accepts(seed, size, density, shape):
    """Its poses, grounded as they are (what the loop holds when the grounder runs out of
    time): every footprint on the table and apart, every grasp over its object, each object
    ended at its goal."""
    problem = FAMILY.generate(size, seed, shape, density)
    found = greedy_rearrangement(problem, ground(problem), _soon())
    if found is None:
        return
    grounding = found.grounding(problem)
    assert grounding.objective is None and not grounding.optimal
    assert validate(problem, solved_plan(problem.name, "greedy", grounding.steps)) == []


def test_a_cycle_is_broken_by_a_park():
    """Box n = 4, D = 0.4, seed 1: the start/goal dependencies hold a cycle (the bound is
    above 2n), so the greedy plan parks at least one object in a buffer."""
    problem = FAMILY.generate(4, 1, "box", 0.4)
    skeleton = greedy_skeleton(problem, ground(problem), _soon())
    assert skeleton is not None
    assert any(n.startswith("place-buffer(") for n in skeleton.names)
    assert len(skeleton) > 2 * len(problem.objects)


def test_no_time_means_no_skeleton():
    problem = FAMILY.generate(4, 1, "box", 0.4)
    assert greedy_skeleton(problem, ground(problem), time.monotonic() - 1.0) is None


@pytest.mark.parametrize(("shape", "seed"), [("box", 1), ("circle", 4)])
def test_a_greedy_skeleton_grounds_into_a_valid_plan(registry, shape, seed, monkeypatch):
    """Through the loop, the incumbent sought at once and the planner given no horizon: the
    plan is the greedy skeleton's, grounded by ``opt`` and accepted by the validator."""
    import tamp_core.loop as loop

    monkeypatch.setattr(loop, "INCUMBENT_AFTER", 0.0)
    problem = FAMILY.generate(4, seed, shape, 0.4)
    spec = PipelineSpec.model_validate(
        {
            "task_planner": {"name": "smt", "options": {"max_horizon": 0}},
            "grounder": {"name": "opt"},
            "feedback": "iis",
            "motion": {"name": "planar"},
        }
    )
    plan = solve(problem, spec, registry, timeout_s=120)
    assert plan.status == "solved", plan.message
    assert validate(problem, plan) == []
    assert plan.stats.makespan == len(greedy_skeleton(problem, ground(problem), _soon()))
