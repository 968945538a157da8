"""SIGINT during a z3 check, with real signals to a real ``tamp solve`` (issue 11, J).

z3 installs a SIGINT handler of its own during a check unless its ``ctrl_c`` parameter is off,
even when the process ignores SIGINT (``nohup``, background jobs): an ignored signal then ended
the solve as ``timeout`` seconds into a 120 s limit. The problem here keeps z3 busy in one
check for over a minute: ten objects that each need a pick and a place, searched at horizon 19
only (20 actions are needed), a pigeonhole proof z3 cannot finish in time.

No test waits a fixed time for z3 to be in its check, nor says "at once" by the wall clock.
The command is ``tamp_core.cli.main``, run as the ``tamp`` script runs it, with the planner's
z3 check wrapped to say so on stderr as it starts (``LAUNCH``); a signal is sent once the
processes have spent ``IN_CHECK_CPU_S`` of CPU since (z3 is all that runs then), and "at once"
is the CPU the processes spent after the signal (from ``/proc`` before it, their ``rusage``
after). Signals go to the process group, as a terminal's Ctrl-C does, so they reach the
solve's child process (``tamp_core.supervise``), where z3 runs, and not the command only.
"""

from __future__ import annotations

import contextlib
import math
import os
import queue
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
import yaml

from tests.conftest import op_problem

OBJECTS = 10
IN_CHECK_CPU_S = 0.5
"""CPU time spent after the check said it started: z3 is then searching, not setting up."""
AFTER_SIGNAL_CPU_S = 5.0
"""CPU time a stopped solve may spend after the signal; the check alone would spend over a
minute of it."""
GUARD_S = 300.0
"""Wall-clock limit of each wait, against a hang only: what is waited for takes seconds."""
STARTS = "tamp-test: z3 check starts"

_WRAP_CHECK = f"""
import sys
import tamp_planner_smt.planner as planner

_interruptible = planner._interruptible


def _announced(z3_solver, check):
    def checking():
        print({STARTS!r}, file=sys.stderr, flush=True)
        return check()

    return _interruptible(z3_solver, checking)


planner._interruptible = _announced
"""

LAUNCH = _WRAP_CHECK + "from tamp_core.cli import main\nsys.exit(main(sys.argv[1:]))\n"
"""``tamp ARGV``, with the z3 check announced."""

LIBRARY = (
    _WRAP_CHECK
    + """
import threading
import time

from tamp_core.loop import solve
from tamp_core.model import load_problem

try:
    solve(load_problem(sys.argv[1]), sys.argv[2], timeout_s=float(sys.argv[3]))
except KeyboardInterrupt:
    # the check has ended when its thread has (Thread.join in Python 3.11 may return early
    # after a KeyboardInterrupt): the test limits the CPU time spent until then
    while any(t.name == "z3-check" for t in threading.enumerate()):
        time.sleep(0.05)
    print("interrupted", file=sys.stderr, flush=True)
    sys.exit(130)
sys.exit(1)
"""
)
"""``tamp_core.solve`` in the process (no supervising parent): only the planner can end the
check, and a KeyboardInterrupt out of ``solve`` must leave no check running."""


