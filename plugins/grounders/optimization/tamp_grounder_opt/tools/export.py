"""Every grounding program the grounder solves, written to a folder (option ``export_programs``,
``tamp solve --export-programs DIR``), so that any solver can be compared on exactly these
programs (:mod:`tamp_grounder_opt.tools.compare`).

A linear program (the AABB model with the L1 objective) is written through HiGHS from the same
arrays CP-SAT's translation reads (:mod:`tamp_grounder_opt.backends.program`); a quadratic one
(the circle model, or the squared objective) as LP only, by Pyomo's writer (with a zero
objective for an IIS check).

Each program is written, just before it is solved, as MPS and LP, named
``s{skeleton}-n{solve}-a{actions}-{kind}-{sense}``: the skeleton's number in this run, the
solve's number within the skeleton, the skeleton's length, which solve it is, and ``min`` (an
objective) or ``feas`` (none: an IIS check). ``kind`` is ``guess`` (within the bounds a guessed
cost implies), ``proof`` (a guess after the relaxations over pairs, with the row "costs at
most the guess"), ``table`` (over the whole table), ``relax`` (a relaxation over a buffer or
two, :mod:`tamp_grounder_opt.search.relax`), ``iis`` (a check of the IIS search) or ``polish``
(the solution's binaries fixed, a linear program that returns its exact vertex); a lazy solve's
rounds each add a program of the same kind. A program solved from a start (a proof, from the
incumbent: :mod:`tamp_grounder_opt.search.warmstart`) also gets ``….mst``: the start's integer
values, one ``name value`` line each, as Gurobi's MIP-start files have them. ``index.csv``
gets one row per program once it is solved, so a run stopped by its timeout still leaves a
valid index.

Every file is written whole or not at all, never through a symlink
(:func:`tamp_core.files.replacing`): the index is rewritten, as a new file renamed onto the old
one, at each row, so a run killed at any point leaves an index of complete rows, each naming a
complete program. The folder itself must not be a symlink.
"""

from __future__ import annotations

import csv
import io
import time
from pathlib import Path

import pyomo.environ as pyo
from pyomo.common.errors import InfeasibleConstraintException, InvalidExpressionError
from pyomo.core.expr.visitor import identify_variables

from tamp_core.errors import InputError
from tamp_core.files import output_dir, replacing, write_text
from tamp_core.roles import OptionError
from tamp_grounder_opt.backends.outcome import Outcome
from tamp_grounder_opt.backends.program import START_SUFFIX, from_pyomo, write, write_start
from tamp_grounder_opt.backends.solve import run

INDEX = "index.csv"
FIELDS = [
    "file",
    "skeleton",
    "actions",
    "kind",
    "sense",
    "variables",
    "rows",
    "binaries",
    "solver",
    "status",
    "objective",
    "solve_s",
]


class ProgramExport:
    def __init__(self, folder: str | Path) -> None:
        self.folder = Path(folder)
        try:  # created, written in, not a symlink (tamp solve checked it before the solve)
            output_dir(self.folder, str(self.folder), "")
        except InputError as err:
            raise OptionError("export_programs", err.message) from None
        self.index = self.folder / INDEX
        self.rows: list[list] = [FIELDS]
        self._write_index()
        self.skeleton, self.actions, self.solves = 0, 0, 0

    def _write_index(self) -> None:
        """Replace ``index.csv`` by its rows so far (a kill leaves the old one or this one)."""
        text = io.StringIO()
        csv.writer(text).writerows(self.rows)
        write_text(self.index, text.getvalue())

    def start(self, actions: int) -> None:
        """A new skeleton of ``actions`` actions."""
        self.skeleton += 1
        self.actions, self.solves = actions, 0

    def run(
        self,
        kind: str,
        solver,
        name: str,
        model,
        deadline: float,
        nodes: int | None = None,
        start: bool = False,
    ) -> Outcome:
        """Write the program, then solve it as :func:`tamp_grounder_opt.backends.run` does until
        ``deadline`` (the writing is not counted in the solve time it records). A node limit
        given to the solver is not part of the file."""
        self.solves += 1
        stem = f"s{self.skeleton:03d}-n{self.solves:03d}-a{self.actions}-{kind}"
        file, sense, size = _write(model, self.folder, stem, start)
        started = time.monotonic()
        outcome = run(solver, name, model, deadline - started, nodes=nodes, start=start)
        seconds = time.monotonic() - started
        objective = "" if outcome.objective is None else repr(outcome.objective)
        self.rows.append(
            [file, self.skeleton, self.actions, kind, sense, *size]
            + [name, outcome.status, objective, f"{seconds:.4f}"]
        )
        self._write_index()
        return outcome


Size = tuple[int, int, int]
"""A program's variables, rows and binaries, as a solver is given them."""


def program_size(model) -> Size:
    """``model``'s active program's :data:`Size`, counted as its export counts it."""
    try:
        return _size(from_pyomo(model))
    except (InvalidExpressionError, InfeasibleConstraintException):
        # quadratic; or a row with every variable fixed that misses its bounds (by a
        # rounding, or a fixing that is infeasible: a size is still a size)
        return _counted_size(model)


def _size(lp) -> Size:
    rows, columns = lp.shape
    return columns, rows, int(lp.binaries().sum())


def _counted_size(model) -> Size:
    """The size counted over the model's active rows: the variables their bodies use, fixed
    ones too (the standard form's count leaves those out)."""
    cons = list(model.component_data_objects(pyo.Constraint, active=True))
    used = {id(v): v for c in cons for v in identify_variables(c.body)}
    binaries = sum(v.is_binary() for v in used.values())
    return len(used), len(cons), binaries


def _write(model, folder: Path, stem: str, start: bool = False) -> tuple[str, str, Size]:
    """Write ``model``'s active program (and, with ``start``, its integer variables' values
    as the start it is solved from); its file, its sense and (variables, rows, binaries)."""
    try:
        lp = from_pyomo(model)
    except InvalidExpressionError:  # quadratic: Pyomo's LP writer
        return _write_quadratic(model, folder, stem)
    sense = "min" if lp.has_objective else "feas"
    for suffix in (".mps", ".lp"):
        write(lp, folder / f"{stem}-{sense}{suffix}")
    if start:
        write_start(lp, folder / f"{stem}-{sense}{START_SUFFIX}")
    return f"{stem}-{sense}.mps", sense, _size(lp)


def _write_quadratic(model, folder: Path, stem: str) -> tuple[str, str, Size]:
    active = next(model.component_data_objects(pyo.Objective, active=True), None)
    sense = "min" if active is not None else "feas"
    stem += f"-{sense}"
    copy = model.clone()
    if active is None:
        copy.add_component("zero_objective", pyo.Objective(expr=0.0))
    with replacing(folder / f"{stem}.lp") as temporary:
        copy.write(str(temporary), format="lp", io_options={"symbolic_solver_labels": True})
    return f"{stem}.lp", sense, _counted_size(model)
