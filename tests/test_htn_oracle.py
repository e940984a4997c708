"""GTPyhop as the independent reference of plan.py (issue #36): the KB translated into a
GTPyhop domain (neuroceril.robot.htn), the seeded changed worlds
(neuroceril.robot.variations), and plan.py judged against both on a seeded sample."""

from __future__ import annotations

import contextlib
import io
import random
import re
import sys
from pathlib import Path

import pytest
from neuroceril.formats.explanation import parse_explanation
from neuroceril.formats.kb import parse_kb
from neuroceril.robot.htn import (
    OUTCOMES,
    HTNBudgetError,
    compare,
    gtpyhop_plan,
    gtpyhop_search,
)
from neuroceril.robot.plan import Command, PlanError
from neuroceril.robot.state import World
from neuroceril.robot.variations import (
    KINDS,
    PER_DEMO,
    all_variations,
    demo_cases,
    variations,
)
from neuroceril.robot.world import format_world, parse_world, simulate, unmet_goals

with contextlib.redirect_stdout(io.StringIO()):
    # a declared test dependency (pyproject's test extra); it prints a banner on import
    import gtpyhop

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"

# ---------------------------------------------------------------------------- translation
# A tiny KB whose plans follow from the rules alone: what each primitive requires
# (neuroceril.robot.primitives) and what each schema's constraint admits.

TINY = """
(schema (tidy obj)
  (effect (move_object obj loc offset)
    (and (eq loc 'bin) offset)))
(schema (tidy obj)
  (effect (move_object obj loc offset)
    (and (eq loc 'shelf) offset)))
(schema (stow obj)
  (effect (move_object obj loc offset)
    (and (eq 'red (try (prop obj 'color))) (eq loc 'bin) offset)))
(schema (stow obj)
  (effect (move_object obj loc offset)
    (and (eq loc 'shelf) offset)))
(schema (move_object obj loc offset)
  (effect (move_arm_and_grasp gripper obj))
  (effect (move_grasped_object gripper loc offset))
  (effect (release gripper)))
(schema (restack top mid)
  (unordered
    (effect (move_object top mid on) (not on))
    (effect (move_object mid place beside) (and beside (eq place 'shelf)))))
(schema (lock drive)
  (effect (move_object drive slot inside) (not inside))
  (effect (press_dock_toggle gripper switch value)))
"""


def _world(**extra: dict) -> World:
    objs = {
        "left_gripper": {"arm": "left", "gripping": "none"},
        "right_gripper": {"arm": "right", "gripping": "none"},
        "table": {"fixed": "true"},
        "bin": {"fixed": "true"},
        "shelf": {"fixed": "true"},
        "cup": {"at": "table", "offset": "true", "color": "blue"},
    }
    for o, props in extra.items():
        objs.setdefault(o, {}).update(props)
    return World(objs)


def _cmd(p: str, arm: str, *args: str) -> Command:
    return Command(p, arm, tuple(args))


def _move(arm: str, obj: str, place: str, offset: str) -> list[Command]:
    return [
        _cmd("move_arm_and_grasp", arm, obj),
        _cmd("move_grasped_object", arm, place, offset),
        _cmd("release", arm),
    ]


@pytest.fixture(scope="module")
def tiny():
    return parse_kb(TINY, "tiny.kb")


def test_a_free_gripper_is_the_one_whose_precondition_holds(tiny):
    # the left gripper holds a ball, so only the right one can grasp; the constraint
    # admits only the bin and offset true
    w = _world(left_gripper={"gripping": "ball"}, ball={"at": "table"})
    assert gtpyhop_plan(parse_explanation("tidy(cup)\n"), tiny, w) == _move(
        "right", "cup", "bin", "true"
    )


def test_a_busy_arm_is_not_used(tiny):
    w = _world(left_gripper={"available": "false"})
    assert gtpyhop_plan(parse_explanation("tidy(cup)\n"), tiny, w) == _move(
        "right", "cup", "bin", "true"
    )


def test_a_schema_whose_constraint_fails_gives_way_to_the_next(tiny):
    # stow puts red things into the bin, anything else onto the shelf: the cup is blue
    trees = parse_explanation("stow(cup)\n")
    assert gtpyhop_plan(trees, tiny, _world()) == _move("left", "cup", "shelf", "true")
    red = _world(cup={"color": "red"})
    assert gtpyhop_plan(trees, tiny, red) == _move("left", "cup", "bin", "true")


