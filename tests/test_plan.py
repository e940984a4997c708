"""Plan refinement and the Baxter world model: pure Python, no ROS, no machine (the
explanations come from the symbolic baseline, which gives the machine's trees)."""

from __future__ import annotations

import pytest
from neuroceril.formats.data import demo_path, kb_path
from neuroceril.formats.demo import load_demo
from neuroceril.formats.errors import FormatError
from neuroceril.formats.explanation import Tree, format_explanation, parse_explanation
from neuroceril.formats.kb import load_kb, parse_kb
from neuroceril.robot.plan import PlanError, Step, param_kinds, plan, to_command
from neuroceril.robot.primitives import apply
from neuroceril.robot.world import (
    Rejected,
    World,
    format_world,
    goal_of,
    load_world,
    parse_value,
    parse_world,
    simulate,
    unmet_goals,
    world_from_demo,
)
from plan_support import BATTERY, DOCK, WORLDS, import_cycle, trees_of, world_of


@pytest.fixture(scope="module")
def kb():
    return load_kb(kb_path("il"))


def demo_steps(name: str) -> list[str]:
    return [f"{a.type}({', '.join(map(str, a.args))})" for a in load_demo(demo_path(name)).actions]


def test_the_battery_has_worlds_for_the_dock_demos():
    assert len(DOCK) == 8 and set(DOCK) <= set(BATTERY)


def test_the_robot_modules_import_one_way():
    # state <- primitives <- world <- ...: no module imports one that imports it back,
    # not even inside a function or for type hints only
    robot = WORLDS.parents[1] / "python" / "neuroceril" / "robot"
    assert import_cycle(robot, "neuroceril.robot") == []


# ---------------------------------------------------------------------------- world model


@pytest.mark.parametrize("name", BATTERY)
def test_each_demonstration_runs_in_its_world_and_agrees_with_its_change_records(name):
    demo = load_demo(demo_path(name))
    world = world_of(name)
    for i, a in enumerate(demo.actions):
        world = apply(world, a.type, a.args)
        for c in a.changes:
            assert world.get(c.obj, c.prop) == c.value, (i, c)
    assert all(world.holding(g) is None for g in world.grippers())


def test_deduced_world_conventions():
    w = world_from_demo(load_demo(demo_path("remove_red_drive_1")))
    assert w.arm_of("left_gripper") == "left" and w.gripper_of_arm("right") == "right_gripper"
    assert w.get("dock-body", "housing") == "dock-case" and not w.drawer_open("dock-body")
    # slot 8 is implied by its switch and belongs to the drawer
    assert w.get("dock-body_8_2", "slot") == "dock-body_8_1"
    assert w.drawer_containing("dock-body_8_1") == "dock-body"
    assert w.is_fixed("discard-bin") and w.is_fixed("dock-case") and not w.is_fixed("c4")


def test_goals_of_the_dock_demonstrations(kb):
    goal = goal_of(
        load_demo(demo_path("replace_red_with_spare_1")), world_of("replace_red_with_spare_1")
    )
    assert goal[("c2", "at")] == "discard-bin"  # the red drive discarded
    assert goal[("c5", "at")] == "dock-body_6_1"  # the spare in its slot
    assert goal[("dock-body", "open")] == "false"  # the drawer closed (again)
    assert goal[("dock-body_6_2", "state")] == 1.0
    assert not any(p == "gripping" for _, p in goal)


