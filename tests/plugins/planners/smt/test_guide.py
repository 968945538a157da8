"""The guide's skeletons, and the planner with and without it: the same shortest lengths."""

from __future__ import annotations

import time

from hypothesis import given, settings
from hypothesis import strategies as st
from tamp_planner_smt.guide import Guide
from tamp_planner_smt.horizon import OneHand, action_landmarks, goal_releases
from tamp_planner_smt.planner import SmtOptions, SmtPlanner, _places

from tamp_core.constraints import Constraint
from tamp_core.domains import ground
from tamp_core.families.op import OpFamily
from tamp_core.families.rearrange import RearrangeFamily, dependency_graph
from tamp_core.graphs import minimum_feedback_vertex_set
from tamp_core.skeleton import apply_effects
from tests.plugins.planners.smt.test_planner import _allowed, bfs_length


def _proofs(problem) -> list[Constraint]:
    graph = dependency_graph(problem)
    return [
        Constraint(frozenset({(f"at({q}, start)", True)}), f"place({o})")
        for o, qs in graph.items()
        for q in qs
    ]


def _replays_to_goal(task, names: list[str], constraints: list[Constraint]) -> bool:
    state = frozenset(task.init)
    for name in names:
        action = task.action(name)
        if not all((a in state) == v for a, v in action.pre):
            return False
        if not _allowed(state, name, constraints):
            return False
        state = frozenset(apply_effects(state, action))
    return all((a in state) == v for a, v in task.goal)


@settings(max_examples=20, deadline=None)
@given(st.integers(5, 12), st.integers(0, 10_000))
def test_the_guide_builds_a_plan_at_the_bound_that_honours_every_proof(n, seed):
    problem = RearrangeFamily().generate(n, seed, "circle", density=0.4)
    task = ground(problem)
    hand = OneHand.of(task)
    landmarks = action_landmarks(task)
    graph = dependency_graph(problem)
    bound = 2 * (n + len(minimum_feedback_vertex_set(graph)))
    proofs = _proofs(problem)
    names = Guide(task, hand, goal_releases(hand, landmarks)).propose(graph, proofs, bound).names
    assert names is not None and len(names) == bound
    assert _replays_to_goal(task, names, proofs)


def test_the_guide_finds_nothing_at_a_horizon_below_its_plan():
    problem = RearrangeFamily().generate(6, 3, "circle", density=0.5)
    task = ground(problem)
    hand = OneHand.of(task)
    graph = dependency_graph(problem)
    bound = 2 * (6 + len(minimum_feedback_vertex_set(graph)))
    guide = Guide(task, hand, goal_releases(hand, action_landmarks(task)))
    found = guide.propose(graph, _proofs(problem), bound - 2)
    assert found.names is None and found.exhausted


@settings(max_examples=8, deadline=None)
@given(st.integers(0, 10_000), st.booleans())
def test_with_or_without_the_guide_the_first_skeleton_is_a_shortest_one(seed, guide):
    problem = RearrangeFamily().generate(4, seed, "circle", density=0.5)
    task = ground(problem)
    proofs = _proofs(problem)
    planner = SmtPlanner(problem, task, SmtOptions(guide=guide), seed=0)
    planner.add_constraints(proofs)
    skeleton = planner.next_skeleton(time.monotonic() + 60)
    assert skeleton is not None
    names = list(skeleton.names)
    assert _replays_to_goal(task, names, proofs)
    assert len(names) == bfs_length(task, proofs, limit=16)


