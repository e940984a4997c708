"""Causal inference on the machine: the Table 1 battery on the emulated backend."""

from __future__ import annotations

import pytest

pytest.importorskip("neuroceril_cpp")

from neuroceril.battery import peak_working_set  # noqa: E402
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
    assert inf.ok
    assert len(demo.actions) == row.act
    assert len(inf.trees) == row.interp
    leaves = [leaf.label() for t in inf.trees for leaf in t.leaves()]
    assert leaves == [f"{a.type}({', '.join(map(str, a.args))})" for a in demo.actions]
    reference = shared / "reference" / "neuroceril" / "explanations" / f"demo_{name}.txt"
    assert inf.trees == parse_explanation(reference.read_text(), str(reference))
    # Every Table 1 count is at or below the paper's.
    m = inf.run.metrics
    assert m["timesteps"] <= row.timesteps
    assert m["attractors"] <= row.attr
    assert m["transitions"] <= row.transit
    assert m["bindings"] <= row.bindings
    # The paper's memory-load claim: the living memories never exceed 20% of the total.
    assert peak_working_set(inf.run.lifespans).ratio <= 0.20


def test_an_empty_demonstration_explains_to_nothing(kb):
    from neuroceril.demo import parse_demo

    demo = parse_demo('(demo empty (title "nothing") (objects (a (p v))) (actions))')
    inf = explain(demo, kb)
    assert inf.trees == [] and inf.run.error is None


def test_counts_grow_linearly_with_demonstration_length(kb):
    from neuroceril.battery import linear_fit

    runs = [explain(load_demo(demo_path(name)), kb).run for name in sorted(ROWS)]
    length = [ROWS[name].act for name in sorted(ROWS)]
    for count in ("timesteps", "attractors", "transitions", "bindings"):
        assert linear_fit(length, [r.metrics[count] for r in runs]).r2 >= 0.98, count


