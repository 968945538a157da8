"""Solving a grounding model with HiGHS or SCIP, and reading back the proven status.

A grounding is called optimal only when the solver says it converged with a gap of zero; a
time limit, a solver that is missing, or a solver that cannot handle the model are outcomes
with a reason, never an exception and never a grounding presented as optimal.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import pyomo.environ as pyo  # noqa: F401 - must precede the solver factory (else it returns None)
from pyomo.contrib.solver.common.factory import SolverFactory
from pyomo.contrib.solver.common.results import SolutionStatus, TerminationCondition
from pyomo.core.expr.visitor import identify_variables

SOLVERS = {"highs": "highs", "scip": "scip_persistent"}

PROOF_GAP = 1e-7
"""The gap between incumbent and bound (relative, and absolute below 1) called a proof: the
solvers' own tolerances (1e-7 … 1e-6) make a smaller one meaningless; it is 0.1 µm on a path
of a metre, far below the validator's 1e-6 m."""
CUTOFF_SLACK = 1e-9
"""Added to a cutoff, so that the grounding known to reach it is not cut off by rounding."""

Status = Literal["optimal", "feasible", "infeasible", "timeout", "error"]


@dataclass(frozen=True)
class Outcome:
    status: Status
    objective: float | None = None
    bound: float | None = None
    reason: str = ""


def make_solver(name: str):
    """A persistent solver interface, or ValueError saying why there is none."""
    factory_name = SOLVERS[name]
    solver = SolverFactory(factory_name)
    if solver is None or not solver.available():
        raise ValueError(f"solver {name!r} is not available (pip install highspy / pyscipopt)")
    return solver


def _options(name: str, gap: float, cutoff: float | None, nodes: int | None) -> dict:
    if name == "scip":
        # SCIP's default feasibility tolerance applies to squared distances; see STACK.md
        limit = {} if nodes is None else {"limits/totalnodes": nodes}
        return {"numerics/feastol": 1e-9, "limits/gap": gap, **limit}
    # HiGHS also stops at an absolute gap of 1e-6 by default: a proof is asked to close it
    options: dict = {"mip_rel_gap": gap, "mip_abs_gap": PROOF_GAP if gap == 0 else 1e-6}
    if cutoff is not None:
        options["objective_bound"] = cutoff + CUTOFF_SLACK * (1 + abs(cutoff))
    if nodes is not None:
        options["mip_max_nodes"] = nodes
    return options


def _unconstrained(model) -> bool:
    """No active constraint and a constant objective: nothing for a solver to decide."""
    if next(model.component_data_objects(pyo.Constraint, active=True), None) is not None:
        return False
    return next(identify_variables(model.objective.expr), None) is None


def run(
    solver,
    name: str,
    model,
    time_limit: float,
    gap: float = 0.0,
    cutoff: float | None = None,
    nodes: int | None = None,
) -> Outcome:
    """Solve ``model`` within ``time_limit`` seconds, to a relative ``gap`` (0: proven
    optimal); load the solution when there is one. Only gap 0 can report ``optimal``.

    ``cutoff``: a cost that some grounding is known to reach, so that the solver may prune
    everything dearer (HiGHS; other solvers ignore it); ``infeasible`` then means that
    nothing is cheaper than it. ``nodes``: a limit on branch-and-bound nodes, a measure of
    effort that, unlike time, gives the same outcome on every run."""
    if time_limit <= 0:
        return Outcome("timeout", reason="no time left")
    if _unconstrained(model):
        # every value is optimal (HiGHS calls such an empty model's termination 'unknown'):
        # the variables keep their initial values
        value = float(pyo.value(model.objective))
        return Outcome("optimal", value, value)
    try:
        res = solver.solve(
            model,
            time_limit=time_limit,
            load_solutions=False,
            raise_exception_on_nonoptimal_result=False,
            solver_options=_options(name, gap, cutoff, nodes),
        )
    except Exception as err:  # noqa: BLE001 - e.g. HiGHS refusing a MIQP: a reported outcome
        return Outcome("error", reason=f"{name}: {type(err).__name__}: {err}")
    tc = res.termination_condition
    if tc in (TerminationCondition.provenInfeasible, TerminationCondition.infeasibleOrUnbounded):
        return Outcome("infeasible")
    if tc == TerminationCondition.objectiveLimit and cutoff is not None:
        return Outcome("infeasible", reason="nothing is cheaper than the cutoff")
    has_solution = res.solution_status in (SolutionStatus.optimal, SolutionStatus.feasible)
    if has_solution:
        res.solution_loader.load_vars()
    if tc == TerminationCondition.convergenceCriteriaSatisfied and has_solution:
        inc, bound = res.incumbent_objective, res.objective_bound
        proven = inc is None or bound is None or abs(inc - bound) <= PROOF_GAP * max(1.0, abs(inc))
        proven = proven and gap == 0.0
        return Outcome("optimal" if proven else "feasible", inc, bound)
    if tc in (TerminationCondition.maxTimeLimit, TerminationCondition.iterationLimit):
        if has_solution:
            return Outcome("feasible", res.incumbent_objective, res.objective_bound, "time limit")
        return Outcome("timeout", reason="time limit reached inside the solver")
    return Outcome("error", reason=f"{name}: termination {tc.name}")