@pytest.mark.parametrize(
    ("prim", "args", "setup", "reason"),
    [
        (
            "move_arm_and_grasp",
            ("right_gripper", "c4"),
            {"right_gripper": {"gripping": "c4"}},
            "already holds",
        ),
        ("release", ("right_gripper",), {}, "holds nothing"),
        ("move_grasped_object", ("right_gripper", "discard-bin", "true"), {}, "holds nothing"),
        ("move_arm_and_grasp", ("right_gripper", "c4"), {}, "inside the closed drawer"),
        (
            "move_arm_and_grasp",
            ("right_gripper", "c4"),
            {"dock-body": {"open": "true"}},
            "locked in dock-body_8_1",
        ),
        ("move_arm_and_grasp", ("right_gripper", "discard-bin"), {}, "fixed"),
        (
            "move_arm_and_grasp",
            ("right_gripper", "c4"),
            {"right_gripper": {"available": "false"}},
            "right arm is busy",
        ),
        (
            "press_dock_toggle",
            ("right_gripper", "dock-body_8_2", 2.0),
            {},
            "inside the closed drawer",
        ),
        (
            "press_dock_toggle",
            ("left_gripper", "dock-body_8_2", 2.0),
            {"dock-body": {"open": "true"}, "left_gripper": {"gripping": "dock-body"}},
            "empty gripper",
        ),
        (
            "move_grasped_object",
            ("right_gripper", "dock-body_8_1", "false"),
            {"right_gripper": {"gripping": "c4"}, "c4": {"at": "discard-bin"}},
            "into the closed drawer",
        ),
        (
            "move_grasped_object",
            ("right_gripper", "discard-bin", "true"),
            {"right_gripper": {"gripping": "dock-body"}},
            "only moves in its housing",
        ),
        (
            "move_grasped_object",
            ("left_gripper", "dock-case", "false"),
            {
                "dock-body": {"open": "true"},
                "left_gripper": {"gripping": "dock-body"},
                "right_gripper": {"gripping": "c4"},
            },
            "holds c4 inside it",
        ),
        (
            "move_grasped_object",
            ("right_gripper", "discard-bin", "maybe"),
            {"right_gripper": {"gripping": "c4"}},
            "offset must be true or false",
        ),
        ("fly", ("right_gripper",), {}, "unknown primitive"),
        ("release", ("c4",), {}, "not a gripper"),
    ],
)
def test_preconditions_reject_with_a_reason(prim, args, setup, reason):
    w = world_of("remove_red_drive_1")
    for obj, props in setup.items():
        w.objects[obj].update(props)
    with pytest.raises(Rejected, match=reason):
        apply(w, prim, args)


def test_a_grasped_block_under_another_is_refused():
    w = World(
        {
            "g": {"arm": "left", "gripping": "none"},
            "table": {"fixed": "true"},
            "a": {"at": "table", "offset": "true"},
            "b": {"at": "a", "offset": "false"},
        }
    )
    with pytest.raises(Rejected, match="b rests on a"):
        apply(w, "move_arm_and_grasp", ("g", "a"))
    w2 = simulate(
        w,
        [
            ("move_arm_and_grasp", ("g", "b")),
            ("move_grasped_object", ("g", "table", "true")),
            ("release", ("g",)),
        ],
    )
    assert w2.get("b", "at") == "table"
    apply(w2, "move_arm_and_grasp", ("g", "a"))


def test_world_files_round_trip_and_report_errors():
    name, w = load_world(WORLDS / "swap_red_with_green_1.world")
    assert name == "swap_red_with_green_1" and w.get("dock-body_5_2", "state") == 1.0
    assert parse_world(format_world(name, w)) == (name, w)
    with pytest.raises(FormatError, match=r"x.world:1:26: objects.a.at: unknown object 'nowhere'"):
        parse_world("(world w (objects (a (at nowhere))))", "x.world")
    with pytest.raises(FormatError, match=r"objects.d.open: expected true or false"):
        parse_world("(world w (objects (d (open 1))))", "x.world")
    with pytest.raises(FormatError, match="duplicate object 'a'"):
        parse_world("(world w (objects (a) (a)))", "x.world")


def test_values_parse_like_the_demo_reader():
    assert parse_value("2.0") == 2.0 and isinstance(parse_value("2.0"), float)
    assert parse_value("3") == 3 and parse_value("c4") == "c4" and parse_value("true") == "true"


# ---------------------------------------------------------------------------- planning


def test_parameter_kinds_follow_the_primitives(kb):
    kinds = {s.type: k for s, k in zip(kb.schemas, param_kinds(kb))}
    assert kinds["move_object"] == {
        "gripper": "gripper",
        "obj": "object",
        "loc": "place",
        "offset": "offset",
    }
    assert kinds["open_dock_drawer"]["loc"] == "place"
    assert kinds["discard_object"]["obj"] == "object"


@pytest.mark.parametrize("name", BATTERY)
def test_in_the_demonstrated_world_the_plan_is_the_demonstration(kb, name):
    p = plan(trees_of(name, kb), kb, world_of(name))
    assert [s.label() for s in p.steps] == demo_steps(name)
    assert p.skipped == []
    assert unmet_goals(p.world, goal_of(load_demo(demo_path(name)), world_of(name))) == []


def _busy_right(w: World) -> World:
    w.objects["right_gripper"]["available"] = "false"
    return w


def _full_right(w: World) -> World:
    w.objects["spanner"] = {"identity": "Tool"}
    w.objects["right_gripper"]["gripping"] = "spanner"
    return w


def _swapped(w: World) -> World:
    """The arms swapped: the gripper the demonstration used is on the left now."""
    w.objects["left_gripper"]["arm"], w.objects["right_gripper"]["arm"] = "right", "left"
    return w


