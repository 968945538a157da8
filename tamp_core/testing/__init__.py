"""The testing kit for plugin authors: fixtures, problems, and the grounder contract checker.

tamp-core registers :mod:`tamp_core.testing.plugin` as a pytest plugin (entry point group
``pytest11``), so in a venv with tamp-core its fixtures are there in every test:
``tamp_registry``, ``tamp_problem`` and ``tamp_family_problem``. The functions here work in any
test::

    from tamp_core.testing import check_grounder, solve_and_validate

    def test_my_grounder_keeps_the_contract():
        check_grounder(MyGrounder)

Names are imported on first use: the pytest plugin loads this package in every test run of
the venv, so it must stay cheap.
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING, Any

_WHERE = {
    "check_grounder": "tamp_core.testing.checks",
    "GrounderReport": "tamp_core.testing.checks",
    "rules_check": "tamp_core.testing.checks",
    "solve_and_validate": "tamp_core.testing.checks",
    "registry_of": "tamp_core.testing.checks",
    "Case": "tamp_core.testing.cases",
    "corpus": "tamp_core.testing.cases",
    "FAMILIES": "tamp_core.testing.problems",
    "problem": "tamp_core.testing.problems",
    "ProblemFactory": "tamp_core.testing.problems",
    "op_problem": "tamp_core.testing.problems",
    "with_goals": "tamp_core.testing.problems",
    "target_and_blocker": "tamp_core.testing.problems",
}

__all__ = list(_WHERE)

# `X as X`: an explicit re-export, as type checkers want it (see tamp_core/__init__.py)
if TYPE_CHECKING:
    from tamp_core.testing.cases import Case as Case
    from tamp_core.testing.cases import corpus as corpus
    from tamp_core.testing.checks import GrounderReport as GrounderReport
    from tamp_core.testing.checks import check_grounder as check_grounder
    from tamp_core.testing.checks import registry_of as registry_of
    from tamp_core.testing.checks import rules_check as rules_check
    from tamp_core.testing.checks import solve_and_validate as solve_and_validate
    from tamp_core.testing.problems import FAMILIES as FAMILIES
    from tamp_core.testing.problems import ProblemFactory as ProblemFactory
    from tamp_core.testing.problems import op_problem as op_problem
    from tamp_core.testing.problems import problem as problem
    from tamp_core.testing.problems import target_and_blocker as target_and_blocker
    from tamp_core.testing.problems import with_goals as with_goals


def __getattr__(name: str) -> Any:
    module = _WHERE.get(name)
    if module is None:
        raise AttributeError(f"module 'tamp_core.testing' has no attribute {name!r}")
    value = getattr(import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
