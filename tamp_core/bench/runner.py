"""Run (suite, method, trial) triples in worker processes and record one JSON line per run.

Each run is its own process (:func:`run_isolated`), so a run that overstays its timeout can be
killed without taking the benchmark down, and memory does not creep across runs. Both executors
(local threads here, Ray tasks in :mod:`tamp_core.bench.ray_executor`) call that same function,
so a record means the same whatever ran it. Only the driver writes ``runs.jsonl``: records are
appended and fsynced as they arrive, and ``--resume`` skips what is recorded already (the
records' schema, their checked reading and the append are :mod:`tamp_core.bench.records`).
"""

from __future__ import annotations

import multiprocessing as mp
import os
import signal
import socket
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ThreadPoolExecutor, wait
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from tamp_core.bench.plans import keep_plan
from tamp_core.bench.records import (  # read_records, record_key: where callers found them
    append_record,
    read_records,  # noqa: F401
    record_key,  # noqa: F401
)
from tamp_core.bench.suites import check_suite

GRACE_S = 30.0
"""How long past its timeout a run may take before its process is killed."""

EXIT_WAIT_S = 10.0
"""How long a run that has sent its record may take to exit before it is killed."""

ORPHAN_CHECK_S = 1.0
"""How often a run's process checks that the benchmark that started it is still alive."""

OnDone = Callable[[dict], None]

_LIVE: set = set()
"""Run processes of this benchmark, so that an interrupt can end them at once."""
_LIVE_LOCK = threading.Lock()
_STOPPING = threading.Event()
"""Set on an interrupt: no new run process may start."""


@dataclass(frozen=True)
class RunSpec:
    """One run: the trial is the problem's seed; past ``timeout_s + grace_s`` it is killed."""

    suite: str
    method: str
    trial: int
    timeout_s: float
    grace_s: float = GRACE_S

    @property
    def key(self) -> tuple[str, str, int]:
        return (self.suite, self.method, self.trial)


def run_one(spec: RunSpec) -> dict:
    """Generate the trial's problem (seed = trial) and solve it; the record of the run, with
    the family's lower bound on the makespan (None where it knows none), computed after the
    solve so that it costs the run's clock nothing.

    The solve is supervised as ``tamp solve``'s is (:func:`tamp_core.loop.solve_supervised`):
    a component that overruns the deadline is stopped 3 s past it, and the run's record is
    the plan the solve holds then (a timeout, or its incumbent), not a run killed with
    nothing (this process's own kill, ``grace_s`` past the timeout, is the last resort)."""
    from tamp_core.loop import solve_supervised
    from tamp_core.pipeline import load_pipeline
    from tamp_core.plugins import load_registry

    registry = load_registry()
    problem = trial_problem(spec.suite, spec.trial, registry)
    family_name = check_suite(spec.suite, registry).family
    family = registry.get("family", family_name, "tamp bench", "--suite")()
    pipeline, label = load_pipeline(spec.method)
    plan = solve_supervised(problem, pipeline, registry, label, timeout_s=spec.timeout_s)
    return {
        **base_record(spec),
        "problem": problem.name,
        "status": plan.status,
        "message": plan.message,
        **plan.stats.model_dump(),
        "makespan_lower_bound": family.makespan_bound(problem),
        # for the driver to save and take out (tamp_core.bench.plans.keep_plan): never written
        # to runs.jsonl
        **({"plan": plan.model_dump(mode="json")} if plan.status == "solved" else {}),
    }


def trial_problem(suite: str, trial: int, registry):
    """The problem of a trial: the suite's family, size and density, the trial as the seed
    (``tamp generate`` of the same), in the shape the suite names, else the family's first
    (``op-6``: boxes, ``op-circle-6``: cylinders)."""
    from tamp_core.roles import generate_problem

    suite_spec = check_suite(suite, registry)
    family = registry.get("family", suite_spec.family, "tamp bench", "--suite")()
    shape = suite_spec.shape or family.shapes[0]
    return generate_problem(family, suite_spec.size, trial, shape, suite_spec.density)


def base_record(spec: RunSpec) -> dict:
    """The fields every record has, whatever became of the run: its key, and the problem's
    seed said outright, so that even a crashed run's record names the problem to rerun."""
    return {"suite": spec.suite, "method": spec.method, "trial": spec.trial, "seed": spec.trial}


def _exit_with_parent(parent: int) -> None:
    """End this process once its parent is gone: a killed benchmark leaves no runs behind."""
    while os.getppid() == parent:
        time.sleep(ORPHAN_CHECK_S)
    os._exit(1)


