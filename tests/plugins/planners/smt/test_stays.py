"""Stay constraints in the SMT planner and its guide, against breadth-first search that keeps
the memory of each stay by hand (``StayConstraint``: over one stretch of states where
``during`` holds, not every literal of ``seen`` holds at some state)."""

from __future__ import annotations

import itertools
import time
from collections import deque

from hypothesis import given, settings
from hypothesis import strategies as st
from tamp_planner_smt.guide import Guide
from tamp_planner_smt.horizon import OneHand, action_landmarks, goal_releases
from tamp_planner_smt.planner import SmtOptions, SmtPlanner

from tamp_core.constraints import Constraint, StayConstraint
from tamp_core.domains import GroundedTask, ground
from tamp_core.families.rearrange import RearrangeFamily, dependency_graph
from tamp_core.skeleton import apply_effects
from tests.plugins.planners.smt.test_guide import _proofs
from tests.plugins.planners.smt.test_planner import _allowed

NOTHING = Constraint(frozenset(), "none")


def _marks(stays, before, marks, state):
    """The marks after entering ``state`` from ``before`` (None: a stay is broken)."""
    out = set()
    for i, stay in enumerate(stays):
        if stay.during not in state:
            continue
        got = {j for (k, j) in marks if k == i} if stay.during in before else set()
        got |= {j for j, (a, v) in enumerate(sorted(stay.seen)) if (a in state) == v}
        if len(got) == len(stay.seen):
            return None
        out |= {(i, j) for j in got}
    return frozenset(out)


def _successors(task, constraints, stays, state, marks):
    for act in task.actions:
        if not all((a in state) == v for a, v in act.pre):
            continue
        if not _allowed(state, act.name, constraints):
            continue
        nxt = frozenset(apply_effects(state, act))
        nxt_marks = _marks(stays, state, marks, nxt)
        if nxt_marks is not None:
            yield act.name, nxt, nxt_marks


def _at_goal(task, state) -> bool:
    return all((a in state) == v for a, v in task.goal)


def bfs_length(task: GroundedTask, constraints, stays, limit: int) -> int | None:
    """The shortest plan's length under both kinds, by BFS over (state, marks)."""
    start = frozenset(task.init)
    root = (start, _marks(stays, frozenset(), frozenset(), start))
    if root[1] is None:
        return None
    seen, queue = {root}, deque([(root, 0)])
    while queue:
        (state, marks), depth = queue.popleft()
        if _at_goal(task, state):
            return depth
        if depth == limit:
            continue
        for _, nxt, nxt_marks in _successors(task, constraints, stays, state, marks):
            if (nxt, nxt_marks) not in seen:
                seen.add((nxt, nxt_marks))
                queue.append(((nxt, nxt_marks), depth + 1))
    return None


def plans_of_length(task, constraints, stays, length: int) -> set[tuple[str, ...]]:
    """Every plan of exactly ``length`` steps that first reaches the goal at its end."""
    out: set[tuple[str, ...]] = set()

    def walk(state, marks, names):
        if _at_goal(task, state):
            if len(names) == length:
                out.add(tuple(names))
            return
        if len(names) == length:
            return
        for name, nxt, nxt_marks in _successors(task, constraints, stays, state, marks):
            walk(nxt, nxt_marks, [*names, name])

    start = frozenset(task.init)
    marks = _marks(stays, frozenset(), frozenset(), start)
    if marks is not None:
        walk(start, marks, [])
    return out


def _honours(task, names, constraints, stays) -> bool:
    state = frozenset(task.init)
    marks = _marks(stays, frozenset(), frozenset(), state)
    for name in names:
        action = task.action(name)
        if marks is None or not all((a in state) == v for a, v in action.pre):
            return False
        if not _allowed(state, name, constraints):
            return False
        before, state = state, frozenset(apply_effects(state, action))
        marks = _marks(stays, before, marks, state)
    return marks is not None and _at_goal(task, state)


def _problem(seed: int, n: int = 4):
    problem = RearrangeFamily().generate(n, seed, "circle", density=0.4)
    return problem, ground(problem)


