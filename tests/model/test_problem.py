"""The problem loader's bounds on magnitudes and names (issue 24, 4 and 9): angles beyond
``MAX_ANGLE_RAD``, lengths outside ``MIN_LENGTH_M`` .. ``MAX_LENGTH_M``, coordinates beyond
``MAX_LENGTH_M`` and names longer than ``MAX_NAME_LENGTH`` are bad input naming the field."""

from __future__ import annotations

import copy
import math
from collections.abc import Callable

import pytest

from tamp_core.errors import InputError
from tamp_core.model.geometry import MAX_ANGLE_RAD
from tamp_core.model.problem import (
    MAX_LENGTH_M,
    MAX_NAME_LENGTH,
    MAX_OBJECTS,
    MAX_PRIMITIVES,
    MIN_LENGTH_M,
    Problem,
    load_problem,
    problem_from_dict,
)
from tests.conftest import op_problem


@pytest.fixture(scope="module")
def doc() -> dict:
    return op_problem(3, 0).model_dump(mode="json", exclude_none=True)


def scaled(doc: dict, factor: float) -> dict:
    """Every length of an OP problem times ``factor`` (angles kept): the same problem, bigger
    or smaller."""
    d = copy.deepcopy(doc)

    def xy(p: list) -> list:
        return [p[0] * factor, p[1] * factor, *p[2:]]

    d["table"]["center"], d["table"]["size"] = xy(d["table"]["center"]), xy(d["table"]["size"])
    d["robot"]["base"] = xy(d["robot"]["base"])
    d["hand"]["grasp_depth"] *= factor
    for p in d["hand"]["primitives"]:
        p["center"], p["size"], p["bottom"] = xy(p["center"]), xy(p["size"]), p["bottom"] * factor
    for o in d["objects"]:
        o["shape"]["size"] = [v * factor for v in o["shape"]["size"]]
        o["start"] = xy(o["start"])
    for g in d["goals"]:
        g["pose"] = xy(g["pose"])
    return d


def refused(doc: dict, change: Callable[[dict], object]) -> InputError:
    d = copy.deepcopy(doc)
    change(d)
    with pytest.raises(InputError) as err:
        problem_from_dict(d, "p.yaml")
    return err.value


@pytest.mark.parametrize(
    ("change", "field"),
    [
        (lambda d: d["objects"][0]["start"].__setitem__(2, 1e16), "objects[0].start[2]"),
        (lambda d: d["objects"][1]["start"].__setitem__(2, -1e7), "objects[1].start[2]"),
        (lambda d: d["goals"][0]["pose"].__setitem__(2, 1e16), "goals[0].pose[2]"),
        (lambda d: d["robot"]["base"].__setitem__(2, 1e300), "robot.base[2]"),
    ],
)
def test_an_angle_beyond_1e6_rad_is_refused(doc, change, field: str) -> None:
    err = refused(doc, change)
    assert err.field == field
    assert "less than or equal to 1000000" in err.message or "greater than" in err.message


def test_whole_turns_within_the_bound_load(doc: dict) -> None:
    """A start turned by 1000 whole turns is the same start (the box stays axis-aligned)."""
    d = copy.deepcopy(doc)
    d["objects"][0]["start"][2] += 2000 * 3.141592653589793
    assert problem_from_dict(d).objects[0].start[2] > 6000


@pytest.mark.parametrize(
    ("change", "field"),
    [
        (lambda d: d["table"].__setitem__("size", [1e308, 1e308]), "table.size[0]"),
        (lambda d: d["table"].__setitem__("center", [0.45, 2e3]), "table.center[1]"),
        (
            lambda d: d["objects"][0]["shape"].__setitem__("size", [1e-8, 0.03, 0.03]),
            "objects[0].shape.size[0]",
        ),
        (lambda d: d["hand"].__setitem__("grasp_depth", 5e-6), "hand.grasp_depth"),
        (
            lambda d: d["hand"]["primitives"][2].__setitem__("bottom", 1e4),
            "hand.primitives[2].bottom",
        ),
        (lambda d: d["objects"][2]["start"].__setitem__(0, -1e9), "objects[2].start[0]"),
    ],
)
def test_a_length_outside_the_scales_the_tolerances_hold_for_is_refused(doc, change, field) -> None:
    assert refused(doc, change).field == field


@pytest.mark.parametrize("factor", [1e-3, 1e-2, 10.0, 1e3])
def test_the_op_problem_loads_from_1e_3_to_1e3_times_its_size(doc: dict, factor: float) -> None:
    problem = problem_from_dict(scaled(doc, factor))
    assert problem.table.size[0] == pytest.approx(0.6 * factor)


