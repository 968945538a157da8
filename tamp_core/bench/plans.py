"""The plans of a benchmark's solved runs, kept beside its records:
``DIR/plans/SUITE/METHOD/seed-N.json``.

A run's plan travels back to the driver inside its record (key ``plan``, solved runs only);
:func:`keep_plan` takes it out before the record is written and saves it, so ``runs.jsonl``
stays as it was and every executor (local processes, Ray) keeps the plans the same way: on the
driver's disk, not where the run ran. ``index.html`` links viewers of them
(:mod:`tamp_core.bench.index`).
"""

from __future__ import annotations

import re
from pathlib import Path

from tamp_core.plan import Plan, save_plan

PLANS = "plans"


def keep_plan(out: Path, record: dict) -> dict:
    """``record`` without its plan, which is saved under ``out/plans/`` when the run solved."""
    plan = record.get("plan")
    if plan is None:
        return record
    rest = {k: v for k, v in record.items() if k != "plan"}
    if record.get("status") == "solved":
        path = plan_path(out, record["suite"], record["method"], record["trial"])
        path.parent.mkdir(parents=True, exist_ok=True)
        save_plan(Plan.model_validate(plan), path)
    return rest


def plan_path(out: Path, suite: str, method: str, trial: int) -> Path:
    return out / PLANS / slug(suite) / slug(method) / f"seed-{trial}.json"


def slug(name: str) -> str:
    """A folder name for a suite or method (a method may be a pipeline file's path)."""
    safe = re.sub(r"[^A-Za-z0-9._-]+", "_", name).strip("._") or "_"
    return safe[:100]
