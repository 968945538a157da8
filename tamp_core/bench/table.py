"""Summaries of ``runs.jsonl`` in the layout of the paper's Table I, with the paper's rows.

Every time statistic of a cell (mean ± std, median, p90, maximum) is over its *solved* runs,
as the paper's Table I is ("mean ± standard deviation of successful runs"), and the *Success*
column beside them counts the runs left out: a run that found no plan has no time to a plan,
and counting it at its timeout would make the figures depend on the timeout chosen (a 60 s
and a 1000 s benchmark of the same failures would have different tails). So a cell's tail
is read with its success: ``docs/benchmark.md`` (Statistics) states the rules.
"""

from __future__ import annotations

import csv
import io
import statistics
from collections import defaultdict
from dataclasses import dataclass

from tamp_core.bench.paper import TABLE_I, PaperRow
from tamp_core.bench.suites import PAPER_METHODS, parse_suite, seeds_text
from tamp_core.plan import relative_gap

HEADER = (
    "| Problem | Method | Source | Total (s) mean ± std | median | p90 | max | TP | GD | IIS "
    "| MP | Makespan | EE disp. (m) | Success | Optimal | At bound |\n"
    "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
)


@dataclass(frozen=True)
class TimeStats:
    """The statistics of a cell's times (or of any sample): ``None`` each for no values."""

    count: int
    mean: float | None
    std: float | None
    """The sample standard deviation (n - 1), as the paper's; 0 for one value."""
    median: float | None
    """The middle value, or the mean of the two middle ones (:func:`statistics.median`)."""
    p90: float | None
    """The 90th percentile by nearest rank (:func:`p90`)."""
    max: float | None


