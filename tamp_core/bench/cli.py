"""``tamp bench``: the benchmark's command line."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from tamp_core.errors import InputError


def add_bench_parser(sub) -> None:
    s = sub.add_parser("bench", help="run methods over suites; write runs.jsonl and table.md")
    s.add_argument("--suite", default="op-3,op-4,op-5", help="comma list: op-3..op-12")
    s.add_argument("--methods", default="smp1,smp2", help="comma list of pipeline names or files")
    s.add_argument("--trials", type=int, default=10)
    s.add_argument("--timeout", type=float, default=300.0)
    s.add_argument("--jobs", type=int, default=1)
    s.add_argument("--executor", choices=["local"], default="local")
    s.add_argument("--resume", action="store_true", help="skip runs already in runs.jsonl")
    s.add_argument("--out", type=Path, required=True)
    s.set_defaults(run=cmd_bench)


def cmd_bench(args: argparse.Namespace) -> int:
    from tamp_core.bench.runner import RunSpec, parse_suite, read_records, run_local
    from tamp_core.bench.table import summary_csv, table_markdown
    from tamp_core.pipeline import load_pipeline
    from tamp_core.plugins import load_registry

    if args.trials < 1 or args.jobs < 1 or args.timeout <= 0:
        raise InputError("tamp bench", "--trials/--jobs/--timeout", "expected positive numbers")
    suites = [s.strip() for s in args.suite.split(",") if s.strip()]
    methods = [m.strip() for m in args.methods.split(",") if m.strip()]
    registry = load_registry()
    for suite in suites:
        family, size = parse_suite(suite)
        fam = registry.get("family", family, "tamp bench", "--suite")
        if fam.sizes is not None and size not in fam.sizes:
            raise InputError(
                "tamp bench",
                "--suite",
                f"{suite!r}: {family} takes sizes {fam.sizes.start}..{fam.sizes.stop - 1}",
            )
    for method in methods:
        load_pipeline(method)
    args.out.mkdir(parents=True, exist_ok=True)
    runs = args.out / "runs.jsonl"
    if runs.exists() and not args.resume:
        raise InputError(
            str(runs), "", "exists: pass --resume to add to it, or choose another --out"
        )
    done = {(r["suite"], r["method"], r["trial"]) for r in read_records(runs)}
    specs = [
        RunSpec(suite, method, trial, args.timeout)
        for suite in suites
        for method in methods
        for trial in range(args.trials)
        if (suite, method, trial) not in done
    ]
    started, count = time.monotonic(), [0]

    def report(record: dict) -> None:
        count[0] += 1
        elapsed = time.monotonic() - started
        eta = elapsed / count[0] * (len(specs) - count[0])
        print(
            f"[{count[0]}/{len(specs)} eta {eta:5.0f}s] {record['suite']} {record['method']} "
            f"trial {record['trial']}: {record['status']} {record.get('total_s', 0):.2f}s",
            file=sys.stderr,
            flush=True,
        )

    run_local(specs, args.out, args.jobs, report)
    records = read_records(runs)
    (args.out / "table.md").write_text(table_markdown(records))
    (args.out / "summary.csv").write_text(summary_csv(records))
    print(table_markdown(records))
    return 0
