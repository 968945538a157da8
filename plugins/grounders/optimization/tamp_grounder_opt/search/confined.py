"""The optimum of one skeleton's program, searched within the bounds guessed costs imply.

Every buffer has a least cost (:mod:`tamp_grounder_opt.formulation.bounds`); a cost guessed
above their sum confines every buffer to a box, and a program within the boxes is small.
Guesses climb from the least cost until one has a grounding, and that grounding is then proven
optimal over the whole table, or bettered, by the program within the bounds its own cost
implies, with the relaxations over pairs of buffers (:mod:`tamp_grounder_opt.search.relax`)
when that program is hard. Every answer is exact: an optimum within a guess's bounds that is no
dearer than the guess is the optimum over the whole table, since anything cheaper would lie
within them.

The search decides which programs to solve; the grounder that runs it builds and solves them,
with its options and its solvers (:class:`Grounding`).
"""

from __future__ import annotations

import math
import time
from dataclasses import replace
from typing import TYPE_CHECKING, Any, NamedTuple, Protocol

import pyomo.environ as pyo

from tamp_grounder_opt.backends import PROOF_GAP, Outcome
from tamp_grounder_opt.formulation.bounds import Bounds, Box, Free
from tamp_grounder_opt.formulation.model import GroundingModel, ModelBuilder
from tamp_grounder_opt.search.relax import (
    SAFETY,
    Cut,
    coupled,
    cuts_of,
    lower_bound,
    others_bounds,
)

if TYPE_CHECKING:
    from tamp_core.skeleton import Skeleton

Found = tuple[GroundingModel, Outcome]
"""A model that holds a solution, and that solution's outcome."""


class Portable(NamedTuple):
    """A raced result as a child sends it (:meth:`ConfinedSearch._portable`): a Pyomo model
    does not cross a pipe, so the parent builds the same program again from ``boxes``."""

    boxes: dict[int, Box] | None
    solver_name: str | None
    values: dict[str, float | None] | None
    """Every variable's value by name; None: the found grounding's own model, which the
    parent holds."""
    outcome: Outcome
    lower: float
    """The lower bound on the optimum the racer proved."""


class SearchOptions(Protocol):
    """The grounder's options that the search reads
    (:class:`tamp_grounder_opt.grounder.OptOptions`)."""

    @property
    def confine(self) -> bool: ...
    @property
    def objective(self) -> str: ...
    @property
    def proof_solver(self) -> str | None: ...


class Grounding(Protocol):
    """What the search asks of the grounder that runs it
    (:class:`tamp_grounder_opt.grounder._OptimizationGrounder`, which the search may not import:
    it lies above): its options, its builder of programs, and its solves, each with the
    grounder's solvers, exports and lazy rounds."""

    options: SearchOptions
    builder: ModelBuilder

    def free_space_of(self, skeleton: Skeleton, turns: Any = None) -> Free: ...

    def solve_within(
        self,
        skeleton: Skeleton,
        boxes: dict[int, Box],
        cuts: list[Cut],
        deadline: float,
        budget: float | None = None,
        nodes: int | None = None,
        solver: str | None = None,
        start: GroundingModel | None = None,
    ) -> Found: ...

    def solve_model(
        self,
        gm: GroundingModel,
        cuts: list[Cut],
        deadline: float,
        budget: float | None = None,
        nodes: int | None = None,
    ) -> Outcome: ...

    def solve_lazily(
        self, gm: GroundingModel, deadline: float, nodes: int | None = None, kind: str = "table"
    ) -> Outcome: ...

    def solve_once(
        self,
        gm: GroundingModel,
        deadline: float,
        nodes: int | None = None,
        kind: str = "table",
        start: bool = False,
    ) -> Outcome: ...

    def solver_for(self, gm: GroundingModel, name: str) -> Any: ...

    def decides(self) -> bool: ...

    def races(self) -> bool: ...


GUESS_SLACK = 0.04
"""The first guessed cost: this fraction above the least cost, plus ``GUESS_MIN``."""
GUESS_MIN = {"l1": 1e-3, "squared": 1e-5}
GUESS_GROWTH = 1.4
"""Each guess this many times as far above the least cost as the one before: small steps,
since a guess far above the optimum gives wide bounds, and an infeasible guess is cheap."""
GUESSES = 10
"""How many guesses before the whole table (the last is about 0.8 above the least cost)."""
RUNG_NODES = 2000
"""A guess after the pairs' relaxations that this many nodes do not settle ends the guesses:
near the optimum, showing that nothing costs at most a guess is as hard as the proof."""
RUNG_SLACK = 0.005
"""After the pairs' relaxations, the first guess: this fraction above the least cost they
prove (which is close: the guesses then grow as before)."""
PROOF_TRY_NODES = 1000
"""How many branch-and-bound nodes a proof is tried for before the relaxations over pairs of
buffers are computed, when those are few (``QUICK_PROOF_RELAXATIONS``): then they would
cost about as much as the proof. Nodes, not seconds, so that every run ends the same."""
DECIDE_CLOSE = 0.01
"""A lower bound within this fraction of the incumbent: CP-SAT's next round is the proof (see
:meth:`ConfinedSearch._decide`)."""
RACE_GRACE_S = 2.0
"""How long past the deadline a race waits for its sides' answers (each stops at the deadline
with its best grounding) before it stops them."""
QUICK_PROOF_RELAXATIONS = 22
"""No more relaxations than this (one over no buffer, six single buffers, fifteen pairs: up to
OP-7) and a proof is tried first; with more, the relaxations come first (measured on OP-7 and
OP-9 final skeletons: docs/design-notes.md)."""


