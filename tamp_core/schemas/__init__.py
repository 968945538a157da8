"""JSON Schemas of the two file formats, generated from the pydantic models.

``problem.schema.json`` describes the problem YAML (:class:`tamp_core.model.problem.Problem`)
and ``plan.schema.json`` the plan JSON (:class:`tamp_core.plan.Plan`). The files next to this
module are generated, never edited by hand; ``tests/test_schemas.py`` fails when they drift from
the models. Regenerate them with::

    python tamp_core/schemas/__init__.py            # writes into tamp_core/schemas/
    python tamp_core/schemas/__init__.py DIRECTORY  # or anywhere else

or call :func:`write_schemas` from Python.

The schemas cover structure, types and ranges only. The semantic checks a problem passes when it
loads (start poses inside the table and not overlapping, boxes turned by quarter turns, one goal
per object, ...) are documented in ``docs/formats.md``.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from tamp_core.files import write_text

DIALECT = "https://json-schema.org/draft/2020-12/schema"
"""Pydantic writes JSON Schema 2020-12 (tuples are ``prefixItems``); the files say so."""

HERE = Path(__file__).resolve().parent


def _text(schema: dict[str, object]) -> str:
    return json.dumps({"$schema": DIALECT, **schema}, indent=2, sort_keys=True) + "\n"


def schema_texts() -> dict[str, str]:
    """The text of every schema file, by file name, as generated from the models now."""
    from tamp_core.model.problem import Problem
    from tamp_core.plan import Plan

    return {
        "problem.schema.json": _text(Problem.model_json_schema()),
        "plan.schema.json": _text(Plan.model_json_schema()),
    }


def write_schemas(directory: str | Path = HERE) -> list[Path]:
    """Write every schema file into ``directory`` (created if needed); returns the paths."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    written = []
    for name, text in schema_texts().items():
        path = directory / name
        write_text(path, text)
        written.append(path)
    return written


if __name__ == "__main__":
    for written_path in write_schemas(*sys.argv[1:2]):
        print(f"wrote {written_path}")
