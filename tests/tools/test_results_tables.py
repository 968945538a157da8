"""``tools/results_tables.py``: the statistics table of results.md, from records under
``docs/data/`` only, with the figures ``tamp bench``'s table computes."""

from __future__ import annotations

import importlib.util
import json
import math
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _tool():
    """The script as a module (``tools/`` is no package: it is run from a checkout)."""
    spec = importlib.util.spec_from_file_location(
        "results_tables", ROOT / "tools/results_tables.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


STATS = {"task_planning_s": 0.0, "grounding_s": 0.0, "iis_s": 0.0, "motion_planning_s": 0.0}
STATS |= {"makespan": 6, "ee_displacement_m": 1.0, "timeout_s": 1000}


def _solved(suite: str, trial: int, total_s: float) -> dict:
    return (
        {"suite": suite, "method": "opt-iis", "trial": trial, "status": "solved"}
        | STATS
        | {"total_s": total_s}
    )


def test_the_stats_table_against_a_hand_computation():
    """OP-3, seeds 10000..10009 in 1 … 10 s: mean 5.5, std sqrt(82.5 / 9) ≈ 3.03, median
    5.5, p90 the 9th (9 s), max 10; the paper's mean 0.21 s, so mean / paper = 26 and
    p90 / paper = 43. Chess: one of two solved (a timeout at 1000 s does not enter)."""
    tool = _tool()
    records = [_solved("op-3", 10000 + i, float(i + 1)) for i in range(10)]
    records += [_solved("chess", 10000, 300.0)]
    records += [{"suite": "chess", "method": "opt-iis", "trial": 10001, "status": "timeout"}]
    records[-1] |= {"total_s": 1000.0, "timeout_s": 1000}
    assert round(math.sqrt(82.5 / 9), 2) == 3.03
    lines = tool.stats_table(records).splitlines()
    assert lines[0].startswith("| suite | method | seeds | success (1000 s) | total (s) mean ± std")
    assert lines[2] == (
        "| op-3 | opt-iis | 10000..10009 | 10/10 | 5.50 ± 3.03 | 5.50 | 9.00 | 10.00 | 0.21 "
        "| 26 | 43 |"
    )
    # 300 / 456.44 = 0.657…: the chess row, after the OP rows as in Table I
    assert lines[3] == (
        "| chess | opt-iis | 10000..10001 | 1/2 | 300.00 ± 0.00 | 300.00 | 300.00 | 300.00 "
        "| 456.44 | 0.66 | 0.66 |"
    )


def test_a_cell_without_a_paper_time_or_a_solved_run_has_dashes():
    tool = _tool()
    failed = {"suite": "op-8", "method": "opt", "trial": 0, "status": "timeout", "total_s": 60.0}
    rearrange = _solved("rearrange-0.4-10", 0, 2.0)
    lines = tool.stats_table([failed, rearrange]).splitlines()
    assert lines[2] == "| op-8 | opt | 0 | 0/1 | - | - | - | - | - | - | - |"  # the paper: 0 %
    assert lines[3].endswith("| 2.00 | 2.00 | 2.00 | - | - | - |")


def test_records_are_read_from_docs_data_only(tmp_path, capsys):
    tool = _tool()
    outside = tmp_path / "runs.jsonl"
    outside.write_text(json.dumps(_solved("op-3", 0, 1.0)) + "\n")
    with pytest.raises(SystemExit) as done:
        tool.main(["--records", str(outside)])
    assert done.value.code == 2
    assert "--records: expected a records file under" in capsys.readouterr().err


def test_the_kept_rearrange_records_print_their_statistics(capsys):
    """The real data set: ``--stats`` prints the bench's statistics of the same records as
    the Rearrange table, and ``--records`` the same from the file named."""
    tool = _tool()
    assert tool.main(["rearrange", "--stats"]) == 0
    shown = capsys.readouterr().out
    kept = ROOT / "docs/data/rearrange/runs-multistay.jsonl"
    assert tool.main(["--records", str(kept)]) == 0
    alone = capsys.readouterr().out
    from tamp_core.bench.records import read_records
    from tamp_core.bench.table import summarize

    cell = summarize(read_records(kept))[("rearrange-0.4-10", "opt-iis")]
    row = (
        f"| rearrange-0.4-10 | opt-iis | 0..9 | {cell['solved']}/{cell['runs']} | {cell['total']} "
    )
    row += f"| {cell['median']} | {cell['p90']} | {cell['max']} | - | - | - |"
    assert row in shown.splitlines() and row in alone.splitlines()


GENERATED = re.compile(
    r"<!-- generated: python tools/results_tables\.py (?P<args>[^>]*?) -->\n"
    r"(?P<body>.*?)<!-- end generated -->",
    re.S,
)
"""A block of docs/results.md printed by the tool: the command in the opening comment."""


def test_every_generated_table_of_the_results_page_is_what_the_tool_prints(capsys):
    """Each block of docs/results.md between ``<!-- generated: python tools/results_tables.py
    ARGS -->`` and ``<!-- end generated -->`` is exactly what the tool prints for ARGS from
    the records kept under docs/data/: a table there cannot drift from its records."""
    tool = _tool()
    text = (ROOT / "docs/results.md").read_text()
    blocks = list(GENERATED.finditer(text))
    assert len(blocks) >= 3
    for block in blocks:
        assert tool.main(block["args"].split()) == 0
        printed = capsys.readouterr().out
        assert block["body"].strip() == printed.strip(), block["args"]


def test_a_block_that_differs_from_its_records_is_found():
    """The pattern reads a block, and a changed figure would not match the tool's output."""
    page = "<!-- generated: python tools/results_tables.py table-i --stats -->\n| a |\n"
    page += "<!-- end generated -->\n"
    (block,) = GENERATED.finditer(page)
    assert block["args"].split() == ["table-i", "--stats"]
    assert block["body"].strip() == "| a |"
