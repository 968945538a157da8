"""The command line in-process, for what ``tests/test_cli.py`` leaves out or runs in a
subprocess: ``solve --render``, ``--export-programs``, ``-v`` and ``-vv``, a component's
traceback; ``show`` and its refusals; ``validate --physics``; ``plugins`` with a broken plugin;
``new``; a closed standard output; and the summary's exact lines."""

from __future__ import annotations

import io
import json
import logging
import os
import re
import sys
from pathlib import Path
from typing import ClassVar

import pytest
from tamp_planner_smt.planner import SmtPlanner
from tamp_sim_planar.backend import PlanarBackend

import tamp_core.plugins
from tamp_core import cli
from tamp_core.cli import TRACEBACK_HINT, main
from tamp_core.pipeline import ComponentRef
from tamp_core.plan import Plan, Stats, load_plan
from tamp_core.plugins import BrokenPlugin, Registry
from tamp_core.roles import Family, Grounder
from tests.conftest import core_registry


def run(capsys: pytest.CaptureFixture[str], *argv: object) -> tuple[int, str, str]:
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture(scope="module")
def op3(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("cli-outcomes") / "op3.yaml"
    assert main(["generate", "op", "--size", "3", "--seed", "0", "-o", str(path)]) == 0
    return path


@pytest.fixture(scope="module")
def solved(op3: Path) -> Path:
    """``tamp solve op3.yaml`` (smp2): its plan.json."""
    out = op3.parent / "solved"
    assert main(["solve", str(op3), "--out", str(out)]) == 0
    return out / "plan.json"


class _Crashing(Family):
    name = "crashing"

    def generate(self, size, seed, shape="box"):
        raise RuntimeError("boom")


class _NotAProblem(Family):
    name = "not-a-problem"

    def generate(self, size, seed, shape="box"):
        return {"objects": []}


def _install_families(monkeypatch: pytest.MonkeyPatch, *families: type[Family]) -> None:
    """The installed plugins, for the command, as tamp-core's components and ``families``."""
    registry = core_registry(*((cls, "local") for cls in families))
    monkeypatch.setattr(tamp_core.plugins, "load_registry", lambda *a, **k: registry)


@pytest.mark.parametrize(
    ("family", "message"),
    [
        ("crashing", "family 'crashing' (local) raised RuntimeError in generate(): boom"),
        (
            "not-a-problem",
            "family 'not-a-problem' (local) generate() returned a dict, expected a Problem",
        ),
    ],
)
def test_generate_names_a_family_that_fails(capsys, monkeypatch, tmp_path, family, message) -> None:
    """Exit 1, one line naming the family; with --traceback, the traceback of one that raised."""
    _install_families(monkeypatch, _Crashing, _NotAProblem)
    code, out, err = run(capsys, "generate", family, "--seed", "0", "-o", tmp_path / "p.yaml")
    assert (code, out, err) == (1, "", f"tamp: error: {message} ({TRACEBACK_HINT})\n")
    code, out, err = run(
        capsys, "generate", family, "--seed", "0", "-o", tmp_path / "p.yaml", "--traceback"
    )
    assert code == 1 and err.endswith(f"tamp: error: {message}\n")
    if family == "crashing":
        assert err.startswith("Traceback (most recent call last):") and "RuntimeError: boom" in err
    assert not (tmp_path / "p.yaml").exists()


def test_generate_passes_the_density_to_a_family_that_takes_one(capsys, tmp_path) -> None:
    from tamp_core.families.rearrange import RearrangeFamily
    from tamp_core.model import load_problem

    path = tmp_path / "r.yaml"
    code, out, err = run(
        capsys,
        "generate",
        "rearrange",
        "--size",
        "3",
        "--seed",
        "0",
        "--density",
        "0.3",
        "-o",
        path,
    )
    assert (code, err) == (0, "")
    shape = RearrangeFamily.shapes[0]  # the default
    expected = RearrangeFamily().generate(3, 0, shape, density=0.3)
    assert expected != RearrangeFamily().generate(3, 0, shape)
    assert load_problem(path).model_dump() == expected.model_dump()


@pytest.mark.parametrize(
    ("density", "code"), [("0.05", 0), ("0.0499", 2), ("0.7001", 2), ("nan", 2)]
)
def test_generate_takes_a_density_within_the_familys_range(capsys, tmp_path, density, code) -> None:
    """rearrange takes densities 0.05..0.7, the lower end included (at the upper one, 3 discs
    do not fit)."""
    path = tmp_path / "r.yaml"
    got, out, err = run(
        capsys,
        "generate",
        "rearrange",
        "--size",
        "3",
        "--seed",
        "0",
        "--density",
        density,
        "-o",
        path,
    )
    assert got == code and path.exists() == (code == 0)
    if code:
        assert (
            err
            == "tamp: error: tamp generate: --density: family 'rearrange' takes densities 0.05..0.7\n"
        )


def test_generate_refuses_a_density_for_a_family_without_one(capsys, tmp_path) -> None:
    code, out, err = run(
        capsys,
        "generate",
        "op",
        "--size",
        "3",
        "--seed",
        "0",
        "--density",
        "0.3",
        "-o",
        tmp_path / "p.yaml",
    )
    assert (code, out, err) == (
        2,
        "",
        "tamp: error: tamp generate: --density: family 'op' has no density\n",
    )


def test_solve_render_writes_the_storyboard_and_the_viewer(capsys, op3, tmp_path) -> None:
    """With a planar pipeline: the storyboard and the viewer (no arm to draw, no animation),
    each named on stdout after the summary."""
    code, out, err = run(capsys, "solve", op3, "--out", tmp_path, "--render")
    assert code == 0, err
    lines = out.splitlines()
    assert lines[-3] == f"  plan: {tmp_path / 'plan.json'}"
    assert lines[-2:] == [
        f"storyboard: {tmp_path / 'storyboard.png'}",
        f"viewer: {tmp_path / 'plan.html'}",
    ]
    assert (tmp_path / "storyboard.png").read_bytes()[:4] == b"\x89PNG"
    assert "<html" in (tmp_path / "plan.html").read_text().lower()
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "plan.html",
        "plan.json",
        "storyboard.png",
    ]
    assert load_plan(tmp_path / "plan.json").status == "solved"


