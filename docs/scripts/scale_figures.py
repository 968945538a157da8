"""The figures of docs/notebook.md's "Grounding at scale" section (issue 9).

    python docs/scripts/scale_figures.py OUT BENCH_DIR... [--programs CMP.md...]

``BENCH_DIR`` are ``tamp bench`` folders (their ``runs.jsonl`` are read together: OP-3 … OP-9
and the scale profile); ``CMP.md`` are tables printed by ``python -m tamp_grounder_opt.compare``
on exported final programs, named ``cmpX.md`` for OP-X. Writes ``OUT/time_vs_x.png`` (median,
fastest and slowest solved run against X) and, with ``--programs``, ``OUT/solvers_vs_x.png``
(per solver, the summed solve time of the final skeleton's programs against X; a program a
solver did not prove within its time limit counts as the limit, and the point is hollow).
"""

from __future__ import annotations

import argparse
import json
import re
import statistics
from pathlib import Path

from matplotlib.figure import Figure

SOLVERS = ("HiGHS, 1 thread", "SCIP", "CP-SAT, 1 worker", "CP-SAT, 2 workers", "Gurobi, 1 thread")


def _runs(folders: list[Path]) -> dict[int, list[float]]:
    """Total seconds of the solved runs, per X."""
    out: dict[int, list[float]] = {}
    for folder in folders:
        for line in (folder / "runs.jsonl").read_text().splitlines():
            r = json.loads(line)
            m = re.fullmatch(r"op-(\d+)", r["suite"])
            if m and r["status"] == "solved":
                out.setdefault(int(m.group(1)), []).append(r["total_s"])
    return dict(sorted(out.items()))


def time_vs_x(folders: list[Path], path: Path) -> None:
    runs = _runs(folders)
    xs = list(runs)
    fig = Figure(figsize=(6, 4), layout="constrained")
    ax = fig.add_subplot()
    ax.set_yscale("log")
    ax.fill_between(
        xs,
        [min(runs[x]) for x in xs],
        [max(runs[x]) for x in xs],
        alpha=0.2,
        label="fastest … slowest seed",
    )
    ax.plot(xs, [statistics.median(runs[x]) for x in xs], marker="o", label="median")
    ax.set_xticks(xs)
    ax.set_xlabel("X (objects to move in OP-X)")
    ax.set_ylabel("total time of a solved run (s)")
    ax.set_title("OPT-IIS (HiGHS, CP-SAT decisions), 10 seeds per X")
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.savefig(path, dpi=120)


def _cells(table: Path) -> dict[str, tuple[float, bool]]:
    """Per solver column: the summed seconds of the table's programs, and whether all proved."""
    totals = {s: [0.0, True] for s in SOLVERS}
    rows = {}  # by program (the compare tool's progress lines repeat the table's rows)
    for line in table.read_text().splitlines():
        cols = [c.strip() for c in line.strip().strip("|").split("|")]
        if cols[0].endswith((".mps", ".lp")):
            rows[cols[0]] = cols
    for cols in rows.values():
        for solver, cell in zip(SOLVERS, cols[3:], strict=False):
            m = re.match(r"([\d.]+) s", cell)
            if m is None:  # skipped, or an error: no figure
                totals[solver][1] = False
                totals[solver][0] = float("nan")
                continue
            totals[solver][0] += float(m.group(1))
            if "(" in cell and "infeasible" not in cell:
                totals[solver][1] = False
    return {s: (t, proven) for s, (t, proven) in totals.items()}


def solvers_vs_x(tables: list[Path], path: Path) -> None:
    by_x = {int(re.search(r"(\d+)", t.stem).group(1)): _cells(t) for t in tables}
    xs = sorted(by_x)
    fig = Figure(figsize=(6, 4), layout="constrained")
    ax = fig.add_subplot()
    ax.set_yscale("log")
    for solver in SOLVERS:
        ys = [by_x[x][solver][0] for x in xs]
        line = ax.plot(xs, ys, marker="o", label=solver)[0]
        hollow = [(x, y) for x, y in zip(xs, ys, strict=True) if not by_x[x][solver][1]]
        if hollow:
            ax.plot(
                *zip(*hollow, strict=True),
                "o",
                markerfacecolor="white",
                markeredgecolor=line.get_color(),
            )
    ax.set_xticks(xs)
    ax.set_xlabel("X (objects to move in OP-X)")
    ax.set_ylabel("final skeleton's programs, summed solve time (s)")
    ax.set_title("The same exported programs under each solver")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.savefig(path, dpi=120)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path)
    parser.add_argument("bench", type=Path, nargs="+")
    parser.add_argument("--programs", type=Path, nargs="*", default=[])
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    time_vs_x(args.bench, args.out / "time_vs_x.png")
    if args.programs:
        solvers_vs_x(args.programs, args.out / "solvers_vs_x.png")


if __name__ == "__main__":
    main()
