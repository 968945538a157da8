"""The public API: ``from tamp_core import ...``, typed, cheap to import, and working."""

from __future__ import annotations

import inspect
import subprocess
import sys
import typing
from importlib import resources

import pytest

import tamp_core

PUBLIC = sorted(set(tamp_core.__all__) - {"__version__"})


def test_the_contract_names_are_exported():
    """DESIGN.md: load_problem, load_pipeline, solve, validate, the roles and result types."""
    for name in (
        "load_problem",
        "load_pipeline",
        "solve",
        "validate",
        "TaskPlanner",
        "Grounder",
        "MotionBackend",
        "FeedbackPolicy",
        "Family",
        "GroundingResult",
        "GroundingStatus",
        "Grounding",
        "GroundedStep",
        "MotionResult",
        "StepFailure",
        "Plan",
    ):
        assert name in tamp_core.__all__


@pytest.mark.parametrize("name", PUBLIC)
def test_every_public_name_resolves(name):
    value = getattr(tamp_core, name)
    assert value is not None
    assert name in dir(tamp_core)


def test_an_unknown_name_is_an_attribute_error():
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        tamp_core.nope  # noqa: B018


def test_star_import_gives_all():
    scope: dict = {}
    exec("from tamp_core import *", scope)
    assert set(PUBLIC) <= set(scope)


def test_importing_tamp_core_loads_nothing_heavy():
    """The CLI and every pytest run (the testing kit) import tamp_core: it must stay cheap."""
    code = (
        "import sys, tamp_core; "
        "print(sorted({m.split('.')[0] for m in sys.modules} & "
        "{'pydantic', 'numpy', 'yaml', 'pluggy', 'unified_planning', 'matplotlib'}))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def _callables() -> list[tuple[str, object]]:
    out = []
    for name in PUBLIC:
        value = getattr(tamp_core, name)
        if inspect.isfunction(value):
            out.append((name, value))
        elif inspect.isclass(value) and value.__module__.startswith("tamp_core"):
            out.append((name, value))
            for attr, member in vars(value).items():
                ours = inspect.isfunction(member) and member.__module__.startswith("tamp_core")
                if ours and (not attr.startswith("_") or attr == "__init__"):
                    out.append((f"{name}.{attr}", member))
    return out


@pytest.mark.parametrize(("name", "obj"), _callables(), ids=[n for n, _ in _callables()])
def test_type_hints_resolve_at_run_time(name, obj):
    """``typing.get_type_hints`` works on every public function, class and method (no name
    is imported for type checkers only)."""
    typing.get_type_hints(obj)


def test_grounder_ground_hints_name_the_real_types():
    hints = typing.get_type_hints(tamp_core.Grounder.ground)
    assert hints["skeleton"] is tamp_core.Skeleton
    assert hints["return"] is tamp_core.GroundingResult
    assert typing.get_args(hints["check"])[0] == [tamp_core.World, tamp_core.GroundedStep]


def test_the_package_is_marked_typed():
    assert resources.files("tamp_core").joinpath("py.typed").is_file()


def test_the_plugin_api_version_is_major_minor():
    major, minor = tamp_core.PLUGIN_API_VERSION.split(".")
    assert major.isdigit() and minor.isdigit()


def test_solve_and_validate_through_the_public_api(tmp_path):
    """The module docstring's example, with a generated problem file."""
    from tamp_core.families.op import OpFamily

    path = tmp_path / "problem.yaml"
    tamp_core.save_problem(OpFamily().generate(3, 0), path)
    problem = tamp_core.load_problem(path)
    plan = tamp_core.solve(problem, "smp2", timeout_s=60)
    assert plan.status == "solved" and plan.pipeline == "smp2"
    assert tamp_core.validate(problem, plan) == []
    spec, label = tamp_core.load_pipeline("smp1")
    assert tamp_core.solve(problem, spec, label=label, timeout_s=60).pipeline == "smp1"


def test_validate_stays_the_function_once_its_module_is_imported():
    """A submodule of the same name is set on the package when first imported; the name must
    still mean the function the contract names."""
    code = (
        "import tamp_core.validate, tamp_core, inspect; "
        "from tamp_core import validate; "
        "print(inspect.isfunction(tamp_core.validate), inspect.isfunction(validate))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["True", "True"]