@pytest.mark.parametrize("change", [_busy_right, _full_right])
@pytest.mark.parametrize("name", BATTERY)
def test_with_the_right_arm_unusable_the_same_intentions_use_the_left(kb, name, change):
    trees = trees_of(name, kb)
    start = change(world_of(name))
    p = plan(trees, kb, start)
    assert [s.label() for s in p.steps] != demo_steps(name)
    assert {c.arm for c in p.commands()} == {"left"}
    # valid: the world model runs it, and it reaches the demonstration's goal
    end = simulate(start, [(s.primitive, s.args) for s in p.steps])
    assert end.objects == p.world.objects
    assert unmet_goals(end, goal_of(load_demo(demo_path(name)), world_of(name))) == []


def test_swapped_arms_change_the_commands_not_the_grippers(kb):
    name = "remove_red_drive_1"
    same = plan(trees_of(name, kb), kb, world_of(name))
    swapped = plan(trees_of(name, kb), kb, _swapped(world_of(name)))
    assert [s.label() for s in swapped.steps] == [s.label() for s in same.steps]
    assert {c.arm for c in same.commands()} == {"right"}
    assert {c.arm for c in swapped.commands()} == {"left"}


def test_achieved_intentions_are_skipped(kb):
    name = "replace_red_with_spare_1"
    w = world_of(name)
    w.objects["dock-body"]["open"] = "true"
    w.objects["dock-body_6_2"]["state"] = 2.0
    p = plan(trees_of(name, kb), kb, w)
    assert [trees_of(name, kb)[i].label() for i in p.skipped] == [
        "open_dock_drawer(dock-body)",
        "press_dock_toggle(right_gripper, dock-body_6_2, 2.0)",
    ]
    assert len(p.steps) == len(demo_steps(name)) - 4
    assert unmet_goals(p.world, goal_of(load_demo(demo_path(name)), world_of(name))) == []


def test_a_drawer_held_by_a_busy_hand_blocks_the_plan(kb):
    # the right arm holds the drawer and is busy: the left arm cannot grasp it
    name = "remove_red_drive_1"
    w = world_of(name)
    w.objects["right_gripper"].update(gripping="dock-body", available="false")
    with pytest.raises(PlanError, match=r"intentions\[0\] open_dock_drawer\(dock-body\)"):
        plan(trees_of(name, kb), kb, w)


def test_free_parameters_are_solved_from_the_world(kb):
    # open_dock_drawer(dock-body) with no demonstration below it: loc and offset are free
    w = world_of("remove_red_drive_1")
    p = plan([Tree("open_dock_drawer", ("dock-body",))], kb, w)
    assert [s.label() for s in p.steps] == [
        "move_arm_and_grasp(left_gripper, dock-body)",
        "move_grasped_object(left_gripper, dock-case, true)",
        "release(left_gripper)",
    ]
    assert p.world.drawer_open("dock-body")


def test_impossible_goals_are_clear_errors(kb):
    w = world_of("remove_red_drive_1")
    # the red drive cannot leave a closed drawer
    with pytest.raises(PlanError) as err:
        plan([Tree("discard_object", ("c4",))], kb, w)
    assert err.value.intention == 0 and "discard_object(c4)" in str(err.value)
    assert "inside the closed drawer dock-body" in str(err.value)
    # nor a locked slot
    w.objects["dock-body"]["open"] = "true"
    with pytest.raises(PlanError, match="locked in dock-body_8_1"):
        plan([Tree("discard_object", ("c4",))], kb, w)
    # both arms busy
    for g in w.grippers():
        w.objects[g]["available"] = "false"
    with pytest.raises(PlanError, match="busy"):
        plan(trees_of("remove_red_drive_1", kb), kb, w)
    # unknown things
    with pytest.raises(PlanError, match="neither a primitive nor the cause of a schema"):
        plan([Tree("juggle", ("c4",))], kb, world_of("remove_red_drive_1"))
    with pytest.raises(PlanError, match="unknown object 'c99'"):
        plan([Tree("discard_object", ("c99",))], kb, world_of("remove_red_drive_1"))


