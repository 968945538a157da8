"""Suite parsing, profile resolution and the one-line errors of ``tamp bench``'s flags."""

from __future__ import annotations

import argparse
import json
import os
import sys

import pytest

from tamp_core.bench.suites import PAPER_METHODS, PAPER_SUITES, PROFILES, parse_suite, resolve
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
    reg.entries = dict(registry.entries)
    reg.add(_SizelessFamily, "tests", "0")
    return reg


def _args(**given) -> argparse.Namespace:
    flags = dict(profile=None, suite=None, methods=None, trials=None, timeout=None, jobs=None)
    return argparse.Namespace(**{**flags, **given})


@pytest.mark.parametrize(
    ("suite", "parsed"),
    [
        ("op-3", ("op", 3)),
        ("op-12", ("op", 12)),
        ("chess", ("chess", None)),
        ("tower", ("tower", None)),
        ("my-family", ("my-family", None)),
        ("my-family-4", ("my-family", 4)),
        ("op-", ("op-", None)),
        ("-3", ("-3", None)),
    ],
)
def test_parse_suite_takes_only_a_trailing_number_as_size(suite, parsed):
    assert parse_suite(suite) == parsed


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
    ],
)
def test_suites_are_checked_against_the_registry(registry_with_sizeless, suite, says):
    config = resolve(_args(suite=suite, methods="smp2"))
    with pytest.raises(InputError) as err:
        validate_config(config, registry_with_sizeless)
    assert err.value.field == "--suite" and says in err.value.message


def test_a_sizeless_family_is_a_suite(registry_with_sizeless):
    validate_config(
        resolve(_args(suite="sizeless-test,op-3", methods="smp2")), registry_with_sizeless
    )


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
