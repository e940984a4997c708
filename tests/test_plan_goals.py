"""A plan reaches the goal it was asked for, or says which goal it cannot reach (issue 39).

The planner's free choices (the switch ``replace_drive`` presses, the gripper, the place)
are checked against the goal of the intention they refine, so a choice that misses it is
dropped and the search backtracks; a goal no choice reaches is a PlanError that names the
intention and the goal property. A PlanError blames the intention that failed, and a
failed constraint names its failing part and the values it read.  The property test
plans in changed worlds drawn by hypothesis (the profiles of conftest.py)."""

from __future__ import annotations

import re

import pytest
from neuroceril.formats.data import demo_path, kb_path
from neuroceril.formats.demo import load_demo
from neuroceril.formats.explanation import Tree, parse_explanation
from neuroceril.formats.kb import KB, load_kb, parse_kb
from neuroceril.robot import plan as plan_module
from neuroceril.robot.plan import PlanError, Step, intention_goals, plan
from neuroceril.robot.primitives import Rejected, apply
from neuroceril.robot.variations import without
from neuroceril.robot.world import World, unmet_goals
from plan_support import BATTERY, REPO, trees_of, world_of
from test_beyond_demos import NAMES as BEYOND
from test_beyond_demos import _kb, _trees, _world

hypothesis = pytest.importorskip("hypothesis")
st = pytest.importorskip("hypothesis.strategies")

IL = load_kb(kb_path("il"))


def _goal(trees: list[Tree], world: World) -> dict:
    """The goal plan() is asked for: every intention's, the later value winning."""
    goal: dict = {}
    for g in intention_goals(trees, world):
        goal.update(g)
    return goal


def _run(world: World, steps: list[Step]) -> World:
    for s in steps:
        world = apply(world, s.primitive, s.args)
    return world


# ---------------------------------------------------------------------------- the goal


def test_a_missing_switch_is_an_unmet_goal_not_another_switch_locked():
    # issue 39: replace_drive leaves its switch free; without dock-body_8_2 the planner
    # locked dock-body_6_2 instead (a 10-step plan that misses its own goal)
    trees, kb = _trees("any_order_replace"), _kb("any_order_replace")
    world = without(_world("any_order_replace"), "dock-body_8_2")
    assert [o for o in world.objects if world.is_switch(o)] == ["dock-body_6_2"]
    with pytest.raises(PlanError) as err:
        plan(trees, kb, world)
    assert err.value.intention == 0
    assert str(err.value).startswith("intentions[0] replace_drive(c2, c5, dock-body_8_1): ")
    assert "dock-body_8_2.state should be 1.0, is missing" in str(err.value)
    assert "dock-body_8_2.state should be 1.0, is missing" in err.value.reasons


LOCK_TREE = """\
replace_drive(c2, c5, dock-body_8_1)
  move_object(c5, dock-body_8_1, false)
    move_arm_and_grasp(left_gripper, c5)
    put_down_grasped_object(left_gripper, dock-body_8_1, false)
      move_grasped_object(left_gripper, dock-body_8_1, false)
      release(left_gripper)
  discard_object(c2)
    move_object(c2, discard-bin, true)
      move_arm_and_grasp(right_gripper, c2)
      put_down_grasped_object(right_gripper, discard-bin, true)
        move_grasped_object(right_gripper, discard-bin, true)
        release(right_gripper)
  lock_slot(dock-body_8_1)
    press_dock_toggle(left_gripper, dock-body_8_2, 1.0)
"""


def test_a_free_switch_that_misses_the_goal_is_dropped_and_the_search_backtracks():
    # the press is explained by an intention the planning KB does not have (lock_slot),
    # so no demonstrated choice carries over: the world's first switch (dock-body_6_2)
    # and value (2.0) come first; the goal (dock-body_8_2 at 1.0) rejects them
    trees = parse_explanation(LOCK_TREE)
    kb, world = _kb("any_order_replace"), _world("any_order_replace")
    p = plan(trees, kb, world)
    presses = [s.label() for s in p.steps if s.primitive == "press_dock_toggle"]
    assert presses == ["press_dock_toggle(left_gripper, dock-body_8_2, 1.0)"]
    assert unmet_goals(_run(world, p.steps), _goal(trees, world)) == []
    assert p.world.get("dock-body_6_2", "state") == 2.0  # the other switch untouched


def test_a_goal_object_the_world_lacks_is_named_without_a_search():
    world = without(world_of("remove_red_drive_1"), "c4")
    with pytest.raises(PlanError) as err:
        plan(trees_of("remove_red_drive_1", IL), IL, world, max_nodes=1)
    assert err.value.intention == 2  # discard_object(c4), not the drawer before it
    assert "c4.at should be discard-bin, is missing" in str(err.value)


