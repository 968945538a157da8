"""The SMT planner against breadth-first search over the same grounded PDDL task."""

from __future__ import annotations

import time
from collections import deque

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from tamp_planner_smt.planner import SmtOptions, SmtPlanner

from tamp_core.domains import GroundedTask, ground
from tamp_core.feedback import Constraint
from tamp_core.skeleton import apply_effects
from tests.conftest import op_problem, with_goals

FAR = 1e9


def _allowed(state: frozenset[str], action: str, constraints: list[Constraint]) -> bool:
    return not any(
        c.action == action and all((a in state) == v for a, v in c.literals) for c in constraints
    )


def bfs_length(task: GroundedTask, constraints: list[Constraint], limit: int) -> int | None:
    """Length of a shortest plan honouring ``constraints`` at every step, by plain BFS."""
    start = frozenset(task.init)
    seen, queue = {start}, deque([(start, 0)])
    while queue:
        state, depth = queue.popleft()
        if all((a in state) == v for a, v in task.goal):
            return depth
        if depth == limit:
            continue
        for act in task.actions:
            if all((a in state) == v for a, v in act.pre) and _allowed(
                state, act.name, constraints
            ):
                nxt = frozenset(apply_effects(state, act))
                if nxt not in seen:
                    seen.add(nxt)
                    queue.append((nxt, depth + 1))
    return None


def _planner(task, problem, max_horizon=10) -> SmtPlanner:
    return SmtPlanner(problem, task, SmtOptions(max_horizon=max_horizon), seed=0)


TASKS = {}


def _task(goal_names: tuple[str, ...]):
    if goal_names not in TASKS:
        problem = with_goals(op_problem(3, 0), list(goal_names))
        TASKS[goal_names] = (problem, ground(problem))
    return TASKS[goal_names]


goal_sets = st.sampled_from([("target",), ("b1",), ("target", "b2"), ("target", "b1", "b2")])


@st.composite
def constraints(draw, task: GroundedTask) -> list[Constraint]:
    out = []
    for _ in range(draw(st.integers(0, 4))):
        atoms = draw(st.lists(st.sampled_from(task.atoms), min_size=1, max_size=2, unique=True))
        lits = frozenset((a, draw(st.booleans())) for a in atoms)
        action = draw(st.sampled_from([a.name for a in task.actions]))
        out.append(Constraint(lits, action))
    return out


@settings(max_examples=25, deadline=None)
@given(data=st.data(), goals=goal_sets)
def test_first_skeleton_is_as_short_as_bfs(data, goals):
    """With any feedback constraints, the first skeleton's length equals BFS's shortest plan."""
    problem, task = _task(goals)
    cons = data.draw(constraints(task))
    planner = _planner(task, problem, max_horizon=8)
    planner.add_constraints(cons)
    skeleton = planner.next_skeleton(time.monotonic() + FAR)
    expected = bfs_length(task, cons, limit=8)
    assert (None if skeleton is None else len(skeleton)) == expected


@settings(max_examples=15, deadline=None)
@given(data=st.data(), goals=goal_sets)
def test_constraints_hold_at_every_step_of_every_skeleton(data, goals):
    """Constraints added before and between skeletons are honoured at every step."""
    problem, task = _task(goals)
    planner = _planner(task, problem, max_horizon=6)
    active: list[Constraint] = []
    for _ in range(6):
        new = data.draw(constraints(task))
        planner.add_constraints(new)
        active += new
        skeleton = planner.next_skeleton(time.monotonic() + FAR)
        if skeleton is None:  # rejected skeletons may have used up every plan: nothing to check
            return
        for step in skeleton.steps:
            assert _allowed(step.state, step.action.name, active), (step.step, step.action.name)
        planner.reject(skeleton)


