"""Fuzz: the data readers (issue 39) -- demo, KB, world and transcript. Mutated files are
either refused with the reader's named error (FormatError, TranscriptError: file:line:col,
a field; never another exception type), or read into something the format writes and
reads back and, for demos and KBs, that the machine explains as the exhaustive baseline
confirms. Also: what the machine's printer prints reads back.

Seeded and bounded by the shared hypothesis profiles (tests/conftest.py; thousands of
cases with HYPOTHESIS_PROFILE=long)."""

from __future__ import annotations

import copy
import json
from pathlib import Path
from typing import Any

import pytest

hypothesis = pytest.importorskip("hypothesis")

from hypothesis import event, given  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from neuroceril.formats.data import demo_path, kb_path  # noqa: E402
from neuroceril.formats.demo import format_demo, load_demo, parse_demo  # noqa: E402
from neuroceril.formats.errors import FormatError  # noqa: E402
from neuroceril.formats.kb import format_kb, load_kb, parse_kb  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
KB_TEXT = kb_path("il").read_text()
KB = load_kb(kb_path("il"))

# A small demonstration with something of everything: both hands, a drawer, a switch
# pressed at a decimal, a number of each kind, a change record.
DEMO_TEXT = """; fuzz seed
(demo seed
  (title "a drawer, a drive and a toggle")
  (objects
    (left_gripper (gripping none))
    (right_gripper (gripping none))
    (drawer (identity DockDrawer))
    (c1 (identity Drive) (weight 2) (size 1.25))
    (sw (identity DockSwitch))
    (bin (identity DiscardBin)))
  (actions
    (step (move_arm_and_grasp right_gripper drawer) (change right_gripper gripping drawer))
    (step (move_grasped_object right_gripper drawer true))
    (step (release right_gripper) (change right_gripper gripping none))
    (step (press_dock_toggle left_gripper sw 2.0))
    (step (move_arm_and_grasp left_gripper c1) (change left_gripper gripping c1))
    (step (move_grasped_object left_gripper bin false))
    (step (release left_gripper) (change left_gripper gripping none))))
"""

# Pieces a mutation puts in: the dialect's specials, the format's literals and markers,
# numbers of both kinds, names of the seed, text that is no symbol.
PIECES = [
    "(", ")", "'", '"', "\\", ";", "#", " ", "\n", "nil", "NIL", "true", "none", "<next>",
    "<end>", "<absent>", "2", "2.0", "-0.0", "1e999", "2e0", "c1", "drawer", "sw", "step",
    "change", "objects", "actions", "title", "demo", "schema", "effect", "unordered", "eq",
    "not", "prop", "try", "quote", "identity", "é", "\x00", "(x)", "()", "0" * 400,
]  # fmt: skip


@st.composite
def mutated(draw, text: str) -> str:
    """`text` with up to four edits: a piece inserted, a span deleted, or a span replaced."""
    for _ in range(draw(st.integers(1, 4))):
        i = draw(st.integers(0, len(text)))
        j = min(len(text), i + draw(st.integers(0, 12)))
        piece = draw(st.one_of(st.sampled_from(PIECES), st.text(max_size=3)))
        kind = draw(st.sampled_from(["insert", "delete", "replace"]))
        if kind == "insert":
            text = text[:i] + piece + text[i:]
        elif kind == "delete":
            text = text[:i] + text[j:]
        else:
            text = text[:i] + piece + text[j:]
    return text


def _named(err: FormatError, text: str, filename: str) -> None:
    """A reader's error names the file, a place inside the text and a field."""
    assert err.filename == filename and err.field and err.message
    assert str(err) == f"{filename}:{err.line}:{err.column}: {err.field}: {err.message}"
    lines = text.split("\n")
    assert 1 <= err.line <= len(lines), (err.line, len(lines))
    assert 1 <= err.column <= len(lines[err.line - 1]) + 1


def _confirmed(demo, kb) -> None:
    """The machine's explanation is a minimum forest the exhaustive baseline confirms;
    or the demo has an action the KB cannot take, refused at its place."""
    pytest.importorskip("neuroceril_cpp")
    from neuroceril.inference import baseline
    from neuroceril.inference.infer import check_demo, explain

    try:
        check_demo(demo, kb)
    except FormatError as err:
        assert err.field.startswith("actions[")
        event("refused by the KB")
        return
    inf = explain(demo, kb, backend="emulated")
    assert inf.ok, inf.stop_message
    assert baseline.verify(demo, kb, inf.trees) == []
    event("explained")


@given(text=mutated(DEMO_TEXT))
def test_a_mutated_demo_is_refused_by_name_or_explained_as_the_baseline_confirms(text):
    try:
        demo = parse_demo(text, "fuzz.demo")
    except FormatError as err:
        _named(err, text, "fuzz.demo")
        event(f"refused: {err.field.split('[')[0].split('.')[0]}")
        return
    back = parse_demo(format_demo(demo), "back.demo")
    assert (back.name, back.title, back.objects, back.actions) == (
        demo.name,
        demo.title,
        demo.objects,
        demo.actions,
    )
    _confirmed(demo, KB)


