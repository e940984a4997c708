"""One meaning for the values of demos and KBs (issue 39): number kinds, ``nil``, names
the inference program reserves. The machine (emulated and check backends) and the
exhaustive baseline must give the same explanation, never two confident answers."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest
from neuroceril.formats.demo import parse_demo
from neuroceril.formats.errors import FormatError
from neuroceril.formats.kb import parse_kb
from neuroceril.formats.reader import sym
from neuroceril.inference import baseline

REPO = Path(__file__).resolve().parents[1]

PRESS_KB = """
(schema (press_and_let_go g s)
  (effect (press_dock_toggle g s v) (eq v '{const}))
  (effect (release g)))
"""

PRESS_DEMO = """
(demo press
  (title "a toggle pressed at {value}, then let go")
  (objects (g (gripping none)) (s (identity Switch)))
  (actions
    (step (press_dock_toggle g s {value}))
    (step (release g))))
"""


def _labels(trees) -> list[str]:
    return [t.label() for t in trees]


def _agree(demo, kb, backends=("emulated", "check")) -> list[str]:
    """Explain on the baseline and the given backends; assert they give one answer and
    return its top-level labels."""
    from neuroceril.inference.infer import explain

    base = baseline.explain(demo, kb)
    assert base.min_covers == 1, "the test demos have one minimum cover"
    want = _labels(base.trees())
    for backend in backends:
        inf = explain(demo, kb, backend=backend)
        assert inf.ok, (backend, inf.error, inf.run.mismatch)
        assert _labels(inf.trees) == want, backend
        assert inf.trees == base.trees(), backend
        assert baseline.verify(demo, kb, inf.trees, result=base) == []
    return want


def test_values_compare_by_kind_and_value():
    from neuroceril.formats.demo import same_value, value_key

    assert same_value(2.0, 2.0) and same_value(2, 2) and same_value("nil", "NIL")
    assert not same_value(2, 2.0) and not same_value(2.0, 2) and not same_value(1, "1")
    assert same_value(-0.0, 0.0) and value_key(-0.0) == value_key(0.0)
    assert value_key(True) != value_key(1)


@pytest.mark.parametrize(
    ("value", "const", "joined"),
    [
        ("2.0", "2", False),  # a decimal never equals an integer...
        ("2", "2.0", False),  # ...either way round
        ("2.0", "2.00", True),  # one decimal, however written
        ("2", "2", True),
        ("2e0", "2.0", True),
    ],
)
def test_number_kinds_mean_the_same_on_the_machine_and_the_baseline(value, const, joined):
    pytest.importorskip("neuroceril_cpp")
    demo = parse_demo(PRESS_DEMO.format(value=value), "press.demo")
    kb = parse_kb(PRESS_KB.format(const=const), "press.kb")
    labels = _agree(demo, kb)
    shown = "2" if value == "2" else "2.0"
    if joined:
        assert labels == ["press_and_let_go(g, s)"]
    else:
        assert labels == [f"press_dock_toggle(g, s, {shown})", "release(g)"]


DRAWER_DEMO = """
(demo drawer
  (title "the drawer moved with offset {offset}")
  (objects (g (gripping none)) (d (identity DockDrawer)) (shelf (identity Place)))
  (actions
    (step (move_arm_and_grasp g d))
    (step (move_grasped_object g shelf {offset}))
    (step (release g))))
"""


@pytest.mark.parametrize(
    ("offset", "intention"), [("nil", "close"), ("NIL", "close"), ("true", "open")]
)
def test_nil_is_NIL_as_a_demo_value(offset, intention, repo):
    pytest.importorskip("neuroceril_cpp")
    from neuroceril.formats.kb import load_kb

    demo = parse_demo(DRAWER_DEMO.format(offset=offset), "drawer.demo")
    assert demo.actions[1].args[2] == ("NIL" if offset != "true" else "true")
    labels = _agree(demo, load_kb(repo / "kb" / "il.kb"))
    assert labels == [f"{intention}_dock_drawer(d)"]


NIL_KB = """
(schema (plain obj)
  (effect (move_arm_and_grasp gripper obj) (eq {nil} (try (prop obj 'color))))
  (effect (release gripper)))
"""


@pytest.mark.parametrize("nil", ["nil", "'nil", "NIL", "(quote nil)"])
def test_nil_is_NIL_as_a_kb_constant(nil):
    pytest.importorskip("neuroceril_cpp")
    demo = parse_demo(
        """(demo grasp (title "t")
             (objects (g (gripping none)) (a (color red)) (b (size 2)))
             (actions (step (move_arm_and_grasp g a)) (step (release g))
                      (step (move_arm_and_grasp g b)) (step (release g))))""",
        "grasp.demo",
    )
    kb = parse_kb(NIL_KB.format(nil=nil), "nil.kb")
    # a has a colour, so only b (whose colour is missing: try gives NIL) is plain
    assert _agree(demo, kb) == ["move_arm_and_grasp(g, a)", "release(g)", "plain(b)"]


@pytest.mark.parametrize("name", ["<next>", "<len>", "<best>", "<end>", "<in>"])
def test_a_demo_refuses_the_names_the_inference_program_reserves(name, tmp_path):
    text = f"""(demo r (title "t") (objects (g (gripping none)))
  (actions
    (step ({name} g))))"""
    with pytest.raises(FormatError) as err:
        parse_demo(text, "r.demo")
    assert (err.value.line, err.value.column, err.value.field) == (3, 12, "actions[0].action")
    assert "reserves" in err.value.message
    # the KB reader refuses the same names, with the same words
    with pytest.raises(FormatError) as kerr:
        parse_kb(f"(schema (c g) (effect ({name} g)))", "r.kb")
    assert kerr.value.message == err.value.message
    path = tmp_path / "r.demo"
    path.write_text(text)
    cmd = [sys.executable, "-m", "neuroceril", "explain", str(path), "--backend", "emulated"]
    env = {"PYTHONPATH": str(REPO / "python"), "PATH": "/usr/bin:/bin"}
    done = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=120)
    assert done.returncode == 2
    assert done.stderr.startswith(f"{path}:3:12: actions[0].action: '{name}'")


@pytest.mark.parametrize(
    ("objects", "field"),
    [
        ("(g (color <absent>))", "objects.g.color"),
        ("(<end> (color red))", "objects[0]"),
        ("(g (<in> red))", "objects.g[0]"),
    ],
)
def test_a_demo_refuses_reserved_names_as_objects_and_values(objects, field):
    with pytest.raises(FormatError) as err:
        parse_demo(f'(demo r (title "t") (objects {objects}) (actions))', "r.demo")
    assert err.value.field == field and "reserves" in err.value.message


@pytest.mark.parametrize("literal", ["true", "NIL", "nil", "none", "false"])
def test_a_literal_cannot_name_an_object(literal):
    with pytest.raises(FormatError) as err:
        parse_demo(f'(demo r (title "t") (objects ({literal} (color red))) (actions))', "r.demo")
    assert err.value.field == "objects[0]" and "literal" in err.value.message


@pytest.mark.parametrize("number", ["1e999", "-1e400"])
def test_a_number_out_of_range_is_refused_where_it_is_written(number):
    # the reader refuses it (it has no float), so no reader of the formats sees it
    with pytest.raises(FormatError) as err:
        parse_demo(f'(demo r (title "t") (objects (g (w {number}))) (actions))', "r.demo")
    assert (err.value.line, err.value.column, err.value.field) == (1, 36, "syntax")
    assert number in err.value.message
    with pytest.raises(FormatError) as kerr:
        parse_kb(f"(schema (c g) (effect (a g) (eq g '{number})))", "r.kb")
    assert (kerr.value.line, kerr.value.column, kerr.value.field) == (1, 36, "syntax")


def test_a_quoted_string_is_not_a_constant():
    with pytest.raises(FormatError) as err:
        parse_kb("""(schema (c g) (effect (a g) (eq g '"x")))""", "r.kb")
    assert err.value.field == "schemas[0].effects[0].constraint"


# ------------------------------------------------------------------ the LISP printer


@pytest.mark.parametrize("text", ['say "hi"', "a\\b", '\\"', '"', "\\", "", "(x) ; #"])
def test_the_printer_escapes_what_the_reader_unescapes(text):
    pytest.importorskip("neuroceril_cpp")
    from neuroceril.formats.reader import read_all, to_source
    from neuroceril.vm.machine import run_source

    run = run_source(f"(print {to_source(text)}) (print '({to_source(text)} x))")
    assert run.error is None
    assert read_all(run.output) == [text, [text, sym("x")]]


# ------------------------------------------------------------------ the sizing rule


def _many_properties(n: int) -> str:
    props = " ".join(f"(p{i} v{i})" for i in range(n))
    return f"""(demo props (title "an object of {n} properties moved")
  (objects (g (gripping none)) (b {props}) (table (identity Block)))
  (actions
    (step (move_arm_and_grasp g b) (change g gripping b))
    (step (move_grasped_object g table true))
    (step (release g) (change g gripping none))))"""


@pytest.mark.parametrize("backend", ["neural", "check"])
@pytest.mark.parametrize("n", [20, 50])
def test_an_object_of_many_properties_fits_the_sized_lexicon(n, backend, repo):
    # 2n new symbols: the lexicon the rule sizes has room for them and stays at most half
    # full (it lost an attractor at 224 symbols of 256 units)
    pytest.importorskip("neuroceril_cpp")
    from neuroceril.formats.kb import load_kb
    from neuroceril.formats.reader import read_all
    from neuroceril.inference.infer import (
        demo_facts,
        demo_inputs,
        explain,
        program_source,
        sizes_for,
    )
    from neuroceril.vm.machine import Machine

    demo = parse_demo(_many_properties(n), "props.demo")
    kb = load_kb(repo / "kb" / "il.kb")
    inf = explain(demo, kb, backend=backend)
    assert inf.ok, inf.error
    assert _labels(inf.trees) == ["move_object(b, table, true)"]
    program = read_all(program_source(kb, 3))
    sizes = sizes_for(program, 3, demo_facts(demo), inputs=demo_inputs(demo))
    assert sizes.input_names >= 2 * n
    lex = Machine(program, "emulated", sizes=sizes).built.net.region("lex")
    assert lex.size >= 2 * (len(lex.symbols) + sizes.input_names)


def test_an_online_machine_is_sized_for_its_worlds_symbols(repo):
    pytest.importorskip("neuroceril_cpp")
    from neuroceril.formats.kb import load_kb
    from neuroceril.inference.infer import OnlineInference

    demo = parse_demo(_many_properties(50), "props.demo")
    online = OnlineInference(load_kb(repo / "kb" / "il.kb"), demo.objects, "neural")
    for a in demo.actions:
        trees = online.observe(a)
    assert _labels(trees) == ["move_object(b, table, true)"]


# ------------------------------------------------- the machine's limits, named where hit


def test_an_action_longer_than_the_machine_reads_is_refused_where_written(repo):
    from neuroceril.formats.kb import load_kb
    from neuroceril.inference.infer import MAX_ACTION_ARGS, explain

    args = " ".join(["true"] * 600)
    text = f"""(demo long (title "t") (objects (g (gripping none)))
  (actions
    (step (release g))
    (step (wave {args}))))"""
    with pytest.raises(FormatError) as err:
        explain(parse_demo(text, "long.demo"), load_kb(repo / "kb" / "il.kb"))
    assert (err.value.line, err.value.column, err.value.field) == (4, 5, "actions[1].args")
    assert f"at most {MAX_ACTION_ARGS}" in err.value.message


def test_an_action_the_machine_can_read_is_read(repo):
    pytest.importorskip("neuroceril_cpp")
    from neuroceril.formats.kb import load_kb
    from neuroceril.inference.infer import MAX_ACTION_ARGS, explain

    args = " ".join(["true"] * MAX_ACTION_ARGS)
    text = f'(demo long (title "t") (objects (g (gripping none))) (actions (step (wave {args}))))'
    inf = explain(parse_demo(text, "long.demo"), load_kb(repo / "kb" / "il.kb"))
    assert inf.ok and len(inf.trees[0].args) == MAX_ACTION_ARGS


def test_a_stack_overflow_names_the_action_and_the_kb_chain():
    pytest.importorskip("neuroceril_cpp")
    from neuroceril.inference.infer import explain
    from neuroceril.vm.build import Sizes
    from neuroceril.vm.machine import MachineError

    # 70 one-effect schemas over one action, on a stack of 200 frames (the paper program
    # holds a chain of 125 in its usual 510; a longer chain costs a slow test)
    kb = parse_kb("\n".join(f"(schema (c{i + 1} x) (effect (c{i} x)))" for i in range(70)), "c.kb")
    demo = parse_demo(
        """(demo chain (title "t") (objects (g (gripping none)))
  (actions
    (step (c0 g))))""",
        "chain.demo",
    )
    with pytest.raises(MachineError) as err:
        explain(demo, kb, sizes=Sizes(stack_depth=200))
    text = str(err.value)
    assert text.startswith("chain.demo:3:5: actions[0] c0(g) (it completes a chain of 70")
    assert "schemas[69] c70 at c.kb:70:1" in text and "stack overflow" in text


def test_the_step_budget_names_the_action_it_ran_out_at(repo):
    pytest.importorskip("neuroceril_cpp")
    from neuroceril.formats.kb import load_kb
    from neuroceril.inference.infer import explain

    demo = parse_demo((repo / "demos" / "il.demo").read_text(), "il.demo")
    kb = load_kb(repo / "kb" / "il.kb")
    full = explain(demo, kb)
    assert full.ok and full.stop_message == ""
    inf = explain(demo, kb, max_steps=full.run.timesteps // 2)
    assert not inf.ok and inf.run.reason == "max_steps"
    m = re.match(r"il\.demo:(\d+):(\d+): actions\[(\d+)\] ", inf.where)
    assert m, inf.where
    i = int(m.group(3))
    assert 0 < i < len(demo.actions) - 1  # about halfway
    assert (int(m.group(1)), int(m.group(2))) == (
        demo.actions[i].pos.line,
        demo.actions[i].pos.column,
    )
    assert inf.stop_message == (
        f"{inf.where}: the step budget of {full.run.timesteps // 2:,} timesteps is spent "
        "(--max-steps raises it)"
    )


def test_the_step_budget_counts_the_facts_it_spends_on(repo):
    pytest.importorskip("neuroceril_cpp")
    from neuroceril.formats.kb import load_kb
    from neuroceril.inference.infer import BUDGET_PER_FACT, demo_facts, explain, step_budget

    objects = " ".join(f"(o{i} (color red))" for i in range(2000))
    text = f"""(demo world (title "t") (objects (g (gripping none)) {objects})
      (actions (step (move_arm_and_grasp g o1) (change g gripping o1))))"""
    demo = parse_demo(text, "world.demo")
    inf = explain(demo, load_kb(repo / "kb" / "il.kb"))
    assert inf.ok
    # a fact costs about 1,000 timesteps; the budget allows five times that
    assert inf.run.timesteps < demo_facts(demo) * BUDGET_PER_FACT / 4
    big = parse_demo(text.replace("(color red)", "(color red) (size 2) (shape cube)"), "w.demo")
    assert step_budget(big) >= demo_facts(big) * BUDGET_PER_FACT > 30_000_000


def test_explain_takes_a_step_budget_and_names_where_it_ran_out(capsys, repo):
    pytest.importorskip("neuroceril_cpp")
    from neuroceril.cli import main

    path = repo / "demos" / "il.demo"
    assert main(["explain", str(path), "--backend", "emulated", "--max-steps", "100000"]) == 1
    err = capsys.readouterr().err.strip()
    m = re.fullmatch(
        rf"neuroceril explain: run stopped: {re.escape(str(path))}:(\d+):5: actions\[(\d+)\] "
        r"\w+\(.*\): the step budget of 100,000 timesteps is spent \(--max-steps raises it\)",
        err,
    )
    assert m, err
    demo = parse_demo(path.read_text(), str(path))
    assert demo.actions[int(m.group(2))].pos.line == int(m.group(1))
    with pytest.raises(SystemExit) as exit_:
        main(["explain", str(path), "--max-steps", "-1"])
    assert exit_.value.code == 2


def test_the_world_simulator_compares_values_as_the_machine_does():
    """A switch pressed from 2 to 2.0 has changed (the machine's eq tells them apart), so
    it is part of the goal, and a world whose switch is at 2 has not met a goal of 2.0;
    a slot whose switch is at the integer 2 is not released (RELEASED is the decimal)."""
    from neuroceril.robot.state import World
    from neuroceril.robot.world import goal_of, unmet_goals

    demo = parse_demo(
        """(demo press (title "a switch at 2 pressed to 2.0")
             (objects (g (gripping none)) (s (identity DockSwitch) (state 2)))
             (actions (step (press_dock_toggle g s 2.0))))""",
        "press.demo",
    )
    goal = goal_of(demo)
    assert ("s", "state") in goal and goal[("s", "state")] == 2.0
    assert isinstance(goal[("s", "state")], float)
    at_int = World({"s": {"identity": "DockSwitch", "state": 2}})
    assert unmet_goals(at_int, {("s", "state"): 2.0}) == ["s.state should be 2.0, is 2"]
    assert unmet_goals(World({"s": {"state": 2.0}}), {("s", "state"): 2.0}) == []
    slot = {"identity": "DockSlot", "switch": "s"}
    locked = World({"d": {"at": "slot"}, "slot": slot, "s": {"state": 2}})
    released = World({"d": {"at": "slot"}, "slot": slot, "s": {"state": 2.0}})
    assert locked.slot_lock("d") == ("slot", "s", 2) and released.slot_lock("d") is None
