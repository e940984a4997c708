"""Tests for the .kb format: the battery KB against the authors' KB, round trips, errors."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import pytest
from neuroceril.formats.data import kb_path
from neuroceril.formats.errors import FormatError
from neuroceril.formats.kb import constraint_variables, format_kb, load_kb, parse_kb, write_kb
from neuroceril.formats.reader import Symbol, is_symbol, read_all, read_one, sym


def _translate(x: Any) -> Any:
    """Rewrite the authors' ``((env OBJ) 'PROP)`` into our ``(prop OBJ 'PROP)``."""
    if isinstance(x, list):
        if len(x) == 2 and isinstance(x[0], list) and len(x[0]) == 2 and is_symbol(x[0][0], "env"):
            return [sym("prop"), _translate(x[0][1]), _translate(x[1])]
        return [_translate(y) for y in x]
    return x


def _authors_kb(path: Path) -> list[tuple[str, tuple[str, ...], list[tuple[Any, ...]]]]:
    text = "\n".join(
        line for line in path.read_text().splitlines() if not line.strip().startswith("#")
    )
    (var_form,) = read_all(text)
    recipes = var_form[2][1:]  # (var recipes (list (new Recipe 'CAUSE 'EFFECTS) ...))
    out = []
    for r in recipes:
        assert is_symbol(r[1], "Recipe")
        cause, effects = r[2][1], r[3][1]
        effs = []
        for e in effects:
            pattern = e[0]
            cons = _translate(e[1]) if len(e) > 1 else None
            effs.append((pattern[0].name, tuple(p.name for p in pattern[1:]), cons))
        out.append((cause[0].name, tuple(p.name for p in cause[1:]), effs))
    return out


def _ours(kb: Any) -> list[tuple[str, tuple[str, ...], list[tuple[Any, ...]]]]:
    return [
        (s.type, s.params, [(e.type, e.params, e.constraint) for e in s.effects])
        for s in kb.schemas
    ]


def test_il_kb_matches_the_authors_streamlined_kb(shared: Path) -> None:
    authors = _authors_kb(shared / "reference/neuroceril/kbs/kb_il_streamlined.lisp")
    assert _ours(load_kb(kb_path("il"))) == authors


def test_il_kb_index_is_by_first_effect() -> None:
    kb = load_kb(kb_path("il"))
    idx = {t: [s.type for s in ss] for t, ss in kb.index.items()}
    assert idx == {
        "move_object": ["discard_object"],
        "move_grasped_object": ["put_down_grasped_object"],
        "move_arm_and_grasp": ["move_object", "open_dock_drawer", "close_dock_drawer"],
    }
    assert kb.cause_types() == {
        "discard_object",
        "put_down_grasped_object",
        "move_object",
        "open_dock_drawer",
        "close_dock_drawer",
    }


def test_constraints_keep_positions_for_error_reports() -> None:
    kb = load_kb(kb_path("il"))
    cons = kb.schemas[0].effects[0].constraint
    assert cons == read_one("(eq loc 'discard-bin)")
    assert cons.pos is not None and cons.pos.file.endswith("il.kb")
    assert constraint_variables(kb.schemas[1].effects[0].constraint) == {"gripper"}
    assert constraint_variables(read_one("(and offset (not NIL) 'x)")) == {"offset"}


def test_round_trip(tmp_path: Path) -> None:
    kb = load_kb(kb_path("il"))
    text = format_kb(kb, header=["hdr"], comments={1: ["about put_down"]})
    assert parse_kb(text) == kb and "; about put_down" in text
    write_kb(kb, tmp_path / "k.kb")
    assert load_kb(tmp_path / "k.kb") == kb


def test_readme_example_is_valid(repo: Path) -> None:
    readme = (repo / "kb" / "README.md").read_text()
    example = re.search(r"```lisp\n(.*?)```", readme, re.S)
    assert example
    kb = parse_kb(example.group(1), "README")
    (schema,) = kb.schemas
    assert (schema.type, schema.params) == ("relocate", ("obj", "loc"))
    assert [e.type for e in schema.effects] == ["grasp", "move", "release"]


def test_empty_kb_is_valid() -> None:
    kb = parse_kb("; nothing yet\n")
    assert kb.schemas == [] and kb.index == {}


GOOD = """(schema (c obj loc)
  (effect (grasp g obj)
    (not (eq 'Drawer (try (prop obj 'identity)))))
  (effect (put g loc)))
"""


def _replace(old: str, new: str) -> str:
    assert old in GOOD
    return GOOD.replace(old, new, 1)


@pytest.mark.parametrize(
    "text, line, col, field, fragment",
    [
        (_replace("(effect (put g loc)))", "(effect (put g loc))"), 1, 1, "syntax", "unclosed '('"),
        (_replace("'Drawer", "@Drawer"), 3, 14, "syntax", "unexpected character '@'"),
        ("(schema (c x))", 1, 1, "schemas[0].effects", "schema 'c' has no effects"),
        ("(schema)", 1, 1, "schemas[0].cause", "missing cause"),
        ("(recipe (c x) (effect (a x)))", 1, 1, "schemas[0]", "expected (schema"),
        (
            _replace("(not (eq", "(not (equal"),
            3,
            11,
            "schemas[0].effects[0].constraint",
            "unknown operator 'equal'",
        ),
        (
            _replace("(prop obj 'identity)", "(prop ob 'identity)"),
            3,
            33,
            "schemas[0].effects[0].constraint",
            "unbound variable 'ob'",
        ),
        (
            _replace("(prop obj 'identity)", "(prop obj identity)"),
            3,
            37,
            "schemas[0].effects[0].constraint",
            "unbound variable 'identity'",
        ),
        (
            _replace("(not (eq", "(not (eq 'a"),
            3,
            10,
            "schemas[0].effects[0].constraint",
            "'eq' takes 2 argument(s), got 3",
        ),
        (
            _replace("(put g loc)", "(put g 'loc)"),
            4,
            18,
            "schemas[0].effects[1].params[1]",
            "parameters must be symbols",
        ),
        (
            _replace("(c obj loc)", "(c obj place)"),
            1,
            16,
            "schemas[0].cause.params[1]",
            "cause parameter 'place' does not occur in any effect",
        ),
        (
            _replace("(put g loc)", "(put g NIL)"),
            4,
            18,
            "schemas[0].effects[1].params[1]",
            "'NIL' is a constant",
        ),
        (
            _replace("'Drawer", '"Drawer"'),
            3,
            14,
            "schemas[0].effects[0].constraint",
            "string literals are not part of the constraint language",
        ),
        (
            _replace("'Drawer", "'(a b)"),
            3,
            15,
            "schemas[0].effects[0].constraint",
            "only symbols and numbers may be quoted",
        ),
        (
            _replace("(effect (put g loc))", "(effect (put g loc) g g)"),
            4,
            3,
            "schemas[0].effects[1]",
            "at most one constraint",
        ),
        (
            _replace("(effect (put g loc))", "(efect (put g loc))"),
            4,
            3,
            "schemas[0].effects[1]",
            "expected (effect",
        ),
        (
            _replace("(not (eq 'Drawer (try (prop obj 'identity))))", "(not ((eq) 'Drawer))"),
            3,
            11,
            "schemas[0].effects[0].constraint",
            "unknown operator 'a list'",
        ),
        (
            GOOD + "\n(schema (d y) (effect (a y) (and y ())))",
            6,
            36,
            "schemas[1].effects[0].constraint",
            "empty list",
        ),
    ],
)
def test_errors_name_file_line_column_and_field(
    text: str, line: int, col: int, field: str, fragment: str
) -> None:
    with pytest.raises(FormatError) as info:
        parse_kb(text, "bad.kb")
    err = info.value
    assert fragment in err.message, err
    assert (err.filename, err.line, err.column, err.field) == ("bad.kb", line, col, field), err
    assert str(err).startswith(f"bad.kb:{line}:{col}: {field}: ")


def test_variables_bound_by_any_effect_may_be_used() -> None:
    kb = parse_kb("(schema (c a) (effect (x a) (eq b 'v)) (effect (y b)))")
    assert isinstance(kb.schemas[0].effects[0].constraint[1], Symbol)


def test_a_constraint_of_any_depth_gives_a_named_error_not_a_recursion_error() -> None:
    from neuroceril.formats.kb import MAX_CONSTRAINT_DEPTH

    for n in (MAX_CONSTRAINT_DEPTH + 1, 5_000, 200_000):
        c = "(not " * n + "offset" + ")" * n
        with pytest.raises(FormatError) as err:
            parse_kb(f"(schema (a x)\n  (effect (b x offset) {c}))", "deep.kb")
        assert str(err.value).startswith("deep.kb:2:24: schemas[0].effects[0].constraint: ")
        assert f"constraint nested {n} deep; at most {MAX_CONSTRAINT_DEPTH}" in str(err.value)
    ok = "(not " * (MAX_CONSTRAINT_DEPTH - 1) + "offset" + ")" * (MAX_CONSTRAINT_DEPTH - 1)
    kb = parse_kb(f"(schema (a x) (effect (b x offset) {ok}))")
    assert constraint_variables(kb.schemas[0].effects[0].constraint) == {"offset"}
    assert parse_kb(format_kb(kb)) == kb


def test_the_inference_programs_own_names_are_no_types() -> None:
    with pytest.raises(FormatError, match=r"x\.kb:1:10: schemas\[0\]\.cause: '<best>' is a name"):
        parse_kb("(schema (<best> x) (effect (b x)))", "x.kb")
    with pytest.raises(FormatError, match=r"schemas\[0\]\.effects\[0\]: '<next>' is a name"):
        parse_kb("(schema (a x) (effect (<next> x)))", "x.kb")


def test_schema_cycles_names_the_one_effect_cycles() -> None:
    from neuroceril.formats.kb import schema_cycles

    kb = parse_kb(
        "(schema (A x) (effect (B x))) (schema (B x) (effect (A x))) "
        "(schema (C x) (effect (C x))) (schema (D x) (effect (A x)) (effect (D x)))"
    )
    assert sorted(map(sorted, schema_cycles(kb))) == [["A", "B"], ["C"]]
    assert schema_cycles(load_kb(kb_path("il"))) == []


# ----------------------------------------------------------------- unordered groups


TIDY = """(schema (tidy a b s)
  (effect (grasp s))
  (unordered
    (effect (discard_object a) (not (eq a b)))
    (effect (discard_object b))
    (effect (wipe s)))
  (effect (press_dock_toggle s)))
"""


def test_unordered_groups_are_flattened_in_written_order_with_their_indices() -> None:
    (s,) = parse_kb(TIDY).schemas
    assert [e.type for e in s.effects] == [
        "grasp",
        "discard_object",
        "discard_object",
        "wipe",
        "press_dock_toggle",
    ]
    assert s.groups == ((1, 2, 3),)
    assert s.effects[1].constraint == read_one("(not (eq a b))")
    assert s.order_count() == 6


def test_orders_are_the_written_one_then_lexicographic() -> None:
    (s,) = parse_kb(TIDY).schemas
    orders = s.orders()
    assert orders[0] == (0, 1, 2, 3, 4)
    assert orders == sorted(orders) and len(set(orders)) == 6
    assert all(o[0] == 0 and o[4] == 4 and sorted(o[1:4]) == [1, 2, 3] for o in orders)
    two = parse_kb(
        "(schema (t a b c d) (unordered (effect (a a)) (effect (b b))) (effect (m c))"
        " (unordered (effect (c c)) (effect (d d))))"
    ).schemas[0]
    assert two.orders() == [(0, 1, 2, 3, 4), (0, 1, 2, 4, 3), (1, 0, 2, 3, 4), (1, 0, 2, 4, 3)]
    plain = parse_kb("(schema (p x) (effect (a x)) (effect (b x)))").schemas[0]
    assert plain.groups == () and plain.orders() == [(0, 1)]


def test_the_index_names_every_possible_first_effect() -> None:
    kb = parse_kb(
        "(schema (u x y) (unordered (effect (a x)) (effect (b y)) (effect (a y))))"
        "(schema (v x) (effect (a x)) (unordered (effect (b x)) (effect (c x))))"
    )
    idx = {t: [s.type for s in ss] for t, ss in kb.index.items()}
    assert idx == {"a": ["u", "v"], "b": ["u"]}


def test_unordered_groups_round_trip(tmp_path: Path) -> None:
    kb = parse_kb(TIDY + "\n(schema (p x) (effect (a x)) (effect (b x)))")
    text = format_kb(kb)
    assert "  (unordered\n    (effect (discard_object a)\n      (not (eq a b)))" in text
    again = parse_kb(text)
    assert again == kb and again.schemas[0].groups == ((1, 2, 3),)
    write_kb(kb, tmp_path / "t.kb")
    assert load_kb(tmp_path / "t.kb").schemas[0].orders() == kb.schemas[0].orders()
    # the groups are part of a schema's identity: flattening one changes the KB
    flat = parse_kb(
        TIDY.replace("(unordered", "(effect (nop s))").replace("(wipe s)))", "(wipe s))")
    )
    assert flat != kb


def test_the_readme_examples_parse_and_the_tidy_one_has_a_group(repo: Path) -> None:
    readme = (repo / "kb" / "README.md").read_text()
    blocks = re.findall(r"```lisp\n(.*?)```", readme, re.S)
    kbs = [parse_kb(b, "README") for b in blocks]
    tidy = [s for kb in kbs for s in kb.schemas if s.type == "tidy"]
    assert len(tidy) == 1 and tidy[0].groups == ((0, 1),)
    assert tidy[0].orders() == [(0, 1, 2), (1, 0, 2)]


def _seven(k: int) -> str:
    return " ".join(f"(effect (e{j}))" for j in range(k))


@pytest.mark.parametrize(
    "text, line, col, field, fragment",
    [
        (
            "(schema (a x)\n  (unordered (effect (b x))))",
            2,
            3,
            "schemas[0].effects",
            "an unordered group needs at least 2 effects, got 1",
        ),
        ("(schema (a)\n  (unordered))", 2, 3, "schemas[0].effects", "got 0"),
        (
            "(schema (a x) (effect (c x))\n"
            "  (unordered (effect (b x)) (unordered (effect (c x)) (effect (d x)))))",
            2,
            29,
            "schemas[0].effects",
            "unordered groups cannot be nested",
        ),
        (
            f"(schema (a)\n  (unordered {_seven(7)}))",
            2,
            3,
            "schemas[0].effects",
            "schema 'a' has 5,040 admissible orders of its effects with this group (of 7); "
            "at most 720",
        ),
        (
            f"(schema (a) (unordered {_seven(6)})\n  (effect (m)) (unordered {_seven(2)}))",
            2,
            16,
            "schemas[0].effects",
            "1,440 admissible orders",
        ),
        (
            "(schema (a x) (effect (c x))\n  (unordered (effect (b x)) (efect (d x))))",
            2,
            29,
            "schemas[0].effects[2]",
            "expected (effect",
        ),
        (
            "(schema (a x) (unordered (effect (b x)) (effect (d x)))\n  (effect (e x) (eq y x)))",
            2,
            21,
            "schemas[0].effects[2].constraint",
            "unbound variable 'y'",
        ),
        (
            "(schema (a x y) (unordered (effect (b x)) (effect (d x))))",
            1,
            14,
            "schemas[0].cause.params[1]",
            "cause parameter 'y' does not occur",
        ),
    ],
)
def test_unordered_errors_name_file_line_column_and_field(
    text: str, line: int, col: int, field: str, fragment: str
) -> None:
    with pytest.raises(FormatError) as info:
        parse_kb(text, "bad.kb")
    err = info.value
    assert fragment in err.message, err
    assert (err.filename, err.line, err.column, err.field) == ("bad.kb", line, col, field), err


def test_six_in_a_group_is_the_most_orders_allowed() -> None:
    from neuroceril.formats.kb import MAX_ORDERS

    (s,) = parse_kb(f"(schema (a) (unordered {_seven(6)}))").schemas
    assert s.order_count() == MAX_ORDERS == len(s.orders()) == len(set(s.orders()))


def test_a_programmatic_schema_must_have_well_formed_groups() -> None:
    from neuroceril.formats.kb import Effect, Schema

    effs = tuple(Effect(t, ()) for t in "abc")
    assert Schema("s", (), effs, ((1, 2),)).orders() == [(0, 1, 2), (0, 2, 1)]
    for bad in (((0,),), ((0, 2),), ((1, 2), (0, 1)), ((2, 3),)):
        with pytest.raises(ValueError, match="schema 's'"):
            Schema("s", (), effs, bad)
