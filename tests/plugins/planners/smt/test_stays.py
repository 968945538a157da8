"""Stay constraints in the SMT planner and its guide, against a breadth-first search that
checks each run of states against the constraint's definition (``StayConstraint``: never do
all its stays hold at one state with each one's stretch seeing every literal of its own)."""

from __future__ import annotations

import itertools
import time
from collections import deque

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from tamp_planner_smt.guide import Guide
from tamp_planner_smt.horizon import OneHand, action_landmarks, goal_releases
from tamp_planner_smt.planner import SmtOptions, SmtPlanner

from tamp_core.constraints import Constraint, Stay, StayConstraint
from tamp_core.domains import GroundedTask, ground
from tamp_core.families.rearrange import RearrangeFamily, dependency_graph
from tamp_core.skeleton import apply_effects
from tests.plugins.planners.smt.test_guide import _proofs
from tests.plugins.planners.smt.test_planner import _allowed

NOTHING = Constraint(frozenset(), "none")


def broken(constraints: list[StayConstraint], states: list[frozenset[str]]) -> bool:
    """Whether a run of states breaks a stay constraint, by its definition: at some state
    all its stays hold, and each one's stretch through that state sees each of its literals
    at some state of it."""
    return any(
        all(s.during in states[t] for s in c.stays) and all(_sees(s, states, t) for s in c.stays)
        for c in constraints
        for t in range(len(states))
    )


def _sees(stay: Stay, states: list[frozenset[str]], t: int) -> bool:
    lo, hi = t, t
    while lo > 0 and stay.during in states[lo - 1]:
        lo -= 1
    while hi + 1 < len(states) and stay.during in states[hi + 1]:
        hi += 1
    stretch = states[lo : hi + 1]
    return all(any((a in state) == v for state in stretch) for a, v in stay.seen)


def _memory(stays, run: tuple[frozenset[str], ...]) -> tuple[frozenset[str], ...] | None:
    """The states since the last one in which no stay held, which is all of the past that a
    stay can still see; None when they break a stay."""
    atoms = {s.during for c in stays for s in c.stays}
    for t in range(len(run) - 1, -1, -1):
        if not atoms & run[t]:
            run = run[t:]
            break
    return None if broken(stays, list(run)) else run


def _successors(task, constraints, stays, state, memory):
    for act in task.actions:
        if not all((a in state) == v for a, v in act.pre):
            continue
        if not _allowed(state, act.name, constraints):
            continue
        nxt = frozenset(apply_effects(state, act))
        nxt_memory = _memory(stays, (*memory, nxt))
        if nxt_memory is not None:
            yield act.name, nxt, nxt_memory


def _at_goal(task, state) -> bool:
    return all((a in state) == v for a, v in task.goal)


def bfs_length(task: GroundedTask, constraints, stays, limit: int) -> int | None:
    """The shortest plan's length under both kinds, by BFS over states with the past that
    the stays can still see."""
    start = frozenset(task.init)
    root = (start, _memory(stays, (start,)))
    if root[1] is None:
        return None
    seen, queue = {root}, deque([(root, 0)])
    while queue:
        (state, memory), depth = queue.popleft()
        if _at_goal(task, state):
            return depth
        if depth == limit:
            continue
        for _, nxt, nxt_memory in _successors(task, constraints, stays, state, memory):
            if (nxt, nxt_memory) not in seen:
                seen.add((nxt, nxt_memory))
                queue.append(((nxt, nxt_memory), depth + 1))
    return None


def plans_of_length(task, constraints, stays, length: int) -> set[tuple[str, ...]]:
    """Every plan of exactly ``length`` steps that first reaches the goal at its end."""
    out: set[tuple[str, ...]] = set()

    def walk(state, memory, names):
        if _at_goal(task, state):
            if len(names) == length:
                out.add(tuple(names))
            return
        if len(names) == length:
            return
        for name, nxt, nxt_memory in _successors(task, constraints, stays, state, memory):
            walk(nxt, nxt_memory, [*names, name])

    start = frozenset(task.init)
    memory = _memory(stays, (start,))
    if memory is not None:
        walk(start, memory, [])
    return out


def _honours(task, names, constraints, stays) -> bool:
    state = frozenset(task.init)
    states = [state]
    for name in names:
        action = task.action(name)
        if not all((a in state) == v for a, v in action.pre):
            return False
        if not _allowed(state, name, constraints):
            return False
        state = frozenset(apply_effects(state, action))
        states.append(state)
    return not broken(stays, states) and _at_goal(task, state)


