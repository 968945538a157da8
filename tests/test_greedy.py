"""The greedy rearrangement: what it covers, and that every skeleton it proposes reaches the
goal and grounds into a plan the validator accepts."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tamp_core import greedy
from tamp_core.domains import ground
from tamp_core.families.rearrange import RearrangeFamily, makespan_lower_bound
from tamp_core.greedy import covers, greedy_rearrangement
from tamp_core.loop import solve
from tamp_core.model.problem import problem_from_dict, problem_to_dict
from tamp_core.pipeline import PipelineSpec
from tamp_core.plan import solved_plan
from tamp_core.validate import validate
from tests.conftest import op_problem

FAMILY = RearrangeFamily()
INSTANCES = st.builds(
    FAMILY.generate,
    size=st.integers(2, 6),
    seed=st.integers(0, 10_000),
    shape=st.sampled_from(["box", "circle"]),
    density=st.sampled_from([0.2, 0.3, 0.4]),
)
"""Small rearrangements of either shape, up to the density where the greedy finds them all."""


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
@given(problem=INSTANCES)
def test_a_greedy_skeleton_reaches_the_goal_and_each_object_ends_at_its_goal_once(problem):
    """Replayed from the start (``Skeleton.from_actions`` checks every precondition and the
    goal): each object that must move is placed at its goal exactly once, as its last move,
    and the skeleton is no shorter than the family's lower bound."""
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
@given(problem=INSTANCES)
def test_the_greedy_search_own_poses_are_a_plan_the_validator_accepts(problem):
    """Its poses, grounded as they are (what the loop holds when the grounder runs out of
    time): every footprint on the table and apart, every grasp over its object, each object
    ended at its goal."""
    found = greedy_rearrangement(problem, ground(problem), _soon())
    if found is None:
        return
    grounding = found.grounding(problem)
    assert grounding.objective is None and not grounding.optimal
    assert validate(problem, solved_plan(problem.name, "greedy", grounding.steps)) == []


def test_the_greedy_poses_turn_an_object_by_the_quarter_turns_to_its_goal():
    """A mug (a box with a round handle, the same under no turn but a whole one) that starts
    a quarter turn from its goal: the release turns the hand back by that quarter turn, and
    the plan ends with the handle where the goal has it."""
    data = problem_to_dict(FAMILY.generate(1, 0, "box", 0.2))
    parts = [
        {"type": "box", "size": [0.1, 0.1], "height": 0.05},
        {"type": "circle", "center": [0.08, 0.0], "radius": 0.03, "height": 0.05},
    ]
    data["objects"][0].update(
        shape={"type": "compound", "parts": parts}, start=[-0.25, -0.25, math.pi / 2]
    )
    data["goals"][0]["pose"] = [0.25, 0.25, 0.0]
    problem = problem_from_dict(data)
    found = greedy_rearrangement(problem, ground(problem), _soon())
    assert found is not None and found.skeleton.names == ("pick(o0)", "place(o0)")
    grasp, release = found.grounding(problem).steps
    assert grasp.hand_pose == (-0.25, -0.25, 0.0)
    assert release.hand_pose == pytest.approx((0.25, 0.25, -math.pi / 2))
    assert release.object_pose == pytest.approx((0.25, 0.25, 0.0))
    assert validate(problem, solved_plan(problem.name, "greedy", (grasp, release))) == []


