"""Regression tests of issue 11: each bad input that once gave a traceback, a hang or a silent
acceptance, run through the ``tamp`` command as the issue reproduced it.

The property every test checks is the contract of ``docs/reliability.md``: bad input is exit 2
and one line of at most 300 characters on stderr, naming the file and the field; never a
traceback. The letters are the issue's (A-J); the smaller gaps follow.
"""

from __future__ import annotations

import json
import math
import subprocess
import time
from pathlib import Path
from typing import Any

import pytest
import yaml

from tamp_core.cli import main
from tests.installed import tamp_command

MAX_LINE = 300


def bad_input(capsys: pytest.CaptureFixture[str], *argv: object) -> str:
    """Run ``tamp ARGV`` in-process; require exit 2 and one short stderr line; return it."""
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    assert code == 2, f"exit {code}\nstdout: {out[:2000]}\nstderr: {err[:2000]}"
    lines = err.strip().splitlines()
    assert len(lines) == 1, err[:2000]
    assert lines[0].startswith("tamp: error: ")
    assert len(lines[0]) <= MAX_LINE, lines[0]
    return lines[0]


@pytest.fixture(scope="module")
def workdir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("reliability")


@pytest.fixture(scope="module")
def problem_file(workdir: Path) -> Path:
    path = workdir / "problem.yaml"
    assert main(["generate", "op", "--size", "4", "--seed", "7", "-o", str(path)]) == 0
    return path


@pytest.fixture(scope="module")
def plan_file(workdir: Path, problem_file: Path) -> Path:
    out = workdir / "solved"
    assert main(["solve", str(problem_file), "--pipeline", "smp2", "--out", str(out)]) == 0
    return out / "plan.json"


@pytest.fixture
def problem_text(problem_file: Path) -> str:
    return problem_file.read_text()


@pytest.fixture
def plan_doc(plan_file: Path) -> dict[str, Any]:
    return json.loads(plan_file.read_text())


PIPELINE = "task_planner: {name: smt}\ngrounder: {name: sampling}\nmotion: {name: planar}\n"


# --------------------------------------------------------------------- A: not UTF-8


@pytest.mark.parametrize("kind", ["problem", "plan", "pipeline"])
def test_a_file_that_is_not_utf8(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, problem_file: Path, plan_file: Path, kind
) -> None:
    """``printf 'name: caf\\xe9'``: a Latin-1 byte in any input is one line naming the file and
    where the byte is, not a UnicodeDecodeError."""
    bad = tmp_path / f"bad.{ {'plan': 'json'}.get(kind, 'yaml') }"
    bad.write_bytes(b"name: caf\xe9\n" if kind != "plan" else b'{"problem": "caf\xe9"}')
    argv = {
        "problem": ["validate", bad, plan_file],
        "plan": ["validate", problem_file, bad],
        "pipeline": ["solve", problem_file, "--pipeline", bad, "--out", tmp_path],
    }[kind]
    line = bad_input(capsys, *argv)
    assert f"{bad}: line 1, column " in line
    assert "not UTF-8" in line


# --------------------------------------------------------------------- B: huge integers


def test_b_integer_beyond_the_digit_limit_in_a_problem(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, problem_text: str, plan_file: Path
) -> None:
    """A seed of 5000 digits is refused naming the field, not "Exceeds the limit (4300 digits)"."""
    bad = tmp_path / "p.yaml"
    bad.write_text(problem_text.replace("seed: 7", "seed: " + "9" * 5000))
    line = bad_input(capsys, "validate", bad, plan_file)
    assert f"{bad}: seed: " in line and "5000 digits" in line


def test_b_integer_beyond_the_digit_limit_in_a_pose(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, problem_text: str, plan_file: Path
) -> None:
    doc = yaml.safe_load(problem_text)
    doc["objects"][1]["start"][0] = 123456789
    bad = tmp_path / "p.yaml"
    bad.write_text(yaml.safe_dump(doc).replace("123456789", "1" * 4400))
    assert f"{bad}: objects[1].start[0]: " in bad_input(capsys, "validate", bad, plan_file)


