"""Tests for the symbolic parsimonious-covering baseline and its constraint evaluator."""

from __future__ import annotations

from pathlib import Path

import pytest
from neuroceril.formats.data import demo_path, kb_path
from neuroceril.formats.demo import Action, Change, Demo, load_demo, parse_demo
from neuroceril.formats.explanation import Tree, format_explanation, parse_explanation
from neuroceril.formats.kb import load_kb, parse_kb
from neuroceril.formats.paper import TABLE1
from neuroceril.formats.reader import read_one
from neuroceril.inference.baseline import (
    ORDERS,
    BaselineLimitError,
    ConstraintLookupError,
    _forest_tables,
    _satisfied,
    _tables,
    _unify,
    build_chart,
    evaluate_constraint,
    explain,
    interleaving_degree,
    node_to_tree,
    place_forest,
    truthy,
    verify,
)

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
    assert (
        out.count("## cover ") == 3
        and "(shown: 3 of 8; 5 more covers: --max-covers N to see more)" in out
    )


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


# ----------------------------------------------------------------- interleaved order
# (the contract of issue #13: interleave-spec.md, summarised in kb/README.md)


PAIRS = parse_kb("(schema (X) (effect (A)) (effect (B))) (schema (Y) (effect (C)) (effect (D)))")


def _forest(result, i: int = 0) -> list[tuple[str, tuple[int, ...]]]:
    return [(n.label(), n.actions()) for n in result.covers[i]]


def test_interleaving_explains_two_intentions_that_fixed_order_cannot() -> None:
    demo = _demo("A", "C", "B", "D")
    fixed = explain(demo, PAIRS)
    assert (fixed.min_cardinality, fixed.min_covers) == (4, 1)
    inter = explain(demo, PAIRS, order="interleaved", window=12)
    assert (inter.min_cardinality, inter.min_covers, inter.total_covers) == (2, 1, 4)
    assert _forest(inter) == [("X()", (0, 2)), ("Y()", (1, 3))]
    assert interleaving_degree(inter.covers[0]) == 2
    assert interleaving_degree(fixed.covers[0]) == 0  # four single actions: nothing open
    # nodes carry the contract's timepoints: start = first index - 1 (1-based), end = last
    x, y = inter.covers[0]
    assert (x.start, x.end, y.start, y.end) == (0, 3, 1, 4)


def test_the_window_bounds_the_distance_between_consecutive_children_ends() -> None:
    # A at 1, B at 4: end(B) - end(A) = 3, i.e. two other actions in between
    demo = _demo("A", "C", "C", "B")
    for w, cost in ((1, 4), (2, 4), (3, 3), (12, 3)):
        result = explain(demo, PAIRS, order="interleaved", window=w)
        assert result.min_cardinality == cost, w
    # the window counts ends: a child that is itself long may start early
    kb = parse_kb("(schema (X) (effect (A)) (effect (Y))) (schema (Y) (effect (C)) (effect (D)))")
    demo = _demo("A", "C", "E", "D")  # Y over C,D with a gap; X over A and Y
    assert explain(demo, kb, order="interleaved", window=3).min_cardinality == 2
    assert explain(demo, kb, order="interleaved", window=2).min_cardinality == 3


def test_counts_of_minimum_forests_and_the_window_cutting_one_off() -> None:
    demo = _demo("A", "A", "B", "B")
    fixed = explain(demo, PAIRS)  # only the middle pair is adjacent
    assert (fixed.min_cardinality, fixed.min_covers) == (3, 1)
    wide = explain(demo, PAIRS, order="interleaved", window=12)
    assert (wide.min_cardinality, wide.min_covers) == (2, 2)  # nested and crossed pairs
    assert sorted(_forest(wide, i) for i in range(2)) == [
        [("X()", (0, 2)), ("X()", (1, 3))],
        [("X()", (0, 3)), ("X()", (1, 2))],
    ]
    # forests of any cost: A,A,B,B alone; one X of four pairings; two X (the two above)
    assert wide.total_covers == 1 + 4 + 2 == sum(1 for _ in wide.iter_all_covers())
    narrow = explain(demo, PAIRS, order="interleaved", window=2)  # (1, 4) is too far
    assert (narrow.min_cardinality, narrow.min_covers) == (2, 1)
    assert _forest(narrow) == [("X()", (0, 2)), ("X()", (1, 3))]


