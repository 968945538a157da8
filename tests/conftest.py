"""Shared fixtures: real generated problems and the real plugin registry.

The general ones live in the testing kit (:mod:`tamp_core.testing`, a pytest plugin of
tamp-core) so that plugin authors have them too: ``tamp_registry``, ``tamp_problem``,
``tamp_family_problem``, and the scene helpers re-exported here for the tests that import them
from this module. What stays here is this project's own.
"""

from __future__ import annotations

import os
import textwrap
from pathlib import Path

import pytest
from hypothesis import settings

from tamp_core.model import Problem
from tamp_core.plugins import Registry
from tamp_core.testing import op_problem, solve_and_validate, target_and_blocker, with_goals

__all__ = ["core_registry", "fake_distribution", "op_problem", "target_and_blocker", "with_goals"]

settings.register_profile("ci", derandomize=True, print_blob=True)
"""``make test`` (and so CI) loads this profile (``HYPOTHESIS_PROFILE=ci``): every run draws
the same examples, so a clean clone, which has no example database, cannot fail on a draw
that no one has seen; a run without it explores new draws, which is how OP-4 seed 225 (a
proof that stops 8.8e-7 short of its gap) was found."""
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "default"))


def core_registry(*components: tuple[type, str]) -> Registry:
    """tamp-core's own components, and each of ``components`` (a class and the distribution
    it is registered under, version 0): a registry made by hand, without the testing kit's
    look-up of each class's installed distribution (seconds per registry), so that a message
    names the distribution a test chose."""
    from tamp_core import builtin

    registry = Registry()
    for cls in builtin.tamp_components():
        registry.add(cls, "tamp-core", "0", "core")
    for cls, distribution in components:
        registry.add(cls, distribution, "0")
    return registry


@pytest.fixture(scope="session")
def registry(tamp_registry: Registry) -> Registry:
    """The installed plugins' registry: the testing kit's ``tamp_registry``."""
    return tamp_registry


@pytest.fixture(scope="session")
def tower3():
    """``tamp generate tower --seed 3`` and its grounded task, shared by the grounder tests."""
    from tamp_core.domains import ground
    from tamp_core.testing import problem

    tower = problem("tower", None, 3)
    return tower, ground(tower)


@pytest.fixture(scope="session")
def op4_seed7() -> Problem:
    """The issue's acceptance instance: ``tamp generate op --size 4 --seed 7``."""
    return op_problem(4, 7)


@pytest.fixture(scope="session")
def op4_seed7_plan(op4_seed7: Problem, registry: Registry):
    """Its SMP2 plan, solved and validated once per test session (read-only: copy before
    perturbing)."""
    return solve_and_validate(op4_seed7, "smp2", registry, timeout_s=120)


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
