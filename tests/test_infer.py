"""Causal inference on the machine: the Table 1 battery in both accountings, online
inference, costs that stay flat with length, cyclic and deep knowledge bases, and the
network's own counts against the emulator's."""

from __future__ import annotations

import re
import sys
from pathlib import Path

import pytest

pytest.importorskip("neuroceril_cpp")

from neuroceril.experiments.battery import peak_working_set  # noqa: E402
from neuroceril.formats.data import demo_path, kb_path  # noqa: E402
from neuroceril.formats.demo import load_demo, parse_demo  # noqa: E402
from neuroceril.formats.explanation import parse_explanation  # noqa: E402
from neuroceril.formats.kb import load_kb, parse_kb  # noqa: E402
from neuroceril.formats.paper import TABLE1  # noqa: E402
from neuroceril.inference import baseline  # noqa: E402
from neuroceril.inference.infer import ACCOUNTINGS, explain  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import scaling  # noqa: E402  (the synthetic demonstrations of benchmarks/scaling.py)

ROWS = {row.demo: row for row in TABLE1}
BOTH = pytest.mark.parametrize("accounting", ACCOUNTINGS)


@pytest.fixture(scope="module")
def kb():
    return load_kb(kb_path("il"))


@BOTH
@pytest.mark.parametrize("name", sorted(ROWS))
def test_battery_demo_gives_the_authors_tree(name, accounting, kb, shared):
    demo = load_demo(demo_path(name))
    inf = explain(demo, kb, backend="emulated", accounting=accounting)
    row = ROWS[name]
    assert inf.ok and inf.accounting == accounting
    assert len(demo.actions) == row.act
    assert len(inf.trees) == row.interp
    leaves = [leaf.label() for t in inf.trees for leaf in t.leaves()]
    assert leaves == [f"{a.type}({', '.join(map(str, a.args))})" for a in demo.actions]
    reference = shared / "reference" / "neuroceril" / "explanations" / f"demo_{name}.txt"
    assert inf.trees == parse_explanation(reference.read_text(), str(reference))
    # (The counts are pinned in tests/data/table1_counts.csv: tests/test_battery.py.)
    if accounting == "lean":
        # The paper's memory-load claim holds for the lean program: the living memories
        # never exceed 20% of the total. (The paper accounting's: 16-29%, pinned.)
        assert peak_working_set(inf.run.lifespans).ratio <= 0.20


def test_the_paper_accounting_traces_the_cover_and_then_reads_its_trees_back(kb):
    demo = load_demo(demo_path("remove_red_drive_1"))
    inf = explain(demo, kb, accounting="paper")
    # In the counted window, TRACE prints the top-level cover's heads, newest first...
    printed = inf.run.output.splitlines()
    trace = printed[printed.index("<explanation>") + 1 : printed.index("<end>")]
    assert trace == [
        "(discard_object c4)",
        "(press_dock_toggle right_gripper dock-body_8_2 2.0)",
        "(open_dock_drawer dock-body)",
    ]
    assert "<in>" not in printed  # nothing is printed while inferring
    # ... and afterwards the machine reads each tree back from its memory.
    assert inf.presentation is not None and inf.presentation.output.startswith("<trees>")
    assert [t.label() for t in inf.trees] == [
        "open_dock_drawer(dock-body)",
        "press_dock_toggle(right_gripper, dock-body_8_2, 2.0)",
        "discard_object(c4)",
    ]


@BOTH
def test_an_empty_demonstration_explains_to_nothing(kb, accounting):
    demo = parse_demo('(demo empty (title "nothing") (objects (a (p v))) (actions))')
    inf = explain(demo, kb, accounting=accounting)
    assert inf.ok and inf.trees == [] and inf.run.error is None


@BOTH
def test_counts_grow_linearly_with_demonstration_length(kb, accounting):
    from neuroceril.experiments.battery import linear_fit

    runs = [explain(load_demo(demo_path(n)), kb, accounting=accounting).run for n in sorted(ROWS)]
    length = [ROWS[name].act for name in sorted(ROWS)]
    for count in ("timesteps", "attractors", "transitions", "bindings"):
        assert linear_fit(length, [r.metrics[count] for r in runs]).r2 >= 0.98, count