@pytest.mark.parametrize(("factor", "field"), [(1e-6, "table.size[0]"), (1e308, "table.center[0]")])
def test_the_op_problem_scaled_beyond_is_refused(doc: dict, factor: float, field: str) -> None:
    """By 1e-6 the objects (30 nm) are smaller than the 1e-6 m tolerances and a wrong plan
    validated; by 1e308 the path length was ``inf``."""
    with pytest.raises(InputError) as err:
        problem_from_dict(scaled(doc, factor), "p.yaml")
    assert err.value.field == field


def test_the_bounds_are_the_documented_ones() -> None:
    assert (MIN_LENGTH_M, MAX_LENGTH_M, MAX_NAME_LENGTH) == (1e-5, 1e3, 100)


@pytest.mark.parametrize(
    ("change", "field"),
    [
        (lambda d: d.__setitem__("name", "p" * 101), "name"),
        (lambda d: d["objects"][1].__setitem__("name", "b" * 100_000), "objects[1].name"),
        (
            lambda d: d["hand"]["primitives"][0].__setitem__("name", "f" * 100_000),
            "hand.primitives[0].name",
        ),
        (lambda d: d.__setitem__("family", "x" * 101), "family"),
        (lambda d: d.__setitem__("domain", "x" * 101), "domain"),
        (lambda d: d["goals"][0].__setitem__("object", "t" * 101), "goals[0].object"),
    ],
)
def test_a_name_longer_than_100_characters_is_refused(doc, change, field: str) -> None:
    """100,000-character names took ``tamp show`` 38 s and 1.3 GB."""
    err = refused(doc, change)
    assert err.field == field
    assert "at most 100 characters" in err.message


def test_a_name_of_100_characters_loads(doc: dict) -> None:
    d = copy.deepcopy(doc)
    d["hand"]["primitives"][0]["name"] = "f" * 100
    d["name"] = "p" * 100
    assert isinstance(problem_from_dict(d), Problem)


# ------------------------------------------------------------ the list limits, from both sides
# (docs/reliability.md, Limits: 1 to 100 objects and goals, 0 to 32 hand primitives, 1 to 32
# parts of a compound). Each edge loads; the next count is one line naming the file and the
# list, before any other check looks at its items.