def test_the_searches_take_turns_each_with_its_share_of_the_time(monkeypatch):
    """Circle n = 10, D = 0.6, seed 7, where no search finds a plan in half a second: each
    of :data:`greedy.SEARCHES` in turn, with its weight and on cells of its fraction of the
    disc's diameter, runs to its deadline, an equal share of the time left when it starts;
    the last one's is the greedy's."""
    calls: list[tuple[float, float, float, float]] = []

    class Recorded(greedy._Search):
        def __init__(self, problem, until, cell, weight):
            calls.append((time.monotonic(), until, cell, weight))
            super().__init__(problem, until, cell, weight)

    monkeypatch.setattr(greedy, "_Search", Recorded)
    problem = FAMILY.generate(10, 7, "circle", 0.6)
    deadline = time.monotonic() + 2.0
    assert greedy_rearrangement(problem, ground(problem), deadline) is None
    diameter = 2 * problem.objects[0].shape.radius
    assert [c for _, _, c, _ in calls] == pytest.approx([c * diameter for c, _ in greedy.SEARCHES])
    assert [w for _, _, _, w in calls] == [w for _, w in greedy.SEARCHES]
    for i, (began, until, _, _) in enumerate(calls):
        assert until == pytest.approx(began + (deadline - began) / (len(calls) - i), abs=1e-3)
    for (_, until, _, _), (began, _, _, _) in zip(calls, calls[1:], strict=False):
        assert began >= until  # each search ran to its own deadline
    assert calls[-1][1] == pytest.approx(deadline, abs=1e-3)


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


def _footprint(problem, obj, pose):
    return [prim for prim, _ in problem.by_name[obj].footprint(pose)]


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    problem=st.builds(
        FAMILY.generate,
        size=st.integers(3, 8),
        seed=st.integers(0, 10_000),
        shape=st.just("circle"),  # squares this dense do not always arrange
        density=st.sampled_from([0.4, 0.5]),
    )
)
def test_the_look_ahead_counts_the_goals_a_park_frees_as_geometry_does(problem):
    """From the start, each park the search would try: the goals it frees by the per-state
    counts (:meth:`_Search._freed`) are those that no object's footprint covers once it is
    made, the footprints' overlaps asked afresh."""
    search = greedy._Search(problem, _soon(), 0.01, 2.0)
    pose = dict(problem.start_poses)
    pending = tuple(o for o in search.movable if pose[o] != search.goals[o])
    blocked = search._blocked(pose)
    parks = [(o, p) for o, p in search._options(pose, pending, blocked) if p != search.goals[o]]
    for obj, place in parks:
        after = {**pose, obj: place}
        free = sum(
            not any(
                greedy._overlap(
                    _footprint(problem, o, search.goals[o]), _footprint(problem, other, at)
                )
                for other, at in after.items()
                if other != o
            )
            for o in pending
            if o != obj
        )
        assert search._freed(pose, (obj, place), pending, blocked) == free


SHAPED = st.one_of(
    st.builds(
        FAMILY.generate,
        size=st.integers(3, 8),
        seed=st.integers(0, 10_000),
        shape=st.just(shape),
        density=st.sampled_from(densities),
    )
    for shape, densities in [("circle", [0.4, 0.5, 0.6]), ("box", [0.3, 0.4])]
)
"""Rearrangements of either shape, as dense as the family arranges them."""


def _full_grid(problem):
    x0, y0, x1, y1 = problem.table.region.bounds()
    xs = np.arange(x0, x1 + greedy.GRID_M / 2, greedy.GRID_M)
    ys = np.arange(y0, y1 + greedy.GRID_M / 2, greedy.GRID_M)
    return np.meshgrid(xs, ys, indexing="ij")