def test_the_later_intentions_start_from_where_the_earlier_ones_left(kb):
    w = world_of("remove_red_drive_1")
    w.objects["dock-body"]["open"] = "true"
    w.objects["dock-body_8_2"]["state"] = 2.0
    p = plan([Tree("discard_object", ("c4",)), Tree("close_dock_drawer", ("dock-body",))], kb, w)
    assert p.steps[0] == Step(
        "move_arm_and_grasp",
        ("left_gripper", "c4"),
        0,
        ("discard_object(c4)", "move_object(c4, discard-bin, true)"),
    )
    assert p.steps[-1].intention == 1
    assert p.world.get("c4", "at") == "discard-bin" and not p.world.drawer_open("dock-body")
    assert to_command(p.steps[0], w).arm == "left"


def test_search_budget_is_reported(kb):
    w = world_of("remove_red_drive_1")
    for g in w.grippers():
        w.objects[g]["available"] = "false"
    with pytest.raises(PlanError, match="budget of 5 nodes"):
        plan(trees_of("remove_red_drive_1", kb), kb, w, max_nodes=5)


def test_a_kb_with_alternative_schemas_backtracks():
    kb = parse_kb("""
        (schema (tidy obj) (effect (move_object obj loc offset) (eq loc 'bin)))
        (schema (move_object obj loc offset)
          (effect (move_arm_and_grasp gripper obj))
          (effect (move_grasped_object gripper loc offset))
          (effect (release gripper)))
    """)
    w = World(
        {
            "left_gripper": {"arm": "left", "gripping": "none"},
            "right_gripper": {"arm": "right", "gripping": "none", "available": "false"},
            "bin": {"fixed": "true"},
            "cup": {"identity": "Cup"},
        }
    )
    p = plan(parse_explanation("tidy(cup)\n"), kb, w)
    assert [s.label() for s in p.steps] == [
        "move_arm_and_grasp(left_gripper, cup)",
        "move_grasped_object(left_gripper, bin, true)",
        "release(left_gripper)",
    ]


# ---------------------------------------------------------------------------- two hands
# The demonstrations beyond the battery (demos/beyond/, issue #13), planned from their
# written trees (tests/test_beyond_demos.py checks those with the baseline).

BEYOND = sorted(p.stem for p in (WORLDS.parents[1] / "demos" / "beyond").glob("*.demo"))
# no serial order of their intentions runs: the plan interleaves them (in the swap both
# hands must hold a drive at once; in clear_and_refill and three_at_once a spare goes in
# between the discards and the closing of one intention)
NOT_SERIAL = {"hands_swap_drives", "hands_clear_and_refill", "hands_three_at_once"}


def _beyond(name: str):
    from test_beyond_demos import BEYOND as DIR
    from test_beyond_demos import _kb, _trees, _world

    return load_demo(DIR / f"{name}.demo"), _kb(name), _trees(name), _world(name)


def _holding_both(world: World, steps) -> bool:
    for s in steps:
        world = apply(world, s.primitive, s.args)
        if all(world.holding(g) is not None for g in world.grippers()):
            return True
    return False


def test_the_beyond_demos_are_all_planned():
    assert len(BEYOND) == 9 and NOT_SERIAL <= set(BEYOND)


@pytest.mark.parametrize("name", BEYOND)
def test_an_interleaved_explanation_plans_a_run_that_reaches_the_goal(name):
    demo, kb, trees, world = _beyond(name)
    p = plan(trees, kb, world)
    end = simulate(world, [(s.primitive, s.args) for s in p.steps])  # every step is valid
    assert end.objects == p.world.objects
    assert unmet_goals(end, goal_of(demo, world)) == []
    assert all(end.holding(g) is None for g in end.grippers())
    # in the demonstrated world the plan does what the demonstration did, in another order
    assert sorted(s.label() for s in p.steps) == sorted(str(a) for a in demo.actions)
    assert sorted(p.order) == list(range(len(trees))) and p.skipped == []
    blocks = [
        s.intention
        for k, s in enumerate(p.steps)
        if k == 0 or s.intention != p.steps[k - 1].intention
    ]
    if name in NOT_SERIAL:
        # interleaved: some intention's steps are split by another's
        assert len(blocks) > len(set(blocks))
        assert _holding_both(world, p.steps) == (name == "hands_swap_drives")
    else:
        # serialised: each intention's steps run together, in the order p.order says
        assert blocks == p.order


def test_the_serial_interleaving_is_chosen_over_the_demonstrated_one():
    # the left hand picked the spare up before the right opened the drawer: run one after
    # the other, the spare's move cannot go first, so the opening does
    demo, kb, trees, world = _beyond("hands_fetch_while_opening")
    p = plan(trees, kb, world)
    assert [trees[t].label() for t in p.order[:2]] == [
        "open_dock_drawer(dock-body)",
        "move_object(c5, dock-body_6_1, false)",
    ]
    with pytest.raises(Rejected, match="closed drawer"):
        simulate(
            world,
            [(s.primitive, s.args) for t in range(len(trees)) for s in p.steps if s.intention == t],
        )


