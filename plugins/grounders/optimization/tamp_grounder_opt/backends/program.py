"""A linear mixed-integer program as arrays: from a Pyomo model or from an MPS file.

Solvers that are not driven through Pyomo (CP-SAT on a lattice, :mod:`.cpsat`) and the
comparison of solvers on exported programs (:mod:`tamp_grounder_opt.tools.compare`) read the
same form, so a program solved inside the grounder and the same program read back from its
MPS file go through exactly the same translation.

Rows are ``row_lo <= A x <= row_hi`` (an infinite side is absent), the objective is
``c x + offset``, minimised. Only the active constraints and objective of a Pyomo model (in
active blocks) are taken, as a solver would see them.
"""

from __future__ import annotations

import os
import weakref
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from tamp_core.files import replacing, write_text

if TYPE_CHECKING:  # imported where used: Pyomo's standard form resolves its deferred scipy,
    # and that imports scipy.stats (1-1.5 s), which a grounding that never compiles pays for
    from scipy import sparse

VALID_PREFIX = "valid_"
"""How a written file keeps the mark: a valid inequality's row name starts with it."""
_VALID: weakref.WeakSet = weakref.WeakSet()
"""Constraint components marked as *valid inequalities*: cuts that every feasible point
satisfies anyway, not rules of the program (see :func:`mark_valid`). Kept beside the model,
not in it: a Suffix on the model makes Pyomo's persistent interfaces warn on every solve."""


@dataclass
class LinearProgram:
    A: sparse.csr_array
    row_lo: np.ndarray
    row_hi: np.ndarray
    col_lo: np.ndarray
    col_hi: np.ndarray
    integer: np.ndarray  # bool per column
    c: np.ndarray
    offset: float = 0.0
    has_objective: bool = True
    names: list[str] = field(default_factory=list)
    valid: np.ndarray | None = None
    """Per row, whether it is a marked valid inequality (None: no row is)."""
    columns: list = field(default_factory=list)
    """The Pyomo variables of the columns, when read from a model (to write values back)."""
    row_names: list[str] = field(default_factory=list)

    @property
    def shape(self) -> tuple[int, int]:
        return self.A.shape

    def binaries(self) -> np.ndarray:
        return self.integer & (self.col_lo >= 0) & (self.col_hi <= 1)

    def integer_names(self) -> set[str]:
        """The names of the integer columns: the variables a start gives values to."""
        return {n for n, i in zip(self.names, self.integer, strict=True) if i}

    def is_valid(self, row: int) -> bool:
        return self.valid is not None and bool(self.valid[row])

    def objective(self, x: np.ndarray) -> float:
        return float(self.c @ x + self.offset)


def mark_valid(component) -> None:
    """Mark a constraint component of a model as valid inequalities (cuts implied by the rules,
    such as a lower bound on the cost that a relaxation proves). A translation may then leave
    them out of its argument that a program's optimum is exact; they stay in the program."""
    _VALID.add(component)


def from_pyomo(model) -> LinearProgram:
    """The active linear program of ``model`` (raises ValueError if it is not linear)."""
    from pyomo.repn.plugins.standard_form import (
        BoundType,
        LinearStandardFormCompiler,
        StandardFormFormat,
    )
    from scipy import sparse

    info = LinearStandardFormCompiler().write(model, format=StandardFormFormat.MIXED_STANDARD_FORM)
    A = sparse.csr_array(info.A)
    m, n = A.shape
    rhs = np.asarray(info.rhs, dtype=float)
    row_lo, row_hi = np.full(m, -np.inf), np.full(m, np.inf)
    kinds = np.array([bt for _, bt in info.rows], dtype=int).reshape(-1)
    lower = (kinds == BoundType.LOWER) | (kinds == BoundType.EQUALITY)
    upper = (kinds == BoundType.UPPER) | (kinds == BoundType.EQUALITY)
    row_lo[lower], row_hi[upper] = rhs[lower], rhs[upper]
    cols = list(info.columns)
    col_lo = np.array([-np.inf if v.lb is None else v.lb for v in cols], dtype=float)
    col_hi = np.array([np.inf if v.ub is None else v.ub for v in cols], dtype=float)
    integer = np.array([v.is_integer() or v.is_binary() for v in cols], dtype=bool)
    has_objective = info.c.shape[0] > 0
    c = info.c.toarray()[0] if has_objective else np.zeros(n)
    offset = float(info.c_offset[0]) if has_objective else 0.0
    valid = np.array([con.parent_component() in _VALID for con, _ in info.rows], dtype=bool)
    return LinearProgram(
        A,
        row_lo,
        row_hi,
        col_lo,
        col_hi,
        integer,
        c,
        offset,
        has_objective,
        [v.name for v in cols],
        valid,
        cols,
        _unique([con.name for con, _ in info.rows]),
    )


_LEGAL = str.maketrans({"[": "(", "]": ")", ",": "_", " ": "_", "'": "", '"': ""})
"""Pyomo's names made legal in LP files too (HiGHS replaces a name with brackets by c0, c1 ...)."""


