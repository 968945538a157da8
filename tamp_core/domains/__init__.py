"""Shipped PDDL domains, the PDDL problem written for a :class:`Problem`, and their grounding.

Reading and grounding are :mod:`tamp_core.domains.strips`'s, for the STRIPS fragment the
shipped domains are written in, with unified-planning's semantics: the tests hold its ground
actions to unified-planning's grounder, so they are the ones a standard planner would see (and
a solve imports no planning library, see that module for why). What the rest of the framework
needs from a ground action is small: its literals, and which object it grasps or releases at
which abstract location; :func:`interpret` reads that off the action's effects.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from importlib import resources
from pathlib import Path
from typing import Literal

from tamp_core.domains import strips
from tamp_core.errors import InputError
from tamp_core.model import Problem
from tamp_core.model.problem import SHIPPED, STACKING

Literal_ = tuple[str, bool]
"""A ground atom such as ``"at(a, start)"`` and the truth value asked of it."""

ON_PREFIX = "on "
"""An abstract location ``"on U"``: standing on object ``U`` (stacking domains)."""


def on_location(support: str) -> str:
    return f"{ON_PREFIX}{support}"


def support_in(location: str) -> str | None:
    """``U`` for the location ``"on U"``; None for a location on the table."""
    return location[len(ON_PREFIX) :] if location.startswith(ON_PREFIX) else None


@dataclass(frozen=True)
class GroundAction:
    """A ground action: ``pick(a)`` with its precondition and effect literals."""

    name: str
    schema: str
    args: tuple[str, ...]
    pre: tuple[Literal_, ...]
    effects: tuple[Literal_, ...]


@dataclass(frozen=True)
class ActionRole:
    """What an action does geometrically: grasp or release ``object`` at ``location``."""

    object: str
    kind: Literal["grasp", "release"]
    location: str


@dataclass(frozen=True)
class GroundedTask:
    """A grounded planning task: atoms, initial state, goal and ground actions."""

    atoms: tuple[str, ...]
    init: frozenset[str]
    goal: tuple[Literal_, ...]
    actions: tuple[GroundAction, ...]
    domain_file: Path
    problem_text: str
    fixed: frozenset[str] = frozenset()
    """The fixed obstacles (``movable: false``): in no atom, always where they start."""
    region_goals: frozenset[str] = frozenset()
    """Objects whose goal is a region: their ``goal`` is a pose the grounder chooses, as it
    chooses a buffer's, not a fixed place."""

    def action(self, name: str) -> GroundAction:
        return self._by_name()[name]

    def has_action(self, name: str) -> bool:
        return name in self._by_name()

    @cache  # noqa: B019 - a task is immutable and lives as long as its solve
    def _by_name(self) -> dict[str, GroundAction]:
        return {a.name: a for a in self.actions}


def domain_file(name: str, source: str = "<problem>") -> Path:
    """The path of a shipped domain, or a clear error naming the field."""
    if name not in SHIPPED:
        raise InputError(
            source, "domain", f"unknown domain {name!r}; shipped: {', '.join(SHIPPED)}"
        )
    return Path(str(resources.files("tamp_core.domains").joinpath(f"{name}.pddl")))


PDDL_PREFIX = "obj-"
"""Prefixed to every object's name in the PDDL problem, so that no object name (``goal``,
``at``, ``pick``, ...) can clash with a symbol of the domain, whose symbols never start so."""


def pddl_name(name: str) -> str:
    """The PDDL name of the problem's object ``name``."""
    return PDDL_PREFIX + name


def object_name(pddl: str) -> str:
    """The object a PDDL name stands for, or the name itself for a domain constant (``goal``):
    the inverse of :func:`pddl_name`, used wherever a PDDL name comes back."""
    return pddl.removeprefix(PDDL_PREFIX)


