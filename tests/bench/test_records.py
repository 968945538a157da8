"""``runs.jsonl`` is checked on ``--resume`` (issue 24, items 5 and 7), bounded flags, and the
benchmark's own writes are crash-safe.

Every corruption below goes through the real ``tamp bench --resume`` in-process, on a folder
whose records cover the whole configuration, so nothing is run: the answer is exit 2 and one
line that names ``runs.jsonl:LINE`` and the field, before anything else happens.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import pytest

from tamp_core.bench import records as rec
from tamp_core.bench.records import append_record, load_records, read_records, record_line
from tamp_core.bench.suites import MAX_JOBS, MAX_LIST, MAX_RUNS, MAX_SEED, MAX_TRIALS, resolve
from tamp_core.cli import main
from tamp_core.errors import InputError

SUITE, METHOD, TIMEOUT = "op-3", "smp2", 60


def _args(**given) -> argparse.Namespace:
    flags = dict(profile=None, suite=None, methods=None, trials=None, seeds=None)
    flags |= dict(timeout=None, jobs=None)
    return argparse.Namespace(**{**flags, **given})


GOOD = {
    "suite": SUITE,
    "method": METHOD,
    "trial": 0,
    "problem": "op3-seed0",
    "status": "solved",
    "message": "",
    "setup_s": 1.5,
    "total_s": 0.25,
    "validation_s": 0.01,
    "task_planning_s": 0.1,
    "grounding_s": 0.1,
    "iis_s": 0.0,
    "motion_planning_s": 0.05,
    "skeletons": 1,
    "constraints_added": 0,
    "horizon": 6,
    "makespan": 6,
    "ee_displacement_m": 1.25,
    "objective": None,
    "objective_optimal": None,
    "objective_bound": None,
    "makespan_lower_bound": None,
    "timeout_s": TIMEOUT,
    "wall_s": 3.5,
    "host": "node",
}
TIMED_OUT = {"suite": SUITE, "method": METHOD, "trial": 1, "status": "timeout", "total_s": 60}
TIMED_OUT |= {"message": "killed past its timeout", "timeout_s": TIMEOUT}


def _line(record: dict) -> bytes:
    return json.dumps(record).encode() + b"\n"


def _bench(out: Path, trials: int = 2, *extra: str) -> list[str]:
    argv = ["bench", "--suite", SUITE, "--methods", METHOD, "--trials", str(trials)]
    return [*argv, "--timeout", str(TIMEOUT), "--out", str(out), "--resume", *extra]


def _second(**change) -> bytes:
    """Line 2 of the file: trial 1's record with ``change`` (None deletes the key)."""
    record = {**TIMED_OUT, **change}
    return _line({k: v for k, v in record.items() if v is not None})