def test_degree_three_and_the_forest_listed_by_first_action() -> None:
    kb = parse_kb(
        "(schema (X) (effect (A)) (effect (B))) (schema (Y) (effect (C)) (effect (D)))"
        "(schema (Z) (effect (E)) (effect (F)))"
    )
    demo = _demo("A", "C", "E", "B", "D", "F")
    result = explain(demo, kb, order="interleaved")
    assert [lbl for lbl, _ in _forest(result)] == ["X()", "Y()", "Z()"]
    assert interleaving_degree(result.covers[0]) == 3 and result.min_covers == 1


def test_unordered_groups_in_the_fixed_order() -> None:
    kb = parse_kb("(schema (T) (unordered (effect (A)) (effect (B))) (effect (C)))")
    for seq in (("A", "B", "C"), ("B", "A", "C")):
        result = explain(_demo(*seq), kb)
        assert _forest(result) == [("T()", (0, 1, 2))] and result.min_covers == 1
        tree = result.trees(0)[0]
        assert [c.type for c in tree.children] == list(seq)  # children as they occurred
    assert explain(_demo("A", "C", "B"), kb).min_cardinality == 3  # C keeps its place
    assert explain(_demo("C", "A", "B"), kb).min_cardinality == 3


def test_unordered_groups_bind_by_the_order_that_matched_and_interleave() -> None:
    kb = parse_kb(
        "(schema (tidy a b s) (unordered (effect (discard a)) (effect (discard b)))"
        " (effect (press s)))"
    )
    objs = {"c1": {}, "c2": {}, "s": {}, "g": {}}
    acts = [Action("discard", ("c2",)), Action("discard", ("c1",)), Action("press", ("s",))]
    result = explain(Demo("t", "t", objs, acts), kb)
    # either discard may be 'a': two explanations with the same children in occurrence order
    assert sorted(c[0].label() for c in result.covers) == ["tidy(c1, c2, s)", "tidy(c2, c1, s)"]
    assert result.min_covers == 2
    for c in result.covers:
        assert [ch.label() for ch in c[0].children] == ["discard(c2)", "discard(c1)", "press(s)"]
    # a cause without the group's parameters: the two derivations are one tree
    kb1 = parse_kb(
        "(schema (tidy s) (unordered (effect (discard a)) (effect (discard b))) (effect (press s)))"
    )
    assert explain(Demo("t", "t", objs, acts), kb1).min_covers == 1
    # with an unrelated action in between, only the interleaved order explains it
    acts2 = [acts[0], Action("wave", ("g",)), acts[1], acts[2]]
    demo2 = Demo("t", "t", objs, acts2)
    assert explain(demo2, kb1).min_cardinality == 4
    inter = explain(demo2, kb1, order="interleaved")
    assert _forest(inter) == [("tidy(s)", (0, 2, 3)), ("wave(g)", (1,))]
    assert interleaving_degree(inter.covers[0]) == 1


def test_constraints_are_read_at_the_intentions_start_in_the_interleaved_order() -> None:
    # another intention's action in between makes b a Drawer; carry's second effect still
    # reads the state before its first child, where b is a Box
    kb = parse_kb(
        """(schema (carry box) (effect (lift box)) (effect (lock box)
                                (eq 'Box (prop box 'identity))))"""
    )
    text = """(demo t (title "t") (objects (b (identity {first})) (g (x y)))
        (actions (step (lift b)) (step (paint g) (change b identity {then})) (step (lock b))))"""
    ok = explain(parse_demo(text.format(first="Box", then="Drawer")), kb, order="interleaved")
    assert _forest(ok) == [("carry(b)", (0, 2)), ("paint(g)", (1,))]
    # the reverse: a Box only after the start -- no carry
    no = explain(parse_demo(text.format(first="Drawer", then="Box")), kb, order="interleaved")
    assert no.min_cardinality == 3


