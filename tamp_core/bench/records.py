"""The records of ``runs.jsonl``: their schema, and reading them back without trusting them.

``tamp bench --resume`` decides from the records what is left to run, and the table is built
from them, so every line is checked before anything uses it: read with the limits of
:mod:`tamp_core.files` (a bounded size per line and per file, UTF-8, nesting, integer digits, no
duplicate keys), then validated against :class:`RunRecord`, strictly as JSON data, as the plan
file is (``"1"`` is no trial, ``true`` no number, ``NaN`` no time). A bad line is one
:class:`~tamp_core.errors.InputError` naming ``runs.jsonl:LINE`` and the field, and so is a
second record of one (suite, method, trial): the table would count that run twice.

A writer killed mid-line leaves a last line without its newline (a *torn* line): it is no
record, its run is redone, and :func:`drop_torn_tail` cuts it off before the next append, so
that a torn line never ends up inside the file. Anywhere but at the end, a line that does not
parse is an error. Records are written by :func:`append_record`: one ``write`` of one whole
line to a file opened for appending (never through a symlink), then ``fsync``; a record that
would not pass the check on reading is written as an ``error`` record instead, so that the
benchmark's own lines always read back.

``docs/benchmark.md`` (Stopping and resuming, Outputs) documents the rules.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any

from pydantic import (
    BeforeValidator,
    Field,
    Strict,
    ValidationError,
    ValidationInfo,
    field_validator,
)

from tamp_core.bench.suites import MAX_SEED, check_suite, parse_suite, suite_name
from tamp_core.errors import InputError, from_validation_error, shown
from tamp_core.files import MAX_DEPTH, check_document, flush_folder
from tamp_core.files import _integer as _json_integer  # the loader's hooks, so that a line is
from tamp_core.files import _pairs as _json_pairs  # parsed exactly as load_json parses a file
from tamp_core.model.problem import Number, integral
from tamp_core.pipeline import BUILTIN, MAX_TIMEOUT_S
from tamp_core.plan import Count, Seconds, Stats, Status

RUNS = "runs.jsonl"
MAX_LINE_BYTES = 100_000
"""The longest record line: a record is about 700 bytes, and its message at most
:data:`MAX_MESSAGE` characters."""
MAX_FILE_BYTES = 200_000_000
"""The largest ``runs.jsonl`` read (200 MB): twice :data:`~tamp_core.bench.suites.MAX_RUNS`
records of a kilobyte."""
MAX_MESSAGE = 2_000
"""The longest message recorded: a component's exception can be as long as its input, and one
record is one line; a longer one is cut (its beginning kept)."""
MAX_MAGNITUDE = 1e12
"""The largest absolute value of any number in a record: a time of 30,000 years, a count of a
trillion. A table's mean of larger ones overflows a float (10**400 is an integer JSON allows)."""
MAX_TEXT = 1_000
"""The longest suite, method, problem or host name."""

SOLVED_FIELDS: tuple[str, ...] = (
    "total_s",
    "task_planning_s",
    "grounding_s",
    "iis_s",
    "motion_planning_s",
)
SOLVED_FIELDS += ("makespan", "ee_displacement_m")
"""What the table reads of a solved run: every solved record has them (a crashed or timed out
run may have none)."""

Name = Annotated[str, Field(min_length=1, max_length=MAX_TEXT)]


SeedNumber = Annotated[int, Strict(), Field(ge=0, le=MAX_SEED), BeforeValidator(integral)]
"""A trial's or a problem's seed: a JSON integer (see :data:`~tamp_core.model.problem.Integer`)."""


