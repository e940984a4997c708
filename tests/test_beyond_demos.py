"""The demonstrations beyond the battery (demos/beyond/, issue #13): two-handed work that
interleaves intentions and steps in any order.  Each demo's written tree is checked with
the exhaustive baseline (the unique minimum forest of the contract, at the window the demo
needs and at the default window), its interleaving degree is measured, the fixed order is
shown to explain it worse, and the demo runs in its world (no machine here)."""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import pytest
from neuroceril.formats.demo import load_demo
from neuroceril.formats.explanation import Tree, parse_explanation
from neuroceril.formats.kb import KB, load_kb
from neuroceril.inference import baseline
from neuroceril.robot.world import World, load_world, simulate, world_for_demo

REPO = Path(__file__).resolve().parents[1]
BEYOND = REPO / "demos" / "beyond"
WORLDS = REPO / "ros" / "worlds"
DEFAULT_WINDOW = 12


@dataclasses.dataclass(frozen=True)
class Spec:
    """What a demo claims (its header comment and demos/README.md say the same)."""

    kb: str
    actions: int
    degree: int
    window: int
    unordered: bool = False  # some intention's children are not in the written order


SPECS: dict[str, Spec] = {
    "hands_fetch_while_opening": Spec("il", 10, 2, 5),
    "hands_swap_drives": Spec("il", 16, 2, 4),
    "hands_take_out_while_closing": Spec("il", 10, 2, 4),
    "hands_two_towers": Spec("il", 18, 2, 4),
    "hands_unstack": Spec("il", 12, 2, 5),
    "hands_clear_and_refill": Spec("unordered", 15, 3, 7, True),
    "hands_three_at_once": Spec("unordered", 15, 3, 6, True),
    "any_order_clear_close": Spec("unordered", 12, 2, 5, True),
    "any_order_replace": Spec("unordered", 10, 1, 3, True),
}
NAMES = sorted(SPECS)
TWO_HANDED = [n for n in NAMES if SPECS[n].degree >= 2]


def _kb(name: str) -> KB:
    return load_kb(REPO / "kb" / f"{SPECS[name].kb}.kb")


def _trees(name: str) -> list[Tree]:
    path = BEYOND / f"{name}.tree"
    return parse_explanation(path.read_text(encoding="utf-8"), str(path))


def _world(name: str) -> World:
    demo = load_demo(BEYOND / f"{name}.demo")
    return world_for_demo(demo, load_world(WORLDS / f"{name}.world")[1])


_RESULTS: dict[tuple[str, int], baseline.Explanation] = {}


def _interleaved(name: str, window: int) -> baseline.Explanation:
    """The baseline's interleaved explanation of a demo at a window (cached)."""
    if (name, window) not in _RESULTS:
        demo = load_demo(BEYOND / f"{name}.demo")
        _RESULTS[name, window] = baseline.explain(
            demo, _kb(name), max_covers=10, order="interleaved", window=window
        )
    return _RESULTS[name, window]


def test_every_file_is_listed_and_the_issue_counts_hold():
    assert sorted(p.stem for p in BEYOND.glob("*.demo")) == NAMES
    assert sorted(p.stem for p in BEYOND.glob("*.tree")) == NAMES
    assert len(TWO_HANDED) >= 6 and sum(s.unordered for s in SPECS.values()) >= 2
    assert {SPECS[n].degree for n in TWO_HANDED} == {2, 3}


@pytest.mark.parametrize("name", NAMES)
def test_the_demo_and_its_tree_load_and_agree(name):
    demo, trees, spec = load_demo(BEYOND / f"{name}.demo"), _trees(name), SPECS[name]
    assert len(demo.actions) == spec.actions and 8 <= spec.actions <= 40
    assert [leaf.label() for t in trees for leaf in t.leaves()] != [] and sorted(
        leaf.label() for t in trees for leaf in t.leaves()
    ) == sorted(str(a) for a in demo.actions)
    # the header comment states the counts the test checks
    head = demo_header(name)
    assert f"{spec.actions} actions" in head and f"{len(trees)} top-level" in head
    assert f"(window {spec.window})" in head
    if spec.degree >= 2:
        assert f"interleaving degree {spec.degree}" in head


def demo_header(name: str) -> str:
    """The demo file's leading comment, as one line."""
    lines = []
    for line in (BEYOND / f"{name}.demo").read_text(encoding="utf-8").splitlines():
        if not line.startswith(";"):
            break
        lines.append(line.lstrip("; "))
    return " ".join(lines)