def test_the_unary_cycle_rule_in_the_interleaved_order() -> None:
    kb = parse_kb(
        "(schema (p x) (effect (q x))) (schema (q x) (effect (p x)))"
        "(schema (r x) (effect (q x)) (effect (q x)))"
    )
    demo = Demo(
        "t",
        "t",
        {"o": {}, "g": {}},
        [Action("q", ("o",)), Action("z", ("g",)), Action("q", ("o",))],
    )
    chart = build_chart(demo, kb, order="interleaved")
    one = sorted(n.label() for n in chart.by_start[0] if n.end == 1)
    assert one == ["p(o)", "q(o)"]  # q(o) over p(o) over q(o) would repeat q(o)
    result = explain(demo, kb, order="interleaved")
    assert result.min_cardinality == 2
    # r over q(o), q(o) directly or through p: r's children may be q or the q above p
    assert {c[0].label() for c in result.covers} == {"r(o)"}
    assert result.min_covers == 1  # a one-child q over p(o) over q(o) is refused


def test_fixed_order_is_interleaved_with_gaps_forbidden_on_the_battery(il_kb) -> None:
    # the exact cover over bitmasks, run on the fixed chart, must count what the tiling
    # DP counts: two independent dynamic programmes over the same chart
    for name in NAMES:
        chart = build_chart(load_demo(demo_path(name)), il_kb)
        best, count_min, count = _tables(chart)
        f = _forest_tables(chart)
        assert (f.best[0], f.count_min[0], f.count[0]) == (best[0], count_min[0], count[0])


@pytest.mark.parametrize("name", NAMES)
def test_interleaving_leaves_the_battery_explained_as_before(name: str, il_kb) -> None:
    # the finding for issue #13: with window 12, the interleaved order admits more
    # records and forests, but each battery demo has the same minimum cost, the same
    # minimum forests and so the same first one as the fixed order
    demo = load_demo(demo_path(name))
    fixed = explain(demo, il_kb)
    inter = explain(demo, il_kb, order="interleaved", window=12)
    assert inter.min_cardinality == fixed.min_cardinality
    assert inter.min_covers == fixed.min_covers and not inter.capped
    assert len(inter.chart) >= len(fixed.chart) and inter.total_covers >= fixed.total_covers

    def key(cover):
        return frozenset((n.actions(), node_to_tree(n)) for n in cover)

    assert set(map(key, inter.covers)) == set(map(key, fixed.covers))
    assert inter.trees(0) == fixed.trees(0)
    assert {interleaving_degree(c) for c in inter.covers} == {1}
    # the only ties are discard_object against the move_object it wraps: one most elaborate
    assert inter.elaborate_covers == fixed.elaborate_covers == 1


# ----------------------------------------------------------------- a brute-force reference


def _brute(demo: Demo, kb, order: str, window: int):
    """Every record and forest straight from the contract's definition, by a fixpoint
    over tuples of records (tiny demos only): (min cost, minimum forests, all forests),
    forests as frozensets of (tree, actions)."""
    from neuroceril.formats.demo import environment_states

    states = environment_states(demo)
    n = len(demo.actions)
    # a record: (type, args, actions frozenset, children tuple)
    recs = {(a.type, tuple(a.args), frozenset([i]), ()) for i, a in enumerate(demo.actions)}

    def head_chain(r):
        while True:
            yield r[0], r[1]
            if len(r[3]) != 1:
                return
            r = r[3][0]

    def fits(prev, nxt) -> bool:
        if order == "fixed":
            return max(prev[2]) + 1 == min(nxt[2])
        return max(prev[2]) < min(nxt[2]) and max(nxt[2]) - max(prev[2]) <= window

    def extend(effs, kids, b):
        if len(kids) == len(effs):
            yield kids, b
            return
        e = effs[len(kids)]
        for r in list(recs):
            if r[0] != e.type or (kids and not fits(kids[-1], r)):
                continue
            b2 = _unify(e.params, r[1], b)
            if b2 is not None:
                yield from extend(effs, kids + (r,), b2)

    while True:
        new = set()
        for s in kb.schemas:
            for o in s.orders():
                effs = [s.effects[k] for k in o]
                for kids, b in extend(effs, (), {}):
                    env = states[min(kids[0][2])]
                    if not all(_satisfied(e.constraint, b, env) for e in effs):
                        continue
                    args = tuple(b[p] for p in s.params)
                    if len(kids) == 1 and (s.type, args) in set(head_chain(kids[0])):
                        continue
                    r = (s.type, args, frozenset().union(*(k[2] for k in kids)), kids)
                    if r not in recs:
                        new.add(r)
        if not new:
            break
        recs |= new

    def tree(r) -> Tree:
        return Tree(r[0], tuple(str(a) for a in r[1]), tuple(tree(c) for c in r[3]))

    forests = []

    def cover(left: frozenset, chosen: list) -> None:
        if not left:
            forests.append(frozenset((tree(r), tuple(sorted(r[2]))) for r in chosen))
            return
        low = min(left)
        for r in recs:
            if min(r[2]) == low and r[2] <= left:
                cover(left - r[2], chosen + [r])

    cover(frozenset(range(n)), [])
    best = min(len(f) for f in forests)
    return best, {f for f in forests if len(f) == best}, len(forests)


