"""ROS 1 integration tests: battery demonstrations streamed to the bridge (in /neuroceril,
on a private roscore), explanations, plans executed through the execute action with a
real actionlib SimpleActionClient, faults, bad input, and a master restart.  The graph
and the helpers are in ros_support.py; restarts of the bridge, parameters and launch
files are in test_ros_recovery.py.
"""

# The fixtures ros and kb come from ros_support and are test parameters by name.
# ruff: noqa: F811

from __future__ import annotations

import time

import pytest
from ros_support import (  # noqa: F401 - fixtures ros, kb, nodes_alive are used by name
    BATTERY,
    DOCK,
    NS,
    TIMEOUT,
    GoalStatus,
    World,
    action,
    action_to_msg,
    actionlib,
    bridge_with,
    demo_labels,
    demo_path,
    demo_world,
    explain,
    format_explanation,
    goal_of,
    kb,
    kb_path,
    labels,
    load_demo,
    load_kb,
    nodes_alive,
    objects_to_msgs,
    ros,
    rosgraph,
    rospy,
    shorten,
    srv,
    types,
    unmet_goals,
)

# ---------------------------------------------------------------------------- explanation


@pytest.mark.parametrize("name", BATTERY)
def test_streamed_explanation_after_the_last_action_equals_the_offline_one(ros, kb, name):
    demo = load_demo(demo_path(name))
    res = ros.stream(name)
    assert all(a.ok for a in res.acks)
    assert [e.actions for e in res.explanations] == list(range(1, len(demo.actions) + 1))
    offline = explain(demo, kb).trees
    last = res.last
    assert last.text == format_explanation(offline)
    assert list(last.top_level) == [t.label() for t in offline]
    # the hierarchy: every observed action is a leaf, in order
    leaves = [n.label for n in last.nodes if n.observed]
    assert leaves == [f"{a.type}({', '.join(map(str, a.args))})" for a in demo.actions]
    assert all(n.parent < i for i, n in enumerate(last.nodes))
    # the whole-demonstration service gives the same explanation
    whole = rospy.ServiceProxy(f"{NS}/explain_demo", srv.ExplainDemo)(path=str(demo_path(name)))
    assert whole.ok and whole.explanation.text == last.text


def test_explain_demo_service_takes_a_message_and_reports_errors(ros, kb):
    demo = load_demo(demo_path("remove_red_drive_1"))
    env = types.Environment(demo="msg", objects=objects_to_msgs(demo.objects, types))
    actions = [action_to_msg(a, "msg", i, types) for i, a in enumerate(demo.actions)]
    call = rospy.ServiceProxy(f"{NS}/explain_demo", srv.ExplainDemo)
    res = call(environment=env, actions=actions)
    assert res.ok and res.explanation.text == format_explanation(explain(demo, kb).trees)
    bad = call(path="/nonexistent/x.demo")
    assert not bad.ok and "x.demo" in bad.error
    actions[4].args = ["right_gripper", "c99"]
    bad = call(environment=env, actions=actions)
    assert not bad.ok and "actions[4].args[1]" in bad.error and "c99" in bad.error


# ---------------------------------------------------------------------------- plans


@pytest.mark.parametrize("name", BATTERY)
def test_plan_in_the_demonstrated_world_imitates_and_reaches_the_goal(ros, name):
    world = demo_world(name)
    ros.reset(world)
    ros.stream(name)
    res = ros.execute()
    assert res.state == "succeeded" and res.status == GoalStatus.SUCCEEDED, res.message
    assert labels(res.commands) == demo_labels(name)
    assert res.done == len(res.commands) and res.failed == -1
    final, executed = ros.world()
    assert executed == len(res.commands)
    assert unmet_goals(final, goal_of(load_demo(demo_path(name)), world)) == []


def _right_arm_busy(w: World) -> World:
    w.objects["right_gripper"]["available"] = "false"
    return w


def _right_hand_full(w: World) -> World:
    w.objects["tool"] = {"identity": "Tool"}
    w.objects["right_gripper"]["gripping"] = "tool"
    return w


def _drawer_open_slot_released(w: World) -> World:
    w.objects["dock-body"]["open"] = "true"
    first = next(o for o, p in w.objects.items() if p.get("identity") == "DockSwitch")
    w.objects[first]["state"] = 2.0
    return w


