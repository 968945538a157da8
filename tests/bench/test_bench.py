"""``tamp bench``: one record per run, tables from the records, resume without duplicates."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from tamp_core.bench.runner import read_records
from tamp_core.cli import main


def test_bench_records_tabulates_and_resumes(tmp_path, capsys):
    out = tmp_path / "bench"
    args = ["bench", "--suite", "op-3", "--methods", "smp2", "--trials", "2", "--out", str(out)]
    assert main([*args, "--timeout", "60"]) == 0
    records = read_records(out / "runs.jsonl")
    assert sorted(r["trial"] for r in records) == [0, 1]
    assert all(r["status"] == "solved" and r["makespan"] >= 6 for r in records)
    table = (out / "table.md").read_text()
    assert "| op-3 | smp2 | ours |" in table and "| op-3 | smp2 | paper |" in table
    assert "100% (2/2) | - |" in table  # the sampler proves no objective
    for png in ("success.png", "median_time.png", "phases.png"):
        assert f"]({png})" in table and (out / png).read_bytes()[:4] == b"\x89PNG"
    assert all(r["timeout_s"] == 60 and r["host"] and r["wall_s"] > 0 for r in records)

    # a rerun without --resume refuses to mix benchmarks
    assert main([*args, "--timeout", "60"]) == 2
    # a killed writer leaves a truncated line: it is ignored, and resume adds only what is missing
    with (out / "runs.jsonl").open("a") as f:
        f.write('{"suite": "op-3", "method": "smp2", "tri')
    assert main([*args, "--trials", "3", "--timeout", "60", "--resume"]) == 0
    trials = [r["trial"] for r in read_records(out / "runs.jsonl")]
    assert sorted(trials) == [0, 1, 2]
    assert json.loads((out / "runs.jsonl").read_text().splitlines()[0])["suite"] == "op-3"
    capsys.readouterr()


def test_a_sapien_method_stands_beside_the_papers_row_of_its_method():
    """``opt-iis-sapien`` is OPT-IIS with real motions: the paper's OPT-IIS row is its row."""
    from tamp_core.bench.table import table_markdown

    record = {"suite": "op-3", "method": "opt-iis-sapien", "trial": 0, "status": "solved"}
    stats = {"total_s": 0.3, "task_planning_s": 0.1, "grounding_s": 0.1, "iis_s": 0.0}
    stats |= {"motion_planning_s": 0.1, "makespan": 6, "ee_displacement_m": 0.5}
    planar = {**record, "method": "opt-iis"}
    table = table_markdown([{**record, **stats}, {**planar, **stats}])
    rows = [line.split(" | ")[1:3] for line in table.splitlines()[2:]]
    assert rows == [
        ["opt-iis", "ours"],
        ["opt-iis", "paper"],
        ["opt-iis-sapien", "ours"],
        ["opt-iis-sapien", "paper"],
    ]


def test_the_optimal_column_counts_proofs_and_the_widest_gap():
    from tamp_core.bench.table import optimality

    def run(objective, optimal, bound):
        return {"objective": objective, "objective_optimal": optimal, "objective_bound": bound}

    proven = run(1.0, True, 1.0)
    assert optimality([proven, proven]) == "2/2"
    assert optimality([proven, run(2.0, False, 1.9), run(1.0, False, 0.98)]) == "1/3, gap ≤ 5.0%"
    assert optimality([proven, run(2.0, False, None)]) == "1/2, gap unknown"
    assert optimality([{"objective": None}]) == "-"
    assert optimality([proven, {"objective": None}, {}]) == "1/1, 2 without an objective"


def test_summary_csv_keeps_a_cell_with_a_comma_whole():
    """The Optimal cell of an unproven run holds a comma ("0/1, gap ≤ 5.0%"): one column."""
    import csv

    from tamp_core.bench.table import summary_csv

    record = {"suite": "op-12", "method": "opt-iis", "trial": 0, "status": "solved"}
    record |= {"total_s": 10.0, "task_planning_s": 1.0, "grounding_s": 9.0, "iis_s": 0.0}
    record |= {"motion_planning_s": 0.0, "makespan": 24, "ee_displacement_m": 1.7}
    record |= {"objective": 2.0, "objective_optimal": False, "objective_bound": 1.9}
    header, row = csv.reader(summary_csv([record]).splitlines())
    assert len(row) == len(header)
    assert dict(zip(header, row, strict=True))["optimal"] == "0/1, gap ≤ 5.0%"


