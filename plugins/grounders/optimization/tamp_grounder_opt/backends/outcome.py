"""What solving one grounding program came to: the one result type every solver back end
(:mod:`solve` for HiGHS, SCIP and Gurobi through Pyomo, :mod:`cpsat`, :mod:`outer`) returns,
and the gaps at which one counts as a proof.

It imports nothing of the grounder, so that the back ends and the search around them can share
it without importing each other.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

Status = Literal["optimal", "feasible", "infeasible", "timeout", "error"]

PROOF_GAP = 1e-7
"""The gap between incumbent and bound (relative, and absolute below 1) that a proof asks the
solver to close: 0.1 µm on a path of a metre. The search also keeps its caps this far below
an incumbent."""
PROVEN_GAP = 1e-6
"""The gap at which a solver that says it converged has proven the optimum. Its tolerances
(feasibility 1e-6, HiGHS's bound computations) let a solver asked for :data:`PROOF_GAP` stop
a little short of it: HiGHS ended OP-4 seed 29's proof 2.2e-7 and seed 225's 8.8e-7 above
its bound, each proof complete as far as its tolerances can tell. 1e-6 is 1 µm on a path of
a metre, the validator's tolerance, and no solver here is more exact."""


def proven(objective: float | None, bound: float | None) -> bool:
    """Whether a converged solve's ``bound`` proves its ``objective`` optimal: within
    :data:`PROVEN_GAP` (relative, and absolute below 1), or nothing to compare."""
    if objective is None or bound is None:
        return True
    return abs(objective - bound) <= PROVEN_GAP * max(1.0, abs(objective))


@dataclass(frozen=True)
class Outcome:
    status: Status
    objective: float | None = None
    bound: float | None = None
    reason: str = ""