CHANGES = {
    "right_arm_busy": _right_arm_busy,
    "right_hand_full": _right_hand_full,
    "drawer_open": _drawer_open_slot_released,
}
CASES = [
    (n, c)
    for n in ("remove_red_drive_1", "replace_red_with_spare_1", "swap_red_with_green_1", "il")
    for c in CHANGES
    if c != "drawer_open" or n in DOCK
]


@pytest.mark.parametrize(("name", "change"), CASES)
def test_from_a_changed_initial_state_the_plan_differs_and_reaches_the_goal(ros, name, change):
    demo = load_demo(demo_path(name))
    goal = goal_of(demo, demo_world(name))
    ros.reset(CHANGES[change](demo_world(name)))
    ros.stream(name)
    res = ros.execute()
    assert res.state == "succeeded", res.message
    got = labels(res.commands)
    assert got != demo_labels(name)
    if change != "drawer_open":
        assert all("[left]" in c for c in got)
    else:
        assert len(got) < len(demo_labels(name))
    final, executed = ros.world()
    assert executed == len(got)
    assert unmet_goals(final, goal) == []
    if change == "right_hand_full":
        assert final.holding("right_gripper") == "tool"


def test_end_of_demonstration_with_execute_publishes_the_outcome(ros):
    ros.reset(demo_world("remove_red_drive_2"))
    n = len(ros.executions)
    ros.stream("remove_red_drive_2", execute=True)

    def finished():
        # An earlier test's execution may still be arriving: keep this demo's only.
        return [
            e for e in ros.executions[n:] if e.demo == "remove_red_drive_2" and e.state != "running"
        ]

    end = time.monotonic() + 30
    while time.monotonic() < end and not finished():
        time.sleep(0.05)
    final = finished()
    assert final and final[-1].state == "succeeded", final
    assert final[-1].done == len(final[-1].commands) == 10
    world, _ = ros.world()
    assert (
        unmet_goals(
            world,
            goal_of(load_demo(demo_path("remove_red_drive_2")), demo_world("remove_red_drive_2")),
        )
        == []
    )


def test_an_impossible_plan_is_reported_and_nothing_is_sent(ros):
    w = demo_world("remove_red_drive_1")
    for g in ("left_gripper", "right_gripper"):
        w.objects[g]["available"] = "false"
    ros.reset(w)
    ros.stream("remove_red_drive_1")
    res = ros.execute()
    assert res.state == "failed" and res.status == GoalStatus.ABORTED
    # the machine's named error: the intention, and the precondition that failed
    assert res.message.startswith("no plan for open_dock_drawer(dock-body): ")
    assert "busy" in res.message and res.commands == []
    assert ros.world()[1] == 0


# ---------------------------------------------------------------------------- faults


def test_a_rejected_command_is_replanned_on_the_machine_and_the_replan_reported(ros):
    # ~planner machine (the default): the robot refuses command 3; the machine sees it in
    # the world the robot reports, plans again from there, and the goal is reached
    name = "replace_red_with_spare_1"
    world = demo_world(name)
    ros.reset(world, reject=["#3"])
    ros.stream(name)
    res = ros.execute()
    assert res.state == "succeeded" and res.status == GoalStatus.SUCCEEDED, res.message
    assert "1 replan" in res.message
    fb = [f for _, f in ros.client.feedback]
    outcomes = [(f.index, f.outcome) for f in fb]
    k = outcomes.index((3, "rejected"))
    assert outcomes[k + 1] == (3, "replanned") and "refused" in fb[k + 1].message
    assert fb[k + 1].command.id and fb[k + 1].command.id != fb[k].command.id
    assert outcomes[k + 2] == (3, "accepted") and fb[k + 2].command.id == fb[k + 1].command.id
    # the result lists what ran; the refused command is not among them
    assert res.done == len(res.commands) and res.failed == -1
    final, executed = ros.world()
    assert executed == len(res.commands)
    assert unmet_goals(final, goal_of(load_demo(demo_path(name)), world)) == []


