"""What a benchmark runs: suites, methods and the two protocols (``--profile quick|paper``).

A suite names a problem family and, for families that have one, a size: ``op-5`` is family
``op`` at size 5, ``chess`` is family ``chess`` (no size). The parsing is generic so that a
family added by a plugin is a suite without touching this module; the registry decides what
exists. Every bad value is an :class:`InputError` that names the flag, so a typo in an hour-long
benchmark fails in the first second, not when its turn comes.
"""

from __future__ import annotations

import argparse
import os
from dataclasses import dataclass

from tamp_core.errors import InputError

SOURCE = "tamp bench"

PAPER_SUITES = ("op-3", "op-4", "op-5", "op-6", "op-7", "op-8", "op-9", "chess", "tower")
PAPER_METHODS = ("smp1", "smp2", "opt", "opt-iis")
SCALE_SUITES = ("op-10", "op-11", "op-12")
"""Past Table I: the clutter of 10-12 objects that real scenes have (OP-13 … OP-15 exist too)."""


@dataclass(frozen=True)
class Profile:
    """A benchmark protocol: what to run, how often and for how long."""

    suites: tuple[str, ...]
    methods: tuple[str, ...]
    trials: int
    timeout_s: float
    jobs: int
    """Runs at once, at most the machine's CPU count (an explicit ``--jobs`` is not capped)."""
    about: str


PROFILES: dict[str, Profile] = {
    "paper": Profile(
        PAPER_SUITES,
        PAPER_METHODS,
        50,
        1000.0,
        1,
        "the paper's protocol (Table I): 50 trials, 1000 s timeout, one run at a time",
    ),
    "quick": Profile(
        PAPER_SUITES,
        PAPER_METHODS,
        3,
        60.0,
        2,
        "every Table I cell, 3 trials, 60 s timeout, 2 runs at once: ~40 min on 2 cores",
    ),
    "quick-sapien": Profile(
        PAPER_SUITES,
        tuple(f"{m}-sapien" for m in PAPER_METHODS),
        3,
        60.0,
        1,
        "every Table I cell with real arm motions (sapien-ompl), 3 trials, 60 s timeout, "
        "one run at a time: ~75 min at worst on 2 cores",
    ),
    "scale": Profile(
        SCALE_SUITES,
        ("opt-iis",),
        10,
        1000.0,
        1,
        "past the paper's sizes: OPT-IIS on OP-10 … OP-12, 10 trials, 1000 s, one at a time",
    ),
}
"""Why quick is 3 × 60 s, 2 at once: about 16 of the 36 cells are expected to time out in every
trial (the sampling methods from OP-6 on and on Chess and Tower, OPT from OP-8 on), so the
timeout, not the solving, sets the budget: 16 × 3 × (60 + 4) s ≈ 51 min of a worst case of
≈ 73 min of runs, ≈ 37 min on 2 cores. docs/benchmark.md has the whole estimate. quick-sapien
is the same protocol with the -sapien pipelines, one run at a time so that the motion share and
the cost of a failure, which it exists to measure, are not shared with a neighbour."""
DEFAULT_PROFILE = "paper"
"""Without ``--profile``: the defaults DESIGN.md's command line promises (50 trials, 1000 s);
the run count and a worst-case duration are printed before anything starts."""


@dataclass(frozen=True)
class BenchConfig:
    """The resolved benchmark: profile values with the explicit flags laid over them."""

    profile: str
    suites: tuple[str, ...]
    methods: tuple[str, ...]
    trials: int
    timeout_s: float
    jobs: int


def parse_suite(suite: str) -> tuple[str, int | None]:
    """``op-5`` → (``op``, 5); ``chess`` → (``chess``, None); ``my-fam`` → (``my-fam``, None).

    Only a trailing ``-<digits>`` is a size, so family names may contain hyphens."""
    family, sep, size = suite.rpartition("-")
    if sep and family and size.isdigit():
        return family, int(size)
    return suite, None


def split_list(value: str, flag: str) -> tuple[str, ...]:
    """A comma list without blanks or repeats (a repeat would run the same cell twice)."""
    items = tuple(dict.fromkeys(v.strip() for v in value.split(",") if v.strip()))
    if not items:
        raise InputError(SOURCE, flag, "expected a comma-separated list, got nothing")
    return items


def check_suite(suite: str, registry) -> None:
    """Raise a ``--suite`` error unless the registry has the family and it takes that size."""
    family_name, size = parse_suite(suite)
    family = registry.get("family", family_name, SOURCE, "--suite")
    sizes = family.sizes
    if sizes is None and size is not None:
        raise InputError(SOURCE, "--suite", f"{suite!r}: family {family_name!r} has no size")
    if sizes is not None and size is None:
        raise InputError(
            SOURCE,
            "--suite",
            f"{suite!r}: family {family_name!r} needs a size, e.g. {family_name}-{sizes.start}",
        )
    if sizes is not None and size not in sizes:
        raise InputError(
            SOURCE,
            "--suite",
            f"{suite!r}: family {family_name!r} takes sizes {sizes.start}..{sizes.stop - 1}",
        )


def check_method(method: str) -> None:
    """Raise a ``--methods`` error unless the method is a built-in pipeline or a valid file."""
    from tamp_core.pipeline import load_pipeline

    try:
        load_pipeline(method)
    except InputError as err:
        raise InputError(SOURCE, "--methods", str(err)) from None


def resolve(args: argparse.Namespace) -> BenchConfig:
    """The profile's values, overridden by every flag the user gave (``None`` = not given)."""
    name = args.profile or DEFAULT_PROFILE
    if name not in PROFILES:
        raise InputError(
            SOURCE, "--profile", f"unknown profile {name!r}; known: {', '.join(PROFILES)}"
        )
    base = PROFILES[name]
    suites = split_list(args.suite, "--suite") if args.suite is not None else base.suites
    methods = split_list(args.methods, "--methods") if args.methods is not None else base.methods
    trials = base.trials if args.trials is None else args.trials
    timeout_s = base.timeout_s if args.timeout is None else args.timeout
    if trials < 1:
        raise InputError(SOURCE, "--trials", f"expected a positive integer, got {trials}")
    jobs = min(base.jobs, os.cpu_count() or 1) if args.jobs is None else args.jobs
    if jobs < 1:
        raise InputError(SOURCE, "--jobs", f"expected a positive integer, got {jobs}")
    from tamp_core.pipeline import check_timeout

    check_timeout(timeout_s, SOURCE, "--timeout")
    suites = tuple(dict.fromkeys(s.lower() for s in suites))
    return BenchConfig(name, suites, methods, trials, float(timeout_s), jobs)


def validate(config: BenchConfig, registry) -> None:
    """Check every suite and method before the first run starts."""
    for suite in config.suites:
        check_suite(suite, registry)
    for method in config.methods:
        check_method(method)