def p90(values: list[float]) -> float | None:
    """The 90th percentile by nearest rank: the smallest value that at least 90 % of the
    values are at most, i.e. the ``ceil(0.9 n)``-th smallest (``None`` for no values).

    Nearest rank, not interpolation, so that p90 is always a time some run took (10 runs:
    the 9th; 50 runs: the 45th; 3 runs: the slowest) and can be checked by hand against
    ``runs.jsonl``. The rank is computed in integers (``ceil(9 n / 10)``), exact for every
    ``n`` with no floating-point rounding to reason about."""
    if not values:
        return None
    rank = -(-9 * len(values) // 10)  # ceil(9n / 10), exactly
    return sorted(values)[rank - 1]


def time_stats(values: list[float]) -> TimeStats:
    """Mean, sample std, median, p90 (nearest rank) and maximum of ``values``."""
    if not values:
        return TimeStats(0, None, None, None, None, None)
    std = statistics.stdev(values) if len(values) > 1 else 0.0
    return TimeStats(
        len(values),
        statistics.fmean(values),
        std,
        statistics.median(values),
        p90(values),
        max(values),
    )


def _seconds(value: float | None) -> str:
    return "-" if value is None else f"{value:.2f}"


def _mean_std(values: list[float]) -> str:
    if not values:
        return "-"
    stats = time_stats(values)
    return f"{stats.mean:.2f} ± {stats.std:.2f}"


PHASES = {
    "tp": "task_planning_s",
    "gd": "grounding_s",
    "iis": "iis_s",
    "mp": "motion_planning_s",
}
"""Table I's phase columns and the record fields they come from."""


def phase_shares(solved: list[dict]) -> dict[str, float]:
    """Mean percentage of each run's total time per phase (Table I's % columns); empty when no
    solved run took measurable time. A mean of ratios, so one slow run does not own the row."""
    timed = [r for r in solved if r.get("total_s", 0) > 0]
    if not timed:
        return {}
    return {
        col: 100 * statistics.fmean(r[field] / r["total_s"] for r in timed)
        for col, field in PHASES.items()
    }


def _pct(shares: dict[str, float], col: str) -> str:
    return f"{shares[col]:.0f}%" if col in shares else "-"


def optimality(solved: list[dict]) -> str:
    """How many solved runs have an objective proven optimal, of those with an objective, and
    the widest relative gap to a proven bound among the others ("-": no objectives, the
    samplers); and how many solved runs have none beside them (an incumbent grounded at the
    greedy search's own poses), so that the count is not read against the successes."""
    with_objective = [r for r in solved if r.get("objective") is not None]
    if not with_objective:
        return "-"
    proven = sum(1 for r in with_objective if r.get("objective_optimal"))
    cell = f"{proven}/{len(with_objective)}"
    unproven = [r for r in with_objective if not r.get("objective_optimal")]
    if unproven:
        gaps = [relative_gap(r["objective"], r.get("objective_bound")) for r in unproven]
        known = [g for g in gaps if g is not None]
        if len(known) == len(gaps):
            cell += f", gap ≤ {max(known):.1%}"
        else:
            cell += ", gap unknown"
    without = len(solved) - len(with_objective)
    if without:
        cell += f", {without} without an objective"
    return cell


def at_bound(solved: list[dict]) -> str:
    """How many solved runs have a makespan equal to their family's lower bound, of those
    that have one (``rearrange``: 2(N + minimum FVS)): a plan there is optimal whatever the
    grounder proved. "-" when no run has a bound."""
    bounded = [r for r in solved if r.get("makespan_lower_bound") is not None]
    if not bounded:
        return "-"
    hits = sum(1 for r in bounded if r["makespan"] == r["makespan_lower_bound"])
    return f"{hits}/{len(bounded)}"


def summarize(records: list[dict]) -> dict[tuple[str, str], dict]:
    """Per (suite, method): counts, the seeds run, and the statistics of successful runs
    (every time over the solved runs only: the module's docstring says why)."""
    groups: dict[tuple[str, str], list[dict]] = defaultdict(list)
    for r in records:
        groups[(r["suite"], r["method"])].append(r)
    out = {}
    for key, runs in groups.items():
        ok = [r for r in runs if r["status"] == "solved"]
        times = time_stats([r["total_s"] for r in ok])
        shares = phase_shares(ok)
        out[key] = {
            "runs": len(runs),
            "solved": len(ok),
            "success": 100.0 * len(ok) / len(runs),
            "seeds": seeds_text(r["trial"] for r in runs),
            "total": "-" if times.mean is None else f"{times.mean:.2f} ± {times.std:.2f}",
            "median": _seconds(times.median),
            "p90": _seconds(times.p90),
            "max": _seconds(times.max),
            "median_s": times.median,
            "mean_s": times.mean,
            "std_s": times.std,
            "p90_s": times.p90,
            "max_s": times.max,
            "tp": _pct(shares, "tp"),
            "gd": _pct(shares, "gd"),
            "iis": _pct(shares, "iis"),
            "mp": _pct(shares, "mp"),
            "makespan": _mean_std([r["makespan"] for r in ok]),
            "ee": _mean_std([r["ee_displacement_m"] for r in ok]),
            "optimal": optimality(ok),
            "at_bound": at_bound(ok),
        }
    return out


def _paper_cells(row: PaperRow) -> list[str]:
    def ms(v):
        return f"{v[0]:.2f} ± {v[1]:.2f}" if v else "-"

    def pc(v):
        return f"{v:.0f}%" if v is not None else "-"

    return [
        ms(row.total),
        "-",  # the paper gives means and deviations only: no median, p90 or maximum
        "-",
        "-",
        pc(row.tp),
        pc(row.gd),
        pc(row.iis),
        pc(row.mp),
        ms(row.makespan),
        ms(row.ee),
        f"{row.success:.0f}%",
        "-",
        "-",
    ]


def suite_order(suite: str) -> tuple:
    """OP-X first by X, then the other families by name, each by size then density (Table
    I's row order; a density grid reads down one size at a time). A suite that names a shape
    follows its family's default ones (``op-9``, then ``op-circle-3``): its name before the
    size is the family's with ``-SHAPE`` after it, which sorts right after the family's."""
    family, size, density = parse_suite(suite)
    return (family.partition("-")[0] != "op", family, size or 0, density or 0.0)


def paper_method(method: str) -> str:
    """The paper's method a pipeline runs: ``opt-iis-sapien`` is OPT-IIS with real motions,
    which is what the paper's rows measure."""
    return method.removesuffix("-sapien")


def method_order(method: str) -> tuple:
    """The paper's four methods in its order (each with its -sapien twin after it), then any
    other pipeline by name."""
    base = paper_method(method)
    return (PAPER_METHODS.index(base) if base in PAPER_METHODS else 99, method)


def _order(key: tuple[str, str]) -> tuple:
    return (*suite_order(key[0]), *method_order(key[1]))


def table_markdown(records: list[dict]) -> str:
    """Table I's layout: one row for ours and, where the paper has it, one for the paper (by
    the suite's whole name: ``op-circle-6`` is no row of the paper's, which has boxes only)."""
    summary = summarize(records)
    lines = [HEADER]
    for key in sorted(summary, key=_order):
        s = summary[key]
        ours = [
            s["total"],
            s["median"],
            s["p90"],
            s["max"],
            s["tp"],
            s["gd"],
            s["iis"],
            s["mp"],
            s["makespan"],
            s["ee"],
            f"{s['success']:.0f}% ({s['solved']}/{s['runs']})",
            s["optimal"],
            s["at_bound"],
        ]
        lines.append(f"| {key[0]} | {key[1]} | ours | " + " | ".join(ours) + " |")
        paper = TABLE_I.get((key[0], paper_method(key[1])))
        if paper is not None:
            lines.append(
                f"| {key[0]} | {key[1]} | paper | " + " | ".join(_paper_cells(paper)) + " |"
            )
    return "\n".join(lines) + "\n"


def seeds_note(records: list[dict]) -> str:
    """The paragraph under the table that says which seeds its rows ran, so that a table is
    reproducible from itself (``--seeds``): one list for all rows when they agree, else each
    row's. Empty for no records."""
    summary = summarize(records)
    if not summary:
        return ""
    seeds = {s["seeds"] for s in summary.values()}
    if len(seeds) == 1:
        return f"\nSeeds (every row): {seeds.pop()}.\n"
    rows = "; ".join(f"{k[0]} {k[1]}: {summary[k]['seeds']}" for k in sorted(summary, key=_order))
    return f"\nSeeds: {rows}.\n"


def summary_csv(records: list[dict]) -> str:
    """:func:`summarize` for scripts: times in seconds as plain numbers (empty where a cell
    has no solved run), the seeds as the ranges they form (``0..49``)."""
    summary = summarize(records)
    cols = [
        "runs",
        "solved",
        "success",
        "median_s",
        "mean_s",
        "std_s",
        "p90_s",
        "max_s",
        "seeds",
        "total",
        "tp",
        "gd",
        "iis",
        "mp",
        "makespan",
        "ee",
        "optimal",
        "at_bound",
    ]
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")  # quotes a cell with a comma ("9/10, gap ...")
    writer.writerow(["suite", "method", *cols])
    for key in sorted(summary, key=_order):
        s = summary[key]
        writer.writerow([key[0], key[1], *(s[c] for c in cols)])
    return out.getvalue()