def test_on_the_python_planner_a_rejected_command_aborts_and_a_new_execution_resumes(ros):
    name = "replace_red_with_spare_1"
    world = demo_world(name)
    with bridge_with(ros, planner="python"):
        ros.reset(world, reject=["#3"])
        ros.stream(name)
        res = ros.execute()
        assert res.state == "aborted" and res.status == GoalStatus.ABORTED
        assert res.failed == 3 and res.done == 3
        assert "command 3" in res.message and "rejected" in res.message
        assert "fault injection" in res.message
        assert "replanned" not in [f.outcome for _, f in ros.client.feedback]
        _, executed = ros.world()
        assert executed == 3  # the three before it; nothing after it was sent
        # executing again replans from where the robot stopped and reaches the goal
        again = ros.execute()
        assert again.state == "succeeded", again.message
        assert labels(again.commands) == demo_labels(name)[3:]
        assert len(again.skipped) == 1  # the intention the robot had finished
        final, _ = ros.world()
        assert unmet_goals(final, goal_of(load_demo(demo_path(name)), world)) == []


def test_a_robot_that_keeps_refusing_ends_aborted_after_the_machines_replans(ros):
    name = "remove_red_drive_1"
    world = demo_world(name)
    with bridge_with(ros, max_replans=1):
        ros.reset(world, reject=["release"])
        ros.stream(name)
        res = ros.execute()
        assert res.state == "aborted" and res.status == GoalStatus.ABORTED, res.message
        assert (res.done, res.failed) == (2, 2)
        assert "more than 1 replan(s)" in res.message and "fault injection" in res.message
        fb = [f.outcome for _, f in ros.client.feedback]
        assert fb.count("replanned") == 1 and fb.count("rejected") == 2
        assert ros.world()[1] == 2


def test_a_lost_acknowledgement_is_retried_and_nothing_runs_twice(ros):
    name = "remove_red_drive_1"
    world = demo_world(name)
    ros.reset(world, reply_delay=TIMEOUT * 1.6, delayed_replies=2)
    ros.stream(name)
    res = ros.execute()
    assert res.state == "succeeded", res.message
    first = [f.outcome for _, f in ros.client.feedback if f.index == 0]
    assert first == ["lost", "lost", "duplicate"]  # two replies late, the third a repeat
    final, executed = ros.world()
    assert executed == len(res.commands) == 7
    assert unmet_goals(final, goal_of(load_demo(demo_path(name)), world)) == []


def test_too_many_lost_acknowledgements_fail_the_plan(ros):
    ros.reset(demo_world("remove_red_drive_1"), reply_delay=TIMEOUT * 1.3, delayed_replies=3)
    ros.stream("remove_red_drive_1")
    res = ros.execute()
    assert res.state == "failed" and res.status == GoalStatus.ABORTED
    assert "command 0" in res.message and "no acknowledgement after 3 attempt" in res.message
    assert ros.world()[1] == 1  # executed once, in spite of three sends
    time.sleep(TIMEOUT * 1.5)


# ---------------------------------------------------------------------------- bad input


def test_bad_input_gets_an_error_reply_and_the_bridge_keeps_running(ros):
    s = ros.streamer
    ack, _, _ = s.action_msg(action("never_started", 0, "release", "right_gripper"))
    assert not ack.ok and ack.field == "demo" and "before the initial environment" in ack.error
    demo = load_demo(demo_path("remove_red_drive_1"))
    assert s.environment("bad", demo.objects).ok
    cases = [
        (action("bad", 0, "teleport", "right_gripper"), "type", "unknown action 'teleport'"),
        (action("bad", 0, "move_arm_and_grasp", "right_gripper"), "args", "takes 2 arguments"),
        (action("bad", 0, "move_arm_and_grasp"), "args", "got 0"),
        (action("bad", 0, "move_arm_and_grasp", "right_gripper", "c 4"), "args[1]", "malformed"),
        (action("bad", 0, "move_arm_and_grasp", "right_gripper", ""), "args[1]", "empty"),
        (
            action("bad", 0, "move_arm_and_grasp", "right_gripper", "c9"),
            "args[1]",
            "unknown object 'c9'",
        ),
        (
            action("bad", 0, "release", "right_gripper", changes=[("ghost", "gripping", "none")]),
            "changes[0].object",
            "ghost",
        ),
        (
            action("bad", 0, "release", "right_gripper", changes=[("c4", "", "x")]),
            "changes[0].property",
            "empty property name",
        ),
        (action("bad", 3, "release", "right_gripper"), "index", "expected action 0"),
        (action("", 0, "release", "right_gripper"), "demo", "before the initial environment"),
    ]
    for m, field, text in cases:
        ack, expl, _ = s.action_msg(m)
        assert not ack.ok and expl is None, (field, ack)
        assert ack.field == field and text in ack.error, (field, ack.field, ack.error)
    bad_env = types.Environment(demo="bad2", objects=[types.Object(id="a"), types.Object(id="a")])
    ack = s.send(s.env_pub, bad_env, "environment", "bad2", -1, False)[0]
    assert not ack.ok and "duplicate object 'a'" in ack.error
    # the same demonstration still streams and explains correctly afterwards
    a0 = demo.actions[0]
    ack, expl, _ = s.action_msg(action_to_msg(a0, "bad", 0, types))
    assert ack.ok and expl.actions == 1
    assert ros.alive()
    res = ros.stream("remove_red_drive_1")
    assert res.last.top_level[-1] == "discard_object(c4)"


