"""Tests for the .demo format: the battery files, round trips, and validation errors."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import pytest
from neuroceril.formats.data import data_dir, demo_path, list_demos
from neuroceril.formats.demo import (
    Action,
    Change,
    Demo,
    environment_states,
    format_demo,
    load_demo,
    parse_demo,
    write_demo,
)
from neuroceril.formats.errors import FormatError
from neuroceril.formats.paper import TABLE1
from neuroceril.formats.reader import Symbol, read_all

REPO = Path(__file__).resolve().parents[1]
NAMES = [row.demo for row in TABLE1]


def _value(x: Any) -> Any:
    return x.name if isinstance(x, Symbol) else x


def _authors_demo(path: Path) -> tuple[dict[str, dict[str, Any]], list[Action]]:
    """Read the authors' NeuroLISP demo fragment (``#`` comments) independently."""
    text = path.read_text()
    env_text, demo_text = text.split("# Construct demo")

    def strip(t: str) -> str:
        return "\n".join(line for line in t.splitlines() if not line.strip().startswith("#"))

    env_forms = read_all(strip(env_text))
    objects: dict[str, dict[str, Any]] = {}
    new_env = env_forms[-1]  # (new Environment 'NIL '(... triples ...))
    triples = new_env[3][1] if isinstance(new_env[3], list) and new_env[3] else []
    for obj, prop, val in triples if isinstance(triples, list) else []:
        objects.setdefault(obj.name, {})[prop.name] = _value(val)
    actions = []
    demo_text = demo_text.split("\n", 1)[1]  # drop the rest of the marker comment line
    for entry in read_all(strip(demo_text)):
        if not isinstance(entry, list):
            continue  # the terminating NIL
        act, *changes = entry
        actions.append(
            Action(
                act[0].name,
                tuple(_value(a) for a in act[1:]),
                [Change(*(_value(x) for x in c)) for c in changes if isinstance(c, list)],
            )
        )
    return objects, actions


def test_every_table1_demo_is_bundled() -> None:
    assert list_demos() == sorted(NAMES)
    assert (data_dir("kb") / "il.kb").is_file()