@pytest.mark.parametrize("window_kind", ["needed", "default"])
@pytest.mark.parametrize("name", NAMES)
def test_the_written_tree_is_the_unique_minimum_forest(name, window_kind):
    spec = SPECS[name]
    window = spec.window if window_kind == "needed" else DEFAULT_WINDOW
    demo, kb, trees = load_demo(BEYOND / f"{name}.demo"), _kb(name), _trees(name)
    result = _interleaved(name, window)
    assert baseline.verify(demo, kb, trees, "interleaved", window, result) == []
    assert result.min_cardinality == len(trees)
    assert result.min_covers == 1, f"{result.min_covers} minimum forests"
    assert result.trees(0) == trees
    assert baseline.interleaving_degree(result.covers[0]) == spec.degree


@pytest.mark.parametrize("name", NAMES)
def test_one_less_window_loses_the_tree(name):
    spec = SPECS[name]
    demo, kb, trees = load_demo(BEYOND / f"{name}.demo"), _kb(name), _trees(name)
    narrower = baseline.explain(demo, kb, max_covers=1, order="interleaved", window=spec.window - 1)
    assert baseline.verify(demo, kb, trees, "interleaved", spec.window - 1, narrower) != []
    assert narrower.min_cardinality > len(trees)


@pytest.mark.parametrize("name", TWO_HANDED)
def test_the_fixed_order_explains_the_interleaved_demos_worse(name):
    demo, kb, trees = load_demo(BEYOND / f"{name}.demo"), _kb(name), _trees(name)
    fixed = baseline.explain(demo, kb, max_covers=1, order="fixed")
    assert fixed.min_cardinality > len(trees)
    assert baseline.verify(demo, kb, trees, "fixed") != []


def _written_order_only(kb: KB) -> KB:
    """The same KB with every unordered group dropped: effects in written order only."""
    return dataclasses.replace(kb, schemas=[dataclasses.replace(s, groups=()) for s in kb.schemas])


@pytest.mark.parametrize("name", [n for n in NAMES if SPECS[n].unordered])
def test_the_unordered_demos_need_their_groups(name):
    demo, kb, trees = load_demo(BEYOND / f"{name}.demo"), _kb(name), _trees(name)
    assert any(s.groups for s in kb.schemas)
    ordered = baseline.explain(
        demo, _written_order_only(kb), max_covers=1, order="interleaved", window=DEFAULT_WINDOW
    )
    assert ordered.min_cardinality > len(trees)


@pytest.mark.parametrize("name", NAMES)
def test_the_demo_runs_in_its_world(name):
    demo, world = load_demo(BEYOND / f"{name}.demo"), _world(name)
    for i, a in enumerate(demo.actions):
        world = simulate(world, [a])
        for c in a.changes:
            assert world.get(c.obj, c.prop) == c.value, (i, c)
    assert all(world.holding(g) is None for g in world.grippers())


@pytest.mark.parametrize("name", TWO_HANDED)
def test_the_two_handed_demos_keep_both_grippers_busy_at_once(name):
    demo, world = load_demo(BEYOND / f"{name}.demo"), _world(name)
    busy = []
    for a in demo.actions:
        world = simulate(world, [a])
        busy.append(sum(world.holding(g) is not None for g in world.grippers()))
    assert max(busy) == 2


def test_the_readme_table_lists_every_demo_as_the_specs_say():
    text = (REPO / "demos" / "README.md").read_text(encoding="utf-8")
    rows = {}
    for line in text.splitlines():
        m = re.match(r"\| `?([a-z_]+)`? \|[^|]*\| (\w+) \| (\d+) \| (\d+) \| (\d+) \|", line)
        if m and m.group(1) in SPECS:
            rows[m.group(1)] = (m.group(2), *map(int, m.group(3, 4, 5)))
    assert rows == {n: (s.kb, s.actions, s.degree, s.window) for n, s in SPECS.items()}


@pytest.mark.parametrize("name", NAMES)
def test_the_machine_explains_each_demo_as_written(name):
    # the machine side, on the emulated backend: the written tree, at the window the demo
    # needs (the machine's cost grows with the window)
    from neuroceril.inference.infer import explain

    inference = explain(
        load_demo(BEYOND / f"{name}.demo"),
        _kb(name),
        order="interleaved",
        window=SPECS[name].window,
    )
    assert inference.ok, inference.error
    assert inference.trees == _trees(name)