def _tree_size(t: Tree) -> int:
    return 1 + sum(_tree_size(c) for c in t.children)


def _random_case(rng):
    types, heads = ["A", "B", "C"], ["P", "Q"]
    lines = []
    for _ in range(rng.randint(3, 5)):
        k = rng.choice((1, 2, 2, 3))
        pats = [(rng.choice(types + heads), rng.choice("vw")) for _ in range(k)]
        bound = sorted({v for _, v in pats})
        effs = []
        for t, v in pats:
            # a constraint on any variable of the schema: one bound only by a later effect
            # (in the order that matched) is checked once it is bound
            u = rng.choice(bound)
            hue = f" (not (eq (try (prop {u} 'hue)) 'red))" if rng.random() < 0.3 else ""
            effs.append(f"(effect ({t} {v}){hue})")
        if k >= 2 and rng.random() < 0.4:
            effs = [f"(unordered {effs[0]} {effs[1]})"] + effs[2:]
        text = " ".join(effs)
        cause = " ".join([rng.choice(heads)] + bound[: rng.randint(0, len(bound))])
        lines.append(f"(schema ({cause}) {text})")
    kb = parse_kb("\n".join(lines))
    objs = {"x": {"hue": "red"}, "y": {"hue": "blue"}}
    acts = []
    for _ in range(rng.randint(4, 7)):
        changes = [Change("x", "hue", rng.choice(["red", "blue"]))] if rng.random() < 0.3 else []
        acts.append(Action(rng.choice(types), (rng.choice("xy"),), changes))
    return kb, Demo("r", "r", objs, acts)


@pytest.mark.parametrize("seed", range(60))
def test_the_baseline_agrees_with_a_brute_force_reading_of_the_contract(seed: int) -> None:
    import random

    rng = random.Random(seed)
    kb, demo = _random_case(rng)
    for order, window in (("fixed", 12), ("interleaved", 12), ("interleaved", 2)):
        result = explain(demo, kb, max_covers=10**6, order=order, window=window)
        best, minimum, total = _brute(demo, kb, order, window)
        assert (result.min_cardinality, result.total_covers) == (best, total), (order, window)
        got = {frozenset((node_to_tree(n), n.actions()) for n in c) for c in result.covers}
        assert got == minimum and result.min_covers == len(minimum), (order, window)
        sizes = [sum(_tree_size(t) for t, _ in f) for f in minimum]
        assert result.elaborate_covers == sizes.count(max(sizes)), (order, window)
        first = sum(_tree_size(node_to_tree(n)) for n in result.covers[0])
        assert first == max(sizes)  # the most elaborate comes first
        for c in result.covers:  # listed by first action, each a valid minimum forest
            assert [n.start for n in c] == sorted(n.start for n in c)
            assert verify(demo, kb, [node_to_tree(n) for n in c], order, window, result) == []


# ----------------------------------------------------------------- verify


def test_verify_accepts_the_authors_trees_in_both_orders(il_kb, shared: Path) -> None:
    for name in NAMES:
        text = (shared / "reference/neuroceril/explanations" / f"demo_{name}.txt").read_text()
        trees = parse_explanation(text, name)
        demo = load_demo(demo_path(name))
        assert verify(demo, il_kb, trees) == [], name
        assert verify(demo, il_kb, trees, order="interleaved", window=12) == [], name
        placed = place_forest(demo, il_kb, trees, "interleaved", 12)
        assert placed is not None and interleaving_degree(placed) == 1