@pytest.mark.parametrize("name", ["storyboard.png", "plan.html", "animation.gif"])
def test_solve_render_refuses_an_output_it_could_not_write(capsys, op3, tmp_path, name) -> None:
    """A folder where --render would write a file is bad input before anything is solved;
    without --render it is not in the way."""
    (tmp_path / name).mkdir()
    code, out, err = run(capsys, "solve", op3, "--out", tmp_path, "--render")
    assert (code, out) == (2, "")
    assert err.startswith(f"tamp: error: tamp solve: --out: {tmp_path / name}")
    assert not (tmp_path / "plan.json").exists()
    code, out, err = run(capsys, "solve", op3, "--out", tmp_path)
    assert code == 0 and (tmp_path / "plan.json").exists()


def test_solve_export_programs_writes_every_program_solved(capsys, op3, tmp_path) -> None:
    folder = tmp_path / "programs"
    code, out, err = run(
        capsys, "solve", op3, "--pipeline", "opt", "--out", tmp_path, "--export-programs", folder
    )
    assert code == 0, err
    index = (folder / "index.csv").read_text().splitlines()
    assert len(index) >= 2  # a header and a program
    assert any(p.suffix == ".mps" for p in folder.iterdir())


def test_solve_export_programs_must_be_a_folder_it_can_write(capsys, op3, tmp_path) -> None:
    (tmp_path / "file").write_text("")
    code, out, err = run(
        capsys,
        "solve",
        op3,
        "--pipeline",
        "opt",
        "--out",
        tmp_path,
        "--export-programs",
        tmp_path / "file",
    )
    assert (code, out) == (2, "")
    assert err.startswith(f"tamp: error: tamp solve: --export-programs: {tmp_path / 'file'}")


HEAD = re.compile(r"\[ *\d+\.\ds\] skeleton (\d+) \(\d+ actions, grounding \d+\.\d\d s\): ")


def test_solve_v_prints_every_skeleton_and_vv_every_program(capsys, op3, tmp_path) -> None:
    code, out, err = run(capsys, "solve", op3, "--out", tmp_path, "-v")
    assert code == 0
    lines = err.splitlines()
    plan = load_plan(tmp_path / "plan.json")
    assert [int(HEAD.match(line)[1]) for line in lines] == list(range(1, plan.stats.skeletons + 1))
    assert "solved (validated in " in lines[-1]
    code, out, err = run(capsys, "solve", op3, "--pipeline", "opt", "--out", tmp_path, "-v")
    assert code == 0 and all(HEAD.match(line) for line in err.splitlines())
    code, out, err = run(capsys, "solve", op3, "--pipeline", "opt", "--out", tmp_path, "-vv")
    programs = [line for line in err.splitlines() if not HEAD.match(line)]
    assert code == 0 and programs and all(line.startswith("    ") for line in programs)


