"""The pytest plugin of the testing kit (entry point ``pytest11``: ``tamp_core``).

pytest loads it in every test run of a venv that has tamp-core, so it imports nothing but
pytest here; each fixture imports what it needs when a test asks for it. Disable it with
``pytest -p no:tamp_core``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import pytest

if TYPE_CHECKING:  # only the annotations name them: nothing more is imported in every run
    from tamp_core.model import Problem
    from tamp_core.plugins import Registry
    from tamp_core.testing.problems import ProblemFactory

FAMILY_IDS = ("op-3", "op-3-circle", "chess", "tower")


@pytest.fixture(scope="session")
def tamp_registry() -> Registry:
    """The installed plugins' registry, loaded once per session."""
    from tamp_core.plugins import load_registry

    return load_registry()


@pytest.fixture(scope="session")
def tamp_problem() -> ProblemFactory:
    """A function ``(family, size=None, seed=0, shape=None) -> Problem``: ``tamp generate``,
    cached for the session."""
    from tamp_core.testing.problems import problem

    return problem


@pytest.fixture(scope="session", params=range(len(FAMILY_IDS)), ids=FAMILY_IDS)
def tamp_family_problem(request: pytest.FixtureRequest) -> Problem:
    """A small problem of every shipped family and shape, seed 0: a test using this fixture
    runs once per family (OP-3 with boxes, OP-3 with cylinders, chess, tower)."""
    from tamp_core.testing.problems import FAMILIES, problem

    family, size, shape = FAMILIES[request.param]
    return problem(family, size, 0, shape)
