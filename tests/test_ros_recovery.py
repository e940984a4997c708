"""ROS 1 integration tests of what happens around the bridge: it is killed (kill -9) and
started again mid-demonstration, a message is sent while it is down, the robot driver
restarts during a plan, the nodes get bad parameters, and the launch files run as a user
runs them.  The graph and helpers are shared with test_ros_bridge.py (ros_support.py).
"""

# The fixtures ros and kb come from ros_support and are test parameters by name.
# ruff: noqa: F811

from __future__ import annotations

import os
import re
import subprocess
import threading
import time
from types import SimpleNamespace

import pytest
from ros_support import (  # noqa: F401 - fixtures ros, kb, nodes_alive are used by name
    NS,
    SETUP,
    DemoStreamer,
    ExecuteClient,
    GoalStatus,
    StreamError,
    action_to_msg,
    actionlib,
    demo_labels,
    demo_path,
    demo_world,
    explain,
    format_explanation,
    free_port,
    goal_of,
    kb,
    load_demo,
    nodes_alive,
    ros,
    rospy,
    sourced_env,
    types,
    unmet_goals,
)


def wait_for(pred, timeout: float, what: str) -> None:
    end = time.monotonic() + timeout
    while not pred():
        if time.monotonic() > end:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.05)


def restart_bridge(ros) -> None:
    """Start the bridge again and wait until it serves (its journal is the same file)."""
    ros.start_bridge()
    rospy.wait_for_service(f"{NS}/explain_demo", 60)
    assert ros.client.wait_server(30.0)


# ---------------------------------------------------------------------------- the journal


def test_killed_mid_demo_the_bridge_resumes_and_an_action_sent_meanwhile_is_delivered(ros, kb):
    name = "replace_red_with_spare_1"
    demo = load_demo(demo_path(name))
    s = ros.streamer
    assert s.environment(name, demo.objects).ok
    for i, a in enumerate(demo.actions[:6]):
        assert s.action_msg(action_to_msg(a, name, i, types))[0].ok
    ros.graph.kill("bridge")  # kill -9: no clean-up
    lines = ros.journal.read_text().splitlines()
    assert len(lines) == 7 and '"kind":"environment"' in lines[0]
    # action 6 is published while the bridge is down; the streamer keeps it until acked
    got: dict = {}
    sender = threading.Thread(
        target=lambda: got.update(r=s.action_msg(action_to_msg(demo.actions[6], name, 6, types)))
    )
    sender.start()
    time.sleep(1.0)
    assert sender.is_alive()  # no acknowledgement while the bridge is down
    restart_bridge(ros)
    sender.join(60)
    ack, expl, _ = got["r"]
    assert ack.ok and not ack.duplicate and expl.actions == 7, ack
    log = ros.graph.log("bridge").read_text()
    assert f"resumed demonstration '{name}' from the journal" in log and "6 actions" in log
    # the rest streams on without resending anything, and the explanation is the offline one
    res = s.stream(demo, name, start=7, environment=False)
    assert all(a.ok and not a.duplicate for a in res.acks)
    assert res.last.text == format_explanation(explain(demo, kb).trees)
    # and the restarted bridge executes it
    ros.reset(demo_world(name))
    out = ros.execute()
    assert out.state == "succeeded" and len(out.commands) == len(demo_labels(name))


def test_an_action_sent_while_the_bridge_stays_down_is_reported_lost(ros):
    name = "remove_red_drive_1"
    demo = load_demo(demo_path(name))
    assert ros.streamer.environment(name, demo.objects).ok
    ros.graph.kill("bridge")
    try:
        short = DemoStreamer(NS, timeout=3.0, resend_after=0.5)
        time.sleep(0.5)  # let it connect to nothing
        with pytest.raises(StreamError) as err:
            short.stream(demo, name, environment=False)
        assert re.search(
            r"no ack of action 0 from the bridge within 3 s \(sent once; "
            r"lost\)",
            str(err.value),
        ), str(err.value)
        assert err.value.streamed.acks == []
    finally:
        restart_bridge(ros)
    # back up: the journal gave it the environment, so the demonstration continues
    res = ros.streamer.stream(demo, name, environment=False)
    assert res.acks[0].ok and res.last.actions == 7