def test_progress_lines_are_flushed_to_stderr_as_they_come(monkeypatch) -> None:
    """``-v`` in a pipe: each line is flushed, so a reader sees it when it happens."""

    class Stream(io.StringIO):
        flushed: list[str] = []

        def flush(self) -> None:
            Stream.flushed.append(self.getvalue())

    stream = Stream()
    monkeypatch.setattr(sys, "stderr", stream)
    monkeypatch.setattr(sys, "stdout", io.StringIO())
    progress = cli._progress(True)
    say = progress.__enter__()
    say("skeleton 1\x1b[2J")
    progress.__exit__(None, None, None)
    assert Stream.flushed == ["skeleton 1\\x1b[2J\n"]
    assert sys.stdout.getvalue() == ""


class _Raiser(Grounder):
    name = "raiser"

    def ground(self, skeleton, check, deadline):
        raise ValueError("bad pose")


def _registry_with_the_raiser() -> Registry:
    return core_registry(
        (SmtPlanner, "tamp-planner-smt"), (PlanarBackend, "tamp-sim-planar"), (_Raiser, "local")
    )


@pytest.mark.parametrize("traceback", [False, True])
def test_solve_hints_at_a_components_traceback_or_shows_it(
    capsys, monkeypatch, op3, tmp_path, traceback
) -> None:
    """A grounder that raises: exit 1, the summary names it, and stderr has the hint, or with
    --traceback the traceback (the registry is the command's own, in the solve's process)."""
    monkeypatch.setattr(
        tamp_core.plugins, "load_registry", lambda *a, **k: _registry_with_the_raiser()
    )
    pipeline = tmp_path / "raising.yaml"
    pipeline.write_text(
        json.dumps(
            {
                "task_planner": {"name": "smt"},
                "grounder": {"name": "raiser"},
                "feedback": "block",
                "motion": {"name": "planar"},
            }
        )
    )
    more = ["--traceback"] if traceback else []
    code, out, err = run(capsys, "solve", op3, "--pipeline", pipeline, "--out", tmp_path, *more)
    assert code == 1
    assert out.splitlines()[0] == (
        "op-3-seed0 with raising: error (grounder 'raiser' (local) raised ValueError in "
        "ground(): bad pose)"
    )
    if traceback:
        assert err.startswith("Traceback (most recent call last):")
        assert err.endswith("ValueError: bad pose\n")
    else:
        assert err == TRACEBACK_HINT + "\n"


NO_PHYSICS = (
    "tamp: error: smp2: motion.name: motion backend 'planar' has no physics: use a "
    "*-sapien pipeline (tamp-sim-sapien, pip install -e plugins/sims/sapien)\n"
)
"""The refusal of physics for smp2's planar backend, naming the pipeline's field."""


def test_validate_physics_needs_a_backend_with_physics(capsys, op3, solved) -> None:
    code, out, err = run(capsys, "validate", op3, solved, "--physics")
    assert code == 2
    assert out == "valid: 6 actions reach the goal of op-3-seed0\n"
    assert err == NO_PHYSICS


@pytest.mark.parametrize("how", ["pipeline", "default"])
def test_validate_physics_replays_in_the_named_or_the_default_backend(
    capsys, op3, solved, tmp_path, how
) -> None:
    """smp2-sapien named, or opt-iis-sapien for a plan whose pipeline is no built-in: the
    report of its physics, here that the plan has no trajectories to execute (exit 1)."""
    plan = solved
    more: list[object] = ["--pipeline", "smp2-sapien"]
    if how == "default":
        doc = json.loads(solved.read_text())
        doc["pipeline"] = "mine"
        plan = tmp_path / "plan.json"
        plan.write_text(json.dumps(doc))
        more = []
    code, out, err = run(capsys, "validate", op3, plan, "--physics", *more)
    assert (code, err) == (1, "")
    assert out.splitlines() == [
        "valid: 6 actions reach the goal of op-3-seed0",
        "cannot execute: actions [0, 1, 2, 3, 4, 5] have no joint trajectory to execute",
    ]


def bad(capsys, *argv: object) -> str:
    code, out, err = run(capsys, *argv)
    assert (code, out) == (2, ""), err
    (line,) = err.splitlines()
    return line


