"""An exact lazy outer approximation on HiGHS of programs with discs that must stand apart: the
alternative to SCIP's spatial branch and bound for the circle model.

The program is any Pyomo model whose rows are linear or quadratic of two kinds:

- *convex*: ``g(x) <= ub`` with ``g`` convex (the squared moves' epigraphs,
  ``t >= dx² + dy²``);
- *apart*: ``|L x + d| >= R`` with ``L`` of rank 1 or 2 (two discs' centres at least the sum of
  their radii apart, ``(ax - bx)² + (ay - by)² >= R²``, read back from the expanded quadratic).

Each round solves a mixed-integer *linear* relaxation, the master, with HiGHS: every convex
row by its tangent planes at the points found so far (they hold wherever the row holds), every
apart row by a polygon inscribed in its disc, as a disjunction of the half-planes beyond the
polygon's edges (one binary each: the complement of the disc lies in their union). The
master's bound is a lower bound on the program's optimum, or its infeasibility proves the
program's. From the master's solution a feasible point is derived: its integers fixed, each
apart row replaced by the half-plane tangent to its disc at the solution's angle (which lies
outside the disc), the epigraphs substituted into the objective, a convex QP (HiGHS); the point
is checked against every row of the program and is an upper bound. The master is refined where
its solution misses (a vertex added to a polygon at the solution's angle, a tangent plane where
a convex row is cut short) until the upper bound is within :data:`PROOF_GAP` of the lower: the
point is then optimal within the solvers' tolerances, as SCIP's would be. Nothing here is a
heuristic: every bound is a relaxation's, every point is checked.

Imports nothing of the grounder.
"""

from __future__ import annotations

import itertools
import logging
import math
import time
from dataclasses import dataclass, field

import numpy as np

from tamp_grounder_opt.backends.highs import HIGHS_SEARCH, quiet_highs
from tamp_grounder_opt.backends.outcome import PROOF_GAP, Outcome, proven

log = logging.getLogger("tamp.grounder.opt.outer")
"""One debug record per solve: its rounds, masters and refinements (``tamp solve -vv``)."""

FEASTOL = 1e-9
"""How far a point may miss a quadratic row and still satisfy it (SCIP's, as solve.py sets)."""
LINEAR_TOL = 1e-7
"""How far a point may miss a linear row (HiGHS's own feasibility tolerance)."""
START_VERTICES = 4
"""The first polygon of an apart row: a square, refined where solutions fall."""
MAX_ROUNDS = 400
GRID_STEPS = 7
"""Each convex row starts with tangent planes on a grid of this many values a side."""


