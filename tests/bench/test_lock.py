"""One benchmark per output folder: a second ``tamp bench`` on the same ``--out`` is refused.

Issue 11 (I): two ``--resume`` runs on one folder at once used to duplicate records. The lock is
the operating system's (``flock``), so it dies with its holder: after a kill -9 the folder can
be resumed at once, without removing anything by hand.
"""

from __future__ import annotations

import fcntl
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from tamp_core.bench.cli import LOCK_NAME, lock_folder
from tamp_core.errors import InputError
from tests.installed import tamp_command


def test_a_held_lock_refuses_a_second_holder(tmp_path: Path) -> None:
    """Inside one process (a second descriptor is a second holder for flock): the second lock
    is refused naming --out and the holder's pid; once the first is released it is free."""
    with lock_folder(tmp_path):
        with pytest.raises(InputError) as refused, lock_folder(tmp_path):
            pass
        assert refused.value.field == "--out"
        assert f"pid {os.getpid()}" in refused.value.message
    with lock_folder(tmp_path):
        pass


def _hold_lock(folder: Path) -> subprocess.Popen:
    """A process that takes the folder's lock as ``tamp bench`` does, then sleeps."""
    code = (
        "import sys, time\n"
        "from pathlib import Path\n"
        "from tamp_core.bench.cli import lock_folder\n"
        "with lock_folder(Path(sys.argv[1])):\n"
        "    print('locked', flush=True)\n"
        "    time.sleep(600)\n"
    )
    proc = subprocess.Popen(
        [sys.executable, "-c", code, str(folder)], stdout=subprocess.PIPE, text=True
    )
    assert proc.stdout is not None and proc.stdout.readline().strip() == "locked"
    return proc


def _bench(out: Path) -> subprocess.CompletedProcess:
    argv = [tamp_command(), "bench", "--suite", "op-3", "--methods", "smp2", "--trials", "1"]
    argv += ["--timeout", "30", "--jobs", "1", "--resume", "--out", str(out)]
    return subprocess.run(argv, capture_output=True, text=True, timeout=180, check=False)


@pytest.mark.slow
def test_second_bench_on_a_folder_is_refused_and_kill_9_frees_it(tmp_path: Path) -> None:
    """While another process holds the folder, ``tamp bench --resume`` there exits 2 at once with
    one line naming the holder and writes nothing; once that process is killed with SIGKILL
    (the lock file stays behind), the same command runs and records its run. "At once": it
    neither waits for the lock (the holder, which sleeps for 10 minutes, still holds it when
    the refusal comes) nor runs anything first (no record, and the one run takes seconds)."""
    out = tmp_path / "bench"
    out.mkdir()
    holder = _hold_lock(out)
    try:
        refused = _bench(out)
        assert holder.poll() is None  # still holding the lock: the refusal did not wait for it
        assert refused.returncode == 2, refused.stderr
        assert "Traceback" not in refused.stderr
        (line,) = refused.stderr.strip().splitlines()
        assert f"another tamp bench (pid {holder.pid})" in line
        assert not (out / "runs.jsonl").exists()
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait(timeout=30)
    assert (out / LOCK_NAME).exists()  # a stale file, but no stale lock
    done = _bench(out)
    assert done.returncode == 0, done.stderr
    assert len((out / "runs.jsonl").read_text().splitlines()) == 1


def test_the_lock_is_an_flock_on_the_lock_file(tmp_path: Path) -> None:
    """What other tools can rely on: while a bench holds the folder, ``flock`` on
    ``.tamp-bench.lock`` fails without blocking."""
    with lock_folder(tmp_path):
        fd = os.open(tmp_path / LOCK_NAME, os.O_RDWR)
        try:
            with pytest.raises(BlockingIOError):
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        finally:
            os.close(fd)