class RunRecord(Stats):
    """One line of ``runs.jsonl``: the run's key, what became of it, the plan's statistics
    (every field of :class:`~tamp_core.plan.Stats`, each optional: a crashed run has none) and
    how the benchmark ran it. Unknown keys are refused; fields added over time (``timeout_s``,
    ``wall_s``, ``host``, ``makespan_lower_bound``, ``problem``) may be missing, as in records
    written before them."""

    suite: Name
    method: Name
    trial: SeedNumber
    """The trial, which is its problem's seed (``--trials N``: 0..N-1; ``--seeds A..B``)."""
    seed: SeedNumber | None = None
    """The problem's seed, said outright so that a record is reproducible without knowing
    the convention: its suite and seed are its problem (``tamp generate ... --seed SEED``).
    Equal to ``trial``; missing in records written before it."""
    problem: Name | None = None
    status: Status
    message: Annotated[str, Field(max_length=MAX_LINE_BYTES)] = ""
    makespan_lower_bound: Count | None = None
    timeout_s: Annotated[Number, Field(gt=0, le=MAX_TIMEOUT_S)] | None = None
    wall_s: Seconds | None = None
    host: Name | None = None

    @field_validator("*")
    @classmethod
    def _bounded(cls, value: Any) -> Any:
        number = isinstance(value, int | float) and not isinstance(value, bool)
        if number and abs(value) > MAX_MAGNITUDE:
            raise ValueError(f"beyond ±{MAX_MAGNITUDE:g}")
        return value

    @field_validator("suite", "method", "problem", "host")
    @classmethod
    def _printable(cls, value: str | None) -> str | None:
        if value is not None and (not value.isprintable() or value != value.strip()):
            raise ValueError("a name of printable characters, without blanks around it")
        return value

    @field_validator("suite")
    @classmethod
    def _canonical(cls, value: str) -> str:
        canonical = suite_name(parse_suite(value.lower()))
        if value != canonical:
            raise ValueError(f"not a suite's canonical name (that is {shown(canonical)})")
        return value

    @field_validator("seed")
    @classmethod
    def _seed_is_trial(cls, value: int | None, info: ValidationInfo) -> int | None:
        """A seed other than the trial would give one record two problems: the one its key
        (``--resume``) says and the one it names."""
        trial = info.data.get("trial")
        if value is not None and trial is not None and value != trial:
            raise ValueError(f"expected the trial, {trial} (a trial's seed is its number)")
        return value


def record_key(record: dict) -> tuple[str, str, int]:
    """The (suite, method, trial) a record is about: what ``--resume`` matches on."""
    return (record["suite"], record["method"], record["trial"])


@dataclass
class Records:
    """What :func:`load_records` read: the records, and where a torn last line starts."""

    records: list[dict] = field(default_factory=list)
    torn_at: int | None = None
    """The byte offset of a torn last line (a writer killed mid-line), None without one."""


def load_records(path: Path, registry=None) -> Records:
    """Every record of ``path``, checked; a torn last line is left out and located.

    With a ``registry``, each suite must be one ``--suite`` accepts (an installed family, a
    shape, size and density it takes), by its canonical name (``op-6``, never ``op-box-6``).
    Every method must be a built-in pipeline, a file that exists, or name a pipeline file
    (``*.yaml``, ``*.yml``: it may have been moved since)."""
    if not path.exists():
        return Records()
    try:
        size = path.stat().st_size
        f = path.open("rb")
    except OSError as err:
        raise InputError(str(path), "", f"cannot read: {err.strerror or err}") from None
    if size > MAX_FILE_BYTES:
        f.close()
        raise InputError(
            str(path), "", f"larger than {MAX_FILE_BYTES / 1e6:g} MB: refused without reading it"
        )
    out = Records()
    first: dict[tuple, int] = {}
    names = _Names(registry)
    offset, number = 0, 0
    with f:
        while raw := f.readline(MAX_LINE_BYTES + 1):
            number += 1
            where = f"{path}:{number}"
            if not raw.endswith(b"\n"):  # longer than the limit, or the last line
                if len(raw) > MAX_LINE_BYTES:
                    raise InputError(where, "", f"a line longer than {MAX_LINE_BYTES:,} bytes")
                if _torn(raw):  # the last line, cut short by a killed writer: not a record
                    out.torn_at = offset
                    break
            record = check_line(raw, where)
            names.check(record, where)
            key = record_key(record)
            if key in first:
                raise InputError(
                    where,
                    "(suite, method, trial)",
                    f"a second record of ({shown(key[0])}, {shown(key[1])}, {key[2]}): line "
                    f"{first[key]} has it already",
                )
            first[key] = number
            out.records.append(record)
            offset += len(raw)
    return out


def read_records(path: Path, registry=None) -> list[dict]:
    """The checked records of ``runs.jsonl`` (:func:`load_records`), a torn last line left out."""
    return load_records(path, registry).records


def _torn(raw: bytes) -> bool:
    """Whether a last line without its newline is what a killed writer leaves: no whole JSON
    value (a line cut short never is one; a whole record that only lost its newline is kept)."""
    try:
        json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError):
        return True
    return False


def check_line(raw: bytes, where: str) -> dict:
    """One line as a checked record (its values normalised: ``3.0`` is trial 3), or an
    :class:`InputError` naming ``where`` (``runs.jsonl:LINE``) and the field."""
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as err:
        raise InputError(
            where, f"column {err.start + 1}", f"not UTF-8 (byte 0x{raw[err.start]:02x})"
        ) from None
    text = text.removesuffix("\n").removesuffix("\r")
    if not text.strip():
        raise InputError(where, "", "an empty line, not a record")
    try:
        data = json.loads(text, parse_int=_json_integer, object_pairs_hook=_json_pairs)
    except json.JSONDecodeError as err:
        cut = err.pos >= len(text.rstrip()) or err.msg.startswith("Unterminated")
        hint = " (a line cut short? remove it to resume)" if cut else ""
        raise InputError(where, f"column {err.colno}", f"malformed JSON: {err.msg}{hint}") from None
    except RecursionError:
        raise InputError(where, "", f"nested more than {MAX_DEPTH} levels deep") from None
    check_document(data, where)
    if not isinstance(data, dict):
        raise InputError(where, "(top level)", f"expected a record (an object), got {shown(data)}")
    try:
        record = RunRecord.model_validate(data)
    except ValidationError as err:
        raise from_validation_error(where, err) from None
    checked = record.model_dump(exclude_unset=True)
    if record.status == "solved":
        for name in SOLVED_FIELDS:
            if checked.get(name) is None:
                raise InputError(where, name, "a solved run has one: missing or null")
    return checked