def test_an_unordered_group_runs_in_the_order_the_world_allows(tiny):
    # written order: the top block onto the middle one, then the middle one to the
    # shelf -- which the top block now rests on, so it cannot be grasped; the other
    # admissible order runs
    w = _world(top={"at": "table", "offset": "true"}, mid={"at": "table", "offset": "true"})
    assert gtpyhop_plan(parse_explanation("restack(top, mid)\n"), tiny, w) == [
        *_move("left", "mid", "shelf", "true"),
        *_move("left", "top", "mid", "false"),
    ]


def test_the_goal_picks_the_free_switch(tiny):
    # the lock's switch is free; the world lists sw1 first, but the demonstration set
    # sw2, so only sw2 reaches the intention's goal
    text = """lock(cup)
  move_object(cup, slot, false)
    move_arm_and_grasp(right_gripper, cup)
    move_grasped_object(right_gripper, slot, false)
    release(right_gripper)
  press_dock_toggle(right_gripper, sw2, 1.0)
"""
    w = _world(
        slot={"identity": "DockSlot", "capacity": 1},
        sw1={"identity": "DockSwitch", "state": 2.0},
        sw2={"identity": "DockSwitch", "state": 2.0},
    )
    assert gtpyhop_plan(parse_explanation(text), tiny, w) == [
        *_move("left", "cup", "slot", "false"),
        _cmd("press_dock_toggle", "left", "sw2", "1.0"),
    ]


def test_no_plan_is_none_with_the_reasons(tiny):
    w = _world(left_gripper={"available": "false"}, right_gripper={"available": "false"})
    r = gtpyhop_search(parse_explanation("tidy(cup)\n"), tiny, w)
    assert r.steps is None and r.commands is None and not r.exhausted
    assert any("arm is busy" in why for why in r.reasons)
    assert gtpyhop_plan(parse_explanation("tidy(cup)\n"), tiny, w) is None


def test_an_achieved_goal_is_an_empty_plan_and_an_interrupted_one_a_suffix(tiny):
    text = """tidy(cup)
  move_object(cup, bin, true)
    move_arm_and_grasp(right_gripper, cup)
    move_grasped_object(right_gripper, bin, true)
    release(right_gripper)
tidy(mug)
  move_object(mug, bin, true)
    move_arm_and_grasp(right_gripper, mug)
    move_grasped_object(right_gripper, bin, true)
    release(right_gripper)
"""
    trees = parse_explanation(text)
    done = _world(cup={"at": "bin"}, mug={"at": "bin", "offset": "true"})
    r = gtpyhop_search(trees, tiny, done)
    assert r.steps == [] and r.start == 2 and r.searches == 0
    # the cup is in the bin and the mug in the right hand over it: only the mug's
    # move goes on, and its grasp is no step (it is already in that hand)
    half = _world(
        cup={"at": "bin"}, mug={"at": "table", "offset": "true"}, right_gripper={"gripping": "mug"}
    )
    r = gtpyhop_search(trees, tiny, half)
    assert r.start == 1
    assert r.commands == [
        _cmd("move_grasped_object", "right", "bin", "true"),
        _cmd("release", "right"),
    ]


def test_the_budget_is_an_error_not_a_verdict(tiny):
    with pytest.raises(HTNBudgetError, match="one may exist"):
        gtpyhop_plan(parse_explanation("tidy(cup)\n"), tiny, _world(), max_nodes=5)


def test_gtpyhop_global_state_is_left_as_it_was(tiny):
    main = gtpyhop.main
    before = (
        main.current_domain,
        len(main._domains),
        main._current_seek_plan,
        main.verbose,
        main._global_logger,
    )
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert gtpyhop_plan(parse_explanation("tidy(cup)\n"), tiny, _world())
    assert out.getvalue() == ""  # no banner, no verbosity message, no plan printed
    after = (
        main.current_domain,
        len(main._domains),
        main._current_seek_plan,
        main.verbose,
        main._global_logger,
    )
    assert after == before


# ---------------------------------------------------------------------------- the worlds


@pytest.fixture(scope="module")
def everything():
    return all_variations(seed=0)


def test_at_least_300_worlds_for_every_demonstration_and_kind(everything):
    names = [c.name for c, _ in everything]
    assert len(names) == 20 and len(set(names)) == 20  # 11 battery + 9 beyond
    worlds = [w for _, ws in everything for w in ws]
    assert len(worlds) == 20 * PER_DEMO >= 300
    assert {w.kind for w in worlds} == {"original", *KINDS}
    for case, ws in everything:
        keys = [format_world("w", w.world) for w in ws]
        assert len(set(keys)) == len(ws), case.name  # no world twice
        assert ws[0].kind == "original" and ws[0].world.objects == case.world.objects
        assert all(w.label for w in ws)


