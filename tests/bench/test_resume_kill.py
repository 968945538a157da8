"""A benchmark really killed mid-way resumes with no lost and no duplicated records.

The bench runs as its own process and is stopped with real signals: SIGINT while its first run
is under way (Ctrl-C: it kills its runs, writes nothing and exits 130), then SIGKILL after one
record (no cleanup at all: its orphaned run must end by itself). Every line on disk must
survive, and ``--resume`` must add exactly the missing (suite, method, trial) triples.
"""

from __future__ import annotations

import json
import signal
import subprocess
import time
from pathlib import Path

import pytest

from tamp_core.bench.runner import read_records
from tests.installed import tamp_command

TRIALS = 2
WAIT_S = 120.0


def _bench(out: Path, *extra: str) -> subprocess.Popen:
    argv = [tamp_command(), "bench", "--suite", "op-3", "--methods", "smp2"]
    argv += ["--trials", str(TRIALS), "--timeout", "60", "--jobs", "1", "--out", str(out), *extra]
    return subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _lines(out: Path) -> list[str]:
    path = out / "runs.jsonl"
    return path.read_text().splitlines() if path.exists() else []


def _wait_until(ready, proc: subprocess.Popen) -> None:
    deadline = time.monotonic() + WAIT_S
    while not ready():
        assert proc.poll() is None, f"bench ended early: {proc.communicate()}"
        assert time.monotonic() < deadline, "bench did not get there in time"
        time.sleep(0.1)


def _children(pid: int) -> set[int]:
    """Live (non-zombie) processes whose parent is ``pid``."""
    found = set()
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid and fields[0] != "Z":
            found.add(int(stat.parent.name))
    return found


def _alive(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def _running(pid: int) -> bool:
    """Whether a run process (a spawned child, not multiprocessing's resource tracker) exists."""
    for child in _children(pid):
        try:
            if b"spawn_main" in Path(f"/proc/{child}/cmdline").read_bytes():
                return True
        except OSError:
            continue
    return False


def _kill(out: Path, count: int, sig: signal.Signals, *extra: str) -> list[str]:
    """Start a bench, send ``sig`` once ``count`` lines are on disk and a run is under way;
    check that it leaves no run process behind; the lines on disk then."""
    proc = _bench(out, *extra)
    _wait_until(lambda: len(_lines(out)) >= count and _running(proc.pid), proc)
    runs = _children(proc.pid)
    proc.send_signal(sig)
    code = proc.wait(timeout=30)
    assert code == (130 if sig == signal.SIGINT else -signal.SIGKILL)
    deadline = time.monotonic() + 15
    while any(_alive(p) for p in runs):  # a killed bench leaves no run behind
        assert time.monotonic() < deadline, f"orphaned runs still alive: {runs}"
        time.sleep(0.2)
    return _lines(out)


@pytest.mark.slow
def test_bench_killed_twice_resumes_without_loss_or_duplicates(tmp_path):
    out = tmp_path / "bench"
    assert _kill(out, 0, signal.SIGINT) == []  # the interrupted run is not recorded
    lines = _kill(out, 1, signal.SIGKILL, "--resume")
    assert len(lines) == 1 and json.loads(lines[0])["trial"] == 0  # fsynced, whole

    # a writer killed mid-line: the truncated line is tolerated and its run is redone
    with (out / "runs.jsonl").open("a") as f:
        f.write('{"suite": "op-3", "method": "smp2", "trial": 1, "sta')
    proc = _bench(out, "--resume")
    _stdout, stderr = proc.communicate(timeout=WAIT_S)
    assert proc.returncode == 0, stderr
    assert "elapsed" not in stderr  # no progress bar without a terminal
    assert _lines(out)[0] == lines[0]  # nothing written before is lost or rewritten
    keys = [(r["suite"], r["method"], r["trial"]) for r in read_records(out / "runs.jsonl")]
    assert sorted(keys) == [("op-3", "smp2", t) for t in range(TRIALS)]
