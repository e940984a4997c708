"""The interleaved order (README, "Interleaved and unordered"): an intention's effects may
be separated by other intentions' actions; the machine still explains by hypothesis and
prediction, and keeps the cheapest cover of the enlarged space."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

pytest.importorskip("neuroceril_cpp")

from neuroceril.formats.data import demo_path, kb_path  # noqa: E402
from neuroceril.formats.demo import load_demo  # noqa: E402
from neuroceril.formats.explanation import format_explanation  # noqa: E402
from neuroceril.formats.kb import load_kb, parse_kb  # noqa: E402
from neuroceril.formats.paper import TABLE1  # noqa: E402
from neuroceril.inference.explainer import explanation_json, place  # noqa: E402
from neuroceril.inference.infer import OnlineInference, explain  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import interleaving  # noqa: E402  (its synthetic two-handed and braided demonstrations)

IL = load_kb(kb_path("il"))
BRAIDED = parse_kb(interleaving.BRAIDED_KB, "<braided>")

ROUND_1 = """\
discard_object(c1)
  move_object(c1, discard-bin, false)
    move_arm_and_grasp(left_gripper, c1)
    put_down_grasped_object(left_gripper, discard-bin, false)
      move_grasped_object(left_gripper, discard-bin, false)
      release(left_gripper)
open_dock_drawer(drawer)
  move_arm_and_grasp(right_gripper, drawer)
  move_grasped_object(right_gripper, drawer, true)
  release(right_gripper)
