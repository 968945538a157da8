"""Solve exported grounding programs with every solver here and print one table.

    python -m tamp_grounder_opt.compare DIR [--final]
                                            [--solvers highs,highs-defaults,scip,cpsat,gurobi]
                                            [--time-limit S] [--workers 1,2] [FILE ...]

``DIR`` is a folder written by ``tamp solve --export-programs DIR``. Without ``FILE`` names,
the minimisation programs of its index are taken; ``--final`` keeps those of the last skeleton
(the one the plan grounds). Each solver gets one thread and a relative gap of 0: HiGHS (with
the grounder's search settings, :data:`~tamp_grounder_opt.backends.highs.HIGHS_SEARCH`;
``highs-defaults``: its own) and SCIP read the MPS file themselves, Gurobi too (when gurobipy
and a licence are here), and CP-SAT solves the file's program through the grounder's own
lattice translation (``--lattice-m``), once per ``--workers`` value. Times are wall-clock
seconds of the solve alone (for CP-SAT: the translation and the solve), not counting reading
the file. A program that the grounder solved from a start (the incumbent, for a proof) has it
beside it (``.mst``): HiGHS, SCIP and Gurobi get the same start (``--no-starts``: none),
CP-SAT none, as in the grounder.
"""

from __future__ import annotations

import argparse
import csv
import sys
import time
from collections.abc import Callable
from contextlib import contextmanager
from dataclasses import dataclass
from functools import partial
from pathlib import Path

from tamp_grounder_opt.backends.cpsat import LATTICE_M, solve_lattice
from tamp_grounder_opt.backends.highs import HIGHS_SEARCH, quiet_highs
from tamp_grounder_opt.backends.lattice import LatticeError, translate
from tamp_grounder_opt.backends.program import START_SUFFIX, from_file, read_start
from tamp_grounder_opt.backends.solve import GUROBI_LIMIT
from tamp_grounder_opt.tools.export import INDEX


@dataclass(frozen=True)
class Result:
    status: str  # optimal | feasible | infeasible | timeout | error | skipped
    objective: float | None = None
    seconds: float | None = None
    nodes: int | None = None
    note: str = ""
    bound: float | None = None

    def cell(self) -> str:
        if self.status in ("error", "skipped"):
            return f"{self.status}: {self.note}" if self.note else self.status
        text = f"{self.seconds:.2f} s"
        if self.nodes is not None:
            text += f", {self.nodes:,} nodes"
        if self.status != "optimal":
            found = f", {self.objective:.6g}" if self.objective is not None else ""
            bound = f", bound {self.bound:.4g}" if self.bound is not None else ""
            text += f" ({self.status}{found}{bound})"
        return text


Start = dict[str, float] | None
"""Values of integer variables by name, to start from (None: no start)."""


def highs(path: Path, limit: float, start: Start = None, search: bool = True) -> Result:
    """HiGHS as the grounder runs it (``search``: :data:`HIGHS_SEARCH`), or with its defaults."""
    # HiGHS sizes one scheduler per process at its first run and keeps it: restart it for this
    # one-thread solve, and again after it (_one_thread), so that a later run in this process
    # (the grounder's, when compare is called from Python) is sized by its own options
    with _one_thread():
        return _highs(path, limit, start, search)


@contextmanager
def _one_thread():
    import highspy

    highspy.Highs.resetGlobalScheduler(True)
    try:
        yield
    finally:
        highspy.Highs.resetGlobalScheduler(True)


def _highs(path: Path, limit: float, start: Start, search: bool) -> Result:
    import numpy as np

    h = quiet_highs()
    h.readModel(str(path))
    own = {"threads": 1, "mip_rel_gap": 0.0, "time_limit": limit}
    for option, value in {**(HIGHS_SEARCH if search else {}), **own}.items():
        h.setOptionValue(option, value)
    if start:  # a partial solution: HiGHS completes the continuous values
        column = {name: j for j, name in enumerate(h.getLp().col_names_)}
        index = np.array([column[n] for n in start], dtype=np.int32)
        h.setSolution(len(index), index, np.array(list(start.values()), dtype=float))
    started = time.monotonic()
    h.run()
    seconds = time.monotonic() - started
    status = h.modelStatusToString(h.getModelStatus()).lower()
    info = h.getInfo()
    state = "optimal" if status == "optimal" else ("infeasible" if "infeasible" in status else "")
    if not state:
        state = "feasible" if info.primal_solution_status == 2 else "timeout"
    objective = info.objective_function_value if state in ("optimal", "feasible") else None
    return Result(state, objective, seconds, int(info.mip_node_count), bound=info.mip_dual_bound)


