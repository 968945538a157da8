"""``tamp bench``: the benchmark's command line (documented in ``docs/benchmark.md``)."""

from __future__ import annotations

import argparse
import fcntl
import os
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from tamp_core.bench.suites import MAX_SEED, MAX_TRIALS, count_arg
from tamp_core.errors import InputError, escaped, escaped_lines
from tamp_core.files import output_dir, write_text


def add_bench_parser(sub) -> None:
    """Register ``tamp bench``; protocol flags default to ``None`` so that a profile fills in
    exactly the ones not given."""
    s = sub.add_parser("bench", help="run methods over suites; write runs.jsonl and table.md")
    s.add_argument(
        "--profile",
        help="paper (default: the contract's 50 trials, 1000 s), quick, quick-sapien (quick "
        "with real arm motions), scale (OPT-IIS on OP-10 ... OP-12), rearrange (issue 23's "
        "four cells), rearrange-scale (D=0.2..0.6 x N=5..50) or circle (OPT-IIS on "
        "op-circle-3 ... op-circle-9, issue 26): suites, methods, trials, timeout",
    )
    s.add_argument(
        "--suite",
        help="comma list: op-3..op-15, chess, tower, rearrange-DENSITY-SIZE such as "
        "rearrange-0.4-10 (any family); a shape other than the family's first after the "
        "family: op-circle-6, rearrange-box-0.4-10",
    )
    s.add_argument("--methods", help="comma list of pipeline names or files")
    s.add_argument(
        "--trials", type=count_arg, help="trials per suite and method, 1..10000 (seeds 0..N-1)"
    )
    s.add_argument(
        "--seeds",
        metavar="A..B",
        help=f"the seeds to run instead, both included, e.g. 10000..10049: at most "
        f"{MAX_TRIALS} of them, from 0 to {MAX_SEED}; not with --trials",
    )
    s.add_argument("--timeout", type=float, help="timeout of one run in seconds")
    s.add_argument(
        "--jobs", type=count_arg, help="runs at once, 1..256: local processes, or Ray's local CPUs"
    )
    s.add_argument("--executor", choices=["local", "ray"], default="local")
    s.add_argument("--address", help="Ray cluster to join (with --executor ray), e.g. host:6379")
    s.add_argument("--resume", action="store_true", help="skip runs already in runs.jsonl")
    s.add_argument("--out", type=Path, required=True)
    s.set_defaults(run=cmd_bench)


def cmd_bench(args: argparse.Namespace) -> int:
    """Resolve and check everything, run what is missing, then tabulate and plot all records."""
    from tamp_core.bench.progress import BenchProgress
    from tamp_core.bench.records import drop_torn_tail, load_records, read_records
    from tamp_core.bench.suites import resolve, seeds_text, validate
    from tamp_core.plugins import load_registry

    config = resolve(args)
    _check_execution(args)
    registry = load_registry()
    config = validate(config, registry)
    output_dir(args.out, "tamp bench", "--out")
    _check_outputs(args.out)
    with lock_folder(args.out):
        runs = _prepare_out(args.out, args.resume)
        loaded = load_records(runs, registry)
        if loaded.torn_at is not None:  # a killed writer's last line: its run is redone
            drop_torn_tail(runs, loaded.torn_at)
        recorded = loaded.records
        _check_same_timeout(runs, recorded, config.timeout_s)
        specs = _missing_specs(config, recorded)
        worst_h = len(specs) * (config.timeout_s + 30) / max(1, config.jobs) / 3600
        print(
            f"{len(specs)} runs to do ({config.profile} profile, {config.trials} trials: seeds "
            f"{seeds_text(config.seeds)}, {config.timeout_s:g} s timeout, {config.jobs} at "
            f"once): at most {worst_h:.1f} h",
            file=sys.stderr,
        )
        with BenchProgress(len(specs)) as progress:
            _execute(args, config.jobs, specs, progress.advance)
        _write_outputs(args.out, read_records(runs, registry), config.timeout_s)
    return 0


LOCK_NAME = ".tamp-bench.lock"


