"""The project's error hierarchy: every error names what is wrong, so the CLI can print one line.

A library error names a bad argument by its keyword (`Argument("count")`), never by a command-line flag;
a front end that takes that argument as a flag words the message its own way (`worded`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass


@dataclass(frozen=True)
class Argument:
    """An argument an error names: its keyword and, where the message shows it, the value given."""

    name: str
    value: object = None

    def worded(self, flag: str | None) -> str:
        """As the library takes it (max_rows=10100), or as a front end's `flag` (--max-rows 10100)."""
        if flag is None:
            return self.name if self.value is None else f"{self.name}={self.value}"
        return flag if self.value is None else f"{flag} {self.value}"


class SortCellError(Exception):
    """Base class of every error SortCell raises on bad input or an impossible request.

    Its message is text and `Argument`s: str() names each argument by its keyword.
    """

    def __init__(self, *parts: str | Argument) -> None:
        self.parts = parts
        super().__init__(self.worded({}))

    def worded(self, flags: Mapping[str, str]) -> str:
        """The message with each argument named by `flags` (keyword -> flag), or by its keyword if absent."""
        return "".join(p if isinstance(p, str) else p.worded(flags.get(p.name)) for p in self.parts)

    def __reduce__(self) -> tuple[type, tuple[str | Argument, ...]]:
        # a worker process (the sweep's pool, Ray) sends the error back whole, its arguments included
        return (type(self), self.parts)


class SceneError(SortCellError):
    """A scene file is malformed or describes an impossible cell (names the file and the field)."""


class RobotError(SortCellError):
    """A robot model is missing or inconsistent."""


class UnreachableError(SortCellError):
    """IK found no joint configuration for a required tool pose."""