def test_plan_checks_what_it_returns(monkeypatch):
    # the last line of defence: a plan whose steps miss the goal is never returned
    world = world_of("remove_red_drive_1")
    trees = trees_of("remove_red_drive_1", IL)
    real = plan_module._refine

    def short(*args, **kw):
        p = real(*args, **kw)
        p.steps = p.steps[:3]  # the drawer opened, nothing else
        return p

    monkeypatch.setattr(plan_module, "_refine", short)
    with pytest.raises(PlanError, match=r"c4\.at should be discard-bin, is dock-body_8_1"):
        plan(trees, IL, world)


# ---------------------------------------------------------------------------- blame


def test_the_intention_that_fails_is_blamed_not_the_first():
    # the switch that press_dock_toggle (intentions[2]) needs is gone; the first
    # intention only failed where it was tried before the drawer was opened
    trees, kb = _trees("hands_fetch_while_opening"), _kb("hands_fetch_while_opening")
    world = without(_world("hands_fetch_while_opening"), "dock-body_6_2")
    with pytest.raises(PlanError) as err:
        plan(trees, kb, world)
    assert err.value.intention == 2
    assert str(err.value).startswith("intentions[2] press_dock_toggle(left_gripper, ")


def test_an_unusable_switch_blames_the_press_that_needs_it():
    # the switch is there but is no switch any more: no precondition holds for the press
    # (the search, not the goal, finds that), and the press is blamed
    trees, kb = _trees("hands_fetch_while_opening"), _kb("hands_fetch_while_opening")
    world = _world("hands_fetch_while_opening")
    world.objects["dock-body_6_2"]["identity"] = "Lever"
    with pytest.raises(PlanError) as err:
        plan(trees, kb, world)
    assert err.value.intention == 2
    assert "'dock-body_6_2' is not a switch" in str(err.value)


# ---------------------------------------------------------------------------- constraints


def _constraint_error(kb: KB, trees: list[Tree], world: World) -> str:
    with pytest.raises(PlanError) as err:
        plan(trees, kb, world)
    return str(err.value)


def test_a_failed_constraint_names_its_part_and_the_values_it_read():
    # c4 is a cartridge, not a drawer: the identity test of close_dock_drawer fails
    text = _constraint_error(
        IL, [Tree("close_dock_drawer", ("c4",))], world_of("remove_red_drive_1")
    )
    assert "(eq 'DockDrawer (try (prop obj 'identity))) is false for obj=c4" in text
    assert "c4.identity is Cartridge" in text


def test_a_constraint_on_a_missing_property_says_it_is_missing():
    w = world_of("remove_red_drive_1")
    del w.objects["c4"]["identity"]
    text = _constraint_error(IL, [Tree("close_dock_drawer", ("c4",))], w)
    assert "c4.identity is missing" in text


def test_the_failing_conjunct_of_a_constraint_is_named():
    kb = parse_kb("""
        (schema (unlock switch)
          (effect (press_dock_toggle gripper switch value)
            (and (eq (prop switch 'slot) 'dock-body_8_1) (eq (prop switch 'state) 1.0))))
    """)
    w = world_of("remove_red_drive_1")
    w.objects["dock-body"]["open"] = "true"
    w.objects["dock-body_8_2"]["state"] = 2.0
    text = _constraint_error(kb, [Tree("unlock", ("dock-body_8_2",))], w)
    # the switch's slot matched; its state is what failed, with the world's value
    assert "(eq (prop switch 'state) 1.0) is false for switch=dock-body_8_2" in text
    assert "dock-body_8_2.state is 2.0" in text
    assert "'slot) 'dock-body_8_1) is false" not in text


def test_a_failed_bare_variable_constraint_is_named():
    # open_dock_drawer's (effect (move_grasped_object gripper loc offset) offset): only
    # the closing offset is left once the opening one is refused
    kb = parse_kb("""
        (schema (pull obj)
          (effect (move_arm_and_grasp gripper obj))
          (effect (move_grasped_object gripper loc offset) (and offset (eq loc 'nowhere)))
          (effect (release gripper)))
    """)
    w = world_of("remove_red_drive_1")
    text = _constraint_error(kb, [Tree("pull", ("dock-body",))], w)
    assert re.search(r"\(eq loc 'nowhere\) is false for loc=[\w-]+", text), text
    assert "offset is false for offset=false" in text


# ---------------------------------------------------------------------------- the property
# Changed worlds drawn by hypothesis: a demonstration (the battery and demos/beyond/) in
# its world, then up to three changes. Whatever the world, plan() either raises a named
# PlanError or returns steps that run (primitives.apply) and reach the goal it was asked.

CASES: list[tuple[str, KB, list[Tree], World]] = [
    *[(n, IL, trees_of(n, IL), world_of(n)) for n in BATTERY],
    *[(n, _kb(n), _trees(n), _world(n)) for n in BEYOND],
]
DEMOS = {n: load_demo(demo_path(n)) for n in BATTERY} | {
    n: load_demo(REPO / "demos" / "beyond" / f"{n}.demo") for n in BEYOND
}

#: per demonstration, the objects its actions name
NAMED = {n: {str(x) for a in d.actions for x in a.args} for n, d in DEMOS.items()}


