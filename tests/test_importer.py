"""Tests for the CERIL/SMILE transcript importer."""

from __future__ import annotations

import copy
import json
import math
from collections import Counter
from pathlib import Path
from typing import Any

import pytest
from neuroceril.formats.data import demo_path
from neuroceril.formats.demo import Change, load_demo
from neuroceril.formats.paper import TABLE1
from neuroceril.robot.importer import (
    OFFSET_THRESHOLD,
    TranscriptError,
    load_transcript,
    parse_transcript,
)

NAMES = [row.demo for row in TABLE1]
# The authors' files give these demos' final release no change record (the transcript
# has no state after the last step); the other eight spell out "gripping none".
NO_FINAL_CHANGE = {"il", "remove_red_drive_2", "swap_red_with_green_1"}
# The transcripts record interleaved two-handed work in these demos.
INTERLEAVED = {"swap_red_with_green_1", "swap_red_with_green_2"}


def _corpus(shared: Path, name: str) -> Path:
    return shared / "corpus/ceril_baxter" / f"demo_{name}.json"


@pytest.mark.parametrize("name", NAMES)
def test_reproduces_types_args_and_objects(name: str, shared: Path) -> None:
    ours = load_demo(demo_path(name))
    imported = load_transcript(_corpus(shared, name))
    assert imported.name == name and imported.title == ours.title
    assert imported.objects == ours.objects
    assert [(a.type, a.args) for a in imported.actions] == [(a.type, a.args) for a in ours.actions]


@pytest.mark.parametrize("name", NAMES)
def test_reproduces_change_records(name: str, shared: Path) -> None:
    ours = load_demo(demo_path(name))
    closed = load_transcript(_corpus(shared, name))
    bare = load_transcript(_corpus(shared, name), close_final_release=False)
    # every change except the last action's is read off consecutive states
    assert [a.changes for a in closed.actions[:-1]] == [a.changes for a in ours.actions[:-1]]
    final = Change(ours.actions[-1].args[0], "gripping", "none")
    assert closed.actions[-1].changes == [final]
    assert bare.actions[-1].changes == []
    if name in NO_FINAL_CHANGE:
        assert bare == ours and closed != ours
    else:
        assert closed == ours and bare != ours


@pytest.mark.parametrize("name", NAMES)
def test_serialization_only_reorders_interleaved_demos(name: str, shared: Path) -> None:
    raw = load_transcript(_corpus(shared, name), serialize=False)
    ours = load_demo(demo_path(name))
    assert Counter((a.type, a.args) for a in raw.actions) == Counter(
        (a.type, a.args) for a in ours.actions
    )
    same_order = [a.type for a in raw.actions] == [a.type for a in ours.actions]
    assert same_order == (name not in INTERLEAVED)


def test_offset_threshold_separates_the_battery(shared: Path) -> None:
    norms: dict[str, list] = {"true": [], "false": []}
    for name in NAMES:
        steps = json.loads(_corpus(shared, name).read_text())["steps"]
        imported = load_transcript(_corpus(shared, name), serialize=False)
        for step, action in zip(steps, imported.actions):
            if action.type == "move_grasped_object":
                t = [row[0] for row in step["args"][3]]
                norms[str(action.args[2])].append(math.sqrt(sum(x * x for x in t)))
    assert len(norms["true"]) + len(norms["false"]) == 60
    assert max(norms["false"]) < OFFSET_THRESHOLD < min(norms["true"])


def _state(left: str = "nothing", right: str = "nothing") -> dict[str, Any]:
    return {"table": "Block", "box": "Block", "sw": "DockSwitch", "gripping": [left, right]}


SMALL: dict[str, Any] = {
    "name": "demo_small",
    "kind": "demo",
    "steps": [
        {"state": _state(), "action": "move arm and grasp", "args": [1.0, "box"]},
        {
            "state": _state(left="box"),
            "action": "move grasped object",
            "args": [1.0, "table", [[1, 0, 0], [0, 1, 0], [0, 0, 1]], [[0.1], [0.2], [0.3]]],
        },
        {"state": _state(left="box"), "action": "release", "args": [1.0]},
        {"state": _state(), "action": "press dock toggle", "args": [2.0, "sw", 1.0]},
    ],
}