def test_the_guide_honours_constraints_the_graph_does_not_show():
    """A constraint on a grasp (not a goal release) is no edge of the graph: what the guide
    proposes must still keep it. (The guide may find nothing where a plan exists, by design:
    the search then runs; but on most of these it finds one.)"""
    found = 0
    for seed in range(6):
        problem = RearrangeFamily().generate(5, seed, "circle", density=0.4)
        task = ground(problem)
        hand = OneHand.of(task)
        graph = dependency_graph(problem)
        bound = 2 * (5 + len(minimum_feedback_vertex_set(graph)))
        guide = Guide(task, hand, goal_releases(hand, action_landmarks(task)))
        proofs = _proofs(problem)
        first = guide.propose(graph, proofs, bound).names[0]
        mover = first[first.index("(") + 1 : -1]
        for other in sorted(set(graph) - {mover}):
            extra = Constraint(frozenset({(f"at({other}, start)", True)}), first)
            names = guide.propose(graph, [*proofs, extra], bound).names
            if names is not None:
                found += 1
                assert len(names) == bound and _replays_to_goal(task, names, [*proofs, extra])
    assert found >= 12


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 10_000), st.data())
def test_an_exhausted_search_is_a_proof_and_a_plan_is_found_at_the_shortest_length(seed, data):
    """Under the true proofs and random extra constraints: below the shortest length (BFS)
    the guide finds nothing, at it the guide finds a plan and never claims a proof."""
    from tests.plugins.planners.smt.test_planner import constraints as random_constraints

    problem = RearrangeFamily().generate(4, seed, "circle", density=0.4)
    task = ground(problem)
    hand = OneHand.of(task)
    cons = _proofs(problem) + data.draw(random_constraints(task))
    shortest = bfs_length(task, cons, limit=16)
    guide = Guide(task, hand, goal_releases(hand, action_landmarks(task)))
    for h in range(8, 17, 2):
        found = guide.propose(dependency_graph(problem), cons, h)
        if shortest is None or h < shortest:
            assert found.names is None
        elif h == shortest:
            assert found.names is not None and not found.exhausted
            assert _replays_to_goal(task, found.names, cons)


def test_the_guide_stops_at_its_deadline_without_claiming_a_proof():
    """The horizon below the plan, which the search proves empty when it has the time: given
    a deadline already past, it stops at its first look at the clock, and says the horizon
    is not exhausted (the planner then leaves the question to z3, which raises the
    timeout)."""
    problem = RearrangeFamily().generate(10, 3, "circle", density=0.5)
    task = ground(problem)
    hand = OneHand.of(task)
    graph = dependency_graph(problem)
    below = 2 * (10 + len(minimum_feedback_vertex_set(graph))) - 2
    guide = Guide(task, hand, goal_releases(hand, action_landmarks(task)))
    in_time = guide.propose(graph, _proofs(problem), below)
    assert in_time.names is None and in_time.exhausted
    fresh = Guide(task, hand, goal_releases(hand, action_landmarks(task)))
    late = fresh.propose(graph, _proofs(problem), below, time.monotonic() - 1.0)
    assert late.names is None and not late.exhausted


def test_parks_of_equal_standing_go_nearest_the_hand_first():
    """OP-6 with every blocker in the target's way: the guide parks all five, and after the
    first each next one is the nearest of those left to where the hand was (the last one's
    start), not the next by name; the plan is as long either way."""
    problem = OpFamily().generate(6, 0, "box")
    task = ground(problem)
    hand = OneHand.of(task)
    releases = goal_releases(hand, action_landmarks(task))
    blockers = [o.name for o in problem.objects if o.name != "target"]
    proofs = [Constraint(frozenset({(f"at({b}, start)", True)}), "pick(target)") for b in blockers]
    places = _places(problem)
    by_name = Guide(task, hand, releases).propose({}, proofs, 12).names
    nearest = Guide(task, hand, releases, places).propose({}, proofs, 12).names
    assert by_name is not None and nearest is not None and len(by_name) == len(nearest) == 12
    assert _replays_to_goal(task, nearest, proofs)
    parked = [n[len("pick(") : -1] for n in nearest[0:10:2]]
    assert sorted(parked) == sorted(blockers)
    for before, now in zip(parked, parked[1:], strict=False):
        left = parked[parked.index(before) + 1 :]
        here = places[before][0]

        def away(b, here=here):
            there = places[b][0]
            return (there[0] - here[0]) ** 2 + (there[1] - here[1]) ** 2

        assert now == min(left, key=away)
    assert parked != sorted(blockers)  # the name order is not the nearest one here