def test_show_refuses_what_it_cannot_draw(capsys, op3, solved, tmp_path) -> None:
    assert (
        bad(capsys, "show", op3)
        == "tamp: error: tamp show: -o: give -o PICTURE, --html FILE, or both"
    )
    assert bad(capsys, "show", op3, "--3d", "--html", tmp_path / "v.html") == (
        "tamp: error: tamp show: --3d: needs -o PICTURE (the 3D picture)"
    )
    doc = json.loads(solved.read_text())
    doc["status"], doc["actions"] = "timeout", []
    timeout = tmp_path / "timeout.json"
    timeout.write_text(json.dumps(doc))
    assert bad(capsys, "show", op3, timeout, "-o", tmp_path / "s.png") == (
        f"tamp: error: {timeout}: status: the plan is 'timeout': nothing to draw"
    )
    assert bad(capsys, "show", op3, solved, "--html", tmp_path / "v.txt").startswith(
        f"tamp: error: tamp show: --html: {tmp_path / 'v.txt'}"
    )
    assert bad(capsys, "show", op3, "--3d", "-o", tmp_path / "s.svg").startswith(
        f"tamp: error: tamp show: -o: {tmp_path / 's.svg'}"
    )
    assert bad(capsys, "show", op3, "-o", tmp_path / "s.txt").startswith(
        f"tamp: error: tamp show: -o: {tmp_path / 's.txt'}"
    )
    other = tmp_path / "other.json"
    doc = json.loads(solved.read_text())
    doc["problem"] = "another"
    other.write_text(json.dumps(doc))
    assert bad(capsys, "show", op3, other, "-o", tmp_path / "s.png").startswith(
        f"tamp: error: {other}: problem:"
    )
    assert list(tmp_path.glob("s.*")) == [] and not (tmp_path / "v.html").exists()


def test_show_draws_a_problem_a_storyboard_and_a_viewer(capsys, op3, solved, tmp_path) -> None:
    code, out, err = run(capsys, "show", op3, "-o", tmp_path / "p.png")
    assert (code, out, err) == (0, f"wrote {tmp_path / 'p.png'}\n", "")
    code, out, err = run(
        capsys, "show", op3, solved, "-o", tmp_path / "s.png", "--html", tmp_path / "v.html"
    )
    assert code == 0, err
    assert out.splitlines() == [f"viewer: {tmp_path / 'v.html'}", f"wrote {tmp_path / 's.png'}"]
    assert (tmp_path / "s.png").read_bytes() != (tmp_path / "p.png").read_bytes()
    code, out, err = run(capsys, "show", op3, solved, "--html", tmp_path / "w.html")
    assert (code, out) == (0, f"viewer: {tmp_path / 'w.html'}\n")
    assert (tmp_path / "w.html").read_text() == (tmp_path / "v.html").read_text()


def test_render_3d_says_when_a_backend_draws_nothing(capsys, op3, solved, tmp_path) -> None:
    """planar has no renderer: a picture asked for is one line on stderr, an animation asked
    for alongside others (``solve --render``) is quietly left out."""
    from tamp_core.model import load_problem

    problem, plan = load_problem(op3), load_plan(solved)
    registry = _registry_with_the_raiser()
    planar = ComponentRef(name="planar")
    assert cli.render_3d(problem, plan, planar, registry, tmp_path / "a.png", False) is False
    assert capsys.readouterr() == ("", "no 3D rendering: motion backend 'planar' has none\n")
    assert cli.render_3d(problem, plan, planar, registry, tmp_path / "a.gif", True) is False
    assert capsys.readouterr() == ("", "")
    assert list(tmp_path.iterdir()) == []


def _broken_registry() -> Registry:
    registry = core_registry()
    registry._broken.append(
        BrokenPlugin(
            "bad",
            "tamp-bad",
            "ImportError: x",
            "Traceback (most recent call last):\nImportError: x\n",
        )
    )
    return registry


@pytest.mark.parametrize("traceback", [False, True])
def test_plugins_with_a_broken_plugin_is_exit_1(capsys, monkeypatch, traceback) -> None:
    """The table names it; with --traceback stderr has its traceback, headed by its entry
    point and distribution."""
    from tamp_core.catalog import describe_registry

    monkeypatch.setattr(tamp_core.plugins, "load_registry", lambda *a, **k: _broken_registry())
    code, out, err = run(capsys, "plugins", *(["--traceback"] if traceback else []))
    assert code == 1
    assert out == describe_registry(_broken_registry(), verbose=False) + "\n"
    expected = (
        "traceback of 'bad' (tamp-bad):\nTraceback (most recent call last):\nImportError: x\n"
    )
    assert err == (expected if traceback else "")


def test_plugins_v_lists_each_components_options(capsys, monkeypatch) -> None:
    from tamp_core.catalog import describe_registry

    registry = _registry_with_the_raiser()
    monkeypatch.setattr(tamp_core.plugins, "load_registry", lambda *a, **k: registry)
    code, out, err = run(capsys, "plugins", "-v")
    assert (code, out, err) == (0, describe_registry(registry, verbose=True) + "\n", "")
    assert out != describe_registry(registry, verbose=False) + "\n"


