"""``solver: cpsat``: a grounding program solved by OR-Tools CP-SAT on an integer lattice.

The Pyomo model the grounder built (its active constraints and blocks, as any solver sees them)
is read as arrays (:mod:`.program`), put on the lattice of ``lattice_m`` metres with big-M rows
turned into indicator rows (:mod:`.lattice`), solved by CP-SAT with ``workers`` parallel
workers, and the solution is written back into the Pyomo variables, so the grounder reads it as
it reads HiGHS's.

What is reported, and why it is honest:

- every point CP-SAT returns satisfies the continuous rows (rows are faithful or rounded
  conservatively, see :mod:`lattice`); the grounder still replays it under the validator's rules;
- ``optimal`` only when CP-SAT proves the lattice optimum (gap 0) *and* the program is
  :attr:`~tamp_grounder_opt.backends.lattice.Lattice.exact`, whose proof (the lattice optimum
  equals the continuous one) is in :mod:`lattice`; otherwise a proven lattice optimum is
  ``feasible`` with the reason "optimal on the ... m lattice";
- ``infeasible`` only for an exact program; a lattice program of data off the lattice may be
  infeasible when the continuous one is not, which is reported as an ``error`` saying so.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

import numpy as np
from ortools.sat.python import cp_model

from tamp_grounder_opt.backends.lattice import PACKING_MIN, Box, Lattice, LatticeError, translate
from tamp_grounder_opt.backends.outcome import Outcome
from tamp_grounder_opt.backends.program import LinearProgram, from_pyomo

LATTICE_M = 1e-5
WORKERS = 2

Packings = Callable[[dict[int, int], float], list[list[Box]]]
"""Given the program's columns (a Pyomo variable's id to its column) and the lattice step, the
sets of boxes that its rows keep pairwise apart, on the lattice: CP-SAT's ``NoOverlap2D``
constraints, beside the rows. Whoever built the model knows which boxes these are."""


class CpSatSolver:
    """A CP-SAT model built per call (CP-SAT has no persistent model to update); the rows
    translated are kept, so the many solves of one program with groups switched on and off
    (lazy rounds, IIS checks) translate each row once."""

    def __init__(self, lattice_m: float = LATTICE_M, workers: int = WORKERS) -> None:
        self.lattice_m, self.workers = lattice_m, workers
        self.rows: dict = {}
        self.packings: Packings | None = None
        """The sets of boxes the model keeps pairwise apart, as its groups are now set
        (:func:`tamp_grounder_opt.search.packing.packings`); none: the rows alone."""
        self.stall = False
        """Stop once the solutions stop improving (:class:`_Stall`), not at a proof."""

    def solve(self, model, time_limit: float, gap: float = 0.0) -> Outcome:
        """As :func:`solve.run`."""
        try:
            lp = from_pyomo(model)
            lat = translate(lp, self.lattice_m, self.rows)
        except (LatticeError, ValueError) as err:
            return Outcome("error", reason=f"cpsat: {err}")
        packings = []
        if self.packings is not None:
            packings = self.packings({id(v): j for j, v in enumerate(lp.columns)}, lat.step)
        outcome, z = solve_lattice(
            lp, lat, time_limit, self.workers, gap, packings, stall=self.stall
        )
        if z is not None:
            for var, value in zip(lp.columns, lat.values(z), strict=True):
                var.set_value(round(value) if var.is_integer() else value, skip_validation=True)
        return outcome


def build(lat: Lattice, packings: list[list[Box]] = ()) -> tuple[cp_model.CpModel, list]:
    cp = cp_model.CpModel()
    z = [
        cp.new_int_var(int(a), int(b), f"z{j}")
        for j, (a, b) in enumerate(zip(lat.lo, lat.hi, strict=True))
    ]
    for row in lat.rows:
        expr = cp_model.LinearExpr.weighted_sum([z[c] for c in row.cols], row.coefs)
        ct = cp.add(expr >= row.lo)
        if row.literal is not None:
            col, value = row.literal
            ct.only_enforce_if(z[col] if value == 1 else ~z[col])
    for boxes in packings:
        if len(boxes) >= PACKING_MIN:
            xs, ys = zip(*(_intervals(cp, z, box) for box in boxes), strict=True)
            cp.add_no_overlap_2d(xs, ys)
    if lat.objective:
        cols = list(lat.objective)
        cost = cp_model.LinearExpr.weighted_sum([z[c] for c in cols], list(lat.objective.values()))
        if lat.cap is not None:
            cp.add(cost <= lat.cap)
        cp.minimize(cost)
    return cp, z


def _intervals(cp: cp_model.CpModel, z: list, box: Box) -> list:
    """A box's interval on each axis: low side, size and high side, each linear in the box's
    position column and its turn (CP-SAT takes an affine expression of one variable for the
    size, so the two sides are variables of their own)."""
    turn = z[box.turn] if box.turn is not None else 0
    out = []
    for low, high in zip(box.low, box.high, strict=True):
        sides = []
        for side in (low, high):
            offset = side.const + side.per_turn * turn
            if side.base is None:
                sides.append(offset)
            else:
                v = cp.new_int_var(-(2**40), 2**40, "")
                cp.add(v == z[side.base] + offset)
                sides.append(v)
        size = (high.const - low.const) + (high.per_turn - low.per_turn) * turn
        out.append(cp.new_interval_var(sides[0], size, sides[1], ""))
    return out


STALL_MIN_S = 2.0
STALL_FRACTION = 0.5
"""A search stopped for stalling has found no better solution for ``STALL_FRACTION`` of the
time it took to find its best one, and at least ``STALL_MIN_S``: on OP-12 seed 8's last
program, capped at 1.79, CP-SAT finds the optimum at 21 s and then needs 164 s more to prove
it, while a fresh search for anything cheaper takes 80 s. Watching costs: with the
callback attached, CP-SAT needed over 420 s to show a cap impossible that it showed in 183 s
without (same model and seed), so a round meant to prove runs unwatched."""


class _Stall(cp_model.CpSolverSolutionCallback):
    """Stops a CP-SAT search once its solutions stop improving (from a watching thread: a
    stall has no event of its own)."""

    def __init__(self, solver: cp_model.CpSolver) -> None:
        super().__init__()
        self.solver = solver
        self.start = self.last = time.monotonic()
        self.found = False
        self.done = threading.Event()

    def on_solution_callback(self) -> None:
        self.last, self.found = time.monotonic(), True

    def __enter__(self) -> _Stall:
        threading.Thread(target=self._watch, daemon=True).start()
        return self

    def __exit__(self, *exc) -> None:
        self.done.set()

    def _watch(self) -> None:
        while not self.done.wait(0.2):
            quiet = time.monotonic() - self.last
            if self.found and quiet >= max(STALL_MIN_S, STALL_FRACTION * (self.last - self.start)):
                self.solver.stop_search()
                return


def solve_lattice(
    lp: LinearProgram,
    lat: Lattice,
    time_limit: float,
    workers: int,
    gap: float = 0.0,
    packings: list[list[Box]] = (),
    stall: bool = False,
) -> tuple[Outcome, np.ndarray | None]:
    """Solve the lattice program, with ``packings`` (boxes its rows keep pairwise apart) as
    NoOverlap2D constraints, to the end or (``stall``) until its solutions stop improving;
    the outcome in the continuous program's terms, and the lattice point found (None
    without one)."""
    if time_limit <= 0:
        return Outcome("timeout", reason="no time left"), None
    cp, z = build(lat, packings)
    solver = cp_model.CpSolver()
    solver.parameters.max_time_in_seconds = float(time_limit)
    solver.parameters.num_workers = int(workers)
    solver.parameters.log_search_progress = False  # its default: no solver log (solve.SILENT)
    if gap > 0:
        solver.parameters.relative_gap_limit = float(gap)
    if stall:
        with _Stall(solver) as watch:
            status = solver.solve(cp, watch)
    else:
        status = solver.solve(cp)
    where = f"the {lat.step:g} m lattice"
    if status == cp_model.MODEL_INVALID:
        return Outcome("error", reason=f"cpsat: invalid model: {cp.validate()}"), None
    if status == cp_model.INFEASIBLE:
        if lat.exact:
            return Outcome("infeasible"), None
        return Outcome(
            "error",
            reason=f"cpsat: infeasible on {where}, which proves nothing here ("
            f"{lat.why_not_exact()}): choose a finer lattice_m or another solver",
        ), None
    if status not in (cp_model.OPTIMAL, cp_model.FEASIBLE):
        return Outcome("timeout", reason="time limit reached inside the solver"), None
    values = np.array([solver.value(v) for v in z], dtype=np.int64)
    objective = lp.objective(lat.values(values)) if lp.has_objective else 0.0
    bound = lat.objective_scale * solver.best_objective_bound + lat.offset
    if status == cp_model.OPTIMAL and gap == 0.0 and lat.exact:
        return Outcome("optimal", objective, objective), values
    if status == cp_model.OPTIMAL and gap == 0.0:
        return Outcome(
            "feasible", objective, None, f"optimal on {where} only ({lat.why_not_exact()})"
        ), values
    if status == cp_model.FEASIBLE:
        reason = "no better solution found for a while" if stall else "time limit"
    else:
        reason = f"relative gap {gap:g}"
    return Outcome("feasible", objective, bound if lat.exact else None, reason), values