# ---------------------------------------------------------------------------- the action


def test_the_action_reports_every_command_and_its_outcome(ros):
    name = "remove_red_drive_1"
    ros.reset(demo_world(name))
    ros.stream(name)
    res = ros.execute()
    assert res.status == GoalStatus.SUCCEEDED and res.state == "succeeded"
    fb = [f for _, f in ros.client.feedback]
    assert [(f.index, f.total, f.outcome, f.attempt) for f in fb] == [
        (i, 7, "accepted", 1) for i in range(7)
    ]
    assert labels([f.command for f in fb]) == labels(res.commands) == demo_labels(name)
    assert all(f.message.startswith("executed ") for f in fb)
    assert res.demo == name and res.skipped == []


def test_a_dry_run_plans_and_sends_nothing(ros):
    name = "remove_red_drive_2"
    ros.reset(demo_world(name))
    ros.stream(name)
    res = ros.execute(dry_run=True)
    assert res.status == GoalStatus.SUCCEEDED and res.state == "planned"
    assert labels(res.commands) == demo_labels(name)
    assert ros.world()[1] == 0 and ros.client.feedback == []


def test_cancel_stops_within_100_ms_of_the_ack_of_the_command_in_flight(ros):
    name = "replace_red_with_spare_1"
    ros.reset(demo_world(name), reply_delay=0.6, delayed_replies=99)  # each ack 0.6 s late
    ros.stream(name)
    acked = []
    ros.client.send(lambda fb: acked.append((time.perf_counter(), fb)), command_timeout=3.0)
    end = time.monotonic() + 30
    while not acked and time.monotonic() < end:
        time.sleep(0.01)
    assert acked and acked[0][1].index == 0
    end = time.monotonic() + 10
    while ros.world()[1] < 2 and time.monotonic() < end:  # the robot has command 1
        time.sleep(0.01)
    # command 1 is in flight (its ack up to 0.6 s away): cancel, twice (idempotent)
    ros.client.client.cancel_goal()
    ros.client.client.cancel_goal()
    status, res = ros.client.result(30.0)
    t_result = time.perf_counter()
    assert status == GoalStatus.PREEMPTED and res.state == "preempted"
    assert res.done == 2 and res.failed == -1 and "cancelled after command 1" in res.message
    t_ack = acked[-1][0]
    assert acked[-1][1].index == 1 and acked[-1][1].outcome == "accepted"
    assert t_result - t_ack < 0.1, f"result {1000 * (t_result - t_ack):.0f} ms after the ack"
    time.sleep(1.0)
    assert ros.world()[1] == 2  # command 1 finished, nothing after it was sent
    # cancelling a finished goal changes nothing; the next goal resumes from there
    ros.client.client.cancel_all_goals()
    here, _ = ros.world()
    ros.reset(here)
    again = ros.execute()
    assert again.state == "succeeded" and len(again.commands) <= len(demo_labels(name)) - 2
    final, _ = ros.world()
    assert unmet_goals(final, goal_of(load_demo(demo_path(name)), demo_world(name))) == []