def _halved(problem):
    """``problem`` with each square made of two boxes side by side, the same footprint in
    two parts (discs as they are)."""
    data = problem_to_dict(problem)
    for obj in data["objects"]:
        if obj["shape"]["type"] == "box":
            w, d, h = obj["shape"]["size"]
            parts = [
                {"type": "box", "center": [dx, 0.0], "size": [w / 2, d], "height": h}
                for dx in (-w / 4, w / 4)
            ]
            obj["shape"] = {"type": "compound", "parts": parts}
    return problem_from_dict(data)


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(problem=SHAPED, moved=st.integers(0, 7), halved=st.booleans())
def test_the_free_offsets_are_those_clear_of_every_other_footprint(problem, moved, halved):
    """In the start state and after a park, the offsets where each object may go by the
    per-state counts (:meth:`_Search._free`) are those where the table holds it and every
    other footprint is clear of it, asked of each footprint afresh on the whole table's grid
    (so the grid's rim left out holds no such offset); squares whole and in two parts."""
    problem = _halved(problem) if halved else problem
    search = greedy._Search(problem, _soon(), 0.01, 2.0)
    pose = dict(problem.start_poses)
    pending = tuple(o for o in search.movable if pose[o] != search.goals[o])
    parks = [
        (o, p)
        for o, p in search._options(pose, pending, search._blocked(pose))
        if p != search.goals[o]
    ]
    if parks:
        obj, place = parks[moved % len(parks)]
        pose = {**pose, obj: place}
    gx, gy = _full_grid(problem)
    counts: dict = {}
    for obj in search.movable:
        local = _footprint(problem, obj, (0.0, 0.0, pose[obj][2]))
        free = np.ones(gx.shape, dtype=bool)
        for part in local:
            free &= greedy._inside(part, gx, gy, problem.table.region)
            for other, at in pose.items():
                if other != obj:
                    for prim in _footprint(problem, other, at):
                        free &= greedy._apart(part, gx, gy, prim, greedy.CLEARANCE_M)
        found = search._free(pose, obj, local, counts)
        assert np.array_equal(
            sorted(zip(gx[free].round(9), gy[free].round(9), strict=True)),
            sorted(zip(search.gx[found].round(9), search.gy[found].round(9), strict=True)),
        )


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(problem=SHAPED)
def test_the_moves_left_after_a_move_are_those_of_the_state_it_makes(problem):
    """For each move the search would try from the start, :meth:`_Search._left` (from the
    counts before it) equals :meth:`_Search._estimate` of the state after it."""
    search = greedy._Search(problem, _soon(), 0.01, 2.0)
    pose = dict(problem.start_poses)
    pending = tuple(o for o in search.movable if pose[o] != search.goals[o])
    blocked = search._blocked(pose)
    for obj, target in search._options(pose, pending, blocked):
        rest = tuple(o for o in pending if o != obj) if target == search.goals[obj] else pending
        after = {**pose, obj: target}
        assert search._left(blocked, (obj, pose[obj], target), rest) == search._estimate(
            after, rest
        )


@pytest.mark.parametrize("offset", [(0.0125, 0.0), (-0.0125, 0.0), (0.0, 0.0125), (0.0, -0.0125)])
def test_the_grid_leaves_out_only_the_rim_where_no_object_fits(offset):
    """An object whose footprint lies off its origin, towards each side in turn: the grid of
    parking offsets holds every offset of the whole table's grid where the table holds the
    object, and some such offset on each of its four edges (the rim it leaves out is where
    the object cannot stand, and all of it)."""
    data = problem_to_dict(FAMILY.generate(1, 0, "box", 0.2))
    parts = [{"type": "box", "center": list(offset), "size": [0.093, 0.093], "height": 0.05}]
    data["objects"][0].update(shape={"type": "compound", "parts": parts}, start=[-0.25, -0.25, 0.0])
    data["goals"][0]["pose"] = [0.25, 0.25, 0.0]
    problem = problem_from_dict(data)
    search = greedy._Search(problem, _soon(), 0.01, 2.0)
    (part,) = _footprint(problem, "o0", (0.0, 0.0, 0.0))
    gx, gy = _full_grid(problem)
    fits = greedy._inside(part, gx, gy, problem.table.region)
    kept = search._mask(part, None)
    assert sorted(zip(gx[fits].round(9), gy[fits].round(9), strict=True)) == sorted(
        zip(search.gx[kept].round(9), search.gy[kept].round(9), strict=True)
    )
    assert kept[0, :].any() and kept[-1, :].any() and kept[:, 0].any() and kept[:, -1].any()
