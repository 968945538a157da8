"""HiGHS as the grounder runs it: its search settings, an instance that logs nothing, and
programs given as arrays.

Shared by the Pyomo back end (:mod:`solve`), the programs that call highspy directly
(:mod:`program`; the search's relaxations over a few buffers, :func:`solve_rows` and
:func:`least_cover`) and the comparison tool; it imports nothing of the grounder.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from types import MappingProxyType
from typing import Literal

import numpy as np

from tamp_grounder_opt.backends.outcome import Outcome

HIGHS_SEARCH: Mapping[str, bool] = MappingProxyType(
    {
        "mip_allow_cut_separation_at_nodes": False,
        "mip_find_analytic_centre": False,
        "mip_heuristic_run_rins": False,
        "mip_heuristic_run_rens": False,
        "mip_heuristic_run_feasibility_jump": False,
    }
)
"""HiGHS's branch and bound as the grounder runs it: cuts at the root only, no analytic centre,
no RINS or RENS sub-MIPs. A grounding program's nodes cost HiGHS 4-6 ms each by default, while
Gurobi, which needs as many nodes or more without its cuts, spends under 1 ms on each: most of
HiGHS's time goes to separating cuts in the tree and to sub-MIP heuristics, which a program
with a start (the incumbent, for a proof) or a cap does not need. With these four switched off
the proofs of OP-7 and OP-12 take 1.4-2.2x less time over HiGHS's random seeds, and whole
groundings 1.1-1.4x (docs/design-notes.md, "Kept: HiGHS's search without its node cuts and
sub-MIPs").

Nor does HiGHS run its feasibility jump, a primal heuristic at the root: it cost every MIP about
7 ms whatever its size, most of the whole solve of the small programs of OP-3 and OP-5 (OP-3's
guess program: 7 ms with it, 0.5-0.8 ms without, the same optimum), and the grounder's
programs get their incumbents from its own starts."""


def quiet_highs():
    """A ``highspy.Highs`` that logs nothing. Its constructor prints HiGHS's banner on stdout
    before any option can be set (enabling its callbacks logs the header), so it is built with
    the file descriptors captured, as Pyomo builds its own; then its log is switched off."""
    import highspy
    from pyomo.common.tee import capture_output

    with capture_output(capture_fd=True):
        h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    return h


def solve_rows(
    rows,
    row_lower: np.ndarray,
    row_upper: np.ndarray,
    col_lower: np.ndarray,
    col_upper: np.ndarray,
    integer: np.ndarray,
    cost: np.ndarray,
    deadline: float,
) -> Outcome:
    """``min cost·x`` over ``row_lower <= rows·x <= row_upper`` (a scipy sparse matrix; an
    infinite side is absent) and the columns' bounds, ``integer`` marking the integer columns,
    solved to gap 0 by HiGHS with its search settings before ``deadline`` (monotonic): the
    relaxations of the search, whose rows are a choice among one compiled program's."""
    import highspy

    left = deadline - time.monotonic()
    if left <= 0:
        return Outcome("timeout", reason="no time left")
    lp = highspy.HighsLp()
    lp.num_col_, lp.num_row_ = rows.shape[1], rows.shape[0]
    lp.col_cost_ = cost
    lp.col_lower_, lp.col_upper_ = col_lower, col_upper
    lp.row_lower_ = np.where(np.isinf(row_lower), -highspy.kHighsInf, row_lower)
    lp.row_upper_ = np.where(np.isinf(row_upper), highspy.kHighsInf, row_upper)
    csc = rows.tocsc()
    lp.a_matrix_.format_ = highspy.MatrixFormat.kColwise
    lp.a_matrix_.start_, lp.a_matrix_.index_ = csc.indptr, csc.indices
    lp.a_matrix_.value_ = csc.data
    lp.integrality_ = [highspy.HighsVarType(int(k)) for k in integer]
    h = quiet_highs()
    for option, value in {**HIGHS_SEARCH, "mip_rel_gap": 0.0, "time_limit": left}.items():
        h.setOptionValue(option, value)
    h.passModel(lp)
    h.run()
    status = h.getModelStatus()
    if status == highspy.HighsModelStatus.kOptimal:
        value = h.getInfo().objective_function_value
        return Outcome("optimal", value, value)
    if status == highspy.HighsModelStatus.kInfeasible:
        return Outcome("infeasible")
    if status == highspy.HighsModelStatus.kTimeLimit:
        return Outcome("timeout", reason="time limit reached in a relaxation")
    return Outcome("error", reason=f"highs: {h.modelStatusToString(status)} in a relaxation")


def least_cover(n: int, covers: Sequence[tuple[Sequence[int], float]]) -> float:
    """The least ``Σ x`` over ``n`` nonnegative ``x`` with ``Σ_{i in S} x_i >= b`` for each
    ``(S, b)`` of ``covers``: the linear program behind the search's bound from its cuts."""
    import highspy

    h = quiet_highs()
    h.addVars(n, np.zeros(n), np.full(n, highspy.kHighsInf))
    h.changeColsCost(n, np.arange(n, dtype=np.int32), np.ones(n))
    for members, bound in covers:
        idx = np.array(members, dtype=np.int32)
        h.addRow(bound, highspy.kHighsInf, len(idx), idx, np.ones(len(idx)))
    h.run()
    return float(h.getInfo().objective_function_value)


QP_TOLERANCE = 1e-8
"""HiGHS's primal and dual feasibility tolerances in :class:`ConvexQP`. At 1e-9 its QP solver
refused optima whose rows it met to 1.2e-9 ("claims optimality, but with … primal
infeasibilities": a solve error), on the hulls of rearrange D = 0.6; 1e-8 is ten times
tighter than its default."""
QP_LIMIT = 2.0
"""The longest one :meth:`ConvexQP.solve` may take, in seconds. These QPs (tens of columns, a
few hundred rows) take a millisecond, but HiGHS's QP solver ran one for minutes on a test
draw, so a long one is cut off and proves nothing. (Rearrange D = 0.6 seed 106 running 717 s
of a 300 s benchmark was first put down to this too; that run was under ``chrt -f``, which
defeats every deadline: design notes, "Deadlines by a supervising parent".)"""
QP_RETRY_TOLERANCE = 1e-7
"""The tolerances of a second try where the first ends in a solve error: HiGHS's defaults. A
point that misses the rows by that much is still a relaxation's (its value no higher than the
rows' optimum, to first order), so a bound from it stands."""


class ConvexQP:
    """``min ½ xᵀHx + c·x + const`` over the columns' bounds and rows ``row_lower <= A x``,
    solved by HiGHS's QP solver, many times over with other bounds and rows: one HiGHS instance
    kept, the model passed afresh each time. ``hessian`` is positive semidefinite (dense; its
    lower triangle is passed)."""

    def __init__(self, hessian: np.ndarray, cost: np.ndarray, const: float = 0.0):
        import highspy

        self.n = len(cost)
        self.cost, self.const = np.asarray(cost, float), float(const)
        lower = np.tril(hessian)
        cols = [np.nonzero(lower[:, j])[0] for j in range(self.n)]
        self._start = np.cumsum([0] + [len(c) for c in cols]).astype(np.int32)
        self._index = np.concatenate(cols).astype(np.int32) if cols else np.zeros(0, np.int32)
        self._value = np.concatenate([lower[c, j] for j, c in enumerate(cols)]).astype(float)
        self._h = quiet_highs()
        self._h.setOptionValue("primal_feasibility_tolerance", QP_TOLERANCE)
        self._h.setOptionValue("dual_feasibility_tolerance", QP_TOLERANCE)
        self._highspy = highspy

    def solve(
        self,
        lower: np.ndarray,
        upper: np.ndarray,
        rows: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
        time_limit: float,
    ) -> tuple[Literal["optimal", "infeasible", "error"], float, np.ndarray | None]:
        """The optimum within ``lower <= x <= upper`` and ``rows`` (CSR ``starts``, ``index``,
        ``value`` and each row's lower side): ``("optimal", value, x)``, ``("infeasible", inf,
        None)``, or ``("error", nan, None)`` for anything else, which proves nothing: a solve
        longer than ``time_limit`` seconds (or :data:`QP_LIMIT`) among them. HiGHS counts its
        ``time_limit`` against the instance's run time over all its solves, so the limit is
        set from that sum."""
        hs, h = self._highspy, self._h
        h.clearModel()
        h.addVars(self.n, lower, upper)
        h.changeColsCost(self.n, np.arange(self.n, dtype=np.int32), self.cost)
        starts, index, value, row_lower = rows
        if len(row_lower):
            upper_side = np.full(len(row_lower), hs.kHighsInf)
            h.addRows(len(row_lower), row_lower, upper_side, len(index), starts, index, value)
        if len(self._value):
            kind = hs.HessianFormat.kTriangular
            h.passHessian(self.n, len(self._value), kind, self._start, self._index, self._value)
        limit = max(min(time_limit, QP_LIMIT), 1e-3)
        h.setOptionValue("time_limit", h.getRunTime() + limit)
        h.run()
        status = h.getModelStatus()
        if status == hs.HighsModelStatus.kSolveError:  # see QP_TOLERANCE: once more, looser
            for name in ("primal_feasibility_tolerance", "dual_feasibility_tolerance"):
                h.setOptionValue(name, QP_RETRY_TOLERANCE)
            h.run()
            status = h.getModelStatus()
            for name in ("primal_feasibility_tolerance", "dual_feasibility_tolerance"):
                h.setOptionValue(name, QP_TOLERANCE)
        if status == hs.HighsModelStatus.kOptimal:
            x = np.array(h.getSolution().col_value)
            return "optimal", h.getInfo().objective_function_value + self.const, x
        if status == hs.HighsModelStatus.kInfeasible:
            return "infeasible", math.inf, None
        return "error", math.nan, None
