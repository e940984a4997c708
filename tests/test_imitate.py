"""Imitation on the machine (issue #36): lisp/plan.lisp plans, on the machine that has just
explained the demonstration, for the robot's world; the World simulator runs the plan
and judges it, GTPyhop (an independent planner over the same KB) says where a plan
exists, and the machine replans where the world does something the plan did not
predict."""

from __future__ import annotations

import json
import random
import subprocess
import sys
from pathlib import Path

import pytest
from neuroceril.formats.data import list_demos
from neuroceril.formats.demo import load_demo
from neuroceril.formats.kb import load_kb
from neuroceril.robot.htn import HTNBudgetError, gtpyhop_plan
from neuroceril.robot.machine_plan import Fault, imitate, planning_tables
from neuroceril.robot.variations import demo_cases, variations, without
from neuroceril.robot.world import (
    goal_of,
    load_world,
    simulate,
    unmet_goals,
    world_for_demo,
)

REPO = Path(__file__).resolve().parents[1]
KB = load_kb(REPO / "kb" / "il.kb")


def _world(name: str):
    demo = load_demo(REPO / "demos" / f"{name}.demo")
    wf = REPO / "ros" / "worlds" / f"{name}.world"
    return demo, world_for_demo(demo, load_world(wf)[1] if wf.is_file() else None)


def _judge(world, steps, goal) -> list[str]:
    """The World simulator's verdict on a plan: the goal properties it misses ([] ok)."""
    return unmet_goals(simulate(world, [(s.primitive, s.args) for s in steps]), goal)


@pytest.mark.parametrize("name", list_demos())
def test_in_the_demonstrated_world_the_machine_plans_the_demonstration(name: str) -> None:
    # Free parameters prefer the demonstrated choice: where it is valid, the plan is the
    # demonstration's own actions, and the simulator finds the goal reached.
    demo, world = _world(name)
    out = imitate(demo, KB, world)
    assert out.error is None
    assert [(s.primitive, s.args) for s in out.first_plan] == [
        (a.type, tuple(a.args)) for a in demo.actions
    ]
    assert _judge(world, out.first_plan, goal_of(demo, world)) == []
    assert out.goal_reached and out.replans == []
    assert out.counts["planning"]["timesteps"] > 0
    assert out.counts["inference"]["timesteps"] > 0


def _sample(k: int, seed: int) -> list:
    cases = [c for c in demo_cases() if c.tree_path is None]  # the battery's
    worlds = [(c, w) for c in cases for w in variations(c, seed=0)[1:]]
    return random.Random(seed).sample(worlds, k)


@pytest.mark.parametrize("case,changed", _sample(14, seed=36), ids=lambda x: getattr(x, "name", ""))
def test_machine_plans_where_gtpyhop_finds_a_plan_and_names_why_where_none_exists(
    case, changed
) -> None:
    goal = case.goal()
    try:
        reference = gtpyhop_plan(case.trees(), case.kb, changed.world)
    except HTNBudgetError:
        pytest.skip("GTPyhop did not decide within its budget")
    out = imitate(case.demo, case.kb, changed.world, goal=goal)
    if reference is None:
        assert out.error is not None and out.error.startswith("no plan for "), out.error
        assert out.commands == []
    else:
        assert out.error is None, out.error
        assert _judge(changed.world, out.first_plan, goal) == []
        assert out.goal_reached


def test_a_blocked_intention_waits_for_the_one_that_moves_the_blocker() -> None:
    # ai's world with M_blk4 put onto A_blk2: A_blk2 cannot be taken until M_blk4's own
    # intention moves it onto M_blk3, which must first be on I_blk1 -- those are brought
    # forward (I_blk1, M_blk3, M_blk4), the rest keeps the demonstrated order
    case = next(c for c in demo_cases() if c.name == "ai")
    changed = next(w for w in variations(case, seed=0) if w.label == "M_blk4 starts at A_blk2")
    out = imitate(case.demo, case.kb, changed.world, goal=case.goal())
    assert out.error is None and out.goal_reached
    assert _judge(changed.world, out.first_plan, case.goal()) == []
    grasped = [s.args[1] for s in out.first_plan if s.primitive == "move_arm_and_grasp"]
    assert grasped.index("M_blk4") < grasped.index("A_blk2")
    assert grasped.index("M_blk3") < grasped.index("M_blk4")


