"""Incremental SMT planning over a growing horizon (the task planner of Dantam et al.).

The encoding is sequential: one action per step, preconditions and effects as implications,
explanatory frame axioms. Steps are added to one solver as the horizon grows and never
retracted; the goal at horizon ``H`` is switched on by an assumption literal ``goal@H``, so a
horizon that is unsatisfiable is left behind without rebuilding anything, and plans come
shortest first.

Feedback constraints ``(l_1 & ... & l_n) -> not a`` hold at every step: they are asserted for
each step already encoded and for every step added later. A constraint scoped to one horizon
(the baseline's blocked state-action pairs) is guarded by ``goal@H`` like a rejected skeleton. A rejected skeleton is blocked only
at its own horizon (guarded by ``goal@H``), so its prefixes stay available to longer plans.

A stay constraint (:class:`tamp_core.constraints.StayConstraint`) uses auxiliary atoms per
stay atom, literal and state, ``seen[during|literal]f@t``: forced true where the stay holds and
the literal does, or where the stay holds and it was true one state before; all of a stay's
true in one state is forbidden. With several stays, each literal also has a backward mark
(``…b@t``), carried from later states of the stay, and the stays holding together with every
literal marked either way is forbidden. The marks depend on the stay atom and the literal
only, so every constraint that has a pair shares its marks.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Sequence
from typing import Any

from pydantic import BaseModel, ConfigDict, Field
from pysmt.environment import Environment
from pysmt.exceptions import NoSolverAvailableError, SolverReturnedUnknownResultError
from pysmt.fnode import FNode
from pysmt.typing import BOOL

from tamp_core.constraints import Constraint, Feedback, StayConstraint
from tamp_core.domains import GroundedTask, Literal_
from tamp_core.model import Problem
from tamp_core.roles import OptionError, PlanningTimeout, TaskPlanner
from tamp_core.skeleton import Skeleton
from tamp_planner_smt.guide import Guide, Places
from tamp_planner_smt.horizon import (
    OneHand,
    action_landmarks,
    default_max_horizon,
    goal_releases,
    learnt_dependencies,
    learnt_extra_steps,
)

Z3_MAX_TIMEOUT_MS = 2**32 - 1
"""z3's ``timeout`` parameter is an unsigned 32-bit number of milliseconds (49.7 days)."""


def _interruptible(z3_solver, check: Callable[[], bool]) -> bool:
    """Run a z3 ``check`` so that SIGINT keeps the meaning Python gives it.

    z3 would install a SIGINT handler of its own during a check (its ``ctrl_c`` parameter, off
    here), even when SIGINT is ignored (``nohup``, background jobs): an ignored signal then
    stopped the check as if its time were up. Instead the check runs in a worker thread while
    this thread waits, so Python's own handling applies: an ignored SIGINT does nothing, and a
    Ctrl-C raises KeyboardInterrupt here at once, which interrupts z3 (``Z3_interrupt``, made
    for calls from another thread) and goes on up once the check has returned.
    """
    outcome: dict[str, object] = {}

    def run() -> None:
        try:
            outcome["sat"] = check()
        except BaseException as err:  # noqa: BLE001 - handed over to the waiting thread
            outcome["error"] = err

    worker = threading.Thread(target=run, name="z3-check", daemon=True)
    worker.start()
    try:
        while worker.is_alive():
            worker.join(0.25)
    except BaseException:
        z3_solver.ctx.interrupt()
        worker.join()
        raise
    if "error" in outcome:
        raise outcome["error"]  # type: ignore[misc]
    return bool(outcome["sat"])


def _private_z3_context(solver, env: Environment) -> None:
    """Give a PySMT z3 solver a z3 context of its own.

    z3 orders its search by term identity, and terms of the global context are numbered in the
    order any code in the process created them: without this, a plan would depend on what was
    solved before it in the same process.
    """
    import z3
    from pysmt.solvers.z3 import Z3Converter

    ctx = z3.Context()
    solver.z3 = z3.Solver(ctx=ctx)
    solver.converter = Z3Converter(env, z3_ctx=ctx)


Template = tuple[Any, list[tuple[Any, Callable[[str, int], str], str, int]]]
"""The transition at step 0 as z3's term, and each of its symbols with its naming function,
what it names and its offset from the step."""


def atom_name(atom: str, t: int) -> str:
    """The symbol of ``atom`` in state ``t``."""
    return f"{atom}@{t}"


