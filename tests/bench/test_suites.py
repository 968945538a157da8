"""Suite parsing, profile resolution and the one-line errors of ``tamp bench``'s flags."""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tamp_core.bench.suites import (
    MAX_SEED,
    MAX_TRIALS,
    PAPER_METHODS,
    PAPER_SUITES,
    PROFILES,
    Suite,
    SuiteSpec,
    check_suite,
    parse_seeds,
    parse_suite,
    resolve,
    seeds_text,
    suite_name,
)
from tamp_core.bench.suites import validate as validate_config
from tamp_core.cli import main
from tamp_core.errors import InputError
from tamp_core.plugins import Registry, load_registry
from tamp_core.roles import Family


class _SizelessFamily(Family):
    """A family without a size, like chess and tower, so the test needs neither installed."""

    name = "sizeless-test"

    def generate(self, size, seed, shape="box"):
        raise NotImplementedError("only looked up, never generated, in these tests")


@pytest.fixture
def registry_with_sizeless(registry) -> Registry:
    reg = Registry()
    for entry in registry.components:  # the installed components, through the public API
        reg.add(entry.cls, entry.distribution, entry.version, entry.entry_point)
    reg.add(_SizelessFamily, "tests", "0")
    return reg


def _args(**given) -> argparse.Namespace:
    flags = dict(profile=None, suite=None, methods=None, trials=None, seeds=None)
    flags |= dict(timeout=None, jobs=None)
    return argparse.Namespace(**{**flags, **given})


@pytest.mark.parametrize(
    ("suite", "parsed"),
    [
        ("op-3", ("op", 3, None)),
        ("op-12", ("op", 12, None)),
        ("chess", ("chess", None, None)),
        ("tower", ("tower", None, None)),
        ("my-family", ("my-family", None, None)),
        ("my-family-4", ("my-family", 4, None)),
        ("my-family-2-4", ("my-family-2", 4, None)),  # an integer is never a density
        ("op-", ("op-", None, None)),
        ("-3", ("-3", None, None)),
        ("rearrange-0.4-10", ("rearrange", 10, 0.4)),
        ("rearrange-.6-10", ("rearrange", 10, 0.6)),
        ("my-fam-0.25-7", ("my-fam", 7, 0.25)),
        ("rearrange-0.4", ("rearrange-0.4", None, None)),  # no size: checked, not parsed
        ("-0.4-10", ("-0.4", 10, None)),
    ],
)
def test_parse_suite_takes_only_a_trailing_number_as_size(suite, parsed):
    assert parse_suite(suite) == parsed


@settings(max_examples=100, deadline=None)
@given(
    family=st.from_regex(r"[a-z]+(-[a-z]+)?", fullmatch=True),
    size=st.integers(1, 500),
    density=st.one_of(st.none(), st.sampled_from([0.05, 0.2, 0.25, 0.3, 0.4, 0.5, 0.6, 0.7])),
)
def test_a_suite_name_parses_back_to_what_it_names(family, size, density):
    """``suite_name`` and ``parse_suite`` are inverse, so a canonical name is one key."""
    suite = Suite(family, size, density)
    assert parse_suite(suite_name(suite)) == suite


def test_suite_names_are_made_canonical():
    config = resolve(_args(suite="REARRANGE-0.40-10,rearrange-.4-10,op-03", methods="smp2"))
    assert config.suites == ("rearrange-0.4-10", "op-3")


def test_profiles_resolve_and_flags_override_them():
    paper = resolve(_args(profile="paper"))
    assert (paper.trials, paper.timeout_s, paper.jobs) == (50, 1000.0, 1)
    ops = tuple(f"op-{x}" for x in range(3, 10))
    assert paper.suites == PAPER_SUITES == (*ops, "chess", "tower")
    assert paper.methods == PAPER_METHODS == ("smp1", "smp2", "opt", "opt-iis")

    assert resolve(_args()) == paper  # DESIGN.md's defaults: 50 trials, 1000 s

    quick = resolve(_args(profile="quick"))
    assert (quick.trials, quick.timeout_s) == (3, 60.0)
    assert quick.jobs == min(PROFILES["quick"].jobs, os.cpu_count()) == min(2, os.cpu_count())
    assert quick.suites == paper.suites and quick.methods == paper.methods

    real = resolve(_args(profile="quick-sapien"))
    assert (real.trials, real.timeout_s, real.jobs) == (3, 60.0, 1)
    assert real.suites == paper.suites
    assert real.methods == tuple(f"{m}-sapien" for m in PAPER_METHODS)
    validate_config(real, load_registry())  # every -sapien method is a built-in pipeline

    given = dict(trials=2, jobs=3, suite=" OP-3, op-4,op-3 ,", methods="smp2")
    mixed = resolve(_args(profile="paper", **given))
    assert (mixed.trials, mixed.timeout_s, mixed.jobs) == (2, 1000.0, 3)
    assert mixed.suites == ("op-3", "op-4")  # lower-cased, blanks and repeats dropped
    assert mixed.methods == ("smp2",)