@pytest.fixture(scope="module")
def hard(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """The problem and a pipeline that searches only the horizon one short of a plan."""
    folder = tmp_path_factory.mktemp("signals")
    doc = op_problem(3, 0).model_dump(mode="json", exclude_none=True)
    doc["table"] = {"center": [0.0, 0.0], "size": [2.0, 2.0]}
    box = {"type": "box", "size": [0.03, 0.03, 0.05]}
    doc["objects"], doc["goals"] = [], []
    for i in range(OBJECTS):
        x, y = -0.9 + 0.15 * i, -0.5
        doc["objects"].append({"name": f"b{i}", "shape": box, "start": [x, y, 0.0]})
        doc["goals"].append({"object": f"b{i}", "pose": [x, y + 0.3, 0.0]})
    problem = folder / "problem.yaml"
    problem.write_text(yaml.safe_dump(doc))
    h = 2 * OBJECTS - 1
    pipeline = folder / "pipeline.yaml"
    pipeline.write_text(
        # landmarks off: with them the planner knows at once that the horizon is too short
        f"task_planner: {{name: smt, options: {{min_horizon: {h}, max_horizon: {h}, "
        "landmarks: false}}\n"
        "grounder: {name: sampling}\nmotion: {name: planar}\n"
    )
    return problem, pipeline


_TICKS = os.sysconf("SC_CLK_TCK")


def _cpu_s(pid: int) -> float:
    """CPU time (user and system) of ``pid`` and its descendants so far, from ``/proc``."""
    total = 0.0
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        total += (int(fields[11]) + int(fields[12])) / _TICKS  # utime, stime
        children = Path(f"/proc/{pid}/task/{pid}/children").read_text().split()
    except (FileNotFoundError, ProcessLookupError):
        return total
    return total + sum(_cpu_s(int(child)) for child in children)


class Run:
    """A solve in a process group of its own, its stderr read line by line as it comes."""

    def __init__(self, script: str, argv: list[object], ignore_sigint: bool = False) -> None:
        def ignore() -> None:  # what nohup and a non-interactive shell's `&` do
            signal.signal(signal.SIGINT, signal.SIG_IGN)

        self.proc = subprocess.Popen(
            [sys.executable, "-c", script, *map(str, argv)],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            start_new_session=True,
            preexec_fn=ignore if ignore_sigint else None,
        )
        self.lines: queue.Queue[str | None] = queue.Queue()
        self.err: list[str] = []
        self.out: list[str] = []
        self.cpu_s: float | None = None  # the CPU time it and its children spent, once ended
        self._readers = [
            threading.Thread(target=self._read, args=(self.proc.stderr, self.err), daemon=True),
            threading.Thread(target=self._read, args=(self.proc.stdout, self.out), daemon=True),
        ]
        for reader in self._readers:
            reader.start()

    def _read(self, stream, into: list[str]) -> None:
        for line in stream:
            into.append(line.rstrip("\n"))
            if stream is self.proc.stderr:
                self.lines.put(line.rstrip("\n"))
        if stream is self.proc.stderr:
            self.lines.put(None)  # the end: no more lines will come

    def in_check(self) -> None:
        """Return once z3's check has started and run for ``IN_CHECK_CPU_S`` of CPU."""
        guard = time.monotonic() + GUARD_S
        while True:
            try:
                line = self.lines.get(timeout=max(0.0, guard - time.monotonic()))
            except queue.Empty:
                self.stop()
                pytest.fail(f"no z3 check began; stderr: {self.err}")
            if line is None:
                pytest.fail(
                    f"ended before a z3 check began; stdout: {self.out}; stderr: {self.err}"
                )
            if line == STARTS:
                break
        began = _cpu_s(self.proc.pid)
        while _cpu_s(self.proc.pid) < began + IN_CHECK_CPU_S:
            assert self.running(), f"ended during the check; stderr: {self.err}"
            assert time.monotonic() < guard, "z3's check spends no CPU"
            time.sleep(0.05)

    def signal_group(self, signum: int) -> None:
        os.killpg(self.proc.pid, signum)

    def running(self) -> bool:
        """Whether the process still runs; once it has ended, its exit code is in
        ``proc.returncode`` and the CPU time it and its children spent (their ``rusage``) in
        ``cpu_s``. (``Popen.poll`` would collect it without the ``rusage``.)"""
        if self.cpu_s is None:
            pid, status, usage = os.wait4(self.proc.pid, os.WNOHANG)
            if pid:
                self.proc.returncode = os.waitstatus_to_exitcode(status)
                self.cpu_s = usage.ru_utime + usage.ru_stime
        return self.cpu_s is None

    def wait(self, cpu_limit_s: float = math.inf) -> float:
        """Wait for the process to end; return the CPU time it and its children spent. Fails
        as soon as they have spent more than ``cpu_limit_s``."""
        guard = time.monotonic() + GUARD_S
        while self.running():
            spent = _cpu_s(self.proc.pid)
            if spent > cpu_limit_s or time.monotonic() > guard:
                self.stop()
                pytest.fail(f"still running, {spent:.1f} s of CPU in all; stderr: {self.err}")
            time.sleep(0.05)
        for reader in self._readers:
            reader.join(GUARD_S)
        assert self.cpu_s is not None
        return self.cpu_s

    def stop(self) -> None:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(self.proc.pid, signal.SIGKILL)


def _tamp_solve(hard: tuple[Path, Path], out: Path, timeout_s: float, **kwargs) -> Run:
    problem, pipeline = hard
    argv = ["solve", problem, "--pipeline", pipeline, "--timeout", timeout_s, "--out", out]
    return Run(LAUNCH, argv, **kwargs)


@pytest.mark.slow
def test_an_ignored_sigint_does_not_reach_z3(hard: tuple[Path, Path], tmp_path: Path) -> None:
    """SIGINT ignored, a SIGINT to the group every half second from the start (start-up,
    grounding, then the long check): four of them, and 2 s of CPU, into the check, the check
    still runs, the only one begun, and no plan is written. Had z3 caught a SIGINT, its check
    would have ended as if its time were up, and the solve with it (status ``timeout``)."""
    run = _tamp_solve(hard, tmp_path, 3600.0, ignore_sigint=True)
    sent = [0]
    ended = threading.Event()

    def interrupt() -> None:
        while not ended.wait(0.5):
            try:
                run.signal_group(signal.SIGINT)
            except ProcessLookupError:
                return
            sent[0] += 1

    sender = threading.Thread(target=interrupt, daemon=True)
    sender.start()
    try:
        run.in_check()
        during, began = sent[0], _cpu_s(run.proc.pid)
        guard = time.monotonic() + GUARD_S
        while sent[0] < during + 4 or _cpu_s(run.proc.pid) < began + 2.0:
            assert run.running(), f"the check ended under SIGINT; stderr: {run.err}"
            assert time.monotonic() < guard, "z3's check spends no CPU"
            time.sleep(0.05)
        assert run.running() and run.err == [STARTS]  # one check, no traceback
    finally:
        ended.set()
        sender.join()
        run.stop()
    run.wait()
    assert run.proc.returncode == -signal.SIGKILL  # ours: it never ended by itself
    assert not (tmp_path / "plan.json").exists()


@pytest.mark.slow
def test_a_real_ctrl_c_still_ends_the_check_at_once(
    hard: tuple[Path, Path], tmp_path: Path
) -> None:
    """SIGINT handled (the default): one SIGINT to the group while z3 is in its check
    interrupts the solve at once, long before its timeout, as Ctrl-C does: exit 130, "tamp:
    interrupted", no traceback, no plan file, and little CPU spent after the signal."""
    run = _tamp_solve(hard, tmp_path, 3600.0)
    run.in_check()
    before = _cpu_s(run.proc.pid)
    run.signal_group(signal.SIGINT)
    after = run.wait(before + AFTER_SIGNAL_CPU_S) - before
    assert run.proc.returncode == 130, run.err
    assert run.err == [STARTS, "tamp: interrupted"]
    assert not (tmp_path / "plan.json").exists()
    assert after < AFTER_SIGNAL_CPU_S, f"{after:.1f} s of CPU after the signal"


@pytest.mark.slow
def test_a_ctrl_c_interrupts_z3_in_a_library_solve(hard: tuple[Path, Path]) -> None:
    """``tamp_core.solve`` in the caller's process has no supervisor to kill it: the planner
    itself must interrupt z3's check (``Z3_interrupt`` from the waiting thread), so a Ctrl-C
    ends the check at once and comes out of ``solve`` as ``KeyboardInterrupt``."""
    problem, pipeline = hard
    run = Run(LIBRARY, [problem, pipeline, 3600.0])
    run.in_check()
    before = _cpu_s(run.proc.pid)
    run.signal_group(signal.SIGINT)
    after = run.wait(before + AFTER_SIGNAL_CPU_S) - before
    assert run.proc.returncode == 130, run.err
    assert run.err == [STARTS, "interrupted"]
    assert after < AFTER_SIGNAL_CPU_S, f"{after:.1f} s of CPU after the signal"


@pytest.mark.slow
def test_sigterm_ends_the_solve_at_once(hard: tuple[Path, Path], tmp_path: Path) -> None:
    """SIGTERM (what ``kill`` and a batch system send) to the command, during z3's check, ends
    it with the signal's default action, and no plan is written; its child dies with it
    (``tests/test_supervise.py::test_the_child_dies_with_its_parent``)."""
    run = _tamp_solve(hard, tmp_path, 3600.0)
    run.in_check()
    run.proc.send_signal(signal.SIGTERM)
    run.wait()
    run.stop()  # the child, had it outlived its parent
    assert run.proc.returncode == -signal.SIGTERM
    assert run.err == [STARTS]
    assert not (tmp_path / "plan.json").exists()