def scip(path: Path, limit: float, start: Start = None) -> Result:
    import pyscipopt

    m = pyscipopt.Model()
    m.hideOutput()
    m.readProblem(str(path))
    if start:  # a partial solution: SCIP completes the continuous values
        by_name = {v.name: v for v in m.getVars()}
        sol = m.createPartialSol()
        for name, value in start.items():
            m.setSolVal(sol, by_name[name], value)
        m.addSol(sol)
    m.setParam("limits/time", limit)
    m.setParam("limits/gap", 0.0)
    m.setParam("numerics/feastol", 1e-9)  # as the grounder sets it (backends/solve.py)
    started = time.monotonic()
    m.optimize()
    seconds = time.monotonic() - started
    status = m.getStatus()
    state = {"optimal": "optimal", "infeasible": "infeasible"}.get(status, "")
    if not state:
        state = "feasible" if m.getNSols() else "timeout"
    objective = m.getObjVal() if state in ("optimal", "feasible") else None
    return Result(state, objective, seconds, int(m.getNNodes()), bound=m.getDualbound())


def gurobi(path: Path, limit: float, start: Start = None) -> Result:
    try:
        import gurobipy
    except ImportError:
        return Result("skipped", note="no gurobipy")
    try:
        env = gurobipy.Env(empty=True)
        env.setParam("OutputFlag", 0)
        env.start()
        m = gurobipy.read(str(path), env)
    except gurobipy.GurobiError as err:
        return Result("error", note=f"licence: {err}")
    for param, value in (("Threads", 1), ("MIPGap", 0.0), ("TimeLimit", limit)):
        m.setParam(param, value)
    if start:
        m.update()
        for name, value in start.items():
            m.getVarByName(name).Start = value
    started = time.monotonic()
    try:
        m.optimize()
    except gurobipy.GurobiError as err:
        if "size-limited" in str(err):
            return Result("skipped", note=f"over the pip licence's {GUROBI_LIMIT:,}")
        return Result("error", note=str(err))
    seconds = time.monotonic() - started
    code = m.Status
    grb = gurobipy.GRB
    state = {grb.OPTIMAL: "optimal", grb.INFEASIBLE: "infeasible"}.get(code, "")
    if not state:
        state = "feasible" if m.SolCount else "timeout"
    objective = m.ObjVal if state in ("optimal", "feasible") else None
    return Result(state, objective, seconds, int(m.NodeCount), bound=m.ObjBound)


def cpsat(workers: int, lattice_m: float) -> Solve:
    def solve(path: Path, limit: float, start: Start = None) -> Result:
        """Without the start: the grounder hands CP-SAT none either."""
        lp = from_file(path)
        started = time.monotonic()
        try:
            lat = translate(lp, lattice_m)
        except LatticeError as err:
            return Result("error", note=str(err))
        outcome, _ = solve_lattice(lp, lat, limit, workers)
        seconds = time.monotonic() - started
        note = "" if lat.exact else "off the lattice"
        return Result(outcome.status, outcome.objective, seconds, None, note, outcome.bound)

    return solve


Solve = Callable[[Path, float, Start], Result]
SOLVERS: dict[str, Solve] = {
    "highs": highs,
    "highs-defaults": partial(highs, search=False),
    "scip": scip,
    "gurobi": gurobi,
}
LABELS = {
    "highs": "HiGHS, 1 thread",
    "highs-defaults": "HiGHS's defaults, 1 thread",
    "scip": "SCIP",
    "gurobi": "Gurobi, 1 thread",
}
"""Each solver's column heading."""