def test_small_transcript_mapping() -> None:
    demo = parse_transcript(copy.deepcopy(SMALL), "small.json")
    assert demo.name == "small" and demo.title == "small"
    assert demo.objects == {
        "left_gripper": {"gripping": "none"},
        "right_gripper": {"gripping": "none"},
        "table": {"identity": "Block"},
        "box": {"identity": "Block"},
        "sw": {"identity": "DockSwitch"},
    }
    assert [(a.type, a.args) for a in demo.actions] == [
        ("move_arm_and_grasp", ("left_gripper", "box")),
        ("move_grasped_object", ("left_gripper", "table", "false")),
        ("release", ("left_gripper",)),
        ("press_dock_toggle", ("right_gripper", "sw", 1.0)),
    ]
    assert [a.changes for a in demo.actions] == [
        [Change("left_gripper", "gripping", "box")],
        [],
        [Change("left_gripper", "gripping", "none")],
        [],
    ]


def test_identity_changes_are_recorded() -> None:
    data = copy.deepcopy(SMALL)
    data["steps"][3]["state"]["box"] = "Rubble"
    demo = parse_transcript(data, "small.json")
    assert Change("box", "identity", "Rubble") in demo.actions[2].changes


def _bad(mutate: Any) -> TranscriptError:
    data = copy.deepcopy(SMALL)
    mutate(data)
    with pytest.raises(TranscriptError) as info:
        parse_transcript(data, "bad.json")
    return info.value


@pytest.mark.parametrize(
    "mutate, path, fragment",
    [
        (
            lambda d: d["steps"][3]["args"].__setitem__(1, "switch9"),
            "steps[3].args[1]",
            "unknown object 'switch9'",
        ),
        (
            lambda d: d["steps"][2]["args"].__setitem__(0, 3.0),
            "steps[2].args[0]",
            "arm must be 1 (left) or 2 (right)",
        ),
        (
            lambda d: d["steps"][0]["args"].__setitem__(0, "left"),
            "steps[0].args[0]",
            "expected a number",
        ),
        (lambda d: d["steps"][1]["args"][3].pop(), "steps[1].args[3]", "3-vector"),
        (
            lambda d: d["steps"][1]["args"][2][1].__setitem__(2, None),
            "steps[1].args[2][1][2]",
            "expected a number, found null",
        ),
        (lambda d: d["steps"][1]["args"].pop(), "steps[1].args", "takes 4 argument(s)"),
        (lambda d: d["steps"][2].pop("args"), "steps[2]", "missing field 'args'"),
        (
            lambda d: d["steps"][2].__setitem__("action", "wave"),
            "steps[2].action",
            "unknown action 'wave'",
        ),
        (
            lambda d: d["steps"][2].__setitem__("action", 7),
            "steps[2].action",
            "expected an action name",
        ),
        (lambda d: d["steps"][1].__setitem__("state", []), "steps[1].state", "expected an object"),
        (
            lambda d: d["steps"][1]["state"].__setitem__("gripping", ["box"]),
            "steps[1].state.gripping",
            "[left, right]",
        ),
        (
            lambda d: d["steps"][1]["state"].pop("gripping"),
            "steps[1].state",
            "missing field 'gripping'",
        ),
        (
            lambda d: d["steps"][1]["state"].__setitem__("box", 5),
            "steps[1].state.box",
            "expected a type name",
        ),
        (lambda d: d["steps"].__setitem__(1, "oops"), "steps[1]", "expected an object"),
        (lambda d: d.pop("steps"), "", "missing field 'steps'"),
        (lambda d: d.__setitem__("kind", "ground_truth"), "kind", "ground-truth"),
    ],
)
def test_errors_name_the_json_path(mutate: Any, path: str, fragment: str) -> None:
    err = _bad(mutate)
    assert err.path == path and fragment in err.message, err
    assert str(err) == f"bad.json: {path}: {err.message}"


def test_top_level_must_be_an_object() -> None:
    with pytest.raises(
        TranscriptError, match=r"^bad\.json: \$: expected an object, found an array"
    ):
        parse_transcript([1, 2], "bad.json")


def test_invalid_json_names_the_file_line_and_column(tmp_path: Path) -> None:
    p = tmp_path / "broken.json"
    p.write_text('{"steps": [')
    with pytest.raises(TranscriptError, match=r"broken\.json:1:12: \$: invalid JSON"):
        load_transcript(p)
    p.write_text("[" * 100_000)  # deeper than the JSON decoder goes: still a named error
    with pytest.raises(TranscriptError, match=r"broken\.json:1:1: \$: invalid JSON: nested"):
        load_transcript(p)


