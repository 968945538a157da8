"""``--executor ray`` gives the records the local executor gives, against a real Ray instance.

The test starts a local Ray instance (the STACK.md recipe) and runs ``tamp bench`` as a separate
driver joining it with ``--address``, exactly as a user joins a cluster; the local records come
from the local executor in this process. Only measured times and the host may differ. Ray runs
its workers at niceness 15 (docs/benchmark.md), so on a machine busy with other work a run can
take many times its usual few seconds: the runs that must solve get 600 s, and the run that
must be killed cannot finish in its timeout on any machine (1 ms, less than starting Python).
"""

from __future__ import annotations

import subprocess

import pytest

from tamp_core.bench.runner import GRACE_S, RunSpec, read_records, run_local
from tests.installed import tamp_command

ray = pytest.importorskip("ray", reason="the Ray executor needs the extra: tamp-core[ray]")

TRIALS = 2
TIMEOUT_S = 600.0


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
    run_local([RunSpec("op-3", "smp2", t, TIMEOUT_S) for t in range(TRIALS)], local, jobs=2)

    out = tmp_path / "ray"
    argv = [tamp_command(), "bench", "--suite", "op-3", "--methods", "smp2"]
    argv += ["--trials", str(TRIALS), "--timeout", str(TIMEOUT_S), "--executor", "ray"]
    argv += ["--address", ray_address, "--out", str(out)]
    done = subprocess.run(argv, capture_output=True, text=True, timeout=2 * TIMEOUT_S)
    assert done.returncode == 0, done.stderr

    ours = read_records(out / "runs.jsonl")
    assert len(ours) == TRIALS and all(r["status"] == "solved" for r in ours)
    assert _by_trial(ours) == _by_trial(read_records(local / "runs.jsonl"))
    assert "| op-3 | smp2 | ours |" in (out / "table.md").read_text()


@pytest.mark.slow
def test_a_run_past_its_timeout_is_killed_into_a_timeout_record(tmp_path, ray_address):
    """Both executors kill an overstaying run and record it as a timeout: a timeout of 1 ms,
    less than any run's start-up, and no grace, which both executors honour (the default would
    have the test wait ``GRACE_S`` = 30 s)."""
    from tamp_core.bench.ray_executor import run_ray

    spec = RunSpec("op-3", "smp2", 0, timeout_s=0.001, grace_s=0.0)
    (tmp_path / "local").mkdir()
    (tmp_path / "ray").mkdir()
    run_local([spec], tmp_path / "local", jobs=1)
    run_ray([spec], tmp_path / "ray", jobs=1)  # joins the test's instance and leaves it up
    for executor in ("local", "ray"):
        (record,) = read_records(tmp_path / executor / "runs.jsonl")
        assert (record["status"], record["message"]) == ("timeout", "killed past its timeout")
        assert record["total_s"] == 0.001 and record["wall_s"] < GRACE_S
    assert ray.is_initialized()