def programs(folder: Path, final: bool) -> list[Path]:
    """The minimisation programs of ``folder``'s index (of its last skeleton, with ``final``)."""
    with (folder / INDEX).open() as f:
        rows = [
            r
            for r in csv.DictReader(f)
            if r["sense"] == "min" and r["file"].endswith(".mps") and r["kind"] != "polish"
        ]
    if final and rows:
        last = rows[-1]["skeleton"]
        rows = [r for r in rows if r["skeleton"] == last]
    return [folder / r["file"] for r in rows]


def compare(
    files: list[Path],
    solvers: list[str],
    limit: float,
    workers: list[int],
    lattice_m: float,
    starts: bool = True,
) -> list[str]:
    """A Markdown table: a row per program, a column per solver. With ``starts``, a program
    the grounder solved from a start (a ``.mst`` file beside it) is solved from it too."""
    columns: list[tuple[str, Solve]] = []
    for name in solvers:
        if name == "cpsat":
            columns += [
                (f"CP-SAT, {w} worker{'s' if w > 1 else ''}", cpsat(w, lattice_m)) for w in workers
            ]
        else:
            columns.append((LABELS[name], SOLVERS[name]))
    lines = [
        "| program | variables / rows / binaries | optimum | "
        + " | ".join(c for c, _ in columns)
        + " |",
        "|---" * (3 + len(columns)) + "|",
    ]
    for path in files:
        lp = from_file(path)
        rows, cols = lp.shape
        start_file = path.with_suffix(START_SUFFIX)
        start = read_start(start_file) if starts and start_file.exists() else None
        strangers = sorted(set(start or ()) - lp.integer_names())
        if strangers:
            raise ValueError(f"{start_file}: not integer variables of its program: {strangers}")
        results = [solve(path, limit, start) for _, solve in columns]
        proven = [r.objective for r in results if r.status == "optimal" and not r.note]
        optimum = f"{min(proven):.6f}" if proven else "?"
        name = f"{path.name} (start)" if start else path.name
        lines.append(
            f"| {name} | {cols} / {rows} / {int(lp.binaries().sum())} | {optimum} | "
            + " | ".join(r.cell() + _disagree(r, proven) for r in results)
            + " |"
        )
        print(lines[-1], file=sys.stderr, flush=True)
    return lines


def _disagree(r: Result, proven: list[float]) -> str:
    if r.status == "optimal" and proven and abs(r.objective - min(proven)) > 1e-6:
        return f" (optimum {r.objective:.6f}!)"
    return ""


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m tamp_grounder_opt.compare", description=__doc__)
    p.add_argument("folder", type=Path)
    p.add_argument("files", nargs="*", help="program files in the folder (default: its index)")
    p.add_argument("--final", action="store_true", help="only the last skeleton's programs")
    p.add_argument("--solvers", default="highs,scip,cpsat,gurobi")
    p.add_argument("--time-limit", type=float, default=600.0)
    p.add_argument("--workers", default="1,2", help="CP-SAT workers, one column each")
    p.add_argument("--lattice-m", type=float, default=LATTICE_M)
    p.add_argument(
        "--no-starts", action="store_true", help="ignore the programs' starts (.mst files)"
    )
    args = p.parse_args(argv)
    if not (args.folder / INDEX).exists():
        print(f"compare: error: {args.folder}: no {INDEX} (not an export folder)", file=sys.stderr)
        return 2
    solvers = args.solvers.split(",")
    unknown = [s for s in solvers if s not in (*SOLVERS, "cpsat")]
    if unknown:
        print(f"compare: error: --solvers: unknown {', '.join(unknown)}", file=sys.stderr)
        return 2
    files = [args.folder / f for f in args.files] or programs(args.folder, args.final)
    workers = [int(w) for w in args.workers.split(",")]
    try:
        table = compare(
            files, solvers, args.time_limit, workers, args.lattice_m, not args.no_starts
        )
    except ValueError as err:  # a program or start file that cannot be read
        print(f"compare: error: {err}", file=sys.stderr)
        return 2
    print("\n".join(table))
    return 0


if __name__ == "__main__":
    sys.exit(main())
