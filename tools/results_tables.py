"""The tables of ``docs/results.md`` whose bench records are kept in the repository, printed in
Markdown from those records (issue 25, 3).

    python tools/results_tables.py [TABLE ...] [--table-i] [--stats]    (TABLE: of TABLES below)
    python tools/results_tables.py --records docs/data/DIR/runs.jsonl ... [--table-i]

Only ``docs/data/`` is read, and only the data sets of ``RUNS`` below have records there; every
other table of results.md comes from a bench folder that was not kept (its figures were copied
from ``table.md`` at the time, see docs/notebook.md), so it is not generated here.

``--stats``: after each table, the statistics of ``tamp bench``'s table for the same records
(:func:`stats_table`): per (suite, method) the seeds, success, and the total time's mean ±
std, median, p90 and maximum over the solved runs (:func:`tamp_core.bench.table.summarize`,
the rules of docs/benchmark.md's Statistics), beside the paper's mean and our mean and p90 as
fractions of it, the figures issue 26's criteria are stated in.

``--records FILE ...``: the records of those files (under ``docs/data/``, oldest first, each
cell from the latest file that has it) instead of a named data set, as the statistics table
(and Table I's layout with ``--table-i``): for a benchmark whose records were just added,
such as the paper's protocol on seeds 0-49 and 10000-10049, before it has a data set here.

``table-i``: the paper's protocol (OP-3 … OP-9, Chess, Tower; OPT-IIS) on seeds 0-49, in
Table I's layout beside the paper's rows (``docs/data/table-i/runs-0-49.jsonl``);
``table-i-fresh``: the same on seeds 10000-10049, which nothing was tuned on, as the
statistics table (``runs-10000-10049.jsonl``). ``--stats`` adds the statistics to the first.

``rearrange``: the table of results.md's "Rearrange" section, one row per cell (family, size
and density) in Table I's order, from ``docs/data/rearrange/``. A cell that several runs
measured is taken from the latest of them, the order of ``RUNS`` (``runs-first.jsonl`` and
``runs-quiet.jsonl`` at ``e1366c5``, then ``runs-stays-d60.jsonl`` at ``7f03dc1`` and
``runs-final.jsonl`` and ``runs-final-d60.jsonl`` at ``385832a``, then
``runs-multistay.jsonl`` and ``runs-multistay-d60.jsonl`` at ``2ef5140``, with stay
constraints of several stays, then ``runs-incumbent-d60.jsonl`` at ``2bf76d4`` with the
loop's incumbent, its seed 4 run again at ``dee0315``, where each run is supervised, then
``runs-own-d60.jsonl`` at ``a165ea2``, the incumbent at the greedy search's own poses where
the grounder runs out of time, and the greedy's states told apart by cells; D = 0.3,
n = 50, the stretch, from ``runs-n50.jsonl`` at ``bfcfefe``; then ``runs-start-d60.jsonl``
at ``3a093cd``, the greedy's poses as the grounder's start; then
``runs-portfolio-d60.jsonl`` at ``64fda27``, the greedy twice as fast, with four searches;
then ``runs-hulls-d60.jsonl`` at ``118e0a4``, the greedy's groundings by the branch and bound
over hulls).
``rearrange-fresh``: the same cells on seeds 100-109, which nothing was tuned on
(``runs-multistay-fresh.jsonl``; D = 0.6 from ``runs-incumbent-d60-fresh.jsonl`` at
``dee0315``, then ``runs-own-d60-fresh.jsonl`` at ``a165ea2``, then
``runs-start-d60-fresh.jsonl`` at ``9fab376``, the greedy's poses as the grounder's start,
then ``runs-portfolio-d60-fresh.jsonl`` at ``64fda27``, then ``runs-hulls-d60-fresh.jsonl``
at ``118e0a4``, then ``runs-rr-d60-fresh.jsonl`` at ``e53afec``, the first at round-robin
priority). With
``--table-i`` the same records are printed in Table I's layout as well, as ``tamp bench``
writes ``table.md`` (:func:`tamp_core.bench.table.table_markdown`).
"""

from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # run from a checkout: `python tools/results_tables.py`

from tamp_core.bench.paper import TABLE_I  # noqa: E402
from tamp_core.bench.records import read_records  # noqa: E402
from tamp_core.bench.suites import parse_suite  # noqa: E402
from tamp_core.bench.table import (  # noqa: E402
    at_bound,
    method_order,
    optimality,
    paper_method,
    seeds_note,
    suite_order,
    summarize,
    table_markdown,
)

DATA = ROOT / "docs/data"
"""Where the kept records are: a table of results.md is generated from these only, so that
anyone with the repository can print it again."""

