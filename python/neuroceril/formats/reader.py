"""LISP reader shared by the virtual machine and the data formats.

Dialect: ``(`` ``)`` lists, ``'x`` for ``(quote x)``, comments from ``;`` or ``#`` to the
end of the line (``;`` is ours, ``#`` NeuroLISP's and NeuroCERIL's), integers, floats,
double-quoted strings (escapes ``\\"`` and ``\\\\`` only) and symbols made of ASCII letters,
digits and ``- _ ? * . ! < > = + / ~ , $ %``.  ``NIL``, ``true`` and ``false`` are
ordinary symbols; the machine gives them meaning.  A number keeps its source text
(``text``): the machine's lexicon names it by what was written, as the authors'
machines, where numbers are symbols, do.

Representation (positions never take part in equality or hashing):

* :class:`Symbol` -- its own type, equal only to another ``Symbol`` with the same name
  (never to a ``str``, so symbols and strings stay distinct); hashes like its name.
* :class:`String`, :class:`Int`, :class:`Float` -- subclasses of ``str``/``int``/``float``
  that compare and hash exactly like the builtin value.
* :class:`SList` -- a ``list`` subclass; list equality is element-wise as usual.

Every object produced by the reader carries a ``pos`` attribute (:class:`Pos`: file,
line, column, all 1-based) -- a side-channel that :func:`pos_of` reads.  Values built by
hand (plain ``int``, ``list`` ...) are accepted everywhere and simply have no position.

A number the reader cannot hold is refused at its place: a float out of range (``1e400``)
and an integer past Python's limit on digits (4300 by default).

Nesting is limited to :data:`MAX_DEPTH` (256) lists, a quote ``'x`` counting as the list
``(quote x)`` it stands for: deeper text is refused at the ``(`` or ``'`` that goes past
the limit (``file:line:col: nesting deeper than 256 ...``).  The reader itself is
iterative, but what consumes its expressions need not be: the syntax check and the
image loader recurse once or twice per level, and the machine's call stack holds 510
frames, so a program nested deeper could not run anyway.  The deepest program, demo or
KB of the project nests 13 levels.  ``read_all(text, max_depth=None)`` lifts the limit.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any, Union

__all__ = [
    "Pos",
    "Symbol",
    "String",
    "Int",
    "Float",
    "SList",
    "ReaderError",
    "read_all",
    "read_one",
    "to_source",
    "pos_of",
    "sym",
    "is_symbol",
    "SYMBOL_CHARS",
    "COMMENT_CHARS",
    "MAX_DEPTH",
    "symbol_problem",
]

SYMBOL_CHARS = frozenset(
    "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789-_?*.!<>=+/~,$%"
)
COMMENT_CHARS = frozenset(";#")
_NUMBER = re.compile(r"[+-]?(?:\d+\.?\d*(?:[eE][+-]?\d+)?|\.\d+(?:[eE][+-]?\d+)?)\Z")
_INTEGER = re.compile(r"[+-]?\d+\Z")
# Deepest nesting of lists (quotes included) read_all accepts by default; see the docstring.
MAX_DEPTH = 256


@dataclass(frozen=True)
class Pos:
    """A source position: file name, 1-based line and column."""

    file: str
    line: int
    column: int

    def __str__(self) -> str:
        return f"{self.file}:{self.line}:{self.column}"


class ReaderError(Exception):
    """A syntax error; ``str(err)`` is ``file:line:col: message``."""

    def __init__(self, message: str, filename: str, line: int, column: int) -> None:
        super().__init__(f"{filename}:{line}:{column}: {message}")
        self.message = message
        self.filename = filename
        self.line = line
        self.column = column


class Symbol:
    """A symbol: compares and hashes by name only; ``pos`` is informational."""

    __slots__ = ("name", "pos")

    def __init__(self, name: str, pos: Pos | None = None) -> None:
        self.name = name
        self.pos = pos

    def __eq__(self, other: object) -> bool:
        if isinstance(other, Symbol):
            return self.name == other.name
        return NotImplemented

    def __ne__(self, other: object) -> bool:
        result = self.__eq__(other)
        return result if result is NotImplemented else not result

    def __hash__(self) -> int:
        return hash(self.name)

    def __repr__(self) -> str:
        return f"Symbol({self.name!r})"

    def __str__(self) -> str:
        return self.name


class String(str):
    """A string literal read from source (equal to the plain ``str``)."""

    pos: Pos | None = None


class Int(int):
    """An integer literal read from source (equal to the plain ``int``); ``text`` is
    how it was written."""

    pos: Pos | None = None
    text: str | None = None


class Float(float):
    """A float literal read from source (equal to the plain ``float``); ``text`` is
    how it was written."""

    pos: Pos | None = None
    text: str | None = None


class SList(list):
    """A list read from source; ``pos`` is the position of its ``(`` (or quote)."""

    pos: Pos | None = None


Expr = Union[Symbol, str, int, float, list]


def sym(name: str) -> Symbol:
    """Take a name and return a position-less Symbol."""
    return Symbol(name)


def is_symbol(x: Any, name: str | None = None) -> bool:
    """Take any value (and optionally a name); return True if it is that Symbol."""
    return isinstance(x, Symbol) and (name is None or x.name == name)


def pos_of(x: Any) -> Pos | None:
    """Take an expression; return its source Pos, or None if it was built by hand."""
    return getattr(x, "pos", None)


def _located(value: Any, pos: Pos) -> Any:
    value.pos = pos
    return value


# One token (or a run of what separates tokens) at a position: the tokenizer steps from
# match to match, not from character to character, and makes a Pos only for a token.
_TOKEN = re.compile(
    r"(?P<nl>\n)|(?P<blank>[ \t\r\f\v]+)"
    r"|(?P<comment>[" + re.escape("".join(sorted(COMMENT_CHARS))) + r"][^\n]*)"
    r"|(?P<punct>[()'])|(?P<string>\")"
    r"|(?P<symbol>[" + re.escape("".join(sorted(SYMBOL_CHARS))) + r"]+)"
)


def _tokens(text: str, filename: str) -> Iterator[tuple[str, Any, Pos]]:
    """Yield (kind, value, pos) with kind in '(', ')', "'", 'atom'.

    A column is counted from the start of its line (`start`, the index after the last
    newline), so blanks, comments and symbols are skipped a match at a time."""
    i, n, line, start = 0, len(text), 1, 0
    match = _TOKEN.match
    while i < n:
        m = match(text, i)
        if m is None:
            c = text[i]
            shown = c if c.isprintable() else repr(c)
            raise ReaderError(f"unexpected character '{shown}'", filename, line, i - start + 1)
        kind = m.lastgroup
        if kind == "nl":
            i = start = i + 1
            line += 1
            continue
        if kind == "blank" or kind == "comment":
            i = m.end()
            continue
        pos = Pos(filename, line, i - start + 1)
        if kind == "punct":
            yield text[i], None, pos
            i += 1
        elif kind == "symbol":
            j = m.end()
            yield "atom", _atom(text[i:j], pos), pos
            i = j
        elif kind == "string":
            j, chars = i + 1, []
            l2, c2 = line, pos.column + 1
            while True:
                if j >= n:
                    raise ReaderError("unterminated string", filename, pos.line, pos.column)
                d = text[j]
                if d == '"':
                    break
                if d == "\\":
                    e = text[j + 1] if j + 1 < n else ""
                    if e not in ('"', "\\"):
                        raise ReaderError(
                            f"unknown string escape '\\{e}' (only \\\" and \\\\)",
                            filename,
                            l2,
                            c2,
                        )
                    chars.append(e)
                    j, c2 = j + 2, c2 + 2
                    continue
                chars.append(d)
                if d == "\n":
                    l2, c2, start = l2 + 1, 1, j + 1
                else:
                    c2 += 1
                j += 1
            yield "atom", _located(String("".join(chars)), pos), pos
            i, line = j + 1, l2


def _atom(tok: str, pos: Pos) -> Any:
    if _NUMBER.match(tok):
        number: Int | Float
        if _INTEGER.match(tok):
            try:
                number = Int(int(tok))
            except ValueError:  # past Python's limit on the digits of an int (4300)
                digits = len(tok.lstrip("+-"))
                msg = f"integer with {digits} digits is too long to read"
                raise ReaderError(msg, pos.file, pos.line, pos.column) from None
        else:
            number = Float(float(tok))
            if not math.isfinite(number):  # 1e400: no float holds it, nor prints it back
                msg = f"number {tok} is out of the range of a float"
                raise ReaderError(msg, pos.file, pos.line, pos.column)
        number.text = tok
        return _located(number, pos)
    return Symbol(tok, pos)


def read_all(text: str, filename: str = "<string>", max_depth: int | None = MAX_DEPTH) -> list[Any]:
    """Take source text (and a file name for messages, and the deepest nesting of lists to
    accept, None for any); return its expressions in order.

    Raises ReaderError for any syntax error, and for a ``(`` or ``'`` that opens a list
    nested deeper than `max_depth` (a quote counts as the list ``(quote x)``).  Iterative,
    so no depth overflows the reader itself.
    """
    results: list[Any] = []
    stack: list[SList] = []  # open lists, innermost last
    quotes: list[list[Pos]] = [[]]  # pending quote marks per nesting level
    pending = 0  # quote marks waiting for their expression, over all levels

    def emit(value: Any) -> None:
        nonlocal pending
        # wrap in any pending quotes of the current level, innermost quote first
        marks = quotes[-1]
        pending -= len(marks)
        while marks:
            qpos = marks.pop()
            value = _located(SList([Symbol("quote", qpos), value]), qpos)
        (stack[-1] if stack else results).append(value)

    def too_deep(pos: Pos) -> ReaderError:
        return ReaderError(
            f"nesting deeper than {max_depth} lists (quotes count as lists); the reader's "
            "limit, reader.MAX_DEPTH",
            filename,
            pos.line,
            pos.column,
        )

    for kind, value, pos in _tokens(text, filename):
        if kind == "(":
            if max_depth is not None and len(stack) + pending >= max_depth:
                raise too_deep(pos)
            stack.append(_located(SList(), pos))
            quotes.append([])
        elif kind == ")":
            if not stack:
                raise ReaderError("unexpected ')'", filename, pos.line, pos.column)
            if quotes[-1]:
                q = quotes[-1][0]
                raise ReaderError("quote with nothing to quote", filename, q.line, q.column)
            quotes.pop()
            emit(stack.pop())
        elif kind == "'":
            if max_depth is not None and len(stack) + pending >= max_depth:
                raise too_deep(pos)
            quotes[-1].append(pos)
            pending += 1
        else:
            emit(value)
    if quotes[-1]:
        q = quotes[-1][0]
        raise ReaderError("quote with nothing to quote", filename, q.line, q.column)
    if stack:
        p = stack[-1].pos
        assert p is not None
        raise ReaderError("unclosed '('", filename, p.line, p.column)
    return results


def read_one(text: str, filename: str = "<string>") -> Any:
    """Take source text holding exactly one expression; return it (ReaderError otherwise)."""
    exprs = read_all(text, filename)
    if len(exprs) != 1:
        where = pos_of(exprs[1]) if len(exprs) > 1 else None
        line, col = (where.line, where.column) if where else (1, 1)
        raise ReaderError(
            f"expected exactly one expression, found {len(exprs)}", filename, line, col
        )
    return exprs[0]


def symbol_problem(name: str) -> str | None:
    """Take a would-be symbol name; return why the dialect cannot write it as a symbol
    (empty, a character outside SYMBOL_CHARS, or text that reads as a number), or None
    if it can."""
    if not name:
        return "it is empty"
    bad = next((c for c in name if c not in SYMBOL_CHARS), None)
    if bad is not None:
        shown = "a space" if bad == " " else f"'{bad}'" if bad.isprintable() else repr(bad)
        return f"it has {shown}, which is not a symbol character (letters, digits, -_?*.!<>=+/~,$%)"
    if _NUMBER.match(name):
        return "it reads as a number"
    return None


def to_source(expr: Any) -> str:
    """Take an expression; return text that reads back to an equal expression.

    ``(quote x)`` prints as ``'x``.  Raises ValueError for values the dialect cannot
    express (e.g. a symbol whose name is not a valid symbol token, or a bool).
    Iterative, so any depth prints.
    """
    out: list[str] = []
    # Work items: an expression to print, or a literal piece of text (str) to emit.
    todo: list[tuple[bool, Any]] = [(False, expr)]
    while todo:
        literal, x = todo.pop()
        if literal:
            out.append(x)
        elif isinstance(x, (list, tuple)):
            if len(x) == 2 and is_symbol(x[0], "quote"):
                out.append("'")
                todo.append((False, x[1]))
                continue
            out.append("(")
            todo.append((True, ")"))
            for i in range(len(x) - 1, -1, -1):
                todo.append((False, x[i]))
                if i:
                    todo.append((True, " "))
        else:
            out.append(_atom_source(x))
    return "".join(out)


def _atom_source(expr: Any) -> str:
    """The source text of one atom (see to_source)."""
    if isinstance(expr, Symbol):
        problem = symbol_problem(expr.name)
        if problem:
            raise ValueError(
                f"symbol name {expr.name!r} cannot be written in this dialect: {problem}"
            )
        return expr.name
    if isinstance(expr, bool):
        raise ValueError("booleans have no source form; use the symbols true/false")
    if isinstance(expr, str):
        return '"' + expr.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(expr, int):
        return str(int(expr))
    if isinstance(expr, float):
        text = repr(float(expr))
        if not _NUMBER.match(text):
            raise ValueError(f"float {text} cannot be written in this dialect")
        if _INTEGER.match(text):
            text += ".0"
        return text
    raise ValueError(f"cannot write {type(expr).__name__} {expr!r}")