def test_rejecting_enumerates_every_shortest_plan_once():
    """reject() blocks exactly one skeleton: enumeration finds all shortest plans, no repeats."""
    problem, task = _task(("target", "b1"))
    planner = _planner(task, problem, max_horizon=4)
    seen = []
    while (sk := planner.next_skeleton(time.monotonic() + FAR)) is not None:
        assert sk.names not in seen
        seen.append(sk.names)
        planner.reject(sk)
    # two objects to carry to their goals, in either order; nothing shorter or at 3 steps
    assert sorted(seen) == sorted(
        [
            ("pick(target)", "place(target)", "pick(b1)", "place(b1)"),
            ("pick(b1)", "place(b1)", "pick(target)", "place(target)"),
        ]
    )


def test_reject_does_not_block_longer_plans_with_the_same_prefix():
    """A rejected skeleton of length H leaves longer plans that extend it available."""
    problem, task = _task(("target",))
    planner = _planner(task, problem, max_horizon=6)
    first = planner.next_skeleton(time.monotonic() + FAR)
    assert first.names == ("pick(target)", "place(target)")
    planner.reject(first)
    second = planner.next_skeleton(time.monotonic() + FAR)
    # a skeleton ends where the goal is first reached, so the next one is 4 steps long
    assert len(second) == 4
    reached = [all((a in s.state) == v for a, v in task.goal) for s in second.steps]
    assert not any(reached)


def test_op_makespan_is_2x_without_geometry():
    """Symbolically, OP-X with one goal needs two actions; geometry is what makes it 2X."""
    problem = op_problem(5, 1)
    task = ground(problem)
    planner = _planner(task, problem)
    assert len(planner.next_skeleton(time.monotonic() + FAR)) == 2


def test_state_action_block_forces_the_longer_plan():
    """Blocking pick(target) in the start state makes the shortest plan move a blocker first."""
    from tamp_core.feedback import block_state_action

    problem, task = _task(("target",))
    planner = _planner(task, problem)
    first = planner.next_skeleton(time.monotonic() + FAR)
    planner.add_constraints([block_state_action(task, first.steps[0])])
    second = planner.next_skeleton(time.monotonic() + FAR)
    assert len(second) == 4 and second.names[0] != "pick(target)"
    assert len(second) == bfs_length(task, [block_state_action(task, first.steps[0])], 10)


def test_horizon_scoped_block_expires_at_longer_horizons():
    """The baseline's block holds at every step of its own horizon, and not beyond it."""
    from tamp_core.feedback import block_state_action

    problem, task = _task(("target",))
    planner = _planner(task, problem)
    first = planner.next_skeleton(time.monotonic() + FAR)
    block = block_state_action(task, first.steps[0], horizon=len(first))
    planner.add_constraints([block])
    longer = []
    while (sk := planner.next_skeleton(time.monotonic() + FAR)) is not None and len(sk) == 4:
        longer.append(sk.names)
        planner.reject(sk)
    # at the longer horizon the blocked pair (pick(target) at the start) is used again
    assert longer and any(names[0] == "pick(target)" for names in longer)


def test_a_huge_min_horizon_is_a_timeout_not_a_hang(monkeypatch):
    """Encoding the longest horizon the options allow (10,000 steps, as many as a plan may
    hold) takes long: the deadline is checked while encoding, before each step, so the planner
    gives up at its deadline (the loop reports ``timeout``). On a fake clock that each encoded
    step moves by 1 s, a deadline 5.5 s away stops the encoding after 6 of the 10,000 steps."""
    import types

    import pytest
    import tamp_planner_smt.planner
    from tamp_planner_smt.planner import MAX_HORIZON

    from tamp_core.roles import PlanningTimeout

    now = [0.0]
    clock = types.SimpleNamespace(monotonic=lambda: now[0])
    monkeypatch.setattr(tamp_planner_smt.planner, "time", clock)
    problem, task = _task(("target",))
    options = SmtOptions(min_horizon=MAX_HORIZON, max_horizon=MAX_HORIZON)
    planner = SmtPlanner(problem, task, options, 0)
    encode = planner._encode_step

    def encode_for_a_second(t: int) -> None:
        assert t < 100, "the encoding went on past the deadline"
        encode(t)
        now[0] += 1.0

    monkeypatch.setattr(planner, "_encode_step", encode_for_a_second)
    with pytest.raises(PlanningTimeout):
        planner.next_skeleton(5.5)
    assert planner._steps == 6


