"""``--executor ray``: each run is a Ray task, on one machine or across a cluster.

A task calls :func:`tamp_core.bench.runner.run_isolated`, the very function the local executor
calls, so a run still gets its own process on the node that runs it, and a run past its timeout
is killed there and comes back as a ``timeout`` record: the timeout is measured from the run's
own start, never from when the driver queued it. The driver alone writes ``runs.jsonl`` as
results arrive, so resume works the same as with local processes. Ray is an optional extra
(``pip install 'tamp-core[ray]'``); the core never imports it.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

from tamp_core.bench.plans import keep_plan
from tamp_core.bench.records import append_record
from tamp_core.bench.runner import OnDone, RunSpec, base_record, run_isolated
from tamp_core.errors import InputError

INSTALL_HINT = "pip install 'tamp-core[ray]'"


def import_ray():
    """Ray, or a one-line error that names the extra to install."""
    try:
        import ray
    except ImportError:
        raise InputError(
            "tamp bench",
            "--executor",
            f"ray is not installed; install the optional extra: {INSTALL_HINT}",
        ) from None
    return ray


def connect(ray, address: str | None, jobs: int) -> bool:
    """Join ``address``, or start a local instance of ``jobs`` CPUs; True if we started it.

    A Ray connection that already exists in this process (a test's, a notebook's) is used as
    it is and left running."""
    if ray.is_initialized():
        return False
    kwargs = {"include_dashboard": False, "log_to_driver": False}
    if address:
        ray.init(address=address, **kwargs)
    else:
        ray.init(num_cpus=jobs, **kwargs)
    return True


def run_ray(
    specs: Iterable[RunSpec],
    out: Path,
    jobs: int,
    address: str | None = None,
    on_done: OnDone = lambda _r: None,
) -> None:
    """Submit one task per spec (one CPU each) and append each record as its task finishes."""
    ray = import_ray()
    started = connect(ray, address, jobs)
    runs = out / "runs.jsonl"
    task = ray.remote(num_cpus=1, max_retries=0)(run_isolated)
    pending = {task.remote(spec): spec for spec in specs}
    try:
        while pending:
            done, _ = ray.wait(list(pending), num_returns=1)
            for ref in done:
                record = keep_plan(out, _result(ray, ref, pending.pop(ref)))
                append_record(runs, record)
                on_done(record)
    finally:
        for ref in pending:
            ray.cancel(ref, force=True)
        if started:
            ray.shutdown()


def _result(ray, ref, spec: RunSpec) -> dict:
    """The task's record; a task Ray lost (a dead node or worker) is an ``error`` record."""
    try:
        return ray.get(ref)
    except Exception as err:  # noqa: BLE001 - a lost task is a record, not a lost benchmark
        message = f"ray: {type(err).__name__}: {str(err).splitlines()[0] if str(err) else ''}"
        return {**base_record(spec), "status": "error", "message": message}
