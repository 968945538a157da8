"""What a benchmark runs: suites, methods and the protocols (``--profile quick|paper|...``).

A suite names a problem family and, for families that have one, a size: ``op-5`` is family
``op`` at size 5, ``chess`` is family ``chess`` (no size); a family with densities takes one
before its size: ``rearrange-0.4-10`` is family ``rearrange``, 10 objects at density 0.4. A
suite may name one of the family's shapes after the family: ``op-circle-6`` is OP-6 with
cylinders (``tamp generate op --size 6 --shape circle``), ``rearrange-box-0.4-10`` squares;
without one it is the family's first shape, which is never written (``op-box-6`` is ``op-6``),
so that the names of the default suites, and the records keyed by them, stay what they were.
The parsing is generic so that a family added by a plugin is a suite without touching this
module; the registry decides what exists, and so whether a trailing word is a shape: ``my-fam``
is family ``my-fam`` when one is installed, and family ``my`` in shape ``fam`` only when not
(:func:`check_suite`). Every bad value is an :class:`InputError` that names the flag, so a
typo in an hour-long benchmark fails in the first second, not when its turn comes.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import re
from collections.abc import Iterable
from dataclasses import dataclass
from typing import TYPE_CHECKING, NamedTuple

from tamp_core.errors import InputError, shown

if TYPE_CHECKING:
    from tamp_core.roles import Family

SOURCE = "tamp bench"

PAPER_SUITES = ("op-3", "op-4", "op-5", "op-6", "op-7", "op-8", "op-9", "chess", "tower")
PAPER_METHODS = ("smp1", "smp2", "opt", "opt-iis")
SCALE_SUITES = ("op-10", "op-11", "op-12")
"""Past Table I: the clutter of 10-12 objects that real scenes have (OP-13 … OP-15 exist too)."""
REARRANGE_SUITES = ("rearrange-0.4-10", "rearrange-0.6-10", "rearrange-0.4-20", "rearrange-0.3-30")
"""Issue 23's done criteria: Gao et al.'s disc data set at the cells TRLB is measured on."""
CIRCLE_SUITES = tuple(f"op-circle-{x}" for x in range(3, 10))
"""Issue 26: Table I's OP-X with cylinders and the hand's disc model (``--shape circle``)."""
REARRANGE_DENSITIES = (0.2, 0.3, 0.4, 0.5, 0.6)
REARRANGE_SIZES = (5, 10, 20, 30, 50)
REARRANGE_SCALE_SUITES = tuple(
    f"rearrange-{d:g}-{n}" for d in REARRANGE_DENSITIES for n in REARRANGE_SIZES
)
"""The data set's whole grid. Every cell arranges (seeds 0-9 were drawn, the densest,
D = 0.6 and N = 50, in under 2 s each), so none is left out; a seed that did not would be an
``error`` record that says so, not a stopped benchmark."""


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
    "rearrange": Profile(
        REARRANGE_SUITES,
        ("opt-iis",),
        10,
        300.0,
        1,
        "issue 23's done criteria: OPT-IIS on rearrange D=0.4/0.6 N=10, D=0.4 N=20, "
        "D=0.3 N=30, 10 trials, 300 s, one at a time",
    ),
    "rearrange-scale": Profile(
        REARRANGE_SCALE_SUITES,
        ("opt-iis",),
        10,
        300.0,
        1,
        "the disc data set's grid: OPT-IIS on rearrange D=0.2..0.6 x N=5,10,20,30,50, "
        "10 trials, 300 s, one at a time",
    ),
    "circle": Profile(
        CIRCLE_SUITES,
        ("opt-iis",),
        10,
        300.0,
        1,
        "issue 26's protocol: OPT-IIS on OP-3 … OP-9 with cylinders (op-circle-3 … "
        "op-circle-9), 10 trials, 300 s, one at a time",
    ),
}
"""Why quick is 3 × 60 s, 2 at once: about 16 of the 36 cells are expected to time out in every
trial (the sampling methods from OP-6 on and on Chess and Tower, OPT from OP-8 on), so the
timeout, not the solving, sets the budget: 16 × 3 × (60 + 4) s ≈ 51 min of a worst case of
≈ 73 min of runs, ≈ 37 min on 2 cores. docs/benchmark.md has the whole estimate. quick-sapien
is the same protocol with the -sapien pipelines, one run at a time so that the motion share and
the cost of a failure, which it exists to measure, are not shared with a neighbour."""
MAX_TRIALS = 10_000
"""The most trials per suite and method (``--trials 1..10000``, seeds 0..9999; and the most
seeds in ``--seeds A..B``): 200 times the paper's 50. Beyond it a typo such as ``--trials
100000000`` would build its run list for minutes before saying anything."""
MAX_SEED = 2**32 - 1
"""The largest seed ``--seeds`` takes (4,294,967,295): every seed a 32-bit unsigned integer
holds, which every common generator accepts (numpy's legacy ``seed`` refuses more), so that
a family added by a plugin can take any seed a benchmark hands it; the shipped families seed
``numpy.random.default_rng``, which takes these and more."""
MAX_JOBS = 256
"""The most runs at once (``--jobs 1..256``): each is a process, so more is a fork bomb on any
machine a benchmark runs on (Ray's local instance is given as many CPUs)."""
MAX_LIST = 100
"""The most items in ``--suite`` or ``--methods`` (the largest profile has 25 suites)."""
MAX_RUNS = 100_000
"""The most runs one invocation plans (suites x methods x trials): 55 times the paper's
protocol, and a ``runs.jsonl`` of about 70 MB."""

DEFAULT_PROFILE = "paper"
"""Without ``--profile``: the defaults DESIGN.md's command line promises (50 trials, 1000 s);
the run count and a worst-case duration are printed before anything starts."""


@dataclass(frozen=True)
class BenchConfig:
    """The resolved benchmark: profile values with the explicit flags laid over them."""

    profile: str
    suites: tuple[str, ...]
    methods: tuple[str, ...]
    seeds: range
    """The problems' seeds, one trial each: ``--seeds A..B``, or ``range(N)`` for ``--trials
    N`` (the profile's trials when neither is given)."""
    timeout_s: float
    jobs: int

    @property
    def trials(self) -> int:
        """Trials per suite and method: one per seed."""
        return len(self.seeds)


class Suite(NamedTuple):
    """What a suite name says, read without the registry: a family, and its size and density
    where it has them. ``family`` is the name before them, a shape included where the suite
    names one (``op-circle-6``: ``op-circle``); :func:`check_suite` tells the two apart."""

    family: str
    size: int | None
    density: float | None


class SuiteSpec(NamedTuple):
    """What a suite stands for once the registry has read it (:func:`check_suite`)."""

    family: str
    """The family's registry name (``op``)."""
    shape: str | None
    """The shape the suite names, None for the family's first (its default)."""
    size: int | None
    density: float | None

    @property
    def name(self) -> str:
        """The suite's canonical name, the default shape left out (``op-box-6`` is ``op-6``)."""
        head = self.family if self.shape is None else f"{self.family}-{self.shape}"
        return suite_name(Suite(head, self.size, self.density))


_DENSITY = re.compile(r"\d*\.\d+")
"""A density is written with a decimal point (``0.4``, ``.4``), so that it cannot be taken
for a size or for part of a hyphenated family name."""


def parse_suite(suite: str) -> Suite:
    """``op-5`` → (``op``, 5, None); ``chess`` → (``chess``, None, None); ``my-fam`` →
    (``my-fam``, None, None); ``rearrange-0.4-10`` → (``rearrange``, 10, 0.4).

    Only a trailing ``-<digits>`` is a size, so family names may contain hyphens; only a
    ``-<decimal>`` just before a size is a density."""
    family, sep, size = suite.rpartition("-")
    if not (sep and family and size.isdigit()):
        return Suite(suite, None, None)
    head, sep, density = family.rpartition("-")
    if sep and head and _DENSITY.fullmatch(density):
        return Suite(head, int(size), float(density))
    return Suite(family, int(size), None)


def suite_name(suite: Suite) -> str:
    """The canonical name of a parsed suite (``rearrange-.40-10`` → ``rearrange-0.4-10``), so
    that one set of instances has one row in the table and one key in ``--resume``."""
    if suite.size is None:
        return suite.family
    if suite.density is None:
        return f"{suite.family}-{suite.size}"
    return f"{suite.family}-{suite.density:g}-{suite.size}"


def split_list(value: str, flag: str) -> tuple[str, ...]:
    """A comma list without blanks or repeats (a repeat would run the same cell twice)."""
    items = tuple(dict.fromkeys(v.strip() for v in value.split(",") if v.strip()))
    if not items:
        raise InputError(SOURCE, flag, "expected a comma-separated list, got nothing")
    if len(items) > MAX_LIST:
        raise InputError(SOURCE, flag, f"{len(items)} items, at most {MAX_LIST}")
    return items


def check_suite(suite: str, registry) -> SuiteSpec:
    """What the suite stands for, or a ``--suite`` error unless the registry has the family
    and it takes that shape, size and density; each message names the suite and what the
    family expects."""
    head, size, density = parse_suite(suite)
    if size is None and _DENSITY.fullmatch(suite.rpartition("-")[2]):
        raise InputError(
            SOURCE,
            "--suite",
            f"{suite!r}: a density needs a size after it: FAMILY-DENSITY-SIZE, "
            "e.g. rearrange-0.4-10",
        )
    family_name, shape, family = _family_and_shape(suite, head, registry)
    sizes = family.sizes
    if sizes is None and size is not None:
        raise InputError(SOURCE, "--suite", f"{suite!r}: family {family_name!r} has no size")
    if sizes is not None and size is None:
        raise InputError(
            SOURCE,
            "--suite",
            f"{suite!r}: family {family_name!r} needs a size, e.g. "
            f"{_example(head, family, sizes.start)}",
        )
    if sizes is not None and size not in sizes:
        raise InputError(
            SOURCE,
            "--suite",
            f"{suite!r}: family {family_name!r} takes sizes {sizes.start}..{sizes.stop - 1}",
        )
    _check_density(suite, family_name, head, family, size, density)
    return SuiteSpec(family_name, shape, size, density)


def _family_and_shape(suite: str, head: str, registry) -> tuple[str, str | None, type[Family]]:
    """The family a suite's head names, the shape it names (None: the default) and the
    family's class. A head that is an installed family is that family, hyphens and all
    (``my-fam``); only otherwise is its last ``-word`` a shape of the family before it
    (``op-circle``), and a word that is none of that family's shapes is an error naming them."""
    try:
        return head, None, registry.get("family", head, SOURCE, "--suite")
    except InputError as unknown:
        base, sep, word = head.rpartition("-")
        if not (sep and base):
            raise
        try:
            family = registry.get("family", base, SOURCE, "--suite")
        except InputError:
            raise unknown from None
    shapes = tuple(family.shapes)
    if word not in shapes:
        raise InputError(
            SOURCE,
            "--suite",
            f"{suite!r}: family {base!r} takes shapes {', '.join(shapes)}, got {word!r}",
        )
    return base, (None if word == shapes[0] else word), family


def _example(head: str, family, size: int) -> str:
    if family.densities is None:
        return f"{head}-{size}"
    return f"{head}-{family.default_density or family.densities[0]:g}-{size}"


def _check_density(suite: str, name: str, head: str, family, size, density: float | None) -> None:
    """A family with densities needs one in the name (a row of the table is one density);
    one without takes none. ``head`` is the suite's name before them (the shape included),
    for the examples."""
    densities = family.densities
    if densities is None:
        if density is not None:
            raise InputError(
                SOURCE, "--suite", f"{suite!r}: family {name!r} has no density, e.g. {head}-{size}"
            )
        return
    if density is None and size is None:
        return  # no size to put a density before: the family's default density
    if density is None:
        raise InputError(
            SOURCE,
            "--suite",
            f"{suite!r}: family {name!r} needs a density before its size: "
            f"{head}-DENSITY-SIZE, e.g. {_example(head, family, size)}",
        )
    low, high = densities
    if not (math.isfinite(density) and low <= density <= high):
        raise InputError(
            SOURCE,
            "--suite",
            f"{suite!r}: family {name!r} takes densities {low:g}..{high:g}, got {density:g}",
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
    seeds, seeds_flag = _seeds(args, base)
    timeout_s = base.timeout_s if args.timeout is None else args.timeout
    jobs = min(base.jobs, os.cpu_count() or 1) if args.jobs is None else args.jobs
    check_count(jobs, "--jobs", MAX_JOBS)
    from tamp_core.pipeline import check_timeout

    check_timeout(timeout_s, SOURCE, "--timeout")
    suites = tuple(dict.fromkeys(suite_name(parse_suite(s.lower())) for s in suites))
    runs = len(suites) * len(methods) * len(seeds)
    if runs > MAX_RUNS:
        raise InputError(
            SOURCE,
            seeds_flag,
            f"{len(suites)} suites x {len(methods)} methods x {len(seeds)} trials is {runs:,} "
            f"runs, more than {MAX_RUNS:,}: fewer trials, suites or methods",
        )
    return BenchConfig(name, suites, methods, seeds, float(timeout_s), jobs)


def _seeds(args: argparse.Namespace, base: Profile) -> tuple[range, str]:
    """The seeds to run and the flag that chose them (for a later message about the count).

    ``--seeds`` and ``--trials`` are exclusive: ``--trials N`` means seeds 0..N-1, so the two
    together would be two answers to one question. Either one replaces the profile's trials."""
    if args.seeds is not None and args.trials is not None:
        raise InputError(
            SOURCE,
            "--seeds",
            "not with --trials (--trials N is --seeds 0..N-1): give one of them",
        )
    if args.seeds is not None:
        return parse_seeds(args.seeds), "--seeds"
    trials = base.trials if args.trials is None else args.trials
    check_count(trials, "--trials", MAX_TRIALS)
    return range(trials), "--trials"


_SEED_RANGE = re.compile(r"\s*([0-9]+)\s*\.\.\s*([0-9]+)\s*")
"""``A..B``: two non-negative decimal integers around two dots, blanks allowed around each
(ASCII digits only: ``int`` would take other scripts' digits too)."""


def parse_seeds(text: str) -> range:
    """``--seeds A..B``: the seeds A to B, both included, as a ``range``.

    A and B are integers with ``0 <= A <= B <= MAX_SEED``, and the range holds at most
    :data:`MAX_TRIALS` seeds, the bound of ``--trials``. Any other text is an
    :class:`InputError` naming ``--seeds`` and what was expected; the text is shown cut short,
    however long, and a number of thousands of digits is refused by its length, never
    converted."""
    match = _SEED_RANGE.fullmatch(text)
    if match is None:
        raise InputError(
            SOURCE,
            "--seeds",
            f"expected a range A..B of seeds, both included (e.g. 10000..10049), got {shown(text)}",
        )
    numbers = [n.lstrip("0") or "0" for n in match.groups()]  # 000…01 is 1, however long
    if any(len(n) > len(str(MAX_SEED)) for n in numbers) or int(numbers[1]) > MAX_SEED:
        raise InputError(
            SOURCE, "--seeds", f"expected seeds from 0 to {MAX_SEED:,}, got {shown(text.strip())}"
        )
    first, last = int(numbers[0]), int(numbers[1])
    if first > last:
        raise InputError(SOURCE, "--seeds", f"expected A <= B in A..B, got {first}..{last}")
    count = last - first + 1
    if count > MAX_TRIALS:
        raise InputError(
            SOURCE,
            "--seeds",
            f"expected at most {MAX_TRIALS:,} seeds (as --trials), got {count:,}: {first}..{last}",
        )
    return range(first, last + 1)


def seeds_text(seeds: Iterable[int]) -> str:
    """Seeds as the ranges they form, for a person: ``[0, 1, 2, 7, 10000, 10001]`` is
    ``0..2, 7, 10000..10001`` (sorted, repeats dropped), what ``--seeds`` would be given to
    run them again; no seeds is ``-``."""
    runs: list[list[int]] = []
    for seed in sorted(set(seeds)):
        if runs and seed == runs[-1][1] + 1:
            runs[-1][1] = seed
        else:
            runs.append([seed, seed])
    if not runs:
        return "-"
    return ", ".join(str(a) if a == b else f"{a}..{b}" for a, b in runs)


def check_count(value: object, flag: str, most: int) -> None:
    """A count flag: an integer from 1 to ``most`` (a bool or a float is none)."""
    if type(value) is not int or not 1 <= value <= most:
        raise InputError(
            SOURCE, flag, f"expected a positive integer up to {most:,}, got {shown(value)}"
        )


def count_arg(text: str) -> int:
    """argparse's type for a count flag: an integer of at most 12 digits (the range is
    checked with the profile's values, by :func:`check_count`); the value is not echoed in
    full, however long."""
    if not re.fullmatch(r"\s*[-+]?\d{1,12}\s*", text):
        raise argparse.ArgumentTypeError(f"expected an integer, got {shown(text)}")
    return int(text)


def validate(config: BenchConfig, registry) -> BenchConfig:
    """Check every suite and method before the first run starts; the config with each suite
    named as the registry reads it (``op-box-6`` is ``op-6``: the default shape is never
    written, so one set of instances has one name), repeats dropped."""
    suites = tuple(dict.fromkeys(check_suite(suite, registry).name for suite in config.suites))
    for method in config.methods:
        check_method(method)
    return dataclasses.replace(config, suites=suites)
