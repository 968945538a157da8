"""Errors a user can act on.

Bad input must end in one line that names the file, the field and what was expected (exit
code 2), never a traceback. Every loader raises :class:`InputError`; the CLI prints it.
"""

from __future__ import annotations

from collections.abc import Sequence

from pydantic import ValidationError


class InputError(Exception):
    """Bad input from the user: a file, a field in it, and what was expected."""

    def __init__(self, source: str, field: str, message: str) -> None:
        self.source, self.field, self.message = source, field, message
        super().__init__(f"{source}: {field}: {message}" if field else f"{source}: {message}")


class ComponentError(InputError):
    """A plugin component that was asked for is not installed or failed to load."""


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
    first = err.errors()[0]
    loc = [p for p in first["loc"] if not (isinstance(p, str) and p in _UNION_TAGS)]
    message = first["msg"]
    if first["type"] == "extra_forbidden":
        message = "unknown key"
    elif "input" in first and first["type"] not in ("missing",):
        message += f" (got {first['input']!r})"
    return InputError(source, field_path(loc), message)


# Tags pydantic inserts into locations of discriminated unions; they mean nothing to a user.
_UNION_TAGS = {"box", "cylinder", "compound", "circle", "function-after[_check(), Problem]"}