RUNS = {
    "rearrange": (
        ROOT / "docs/data/rearrange/runs-first.jsonl",
        ROOT / "docs/data/rearrange/runs-quiet.jsonl",
        ROOT / "docs/data/rearrange/runs-stays-d60.jsonl",
        ROOT / "docs/data/rearrange/runs-final.jsonl",
        ROOT / "docs/data/rearrange/runs-final-d60.jsonl",
        ROOT / "docs/data/rearrange/runs-multistay.jsonl",
        ROOT / "docs/data/rearrange/runs-multistay-d60.jsonl",
        ROOT / "docs/data/rearrange/runs-incumbent-d60.jsonl",
        ROOT / "docs/data/rearrange/runs-own-d60.jsonl",
        ROOT / "docs/data/rearrange/runs-n50.jsonl",
        ROOT / "docs/data/rearrange/runs-start-d60.jsonl",
        ROOT / "docs/data/rearrange/runs-portfolio-d60.jsonl",
        ROOT / "docs/data/rearrange/runs-hulls-d60.jsonl",
    ),
    "rearrange-fresh": (
        ROOT / "docs/data/rearrange/runs-multistay-fresh.jsonl",
        ROOT / "docs/data/rearrange/runs-incumbent-d60-fresh.jsonl",
        ROOT / "docs/data/rearrange/runs-own-d60-fresh.jsonl",
        ROOT / "docs/data/rearrange/runs-start-d60-fresh.jsonl",
        ROOT / "docs/data/rearrange/runs-portfolio-d60-fresh.jsonl",
        ROOT / "docs/data/rearrange/runs-hulls-d60-fresh.jsonl",
        ROOT / "docs/data/rearrange/runs-rr-d60-fresh.jsonl",
    ),
    "table-i": (ROOT / "docs/data/table-i/runs-0-49.jsonl",),
    "table-i-fresh": (ROOT / "docs/data/table-i/runs-10000-10049.jsonl",),
}
"""Per data set, its runs oldest first: a later run's cell replaces an earlier run's."""


def current_cells(paths: tuple[Path, ...]) -> dict[tuple[str, str], tuple[Path, list[dict]]]:
    """Per (suite, method) cell, the latest run that has it and that run's records of it."""
    cells: dict[tuple[str, str], tuple[Path, list[dict]]] = {}
    for path in paths:
        latest: dict[tuple[str, str], list[dict]] = {}
        for record in read_records(path):
            latest.setdefault((record["suite"], record["method"]), []).append(record)
        cells.update((key, (path, runs)) for key, runs in latest.items())
    return dict(sorted(cells.items(), key=lambda item: _order(item[0])))


def sources(cells: dict[tuple[str, str], tuple[Path, list[dict]]]) -> str:
    """Which file each cell's records come from."""
    by_file: dict[Path, list[str]] = {}
    for (suite, _), (path, _) in cells.items():
        by_file.setdefault(path, []).append(_cell_name(suite))
    parts = [
        f"{'; '.join(names)} from `{path.relative_to(ROOT / 'docs')}`"
        for path, names in by_file.items()
    ]
    return "Records: " + ", ".join(parts) + ".\n"


def _order(key: tuple[str, str]) -> tuple:
    return (*suite_order(key[0]), *method_order(key[1]))


def _cell_name(suite: str) -> str:
    family, size, density = parse_suite(suite)
    if density is None:
        return suite if size is None else f"{family}, n = {size}"
    return f"D = {density:g}, n = {size}"


def _timeout(runs: list[dict]) -> str:
    limits = {r.get("timeout_s") for r in runs}
    if len(limits) == 1 and None not in limits:
        return f" ({limits.pop():g} s)"
    return ""