@pytest.mark.parametrize(
    ("given", "flag"),
    [
        ({"profile": "fast"}, "--profile"),
        ({"trials": 0}, "--trials"),
        ({"timeout": -1.0}, "--timeout"),
        ({"jobs": 0}, "--jobs"),
        ({"suite": " , "}, "--suite"),
        ({"methods": ""}, "--methods"),
    ],
)
def test_bad_protocol_values_name_their_flag(given, flag):
    with pytest.raises(InputError) as err:
        resolve(_args(**given))
    assert err.value.field == flag


@pytest.mark.parametrize(
    ("suite", "says"),
    [
        ("nope", "unknown family 'nope'"),
        ("op", "needs a size, e.g. op-3"),
        ("op-99", "takes sizes 3..15"),
        ("sizeless-test-3", "has no size"),
        ("rearrange-10", "'rearrange-10': family 'rearrange' needs a density before its size"),
        ("rearrange-10", "e.g. rearrange-0.4-10"),
        ("rearrange", "needs a size, e.g. rearrange-0.4-1"),
        ("rearrange-0.4", "a density needs a size after it: FAMILY-DENSITY-SIZE"),
        ("rearrange-0.9-10", "'rearrange-0.9-10': family 'rearrange' takes densities 0.05..0.7"),
        ("rearrange-0.4-101", "takes sizes 1..100"),
        ("op-0.4-5", "'op-0.4-5': family 'op' has no density, e.g. op-5"),
        ("nope-0.4-5", "unknown family 'nope'"),
    ],
)
def test_suites_are_checked_against_the_registry(registry_with_sizeless, suite, says):
    config = resolve(_args(suite=suite, methods="smp2"))
    with pytest.raises(InputError) as err:
        validate_config(config, registry_with_sizeless)
    assert err.value.field == "--suite" and says in err.value.message


def test_the_rearrange_profiles_are_the_issues_cells_and_the_data_sets_grid(registry):
    done = resolve(_args(profile="rearrange"))
    assert done.suites == (
        "rearrange-0.4-10",
        "rearrange-0.6-10",
        "rearrange-0.4-20",
        "rearrange-0.3-30",
    )
    assert (done.methods, done.trials, done.timeout_s, done.jobs) == (("opt-iis",), 10, 300.0, 1)
    grid = resolve(_args(profile="rearrange-scale"))
    cells = {parse_suite(s)[1:] for s in grid.suites}
    assert cells == {(n, d) for d in (0.2, 0.3, 0.4, 0.5, 0.6) for n in (5, 10, 20, 30, 50)}
    for config in (done, grid):
        validate_config(config, registry)


@pytest.mark.slow
def test_every_cell_of_the_grid_arranges():
    """The profile skips no cell because every one can be drawn (trial 0 here; seeds 0-9
    were drawn when the grid was chosen)."""
    from tamp_core.roles import generate_problem

    family = load_registry().get("family", "rearrange", "test", "family")()
    for suite in PROFILES["rearrange-scale"].suites:
        _, size, density = parse_suite(suite)
        problem = generate_problem(family, size, 0, family.shapes[0], density)
        assert len(problem.objects) == size


def test_a_sizeless_family_is_a_suite(registry_with_sizeless):
    validate_config(
        resolve(_args(suite="sizeless-test,op-3", methods="smp2")), registry_with_sizeless
    )


# ------------------------------------------------------------------------------ shapes


class _HyphenFamily(Family):
    """A family whose name has a hyphen, sizes 1..4, in two shapes."""

    name = "my-fam"
    sizes = range(1, 5)
    shapes = ("box", "circle")

    def generate(self, size, seed, shape="box"):
        raise NotImplementedError("only looked up, never generated, in these tests")