def test_the_worlds_are_seeded(everything):
    case = everything[0][0]
    again = variations(case, seed=0)
    assert [(w.label, w.world.objects) for w in again] == [
        (w.label, w.world.objects) for w in everything[0][1]
    ]
    other = variations(case, seed=1)
    assert [w.label for w in other] != [w.label for w in again]


def test_each_world_is_a_valid_world_file_and_says_what_changed(everything):
    for case, ws in everything:
        for w in ws:
            _, back = parse_world(format_world("w", w.world), w.name)
            assert back.objects == w.world.objects, w.name
            objs = w.world.objects
            if w.kind == "missing":
                gone = re.match(r"(\S+) is missing", w.label).group(1)
                assert gone in case.world.objects and gone not in objs, w.name
            elif w.kind == "held":
                g, o = re.match(r"(\S+) already holds (\S+)", w.label).groups()
                assert w.world.holding(g) == o, w.name
            elif w.kind == "arm":
                assert any(p.get("available") == "false" for p in objs.values()), w.name
            elif w.kind == "partial":
                k = int(re.match(r"after (\d+) of", w.label).group(1))
                assert objs == simulate(case.world, case.demo.actions[:k]).objects, w.name
            elif w.kind == "drawer":
                d = w.label.split()[0]
                assert w.world.drawer_open(d) != case.world.drawer_open(d), w.name
            elif w.kind == "distractor":
                assert len(objs) > len(case.world.objects), w.name


# ---------------------------------------------------------------------------- the judge
# GTPyhop plans each intention whole, in series; where it finds a plan, plan.py must
# find one that reaches the demonstration's goal in the World simulator; where neither
# does, plan.py says which intention failed (PlanError). Disagreements are collected.

#: disagreements known today: (demo, change) -> the issue that names them (none since
#: plan.py checks its plans against the goal)
KNOWN: dict[tuple[str, str], str] = {}
#: the sample: small enough for CI (about half a minute on 2 shared cores)
SAMPLE = 20


@pytest.fixture(scope="module")
def judged(everything):
    rng = random.Random(36)
    pool = [(c, w) for c, ws in everything for w in ws if w.kind != "original"]
    sample = rng.sample(pool, SAMPLE)
    return [(c, w, compare(c.trees(), c.kb, w.world, c.goal())) for c, w in sample]


def test_in_the_demonstrated_worlds_gtpyhop_plans_every_serial_demo(everything):
    # three demos need both hands at once (demos/README.md): no serial plan exists
    two_handed = {"hands_swap_drives", "hands_clear_and_refill", "hands_three_at_once"}
    for case, _ in everything:
        r = gtpyhop_search(case.trees(), case.kb, case.world)
        if case.name in two_handed:
            assert r.steps is None and not r.exhausted, case.name
            continue
        assert r.steps is not None, (case.name, r.reasons)
        # the plan does the demonstration's work: as many steps, the goal reached
        assert len(r.steps) == len(case.demo.actions), case.name
        assert unmet_goals(simulate(case.world, r.steps), case.goal()) == [], case.name


def test_gtpyhop_plans_reach_the_goal_in_the_simulator(judged):
    planned = [(w, c) for _, w, c in judged if c.reference.steps is not None]
    assert planned  # the sample is not vacuous
    for w, c in planned:
        assert c.reference_unmet == [], (w.name, w.label, c.reference_unmet)


def test_plan_py_agrees_with_gtpyhop_on_the_sample(judged):
    outcomes = {c.outcome for _, _, c in judged}
    assert outcomes <= set(OUTCOMES)
    assert {"both", "neither"} <= outcomes  # the sample has plans and impossible worlds
    report, unknown = [], []
    for case, w, c in judged:
        if c.error is not None:
            # (b) no plan: a named error, the intention first
            assert c.error.intention is not None, w.name
            assert re.match(r"intentions\[\d+\] \w+\(", str(c.error)), str(c.error)
        # (a) where GTPyhop plans, plan.py plans too and its plan reaches the goal; where
        # plan.py's plan misses the goal, or only plan.py plans serially, it is (c) a
        # disagreement: collected, and it fails the test unless it is known
        expected = c.outcome in ("only GTPyhop", "only ours, serial") or bool(c.ours_unmet)
        assert (c.disagreement is not None) == expected, (w.name, c.outcome)
        if c.disagreement is not None:
            report.append(f"{w.name} ({w.label}): {c.disagreement}")
            if (case.name, w.label) not in KNOWN:
                unknown.append(report[-1])
    print("\n".join(["disagreements:", *report] if report else ["no disagreement"]))
    assert unknown == []