class _End:
    """A stand-in publisher or subscriber whose connection count the test sets."""

    def __init__(self) -> None:
        self.n = 0

    def get_num_connections(self) -> int:
        return self.n


def test_a_message_is_resent_only_once_the_bridges_replies_reach_the_streamer():
    # The race of a restarted bridge, made deterministic: it subscribes to demo/action at
    # once but its acks reach the streamer only 0.4 s later, and an ack published before
    # then is lost.  Resending into that gap would leave only a duplicate ack to receive.
    from neuroceril.ros.streamer import DemoStreamer

    s = DemoStreamer.__new__(DemoStreamer)
    s.timeout, s.resend_after, s.resend_max, s.resent = 5.0, 0.1, 0.1, 0
    s.cond, s.acks, s.explanations = threading.Condition(), [], []
    pub, s.ack_sub, s.expl_sub = _End(), _End(), _End()
    received: list[float] = []

    def bridge_gets_it() -> None:
        received.append(time.monotonic())
        if s.ack_sub.n:
            ack = types.Ack(demo="d", kind="action", index=0, ok=True)
            ack.duplicate = len(received) > 1
            s._on(s.acks)(ack)

    def restart() -> None:
        pub.n = 1
        time.sleep(0.4)
        s.ack_sub.n = s.expl_sub.n = 1

    t0 = time.monotonic()
    threading.Thread(target=restart).start()
    _, ack = s._wait(s.acks, lambda a: a.index == 0, 0, "ack", resend=bridge_gets_it, pub=pub)
    assert ack.ok and not ack.duplicate
    assert len(received) == 1 and received[0] - t0 >= 0.4, received


def test_a_restarted_bridge_with_a_torn_journal_resumes_what_was_acknowledged(ros, kb):
    name = "remove_red_drive_2"
    demo = load_demo(demo_path(name))
    s = ros.streamer
    assert s.environment(name, demo.objects).ok
    for i, a in enumerate(demo.actions[:4]):
        assert s.action_msg(action_to_msg(a, name, i, types))[0].ok
    ros.graph.kill("bridge")
    with open(ros.journal, "a") as fh:
        fh.write('{"kind":"action","index":4,"ty')  # killed while writing
    restart_bridge(ros)
    res = s.stream(demo, name, start=4, environment=False)
    assert res.acks[0].ok and res.last.text == format_explanation(explain(demo, kb).trees)
    assert "a torn last line (never acknowledged)" in ros.graph.log("bridge").read_text()


# ---------------------------------------------------------------------------- the driver


def test_the_default_backoff_waits_for_a_restarting_driver(ros):
    """A second bridge on the default command settings (timeout 5 s, 4 retries from 0.5 s
    doubling to 4 s) executes while the simulator restarts under it."""
    name = "remove_red_drive_1"
    ns2 = "/neuroceril_defaults"
    ros.graph.node(
        "bridge2",
        "bridge.py",
        ns=ns2,
        journal="off",
        command_service=f"{NS}/baxter/command",
        state_service=f"{NS}/baxter/get_state",
        state_topic=f"{NS}/baxter/state",
    )
    try:
        streamer = DemoStreamer(ns2, timeout=60.0)
        streamer.wait_connected(60.0)
        streamer.stream(load_demo(demo_path(name)))
        client = ExecuteClient(ns2)
        assert client.wait_server(30.0)
        ros.reset(demo_world(name))
        time.sleep(0.5)  # bridge2 has the world from the latched state topic
        ros.graph.stop("sim")
        client.send()
        wait_for(lambda: client.feedback, 10, "a first failed attempt")
        assert client.feedback[0][1].outcome == "lost"
        ros.graph.node("sim", "baxter_sim.py", ns=NS, demo=name)  # back, in the demo's world
        status, res = client.result(60.0)
        assert status == GoalStatus.SUCCEEDED, res.message
        assert res.done == 7
        retried = [f.attempt for _, f in client.feedback if f.index == 0]
        assert retried[-1] > 1 and client.feedback[-1][1].outcome == "accepted"
        final, executed = ros.world()
        assert executed == 7
        assert unmet_goals(final, goal_of(load_demo(demo_path(name)), demo_world(name))) == []
    finally:
        ros.graph.stop("bridge2")
        if not ros.graph.alive("sim"):
            ros.graph.node("sim", "baxter_sim.py", ns=NS)
        rospy.wait_for_service(f"{NS}/baxter/reset", 60)