class _MyFamily(Family):
    """A family ``my`` with a shape ``fam``: ``my-fam`` could be either, and is the family."""

    name = "my"
    sizes = range(1, 5)
    shapes = ("box", "fam")

    def generate(self, size, seed, shape="box"):
        raise NotImplementedError("only looked up, never generated, in these tests")


@pytest.fixture
def registry_with_hyphens(registry) -> Registry:
    reg = Registry()
    for entry in registry.components:
        reg.add(entry.cls, entry.distribution, entry.version, entry.entry_point)
    reg.add(_HyphenFamily, "tests", "0")
    reg.add(_MyFamily, "tests", "0")
    return reg


@pytest.mark.parametrize(
    ("suite", "spec", "name"),
    [
        ("op-6", SuiteSpec("op", None, 6, None), "op-6"),
        ("op-circle-6", SuiteSpec("op", "circle", 6, None), "op-circle-6"),
        ("op-box-6", SuiteSpec("op", None, 6, None), "op-6"),  # the default shape: op-6
        ("rearrange-0.4-10", SuiteSpec("rearrange", None, 10, 0.4), "rearrange-0.4-10"),
        ("rearrange-box-0.4-10", SuiteSpec("rearrange", "box", 10, 0.4), "rearrange-box-0.4-10"),
        ("rearrange-circle-0.4-10", SuiteSpec("rearrange", None, 10, 0.4), "rearrange-0.4-10"),
        ("chess", SuiteSpec("chess", None, None, None), "chess"),
        ("chess-circle", SuiteSpec("chess", None, None, None), "chess"),
        ("tower-box", SuiteSpec("tower", None, None, None), "tower"),
    ],
)
def test_a_suite_names_its_familys_shape_and_the_default_is_not_written(
    registry, suite, spec, name
):
    assert check_suite(suite, registry) == spec
    assert spec.name == name
    assert check_suite(name, registry) == spec  # the canonical name reads back as itself


def test_every_shape_size_and_density_of_every_family_reads_back_from_its_name(registry):
    """``SuiteSpec.name`` and ``check_suite`` are inverse over the installed families: each
    shape at the smallest and largest size (and, with densities, the lowest and highest)."""
    for family_name in registry.names("family"):
        family = registry.get("family", family_name)
        sizes = [None] if family.sizes is None else [family.sizes[0], family.sizes[-1]]
        densities = [None] if family.densities is None else list(family.densities)
        for i, shape in enumerate(family.shapes):
            for size in sizes:
                for density in densities if size is not None else [None]:
                    spec = SuiteSpec(family_name, shape if i else None, size, density)
                    assert check_suite(spec.name, registry) == spec, spec.name
                    explicit = suite_name(Suite(f"{family_name}-{shape}", size, density))
                    plain = suite_name(Suite(family_name, size, density))
                    assert spec.name == (explicit if i else plain)  # the first shape unwritten
                    assert check_suite(explicit, registry) == spec, explicit


def test_shapes_are_named_canonically_before_anything_runs(registry):
    config = resolve(_args(suite="OP-Circle-6,op-circle-06,op-box-9,op-9,op-6", methods="opt-iis"))
    assert config.suites == ("op-circle-6", "op-box-9", "op-9", "op-6")  # spelling only
    checked = validate_config(config, registry)
    assert checked.suites == ("op-circle-6", "op-9", "op-6")  # op-box-9 is op-9: one suite
    assert checked == dataclasses.replace(config, suites=checked.suites)


def test_a_hyphenated_family_is_itself_and_its_last_word_a_shape_only_after_it(
    registry_with_hyphens,
):
    """``my-fam-3`` is family ``my-fam``, though family ``my`` has a shape ``fam``: an installed
    family's name is never read as another family and a shape."""
    reg = registry_with_hyphens
    assert parse_suite("my-fam-3") == ("my-fam", 3, None)
    assert check_suite("my-fam-3", reg) == SuiteSpec("my-fam", None, 3, None)
    assert check_suite("my-fam-circle-3", reg) == SuiteSpec("my-fam", "circle", 3, None)
    assert check_suite("my-fam-box-3", reg).name == "my-fam-3"
    assert check_suite("my-3", reg) == SuiteSpec("my", None, 3, None)
    with pytest.raises(InputError) as err:
        check_suite("my-fam-cone-3", reg)
    assert (
        err.value.message == "'my-fam-cone-3': family 'my-fam' takes shapes box, circle, got 'cone'"
    )
    with pytest.raises(InputError) as err:
        check_suite("my-fam-circle", reg)
    assert (
        err.value.message == "'my-fam-circle': family 'my-fam' needs a size, e.g. my-fam-circle-1"
    )