CORRUPTIONS = {
    # name: (line 2 as bytes, the field the message names)
    "truncated JSON inside the file": (b'{"suite": "op-3", "method": "smp2", "tri\n', "column"),
    "not JSON at all": (b"hello\n", "column 1"),
    "not an object": (b"[1, 2, 3]\n", "(top level)"),
    "an empty line": (b"\n", ""),
    "invalid UTF-8": (b'{"suite": "op-3\xff"}\n', "column 16"),
    "Latin-1 text": ('{"suite": "op-3", "host": "caf\xe9"}\n'.encode("latin-1"), "column"),
    "deep nesting": (b'{"suite": ' + b"[" * 5000 + b"]" * 5000 + b"}\n", ""),
    "nesting past the document limit": (
        b'{"message": ' + b"[" * 150 + b"]" * 150 + b"}\n",
        "message",
    ),
    "a duplicated key": (b'{"trial": 1, "trial": 2}\n', "(top level)"),
    "a 5000-digit integer": (b'{"trial": ' + b"9" * 5000 + b"}\n", "trial"),
    "a string trial": (_second(trial="1"), "trial"),
    "a float trial": (_second(trial=1.5), "trial"),
    "a boolean trial": (_second(trial=True), "trial"),
    "a negative trial": (_second(trial=-1), "trial"),
    "a trial past the bound": (_second(trial=MAX_SEED + 1), "trial"),
    "a seed that is not its trial": (_second(seed=7), "seed"),
    "a seed past the bound": (_second(seed=MAX_SEED + 1), "seed"),
    "a missing trial": (_second(trial=None), "trial"),
    "a missing suite": (_second(suite=None), "suite"),
    "a missing status": (_second(status=None), "status"),
    "an unknown status": (_second(status="won"), "status"),
    "a numeric suite": (_second(suite=3), "suite"),
    "an unknown suite": (_second(suite="op-99"), "suite"),
    "an unknown family": (_second(suite="nosuch-3"), "suite"),
    "a suite not in canonical form": (_second(suite="OP-3"), "suite"),
    "a suite naming its default shape": (_second(suite="op-box-3"), "suite"),
    "a shape the family has not": (_second(suite="op-cirle-3"), "suite"),
    "an unknown method": (_second(method="smp9"), "method"),
    "an empty method": (_second(method=""), "method"),
    "a method with a newline": (_second(method="smp2\n"), "method"),
    "a string time": (_second(total_s="60"), "total_s"),
    "a boolean time": (_second(total_s=True), "total_s"),
    "a negative time": (_second(total_s=-1.0), "total_s"),
    "NaN": (b'{"suite": "op-3", "total_s": NaN}\n', "total_s"),
    "Infinity": (b'{"suite": "op-3", "total_s": Infinity}\n', "total_s"),
    "a float overflowing to inf": (b'{"suite": "op-3", "total_s": 1e999}\n', "total_s"),
    "a huge integer count": (_second(skeletons=10**30), "skeletons"),
    "a huge float": (_second(wall_s=1e300), "wall_s"),
    "a non-integer count": (_second(horizon=2.5), "horizon"),
    "a list for a number": (_second(grounding_s=[1]), "grounding_s"),
    "an object for a string": (_second(message={"a": 1}), "message"),
    "a zero timeout": (_second(timeout_s=0), "timeout_s"),
    "an extra key": (_second(colour="red"), "colour"),
    "a solved run without makespan": (_line({**GOOD, "trial": 1, "makespan": None}), "makespan"),
    "a solved run without total_s": (
        _line({k: v for k, v in GOOD.items() if k != "total_s"} | {"trial": 1}),
        "total_s",
    ),
    "a duplicate record": (_line(GOOD), "(suite, method, trial)"),
    "a duplicate written as 0.0": (_line({**GOOD, "trial": 0.0}), "(suite, method, trial)"),
}


@pytest.mark.parametrize("name", list(CORRUPTIONS))
def test_a_corrupted_record_is_one_line_naming_runs_jsonl_line_and_field(tmp_path, capsys, name):
    line, field = CORRUPTIONS[name]
    out = tmp_path / "bench"
    out.mkdir()
    runs = out / "runs.jsonl"
    runs.write_bytes(_line(GOOD) + line + _line({**TIMED_OUT, "trial": 2}))
    before = runs.read_bytes()
    assert main(_bench(out, 3)) == 2
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and len(lines[0]) <= 300, err
    assert lines[0].startswith(f"tamp: error: {runs}:2: {field}"), err
    assert runs.read_bytes() == before  # refused before anything is written
    assert not (out / "table.md").exists()


def test_every_corruption_is_a_distinct_kind_and_there_are_at_least_twenty():
    assert len(CORRUPTIONS) >= 20
    assert len({line for line, _ in CORRUPTIONS.values()}) == len(CORRUPTIONS)


def test_good_records_resume_with_nothing_to_run(tmp_path, capsys):
    """The control: the same file without the corruption resumes, runs nothing, tabulates."""
    out = tmp_path / "bench"
    out.mkdir()
    (out / "runs.jsonl").write_bytes(_line(GOOD) + _line(TIMED_OUT))
    assert main(_bench(out)) == 0
    captured = capsys.readouterr()
    assert captured.err.startswith("0 runs to do")
    assert "| 50% (1/2) |" in (out / "table.md").read_text()


def test_a_shapes_records_are_their_own_suite_and_the_default_shape_is_never_written(
    tmp_path, capsys, registry
):
    """``op-circle-3`` records read back under their own key, beside ``op-3``'s; a record of
    ``op-box-3`` (op-3 by another name: a second ``--resume`` key for one set of instances) is
    refused with the name it should have."""
    circle = {**GOOD, "suite": "op-circle-3", "problem": "op-3-seed0-circle"}
    path = tmp_path / "runs.jsonl"
    path.write_bytes(_line(GOOD) + _line(circle))
    assert [rec.record_key(r) for r in read_records(path, registry)] == [
        ("op-3", "smp2", 0),
        ("op-circle-3", "smp2", 0),
    ]
    out = tmp_path / "bench"
    out.mkdir()
    runs = out / "runs.jsonl"
    runs.write_bytes(_line(GOOD) + _line({**TIMED_OUT, "suite": "op-box-3"}))
    assert main(_bench(out)) == 2
    assert capsys.readouterr().err == (
        f"tamp: error: {runs}:2: suite: not a suite's canonical name (that is 'op-3')\n"
    )


