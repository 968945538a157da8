"""A linear mixed-integer program on an integer lattice, and when its optimum is exact.

CP-SAT solves integer programs only. A grounding program
(:mod:`tamp_grounder_opt.formulation.model`) is put on a lattice of step ``s`` metres: every
continuous variable becomes ``x = s·z`` with ``z`` an integer, every row is scaled to integer
coefficients, and big-M rows become indicator rows.

**Rows.** A row ``a·x >= r`` (each side of a two-sided row apart) in lattice units is
``Σ a_j u_j z_j >= r`` with ``u_j = s`` for a continuous column and 1 for an integer one. It is
divided by its smallest continuous coefficient (or, with none, its smallest coefficient) and
multiplied by the least ``k <= 12`` that makes every coefficient an integer (within float noise).
Over integers, ``Σ q z >= r'`` is then the same set as ``Σ q z >= ceil(r')``: the integer row is
*faithful*, the same program as the continuous one restricted to lattice points. A row whose
coefficients no small ``k`` makes integral is multiplied by ``10^4 / min|coefficient|``, its
coefficients rounded, and its right-hand side raised by the rounding error times the largest
``|z|`` the bounds allow: the integer row then implies the continuous one (*conservative*), so
the lattice program never accepts a point that the continuous row rejects. Equalities are two
rows, rounded the same way.

**Indicators.** A row with continuous variables and a binary ``d`` such that one value of ``d``
makes the row hold for every value within the variables' bounds (interval arithmetic, 1e-9
tolerance) is a big-M row: it becomes ``row with d at its other value``, enforced only when ``d``
takes that value (CP-SAT's ``OnlyEnforceIf``). The big-M coefficient, computed from the
bounds and usually off the lattice, disappears; what remains is the rule itself (Eq. 2's
half-plane).

**Bounds.** Continuous bounds are widened outwards to the lattice (a bound on it, within noise,
is kept). In a grounding program no rule is a variable bound: the table is a group of rows, and
bounds only *confine* buffers near the hand's path (:mod:`tamp_grounder_opt.formulation.bounds`),
an argument that holds for any box containing the implied one; so widening keeps every rule and the
confinement exact. A variable without an upper bound is allowed when it is an *epigraph*
variable ``t``: minimised (objective coefficient >= 0) and met only in rows ``t >= l(x)`` with
no other epigraph variable (the L1 objective's ``u >= ±(x' - x)``). It gets the upper bound
``max l`` over the widened box (rounded up to the lattice), which binds nowhere: any feasible
point can lower ``t`` to it, and an optimum has ``t = max_r l_r(x)`` anyway.

**When the lattice optimum is the continuous one** (:attr:`Lattice.exact`). Suppose every row is
faithful and, in lattice units, the objective has integer coefficients, and

1. every row with continuous variables (other than epigraph rows and rows marked valid) is,
   after the division above with ``k = 1``, a *difference constraint*: continuous coefficients
   ``+1`` alone, ``-1`` alone, or ``+1`` and ``-1``, with integer coefficients on the integer
   variables and an integer right-hand side;
2. every epigraph variable's lower bounds ``l_r`` (and its own lower bound) are integer-valued
   at integer points, and the difference of any two of them is ``g·(z_i - z_j)`` or ``g·z_i``
   plus terms in integer variables and a constant, all divisible by ``g``.

Fix the integer variables at any values. What remains is a polyhedron ``P`` of difference
constraints with integer right-hand sides inside an integer box, and the objective
``f(z) = Σ_t w_t max_r l_{t,r}(z) + (linear)``, ``w_t >= 0``. On each *cell* of ``P`` (the points
where a given ``l_{t,r}`` attains each maximum), ``f`` is linear, and the cell is ``P`` with the
extra rows ``l_{t,r} >= l_{t,r'}``, which by (2) are difference constraints with integer
right-hand sides. A system of difference constraints has a totally unimodular matrix (the
transpose of a network matrix; bounds add unit rows), so every cell is an integral polytope and
``f`` attains its minimum over the cell at an integer vertex; the cells cover ``P``, so the
minimum over ``P`` is attained on the lattice (with the epigraph variables at ``max_r l``, which
is integer too). This is the minimum-cost tension problem: the L1 length of the hand's path over
difference constraints, the dual of a minimum-cost flow. A non-empty integral polytope has a
lattice point, so the lattice program is feasible exactly when the continuous one is. Taking
the minimum over the integer variables' values: **the lattice program's optimum equals the
continuous optimum, and it is infeasible exactly when the continuous program is.** Rows marked
valid inequalities (:func:`.program.mark_valid`: cuts that every feasible point satisfies)
leave the argument alone: without them the continuous optimum is the same, and, since lattice
points of the program are feasible points, they cut off none of those either.

**A cap on the cost.** A row ``c·x <= B`` whose coefficients are the objective's (the row
"costs at most the budget" that the grounder's guesses add) is not translated as a row: it
becomes ``Σ objective·z <= floor(B / scale)`` in the objective's lattice units. Without it the
lattice optimum is the continuous one (above), and both programs then say the same thing: some
point costs at most ``B`` exactly when the optimum does, and the lattice optimum, an integer
number of units, is at most ``B`` exactly when it is at most the floor. So a capped program is
exact when the uncapped one is, and an infeasible capped program proves that nothing costs
that little.

Grounding programs of problems whose sizes, offsets and poses are multiples of the lattice
(generated problems: 0.1 mm, half sizes 0.05 mm; the margin is 1e-5 m) satisfy all of this on
the default 1e-5 m lattice. When they do not, the lattice program is still solved, and its
optimum is only *optimal on the lattice*: never reported as proven.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from tamp_grounder_opt.backends.program import LinearProgram

NOISE = 1e-6
"""Float noise, in lattice units (plus ``REL_NOISE`` times the value): a number within it of
an integer is that integer. 1e-6 units of a 1e-5 m lattice is 1e-11 m."""
REL_NOISE = 1e-9
TOL = 1e-9
"""Tolerance (in the program's units) of the redundancy test that finds indicator rows."""
MULTIPLIERS = 12
"""Row multipliers tried to reach integer coefficients, before rounding conservatively."""
PRECISION = 1e4
"""What the smallest coefficient of a row that must be rounded is scaled to."""


class LatticeError(ValueError):
    """A program that cannot be put on a lattice (a variable without finite bounds)."""


@dataclass
class IntRow:
    """``Σ coefs·z >= lo``, enforced only when ``literal`` (column, value) holds, if given."""

    cols: list[int]
    coefs: list[int]
    lo: int
    literal: tuple[int, int] | None = None


@dataclass
class Lattice:
    step: float
    unit: np.ndarray  # per column: step (continuous) or 1 (integer)
    lo: np.ndarray  # per column, integer bounds of z
    hi: np.ndarray
    rows: list[IntRow]
    objective: dict[int, int]
    objective_scale: float
    """The continuous objective is ``objective_scale · Σ objective[j]·z_j + offset``."""
    offset: float
    unfaithful: list[str] = field(default_factory=list)
    """Why the integer program is stricter than the lattice program (empty: it is the same)."""
    inexact: list[str] = field(default_factory=list)
    """Why the lattice optimum may differ from the continuous one (empty: it is the same)."""
    indicators: int = 0
    widened: int = 0
    cap: int | None = None
    """The objective, in its lattice units, is at most this (none: no cap)."""

    @property
    def exact(self) -> bool:
        return not self.unfaithful and not self.inexact

    def why_not_exact(self) -> str:
        reasons = self.unfaithful + self.inexact
        more = f" (and {len(reasons) - 3} more)" if len(reasons) > 3 else ""
        return "; ".join(reasons[:3]) + more

    def values(self, z: np.ndarray) -> np.ndarray:
        return np.asarray(z, dtype=float) * self.unit


def _near_int(v) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    return np.abs(v - np.round(v)) <= NOISE + REL_NOISE * np.abs(v)


def _floor(v: float) -> int:
    return int(math.floor(v + NOISE + REL_NOISE * abs(v)))


def _ceil(v: float) -> int:
    return int(math.ceil(v - NOISE - REL_NOISE * abs(v)))


Cache = dict
"""Rows already translated, by their content (a grounding program is solved many times with
groups switched on and off: lazy rounds, IIS checks); give :func:`translate` the same dict."""
CACHE_ROWS = 200_000


def translate(lp: LinearProgram, step: float, cache: Cache | None = None) -> Lattice:
    """``lp`` on the lattice of ``step`` (see the module docstring); raises LatticeError."""
    if not step > 0:
        raise LatticeError(f"the lattice step must be positive (got {step})")
    caps = _caps(lp)
    if caps:
        keep = np.ones(lp.shape[0], dtype=bool)
        keep[caps] = False
        lat = translate(_rows(lp, keep), step, cache)
        lat.cap = _floor(float(np.min(lp.row_hi[caps])) / lat.objective_scale)
        return lat
    m, n = lp.shape
    cont = ~lp.integer
    unit = np.where(cont, step, 1.0)
    csc = lp.A.tocsc()
    epigraph = _epigraph_columns(lp, csc)
    col_lo, col_hi = lp.col_lo.copy(), lp.col_hi.copy()
    others = np.ones(n, dtype=bool)
    others[list(epigraph)] = False
    lo, hi, widened = _lattice_bounds(lp, col_lo, col_hi, cont, unit, others)
    wide_lo, wide_hi = lo * unit, hi * unit  # the widened bounds, in the program's units
    for j in epigraph:
        # over the widened box, so that the bound never binds there either
        col_hi[j] = _epigraph_bound(lp, csc, j, wide_lo, wide_hi)
    epi_lo, epi_hi, _ = _lattice_bounds(lp, col_lo, col_hi, cont, unit, ~others)
    lo[~others], hi[~others] = epi_lo[~others], epi_hi[~others]
    lat = Lattice(step, unit, lo, hi, [], {}, 1.0, lp.offset, widened=widened)
    zmax = np.maximum(np.abs(lo), np.abs(hi)).astype(float)
    binary = lp.binaries()
    epi_rows: dict[int, list[tuple[np.ndarray, np.ndarray, float]]] = {j: [] for j in epigraph}
    for i in range(m):
        start, end = lp.A.indptr[i], lp.A.indptr[i + 1]
        cols, vals = lp.A.indices[start:end], lp.A.data[start:end]
        keep = vals != 0
        cols, vals = cols[keep], vals[keep]
        for sign, rhs in ((1.0, lp.row_lo[i]), (-1.0, -lp.row_hi[i])):
            if not np.isfinite(rhs):
                continue
            a, r = sign * vals, float(rhs)
            key = (step, r, cols.tobytes(), a.tobytes(), col_lo[cols].tobytes())
            key += (col_hi[cols].tobytes(), binary[cols].tobytes(), cont[cols].tobytes())
            form = None if cache is None else cache.get(key)
            if form is None:
                form = _best_form(cols, a, r, col_lo, col_hi, binary, cont, unit, zmax, step)
                if cache is not None:
                    if len(cache) > CACHE_ROWS:
                        cache.clear()
                    cache[key] = form
            row, exact_form, cols_s, a_s, r_s, faithful = form
            if not faithful:
                lat.unfaithful.append(f"row {i} rounded conservatively")
            lat.indicators += row is not None and row.literal is not None
            if row is None:
                continue
            lat.rows.append(row)
            mine = [j for j in cols_s if j in epigraph]
            if lp.is_valid(i):
                continue
            if mine:
                epi_rows[mine[0]].append((cols_s, a_s, r_s))
            elif not exact_form:
                lat.inexact.append(f"row {i} is not a difference constraint on the lattice")
    for j, rows in epi_rows.items():
        why = _epigraph_exact(j, rows, lo[j] if np.isfinite(lp.col_lo[j]) else None, cont)
        if why:
            lat.inexact.append(f"column {lp.names[j] if lp.names else j}: {why}")
    _objective(lp, lat)
    return lat


def _caps(lp: LinearProgram) -> list[int]:
    """The rows ``c·x <= B`` whose coefficients are exactly the objective's."""
    if not lp.has_objective:
        return []
    nz = np.flatnonzero(lp.c)
    out = []
    for i in range(lp.shape[0]):
        start, end = lp.A.indptr[i], lp.A.indptr[i + 1]
        if end - start != len(nz) or np.isfinite(lp.row_lo[i]) or not np.isfinite(lp.row_hi[i]):
            continue
        order = np.argsort(lp.A.indices[start:end])
        cols, vals = lp.A.indices[start:end][order], lp.A.data[start:end][order]
        if np.array_equal(cols, nz) and np.array_equal(vals, lp.c[nz]):
            out.append(i)
    return out


def _rows(lp: LinearProgram, keep: np.ndarray) -> LinearProgram:
    """``lp`` with only the rows ``keep`` (a mask)."""
    names = [n for n, k in zip(lp.row_names, keep, strict=True) if k] if lp.row_names else []
    return replace(
        lp,
        A=lp.A[np.flatnonzero(keep)],
        row_lo=lp.row_lo[keep],
        row_hi=lp.row_hi[keep],
        valid=None if lp.valid is None else lp.valid[keep],
        row_names=names,
    )


def _epigraph_columns(lp: LinearProgram, csc) -> set[int]:
    """Continuous columns without upper bound, minimised, met only in rows that bound them
    from below, none of those rows holding another such column (rows marked valid are not
    counted)."""
    m, n = lp.shape
    candidates = set()
    for j in range(n):
        if lp.integer[j] or lp.c[j] < 0 or np.isfinite(lp.col_hi[j]):
            continue
        rows = csc.indices[csc.indptr[j] : csc.indptr[j + 1]]
        vals = csc.data[csc.indptr[j] : csc.indptr[j + 1]]
        for i, a in zip(rows, vals, strict=True):
            if a == 0 or lp.is_valid(i):
                continue
            lo_f, hi_f = np.isfinite(lp.row_lo[i]), np.isfinite(lp.row_hi[i])
            if not ((lo_f and not hi_f and a > 0) or (hi_f and not lo_f and a < 0)):
                break
        else:
            candidates.add(j)
    csr = lp.A
    out = set(candidates)
    for i in range(m):
        if lp.is_valid(i):
            continue
        mine = [j for j in csr.indices[csr.indptr[i] : csr.indptr[i + 1]] if j in candidates]
        if len(mine) > 1:
            out -= set(mine)
    return out


def _epigraph_bound(lp, csc, j, col_lo, col_hi) -> float:
    """The largest lower bound that ``j``'s rows give it over the other columns' bounds."""
    best = lp.col_lo[j] if np.isfinite(lp.col_lo[j]) else -np.inf
    for i in csc.indices[csc.indptr[j] : csc.indptr[j + 1]]:
        if lp.is_valid(i):
            continue
        start, end = lp.A.indptr[i], lp.A.indptr[i + 1]
        cols, vals = lp.A.indices[start:end], lp.A.data[start:end]
        sign, rhs = (1.0, lp.row_lo[i]) if np.isfinite(lp.row_lo[i]) else (-1.0, -lp.row_hi[i])
        a = sign * vals
        au = a[cols == j][0]
        rest = cols != j
        # t >= (rhs - a_rest·x) / au: its largest value over the box
        high = rhs - _min_activity(a[rest], col_lo[cols[rest]], col_hi[cols[rest]])
        best = max(best, high / au)
    if not np.isfinite(best):
        raise LatticeError(f"variable {lp.names[j] if lp.names else j} has no finite bound")
    return best


def _lattice_bounds(lp, col_lo, col_hi, cont, unit, which):
    """Integer bounds of the columns ``which`` (a mask; the others 0), and how many were
    widened."""
    n = len(col_lo)
    lo, hi = np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.int64)
    widened = 0
    for j in np.flatnonzero(which):
        if not (np.isfinite(col_lo[j]) and np.isfinite(col_hi[j])):
            name = lp.names[j] if lp.names else str(j)
            raise LatticeError(
                f"variable {name} has no finite bounds (CP-SAT needs them; a cut on "
                "epigraph variables such as the L1 move costs must be marked: "
                "program.mark_valid)"
            )
        a, b = col_lo[j] / unit[j], col_hi[j] / unit[j]
        if cont[j]:
            lo[j], hi[j] = _floor(a), _ceil(b)  # outwards: bounds only confine (see above)
            widened += int(not _near_int(a)) + int(not _near_int(b))
        else:
            lo[j], hi[j] = _ceil(a), _floor(b)
    return lo, hi, widened