@pytest.mark.parametrize(
    ("suite", "says"),
    [
        ("op-cirle-6", "'op-cirle-6': family 'op' takes shapes box, circle, got 'cirle'"),
        ("tower-circle", "'tower-circle': family 'tower' takes shapes box, got 'circle'"),
        ("chess-box", "'chess-box': family 'chess' takes shapes circle, got 'box'"),
        ("op-circle", "'op-circle': family 'op' needs a size, e.g. op-circle-3"),
        ("op-circle-99", "'op-circle-99': family 'op' takes sizes 3..15"),
        ("op-circle-0.4-5", "'op-circle-0.4-5': family 'op' has no density, e.g. op-circle-5"),
        (
            "rearrange-box-10",
            "'rearrange-box-10': family 'rearrange' needs a density before its size: "
            "rearrange-box-DENSITY-SIZE, e.g. rearrange-box-0.4-10",
        ),
        # neither a family nor a family and a shape: the whole name is the unknown family
        ("nope-circle-3", "unknown family 'nope-circle'; installed: {installed}"),
    ],
)
def test_a_bad_shape_or_a_shapes_bad_size_says_what_the_family_takes(registry, suite, says):
    with pytest.raises(InputError) as err:
        validate_config(resolve(_args(suite=suite, methods="smp2")), registry)
    installed = ", ".join(registry.names("family"))
    assert (err.value.field, err.value.message) == ("--suite", says.format(installed=installed))


def test_a_bad_shape_is_one_line_and_exit_2_before_anything_runs(tmp_path, capsys):
    out = tmp_path / "bench"
    assert main(["bench", "--suite", "op-circle-3,op-cirle-6", "--out", str(out)]) == 2
    assert capsys.readouterr().err == (
        "tamp: error: tamp bench: --suite: 'op-cirle-6': family 'op' takes shapes box, circle, "
        "got 'cirle'\n"
    )
    assert not (out / "runs.jsonl").exists()


def test_the_circle_profile_is_issue_26s_protocol(registry):
    circle = resolve(_args(profile="circle"))
    assert circle.suites == tuple(f"op-circle-{x}" for x in range(3, 10))
    assert (circle.methods, circle.trials, circle.timeout_s, circle.jobs) == (
        ("opt-iis",),
        10,
        300.0,
        1,
    )
    assert circle.seeds == range(10)
    assert validate_config(circle, registry) == circle  # every suite canonical already
    specs = [check_suite(s, registry) for s in circle.suites]
    assert specs == [SuiteSpec("op", "circle", x, None) for x in range(3, 10)]


