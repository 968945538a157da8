"""The statistics of ``table.md`` and ``summary.csv`` (mean ± std, median, p90, max beside
success), checked against figures computed by hand, and the rule that only solved runs enter
them."""

from __future__ import annotations

import csv
import math

from hypothesis import given, settings
from hypothesis import strategies as st

from tamp_core.bench.table import (
    HEADER,
    TimeStats,
    p90,
    seeds_note,
    summarize,
    summary_csv,
    table_markdown,
    time_stats,
)

STATS = {"task_planning_s": 0.0, "grounding_s": 0.0, "iis_s": 0.0, "motion_planning_s": 0.0}
STATS |= {"makespan": 6, "ee_displacement_m": 1.0}


def _run(total_s: float | None, status: str = "solved", trial: int = 0, **more) -> dict:
    """A record of op-3 / opt-iis; an unsolved run may still carry a time (a timeout's is its
    limit), which must not enter the statistics."""
    record = {"suite": "op-3", "method": "opt-iis", "trial": trial, "status": status}
    if total_s is not None:
        record["total_s"] = total_s
    if status == "solved":
        record |= STATS
    return record | more


def test_p90_is_the_nearest_rank_the_ceiling_of_nine_tenths_of_n():
    """By hand: the ceil(0.9 n)-th smallest value."""
    assert p90([]) is None
    assert p90([4.0]) == 4.0
    assert p90([3.0, 1.0, 2.0]) == 3.0  # ceil(2.7) = 3: the slowest of three
    assert p90([float(v) for v in range(10, 0, -1)]) == 9.0  # ceil(9.0) = 9, not the 10th
    assert p90([float(v) for v in range(1, 12)]) == 10.0  # ceil(9.9) = 10
    assert p90([float(v) for v in range(1, 21)]) == 18.0  # ceil(18.0) = 18
    assert p90([float(v) for v in range(1, 51)]) == 45.0  # the paper's 50 trials: the 45th
    assert p90([float(v) for v in range(1, 101)]) == 90.0


@settings(max_examples=300, deadline=None)
@given(st.lists(st.floats(0, 1e6, allow_nan=False), min_size=1, max_size=200))
def test_p90_is_the_smallest_value_at_least_nine_tenths_are_at_most(values):
    q = p90(values)
    assert q in values
    at_most = sum(1 for v in values if v <= q)
    below = sum(1 for v in values if v < q)
    assert 10 * at_most >= 9 * len(values)  # at least 90 % are at most q
    assert 10 * below < 9 * len(values)  # and no smaller value has that


def test_time_stats_against_a_hand_computation():
    """1, 2, 3, 4, 100: mean 22; deviations -21 -20 -19 -18 78, squares 441 400 361 324 6084,
    sum 7610, / (5 - 1) = 1902.5, std = sqrt(1902.5) ≈ 43.618; median 3; p90 the 5th
    (ceil 4.5), 100; max 100."""
    stats = time_stats([4.0, 100.0, 1.0, 3.0, 2.0])
    assert stats.count == 5 and stats.mean == 22.0
    assert math.isclose(stats.std, math.sqrt(1902.5)) and round(stats.std, 3) == 43.618
    assert (stats.median, stats.p90, stats.max) == (3.0, 100.0, 100.0)
    even = time_stats([1.0, 2.0, 3.0, 10.0])  # median of an even count: mean of the middle two
    assert (even.median, even.p90, even.max) == (2.5, 10.0, 10.0)
    one = time_stats([7.5])
    assert (one.mean, one.std, one.median, one.p90, one.max) == (7.5, 0.0, 7.5, 7.5, 7.5)
    assert time_stats([]) == TimeStats(0, None, None, None, None, None)


def test_only_solved_runs_enter_the_times_and_success_counts_every_run():
    """Ten runs: seven solved (1 … 7 s), a timeout at its 60 s limit, an infeasible answer in
    0.5 s and a crash without a time. Times are those of the seven; success is 7/10."""
    solved = [_run(float(t), trial=t) for t in range(1, 8)]
    failed = [
        _run(60.0, "timeout", trial=8),
        _run(0.5, "infeasible", trial=9),
        _run(None, "error", trial=10),
    ]
    (cell,) = summarize(solved + failed).values()
    assert (cell["runs"], cell["solved"], cell["success"]) == (10, 7, 70.0)
    # mean 4; squares of deviations 9 4 1 0 1 4 9 = 28, / 6; median 4; p90 the 7th (ceil 6.3)
    assert cell["mean_s"] == 4.0 and math.isclose(cell["std_s"], math.sqrt(28 / 6))
    assert (cell["median_s"], cell["p90_s"], cell["max_s"]) == (4.0, 7.0, 7.0)
    assert (cell["total"], cell["median"], cell["p90"], cell["max"]) == (
        "4.00 ± 2.16",
        "4.00",
        "7.00",
        "7.00",
    )
    assert cell["seeds"] == "1..10"
    row = table_markdown(solved + failed).splitlines()[2]
    assert row.startswith("| op-3 | opt-iis | ours | 4.00 ± 2.16 | 4.00 | 7.00 | 7.00 | ")
    assert "| 70% (7/10) |" in row