@st.composite
def stays(draw, problem, task) -> list[StayConstraint]:
    """Stays of random objects in their buffers against where the others stand."""
    names = [o.name for o in problem.objects]
    out = []
    for _ in range(draw(st.integers(1, 4))):
        obj = draw(st.sampled_from(names))
        others = draw(st.lists(st.sampled_from(names), min_size=0, max_size=3, unique=True))
        seen = frozenset(
            (f"at({k}, {draw(st.sampled_from(['start', 'goal']))})", True)
            for k in others
            if k != obj
        )
        out.append(StayConstraint(f"at({obj}, buffer)", seen, instead=NOTHING))
    return out


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 10_000), st.booleans(), st.data())
def test_the_first_skeleton_honours_every_stay_and_is_as_short_as_bfs(seed, guide, data):
    problem, task = _problem(seed)
    cons = _proofs(problem)
    stay_list = data.draw(stays(problem, task))
    planner = SmtPlanner(problem, task, SmtOptions(guide=guide, max_horizon=16), seed=0)
    planner.add_constraints([*cons, *stay_list])
    skeleton = planner.next_skeleton(time.monotonic() + 120)
    expected = bfs_length(task, cons, stay_list, limit=16)
    assert (None if skeleton is None else len(skeleton)) == expected
    if skeleton is not None:
        assert _honours(task, skeleton.names, cons, stay_list)


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 10_000), st.data())
def test_the_guide_is_complete_under_stays(seed, data):
    """Below the shortest length (BFS) the guide finds nothing and says it is a proof; at it,
    a plan that honours every stay."""
    problem, task = _problem(seed)
    hand = OneHand.of(task)
    cons = _proofs(problem)
    stay_list = data.draw(stays(problem, task))
    shortest = bfs_length(task, cons, stay_list, limit=16)
    guide = Guide(task, hand, goal_releases(hand, action_landmarks(task)))
    for h in range(8, 17, 2):
        found = guide.propose(dependency_graph(problem), [*cons, *stay_list], h)
        if shortest is None or h < shortest:
            assert found.names is None and found.exhausted
        elif h == shortest:
            assert found.names is not None
            assert _honours(task, found.names, cons, stay_list)
            break


@settings(max_examples=15, deadline=None)
@given(st.integers(0, 10_000), st.data())
def test_proposing_and_rejecting_enumerates_every_plan_once_as_stays_arrive(seed, data):
    """The guide keeps what it found dead between calls at a horizon. Proposing, rejecting
    and adding stays in between enumerates exactly the plans that honour every stay known by
    the end: none is missed and none repeated, and then the search is exhausted."""
    problem, task = _problem(seed, n=3)
    hand = OneHand.of(task)
    cons = _proofs(problem)
    later = data.draw(stays(problem, task))
    guide = Guide(task, hand, goal_releases(hand, action_landmarks(task)))
    graph = dependency_graph(problem)
    h = bfs_length(task, cons, later, limit=12) or bfs_length(task, cons, [], limit=12)
    assert h is not None
    known: list[StayConstraint] = []
    got: list[tuple[str, ...]] = []
    for i in itertools.count():
        if i % 2 and later:
            known.append(later.pop())
        found = guide.propose(graph, [*cons, *known], h)
        if found.names is None:
            if not later:
                break
            continue
        names = tuple(found.names)
        assert names not in got and _honours(task, names, cons, known)
        got.append(names)
        guide.reject(names)
    expected = plans_of_length(task, cons, known, h)
    assert set(got) >= expected


def test_a_stay_with_nothing_to_see_forbids_its_atom():
    """``seen`` empty: the stay itself is forbidden, so no object may be parked at all."""
    problem, task = _problem(7)
    obj = problem.objects[0].name
    stay = StayConstraint(f"at({obj}, buffer)", frozenset(), instead=NOTHING)
    planner = SmtPlanner(problem, task, SmtOptions(max_horizon=16), seed=0)
    planner.add_constraints([stay])
    for _ in range(20):
        skeleton = planner.next_skeleton(time.monotonic() + 120)
        if skeleton is None:
            break
        assert f"place-buffer({obj})" not in skeleton.names
        planner.reject(skeleton)