def test_verify_names_what_is_wrong() -> None:
    demo = _demo("A", "C", "B", "D")
    good = [
        Tree("X", (), (Tree("A", ()), Tree("B", ()))),
        Tree("Y", (), (Tree("C", ()), Tree("D", ()))),
    ]
    assert verify(demo, PAIRS, good, "interleaved", 12) == []
    # not valid in the fixed order: no gaps there
    (p1, p2) = verify(demo, PAIRS, good)
    assert p1.startswith("tree 1: X() over (A(), B()): a schema of 'X' has those effect types")
    assert "no gap between them under the fixed order" in p1 and p2.startswith("tree 2: Y()")
    # valid but not minimum
    loose = [Tree("X", (), (Tree("A", ()), Tree("B", ()))), Tree("C", ()), Tree("D", ())]
    assert verify(demo, PAIRS, loose, "interleaved", 12) == [
        "cost 3 (top-level trees): the minimum is 2"
    ]
    # out of the order of first actions
    assert verify(demo, PAIRS, good[::-1], "interleaved", 12) == [
        "the trees are not listed in the order of their first action"
    ]
    # a leaf that is no action, and an action left out
    bad = [good[0], Tree("Y", (), (Tree("C", ()), Tree("E", ())))]
    problems = verify(demo, PAIRS, bad, "interleaved", 12)
    assert problems[0] == (
        "the leaves are not the demonstration's 4 actions, each once; missing: D() x1; "
        "not in the demonstration: E() x1"
    )
    assert problems[1] == (
        "tree 2: E() is not an action of the demonstration under the interleaved order "
        "with window 12 (in Y())"
    )
    # no schema of that shape
    wrong = [Tree("X", (), (Tree("B", ()), Tree("A", ()))), good[1]]
    assert (
        "no schema of 'X' has effects of types (B, A)"
        in verify(demo, PAIRS, wrong, "interleaved", 12)[0]
    )
    # the window rules it out
    (p,) = verify(
        _demo("A", "C", "C", "B"), PAIRS, [good[0], Tree("C", ()), Tree("C", ())], "interleaved", 2
    )
    assert p.startswith("tree 1: X() over (A(), B())") and "with window 2" in p
    # each leaf once: the same label twice cannot stand for one action
    twice = [Tree("A", ()), Tree("A", ()), Tree("C", ()), Tree("B", ())]
    assert (
        "missing: D() x1; not in the demonstration: A() x1"
        in verify(demo, PAIRS, twice, "interleaved", 12)[0]
    )


def test_verify_places_equal_labels_on_the_right_actions() -> None:
    demo = _demo("A", "A", "B", "B")
    x = Tree("X", (), (Tree("A", ()), Tree("B", ())))
    assert verify(demo, PAIRS, [x, x], "interleaved", 12) == []
    assert verify(demo, PAIRS, [x, x], "interleaved", 2) == []  # only the crossed pairs
    placed = place_forest(demo, PAIRS, [x, x], "interleaved", 2)
    assert [n.actions() for n in placed] == [(0, 2), (1, 3)]
    assert verify(demo, PAIRS, [Tree("A", ()), x, Tree("B", ())]) == []  # fixed


def test_orders_and_windows_are_checked() -> None:
    assert ORDERS == ("fixed", "interleaved")
    demo = _demo("A", "B")
    with pytest.raises(ValueError, match="order must be one of fixed, interleaved"):
        explain(demo, PAIRS, order="loose")
    for w in (0, -1, 2.5, True, None):
        with pytest.raises(ValueError, match="window must be a positive integer"):
            explain(demo, PAIRS, order="interleaved", window=w)
    with pytest.raises(ValueError, match="not the baseline's explanation"):
        verify(demo, PAIRS, [], "interleaved", 3, explain(demo, PAIRS, order="interleaved"))


