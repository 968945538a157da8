"""The reader of every input file (``tamp_core/files.py``) and the one-line errors it raises.

What the parsed document is (JSON data, by the YAML 1.2 core schema), every limit from both
sides, and the error line: short, one line, printable, naming the file and where.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from tamp_core.errors import LINE_LIMIT, InputError, shown
from tamp_core.files import (
    MAX_BYTES,
    MAX_DEPTH,
    MAX_KEYS,
    MAX_VALUES,
    MAX_YAML_BYTES,
    check_document,
    load_json,
    load_yaml,
    output_dir,
    output_file,
    read_text,
)


def _yaml(tmp_path: Path, text: str | bytes) -> object:
    path = tmp_path / "f.yaml"
    path.write_bytes(text.encode() if isinstance(text, str) else text)
    return load_yaml(path)


def _refused(tmp_path: Path, text: str | bytes, loader=_yaml) -> InputError:
    with pytest.raises(InputError) as err:
        loader(tmp_path, text)
    return err.value


def _json(tmp_path: Path, text: str | bytes) -> object:
    path = tmp_path / "f.json"
    path.write_bytes(text.encode() if isinstance(text, str) else text)
    return load_json(path)


@pytest.mark.parametrize(
    ("text", "value"),
    [
        ("on", "on"),
        ("yes", "yes"),
        ("No", "No"),
        ("true", True),
        ("FALSE", False),
        ("1e-3", 0.001),
        ("-2.5E+2", -250.0),
        (".5", 0.5),
        ("3", 3),
        ("+3", 3),
        ("0o17", 15),
        ("0x1F", 31),
        ("017", 17),
        ("1_000", "1_000"),
        ("1:30", "1:30"),
        ("2024-01-01", "2024-01-01"),
        ("~", None),
        ("null", None),
        ("", None),
        ("0b101", "0b101"),
    ],
)
def test_yaml_1_2_core_schema(tmp_path: Path, text: str, value: object) -> None:
    """Scalars resolve as YAML 1.2's core schema says, not as YAML 1.1 (PyYAML's default)."""
    assert _yaml(tmp_path, f"a: {text}\n") == {"a": value}


@pytest.mark.parametrize("text", [".inf", "-.Inf", ".NaN"])
def test_yaml_special_floats_load_as_floats(tmp_path: Path, text: str) -> None:
    """Non-finite numbers load (the schemas refuse them, naming the field)."""
    assert not math.isfinite(_yaml(tmp_path, f"a: {text}\n")["a"])


@pytest.mark.parametrize(
    "text", ["!!set {a, b}", "!!binary aGk=", "!!timestamp 2024-01-01", "!!omap [a: 1]"]
)
def test_non_json_tags_are_refused(tmp_path: Path, text: str) -> None:
    err = _refused(tmp_path, f"x: 1\na: {text}\n")
    assert err.field == "line 2, column 4" and "not allowed" in err.message


@pytest.mark.parametrize("text", ["!!int abc", "!!float x", "!!bool maybe"])
def test_explicit_tags_check_their_values(tmp_path: Path, text: str) -> None:
    assert "not a" in _refused(tmp_path, f"a: {text}\n").message


def test_python_tags_are_refused(tmp_path: Path) -> None:
    err = _refused(tmp_path, "a: !!python/object/apply:os.system ['true']\n")
    assert "malformed YAML" in err.message


def test_duplicate_keys_name_the_second(tmp_path: Path) -> None:
    err = _refused(tmp_path, "a: 1\nb:\n  c: 1\n  c: 2\n")
    assert (err.field, err.message) == ("line 4, column 3", "duplicate key 'c'")


def test_merge_keys_still_merge(tmp_path: Path) -> None:
    assert _yaml(tmp_path, "base: &b {x: 1}\nuse:\n  <<: *b\n  y: 2\n")["use"] == {"x": 1, "y": 2}


def test_a_bom_is_dropped(tmp_path: Path) -> None:
    assert _yaml(tmp_path, b"\xef\xbb\xbfa: 1\n") == {"a": 1}


def test_not_utf8_names_line_and_column(tmp_path: Path) -> None:
    err = _refused(tmp_path, b"a: 1\nname: caf\xe9\n")
    assert err.field == "line 2, column 10" and "0xe9" in err.message


def test_control_characters_name_where(tmp_path: Path) -> None:
    err = _refused(tmp_path, "a: 1\nb: x\x07y\n")
    assert err.field == "line 2, column 5" and "not allowed in YAML" in err.message


def test_size_limit_from_both_sides(tmp_path: Path) -> None:
    """10 MB for JSON (a plan), 1 MB for YAML (a problem, a pipeline)."""
    path = tmp_path / "f.json"
    path.write_bytes(b" " * (MAX_BYTES - 2) + b"{}")
    assert load_json(path) == {}
    path.write_bytes(b" " * (MAX_BYTES - 1) + b"{}")
    with pytest.raises(InputError, match="larger than 10 MB"):
        load_json(path)
    path = tmp_path / "f.yaml"
    path.write_bytes(b"#" * (MAX_YAML_BYTES - 6) + b"\na: 1\n")  # exactly 1 MB
    assert load_yaml(path) == {"a": 1}
    path.write_bytes(b"#" * (MAX_YAML_BYTES - 5) + b"\na: 1\n")
    with pytest.raises(InputError, match="larger than 1 MB"):
        load_yaml(path)


def test_a_folder_cannot_be_read(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="cannot read"):
        read_text(tmp_path)


def test_depth_limit_from_both_sides() -> None:
    """100 nested lists are allowed, 101 are not; the error names where the 101st starts (a
    field path cut at 80 characters)."""
    ok: object = 1
    for _ in range(MAX_DEPTH):
        ok = [ok]
    check_document(ok, "f")
    with pytest.raises(InputError, match="nested more than 100 levels") as err:
        check_document({"a": ok}, "f")
    field = "a" + "[0]" * (MAX_DEPTH - 1)  # cut in the middle: its start and its end stay
    assert len(err.value.field) == 80 and "…" in err.value.field
    assert field.startswith(err.value.field.split("…")[0])
    assert field.endswith(err.value.field.split("…")[1])


def test_values_limit_counts_aliases_as_copies() -> None:
    """A list shared a thousand times is a thousand copies: a bomb is refused in linear time."""
    shared = list(range(MAX_VALUES // 1000))
    check_document([shared] * 990, "f")
    with pytest.raises(InputError, match="more than 1,000,000 values"):
        check_document([shared] * 1000, "f")


def test_keys_limit() -> None:
    check_document({str(i): i for i in range(MAX_KEYS)}, "f")
    with pytest.raises(InputError, match="more than 1000 keys"):
        check_document({"a": {str(i): i for i in range(MAX_KEYS + 1)}}, "f")


def test_keys_must_be_strings(tmp_path: Path) -> None:
    err = _refused(tmp_path, "a:\n  1: x\n")
    assert err.field == "a" and "a key must be a string" in err.message


def test_recursive_alias(tmp_path: Path) -> None:
    err = _refused(tmp_path, "a: &x [1, *x]\n")
    assert err.field == "a[1]" and "recursive alias" in err.message


def test_long_integers_are_named_by_field(tmp_path: Path) -> None:
    assert _yaml(tmp_path, "a: " + "9" * 4300 + "\n")["a"] == int("9" * 4300)
    err = _refused(tmp_path, "a: [1, " + "9" * 4301 + "]\n")
    assert err.field == "a[1]" and "4301 digits" in err.message
    err = _refused(tmp_path, '{"a": {"b": -' + "9" * 5000 + "}}", loader=_json)
    assert err.field == "a.b" and "5000 digits" in err.message


def test_json_duplicate_keys_and_depth(tmp_path: Path) -> None:
    err = _refused(tmp_path, '{"a": {"b": 1, "b": 2}}', loader=_json)
    assert (err.field, err.message) == ("a", "duplicate key 'b'")
    err = _refused(tmp_path, "[" * 100_000 + "]" * 100_000, loader=_json)
    assert "nested more than" in err.message


def test_json_syntax_errors_give_line_and_column(tmp_path: Path) -> None:
    err = _refused(tmp_path, '{\n  "a": 1,\n  "b": \n}', loader=_json)
    assert err.field == "line 4, column 1" and err.message.startswith("malformed JSON")


def test_json_data_round_trips(tmp_path: Path) -> None:
    doc = {"a": [1, 2.5, None, True, "x"], "b": {"c": []}}
    assert _json(tmp_path, json.dumps(doc)) == doc


# --------------------------------------------------------------------- the error line


def test_error_line_is_short_printable_and_one_line() -> None:
    err = InputError("p.yaml", "objects[0]." + "k\n" * 500, "got " + "x" * 10_000 + "\n\x00")
    text = str(err)
    assert "\n" not in text and "\x00" not in text
    assert len("tamp: error: " + text) <= LINE_LIMIT
    assert text.startswith("p.yaml: objects[0].k\\nk\\n") and "…" in text
    assert text.endswith("x\\n\\x00")  # the end of a message survives the cut


def test_lone_surrogates_are_escaped() -> None:
    text = str(InputError("p.yaml", "a\ud800", "b"))
    assert text == "p.yaml: a\\ud800: b"
    text.encode("utf-8")  # printable on any terminal


def test_shown_is_bounded_however_big_the_value() -> None:
    deep: list = []
    for _ in range(1000):
        deep = [deep, deep]
    assert len(shown(deep)) <= 60
    assert "digits" in shown(10**5000)
    loop: list = []
    loop.append(loop)
    assert len(shown(loop)) <= 60


# --------------------------------------------------------------------- outputs


def test_output_dir_creates_or_explains(tmp_path: Path) -> None:
    assert output_dir(tmp_path / "a" / "b", "tamp solve", "--out").is_dir()
    (tmp_path / "f").write_text("")
    with pytest.raises(InputError, match="is a file, not a folder") as err:
        output_dir(tmp_path / "f", "tamp solve", "--out")
    assert (err.value.source, err.value.field) == ("tamp solve", "--out")
    with pytest.raises(InputError, match="cannot create the folder"):
        output_dir(tmp_path / "f" / "sub", "tamp solve", "--out")


def test_output_file_checks_folder_kind_and_suffix(tmp_path: Path) -> None:
    assert output_file(tmp_path / "new" / "x.png", "tamp show", "-o", (".png",)).parent.is_dir()
    with pytest.raises(InputError, match="is a folder, not a file"):
        output_file(tmp_path / "new", "tamp show", "-o")
    with pytest.raises(InputError, match=r"unknown format '\.xyz'; use one of \.png"):
        output_file(tmp_path / "x.xyz", "tamp show", "-o", (".png",))
    with pytest.raises(InputError, match=r"unknown format '\(none\)'"):
        output_file(tmp_path / "x", "tamp show", "-o", (".png",))


def test_the_pure_python_parser_reads_the_same(tmp_path: Path) -> None:
    """Without libyaml the loader falls back to PyYAML's own parser, with the same schema and
    checks (a subprocess, so that this process keeps libyaml)."""
    import subprocess
    import sys

    path = tmp_path / "f.yaml"
    path.write_text("a: [on, 1e-3, 0x1F, true, ~]\nb: {c: 2024-01-01}\n")
    code = (
        "import sys, json, yaml\n"
        "del yaml.CSafeLoader\n"
        "from tamp_core import files\n"
        "assert files._Loader.__mro__[1] is yaml.SafeLoader\n"
        "print(json.dumps(files.load_yaml(sys.argv[1])))\n"
        "try:\n"
        "    files.load_yaml(sys.argv[2])\n"
        "except files.InputError as err:\n"
        "    print(err)\n"
    )
    dup = tmp_path / "dup.yaml"
    dup.write_text("a: 1\na: 2\n")
    done = subprocess.run(
        [sys.executable, "-c", code, str(path), str(dup)],
        capture_output=True,
        text=True,
        check=True,
    )
    first, second = done.stdout.splitlines()
    assert json.loads(first) == {"a": ["on", 0.001, 31, True, None], "b": {"c": "2024-01-01"}}
    assert second == f"{dup}: line 2, column 1: duplicate key 'a'"


# --------------------------------------------------------------------- exactly what is read


@pytest.mark.parametrize(
    ("text", "value"),
    [("-3", -3), ("-017", -17), ("+0x1F", "+0x1F"), ("-0x1F", "-0x1F"), ("-0o17", "-0o17")],
)
def test_yaml_signed_integers(tmp_path: Path, text: str, value: object) -> None:
    """The core schema signs decimal integers only: a signed hex or octal one is a string."""
    assert _yaml(tmp_path, f"a: {text}\n") == {"a": value}


def test_a_hex_integer_counts_its_digits_not_its_prefix(tmp_path: Path) -> None:
    assert _yaml(tmp_path, "a: 0x" + "f" * 4300 + "\n")["a"] == int("f" * 4300, 16)
    err = _refused(tmp_path, "a: 0x" + "f" * 4301 + "\n")
    assert err.field == "a" and "4301 digits" in err.message


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("!!int 1.5", "not an integer: '1.5'"),
        ("!!float x", "not a number: 'x'"),
        ("!!bool yes", "not a boolean: 'yes'"),
    ],
)
def test_a_tagged_scalar_that_is_not_its_type_is_named(tmp_path, text, message) -> None:
    err = _refused(tmp_path, f"a: {text}\n")
    assert err.message.endswith(message), err


def test_each_reading_error_names_the_file(tmp_path: Path) -> None:
    path = str(tmp_path / "f.json")
    for text in ("[1, ]", "[" * 200 + "]" * 200, '{"a": ' + "9" * 5000 + "}"):
        assert _refused(tmp_path, text, loader=_json).source == path, text
    path = str(tmp_path / "f.yaml")
    for text in ("a: [1,\n", "a: !!python/name:os.system x\n", "[" * 200 + "]" * 200):
        assert _refused(tmp_path, text).source == path, text


def test_a_yaml_syntax_error_gives_line_and_column(tmp_path: Path) -> None:
    err = _refused(tmp_path, "a: 1\nb: [2,\n")
    assert err.field == "line 3, column 1" and err.message.startswith("malformed YAML")


@pytest.mark.parametrize(
    ("text", "where"),
    [
        ("\n[1, ]", "line 2, column 5"),
        ("[1,\n ]", "line 2, column 2"),
        ("\n\n  ]", "line 3, column 3"),
    ],
)
def test_a_json_error_is_placed_from_the_first_character(tmp_path, text, where) -> None:
    """A newline first counts as a line; a column counts from the last newline before."""
    assert _refused(tmp_path, text, loader=_json).field == where


@pytest.mark.parametrize(
    ("text", "where"), [("\nab\x07", "line 2, column 3"), ("\n\nab\x07", "line 3, column 3")]
)
def test_a_character_not_allowed_is_placed_from_the_first_character(tmp_path, text, where):
    """A newline first counts as a line; a column counts from the last newline before."""
    err = _refused(tmp_path, text)
    assert (err.field, err.message.startswith("not allowed in YAML")) == (where, True)


def test_a_json_integer_of_4300_digits_is_read(tmp_path: Path) -> None:
    assert _json(tmp_path, '{"a": ' + "9" * 4300 + "}") == {"a": int("9" * 4300)}


def test_a_folder_that_cannot_be_created_says_why(tmp_path: Path) -> None:
    (tmp_path / "f").write_text("")
    with pytest.raises(InputError) as err:
        output_dir(tmp_path / "f" / "sub", "tamp solve", "--out")
    assert str(err.value) == (
        f"tamp solve: --out: cannot create the folder {tmp_path / 'f' / 'sub'}: Not a directory"
    )
