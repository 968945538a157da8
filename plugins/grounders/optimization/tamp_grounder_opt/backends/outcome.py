"""What solving one grounding program came to: the one result type every solver back end
(:mod:`solve` for HiGHS, SCIP and Gurobi through Pyomo, :mod:`cpsat`) returns.

It imports nothing of the grounder, so that the back ends and the search around them can share
it without importing each other.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

Status = Literal["optimal", "feasible", "infeasible", "timeout", "error"]


@dataclass(frozen=True)
class Outcome:
    status: Status
    objective: float | None = None
    bound: float | None = None
    reason: str = ""
