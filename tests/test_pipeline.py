"""Component options are checked when a pipeline is loaded (issue 24, items 3 and 6): every
bad value is bad input naming the file and ``ROLE.options.KEY``, before any work."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from tamp_core.cli import main
from tamp_core.errors import InputError
from tamp_core.pipeline import MAX_TIMEOUT_S, check_timeout, load_pipeline
from tamp_core.testing import registry_of

ROLES = "task_planner: {name: smt}\nmotion: {name: planar}\n"


def _pipeline(tmp_path: Path, grounder: str) -> Path:
    path = tmp_path / "pipeline.yaml"
    path.write_text(ROLES + f"grounder: {grounder}\n")
    return path


def _refused(tmp_path: Path, grounder: str) -> InputError:
    path = _pipeline(tmp_path, grounder)
    with pytest.raises(InputError) as err:
        load_pipeline(str(path))
    assert err.value.source == str(path)
    return err.value


def test_a_bad_option_is_refused_at_load_naming_the_key(tmp_path: Path) -> None:
    """``lattice_m: -1`` was accepted by load_pipeline and refused only by solve."""
    err = _refused(tmp_path, "{name: aabb-mip, options: {lattice_m: -1}}")
    assert err.field == "grounder.options.lattice_m" and "greater than or equal" in err.message


def test_opt_is_checked_as_each_model_it_can_be(tmp_path: Path) -> None:
    """``opt`` resolves per problem: options valid for one of its models load (HiGHS for
    boxes), a bad value for every model does not."""
    load_pipeline(str(_pipeline(tmp_path, "{name: opt, options: {solver: highs}}")))
    err = _refused(tmp_path, "{name: opt, options: {lattice_m: -1}}")
    assert err.field == "grounder.options.lattice_m"
    err = _refused(tmp_path, "{name: circle-miqcp, options: {solver: highs}}")
    assert err.field == "grounder.options" and "HiGHS cannot solve" in err.message


def test_the_fallback_and_the_motion_options_are_checked_too(tmp_path: Path) -> None:
    path = tmp_path / "pipeline.yaml"
    path.write_text(
        "task_planner: {name: smt, options: {max_horizon: 10001}}\n"
        "grounder: {name: sampling}\nmotion: {name: planar}\n"
    )
    with pytest.raises(InputError, match=r"task_planner\.options\.max_horizon: "):
        load_pipeline(str(path))
    path.write_text(
        ROLES + "grounder: {name: opt}\n"
        "fallback_grounder: {name: sampling, options: {buffer_samples: 0}}\n"
    )
    with pytest.raises(InputError, match=r"fallback_grounder\.options\.buffer_samples: "):
        load_pipeline(str(path))
    path.write_text(
        "task_planner: {name: smt}\ngrounder: {name: sampling}\n"
        "motion: {name: planar, options: {speed: 1}}\n"
    )
    with pytest.raises(InputError, match=r"motion\.options\.speed: unknown key"):
        load_pipeline(str(path))


def test_a_component_the_registry_lacks_is_left_to_assembly(tmp_path: Path) -> None:
    """A caller solving with a registry of its own may name components not installed: load
    with that registry checks what it has and leaves the rest to ``assemble``."""
    path = _pipeline(tmp_path, "{name: my-own, options: {anything: 1}}")
    spec, label = load_pipeline(str(path), registry_of())
    assert spec.grounder.name == "my-own" and label == "pipeline"


def test_solve_refuses_a_bad_option_before_any_work(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    problem = tmp_path / "p.yaml"
    assert main(["generate", "op", "--size", "3", "--seed", "0", "-o", str(problem)]) == 0
    pipeline = _pipeline(tmp_path, "{name: opt, options: {lattice_m: 1e308}}")
    capsys.readouterr()
    out = tmp_path / "out"
    code = main(["solve", str(problem), "--pipeline", str(pipeline), "--out", str(out)])
    line = capsys.readouterr().err.strip()
    assert code == 2 and "\n" not in line
    assert line.startswith(f"tamp: error: {pipeline}: grounder.options.lattice_m: ")
    assert not (out / "plan.json").exists()


# ------------------------------------------------------- timeouts, from both sides
# (docs/reliability.md, Limits: finite, > 0, at most 1,000,000 s, for --timeout and timeout_s)


def _problem_file(tmp_path: Path) -> Path:
    problem = tmp_path / "p.yaml"
    assert main(["generate", "op", "--size", "3", "--seed", "0", "-o", str(problem)]) == 0
    return problem


A_MILLION = 1_000_000.0


def test_the_timeout_limit_is_the_documented_one() -> None:
    assert MAX_TIMEOUT_S == A_MILLION


@pytest.mark.parametrize("seconds", [A_MILLION, 5e-324, 1.0])
def test_a_timeout_up_to_a_million_seconds_is_accepted(tmp_path: Path, seconds: float) -> None:
    check_timeout(seconds, "tamp solve", "--timeout")
    path = tmp_path / "pipeline.yaml"
    path.write_text(ROLES + f"grounder: {{name: sampling}}\ntimeout_s: {seconds!r}\n")
    assert load_pipeline(str(path))[0].timeout_s == seconds


@pytest.mark.parametrize("seconds", [math.nextafter(A_MILLION, math.inf), 0.0, -0.0, -1.0])
def test_a_timeout_beyond_a_million_seconds_or_not_positive_is_refused(
    tmp_path: Path, seconds: float
) -> None:
    """The message shows the value given exactly: ``1000000.0000000001`` was ``1e+06``, the
    very bound it exceeds."""
    with pytest.raises(InputError) as err:
        check_timeout(seconds, "tamp solve", "--timeout")
    assert (err.value.source, err.value.field) == ("tamp solve", "--timeout")
    assert err.value.message == (
        f"expected a positive number of seconds up to 1e+06, got {seconds!r}"
    )
    path = tmp_path / "pipeline.yaml"
    path.write_text(ROLES + f"grounder: {{name: sampling}}\ntimeout_s: {seconds!r}\n")
    with pytest.raises(InputError) as err:
        load_pipeline(str(path))
    assert (err.value.source, err.value.field) == (str(path), "timeout_s")
    assert (
        "less than or equal to 1000000" if seconds > 0 else "greater than 0"
    ) in err.value.message


def test_tamp_solve_takes_a_million_second_timeout_and_not_a_double_more(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """End to end: OP-3 solves under ``--timeout 1000000`` (the solve takes seconds; the
    deadline is only a bound), and the next double is exit 2, one line, before any work."""
    problem = _problem_file(tmp_path)
    out = tmp_path / "out"
    argv = ["solve", str(problem), "--pipeline", "smp2", "--out", str(out), "--timeout"]
    assert main([*argv, "1000000"]) == 0
    capsys.readouterr()
    (out / "plan.json").unlink()
    assert main([*argv, "1000000.0000000001"]) == 2
    assert capsys.readouterr().err.splitlines() == [
        "tamp: error: tamp solve: --timeout: expected a positive number of seconds up to "
        "1e+06, got 1000000.0000000001"
    ]
    assert not (out / "plan.json").exists()


def test_tamp_bench_takes_a_million_second_timeout_and_not_a_double_more(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["bench", "--suite", "op-3", "--methods", "smp2", "--trials", "1", "--jobs", "1"]
    argv += ["--out", str(tmp_path / "bench"), "--timeout"]
    assert main([*argv, "1000000.0000000001"]) == 2
    (line,) = capsys.readouterr().err.splitlines()
    assert line.endswith(": --timeout: expected a positive number of seconds up to 1e+06, "
                         "got 1000000.0000000001"), line  # fmt: skip
    assert not (tmp_path / "bench" / "runs.jsonl").exists()
    assert main([*argv, "1000000"]) == 0
    (record,) = (tmp_path / "bench" / "runs.jsonl").read_text().splitlines()
    assert '"timeout_s": 1000000' in record
