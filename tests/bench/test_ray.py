"""``--executor ray`` gives the records the local executor gives, against a real Ray instance.

The test starts a local Ray instance (the STACK.md recipe) and runs ``tamp bench`` as a separate
driver joining it with ``--address``, exactly as a user joins a cluster; the local records come
from the local executor in this process. Only measured times and the host may differ. Ray runs
its workers at niceness 15 (docs/benchmark.md), so on a machine busy with other work these runs
can overstay their timeout: run it on an otherwise idle machine, as CI does.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from tamp_core.bench.runner import RunSpec, read_records, run_local

ray = pytest.importorskip("ray", reason="the Ray executor needs the extra: tamp-core[ray]")

TAMP = str(Path(sys.executable).with_name("tamp"))
TRIALS = 2


@pytest.fixture(scope="module")
def ray_address():
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        yield ray.get_runtime_context().gcs_address
    finally:
        ray.shutdown()


def _comparable(record: dict) -> dict:
    """A record without what depends on the machine and its load."""
    return {
        k: v
        for k, v in record.items()
        if k != "host" and not (k.endswith("_s") and k != "timeout_s")
    }


def _by_trial(records: list[dict]) -> list[dict]:
    return [_comparable(r) for r in sorted(records, key=lambda r: r["trial"])]


@pytest.mark.slow
def test_ray_executor_gives_the_local_records(tmp_path, ray_address):
    local = tmp_path / "local"
    local.mkdir()
    run_local([RunSpec("op-3", "smp2", t, 60.0) for t in range(TRIALS)], local, jobs=2)

    out = tmp_path / "ray"
    argv = [TAMP, "bench", "--suite", "op-3", "--methods", "smp2", "--trials", str(TRIALS)]
    argv += ["--timeout", "60", "--executor", "ray", "--address", ray_address, "--out", str(out)]
    done = subprocess.run(argv, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr

    ours = read_records(out / "runs.jsonl")
    assert len(ours) == TRIALS and all(r["status"] == "solved" for r in ours)
    assert _by_trial(ours) == _by_trial(read_records(local / "runs.jsonl"))
    assert "| op-3 | smp2 | ours |" in (out / "table.md").read_text()


@pytest.mark.slow
def test_a_run_past_its_timeout_is_killed_into_a_timeout_record(tmp_path, ray_address):
    """Both executors kill an overstaying run and record it as a timeout (no grace here, and a
    timeout shorter than a run's start-up, so that the test need not wait 30 s)."""
    from tamp_core.bench.ray_executor import run_ray

    spec = RunSpec("op-3", "smp2", 0, timeout_s=0.2, grace_s=0.0)
    (tmp_path / "local").mkdir()
    (tmp_path / "ray").mkdir()
    run_local([spec], tmp_path / "local", jobs=1)
    run_ray([spec], tmp_path / "ray", jobs=1)  # joins the test's instance and leaves it up
    for executor in ("local", "ray"):
        (record,) = read_records(tmp_path / executor / "runs.jsonl")
        assert (record["status"], record["message"]) == ("timeout", "killed past its timeout")
        assert record["total_s"] == 0.2 and record["wall_s"] < 30
    assert ray.is_initialized()
