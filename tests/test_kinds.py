"""Argument kinds (neuroceril.robot.kinds): every argument of an observed action is checked
against the kind its position takes, before the machine sees the action."""

from __future__ import annotations

import pytest
from neuroceril.formats.data import demo_path, kb_path, list_demos
from neuroceril.formats.demo import load_demo
from neuroceril.formats.kb import load_kb
from neuroceril.robot.kinds import is_gripper, kind_problems, signature


@pytest.fixture(scope="module")
def kb():
    return load_kb(kb_path("il"))


@pytest.fixture(scope="module")
def objects():
    return load_demo(demo_path("swap_red_with_green_1")).objects


@pytest.mark.parametrize("name", list_demos())
def test_every_battery_action_has_arguments_of_the_right_kinds(kb, name):
    demo = load_demo(demo_path(name))
    for i, a in enumerate(demo.actions):
        assert list(kind_problems(a.type, a.args, demo.objects, kb)) == [], (i, a)


@pytest.mark.parametrize(
    ("atype", "args", "expected"),
    [
        # the two cases
        (
            "move_arm_and_grasp",
            ("c1", "right_gripper"),
            [
                (
                    "args[0]",
                    "'c1' is a Cartridge, not a gripper (grippers: left_gripper, right_gripper)",
                ),
                ("args[1]", "'right_gripper' is a gripper, not an object"),
            ],
        ),
        (
            "move_arm_and_grasp",
            ("right_gripper", "true"),
            [("args[1]", "'true' is a flag, not an object")],
        ),
        (
            "move_grasped_object",
            ("right_gripper", "left_gripper", "true"),
            [("args[1]", "'left_gripper' is a gripper, not a location")],
        ),
        (
            "move_grasped_object",
            ("right_gripper", "dock-case", "c1"),
            [("args[2]", "'c1' is a Cartridge, not a flag (true or false)")],
        ),
        (
            "move_grasped_object",
            ("right_gripper", "dock-case", 1.0),
            [("args[2]", "'1.0' is a number, not a flag (true or false)")],
        ),
        (
            "press_dock_toggle",
            ("right_gripper", "c1", 2.0),
            [("args[1]", "'c1' is a Cartridge, not a switch")],
        ),
        (
            "press_dock_toggle",
            ("right_gripper", "dock-body_7_2", "true"),
            [("args[2]", "'true' is a flag, not a number")],
        ),
        (
            "release",
            (3,),
            [("args[0]", "'3' is a number, not a gripper (grippers: left_gripper, right_gripper)")],
        ),
        # an intention type of the KB takes the kinds propagated through its schema
        (
            "move_object",
            ("right_gripper", "dock-case", "true"),
            [("args[0]", "'right_gripper' is a gripper, not an object")],
        ),
    ],
)
def test_wrong_kinds_are_named_with_the_field(kb, objects, atype, args, expected):
    assert list(kind_problems(atype, args, objects, kb)) == expected


def test_grippers_by_property_or_name_and_signatures(kb):
    env = {
        "left_gripper": {},
        "hand": {"arm": "left"},
        "claw": {"gripping": "none"},
        "cup": {"identity": "Cup"},
    }
    assert [o for o in env if is_gripper(env, o)] == ["left_gripper", "hand", "claw"]
    assert not is_gripper(env, "nothing") and not is_gripper(env, 2.0)
    assert signature(kb, "move_grasped_object", 3) == ("gripper", "place", "offset")
    assert signature(kb, "discard_object", 1) == ("object",)
    assert signature(kb, "juggle", 2) == (None, None)
    assert list(kind_problems("juggle", ("cup", 1), env, kb)) == []


def test_quotes_go_through_the_given_shortener(kb, objects):
    [(fld, msg)] = kind_problems("release", ("c1",), objects, kb, short=lambda t: f"<{t[:1]}>")
    assert fld == "args[0]" and msg.startswith("<c> is a Cartridge, not a gripper")
