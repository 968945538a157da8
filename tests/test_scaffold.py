"""``tamp new KIND NAME``: a plugin distribution that installs, is listed, passes its own tests
and ``mypy --strict``, and solves with its pipeline, as generated."""

from __future__ import annotations

import os
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

from tamp_core.cli import main
from tamp_core.errors import InputError
from tamp_core.scaffold import new_plugin


def test_it_writes_a_distribution_with_every_placeholder_filled(tmp_path: Path):
    written = new_plugin("grounder", "my-lattice", tmp_path / "d")
    names = sorted(str(p.relative_to(tmp_path / "d")) for p in written)
    assert names == [
        "README.md",
        "my-lattice.yaml",
        "pyproject.toml",
        "tamp_my_lattice_grounder/__init__.py",
        "tamp_my_lattice_grounder/grounder.py",
        "tamp_my_lattice_grounder/py.typed",
        "tests/test_tamp_my_lattice_grounder.py",
    ]
    for path in written:
        assert "{{" not in path.read_text(), path
    pyproject = (tmp_path / "d" / "pyproject.toml").read_text()
    assert '[project.entry-points.tamp_core]\nmy-lattice = "tamp_my_lattice_grounder"' in pyproject
    grounder = (tmp_path / "d" / "tamp_my_lattice_grounder" / "grounder.py").read_text()
    assert "class MyLatticeGrounder(Grounder[MyLatticeOptions]):" in grounder


@pytest.mark.parametrize(
    ("kind", "name", "field", "message"),
    [
        (
            "planner",
            "x",
            "KIND",
            "unknown kind 'planner'; choose one of grounder, motion, task-planner",
        ),
        ("grounder", "My_Lattice", "NAME", "'My_Lattice' is no component name"),
        ("grounder", "2d", "NAME", "a letter first"),
        ("grounder", "a" * 41, "NAME", "at most 40 characters"),
        ("grounder", "sampling", "NAME", "the shipped grounder of tamp-grounder-sampling"),
        ("motion", "planar", "NAME", "the shipped motion backend of tamp-sim-planar"),
        ("task-planner", "smt", "NAME", "the shipped task planner of tamp-planner-smt"),
    ],
)
def test_bad_input_names_the_argument(tmp_path: Path, kind, name, field, message):
    with pytest.raises(InputError) as err:
        new_plugin(kind, name, tmp_path / "d")
    assert err.value.field == field and message in err.value.message
    assert not (tmp_path / "d").exists()


def test_a_folder_in_use_is_refused_and_left_alone(tmp_path: Path, capsys):
    (tmp_path / "d").mkdir()
    (tmp_path / "d" / "mine.txt").write_text("keep")
    assert main(["new", "grounder", "lattice", "--out", str(tmp_path / "d")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("tamp: error: tamp new: --out: ") and "already exists" in err
    assert sorted(p.name for p in (tmp_path / "d").iterdir()) == ["mine.txt"]


def test_the_command_writes_into_the_current_folder_by_default(tmp_path: Path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["new", "motion", "edgy"]) == 0
    out = capsys.readouterr().out
    assert "wrote tamp-edgy-backend/tamp_edgy_backend/backend.py" in out
    assert "next: pip install -e tamp-edgy-backend" in out
    assert (tmp_path / "tamp-edgy-backend" / "edgy.yaml").is_file()


def _venv(root: Path) -> Path:
    """A new virtual environment that sees this one's packages (tamp-core and its plugins,
    pytest, mypy) through a .pth file, so that what is installed into it stays out of ours."""
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(root)], check=True)
    python = root / "bin" / "python"
    query = "import sysconfig; print(sysconfig.get_paths()['purelib'])"
    site = subprocess.run([python, "-c", query], capture_output=True, text=True, check=True)
    ours = sysconfig.get_paths()["purelib"]
    Path(site.stdout.strip(), "_outer.pth").write_text(f"import site; site.addsitedir({ours!r})\n")
    return python


def _run(python: Path, *args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PIP_DISABLE_PIP_VERSION_CHECK": "1", "PYTHONDONTWRITEBYTECODE": "1"}
    env.pop("TAMP_PLUGINS", None)
    return subprocess.run([python, *args], cwd=cwd, env=env, capture_output=True, text=True)


TAMP = "from tamp_core.cli import main; raise SystemExit(main())"


@pytest.mark.slow
def test_generated_plugins_install_list_pass_their_tests_and_type_check(tmp_path: Path):
    """As a new author would: tamp new, pip install -e, tamp plugins, pytest, mypy --strict
    and tamp solve with the generated pipeline, for each kind."""
    made = {
        "my-lattice": new_plugin("grounder", "my-lattice", tmp_path / "lattice")[0].parent,
        "edgy": new_plugin("motion", "edgy", tmp_path / "edgy")[0].parent,
        "dfs": new_plugin("task-planner", "dfs", tmp_path / "dfs")[0].parent,
    }
    python = _venv(tmp_path / "venv")
    install = ["-m", "pip", "install", "-q", "--no-deps"]
    for root in made.values():
        install += ["-e", str(root)]
    done = _run(python, *install, cwd=tmp_path)
    assert done.returncode == 0, done.stdout + done.stderr

    listed = _run(python, "-c", TAMP, "plugins", cwd=tmp_path)
    assert listed.returncode == 0, listed.stdout + listed.stderr
    rows = [line.split() for line in listed.stdout.splitlines()]
    assert ["grounder", "my-lattice", "tamp-my-lattice-grounder", "0.1.0", "my-lattice"] in rows
    assert ["motion", "edgy", "tamp-edgy-backend", "0.1.0", "edgy"] in rows
    assert ["task_planner", "dfs", "tamp-dfs-planner", "0.1.0", "dfs"] in rows

    problem = tmp_path / "p.yaml"
    assert main(["generate", "op", "--size", "3", "--seed", "0", "-o", str(problem)]) == 0
    for name, root in made.items():
        tests = _run(python, "-m", "pytest", "-q", "-p", "no:cacheprovider", cwd=root)
        assert tests.returncode == 0, tests.stdout + tests.stderr
        assert " passed" in tests.stdout and "failed" not in tests.stdout
        types = _run(python, "-m", "mypy", "--cache-dir", str(tmp_path / "mypy"), cwd=root)
        assert types.returncode == 0, types.stdout + types.stderr
        out = tmp_path / f"out-{name}"
        solved = _run(
            python, "-c", TAMP, "solve", str(problem), "--pipeline", f"{name}.yaml",
            "--out", str(out), cwd=root,
        )  # fmt: skip
        assert solved.returncode == 0, solved.stdout + solved.stderr
        assert f"op-3-seed0 with {name}: solved" in solved.stdout
