"""Plots of a benchmark, written beside ``table.md``: how methods scale with X, and where the
time goes.

A table says what happened in each cell; the plots show the trend the paper is about: the
sampling methods stop solving as OP-X grows, OPT later, OPT-IIS hardly at all, and time grows
by orders of magnitude (hence a log axis). Drawn with matplotlib's object API (no pyplot), so
nothing depends on a display or on global state.
"""

from __future__ import annotations

import statistics
from collections import defaultdict
from pathlib import Path

from matplotlib.axes import Axes
from matplotlib.figure import Figure

from tamp_core.bench.suites import parse_suite
from tamp_core.bench.table import PHASES, method_order, phase_shares, suite_order
from tamp_core.files import replacing

SUCCESS_PNG = "success.png"
TIME_PNG = "median_time.png"
PHASES_PNG = "phases.png"

PHASE_COLOURS = {"tp": "#4c72b0", "gd": "#dd8452", "iis": "#55a868", "mp": "#c44e52"}
OTHER_COLOUR = "#bbbbbb"
DPI = 120


def _groups(records: list[dict]) -> dict[tuple[str, str], list[dict]]:
    groups: dict[tuple[str, str], list[dict]] = defaultdict(list)
    for r in records:
        groups[(r["suite"], r["method"])].append(r)
    return groups


def _methods(records: list[dict]) -> list[str]:
    return sorted({r["method"] for r in records}, key=method_order)


def _op_sizes(records: list[dict]) -> list[int]:
    """The X of every OP-X suite in the records."""
    sizes = {parse_suite(r["suite"]) for r in records}
    return sorted(size for family, size, _ in sizes if family == "op" and size is not None)


def _solved(runs: list[dict]) -> list[dict]:
    return [r for r in runs if r["status"] == "solved"]


def _scaling_figure(ylabel: str) -> tuple[Figure, Axes]:
    fig = Figure(figsize=(6, 4), layout="constrained")
    ax = fig.add_subplot()
    ax.set_xlabel("X (objects to move in OP-X)")
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    return fig, ax


def plot_success(records: list[dict], path: Path) -> None:
    """Success rate (% of all runs) against X, one line per method."""
    groups, sizes = _groups(records), _op_sizes(records)
    fig, ax = _scaling_figure("success rate (%)")
    for method in _methods(records):
        xs = [x for x in sizes if (f"op-{x}", method) in groups]
        ys = [_success(groups[(f"op-{x}", method)]) for x in xs]
        ax.plot(xs, ys, marker="o", label=method)
    ax.set_ylim(-5, 105)
    ax.set_xticks(sizes)
    ax.set_title("OP-X: success rate")
    ax.legend()
    _save(fig, path)


def _success(runs: list[dict]) -> float:
    return 100.0 * len(_solved(runs)) / len(runs)


def plot_median_time(records: list[dict], path: Path, timeout_s: float | None = None) -> None:
    """Median total time of solved runs against X (log axis); a gap where none solved."""
    groups, sizes = _groups(records), _op_sizes(records)
    fig, ax = _scaling_figure("median total time of solved runs (s)")
    ax.set_yscale("log")
    for method in _methods(records):
        xs = [x for x in sizes if (f"op-{x}", method) in groups]
        ys = [_median_time(groups[(f"op-{x}", method)]) for x in xs]
        ax.plot(xs, ys, marker="o", label=method)
    if timeout_s:
        ax.axhline(timeout_s, color="grey", linestyle="--", linewidth=1, label="timeout")
    ax.set_xticks(sizes)
    ax.set_title("OP-X: median total time")
    ax.legend()
    _save(fig, path)


def _median_time(runs: list[dict]) -> float:
    """NaN without a solved run, so that matplotlib leaves a gap rather than a fake point."""
    totals = [r["total_s"] for r in _solved(runs)]
    return statistics.median(totals) if totals else float("nan")


def plot_phases(records: list[dict], path: Path) -> None:
    """Stacked % of total time in TP / GD / IIS / MP (and the rest) per suite, a panel per
    method; a suite without a solved run has no bar."""
    groups = _groups(records)
    methods = _methods(records)
    suites = sorted({r["suite"] for r in records}, key=suite_order)
    fig = Figure(figsize=(max(6, 1.2 + 0.45 * len(suites) * len(methods)), 4), layout="constrained")
    axes = fig.subplots(1, len(methods), sharey=True, squeeze=False)[0]
    for ax, method in zip(axes, methods, strict=True):
        _phase_panel(ax, method, suites, groups)
    axes[0].set_ylabel("% of total time (solved runs)")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside right upper")
    _save(fig, path)


def _phase_panel(ax, method: str, suites: list[str], groups: dict) -> None:
    xs = list(range(len(suites)))
    shares = [phase_shares(_solved(groups.get((s, method), []))) for s in suites]
    bottom = [0.0] * len(suites)
    for col in PHASES:
        heights = [sh.get(col, 0.0) for sh in shares]
        ax.bar(xs, heights, 0.7, bottom=bottom, color=PHASE_COLOURS[col], label=col.upper())
        bottom = [b + h for b, h in zip(bottom, heights, strict=True)]
    rest = [max(0.0, 100.0 - b) if sh else 0.0 for b, sh in zip(bottom, shares, strict=True)]
    ax.bar(xs, rest, 0.7, bottom=bottom, color=OTHER_COLOUR, label="other")
    for x, sh in zip(xs, shares, strict=True):
        if not sh:
            ax.text(x, 2, "none\nsolved", ha="center", va="bottom", fontsize=7, rotation=90)
    ax.set_xticks(xs, suites, rotation=60, fontsize=8)
    ax.set_xlim(-0.75, max(len(suites), 2) - 0.25)
    ax.set_ylim(0, 100)
    ax.set_title(method)


def _save(fig: Figure, path: Path) -> None:
    """Write the figure whole or not at all (:func:`tamp_core.files.replacing`: a temporary
    file beside ``path``, fsynced, renamed onto it; never through a symlink). The temporary
    file's name ends in ``.tmp``, so the format is given."""
    with replacing(path) as temporary:
        fig.savefig(temporary, dpi=DPI, format="png")


def write_plots(records: list[dict], out: Path, timeout_s: float | None = None) -> list[Path]:
    """Write the plots the records allow into ``out``; the paths written (the OP-X plots need
    at least one OP-X suite)."""
    written: list[Path] = []
    if not records:
        return written
    if _op_sizes(records):
        plot_success(records, out / SUCCESS_PNG)
        plot_median_time(records, out / TIME_PNG, timeout_s)
        written += [out / SUCCESS_PNG, out / TIME_PNG]
    plot_phases(records, out / PHASES_PNG)
    written.append(out / PHASES_PNG)
    return written


CAPTIONS = {
    SUCCESS_PNG: "Success rate against X (OP-X), one line per method",
    TIME_PNG: "Median total time of solved runs against X (OP-X), log scale",
    PHASES_PNG: "Share of total time per phase (TP / GD / IIS / MP), per suite and method",
}


def plots_markdown(paths: list[Path]) -> str:
    """The section of ``table.md`` that embeds the plots (paths relative to it)."""
    if not paths:
        return ""
    lines = ["", "## Plots", ""]
    for p in paths:
        lines += [f"![{CAPTIONS[p.name]}]({p.name})", ""]
    return "\n".join(lines)
