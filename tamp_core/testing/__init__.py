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
    "op_problem": "tamp_core.testing.problems",
    "with_goals": "tamp_core.testing.problems",
    "target_and_blocker": "tamp_core.testing.problems",
}

__all__ = list(_WHERE)

if TYPE_CHECKING:
    from tamp_core.testing.cases import Case, corpus
    from tamp_core.testing.checks import (
        GrounderReport,
        check_grounder,
        registry_of,
        rules_check,
        solve_and_validate,
    )
    from tamp_core.testing.problems import (
        FAMILIES,
        op_problem,
        problem,
        target_and_blocker,
        with_goals,
    )


def __getattr__(name: str) -> Any:
    module = _WHERE.get(name)
    if module is None:
        raise AttributeError(f"module 'tamp_core.testing' has no attribute {name!r}")
    value = getattr(import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