def test_a_plan_resumed_late_does_not_redo_what_is_done() -> None:
    # remove_red_drive_2 stopped after 9 of its 10 actions, the drawer in hand: the
    # drive is already in the bin, so the plan is the one release left (the whole
    # sequence would open the drawer again and close it)
    case = next(c for c in demo_cases() if c.name == "remove_red_drive_2")
    changed = next(w for w in variations(case, seed=0) if w.label.startswith("after 9 of 10"))
    out = imitate(case.demo, case.kb, changed.world, goal=case.goal())
    assert out.goal_reached and [s.primitive for s in out.first_plan] == ["release"]


def test_a_world_with_a_missing_object_has_no_plan_and_the_error_names_the_intention() -> None:
    demo, world = _world("remove_red_drive_1")
    out = imitate(demo, KB, without(world, "c4"))
    assert out.error is not None
    assert "discard_object(c4)" in out.error and "unknown object 'c4'" in out.error
    assert not out.goal_reached


def test_the_goal_already_holding_is_an_empty_plan() -> None:
    demo, world = _world("remove_red_drive_1")
    end = simulate(world, [(a.type, tuple(a.args)) for a in demo.actions])
    out = imitate(demo, KB, end)
    assert out.error is None and out.first_plan == [] and out.goal_reached


def test_after_an_interruption_the_plan_carries_on_inside_the_intention() -> None:
    # The robot stopped holding c4 over the bin: grasping it again is no step, and the
    # intentions already achieved (the drawer open, the switch pressed) are skipped.
    demo, world = _world("remove_red_drive_1")
    done = [(a.type, tuple(a.args)) for a in demo.actions[:6]]
    out = imitate(demo, KB, simulate(world, done))
    assert [(s.primitive, s.args) for s in out.first_plan] == [("release", ("right_gripper",))]
    assert out.goal_reached


@pytest.mark.parametrize(
    "fault,seen",
    [
        (Fault(4, "slip"), "not-seen right_gripper gripping c4"),
        (Fault(3, "move", "c4", "dock-case"), "seen c4 at dock-case"),
        (Fault(0, "refuse"), "refused"),
    ],
    ids=["grasp-slips", "object-moved", "command-refused"],
)
def test_the_machine_replans_where_the_world_diverges(fault: Fault, seen: str) -> None:
    demo, world = _world("remove_red_drive_1")
    out = imitate(demo, KB, world, faults=[fault])
    assert len(out.replans) == 1 and seen in out.replans[0], out.replans
    assert out.goal_reached and out.error is None
    # what ran reached the goal in the simulator, faults and all
    assert unmet_goals(out.world, goal_of(demo, world)) == []
    if fault.kind == "slip":  # the grasp is made again
        grasps = [s for s in out.commands if s.args == ("right_gripper", "c4")]
        assert len(grasps) == 2


def test_check_backend_agrees_step_by_step_through_a_replan() -> None:
    # check runs the network and the emulator in lockstep and raises at the first
    # timestep where a region decodes differently
    demo, world = _world("remove_red_drive_1")
    out = imitate(demo, KB, world, backend="check", faults=[Fault(4, "slip")])
    assert out.goal_reached and len(out.replans) == 1


def test_the_planning_tables_are_the_kbs_schemas_in_every_admissible_order() -> None:
    kb = load_kb(REPO / "kb" / "unordered.kb")
    text = planning_tables(kb)
    ways = sum(len(s.orders()) for s in kb.schemas)
    assert text.count("(way '") == ways
    # the constraints read the world at the intention's start, through the planner's trail
    assert "(was " in text and "(prop " not in text


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "neuroceril", "imitate", *args],
        capture_output=True,
        text=True,
        cwd=REPO,
        env={"PYTHONPATH": str(REPO / "python"), "PATH": "/usr/bin:/bin"},
    )


