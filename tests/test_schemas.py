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


def _keys_in_order(text: str) -> list[list[str]]:
    """The keys of every object of a JSON text, each object's in the order written."""
    found: list[list[str]] = []
    json.loads(text, object_pairs_hook=lambda pairs: found.append([k for k, _ in pairs]) or {})
    return found


@pytest.mark.parametrize(
    ("name", "title", "lists"),
    [
        ("problem.schema.json", "Problem", {"objects": (1, 100), "goals": (1, 100)}),
        ("plan.schema.json", "Plan", {"actions": (None, 10_000)}),
    ],
)
def test_schema_texts_are_stable_json(name: str, title: str, lists: dict) -> None:
    """Each text names the JSON Schema 2020-12 dialect, describes its format (its title, the
    documented list limits), and is written in one canonical form: keys sorted in every
    object, indented by two spaces, one trailing newline; so regenerating without a model
    change gives byte-identical files, however the model orders its fields."""
    text = schema_texts()[name]
    schema = json.loads(text)
    assert schema["$schema"] == "https://json-schema.org/draft/2020-12/schema" == DIALECT
    assert schema["title"] == title and schema["type"] == "object"
    for field, (least, most) in lists.items():
        assert (
            schema["properties"][field].get("minItems"),
            schema["properties"][field]["maxItems"],
        ) == (least, most)
    for keys in _keys_in_order(text):
        assert keys == sorted(keys)
    lines = text.split("\n")
    assert lines[0] == "{" and lines[-2:] == ["}", ""]  # one newline at the end, none more
    assert lines[1].startswith('  "$defs": {') and not lines[1].startswith("   ")
    assert "\t" not in text
    assert all(len(line) - len(line.lstrip(" ")) in range(0, 80, 2) for line in lines)
    assert text == schema_texts()[name]  # the same text each time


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
