"""Tests for the symbolic parsimonious-covering baseline and its constraint evaluator."""

from __future__ import annotations

from pathlib import Path

import pytest
from neuroceril.baseline import (
    ConstraintLookupError,
    build_chart,
    evaluate_constraint,
    explain,
    node_to_tree,
    truthy,
)
from neuroceril.data import demo_path, kb_path
from neuroceril.demo import Action, Change, Demo, load_demo, parse_demo
from neuroceril.explanation import Tree, format_explanation, parse_explanation
from neuroceril.kb import load_kb, parse_kb
from neuroceril.paper import TABLE1
from neuroceril.reader import read_one

NAMES = [row.demo for row in TABLE1]


def _demo(*types: str) -> Demo:
    return Demo("t", "t", {}, [Action(t, ()) for t in types])


def _labels(cover) -> list[str]:
    return [n.label() for n in cover]


# ----------------------------------------------------------------- abstract example


ABSTRACT = parse_kb("""
(schema (X) (effect (A)) (effect (B)))
(schema (Y) (effect (C)))
(schema (Z) (effect (A)) (effect (B)) (effect (C)))
""")


def test_paper_abstract_example_prefers_z() -> None:
    result = explain(_demo("A", "B", "C"), ABSTRACT)
    assert result.min_cardinality == 1
    assert [_labels(c) for c in result.covers] == [["Z()"]]
    everything = sorted(tuple(_labels(c)) for c in result.iter_all_covers())
    assert everything == sorted(
        [("A()", "B()", "C()"), ("A()", "B()", "Y()"), ("X()", "C()"), ("X()", "Y()"), ("Z()",)]
    )
    assert result.total_covers == 5
    assert ("X()", "Y()") in everything  # the two-intention cover exists but loses


def test_no_cover_crosses_a_gap() -> None:
    result = explain(_demo("A", "C", "B"), ABSTRACT)
    assert result.min_cardinality == 3  # A and B are not adjacent: no X, no Z
    every = [tuple(_labels(c)) for c in result.iter_all_covers()]
    assert sorted(every) == [("A()", "C()", "B()"), ("A()", "Y()", "B()")]


def test_empty_demo_explains_to_nothing() -> None:
    result = explain(_demo(), ABSTRACT)
    assert result.min_cardinality == 0 and result.covers == [()] and result.act == 0


def test_repeated_parameters_must_unify() -> None:
    kb = parse_kb("(schema (same p) (effect (a p)) (effect (b p)))")
    ok = Demo("t", "t", {"x": {}, "y": {}}, [Action("a", ("x",)), Action("b", ("x",))])
    bad = Demo("t", "t", {"x": {}, "y": {}}, [Action("a", ("x",)), Action("b", ("y",))])
    assert _labels(explain(ok, kb).covers[0]) == ["same(x)"]
    assert explain(bad, kb).min_cardinality == 2


def test_one_effect_cycles_terminate() -> None:
    kb = parse_kb("(schema (p x) (effect (q x))) (schema (q x) (effect (p x)))")
    demo = Demo("t", "t", {"o": {}}, [Action("q", ("o",))])
    chart = build_chart(demo, kb)
    labels = sorted(n.label() for n in chart.nodes())
    assert labels == ["p(o)", "q(o)"]  # q observed, p over it; q over p would repeat q(o)


# ----------------------------------------------------------------- constraints


ENV: dict[str, dict[str, object]] = {"g": {"gripping": "d"}, "d": {"identity": "DockDrawer"}}


@pytest.mark.parametrize(
    "text, expected",
    [
        ("(eq 'a 'a)", "true"),
        ("(eq 'a 'b)", "NIL"),
        ("(eq 2.0 2.0)", "true"),
        ("(not NIL)", "true"),
        ("(not false)", "true"),
        ("(not 'x)", "NIL"),
        ("(and)", "true"),
        ("(and 'a 'b)", "b"),
        ("(and 'a false 'b)", "NIL"),
        ("(or)", "NIL"),
        ("(or NIL 'k 'j)", "k"),
        ("(prop g 'gripping)", "d"),
        ("(prop (prop g 'gripping) 'identity)", "DockDrawer"),
        ("(try (prop 'nobody 'identity))", "NIL"),
        ("(try (prop g 'colour) 'grey)", "grey"),
        ("(try (prop g 'gripping) 'grey)", "d"),
        ("(not (eq 'DockDrawer (try (prop (prop g 'gripping) 'identity))))", "NIL"),
        ("v", "false"),
        ("(not v)", "true"),
    ],
)
def test_constraint_evaluator(text: str, expected: str) -> None:
    assert evaluate_constraint(read_one(text), {"g": "g", "v": "false"}, ENV) == expected


def test_uncaught_lookup_raises() -> None:
    with pytest.raises(ConstraintLookupError):
        evaluate_constraint(read_one("(prop g 'colour)"), {"g": "g"}, ENV)
    assert not truthy("NIL") and not truthy("false") and truthy("none") and truthy(0)


def test_constraints_read_the_environment_at_the_start_of_the_span() -> None:
    # 'lock' makes the box a Drawer *during* the span; the check at its start still passes
    kb = parse_kb("""(schema (carry box) (effect (lift box) (eq 'Box (prop box 'identity)))
                               (effect (lock box)))""")
    demo = parse_demo("""(demo t (title "t") (objects (b (identity Box)))
        (actions (step (lift b)) (step (lock b) (change b identity Drawer))
                 (step (lift b)) (step (lock b))))""")
    result = explain(demo, kb)
    assert _labels(result.covers[0]) == ["carry(b)", "lift(b)", "lock(b)"]


