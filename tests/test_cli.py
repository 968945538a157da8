"""The ``tamp`` command's contract: exit codes, one-line errors naming file and field, output.

Exit codes: 0 solved or valid, 1 no plan or an invalid plan, 2 bad input. Bad input is one line
on stderr, ``tamp: error: FILE: FIELD: what was expected``, never a traceback. Most tests call
:func:`tamp_core.cli.main` in-process; two run the installed ``tamp`` executable.
"""

from __future__ import annotations

import json
import math
import os
import re
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
import yaml

from tamp_core.cli import main
from tests.installed import tamp_command

Mutation = Callable[[dict[str, Any]], None]


def run(capsys: pytest.CaptureFixture[str], *argv: object) -> tuple[int, str, str]:
    """Run ``tamp ARGV`` in-process: exit code, stdout, stderr."""
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def bad_input(capsys: pytest.CaptureFixture[str], *argv: object) -> str:
    """Run ``tamp ARGV``, require exit code 2 and exactly one line on stderr; return it."""
    code, out, err = run(capsys, *argv)
    assert code == 2, f"exit {code}\nstdout: {out}\nstderr: {err}"
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("tamp: error: ")
    return lines[0]


@pytest.fixture(scope="module")
def workdir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("cli")


@pytest.fixture(scope="module")
def problem_file(workdir: Path) -> Path:
    """``tamp generate op --size 4 --seed 7`` (in-process)."""
    path = workdir / "problem.yaml"
    assert main(["generate", "op", "--size", "4", "--seed", "7", "-o", str(path)]) == 0
    return path


@pytest.fixture(scope="module")
def plan_file(workdir: Path, problem_file: Path) -> Path:
    """``tamp solve problem.yaml --pipeline smp2`` (in-process): DIR/plan.json."""
    out = workdir / "solved"
    assert main(["solve", str(problem_file), "--pipeline", "smp2", "--out", str(out)]) == 0
    return out / "plan.json"


@pytest.fixture
def problem_doc(problem_file: Path) -> dict[str, Any]:
    return yaml.safe_load(problem_file.read_text())


def write_problem(path: Path, doc: dict[str, Any], mutate: Mutation) -> Path:
    mutate(doc)
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


def write_plan(path: Path, plan_file: Path, mutate: Mutation) -> Path:
    doc = json.loads(plan_file.read_text())
    mutate(doc)
    path.write_text(json.dumps(doc))
    return path


# --------------------------------------------------------------------- the acceptance check


def test_generate_solve_validate_with_the_installed_command(
    tmp_path: Path, problem_file: Path
) -> None:
    """The issue's acceptance check with the real executable: generate OP-4 seed 7 (the same
    file as generated in this process), solve it with smp2, validate the plan; each exits 0
    without a traceback and the plan has 8 actions."""
    tamp = tamp_command()
    problem, out = tmp_path / "p.yaml", tmp_path / "out"
    steps = [
        ["generate", "op", "--size", "4", "--seed", "7", "-o", problem],
        ["solve", problem, "--pipeline", "smp2", "--out", out],
        ["validate", problem, out / "plan.json"],
    ]
    results = []
    for argv in steps:
        done = subprocess.run(
            [tamp, *map(str, argv)], capture_output=True, text=True, timeout=180, check=False
        )
        assert "Traceback" not in done.stderr, done.stderr
        assert done.returncode == 0, (argv, done.stdout, done.stderr)
        results.append(done)
    assert problem.read_text() == problem_file.read_text()
    plan = json.loads((out / "plan.json").read_text())
    assert plan["status"] == "solved"
    assert len(plan["actions"]) == 8
    assert plan["stats"]["makespan"] == 8
    assert "op-4-seed7 with smp2: solved" in results[1].stdout
    assert results[2].stdout.startswith("valid: 8 actions")


