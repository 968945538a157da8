"""The plan file's limits (``tamp_core/plan.py``; docs/reliability.md, Limits), each from both
sides: the edge loads, the next value is bad input naming the file and the field. And what the
limits promise about the work: a list of a million wrong actions is reported at its first, and
a plan of 10,000 actions validates in about 10 s."""

from __future__ import annotations

import copy
import json
import math
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import pytest
from pydantic import ValidationError

from tamp_core.errors import InputError
from tamp_core.model import Problem
from tamp_core.plan import MAX_ACTIONS, Plan, load_plan, solved_plan
from tamp_core.validate import validate


@pytest.fixture(scope="module")
def plan_doc(op4_seed7_plan: Plan) -> dict[str, Any]:
    return json.loads(op4_seed7_plan.model_dump_json())


def _load(tmp_path: Path, doc: dict[str, Any]) -> Plan:
    path = tmp_path / "plan.json"
    path.write_text(json.dumps(doc))
    return load_plan(path)


def _refused(tmp_path: Path, doc: dict[str, Any]) -> InputError:
    with pytest.raises(InputError) as err:
        _load(tmp_path, doc)
    assert err.value.source == str(tmp_path / "plan.json")
    return err.value


def test_the_action_limit_is_the_documented_one() -> None:
    assert MAX_ACTIONS == 10_000


def test_10000_actions_load_and_10001_are_refused(tmp_path: Path, plan_doc) -> None:
    doc = copy.deepcopy(plan_doc)
    doc["actions"] = [plan_doc["actions"][0]] * MAX_ACTIONS
    assert len(_load(tmp_path, doc).actions) == MAX_ACTIONS
    doc["actions"].append(plan_doc["actions"][0])
    err = _refused(tmp_path, doc)
    assert err.field == "actions"
    assert err.message.startswith("List should have at most 10000 items after validation, not")


@pytest.mark.parametrize("count", [MAX_ACTIONS, 999_000])
def test_a_million_wrong_actions_are_reported_at_the_first(tmp_path: Path, plan_doc, count):
    """Lists are validated fail-fast: a list of wrong actions is one error, at ``actions[0]``,
    whether it is within the limit (10,000 errors otherwise) or far beyond it (999,000
    integers: within the reader's million values and its 10 MB)."""
    doc = copy.deepcopy(plan_doc)
    doc["actions"] = [0] * count
    with pytest.raises(ValidationError) as err:
        Plan.model_validate(doc)
    assert [e["loc"] for e in err.value.errors()] == [("actions", 0)]
    assert _refused(tmp_path, doc).field == "actions[0]"


def _set(doc: dict[str, Any], field: str, value: object) -> dict[str, Any]:
    d = copy.deepcopy(doc)
    if field.startswith("actions[1]."):
        key = field.removeprefix("actions[1].")
        if "[" in key:
            key, index = key[:-1].split("[")
            d["actions"][1][key][int(index)] = value
        else:
            d["actions"][1][key] = value
    else:
        d[field] = value
    return d


@pytest.mark.parametrize(
    ("field", "limit"),
    [
        ("problem", 100),
        ("actions[1].object", 100),
        ("pipeline", 400),
        ("actions[1].name", 400),
        ("actions[1].location", 400),
    ],
)
def test_each_text_loads_at_its_length_and_not_a_character_longer(
    tmp_path: Path, plan_doc, field: str, limit: int
) -> None:
    """Names (the problem's, an action's object) at most 100 characters; an action's name and
    location and the pipeline at most 400. (The loader reads them; whether they name things
    of the problem is the validator's business.)"""
    _load(tmp_path, _set(plan_doc, field, "x" * limit))
    err = _refused(tmp_path, _set(plan_doc, field, "x" * (limit + 1)))
    assert err.field == field
    assert f"at most {limit} characters" in err.message


@pytest.mark.parametrize("pose", ["hand_pose", "object_pose"])
@pytest.mark.parametrize(
    ("index", "edge", "says"),
    [
        (0, 1e3, "less than or equal to 1000"),
        (1, -1e3, "greater than or equal to -1000"),
        (2, 1e6, "less than or equal to 1000000"),
        (2, -1e6, "greater than or equal to -1000000"),
    ],
    ids=["x", "y", "theta", "-theta"],
)
def test_each_pose_loads_at_its_bound_and_not_a_double_beyond(
    tmp_path: Path, plan_doc, pose: str, index: int, edge: float, says: str
) -> None:
    """Coordinates at most 1e3 m from the origin, angles at most 1e6 rad, as a problem's."""
    field = f"actions[1].{pose}[{index}]"
    _load(tmp_path, _set(plan_doc, field, edge))
    err = _refused(
        tmp_path, _set(plan_doc, field, math.nextafter(edge, math.copysign(1e308, edge)))
    )
    assert err.field == field
    assert err.message.startswith(f"Input should be {says}")


def _longest_valid_plan(problem: Problem, plan: Plan) -> Plan:
    """``plan`` made 10,000 actions long: after its first buffer placement, the same object
    is picked from the buffer and put back where it was, again and again."""
    steps = [action.grounded() for action in plan.actions]
    i = next(i for i, s in enumerate(steps) if s.location == "buffer")
    placed = steps[i]
    again = replace(steps[i - 1], action=f"pick-buffer({placed.object})", location="buffer")
    again = replace(again, hand_pose=placed.hand_pose, object_pose=placed.object_pose)
    pairs = (MAX_ACTIONS - len(steps)) // 2
    long = [*steps[: i + 1], *[again, placed] * pairs, *steps[i + 1 :]]
    assert len(long) == MAX_ACTIONS
    return solved_plan(
        problem.name, plan.pipeline, [replace(s, step=k) for k, s in enumerate(long)]
    )


@pytest.mark.slow
def test_a_plan_of_10000_actions_validates_in_about_10_s(op4_seed7, op4_seed7_plan) -> None:
    """The longest plan the format allows, and valid: the validator replays every action
    (the plan is valid, so none is skipped) in about 3 s of CPU here (the docs say about 10 s);
    30 s of CPU (``time.process_time``) is the bound."""
    long = _longest_valid_plan(op4_seed7, op4_seed7_plan)
    started = time.process_time()
    assert validate(op4_seed7, long) == []
    assert time.process_time() - started < 30.0
    broken = long.model_copy(deep=True)
    broken.actions[-3].object_pose = (0.0, 0.0, 0.0)  # a step near the end: all are replayed
    assert [v.step for v in validate(op4_seed7, broken)][:1] == [MAX_ACTIONS - 3]
