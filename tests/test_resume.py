"""Planning from any state: a plan interrupted after any command, a hand still holding
what it grasped, the goal already reached. Pure Python (the explanations come from the
symbolic baseline, which gives the machine's trees)."""

from __future__ import annotations

import pytest
from neuroceril.formats.data import demo_path, kb_path
from neuroceril.formats.demo import load_demo
from neuroceril.formats.explanation import Tree
from neuroceril.formats.kb import load_kb
from neuroceril.robot.plan import PlanError, goal_reached, intention_goals, plan
from neuroceril.robot.primitives import effects
from neuroceril.robot.world import World, goal_of, simulate, unmet_goals
from plan_support import BATTERY, trees_of, world_of


@pytest.fixture(scope="module")
def kb():
    return load_kb(kb_path("il"))


def run(world: World, steps) -> World:
    return simulate(world, [(s.primitive, s.args) for s in steps])


def labels(steps) -> list[str]:
    return [s.label() for s in steps]


@pytest.mark.parametrize("name", BATTERY)
def test_at_the_goal_the_plan_is_empty(kb, name):
    done = plan(trees_of(name, kb), kb, world_of(name)).world
    again = plan(trees_of(name, kb), kb, done)
    assert again.steps == [] and again.commands() == []
    assert again.resumed_at == len(trees_of(name, kb))
    assert again.skipped == list(range(len(trees_of(name, kb))))


@pytest.mark.parametrize("name", BATTERY)
def test_interrupted_after_any_command_the_new_plan_finishes_the_job(kb, name):
    demo, start = load_demo(demo_path(name)), world_of(name)
    goal = goal_of(demo, start)
    full = plan(trees_of(name, kb), kb, start).steps
    continued = 0
    for k in range(len(full) + 1):
        here = run(start, full[:k])  # the robot stopped after k commands
        p = plan(trees_of(name, kb), kb, here)
        end = run(here, p.steps)  # valid: every precondition holds on the way
        assert end.objects == p.world.objects
        assert unmet_goals(end, goal) == [], (k, labels(p.steps))
        assert all(end.holding(g) is None for g in end.grippers()), (k, labels(p.steps))
        assert len(p.steps) <= len(full) - k, (k, labels(p.steps))
        continued += labels(p.steps) == labels(full[k:])
    # almost everywhere the new plan is exactly the rest of the old one (the exception:
    # with the drawer pulled open and still in hand, the hand keeps it open to the end)
    assert continued >= len(full) - 1


def test_a_hand_still_holding_the_drive_carries_on_with_it(kb):
    # the case: the simulator hung after the right gripper took the green drive c1
    name = "swap_red_with_green_1"
    start = world_of(name)
    full = plan(trees_of(name, kb), kb, start).steps
    k = next(i for i, s in enumerate(full) if s.label() == "move_arm_and_grasp(right_gripper, c1)")
    here = run(start, full[: k + 1])
    assert here.holding("right_gripper") == "c1"
    p = plan(trees_of(name, kb), kb, here)
    assert labels(p.steps) == labels(full[k + 1 :])
    assert p.steps[0].primitive == "move_grasped_object"
    assert trees_of(name, kb)[p.resumed_at].label() == p.steps[0].path[0]


def test_a_grasp_of_what_the_hand_holds_is_no_step(kb):
    w = world_of("remove_red_drive_1")
    w.objects["dock-body"]["open"] = "true"
    w.objects["dock-body_8_2"]["state"] = 2.0
    w.objects["right_gripper"]["gripping"] = "c4"
    p = plan([Tree("discard_object", ("c4",))], kb, w)
    assert labels(p.steps) == [
        "move_grasped_object(right_gripper, discard-bin, true)",
        "release(right_gripper)",
    ]


def test_an_achieved_intention_is_skipped_even_when_no_hand_could_redo_it(kb):
    # the spare c5 is locked in its new slot and both hands are busy: moving it again is
    # impossible, and not needed
    name = "replace_red_with_spare_1"
    done = plan(trees_of(name, kb), kb, world_of(name)).world
    for g in done.grippers():
        done.objects[g]["available"] = "false"
    assert plan(trees_of(name, kb), kb, done).steps == []
    # the same world with the drive moved elsewhere: now it is a clear error
    done.objects["c5"]["at"] = "discard-bin"
    with pytest.raises(PlanError, match="busy"):
        plan(trees_of(name, kb), kb, done)


def test_intention_goals_are_what_the_demonstrated_actions_set(kb):
    name = "remove_red_drive_1"
    goals = intention_goals(trees_of(name, kb), world_of(name))
    assert goals == [
        {("dock-body", "open"): "true"},
        {("dock-body_8_2", "state"): 2.0},
        {("c4", "at"): "discard-bin", ("c4", "offset"): "true"},
    ]
    w = world_of(name)
    assert not goal_reached(goals[2], w)
    w.objects["c4"].update(at="discard-bin", offset="true")
    assert goal_reached(goals[2], w)
    w.objects["right_gripper"]["gripping"] = "c4"  # over the bin, not yet in it
    assert not goal_reached(goals[2], w)
    assert not goal_reached({}, w)


def test_effects_follow_the_hands_and_ignore_unknown_moves():
    w = World({"g": {"arm": "left"}, "d": {"identity": "DockDrawer"}, "x": {}, "t": {}})
    hands: dict[str, str] = {}
    assert effects(w, [("move_grasped_object", ("g", "t", "true"))], hands) == {}
    got = effects(
        w,
        [
            ("move_arm_and_grasp", ("g", "d")),
            ("move_grasped_object", ("g", "t", "true")),
            ("release", ("g",)),
            ("move_arm_and_grasp", ("g", "x")),
            ("move_grasped_object", ("g", "t", "false")),
        ],
        hands,
    )
    assert got == {("d", "open"): "true", ("x", "at"): "t", ("x", "offset"): "false"}
    assert hands == {"g": "x"}
