"""Presenting explanations (text, JSON, picture) and the `neuroceril explain` subcommand."""

from __future__ import annotations

import json

import pytest
from neuroceril.formats.explanation import Tree, format_explanation
from neuroceril.inference.explainer import explanation_picture, place

PNG = b"\x89PNG\r\n\x1a\n"
RRD1_TOP = [
    "open_dock_drawer(dock-body)",
    "press_dock_toggle(right_gripper, dock-body_8_2, 2.0)",
    "discard_object(c4)",
]
EMPTY_DEMO = '(demo empty (title "nothing") (objects (a (p v))) (actions))\n'


def json_leaves(nodes: list[dict]) -> list[str]:
    """Take JSON tree nodes; return the observed actions (leaves) left to right."""
    out: list[str] = []
    for n in nodes:
        out += [n["action"]] if "action" in n else json_leaves(n["children"])
    return out


# -- layout (no machine needed) ----------------------------------------------------------
def test_place_gives_spans_and_columns():
    a, b, c = (Tree(x, ()) for x in "abc")
    trees = [Tree("X", ("1",), (a, Tree("Y", (), (b, c)))), Tree("d", ())]
    placed = {p.tree.label(): (p.start, p.end, p.column, p.top) for p in place(trees)}
    assert placed == {
        "a()": (0, 1, 0, False),
        "b()": (1, 2, 0, False),
        "c()": (2, 3, 0, False),
        "Y()": (1, 3, 1, False),
        "X(1)": (0, 3, 2, True),
        "d()": (3, 4, 0, True),  # a top-level observed action
    }


def test_picture_of_an_empty_explanation_is_a_png(tmp_path):
    path = explanation_picture([], tmp_path / "empty.png")
    assert path.read_bytes().startswith(PNG)


# -- on the machine ----------------------------------------------------------------------
@pytest.fixture(scope="module")
def rrd1():
    pytest.importorskip("neuroceril_cpp")
    from neuroceril.formats.data import demo_path, kb_path
    from neuroceril.formats.demo import load_demo
    from neuroceril.formats.kb import load_kb
    from neuroceril.inference.infer import explain

    demo = load_demo(demo_path("remove_red_drive_1"))
    return demo, explain(demo, load_kb(kb_path("il")))


def test_json_top_level_tree_and_stats(rrd1):
    from neuroceril.inference.explainer import explanation_json

    demo, inf = rrd1
    doc = json.loads(json.dumps(explanation_json(inf)))  # JSON-serialisable as it is
    assert doc["top_level"] == RRD1_TOP
    assert [n.get("intention", n.get("action")) for n in doc["tree"]] == RRD1_TOP
    assert json_leaves(doc["tree"]) == [str(a) for a in demo.actions]
    assert doc["tree"][0]["span"] == [0, 3] and doc["tree"][2]["span"] == [4, 7]
    assert doc["tree"][1] == {"action": RRD1_TOP[1], "span": [3, 4], "steps": [3]}
    assert set(doc["stats"]) == {"timesteps", "attractors", "transitions", "bindings"}
    assert doc["stats"]["timesteps"] == inf.run.timesteps > 0
    assert doc["stats"]["attractors"] == inf.run.metrics["attractors"]


def test_text_is_the_indented_explanation(rrd1):
    from neuroceril.inference.explainer import explanation_text

    _, inf = rrd1
    text = explanation_text(inf)
    assert text == format_explanation(inf.trees)
    assert [line for line in text.splitlines() if not line.startswith(" ")] == RRD1_TOP


def test_picture_is_a_png(rrd1, tmp_path):
    _, inf = rrd1
    data = explanation_picture(inf, tmp_path / "sub" / "rrd1.png", title="t").read_bytes()
    assert data.startswith(PNG) and len(data) > 10_000


# -- the explain subcommand --------------------------------------------------------------
@pytest.fixture
def main():
    pytest.importorskip("neuroceril_cpp")
    from neuroceril.cli import main

    return main


def test_explain_by_name_prints_text(main, capsys):
    assert main(["explain", "remove_red_drive_1"]) == 0
    cap = capsys.readouterr()
    assert [ln for ln in cap.out.splitlines() if not ln.startswith(" ")] == RRD1_TOP
    assert cap.err == ""


def test_explain_by_path_as_json_with_a_picture(main, capsys, repo, tmp_path):
    pic = tmp_path / "rrd1.png"
    demo = str(repo / "demos" / "remove_red_drive_1.demo")
    kb = str(repo / "kb" / "il.kb")
    assert main(["explain", demo, "--kb", kb, "--format", "json", "--picture", str(pic)]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["top_level"] == RRD1_TOP
    assert pic.read_bytes().startswith(PNG)


def test_explain_an_empty_demo_gives_an_empty_explanation(main, capsys, tmp_path):
    path = tmp_path / "empty.demo"
    path.write_text(EMPTY_DEMO)
    assert main(["explain", str(path)]) == 0
    assert capsys.readouterr().out == ""
    assert main(["explain", str(path), "--format", "json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["top_level"] == [] and doc["tree"] == []


@pytest.mark.parametrize(
    "text, where",
    [
        ('(demo x (title "t")\n  (objects (a (p v)))\n  (actions))\n)\n', "4:1: syntax: "),
        ('(demo x (title "t")\n  (objects (a (p v)))\n  (actions (step (f b))))\n',
         "3:21: actions[0].args[0]: unknown object 'b'"),
        ('(demo x (title "t")\n  (objects (g (p v)))\n  (actions (step (release g g))))\n',
         "3:12: actions[0].args: release takes 1 arguments in the KB, got 2"),
    ],
    ids=["syntax", "unknown-object", "arity"],
)  # fmt: skip
def test_explain_a_bad_demo_exits_2_with_file_line_col(main, capsys, tmp_path, text, where):
    path = tmp_path / "bad.demo"
    path.write_text(text)
    assert main(["explain", str(path)]) == 2
    cap = capsys.readouterr()
    assert cap.out == "" and cap.err.startswith(f"{path}:{where}")
    assert "Traceback" not in cap.err


def test_explain_a_bad_kb_exits_2(main, capsys, tmp_path):
    path = tmp_path / "bad.kb"
    path.write_text("(schema (c x)\n  (effect (e x))\n")
    assert main(["explain", "remove_red_drive_1", "--kb", str(path)]) == 2
    assert capsys.readouterr().err.startswith(f"{path}:1:1: syntax: ")


def test_explain_a_missing_demo_exits_2_and_lists_the_bundled_ones(main, capsys):
    assert main(["explain", "no_such_demo"]) == 2
    err = capsys.readouterr().err
    assert "no such file" in err and "remove_red_drive_1" in err