def _graspable(world: World) -> list[str]:
    return [
        o
        for o, p in world.objects.items()
        if "arm" not in p and not world.is_fixed(o) and not world.is_drawer(o)
    ]


def _places(world: World, obj: str) -> list[str]:
    return [
        o
        for o in world.objects
        if o != obj
        and not world.is_gripper(o)
        and not world.is_switch(o)
        and not world.is_drawer(o)
        and world.get(o, "at") != obj
    ]


@st.composite
def changed_worlds(draw):
    """Draw (name, kb, trees, changed world, what was changed)."""
    name, kb, trees, world = draw(st.sampled_from(CASES))
    world = world.copy()
    done: list[str] = []
    demo = DEMOS[name]
    if draw(st.booleans()):
        # a prefix of the demonstration: the job interrupted after k actions
        k = draw(st.integers(0, len(demo.actions)))
        for a in demo.actions[:k]:
            world = apply(world, a.type, a.args)
        done.append(f"after {k} actions")
    for _ in range(draw(st.integers(0, 3))):
        kind = draw(st.sampled_from(["missing", "moved", "drawer", "switch", "arm", "held"]))
        objs = list(world.objects)
        if kind == "missing":
            # an object the demonstration names (a goal's), or any other
            held = {world.holding(g) for g in world.grippers()}
            pool = [o for o in objs if "arm" not in world.objects[o]]
            named = [o for o in pool if o in NAMED[name]]
            obj = draw(st.sampled_from(named if named and draw(st.booleans()) else pool))
            if obj not in held:
                world = without(world, obj)
                done.append(f"{obj} missing")
        elif kind == "moved" and _graspable(world):
            obj = draw(st.sampled_from(_graspable(world)))
            places = _places(world, obj)
            if places and world.holder_of(obj) is None:
                place = draw(st.sampled_from(places))
                world.objects[obj]["at"] = place
                world.objects[obj]["offset"] = draw(st.sampled_from(["true", "false"]))
                done.append(f"{obj} at {place}")
        elif kind == "drawer":
            drawers = [o for o in objs if world.is_drawer(o) and world.holder_of(o) is None]
            if drawers:
                d = draw(st.sampled_from(drawers))
                world.objects[d]["open"] = "false" if world.drawer_open(d) else "true"
                done.append(f"{d} flipped")
        elif kind == "switch":
            switches = [o for o in objs if world.is_switch(o)]
            if switches:
                s = draw(st.sampled_from(switches))
                world.objects[s]["state"] = draw(st.sampled_from([1.0, 2.0]))
                done.append(f"{s} at {world.objects[s]['state']}")
        elif kind == "arm":
            g = draw(st.sampled_from(world.grippers()))
            world.objects[g]["available"] = "false"
            done.append(f"{g} busy")
        elif kind == "held" and _graspable(world):
            g = draw(st.sampled_from(world.grippers()))
            obj = draw(st.sampled_from(_graspable(world)))
            try:
                world = apply(world, "move_arm_and_grasp", (g, obj))
                done.append(f"{g} holds {obj}")
            except Rejected:
                pass
    return name, kb, trees, world, done


# a changed world plans in tens of milliseconds: five times the profile's count (300 by
# default, about 15 s here; 15,000 with HYPOTHESIS_PROFILE=long) covers every demo
@hypothesis.settings(max_examples=5 * hypothesis.settings().max_examples)
@hypothesis.given(changed_worlds())
def test_a_plan_reaches_the_goal_it_was_asked_for_or_says_why_not(case):
    name, kb, trees, world, done = case
    goal = _goal(trees, world)
    try:
        p = plan(trees, kb, world)
    except PlanError as err:
        # a named error: the intention first (or, with nothing to plan, the goal)
        assert err.intention is not None, (name, done, str(err))
        assert re.match(r"intentions\[\d+\] \w+\(", str(err)), (name, done, str(err))
        return
    end = _run(world, p.steps)  # every step runs from the given world
    assert end.objects == p.world.objects, (name, done)
    assert unmet_goals(end, goal) == [], (name, done, [s.label() for s in p.steps])
    held = {end.holding(g) for g in end.grippers()}
    assert not {o for o, _ in goal} & held, (name, done, [s.label() for s in p.steps])


def test_where_no_switch_choice_reaches_the_goal_the_error_names_the_goal():
    # dock-body_8_2 is there but no switch: the demonstrated press is refused, and the
    # only switch left (dock-body_6_2) misses the goal; no search reaches it
    trees, kb = _trees("any_order_replace"), _kb("any_order_replace")
    world = _world("any_order_replace")
    world.objects["dock-body_8_2"]["identity"] = "Lever"
    with pytest.raises(PlanError) as err:
        plan(trees, kb, world)
    assert err.value.intention == 0
    text = str(err.value)
    assert text.startswith(
        "intentions[0] replace_drive(c2, c5, dock-body_8_1): no valid refinement in the "
        "current world: no refinement reaches its goal: dock-body_8_2.state should be 1.0, "
        "is 2.0"
    ), text
    assert "'dock-body_8_2' is not a switch" in text