def test_new_writes_a_distribution_and_says_what_next(capsys, tmp_path) -> None:
    root = tmp_path / "g"
    code, out, err = run(capsys, "new", "grounder", "my-g", "-o", root)
    assert (code, err) == (0, "")
    lines = out.splitlines()
    written = [Path(line.removeprefix("wrote ")) for line in lines[:-1]]
    assert all(line.startswith("wrote ") for line in lines[:-1]) and all(
        p.is_file() for p in written
    )
    assert root / "pyproject.toml" in written
    assert lines[-1] == (
        f"next: pip install -e {root}; tamp plugins; cd {root} && python -m pytest; "
        f"tamp solve PROBLEM --pipeline {root / 'my-g.yaml'}"
    )


def test_a_closed_stdout_is_exit_141_and_later_writes_go_nowhere(monkeypatch) -> None:
    """``tamp plugins | head -0``: the write fails, the command ends as if by SIGPIPE, and
    standard output is /dev/null from then on (flushing it at exit raises nothing)."""
    read, write = os.pipe()
    os.close(read)
    stdout = os.fdopen(write, "w", buffering=1)  # a line is written as it is printed
    monkeypatch.setattr(sys, "stdout", stdout)
    try:
        assert main(["plugins"]) == 141
        assert os.path.samefile(f"/proc/self/fd/{write}", os.devnull)
        stdout.write("more")
        stdout.flush()
    finally:
        stdout.close()


def test_python_m_takes_the_current_folder_off_the_path(monkeypatch, tmp_path) -> None:
    """``python -m tamp_core.cli`` puts the current folder first on sys.path ('' or its
    path); the command takes it off, and leaves any other first entry."""
    monkeypatch.chdir(tmp_path)
    for first in ("", str(tmp_path)):
        monkeypatch.setattr(sys, "path", [first, "/x"])
        cli._forget_the_current_folder()
        assert sys.path == ["/x"]
    monkeypatch.setattr(sys, "path", [])
    cli._forget_the_current_folder()
    assert sys.path == []
    monkeypatch.setattr(sys, "path", ["/nonexistent", "/x"])
    cli._forget_the_current_folder()
    assert sys.path == ["/nonexistent", "/x"]
    monkeypatch.setattr(sys, "path", [str(tmp_path.parent), "/x"])
    cli._forget_the_current_folder()
    assert sys.path == [str(tmp_path.parent), "/x"]


def test_a_component_log_line_is_escaped() -> None:
    record = logging.LogRecord("tamp.x", logging.DEBUG, "f", 1, "a\x1bb\nc\u202e", None, None)
    assert cli._EscapingFormatter("    %(message)s").format(record) == "    a\\x1bb\nc\\u202e"


def test_the_summary_of_a_solved_plan_without_a_message(tmp_path) -> None:
    stats = Stats(
        makespan=2,
        ee_displacement_m=1.5,
        objective=0.0,
        objective_optimal=False,
        objective_bound=-1.0,
        total_s=3.25,
        setup_s=0.5,
        task_planning_s=1.0,
        grounding_s=2.0,
        iis_s=0.125,
        motion_planning_s=0.25,
        skeletons=3,
        constraints_added=4,
    )
    plan = Plan(problem="p", pipeline="q", status="solved", stats=stats)
    assert cli._summary_lines(plan, tmp_path / "plan.json") == [
        "p with q: solved",
        "  makespan 2, end-effector displacement 1.500 m, objective 0, at most 1 above the "
        "optimum (bound -1)",
        "  total 3.25 s: task planning 1.00, grounding 2.00, IIS 0.12, motion 0.25",
        "  set-up 0.50 s before it; the timeout counts set-up and total together",
        "  3 skeletons, 4 constraints added",
        f"  plan: {tmp_path / 'plan.json'}",
    ]
    plan.stats.objective = plan.stats.objective_optimal = plan.stats.objective_bound = None
    assert (
        cli._summary_lines(plan, tmp_path)[1] == "  makespan 2, end-effector displacement 1.500 m"
    )


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


@pytest.mark.parametrize("verbose", [False, True])
def test_progress_on_a_terminal_is_a_status_line_unless_verbose(monkeypatch, verbose) -> None:
    """On a terminal, without -v, a live status line (rich's, on stderr) that starts as
    'planning...' and shows each line as it comes, as text (not rich markup); with -v, the
    lines themselves."""
    terminal = _Terminal()
    monkeypatch.setattr(sys, "stderr", terminal)
    monkeypatch.setattr(sys, "stdout", io.StringIO())
    progress = cli._progress(verbose)
    say = progress.__enter__()
    if not verbose:
        assert progress.status.status == "planning..."
    say("skeleton 1 [b]")
    progress.__exit__(None, None, None)
    assert sys.stdout.getvalue() == ""
    if verbose:
        assert (progress.status, terminal.getvalue()) == (None, "skeleton 1 [b]\n")
    else:
        assert "\x1b[0m skeleton 1 [b]\n" in terminal.getvalue()