SEED_DEMO = load_demo(demo_path("remove_red_drive_1"))


@given(text=mutated(KB_TEXT))
def test_a_mutated_kb_is_refused_by_name_or_explains_as_the_baseline_confirms(text):
    try:
        kb = parse_kb(text, "fuzz.kb")
    except FormatError as err:
        _named(err, text, "fuzz.kb")
        event("refused")
        return
    assert parse_kb(format_kb(kb), "back.kb").schemas == kb.schemas
    _confirmed(SEED_DEMO, kb)


def _world_text() -> str:
    return (REPO / "ros" / "worlds" / "any_order_clear_close.world").read_text()


@given(text=mutated(_world_text()))
def test_a_mutated_world_is_refused_by_name_or_written_back(text):
    from neuroceril.robot.world import format_world, parse_world

    try:
        name, world = parse_world(text, "fuzz.world")
    except FormatError as err:
        _named(err, text, "fuzz.world")
        event("refused")
        return
    event("read")
    assert parse_world(format_world(name, world), "back.world") == (name, world)


# -- transcripts (JSON): mutate the decoded structure, not the text


def _transcript() -> dict[str, Any]:
    path = REPO.parent / "shared" / "corpus" / "ceril_baxter" / "demo_remove_red_drive_1.json"
    if not path.is_file():  # a user's clone without ../shared: a transcript of our own
        world = {"c1": "Drive", "bin": "DiscardBin"}
        grasp = {"state": {**world, "gripping": ["nothing", "nothing"]}, "args": [2.0, "c1"]}
        release = {"state": {**world, "gripping": ["nothing", "c1"]}, "args": [2.0]}
        grasp["action"], release["action"] = "move arm and grasp", "release"
        return {"name": "mini", "kind": "demo", "steps": [grasp, release]}
    return json.loads(path.read_text())


TRANSCRIPT = _transcript()
ODD_JSON = st.one_of(
    st.sampled_from(
        [
            None,
            True,
            0,
            -1,
            1.5,
            2.0,
            3.0,
            float("inf"),
            "",
            " ",
            "nothing",
            "none",
            "nil",
            "<end>",
            "a b",
            "x(y",
            "café",
            "123",
            "true",
            [],
            {},
            [2.0],
            {"a": 1},
        ]
    ),  # fmt: skip
    st.text(max_size=4),
)


def _places(data: Any, path: tuple = ()) -> list[tuple]:
    """Every path (keys and indices) to a value in decoded JSON."""
    out = [path]
    if isinstance(data, dict):
        for k, v in data.items():
            out += _places(v, (*path, k))
    elif isinstance(data, list):
        for i, v in enumerate(data):
            out += _places(v, (*path, i))
    return out


PLACES = _places(TRANSCRIPT)


@given(
    edits=st.lists(
        st.tuples(st.sampled_from(PLACES), st.sampled_from(["set", "drop"]), ODD_JSON),
        min_size=1,
        max_size=3,
    )
)
def test_a_mutated_transcript_is_refused_by_name_or_imports_what_reads_back(edits):
    from neuroceril.robot.importer import TranscriptError, parse_transcript

    data = copy.deepcopy(TRANSCRIPT)
    for path, kind, value in edits:
        if not path:
            data = value
            continue
        parent = data
        try:
            for k in path[:-1]:
                parent = parent[k]
            if kind == "drop" and isinstance(parent, dict):
                parent.pop(path[-1], None)
            elif kind == "drop" and isinstance(parent, list) and path[-1] < len(parent):
                del parent[path[-1]]
            else:
                parent[path[-1]] = value
        except (KeyError, IndexError, TypeError):
            continue  # an earlier edit took the place away
    try:
        demo = parse_transcript(data, "fuzz.json")
    except TranscriptError as err:  # never another exception type
        assert err.filename == "fuzz.json" and err.path is not None and err.message
        event("refused")
        return
    event("imported")
    back = parse_demo(format_demo(demo), "back.demo")
    assert (back.objects, back.actions) == (demo.objects, demo.actions)


# -- the machine's printer


_STRINGS = st.text(
    alphabet=st.one_of(
        st.sampled_from("\"\\ \n\t;#()'abcXYZ019<>-_"),
        st.characters(codec="utf-8", exclude_categories=("Cs", "Cc")),
    ),
    max_size=12,
)


@given(strings=st.lists(_STRINGS, min_size=1, max_size=4))
def test_what_the_machine_prints_reads_back(strings):
    # a program of string literals, printed by the machine's own printer, read back
    pytest.importorskip("neuroceril_cpp")
    from neuroceril.formats.reader import read_all, to_source
    from neuroceril.vm.machine import run_source

    run = run_source(" ".join(f"(print {to_source(s)})" for s in strings))
    assert run.error is None, run.error
    assert read_all(run.output) == strings
