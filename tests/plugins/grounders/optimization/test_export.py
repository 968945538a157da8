"""``--export-programs``: every program solved, on disk, the same program when read back."""

from __future__ import annotations

import csv
import logging
import re
import time

import pyomo.environ as pyo
import pytest
from tamp_grounder_opt.backends.highs import quiet_highs
from tamp_grounder_opt.backends.program import START_SUFFIX, from_file, read_start
from tamp_grounder_opt.backends.solve import make_solver
from tamp_grounder_opt.grounder import AabbMipGrounder, OptOptions
from tamp_grounder_opt.tools import compare
from tamp_grounder_opt.tools.export import INDEX, ProgramExport

from tamp_core.cli import main
from tamp_core.domains import ground
from tamp_core.grounding import GroundingStatus
from tamp_core.skeleton import Skeleton
from tests.plugins.grounders.optimization.test_grounder import TOY_PLAN, cramped

NAME = re.compile(r"s(\d{3})-n(\d{3})-a(\d+)-(guess|proof|table|relax|iis|polish)-(min|feas)\.mps")


def _index(folder):
    with (folder / INDEX).open() as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    out = tmp_path_factory.mktemp("solve")
    problem = out / "op.yaml"
    assert main(["generate", "op", "--size", "5", "--seed", "1", "-o", str(problem)]) == 0
    args = ["solve", str(problem), "--pipeline", "opt-iis", "--out", str(out)]
    assert main([*args, "--export-programs", str(out / "programs")]) == 0
    return out


def test_every_program_solved_is_written_and_indexed(exported):
    import json

    folder = exported / "programs"
    rows = _index(folder)
    assert rows and sorted(folder.glob("*.mps")) == sorted(folder / r["file"] for r in rows)
    assert all((folder / r["file"]).with_suffix(".lp").exists() for r in rows)
    for r in rows:
        skeleton, solve, actions, kind, sense = NAME.fullmatch(r["file"]).groups()
        assert (int(skeleton), int(actions), kind, sense) == (
            int(r["skeleton"]),
            int(r["actions"]),
            r["kind"],
            r["sense"],
        )
        lp = from_file(folder / r["file"])
        assert lp.shape == (int(r["rows"]), int(r["variables"]))
        assert int(lp.binaries().sum()) == int(r["binaries"])
    plan = json.loads((exported / "plan.json").read_text())
    last = [r for r in rows if r["skeleton"] == rows[-1]["skeleton"]]
    assert int(last[0]["actions"]) == len(plan["actions"]) and last[-1]["status"] == "optimal"


def test_the_files_are_the_programs_solved(exported):
    """Re-solved from its file, each program of the final skeleton has the answer the
    grounder had: the same optimum, or infeasible (a guess too cheap)."""
    folder = exported / "programs"
    final = compare.programs(folder, final=True)
    rows = {r["file"]: r for r in _index(folder)}
    assert any(rows[path.name]["status"] == "optimal" for path in final)
    for path in final:
        outcome = compare.highs(path, 60)
        if rows[path.name]["status"] == "infeasible":
            assert outcome.status == "infeasible"
            continue
        assert outcome.objective == pytest.approx(float(rows[path.name]["objective"]), abs=1e-7)


def test_a_proof_is_written_with_the_start_it_is_solved_from(exported):
    """OP-5 seed 1's proof starts from the incumbent: its ``.mst`` gives a value to integer
    columns of the program only, and each solver started from it reaches the same optimum."""
    folder = exported / "programs"
    rows = {r["file"]: r for r in _index(folder)}
    starts = sorted(folder.glob("*" + START_SUFFIX))
    assert starts, "no program was solved from a start"
    for start_file in starts:
        path = start_file.with_suffix(".mps")
        lp = from_file(path)
        start = read_start(start_file)
        assert start and set(start) <= lp.integer_names()
        optimum = float(rows[path.name]["objective"])
        for name in ("highs", "highs-defaults", "scip", "gurobi"):
            result = compare.SOLVERS[name](path, 60, start)
            if result.status != "skipped":
                assert result.objective == pytest.approx(optimum, abs=1e-7)