@contextmanager
def lock_folder(out: Path) -> Iterator[None]:
    """Hold ``out``'s lock for as long as a benchmark writes there; refuse a second one.

    The lock is the operating system's (``flock`` on ``out/.tamp-bench.lock``): it is released
    when its process ends however it ends, kill -9 included, so a stale lock file never blocks
    a resume. The file keeps the holder's pid, for the message."""
    path = out / LOCK_NAME
    try:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    except OSError as err:
        raise InputError("tamp bench", "--out", f"cannot lock {path}: {err.strerror}") from None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 32, 0).decode(errors="replace").strip() or "?"
            raise InputError(
                "tamp bench",
                "--out",
                f"another tamp bench (pid {holder}) is writing to {out}: wait for it to end, "
                "or choose another --out",
            ) from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        yield
    finally:
        os.close(fd)  # closing the last descriptor releases the lock


def _write_outputs(out: Path, records: list[dict], timeout_s: float) -> None:
    """``table.md`` (with the plots embedded), ``summary.csv``, the plots and ``index.html``
    (with the viewers of the plans), from all records."""
    from tamp_core.bench.index import write_index
    from tamp_core.bench.plots import plots_markdown, write_plots
    from tamp_core.bench.table import seeds_note, summary_csv, table_markdown

    table = table_markdown(records) + seeds_note(records)
    plots = write_plots(records, out, timeout_s)
    write_text(out / "table.md", table + plots_markdown(plots))
    write_text(out / "summary.csv", summary_csv(records))
    write_index(out, records, plots)
    print(escaped_lines(table), end="")
    for p in plots:
        print(f"wrote {escaped(str(p))}")
    print(f"wrote {escaped(str(out / 'index.html'))}")


def _check_outputs(out: Path) -> None:
    """Before any run: no output (``runs.jsonl``, ``table.md``, ``summary.csv``, the plots) is
    a symlink, which would be written through, or a folder."""
    from tamp_core.bench.plots import PHASES_PNG, SUCCESS_PNG, TIME_PNG  # matplotlib: lazily

    outputs = ("runs.jsonl", "table.md", "summary.csv", SUCCESS_PNG, TIME_PNG, PHASES_PNG)
    for name in (*outputs, "index.html"):
        path = out / name
        if path.is_symlink():
            raise InputError(
                "tamp bench", "--out", f"{path} is a symlink; outputs are never written through one"
            )
        if path.is_dir():
            raise InputError("tamp bench", "--out", f"{path} is a folder, not a file")


def _check_execution(args: argparse.Namespace) -> None:
    if args.address and args.executor != "ray":
        raise InputError("tamp bench", "--address", "only with --executor ray")
    if args.executor == "ray":
        from tamp_core.bench.ray_executor import import_ray

        import_ray()  # fail now, not after the checks, when the extra is missing


def _prepare_out(out: Path, resume: bool) -> Path:
    """``out/runs.jsonl``; refuse to mix a new benchmark into an old one without ``--resume``."""
    runs = out / "runs.jsonl"
    if runs.exists() and not resume:
        raise InputError(
            str(runs), "", "exists: pass --resume to add to it, or choose another --out"
        )
    return runs


def _check_same_timeout(runs: Path, records: list[dict], timeout_s: float) -> None:
    """Refuse to resume with another timeout: one table would mix two protocols (records from
    before ``timeout_s`` was recorded are not checked)."""
    before = sorted({r["timeout_s"] for r in records if "timeout_s" in r} - {timeout_s})
    if before:
        shown = ", ".join(f"{t:g}" for t in before)
        raise InputError(
            "tamp bench",
            "--timeout",
            f"{runs} holds runs with timeout {shown} s, not {timeout_s:g} s: "
            "resume with the same --timeout (or --profile), or choose another --out",
        )


def _missing_specs(config, records: list[dict]) -> list:
    """Every (suite, method, seed) of the config that has no record yet, in table order: a
    trial is keyed by its seed, so ``--resume`` with another seed range adds only the seeds
    not recorded, and the same seed is never run twice whichever flag named it."""
    from tamp_core.bench.records import record_key
    from tamp_core.bench.runner import RunSpec

    done = {record_key(r) for r in records}
    return [
        RunSpec(suite, method, trial, config.timeout_s)
        for suite in config.suites
        for method in config.methods
        for trial in config.seeds
        if (suite, method, trial) not in done
    ]


def _execute(args: argparse.Namespace, jobs: int, specs: list, on_done) -> None:
    if not specs:
        return
    if args.executor == "ray":
        from tamp_core.bench.ray_executor import run_ray

        run_ray(specs, args.out, jobs, args.address, on_done)
    else:
        from tamp_core.bench.runner import run_local

        run_local(specs, args.out, jobs, on_done)
