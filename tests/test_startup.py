"""Start-up: a run imports only what it uses (issue 26, 4).

Not timings (the machine is shared): which modules a fresh process has imported, seen from
inside it (``sys.modules``) or, for ``tamp solve``, whose solve runs in a forked child
(:mod:`tamp_core.supervise`), from ``python -X importtime``, which both processes write to.

What must stay out, and why it matters: ``scipy.stats`` (1-1.5 s; Pyomo's deferred import of
scipy pulls it in, and so does unified-planning's engines package through ConfigSpace),
``unified_planning`` (the grounder and validator are tamp-core's own, see
:mod:`tamp_core.domains.strips`), SAPIEN and OMPL (a planar run has no arm), matplotlib
(pictures only), the solvers a pipeline does not name.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

NEVER_FOR_PLANAR = {
    "scipy",
    "unified_planning",
    "ConfigSpace",
    "networkx",
    "sapien",
    "ompl",
    "tamp_sim_sapien",
    "matplotlib",
    "ray",
    "pyscipopt",
    "ortools",
    "gurobipy",
}
"""Top-level packages a planar solve with the AABB grounder on HiGHS never needs."""

SOLVERS = {"pyomo", "highspy", "pysmt", "z3", "numpy"}


def _imported_by(code: str, *env: tuple[str, str]) -> set[str]:
    """The top-level packages in ``sys.modules`` after ``code`` runs in a fresh interpreter."""
    script = (
        code
        + "\nimport sys, json\nprint(json.dumps(sorted({m.split('.')[0] for m in sys.modules})))"
    )
    out = subprocess.run(
        [sys.executable, "-c", script],
        capture_output=True,
        text=True,
        check=True,
        env=_env(dict(env)),
    ).stdout
    return set(json.loads(out.strip().splitlines()[-1]))


def _env(extra: dict[str, str]) -> dict[str, str]:
    import os

    env = {k: v for k, v in os.environ.items() if not k.startswith("TAMP_")}
    return {**env, **extra}


def test_the_cli_imports_no_solver_no_plugin_and_no_pydantic():
    """``tamp --help`` (and every command's start) imports the command line only."""
    found = _imported_by("import tamp_core.cli")
    assert not found & (NEVER_FOR_PLANAR | SOLVERS | {"pydantic", "rich"}), found
    assert not {m for m in found if m.startswith("tamp_") and m != "tamp_core"}, found


def test_discovery_imports_no_plugin():
    """Loading the registry reads the plugins' metadata; it imports none of them."""
    found = _imported_by("from tamp_core.plugins import load_registry\nload_registry()")
    assert not {m for m in found if m.startswith("tamp_") and m != "tamp_core"}, found
    assert not found & (NEVER_FOR_PLANAR | SOLVERS - {"numpy"}), found


def test_listing_the_plugins_imports_every_plugin_but_no_solver_or_simulator():
    """``tamp plugins`` needs the component classes and their options, not what they drive."""
    found = _imported_by(
        "from tamp_core.catalog import describe_registry\n"
        "from tamp_core.plugins import load_registry\n"
        "describe_registry(load_registry(), verbose=True)"
    )
    assert {"tamp_grounder_opt", "tamp_sim_sapien", "tamp_sim_planar"} <= found
    heavy = {"pyomo", "highspy", "sapien", "ompl", "pinocchio", "scipy", "unified_planning"}
    assert not found & heavy, found


@pytest.mark.parametrize("pipeline", ["opt-iis", "smp2"])
def test_a_planar_solve_imports_only_its_components(pipeline):
    """The API's solve (what ``tamp solve``'s child runs): the planner, the grounder and the
    planar backend of the pipeline, and what they use."""
    found = _imported_by(
        "from tamp_core import solve\n"
        "from tamp_core.testing import op_problem\n"
        f"assert solve(op_problem(3, 0), {pipeline!r}, timeout_s=120).status == 'solved'"
    )
    assert not found & NEVER_FOR_PLANAR, found
    assert "tamp_sim_planar" in found and "tamp_planner_smt" in found
    other = "tamp_grounder_sampling" if pipeline == "opt-iis" else "tamp_grounder_opt"
    assert other not in found
    if pipeline == "smp2":
        assert "pyomo" not in found and "highspy" not in found


def test_tamp_solve_parent_and_child_import_nothing_heavy_they_do_not_use(tmp_path: Path):
    """The real command, both processes: ``-X importtime`` reports every import of the parent
    and of the forked child that solves."""
    problem = tmp_path / "op3.yaml"
    subprocess.run(
        [sys.executable, "-m", "tamp_core.cli", "generate", "op", "--size", "3", "--seed", "0"]
        + ["-o", str(problem)],
        check=True,
        capture_output=True,
        env=_env({}),
    )
    run = subprocess.run(
        [sys.executable, "-X", "importtime", "-m", "tamp_core.cli", "solve", str(problem)]
        + ["--pipeline", "opt-iis", "--out", str(tmp_path / "out")],
        capture_output=True,
        text=True,
        env=_env({}),
    )
    assert run.returncode == 0, run.stderr[-2000:]
    imported = {
        line.split("|")[-1].strip().split(".")[0]
        for line in run.stderr.splitlines()
        if line.startswith("import time:") and "[us]" not in line
    }
    assert {"pyomo", "highspy", "pysmt", "tamp_grounder_opt"} <= imported, imported  # the child
    assert not imported & NEVER_FOR_PLANAR, imported
    assert "scipy.stats" not in run.stderr
