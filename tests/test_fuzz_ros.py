"""Fuzz: the ROS message conversion (ros/src/neuroceril/ros/convert.py), without ROS (issue
39). Environment and action messages of odd ids, names, values and arguments are either
refused with an InputError naming the field, or make a demonstration that the demo format
writes and reads back and that the machine explains as the exhaustive baseline confirms.
Seeded and bounded by the shared hypothesis profiles (tests/conftest.py; thousands of
cases with HYPOTHESIS_PROFILE=long)."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace as NS

import neuroceril
import pytest
from hypothesis import event, given
from hypothesis import strategies as st
from neuroceril.formats.data import kb_path
from neuroceril.formats.demo import Demo, format_demo, parse_demo
from neuroceril.formats.errors import InputError
from neuroceril.formats.kb import load_kb

REPO = Path(__file__).resolve().parents[1]
ROS_PKG = REPO / "ros" / "src" / "neuroceril"
if str(ROS_PKG) not in neuroceril.__path__:
    neuroceril.__path__.append(str(ROS_PKG))  # what the catkin namespace does

from neuroceril.ros.convert import demo_from_msgs, demo_name, objects_from_msgs  # noqa: E402

KB = load_kb(kb_path("il"))

# What a hostile client might put in a text field: the format's literals and markers,
# numbers of both kinds, text that is no symbol, blanks and characters that do not print.
ODD = [
    "", " ", "a b", "a#b", "x(y", "'q", '"s"', ";", "café", "\x00", "\u200b", "\t",
    "nil", "NIL", "true", "false", "none", "<end>", "<next>", "<absent>", "2", "2.0",
    "-0.0", "1e999", "+3", "table", "left_gripper", "right_gripper", "b1", "b2",
]  # fmt: skip
TEXT = st.one_of(st.sampled_from(ODD), st.text(alphabet="ab12_-.<>#( é", min_size=0, max_size=6))
IDS = st.one_of(st.sampled_from(["b1", "b2", "table", "shelf"]), TEXT)
HANDS = ["left_gripper", "right_gripper"]
PRIMITIVE_ARGS = {
    "move_arm_and_grasp": [HANDS, ["b1", "b2", "table"]],
    "move_grasped_object": [HANDS, ["table", "shelf"], ["true", "false"]],
    "release": [HANDS],
    "press_dock_toggle": [["left_gripper"], ["b1"], ["2.0", "2", "1.0"]],
}


def _grippers() -> list[NS]:
    return [NS(id=g, properties=[NS(name="gripping", value="none")]) for g in HANDS]


def _mostly(valid: st.SearchStrategy) -> st.SearchStrategy:
    """Valid values 29 times in 30, odd text otherwise: many messages are taken, so
    that the machine and the baseline are compared, and any field may be odd."""
    return st.integers(0, 29).flatmap(lambda k: TEXT if k == 13 else valid)  # not at an end:
    # hypothesis likes the ends of a range, and an odd field there would be in most cases


@st.composite
def environments(draw) -> NS:
    """Both grippers, the blocks b1 and b2, the table and the shelf (each with drawn
    properties), then up to two more objects of drawn ids."""
    names = _mostly(st.sampled_from(["identity", "colour", "size"]))
    values = _mostly(st.sampled_from(["Block", "red", "2", "2.0", "nil", "DockDrawer"]))
    objects = _grippers()
    ids = ["b1", "b2", "table", "shelf"]
    ids += draw(st.lists(_mostly(st.sampled_from(["o1", "o2"])), max_size=2, unique=True))
    for oid in ids:
        props = draw(st.dictionaries(names, values, max_size=3))
        objects.append(NS(id=oid, properties=[NS(name=k, value=v) for k, v in props.items()]))
    return NS(demo=draw(_mostly(st.just("fuzz"))), stream_id="", objects=objects)


@st.composite
def actions(draw) -> list[NS]:
    out = []
    for _ in range(draw(st.integers(1, 5))):
        atype = draw(_mostly(st.sampled_from(sorted(PRIMITIVE_ARGS))))
        places = PRIMITIVE_ARGS.get(atype, [["x"]])
        args = [draw(_mostly(st.sampled_from(p))) for p in places]
        if not draw(_mostly(st.just(True))):
            args = draw(st.lists(TEXT, max_size=3))
        changes = [
            NS(object=draw(IDS), property=draw(_mostly(st.just("gripping"))), value=draw(IDS))
            for _ in range(draw(st.integers(0, 1)))
        ]
        out.append(NS(demo="fuzz", index=len(out), type=atype, args=args, changes=changes))
    return out


@given(env=environments(), acts=actions())
def test_messages_are_refused_by_field_or_explained_as_the_baseline_confirms(env, acts):
    try:
        demo = demo_from_msgs(env, acts, KB)
    except InputError as err:  # never another exception type
        assert err.field and err.message and str(err) == f"{err.field}: {err.message}"
        event(f"refused: {err.message[:30]}")
        return
    event(f"explained: {len(demo.actions)} actions")
    assert demo.name.strip() and demo.name.isprintable()
    # what was accepted is a demonstration the demo format writes and reads back...
    demo.name = "fuzz"
    back = parse_demo(format_demo(demo), "fuzz.demo")
    assert (back.objects, back.actions) == (demo.objects, demo.actions)
    # ...and the machine's explanation of it is one the exhaustive baseline confirms
    pytest.importorskip("neuroceril_cpp")
    from neuroceril.inference import baseline
    from neuroceril.inference.infer import explain

    inf = explain(demo, KB, backend="emulated")
    assert inf.ok, inf.stop_message
    assert baseline.verify(demo, KB, inf.trees) == []


@given(objs=st.lists(st.tuples(IDS, st.lists(st.tuples(TEXT, TEXT), max_size=2)), max_size=4))
def test_objects_are_symbols_the_machine_can_name_or_refused(objs):
    msgs = [NS(id=i, properties=[NS(name=k, value=v) for k, v in ps]) for i, ps in objs]
    try:
        objects = objects_from_msgs(msgs)
    except InputError as err:
        assert err.field.startswith("objects") and err.message
        return
    # every id, property and symbol value is written and read back as itself
    # (parse_demo refuses what the machine would misread: the two agree)
    text = format_demo(Demo("o", "o", objects, []), header=[])
    assert parse_demo(text, "o.demo").objects == objects


# -- the demonstration's name (an environment with an empty one started an explanation)


@pytest.mark.parametrize("name", ["", " ", "\t\n", "\x00", "demo\u200b"])
def test_an_environment_without_a_printable_name_is_refused_by_field(name):
    env = NS(demo=name, stream_id="", objects=_grippers())
    with pytest.raises(InputError) as err:
        demo_from_msgs(env, [], KB)
    assert err.value.field == "environment.demo"
    with pytest.raises(InputError) as err:
        demo_name(name, "demo")
    assert err.value.field == "demo"


def test_an_environment_with_a_name_is_taken():
    env = NS(demo="two hands", stream_id="", objects=_grippers())
    assert demo_from_msgs(env, [], KB).name == "two hands"


@pytest.mark.parametrize("prop", ["a b", "x(y", "<absent>", "2.0", "a#b"])
def test_a_change_record_names_a_property_the_machine_can_name(prop):
    # found by this suite's long profile: 'a b' was taken, and the demo it made could not
    # be written (nor the machine's facts read back)
    env = NS(demo="fuzz", stream_id="", objects=_grippers())
    change = NS(object="left_gripper", property=prop, value="none")
    act = NS(demo="fuzz", index=0, type="release", args=["left_gripper"], changes=[change])
    with pytest.raises(InputError) as err:
        demo_from_msgs(env, [act], KB)
    assert err.value.field == "actions[0].changes[0].property"
