"""The tower domain: its grounding, what its actions mean geometrically, and stack plans."""

from __future__ import annotations

import time

import pytest
from tamp_planner_smt.planner import SmtOptions, SmtPlanner

from tamp_core.domains import (
    SHIPPED,
    ground,
    interpret,
    location_atom,
    location_in,
    problem_pddl,
)
from tamp_core.families.tower import TowerFamily
from tamp_core.feedback import Constraint
from tests.conftest import op_problem
from tests.plugins.planners.smt.test_planner import bfs_length

FAR = 1e9


@pytest.fixture(scope="module")
def problem():
    return TowerFamily().generate(None, 0)


@pytest.fixture(scope="module")
def task(problem):
    return ground(problem)


def test_shipped():
    assert "tower" in SHIPPED


def test_pddl_problem_has_the_stacks(problem):
    """Objects appear under their PDDL names (``obj-t3``), which no domain symbol can be."""
    text = problem_pddl(problem).replace("obj-", "")
    for atom in ("(on t3 t2)", "(on o5 o4)", "(init-on t3 t2)", "(goal-on t2 t1)", "(clear t3)"):
        assert atom in text
    assert "(clear t2)" not in text and "(at t3 start)" not in text
    assert "(:goal (and (at t1 goal) (on t2 t1) (on t3 t2)))" in text


def test_the_op_problem_is_unchanged():
    text = problem_pddl(op_problem(3, 0))
    assert "clear" not in text and "(at obj-target start)" in text


def test_stacking_is_restricted_to_the_goal_and_to_initial_stacks(task):
    """STACK only builds the goal tower, UNSTACK only takes the initial stacks apart, PLACE
    only puts the tower's bottom at its goal (static predicates prune the rest)."""
    names = {a.name for a in task.actions}
    assert {n for n in names if n.startswith("stack(")} == {"stack(t2, t1)", "stack(t3, t2)"}
    assert {n for n in names if n.startswith("unstack(")} == {"unstack(t3, t2)", "unstack(o5, o4)"}
    assert {n for n in names if n.startswith("place(")} == {"place(t1)"}


@pytest.mark.parametrize(
    ("name", "kind", "location"),
    [
        ("stack(t2, t1)", "release", "on t1"),
        ("unstack(t3, t2)", "grasp", "on t2"),
        ("pick(t2)", "grasp", "start"),
        ("place(t1)", "release", "goal"),
        ("place-buffer(t3)", "release", "buffer"),
        ("pick-buffer(t3)", "grasp", "buffer"),
    ],
)
def test_interpret_reports_stacking_as_grasp_and_release(task, name, kind, location):
    role = interpret(task.action(name))
    assert (role.object, role.kind, role.location) == (name.split("(")[1][:2], kind, location)


def test_location_atoms_round_trip():
    assert location_in("on(t3, t2)", "t3") == "on t2"
    assert location_atom("t3", "on t2") == "on(t3, t2)"
    assert location_atom("t3", "buffer") == "at(t3, buffer)"
    assert location_in("on(t2, t1)", "t3") is None


def test_the_planner_finds_stack_plans(problem, task):
    """The symbolic optimum is 8 (obstacles aside): t1 to the goal; t3 off t2 to a buffer and
    back once t2 is on t1. The SMT planner's first skeleton has that length, BFS agrees."""
    planner = SmtPlanner(problem, task, SmtOptions(max_horizon=16), seed=0)
    skeleton = planner.next_skeleton(time.monotonic() + FAR)
    assert skeleton is not None and len(skeleton) == 8 == bfs_length(task, [], 8)
    names = skeleton.names
    assert "stack(t2, t1)" in names and "stack(t3, t2)" in names and "unstack(t3, t2)" in names
    assert names.index("unstack(t3, t2)") < names.index("pick(t2)") < names.index("stack(t2, t1)")


def test_constraints_on_stacked_locations_prune(problem, task):
    """A feedback constraint phrased with an ``on`` location forbids the action there."""
    planner = SmtPlanner(problem, task, SmtOptions(max_horizon=16), seed=0)
    literal = (location_atom("o5", "on o4"), True)
    planner.add_constraints([Constraint(frozenset([literal]), "pick(t1)")])
    skeleton = planner.next_skeleton(time.monotonic() + FAR)
    assert skeleton is not None and "unstack(o5, o4)" in skeleton.names
    assert skeleton.names.index("unstack(o5, o4)") < skeleton.names.index("pick(t1)")


@pytest.mark.slow
def test_a_100_object_tower_grounds_in_about_3_s(problem):
    """The most objects a problem may have (100), in the tower domain, whose ``on`` atoms are
    one per pair: grounding builds at most 4 n^2 atoms and 4 n actions (3 n^2 + 7 n + 1 and
    3 n + 3 here), and takes about 2 s of CPU on the 2-core machine (the docs say about 3 s);
    30 s of CPU (``time.process_time``) is the bound."""
    from tamp_core.model import problem_from_dict

    n = 100
    doc = problem.model_dump(mode="json", exclude_none=True)
    doc["table"] = {"center": [0.45, 0.0], "size": [1.2, 1.2]}
    box = {"type": "box", "size": [0.04, 0.04, 0.04]}
    doc["objects"] = [
        {
            "name": f"b{i}",
            "shape": box,
            "start": [-0.1 + 0.11 * (i % 10), -0.55 + 0.11 * (i // 10), 0],
        }
        for i in range(n)
    ]
    doc["goals"] = [{"stack": ["b0", "b1", "b2"], "pose": [0.45, 0.55, 0.0]}]
    hundred = problem_from_dict(doc)
    assert len(hundred.objects) == n
    started = time.process_time()
    task = ground(hundred)
    assert time.process_time() - started < 30.0
    assert len(task.atoms) <= 4 * n**2 and len(task.actions) <= 4 * n
    assert {"stack(b1, b0)", "stack(b2, b1)"} <= {a.name for a in task.actions}