def test_cli_json_reports_the_plan_and_the_counts_and_exits_0() -> None:
    r = _cli(
        "remove_red_drive_1", "--world", "ros/worlds/remove_red_drive_1.world", "--format", "json"
    )
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    assert {"plan", "goal_reached", "error", "planner", "counts"} <= set(doc)
    assert doc["goal_reached"] is True and doc["error"] is None and doc["planner"] == "machine"
    assert doc["plan"][0] == {
        "primitive": "move_arm_and_grasp",
        "arm": "right",
        "args": ["dock-body"],
    }
    for phase in ("inference", "planning"):
        assert doc["counts"][phase]["timesteps"] > 0 and doc["counts"][phase]["attractors"] >= 0


def test_cli_no_plan_prints_the_json_and_exits_1(tmp_path: Path) -> None:
    text = (REPO / "ros" / "worlds" / "remove_red_drive_1.world").read_text()
    # the drive is locked in and the switch is gone: no refinement presses it
    wf = tmp_path / "locked.world"
    wf.write_text(
        text.replace("(dock-body_8_2 (identity DockSwitch)", "(dock-body_8_2 (identity Block)")
    )
    r = _cli("remove_red_drive_1", "--world", str(wf), "--format", "json")
    assert r.returncode == 1, r.stderr
    doc = json.loads(r.stdout)
    assert doc["goal_reached"] is False and doc["plan"] == []
    assert doc["error"].startswith("no plan for ")


def test_cli_bad_world_file_names_the_place_and_exits_2(tmp_path: Path) -> None:
    wf = tmp_path / "bad.world"
    wf.write_text("(world w\n  (objects (c4 (at)))")
    r = _cli("remove_red_drive_1", "--world", str(wf))
    assert r.returncode == 2
    assert f"{wf}:" in r.stderr and r.stdout == ""


def test_cli_refuses_an_accounting_whose_explanation_is_not_in_memory() -> None:
    r = _cli("remove_red_drive_1", "--accounting", "lean")
    assert r.returncode == 2 and "lean keeps no trees in memory" in r.stderr


def test_an_interleaved_explanation_is_read_from_memory_and_planned_serially() -> None:
    # Two hands demonstrated it at once: the left hand fetched the spare while the right
    # opened the drawer. The interleaved order's records name observations by their
    # timepoint; the planner reads the heads back and runs the intentions one after
    # another, in an order that runs (the drawer opened before the spare goes in).
    demo = load_demo(REPO / "demos" / "beyond" / "hands_fetch_while_opening.demo")
    kb = load_kb(REPO / "kb" / "unordered.kb")
    wf = REPO / "ros" / "worlds" / "hands_fetch_while_opening.world"
    world = world_for_demo(demo, load_world(wf)[1])
    out = imitate(demo, kb, world, order="interleaved")
    assert out.intentions[0] == "move_object(c5, dock-body_6_1, false)"  # first action first
    assert out.error is None and out.goal_reached
    assert _judge(world, out.first_plan, goal_of(demo, world)) == []
    first = [s.primitive for s in out.first_plan[:3]]
    assert first == ["move_arm_and_grasp", "move_grasped_object", "release"]
    assert out.first_plan[0].args[1] == "dock-body"  # the drawer is opened first


def test_a_profile_gives_every_planning_timestep_to_a_function_and_changes_nothing() -> None:
    # --profile steps the emulated machine one timestep at a time and reads its registers;
    # the run (plan and counts) is the unprofiled one's, and the profile's timesteps add up
    # to the phase's. The planner refines each top-level intention once here, and prints
    # one plan: the calls it counts are those the program makes.
    demo, world = _world("remove_red_drive_1")
    plain = imitate(demo, KB, world)
    out = imitate(demo, KB, world, profile=True)
    assert out.first_plan == plain.first_plan and out.counts == plain.counts
    assert out.profiles is not None
    prof = out.profiles["planning"]
    assert prof.timesteps == out.counts["planning"]["timesteps"]
    assert sum(prof.self_steps.values()) == prof.timesteps == sum(prof.routines.values())
    assert prof.calls["refine"] == len(out.intentions) == 3
    assert prof.calls["found"] == 1
    assert prof.total_steps["refine"] > prof.self_steps["refine"]
    assert out.profiles["inference"].timesteps == out.counts["inference"]["timesteps"]


def test_cli_profile_needs_the_emulated_backend() -> None:
    r = _cli("remove_red_drive_1", "--profile", "--backend", "neural")
    assert r.returncode == 2 and "--backend emulated" in r.stderr and r.stdout == ""