def test_b_integer_beyond_the_digit_limit_in_a_plan(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, problem_file: Path, plan_doc: dict
) -> None:
    bad = tmp_path / "plan.json"
    plan_doc["stats"]["skeletons"] = 123456789
    bad.write_text(json.dumps(plan_doc).replace("123456789", "9" * 5000))
    line = bad_input(capsys, "validate", problem_file, bad)
    assert f"{bad}: stats.skeletons: " in line and "5000 digits" in line


# --------------------------------------------------------------------- C: domain symbols

SYMBOLS = ("goal", "start", "buffer", "item", "location", "at", "holding", "handempty", "pick")


@pytest.mark.parametrize("name", SYMBOLS)
def test_c_object_named_after_a_domain_symbol(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, problem_text: str, name: str
) -> None:
    """An object named ``goal`` (or any other symbol of the domain) is supported: the solve
    writes a plan in the problem's own names, and ``tamp validate`` accepts it."""
    doc = yaml.safe_load(problem_text)
    doc["objects"][1]["name"] = name
    problem = tmp_path / "p.yaml"
    problem.write_text(yaml.safe_dump(doc))
    assert main(["solve", str(problem), "--pipeline", "smp2", "--out", str(tmp_path)]) == 0
    plan = json.loads((tmp_path / "plan.json").read_text())
    assert name in {a["object"] for a in plan["actions"]}
    assert f"pick({name})" in {a["name"] for a in plan["actions"]}
    assert main(["validate", str(problem), str(tmp_path / "plan.json")]) == 0
    assert "Traceback" not in capsys.readouterr().err