def rearrange_table(records: list[dict]) -> str:
    """One row per cell: solved runs, makespans at the lower bound, makespans proven optimal
    (``stats.makespan_optimal``), groundings proven optimal,
    total time (median / max), setup + total (median), mean makespan, median EE displacement,
    all over the solved runs. One method per table (the section's is OPT-IIS)."""
    methods = sorted({r["method"] for r in records}, key=method_order)
    groups: dict[str, list[dict]] = {}
    for r in records:
        groups.setdefault(r["suite"], []).append(r)
    lines = [
        f"Method: {', '.join(methods)}.",
        "",
        f"| cell | success{_timeout(records)} | at bound | makespan proven "
        "| grounding proven optimal | total (s) median / max | setup + total (s) median "
        "| makespan (mean) | EE displacement (m, median) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for suite in sorted(groups, key=suite_order):
        runs = groups[suite]
        ok = [r for r in runs if r["status"] == "solved"]
        if ok:
            totals = [r["total_s"] for r in ok]
            total = f"{statistics.median(totals):.2f}"
            if len(ok) > 1:
                total += f" / {max(totals):.2f}"
            setup = f"{statistics.median(r['setup_s'] + r['total_s'] for r in ok):.2f}"
            makespan = format(round(statistics.fmean(r["makespan"] for r in ok), 1), "g")
            ee = f"{statistics.median(r['ee_displacement_m'] for r in ok):.2f}"
        else:
            total = setup = makespan = ee = "-"
        cells = [
            _cell_name(suite),
            f"{len(ok)}/{len(runs)}",
            at_bound(ok),
            _makespan_proven(ok),
            optimality(ok),
            total,
            setup,
            makespan,
            ee,
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _makespan_proven(solved: list[dict]) -> str:
    """Solved runs whose plan says ``makespan_optimal`` (records before the field: "-")."""
    if not solved or all("makespan_optimal" not in r for r in solved):
        return "-"
    return f"{sum(1 for r in solved if r.get('makespan_optimal'))}/{len(solved)}"


def stats_table(records: list[dict]) -> str:
    """One row per (suite, method), in Table I's order: the seeds run, success, and the total
    time's mean ± std, median, p90 and max over the solved runs, as ``tamp bench``'s table
    computes them (:func:`~tamp_core.bench.table.summarize`); then the paper's mean over its
    successes and our mean and p90 as fractions of it (``-`` where the paper has no time)."""
    lines = [
        f"| suite | method | seeds | success{_timeout(records)} | total (s) mean ± std "
        "| median | p90 | max | paper mean (s) | mean / paper | p90 / paper |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    summary = summarize(records)
    for suite, method in sorted(summary, key=_order):
        cell = summary[(suite, method)]
        paper = TABLE_I.get((suite, paper_method(method)))
        paper_mean = paper.total[0] if paper is not None and paper.total else None
        cells = [
            suite,
            method,
            cell["seeds"],
            f"{cell['solved']}/{cell['runs']}",
            cell["total"],
            cell["median"],
            cell["p90"],
            cell["max"],
            "-" if paper_mean is None else f"{paper_mean:.2f}",
            _fraction(cell["mean_s"], paper_mean),
            _fraction(cell["p90_s"], paper_mean),
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _fraction(ours: float | None, paper: float | None) -> str:
    """``ours / paper`` to two significant figures (``0.12``, ``0.0031``), ``-`` without
    both."""
    if ours is None or not paper:
        return "-"
    return f"{ours / paper:.2g}"


def table_i(records: list[dict]) -> str:
    """Table I's layout, as ``tamp bench`` writes ``table.md``, with the paper's rows."""
    return table_markdown(records) + seeds_note(records)


TABLES = {
    "rearrange": rearrange_table,
    "rearrange-fresh": rearrange_table,
    "table-i": table_i,
    "table-i-fresh": stats_table,
}
"""Per data set of ``RUNS``, the function that prints its table."""


def _kept(parser: argparse.ArgumentParser, names: list[str]) -> tuple[Path, ...]:
    """``--records`` files as paths, each an existing file under ``docs/data/`` (one line
    through ``parser.error`` otherwise: a table printed from elsewhere could not be printed
    again by a reader)."""
    paths = []
    for name in names:
        path = Path(name).resolve()
        if not path.is_relative_to(DATA.resolve()) or not path.is_file():
            parser.error(f"--records: expected a records file under {DATA}, got {name}")
        paths.append(path)
    return tuple(paths)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("tables", nargs="*", metavar="TABLE", help=f"of {', '.join(TABLES)}")
    parser.add_argument(
        "--table-i", action="store_true", help="also print the records in Table I's layout"
    )
    parser.add_argument(
        "--stats",
        action="store_true",
        help="also print the times' mean ± std, median, p90 and max beside success",
    )
    parser.add_argument(
        "--records",
        nargs="+",
        metavar="FILE",
        help="tabulate these runs.jsonl files under docs/data/ (oldest first) instead",
    )
    args = parser.parse_args(argv)
    unknown = [name for name in args.tables if name not in TABLES]
    if unknown:
        parser.error(f"no such table: {', '.join(unknown)} (the tables: {', '.join(TABLES)})")
    if args.records and args.tables:
        parser.error("--records: not with a named table (the records are the table's data)")
    if args.records:
        data_sets = [(stats_table, _kept(parser, args.records), False)]
    else:
        data_sets = [(TABLES[n], RUNS[n], args.stats) for n in args.tables or list(TABLES)]
    for table, paths, stats in data_sets:
        cells = current_cells(paths)
        records = [r for _, runs in cells.values() for r in runs]
        print(table(records))
        print(sources(cells))
        if stats:
            print(stats_table(records))
        if args.table_i:
            print(table_markdown(records) + seeds_note(records))
    return 0


if __name__ == "__main__":
    sys.exit(main())