# -- flat cost ---------------------------------------------------------------------------
PERIOD = {"discards": 48, "towers": 30, "drawers": 48}  # actions until the objects recur


@BOTH
@pytest.mark.parametrize("shape", sorted(PERIOD))
def test_every_period_of_a_long_demonstration_costs_the_same(shape, accounting, kb):
    # The synthetic demonstrations repeat with a period; after the first, every period
    # costs exactly the same timesteps, online and in batch: nothing the program does
    # grows with the length of the demonstration (the parsimony comparison walks the
    # difference of two lengths, not a length; the explanation is updated, not redone).
    from neuroceril.inference.infer import OnlineInference

    p = PERIOD[shape]
    demo = scaling.make(shape, 6 * p)
    online = OnlineInference(kb, demo.objects, accounting=accounting)
    steps = []
    for action in demo.actions[: 6 * p]:
        online.observe(action)
        steps.append(online.step_metrics["timesteps"])
    periods = [sum(steps[i : i + p]) for i in range(0, 6 * p, p)]
    assert len(set(periods[1:])) == 1, periods

    def batch(n: int) -> int:
        d = scaling.make(shape, n * p)
        assert len(d.actions) == n * p or shape == "drawers"
        return explain(d, kb, accounting=accounting).run.metrics["timesteps"]

    if shape != "drawers":  # drawers' lengths are whole tasks, not whole periods
        t1, t2, t4 = batch(1), batch(2), batch(4)
        assert t4 - t2 == 2 * (t2 - t1)


def test_online_inference_has_no_action_cap_on_the_paper_accounting(kb):
    from neuroceril.formats.errors import InputError
    from neuroceril.inference.infer import OnlineInference

    demo = scaling.make("discards", 300)
    online = OnlineInference(kb, demo.objects, accounting="paper")
    assert online.max_actions is None
    for action in demo.actions:  # past the 256 actions the machine used to be built for
        trees = online.observe(action)
    assert trees == explain(demo, kb, accounting="paper").trees
    assert len(trees) == 100 and online.run.metrics["timesteps"] == sum(
        online.totals[k] for k in ("timesteps",)
    )
    # The lean program's timeline is part of it: a machine built for n actions says so.
    lean = OnlineInference(kb, demo.objects, accounting="lean", max_actions=3)
    for action in demo.actions[:3]:
        lean.observe(action)
    with pytest.raises(InputError, match="built for 3 actions"):
        lean.observe(demo.actions[3])