def test_a_swap_with_one_drive_per_slot_needs_both_hands():
    demo, kb, trees, world = _beyond("hands_swap_drives")
    p = plan(trees, kb, world)
    serial = [s for t in p.order for s in p.steps if s.intention == t]
    with pytest.raises(Rejected, match="is full: it holds"):
        simulate(world, [(s.primitive, s.args) for s in serial])
    # with one arm out of use it cannot be done at all, and the error says why
    world.objects["right_gripper"]["available"] = "false"
    with pytest.raises(
        PlanError,
        match=r"intentions\[3\] move_object\(c1, dock-body_7_1, "
        r"false\).*dock-body_7_1 is full: it holds c3",
    ):
        plan(trees, kb, world)


@pytest.mark.parametrize("change", [_busy_right, _full_right])
@pytest.mark.parametrize("name", [n for n in BEYOND if n != "hands_swap_drives"])
def test_one_arm_does_the_two_handed_work_in_turn(name, change):
    demo, kb, trees, world = _beyond(name)
    start = change(world.copy())
    p = plan(trees, kb, start)
    assert {c.arm for c in p.commands()} == {"left"}
    end = simulate(start, [(s.primitive, s.args) for s in p.steps])
    assert unmet_goals(end, goal_of(demo, world)) == []


@pytest.mark.parametrize("name", BEYOND)
def test_interrupted_after_any_command_the_two_handed_plan_finishes(name):
    demo, kb, trees, world = _beyond(name)
    goal = goal_of(demo, world)
    full = plan(trees, kb, world).steps
    for k in range(len(full) + 1):
        here = simulate(world, [(s.primitive, s.args) for s in full[:k]])
        p = plan(trees, kb, here)
        end = simulate(here, [(s.primitive, s.args) for s in p.steps])
        assert unmet_goals(end, goal) == [], (k, [s.label() for s in p.steps])
        assert all(end.holding(g) is None for g in end.grippers())
        assert len(p.steps) <= len(full) - k, (k, [s.label() for s in p.steps])


def test_an_unordered_group_is_refined_in_the_demonstrated_order_then_another():
    demo, kb, trees, world = _beyond("any_order_replace")
    p = plan(trees, kb, world)
    # demonstrated: the spare into slot 8 before the red drive into the bin
    assert [s.label() for s in p.steps[:2]] == [
        "move_arm_and_grasp(left_gripper, c5)",
        "move_grasped_object(left_gripper, dock-body_8_1, false)",
    ]
    # slot 8 taken: the spare goes into slot 6 once the red drive has left it -- only the
    # other order of the group runs, with the demonstrated hands and values
    world.objects["c7"] = {"identity": "Cartridge", "at": "dock-body_8_1", "offset": "false"}
    text = format_explanation(trees[:1]).replace("dock-body_8_", "dock-body_6_")
    p = plan(parse_explanation(text), kb, world)
    assert [s.label() for s in p.steps] == [
        "move_arm_and_grasp(right_gripper, c2)",
        "move_grasped_object(right_gripper, discard-bin, true)",
        "release(right_gripper)",
        "move_arm_and_grasp(left_gripper, c5)",
        "move_grasped_object(left_gripper, dock-body_6_1, false)",
        "release(left_gripper)",
        "press_dock_toggle(left_gripper, dock-body_6_2, 1.0)",
    ]


def test_a_slot_holds_one_drive_unless_its_capacity_says_more():
    w = World(
        {
            "g": {"arm": "left", "gripping": "none"},
            "h": {"arm": "right", "gripping": "none"},
            "s": {"identity": "DockSlot", "fixed": "true"},
            "a": {"at": "s", "offset": "false"},
            "b": {"identity": "Cartridge"},
        }
    )
    with pytest.raises(Rejected, match="s is full: it holds a"):
        simulate(
            w, [("move_arm_and_grasp", ("g", "b")), ("move_grasped_object", ("g", "s", "false"))]
        )
    # the drive in it lifted out by the other hand: there is room
    simulate(
        w,
        [
            ("move_arm_and_grasp", ("h", "a")),
            ("move_arm_and_grasp", ("g", "b")),
            ("move_grasped_object", ("g", "s", "false")),
        ],
    )
    w.objects["s"]["capacity"] = 2
    simulate(w, [("move_arm_and_grasp", ("g", "b")), ("move_grasped_object", ("g", "s", "false"))])
