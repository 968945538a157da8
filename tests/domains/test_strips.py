"""The STRIPS reader, grounder and replay of tamp_core.domains.strips, held to unified-planning.

unified-planning is the reference: its ``up_grounder`` must give exactly the task
:func:`tamp_core.domains.ground` gives (atoms, initial state, goal, every ground action with its
literals in order), and its ``sequential_plan_validator`` must agree with the validator's
replay (:func:`tamp_core.validate.validate`, rule ``symbolic``) on random action sequences.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tamp_core.domains import (
    GroundAction,
    GroundedTask,
    domain_file,
    ground,
    object_name,
    pddl_name,
    problem_pddl,
    strips,
)
from tamp_core.model import Problem
from tamp_core.roles import generate_problem
from tamp_core.testing import op_problem, problem
from tests.regions import region_problem

up = pytest.importorskip("unified_planning.shortcuts")


def up_parse(p: Problem):
    """The lifted unified-planning problem of ``p``."""
    from unified_planning.io import PDDLReader

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "problem.pddl"
        path.write_text(problem_pddl(p))
        return PDDLReader().parse_problem(str(domain_file(p.domain)), str(path))


def _up_atom(fluent) -> str:
    args = ", ".join(object_name(str(a)) for a in fluent.args)
    return f"{fluent.fluent().name}({args})" if fluent.args else fluent.fluent().name


def _up_literals(expr) -> list[tuple[str, bool]]:
    if expr.is_and():
        return [lit for arg in expr.args for lit in _up_literals(arg)]
    if expr.is_not() and expr.arg(0).is_fluent_exp():
        return [(_up_atom(expr.arg(0)), False)]
    assert expr.is_fluent_exp(), expr
    return [(_up_atom(expr), True)]


def up_ground(p: Problem) -> GroundedTask:
    """The task as unified-planning's grounder gives it (what tamp-core ran before)."""
    from unified_planning.engines import CompilationKind
    from unified_planning.plans import ActionInstance

    up.get_environment().credits_stream = None
    lifted = up_parse(p)
    with up.Compiler(name="up_grounder") as compiler:
        result = compiler.compile(lifted, CompilationKind.GROUNDING)
    grounded = result.problem
    actions = []
    for act in grounded.actions:
        instance = result.map_back_action_instance(ActionInstance(act))
        args = tuple(object_name(str(a)) for a in instance.actual_parameters)
        pre = tuple(lit for c in act.preconditions for lit in _up_literals(c))
        effects = []
        for e in act.effects:
            assert e.condition.is_true()
            effects.append((_up_atom(e.fluent), e.value.bool_constant_value()))
        name = f"{instance.action.name}({', '.join(args)})"
        actions.append(GroundAction(name, instance.action.name, args, pre, tuple(effects)))
    values = grounded.initial_values
    atoms = tuple(sorted(_up_atom(f) for f in values))
    init = frozenset(_up_atom(f) for f, v in values.items() if v.bool_constant_value())
    goal = tuple(sorted(lit for g in grounded.goals for lit in _up_literals(g)))
    actions.sort(key=lambda a: a.name)
    regions = frozenset(g.bottom for g in p.goals if g.region is not None)
    return GroundedTask(
        atoms,
        init,
        goal,
        tuple(actions),
        domain_file(p.domain),
        problem_pddl(p),
        p.fixed,
        regions,
    )


CASES = [
    ("op", 3, 0, None),
    ("op", 5, 2, None),
    ("op", 8, 1, "circle"),
    ("chess", None, 0, None),
    ("tower", None, 0, None),
    ("tower", None, 3, None),
    ("rearrange", 6, 0, None),
]


def _generated(family: str, size: int | None, seed: int, shape: str | None) -> Problem:
    from tamp_core.plugins import load_registry

    fam = load_registry().get("family", family)()
    density = None if fam.densities is None else fam.densities[0]
    return generate_problem(fam, size, seed, shape or fam.shapes[0], density)