def test_a_goal_while_one_runs_is_rejected_and_the_first_goes_on(ros):
    name = "remove_red_drive_1"
    ros.reset(demo_world(name), reply_delay=0.3, delayed_replies=99)
    ros.stream(name)
    ros.client.send(command_timeout=3.0)
    second = actionlib.SimpleActionClient(f"{NS}/execute", types.ExecutePlanAction)
    assert second.wait_for_server(rospy.Duration(10))
    time.sleep(0.5)
    second.send_goal(types.ExecutePlanGoal(command_retries=-1))
    assert second.wait_for_result(rospy.Duration(10))
    assert second.get_state() == GoalStatus.REJECTED
    assert "already running" in second.get_result().message
    status, res = ros.client.result(60.0)
    assert status == GoalStatus.SUCCEEDED and res.done == 7


@pytest.mark.parametrize(
    ("goal", "text"),
    [
        ({"demo": "some_other_demo"}, "goal.demo: 'some_other_demo' is not the current"),
        ({"command_timeout": -1.0}, "goal.command_timeout: must be >= 0"),
        ({"command_retries": -2}, "goal.command_retries: must be >= -1"),
    ],
)
def test_a_bad_goal_is_rejected_with_the_field(ros, goal, text):
    ros.stream("remove_red_drive_1")
    res = ros.execute(**goal)
    assert res.status == GoalStatus.REJECTED and res.state == "rejected"
    assert res.message.startswith(text), res.message


# ---------------------------------------------------------------------------- any state


def test_at_the_goal_a_second_execution_succeeds_with_no_command(ros):
    name = "replace_red_with_spare_1"
    ros.reset(demo_world(name))
    ros.stream(name)
    assert ros.execute().state == "succeeded"
    done = ros.world()[1]
    again = ros.execute()
    assert again.status == GoalStatus.SUCCEEDED and again.state == "succeeded"
    assert again.commands == [] and "0 commands" in again.message
    assert ros.world()[1] == done
    assert again.skipped == []  # the machine plans for the goal; it names no skips


def test_after_a_hung_simulator_the_robot_holding_c1_finishes_the_job(ros):
    name = "swap_red_with_green_1"
    world = demo_world(name)
    k = next(i for i, c in enumerate(demo_labels(name)) if c.endswith("grasp[right](c1)"))
    # from command k on the replies hang past every retry: the grasp runs, no ack comes
    ros.reset(world, reply_delay=TIMEOUT * 1.5, delayed_replies=3, delay_from=k)
    ros.stream(name)
    res = ros.execute()
    assert res.state == "failed" and res.failed == k and res.done == k
    here, _ = ros.world()
    assert here.holding("right_gripper") == "c1"
    time.sleep(TIMEOUT * 1.5)
    again = ros.execute()
    assert again.state == "succeeded", again.message
    assert labels(again.commands) == demo_labels(name)[k + 1 :]
    final, _ = ros.world()
    assert unmet_goals(final, goal_of(load_demo(demo_path(name)), world)) == []


# ---------------------------------------------------------------------------- input checks


def test_an_action_of_the_wrong_kinds_is_refused_and_changes_nothing(ros, kb):
    name = "swap_red_with_green_1"
    demo = load_demo(demo_path(name))
    s = ros.streamer
    assert s.environment(name, demo.objects).ok
    for i, a in enumerate(demo.actions[:3]):
        assert s.action_msg(action_to_msg(a, name, i, types))[0].ok
    for args, field, text in [
        (["c1", "right_gripper"], "args[0]", "'c1' is a Cartridge, not a gripper"),
        (["right_gripper", "true"], "args[1]", "'true' is a flag, not an object"),
    ]:
        ack, expl, _ = s.action_msg(action(name, 3, "move_arm_and_grasp", *args))
        assert not ack.ok and expl is None and ack.field == field and text in ack.error
        assert ack.next_index == 3
    res = s.stream(demo, name, start=3, environment=False)
    assert res.last.text == format_explanation(explain(demo, kb).trees)