def grid(doc: dict, objects: int, goals: int | None = None) -> dict:
    """The problem's robot and hand with ``objects`` boxes of 4 cm, ten to a row, on a table
    of 1.2 m, and ``goals`` goals (one per object unless given; beyond the objects, the same
    objects again), each 5 cm beside its object's start."""
    d = copy.deepcopy(doc)
    d["table"] = {"center": [0.45, 0.0], "size": [1.2, 1.2]}
    box = {"type": "box", "size": [0.04, 0.04, 0.04]}

    def at(i: int, dx: float = 0.0) -> list[float]:
        return [-0.1 + 0.11 * (i % 10) + dx, -0.55 + 0.11 * (i // 10 % 10), 0.0]

    d["objects"] = [{"name": f"b{i}", "shape": box, "start": at(i)} for i in range(objects)]
    count = objects if goals is None else goals
    d["goals"] = [
        {"object": f"b{i % max(objects, 1)}", "pose": at(i % max(objects, 1), 0.05)}
        for i in range(count)
    ]
    return d


def refused_line(d: dict) -> str:
    with pytest.raises(InputError) as err:
        problem_from_dict(d, "p.yaml")
    return str(err.value)


@pytest.mark.parametrize("count", [1, 100])
def test_one_to_100_objects_and_goals_load(doc: dict, count: int) -> None:
    problem = problem_from_dict(grid(doc, count), "p.yaml")
    assert (len(problem.objects), len(problem.goals)) == (count, count)


@pytest.mark.parametrize(
    ("objects", "goals", "line"),
    [
        (0, 1, "p.yaml: objects: List should have at least 1 item after validation, not 0"),
        (
            101,
            None,
            "p.yaml: objects: List should have at most 100 items after validation, not 101",
        ),
        (3, 0, "p.yaml: goals: List should have at least 1 item after validation, not 0"),
        (100, 101, "p.yaml: goals: List should have at most 100 items after validation, not 101"),
    ],
    ids=["no-object", "101-objects", "no-goal", "101-goals"],
)
def test_objects_and_goals_beyond_1_to_100_are_refused(doc, objects, goals, line) -> None:
    assert refused_line(grid(doc, objects, goals)).startswith(line)


def _primitives(doc: dict, count: int) -> dict:
    d = copy.deepcopy(doc)
    finger = d["hand"]["primitives"][0]
    d["hand"]["primitives"] = [{**finger, "name": f"f{i}"} for i in range(count)]
    return d


@pytest.mark.parametrize("count", [0, 32])
def test_zero_to_32_hand_primitives_load(doc: dict, count: int) -> None:
    """None is a hand that blocks nothing (a suction cup); 32 the most."""
    assert len(problem_from_dict(_primitives(doc, count)).hand.primitives) == count


def test_33_hand_primitives_are_refused(doc: dict) -> None:
    assert refused_line(_primitives(doc, 33)).startswith(
        "p.yaml: hand.primitives: List should have at most 32 items after validation, not 33"
    )


def _compound(doc: dict, parts: int) -> dict:
    d = copy.deepcopy(doc)
    part = {"type": "box", "center": [0.0, 0.0], "size": [0.02, 0.02], "height": 0.03}
    d["objects"][1]["shape"] = {"type": "compound", "parts": [part] * parts}
    return d


@pytest.mark.parametrize("parts", [1, 32])
def test_a_compound_of_1_to_32_parts_loads(doc: dict, parts: int) -> None:
    shape = problem_from_dict(_compound(doc, parts)).objects[1].shape
    assert len(shape.parts) == parts


@pytest.mark.parametrize(
    ("parts", "says"), [(0, "at least 1 item after validation, not 0"), (33, "at most 32 items")]
)
def test_a_compound_of_no_part_or_33_is_refused(doc: dict, parts: int, says: str) -> None:
    assert refused_line(_compound(doc, parts)).startswith(
        f"p.yaml: objects[1].shape.parts: List should have {says}"
    )


def test_a_million_wrong_objects_are_reported_at_the_first(tmp_path, doc: dict) -> None:
    """Lists are validated fail-fast: 999,000 objects that are not objects are one error, at
    ``objects[0]``, not one per item nor the list's length; so are the 300,000 that fit in a
    problem file (YAML files are at most 1 MB), named there by file and field."""
    import json

    from pydantic import ValidationError

    d = copy.deepcopy(doc)
    d["objects"] = [0] * 999_000
    with pytest.raises(ValidationError) as err:
        Problem.model_validate(d)
    assert [e["loc"] for e in err.value.errors()] == [("objects", 0)]
    d["objects"] = [0] * 300_000
    path = tmp_path / "p.yaml"
    path.write_text(json.dumps(d, separators=(",", ":")))  # JSON is YAML
    with pytest.raises(InputError) as refused:
        load_problem(path)
    assert (refused.value.source, refused.value.field) == (str(path), "objects[0]")


# ------------------------------------------------------- the magnitudes, from both sides
# (angles at most 1e6 rad, lengths 1e-5 to 1e3 m, a primitive's bottom 0 to 1e3 m,
# coordinates at most 1e3 m from the origin): the bound itself loads, the next double does not.


def _set(doc: dict, field: str, value: float) -> dict:
    d = copy.deepcopy(doc)
    if field == "robot.base[2]":
        d["robot"]["base"][2] = value
    elif field == "robot.base[0]":
        d["robot"]["base"][0] = value
    elif field == "hand.grasp_depth":
        d["hand"]["grasp_depth"] = value
    elif field == "table.size[0]":
        d["table"]["size"][0] = value
    elif field == "hand.primitives[2].bottom":
        d["hand"]["primitives"][2]["bottom"] = value
    elif field == "objects[1].start[2]":  # a cylinder turns by any angle
        d["objects"][1]["shape"] = {"type": "cylinder", "radius": 0.015, "height": 0.05}
        d["objects"][1]["start"][2] = value
    else:
        raise AssertionError(field)
    return d


EDGES = [
    ("robot.base[2]", MAX_ANGLE_RAD, math.inf, "less than or equal to 1000000"),
    ("robot.base[2]", -MAX_ANGLE_RAD, -math.inf, "greater than or equal to -1000000"),
    ("objects[1].start[2]", MAX_ANGLE_RAD, math.inf, "less than or equal to 1000000"),
    ("hand.grasp_depth", MIN_LENGTH_M, 0.0, "greater than or equal to 0.00001"),
    ("table.size[0]", MAX_LENGTH_M, math.inf, "less than or equal to 1000"),
    ("hand.primitives[2].bottom", 0.0, -math.inf, "greater than or equal to 0"),
    ("hand.primitives[2].bottom", MAX_LENGTH_M, math.inf, "less than or equal to 1000"),
    ("robot.base[0]", MAX_LENGTH_M, math.inf, "less than or equal to 1000"),
    ("robot.base[0]", -MAX_LENGTH_M, -math.inf, "greater than or equal to -1000"),
]


@pytest.mark.parametrize(("field", "edge", "beyond", "says"), EDGES)
def test_each_magnitude_loads_at_its_bound_and_not_a_double_beyond(
    doc: dict, field: str, edge: float, beyond: float, says: str
) -> None:
    problem_from_dict(_set(doc, field, edge), "p.yaml")
    line = refused_line(_set(doc, field, math.nextafter(edge, beyond)))
    assert line.startswith(f"p.yaml: {field}: Input should be {says}"), line


def test_the_list_and_angle_bounds_are_the_documented_ones() -> None:
    assert (MAX_OBJECTS, MAX_PRIMITIVES, MAX_ANGLE_RAD) == (100, 32, 1e6)
