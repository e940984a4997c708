"""Tests for the LISP reader: atoms, positions, printing, and every error path."""

from __future__ import annotations

import random
from pathlib import Path

import pytest
from neuroceril.formats.reader import (
    MAX_DEPTH,
    Float,
    Int,
    Pos,
    ReaderError,
    SList,
    String,
    Symbol,
    pos_of,
    read_all,
    read_one,
    sym,
    to_source,
)

REPO = Path(__file__).resolve().parents[1]


def test_atoms_and_types() -> None:
    exprs = read_all('42 -7 +3 2.0 -0.5 .25 1e3 dock-body_8_2 longer? a*b.c!<>=+/ "s"')
    assert exprs[:3] == [42, -7, 3] and all(isinstance(x, Int) for x in exprs[:3])
    assert exprs[3:7] == [2.0, -0.5, 0.25, 1000.0]
    assert all(isinstance(x, Float) for x in exprs[3:7])
    assert exprs[7] == sym("dock-body_8_2") and exprs[8] == sym("longer?")
    assert exprs[9] == sym("a*b.c!<>=+/")
    assert isinstance(exprs[10], String) and exprs[10] == "s"


def test_symbols_that_look_almost_numeric_and_case() -> None:
    a, b, c, d = read_all("- 1abc NIL nil")
    assert a == sym("-") and b == sym("1abc")
    assert c == sym("NIL") and d == sym("nil") and c != d  # case preserved


def test_string_escapes_and_newlines() -> None:
    s = read_one('"say \\"hi\\" \\\\ there\nnext"')
    assert s == 'say "hi" \\ there\nnext'


def test_quote_forms() -> None:
    assert read_one("'x") == [sym("quote"), sym("x")]
    assert read_one("''x") == [sym("quote"), [sym("quote"), sym("x")]]
    assert read_one("'(a 'b)") == [sym("quote"), [sym("a"), [sym("quote"), sym("b")]]]


def test_comments_and_whitespace() -> None:
    text = "; header\n(a ; trailing comment ( with parens\n b)\r\n; done"
    assert read_all(text) == [[sym("a"), sym("b")]]


def test_hash_comments_anywhere_as_the_authors_write_them() -> None:
    text = "# header\n(a # trailing ( comment\n  b)\n    #(quote (x y)))\n(c)"
    assert read_all(text) == [[sym("a"), sym("b")], [sym("c")]]
    # Inside a string '#' and ';' are characters.
    assert read_one('"a # b ; c"') == "a # b ; c"


def test_the_authors_symbol_characters() -> None:
    exprs = read_all("~~~~ , $ 100% a,b +--> =====-PROCESS_ACTION-=====")
    names = ["~~~~", ",", "$", "100%", "a,b", "+-->", "=====-PROCESS_ACTION-====="]
    assert exprs == [sym(n) for n in names]
    assert all(isinstance(x, Symbol) for x in exprs)
    assert read_all(" ".join(to_source(e) for e in exprs)) == exprs


def test_numbers_keep_their_source_text() -> None:
    a, b, c, d = read_all("2.0 007 1e3 -5")
    assert (a, b, c, d) == (2.0, 7, 1000.0, -5)
    assert [x.text for x in (a, b, c, d)] == ["2.0", "007", "1e3", "-5"]
    # Built by hand, a number has no text.
    assert Int(3).text is None and Float(1.5).text is None


def test_positions_are_recorded() -> None:
    text = '(a\n  (bb 12)\n\t"s" \'q)'
    top = read_one(text, "f.lisp")
    assert pos_of(top) == Pos("f.lisp", 1, 1)
    assert pos_of(top[0]) == Pos("f.lisp", 1, 2)
    assert pos_of(top[1]) == Pos("f.lisp", 2, 3)
    assert pos_of(top[1][0]) == Pos("f.lisp", 2, 4)
    assert pos_of(top[1][1]) == Pos("f.lisp", 2, 7)
    assert pos_of(top[2]) == Pos("f.lisp", 3, 2)  # a tab counts as one column
    assert pos_of(top[3]) == Pos("f.lisp", 3, 6)  # the quote mark
    assert pos_of(top[3][1]) == Pos("f.lisp", 3, 7)


def test_positions_do_not_affect_equality_or_hashing() -> None:
    a1, a2 = read_all("abc\n   abc")
    assert pos_of(a1) != pos_of(a2)
    assert a1 == a2 and hash(a1) == hash(a2) and a1 == Symbol("abc")
    assert {a1: 1}[a2] == 1 and len({a1, a2, sym("abc")}) == 1
    l1, l2 = read_all("(1 x)\n(1 x)")
    assert l1 == l2 == [1, sym("x")]
    assert isinstance(l1, SList)


def test_symbols_and_strings_are_distinct() -> None:
    s, y = read_all('"abc" abc')
    assert s == "abc" and y != "abc" and s != y and y != s
    assert len({s, y}) == 2


def test_to_source_round_trip() -> None:
    text = '(a -1 2.5 1e+16 "q\\"\\\\" \'b (c (d)) () \'NIL true)'
    expr = read_one(text)
    out = to_source(expr)
    assert out == '(a -1 2.5 1e+16 "q\\"\\\\" \'b (c (d)) () \'NIL true)'
    assert read_one(out) == expr
    assert to_source(2.0) == "2.0" and read_one(to_source(3.0)) == 3.0


def test_to_source_rejects_unwritable_values() -> None:
    for bad in (Symbol("has space"), Symbol("12"), Symbol(""), True, {1: 2}, float("inf")):
        with pytest.raises(ValueError):
            to_source(bad)