def test_c_tower_objects_named_after_tower_symbols(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    """The tower domain's own symbols as object names, in a stack the plan must take apart
    (``clear`` on ``on``) and as an obstacle (``stack``): solved with opt-iis and valid."""
    from tamp_core.families.tower import TowerFamily

    doc = TowerFamily().generate(None, 3).model_dump(mode="json", exclude_none=True)
    rename = {"o4": "on", "o5": "clear", "o1": "stack"}
    for o in doc["objects"]:
        o["name"] = rename.get(o["name"], o["name"])
        if "on" in o:
            o["on"] = rename.get(o["on"], o["on"])
    path = tmp_path / "tower.yaml"
    path.write_text(yaml.safe_dump(doc))
    assert main(["solve", str(path), "--pipeline", "opt-iis", "--out", str(tmp_path)]) == 0
    plan = json.loads((tmp_path / "plan.json").read_text())
    assert "pick(stack)" in [a["name"] for a in plan["actions"]]
    assert main(["validate", str(path), str(tmp_path / "plan.json")]) == 0
    capsys.readouterr()


# --------------------------------------------------------------------- D: deep JSON


def test_d_deeply_nested_plan_json(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, problem_file: Path
) -> None:
    """200,000 nested arrays are refused as too deep, not with a RecursionError."""
    bad = tmp_path / "deep.json"
    bad.write_text("[" * 200_000 + "]" * 200_000)
    assert "nested" in bad_input(capsys, "validate", problem_file, bad)


def test_d_nested_a_little_less_deeply(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, problem_file: Path, plan_doc: dict
) -> None:
    """Nesting within the interpreter's recursion limit but beyond any format's depth, in a
    field: refused naming the file."""
    plan_doc["message"] = json.loads("[" * 500 + "]" * 500)
    bad = tmp_path / "deep.json"
    bad.write_text(json.dumps(plan_doc))
    assert f"{bad}: message" in bad_input(capsys, "validate", problem_file, bad)


# --------------------------------------------------------------------- E: output paths


@pytest.fixture
def a_file(tmp_path: Path) -> Path:
    path = tmp_path / "afile"
    path.write_text("not a folder")
    return path


def test_e_generate_output_under_a_file(capsys, a_file: Path) -> None:
    line = bad_input(
        capsys, "generate", "op", "--size", "3", "--seed", "1", "-o", a_file / "x.yaml"
    )
    assert "-o" in line and str(a_file) in line


def test_e_solve_out_is_an_existing_file(
    capsys, monkeypatch, a_file: Path, problem_file: Path
) -> None:
    """``--out FILE`` fails at once, before the solve (it used to fail after it): a solve that
    would fail the test is never called."""
    import tamp_core.loop

    def solve_supervised(*_args, **_kwargs):
        raise AssertionError("solved before --out was checked")

    monkeypatch.setattr(tamp_core.loop, "solve_supervised", solve_supervised)
    line = bad_input(capsys, "solve", problem_file, "--pipeline", "smp2", "--out", a_file)
    assert "--out" in line and str(a_file) in line


def test_e_solve_out_under_a_file(capsys, a_file: Path, problem_file: Path) -> None:
    line = bad_input(capsys, "solve", problem_file, "--out", a_file / "sub" / "dir")
    assert "--out" in line


def test_e_solve_out_in_an_uncreatable_folder(capsys, problem_file: Path) -> None:
    line = bad_input(capsys, "solve", problem_file, "--out", "/proc/no/such/folder")
    assert "--out" in line and "/proc/no/such/folder" in line


def test_e_show_unknown_image_format(capsys, tmp_path: Path, problem_file: Path) -> None:
    line = bad_input(capsys, "show", problem_file, "-o", tmp_path / "x.xyz")
    assert "-o" in line and ".png" in line
    assert not (tmp_path / "x.xyz").exists()


def test_e_show_output_under_a_file(capsys, a_file: Path, problem_file: Path) -> None:
    assert "-o" in bad_input(capsys, "show", problem_file, "-o", a_file / "x.png")


def test_e_bench_out_under_a_file(capsys, a_file: Path) -> None:
    line = bad_input(
        capsys, "bench", "--suite", "op-3", "--methods", "smp2", "--trials", "1",
        "--timeout", "5", "--out", a_file / "bench",
    )  # fmt: skip
    assert "--out" in line


# --------------------------------------------------------------------- F: non-finite timeouts


@pytest.mark.parametrize("value", ["nan", "inf", "-inf", "1e300"])
def test_f_solve_timeout_must_be_finite(capsys, tmp_path: Path, problem_file: Path, value) -> None:
    line = bad_input(capsys, "solve", problem_file, f"--timeout={value}", "--out", tmp_path)
    assert "--timeout" in line
    assert not (tmp_path / "plan.json").exists()


@pytest.mark.parametrize("value", [".inf", ".nan", "1e300"])
def test_f_pipeline_timeout_must_be_finite(capsys, tmp_path: Path, problem_file: Path, value):
    pipeline = tmp_path / "pipeline.yaml"
    pipeline.write_text(PIPELINE + f"timeout_s: {value}\n")
    line = bad_input(capsys, "solve", problem_file, "--pipeline", pipeline, "--out", tmp_path)
    assert f"{pipeline}: timeout_s: " in line


@pytest.mark.parametrize("value", ["nan", "inf"])
def test_f_bench_timeout_must_be_finite(capsys, tmp_path: Path, value: str) -> None:
    line = bad_input(
        capsys, "bench", "--suite", "op-3", "--methods", "smp2", "--trials", "1",
        "--timeout", value, "--out", tmp_path / "bench",
    )  # fmt: skip
    assert "--timeout" in line


# --------------------------------------------------------------------- G: alias bombs


def _bomb(levels: int) -> str:
    lines = ["x0: &a0 [lol, lol, lol, lol, lol, lol, lol, lol, lol]"]
    for i in range(1, levels + 1):
        lines.append(f"x{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 9) + "]")
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize("field", ["name", "start"])
def test_g_alias_bomb(capsys, tmp_path: Path, problem_text: str, plan_file: Path, field: str):
    """A 9-level billion-laughs bomb (a few hundred bytes, 387 million strings expanded) in
    ``name:`` or in a start pose is refused at once with a short message."""
    doc = yaml.safe_load(problem_text)
    lines = problem_text.splitlines()
    if field == "name":
        text = _bomb(9) + "\n".join(line for line in lines if not line.startswith("name:"))
        text += "\nname: *a9\n"
    else:
        start = doc["objects"][1]["start"]
        flow = yaml.safe_dump(start, default_flow_style=True).strip()
        text = _bomb(9) + problem_text.replace(f"start: {flow}", "start: *a9", 1)
        assert text != _bomb(9) + problem_text
    bad = tmp_path / "bomb.yaml"
    bad.write_text(text)
    started = time.process_time()  # CPU time: what expanding the bomb would take
    line = bad_input(capsys, "validate", bad, plan_file)
    assert time.process_time() - started < 2.0
    assert str(bad) in line and "alias" in line


def test_g_recursive_alias(capsys, tmp_path: Path, plan_file: Path) -> None:
    bad = tmp_path / "loop.yaml"
    bad.write_text("name: &a [*a]\n")
    assert str(bad) in bad_input(capsys, "validate", bad, plan_file)


# --------------------------------------------------------------------- H: large files


def test_h_file_over_the_size_limit(capsys, monkeypatch, tmp_path: Path, plan_file: Path):
    """A 50 MB problem is refused for its size (1 MB for YAML) without being parsed, or even
    read whole: the YAML loader is never made, and the reader asks for 1 MB and a byte."""
    import tamp_core.files

    def never(*_args, **_kwargs):
        raise AssertionError("the YAML parser was started on a file over the size limit")

    asked: list[int] = []
    real_open = Path.open

    def spied_open(self, *args, **kwargs):
        f = real_open(self, *args, **kwargs)
        if self == bad:
            real_read = f.read
            f.read = lambda size=-1: asked.append(size) or real_read(size)
        return f

    monkeypatch.setattr(tamp_core.files, "_Loader", never)
    monkeypatch.setattr(Path, "open", spied_open)
    bad = tmp_path / "big.yaml"
    with real_open(bad, "w") as f:
        f.write("name: ")
        f.write("a" * 50_000_000)
    line = bad_input(capsys, "validate", bad, plan_file)
    assert f"{bad}: larger than 1 MB" in line
    assert asked == [tamp_core.files.MAX_YAML_BYTES + 1]


def test_h_long_value_is_not_echoed_in_full(
    capsys, tmp_path: Path, problem_text: str, plan_file: Path
) -> None:
    """A name of 900 kB (YAML files are at most 1 MB) is rejected quickly and its echo is cut:
    the line stays under 300 characters."""
    bad = tmp_path / "long.yaml"
    bad.write_text(problem_text.replace("name: op-4-seed7", "name: " + "a b" * 300_000))
    started = time.process_time()  # CPU time, whatever else runs on the machine
    line = bad_input(capsys, "validate", bad, plan_file)
    assert f"{bad}: name: " in line
    assert time.process_time() - started < 5.0


def test_h_long_unknown_key_is_cut(capsys, tmp_path: Path, problem_text: str, plan_file: Path):
    bad = tmp_path / "key.yaml"
    bad.write_text(problem_text + "? " + "k" * 100_000 + "\n: 1\n")  # an explicit long key
    assert "unknown key" in bad_input(capsys, "validate", bad, plan_file)


# --------------------------------------------------------------------- smaller gaps


def test_generate_op_without_size(capsys, tmp_path: Path) -> None:
    """``tamp generate op`` needs ``--size``: the error says which sizes (it used to make 3)."""
    line = bad_input(capsys, "generate", "op", "--seed", "1", "-o", tmp_path / "p.yaml")
    assert "--size" in line and "takes sizes 3.." in line
    assert not (tmp_path / "p.yaml").exists()


@pytest.mark.parametrize(
    ("old", "new", "field"),
    [
        ("seed: 7", 'seed: "7"', "seed"),
        ("size: 4", "size: true", "size"),
        ("grasp_depth: 0.02", "grasp_depth: true", "hand.grasp_depth"),
        ("grasp_depth: 0.02", "grasp_depth: '0.02'", "hand.grasp_depth"),
    ],
    ids=["string-seed", "bool-size", "bool-depth", "string-depth"],
)
def test_types_are_strict_as_the_schema(
    capsys, tmp_path: Path, problem_text: str, plan_file: Path, old: str, new: str, field: str
) -> None:
    """``"3"`` is not 3 and ``true`` is not 1.0: the JSON Schema says integer or number."""
    bad = tmp_path / "p.yaml"
    assert old in problem_text
    bad.write_text(problem_text.replace(old, new, 1))
    assert f"{bad}: {field}: " in bad_input(capsys, "validate", bad, plan_file)


def test_numbers_written_as_ints_or_in_exponent_form_stay_valid(
    capsys, tmp_path: Path, problem_text: str, plan_file: Path
) -> None:
    """The schema says number: ``0`` and ``2e-2`` (YAML 1.2 floats) are numbers."""
    text = problem_text.replace("grasp_depth: 0.02", "grasp_depth: 2e-2")
    text = text.replace("base: [0.0, 0.0, 0.0]", "base: [0, 0, 0]")
    good = tmp_path / "p.yaml"
    good.write_text(text)
    assert main(["validate", str(good), str(plan_file)]) == 0
    capsys.readouterr()


def test_plan_types_are_strict(capsys, tmp_path: Path, problem_file: Path, plan_doc: dict):
    plan_doc["actions"][0]["step"] = "0"
    bad = tmp_path / "plan.json"
    bad.write_text(json.dumps(plan_doc))
    assert f"{bad}: actions[0].step: " in bad_input(capsys, "validate", problem_file, bad)


def test_pipeline_types_are_strict(capsys, tmp_path: Path, problem_file: Path) -> None:
    pipeline = tmp_path / "pipeline.yaml"
    pipeline.write_text(
        "task_planner: {name: smt, options: {max_horizon: '12'}}\n"
        "grounder: {name: sampling}\nmotion: {name: planar}\n"
    )
    line = bad_input(capsys, "solve", problem_file, "--pipeline", pipeline, "--out", tmp_path)
    assert f"{pipeline}: task_planner.options.max_horizon: " in line


@pytest.mark.parametrize("kind", ["problem", "pipeline"])
def test_duplicate_yaml_keys(
    capsys, tmp_path: Path, problem_file: Path, problem_text: str, plan_file: Path, kind: str
) -> None:
    """A key given twice is refused (the last one used to win silently)."""
    bad = tmp_path / "dup.yaml"
    if kind == "problem":
        bad.write_text(problem_text + "name: other\n")
        line = bad_input(capsys, "validate", bad, plan_file)
    else:
        bad.write_text(PIPELINE + "seed: 1\nseed: 2\n")
        line = bad_input(capsys, "solve", problem_file, "--pipeline", bad, "--out", tmp_path)
    assert "duplicate key" in line and str(bad) in line


def test_duplicate_json_keys(capsys, tmp_path: Path, problem_file: Path, plan_file: Path):
    text = plan_file.read_text().replace('"status": "solved"', '"status": "solved", "status": "x"')
    bad = tmp_path / "plan.json"
    bad.write_text(text)
    assert "duplicate key 'status'" in bad_input(capsys, "validate", problem_file, bad)


def test_show_plan_of_another_problem(capsys, tmp_path: Path, plan_file: Path) -> None:
    """``tamp show`` refuses a plan made for another problem, as ``tamp validate`` does."""
    other = tmp_path / "other.yaml"
    assert main(["generate", "op", "--size", "4", "--seed", "8", "-o", str(other)]) == 0
    line = bad_input(capsys, "show", other, plan_file, "-o", tmp_path / "x.png")
    assert f"{plan_file}: problem: " in line
    assert not (tmp_path / "x.png").exists()


@pytest.mark.parametrize("stat", ["total_s", "skeletons", "makespan", "ee_displacement_m"])
def test_negative_stats_are_invalid(capsys, tmp_path, problem_file: Path, plan_doc, stat: str):
    plan_doc["stats"][stat] = -1
    bad = tmp_path / "plan.json"
    bad.write_text(json.dumps(plan_doc))
    assert f"{bad}: stats.{stat}: " in bad_input(capsys, "validate", problem_file, bad)


def test_min_horizon_above_max_horizon(capsys, tmp_path: Path, problem_file: Path) -> None:
    """A planner asked for horizons 12..5 is bad input, not "infeasible"."""
    pipeline = tmp_path / "pipeline.yaml"
    pipeline.write_text(
        "task_planner: {name: smt, options: {min_horizon: 12, max_horizon: 5}}\n"
        "grounder: {name: sampling}\nmotion: {name: planar}\n"
    )
    line = bad_input(capsys, "solve", problem_file, "--pipeline", pipeline, "--out", tmp_path)
    assert f"{pipeline}: task_planner.options.min_horizon: " in line
    assert not (tmp_path / "plan.json").exists()


def test_closed_stdout_is_not_a_traceback(tmp_path: Path, problem_file: Path) -> None:
    """``tamp solve ... | head -1``: the reader goes away; the command ends without a
    BrokenPipeError traceback, with exit 141 (as a process ended by SIGPIPE), its plan
    written."""
    proc = subprocess.Popen(
        [tamp_command(), "solve", str(problem_file), "--out", str(tmp_path)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    assert proc.stdout is not None
    proc.stdout.close()  # nobody reads: the first print hits a broken pipe
    _, err = proc.communicate(timeout=120)
    assert b"Traceback" not in err, err.decode()
    assert proc.returncode == 141, err.decode()
    assert json.loads((tmp_path / "plan.json").read_text())["status"] == "solved"


def test_nan_json_constant_in_a_plan(capsys, tmp_path: Path, problem_file: Path, plan_doc):
    plan_doc["stats"]["total_s"] = math.inf
    bad = tmp_path / "plan.json"
    bad.write_text(json.dumps(plan_doc))  # writes Infinity, which is not JSON
    assert f"{bad}: stats.total_s: " in bad_input(capsys, "validate", problem_file, bad)


# --------------------------------------------------------------------- found by the fuzz suite


@pytest.mark.parametrize(
    ("field", "change", "says"),
    [
        (
            "object_pose",
            lambda a: a["object_pose"].__setitem__(2, a["object_pose"][2] + 0.3),
            "pi/2",
        ),
        ("object", lambda a: a.update(object="zzz"), "no object named 'zzz'"),
    ],
    ids=["box-turned", "unknown-object"],
)
def test_show_refuses_a_plan_it_cannot_draw(
    capsys, tmp_path: Path, problem_file: Path, plan_doc: dict, field: str, change, says: str
) -> None:
    """A storyboard draws the poses a plan records: a box recorded turned by 0.3, or an action
    on an object the problem does not have, is bad input naming the action (it was a
    ValueError from the drawing)."""
    change(plan_doc["actions"][1])
    bad = tmp_path / "plan.json"
    bad.write_text(json.dumps(plan_doc))
    line = bad_input(capsys, "show", problem_file, bad, "-o", tmp_path / "s.png")
    assert f"{bad}: actions[1].{field}: " in line and says in line


def test_show_refuses_a_storyboard_too_long_to_draw(
    capsys, tmp_path: Path, problem_file: Path, plan_doc: dict
) -> None:
    """One panel per action: 200 actions would be a picture of 16 x 200 inches."""
    plan_doc["actions"] = plan_doc["actions"] * 25
    bad = tmp_path / "plan.json"
    bad.write_text(json.dumps(plan_doc))
    line = bad_input(capsys, "show", problem_file, bad, "-o", tmp_path / "s.png")
    assert f"{bad}: actions: " in line and "at most 30" in line


# --------------------------------------------------------------------- issue 24: outputs
# Every output is checked before the work (a symlink at the path, a folder that cannot be
# written in) and written whole, never through a symlink (tests/test_files_writes.py).


def refused_before_the_work(capsys: pytest.CaptureFixture[str], *argv: object) -> str:
    """:func:`bad_input`, and nothing on stdout: no summary, no "wrote", so no work done."""
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    assert (code, out) == (2, ""), f"exit {code}\nstdout: {out[:2000]}\nstderr: {err[:2000]}"
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("tamp: error: "), err[:2000]
    assert len(lines[0]) <= MAX_LINE, lines[0]
    return lines[0]


@pytest.fixture
def precious(tmp_path: Path) -> Path:
    """A file outside every output folder, which a symlink points to."""
    path = tmp_path / "elsewhere" / "precious.txt"
    path.parent.mkdir()
    path.write_text("precious\n")
    return path


def test_solve_refuses_a_symlinked_plan_json(
    capsys, tmp_path: Path, problem_file: Path, precious: Path
) -> None:
    """``--out DIR`` with ``DIR/plan.json`` a symlink: exit 2 before the solve, the target
    untouched (it used to be overwritten with the plan)."""
    out = tmp_path / "out"
    out.mkdir()
    (out / "plan.json").symlink_to(precious)
    line = refused_before_the_work(
        capsys, "solve", problem_file, "--pipeline", "smp2", "--out", out
    )
    assert "tamp solve: --out: " in line and "symlink" in line
    assert precious.read_text() == "precious\n"
    assert [p.name for p in out.iterdir()] == ["plan.json"] and (out / "plan.json").is_symlink()


def test_solve_through_a_dangling_link_creates_nothing_outside(
    capsys, tmp_path: Path, problem_file: Path
) -> None:
    outside = tmp_path / "elsewhere" / "made.json"
    outside.parent.mkdir()
    out = tmp_path / "out"
    out.mkdir()
    (out / "plan.json").symlink_to(outside)
    line = refused_before_the_work(capsys, "solve", problem_file, "--out", out)
    assert "--out" in line and "symlink" in line
    assert list(outside.parent.iterdir()) == []


def test_solve_refuses_a_symlinked_out_folder(capsys, tmp_path: Path, problem_file: Path):
    (tmp_path / "real").mkdir()
    (tmp_path / "link").symlink_to(tmp_path / "real")
    line = refused_before_the_work(capsys, "solve", problem_file, "--out", tmp_path / "link")
    assert "tamp solve: --out: " in line and "symlink" in line
    assert list((tmp_path / "real").iterdir()) == []


def test_export_programs_refuses_a_symlinked_folder(capsys, tmp_path: Path, problem_file: Path):
    (tmp_path / "real").mkdir()
    (tmp_path / "link").symlink_to(tmp_path / "real")
    argv = ["solve", problem_file, "--pipeline", "opt", "--out", tmp_path / "out"]
    line = refused_before_the_work(capsys, *argv, "--export-programs", tmp_path / "link")
    assert "tamp solve: --export-programs: " in line and "symlink" in line
    assert list((tmp_path / "real").iterdir()) == []
    assert not (tmp_path / "out" / "plan.json").exists()


@pytest.mark.parametrize("command", ["generate", "show"])
def test_o_refuses_a_symlink(
    capsys, tmp_path: Path, problem_file: Path, precious: Path, command: str
) -> None:
    link = tmp_path / ("p.yaml" if command == "generate" else "p.png")
    link.symlink_to(precious)
    if command == "generate":
        argv = ["generate", "op", "--size", "3", "--seed", "1", "-o", link]
    else:
        argv = ["show", problem_file, "-o", link]
    line = refused_before_the_work(capsys, *argv)
    assert f"tamp {command}: -o: " in line and "symlink" in line
    assert precious.read_text() == "precious\n" and link.is_symlink()


def test_solve_into_a_folder_that_cannot_be_written(
    capsys, tmp_path: Path, problem_file: Path
) -> None:
    """A read-only ``--out`` is exit 2 before the solve (it failed only after the solve)."""
    from tests.test_files_writes import unwritable_folder

    folder = unwritable_folder(tmp_path)
    line = refused_before_the_work(capsys, "solve", problem_file, "--out", folder)
    assert f"tamp solve: --out: cannot write in the folder {folder}" in line
    argv = ["solve", problem_file, "--pipeline", "opt", "--out", tmp_path / "out"]
    line = refused_before_the_work(capsys, *argv, "--export-programs", folder)
    assert "tamp solve: --export-programs: cannot write in the folder" in line
    assert not (tmp_path / "out" / "plan.json").exists()


@pytest.mark.parametrize("command", ["generate", "show"])
def test_o_into_a_folder_that_cannot_be_written(
    capsys, tmp_path: Path, problem_file: Path, command: str
) -> None:
    """``tamp show -o`` into a read-only folder was an OSError, exit 1, after the drawing."""
    from tests.test_files_writes import unwritable_folder

    folder = unwritable_folder(tmp_path)
    if command == "generate":
        argv = ["generate", "op", "--size", "3", "--seed", "1", "-o", folder / "p.yaml"]
    else:
        argv = ["show", problem_file, "-o", folder / "p.png"]
    line = refused_before_the_work(capsys, *argv)
    assert f"tamp {command}: -o: cannot write in the folder {folder}" in line