@pytest.mark.parametrize(
    "mutate, path",
    [
        (lambda d: d["steps"][3]["args"].__setitem__(1, "switch9"), "steps[3].args[1]"),
        (lambda d: d["steps"][2].pop("args"), "steps[2]"),
        (lambda d: d["steps"][1]["state"].__setitem__("box", 5), "steps[1].state.box"),
        (lambda d: d.__setitem__("kind", "ground_truth"), "kind"),
    ],
)
def test_a_file_error_is_placed_at_its_json_value(tmp_path: Path, mutate: Any, path: str) -> None:
    from neuroceril.robot.importer import json_positions

    data = copy.deepcopy(SMALL)
    mutate(data)
    text = json.dumps(data, indent=2)
    (tmp_path / "bad.json").write_text(text)
    with pytest.raises(TranscriptError) as info:
        load_transcript(tmp_path / "bad.json")
    err = info.value
    line, col = json_positions(text)[path]
    assert (err.line, err.column) == (line, col) and err.path == path
    assert str(err) == f"{tmp_path / 'bad.json'}:{line}:{col}: {path}: {err.message}"
    # The place is the value's: the text there starts the JSON of that value.
    offset = sum(len(x) + 1 for x in text.splitlines()[: line - 1]) + col - 1
    assert text[offset] in '{["0123456789-tfn'


def test_json_positions_name_every_value_by_its_path() -> None:
    from neuroceril.robot.importer import json_positions

    text = '{"a": [1, {"b": "x"}],\n "c": {"d": [true, null]}}'
    pos = json_positions(text)
    assert pos["$"] == (1, 1) and pos["a"] == (1, 7) and pos["a[1].b"] == (1, 17)
    assert pos["c"] == (2, 7) and pos["c.d[1]"] == (2, 20)


def test_import_subcommand_writes_a_demo_that_explains_as_the_bundled_one(
    shared: Path, tmp_path: Path, capsys: Any
) -> None:
    from neuroceril.cli import main
    from neuroceril.formats.demo import load_demo as read_demo

    out = tmp_path / "rrd1.demo"
    assert main(["import", str(_corpus(shared, "remove_red_drive_1")), "-o", str(out)]) == 0
    assert "wrote" in capsys.readouterr().out
    imported, bundled = read_demo(out), load_demo(demo_path("remove_red_drive_1"))
    assert imported.actions == bundled.actions and imported.objects == bundled.objects


def test_import_subcommand_reports_file_line_col_and_exits_2(tmp_path: Path, capsys: Any) -> None:
    from neuroceril.cli import main

    data = copy.deepcopy(SMALL)
    data["steps"][2]["args"][0] = 3.0
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(data, indent=1))
    assert main(["import", str(bad), "-o", str(tmp_path / "x.demo")]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"{bad}:") and ": steps[2].args[0]: arm must be 1" in err
    assert not (tmp_path / "x.demo").exists()
    assert main(["import", str(tmp_path / "none.json"), "-o", str(tmp_path / "x.demo")]) == 2
    assert "no such file" in capsys.readouterr().err


def test_ground_truth_files_are_refused(shared: Path) -> None:
    with pytest.raises(TranscriptError, match="kind"):
        load_transcript(shared / "corpus/ceril_baxter/demo_il_ground_truth.json")


# ---------------------------------------------------------------------------- two hands

BEYOND = Path(__file__).resolve().parents[1] / "demos" / "beyond"
_ARM = {"left_gripper": 1.0, "right_gripper": 2.0}
_EYE = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]


def _transcript(demo: Any) -> dict[str, Any]:
    """A CERIL/SMILE transcript of a Demo: the state before each step (types and what
    the grippers hold), the actions with SMILE's arguments."""
    from neuroceril.formats.demo import environment_states

    states = environment_states(demo)
    steps = []
    for a, env in zip(demo.actions, states):
        state: dict[str, Any] = {o: p["identity"] for o, p in env.items() if "identity" in p}
        state["gripping"] = [
            "nothing" if env[g]["gripping"] == "none" else env[g]["gripping"]
            for g in ("left_gripper", "right_gripper")
        ]
        arm = _ARM[a.args[0]]
        if a.type == "move_grasped_object":
            shift = 0.6 if a.args[2] == "true" else 0.1
            args: list[Any] = [arm, a.args[1], _EYE, [[shift], [0.0], [0.0]]]
        else:
            args = [arm, *a.args[1:]]
        steps.append({"state": state, "action": a.type.replace("_", " "), "args": args})
    return {"name": demo.name, "kind": "demo", "steps": steps}


