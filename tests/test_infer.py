"""Causal inference on the machine: the Table 1 battery on the emulated backend."""

from __future__ import annotations

import pytest

pytest.importorskip("neuroceril_cpp")

from neuroceril.data import demo_path, kb_path  # noqa: E402
from neuroceril.demo import load_demo  # noqa: E402
from neuroceril.explanation import parse_explanation  # noqa: E402
from neuroceril.infer import explain  # noqa: E402
from neuroceril.kb import load_kb  # noqa: E402
from neuroceril.paper import TABLE1  # noqa: E402

ROWS = {row.demo: row for row in TABLE1}


@pytest.fixture(scope="module")
def kb():
    return load_kb(kb_path("il"))


@pytest.mark.parametrize("name", sorted(ROWS))
def test_battery_demo_matches_the_paper_and_the_authors_tree(name, kb, shared):
    demo = load_demo(demo_path(name))
    inf = explain(demo, kb, backend="emulated")
    row = ROWS[name]
    assert inf.run.reason == "halted" and inf.run.error is None
    assert len(demo.actions) == row.act
    assert len(inf.trees) == row.interp
    leaves = [leaf.label() for t in inf.trees for leaf in t.leaves()]
    assert leaves == [f"{a.type}({', '.join(map(str, a.args))})" for a in demo.actions]
    reference = shared / "reference" / "neuroceril" / "explanations" / f"demo_{name}.txt"
    assert inf.trees == parse_explanation(reference.read_text(), str(reference))
    # The online algorithm needs fewer timesteps than the paper's machine.
    assert inf.run.timesteps <= row.timesteps


def test_an_empty_demonstration_explains_to_nothing(kb):
    from neuroceril.demo import parse_demo

    demo = parse_demo('(demo empty (title "nothing") (objects (a (p v))) (actions))')
    inf = explain(demo, kb)
    assert inf.trees == [] and inf.run.error is None