def action_name(action: str, t: int) -> str:
    """The symbol of ``action`` taken at step ``t``."""
    return f"{action}#{t}"


EMPTY = object()
"""The guide's answer when its complete search proves a horizon has no plan."""


MAX_HORIZON = 10_000
"""The longest skeleton an option may ask for: a plan holds at most 10,000 actions
(docs/formats.md), so a longer horizon could never become one."""


class SmtOptions(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    solver: str = Field(default="z3", description="PySMT solver name")
    max_horizon: int | None = Field(
        default=None,
        ge=0,
        le=MAX_HORIZON,
        description="the longest skeleton tried; default: four actions per object (at least "
        "40 and at least the lower bound)",
    )
    min_horizon: int = Field(
        default=0,
        ge=0,
        le=MAX_HORIZON,
        description="the shortest skeleton tried (the search starts at the larger of this and "
        "the landmark lower bound)",
    )
    guide: bool = Field(
        default=True,
        description="at each horizon from the proven lower bound, first search the moves under "
        "the learnt constraints (guide.py): its plan is checked by z3, and a search that runs "
        "out of states proves the horizon empty (needs a one-hand task with landmarks)",
    )
    landmarks: bool = Field(
        default=True,
        description="start at the action-landmark lower bound on the plan length; off: at "
        "min_horizon, proving every shorter horizon unsatisfiable",
    )


class SmtPlanner(TaskPlanner[SmtOptions]):
    name = "smt"
    complete = True  # z3 (or the guide's complete search) proves each horizon empty
    stays = True

    def __init__(self, problem: Problem, task: GroundedTask, options: SmtOptions, seed: int):
        super().__init__(problem, task, options, seed)
        self.max_horizon = (
            default_max_horizon(task, len(problem.objects))
            if options.max_horizon is None
            else options.max_horizon
        )
        if options.min_horizon > self.max_horizon:
            raise OptionError(
                "min_horizon",
                f"{options.min_horizon} is above max_horizon ({self.max_horizon})",
            )
        # a PySMT environment of its own: formulas (and so z3's search and the plans found)
        # must not depend on what other planners created earlier in the same process
        self._env = Environment()
        self._fm = self._env.formula_manager
        try:
            self._solver = self._env.factory.Solver(name=options.solver)
            if options.solver == "z3":
                _private_z3_context(self._solver, self._env)
        except NoSolverAvailableError:
            raise OptionError(
                "solver", f"no PySMT solver named {options.solver!r} is installed"
            ) from None
        self._constraints: list[Feedback] = []
        self._stays: list[StayConstraint] = []
        self._pairs: dict[tuple[str, Literal_, str], None] = {}
        """The stay marks encoded: (``during``, literal, way), shared by every stay
        constraint that has them."""
        self._steps = 0  # number of encoded transitions
        self._landmarks = action_landmarks(task) if options.landmarks else []
        self._hand = OneHand.of(task) if options.landmarks else None
        self._even = self._hand is not None and self._hand.even_only(task)
        self._lower = len(self._landmarks)
        self._dependencies: dict[str, set[str]] | None = None
        releases = goal_releases(self._hand, self._landmarks) if self._hand else None
        self._guide = (
            Guide(task, self._hand, releases, _places(problem))
            if self._hand is not None and releases is not None and options.guide
            else None
        )
        self._guide_trusted = True
        self._horizon = max(options.min_horizon, self._lower)
        self._goal_lits: dict[int, FNode] = {}
        self._template: Template | None = None
        """With z3: the transition at step 0 as z3's term, and its symbols, each with how it is
        named, what it names and its offset from the step (0 or 1) (:meth:`_encode_transition`)."""
        self._assert_init()

    # ----------------------------------------------------------------- symbols
    def _atom(self, atom: str, t: int) -> FNode:
        return self._fm.Symbol(atom_name(atom, t), BOOL)

    def _act(self, action: str, t: int) -> FNode:
        return self._fm.Symbol(action_name(action, t), BOOL)

    def _literal(self, lit: Literal_, t: int) -> FNode:
        atom, value = lit
        return self._atom(atom, t) if value else self._fm.Not(self._atom(atom, t))

    # ----------------------------------------------------------------- encoding
    def _assert_init(self) -> None:
        for atom in self.task.atoms:
            self._solver.add_assertion(self._literal((atom, atom in self.task.init), 0))

    def _encode_step(self, t: int) -> None:
        """The transition from state t to state t+1, with every known constraint at t."""
        add = self._solver.add_assertion
        self._encode_transition(t)
        for c in self._constraints:
            if isinstance(c, Constraint) and c.horizon is None:
                add(self._constraint_at(c, t))
        for during, lit, way in self._pairs:
            add(self._mark_at(during, lit, way, t + 1))
        for stay in self._stays:
            add(self._stay_at(stay, t + 1))
        self._steps = t + 1

    def _transition(self, t: int) -> list[FNode]:
        """The transition from state t to state t+1: exactly one action, each action's
        preconditions at t and effects at t+1, and no atom changing without an action that
        changes it (the frame axioms)."""
        fm, acts = self._fm, self.task.actions
        out = [fm.ExactlyOne(self._act(a.name, t) for a in acts) if acts else fm.FALSE()]
        adders: dict[str, list[FNode]] = {atom: [] for atom in self.task.atoms}
        deleters: dict[str, list[FNode]] = {atom: [] for atom in self.task.atoms}
        for a in acts:
            var = self._act(a.name, t)
            pre = [self._literal(lit, t) for lit in a.pre]
            post = [self._literal(lit, t + 1) for lit in a.effects]
            out.append(fm.Implies(var, fm.And(pre + post)))
            for atom, value in a.effects:
                (adders if value else deleters)[atom].append(var)
        for atom in self.task.atoms:
            now, nxt = self._atom(atom, t), self._atom(atom, t + 1)
            out.append(fm.Implies(fm.And(fm.Not(now), nxt), fm.Or(adders[atom])))
            out.append(fm.Implies(fm.And(now, fm.Not(nxt)), fm.Or(deleters[atom])))
        return out

    def _encode_transition(self, t: int) -> None:
        """Assert :meth:`_transition` at ``t``. With z3 the transition is built and converted
        once, at step 0, and each later step is z3's renaming of it (``z3.substitute``, in
        C++): every step is the same formula over other symbols, and PySMT's walks (type
        checks, conversion) of each step's few hundred nodes were most of the task planner's
        time on OP-3 … OP-5. The terms are z3's constants of the symbols' own names, which is
        what PySMT's converter makes of them, so models and assumptions are unchanged."""
        z3_solver = getattr(self._solver, "z3", None)
        if z3_solver is None:
            for formula in self._transition(t):
                self._solver.add_assertion(formula)
            return
        import z3

        ctx = z3_solver.ctx
        if self._template is None:
            term = self._solver.converter.convert(self._fm.And(self._transition(0)))
            named = [(atom_name, atom, k) for k in (0, 1) for atom in self.task.atoms]
            named += [(action_name, a.name, 0) for a in self.task.actions]
            symbols = [(z3.Bool(name(x, k), ctx), name, x, k) for name, x, k in named]
            self._template = (term, symbols)
        term, symbols = self._template
        if t == 0:
            z3_solver.add(term)
            return
        pairs = [(const, z3.Bool(name(x, t + k), ctx)) for const, name, x, k in symbols]
        z3_solver.add(z3.substitute(term, *pairs))

    def _constraint_at(self, c: Constraint, t: int) -> FNode:
        fm = self._fm
        # sorted: the formula, and so the solver's search, must not depend on hash order
        literals = [self._literal(lit, t) for lit in sorted(c.literals)]
        return fm.Implies(fm.And(literals), fm.Not(self._act(c.action, t)))

    def _stay_at(self, stay: StayConstraint, t: int) -> FNode:
        """Stay constraint ``stay`` at state ``t``: its stays holding at once, each with every
        literal of its own marked (seen in the stretch so far, or, with several stays, later
        in it) is forbidden. With one stay, forward marks suffice: they are all true at its
        last state if anywhere."""
        fm = self._fm
        several = len(stay.stays) > 1
        each = []
        for one in stay.stays:
            marks = []
            for lit in sorted(one.seen):
                pair = (one.during, lit)
                seen = self._seen(pair, "f", t)
                marks.append(fm.Or(seen, self._seen(pair, "b", t)) if several else seen)
            each.append(fm.And([self._atom(one.during, t), *marks]))
        return fm.Not(fm.And(each))

    def _encode_marks(self, stay: StayConstraint) -> None:
        """The marks of ``stay``'s literals not yet encoded, at every state so far."""
        for one in stay.stays:
            for lit in sorted(one.seen):
                for way in ("f", "b") if len(stay.stays) > 1 else ("f",):
                    if (one.during, lit, way) not in self._pairs:
                        self._pairs[one.during, lit, way] = None
                        for t in range(self._steps + 1):
                            self._solver.add_assertion(self._mark_at(one.during, lit, way, t))

    def _mark_at(self, during: str, lit: Literal_, way: str, t: int) -> FNode:
        """The mark of ``lit`` in a stay under ``during`` at state ``t``: forced true where both
        hold, and carried along the stay, forward from state ``t - 1`` (``way`` "f") or back
        to it (``b``), but not back from a state where the goal holds (a plan ends at its
        first). The solver leaves a mark false wherever nothing forces it."""
        fm = self._fm
        pair = (during, lit)
        now = self._atom(during, t)
        parts = [fm.Implies(fm.And(now, self._literal(lit, t)), self._seen(pair, way, t))]
        if t > 0 and way == "f":
            before = self._seen(pair, way, t - 1)
            parts.append(fm.Implies(fm.And(now, before), self._seen(pair, way, t)))
        elif t > 0:
            before = fm.And(self._atom(during, t - 1), fm.Not(self._goal_holds(t - 1)))
            parts.append(
                fm.Implies(fm.And(before, self._seen(pair, way, t)), self._seen(pair, way, t - 1))
            )
        return fm.And(parts)

    def _seen(self, pair: tuple[str, Literal_], way: str, t: int) -> FNode:
        during, (atom, value) = pair
        return self._fm.Symbol(f"seen[{during}|{'' if value else '!'}{atom}]{way}@{t}", BOOL)

    def _goal_holds(self, t: int) -> FNode:
        return self._fm.And([self._literal(g, t) for g in self.task.goal])

    def _goal_at(self, h: int) -> FNode:
        """The assumption literal for "the goal is first reached at step h".

        *First*: a skeleton ends where its goal holds, so no plan is padded with actions after
        the goal is reached (one action per step leaves no room for a no-op).
        """
        if h not in self._goal_lits:
            fm = self._fm
            lit = fm.Symbol(f"goal@{h}", BOOL)
            reached = [self._goal_holds(t) for t in range(h + 1)]
            self._solver.add_assertion(
                fm.Implies(lit, fm.And([reached[h]] + [fm.Not(r) for r in reached[:h]]))
            )
            self._landmark_budget(h, lit)
            self._goal_lits[h] = lit
        return self._goal_lits[h]

    def _landmark_budget(self, h: int, goal: FNode) -> None:
        """At horizon ``h``, under ``goal``: every landmark occurs, and the ``h - L`` steps
        left over by the ``L`` landmarks bound both the actions outside them and each
        landmark's repeats.

        Redundant, and sound (each landmark occurs in every plan, at distinct steps), but a
        CDCL solver cannot count: without it, a choice that wastes a step (a buffer at the
        shortest horizon) is refuted only when the goal is missed at the last step, and z3
        took a minute to find any plan for 20 objects. Cardinality constraints are z3's own
        (pseudo-Boolean), so only the z3 back end gets them.
        """
        z3_solver = getattr(self._solver, "z3", None)
        if not self._landmarks or z3_solver is None:
            return
        import z3

        guard = self._solver.converter.convert(goal)
        ctx = z3_solver.ctx

        def act(name: str, t: int):
            # the z3 constant of the action's symbol, by its name: what PySMT's converter
            # makes of it, without a walk of the formula per step and action
            return z3.Bool(action_name(name, t), ctx)

        slack = h - len(self._landmarks)
        if slack < 0:
            z3_solver.add(z3.Not(guard))
            return
        inside: set[str] = set()
        for landmark in self._landmarks:
            inside |= landmark
            steps = [act(a, t) for t in range(h) for a in sorted(landmark)]
            z3_solver.add(z3.Implies(guard, z3.Or(steps)))
            if slack + 1 < len(steps):
                z3_solver.add(z3.Implies(guard, z3.AtMost(*steps, slack + 1)))
        outside = [
            act(a.name, t) for t in range(h) for a in self.task.actions if a.name not in inside
        ]
        if outside and slack < len(outside):
            z3_solver.add(z3.Implies(guard, z3.AtMost(*outside, slack)))

    # ----------------------------------------------------------------- role API
    @property
    def horizon(self) -> int:
        return self._horizon

    def next_skeleton(self, deadline: float) -> Skeleton | None:
        while self._horizon <= self.max_horizon:
            if self._horizon < self._lower or (self._even and self._horizon % 2):
                self._horizon += 1  # provably too short, or odd where every plan is even
                continue
            while self._steps < self._horizon:
                if time.monotonic() > deadline:  # a min_horizon of millions takes hours
                    raise PlanningTimeout
                self._encode_step(self._steps)
            guided = self._guided(deadline)
            if isinstance(guided, Skeleton):
                return guided
            if guided is EMPTY:
                self._horizon += 1  # the guide's complete search found no plan here
                continue
            if self._satisfiable([self._goal_at(self._horizon)], deadline):
                return self._extract(self._horizon)
            self._horizon += 1
        self._horizon = self.max_horizon
        return None

    def _guided(self, deadline: float) -> Skeleton | object | None:
        """The guide's skeleton at the current horizon, when z3 confirms it step by step
        (a shortest one: every shorter horizon is below the proven lower bound or was found
        empty, and constraints added since only remove plans); ``EMPTY`` when the guide's
        complete search proves the horizon has no plan; None: z3 decides."""
        h = self._horizon
        if self._guide is None or h < self._lower:
            return None
        found = self._guide.propose(self._dependencies or {}, self._constraints, h, deadline)
        if found.names is None:
            return EMPTY if found.exhausted and self._guide_trusted else None
        fixed = [self._act(name, t) for t, name in enumerate(found.names)]
        if not self._satisfiable([self._goal_at(h), *fixed], deadline):
            # z3 knows something the guide does not: its proofs are no longer trusted
            self._guide_trusted = False
            return None
        return Skeleton.from_actions(self.task, found.names)

    def _satisfiable(self, assumptions: list[FNode], deadline: float) -> bool:
        remaining = deadline - time.monotonic()
        if remaining <= 0:
            raise PlanningTimeout
        z3 = getattr(self._solver, "z3", None)
        try:
            if z3 is None:
                return bool(self._solver.solve(assumptions))
            z3.set("timeout", min(max(1, int(remaining * 1000)), Z3_MAX_TIMEOUT_MS))
            z3.set("ctrl_c", False)
            return _interruptible(z3, lambda: bool(self._solver.solve(assumptions)))
        except SolverReturnedUnknownResultError:
            raise PlanningTimeout from None

    def _extract(self, h: int) -> Skeleton:
        names = []
        for t in range(h):
            chosen = [
                a.name for a in self.task.actions if self._solver.get_py_value(self._act(a.name, t))
            ]
            names.append(chosen[0])
        return Skeleton.from_actions(self.task, names)

    def add_constraints(self, constraints: Sequence[Feedback]) -> None:
        self._add(constraints)
        # only a per-step proof can be an edge of the dependency graph (not a stay)
        if self._hand is not None and any(
            isinstance(c, Constraint) and c.proof for c in constraints
        ):
            self._dependencies = learnt_dependencies(
                self.task, self._hand, self._landmarks, self._constraints
            )
            extra = learnt_extra_steps(self._dependencies)
            self._lower = max(self._lower, len(self._landmarks) + extra)

    def _add(self, constraints: Sequence[Feedback]) -> None:
        for c in constraints:
            if c in self._constraints:
                continue
            self._constraints.append(c)
            if isinstance(c, StayConstraint):
                self._stays.append(c)
                self._encode_marks(c)
                for t in range(self._steps + 1):
                    self._solver.add_assertion(self._stay_at(c, t))
                continue
            if c.horizon is None:
                for t in range(self._steps):
                    self._solver.add_assertion(self._constraint_at(c, t))
                continue
            while self._steps < c.horizon:
                self._encode_step(self._steps)
            guard = self._goal_at(c.horizon)
            for t in range(c.horizon):
                self._solver.add_assertion(self._fm.Implies(guard, self._constraint_at(c, t)))

    def reject(self, skeleton: Skeleton) -> None:
        if self._guide is not None:
            self._guide.reject(skeleton.names)
        h = len(skeleton)
        chosen = [self._act(name, t) for t, name in enumerate(skeleton.names)]
        self._solver.add_assertion(
            self._fm.Implies(self._goal_at(h), self._fm.Not(self._fm.And(chosen)))
        )


def _places(problem: Problem) -> dict[str, Places]:
    """Each object's start and goal positions (the guide parks the nearest first)."""
    out: dict[str, Places] = {}
    for o in problem.objects:
        goal = problem.goal_of(o.name)
        out[o.name] = (problem.start_pose(o.name)[:2], None if goal is None else goal[:2])
    return out