def test_plan_py_refuses_where_the_pressed_switch_is_missing():
    # issue 39: plan.py used to lock another switch here, a plan that missed its goal
    case = next(c for c in demo_cases() if c.name == "any_order_replace")
    world = case.world.copy()
    del world.objects["dock-body_8_2"]
    world.objects["dock-body_8_1"].pop("switch")
    c = compare(case.trees(), case.kb, world, case.goal())
    # the goal needs the switch: GTPyhop knows at once that no plan exists
    assert c.reference.steps is None and c.reference.nodes == 0
    assert "dock-body_8_2" in c.reference.reasons[0]
    assert c.ours is None, c.ours_unmet
    assert isinstance(c.error, PlanError) and c.error.intention is not None


@pytest.fixture(scope="module")
def quick_result(tmp_path_factory):
    """benchmarks/imitation.py --quick (4 worlds a demo, 80 worlds: GTPyhop, plan.py and
    the machine's planner on each), run once for the tests that read its result."""
    out = tmp_path_factory.mktemp("imitation")
    sys.path.insert(0, str(BENCHMARKS))
    import imitation as bench

    with contextlib.redirect_stdout(io.StringIO()):
        assert bench.main(["--quick", "--out", str(out)]) == 0
    return out, (out / "imitation.md").read_text()


def test_the_benchmark_writes_its_table_for_the_demonstrated_worlds(quick_result):
    # the 20 demonstrated worlds (each demo's first): 17 serial demos both plan, the 3
    # that need two hands at once only plan.py plans
    out, text = quick_result
    assert "| original | 20 | 17 | 3 | 0 | 0 | 0 | 0 | 0 |" in text
    assert "## Disagreements\n\nNone." in text
    assert "Settings: seed 0; 4 worlds a demonstration;" in text
    assert (out / "imitation.png").stat().st_size > 0


def _row(text: str, section: str, name: str) -> list[str]:
    """The cells of the row `name` in the first table after the heading `section`."""
    part = text[text.index(section) :]
    line = next(ln for ln in part.splitlines() if ln.startswith(f"| {name} |"))
    return [c.strip() for c in line.strip("|").split("|")]


def test_the_machine_section_has_no_miss(quick_result):
    _, text = quick_result
    assert "## The machine's planner" in text
    cells = _row(text, "## The machine's planner", "**all**")
    worlds, reached, no_plan, misses, disagree, limit = (int(c) for c in cells[1:7])
    assert worlds == 80
    # every world has a verdict: reached, a named no-plan, or a miss -- and no miss
    assert reached + no_plan + misses == worlds
    assert misses == 0
    assert reached > 0 and no_plan > 0
    # every disagreement with GTPyhop is the known limit (bare primitives on top)
    assert disagree == limit
    other = text[text.index("### Other disagreements and misses") :]
    assert other.split("###")[1].rstrip().endswith("*none*: no plan).\n\nNone."), other[:600]


def test_the_machine_plans_the_serial_demonstrations_in_their_own_worlds(quick_result):
    # the battery's demonstrations and the beyond ones the fixed order explains whole:
    # the machine's plan reaches the goal in the demonstrated world, at a planning cost
    _, text = quick_result
    section = "### Explaining and planning the demonstrated world"
    for demo in ("ai", "il", "um", "remove_red_drive_1", "any_order_replace"):
        cells = _row(text, section, demo)
        assert cells[-1] == "reached", (demo, cells)
        assert int(cells[2].replace(",", "")) > 0 and int(cells[4]) > 0
    # the known limit: a two-handed demonstration has no plan on the machine, named
    assert _row(text, section, "hands_two_towers")[-1] == "no plan"
    ratio = re.search(r"with one \(median planning timesteps\): ([\d.]+)x", text)
    assert ratio is not None and float(ratio.group(1)) > 0
    # --quick plans each known-limit demonstration's first world again from the
    # interleaved explanation: the 8 demonstrations of the known limit, one world each
    again = _row(text, "#### The same worlds from the interleaved explanation", "**all**")
    assert int(again[1]) == len(re.findall(r"\| yes \|\n", text)) == 8
