"""Two SCIP settings race on two cores for one circle program, and the first proof wins.

How long SCIP takes on a circle program depends on its settings as much as on the program.
The programs of circle OP-6 solves (seeds 2, 102, 104), exported and solved one by one,
took 44-51 % less CPU in all with SCIP's sub-MIP heuristics off (:data:`ALTERNATIVE`), and
no program took longer; seed 100's took 56 % more, two of its programs 1.5x and over 4x
longer (the last: 29.9 s as shipped, not proven in 120 s without them; design notes,
"Circles: two settings raced"). Neither wins throughout, so both run: SCIP as the grounder
set it in this process, the alternative in a forked child
(:class:`tamp_core.supervise.Forked`), each on its own copy of the model (and its own
capture lock, :func:`.solve.own_capture_lock`). This process asks between SCIP's nodes
whether the child has answered (an event handler) and, once the child holds a proof,
interrupts its own search and takes the child's values. Exact either way: an answer is a
finished SCIP proof (optimal or infeasible), and only a proof ends the other side early; a
child that runs out of time or fails answers nothing, and this process's own outcome stands.
Off by default (option ``race``): on whole OP-6 solves it was faster on five seeds of ten
and slower on three, since the winner's grounding, often another point of the same cost,
sends the search down another path (design notes).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping
from types import MappingProxyType
from typing import TYPE_CHECKING

import pyomo.environ as pyo

from tamp_core.supervise import Forked
from tamp_grounder_opt.backends.outcome import Outcome

if TYPE_CHECKING:
    import pyscipopt

ALTERNATIVE: Mapping[str, int] = MappingProxyType(
    {
        f"heuristics/{name}/freq": -1
        for name in ("alns", "clique", "crossover", "mpec", "rens", "rins", "undercover")
    }
)
"""The child's settings on top of the grounder's: SCIP without its sub-MIP heuristics (and
MPEC and undercover), which took 6.5 s of one 8.2 s OP-6 program (clique 3.4 s, RENS 3.1 s)
and found nothing that its NLP heuristics did not; but without them one program of seed 100
was not proven in 120 s (29.9 s with them), which is why the settings as shipped race
beside them."""

PROOFS = frozenset({"optimal", "infeasible"})
"""The outcomes that end the race: each is as final as a solve can be."""

Answer = tuple[Outcome, list[float | None]]
"""A child's proof: its outcome and every variable's value, in the model's order."""


def available_cores() -> int:
    """The cores this process may run on (a race needs two)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def raced(solve: Callable[[Mapping[str, int]], Outcome], solver, model) -> Outcome:
    """``solve({})`` here and ``solve(ALTERNATIVE)`` in a forked child, on ``model`` held by
    ``solver`` (Pyomo's persistent SCIP interface); the first proof, with its values loaded
    into ``model``'s variables. ``solve(options)`` solves ``model`` with ``options`` over the
    grounder's own and loads its solution."""
    if solver._pyomo_model is not model:
        solver.set_instance(model)  # what solve() would do first: the SCIP model to watch
    watch = _watcher(solver)
    variables = list(model.component_data_objects(pyo.Var, descend_into=True))

    def alternative() -> Answer | None:
        watch.child = None  # the child's copy of the watcher has nobody to watch
        outcome = solve(ALTERNATIVE)
        if outcome.status not in PROOFS:
            return None
        return outcome, [v.value for v in variables]

    child = Forked(alternative)
    watch.child, watch.answer = child, None
    try:
        outcome = solve({})
    finally:
        watch.child = None
        child.stop()
    if outcome.status in PROOFS or watch.answer is None:
        return outcome
    theirs, values = watch.answer
    for var, value in zip(variables, values, strict=True):
        if value is not None:
            var.set_value(value, skip_validation=True)
    return theirs


def _watcher(solver):
    """The event handler that watches for a child's proof in ``solver``'s SCIP model,
    included once per SCIP model (Pyomo makes a new one when the instance is set again)."""
    scip: pyscipopt.Model = solver._solver_model
    watcher = getattr(solver, "_tamp_race_watcher", None)
    if watcher is None or watcher.model is not scip:
        solver._check_reopt()  # SCIP takes a handler in its problem stage, not after a solve
        watcher = _new_watcher()
        scip.includeEventhdlr(watcher, "tamp-race", "ends the solve once a racer has a proof")
        solver._tamp_race_watcher = watcher
    return watcher


def _new_watcher():
    import pyscipopt

    events = pyscipopt.SCIP_EVENTTYPE.NODESOLVED | pyscipopt.SCIP_EVENTTYPE.LPSOLVED

    class Watcher(pyscipopt.Eventhdlr):
        """At each solved node and LP: has the child answered? A proof interrupts this
        solve; a child that ended without one is no longer asked."""

        child: Forked[Answer | None] | None = None
        answer: Answer | None = None

        def eventinit(self) -> None:
            self.model.catchEvent(events, self)

        def eventexit(self) -> None:
            self.model.dropEvent(events, self)

        def eventexec(self, event) -> None:
            child = self.child
            if child is None or not child.ready():
                return
            self.child = None
            self.answer = child.answer()
            if self.answer is not None:
                self.model.interruptSolve()

    return Watcher()