# ---------------------------------------------------------------------------- parameters


@pytest.mark.parametrize(
    ("script", "params", "text"),
    [
        ("bridge.py", {"command_timeout": -1}, "~command_timeout: must be a number > 0, got -1"),
        ("bridge.py", {"command_retries": -1}, "~command_retries: must be an integer >= 0, got -1"),
        ("bridge.py", {"retry_backoff": "soon"}, "~retry_backoff: must be a number >= 0"),
        ("bridge.py", {"backend": "gpu"}, "~backend: unknown backend 'gpu'"),
        ("bridge.py", {"kb": "nope"}, "~kb: neither a .kb file nor a bundled KB"),
        ("bridge.py", {"max_objects": 0}, "~max_objects: must be an integer >= 1, got 0"),
        ("baxter_sim.py", {"reply_delay": -2}, "~reply_delay: must be a number >= 0"),
        ("baxter_sim.py", {"demo": "nope"}, "unknown demonstration 'nope'"),
    ],
)
def test_a_bad_parameter_is_fatal_names_the_parameter_and_exits_2(ros, script, params, text):
    name = f"bad_{script.split('.')[0]}_{'_'.join(params)}"
    p = ros.graph.node(name, script, ns="/neuroceril_bad", node_name=name, **params)
    p.wait(60)
    log = ros.graph.log(name).read_text()
    assert p.returncode == 2, log
    assert "[FATAL]" in log and text in log, log
    assert "Traceback" not in log


# ---------------------------------------------------------------------------- shutdown


class _ClosingTopic:
    """A publisher whose topic closes as rospy's shutdown flag goes up: the race of a
    thread that checked rospy.is_shutdown() just before the flag, then published."""

    def __init__(self, shutting_down: list[bool]) -> None:
        self.shutting_down = shutting_down

    def publish(self, msg) -> None:
        self.shutting_down[0] = True
        raise rospy.ROSException("publish() to a closed topic")


def _status_tick(server_class, monkeypatch) -> None:
    """One tick of an action server's status timer that meets the shutdown."""
    from neuroceril.ros import closing

    shutting_down = [False]
    # closing's rospy and actionlib's are one module: this patches both
    monkeypatch.setattr(closing.rospy, "is_shutdown", lambda: shutting_down[0])
    server = server_class("race", types.ExecutePlanAction, lambda gh: None, auto_start=False)
    server.status_pub = _ClosingTopic(shutting_down)
    server.started = True
    server.publish_status_async(None)


def test_an_action_servers_status_tick_that_meets_the_shutdown_is_quiet(ros, monkeypatch):
    from neuroceril.ros import closing

    # actionlib's own server raises here: the traceback a launch printed at its end
    with pytest.raises(rospy.ROSException, match="closed topic"):
        _status_tick(actionlib.ActionServer, monkeypatch)
    _status_tick(closing.ActionServer, monkeypatch)


def test_a_failed_publish_is_an_error_unless_the_node_is_shutting_down(ros, monkeypatch):
    from neuroceril.ros import closing

    class Broken:
        def publish(self, msg) -> None:
            raise rospy.ROSException("publish() to an unregistered() handle")

    shutting_down = [False]
    monkeypatch.setattr(closing.rospy, "is_shutdown", lambda: shutting_down[0])
    with pytest.raises(rospy.ROSException, match="unregistered"):
        closing.publish(Broken(), None)
    assert closing.publish(_ClosingTopic(shutting_down), None) is False
    sent: list = []
    topic = SimpleNamespace(publish=sent.append)
    shutting_down[0] = False
    assert closing.publish(topic, 7)
    assert sent == [7]
    shutting_down[0] = True
    assert closing.publish(topic, 8) is False
    assert sent == [7]


# ---------------------------------------------------------------------------- launch files