def _unique(names: list[str]) -> list[str]:
    """Legal names, made unique (a ranged constraint is two rows)."""
    seen: dict[str, int] = {}
    out = []
    for name in names:
        name = name.translate(_LEGAL)
        seen[name] = seen.get(name, 0) + 1
        out.append(name if seen[name] == 1 else f"{name}#{seen[name]}")
    return out


def write(lp: LinearProgram, path: Path) -> None:
    """Write ``lp`` as MPS or LP (by the file's suffix), through HiGHS's writer: the file holds
    exactly the program a solver got (a program without objective gets a zero one)."""
    import highspy

    from tamp_grounder_opt.backends.highs import quiet_highs

    h = quiet_highs()
    m, n = lp.shape
    inf = highspy.kHighsInf

    def bounded(v: np.ndarray) -> np.ndarray:
        return np.clip(v, -inf, inf)

    h.addVars(n, bounded(lp.col_lo), bounded(lp.col_hi))
    if n:
        h.changeColsCost(n, np.arange(n, dtype=np.int32), lp.c.astype(float))
        kinds = [
            highspy.HighsVarType.kInteger if i else highspy.HighsVarType.kContinuous
            for i in lp.integer
        ]
        h.changeColsIntegrality(n, np.arange(n, dtype=np.int32), np.array(kinds))
    csr = lp.A
    for i in range(m):
        a, b = csr.indptr[i], csr.indptr[i + 1]
        h.addRow(
            bounded(lp.row_lo[i : i + 1])[0],
            bounded(lp.row_hi[i : i + 1])[0],
            b - a,
            csr.indices[a:b].astype(np.int32),
            csr.data[a:b],
        )
    h.changeObjectiveOffset(lp.offset)
    for j, name in enumerate(_unique(lp.names)):
        h.passColName(j, name)
    for i, name in enumerate(lp.row_names):
        h.passRowName(i, VALID_PREFIX + name if lp.is_valid(i) else name)
    path = Path(path)
    with replacing(path) as temporary:  # whole or not at all, never through a symlink
        staged = temporary.with_name(temporary.name + path.suffix)  # HiGHS reads the suffix
        try:
            status = h.writeModel(str(staged))
            if status == highspy.HighsStatus.kError:
                raise OSError(f"HiGHS could not write {path}")
            os.replace(staged, temporary)
        finally:
            staged.unlink(missing_ok=True)


START_SUFFIX = ".mst"
"""A program's start beside it: ``name value`` per integer variable (Gurobi's MIP-start form)."""


def write_start(lp: LinearProgram, path: Path) -> None:
    """Write the current values of ``lp``'s integer columns (read from a model) as a start."""
    names = _unique(lp.names)
    lines = [
        f"{names[j]} {round(v.value)}"
        for j, v in enumerate(lp.columns)
        if lp.integer[j] and v.value is not None
    ]
    write_text(path, "# MIP start\n" + "".join(f"{line}\n" for line in lines))


def read_start(path: Path) -> dict[str, float]:
    """A start written by :func:`write_start`: value by variable name (ValueError naming the
    file and line when a line is not ``name value``)."""
    values = {}
    for number, line in enumerate(path.read_text().splitlines(), start=1):
        if not line.strip() or line.startswith("#"):
            continue
        fields = line.split()
        try:
            name, value = fields
            values[name] = float(value)
        except ValueError:
            raise ValueError(
                f"{path}: line {number}: expected 'name value', got {line!r}"
            ) from None
    return values


def from_file(path: Path) -> LinearProgram:
    """A program from an MPS (or LP) file, read by HiGHS; rows named ``valid_...`` (as
    :func:`write` names marked ones) are marked valid inequalities."""
    import highspy
    from scipy import sparse

    from tamp_grounder_opt.backends.highs import quiet_highs

    h = quiet_highs()
    status = h.readModel(str(path))
    if status == highspy.HighsStatus.kError:
        raise ValueError(f"{path}: HiGHS cannot read this program")
    lp = h.getLp()
    n, m = lp.num_col_, lp.num_row_
    a = lp.a_matrix_
    A = sparse.csc_array(
        (np.asarray(a.value_), np.asarray(a.index_), np.asarray(a.start_)), shape=(m, n)
    ).tocsr()
    kinds = list(lp.integrality_) if len(lp.integrality_) else []
    integer = np.array([k == highspy.HighsVarType.kInteger for k in kinds] or [False] * n)
    sign = -1.0 if lp.sense_ == highspy.ObjSense.kMaximize else 1.0
    inf = highspy.kHighsInf

    def finite(v) -> np.ndarray:
        v = np.array(v, dtype=float)
        v[v >= inf], v[v <= -inf] = np.inf, -np.inf
        return v

    rows = list(lp.row_names_) if len(lp.row_names_) else []
    valid = np.array([r.startswith(VALID_PREFIX) for r in rows], dtype=bool) if rows else None
    return LinearProgram(
        A,
        finite(lp.row_lower_),
        finite(lp.row_upper_),
        finite(lp.col_lower_),
        finite(lp.col_upper_),
        integer,
        sign * np.asarray(lp.col_cost_, dtype=float),
        sign * float(lp.offset_),
        bool(np.any(np.asarray(lp.col_cost_) != 0)),
        list(lp.col_names_) if len(lp.col_names_) else [f"c{j}" for j in range(n)],
        valid,
        row_names=rows,
    )