@pytest.mark.parametrize(
    ("remaining_s", "timeout_ms"),
    [(1e9, 2**32 - 1), (2**32 / 1000 + 1, 2**32 - 1), (4294967.294, 2**32 - 2), (12.3456, 12345)],
)
def test_z3s_timeout_is_clamped_to_32_bit_milliseconds(monkeypatch, remaining_s, timeout_ms):
    """z3's ``timeout`` is an unsigned 32-bit number of milliseconds: a deadline further than
    its 49.7 days (a timeout of a billion seconds) is given as the largest it takes, and a
    nearer one as the milliseconds left (on a fake clock, so exactly)."""
    import types

    import tamp_planner_smt.planner
    from tamp_planner_smt.planner import Z3_MAX_TIMEOUT_MS

    assert Z3_MAX_TIMEOUT_MS == 4_294_967_295
    monkeypatch.setattr(
        tamp_planner_smt.planner, "time", types.SimpleNamespace(monotonic=lambda: 0.0)
    )
    problem, task = _task(("target",))
    planner = _planner(task, problem, max_horizon=4)
    z3_solver = planner._solver.z3
    given: list[tuple[str, object]] = []
    real_set = z3_solver.set

    def spy(*args):
        given.append(args)
        return real_set(*args)

    monkeypatch.setattr(z3_solver, "set", spy)
    assert len(planner.next_skeleton(remaining_s)) == 2
    timeouts = [value for name, value in given if name == "timeout"]
    assert timeouts and set(timeouts) == {timeout_ms}


def test_min_horizon_above_max_horizon_names_the_option():
    import pytest

    from tamp_core.roles import OptionError

    problem, task = _task(("target",))
    with pytest.raises(OptionError) as err:
        SmtPlanner(problem, task, SmtOptions(min_horizon=5, max_horizon=4), 0)
    assert err.value.option == "min_horizon"


@pytest.mark.parametrize("size, t", [(3, 1), (3, 4), (5, 7)])
def test_a_renamed_step_is_the_pysmt_encoding_of_that_step(size, t):
    """z3's renaming of step 0's transition (what the planner asserts at step ``t``) is
    equivalent to PySMT's own encoding of the transition at ``t``, converted: z3 proves
    that the two differ nowhere (and both mention the same symbols of t and t + 1)."""
    import z3

    problem = op_problem(size, 0)
    planner = _planner(ground(problem), problem)
    z3_solver = planner._solver.z3
    asserted = z3.Solver(ctx=z3_solver.ctx)
    planner._solver.z3 = asserted  # collect what the planner asserts
    planner._encode_transition(0)
    planner._encode_transition(t)
    renamed = asserted.assertions()[-1]
    pysmt = planner._solver.converter.convert(planner._fm.And(planner._transition(t)))
    names = {str(d) for d in _symbols(renamed)}
    assert names == {str(d) for d in _symbols(pysmt)}
    assert any(n.endswith(f"@{t + 1}") for n in names) and not any(n.endswith("@0") for n in names)
    check = z3.Solver(ctx=z3_solver.ctx)
    check.add(renamed != pysmt)
    assert check.check() == z3.unsat


def _symbols(term) -> set:
    """The constants of a z3 term."""
    import z3

    out, stack = set(), [term]
    while stack:
        e = stack.pop()
        if z3.is_const(e) and e.decl().kind() == z3.Z3_OP_UNINTERPRETED:
            out.add(e)
        stack.extend(e.children())
    return out