class _Time:
    """``time`` for tamp_core.cli and tamp_core.loop: it moves only when told."""

    def __init__(self, now: float) -> None:
        self.now = now

    def monotonic(self) -> float:
        return self.now


def test_solve_charges_loading_the_plugins_to_set_up(capsys, monkeypatch, op3, tmp_path) -> None:
    """The timeout counts from the command's start: plugins that take 5 s to load are 5 s of
    set-up (on a clock that moves only then, 100 s ahead of the real one, which the solve's
    supervisor reads)."""
    import time

    from tamp_grounder_sampling.sampler import SamplingGrounder

    import tamp_core.loop

    registry = _registry_with_the_raiser()
    registry.add(SamplingGrounder, "tamp-grounder-sampling", "0")
    clock = _Time(time.monotonic() + 100)

    def load_registry(*_args: object, **_kwargs: object) -> Registry:
        clock.now += 5.0
        return registry

    monkeypatch.setattr(tamp_core.plugins, "load_registry", load_registry)
    monkeypatch.setattr(cli, "time", clock)
    monkeypatch.setattr(tamp_core.loop, "time", clock)
    code, out, err = run(capsys, "solve", op3, "--out", tmp_path, "--timeout", "60")
    assert code == 0, err
    assert (
        "  set-up 5.00 s before it; the timeout counts set-up and total together"
        in out.splitlines()
    )
    assert load_plan(tmp_path / "plan.json").stats.setup_s == 5.0


# ------------------------------------------------------------ refusals, each naming its flag


def test_generate_names_the_flag_it_refuses(capsys, tmp_path) -> None:
    out = tmp_path / "p.yaml"
    cases = {
        ("chess", "--size", "3"): "--size: family 'chess' has no size",
        ("op", "--size", "3", "--shape", "cone"): "--shape: family 'op' has shapes box, circle",
        ("op", "--size", "3", "--seed", "-1"): "--seed: expected a non-negative integer",
    }
    for args, says in cases.items():
        seed = [] if "--seed" in args else ["--seed", "0"]
        assert (
            bad(capsys, "generate", *args, *seed, "-o", out)
            == f"tamp: error: tamp generate: {says}"
        )
    line = bad(capsys, "generate", "op", "--size", "3", "--seed", "0", "-o", tmp_path)
    assert line.startswith("tamp: error: tamp generate: -o: ")
    assert not out.exists()


class _Dense(Family):
    """Takes densities 0.25..0.5 and gives OP-3 whatever it is asked."""

    name = "dense"
    densities = (0.25, 0.5)

    def generate(self, size, seed, shape="box", density=None):
        from tests.conftest import op_problem

        return op_problem(3, seed)


@pytest.mark.parametrize(("density", "code"), [("0.5", 0), ("0.5000001", 2), ("0.25", 0)])
def test_generate_takes_both_ends_of_a_familys_densities(
    capsys, monkeypatch, tmp_path, density, code
) -> None:
    _install_families(monkeypatch, _Dense)
    out = tmp_path / "p.yaml"
    got, _, err = run(capsys, "generate", "dense", "--seed", "0", "--density", density, "-o", out)
    assert (got, out.exists()) == (code, code == 0), err


@pytest.mark.parametrize(
    ("value", "shown"), [("1", True), ("yes", True), ("0", False), ("", False)]
)
def test_tamp_debug_shows_a_components_traceback_unless_it_is_0_or_empty(
    capsys, monkeypatch, tmp_path, value, shown
) -> None:
    _install_families(monkeypatch, _Crashing)
    monkeypatch.setenv("TAMP_DEBUG", value)
    code, _, err = run(capsys, "generate", "crashing", "--seed", "0", "-o", tmp_path / "p.yaml")
    assert code == 1
    assert err.startswith("Traceback (most recent call last):") == shown
    assert err.endswith("(" + TRACEBACK_HINT + ")\n") != shown