def _problem(seed: int, n: int = 4):
    problem = RearrangeFamily().generate(n, seed, "circle", density=0.4)
    return problem, ground(problem)


@st.composite
def stays(draw, problem, task) -> list[StayConstraint]:
    """Stay constraints of one to three random objects in their buffers, each against where
    some others stand."""
    names = [o.name for o in problem.objects]
    out = []
    for _ in range(draw(st.integers(1, 4))):
        parked = draw(st.lists(st.sampled_from(names), min_size=1, max_size=3, unique=True))
        together = []
        for obj in parked:
            others = draw(st.lists(st.sampled_from(names), min_size=0, max_size=3, unique=True))
            seen = frozenset(
                (f"at({k}, {draw(st.sampled_from(['start', 'goal']))})", True)
                for k in others
                if k != obj
            )
            together.append(Stay(f"at({obj}, buffer)", seen))
        out.append(StayConstraint(tuple(together), instead=NOTHING))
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
    stay = StayConstraint((Stay(f"at({obj}, buffer)", frozenset()),), instead=NOTHING)
    planner = SmtPlanner(problem, task, SmtOptions(max_horizon=16), seed=0)
    planner.add_constraints([stay])
    for _ in range(20):
        skeleton = planner.next_skeleton(time.monotonic() + 120)
        if skeleton is None:
            break
        assert f"place-buffer({obj})" not in skeleton.names
        planner.reject(skeleton)


def _two_stays():
    """Three objects; ``a`` and ``b`` parked at one moment, where ``b``'s stay sees ``c`` at
    its start and ``a``'s sees ``c`` at its goal. In ``LATE`` ``b`` has gone home before
    ``c`` does, so only a mark carried back from the end of ``a``'s stay to the moment
    they shared sees the constraint broken."""
    problem, task = _problem(3, n=3)
    a, b, c = (o.name for o in problem.objects)
    constraint = StayConstraint(
        (
            Stay(f"at({a}, buffer)", frozenset({(f"at({c}, goal)", True)})),
            Stay(f"at({b}, buffer)", frozenset({(f"at({c}, start)", True)})),
        ),
        instead=NOTHING,
    )
    late = (
        *(f"pick({a})", f"place-buffer({a})", f"pick({b})", f"place-buffer({b})"),
        *(f"pick-buffer({b})", f"place({b})", f"pick({c})", f"place({c})"),
        *(f"pick-buffer({a})", f"place({a})"),
    )
    return problem, task, constraint, late


def _enumerate(planner: SmtPlanner) -> set[tuple[str, ...]]:
    found: set[tuple[str, ...]] = set()
    while (skeleton := planner.next_skeleton(time.monotonic() + 120)) is not None:
        assert skeleton.names not in found
        found.add(skeleton.names)
        planner.reject(skeleton)
    return found


@pytest.mark.parametrize("guide", [False, True])
def test_two_stays_forbid_exactly_the_plans_that_share_a_fully_seen_moment(guide):
    """z3 (alone, and behind the guide) enumerates at one horizon exactly the plans that the
    definition allows, among them none with ``LATE``'s shape."""
    problem, task, constraint, late = _two_stays()
    allowed = plans_of_length(task, [], [constraint], len(late))
    assert late in plans_of_length(task, [], [], len(late)) and late not in allowed
    options = SmtOptions(guide=guide, min_horizon=len(late), max_horizon=len(late))
    planner = SmtPlanner(problem, task, options, seed=0)
    planner.add_constraints([constraint])
    assert _enumerate(planner) == allowed


@pytest.mark.parametrize("extra", [0, 2])
def test_the_guide_enumerates_what_two_stays_allow(extra):
    """At ``LATE``'s length and two steps more, where an object can be parked twice (a
    moment that ended harmless must stay so when a stay begins again)."""
    problem, task, constraint, late = _two_stays()
    hand = OneHand.of(task)
    guide = Guide(task, hand, goal_releases(hand, action_landmarks(task)))
    got: set[tuple[str, ...]] = set()
    while (found := guide.propose({}, [constraint], len(late) + extra)).names is not None:
        got.add(tuple(found.names))
        guide.reject(found.names)
    assert found.exhausted
    assert got == plans_of_length(task, [], [constraint], len(late) + extra)