def test_data_dirs_honour_override_and_report_misses(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    (tmp_path / "demos").mkdir()
    (tmp_path / "demos" / "mine.demo").write_text('(demo mine (title "m") (objects) (actions))')
    monkeypatch.setenv("NEUROCERIL_DATA", str(tmp_path))
    assert data_dir("demos") == tmp_path / "demos" and list_demos() == ["mine"]
    assert load_demo(demo_path("mine")).name == "mine"
    assert data_dir("kb") != tmp_path / "kb"  # falls through to the checkout
    with pytest.raises(ValueError, match="unknown data kind"):
        data_dir("models")


@pytest.mark.parametrize("name", NAMES)
def test_battery_demo_loads_with_paper_act_count(name: str) -> None:
    demo = load_demo(demo_path(name))
    row = {r.demo: r for r in TABLE1}[name]
    assert demo.name == name and demo.title == row.task
    assert len(demo.actions) == row.act
    assert {"left_gripper", "right_gripper"} <= demo.objects.keys()


@pytest.mark.parametrize("name", NAMES)
def test_battery_demo_has_the_authors_facts(name: str, shared: Path) -> None:
    objects, actions = _authors_demo(shared / "reference/neuroceril/demos" / f"demo_{name}.lisp")
    demo = load_demo(demo_path(name))
    assert demo.objects == objects
    assert demo.actions == actions


@pytest.mark.parametrize("name", NAMES)
def test_battery_demo_round_trips(name: str, tmp_path: Path) -> None:
    demo = load_demo(demo_path(name))
    text = format_demo(demo)
    again = parse_demo(text, "x.demo")
    assert again == demo and format_demo(again) == text
    write_demo(demo, tmp_path / "d.demo", header=["h"], step_comments={0: "first"})
    assert load_demo(tmp_path / "d.demo") == demo


def test_readme_example_is_valid(repo: Path) -> None:
    readme = (repo / "demos" / "README.md").read_text()
    example = re.search(r"```lisp\n(.*?)```", readme, re.S)
    assert example
    demo = parse_demo(example.group(1), "README")
    assert demo.name == "red_block_to_table" and len(demo.actions) == 3
    assert demo.objects["red-block"] == {"identity": "Block", "color": "red"}
    assert demo.actions[0].changes == [Change("right_gripper", "gripping", "red-block")]
    assert demo.actions[1].args == ("right_gripper", "table", "true")


def test_empty_demo_is_valid_and_round_trips() -> None:
    demo = parse_demo('(demo blank (title "Blank") (objects) (actions))')
    assert demo == Demo("blank", "Blank", {}, [])
    assert parse_demo(format_demo(demo)) == demo
    assert environment_states(demo) == [{}]


def test_fields_may_come_in_any_order_and_numbers_stay_numbers() -> None:
    demo = parse_demo("""
      (demo d (actions (step (press t s 2.0)) (step (set s 3)))
              (objects (t (k 1)) (s (v 1.5))) (title "T"))""")
    assert demo.actions[0].args == ("t", "s", 2.0)
    assert isinstance(demo.actions[1].args[1], int)
    assert demo.objects["s"]["v"] == 1.5


def test_environment_states_follow_change_records() -> None:
    demo = load_demo(demo_path("remove_red_drive_1"))
    states = environment_states(demo)
    assert len(states) == 8
    assert states[0]["right_gripper"]["gripping"] == "none"
    assert states[1]["right_gripper"]["gripping"] == "dock-body"
    assert states[2]["right_gripper"]["gripping"] == "dock-body"
    assert states[3]["right_gripper"]["gripping"] == "none"
    assert states[5]["right_gripper"]["gripping"] == "c4"
    assert demo.objects["right_gripper"]["gripping"] == "none"  # initial state untouched


GOOD = """(demo d
  (title "T")
  (objects (g (gripping none)) (box (identity Block)))
  (actions
    (step (grasp g box) (change g gripping box))
    (step (release g) (change g gripping none))))
"""


def _replace(old: str, new: str) -> str:
    assert old in GOOD
    return GOOD.replace(old, new, 1)


@pytest.mark.parametrize(
    "text, line, col, field, fragment",
    [
        (_replace("(actions", "(actions ("), 1, 1, "syntax", "unclosed '('"),
        (GOOD + ")", 7, 1, "syntax", "unexpected ')'"),
        (_replace('(title "T")', ""), 1, 1, "title", "missing field 'title'"),
        (_replace('(title "T")', '(title "T") (title "U")'), 2, 16, "title", "duplicate field"),
        (_replace('(title "T")', '(title "T") (colour red)'), 2, 16, "colour", "unknown field"),
        (_replace('(title "T")', "(title T)"), 2, 3, "title", "expected (title"),
        (
            _replace("(grasp g box)", "(grasp g bx)"),
            5,
            20,
            "actions[0].args[1]",
            "unknown object 'bx'",
        ),
        (
            _replace("(change g gripping none)", "(change gg gripping none)"),
            6,
            31,
            "actions[1].changes[0].object",
            "unknown object 'gg'",
        ),
        (
            _replace("(change g gripping box)", "(change g gripping)"),
            5,
            25,
            "actions[0].changes[0]",
            "expected (change OBJECT PROPERTY VALUE)",
        ),
        (
            _replace("(grasp g box)", '(grasp g "box")'),
            5,
            20,
            "actions[0].args[1]",
            "found a string",
        ),
        (_replace("(step (release g)", "(do (release g)"), 6, 5, "actions[1]", "expected (step"),
        (
            _replace("(box (identity Block))", "(g (identity Block))"),
            3,
            33,
            "objects[1]",
            "duplicate object 'g'",
        ),
        (
            _replace("(identity Block)", "(identity Block) (identity Drawer)"),
            3,
            55,
            "objects.box[1]",
            "duplicate property 'identity'",
        ),
        (
            _replace("(identity Block)", "(identity (a b))"),
            3,
            47,
            "objects.box.identity",
            "found a list",
        ),
        (GOOD.replace("(demo d", "(demo"), 2, 3, "name", "expected the demo name"),
        (GOOD + "(demo e)", 7, 1, "demo", "exactly one (demo ...) form, found 2"),
        ("(dmo d)", 1, 1, "demo", "expected a form (demo NAME ...)"),
    ],
)
def test_errors_name_file_line_column_and_field(
    text: str, line: int, col: int, field: str, fragment: str
) -> None:
    with pytest.raises(FormatError) as info:
        parse_demo(text, "bad.demo")
    err = info.value
    assert fragment in err.message, err
    assert (err.filename, err.line, err.column, err.field) == ("bad.demo", line, col, field), err
    assert str(err).startswith(f"bad.demo:{line}:{col}: {field}: ")


def test_literal_arguments_need_no_object() -> None:
    demo = parse_demo(_replace("(release g)", "(release g true false none NIL 2.0)"))
    assert demo.actions[1].args == ("g", "true", "false", "none", "NIL", 2.0)


def test_load_demo_reports_the_real_path(tmp_path: Path) -> None:
    p = tmp_path / "oops.demo"
    p.write_text(_replace("(grasp g box)", "(grasp g nope)"))
    with pytest.raises(FormatError, match=re.escape(f"{p}:5:20: actions[0].args[1]")):
        load_demo(p)


# ---------------------------------------------------------------------------- two hands
BEYOND = sorted((REPO / "demos" / "beyond").glob("*.demo"))


@pytest.mark.parametrize("path", BEYOND, ids=lambda p: p.stem)
def test_the_two_handed_demos_round_trip(path: Path) -> None:
    demo = load_demo(path)
    assert parse_demo(format_demo(demo), str(path)) == demo


def test_both_grippers_busy_at_once_is_representable() -> None:
    # both hands full from the start, and each changes on its own steps
    text = """(demo both (title "Both hands full")
      (objects (left_gripper (gripping c1)) (right_gripper (gripping c2))
               (c1 (identity Cartridge)) (c2 (identity Cartridge)) (shelf (identity Shelf)))
      (actions
        (step (move_grasped_object left_gripper shelf true))
        (step (move_grasped_object right_gripper shelf true))
        (step (release right_gripper) (change right_gripper gripping none))
        (step (release left_gripper) (change left_gripper gripping none))))"""
    demo = parse_demo(text, "both.demo")
    held = [
        (s["left_gripper"]["gripping"], s["right_gripper"]["gripping"])
        for s in environment_states(demo)
    ]
    assert held == [("c1", "c2")] * 3 + [("c1", "none"), ("none", "none")]
    assert parse_demo(format_demo(demo)) == demo
    from neuroceril.robot.world import simulate, world_from_demo

    end = simulate(world_from_demo(demo), demo.actions)
    assert end.get("c1", "at") == "shelf" and end.get("c2", "at") == "shelf"