def _min_activity(a: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> float:
    with np.errstate(invalid="ignore"):
        return float(np.sum(np.minimum(a * lo, a * hi)))


def _best_form(cols, a, r, col_lo, col_hi, binary, cont, unit, zmax, step: float):
    """The integer row of ``a·x >= r`` (program units), as an indicator row when a binary
    allows: the first such binary whose row is faithful and a difference constraint, else
    the first faithful one, else the row as it is. Returns the row, whether it is a
    difference constraint, the columns, coefficients (lattice units) and right-hand side of
    the row as enforced, and whether the integer row is faithful."""
    forms = []
    if cont[cols].any() and binary[cols].any():
        for k, value in _indicators(cols, a, r, col_lo, col_hi, binary):
            at = int(np.flatnonzero(cols == k)[0])
            forms.append(((k, value), np.delete(cols, at), np.delete(a, at), r - a[at] * value))
    forms.append((None, cols, a, r))
    best = None
    for literal, cols_s, a_s, r_s in forms:
        a_z = a_s * unit[cols_s]
        row, difference, faithful = _integer_row(cols_s, a_z, r_s, cont, zmax)
        if row is not None:
            row.literal = literal
        candidate = (faithful, difference)
        if best is None or candidate > best[0]:
            best = (candidate, (row, difference, cols_s, a_z, r_s, faithful))
        if candidate == (True, True):
            break
    return best[1]


def _indicators(cols, a, r, col_lo, col_hi, binary) -> list[tuple[int, int]]:
    """The binaries of the row one of whose values makes the row redundant over the bounds,
    each with the other value (at which the row is then enforced), largest coefficient (the
    big-M) first."""
    terms = np.minimum(a * col_lo[cols], a * col_hi[cols])
    if not np.all(np.isfinite(terms)):
        return []
    total = float(terms.sum())
    found = []
    for at in np.flatnonzero(binary[cols]):
        rest = total - terms[at]
        for value in (0, 1):
            if rest + a[at] * value >= r - TOL * (1 + abs(r)):
                found.append((abs(a[at]), int(cols[at]), 1 - value))
    return [(k, v) for _, k, v in sorted(found, reverse=True)]


def _integer_row(cols, a, r, cont, zmax) -> tuple[IntRow | None, bool, bool]:
    """The integer row of ``Σ a z >= r`` (lattice units), whether it is a difference
    constraint with integer data (condition 1 of the module docstring), and whether it is
    faithful (else rounded conservatively)."""
    if len(cols) == 0:
        return (IntRow([], [], 1) if r > TOL * (1 + abs(r)) else None), True, True
    on_cont = cont[cols]
    alpha = float(np.min(np.abs(a[on_cont]))) if on_cont.any() else float(np.min(np.abs(a)))
    for k in range(1, MULTIPLIERS + 1):
        q = a * (k / alpha)
        if np.all(_near_int(q)):
            rhs = r * k / alpha
            coefs = [int(v) for v in np.round(q)]
            row = IntRow([int(c) for c in cols], coefs, _ceil(rhs))
            if not on_cont.any():
                return row, True, True  # over integers alone: the same set in both programs
            qc = sorted(np.round(q[on_cont]).astype(int).tolist())
            difference = qc in ([1], [-1], [-1, 1]) and k == 1 and bool(_near_int(rhs))
            return row, difference, True
    mu = PRECISION / alpha
    q = a * mu
    coefs = np.round(q)
    slack = float(np.sum(np.abs(q - coefs) * zmax[cols]))
    rhs = int(math.ceil(r * mu + slack))
    return IntRow([int(c) for c in cols], [int(v) for v in coefs], rhs), False, False


def _epigraph_exact(j, rows, lower_z, cont) -> str:
    """Condition 2 of the module docstring for epigraph column ``j`` ('' when it holds)."""
    funcs = []  # each lower bound l(z) as (coefficients by column, constant), in z of j
    for cols, a, r in rows:
        aj = a[cols == j][0]
        coef = {int(c): -v / aj for c, v in zip(cols, a, strict=True) if c != j}
        const = r / aj
        if not (all(_near_int(v) for v in coef.values()) and _near_int(const)):
            return "a lower bound is not integer-valued on the lattice"
        funcs.append((coef, const))
    if lower_z is not None:
        funcs.append(({}, float(lower_z)))
    for x in range(len(funcs)):
        for y in range(x + 1, len(funcs)):
            (cx, kx), (cy, ky) = funcs[x], funcs[y]
            diff = {c: cx.get(c, 0.0) - cy.get(c, 0.0) for c in set(cx) | set(cy)}
            diff = {c: v for c, v in diff.items() if abs(v) > NOISE}
            on = sorted(v for c, v in diff.items() if cont[c])
            if not on:
                continue
            g = abs(on[0]) if len(on) == 1 else on[-1]
            if not (len(on) == 1 or (len(on) == 2 and abs(on[0] + on[1]) <= NOISE)):
                return "two of its lower bounds differ by more than a difference"
            rest = [v for c, v in diff.items() if not cont[c]] + [kx - ky]
            if not all(_near_int(v / g) for v in rest):
                return "two of its lower bounds cross off the lattice"
    return ""


def _objective(lp: LinearProgram, lat: Lattice) -> None:
    if not lp.has_objective:
        return
    o = lp.c * lat.unit  # per unit of z
    nz = np.flatnonzero(o)
    if len(nz) == 0:
        return
    for k in range(1, MULTIPLIERS + 1):
        q = o[nz] * (k / lat.step)
        if np.all(_near_int(q)):
            lat.objective = {int(j): int(v) for j, v in zip(nz, np.round(q), strict=True)}
            lat.objective_scale = lat.step / k
            return
    scale = PRECISION / float(np.min(np.abs(o[nz])))
    lat.objective = {int(j): int(v) for j, v in zip(nz, np.round(o[nz] * scale), strict=True)}
    lat.objective_scale = 1.0 / scale
    lat.inexact.append("the objective's coefficients were rounded")


PACKING_MIN = 3
"""Fewer boxes than this in a packing are no more than the pairwise rows already say."""


@dataclass(frozen=True)
class Side:
    """One side of a box on one axis in lattice units, ``const + per_turn·t`` where ``t`` is
    the box's turn (a binary column, or none), at the column ``base`` (none: fixed)."""

    base: int | None
    const: int
    per_turn: int


@dataclass(frozen=True)
class Box:
    """A box of a packing on the lattice, which CP-SAT keeps apart from the packing's other
    boxes (``NoOverlap2D``): per axis its low and high side. Whoever makes one rounds it so
    that two boxes the program keeps apart are apart here too
    (:func:`tamp_grounder_opt.search.packing.lattice_box`)."""

    turn: int | None
    low: tuple[Side, Side]
    high: tuple[Side, Side]
