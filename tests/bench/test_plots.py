"""Plots beside ``table.md``: written, valid PNGs, and embedded in the table."""

from __future__ import annotations

import matplotlib.image

from tamp_core.bench.plots import PHASES_PNG, SUCCESS_PNG, TIME_PNG, plots_markdown, write_plots

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _record(suite: str, method: str, trial: int, solved: bool, total: float) -> dict:
    return {
        "suite": suite,
        "method": method,
        "trial": trial,
        "status": "solved" if solved else "timeout",
        "total_s": total,
        "task_planning_s": 0.5 * total,
        "grounding_s": 0.3 * total,
        "iis_s": 0.1 * total,
        "motion_planning_s": 0.05 * total,
        "makespan": 6,
        "ee_displacement_m": 1.0,
    }


def _records() -> list[dict]:
    """Scaling like the paper's: sampling stops solving at OP-5, OPT-IIS never does."""
    records = []
    for x in (3, 4, 5):
        for trial in range(2):
            records.append(_record(f"op-{x}", "smp2", trial, x < 5, 0.1 * 10**x))
            records.append(_record(f"op-{x}", "opt-iis", trial, True, 0.05 * 3**x))
    records.append(_record("chess", "opt-iis", 0, True, 40.0))
    records.append(_record("chess", "smp2", 0, False, 120.0))
    return records


def _assert_png(path) -> None:
    assert path.read_bytes()[:8] == PNG_MAGIC
    height, width, _channels = matplotlib.image.imread(path).shape
    assert height > 100 and width > 100


def test_plots_are_valid_pngs_and_embedded(tmp_path):
    paths = write_plots(_records(), tmp_path, timeout_s=120.0)
    assert [p.name for p in paths] == [SUCCESS_PNG, TIME_PNG, PHASES_PNG]
    for p in paths:
        _assert_png(p)
    section = plots_markdown(paths)
    for name in (SUCCESS_PNG, TIME_PNG, PHASES_PNG):
        assert f"]({name})" in section


def test_without_op_suites_only_the_phase_plot(tmp_path):
    records = [r for r in _records() if r["suite"] == "chess"]
    assert [p.name for p in write_plots(records, tmp_path)] == [PHASES_PNG]
    assert write_plots([], tmp_path) == [] and plots_markdown([]) == ""
