"""Two SCIP settings race on two cores for one circle program, and the first proof wins.

How long SCIP takes on a circle program depends more on its settings than on the program:
the same guess programs of circle OP-6 seed 0 take 27.4 s as shipped and 9.9 s with its
large-neighbourhood heuristics off (:data:`ALTERNATIVE`), while OP-6 seed 100 solves in
123 s as shipped and is not proven in 300 s without them (design notes, "Circles: two
settings raced"). Neither wins throughout, so both run: SCIP as the grounder set it in this
process, the alternative in a forked child (:class:`tamp_core.supervise.Forked`), each on
its own copy of the model. This process asks between SCIP's nodes whether the child has
answered (an event handler) and, once the child holds a proof, interrupts its own search and
takes the child's values. Exact either way: an answer is a finished SCIP proof (optimal or
infeasible), and only a proof ends the other side early; a child that runs out of time or
fails answers nothing, and this process's own outcome stands.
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
and found nothing that its NLP heuristics did not; without them some programs find no
incumbent at all, which is why the settings as shipped race beside them."""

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
        _own_capture_lock()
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


def _own_capture_lock() -> None:
    """Give this (forked) process a lock of its own for Pyomo's output capture.

    Once :mod:`multiprocessing` is imported, Pyomo makes the lock that every
    ``capture_output`` takes a ``multiprocessing.Lock``: a semaphore that a forked child
    shares with its parent. A child killed while it held it (the race's loser is killed
    whenever the other side answers first) left it taken for good, and the parent's next
    solve waited 200 s for it and failed ("Deadlock starting capture_output")."""
    import threading

    from pyomo.common import dependencies

    dependencies.capture_output_lock = threading.Lock()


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