def test_a_duplicate_can_no_longer_inflate_the_success_rate(tmp_path, capsys):
    """Issue 24: a duplicated line made 4 trials read ``100% (5/5)``."""
    out = tmp_path / "bench"
    out.mkdir()
    lines = [_line({**GOOD, "trial": t}) for t in range(4)]
    (out / "runs.jsonl").write_bytes(b"".join([*lines, lines[3]]))
    assert main(_bench(out, 4)) == 2
    err = capsys.readouterr().err
    assert "runs.jsonl:5: (suite, method, trial): a second record of ('op-3', 'smp2', 3)" in err
    assert "line 4 has it already" in err


def test_a_string_trial_is_refused_not_counted(tmp_path, capsys):
    out = tmp_path / "bench"
    out.mkdir()
    (out / "runs.jsonl").write_bytes(_line(GOOD) + _line({**GOOD, "trial": "0"}))
    assert main(_bench(out, 1)) == 2
    assert "runs.jsonl:2: trial: Input should be a valid integer" in capsys.readouterr().err


def test_records_of_older_versions_still_read():
    """Fields added over time may be missing; a crashed run has no stats at all."""
    crashed = {"suite": SUITE, "method": METHOD, "trial": 0, "status": "error", "message": "x"}
    assert rec.check_line(_line(crashed), "runs.jsonl:1") == crashed
    assert rec.check_line(_line(GOOD), "runs.jsonl:1") == GOOD
    # a pipeline file that has been moved since is still a method
    assert rec.check_line(_line({**crashed, "method": "gone/my.yaml"}), "x")["method"]


# ----------------------------------------------------------------------------- torn lines


def test_a_torn_last_line_is_dropped_on_resume_and_its_run_redone(tmp_path, capsys):
    """A writer killed mid-line leaves a last line without its newline: no record. Resume cuts
    it off (so that it never sits inside the file), keeps every whole line, and here, with
    trial 1 the torn one and only one trial asked, has nothing to run."""
    out = tmp_path / "bench"
    out.mkdir()
    runs = out / "runs.jsonl"
    whole = _line(GOOD)
    runs.write_bytes(whole + b'{"suite": "op-3", "method": "smp2", "trial": 1, "sta')
    loaded = load_records(runs)
    assert [r["trial"] for r in loaded.records] == [0] and loaded.torn_at == len(whole)
    assert main(_bench(out, 1)) == 0
    capsys.readouterr()
    assert runs.read_bytes() == whole
    append_record(runs, TIMED_OUT)  # the next record, as the run redone would write it
    assert runs.read_bytes() == whole + _line(TIMED_OUT)
    assert main(_bench(out)) == 0  # and the next resume reads a clean file
    capsys.readouterr()


def test_a_torn_line_that_is_not_the_last_is_an_error(tmp_path, capsys):
    out = tmp_path / "bench"
    out.mkdir()
    torn = b'{"suite": "op-3", "method": "smp2", "trial": 1, "sta\n'
    (out / "runs.jsonl").write_bytes(_line(GOOD) + torn + _line(TIMED_OUT))
    assert main(_bench(out)) == 2
    err = capsys.readouterr().err
    assert "runs.jsonl:2: column 49: malformed JSON: Unterminated string" in err
    assert "a line cut short? remove it to resume" in err


@pytest.mark.parametrize(
    "tail",
    [b'{"suite": "op-3", "tri', b"{", b"\xe2\x82", b"[" * 3000, b"\x00\x00\x00\x00"],
    ids=["mid-key", "one-brace", "mid-character", "deep", "zeros-after-a-power-cut"],
)
def test_any_unparsable_last_line_without_newline_is_torn(tmp_path, tail):
    runs = tmp_path / "runs.jsonl"
    runs.write_bytes(_line(GOOD) + tail)
    loaded = load_records(runs)
    assert loaded.records == [GOOD] and loaded.torn_at == len(_line(GOOD))


def test_a_whole_last_record_without_its_newline_is_kept_and_the_next_starts_a_line(tmp_path):
    """The ``lead`` of the append: a file that does not end with a newline (a whole record
    that lost its own) gets one before the next record, so no two lines are ever joined."""
    runs = tmp_path / "runs.jsonl"
    runs.write_bytes(_line(GOOD).rstrip(b"\n"))
    assert load_records(runs).records == [GOOD] and load_records(runs).torn_at is None
    append_record(runs, TIMED_OUT)
    assert runs.read_bytes() == _line(GOOD) + _line(TIMED_OUT)
    assert read_records(runs) == [GOOD, TIMED_OUT]