@dataclass
class _Convex:
    """``x_q·Q·x_q + lin·x + const <= ub``, ``Q`` positive semidefinite over columns ``q``."""

    q: np.ndarray
    Q: np.ndarray
    lin: dict[int, float]
    const: float
    ub: float
    cuts: list[tuple[np.ndarray, np.ndarray, float]] = field(default_factory=list)

    def value(self, x: np.ndarray) -> float:
        xq = x[self.q]
        return float(xq @ self.Q @ xq + sum(c * x[j] for j, c in self.lin.items()) + self.const)

    def grid(self, lo: np.ndarray, hi: np.ndarray, steps: int) -> None:
        """Tangent planes on a grid of the values the squares' directions take within the
        columns' bounds (``Q = Σ λ v vᵀ``; a plane at ``s = v·x`` depends on ``s`` only)."""
        lam, vec = np.linalg.eigh(self.Q)
        keep = lam > 1e-9 * max(1.0, float(lam.max(initial=0.0)))
        lam, vec = lam[keep], vec[:, keep]
        if not 1 <= len(lam) <= 2:
            return
        ranges = [_interval(v, lo[self.q], hi[self.q]) for v in vec.T]
        if not all(math.isfinite(a) and math.isfinite(b) for a, b in ranges):
            return
        axes = [np.linspace(a, b, steps) for a, b in ranges]
        lin_cols = np.array(sorted(self.lin), dtype=np.int32)
        lin_coef = np.array([self.lin[int(j)] for j in lin_cols])
        for point in itertools.product(*axes):
            s0 = np.array(point)
            coef_q = vec @ (2 * lam * s0)
            cols = np.concatenate([self.q, lin_cols]).astype(np.int32)
            coef = np.concatenate([coef_q, lin_coef])
            self.cuts.append((cols, coef, self.ub - self.const + float(lam @ (s0 * s0))))

    def cut(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        """The tangent plane at ``x``: ``coef·x[cols] <= rhs``."""
        grad = dict(self.lin)
        xq = x[self.q]
        for k, j in enumerate(self.q):
            grad[int(j)] = grad.get(int(j), 0.0) + float(2 * self.Q[k] @ xq)
        cols = np.array(sorted(grad), dtype=np.int32)
        coef = np.array([grad[int(j)] for j in cols])
        rhs = self.ub - self.value(x) + float(coef @ x[cols])
        return cols, coef, rhs


@dataclass
class _Apart:
    """``|L·x_q + d| >= R``, ``L`` of 1 or 2 rows; ``angles``: the polygon's vertices."""

    q: np.ndarray
    L: np.ndarray
    d: np.ndarray
    R: float
    angles: list[float] = field(default_factory=list)

    def u(self, x: np.ndarray) -> np.ndarray:
        return self.L @ x[self.q] + self.d

    def sides(self) -> list[tuple[np.ndarray, float]]:
        """The half-planes ``n·u >= h`` of the polygon's edges (rank 1: both exact sides)."""
        if self.L.shape[0] == 1:
            return [(np.array([1.0]), self.R), (np.array([-1.0]), self.R)]
        a = sorted(self.angles)
        out = []
        for lo, hi in zip(a, a[1:] + [a[0] + 2 * math.pi], strict=True):
            mid, half = (lo + hi) / 2, (hi - lo) / 2
            out.append((np.array([math.cos(mid), math.sin(mid)]), self.R * math.cos(half)))
        return out

    def refine(self, x: np.ndarray) -> bool:
        """A vertex at the angle of ``x``'s ``u``, if that falls inside the disc."""
        if self.L.shape[0] == 1:
            return False
        u = self.u(x)
        if np.hypot(*u) >= self.R - FEASTOL / (2 * self.R):
            return False
        phi = math.atan2(u[1], u[0])
        if any(abs(math.remainder(phi - a, 2 * math.pi)) < 1e-12 for a in self.angles):
            return False
        self.angles.append(phi if phi >= self.angles[0] else phi + 2 * math.pi)
        self.angles.sort()
        return True


@dataclass
class _Program:
    """A model read as arrays: linear rows, convex and apart rows, the objective."""

    vars: list
    lo: np.ndarray
    hi: np.ndarray
    integer: np.ndarray
    rows: list[tuple[np.ndarray, np.ndarray, float, float]]
    convex: list[_Convex]
    apart: list[_Apart]
    c: np.ndarray
    offset: float
    epigraph: dict[int, tuple[int, float]] = field(default_factory=dict)
    """Convex row index -> (its epigraph column t, t's coefficient a): ``a·t >= rest``."""

    @property
    def n(self) -> int:
        return len(self.vars)

    def objective(self, x: np.ndarray) -> float:
        return float(self.c @ x + self.offset)

    def feasible(self, x: np.ndarray) -> bool:
        if np.any(x < self.lo - LINEAR_TOL) or np.any(x > self.hi + LINEAR_TOL):
            return False
        ints = self.integer
        if np.any(np.abs(x[ints] - np.round(x[ints])) > 1e-9):
            return False
        for cols, coef, lo, hi in self.rows:
            v = float(coef @ x[cols])
            if v < lo - LINEAR_TOL * (1 + abs(lo)) or v > hi + LINEAR_TOL * (1 + abs(hi)):
                return False
        if any(cv.value(x) > cv.ub + FEASTOL for cv in self.convex):
            return False
        return all(np.hypot(*ap.u(x)) ** 2 >= ap.R**2 - FEASTOL for ap in self.apart)


class Unsupported(ValueError):
    """A row that is neither linear, convex nor two discs apart."""


def read(model) -> _Program:
    """The active program of a Pyomo ``model`` (Unsupported: a row of another kind)."""
    import pyomo.environ as pyo
    from pyomo.repn.standard_repn import generate_standard_repn

    index: dict[int, int] = {}
    variables: list = []

    def col(v) -> int:
        j = index.get(id(v))
        if j is None:
            j = index[id(v)] = len(variables)
            variables.append(v)
        return j

    linear_rows, quadratic = [], []
    for con in model.component_data_objects(pyo.Constraint, active=True):
        repn = generate_standard_repn(con.body, quadratic=True)
        if repn.nonlinear_expr is not None:
            raise Unsupported(f"{con.name}: not quadratic")
        lo = pyo.value(con.lower) if con.has_lb() else -math.inf
        hi = pyo.value(con.upper) if con.has_ub() else math.inf
        const = float(pyo.value(repn.constant))
        lin: dict[int, float] = {}
        for v, a in zip(repn.linear_vars, repn.linear_coefs, strict=True):
            lin[col(v)] = lin.get(col(v), 0.0) + float(pyo.value(a))
        if not repn.quadratic_vars:
            cols = np.array(list(lin), dtype=np.int32)
            linear_rows.append((cols, np.array([lin[j] for j in lin]), lo - const, hi - const))
            continue
        quad = [
            ((col(a), col(b)), float(pyo.value(k)))
            for (a, b), k in zip(repn.quadratic_vars, repn.quadratic_coefs, strict=True)
        ]
        quadratic.append((con.name, quad, lin, const, lo, hi))
    objective = next(model.component_data_objects(pyo.Objective, active=True), None)
    obj_lin: dict[int, float] = {}
    offset = 0.0
    if objective is not None:
        repn = generate_standard_repn(objective.expr, quadratic=False)
        if repn.nonlinear_expr is not None or repn.quadratic_vars:
            raise Unsupported("the objective is not linear")
        sign = 1.0 if objective.sense == pyo.minimize else -1.0
        offset = sign * float(pyo.value(repn.constant))
        for v, a in zip(repn.linear_vars, repn.linear_coefs, strict=True):
            obj_lin[col(v)] = obj_lin.get(col(v), 0.0) + sign * float(pyo.value(a))
    convex, apart = [], []
    for name, quad, lin, const, lo, hi in quadratic:
        q = np.array(sorted({j for (a, b), _ in quad for j in (a, b)}), dtype=np.int32)
        at = {int(j): k for k, j in enumerate(q)}
        Q = np.zeros((len(q), len(q)))
        for (a, b), k in quad:
            ia, ib = at[a], at[b]
            if ia == ib:
                Q[ia, ia] += k
            else:
                Q[ia, ib] += k / 2
                Q[ib, ia] += k / 2
        eig = np.linalg.eigvalsh(Q)
        scale = max(1.0, float(np.max(np.abs(eig))))
        if eig.min() >= -1e-9 * scale:
            sign = 1.0
        elif eig.max() <= 1e-9 * scale:
            sign = -1.0
        else:
            raise Unsupported(f"{name}: indefinite")
        # sign·body is convex: sign·body <= sign·(hi or lo) is a convex row, >= an apart row
        upper, lower = (hi, lo) if sign > 0 else (-lo, -hi)
        sQ, slin, sconst = sign * Q, {j: sign * a for j, a in lin.items()}, sign * const
        if upper < math.inf:
            convex.append(_Convex(q, sQ, slin, sconst, upper))
        if lower > -math.inf:
            apart.append(_apart(name, q, sQ, slin, sconst, lower))
    apart = [a for a in apart if a is not None]
    n = len(variables)
    lo_b = np.array([-math.inf if v.lb is None else float(v.lb) for v in variables])
    hi_b = np.array([math.inf if v.ub is None else float(v.ub) for v in variables])
    integer = np.array([v.is_integer() or v.is_binary() for v in variables], dtype=bool)
    c = np.zeros(n)
    for j, a in obj_lin.items():
        c[j] = a
    program = _Program(variables, lo_b, hi_b, integer, linear_rows, convex, apart, c, offset)
    program.epigraph = _epigraphs(program)
    return program


def _apart(name, q, Q, lin, const, lower) -> _Apart | None:
    """``x·Q·x + lin·x + const >= lower`` as ``|L x + d| >= R`` (None: always true)."""
    lam, vec = np.linalg.eigh(Q)
    keep = lam > 1e-9 * max(1.0, float(lam.max()))
    lam, vec = lam[keep], vec[:, keep]
    L = np.sqrt(lam)[:, None] * vec.T
    at = {int(j): k for k, j in enumerate(q)}
    lq = np.zeros(len(q))
    for j, a in lin.items():
        if j not in at:
            raise Unsupported(f"{name}: a linear term outside the squares")
        lq[at[j]] = a
    d = (vec.T @ lq) / (2 * np.sqrt(lam))
    if np.max(np.abs(2 * L.T @ d - lq), initial=0.0) > 1e-9 * max(1.0, float(np.abs(lq).max())):
        raise Unsupported(f"{name}: not a sum of squares")
    r2 = lower - (const - float(d @ d))
    if r2 <= 0:
        return None
    if L.shape[0] > 2:
        raise Unsupported(f"{name}: discs apart in more than two dimensions")
    angles = [2 * math.pi * k / START_VERTICES for k in range(START_VERTICES)]
    return _Apart(q, L, d, math.sqrt(r2), angles)


def _epigraphs(p: _Program) -> dict[int, tuple[int, float]]:
    """Convex rows ``a·t >= rest(x)`` whose ``t`` is in no other quadratic row and costs
    nothing negative: the QP that finds a point puts ``rest/a`` in the objective for ``t``."""
    count: dict[int, int] = {}
    for cv in p.convex:
        for j in set(cv.lin) | {int(j) for j in cv.q}:
            count[j] = count.get(j, 0) + 1
    for ap in p.apart:
        for j in ap.q:
            count[int(j)] = count.get(int(j), 0) + 1
    out = {}
    for i, cv in enumerate(p.convex):
        quad = {int(j) for j in cv.q}
        ts = [j for j, a in cv.lin.items() if j not in quad and a < 0 and count[j] == 1]
        if len(ts) == 1 and p.c[ts[0]] >= 0:
            out[i] = (ts[0], -cv.lin[ts[0]])
    return out


def _interval(coef: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> tuple[float, float]:
    low = np.where(coef > 0, coef * lo, coef * hi)
    high = np.where(coef > 0, coef * hi, coef * lo)
    with np.errstate(invalid="ignore"):
        return float(np.sum(low[coef != 0])), float(np.sum(high[coef != 0]))


class OuterSolver:
    """The outer approximation as a solver of :func:`tamp_grounder_opt.backends.run`: it reads
    the model afresh at every solve (groups switched, rows added), like a persistent one."""

    def __init__(self) -> None:
        self.rounds = 0
        self.masters = 0

    def solve(self, model, time_limit: float, gap: float = 0.0, start: bool = False) -> Outcome:
        began = time.monotonic()
        outcome, p, rounds = self._solve(model, time_limit, gap, start)
        if p is not None and log.isEnabledFor(logging.DEBUG):
            log.debug(
                "      outer: %s in %d rounds, %.2f s; %d apart rows (%d vertices), "
                "%d convex rows (%d cuts)",
                outcome.status,
                rounds,
                time.monotonic() - began,
                len(p.apart),
                sum(len(a.angles) for a in p.apart),
                len(p.convex),
                sum(len(c.cuts) for c in p.convex),
            )
        return outcome

    def _solve(self, model, time_limit: float, gap: float, start: bool):
        deadline = time.monotonic() + time_limit
        try:
            p = read(model)
        except Unsupported as err:
            return Outcome("error", reason=f"outer: {err}"), None, 0
        for cv in p.convex:
            cv.grid(p.lo, p.hi, GRID_STEPS)
        best: np.ndarray | None = None
        best_value = math.inf
        if start:
            x0 = np.array([np.nan if v.value is None else float(v.value) for v in p.vars])
            if not np.any(np.isnan(x0)):
                best, best_value = self._offer(p, x0, best, best_value)
            if best is None and not np.any(np.isnan(x0)):
                self._cut_all(p, x0)
        bound = -math.inf
        rounds = 0
        for rounds in range(1, MAX_ROUNDS + 1):  # noqa: B007 - reported
            self.rounds += 1
            left = deadline - time.monotonic()
            if left <= 0:
                break
            status, x, master_bound = self._master(p, left, best)
            if status == "infeasible":
                if best is not None:  # numerics: the incumbent is feasible; stop on it
                    break
                return Outcome("infeasible"), p, rounds
            if status != "optimal":
                if status == "timeout":
                    break
                return Outcome("error", reason=f"outer: master {status}"), p, rounds
            bound = max(bound, master_bound)
            before = best
            if best is None or best_value - bound > _target(best_value, gap):
                best, best_value = self._offer(p, x, best, best_value)
                qp = self._point(p, x, deadline)
                if qp is not None:
                    best, best_value = self._offer(p, qp, best, best_value)
                    # the cheapest point of the master's choices, the cuts of some rows
                    # dropped: a tangent plane there is where the master needs one
                    self._cut_all(p, self._least(p, qp))
            if best is not None and best_value - bound <= _target(best_value, gap):
                break
            refined = any([ap.refine(x) for ap in p.apart])
            refined |= self._cut_violated(p, x)
            if best is not before and best is not None:
                self._cut_all(p, best)
                refined = True
            if not refined:
                # the master's solution satisfies every row: it was offered, and only the
                # tolerances keep the gap open
                break
        if best is None:
            if time.monotonic() < deadline:
                return (
                    Outcome("error", reason="outer: no point found and nothing to refine"),
                    p,
                    rounds,
                )
            return (
                Outcome("timeout", reason="time limit reached in the outer approximation"),
                p,
                rounds,
            )
        for v, value in zip(p.vars, best, strict=True):
            v.set_value(
                float(round(value)) if v.is_binary() or v.is_integer() else float(value),
                skip_validation=True,
            )
        bound = min(bound, best_value)
        closed = proven(best_value, bound)
        if closed and gap == 0.0:
            return Outcome("optimal", best_value, bound), p, rounds
        if closed:
            reason = ""
        elif time.monotonic() >= deadline:
            reason = "time limit"
        else:
            reason = "outer: the gap did not close"
        return Outcome("feasible", best_value, bound, reason), p, rounds

    # ------------------------------------------------------------------ rounds
    @staticmethod
    def _offer(p: _Program, x: np.ndarray, best, best_value):
        x = OuterSolver._least(p, x)
        if not p.feasible(x):
            return best, best_value
        value = p.objective(x)
        if value < best_value:
            return x, value
        return best, best_value

    @staticmethod
    def _least(p: _Program, x: np.ndarray) -> np.ndarray:
        """``x`` with every epigraph at its least."""
        x = x.copy()
        for i, (t, a) in p.epigraph.items():
            cv = p.convex[i]
            x[t] = max(p.lo[t], (cv.value(x) - cv.lin[t] * x[t] - cv.ub) / a)
        return x

    @staticmethod
    def _cut_violated(p: _Program, x: np.ndarray) -> bool:
        added = False
        for cv in p.convex:
            if cv.value(x) > cv.ub + FEASTOL:
                cv.cuts.append(cv.cut(x))
                added = True
        return added

    @staticmethod
    def _cut_all(p: _Program, x: np.ndarray) -> None:
        for cv in p.convex:
            cv.cuts.append(cv.cut(x))

    def _master(self, p: _Program, left: float, best):
        """The MILP relaxation: status, solution, bound."""
        import highspy

        self.masters += 1
        inf = highspy.kHighsInf
        h = quiet_highs()
        n = p.n
        lo, hi = p.lo, p.hi
        h.addVars(n, np.clip(lo, -inf, inf), np.clip(hi, -inf, inf))
        h.changeColsCost(n, np.arange(n, dtype=np.int32), p.c)
        for cols, coef, rlo, rhi in p.rows:
            if len(cols):
                h.addRow(max(rlo, -inf), min(rhi, inf), len(cols), cols, coef)
            elif rlo > LINEAR_TOL or rhi < -LINEAR_TOL:
                return "infeasible", None, math.inf
        for cv in p.convex:
            for cols, coef, rhs in cv.cuts:
                h.addRow(-inf, rhs, len(cols), cols, coef)
        start = None if best is None else list(best)
        binaries = []
        for ap in p.apart:
            rows = []
            for normal, height in ap.sides():
                coef = normal @ ap.L
                rhs = height - float(normal @ ap.d)
                low, high = _interval(coef, lo[ap.q], hi[ap.q])
                if not math.isfinite(low):
                    return "a disc pair over unbounded variables", None, -math.inf
                if low >= rhs:
                    rows = None  # this side holds whatever the values
                    break
                if high >= rhs:
                    rows.append((coef, rhs, low))
            if rows is None:
                continue
            if not rows:
                return "infeasible", None, math.inf
            first = n + len(binaries)
            for k, (coef, rhs, low) in enumerate(rows):
                z = first + k
                binaries.append(z)
                h.addVar(0.0, 1.0)
                # coef·x >= rhs when z = 1, >= low (true within the bounds) when z = 0
                cols = np.append(ap.q, z).astype(np.int32)
                h.addRow(low, inf, len(cols), cols, np.append(coef, low - rhs))
                if start is not None:
                    start.append(1.0 if float(coef @ best[ap.q]) >= rhs - LINEAR_TOL else 0.0)
            zs = np.arange(first, first + len(rows), dtype=np.int32)
            h.addRow(1.0, inf, len(zs), zs, np.ones(len(zs)))
        ints = [j for j in range(n) if p.integer[j]] + binaries
        if ints:
            h.changeColsIntegrality(
                len(ints),
                np.array(ints, dtype=np.int32),
                np.array([highspy.HighsVarType.kInteger] * len(ints)),
            )
        for option, value in {
            **HIGHS_SEARCH,
            "mip_rel_gap": 0.0,
            "mip_abs_gap": PROOF_GAP / 10,
            "time_limit": left,
        }.items():
            h.setOptionValue(option, value)
        if start is not None and ints:
            sol = highspy.HighsSolution()
            sol.col_value = start
            sol.value_valid = True
            h.setSolution(sol)
        h.run()
        status = h.getModelStatus()
        if status in (highspy.HighsModelStatus.kInfeasible,):
            return "infeasible", None, math.inf
        if status == highspy.HighsModelStatus.kTimeLimit:
            return "timeout", None, -math.inf
        if status != highspy.HighsModelStatus.kOptimal:
            return h.modelStatusToString(status), None, -math.inf
        x = np.array(h.getSolution().col_value[:n])
        info = h.getInfo()
        bound = info.mip_dual_bound if ints else info.objective_function_value
        return "optimal", x, float(bound)

    def _point(self, p: _Program, x: np.ndarray, deadline: float) -> np.ndarray | None:
        """A point of the program near the master's ``x``: its integers fixed, each apart row
        the half-plane tangent at ``x``'s angle, the epigraphs in the objective (a convex QP)."""
        import highspy

        left = deadline - time.monotonic()
        if left <= 0:
            return None
        inf = highspy.kHighsInf
        n = p.n
        lo, hi = p.lo.copy(), p.hi.copy()
        lo[p.integer] = hi[p.integer] = np.round(x[p.integer])
        ts = {t for t, _ in p.epigraph.values()}
        for t in ts:
            lo[t] = hi[t] = 0.0
        c = p.c.copy()
        hess = np.zeros((n, n))
        for i, (t, a) in p.epigraph.items():
            cv, w = p.convex[i], p.c[t] / a
            c[t] = 0.0
            # a·t >= rest, rest = value without the t term - ub: w·rest in the objective
            for j, k in cv.lin.items():
                if j != t:
                    c[j] += w * k
            hess[np.ix_(cv.q, cv.q)] += 2 * w * cv.Q
        h = quiet_highs()
        h.addVars(n, np.clip(lo, -inf, inf), np.clip(hi, -inf, inf))
        h.changeColsCost(n, np.arange(n, dtype=np.int32), c)
        for cols, coef, rlo, rhi in p.rows:
            if len(cols) and not ts.intersection(int(j) for j in cols):
                h.addRow(max(rlo, -inf), min(rhi, inf), len(cols), cols, coef)
        for i, cv in enumerate(p.convex):
            if i not in p.epigraph:
                for cols, coef, rhs in cv.cuts:
                    h.addRow(-inf, rhs, len(cols), cols, coef)
        for ap in p.apart:
            u = ap.u(x)
            if ap.L.shape[0] == 1:
                normal = np.array([1.0 if u[0] >= 0 else -1.0])
            else:
                norm = float(np.hypot(*u))
                normal = u / norm if norm > 1e-12 else np.array([1.0, 0.0])
            # normal·(L x + d) >= R, a hair outside so that the row's tolerance stays outside
            coef = normal @ ap.L
            h.addRow(ap.R + 2 * LINEAR_TOL - float(normal @ ap.d), inf, len(ap.q), ap.q, coef)
        if np.any(hess):
            lower = np.tril(hess)
            csc = _csc(lower)
            h.passHessian(n, len(csc[2]), highspy.HessianFormat.kTriangular, *csc)
        h.setOptionValue("time_limit", left)
        h.run()
        if h.getModelStatus() != highspy.HighsModelStatus.kOptimal:
            return None
        return np.array(h.getSolution().col_value)


def _csc(lower: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    n = lower.shape[0]
    start, index, value = [0], [], []
    for j in range(n):
        rows = np.nonzero(lower[:, j])[0]
        index.extend(int(i) for i in rows)
        value.extend(float(lower[i, j]) for i in rows)
        start.append(len(index))
    return (
        np.array(start, dtype=np.int32),
        np.array(index, dtype=np.int32),
        np.array(value, dtype=float),
    )


def _target(value: float, gap: float) -> float:
    return max(gap, PROOF_GAP) * max(1.0, abs(value))