@BOTH
@pytest.mark.parametrize("name", ["remove_red_drive_1", "swap_red_with_green_2", "um"])
def test_online_explanation_after_each_action_equals_the_offline_one_of_the_prefix(
    name, kb, accounting
):
    from dataclasses import replace

    from neuroceril.inference.infer import OnlineInference

    demo = load_demo(demo_path(name))
    online = OnlineInference(kb, demo.objects, accounting=accounting)
    checked = {1, len(demo.actions) // 2, len(demo.actions)}
    for n, action in enumerate(demo.actions, 1):
        trees = online.observe(action)
        if n in checked:
            prefix = replace(demo, actions=demo.actions[:n])
            assert trees == explain(prefix, kb, accounting=accounting).trees, n
    assert online.trees == explain(demo, kb, accounting=accounting).trees


@BOTH
def test_online_inference_rejects_a_bad_action_and_goes_on(kb, accounting):
    from neuroceril.formats.demo import Action, Change
    from neuroceril.formats.errors import InputError
    from neuroceril.inference.infer import OnlineInference

    demo = load_demo(demo_path("remove_red_drive_1"))
    online = OnlineInference(kb, demo.objects, accounting=accounting)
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
    from neuroceril.formats.errors import FormatError

    text = """(demo bad (title "t") (objects (g (gripping none)) (b (identity Block)))
  (actions
    (step (move_arm_and_grasp g b))
    (step (release g b))))"""
    with pytest.raises(FormatError) as err:
        explain(parse_demo(text, "bad.demo"), kb)
    assert str(err.value).startswith("bad.demo:4:") and "actions[1].args" in str(err.value)


@BOTH
def test_an_action_type_no_schema_mentions_explains_itself(kb, accounting):
    text = """(demo odd (title "t") (objects (g (gripping none)) (b (identity Block)))
  (actions (step (wave g)) (step (move_arm_and_grasp g b))))"""
    inf = explain(parse_demo(text), kb, accounting=accounting)
    assert [t.label() for t in inf.trees] == ["wave(g)", "move_arm_and_grasp(g, b)"]


HISTORY_KB = """(schema (grab_from_empty obj)
  (effect (move_arm_and_grasp g obj))
  (effect (release g)
    (eq (prop g 'gripping) 'none)))"""


@BOTH
@pytest.mark.parametrize(
    "start, touched, explained",
    [
        ("none", "none", True),  # none from the start on
        ("c", "c", False),  # never none
        ("c", "none", True),  # none from the first step on: skip the grasp's record only
    ],
)
def test_a_later_effect_reads_the_world_as_it_was_when_its_hypothesis_started(
    start, touched, explained, accounting
):
    # The release's constraint is tested after the grasp changed `gripping`: it must see
    # the value at the hypothesis' start (after the touch), found by skipping the newer
    # record and no more. Taking the newest record, or the initial value, fails a case.
    text = f"""(demo d (title "t") (objects (g (gripping {start})) (b (identity Block)) (c))
  (actions (step (touch g) (change g gripping {touched}))
           (step (move_arm_and_grasp g b) (change g gripping b))
           (step (release g) (change g gripping none))))"""
    inf = explain(parse_demo(text), parse_kb(HISTORY_KB), accounting=accounting)
    labels = [t.label() for t in inf.trees]
    assert labels == (
        ["touch(g)", "grab_from_empty(b)"]
        if explained
        else ["touch(g)", "move_arm_and_grasp(g, b)", "release(g)"]
    )


@BOTH
@pytest.mark.parametrize(
    "objects, constraint",
    [
        # A property no object has, outside any try: the constraint does not hold (it
        # used to stop the run with error:unknown-attribute).
        ("(g (gripping none)) (b (identity Block))", "(eq (prop obj 'color) 'red)"),
        # An object named like one of the program's functions, without the property
        # asked: unknown, not the function (a hash has no parent namespace).
        ("(g (gripping none)) (prop (gripping none)) (b (identity Block))",
         "(not (try (prop obj 'identity)))"),
        # A property named like a primitive (`type`) that this object lacks.
        ("(g (gripping none)) (b (type Block)) (list (identity Block))",
         "(not (try (prop obj 'type)))"),
    ],
)  # fmt: skip
def test_a_missing_property_is_unknown_as_in_the_baseline(objects, constraint, accounting):
    kb = parse_kb(
        f"(schema (grab obj) (effect (move_arm_and_grasp g obj) {constraint}) (effect (release g)))"
    )
    for obj in ("b", "prop", "list"):
        if f"({obj} " not in objects:
            continue
        demo = parse_demo(f"""(demo d (title "t") (objects {objects})
      (actions (step (move_arm_and_grasp g {obj}) (change g gripping {obj}))
               (step (release g) (change g gripping none))))""")
        inf = explain(demo, kb, accounting=accounting)
        assert inf.ok, inf.error
        assert inf.trees == baseline.explain(demo, kb).trees(), (obj, constraint)


def _lean_printed(text: str, base: int) -> list:
    """What the lean machine prints, from a sketch where #i stands for index i: the
    machine prints it as its two digits in `base`, (high low <index>)."""
    from neuroceril.formats.reader import read_all

    return read_all(
        re.sub(r"#(\d+)", lambda m: f"({int(m[1]) // base} {int(m[1]) % base} <index>)", text)
    )


def test_the_explainer_rebuilds_trees_from_what_the_machine_printed():
    from neuroceril.formats.demo import Action
    from neuroceril.inference.infer import Log

    actions = [Action("a", ("x",)), Action("b", ()), Action("c", ("y", 2.0))]
    log = Log(actions, base=2)  # 3 is (1 1 <index>): both digits are read
    # Intentions are printed when inferred (kids newest first), then the cover.
    log.read(
        _lean_printed("<in> <i> #2 #0 (p x) #2 #1 <out> <in> <i> #3 #0 (q) #3 <i> #2 #0 <out>", 2)
    )
    assert log.trees() == []
    log.read(_lean_printed("<explanation> <i> #3 #0 <end>", 2))
    (q,) = log.trees()
    assert q.label() == "q()"
    assert [k.label() for k in q.children] == ["p(x)", "c(y, 2.0)"]
    assert [k.label() for k in q.children[0].children] == ["a(x)", "b()"]


def test_an_update_replaces_only_the_end_of_the_cover():
    from neuroceril.formats.demo import Action
    from neuroceril.formats.reader import read_all
    from neuroceril.inference.infer import Log, PaperLog

    actions = [Action(t, ()) for t in "abcd"]
    log = Log(actions, base=3)
    log.read(_lean_printed("<update> #2 #1 <end>", 3))  # newest first
    assert [t.label() for t in log.trees()] == ["a()", "b()"]
    log.read(_lean_printed("<in> <i> #3 #0 (p) #3 #2 <out> <update> <i> #3 #0 <drop> <end>", 3))
    assert [t.label() for t in log.trees()] == ["a()", "p()"]
    with pytest.raises(ValueError, match=r"printed 4 where an index \(high low <index>\)"):
        log.read(read_all("<update> 4 <end>"))
    log.read(_lean_printed("<update> #4 <end>", 3))
    assert [t.label() for t in log.trees()] == ["a()", "p()", "d()"]
    paper = PaperLog()
    paper.read(read_all("<update> (b) (a) <end> <update> ((p) (c) (b)) <drop> <end>"))
    assert [t.label() for t in paper.trees()] == ["a()", "p()"]
    assert [k.label() for k in paper.trees()[1].children] == ["b()", "c()"]


def test_more_intentions_at_one_timepoint_than_the_lean_program_counts_is_a_clear_error():
    from neuroceril.inference.infer import MAX_INTENTIONS_PER_STEP

    n = MAX_INTENTIONS_PER_STEP + 2
    kb = parse_kb("\n".join(f"(schema (s{i} x) (effect (wave x)))" for i in range(n)))
    demo = parse_demo('(demo d (title "t") (objects (g (p v))) (actions (step (wave g))))')
    inf = explain(demo, kb, accounting="lean")
    assert not inf.ok and inf.trees == []
    assert inf.error == "too-many-intentions-at-one-timepoint"
    fewer = parse_kb("\n".join(f"(schema (s{i} x) (effect (wave x)))" for i in range(n - 3)))
    assert explain(demo, fewer, accounting="lean").ok
    # The paper program names no intention: it has no such limit. (All 35 covers tie;
    # it keeps the last inferred, the baseline lists them in the chart's order.)
    paper = explain(demo, kb, accounting="paper")
    covers = baseline.explain(demo, kb)
    assert paper.ok and covers.min_covers == n + 1  # the wave alone is one too
    assert paper.trees in [covers.trees(i) for i in range(n + 1)]


# -- knowledge bases that cycle or nest deeply ---------------------------------------------
CYCLE_DEMO = """(demo d (title "t") (objects (g (gripping none)) (b (identity Block)))
  (actions (step (wave g)) (step (move_arm_and_grasp g b) (change g gripping b))
           (step (release g) (change g gripping none)) (step (wave g))))"""
CYCLIC_KBS = {
    "A from B, B from A": "(schema (A x) (effect (wave x))) (schema (B x) (effect (A x))) "
    "(schema (A x) (effect (B x)))",
    "three": "(schema (A x) (effect (B x))) (schema (B x) (effect (C x))) "
    "(schema (C x) (effect (A x))) (schema (C x) (effect (wave x)))",
    "itself": "(schema (A x) (effect (A x))) (schema (A x) (effect (wave x)))",
    "through two effects": "(schema (G o) (effect (move_arm_and_grasp g o)) (effect (release g))) "
    "(schema (H o) (effect (G o))) (schema (G o) (effect (H o))) "
    "(schema (P x y) (effect (G x)) (effect (W y))) (schema (W y) (effect (wave y)))",
    "arguments swapped": "(schema (A x y) (effect (move_arm_and_grasp x y))) "
    "(schema (A x y) (effect (A y x)))",
}


@BOTH
@pytest.mark.parametrize("name", sorted(CYCLIC_KBS))
def test_a_kb_whose_schemas_explain_each_other_gets_the_baselines_answer(name, accounting):
    from neuroceril.formats.kb import schema_cycles

    kb = parse_kb(CYCLIC_KBS[name])
    assert schema_cycles(kb)  # it is a cycle
    demo = parse_demo(CYCLE_DEMO)
    inf = explain(demo, kb, accounting=accounting)
    assert inf.ok, inf.error
    assert inf.trees == baseline.explain(demo, kb).trees()


@BOTH
def test_a_constraint_nested_as_deep_as_allowed_runs_and_a_deeper_one_is_named(accounting):
    from neuroceril.formats.errors import FormatError
    from neuroceril.formats.kb import KB, MAX_CONSTRAINT_DEPTH, Effect, Schema, constraint_depth
    from neuroceril.formats.reader import read_all

    demo = parse_demo(
        """(demo d (title "t") (objects (g (gripping none)) (b (identity Block)))
      (actions (step (move_arm_and_grasp g b) (change g gripping b))
               (step (release g) (change g gripping none))))"""
    )

    def nested(k: int) -> str:  # k nots around a test that holds; depth k + 3
        return "(not " * k + "(eq (prop obj 'identity) 'Block)" + ")" * k

    k = MAX_CONSTRAINT_DEPTH - 3 - (MAX_CONSTRAINT_DEPTH - 3) % 2
    kb = parse_kb(
        f"(schema (grab obj) (effect (move_arm_and_grasp g obj) {nested(k)}) (effect (release g)))"
    )
    assert constraint_depth(kb.schemas[0].effects[0].constraint) == k + 3
    inf = explain(demo, kb, accounting=accounting)
    assert (
        [t.label() for t in inf.trees]
        == ["grab(b)"]
        == [t.label() for t in baseline.explain(demo, kb).trees()]
    )
    # A KB made in Python, past the limit (a file is refused when it is loaded):
    deep = KB(
        [
            Schema(
                "grab",
                ("obj",),
                (
                    # deeper than the reader takes from a file, too: read past its limit
                    Effect(
                        "move_arm_and_grasp",
                        ("g", "obj"),
                        read_all(nested(k + 2), max_depth=None)[0],
                    ),
                    Effect("release", ("g",)),
                ),
            )
        ]
    )
    with pytest.raises(FormatError, match=r"constraint nested \d+ deep; at most"):
        explain(demo, deep, accounting=accounting)


# -- the network's own counts ------------------------------------------------------------
def _same_run(a, b) -> None:
    """Two runs of the same program that must agree on everything they count."""
    assert a.metrics == b.metrics
    assert a.gates == b.gates  # every gate's count, from each network's own controller
    assert a.lifespans == b.lifespans
    assert a.timesteps == b.timesteps and a.output == b.output


@BOTH
def test_the_inference_program_runs_clean_on_the_neural_machine(accounting):
    # The whole inference program, on real vectors checked step by step against the
    # emulator, for the smallest demonstration that evokes, predicts, reads the world's
    # history and completes an intention (~20k timesteps).
    kb = parse_kb(HISTORY_KB)
    demo = parse_demo("""(demo d (title "t") (objects (g (gripping none)) (b (identity Block)))
  (actions (step (move_arm_and_grasp g b) (change g gripping b))
           (step (release g) (change g gripping none))))""")
    reference = explain(demo, kb, accounting=accounting)
    checked = explain(demo, kb, "check", accounting=accounting)  # sized by infer.sizes_for
    assert checked.run.mismatch is None and checked.ok
    assert checked.trees == reference.trees
    assert [t.label() for t in checked.trees] == ["grab_from_empty(b)"]
    # The neural network's own events and gate counts give the emulator's.
    _same_run(checked.run, reference.run)
    # Alone, with its self-check on, the network gives the same explanation and counts.
    alone = explain(demo, kb, "neural", accounting=accounting)
    assert alone.ok and alone.trees == reference.trees
    _same_run(alone.run, reference.run)


@BOTH
def test_the_ci_demo_on_the_network_counts_what_the_emulator_counts(kb, accounting):
    # remove_red_drive_1 on the check backend (both networks stepped together) and on
    # the neural one alone: the network's own learning events (attractors, transitions,
    # bindings, namespaces), gate counts and lifespans equal the emulator's, and the
    # pinned counts (tests/data/table1_counts.csv) hold on the network too.
    import csv

    demo = load_demo(demo_path("remove_red_drive_1"))
    reference = explain(demo, kb, accounting=accounting)
    for backend in ("check", "neural"):
        run = explain(demo, kb, backend, accounting=accounting)
        assert run.ok and run.run.mismatch is None, backend
        assert run.trees == reference.trees
        _same_run(run.run, reference.run)
    with open(Path(__file__).parent / "data" / "table1_counts.csv", newline="") as f:
        pin = next(
            r for r in csv.DictReader(f) if (r["demo"], r["accounting"]) == (demo.name, accounting)
        )
    m = run.run.metrics
    assert (
        m["attractors"],
        m["transitions"],
        m["bindings"],
        m["namespaces"],
        m["timesteps"],
    ) == tuple(
        int(pin[k]) for k in ("attractors", "transitions", "bindings", "namespaces", "timesteps")
    )


@BOTH
def test_the_sizing_rule_covers_what_every_run_learns(kb, accounting):
    # The rule sizes the neural machine with no rehearsal. Counted from the first
    # timestep (the program's own setup included), no run may learn more attractors or
    # namespaces than the rule expects, before its headroom: the battery's, and long
    # synthetic ones (the rule is per action: what holds at 300 holds at 1,000).
    from neuroceril.formats.data import list_demos
    from neuroceril.formats.reader import read_all
    from neuroceril.inference.infer import (
        demo_facts,
        demo_inputs,
        expected_learning,
        program_source,
        sizes_for,
    )
    from neuroceril.vm.machine import Machine, _metrics

    demos = [load_demo(demo_path(n)) for n in list_demos()]
    demos += [
        scaling.make("discards", 300),
        scaling.make("towers", 100),
        scaling.make("drawers", 100),
    ]
    for demo in demos:
        program = read_all(program_source(kb, len(demo.actions), accounting))
        machine = Machine(program, "emulated")
        machine.feed(demo_inputs(demo))
        learned, _ = _metrics(machine.built, 0)
        need = expected_learning(program, len(demo.actions), demo_facts(demo), accounting)
        for k in ("attractors", "namespaces"):
            assert learned[k] <= need[k], (demo.name, k, learned[k], need[k])
            assert need[k] <= 2 * learned[k], (demo.name, k, "the rule is far too generous")
        sizes = sizes_for(program, len(demo.actions), demo_facts(demo), accounting=accounting)
        assert sizes.codes == "orthogonal" and sizes.mem >= 2 * need["attractors"]


def test_explain_subcommand_takes_the_accounting(capsys):
    import json

    from neuroceril.cli import main

    got = {}
    for accounting in ACCOUNTINGS:
        args = ["explain", "remove_red_drive_1", "--accounting", accounting, "--format", "json"]
        assert main(args) == 0
        got[accounting] = json.loads(capsys.readouterr().out)
    paper, lean = got["paper"], got["lean"]
    assert paper["tree"] == lean["tree"]
    assert paper["stats"]["attractors"] == lean["stats"]["attractors"] + 8  # t0 .. t7
    with pytest.raises(SystemExit):
        main(["explain", "remove_red_drive_1", "--accounting", "both"])


def test_a_paper_run_without_its_trees_is_an_error_not_an_empty_explanation():
    """The paper machine's TRACE prints the cover's heads only; parse_explanation given
    that output alone must say so instead of returning no trees."""
    from neuroceril.formats.reader import read_all
    from neuroceril.inference.infer import TREES, demo_inputs, program_source
    from neuroceril.inference.infer import parse_explanation as parse_output
    from neuroceril.vm.machine import Machine

    kb = load_kb(kb_path("il"))
    demo = load_demo(demo_path("remove_red_drive_1"))
    m = Machine(read_all(program_source(kb, len(demo.actions), "paper")), "emulated")
    m.feed([])
    run = m.feed(demo_inputs(demo))
    with pytest.raises(ValueError, match="fed TREES"):
        parse_output(read_all(run.output), demo.actions, "paper")
    shown = m.feed([TREES])
    trees = parse_output(read_all(run.output + "\n" + shown.output), demo.actions, "paper")
    assert trees == explain(demo, kb, accounting="paper").trees


def test_the_sizing_rule_leaves_names_for_the_symbols_a_demonstration_brings(kb):
    # The world's new symbols (objects, values) can be bound too (keys of the program's
    # tables): with 40 cartridges, 45 of them, and the lean lexicon's 229 symbols, more
    # than 256. The rule once left names for the lexicon alone (256 blocks), and the
    # neural run stopped on a full 'bctx' at its 288th timestep.
    from neuroceril.formats.reader import read_all
    from neuroceril.inference.infer import _sizes, demo_facts, demo_inputs, program_source
    from neuroceril.vm.build import lexicon_of, name_blocks
    from neuroceril.vm.machine import load

    demo = scaling.discards(60, pool=40)
    program = read_all(program_source(kb, len(demo.actions), "lean"), "<t>")
    sizes = _sizes(
        program, len(demo.actions), demo_facts(demo), "lean", "fixed", 6, demo_inputs(demo)
    )
    image, _ = load(program)
    lexicon = len(lexicon_of(image))
    assert sizes.input_names == 45 and lexicon + 1 + sizes.input_names > 256
    assert name_blocks(image, sizes.input_names) == 512
    inf = explain(demo, kb, "neural", accounting="lean")
    assert inf.ok and inf.trees == baseline.explain(demo, kb, max_covers=1).trees()


@pytest.mark.parametrize("steps", [0, 7, 32, 33, 1_088, 1_089, 4_096, 100_000])
def test_the_lean_indices_two_digits_reach_every_step_and_serial(steps):
    from neuroceril.inference.infer import MAX_INTENTIONS_PER_STEP, counter_base, counter_source

    b = counter_base(steps)
    n = max(steps, MAX_INTENTIONS_PER_STEP)
    assert b > MAX_INTENTIONS_PER_STEP and b * b > n
    assert b == 33 if steps <= 1_088 else b > 33  # the lexicon stays put to 1,088 steps
    src = counter_source(steps, digits=True)
    assert src.count("<index>") == n + 1 and f"({n // b} {n % b} <index>)" in src


def test_numbers_of_the_input_count_as_names_for_the_network():
    # A number is an atom, and a name a binding can be made under: the lean program with
    # a long dock demonstration (switch values 1.0 and 2.0) needs its blocks counted, or
    # the namespace registers run out of name blocks at 256 (bctx full) on the network.
    from neuroceril.formats.reader import read_all
    from neuroceril.inference import infer

    kb = load_kb(kb_path("il"))
    demo = scaling.make("drawers", 14)
    program = read_all(infer.program_source(kb, 14, "lean"), "<t>", max_depth=None)
    sizes = infer._sizes(
        program, 14, infer.demo_facts(demo), "lean", "fixed", 6, infer.demo_inputs(demo)
    )
    assert {"1.0", "2.0"} <= infer._symbols(infer.demo_inputs(demo))
    run = explain(demo, kb, backend="neural", accounting="lean", sizes=sizes)
    assert len(run.trees) == len(explain(demo, kb, accounting="lean").trees)