# ----------------------------------------------------------------- the battery


@pytest.fixture(scope="module")
def il_kb():
    return load_kb(kb_path("il"))


@pytest.mark.parametrize("row", TABLE1, ids=lambda r: r.demo)
def test_battery_matches_paper_counts(row, il_kb) -> None:
    result = explain(load_demo(demo_path(row.demo)), il_kb)
    assert result.act == row.act
    assert result.min_cardinality == row.interp


@pytest.mark.parametrize("name", NAMES)
def test_authors_explanation_is_a_minimum_cover(name: str, il_kb, shared: Path) -> None:
    text = (shared / "reference/neuroceril/explanations" / f"demo_{name}.txt").read_text()
    expected = parse_explanation(text, name)
    assert format_explanation(expected).split() == text.split()  # parser round-trips
    result = explain(load_demo(demo_path(name)), il_kb)
    covers = [[node_to_tree(n) for n in c] for c in result.covers]
    assert expected in covers
    assert covers[0] == expected  # the tie-break puts the authors' choice first
    observed = [leaf.label() for t in expected for leaf in t.leaves()]
    assert observed == [str(a) for a in load_demo(demo_path(name)).actions]


@pytest.mark.parametrize("name", NAMES)
def test_ties_only_swap_discard_object_for_move_object(name: str, il_kb) -> None:
    result = explain(load_demo(demo_path(name)), il_kb)
    first = result.covers[0]
    for other in result.covers[1:]:
        for a, b in zip(first, other):
            if a is b or a.label() == b.label():
                continue
            # the only ambiguity: discard_object(o) vs. the move_object into the bin it wraps
            assert a.type == "discard_object" and b.type == "move_object"
            assert b.args[0] == a.args[0] and b.args[1] == "discard-bin"
            assert a.children[0] is b


def test_breaking_a_constraint_changes_the_explanation(il_kb) -> None:
    demo = load_demo(demo_path("remove_red_drive_1"))
    demo.objects["dock-body"]["identity"] = "Cartridge"  # no longer a drawer
    result = explain(demo, il_kb)
    assert "open_dock_drawer(dock-body)" not in _labels(result.covers[0])
    assert _labels(result.covers[0])[0] == "move_object(dock-body, dock-case, true)"
    assert result.min_cardinality == 3


def test_explanation_parser_rejects_bad_indentation() -> None:
    with pytest.raises(ValueError, match="x:2"):
        parse_explanation("a(b)\n   c(d)\n", "x")
    with pytest.raises(ValueError, match="x:2: indented more"):
        parse_explanation("a(b)\n    c(d)\n", "x")
    assert parse_explanation("a()\n  b(x, 2.0)\n") == [Tree("a", (), (Tree("b", ("x", "2.0")),))]


def test_change_tuple_shape() -> None:
    assert Change("o", "p", "v") == ("o", "p", "v")


def test_counts_are_exact_and_the_best_cover_survives_the_cap(il_kb) -> None:
    # 40 discards: 2**40 minimum covers (discard_object or the move_object it wraps,
    # each time) among 4**40 covers in all; listing stops at the cap, the counts do not,
    # and the most elaborate cover still comes first.
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    import scaling

    demo = scaling.make("discards", 120)
    result = explain(demo, il_kb, max_covers=5)
    assert (result.min_covers, result.total_covers) == (2**40, 4**40)
    assert len(result.covers) == 5 and result.capped
    assert _labels(result.covers[0]) == [f"discard_object(c{i % 16})" for i in range(40)]


def test_covers_of_a_long_demonstration_are_listed_without_recursion(il_kb) -> None:
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    import scaling

    demo = scaling.make("towers", 4500)  # 1,500 top-level intentions: deeper than Python's stack
    result = explain(demo, il_kb, max_covers=2)
    assert result.min_cardinality == 1500 and len(result.covers[0]) == 1500
    first = next(result.iter_all_covers())  # the chart's first: every action by itself
    assert len(first) == 4500


def test_baseline_subcommand_prints_the_minimum_covers_and_with_all_every_cover(capsys) -> None:
    from neuroceril.cli import main

    assert main(["baseline", "remove_red_drive_1"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("# remove_red_drive_1: 7 actions; 8 covers, 2 of the minimum")
    assert out.count("## minimum cover") == 2 and "discard_object(c4)" in out
    assert main(["baseline", "remove_red_drive_1", "--all", "--max-covers", "3"]) == 0
    out = capsys.readouterr().out
    assert out.count("## cover ") == 3 and "(shown: 3 of 8; see --max-covers)" in out


def test_baseline_subcommand_reports_bad_files_as_explain_does(tmp_path, capsys) -> None:
    from neuroceril.cli import main

    bad = tmp_path / "bad.kb"
    bad.write_text("(schema (a x) (effect (b x) (equal x 'y)))")
    assert main(["baseline", "remove_red_drive_1", "--kb", str(bad)]) == 2
    assert capsys.readouterr().err.startswith(f"{bad}:1:30: schemas[0].effects[0].constraint: ")
    assert main(["baseline", "nope"]) == 2
    assert "no such file (bundled: ai, il" in capsys.readouterr().err
    odd = tmp_path / "odd.demo"  # an arity the KB does not use: refused, as explain does
    odd.write_text(
        '(demo d (title "t") (objects (g (gripping none)))\n'
        "  (actions (step (move_arm_and_grasp g))))"
    )
    assert main(["baseline", str(odd)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"{odd}:2:") and "actions[0].args: move_arm_and_grasp takes 2" in err