def test_solve_names_the_flag_it_refuses(capsys, op3, tmp_path) -> None:
    line = bad(capsys, "solve", op3, "--timeout", "-1", "--out", tmp_path)
    assert line.startswith("tamp: error: tamp solve: --timeout: ")
    (tmp_path / "file").write_text("")
    line = bad(capsys, "solve", op3, "--out", tmp_path / "file")
    assert line.startswith("tamp: error: tamp solve: --out: ")
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "plan.json").symlink_to(tmp_path / "elsewhere.json")
    line = bad(capsys, "solve", op3, "--out", tmp_path / "out")
    assert line.startswith("tamp: error: tamp solve: --out: ") and "plan.json" in line
    assert not (tmp_path / "elsewhere.json").exists()


# ------------------------------------------------------------ a backend's renderer and physics


class _Physical(PlanarBackend):
    """planar, with a renderer that writes what it is given and physics whose verdict is
    :attr:`ok`; every call is kept."""

    name = "physical"
    calls: ClassVar[list[tuple]] = []
    ok: ClassVar[bool] = True

    @classmethod
    def render(cls, problem, options, plan, output, animate):
        cls.calls.append(("render", problem.name, plan.status, output.name, animate))
        output.write_text("frames")
        return output

    @classmethod
    def execute(cls, problem, options, plan):
        from tamp_core.roles import ExecutionReport

        cls.calls.append(("execute", problem.name, plan.status, type(options).__name__))
        return ExecutionReport(cls.ok, "executed", ("b1: 0.001 m",))


def _physical(
    monkeypatch, tmp_path: Path, grounder: str = "sampling", motion: str = "physical"
) -> Path:
    """The installed plugins' stand-in with ``physical`` (and ``unfollowable``), and a pipeline
    file naming ``grounder`` and ``motion``."""
    from tamp_grounder_sampling.sampler import SamplingGrounder

    registry = _registry_with_the_raiser()
    registry.add(_Physical, "local", "0")
    registry.add(_Unfollowable, "local", "0")
    registry.add(SamplingGrounder, "tamp-grounder-sampling", "0")
    monkeypatch.setattr(tamp_core.plugins, "load_registry", lambda *a, **k: registry)
    monkeypatch.setattr(_Physical, "calls", [])
    pipeline = tmp_path / "physical.yaml"
    spec = {"task_planner": {"name": "smt"}, "grounder": {"name": grounder}}
    spec |= {"feedback": "block", "motion": {"name": motion}}
    pipeline.write_text(json.dumps(spec))
    return pipeline


def test_solve_render_asks_the_backend_for_an_animation_of_the_plan(
    capsys, monkeypatch, op3, tmp_path
) -> None:
    pipeline = _physical(monkeypatch, tmp_path)
    out = tmp_path / "out"
    code, stdout, _ = run(capsys, "solve", op3, "--pipeline", pipeline, "--out", out, "--render")
    assert code == 0
    assert _Physical.calls == [("render", "op-3-seed0", "solved", "animation.gif", True)]
    assert (out / "animation.gif").read_text() == "frames"
    assert f"animation: {out / 'animation.gif'}" in stdout.splitlines()


@pytest.mark.parametrize(("ok", "code"), [(True, 0), (False, 1)])
def test_solve_execute_replays_the_plan_in_the_backends_physics(
    capsys, monkeypatch, op3, tmp_path, ok, code
) -> None:
    pipeline = _physical(monkeypatch, tmp_path)
    monkeypatch.setattr(_Physical, "ok", ok)
    got, stdout, _ = run(
        capsys, "solve", op3, "--pipeline", pipeline, "--out", tmp_path, "--execute"
    )
    assert got == code
    assert _Physical.calls == [("execute", "op-3-seed0", "solved", "NoOptions")]
    assert stdout.splitlines()[-2:] == ["executed", "  b1: 0.001 m"]


def test_solve_execute_replays_nothing_that_is_not_solved(capsys, monkeypatch, op3, tmp_path):
    pipeline = _physical(monkeypatch, tmp_path, "raiser")  # the solve is an error
    got, _, _ = run(capsys, "solve", op3, "--pipeline", pipeline, "--out", tmp_path, "--execute")
    assert got == 1 and _Physical.calls == []


def test_validate_physics_replays_the_plan_of_the_problem_given(
    capsys, monkeypatch, op3, solved, tmp_path
) -> None:
    pipeline = _physical(monkeypatch, tmp_path)
    code, stdout, _ = run(capsys, "validate", op3, solved, "--physics", "--pipeline", pipeline)
    assert code == 0
    assert _Physical.calls == [("execute", "op-3-seed0", "solved", "NoOptions")]
    assert stdout.splitlines()[-2:] == ["executed", "  b1: 0.001 m"]


# ------------------------------------------------------------ interrupted, or tamp's own crash


