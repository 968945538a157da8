"""Shared fixtures: real generated problems and the real plugin registry."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest

from tamp_core.families.op import OpFamily
from tamp_core.model import Problem
from tamp_core.plugins import Registry, load_registry


@pytest.fixture(scope="session")
def registry() -> Registry:
    return load_registry()


def op_problem(size: int, seed: int) -> Problem:
    return OpFamily().generate(size, seed)


def with_goals(problem: Problem, names: list[str]) -> Problem:
    """The same scene with goals for ``names``, each at the object's own start pose."""
    goals = [{"object": n, "pose": list(problem.by_name[n].start)} for n in names]
    data = problem.model_dump(mode="json")
    data["goals"] = goals
    return Problem.model_validate(data)


def target_and_blocker(blocker_size: list[float], blocker_xy: list[float]) -> Problem:
    """The OP hand and table with a 30 mm target at (0.45, 0), one box beside it, and the
    target's goal at (0.3, 0.2): the smallest scene in which a grasp can be obstructed."""
    data = op_problem(3, 0).model_dump(mode="json")
    box = {"type": "box"}
    data["objects"] = [
        {"name": "target", "shape": {**box, "size": [0.03, 0.03, 0.03]}, "start": [0.45, 0.0, 0.0]},
        {"name": "b1", "shape": {**box, "size": blocker_size}, "start": [*blocker_xy, 0.0]},
    ]
    data["goals"] = [{"object": "target", "pose": [0.3, 0.2, 0.0]}]
    return Problem.model_validate(data)


@pytest.fixture(scope="session")
def tower3():
    """``tamp generate tower --seed 3`` and its grounded task, shared by the grounder tests."""
    from tamp_core.domains import ground
    from tamp_core.families.tower import TowerFamily

    problem = TowerFamily().generate(None, 3)
    return problem, ground(problem)


@pytest.fixture(scope="session")
def op4_seed7() -> Problem:
    """The issue's acceptance instance: ``tamp generate op --size 4 --seed 7``."""
    return op_problem(4, 7)


@pytest.fixture(scope="session")
def op4_seed7_plan(op4_seed7: Problem, registry: Registry):
    """Its SMP2 plan, solved once per test session (read-only: copy before perturbing)."""
    from tamp_core.loop import solve
    from tamp_core.pipeline import load_pipeline

    spec, label = load_pipeline("smp2")
    plan = solve(op4_seed7, spec, registry, label, timeout_s=120)
    assert plan.status == "solved", plan.message
    return plan


def fake_distribution(
    root: Path, name: str, module: str, source: str, entry_point: str | None = None
) -> None:
    """An installed distribution ``name`` in ``root`` (put ``root`` on ``sys.path``) whose
    ``tamp_core`` entry point (named ``module`` unless given) is a module with ``source``."""
    info = root / f"{name.replace('-', '_')}-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(f"[tamp_core]\n{entry_point or module} = {module}\n")
    (root / f"{module}.py").write_text(textwrap.dedent(source))
