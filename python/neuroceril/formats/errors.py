"""Errors raised when loading user-written data files."""

from __future__ import annotations

from typing import Any

from .reader import Pos, ReaderError, pos_of

__all__ = ["FormatError", "InputError", "error_at"]


class FormatError(ValueError):
    """A bad data file; ``str(err)`` is ``file:line:col: field: message``.

    ``field`` is a path into the file's structure, e.g. ``actions[3].args[1]``.
    Syntax errors from the reader are re-raised as FormatError with field ``syntax``.
    """

    def __init__(self, message: str, filename: str, line: int, column: int, field: str) -> None:
        super().__init__(f"{filename}:{line}:{column}: {field}: {message}")
        self.message = message
        self.filename = filename
        self.line = line
        self.column = column
        self.field = field

    @classmethod
    def from_reader(cls, err: ReaderError) -> FormatError:
        """Take a ReaderError; return the equivalent FormatError (field ``syntax``)."""
        return cls(err.message, err.filename, err.line, err.column, "syntax")


def error_at(
    expr: Any, fallback: Pos | None, filename: str, field: str, message: str
) -> FormatError:
    """Take the offending expression (or a fallback position); return a FormatError there."""
    pos = pos_of(expr) or fallback
    line, col = (pos.line, pos.column) if pos else (1, 1)
    return FormatError(message, filename, line, col, field)


class InputError(ValueError):
    """Bad input that comes from no file (a streamed action, a message); ``str(err)`` is
    ``field: message``, e.g. ``action 3: args[1]: unknown object 'c9'``."""

    def __init__(self, message: str, field: str) -> None:
        super().__init__(f"{field}: {message}")
        self.message = message
        self.field = field