def test_a_resent_action_is_a_duplicate_and_changes_nothing(ros, kb):
    name = "remove_red_drive_1"
    demo = load_demo(demo_path(name))
    s = ros.streamer
    assert s.environment(name, demo.objects).ok
    msgs = [action_to_msg(a, name, i, types) for i, a in enumerate(demo.actions)]
    for m in msgs[:4]:
        assert s.action_msg(m)[0].ok
    ack, expl, _ = s.action_msg(msgs[3])
    assert ack.ok and ack.duplicate and ack.next_index == 4 and expl.actions == 4
    ack, expl, _ = s.action_msg(msgs[1])
    assert ack.ok and ack.duplicate and expl is None
    other = action_to_msg(demo.actions[2], name, 1, types)
    ack, _, _ = s.action_msg(other)
    assert not ack.ok and ack.field == "index"
    assert "action 1 was already acknowledged as 'move_grasped_object(" in ack.error
    res = s.stream(demo, name, start=4, environment=False)
    assert res.last.text == format_explanation(explain(demo, kb).trees)


def test_huge_messages_are_refused_at_once_and_quoted_short(ros):
    s = ros.streamer
    big = types.Environment(
        demo="big", stream_id="b", objects=[types.Object(id=f"o{i}") for i in range(20_000)]
    )
    t0 = time.perf_counter()
    ack = s.send(s.env_pub, big, "environment", "big", -1, False)[0]
    assert time.perf_counter() - t0 < 3.0
    assert not ack.ok and ack.field == "objects" and "~max_objects" in ack.error
    name = "n" * 1_000_000
    long = types.Environment(demo=name, stream_id="l", objects=[])
    # the Ack carries the name shortened, as the error quotes it
    ack = s.send(s.env_pub, long, "environment", shorten(name), -1, False)[0]
    assert not ack.ok and ack.field == "demo" and len(ack.error) < 150
    assert "1000000 characters" in ack.error
    assert ros.alive()


def test_diagnostics_report_backend_actions_latency_and_execution(ros):
    name = "remove_red_drive_1"
    ros.reset(demo_world(name))
    ros.stream(name)
    ros.execute()
    since = len(ros.diagnostics)
    end = time.monotonic() + 10
    while len(ros.diagnostics) < since + 2 and time.monotonic() < end:
        time.sleep(0.05)
    names = [x.name for x in ros.diagnostics[-1].status]
    found = [x for x in ros.diagnostics[-1].status if x.name == "neuroceril/bridge: bridge"]
    assert len(found) == 1, names
    st = found[0]
    values = {kv.key: kv.value for kv in st.values}
    assert st.level == 0 and st.hardware_id == "neuroceril"
    assert values["backend"] == "emulated" and values["demo"] == name
    assert values["actions explained"] == "7" and values["execution state"] == "succeeded"
    assert float(values["last latency (ms)"]) > 0
    assert int(values["executions"]) >= 1 and int(values["refused messages"]) >= 0
    assert values["planner"] == "machine" and int(values["replans"]) >= 0


# ---------------------------------------------------------------------------- master restart


def test_a_restarted_master_is_rejoined_by_the_bridge_and_the_simulator(ros):
    """Last in this file: after the master restarts, the nodes register again (new nodes
    find them), and streaming, explaining and executing work as before."""
    old = rosgraph.Master("/probe").getPid()
    ros.restart_master()
    assert rosgraph.Master("/probe").getPid() != old
    ros.wait_services(30.0)
    master = rosgraph.Master("/probe")
    end = time.monotonic() + 30
    while time.monotonic() < end:
        pubs, subs, _ = master.getSystemState()
        pub = dict((t, n) for t, n in pubs)
        sub = dict((t, n) for t, n in subs)
        if (
            f"{NS}/explanation" in pub
            and f"{NS}/demo/action" in sub
            and f"{NS}/baxter/state" in pub
            and f"{NS}/execute/goal" in sub
        ):
            break
        time.sleep(0.1)
    else:
        raise AssertionError("the bridge's topics were not registered again")
    name = "replace_red_with_green_1"
    world = demo_world(name)
    ros.reset(world)
    res = ros.stream(name)
    assert res.last.text == format_explanation(
        explain(load_demo(demo_path(name)), load_kb(kb_path("il"))).trees
    )
    out = ros.execute()
    assert out.state == "succeeded", out.message
    final, _ = ros.world()
    assert unmet_goals(final, goal_of(load_demo(demo_path(name)), world)) == []