def test_a_cell_where_every_run_failed_has_no_times_and_zero_success():
    runs = [_run(60.0, "timeout", trial=0), _run(None, "error", trial=1)]
    (cell,) = summarize(runs).values()
    assert (cell["solved"], cell["success"]) == (0, 0.0)
    assert (cell["mean_s"], cell["std_s"], cell["median_s"], cell["p90_s"]) == (None,) * 4
    assert cell["max_s"] is None
    row = table_markdown(runs).splitlines()[2]
    assert row.startswith("| op-3 | opt-iis | ours | - | - | - | - | - | - | - | - | - | - |")
    assert "| 0% (0/2) |" in row
    header, values = csv.reader(summary_csv(runs).splitlines())
    line = dict(zip(header, values, strict=True))
    assert [line[c] for c in ("mean_s", "std_s", "median_s", "p90_s", "max_s")] == [""] * 5
    assert line["solved"] == "0" and line["seeds"] == "0..1"


def test_no_records_is_a_table_without_rows():
    assert summarize([]) == {}
    assert table_markdown([]) == HEADER + "\n"
    assert seeds_note([]) == ""
    assert summary_csv([]).splitlines() == [summary_csv([]).strip()]  # the header alone


def test_the_papers_row_keeps_its_mean_and_has_no_quantiles():
    """The paper gives mean ± std over successes only: its median, p90 and max are "-"."""
    lines = table_markdown([_run(0.3)]).splitlines()
    assert lines[0].startswith("| Problem | Method | Source | Total (s) mean ± std | median | p90 ")
    assert "| max | TP |" in lines[0] and len(lines[0].split("|")) == len(lines[1].split("|"))
    paper = lines[3]
    assert paper.startswith("| op-3 | opt-iis | paper | 0.21 ± 0.01 | - | - | - | 60% | ")
    assert len(paper.split("|")) == len(lines[2].split("|")) == len(lines[0].split("|"))


def test_the_csv_has_every_statistic_as_a_number():
    runs = [_run(t, trial=t) for t in (1.0, 2.0, 4.0)]
    header, values = csv.reader(summary_csv(runs).splitlines())
    line = dict(zip(header, values, strict=True))
    assert float(line["mean_s"]) == 7 / 3 and float(line["median_s"]) == 2.0
    assert float(line["std_s"]) == time_stats([1.0, 2.0, 4.0]).std
    assert float(line["p90_s"]) == float(line["max_s"]) == 4.0
    assert header[-1] == "at_bound"  # new columns went in the middle: scripts' last column stays


def test_the_seeds_note_says_which_seeds_the_rows_ran():
    same = [_run(1.0, trial=t) for t in (10000, 10001, 10002)]
    assert seeds_note(same) == "\nSeeds (every row): 10000..10002.\n"
    other = {**_run(1.0, trial=3), "method": "opt"}
    assert seeds_note([*same, other]) == ("\nSeeds: op-3 opt: 3; op-3 opt-iis: 10000..10002.\n")


def test_a_shapes_suites_follow_their_familys_and_have_no_papers_row():
    """``op-circle-X`` rows come after ``op-9`` and before the other families; the paper's
    Table I is boxes only, so only the box suites have a paper row."""
    suites = ["tower", "op-circle-9", "rearrange-box-0.4-10", "op-9", "chess", "op-circle-3"]
    records = [{**_run(1.0), "suite": suite} for suite in [*suites, "rearrange-0.4-10", "op-3"]]
    rows = [line.split(" | ")[:3] for line in table_markdown(records).splitlines()[2:]]
    assert rows == [
        ["| op-3", "opt-iis", "ours"],
        ["| op-3", "opt-iis", "paper"],
        ["| op-9", "opt-iis", "ours"],
        ["| op-9", "opt-iis", "paper"],
        ["| op-circle-3", "opt-iis", "ours"],
        ["| op-circle-9", "opt-iis", "ours"],
        ["| chess", "opt-iis", "ours"],
        ["| chess", "opt-iis", "paper"],
        ["| rearrange-0.4-10", "opt-iis", "ours"],
        ["| rearrange-box-0.4-10", "opt-iis", "ours"],
        ["| tower", "opt-iis", "ours"],
        ["| tower", "opt-iis", "paper"],
    ]
    csv_suites = [row[0] for row in csv.reader(summary_csv(records).splitlines()[1:])]
    assert csv_suites == [
        "op-3",
        "op-9",
        "op-circle-3",
        "op-circle-9",
        "chess",
        "rearrange-0.4-10",
        "rearrange-box-0.4-10",
        "tower",
    ]
