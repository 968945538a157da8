"""The JSON Schemas shipped in ``tamp_core/schemas`` match the models and accept real files.

The schema files are generated from the pydantic models; if a model changes, the files on disk
must be regenerated (``python tamp_core/schemas/__init__.py``) or these tests fail. Validation
of real documents against the schemas uses the ``jsonschema`` package and is skipped when it is
not installed.
"""

from __future__ import annotations

import json
from importlib import resources
from pathlib import Path
from types import ModuleType
from typing import Any

import pytest

from tamp_core.model import Problem
from tamp_core.plan import Plan
from tamp_core.schemas import DIALECT, schema_texts, write_schemas

NAMES = ("problem.schema.json", "plan.schema.json")
REGENERATE = "regenerate with: python tamp_core/schemas/__init__.py"


def _shipped(name: str) -> str:
    return resources.files("tamp_core.schemas").joinpath(name).read_text()


@pytest.mark.parametrize("name", NAMES)
def test_shipped_schema_matches_the_model(name: str) -> None:
    """The committed schema file is exactly what the model generates now (no drift)."""
    assert _shipped(name) == schema_texts()[name], f"{name} is stale; {REGENERATE}"


def test_schema_texts_are_stable_json() -> None:
    """Each text is the model's JSON Schema with the dialect named, sorted keys, indent 2 and a
    trailing newline, so regenerating without a model change gives byte-identical files."""
    models = {"problem.schema.json": Problem, "plan.schema.json": Plan}
    texts = schema_texts()
    assert sorted(texts) == sorted(NAMES)
    for name, text in texts.items():
        expected = {"$schema": DIALECT, **models[name].model_json_schema()}
        assert text == json.dumps(expected, indent=2, sort_keys=True) + "\n"


def test_write_schemas_writes_every_file(tmp_path: Path) -> None:
    """``write_schemas`` creates the directory and writes each schema text under its name."""
    target = tmp_path / "out" / "schemas"
    written = write_schemas(target)
    assert sorted(p.name for p in written) == sorted(NAMES)
    assert {p.name: p.read_text() for p in written} == schema_texts()


@pytest.fixture(scope="module")
def jsonschema() -> ModuleType:
    return pytest.importorskip("jsonschema")


@pytest.fixture(scope="module")
def problem(op4_seed7: Problem) -> Problem:
    return op4_seed7


@pytest.fixture(scope="module")
def plan(op4_seed7_plan: Plan) -> Plan:
    return op4_seed7_plan


def _errors(jsonschema: ModuleType, name: str, document: Any) -> list[str]:
    schema = json.loads(_shipped(name))
    cls = jsonschema.validators.validator_for(schema)
    cls.check_schema(schema)
    return [e.message for e in cls(schema).iter_errors(document)]


def test_generated_problem_validates(jsonschema: ModuleType, problem: Problem) -> None:
    """A generated problem, dumped as JSON data, satisfies the problem schema."""
    assert _errors(jsonschema, "problem.schema.json", problem.model_dump(mode="json")) == []


def test_real_plan_validates(jsonschema: ModuleType, plan: Plan) -> None:
    """A real solved plan, as ``tamp solve`` writes it, satisfies the plan schema."""
    document = json.loads(plan.model_dump_json())
    assert _errors(jsonschema, "plan.schema.json", document) == []


def test_schemas_are_strict(jsonschema: ModuleType, problem: Problem, plan: Plan) -> None:
    """The schemas reject what the loaders reject: an unknown key, a status outside the four."""
    doc = problem.model_dump(mode="json")
    doc["objects"][0]["colour"] = "red"
    assert _errors(jsonschema, "problem.schema.json", doc) != []
    plan_doc = json.loads(plan.model_dump_json())
    plan_doc["status"] = "done"
    assert _errors(jsonschema, "plan.schema.json", plan_doc) != []