"""


def test_two_hands_interleaved_are_grouped_fixed_are_not():
    demo = interleaving.two_hands(2)
    inf = explain(demo, IL, order="interleaved")
    assert inf.ok
    assert format_explanation(inf.trees[:2]) == ROUND_1
    assert [t.label() for t in inf.trees[2:]] == ["discard_object(c2)", "close_dock_drawer(drawer)"]
    # each tree's actions, in leaf order: the hands' steps alternate
    assert inf.steps == [[1, 3, 5], [2, 4, 6], [7, 9, 11], [8, 10, 12]]
    fixed = explain(demo, IL, order="fixed")
    assert fixed.ok and len(fixed.trees) == 12 and fixed.steps is None


def test_json_and_picture_show_the_actions_a_node_covers(tmp_path):
    from neuroceril.inference.explainer import explanation_picture

    inf = explain(interleaving.two_hands(1), IL, order="interleaved")
    doc = explanation_json(inf)
    assert [(t["span"], t["steps"]) for t in doc["tree"]] == [
        ([0, 5], [0, 2, 4]),
        ([1, 6], [1, 3, 5]),
    ]
    nodes = place(inf.trees, [[i - 1 for i in s] for s in inf.steps])
    tops = [p for p in nodes if p.top]
    assert len({p.column for p in tops}) == 2  # overlapping spans never share a column
    assert explanation_picture(inf, tmp_path / "x.png").stat().st_size > 10_000


@pytest.mark.parametrize("window, top", [(1, 6), (2, 3), (3, 3), (4, 2), (6, 2)])
def test_the_window_bounds_the_gap(window, top):
    # The hands alternate, so a primitive next effect ends 2 actions after the one
    # before it; but put_down (moved at 3, released at 5) ends 4 after the grasp at 1,
    # so discard_object needs a window of 4.
    inf = explain(interleaving.two_hands(1), IL, order="interleaved", window=window)
    assert inf.ok and len(inf.trees) == top
    if window in (2, 3):
        assert [t.label() for t in inf.trees] == [
            "move_arm_and_grasp(left_gripper, c1)",
            "open_dock_drawer(drawer)",
            "put_down_grasped_object(left_gripper, discard-bin, false)",
        ]


@pytest.mark.parametrize("degree", [1, 2, 3])
def test_braided_tasks_of_any_degree_within_the_window(degree):
    demo = interleaving.braided(degree, 6)
    inf = explain(demo, BRAIDED, order="interleaved", window=max(3, degree))
    assert inf.ok
    assert [t.label() for t in inf.trees] == [f"task(o{k})" for k in range(1, 7)]
    narrow = explain(demo, BRAIDED, order="interleaved", window=degree - 1 or 1)
    assert len(narrow.trees) == (6 if degree == 1 else 18)


@pytest.mark.parametrize("name", [r.demo for r in TABLE1])
def test_battery_trees_are_the_same_in_the_interleaved_order(name):
    demo = load_demo(demo_path(name))
    fixed = explain(demo, IL)
    inter = explain(demo, IL, order="interleaved")
    assert inter.ok and inter.trees == fixed.trees
    # every tree covers consecutive actions: the battery has no interleaving
    assert all(s == list(range(s[0], s[0] + len(s))) for s in inter.steps)


def test_check_backend_is_clean_and_counts_are_the_network_own():
    demo = interleaving.two_hands(1)
    emu = explain(demo, IL, order="interleaved")
    chk = explain(demo, IL, backend="check", order="interleaved")
    assert chk.ok and chk.trees == emu.trees
    for k in ("attractors", "transitions", "bindings", "namespaces"):
        assert chk.run.metrics[k] == emu.run.metrics[k] > 0


def test_online_interleaved_equals_batch_at_every_step():
    demo = interleaving.two_hands(2)
    online = OnlineInference(IL, demo.objects, order="interleaved")
    for n, action in enumerate(demo.actions, 1):
        trees = online.observe(action)
        prefix = type(demo)(demo.name, demo.title, demo.objects, demo.actions[:n])
        assert trees == explain(prefix, IL, order="interleaved").trees, n
    assert len(trees) == 4


def test_bad_order_or_window_is_refused():
    demo = interleaving.two_hands(1)
    with pytest.raises(ValueError, match="unknown order"):
        explain(demo, IL, order="any")
    with pytest.raises(ValueError, match="window"):
        explain(demo, IL, order="interleaved", window=0)


def test_the_machine_and_the_baseline_share_the_default_window():
    from neuroceril.inference import baseline, infer

    assert infer.DEFAULT_WINDOW == baseline.DEFAULT_WINDOW


@pytest.mark.parametrize("seed", range(60))
def test_the_machine_finds_a_minimum_forest_on_random_kbs(seed):
    # the baseline's random cases (tests/test_baseline.py): small KBs with unordered
    # groups, constraints and changes; the baseline is an independent exact cover
    import random

    from neuroceril.inference.baseline import explain as baseline_explain
    from neuroceril.inference.baseline import verify
    from test_baseline import _random_case

    # Windows 2 and 3: these KBs bind few variables (some none), so every record fits
    # many hypotheses and the configurations grow exponentially with the window (at 6 the
    # costliest takes 5.6 M timesteps an action; docs/experiments/interleaving.md).
    kb, demo = _random_case(random.Random(seed))
    for order, window in (("fixed", 6), ("interleaved", 2), ("interleaved", 3)):
        inf = explain(demo, kb, order=order, window=window)
        assert inf.ok, (order, window, inf.error)
        best = baseline_explain(demo, kb, max_covers=1, order=order, window=window)
        assert len(inf.trees) == best.min_cardinality, (order, window)
        assert verify(demo, kb, inf.trees, order=order, window=window, result=best) == [], (
            order,
            window,
        )


@pytest.mark.parametrize("seed", range(12))
def test_random_two_handed_interleavings_are_explained_minimally(seed):
    # the hands' rounds of two_hands, their steps shuffled at random (each hand's own
    # steps stay in order, as a hand does one thing at a time)
    import random

    from neuroceril.inference.baseline import verify

    rng = random.Random(seed)
    base = interleaving.two_hands(2)
    left = [a for a in base.actions if a.args[0] == "left_gripper"]
    right = [a for a in base.actions if a.args[0] == "right_gripper"]
    mixed = []
    while left or right:
        hand = left if (left and (not right or rng.random() < 0.5)) else right
        mixed.append(hand.pop(0))
    demo = type(base)(base.name, base.title, base.objects, mixed)
    inf = explain(demo, IL, order="interleaved")
    assert inf.ok
    assert verify(demo, IL, inf.trees, order="interleaved", window=6) == []


def test_a_window_past_the_demonstration_is_its_length():
    # A next effect ends at most len - 1 actions after another, so a wider window allows
    # nothing more; the program, its budget and its memories are built for the length
    # (a window of 10**9 once built a list of 10**9 elements, and 1,000 sized the
    # network's regions for it).
    demo = interleaving.two_hands(1)  # 6 actions
    exact = explain(demo, IL, order="interleaved", window=len(demo.actions))
    for window in (7, 1000, 10**9):
        wide = explain(demo, IL, order="interleaved", window=window)
        assert wide.ok and wide.trees == exact.trees
        assert wide.run.timesteps == exact.run.timesteps, window
    chk = explain(demo, IL, backend="check", order="interleaved", window=1000)
    assert chk.ok and chk.trees == exact.trees