def roslaunch(*args: str, timeout: float = 120.0) -> subprocess.CompletedProcess:
    """Run roslaunch with its own master on a free port (it starts a roscore)."""
    env = dict(
        sourced_env(SETUP),
        ROS_MASTER_URI=f"http://localhost:{free_port()}",
        ROS_HOSTNAME="localhost",
    )
    env["ROS_LOG_DIR"] = os.environ.get("ROS_LOG_DIR", "/tmp")
    env["ROS_HOME"] = os.environ.get("ROS_HOME", "/tmp")
    out = subprocess.run(
        ["roslaunch", *args],
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
        stdin=subprocess.DEVNULL,
    )
    out.stdout = re.sub(r"\x1b\[[0-9;]*m|\x1b\][^\x07]*\x07", "", out.stdout)
    out.stderr = re.sub(r"\x1b\[[0-9;]*m|\x1b\][^\x07]*\x07", "", out.stderr)
    return out


def test_demo_launch_shows_the_commands_and_ends_cleanly():
    out = roslaunch("neuroceril", "demo.launch", "demo:=remove_red_drive_1")
    text = out.stdout + out.stderr
    assert out.returncode == 0, text
    for i, cmd in enumerate(
        [
            "move_arm_and_grasp[right](dock-body)",
            "move_grasped_object[right](dock-case, true)",
            "release[right]()",
            "press_dock_toggle[right](dock-body_8_2, 2.0)",
            "move_arm_and_grasp[right](c4)",
            "move_grasped_object[right](discard-bin, true)",
            "release[right]()",
        ]
    ):
        assert f"command {i + 1}/7 {cmd}: accepted" in text, text
    assert "execution succeeded: 7 command(s) executed" in text
    assert "REQUIRED process" not in text and "has died" not in text
    tb = text.find("Traceback")
    assert tb < 0, text[max(0, tb - 300) : tb + 1500]


def test_demo_launch_with_a_bad_demo_name_fails_at_once_with_one_line():
    t0 = time.monotonic()
    out = roslaunch("neuroceril", "demo.launch", "demo:=nope", timeout=60)
    assert out.returncode != 0
    assert time.monotonic() - t0 < 30
    errors = [ln for ln in out.stderr.splitlines() if ln.startswith("neuroceril:")]
    assert errors == [errors[0]] and "unknown demonstration 'nope' (bundled: ai, il," in errors[0]
    assert "Traceback" not in out.stdout + out.stderr
    assert "process[" not in out.stdout  # no node was started


@pytest.mark.parametrize("launch", ["demo.launch", "neuroceril.launch"])
def test_every_launch_argument_is_documented_and_optional(launch):
    out = roslaunch("--ros-args", "neuroceril", launch, timeout=60)
    assert out.returncode == 0, out.stderr
    assert "Optional Arguments:" in out.stdout
    assert "undocumented" not in out.stdout and "Required Arguments" not in out.stdout
    assert len(re.findall(r"^  \w+ \(default ", out.stdout, re.M)) >= (
        5 if launch == "demo.launch" else 15
    )


# ---------------------------------------------------------------------------- interleaved


def test_a_bridge_on_the_interleaved_order_explains_two_hands_online_and_executes(ros, kb):
    # issue #13: a two-handed demonstration (demos/beyond/), streamed to a bridge started
    # with ~order interleaved; the streamed explanation is the offline interleaved one (the
    # written tree), and its plan runs in the simulator to the demonstration's goal
    from pathlib import Path

    from neuroceril.formats.explanation import parse_explanation
    from neuroceril.robot.world import load_world, world_for_demo
    from ros_support import bridge_with

    name = "hands_fetch_while_opening"
    beyond = Path(__file__).resolve().parents[1] / "demos" / "beyond"
    demo = load_demo(beyond / f"{name}.demo")
    world = world_for_demo(
        demo,
        load_world(Path(__file__).resolve().parents[1] / "ros" / "worlds" / f"{name}.world")[1],
    )
    written = parse_explanation((beyond / f"{name}.tree").read_text())
    # the bridge's default planner, the machine, explains on this order too and plans
    # from that explanation in its memory
    with bridge_with(ros, order="interleaved"):
        ros.reset(world)
        res = ros.streamer.stream(demo, name)
        assert all(a.ok for a in res.acks)
        assert res.last.text == format_explanation(written)
        assert res.last.text == format_explanation(explain(demo, kb, order="interleaved").trees)
        out = ros.execute()
        assert out.state == "succeeded", out.message
        final, _ = ros.world()
        assert unmet_goals(final, goal_of(demo, world)) == []