@pytest.mark.parametrize("path", sorted(BEYOND.glob("*.demo")), ids=lambda p: p.stem)
def test_two_handed_work_imports_in_the_transcripts_order(path: Path) -> None:
    demo = load_demo(path)
    imported = parse_transcript(_transcript(demo), "t.json", serialize=False)
    assert [(a.type, a.args) for a in imported.actions] == [(a.type, a.args) for a in demo.actions]
    assert [a.changes for a in imported.actions] == [a.changes for a in demo.actions]
    assert all(
        demo.objects[o].get("identity") == p.get("identity") for o, p in imported.objects.items()
    )


def test_serializing_keeps_what_the_other_hand_must_do_first() -> None:
    # the left hand picks up c5 before the right opens the drawer it goes into: pulling
    # the left hand's work forward would put c5 into the closed drawer, so it stays
    demo = load_demo(BEYOND / "hands_fetch_while_opening.demo")
    data = _transcript(demo)
    serial = parse_transcript(copy.deepcopy(data), "t.json")
    assert [str(a) for a in serial.actions[:6]] == [
        "move_arm_and_grasp(left_gripper, c5)",  # stays open: the drawer is still closed
        "move_arm_and_grasp(right_gripper, dock-body)",  # the right hand's block, pulled
        "move_grasped_object(right_gripper, dock-case, true)",  # forward: it runs
        "release(right_gripper)",
        "move_grasped_object(left_gripper, dock-body_6_1, false)",
        "release(left_gripper)",
    ]
    from neuroceril.robot.world import Rejected, simulate, world_from_demo

    simulate(world_from_demo(serial), serial.actions)
    # the old serialisation (every block pulled forward) could not run
    naive = [serial.actions[i] for i in (0, 4, 5, 1, 2, 3)] + serial.actions[6:]
    with pytest.raises(Rejected, match="closed drawer"):
        simulate(world_from_demo(serial), naive)
    # where nothing depends on the other hand, the blocks are made contiguous
    towers = parse_transcript(_transcript(load_demo(BEYOND / "hands_two_towers.demo")), "t.json")
    arms = [a.args[0] for a in towers.actions]
    assert arms == [arm for arm in arms[::3] for _ in range(3)]
    simulate(world_from_demo(towers), towers.actions)  # still runs


def test_a_transcript_may_start_with_both_hands_full() -> None:
    data = {
        "name": "full",
        "kind": "demo",
        "steps": [
            {
                "state": {
                    "c1": "Cartridge",
                    "c2": "Cartridge",
                    "shelf": "Shelf",
                    "gripping": ["c1", "c2"],
                },
                "action": "move grasped object",
                "args": [1.0, "shelf", _EYE, [[0.6], [0], [0]]],
            },
            {
                "state": {
                    "c1": "Cartridge",
                    "c2": "Cartridge",
                    "shelf": "Shelf",
                    "gripping": ["c1", "c2"],
                },
                "action": "release",
                "args": [1.0],
            },
        ],
    }
    demo = parse_transcript(data, "full.json")
    assert demo.objects["left_gripper"] == {"gripping": "c1"}
    assert demo.objects["right_gripper"] == {"gripping": "c2"}
    assert demo.objects["c1"] == {"identity": "Cartridge"} == demo.objects["c2"]
    from neuroceril.robot.world import simulate, world_from_demo

    assert simulate(world_from_demo(demo), demo.actions).get("c1", "at") == "shelf"
    data["steps"][1]["state"]["gripping"] = ["c1", "c9"]
    with pytest.raises(
        TranscriptError,
        match=r"steps\[1\]\.state\.gripping\[1\]: the right "
        r"gripper holds 'c9', which is not an object",
    ):
        parse_transcript(data, "full.json")


@pytest.mark.parametrize("name", sorted(INTERLEAVED))
def test_the_authors_two_handed_transcripts_explain_interleaved(name: str, shared: Path) -> None:
    from neuroceril.formats.data import kb_path
    from neuroceril.formats.kb import load_kb
    from neuroceril.inference import baseline

    kb = load_kb(kb_path("il"))
    raw = load_transcript(_corpus(shared, name), serialize=False)
    battery = baseline.explain(load_demo(demo_path(name)), kb, order="fixed")
    fixed = baseline.explain(raw, kb, order="fixed")
    inter = baseline.explain(raw, kb, order="interleaved", window=12)
    # as recorded, the fixed order needs one intention more; interleaved, the transcript
    # has the battery's intentions (unique), two of them open at once
    assert fixed.min_cardinality == battery.min_cardinality + 1
    assert inter.min_cardinality == battery.min_cardinality and inter.min_covers == 1
    assert [t.label() for t in inter.trees(0)] == [t.label() for t in battery.trees(0)]
    assert baseline.interleaving_degree(inter.covers[0]) == 2
