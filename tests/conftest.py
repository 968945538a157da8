"""Shared fixtures: real generated problems and the real plugin registry."""

from __future__ import annotations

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