@pytest.mark.parametrize(
    "line,expected",
    [("b(0)\n", "line 2: expected 'name value'"), ("nobody 1\n", "not integer variables")],
)
def test_a_bad_start_file_is_one_line_of_error(exported, tmp_path, capsys, line, expected):
    import shutil

    folder = tmp_path / "programs"
    shutil.copytree(exported / "programs", folder)
    start_file = sorted(folder.glob("*" + START_SUFFIX))[0]
    start_file.write_text("# MIP start\n" + line)
    program = start_file.with_suffix(".mps").name
    assert compare.main([str(folder), program, "--solvers", "highs"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"compare: error: {start_file}") and expected in err
    assert len(err.splitlines()) == 1
    assert compare.main([str(folder), program, "--solvers", "highs", "--no-starts"]) == 0


def test_compare_prints_one_row_per_program(exported, capsys):
    folder = exported / "programs"
    solvers = "highs,highs-defaults,scip,cpsat"
    assert compare.main([str(folder), "--final", "--solvers", solvers]) == 0
    table = capsys.readouterr().out.splitlines()
    assert table[0].startswith("| program |") and "CP-SAT, 2 workers" in table[0]
    assert "HiGHS's defaults, 1 thread" in table[0]
    assert len(table) == 2 + len(compare.programs(folder, final=True))
    assert "!" not in "\n".join(table) and "error" not in "\n".join(table)


def _scheduler_threads() -> int:
    """The threads of HiGHS's process-wide scheduler, once a default run has sized it."""
    h = quiet_highs()
    h.addVar(0.0, 1.0)
    h.run()
    return h.getThreadSchedulerNumThreads()


def test_compare_leaves_the_highs_scheduler_to_the_next_run(exported):
    """HiGHS sizes one thread scheduler per process at its first run and keeps it. Compare's
    one-thread solve used to leave its scheduler behind: a grounding later in the same process
    then searched on one thread, on another path (one OP-3 outer-approximation grounding took
    276 s instead of 9 s in the test suite). After compare, a default run is sized as in a
    fresh process."""
    import highspy

    highspy.Highs.resetGlobalScheduler(True)
    fresh = _scheduler_threads()
    program = compare.programs(exported / "programs", final=True)[0]
    assert compare.highs(program, 30).status == "optimal"
    assert _scheduler_threads() == fresh


def test_iis_checks_are_exported_as_feasibility_programs(tmp_path):
    problem = cramped()
    options = OptOptions(solver="highs", objective="l1", export_programs=str(tmp_path))
    g = AabbMipGrounder(problem, ground(problem), options, 0)
    result = g.ground(Skeleton.from_actions(g.task, TOY_PLAN), None, time.monotonic() + 1e9)
    assert result.status == GroundingStatus.INFEASIBLE
    checks = [r for r in _index(tmp_path) if r["kind"] == "iis"]
    assert checks and all(r["sense"] == "feas" for r in checks)
    assert {r["status"] for r in checks} == {"optimal", "infeasible"}


def test_a_quadratic_program_is_written_as_lp(tmp_path):
    m = pyo.ConcreteModel()
    m.x = pyo.Var(bounds=(0, 1))
    m.c = pyo.Constraint(expr=m.x**2 >= 0.25)
    m.objective = pyo.Objective(expr=m.x**2)
    export = ProgramExport(tmp_path)
    export.start(2)
    outcome = export.run("table", make_solver("scip"), "scip", m, time.monotonic() + 60)
    assert outcome.status == "optimal"  # x = 0.5: min x^2 subject to x^2 >= 0.25
    assert outcome.objective == pytest.approx(0.25, abs=1e-6)
    (row,) = _index(tmp_path)
    assert row["file"] == "s001-n001-a2-table-min.lp" and (tmp_path / row["file"]).exists()
    assert (row["variables"], row["rows"]) == ("1", "1")


def test_export_programs_needs_an_optimization_grounder(tmp_path, capsys):
    problem = tmp_path / "op.yaml"
    assert main(["generate", "op", "--size", "3", "--seed", "0", "-o", str(problem)]) == 0
    args = ["solve", str(problem), "--pipeline", "smp2", "--out", str(tmp_path)]
    assert main([*args, "--export-programs", str(tmp_path / "p")]) == 2
    err = capsys.readouterr().err.strip()
    assert err == (
        "tamp: error: tamp solve: --export-programs: grounder 'sampling' has no option "
        "'export_programs' (the optimization grounders do: opt, aabb-mip, circle-miqcp)"
    )


PROGRAM_LINE = re.compile(
    r"    (\w+) program, (\w+) \((\d+) variables, (\d+) rows[^)]*\): (\w+)( [-\d.e+]+)?"
)


def test_vv_prints_every_program_solved(tmp_path, capsys):
    """``tamp solve -vv`` prints a line per program the grounder solves, on stderr: the same
    programs, in the same order, as the export writes (its kind, solver, size and answer);
    ``-v`` prints none of them, and stdout is the summary either way."""
    problem = tmp_path / "op.yaml"
    assert main(["generate", "op", "--size", "5", "--seed", "2", "-o", str(problem)]) == 0
    capsys.readouterr()
    args = ["solve", str(problem), "--pipeline", "opt-iis"]
    assert main([*args, "--out", str(tmp_path / "a"), "-v"]) == 0
    quiet = capsys.readouterr()
    assert not PROGRAM_LINE.search(quiet.err)
    programs = tmp_path / "programs"
    assert (
        main([*args, "--out", str(tmp_path / "b"), "-vv", "--export-programs", str(programs)]) == 0
    )
    loud = capsys.readouterr()
    # stdout: the same summary, nothing logged there
    assert loud.out.splitlines()[0] == quiet.out.splitlines()[0]
    assert not PROGRAM_LINE.search(loud.out)
    lines = [m.groups() for m in map(PROGRAM_LINE.match, loud.err.splitlines()) if m]
    index = _index(programs)
    assert len(lines) == len(index) > 0
    for (kind, solver, variables, rows, status, objective), row in zip(lines, index, strict=True):
        assert (kind, solver, status) == (row["kind"], row["solver"], row["status"])
        assert (int(variables), int(rows)) == (int(row["variables"]), int(row["rows"]))
        if objective is not None:
            assert float(objective) == pytest.approx(float(row["objective"]), rel=1e-5)
    assert not logging.getLogger("tamp").handlers  # the CLI's handler is gone again


# --------------------------------------------------------------------- issue 24: crash-safe


def test_the_export_folder_must_not_be_a_symlink(tmp_path):
    """A symlinked folder (or one that is a file) is the option's error, nothing written."""
    from tamp_core.roles import OptionError

    (tmp_path / "real").mkdir()
    (tmp_path / "link").symlink_to(tmp_path / "real")
    with pytest.raises(OptionError, match="symlink") as err:
        ProgramExport(tmp_path / "link")
    assert err.value.option == "export_programs"
    (tmp_path / "afile").write_text("")
    with pytest.raises(OptionError, match="is a file, not a folder"):
        ProgramExport(tmp_path / "afile")
    assert list((tmp_path / "real").iterdir()) == []


def test_a_symlinked_index_or_program_is_refused_and_its_target_untouched(tmp_path):
    from tamp_core.errors import InputError

    precious = tmp_path / "precious.txt"
    precious.write_text("precious\n")
    folder = tmp_path / "programs"
    folder.mkdir()
    (folder / INDEX).symlink_to(precious)
    with pytest.raises(InputError, match="symlink"):
        ProgramExport(folder)
    (folder / INDEX).unlink()
    export = ProgramExport(folder)
    export.start(2)
    (folder / "s001-n001-a2-table-min.lp").symlink_to(precious)
    m = pyo.ConcreteModel()
    m.x = pyo.Var(bounds=(0, 1))
    m.c = pyo.Constraint(expr=m.x**2 >= 0.25)
    m.objective = pyo.Objective(expr=m.x**2)
    with pytest.raises(InputError, match="symlink"):
        export.run("table", make_solver("scip"), "scip", m, time.monotonic() + 60)
    assert precious.read_text() == "precious\n"


def test_the_index_is_replaced_whole_at_each_row(exported):
    """Each row rewrites ``index.csv`` as a new file renamed onto the old one: a kill leaves
    complete rows only. No temporary file is left by a run that ends."""
    folder = exported / "programs"
    text = (folder / INDEX).read_text()
    assert text.endswith("\n") and all(len(row) == 12 for row in csv.reader(text.splitlines()))
    assert sorted(p.name for p in folder.iterdir() if p.name.startswith(".")) == []