@pytest.mark.parametrize(
    ("argv", "says"),
    [
        (["--suite", "op-3,nope"], "tamp bench: --suite: unknown family 'nope'"),
        (
            ["--suite", "op-3", "--methods", "smp2,smp9"],
            "tamp bench: --methods: smp9: no such pipeline",
        ),
        (["--profile", "fast"], "tamp bench: --profile: unknown profile 'fast'"),
        (["--jobs", "0"], "tamp bench: --jobs: expected a positive integer"),
        (["--address", "localhost:6379"], "tamp bench: --address: only with --executor ray"),
    ],
)
def test_bad_flags_are_one_line_errors_before_anything_runs(tmp_path, capsys, argv, says):
    out = tmp_path / "bench"
    assert main(["bench", *argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert says in err and len(err.strip().splitlines()) == 1
    assert not (out / "runs.jsonl").exists()


def test_missing_ray_names_the_extra(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # what `import ray` sees without the extra
    argv = ["bench", "--suite", "op-3", "--executor", "ray", "--out", str(tmp_path)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "--executor: ray is not installed" in err and "pip install 'tamp-core[ray]'" in err


def test_resume_refuses_another_timeout(tmp_path, capsys):
    """One table must not mix two protocols; the check runs before anything is run."""
    out = tmp_path / "bench"
    out.mkdir()
    record = {"suite": "op-3", "method": "smp2", "trial": 0, "status": "timeout", "total_s": 60}
    (out / "runs.jsonl").write_text(json.dumps({**record, "timeout_s": 60}) + "\n")
    argv = ["bench", "--suite", "op-3", "--methods", "smp2", "--trials", "1", "--out", str(out)]
    assert main([*argv, "--resume", "--timeout", "1000"]) == 2
    err = capsys.readouterr().err
    assert "tamp bench: --timeout: " in err and "with timeout 60 s, not 1000 s" in err
    # the same timeout: nothing left to run, the table is rebuilt from the records
    assert main([*argv, "--resume", "--timeout", "60"]) == 0
    assert "0% (0/1)" in (out / "table.md").read_text()


# ------------------------------------------------------------------------------ --seeds


def test_a_seed_range_includes_both_ends_and_is_bounded_at_each_edge():
    """Each bound itself is accepted and the next value refused: seeds 0..MAX_SEED, at most
    MAX_TRIALS of them (the bound of --trials)."""
    assert parse_seeds("0..0") == range(0, 1)
    assert parse_seeds("10000..10049") == range(10000, 10050)
    assert len(parse_seeds("10000..10049")) == 50
    assert parse_seeds(" 3 .. 5 ") == range(3, 6)  # blanks around each part, as --trials
    assert parse_seeds(f"0..{MAX_TRIALS - 1}") == range(MAX_TRIALS)
    top = f"{MAX_SEED - MAX_TRIALS + 1}..{MAX_SEED}"
    assert parse_seeds(top) == range(MAX_SEED - MAX_TRIALS + 1, MAX_SEED + 1)
    assert MAX_SEED == 4_294_967_295
    refused = {
        f"0..{MAX_TRIALS}": "expected at most 10,000 seeds (as --trials), got 10,001: 0..10000",
        f"{MAX_SEED}..{MAX_SEED + 1}": "expected seeds from 0 to 4,294,967,295",
        f"{MAX_SEED + 1}..{MAX_SEED + 1}": "expected seeds from 0 to 4,294,967,295",
        "5..4": "expected A <= B in A..B, got 5..4",
    }
    for text, says in refused.items():
        with pytest.raises(InputError) as err:
            parse_seeds(text)
        assert (err.value.source, err.value.field) == ("tamp bench", "--seeds")
        assert err.value.message.startswith(says), err.value.message


@pytest.mark.parametrize(
    "text",
    [
        "",
        "5",
        "..",
        "1..",
        "..2",
        "1...2",
        "1..2..3",
        "-1..2",
        "1.5..2",
        "a..b",
        "0x1..0x2",
        "1,2",
        "1-2",
        "1 2",
        "\u0661..\u0662",  # Arabic-Indic digits, which int() would take
        "1..2\n3",
    ],
)
def test_a_malformed_seed_range_says_what_was_expected(text):
    with pytest.raises(InputError) as err:
        parse_seeds(text)
    assert err.value.field == "--seeds"
    assert err.value.message.startswith("expected a range A..B of seeds, both included")
    assert "\n" not in str(err.value)


def test_a_seed_of_thousands_of_digits_is_refused_by_its_length_and_not_echoed():
    """5000 digits would exceed Python's limit for int(); it is refused before any
    conversion, and the message stays one short line."""
    assert parse_seeds("0" * 5000 + "1..0002") == range(1, 3)  # leading zeros: no magnitude
    for text in ("9" * 5000 + "..1", "0.." + "9" * 5000, "0.." + "0" * 5000 + "4294967296"):
        with pytest.raises(InputError) as err:
            parse_seeds(text)
        assert err.value.field == "--seeds" and "from 0 to 4,294,967,295" in err.value.message
        assert len(str(err.value)) < 300


@settings(max_examples=200, deadline=None)
@given(
    first=st.integers(0, MAX_SEED),
    count=st.integers(1, MAX_TRIALS),
    blanks=st.sampled_from(["", " ", "\t"]),
)
def test_every_seed_range_in_bounds_is_the_seeds_it_names(first, count, blanks):
    last = min(first + count - 1, MAX_SEED)
    seeds = parse_seeds(f"{blanks}{first}{blanks}..{blanks}{last}{blanks}")
    assert seeds == range(first, last + 1)
    assert seeds[0] == first and seeds[-1] == last and 1 <= len(seeds) <= MAX_TRIALS


@settings(max_examples=300, deadline=None)
@given(text=st.one_of(st.text(max_size=40), st.from_regex(r"-?[0-9]{0,12}\.{1,3}-?[0-9]{0,12}")))
def test_any_text_is_a_range_in_bounds_or_one_line_naming_seeds(text):
    """Whatever is typed: a range within every bound, or an InputError on --seeds, one line
    of at most 300 characters; never another exception."""
    try:
        seeds = parse_seeds(text)
    except InputError as err:
        assert err.field == "--seeds" and err.message.startswith("expected ")
        assert "\n" not in str(err) and len(f"tamp: error: {err}") <= 300
        return
    assert 0 <= seeds[0] <= seeds[-1] <= MAX_SEED and 1 <= len(seeds) <= MAX_TRIALS


def test_seeds_replace_the_profiles_trials_and_exclude_trials():
    paper = resolve(_args(profile="paper", seeds="10000..10049"))
    assert paper.seeds == range(10000, 10050) and paper.trials == 50
    assert (paper.suites, paper.methods, paper.timeout_s) == (PAPER_SUITES, PAPER_METHODS, 1000.0)
    assert resolve(_args(trials=3)).seeds == range(3)  # --trials N stays seeds 0..N-1
    with pytest.raises(InputError) as err:
        resolve(_args(seeds="0..4", trials=5))
    assert err.value.field == "--seeds" and "not with --trials" in err.value.message
    # the run count names the flag that chose the seeds
    ten = ",".join(f"op-{x}" for x in range(3, 14))
    with pytest.raises(InputError) as err:
        resolve(_args(suite=ten, methods="smp2", seeds=f"0..{MAX_TRIALS - 1}"))
    assert err.value.field == "--seeds" and "110,000 runs" in err.value.message


def test_the_paper_profile_runs_its_fifty_trials_on_seeds_0_to_49():
    """``tamp bench --profile paper``: every (suite, method) of Table I on seeds 0..49, 1800
    runs, in table order (nothing run: the run list is what it would do)."""
    from tamp_core.bench.cli import _missing_specs

    paper = resolve(_args(profile="paper"))
    assert paper.seeds == range(50)
    specs = _missing_specs(paper, [])
    assert len(specs) == len(PAPER_SUITES) * len(PAPER_METHODS) * 50 == 1800
    cells = {(s.suite, s.method) for s in specs}
    assert cells == {(s, m) for s in PAPER_SUITES for m in PAPER_METHODS}
    for cell in cells:
        assert sorted(s.trial for s in specs if (s.suite, s.method) == cell) == list(range(50))
    assert {s.timeout_s for s in specs} == {1000.0}


def test_a_resumed_seed_range_runs_only_the_seeds_not_recorded():
    from tamp_core.bench.cli import _missing_specs

    config = resolve(_args(suite="op-3", methods="smp2", seeds="10000..10004"))
    recorded = [{"suite": "op-3", "method": "smp2", "trial": t} for t in (3, 10001, 10003)]
    assert [s.trial for s in _missing_specs(config, recorded)] == [10000, 10002, 10004]


def test_the_seeds_a_table_ran_read_as_ranges():
    assert seeds_text([10002, 10000, 10001, 7, 0, 1, 2, 2]) == "0..2, 7, 10000..10002"
    assert seeds_text(range(50)) == "0..49"
    assert seeds_text([5]) == "5"
    assert seeds_text([]) == "-"


@pytest.mark.parametrize(
    ("argv", "says"),
    [
        (["--seeds", "5..3"], "tamp: error: tamp bench: --seeds: expected A <= B in A..B"),
        (["--seeds", "x"], "tamp: error: tamp bench: --seeds: expected a range A..B of seeds"),
        (["--seeds", "0..2", "--trials", "3"], "tamp: error: tamp bench: --seeds: not with"),
    ],
)
def test_a_bad_seed_range_is_one_line_and_exit_2_before_anything_runs(tmp_path, capsys, argv, says):
    out = tmp_path / "bench"
    assert main(["bench", "--suite", "op-3", "--methods", "smp2", *argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(says) and len(err.strip().splitlines()) == 1
    assert not (out / "runs.jsonl").exists()