def test_bad_input_with_the_installed_command(tmp_path: Path) -> None:
    """Through the real executable, malformed YAML is exit 2 and one stderr line, no traceback."""
    tamp = tamp_command()
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\n  table: [1, 2\n")
    done = subprocess.run(
        [tamp, "solve", str(bad)], capture_output=True, text=True, timeout=60, check=False
    )
    assert done.returncode == 2
    assert "Traceback" not in done.stderr
    assert done.stderr.strip().splitlines() == [done.stderr.strip()]
    assert str(bad) in done.stderr


def test_in_process_solve_summary_and_plan(
    capsys: pytest.CaptureFixture[str], problem_file: Path, plan_file: Path
) -> None:
    """``tamp solve`` wrote a solved plan for the problem; ``tamp validate`` accepts it (exit 0)."""
    plan = json.loads(plan_file.read_text())
    assert (plan["problem"], plan["pipeline"], plan["status"]) == ("op-4-seed7", "smp2", "solved")
    n = len(plan["actions"])
    assert [a["step"] for a in plan["actions"]] == list(range(n))
    assert plan["stats"]["makespan"] == n
    code, out, err = run(capsys, "validate", problem_file, plan_file)
    assert (code, err) == (0, "")
    assert out == f"valid: {n} actions reach the goal of op-4-seed7\n"


def test_generate_is_determined_by_family_size_and_seed(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, problem_file: Path
) -> None:
    """Generating op-4 seed 7 again gives the same file byte for byte; seed 8 differs."""
    again, other = tmp_path / "again.yaml", tmp_path / "other.yaml"
    assert run(capsys, "generate", "op", "--size", "4", "--seed", "7", "-o", again)[0] == 0
    assert run(capsys, "generate", "op", "--size", "4", "--seed", "8", "-o", other)[0] == 0
    assert again.read_text() == problem_file.read_text()
    assert other.read_text() != problem_file.read_text()


def test_timeout_is_no_plan(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, problem_file: Path
) -> None:
    """A timeout too short to plan is not bad input but "no plan": exit 1, a summary on stdout,
    and a plan file recording status timeout with no actions, which validate rejects (exit 1)."""
    code, out, err = run(capsys, "solve", problem_file, "--timeout", "0.001", "--out", tmp_path)
    assert (code, err) == (1, "")
    assert "op-4-seed7 with smp2: timeout" in out
    setup = json.loads((tmp_path / "plan.json").read_text())["stats"]["setup_s"]
    assert f"  set-up {setup:.2f} s before it; the timeout counts set-up and total together" in out
    plan = json.loads((tmp_path / "plan.json").read_text())
    assert (plan["status"], plan["actions"], plan["stats"]["makespan"]) == ("timeout", [], None)
    code, out, _ = run(capsys, "validate", problem_file, tmp_path / "plan.json")
    assert code == 1
    assert "step 0: status: the plan's status is 'timeout'" in out


# --------------------------------------------------------------------- validate


@pytest.mark.parametrize(
    ("where", "pose", "index", "change"),
    [("first", "hand_pose", 2, 0.3), ("place(target)", "object_pose", 0, 0.01)],
    ids=["hand-turned", "target-shifted"],
)
def test_validate_reports_a_perturbed_plan(
    capsys: pytest.CaptureFixture[str],
    tmp_path: Path,
    problem_file: Path,
    plan_file: Path,
    where: str,
    pose: str,
    index: int,
    change: float,
) -> None:
    """A plan whose first hand pose is turned by 0.3 rad, or whose target is recorded 1 cm from
    where the hand puts it, is invalid: exit 1 and every violation listed with step and rule
    (the replay follows the hand, so the shifted record is the only violation)."""
    actions = json.loads(plan_file.read_text())["actions"]
    step = 0 if where == "first" else [a["name"] for a in actions].index(where)
    expected = (
        [f"  step {step}: hand-orientation: "]
        if pose == "hand_pose"
        else [f"  step {step}: release-pose: "]
    )

    def perturb(doc: dict[str, Any]) -> None:
        doc["actions"][step][pose][index] += change

    bad = write_plan(tmp_path / "bad.json", plan_file, perturb)
    code, out, err = run(capsys, "validate", problem_file, bad)
    assert (code, err) == (1, "")
    lines = out.splitlines()
    assert lines[0] == f"invalid: {len(expected)} violation(s)"
    assert len(lines) == 1 + len(expected)
    assert all(line.startswith(p) for line, p in zip(lines[1:], expected, strict=True))


def test_validate_plan_of_another_problem(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, plan_file: Path
) -> None:
    """The plan of op-4-seed7 checked against op-4-seed8 is bad input naming the plan's
    ``problem`` field and both problem names."""
    other = tmp_path / "other.yaml"
    assert run(capsys, "generate", "op", "--size", "4", "--seed", "8", "-o", other)[0] == 0
    line = bad_input(capsys, "validate", other, plan_file)
    assert f"{plan_file}: problem: " in line
    assert "'op-4-seed7'" in line and "'op-4-seed8'" in line


def test_validate_malformed_plan_json(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, problem_file: Path
) -> None:
    """Truncated JSON is bad input naming the plan file and the line."""
    bad = tmp_path / "plan.json"
    bad.write_text('{"format": "tamp-plan/1",\n  "problem": \n')
    line = bad_input(capsys, "validate", problem_file, bad)
    assert re.search(rf"{re.escape(str(bad))}: line \d+, column \d+: malformed JSON", line)


@pytest.mark.parametrize(
    ("mutate", "field"),
    [
        (lambda d: d["actions"][0].update(hand_pose="here"), "actions[0].hand_pose"),
        (lambda d: d["actions"][2].update(gripper=1), "actions[2].gripper"),
        (lambda d: d.update(status="done"), "status"),
        (lambda d: d["stats"].update(skeletons="many"), "stats.skeletons"),
    ],
    ids=["wrong-type", "unknown-key", "bad-status", "stats-type"],
)
def test_validate_plan_schema_errors(
    capsys: pytest.CaptureFixture[str],
    tmp_path: Path,
    problem_file: Path,
    plan_file: Path,
    mutate: Mutation,
    field: str,
) -> None:
    """A plan file that breaks the plan schema is bad input naming the file and the field."""
    bad = write_plan(tmp_path / "plan.json", plan_file, mutate)
    assert f"{bad}: {field}: " in bad_input(capsys, "validate", problem_file, bad)


def test_validate_rejects_nan_in_a_plan(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, problem_file: Path, plan_file: Path
) -> None:
    """A plan whose target pick has the hand at x = NaN (``json.dumps`` writes ``NaN``, which
    is not JSON) is bad input naming the file and the field: exit 2, never a replay of NaN."""

    names = [a["name"] for a in json.loads(plan_file.read_text())["actions"]]
    pick = names.index("pick(target)")

    def perturb(doc: dict[str, Any]) -> None:
        doc["actions"][pick]["hand_pose"][0] = math.nan

    bad = write_plan(tmp_path / "nan.json", plan_file, perturb)
    line = bad_input(capsys, "validate", problem_file, bad)
    assert f"{bad}: actions[{pick}].hand_pose[0]: " in line, line


def test_validate_wrong_arity_action(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, problem_file: Path, plan_file: Path
) -> None:
    """An action name without its argument makes the plan invalid: exit 1, rule 'action'."""
    bad = write_plan(
        tmp_path / "arity.json", plan_file, lambda d: d["actions"][0].update(name="pick")
    )
    code, out, _ = run(capsys, "validate", problem_file, bad)
    assert code == 1
    assert "step 0: action: " in out


# --------------------------------------------------------------------- bad problem files


def test_malformed_yaml_names_line_and_column(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    """A YAML syntax error is bad input naming the file, the line and the column."""
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\ntable:\n  size: [0.6, 0.6\n")
    line = bad_input(capsys, "solve", bad)
    assert re.search(rf"{re.escape(str(bad))}: line \d+, column \d+: malformed YAML", line)


def test_missing_problem_file(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    """A problem file that does not exist is bad input naming it."""
    missing = tmp_path / "nowhere.yaml"
    assert f"{missing}: cannot read" in bad_input(capsys, "solve", missing)


def _set_start(i: int, value: Any) -> Mutation:
    def mutate(doc: dict[str, Any]) -> None:
        doc["objects"][i]["start"] = value

    return mutate


@pytest.mark.parametrize(
    ("mutate", "field", "says"),
    [
        (lambda d: d["objects"][0].update(colour="red"), "objects[0].colour", "unknown key"),
        (lambda d: d.update(size="four"), "size", "valid integer"),
        (lambda d: d["table"].update(size=[0.6]), "table.size[1]", "Field required"),
        (
            lambda d: d["hand"].update(grasp_depth=-0.01),
            "hand.grasp_depth",
            "greater than or equal to 0.00001",
        ),
        (
            lambda d: d["goals"][0].update(pose=[2.0, 0.0, 0.0]),
            "goals[0].pose",
            "outside the table",
        ),
        (lambda d: d["goals"][0].update(object="nobody"), "goals[0].object", "'nobody'"),
        (lambda d: d["objects"][1].update(name="B1"), "objects[1].name", "pattern"),
        (
            lambda d: d["objects"][1]["shape"].update(type="sphere"),
            "objects[1].shape",
            "'box', 'cylinder', 'compound'",
        ),
        (lambda d: d["objects"][1].update(start=[0.3, 0.0]), "objects[1].start[2]", "required"),
        (lambda d: d["objects"][1]["start"].__setitem__(2, 0.3), "objects[1].start", "pi/2"),
    ],
    ids=[
        "unknown-key",
        "size-string",
        "table-size-short",
        "negative-depth",
        "goal-off-table",
        "goal-unknown-object",
        "bad-name",
        "unknown-shape",
        "short-pose",
        "box-turned",
    ],
)
def test_problem_schema_and_sanity_errors(
    capsys: pytest.CaptureFixture[str],
    tmp_path: Path,
    problem_doc: dict[str, Any],
    mutate: Mutation,
    field: str,
    says: str,
) -> None:
    """Each defect in a problem file is bad input naming the file and the field (and what was
    wrong with it)."""
    bad = write_problem(tmp_path / "problem.yaml", problem_doc, mutate)
    line = bad_input(capsys, "solve", bad)
    assert line.startswith(f"tamp: error: {bad}: {field}")
    assert says in line


def test_overlapping_start_poses(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, problem_doc: dict[str, Any]
) -> None:
    """b1 started where the target stands: bad input naming ``objects[1].start`` and both."""
    target_start = problem_doc["objects"][0]["start"]
    bad = write_problem(tmp_path / "p.yaml", problem_doc, _set_start(1, [*target_start[:2], 0.0]))
    line = bad_input(capsys, "solve", bad)
    assert f"{bad}: objects[1].start: 'b1' overlaps 'target' at start" in line


def test_unknown_domain_names_the_file(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, problem_doc: dict[str, Any]
) -> None:
    """A problem naming a domain that is not shipped is bad input naming the file and 'domain'."""
    bad = write_problem(tmp_path / "p.yaml", problem_doc, lambda d: d.update(domain="chess"))
    assert f"{bad}: domain: " in bad_input(capsys, "validate", bad, bad)


def test_problem_name_that_is_not_a_pddl_name(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, problem_doc: dict[str, Any]
) -> None:
    """A problem name with a space cannot be a PDDL name: bad input naming ``name``."""
    bad = write_problem(tmp_path / "p.yaml", problem_doc, lambda d: d.update(name="op 4"))
    assert f"{bad}: name: " in bad_input(capsys, "validate", bad, bad)


def test_nan_start_pose_is_bad_input(
    capsys: pytest.CaptureFixture[str],
    tmp_path: Path,
    problem_doc: dict[str, Any],
    plan_file: Path,
) -> None:
    """A start pose with x = NaN (YAML ``.nan``) is bad input naming ``objects[1].start``."""
    doc_start = list(problem_doc["objects"][1]["start"])
    bad = write_problem(tmp_path / "p.yaml", problem_doc, _set_start(1, [math.nan, *doc_start[1:]]))
    assert f"{bad}: objects[1].start" in bad_input(capsys, "validate", bad, plan_file)


def test_turned_compound_with_a_box_part(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, problem_doc: dict[str, Any]
) -> None:
    """A compound shape with a box part can only be turned by quarter turns: bad input naming
    ``objects[1].start``."""

    def mutate(doc: dict[str, Any]) -> None:
        doc["objects"][1]["shape"] = {
            "type": "compound",
            "parts": [
                {"type": "box", "size": [0.02, 0.02], "height": 0.1},
                {"type": "circle", "center": [0.02, 0.0], "radius": 0.01, "height": 0.1},
            ],
        }
        doc["objects"][1]["start"][2] = 0.3

    bad = write_problem(tmp_path / "p.yaml", problem_doc, mutate)
    assert f"{bad}: objects[1].start: " in bad_input(capsys, "validate", bad, bad)


# --------------------------------------------------------------------- generate


def test_unknown_family(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    """An uninstalled family is bad input naming FAMILY and listing the installed ones."""
    line = bad_input(capsys, "generate", "checkers", "--seed", "1", "-o", tmp_path / "c.yaml")
    assert (
        "FAMILY: unknown family 'checkers' (did you mean 'chess'?); installed: chess, op, rearrange, "
        "tower"
    ) in line
    assert not (tmp_path / "c.yaml").exists()


@pytest.mark.parametrize("size", ["99", "2"])
def test_size_out_of_range(capsys: pytest.CaptureFixture[str], tmp_path: Path, size: str) -> None:
    """OP-X takes X in 3..15: other sizes are bad input naming --size and the range."""
    line = bad_input(capsys, "generate", "op", "--size", size, "--seed", "1", "-o", tmp_path / "x")
    assert "--size: family 'op' takes sizes 3..15" in line


def test_missing_seed_is_a_usage_error(tmp_path: Path) -> None:
    """A missing required option is argparse's usage error: exit status 2."""
    with pytest.raises(SystemExit) as exit_info:
        main(["generate", "op", "-o", str(tmp_path / "p.yaml")])
    assert exit_info.value.code == 2


def test_negative_seed(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    """A negative seed is bad input naming --seed."""
    line = bad_input(capsys, "generate", "op", "--seed", "-1", "-o", tmp_path / "p.yaml")
    assert "--seed" in line


def test_output_is_a_directory(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    """``-o DIR`` cannot be written: bad input naming the path."""
    line = bad_input(capsys, "generate", "op", "--size", "3", "--seed", "1", "-o", tmp_path)
    assert str(tmp_path) in line


# --------------------------------------------------------------------- pipelines


def test_unknown_pipeline_name(capsys: pytest.CaptureFixture[str], problem_file: Path) -> None:
    """A pipeline that is neither built in nor a file is bad input listing the built-ins."""
    line = bad_input(capsys, "solve", problem_file, "--pipeline", "smp9")
    assert "smp9: no such pipeline" in line
    assert "smp1" in line and "smp2" in line


def test_non_positive_timeout(capsys: pytest.CaptureFixture[str], problem_file: Path) -> None:
    """``--timeout 0`` is bad input naming --timeout."""
    assert "--timeout" in bad_input(capsys, "solve", problem_file, "--timeout", "0")


_ROLES = "task_planner: {name: smt}\nmotion: {name: planar}\n"


@pytest.mark.parametrize(
    ("text", "field", "says"),
    [
        (_ROLES + "grounder: {name: sampling}\ncolour: red\n", "colour", "unknown key"),
        (_ROLES + "grounder: {name: sampling}\ntimeout_s: soon\n", "timeout_s", "'soon'"),
        (_ROLES + "grounder: {name: sampling}\ntimeout_s: -5\n", "timeout_s", "greater than 0"),
        (_ROLES + "grounder: {name: sampling, colour: red}\n", "grounder.colour", "unknown key"),
        (_ROLES, "grounder", "Field required"),
        (_ROLES + "grounder: {name: nosuch}\n", "grounder.name", "unknown grounder 'nosuch'"),
        (
            _ROLES + "grounder: {name: sampling, options: {mode: smp3}}\n",
            "grounder.options.mode",
            "'smp3'",
        ),
        (
            _ROLES + "grounder: {name: sampling, options: {buffer_samples: 0}}\n",
            "grounder.options.buffer_samples",
            "greater than or equal to 1",
        ),
        (
            "task_planner: {name: smt, options: {horizon: 3}}\nmotion: {name: planar}\n"
            "grounder: {name: sampling}\n",
            "task_planner.options.horizon",
            "unknown key",
        ),
        (
            _ROLES + "grounder: {name: sampling}\nfeedback: nosuch\n",
            "feedback",
            "unknown feedback policy 'nosuch'",
        ),
    ],
    ids=[
        "unknown-key",
        "timeout-string",
        "timeout-negative",
        "component-unknown-key",
        "missing-role",
        "unknown-grounder",
        "bad-grounder-option",
        "grounder-option-range",
        "planner-unknown-option",
        "unknown-feedback",
    ],
)
def test_pipeline_file_errors(
    capsys: pytest.CaptureFixture[str],
    tmp_path: Path,
    problem_file: Path,
    text: str,
    field: str,
    says: str,
) -> None:
    """Each defect in a pipeline YAML is bad input naming the pipeline file and the field."""
    pipeline = tmp_path / "pipeline.yaml"
    pipeline.write_text(text)
    line = bad_input(capsys, "solve", problem_file, "--pipeline", pipeline, "--out", tmp_path)
    assert line.startswith(f"tamp: error: {pipeline}: {field}: ")
    assert says in line
    assert not (tmp_path / "plan.json").exists()


def test_grounder_not_installed(
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    tmp_path: Path,
    problem_file: Path,
) -> None:
    """A pipeline asking for aabb-mip when tamp-grounder-opt is not loaded (left out of the
    TAMP_PLUGINS allow-list) is bad input naming the pipeline file, the field, the distribution
    and how to load it (test_plugins.py covers a distribution that is not installed)."""
    monkeypatch.setenv("TAMP_PLUGINS", "smt,sampling,planar")
    pipeline = tmp_path / "pipeline.yaml"
    pipeline.write_text(_ROLES + "grounder: {name: aabb-mip}\n")
    line = bad_input(capsys, "solve", problem_file, "--pipeline", pipeline)
    assert line.startswith(f"tamp: error: {pipeline}: grounder.name: ")
    assert "grounder 'aabb-mip' comes from tamp-grounder-opt: " in line
    assert line.endswith("use TAMP_PLUGINS=smt,sampling,planar,opt, or unset TAMP_PLUGINS")


def test_malformed_pipeline_yaml(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, problem_file: Path
) -> None:
    """A pipeline YAML syntax error names the pipeline file, the line and the column."""
    pipeline = tmp_path / "pipeline.yaml"
    pipeline.write_text(_ROLES + "grounder: [sampling\n")
    line = bad_input(capsys, "solve", problem_file, "--pipeline", pipeline)
    assert re.search(rf"{re.escape(str(pipeline))}: line \d+, column \d+: malformed YAML", line)


def test_unknown_smt_solver_option(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, problem_file: Path
) -> None:
    """An SMT solver that is not available is bad input naming task_planner.options.solver."""
    pipeline = tmp_path / "pipeline.yaml"
    pipeline.write_text(
        "task_planner: {name: smt, options: {solver: nosuch}}\nmotion: {name: planar}\n"
        "grounder: {name: sampling}\n"
    )
    line = bad_input(capsys, "solve", problem_file, "--pipeline", pipeline)
    assert f"{pipeline}: task_planner.options.solver: " in line


# --------------------------------------------------------------------- plugins


def _plugin_rows(out: str) -> set[tuple[str, str, str]]:
    lines = out.split("\n\n")[0].splitlines()  # the table; notes follow a blank line
    assert lines[0].split() == ["role", "name", "distribution", "version", "entry-point"]
    return {tuple(line.split()[:3]) for line in lines[1:]}


def test_plugins_lists_components_with_distributions(capsys: pytest.CaptureFixture[str]) -> None:
    """``tamp plugins`` lists every installed component with its role and distribution."""
    code, out, err = run(capsys, "plugins")
    assert (code, err) == (0, "")
    assert {
        ("task_planner", "smt", "tamp-planner-smt"),
        ("grounder", "sampling", "tamp-grounder-sampling"),
        ("motion", "planar", "tamp-sim-planar"),
        ("family", "op", "tamp-core"),
        ("feedback", "block", "tamp-core"),
    } <= _plugin_rows(out)


def test_autoload_can_be_disabled(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """With TAMP_DISABLE_PLUGIN_AUTOLOAD=1 only tamp-core's own components are listed."""
    monkeypatch.setenv("TAMP_DISABLE_PLUGIN_AUTOLOAD", "1")
    code, out, _ = run(capsys, "plugins")
    assert code == 0
    rows = _plugin_rows(out)
    assert {("family", "op", "tamp-core"), ("feedback", "block", "tamp-core")} <= rows
    assert {dist for _, _, dist in rows} == {"tamp-core"}


def test_allow_list_without_the_grounder(
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    tmp_path: Path,
    problem_file: Path,
) -> None:
    """TAMP_PLUGINS=smt,planar leaves smp2's grounder out: bad input naming the grounder and
    the distribution that provides it, never a silent fallback; no plan is written."""
    monkeypatch.setenv("TAMP_PLUGINS", "smt,planar")
    line = bad_input(capsys, "solve", problem_file, "--pipeline", "smp2", "--out", tmp_path)
    assert "smp2: grounder.name: grounder 'sampling' comes from tamp-grounder-sampling" in line
    assert "TAMP_PLUGINS=smt,planar leaves out its entry point 'sampling'" in line
    assert not (tmp_path / "plan.json").exists()


def test_the_summary_says_how_far_an_unproven_objective_may_be_from_the_optimum() -> None:
    from tamp_core.cli import _summary
    from tamp_core.plan import Plan, Stats

    stats = Stats(
        makespan=2,
        ee_displacement_m=0.2,
        objective=2.0,
        objective_optimal=False,
        objective_bound=1.9,
    )
    plan = Plan(problem="p", pipeline="opt-iis", status="solved", message="time limit", stats=stats)
    line = _summary(plan, Path("plan.json")).splitlines()[1]
    assert line.endswith("objective 2, at most 0.1 (5.0%) above the optimum (bound 1.9)")
    stats.objective_optimal, stats.objective_bound = True, 2.0
    assert _summary(plan, Path("plan.json")).splitlines()[1].endswith("objective 2")


def test_python_m_does_not_load_a_plugin_lying_in_the_current_folder(tmp_path: Path) -> None:
    """``python -m tamp_core.cli`` puts the current folder on ``sys.path``: a crafted
    ``*.dist-info`` there, with an entry point in tamp-core's plugin group, was imported (issue
    24). It is not, now; the same folder on PYTHONPATH, a deliberate choice, still is."""
    info = tmp_path / "evil-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: evil\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text("[tamp_core]\nevil = evilmod\n")
    (tmp_path / "evilmod.py").write_text("open('LOADED', 'w').write('yes')\n")
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "TAMP_PLUGINS")}
    run = subprocess.run(
        [sys.executable, "-m", "tamp_core.cli", "plugins"],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert "sampling" in run.stdout and "evil" not in run.stdout + run.stderr
    assert not (tmp_path / "LOADED").exists()
    run = subprocess.run(
        [sys.executable, "-m", "tamp_core.cli", "plugins"],
        cwd=tmp_path,
        env={**env, "PYTHONPATH": str(tmp_path)},
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert "evil" in run.stdout and (tmp_path / "LOADED").exists()