def test_the_at_bound_column_counts_plans_at_the_familys_lower_bound():
    from tamp_core.bench.table import at_bound, table_markdown

    def run(status="solved"):
        return {"suite": "rearrange-0.4-10", "method": "opt-iis", "trial": 0, "status": status}

    runs = [
        {**run(), "makespan": 24, "makespan_lower_bound": 24},
        {**run(), "makespan": 26, "makespan_lower_bound": 24},
        {**run(), "makespan": 22, "makespan_lower_bound": None},  # N > 30, no bound
    ]
    assert at_bound(runs) == "1/2"
    assert at_bound([{"makespan": 6}]) == "-"  # op: the family knows no bound
    assert at_bound([]) == "-"
    stats = {"total_s": 1.0, "task_planning_s": 0.1, "grounding_s": 0.8, "iis_s": 0.1}
    stats |= {"motion_planning_s": 0.0, "ee_displacement_m": 3.0}
    timed_out = {**run("timeout"), "makespan_lower_bound": 24}
    table = table_markdown([{**r, **stats} for r in runs] + [timed_out])
    assert table.splitlines()[0].endswith("| Optimal | At bound |")
    assert table.splitlines()[2].endswith("| 75% (3/4) | - | 1/2 |")


@pytest.mark.slow
def test_a_rearrange_bench_records_the_bound_and_tabulates_it(tmp_path, capsys):
    """A real run: generated at the suite's density, solved, the bound recorded beside it."""
    from tamp_core.families.rearrange import RearrangeFamily, makespan_lower_bound

    out = tmp_path / "bench"
    argv = ["bench", "--suite", "rearrange-0.4-5", "--methods", "opt-iis", "--trials", "1"]
    assert main([*argv, "--timeout", "120", "--out", str(out)]) == 0
    (record,) = read_records(out / "runs.jsonl")
    problem = RearrangeFamily().generate(5, 0, "circle", density=0.4)
    assert record["problem"] == problem.name == "rearrange-d40-n5-seed0"
    assert record["makespan_lower_bound"] == makespan_lower_bound(problem) == 14
    assert record["status"] == "solved" and record["makespan"] >= record["makespan_lower_bound"]
    assert record["ee_displacement_m"] > 0
    table = (out / "table.md").read_text()
    hit = "1/1" if record["makespan"] == 14 else "0/1"
    assert "| At bound |" in table
    assert any(
        line.startswith("| rearrange-0.4-5 | opt-iis | ours |") and line.endswith(f"| {hit} |")
        for line in table.splitlines()
    )
    header, row = (out / "summary.csv").read_text().splitlines()
    assert header.endswith(",at_bound") and row.endswith(f",{hit}")
    capsys.readouterr()


def test_a_seed_range_resumes_and_its_records_reproduce_their_runs(tmp_path, capsys):
    """``--seeds 10007..10008`` runs those seeds; ``--seeds 10007..10009 --resume`` only
    10009. Every record names its seed, and the seed alone, in another folder, is the same
    problem with the same proven optimum: a range run can be reproduced one run at a time."""
    from tamp_core.families.op import OpFamily

    out = tmp_path / "range"
    argv = ["bench", "--suite", "op-3", "--methods", "opt-iis", "--timeout", "60"]
    assert main([*argv, "--seeds", "10007..10008", "--out", str(out)]) == 0
    assert sorted(r["trial"] for r in read_records(out / "runs.jsonl")) == [10007, 10008]
    assert main([*argv, "--seeds", "10007..10009", "--resume", "--out", str(out)]) == 0
    assert "1 runs to do" in capsys.readouterr().err
    records = {r["seed"]: r for r in read_records(out / "runs.jsonl")}
    assert sorted(records) == [10007, 10008, 10009]  # each seed once, none run twice
    for seed, record in records.items():
        assert record["trial"] == seed and record["status"] == "solved"
        assert record["problem"] == OpFamily().generate(3, seed).name == f"op-3-seed{seed}"
    assert "Seeds (every row): 10007..10009." in (out / "table.md").read_text()
    header, row = (out / "summary.csv").read_text().splitlines()
    assert dict(zip(header.split(","), row.split(","), strict=False))["seeds"] == "10007..10009"

    again = tmp_path / "again"
    assert main([*argv, "--seeds", "10008..10008", "--out", str(again)]) == 0
    (alone,) = read_records(again / "runs.jsonl")
    first = records[10008]
    assert (alone["seed"], alone["problem"], alone["makespan"]) == (
        first["seed"],
        first["problem"],
        first["makespan"],
    )
    assert alone["objective_optimal"] and first["objective_optimal"]
    assert alone["objective"] == pytest.approx(first["objective"], abs=1e-6)
    capsys.readouterr()


