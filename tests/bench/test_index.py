"""``DIR/index.html``: the Table I table and the plots, each row linking to viewers of its plans;
the plans kept under ``DIR/plans/`` and never in ``runs.jsonl``."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from tamp_core.bench.index import VIEWERS_PER_CELL, viewer_path
from tamp_core.bench.plans import keep_plan, plan_path
from tamp_core.bench.runner import read_records, trial_problem
from tamp_core.cli import main
from tamp_core.families.op import OpFamily
from tamp_core.plan import load_plan, solved_plan
from tamp_core.plugins import load_registry
from tamp_core.validate import validate
from tests.browser import browser_context


@pytest.fixture(scope="module")
def bench(tmp_path_factory) -> Path:
    """``tamp bench`` of OP-3 with opt-iis, 4 seeds (one more than the viewers per cell)."""
    out = tmp_path_factory.mktemp("index") / "bench"
    trials = str(VIEWERS_PER_CELL + 1)
    args = ["bench", "--suite", "op-3", "--methods", "opt-iis", "--trials", trials]
    assert main([*args, "--timeout", "60", "--jobs", "2", "--out", str(out)]) == 0
    return out


def _links(index: Path) -> list[str]:
    return re.findall(r"<a href='([^']+)'>seed \d+</a>", index.read_text())


def test_every_solved_run_keeps_its_plan_outside_the_records(bench):
    records = read_records(bench / "runs.jsonl")  # the records' schema: no unknown key
    assert all("plan" not in json.loads(line) for line in (bench / "runs.jsonl").open())
    registry = load_registry()
    solved = [r for r in records if r["status"] == "solved"]
    assert len(solved) == VIEWERS_PER_CELL + 1
    for r in solved:
        plan = load_plan(plan_path(bench, r["suite"], r["method"], r["trial"]))
        problem = trial_problem(r["suite"], r["trial"], registry)
        assert plan.problem == r["problem"] == problem.name
        assert validate(problem, plan) == []
        assert plan.stats.makespan == r["makespan"]


def test_the_index_links_each_row_to_viewers_of_its_first_seeds(bench):
    index = bench / "index.html"
    page = index.read_text()
    row = re.search(r"<tr class='ours'><td>op-3</td><td>opt-iis</td>.*?</tr>", page)
    assert row is not None
    assert "100% (4/4)" in row.group(0)  # the table's figures, as in table.md
    links = _links(index)
    expected = [viewer_path(bench, "op-3", "opt-iis", t) for t in range(VIEWERS_PER_CELL)]
    assert [bench / link for link in links] == expected
    for link in links:
        viewer = (bench / link).read_text()
        data = re.search(r'id="tamp-scene">(.*?)</script>', viewer, re.S)
        seed = int(re.search(r"seed-(\d+)", link).group(1))
        assert json.loads(data.group(1))["problem"] == f"op-3-seed{seed}"
    assert page.count("src='data:image/png;base64,") == 3  # the plots, inside the page
    assert "<script" not in page  # a table and pictures: nothing to run


def test_keep_plan_saves_only_a_solved_runs_plan(tmp_path):
    problem = OpFamily().generate(3, 0)
    plan = solved_plan(problem.name, "opt-iis", [])
    record = {"suite": "op-3", "method": "../x y", "trial": 5, "status": "solved"}
    kept = keep_plan(tmp_path, {**record, "plan": plan.model_dump(mode="json")})
    assert kept == record
    path = plan_path(tmp_path, "op-3", "../x y", 5)
    assert path.is_relative_to(tmp_path / "plans") and load_plan(path) == plan
    failed = {**record, "trial": 6, "status": "timeout"}
    assert keep_plan(tmp_path, {**failed, "plan": plan.model_dump(mode="json")}) == failed
    assert not plan_path(tmp_path, "op-3", "../x y", 6).exists()
    assert keep_plan(tmp_path, failed) is failed


def test_the_index_opens_a_viewer_in_the_browser(bench):
    with browser_context(viewport={"width": 1200, "height": 800}) as context:
        page = context.new_page()
        errors: list[str] = []
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.on("console", lambda m: m.type == "error" and errors.append(m.text))
        page.goto((bench / "index.html").resolve().as_uri())
        page.click("text=seed 1")
        page.wait_for_function("() => window.tampViewer && tampViewer.ready", timeout=60_000)
        assert page.url.endswith("viewers/op-3/opt-iis/seed-1.html")
        assert page.evaluate("tampViewer.data.problem") == "op-3-seed1"
        assert errors == []