@pytest.mark.parametrize(("family", "size", "seed", "shape"), CASES)
def test_the_task_is_unified_plannings(family, size, seed, shape):
    p = _generated(family, size, seed, shape)
    mine, theirs = ground(p), up_ground(p)
    assert mine.atoms == theirs.atoms
    assert mine.init == theirs.init
    assert mine.goal == theirs.goal
    assert [a.name for a in mine.actions] == [a.name for a in theirs.actions]
    assert mine == theirs


def test_a_region_goal_and_a_fixed_obstacle_ground_as_unified_planning_does():
    p = region_problem()
    assert ground(p) == up_ground(p)


def _sequences(task: GroundedTask):
    """Action names of ``task`` in random order, with a typo now and then."""
    names = [a.name for a in task.actions]
    return st.lists(st.sampled_from(names), max_size=12)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_the_replay_agrees_with_unified_plannings_validator(data):
    """On random sequences of actions, applicable where unified-planning's validator says so,
    and reaching the goal where it says so."""
    from unified_planning.plans import ActionInstance, SequentialPlan

    p = data.draw(st.sampled_from([op_problem(3, 0), problem("tower", None, 0)]))
    task = ground(p)
    names = data.draw(_sequences(task))
    lifted = strips_task(p)
    state = lifted.init
    mine: int | None = None  # the first inapplicable step, or None
    for i, name in enumerate(names):
        schema, args = _split(name)
        pddl_args = tuple(pddl_name(a) for a in args)
        if not strips.applicable(lifted.domain.actions[schema], pddl_args, state):
            mine = i
            break
        state = strips.apply(lifted.domain.actions[schema], pddl_args, state)
    reached = mine is None and strips.holds(lifted, state)

    up_problem = up_parse(p)
    instances = [
        ActionInstance(
            up_problem.action(_split(n)[0]),
            [up_problem.object(pddl_name(a)) for a in _split(n)[1]],
        )
        for n in names
    ]
    up.get_environment().credits_stream = None
    with up.PlanValidator(name="sequential_plan_validator") as validator:
        result = validator.validate(up_problem, SequentialPlan(instances))
    if result.status.name == "VALID":
        assert reached, names
    elif result.inapplicable_action is not None:
        assert mine == len(result.trace) - 1, names
    else:
        assert mine is None and not reached, names


def strips_task(p: Problem) -> strips.Task:
    from tamp_core.domains import read

    return read(p)


def _split(name: str) -> tuple[str, tuple[str, ...]]:
    schema, _, rest = name.partition("(")
    return schema, tuple(a.strip() for a in rest.rstrip(")").split(",") if a.strip())


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("(define (domain d) (:requirements :adl))", "requirement ':adl' is outside"),
        (
            "(define (domain d) (:predicates (p ?x))\n (:action a :parameters (?x)"
            " :precondition (or (p ?x)) :effect (p ?x)))",
            "<d>:2:",
        ),
        ("(define (domain d) (:predicates (p))", "'(' is never closed"),
        (
            "(define (domain d) (:predicates (p)) (:action a :parameters () :effect (q)))",
            "undefined predicate 'q'",
        ),
        (
            "(define (domain d) (:predicates (p ?x)) (:action a :parameters () :effect (p)))",
            "'p' takes 1 arguments, given 0",
        ),
        ("(define (domain d) (:predicates p))", "<d>:1:33: expected (PREDICATE"),
    ],
)
def test_pddl_outside_the_fragment_is_refused_with_where(text, message):
    with pytest.raises(strips.PddlError, match=message.replace("(", r"\(")):
        strips.read_domain(text, "<d>")


def test_the_shipped_domains_read():
    for name in ("op", "tower"):
        domain = strips.load_domain(domain_file(name))
        assert {"pick", "place", "place-buffer", "pick-buffer"} <= set(domain.actions)
        assert "has-goal" in domain.static
