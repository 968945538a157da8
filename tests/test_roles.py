"""The role base classes are generic in their options model (plugin API 1.1).

``class G(Grounder[GOptions])`` makes ``GOptions`` the class's ``Options`` at run time and
``self.options`` a ``GOptions`` for type checkers; a class that names two different models is
refused where it is defined; a component written for plugin API 1.0 (a bare role and
``Options = ...``) works as before.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from pydantic import BaseModel, ConfigDict, Field

from tamp_core import (
    Grounder,
    Grounding,
    GroundingResult,
    GroundingStatus,
    InputError,
    MotionBackend,
    NoOptions,
    Skeleton,
    StepCheck,
    TaskPlanner,
)
from tamp_core.domains import ground
from tamp_core.pipeline import PipelineSpec, assemble
from tamp_core.testing import op_problem, registry_of
from tests.conftest import fake_distribution


class LatticeOptions(BaseModel):
    model_config = ConfigDict(extra="forbid")

    lattice_m: float = Field(default=0.05, gt=0)


class LatticeGrounder(Grounder[LatticeOptions]):
    """Grounds nothing: only its options matter here."""

    name = "lattice"

    def ground(self, skeleton: Skeleton, check: StepCheck, deadline: float) -> GroundingResult:
        return GroundingResult(GroundingStatus.FAILED, failed_step=0, reason="not a grounder")


def test_the_role_argument_becomes_the_options_model():
    assert LatticeGrounder.Options is LatticeOptions
    assert Grounder.Options is NoOptions  # the bare role keeps its default


def test_a_grounder_that_does_not_search_from_a_start_grounds_as_without_one():
    """``ground_from``'s default is ``ground``: a plugin written before it keeps working, and
    the core's start changes nothing for it."""
    problem = op_problem(3, 0)
    grounder = LatticeGrounder(problem, ground(problem), LatticeOptions(), 0)
    skeleton = Skeleton.from_actions(grounder.task, ["pick(target)", "place(target)"])
    start = Grounding(steps=())
    assert grounder.ground_from(skeleton, start, None, 0.0) == grounder.ground(skeleton, None, 0.0)


def test_a_pipelines_options_arrive_as_that_model():
    """Through the real assembly: validated against the model the class was declared with."""
    problem = op_problem(3, 0)
    data = {
        "task_planner": {"name": "smt"},
        "grounder": {"name": "lattice", "options": {"lattice_m": 0.2}},
        "motion": {"name": "planar"},
    }
    spec = PipelineSpec.model_validate(data)
    registry = registry_of("smt", LatticeGrounder, "planar")
    grounder = assemble(spec, registry, problem, ground(problem), "p.yaml").grounder
    assert isinstance(grounder.options, LatticeOptions) and grounder.options.lattice_m == 0.2
    bad = PipelineSpec.model_validate(
        {**data, "grounder": {"name": "lattice", "options": {"lattice": 1}}}
    )
    with pytest.raises(InputError, match=r"p\.yaml: grounder\.options\.lattice: "):
        assemble(bad, registry, problem, ground(problem), "p.yaml")


def test_a_second_different_options_model_is_refused_where_the_class_is_defined():
    class Other(BaseModel):
        pass

    with pytest.raises(TypeError) as err:

        class Confused(Grounder[LatticeOptions]):
            name = "confused"
            Options = Other

    assert str(err.value) == (
        "test_a_second_different_options_model_is_refused_where_the_class_is_defined.<locals>."
        "Confused.Options is 'test_a_second_different_options_model_is_refused_where_the_class_"
        "is_defined.<locals>.Other', but the class is declared with options 'LatticeOptions': "
        "set one of them"
    )


def test_options_may_narrow_the_declared_model():
    class Finer(LatticeOptions):
        rows: int = 3

    class FineGrounder(Grounder[LatticeOptions]):
        Options = Finer

    assert FineGrounder.Options is Finer


def test_a_subclass_keeps_its_parents_model_or_sets_its_own():
    """Only a class's own type argument is checked: a plain subclass of a declared component
    inherits the model, and may set another as plugin API 1.0 did."""

    class Plain(LatticeGrounder):
        pass

    class Replaced(LatticeGrounder):
        Options = NoOptions

    assert Plain.Options is LatticeOptions and Replaced.Options is NoOptions


def test_a_plugin_api_1_0_component_works_as_before():
    class Old(MotionBackend):
        name = "old"
        Options = LatticeOptions

    class OldPlanner(TaskPlanner):
        name = "old"

    assert Old.Options is LatticeOptions and OldPlanner.Options is NoOptions


def test_the_registry_reports_such_a_class_as_a_broken_plugin(tmp_path, monkeypatch):
    source = """
        from pydantic import BaseModel
        from tamp_core import Grounder, hookimpl

        TAMP_PLUGIN_API = "1.1"

        class A(BaseModel):
            pass

        class B(BaseModel):
            pass

        class Mixed(Grounder[A]):
            name = "mixed"
            Options = B

        @hookimpl
        def tamp_components():
            return [Mixed]
        """
    fake_distribution(tmp_path, "tamp-mixed", "mixed_plugin", source)
    monkeypatch.delitem(sys.modules, "mixed_plugin", raising=False)
    monkeypatch.syspath_prepend(str(tmp_path))
    from tamp_core.plugins import load_registry

    [broken] = [b for b in load_registry().broken if b.distribution == "tamp-mixed"]
    assert "Mixed.Options is 'B', but the class is declared with options 'A'" in broken.error


TYPED = """
from pydantic import BaseModel

from tamp_core import Grounder, GroundingResult, Skeleton, StepCheck


class LatticeOptions(BaseModel):
    lattice_m: float = 0.05


class LatticeGrounder(Grounder[LatticeOptions]):
    name = "lattice"

    def ground(self, skeleton: Skeleton, check: StepCheck, deadline: float) -> GroundingResult:
        spacing: float = self.options.lattice_m
        wrong: str = self.options.lattice_m  # a float is no str
        self.options.latice_m  # a misspelt option
        raise NotImplementedError(spacing, wrong)
"""


def test_type_checkers_see_the_options_model(tmp_path: Path):
    """``mypy --strict``, run as an author would (outside the checkout, on the installed
    tamp-core), types ``self.options`` as the declared model: the right use passes, and a
    wrong type and a misspelt option are the only errors."""
    (tmp_path / "lattice.py").write_text(TYPED)
    command = [sys.executable, "-m", "mypy", "--strict", "--no-error-summary", "lattice.py"]
    command += ["--cache-dir", str(tmp_path / "cache"), "--hide-error-context"]
    run = subprocess.run(command, cwd=tmp_path, capture_output=True, text=True)
    lines = [line for line in run.stdout.splitlines() if ": error:" in line]
    numbered = list(enumerate(TYPED.splitlines(), start=1))
    expected = [str(n) for n, text in numbered if "# a float" in text or "# a misspelt" in text]
    assert [line.split(":")[1] for line in lines] == expected, run.stdout + run.stderr
    assert '"float", variable has type "str"' in lines[0]
    assert '"LatticeOptions" has no attribute "latice_m"' in lines[1]