def test_a_bench_of_optimization_runs_leaves_no_semaphore_behind(tmp_path):
    """Each run is a spawned process whose supervised solve forks a child that imports Pyomo
    and ends by ``os._exit``; Pyomo's output-capture lock was a named semaphore there, never
    unregistered, and every benchmark ended with multiprocessing's resource tracker warning
    "There appear to be N leaked semaphore objects" (N the runs). The tracker says so on the
    benchmark's stderr, at the exit of the process, so the benchmark runs as its own."""
    out = tmp_path / "bench"
    argv = ["bench", "--suite", "op-3", "--methods", "opt-iis", "--seeds", "0..1"]
    done = subprocess.run(
        [sys.executable, "-m", "tamp_core.cli", *argv, "--timeout", "60", "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    assert [r["status"] for r in read_records(out / "runs.jsonl")] == ["solved", "solved"]
    assert "leaked semaphore" not in done.stderr, done.stderr


def test_a_circle_suite_runs_cylinders_and_leaves_the_box_suite_as_it_was(
    tmp_path, capsys, registry
):
    """``op-circle-3`` is OP-3 generated with cylinders (``--shape circle``), recorded under
    its own name beside ``op-3``, whose records, problems and paper row are what they were."""
    from tamp_core.bench.runner import trial_problem
    from tamp_core.families.op import OpFamily

    out = tmp_path / "bench"
    argv = ["bench", "--methods", "smp2", "--seeds", "0..0", "--timeout", "30", "--jobs", "1"]
    assert main([*argv, "--suite", "op-circle-3", "--out", str(out)]) == 0
    (circle,) = read_records(out / "runs.jsonl")
    cylinders = OpFamily().generate(3, 0, "circle")
    assert (circle["suite"], circle["trial"], circle["seed"]) == ("op-circle-3", 0, 0)
    assert circle["problem"] == cylinders.name == "op-3-seed0-circle"
    assert trial_problem("op-circle-3", 0, registry) == cylinders
    assert [o.shape.type for o in cylinders.objects] == ["cylinder"] * 3
    assert circle["status"] == "solved" and circle["makespan"] >= 6

    # the box suite beside it: its own key (one run to do), its problem, its paper row
    assert main([*argv, "--suite", "op-3,op-circle-3", "--resume", "--out", str(out)]) == 0
    assert "1 runs to do" in capsys.readouterr().err
    box, again = sorted(read_records(out / "runs.jsonl"), key=lambda r: r["suite"])
    assert again == circle
    boxes = OpFamily().generate(3, 0)
    assert (box["suite"], box["trial"], box["problem"]) == ("op-3", 0, "op-3-seed0")
    assert trial_problem("op-3", 0, registry) == boxes and boxes.name == "op-3-seed0"
    assert [o.shape.type for o in boxes.objects] == ["box"] * 3
    table = (out / "table.md").read_text().split("\n\n")[0]  # the rows, not the notes
    rows = [line.split(" | ")[:3] for line in table.splitlines()[2:]]
    assert rows == [
        ["| op-3", "smp2", "ours"],
        ["| op-3", "smp2", "paper"],
        ["| op-circle-3", "smp2", "ours"],
    ]
