"""Errors a user can act on.

Bad input must end in one line that names the file, the field and what was expected (exit
code 2), never a traceback. Every loader raises :class:`InputError`; the CLI prints it.

The line stays one short line whatever the input holds: every value echoed from the input goes
through :func:`shown` (a bounded ``repr``), and :class:`InputError` escapes what is not
printable (a newline in a key, a lone surrogate) and cuts the line to :data:`LINE_LIMIT`.
"""

from __future__ import annotations

import reprlib
from collections.abc import Sequence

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
        self.message = _cut_keeping_the_end(_printable(message, 2 * LINE_LIMIT), room)
        super().__init__(
            f"{source}: {field}: {self.message}" if field else f"{source}: {self.message}"
        )


class ComponentError(InputError):
    """A plugin component that was asked for is not installed or failed to load."""


def _printable(text: str, limit: int) -> str:
    """``text`` as one line of at most ``limit`` characters: non-printable characters escaped
    (``\\n``, ``\\x00``), the rest cut with an ellipsis."""
    text = text[: limit + 1]
    if not text.isprintable():
        text = "".join(c if c.isprintable() else ascii(c)[1:-1] for c in text)
    return text if len(text) <= limit else text[: limit - 1] + "…"


def _cut_keeping_the_end(message: str, room: int) -> str:
    """``message`` in at most ``room`` characters (at least SHOWN_LIMIT). A message too long
    keeps its beginning (what is wrong) and, when short, its last clause after ": " (what to
    do), cutting what lies between."""
    room = max(room, SHOWN_LIMIT)
    if len(message) <= room:
        return message
    cut = message.rfind(": ")
    tail = message[cut:] if cut > 0 else ""
    if not tail or len(tail) > room // 2:
        return message[: room - 1] + "…"
    return message[: room - len(tail) - 1] + "…" + tail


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
    message = first["msg"]
    if first["type"] == "extra_forbidden":
        message = "unknown key"
    elif "input" in first and first["type"] not in ("missing",):
        message += f" (got {shown(first['input'])})"
    return InputError(source, field_path(loc), message)


# Tags pydantic inserts into locations of discriminated unions; they mean nothing to a user.
_UNION_TAGS = {"box", "cylinder", "compound", "circle", "function-after[_check(), Problem]"}