def test_a_whole_but_invalid_last_line_is_an_error_not_torn(tmp_path):
    runs = tmp_path / "runs.jsonl"
    runs.write_bytes(_line(GOOD) + json.dumps({**TIMED_OUT, "trial": "1"}).encode())
    with pytest.raises(InputError) as err:
        load_records(runs)
    assert err.value.source == f"{runs}:2" and err.value.field == "trial"


def test_a_line_or_a_file_beyond_its_limit_is_refused_without_reading_it_all(tmp_path, monkeypatch):
    runs = tmp_path / "runs.jsonl"
    runs.write_bytes(_line(GOOD) + b" " * (rec.MAX_LINE_BYTES + 10) + b"\n")
    with pytest.raises(InputError) as err:
        load_records(runs)
    assert err.value.source == f"{runs}:2" and "longer than 100,000 bytes" in err.value.message
    monkeypatch.setattr(rec, "MAX_FILE_BYTES", 100)
    with pytest.raises(InputError, match="larger than"):
        load_records(runs)


# ----------------------------------------------------------------------------- writing


def test_the_benchmark_never_writes_a_record_it_would_refuse(tmp_path):
    """A record that would not read back (a non-finite time from a component, a huge
    message) is written as an error record that says why, or with its message cut."""
    runs = tmp_path / "runs.jsonl"
    append_record(runs, {**GOOD, "total_s": float("nan")})
    append_record(runs, {**TIMED_OUT, "message": "x" * 100_000})
    first, second = read_records(runs)
    assert first["status"] == "error" and first["trial"] == 0 and first["timeout_s"] == 60
    assert "record was refused" in first["message"] and "total_s" in first["message"]
    assert len(second["message"]) == rec.MAX_MESSAGE and second["status"] == "timeout"
    assert json.loads(record_line(GOOD)) == GOOD


def test_runs_jsonl_is_never_appended_through_a_symlink(tmp_path, capsys):
    target = tmp_path / "elsewhere.jsonl"
    target.write_bytes(_line(GOOD))
    out = tmp_path / "bench"
    out.mkdir()
    (out / "runs.jsonl").symlink_to(target)
    with pytest.raises(InputError, match="cannot append"):
        append_record(out / "runs.jsonl", TIMED_OUT)
    assert main(_bench(out)) == 2  # and the benchmark refuses it before any run
    assert "runs.jsonl is a symlink" in capsys.readouterr().err
    assert target.read_bytes() == _line(GOOD)


