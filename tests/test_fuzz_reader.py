"""Property-based tests of the LISP reader (issue 39): any text is read or refused at its
place, what is read prints back to itself, and positions point at what was read.

Seeded and bounded by the profiles in conftest.py (HYPOTHESIS_PROFILE=long for thousands
of cases).
"""

from __future__ import annotations

from typing import Any

import pytest

hypothesis = pytest.importorskip("hypothesis")

from hypothesis import given  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from neuroceril.formats.reader import (  # noqa: E402
    MAX_DEPTH,
    SYMBOL_CHARS,
    Float,
    Int,
    ReaderError,
    String,
    Symbol,
    pos_of,
    read_all,
    symbol_problem,
    to_source,
)

# Characters the reader treats specially, weighted in by repetition, then anything.
SPECIAL = "()'\";#\\ \n\t\r" * 3 + "0123456789.-+eE" + "abcxyz_?*!<>=/~,$%"
TEXT = st.text(
    alphabet=st.one_of(st.sampled_from(SPECIAL), st.characters(codec="utf-8")), max_size=120
)


def _place(text: str, line: int, col: int) -> int:
    """The index in `text` of 1-based line and column (the end of the text at most)."""
    lines = text.split("\n")
    assert 1 <= line <= len(lines), (line, len(lines))
    assert 1 <= col <= len(lines[line - 1]) + 1, (col, lines[line - 1])
    return sum(len(x) + 1 for x in lines[: line - 1]) + col - 1


def _atoms(exprs: list[Any]) -> list[Any]:
    out, todo = [], list(exprs)
    while todo:
        x = todo.pop()
        if isinstance(x, list):
            todo.extend(x)
        else:
            out.append(x)
    return out


@given(TEXT)
def test_any_text_is_read_or_refused_at_a_place_inside_it(text: str) -> None:
    try:
        exprs = read_all(text, "fuzz.lisp")
    except ReaderError as err:
        assert str(err).startswith(f"fuzz.lisp:{err.line}:{err.column}: {err.message}")
        _place(text, err.line, err.column)  # the place is inside the text
        return
    # What was read prints back to text that reads as the same expressions...
    again = read_all(" ".join(to_source(e) for e in exprs))
    assert again == exprs
    # ... and with the same kinds of atom (2 and 2.0 stay apart, symbols and strings too).
    assert [_kind(a) for a in _atoms(again)] == [_kind(a) for a in _atoms(exprs)]
    # Every atom's position is where its text starts.
    for atom in _atoms(exprs):
        pos = pos_of(atom)
        i = _place(text, pos.line, pos.column)
        if isinstance(atom, String):
            assert text[i] == '"'
        elif atom == Symbol("quote") and text[i] == "'":
            pass  # the quote mark's own symbol
        elif isinstance(atom, (Int, Float)):
            assert text.startswith(atom.text, i)
        else:
            assert text.startswith(atom.name, i)


# Expressions built directly: symbols the dialect can write, numbers, strings, lists.
SYMBOLS = st.text(alphabet=sorted(SYMBOL_CHARS), min_size=1, max_size=8).filter(
    lambda s: symbol_problem(s) is None
)
ATOMS = st.one_of(
    SYMBOLS.map(Symbol),
    st.integers(min_value=-(10**30), max_value=10**30),
    st.floats(allow_nan=False, allow_infinity=False),
    st.text(max_size=10),
)
EXPRS = st.recursive(ATOMS, lambda inner: st.lists(inner, max_size=5), max_leaves=30)


def _kind(x: Any) -> str:
    """The kind of an atom, built by hand or read: symbol, string, float or int."""
    if isinstance(x, Symbol):
        return "symbol"
    if isinstance(x, str):
        return "string"
    return "float" if isinstance(x, float) else "int"


@given(st.lists(EXPRS, max_size=4))
def test_expressions_print_and_read_back_equal(exprs: list[Any]) -> None:
    back = read_all(" ".join(to_source(e) for e in exprs))
    assert back == exprs
    assert [_kind(a) for a in _atoms(back)] == [_kind(a) for a in _atoms(exprs)]


@given(st.text(max_size=12))
def test_a_name_is_a_symbol_exactly_when_symbol_problem_says_so(name: str) -> None:
    problem = symbol_problem(name)
    if problem is None:
        assert read_all(to_source(Symbol(name))) == [Symbol(name)]
    else:
        with pytest.raises(ValueError, match="cannot be written"):
            to_source(Symbol(name))


@given(st.integers(min_value=1, max_value=MAX_DEPTH + 40), st.sampled_from(["(", "'"]))
def test_nesting_is_read_up_to_the_limit_and_refused_past_it(depth: int, first: str) -> None:
    # `depth` levels, the first opened by a quote or a list, the rest by lists
    text = first + "(" * (depth - 1) + "x" + ")" * (depth - 1) + (")" if first == "(" else "")
    if depth <= MAX_DEPTH:
        (expr,) = read_all(text)
        assert to_source(expr).count("(") + to_source(expr).count("'") == depth
    else:
        with pytest.raises(ReaderError, match="nesting deeper") as info:
            read_all(text)
        assert (info.value.line, info.value.column) == (1, MAX_DEPTH + 1)