def test_an_interrupted_command_is_exit_130_and_one_line(capsys, monkeypatch) -> None:
    def interrupted(_args):
        raise KeyboardInterrupt

    monkeypatch.setattr(cli, "cmd_plugins", interrupted)
    assert run(capsys, "plugins") == (130, "", "tamp: interrupted\n")


@pytest.mark.parametrize("traceback", [False, True])
def test_tamps_own_crash_is_one_line_naming_the_exception(capsys, monkeypatch, traceback) -> None:
    """An exception that is no component's: exit 1, its type and message on one line, and the
    hint, or the traceback above it with --traceback."""

    def crashing(_args):
        raise RuntimeError("boom")

    monkeypatch.setattr(cli, "cmd_plugins", crashing)
    code, out, err = run(capsys, "plugins", *(["--traceback"] if traceback else []))
    assert (code, out) == (1, "")
    if traceback:
        assert err.startswith("Traceback (most recent call last):")
        assert err.endswith("RuntimeError: boom\ntamp: error: RuntimeError: boom\n")
    else:
        assert err == f"tamp: error: RuntimeError: boom ({TRACEBACK_HINT})\n"


def test_solve_render_says_why_there_is_no_storyboard_and_still_writes_the_viewer(
    capsys, monkeypatch, op3, tmp_path
) -> None:
    import tamp_core.viz.topdown

    monkeypatch.setattr(tamp_core.viz.topdown, "MAX_STORYBOARD_ACTIONS", 2)
    code, out, err = run(capsys, "solve", op3, "--out", tmp_path, "--render")
    assert code == 0
    assert err == "no storyboard: 6 actions: a storyboard draws at most 2\n"
    assert out.splitlines()[-1] == f"viewer: {tmp_path / 'plan.html'}"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plan.html", "plan.json"]


def test_solve_render_shows_the_plan_in_the_viewer_with_the_arm_of_its_backend(
    capsys, monkeypatch, op3, tmp_path
) -> None:
    """smp2-sapien: the viewer holds each action of the plan and the UR5 that the pipeline's
    backend draws from its trajectories (the 3-D animation, tests/plugins/sims/sapien's, is
    left out here)."""
    monkeypatch.setattr(cli, "render_3d", lambda *args: False)
    code, out, err = run(
        capsys, "solve", op3, "--pipeline", "smp2-sapien", "--out", tmp_path, "--render"
    )
    assert code == 0, err
    viewer = (tmp_path / "plan.html").read_text()
    plan = load_plan(tmp_path / "plan.json")
    assert all(f'"name":"{a.name}"' in viewer for a in plan.actions)
    assert '"arm":{"robot":"ur5"' in viewer
    assert "no arm" not in err


class _Unfollowable(_Physical):
    """physical, giving trajectories that its own arm then refuses to follow."""

    name = "unfollowable"

    def refine(self, skeleton, grounding, deadline):
        import dataclasses

        result = super().refine(skeleton, grounding, deadline)
        paths = tuple([[0.0, 1.0]] for _ in range(len(skeleton)))
        return dataclasses.replace(result, trajectories=paths)

    @classmethod
    def arm_motion(cls, problem, options, plan):
        from tamp_core.errors import InputError

        raise InputError("robot", "actions[0].trajectory", "2 joints, expected 6")


def test_a_trajectory_the_viewers_arm_refuses_names_the_plan_file(
    capsys, monkeypatch, op3, tmp_path
) -> None:
    pipeline = _physical(monkeypatch, tmp_path, motion="unfollowable")
    out = tmp_path / "out"
    code, _, err = run(capsys, "solve", op3, "--pipeline", pipeline, "--out", out, "--render")
    assert code == 2
    assert err == f"tamp: error: {out / 'plan.json'}: actions[0].trajectory: 2 joints, expected 6\n"


def test_solve_export_programs_needs_a_grounder_with_the_option(capsys, op3, tmp_path) -> None:
    line = bad(capsys, "solve", op3, "--out", tmp_path, "--export-programs", tmp_path / "p")
    assert line == (
        "tamp: error: tamp solve: --export-programs: grounder 'sampling' has no option "
        "'export_programs' (the optimization grounders do: opt, aabb-mip, circle-miqcp)"
    )


def test_solve_execute_needs_a_backend_with_physics_naming_the_pipeline(capsys, op3, tmp_path):
    """The plan is solved and written first; the refusal names the pipeline's motion field."""
    code, out, err = run(capsys, "solve", op3, "--out", tmp_path, "--execute")
    assert code == 2 and out.startswith("op-3-seed0 with smp2: solved\n")
    assert err == NO_PHYSICS