@pytest.mark.parametrize("name", ["table.md", "summary.csv", "phases.png", "success.png"])
def test_an_output_that_is_a_symlink_is_refused_before_any_run(tmp_path, capsys, name):
    target = tmp_path / "precious"
    target.write_text("keep me")
    out = tmp_path / "bench"
    out.mkdir()
    (out / name).symlink_to(target)
    argv = ["bench", "--suite", SUITE, "--methods", METHOD, "--trials", "1", "--out", str(out)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert f"tamp bench: --out: {out / name} is a symlink" in err
    assert target.read_text() == "keep me" and not (out / "runs.jsonl").exists()


def test_outputs_are_replaced_whole_or_not_at_all(tmp_path, capsys, monkeypatch):
    """table.md, summary.csv, the plots and index.html go through a temporary file and a
    rename: a write that fails half-way (a kill, a full disk) leaves the old file as it was,
    and no temporary file behind."""
    from matplotlib.figure import Figure

    out = tmp_path / "bench"
    out.mkdir()
    (out / "runs.jsonl").write_bytes(_line(GOOD) + _line(TIMED_OUT))
    assert main(_bench(out)) == 0
    capsys.readouterr()
    names = ["table.md", "summary.csv", "success.png", "median_time.png", "phases.png"]
    names.append("index.html")
    before = {n: (out / n).read_bytes() for n in names}
    assert before["phases.png"][:4] == b"\x89PNG"

    def half_a_picture(self, fname, **kwargs):
        assert kwargs["format"] == "png" and str(fname).endswith(".tmp")
        Path(fname).write_bytes(b"\x89PNG half")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(Figure, "savefig", half_a_picture)
    assert main(_bench(out)) == 2
    assert "success.png: cannot write: No space left on device" in capsys.readouterr().err
    assert {n: (out / n).read_bytes() for n in names} == before
    assert sorted(p.name for p in out.iterdir()) == sorted(
        [*names, "runs.jsonl", ".tamp-bench.lock"]
    )


# ----------------------------------------------------------------------------- bounds


def test_trials_are_bounded_at_both_edges():
    """The bound itself is accepted (checked by the resolver, nothing runs); one more is not."""
    assert resolve(_args(trials=MAX_TRIALS, suite=SUITE, methods=METHOD)).trials == 10_000
    assert resolve(_args(trials=1, suite=SUITE, methods=METHOD)).trials == 1
    for trials in (0, MAX_TRIALS + 1, 100_000_000, -5):
        with pytest.raises(InputError) as err:
            resolve(_args(trials=trials, suite=SUITE, methods=METHOD))
        assert err.value.field == "--trials"
        assert "expected a positive integer up to 10,000" in err.value.message


def test_jobs_are_bounded_at_both_edges():
    assert resolve(_args(jobs=MAX_JOBS, suite=SUITE, methods=METHOD)).jobs == 256
    for jobs in (0, MAX_JOBS + 1):
        with pytest.raises(InputError) as err:
            resolve(_args(jobs=jobs, suite=SUITE, methods=METHOD))
        assert err.value.field == "--jobs" and "up to 256" in err.value.message


def test_the_lists_and_the_run_count_are_bounded():
    many = ",".join(f"op-{3 + i % 13}-x{i}" for i in range(MAX_LIST + 1))
    with pytest.raises(InputError) as err:
        resolve(_args(suite=many, methods=METHOD))
    assert err.value.field == "--suite" and "at most 100" in err.value.message
    with pytest.raises(InputError) as err:
        resolve(_args(methods=",".join(f"m{i}.yaml" for i in range(MAX_LIST + 1))))
    assert err.value.field == "--methods"
    # 10 suites x 1 method x 10,000 trials: the bound; 11 suites: over it
    ten = ",".join(f"op-{x}" for x in range(3, 13))
    assert len(resolve(_args(suite=ten, methods=METHOD, trials=MAX_TRIALS)).suites) == 10
    assert 10 * MAX_TRIALS == MAX_RUNS
    with pytest.raises(InputError) as err:
        resolve(_args(suite=ten + ",op-13", methods=METHOD, trials=MAX_TRIALS))
    assert err.value.field == "--trials" and "110,000 runs, more than 100,000" in err.value.message


@pytest.mark.parametrize(
    ("argv", "says"),
    [
        (["--trials", "100000000"], "tamp: error: tamp bench: --trials: expected a positive "),
        (["--trials", "10001"], "tamp: error: tamp bench: --trials: expected a positive "),
        (["--jobs", "100000"], "tamp: error: tamp bench: --jobs: expected a positive integer"),
        (["--timeout", "1e300"], "tamp: error: tamp bench: --timeout: expected a positive"),
    ],
)
def test_unbounded_flags_are_refused_at_once(tmp_path, capsys, argv, says):
    out = tmp_path / "bench"
    base = ["bench", "--suite", SUITE, "--methods", METHOD, "--out", str(out)]
    assert main([*base, *argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith(says) and len(err.strip().splitlines()) == 1
    assert not (out / "runs.jsonl").exists()


def test_a_count_of_thousands_of_digits_is_not_echoed(tmp_path, capsys):
    out = tmp_path / "bench"
    with pytest.raises(SystemExit) as done:
        main(["bench", "--trials", "9" * 5000, "--out", str(out)])
    assert done.value.code == 2
    last = capsys.readouterr().err.strip().splitlines()[-1]
    assert "argument --trials: expected an integer" in last and len(last) < 200


def test_every_record_carries_its_seed_whatever_became_of_the_run():
    """The key and the seed come from the spec, so that even a killed or crashed run's record
    names the problem to rerun (``--seeds S..S``), and the line reads back."""
    from tamp_core.bench.runner import RunSpec, base_record

    spec = RunSpec(SUITE, METHOD, 10003, TIMEOUT)
    killed = {**base_record(spec), "status": "timeout", "message": "killed past its timeout"}
    assert killed["seed"] == killed["trial"] == 10003
    assert rec.check_line(record_line(killed), "runs.jsonl:1")["seed"] == 10003
    top = base_record(RunSpec(SUITE, METHOD, MAX_SEED, TIMEOUT)) | {"status": "error"}
    assert rec.check_line(record_line(top), "runs.jsonl:1")["trial"] == MAX_SEED