def problem_pddl(problem: Problem) -> str:
    """The PDDL problem: every object at its start (or on its support), goals at `goal`.

    A stacking domain also gets ``clear``, the initial stacks (``init-on``, static) and the
    goal's stacking order (``goal-on``, static, and ``on`` atoms in the goal). Objects have
    their :func:`pddl_name`; everything read back from the PDDL is in the problem's names.

    A fixed obstacle (``movable: false``) is left out: no action can name it, so the task
    planner never picks it and a plan that names it is not a plan of the domain, while every
    geometric check still sees it. A region goal reads as any goal does (``at o goal``): the
    place behind ``goal`` is the grounder's business.
    """
    n = pddl_name
    items = [o for o in problem.objects if o.movable]
    below = problem.start_supports
    init = ["(handempty)"]
    init += [
        f"(at {n(o.name)} start)" if o.name not in below else f"(on {n(o.name)} {n(below[o.name])})"
        for o in items
    ]
    init += [f"(has-goal {n(g.bottom)})" for g in problem.goals]
    goals = [f"(at {n(g.bottom)} goal)" for g in problem.goals]
    if problem.domain in STACKING:
        carried = set(below.values())
        init += [f"(clear {n(o.name)})" for o in items if o.name not in carried]
        init += [f"(init-on {n(a)} {n(b)})" for a, b in below.items()]
        init += [f"(goal-on {n(a)} {n(b)})" for a, b in problem.goal_supports.items()]
        goals += [f"(on {n(a)} {n(b)})" for a, b in problem.goal_supports.items()]
    goal = " ".join(goals)
    names = " ".join(n(o.name) for o in items)
    return (
        f"(define (problem {problem.name})\n  (:domain {problem.domain})\n"
        f"  (:objects {names} - item)\n  (:init {' '.join(init)})\n"
        f"  (:goal (and {goal})))\n"
    )


@cache
def shipped_domain(name: str) -> strips.Domain:
    """The shipped domain ``name``, read once per process."""
    return strips.load_domain(domain_file(name))


def read(problem: Problem, text: str | None = None) -> strips.Task:
    """The lifted PDDL task of ``problem``: its shipped domain and ``text``, its PDDL problem
    (default: :func:`problem_pddl`)."""
    text = problem_pddl(problem) if text is None else text
    return strips.read_problem(shipped_domain(problem.domain), text, f"<problem {problem.name}>")


def ground(problem: Problem) -> GroundedTask:
    """Ground the problem's domain (:mod:`tamp_core.domains.strips`, with unified-planning's
    semantics; the tests hold it to unified-planning's own grounder)."""
    text = problem_pddl(problem)
    lifted = read(problem, text)
    actions = []
    for act in strips.ground_all(lifted):
        args = tuple(object_name(a) for a in act.args)
        pre = tuple((_atom(atom), value) for atom, value in act.pre)
        effects = tuple((_atom(atom), value) for atom, value in act.effects)
        name = f"{act.schema}({', '.join(args)})"
        actions.append(GroundAction(name, act.schema, args, pre, effects))
    atoms = tuple(sorted(_atom(atom) for atom in strips.all_atoms(lifted)))
    init = frozenset(_atom(atom) for atom in lifted.init)
    goal = tuple(sorted((_atom((p, args)), value) for p, args, value in lifted.goal))
    # sorted: the SMT planner's search (so its plans) must not depend on the order of schemas
    actions.sort(key=lambda a: a.name)
    regions = frozenset(g.bottom for g in problem.goals if g.region is not None)
    path = domain_file(problem.domain)
    return GroundedTask(atoms, init, goal, tuple(actions), path, text, problem.fixed, regions)


def _atom(atom: tuple[str, tuple[str, ...]]) -> str:
    """A ground atom such as ``at(b3, start)``, in the problem's object names."""
    return strips.atom_text(atom[0], atom[1], object_name)


def interpret(action: GroundAction) -> ActionRole:
    """Read off a ground action which object it grasps or releases, and where."""
    obj = action.args[0]
    holding = f"holding({obj})"
    kind: Literal["grasp", "release"] | None = None
    for atom, value in action.effects:
        if atom == holding:
            kind = "grasp" if value else "release"
    if kind is None:
        raise ValueError(f"{action.name} neither grasps nor releases {obj}")
    literals = action.pre if kind == "grasp" else action.effects
    for atom, value in literals:
        location = location_in(atom, obj)
        if value and location is not None:
            return ActionRole(obj, kind, location)
    raise ValueError(f"{action.name} names no location of {obj}")


def location_in(atom: str, obj: str) -> str | None:
    """The location ``L`` if ``atom`` is ``at(obj, L)``, ``"on U"`` if it is ``on(obj, U)``,
    else None."""
    for head in (f"at({obj}, ", f"on({obj}, "):
        if atom.startswith(head):
            name = atom[len(head) : -1]
            return name if head[0] == "a" else on_location(name)
    return None


def location_atom(obj: str, location: str) -> str:
    """The atom that says ``obj`` is at ``location``: the inverse of :func:`location_in`."""
    support = support_in(location)
    return f"at({obj}, {location})" if support is None else f"on({obj}, {support})"