def test_an_empty_demonstration_and_nodes_for_trees() -> None:
    empty = explain(_demo(), PAIRS, order="interleaved", window=12)
    assert (empty.min_cardinality, empty.min_covers, empty.covers) == (0, 1, [()])
    assert verify(_demo(), PAIRS, [], "interleaved", 12, empty) == []
    assert interleaving_degree(()) == 0
    # verify takes the baseline's own nodes as well as trees
    demo = _demo("A", "C", "B", "D")
    result = explain(demo, PAIRS, order="interleaved", window=12)
    assert verify(demo, PAIRS, list(result.covers[0]), "interleaved", 12, result) == []


def test_the_caps_stop_with_a_named_error_not_a_crash() -> None:
    demo = _demo(*("A", "B") * 6)
    with pytest.raises(BaselineLimitError, match="more than 20 records under the interleaved"):
        explain(demo, PAIRS, order="interleaved", max_records=20)
    with pytest.raises(BaselineLimitError, match="more than 10 sets of covered actions"):
        explain(demo, PAIRS, order="interleaved", max_states=10)
    full = explain(demo, PAIRS, order="interleaved")
    # each B pairs with an earlier A: from the last A backwards, only one way
    assert full.min_cardinality == 6 and full.min_covers == 1


def test_a_long_interleaved_search_is_iterative() -> None:
    demo = _demo(*("A", "B", "E") * 700)  # 2,100 actions, 700 trees: deeper than the stack
    result = explain(demo, PAIRS, order="interleaved", window=2, max_covers=1)
    assert result.min_cardinality == 1400 and result.min_covers == 1
    assert len(next(result.iter_all_covers())) == 2100  # the first: every action alone


def test_baseline_subcommand_with_the_interleaved_order(capsys, tmp_path) -> None:
    from neuroceril.cli import main

    demo = tmp_path / "x.demo"
    demo.write_text(
        '(demo x (title "x") (objects (left_gripper (gripping none)) (c1 (identity C)) '
        "(c2 (identity C)) (discard-bin (identity Block)) (right_gripper (gripping none)))\n"
        "  (actions (step (move_arm_and_grasp left_gripper c1))"
        " (step (move_arm_and_grasp right_gripper c2))"
        " (step (move_grasped_object left_gripper discard-bin true))"
        " (step (move_grasped_object right_gripper discard-bin true))"
        " (step (release left_gripper)) (step (release right_gripper))))"
    )
    # move_object(c1): its grasp ends at 1, its put_down (3, 5) at 5: window 4 or more
    assert main(["baseline", str(demo), "--order", "interleaved", "--window", "3"]) == 0
    assert "1 of the minimum cost 4" in capsys.readouterr().out
    assert main(["baseline", str(demo), "--order", "interleaved", "--window", "4"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("# x: 6 actions; interleaved order, window 4; ")
    assert "16 forests, 4 of the minimum cost 2 (1 with the most nodes)" in out
    assert "## minimum forest 1 of 4 (interleaving degree 2)" in out
    assert "discard_object(c1)\n  move_object(c1, discard-bin, true)" in out
    assert "actions: 1,3,5 | 2,4,6" in out
    assert main(["baseline", str(demo)]) == 0  # fixed: nothing spans a gap
    assert "6 of the minimum cardinality" not in capsys.readouterr().out
    assert main(["baseline", str(demo), "--order", "interleaved", "--all"]) == 0
    out = capsys.readouterr().out
    assert "## forest 1 (cost 6, interleaving degree 0)" in out
    assert main(["baseline", str(demo), "--window", "3"]) == 2
    assert "--window applies to --order interleaved only" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["baseline", str(demo), "--order", "interleaved", "--window", "0"])
    assert "--window" in capsys.readouterr().err


def test_baseline_subcommand_reports_a_search_past_its_caps(capsys, monkeypatch) -> None:
    import neuroceril.inference.baseline as baseline
    from neuroceril.cli import main

    def too_big(*args, **kwargs):
        raise BaselineLimitError("t: more than 2,000,000 sets of covered actions")

    monkeypatch.setattr(baseline, "explain", too_big)
    assert main(["baseline", "il", "--order", "interleaved"]) == 1
    assert capsys.readouterr().err == (
        "neuroceril baseline: t: more than 2,000,000 sets of covered actions\n"
    )