@pytest.mark.parametrize(
    "path",
    sorted((REPO / "demos").glob("*.demo")) + sorted((REPO / "kb").glob("*.kb")),
    ids=lambda p: p.name,
)
def test_data_files_round_trip(path: Path) -> None:
    exprs = read_all(path.read_text(), str(path))
    assert exprs and read_all(" ".join(to_source(e) for e in exprs)) == exprs


# ---------------------------------------------------------------------------- errors


def _err(text: str) -> ReaderError:
    with pytest.raises(ReaderError) as info:
        read_all(text, "t.lisp")
    return info.value


@pytest.mark.parametrize(
    "text, line, col, fragment",
    [
        ("(a (b c)", 1, 1, "unclosed '('"),
        ("(a\n  (b\n c", 2, 3, "unclosed '('"),  # innermost still-open paren
        ("(a))", 1, 4, "unexpected ')'"),
        (")", 1, 1, "unexpected ')'"),
        ("(a ')", 1, 4, "quote with nothing to quote"),
        ("x\n  '", 2, 3, "quote with nothing to quote"),
        ("(a '  ; comment\n)", 1, 4, "quote with nothing to quote"),
        ('(a "abc', 1, 4, "unterminated string"),
        ('"a\\n"', 1, 3, "unknown string escape"),
        ("(a #t)", 1, 1, "unclosed '('"),  # '#' starts a comment, as ';' does
        ("`(a ,b)", 1, 1, "unexpected character '`'"),
        ("(a @b)", 1, 4, "unexpected character '@'"),
        ("(a ^self)", 1, 4, "unexpected character '^'"),  # the machine's own names
        ("(a [b])", 1, 4, "unexpected character '['"),
        ("(a\n b:c)", 2, 3, "unexpected character ':'"),
    ],
)
def test_errors_point_at_the_problem(text: str, line: int, col: int, fragment: str) -> None:
    err = _err(text)
    assert (err.filename, err.line, err.column) == ("t.lisp", line, col)
    assert fragment in err.message
    assert str(err) == f"t.lisp:{line}:{col}: {err.message}"


def test_read_one_requires_exactly_one() -> None:
    with pytest.raises(ReaderError, match="found 2"):
        read_one("a\n b", "x")
    with pytest.raises(ReaderError, match="found 0"):
        read_one("; nothing", "x")


def test_deep_nesting_does_not_overflow_without_a_limit() -> None:
    depth = 50000
    exprs = read_all("(" * depth + ")" * depth, max_depth=None)
    expr = exprs[0]
    for _ in range(depth - 1):
        expr = expr[0]
    assert expr == []
    with pytest.raises(ReaderError, match="unclosed") as info:
        read_all("(" * depth, max_depth=None)
    assert (info.value.line, info.value.column) == (1, depth)
    # the printer is iterative too: it writes what it was given at any depth
    assert to_source(exprs[0]) == "(" * depth + ")" * depth


@pytest.mark.parametrize(
    "text, col",
    [
        ("(" * (MAX_DEPTH + 1) + ")" * (MAX_DEPTH + 1), MAX_DEPTH + 1),
        ("(" * 10_000, MAX_DEPTH + 1),  # refused before the missing ')' is noticed
        ("'" * 10_000 + "a", MAX_DEPTH + 1),  # a quote is the list (quote x)
        ("(" * 200 + "'" * 100 + "x" + ")" * 200, 257),  # lists and quotes add up
        ("(a\n  " + "(" * MAX_DEPTH + ")" * (MAX_DEPTH + 1), None),
    ],
)
def test_nesting_deeper_than_the_limit_is_refused_at_its_place(text: str, col: int | None) -> None:
    with pytest.raises(ReaderError, match=rf"nesting deeper than {MAX_DEPTH} lists") as info:
        read_all(text, "deep.lisp")
    err = info.value
    if col is None:  # the second line: "  " then the 256th '(' of that line opens level 257
        assert (err.line, err.column) == (2, 2 + MAX_DEPTH)
    else:
        assert (err.line, err.column) == (1, col)
    assert str(err).startswith(f"deep.lisp:{err.line}:{err.column}: nesting deeper")


def test_nesting_at_the_limit_is_read() -> None:
    text = "(" * MAX_DEPTH + ")" * MAX_DEPTH
    assert to_source(read_one(text)) == text
    assert read_one("'" * (MAX_DEPTH - 1) + "(x)")[0] == sym("quote")
    assert len(read_all("(" * MAX_DEPTH + ")" * MAX_DEPTH, max_depth=MAX_DEPTH + 5)) == 1
    with pytest.raises(ReaderError, match="nesting deeper than 3 lists"):
        read_all("((((a))))", max_depth=3)


def test_random_input_never_crashes() -> None:
    rng = random.Random(1234)
    alphabet = "()'\";#`, \n\tab1.-\\x"
    for _ in range(3000):
        text = "".join(rng.choice(alphabet) for _ in range(rng.randint(0, 25)))
        try:
            exprs = read_all(text)
        except ReaderError as err:
            assert err.line >= 1 and err.column >= 1
        else:
            assert read_all(" ".join(to_source(e) for e in exprs)) == exprs


@pytest.mark.parametrize(
    "text, fragment",
    [
        ("(a 1e400)", "number 1e400 is out of the range of a float"),
        ("(a -1E999)", "number -1E999 is out of the range of a float"),
        ("(a " + "7" * 5000 + ")", "integer with 5000 digits is too long to read"),
    ],
)
def test_numbers_the_reader_cannot_hold_are_refused_at_their_place(text: str, fragment: str):
    with pytest.raises(ReaderError, match=fragment) as info:
        read_all(text, "n.lisp")
    assert (info.value.line, info.value.column) == (1, 4)
    assert read_all("1e300 " + "7" * 4000)[0] == 1e300  # in range: read as ever
