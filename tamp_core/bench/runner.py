"""Run (suite, method, trial) triples in worker processes and record one JSON line per run.

Each run is its own process, so a run that overstays its timeout can be killed without taking
the benchmark down, and memory does not creep across runs. Records are appended to
``runs.jsonl`` and flushed to disk as they finish; ``resume`` skips what is recorded already.
"""

from __future__ import annotations

import json
import multiprocessing as mp
import os
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

GRACE_S = 30.0
"""How long past its timeout a run may take before its process is killed."""


@dataclass(frozen=True)
class RunSpec:
    suite: str
    method: str
    trial: int
    timeout_s: float

    @property
    def key(self) -> tuple[str, str, int]:
        return (self.suite, self.method, self.trial)


def parse_suite(suite: str) -> tuple[str, int | None]:
    """``op-5`` → (``op``, 5); ``chess`` → (``chess``, None)."""
    family, _, size = suite.partition("-")
    return family, int(size) if size.isdigit() else None


def run_one(spec: RunSpec) -> dict:
    """Generate the trial's problem (seed = trial) and solve it; the record of the run."""
    from tamp_core.loop import solve
    from tamp_core.pipeline import load_pipeline
    from tamp_core.plugins import load_registry

    family_name, size = parse_suite(spec.suite)
    registry = load_registry()
    problem = registry.get("family", family_name, "tamp bench", "--suite")().generate(
        size, spec.trial
    )
    pipeline, label = load_pipeline(spec.method)
    plan = solve(problem, pipeline, registry, label, timeout_s=spec.timeout_s)
    return {
        "suite": spec.suite,
        "method": spec.method,
        "trial": spec.trial,
        "problem": problem.name,
        "status": plan.status,
        "message": plan.message,
        **plan.stats.model_dump(),
    }


def _worker(spec: RunSpec, queue) -> None:
    try:
        queue.put(run_one(spec))
    except Exception as err:  # noqa: BLE001 - a crashed run is a record, not a crashed benchmark
        queue.put({**_base(spec), "status": "error", "message": f"{type(err).__name__}: {err}"})


def _base(spec: RunSpec) -> dict:
    return {"suite": spec.suite, "method": spec.method, "trial": spec.trial}


def read_records(path: Path) -> list[dict]:
    """Records of ``runs.jsonl``; a truncated last line (a killed writer) is ignored."""
    if not path.exists():
        return []
    records = []
    for line in path.read_text().splitlines():
        try:
            records.append(json.loads(line))
        except json.JSONDecodeError:
            continue
    return records


def append_record(path: Path, record: dict) -> None:
    """Append one record as a line, flushed and synced to disk.

    A writer killed mid-line leaves a truncated last line; the record then starts on a new
    line, so the truncated one stays the only record lost."""
    lead = ""
    if path.exists() and path.stat().st_size:
        with path.open("rb") as f:
            f.seek(-1, 2)
            lead = "" if f.read(1) == b"\n" else "\n"
    with path.open("a") as f:
        f.write(lead + json.dumps(record) + "\n")
        f.flush()
        os.fsync(f.fileno())


def run_local(
    specs: Iterable[RunSpec],
    out: Path,
    jobs: int,
    on_done: Callable[[dict], None] = lambda _r: None,
) -> None:
    """Run specs ``jobs`` at a time, one process each, appending records as they finish."""
    ctx = mp.get_context("spawn")
    queue = ctx.Queue()
    pending = list(specs)
    running: dict[int, tuple[RunSpec, object, float]] = {}
    runs = out / "runs.jsonl"
    while pending or running:
        while pending and len(running) < jobs:
            spec = pending.pop(0)
            proc = ctx.Process(target=_worker, args=(spec, queue), daemon=True)
            proc.start()
            running[proc.pid] = (spec, proc, time.monotonic())
        try:
            record = queue.get(timeout=0.5)
        except Exception:  # noqa: BLE001 - queue.Empty: nobody finished in this slice
            record = None
        if record is not None:
            append_record(runs, record)
            on_done(record)
            for pid, (spec, proc, _) in list(running.items()):
                if spec.key == (record["suite"], record["method"], record["trial"]):
                    proc.join()
                    del running[pid]
        for pid, (spec, proc, started) in list(running.items()):
            if time.monotonic() - started > spec.timeout_s + GRACE_S:
                proc.kill()
                proc.join()
                del running[pid]
                record = {**_base(spec), "status": "timeout", "message": "killed past its timeout"}
                record["total_s"] = spec.timeout_s
                append_record(runs, record)
                on_done(record)
            elif not proc.is_alive() and proc.exitcode not in (0, None) and queue.empty():
                del running[pid]
                record = {**_base(spec), "status": "error", "message": f"exit code {proc.exitcode}"}
                append_record(runs, record)
                on_done(record)