class _Names:
    """Checks each distinct suite and method once: against the registry and the pipelines."""

    def __init__(self, registry) -> None:
        self.registry = registry
        self.good: set[tuple[str, str]] = set()

    def check(self, record: dict, where: str) -> None:
        for name in ("suite", "method"):
            value = record[name]
            if (name, value) in self.good:
                continue
            if name == "suite" and self.registry is not None:
                try:
                    canonical = check_suite(value, self.registry).name
                except InputError as err:
                    raise InputError(where, "suite", err.message) from None
                if value != canonical:  # op-box-6: op-6 in another name, another --resume key
                    raise InputError(
                        where,
                        "suite",
                        f"not a suite's canonical name (that is {shown(canonical)})",
                    )
            if name == "method" and not _a_method(value):
                raise InputError(
                    where,
                    "method",
                    f"{shown(value)}: neither a built-in pipeline nor a pipeline file",
                )
            self.good.add((name, value))


def _a_method(method: str) -> bool:
    if method in BUILTIN or method.lower().endswith((".yaml", ".yml")):
        return True
    try:
        return Path(method).is_file()
    except (OSError, ValueError):
        return False


# --------------------------------------------------------------------------------- writing


def record_line(record: dict) -> bytes:
    """``record`` as one line of ``runs.jsonl``, as :func:`check_line` will read it back.

    The message is cut to :data:`MAX_MESSAGE` characters; a record that still fails the check
    (a component that reported a non-finite number, a plugin family's odd name) becomes an
    ``error`` record that says why, so that the benchmark never writes a line it refuses."""
    record = dict(record)
    if isinstance(record.get("message"), str) and len(record["message"]) > MAX_MESSAGE:
        record["message"] = record["message"][: MAX_MESSAGE - 1] + "…"
    try:
        line = json.dumps(record).encode() + b"\n"  # NaN too: the check names its field
        check_line(line, RUNS)
        return line
    except (InputError, ValueError, TypeError) as err:
        fields = ("suite", "method", "trial", "seed", "timeout_s", "wall_s", "host")
        kept = {k: record[k] for k in fields if record.get(k) is not None}
        reason = f"the run's record was refused: {err}"[:MAX_MESSAGE]
        fallback = {**kept, "status": "error", "message": reason}
        return json.dumps(fallback, allow_nan=False).encode() + b"\n"


def append_record(path: Path, record: dict) -> None:
    """Append one record as one line, then ``fsync``: a kill leaves the file as it was, or with
    the whole line, or (mid-write) with a torn last line, never less of what was there.

    The file is opened for appending, never through a symlink. When the file does not end with
    a newline (a record that lost its own, or a torn line that was not cut off), the record
    starts on a new line, so that no line is ever joined to the one before it."""
    line = record_line(record)
    flags = os.O_RDWR | os.O_APPEND | os.O_CREAT | os.O_NOFOLLOW | os.O_CLOEXEC
    try:
        fd = os.open(path, flags, 0o644)
    except OSError as err:
        raise InputError(str(path), "", f"cannot append: {err.strerror or err}") from None
    try:
        size = os.fstat(fd).st_size
        if size and os.pread(fd, 1, size - 1) != b"\n":
            line = b"\n" + line
        view = memoryview(line)
        while view:
            view = view[os.write(fd, view) :]
        os.fsync(fd)
    finally:
        os.close(fd)
    if not size:
        flush_folder(path.parent)  # the new file's name, too, survives a power cut


def drop_torn_tail(path: Path, torn_at: int) -> None:
    """Cut off a torn last line (from byte ``torn_at``), which :func:`load_records` found: it
    is no record, and past the next append it would sit inside the file. Only a benchmark that
    holds the folder's lock calls this."""
    try:
        fd = os.open(path, os.O_WRONLY | os.O_NOFOLLOW | os.O_CLOEXEC)
    except OSError as err:
        raise InputError(str(path), "", f"cannot repair: {err.strerror or err}") from None
    try:
        os.ftruncate(fd, torn_at)
        os.fsync(fd)
    finally:
        os.close(fd)