class ConfinedSearch:
    """The search over guessed costs of one skeleton, with the grounder that builds and
    solves its programs."""

    def __init__(
        self,
        grounder: Grounding,
        skeleton: Skeleton,
        whole: GroundingModel,
        deadline: float,
    ) -> None:
        self.g, self.skeleton, self.whole, self.deadline = grounder, skeleton, whole, deadline
        self.lower = 0.0
        """The best lower bound on the program's optimum proven so far."""

    def run(self) -> Found:
        """The search's result (:meth:`_search`); a grounding not proven optimal carries, as
        its outcome's ``bound``, the best lower bound on the optimum that the search proved:
        what the guesses shown to be too cheap, the relaxations and the solvers' own bounds
        say, whichever is highest."""
        gm, outcome = self._search()
        if outcome.status == "feasible":
            outcome = replace(outcome, bound=self.lower)
        return gm, outcome

    def _learn(self, bound: float | None) -> None:
        """Keep ``bound`` if it is a better lower bound on the optimum."""
        if bound is not None and math.isfinite(bound):
            self.lower = max(self.lower, _safe(bound))

    def _search(self) -> Found:
        """Solve within the bounds guessed costs imply, so the programs stay small, and prove
        the result optimal for the whole table (see :mod:`tamp_grounder_opt.formulation.bounds`).

        The guesses climb from the least cost; the program within each guess's bounds is
        solved: infeasible, nothing costs that little; an optimum no dearer than the guess is
        the optimum (anything cheaper would lie within the bounds); a dearer one is the first
        grounding found, which :meth:`_prove` proves optimal or improves on.

        Returns the model holding the solution and its outcome. An infeasible outcome comes
        only from the model over the whole table (``whole``), so its IIS is one of the real
        program.
        """
        g, skeleton, whole, deadline = self.g, self.skeleton, self.whole, self.deadline
        if not g.options.confine:
            return self._whole()
        objective = g.options.objective
        bounds = Bounds(
            g.builder.hand_path(skeleton),
            g.builder.table_box(),
            objective,
            g.free_space_of(skeleton, whole.turns()),
        )
        cuts = [Cut(frozenset([k]), moves, _safe(least)) for k, moves, least in bounds.singles()]
        least = bounds.least_total()
        self._learn(least)
        slack = GUESS_SLACK * least + GUESS_MIN[objective]
        for _ in range(GUESSES):
            guess = least + slack
            slack *= GUESS_GROWTH
            boxes = bounds.implied(guess)
            if boxes is None:
                self._learn(guess)
                continue  # nothing costs that little
            gm, outcome = g.solve_within(skeleton, boxes, cuts, deadline)
            if outcome.status == "infeasible":
                self._learn(guess)
                continue  # no grounding costs at most the guess
            if outcome.status != "optimal" or outcome.objective <= guess:
                self._learn_within(outcome, guess)
                return gm, outcome  # anything cheaper would lie within the bounds
            return self._prove(bounds, cuts, (gm, outcome))
        return self._whole()

    def _whole(self) -> Found:
        """The program over the whole table: its solver's bound is one on the optimum."""
        outcome = self.g.solve_lazily(self.whole, self.deadline)
        self._learn(outcome.bound)
        return self.whole, outcome

    def _learn_within(self, outcome: Outcome, cost: float) -> None:
        """What a program confined to the bounds of ``cost`` (or costing at most ``cost``),
        not solved to the end, proves: the optimum is no cheaper than the solver's bound, or
        dearer than ``cost`` (it then lies outside)."""
        if outcome.bound is not None:
            self._learn(min(outcome.bound, cost))

    def _prove(self, bounds: Bounds, cuts: list[Cut], found: Found) -> Found:
        """Prove the grounding ``found`` (a model and its outcome) optimal, or find a better
        one: every grounding as cheap lies within the bounds its cost implies.

        The program within them is first given a short try (a number of nodes, not a time,
        so that every run ends the same). If that is not enough, the relaxations over pairs
        of buffers are solved within those bounds (:mod:`relax`): their cuts join every
        program from then on, their lower bounds on the other buffers' costs shrink each
        buffer's bounds, and the least cost they prove starts new guesses, now with the rule
        "costs at most the guess" in each program, up to the found cost or until a guess is
        hard (``RUNG_NODES``); then the program within the found cost's bounds decides.
        """
        g, skeleton, deadline = self.g, self.skeleton, self.deadline
        cost = found[1].objective
        boxes = bounds.implied(cost)
        if boxes is None:
            return found
        gm = g.builder.build(skeleton, boxes)
        if len(coupled(gm)) <= QUICK_PROOF_RELAXATIONS:
            gm.start = found[0]
            outcome = g.solve_model(gm, cuts, deadline, nodes=PROOF_TRY_NODES)
            self._learn_within(outcome, cost)
            if outcome.status in ("optimal", "infeasible") or time.monotonic() >= deadline:
                return self._proven(*found, gm, outcome)
        screening = cuts_of(gm, lambda m: g.solve_once(m, deadline, kind="relax"), deadline)
        if screening.stopped is not None or screening.infeasible is not None:
            reason = screening.stopped.reason if screening.stopped else "numerics"
            return found[0], replace(found[1], status="feasible", reason=reason)
        cuts = [*cuts, *screening.cuts]
        others = others_bounds(gm, cuts)
        least = lower_bound(len(gm.moves), cuts)
        self._learn(least)
        slack = RUNG_SLACK * least + GUESS_MIN[g.options.objective]
        while least + slack < cost:
            guess = least + slack
            slack *= GUESS_GROWTH
            tight = bounds.implied(guess, others=others)
            if tight is None:
                self._learn(guess)
                continue
            gm, outcome = g.solve_within(
                skeleton, tight, cuts, deadline, budget=guess, nodes=RUNG_NODES
            )
            if outcome.status == "infeasible":
                self._learn(guess)
                continue  # nothing costs at most the guess
            self._learn_within(outcome, guess)
            if outcome.status == "optimal" or time.monotonic() >= deadline:
                return self._proven(*found, gm, outcome)
            if g.decides():
                # a hard guess: the optimum is near, and CP-SAT decides from here
                if g.races():
                    return self._race(bounds, cuts, others, found, boxes)
                decided = self._decide(bounds, cuts, others, found)
                if decided is not None:
                    return decided
            break  # a hard guess: as hard as the proof itself, which follows
        return self._by_proof_solver(bounds, cuts, others, found, boxes)

    def _by_proof_solver(
        self, bounds: Bounds, cuts: list[Cut], others, found: Found, boxes: dict[int, Box]
    ) -> Found:
        """The proof of :meth:`_prove`'s end: the program within the bounds of the found
        cost, by the proof solver, from the found grounding."""
        g, cost = self.g, found[1].objective
        tight = bounds.implied(cost, others=others) or boxes
        proof = g.options.proof_solver
        gm, outcome = g.solve_within(
            self.skeleton, tight, cuts, self.deadline, solver=proof, start=found[0]
        )
        self._learn_within(outcome, cost)
        return self._proven(*found, gm, outcome)

    def _race(
        self, bounds: Bounds, cuts: list[Cut], others, found: Found, boxes: dict[int, Box]
    ) -> Found:
        """CP-SAT's decision (:meth:`_decide`, its workers on one core) and the proof
        solver's proof (:meth:`_by_proof_solver`) at once, each in a forked child on a core of
        its own; the first proof wins, and the other is stopped. Without a proof by the
        deadline, the better grounding of the two. Exact either way: each side is exact on
        its own, and only a proof ends the other early.

        Neither solver wins throughout: OP-9 seed 10 took 44.5 s with HiGHS proving and
        64.7 s with CP-SAT deciding, seeds 3 and 4 the other way round (33.0 against 25.0 s,
        11.4 against 8.8 s); raced, seed 10 took 36.2 s (design notes, "A hard proof
        raced", which also has the scale suites, where the race is no clear gain). A child
        answers in :data:`Portable` form, and the winner's program is built here again (the
        same boxes give the same program) with its values loaded."""
        from tamp_core.supervise import first_final

        def decision() -> Portable | None:
            return self._portable(self._decide(bounds, cuts, others, found, workers=1), found)

        def proof() -> Portable | None:
            return self._portable(self._by_proof_solver(bounds, cuts, others, found, boxes), found)

        answers = first_final(
            [decision, proof],
            lambda answer: answer.outcome.status == "optimal",
            self.deadline + RACE_GRACE_S,
        )
        results = [self._loaded(a, found) for a in answers if a is not None]
        proven = [r for r in results if r[1].status == "optimal"]
        if proven:
            return proven[0]
        if not results:
            return found[0], replace(found[1], status="feasible", reason="time limit")
        return min(results, key=lambda r: r[1].objective)

    def _portable(self, result: Found | None, found: Found) -> Portable | None:
        """A racer's result as it crosses to the parent: the boxes its program was built
        within, its solver, its variables' values by name (None for the found grounding's own
        model, which the parent holds), its outcome, and the lower bound it proved."""
        if result is None:
            return None
        gm, outcome = result
        if gm is found[0]:
            return Portable(None, None, None, outcome, self.lower)
        values = {v.name: v.value for v in gm.model.component_data_objects(pyo.Var)}
        return Portable(gm.boxes, gm.solver_name, values, outcome, self.lower)

    def _loaded(self, answer: Portable, found: Found) -> Found:
        """A racer's answer as a model that holds its solution: the found grounding's own, or
        the racer's program built again with its values."""
        self._learn(answer.lower)
        if answer.values is None:
            return found[0], answer.outcome
        gm = self.g.builder.build(self.skeleton, answer.boxes)
        gm.solver_name = answer.solver_name
        for v in gm.model.component_data_objects(pyo.Var):
            value = answer.values.get(v.name)
            if value is not None:
                v.set_value(value, skip_validation=True)
        return gm, answer.outcome

    def _decide(
        self, bounds: Bounds, cuts: list[Cut], others, found: Found, workers: int | None = None
    ) -> Found | None:
        """Is anything cheaper than the incumbent? Asked of CP-SAT with its packing constraint
        (:mod:`packing`), in rounds, each with a cap on the cost; None if CP-SAT cannot answer
        (a program off its lattice), and the proof is left to the proof solver. ``workers``:
        CP-SAT's (None: the grounder's; one in a race, which holds the other core).

        Each round solves the program within the bounds of its cap, with the row "costs at
        most the cap", until its solutions stop improving. Until a round finds a grounding, and
        while the proven lower bound is more than ``DECIDE_CLOSE`` below the incumbent, the cap
        halves the gap between them (a tight cap helps CP-SAT find the cheap groundings); then
        it is just below the incumbent (by the proof gap), and a round that finds nothing
        there proves the incumbent optimal. That last round runs unwatched, to its end: CP-SAT
        with a solution callback took over twice as long to show the same cap impossible. A
        round that proves its own optimum has the optimum. On OP-12 seed 8's last program,
        capped at 1.79, CP-SAT finds the optimum at 21 s and needs 164 s more to prove it,
        while a fresh round below it finds nothing in 80 s.
        """
        g, skeleton, deadline = self.g, self.skeleton, self.deadline
        best_gm, best = found
        found_one = False
        while True:
            cost = best.objective
            below = cost - PROOF_GAP * max(1.0, abs(cost))
            close = cost - self.lower <= DECIDE_CLOSE * abs(cost)
            proof = found_one or close
            cap = below if proof else min((self.lower + cost) / 2, below)
            tight = bounds.implied(cap, others=others)
            outcome = Outcome("infeasible")
            if tight is not None:
                gm = g.builder.build(skeleton, tight)
                gm.solver_name, gm.solver = "cpsat", g.solver_for(gm, "cpsat")
                if workers is not None:
                    gm.solver.workers = workers
                gm.solver.stall = not proof  # a watched search is slower (STALL_FRACTION)
                outcome = g.solve_model(gm, cuts, deadline, budget=cap)
                gm.solver.stall = False
            if outcome.status == "infeasible":
                self._learn(cap)
                if cap >= below:
                    return best_gm, replace(best, status="optimal", reason="")  # none cheaper
                continue
            if outcome.status == "optimal":
                return gm, outcome  # the cheapest of all that cost at most the cap
            if outcome.status == "error":
                return None
            self._learn_within(outcome, cap)
            better = outcome.status == "feasible" and outcome.objective < cost
            if better:
                best_gm, best, found_one = gm, outcome, True
            if not better or time.monotonic() >= deadline:
                reason = outcome.reason or "time limit"
                return best_gm, replace(best, status="feasible", reason=reason)

    @staticmethod
    def _proven(
        found: GroundingModel, incumbent: Outcome, gm: GroundingModel, outcome: Outcome
    ) -> Found:
        """The better of the incumbent (in ``found``) and what the cut-off program ``gm``
        found, and whether it is proven optimal."""
        if outcome.status == "infeasible":
            return found, incumbent  # nothing is cheaper
        if outcome.status == "optimal":
            return gm, outcome  # the best of all that cost at most the incumbent's cost
        if outcome.status == "feasible" and outcome.objective < incumbent.objective:
            return gm, outcome  # better, not proven: the solver's time ran out
        return found, replace(incumbent, status="feasible", reason=outcome.reason)


def _safe(bound: float) -> float:
    """A lower bound lowered by what a solver's tolerances could make of it."""
    return max(0.0, bound - SAFETY * (1 + abs(bound)))