def _worker(spec: RunSpec, conn, parent: int) -> None:
    threading.Thread(target=_exit_with_parent, args=(parent,), daemon=True).start()
    try:
        record = run_one(spec)
    except Exception as err:  # noqa: BLE001 - a crashed run is a record, not a crashed benchmark
        record = {**base_record(spec), "status": "error", "message": f"{type(err).__name__}: {err}"}
    conn.send(record)
    conn.close()


def run_isolated(spec: RunSpec) -> dict:
    """Run one spec in a fresh process; kill it ``grace_s`` past its timeout.

    The record always comes back: a killed run is a ``timeout`` record and a crashed process an
    ``error`` record, so every spec yields exactly one line. ``host`` tells, on a cluster,
    which machine's timings these are; ``wall_s`` (process start to record, setup included) is
    what the run cost the benchmark, for budgeting."""
    started = time.monotonic()
    ctx = mp.get_context("spawn")
    receiver, sender = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_worker, args=(spec, sender, os.getpid()), daemon=True)
    with _LIVE_LOCK:
        if _STOPPING.is_set():
            receiver.close()
            sender.close()
            return {**base_record(spec), "status": "error", "message": "benchmark interrupted"}
        proc.start()
        _LIVE.add(proc)
    sender.close()
    try:
        record = _receive(receiver, spec.timeout_s + spec.grace_s)
        if record is not None:
            proc.join(EXIT_WAIT_S)  # a run that has reported may finish exiting (finalizers)
    finally:
        if proc.is_alive():
            proc.kill()
        proc.join()
        receiver.close()
        with _LIVE_LOCK:
            _LIVE.discard(proc)
    if record is None:
        record = {**base_record(spec), "status": "timeout", "message": "killed past its timeout"}
        record["total_s"] = spec.timeout_s
    elif "status" not in record:
        record = {**base_record(spec), "status": "error", "message": f"exit code {proc.exitcode}"}
    wall_s = round(time.monotonic() - started, 3)
    return {**record, "timeout_s": spec.timeout_s, "wall_s": wall_s, "host": socket.gethostname()}


def _receive(receiver, wait_s: float) -> dict | None:
    """The run's record; ``{}`` when its process died without one; None when it overstayed."""
    if not receiver.poll(wait_s):
        return None
    try:
        return receiver.recv()
    except EOFError:
        return {}


def kill_running() -> None:
    """Kill every run process of this benchmark (on an interrupt: their records are lost)."""
    with _LIVE_LOCK:
        _STOPPING.set()
        procs = list(_LIVE)
    for proc in procs:
        if proc.is_alive():
            proc.kill()


def run_local(
    specs: Iterable[RunSpec], out: Path, jobs: int, on_done: OnDone = lambda _r: None
) -> None:
    """Run specs ``jobs`` at a time (a thread per slot, a process per run), appending records.

    Records are written by this thread only, in the order runs finish. On an interrupt the
    queued runs are dropped and the running ones killed: their records are not written, so
    ``--resume`` runs them again."""
    runs = out / "runs.jsonl"
    _STOPPING.clear()
    pool = ThreadPoolExecutor(max_workers=jobs, thread_name_prefix="tamp-bench")
    futures: set[Future] = {pool.submit(run_isolated, spec) for spec in specs}
    try:
        with _interrupt_flag() as interrupted:
            while futures:
                done, futures = wait(futures, timeout=0.5, return_when=FIRST_COMPLETED)
                for future in done:
                    record = keep_plan(out, future.result())
                    append_record(runs, record)
                    on_done(record)
                if interrupted.is_set():
                    raise KeyboardInterrupt
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)
        kill_running()
        raise
    pool.shutdown()


@contextmanager
def _interrupt_flag() -> Iterator[threading.Event]:
    """An event that Ctrl-C (SIGINT) sets, for the loop to act on between waits.

    Python's own handler raises KeyboardInterrupt wherever the main thread is, and where that
    is a finalizer (a pipe or a process being collected) the exception is printed and dropped:
    the benchmark then ran on to the end and exited 0. A flag cannot be dropped. Off the main
    thread, where no handler can be installed, Python's stays."""
    interrupted = threading.Event()
    if threading.current_thread() is not threading.main_thread():
        yield interrupted
        return
    previous = signal.signal(signal.SIGINT, lambda _signum, _frame: interrupted.set())
    try:
        yield interrupted
    finally:
        signal.signal(signal.SIGINT, previous)
