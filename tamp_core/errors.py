"""Errors a user can act on.

Bad input must end in one line that names the file, the field and what was expected (exit
code 2), never a traceback. Every loader raises :class:`InputError`; the CLI prints it.

The line stays one short line whatever the input holds: every value echoed from the input goes
through :func:`shown` (a bounded ``repr``), and :class:`InputError` escapes what is not
printable (a newline in a key, a lone surrogate) and cuts the line to :data:`LINE_LIMIT`.
"""

from __future__ import annotations

import re
import reprlib
from collections.abc import Sequence
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # a type only: ``tamp --help`` imports this module, and pydantic costs 50 ms
    from pydantic import ValidationError

LINE_LIMIT = 300
"""The longest error line, ``tamp: error: `` included, when the file's path is short."""
SHOWN_LIMIT = 60
"""The longest echo of an input value inside a message."""
FIELD_LIMIT = 80
"""The longest field path (an unknown key can be as long as the file)."""
_PREFIX = len("tamp: error: ")


class InputError(Exception):
    """Bad input from the user: a file, a field in it, and what was expected."""

    def __init__(self, source: str, field: str, message: str) -> None:
        source, field = _printable(source, 2 * FIELD_LIMIT), _printable(field, FIELD_LIMIT)
        room = LINE_LIMIT - _PREFIX - len(source) - len(field) - 4
        self.source, self.field = source, field
        self.message = _cut_message(_printable(message, 2 * LINE_LIMIT), room)
        super().__init__(
            f"{source}: {field}: {self.message}" if field else f"{source}: {self.message}"
        )

    def __reduce__(self) -> tuple[type[InputError], tuple[str, str, str]]:
        """Picklable, so that bad input found in a supervised solve's child is bad input in
        the parent too (exit 2)."""
        return type(self), (self.source, self.field, self.message)


class ComponentError(InputError):
    """A plugin component that was asked for is not installed or failed to load."""


def _printable(text: str, limit: int) -> str:
    """``text`` as one line of at most ``limit`` characters: non-printable characters escaped
    (``\\n``, ``\\x00``), the rest cut in the middle (:func:`cut_middle`)."""
    text = text if len(text) <= 2 * limit else text[:limit] + text[-limit:]
    if not text.isprintable():
        text = "".join(c if c.isprintable() else ascii(c)[1:-1] for c in text)
    return cut_middle(text, limit)


def cut_middle(text: str, limit: int) -> str:
    """``text`` in at most ``limit`` characters: its beginning (what is wrong) and its end (the
    name of a file, what to do), with an ellipsis for what lies between, cut at spaces where
    there are some near."""
    if len(text) <= limit:
        return text
    tail_room = (limit - 1) // 3
    head_room = limit - 1 - tail_room
    head, tail = text[:head_room], text[len(text) - tail_room :]
    space = head.rfind(" ", head_room * 3 // 4)
    head = head[:space] if space > 0 else head
    space = tail.find(" ", 0, tail_room // 4)
    tail = tail[space + 1 :] if space >= 0 else tail
    return f"{head}…{tail}"


_GOT = re.compile(r" \(got [^()]*(?:\([^()]*\)[^()]*)*\)$")
"""The echo of the value given, at the end of a message: the first thing to go when the
message is too long, since the user wrote the value (and :func:`shown` bounded it)."""


def _cut_message(message: str, room: int) -> str:
    """``message`` in at most ``room`` characters (at least SHOWN_LIMIT). A message too long
    loses first its echo of the value given; then it keeps its beginning (what is wrong) and
    its last clause after ": " (what to do) when that is short, else its last third, cutting
    what lies between."""
    room = max(room, SHOWN_LIMIT)
    if len(message) <= room:
        return message
    message = _GOT.sub("", message)
    if len(message) <= room:
        return message
    cut = message.rfind(": ")
    tail = message[cut:] if cut > 0 else ""
    if not tail or len(tail) > room // 2:
        return cut_middle(message, room)
    head = message[: room - len(tail) - 1]
    space = head.rfind(" ", len(head) * 3 // 4)
    return (head[:space] if space > 0 else head) + "…" + tail


class _Shown(reprlib.Repr):
    """``repr`` bounded in length and depth, safe on integers too long to convert."""

    def __init__(self) -> None:
        super().__init__()
        self.maxlevel, self.maxstring, self.maxother = 3, SHOWN_LIMIT, SHOWN_LIMIT
        self.maxlist = self.maxtuple = self.maxdict = self.maxset = 4

    def repr_int(self, x: int, level: int) -> str:
        if x.bit_length() > 3 * SHOWN_LIMIT:
            return f"<an integer of about {int(x.bit_length() * 0.30103) + 1} digits>"
        return super().repr_int(x, level)


_SHOWN = _Shown()


def shown(value: object) -> str:
    """A short ``repr`` of an input value, for a message: at most :data:`SHOWN_LIMIT`-ish
    characters, however long or deep (or self-referencing) the value is."""
    return _printable(_SHOWN.repr(value), SHOWN_LIMIT)


def field_path(loc: Sequence[str | int]) -> str:
    """Render a pydantic location such as ``('objects', 2, 'size')`` as ``objects[2].size``."""
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += f".{part}" if out else str(part)
    return out or "(top level)"


def from_validation_error(source: str, err: ValidationError) -> InputError:
    """The first problem pydantic found, as one clear line."""
    first = err.errors(include_url=False)[0]
    loc = [p for p in first["loc"] if not (isinstance(p, str) and p in _UNION_TAGS)]
    message, validator = first["msg"], first["type"] == "value_error"
    if validator:  # a validator's own words, without pydantic's prefix
        message = str(first.get("ctx", {}).get("error", message.removeprefix("Value error, ")))
    if first["type"] == "extra_forbidden":
        message = "unknown key"
    elif "input" in first and first["type"] != "missing" and not validator:
        message += f" (got {shown(first['input'])})"  # a validator says what it needs to
    return InputError(source, field_path(loc), message)


# Tags pydantic inserts into locations of discriminated unions; they mean nothing to a user.
_UNION_TAGS = {"box", "cylinder", "compound", "circle", "function-after[_check(), Problem]"}


def escaped(text: object) -> str:
    """``text`` (any value, as ``str``) with every character that is not printable escaped as
    :func:`shown` escapes it (``\\n``, ``\\x1b``, ``\\u202e``, a lone surrogate), uncut: what
    the commands print of names and messages from the input or from components, on every
    stream, so that no file or plugin can move the cursor, recolour the terminal or fake a
    line of output (issue 24, 8)."""
    text = str(text)
    if text.isprintable():
        return text
    return "".join(c if c.isprintable() else ascii(c)[1:-1] for c in text)


def escaped_lines(text: object) -> str:
    """:func:`escaped` line by line, keeping the line breaks: for output that is several lines
    by nature (a table, a traceback)."""
    return "\n".join(escaped(line) for line in str(text).split("\n"))
