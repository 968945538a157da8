"""Stacked starts (``on:``) and stack goals in the problem model, and their error messages."""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import pytest
import yaml

from tamp_core.errors import InputError
from tamp_core.families.tower import TowerFamily
from tamp_core.model.problem import (
    load_problem,
    problem_from_dict,
    problem_to_dict,
    save_problem,
    stack_bases,
)
from tests.conftest import op_problem


@pytest.fixture(scope="module")
def doc() -> dict[str, Any]:
    return problem_to_dict(TowerFamily().generate(None, 0))


def _index(doc: dict[str, Any], name: str) -> int:
    return next(i for i, o in enumerate(doc["objects"]) if o["name"] == name)


def _error(doc: dict[str, Any], mutate) -> InputError:
    bad = copy.deepcopy(doc)
    mutate(bad)
    with pytest.raises(InputError) as err:
        problem_from_dict(bad, "p.yaml")
    return err.value


def test_a_stacked_object_is_centred_on_its_support_at_its_top(doc):
    p = problem_from_dict(doc)
    x, y, _ = p.start_pose("t2")
    assert p.start_pose("t3") == (x, y, 0.0)
    bases = stack_bases(p, p.start_supports)
    assert bases["t3"] == pytest.approx(p.by_name["t2"].height)
    assert bases["t2"] == 0.0 and bases["o5"] == pytest.approx(p.by_name["o4"].height)


def test_unquoted_on_key_in_yaml(tmp_path: Path, doc):
    """YAML 1.1 reads ``on`` as a boolean; the problem loader reads it as the key it is."""
    text = yaml.safe_dump(doc, sort_keys=False).replace("'on':", "on:")
    assert "\n  on: t2" in text
    (tmp_path / "p.yaml").write_text(text)
    assert load_problem(tmp_path / "p.yaml") == problem_from_dict(doc)


def test_round_trip(tmp_path: Path, doc):
    p = problem_from_dict(doc)
    save_problem(p, tmp_path / "p.yaml")
    assert load_problem(tmp_path / "p.yaml") == p


@pytest.mark.parametrize(
    ("mutate", "field", "message"),
    [
        (lambda d: d["objects"][2].update(on="nobody"), "objects[2].on", "no object named"),
        (lambda d: d["objects"][2].update(on="t3"), "objects[2].on", "stacking cycle t3 -> t3"),
        (lambda d: d["objects"][2].update(start=[0.3, 0.0, 0.0]), "objects[2].start", "either"),
        (lambda d: d["objects"][2].pop("on"), "objects[2].start", "either a start pose"),
        (lambda d: d["objects"][7].update(on="t2"), "objects[7].on", "already carries 't3'"),
        (lambda d: d["goals"][0].update(stack=["t1"]), "goals[0].stack", "at least 2"),
        (lambda d: d["goals"][0].update(stack=["t1", "zz"]), "goals[0].stack[1]", "'zz'"),
        (lambda d: d["goals"][0].update(stack=["t1", "t1"]), "goals[0].stack[1]", "second goal"),
        (lambda d: d["goals"][0].update(object="t1"), "goals[0]", "either object or stack"),
        (lambda d: d.update(domain="op"), "objects[2].on", "cannot stack"),
    ],
)
def test_bad_stacking_names_file_and_field(doc, mutate, field, message):
    err = _error(doc, mutate)
    assert err.source == "p.yaml"
    assert err.field == field, str(err)
    assert message in err.message, str(err)


def test_a_longer_cycle_is_reported(doc):
    """t2 on t3 while t3 is on t2: the chain is named."""
    i = _index(doc, "t2")
    err = _error(doc, lambda d: (d["objects"][i].pop("start"), d["objects"][i].update(on="t3")))
    assert "stacking cycle" in err.message and "t2" in err.message


def test_stack_goal_needs_a_stacking_domain():
    data = problem_to_dict(op_problem(3, 0))
    data["goals"] = [{"stack": ["target", "b1"], "pose": [0.3, 0.2, 0.0]}]
    with pytest.raises(InputError) as err:
        problem_from_dict(data, "p.yaml")
    assert err.value.field == "goals[0].stack" and "cannot stack" in err.value.message


def test_a_stacked_start_overlapping_something_as_tall(doc):
    """An object on a support still cannot overlap a neighbour that reaches its height: a wide
    ``t3`` on ``t2`` clips the tall ``o3`` right beside ``t2``."""
    i = _index(doc, "t3")
    h = doc["objects"][i]["shape"]["size"][2]
    err = _error(doc, lambda d: d["objects"][i]["shape"].update(size=[0.12, 0.12, h]))
    assert err.field.endswith(".start") and "overlaps 't3' at start" in err.message


def test_stacked_objects_do_not_overlap_their_support(doc):
    """A block on its support shares its footprint, and that is fine (extents only touch)."""
    p = problem_from_dict(doc)
    assert p.start_pose("t3")[:2] == p.start_pose("t2")[:2]


def test_old_problems_stay_valid():
    """A pose-goal problem without any ``on`` loads and dumps as before (no new keys)."""
    p = op_problem(4, 7)
    data = problem_to_dict(p)
    assert all("on" not in o for o in data["objects"])
    assert all(set(g) == {"object", "pose"} for g in data["goals"])
    assert p.goal_of("target") == p.goals[0].pose
    assert p.start_supports == {} and p.goal_supports == {}