@pytest.mark.parametrize("name", ["remove_red_drive_1", "swap_red_with_green_2", "um"])
def test_online_explanation_after_each_action_equals_the_offline_one_of_the_prefix(name, kb):
    from dataclasses import replace

    from neuroceril.infer import OnlineInference

    demo = load_demo(demo_path(name))
    online = OnlineInference(kb, demo.objects)
    checked = {1, len(demo.actions) // 2, len(demo.actions)}
    for n, action in enumerate(demo.actions, 1):
        trees = online.observe(action)
        if n in checked:
            assert trees == explain(replace(demo, actions=demo.actions[:n]), kb).trees, n
    assert online.trees == explain(demo, kb).trees


def test_online_inference_rejects_a_bad_action_and_goes_on(kb):
    from neuroceril.demo import Action, Change
    from neuroceril.errors import InputError
    from neuroceril.infer import OnlineInference

    demo = load_demo(demo_path("remove_red_drive_1"))
    online = OnlineInference(kb, demo.objects)
    online.observe(demo.actions[0])
    bad = [
        (Action("move_arm_and_grasp", ("right_gripper", "c9")), "args[1]: unknown object 'c9'"),
        (Action("release", ()), "release takes 1 arguments in the KB, got 0"),
        (Action("release", ("left_gripper",), [Change("shelf", "p", "v")]), "changes[0]"),
    ]
    for action, message in bad:
        with pytest.raises(InputError, match=r"action 1: .*" + message.replace("[", r"\[")):
            online.observe(action)
    for action in demo.actions[1:]:
        trees = online.observe(action)
    assert trees == explain(demo, kb).trees


def test_explain_names_the_action_whose_arity_the_kb_does_not_know(kb):
    from neuroceril.demo import parse_demo
    from neuroceril.errors import FormatError

    text = """(demo bad (title "t") (objects (g (gripping none)) (b (identity Block)))
  (actions
    (step (move_arm_and_grasp g b))
    (step (release g b))))"""
    with pytest.raises(FormatError) as err:
        explain(parse_demo(text, "bad.demo"), kb)
    assert str(err.value).startswith("bad.demo:4:") and "actions[1].args" in str(err.value)


def test_an_action_type_no_schema_mentions_explains_itself(kb):
    from neuroceril.demo import parse_demo

    text = """(demo odd (title "t") (objects (g (gripping none)) (b (identity Block)))
  (actions (step (wave g)) (step (move_arm_and_grasp g b))))"""
    inf = explain(parse_demo(text), kb)
    assert [t.label() for t in inf.trees] == ["wave(g)", "move_arm_and_grasp(g, b)"]


HISTORY_KB = """(schema (grab_from_empty obj)
  (effect (move_arm_and_grasp g obj))
  (effect (release g)
    (eq (prop g 'gripping) 'none)))"""


@pytest.mark.parametrize(
    "start, touched, explained",
    [
        ("none", "none", True),  # none from the start on
        ("c", "c", False),  # never none
        ("c", "none", True),  # none from the first step on: skip the grasp's record only
    ],
)
def test_a_later_effect_reads_the_world_as_it_was_when_its_hypothesis_started(
    start, touched, explained
):
    # The release's constraint is tested after the grasp changed `gripping`: it must see
    # the value at the hypothesis' start (after the touch), found by skipping the newer
    # record and no more. Taking the newest record, or the initial value, fails a case.
    from neuroceril.demo import parse_demo
    from neuroceril.kb import parse_kb

    text = f"""(demo d (title "t") (objects (g (gripping {start})) (b (identity Block)) (c))
  (actions (step (touch g) (change g gripping {touched}))
           (step (move_arm_and_grasp g b) (change g gripping b))
           (step (release g) (change g gripping none))))"""
    inf = explain(parse_demo(text), parse_kb(HISTORY_KB))
    labels = [t.label() for t in inf.trees]
    assert labels == (
        ["touch(g)", "grab_from_empty(b)"]
        if explained
        else ["touch(g)", "move_arm_and_grasp(g, b)", "release(g)"]
    )


def test_the_explainer_rebuilds_trees_from_what_the_machine_printed():
    from neuroceril.demo import Action
    from neuroceril.infer import Log
    from neuroceril.reader import read_all

    actions = [Action("a", ("x",)), Action("b", ()), Action("c", ("y", 2.0))]
    log = Log(actions)
    # Intentions are printed when inferred (kids newest first), then the cover.
    log.read(read_all("<in> <i> 2 0 (p x) 2 1 <out> <in> <i> 3 0 (q) 3 <i> 2 0 <out>"))
    assert log.trees() == []
    log.read(read_all("<explanation> <i> 3 0 <end>"))
    (q,) = log.trees()
    assert q.label() == "q()"
    assert [k.label() for k in q.children] == ["p(x)", "c(y, 2.0)"]
    assert [k.label() for k in q.children[0].children] == ["a(x)", "b()"]


def test_more_intentions_at_one_timepoint_than_the_program_counts_is_a_clear_error():
    from neuroceril.demo import parse_demo
    from neuroceril.infer import MAX_INTENTIONS_PER_STEP
    from neuroceril.kb import parse_kb

    n = MAX_INTENTIONS_PER_STEP + 2
    kb = parse_kb("\n".join(f"(schema (s{i} x) (effect (wave x)))" for i in range(n)))
    demo = parse_demo('(demo d (title "t") (objects (g (p v))) (actions (step (wave g))))')
    inf = explain(demo, kb)
    assert not inf.ok and inf.trees == []
    assert inf.error == "too-many-intentions-at-one-timepoint"
    fewer = parse_kb("\n".join(f"(schema (s{i} x) (effect (wave x)))" for i in range(n - 3)))
    assert explain(demo, fewer).ok


def test_the_inference_program_runs_clean_on_the_neural_machine():
    # The whole inference program, on real vectors checked step by step against the
    # emulator, for the smallest demonstration that evokes, predicts, reads the world's
    # history and completes an intention (~20k timesteps; the battery's demos take
    # minutes each: benchmarks/neural_battery.py).
    from neuroceril.demo import parse_demo
    from neuroceril.kb import parse_kb

    kb = parse_kb(HISTORY_KB)
    demo = parse_demo("""(demo d (title "t") (objects (g (gripping none)) (b (identity Block)))
  (actions (step (move_arm_and_grasp g b) (change g gripping b))
           (step (release g) (change g gripping none))))""")
    reference = explain(demo, kb)
    checked = explain(demo, kb, "check")  # sized by the rule (infer.sizes_for)
    assert checked.run.mismatch is None and checked.ok
    assert checked.trees == reference.trees
    assert [t.label() for t in checked.trees] == ["grab_from_empty(b)"]
    # The neural network's own events give the emulator's counts.
    assert checked.run.metrics == reference.run.metrics
    # Alone, with its self-check on, the network gives the same explanation and counts.
    alone = explain(demo, kb, "neural")
    assert alone.ok and alone.trees == reference.trees
    assert alone.run.metrics == reference.run.metrics


def test_the_sizing_rule_covers_what_every_battery_run_learns(kb):
    # The rule sizes the neural machine with no rehearsal. Counted from the first
    # timestep (the program's own setup included), no battery run may learn more
    # attractors or namespaces than the rule expects, before its headroom.
    from neuroceril.data import list_demos
    from neuroceril.infer import (
        EXPLAIN,
        demo_facts,
        expected_learning,
        program_source,
        sizes_for,
        step_exprs,
        world_exprs,
    )
    from neuroceril.reader import read_all
    from neuroceril.vm.machine import Machine, _metrics

    for name in list_demos():
        demo = load_demo(demo_path(name))
        program = read_all(program_source(kb, len(demo.actions)))
        machine = Machine(program, "emulated")
        steps = [x for a in demo.actions for x in step_exprs(a)]
        machine.feed([*world_exprs(demo.objects), *steps, EXPLAIN])
        learned, _ = _metrics(machine.built, 0)
        need = expected_learning(program, len(demo.actions), demo_facts(demo))
        for k in ("attractors", "namespaces"):
            assert learned[k] <= need[k], (name, k, learned[k], need[k])
            assert need[k] <= 2 * learned[k], (name, k, "the rule is far too generous")
        sizes = sizes_for(program, len(demo.actions), demo_facts(demo))
        assert sizes.codes == "orthogonal" and sizes.mem >= 2 * need["attractors"]
