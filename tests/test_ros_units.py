"""The ROS-free parts of the bridge (ros/src/neuroceril/ros): message conversion with its
input checks and limits, command sending with acknowledgement, timeout, retry, backoff,
abort and cancel, the machine planner's watched execution (plan, send, watch, replan)
against a robot made of the World simulator's rules, parameter validation and the
journal.
Messages are stand-ins (SimpleNamespace), so these run without ROS."""

from __future__ import annotations

import re
import threading
import time
from pathlib import Path
from types import SimpleNamespace as NS

import neuroceril
import pytest
from neuroceril.formats.data import demo_path, kb_path
from neuroceril.formats.demo import load_demo
from neuroceril.formats.errors import InputError
from neuroceril.formats.explanation import parse_explanation
from neuroceril.formats.kb import load_kb
from neuroceril.robot.plan import Command

REPO = Path(__file__).resolve().parents[1]
ROS_PKG = REPO / "ros" / "src" / "neuroceril"
if str(ROS_PKG) not in neuroceril.__path__:
    neuroceril.__path__.append(str(ROS_PKG))  # what the catkin namespace does

from neuroceril.robot.world import World  # noqa: E402
from neuroceril.ros.convert import (  # noqa: E402
    Limits,
    action_from_msg,
    action_to_msg,
    command_from_msg,
    command_to_msg,
    demo_from_msgs,
    explanation_nodes,
    objects_from_msgs,
    objects_to_msgs,
    shorten,
)
from neuroceril.ros.journal import Journal, default_path  # noqa: E402
from neuroceril.ros.params import ParamError, bridge_settings, sim_settings  # noqa: E402
from neuroceril.ros.sender import CommandSender, Reply, call_with_timeout  # noqa: E402

TYPES = NS(Object=NS, Property=NS, Action=NS, Change=NS, Command=NS)


@pytest.fixture(scope="module")
def kb():
    return load_kb(kb_path("il"))


def obj(id_, **props):
    return NS(id=id_, properties=[NS(name=k, value=v) for k, v in props.items()])


def act(type_, *args, changes=()):
    return NS(
        type=type_,
        args=list(args),
        changes=[NS(object=o, property=p, value=v) for o, p, v in changes],
    )


# ---------------------------------------------------------------------------- conversion


def test_objects_round_trip_with_typed_values():
    demo = load_demo(demo_path("remove_red_drive_1"))
    msgs = objects_to_msgs({**demo.objects, "s": {"state": 2.0, "n": 3}}, TYPES)
    back = objects_from_msgs(msgs)
    assert back["s"] == {"state": 2.0, "n": 3} and isinstance(back["s"]["state"], float)
    assert {k: v for k, v in back.items() if k != "s"} == demo.objects


@pytest.mark.parametrize(
    ("objects", "field", "text"),
    [
        ([obj("a"), obj("a")], "objects[1].id", "duplicate object 'a'"),
        ([obj("")], "objects[0].id", "bad object id"),
        (
            [NS(id="a", properties=[NS(name="", value="x")])],
            "objects[0].properties[0].name",
            "empty property name",
        ),
        ([obj("a", colour="")], "objects[0].properties[0].value", "empty value"),
        ([obj("a", colour="dark red")], "objects[0].properties[0].value", "malformed"),
        (
            [NS(id="a", properties=[NS(name="p", value="1"), NS(name="p", value="2")])],
            "objects[0].properties[1].name",
            "duplicate property 'p'",
        ),
    ],
)
def test_bad_objects_name_the_field(objects, field, text):
    with pytest.raises(InputError) as err:
        objects_from_msgs(objects)
    assert err.value.field == field and text in err.value.message


def test_actions_are_checked_against_the_environment_and_the_primitives(kb):
    objects = load_demo(demo_path("remove_red_drive_1")).objects
    a = action_from_msg(
        act("press_dock_toggle", "right_gripper", "dock-body_8_2", "2.0"), objects, kb
    )
    assert a.args == ("right_gripper", "dock-body_8_2", 2.0)
    cases = [
        (act("teleport", "right_gripper"), "type", "unknown action"),
        (act("", "right_gripper"), "type", "missing action type"),
        (act("release"), "args", "release takes 1 arguments (gripper), got 0"),
        (act("release", "right_gripper", "c4"), "args", "got 2"),
        (act("move_arm_and_grasp", "right_gripper", "c44"), "args[1]", "unknown object 'c44'"),
        (act("move_arm_and_grasp", "right_gripper", "(c4)"), "args[1]", "malformed"),
        (
            act("release", "right_gripper", changes=[("c4", "gripping", "")]),
            "changes[0].value",
            "empty value",
        ),
    ]
    for m, field, text in cases:
        with pytest.raises(InputError) as err:
            action_from_msg(m, objects, kb)
        assert err.value.field == field and text in err.value.message, (field, err.value)


def test_arguments_of_the_wrong_kind_are_refused_with_the_field(kb):
    objects = load_demo(demo_path("swap_red_with_green_1")).objects
    for m, field, text in [
        (
            act("move_arm_and_grasp", "c1", "right_gripper"),
            "args[0]",
            "'c1' is a Cartridge, not a gripper",
        ),
        (
            act("move_arm_and_grasp", "right_gripper", "true"),
            "args[1]",
            "'true' is a flag, not an object",
        ),
        (act("move_grasped_object", "right_gripper", "dock-case", "2.0"), "args[2]", "not a flag"),
    ]:
        with pytest.raises(InputError) as err:
            action_from_msg(m, objects, kb)
        assert err.value.field == field and text in err.value.message, err.value


def test_sizes_are_bounded_before_anything_is_parsed(kb):
    lim = Limits(objects=10, properties=20, args=4, changes=2, string=50, quote=8)
    many = [obj(f"o{i}") for i in range(20_000)]
    t0 = time.perf_counter()
    with pytest.raises(InputError) as err:
        objects_from_msgs(many, limits=lim)
    assert time.perf_counter() - t0 < 0.05
    assert err.value.field == "objects"
    assert err.value.message == "20000 objects, more than the limit of 10 (~max_objects)"
    with pytest.raises(InputError, match="21 property records.*~max_properties"):
        objects_from_msgs([obj("a", **{f"p{i}": "1" for i in range(21)})], limits=lim)
    objects = load_demo(demo_path("remove_red_drive_1")).objects
    with pytest.raises(InputError, match=r"5 arguments, more than the limit of 4 \(~max_args\)"):
        action_from_msg(act("release", *["right_gripper"] * 5), objects, kb, lim)
    with pytest.raises(InputError, match="3 change records"):
        action_from_msg(
            act("release", "right_gripper", changes=[("c4", "p", "1")] * 3), objects, kb, lim
        )
    with pytest.raises(ValueError, match="Limits.args"):
        Limits(args=0)


@pytest.mark.parametrize("where", ["id", "name", "value", "type", "arg"])
def test_a_huge_string_is_refused_and_quoted_by_a_short_prefix(kb, where):
    huge = "x" * 1_000_000
    objects = load_demo(demo_path("remove_red_drive_1")).objects
    with pytest.raises(InputError) as err:
        if where in ("id", "name", "value"):
            props = {"name": NS(name=huge, value="1"), "value": NS(name="p", value=huge)}
            o = NS(
                id=huge if where == "id" else "a",
                properties=[props[where]] if where != "id" else [],
            )
            objects_from_msgs([o])
        elif where == "type":
            action_from_msg(act(huge), objects, kb)
        else:
            action_from_msg(act("release", huge), objects, kb)
    text = f"{err.value.field}: {err.value.message}"
    assert len(text) < 160 and "1000000 characters" in text and "~max_string" in text, text


def test_shorten_quotes_a_prefix_and_the_length():
    assert shorten("c4") == "'c4'"
    assert shorten("a" * 100, 5) == "'aaaaa'... (100 characters)"
    assert shorten(None) == "'None'"


def test_a_demonstration_from_messages_equals_the_file(kb):
    demo = load_demo(demo_path("replace_red_with_spare_1"))
    env = NS(demo=demo.name, objects=objects_to_msgs(demo.objects, TYPES))
    msgs = [action_to_msg(a, demo.name, i, TYPES) for i, a in enumerate(demo.actions)]
    back = demo_from_msgs(env, msgs, kb)
    assert back.objects == demo.objects and back.actions == demo.actions
    msgs[5].args = ["right_gripper"]
    with pytest.raises(InputError, match=r"actions\[5\]\.args"):
        demo_from_msgs(env, msgs, kb)


def test_explanation_nodes_give_the_hierarchy_with_spans():
    trees = parse_explanation("a(x)\n  p(1)\n  b(y)\n    p(2)\n    p(3)\nq(4)\n")
    nodes = explanation_nodes(trees)
    assert [
        (n["label"], n["parent"], n["depth"], n["start"], n["end"], n["observed"]) for n in nodes
    ] == [
        ("a(x)", -1, 0, 0, 3, False),
        ("p(1)", 0, 1, 0, 1, True),
        ("b(y)", 0, 1, 1, 3, False),
        ("p(2)", 2, 2, 1, 2, True),
        ("p(3)", 2, 2, 2, 3, True),
        ("q(4)", -1, 0, 3, 4, True),
    ]


def test_commands_convert_both_ways():
    w = World({"left_gripper": {"arm": "left", "gripping": "none"}})
    m = command_to_msg("id-1", Command("press_dock_toggle", "left", ("s", "2.0")), TYPES)
    assert command_from_msg(m, w) == ("press_dock_toggle", ("left_gripper", "s", 2.0))
    for change, field in [
        ({"id": ""}, "command.id"),
        ({"primitive": "fly"}, "command.primitive"),
        ({"arm": "middle"}, "command.arm"),
        ({"args": ["s"]}, "command.args"),
    ]:
        bad = NS(**{**vars(m), **change})
        with pytest.raises(InputError) as err:
            command_from_msg(bad, w)
        assert err.value.field == field


# ---------------------------------------------------------------------------- sending


class FakeRobot:
    """Executes each id once; can reject, be slow for the first replies, or be away."""

    def __init__(self, reject=(), slow=0, delay=0.0, away=0):
        self.executed: list[str] = []
        self.seen: dict[str, Reply] = {}
        self.calls = 0
        self.reject, self.slow, self.delay, self.away = set(reject), slow, delay, away
        self.lock = threading.Lock()

    def __call__(self, cid: str) -> Reply:
        with self.lock:
            self.calls += 1
            if self.away > 0:
                self.away -= 1
                raise ConnectionError("service unavailable")
            slow = self.slow > 0
            self.slow -= 1
            if cid in self.seen:
                r = Reply(self.seen[cid].accepted, True, self.seen[cid].message)
            elif cid in self.reject:
                r = self.seen[cid] = Reply(False, False, "gripper full")
            else:
                self.executed.append(cid)
                r = self.seen[cid] = Reply(True)
        if slow:
            time.sleep(self.delay)
        return r


def sender(robot, **kw):
    return CommandSender(robot, timeout=kw.pop("timeout", 0.2), backoff=0.01, **kw)


def test_all_commands_in_order_each_once():
    robot = FakeRobot()
    progress = []
    out = sender(robot, progress=progress.append).send_all(["a", "b", "c"])
    assert out.state == "succeeded" and out.done == 3 and out.failed == -1
    assert robot.executed == ["a", "b", "c"] and progress == [1, 2, 3] and robot.calls == 3


def test_a_rejection_aborts_at_once_and_sends_nothing_more():
    robot = FakeRobot(reject={"b"})
    out = sender(robot, retries=3).send_all(["a", "b", "c"])
    assert out.state == "aborted" and out.done == 1 and out.failed == 1
    assert "command 1 b rejected by the robot: gripper full" in out.message
    assert robot.executed == ["a"] and robot.calls == 2


def test_a_late_acknowledgement_is_retried_with_the_same_id():
    robot = FakeRobot(slow=1, delay=0.5)
    s = sender(robot, retries=2)
    out = s.send_all(["a", "b"])
    assert out.state == "succeeded" and robot.executed == ["a", "b"]
    assert s.attempts == 3  # a twice (same id), b once


def test_no_acknowledgement_within_the_bounded_retries_fails():
    robot = FakeRobot(slow=3, delay=0.5)
    logs = []
    out = sender(robot, retries=2, log=lambda lvl, t: logs.append(lvl)).send_all(["a", "b"])
    assert out.state == "failed" and out.failed == 0 and out.done == 0
    assert "no acknowledgement after 3 attempt(s)" in out.message
    assert robot.executed == ["a"] and "b" not in robot.seen
    assert logs == ["warn", "warn", "warn", "error"]


def test_an_unreachable_robot_is_retried():
    robot = FakeRobot(away=2)
    out = sender(robot, retries=2).send_all(["a"])
    assert out.state == "succeeded" and robot.calls == 3
    out = sender(FakeRobot(away=5), retries=1).send_all(["a"])
    assert out.state == "failed" and "ConnectionError: service unavailable" in out.message


def test_stop_ends_the_execution_and_bad_settings_are_refused():
    out = sender(FakeRobot(), stop=lambda: True).send_all(["a"])
    assert out.state == "failed" and "stopped" in out.message
    with pytest.raises(ValueError, match="timeout"):
        CommandSender(FakeRobot(), timeout=0)
    with pytest.raises(ValueError, match="retries"):
        CommandSender(FakeRobot(), retries=-1)


def test_call_with_timeout():
    assert call_with_timeout(lambda: 7, 1.0) == 7
    with pytest.raises(KeyError):
        call_with_timeout(lambda: {}["x"], 1.0)
    with pytest.raises(TimeoutError, match="0.05 s"):
        call_with_timeout(lambda: time.sleep(0.5), 0.05)


def test_cancel_stops_before_the_next_command_never_inside_one():
    robot = FakeRobot()
    cancelled = threading.Event()
    seen = []

    def attempted(i, cmd, outcome, attempt, message):
        seen.append((i, outcome, attempt))
        cancelled.set()  # the client cancels while command 0 is in flight

    out = sender(robot, attempted=attempted, cancel=cancelled.is_set).send_all(["a", "b", "c"])
    assert out.state == "preempted" and out.done == 1 and out.failed == -1
    assert out.message == "cancelled after command 0 was acknowledged; 2 command(s) not sent"
    assert robot.executed == ["a"] and seen == [(0, "accepted", 1)]
    out = sender(FakeRobot(), cancel=lambda: True).send_all(["a"])
    assert out.state == "preempted" and out.done == 0 and "before command 0" in out.message


def test_every_attempt_is_reported_with_its_outcome():
    robot = FakeRobot(slow=1, delay=0.5, reject={"c"})
    seen = []
    s = sender(robot, retries=2, attempted=lambda i, c, o, n, m: seen.append((i, c, o, n)))
    out = s.send_all(["a", "b", "c", "d"])
    assert out.state == "aborted"
    assert seen == [
        (0, "a", "lost", 1),
        (0, "a", "duplicate", 2),
        (1, "b", "accepted", 1),
        (2, "c", "rejected", 1),
    ]
    seen.clear()
    sender(
        FakeRobot(away=9), retries=1, attempted=lambda i, c, o, n, m: seen.append((o, n))
    ).send_all(["a"])
    assert seen == [("lost", 1), ("failed", 2)]


class Clock:
    """Virtual time: sleep() advances it (the backoff tests take no real time)."""

    def __init__(self):
        self.now = 0.0
        self.waits: list[float] = []

    def sleep(self, s):
        self.waits.append(s)
        self.now += s


def test_retries_back_off_exponentially_up_to_the_maximum():
    clock = Clock()
    s = CommandSender(
        FakeRobot(away=99), timeout=0.2, retries=6, backoff=0.5, backoff_max=4.0, sleep=clock.sleep
    )
    assert s.send_all(["a"]).state == "failed"
    assert clock.waits == [0.5, 1.0, 2.0, 4.0, 4.0, 4.0]
    with pytest.raises(ValueError, match="backoff"):
        CommandSender(FakeRobot(), backoff=2.0, backoff_max=1.0)


def test_the_default_backoff_waits_for_a_driver_restarting_within_a_few_seconds():
    clock = Clock()

    def driver(cid):  # down (connection refused at once) for its first 5 s
        if clock.now < 5.0:
            raise ConnectionError("service unavailable")
        return Reply(True)

    assert CommandSender(driver, sleep=clock.sleep).send_all(["a"]).state == "succeeded"
    # the old setting (2 retries, 0.2 s apart) gave up after 0.4 s
    clock.now = 0.0
    old = CommandSender(driver, retries=2, backoff=0.2, backoff_max=0.2, sleep=clock.sleep)
    assert old.send_all(["a"]).state == "failed"


# ---------------------------------------------------------------------------- parameters


def params(**values):
    return lambda name, default: values.get(name, default)


def test_default_parameters_are_valid(tmp_path, monkeypatch):
    monkeypatch.setenv("ROS_HOME", str(tmp_path))
    s = bridge_settings(params(), "/neuroceril/bridge")
    assert s.backend == "emulated" and s.sizes is None and s.kb_file.name == "il.kb"
    assert (s.command_timeout, s.command_retries, s.retry_backoff, s.retry_backoff_max) == (
        5.0,
        4,
        0.5,
        4.0,
    )
    assert s.journal == tmp_path / "neuroceril" / "neuroceril.bridge.journal"
    assert s.limits == Limits()
    assert (s.order, s.window) == ("fixed", 6)
    inter = bridge_settings(params(order="interleaved", window=9))
    assert (inter.order, inter.window) == ("interleaved", 9)
    # the machine plans by default, on either order (it explains on the bridge's order)
    assert (s.planner, s.max_replans, inter.planner) == ("machine", 8, "machine")
    assert bridge_settings(params(planner="python", max_replans=0)).planner == "python"
    assert bridge_settings(params(journal="off")).journal is None
    assert bridge_settings(params(journal=False)).journal is None  # _journal:=off, as YAML
    got = bridge_settings(
        params(sizes="mem=4096,ns=2048", max_objects=7, journal=str(tmp_path / "j" / "x.journal"))
    )
    assert (got.sizes.mem, got.sizes.ns, got.limits.objects) == (4096, 2048, 7)
    sized = bridge_settings(params(sizes={"mem": "8192", "bctx_lambda": "0.2", "codes": "random"}))
    assert (sized.sizes.mem, sized.sizes.bctx_lambda, sized.sizes.codes) == (8192, 0.2, "random")
    assert got.journal == tmp_path / "j" / "x.journal"


@pytest.mark.parametrize(
    ("values", "text"),
    [
        ({"command_timeout": -1}, "~command_timeout: must be a number > 0, got -1"),
        ({"command_timeout": 0}, "~command_timeout: must be a number > 0, got 0"),
        ({"command_timeout": "abc"}, "~command_timeout: must be a number > 0, got 'abc'"),
        ({"command_timeout": float("nan")}, "~command_timeout: must be a number > 0"),
        ({"command_retries": -1}, "~command_retries: must be an integer >= 0, got -1"),
        ({"command_retries": 1.5}, "~command_retries: must be an integer >= 0, got 1.5"),
        ({"command_retries": True}, "~command_retries: must be an integer >= 0, got True"),
        ({"retry_backoff": -0.1}, "~retry_backoff: must be a number >= 0"),
        ({"retry_backoff": 5.0}, "~retry_backoff_max: must be >= ~retry_backoff (5)"),
        ({"backend": "gpu"}, "~backend: unknown backend 'gpu'"),
        ({"kb": "nope"}, "~kb: neither a .kb file nor a bundled KB (il, unordered): 'nope'"),
        ({"kb": "/nonexistent/x.kb"}, "~kb: no such file"),
        ({"sizes": "mem=lots"}, "~sizes.mem: not a number: 'lots'"),
        ({"sizes": "memory=1"}, "~sizes.memory: unknown size"),
        ({"sizes": "mem=-5"}, "~sizes.mem: must be > 0"),
        ({"seed": -2}, "~seed: must be an integer >= 0"),
        ({"order": "any"}, "~order: unknown order 'any' (fixed, interleaved)"),
        ({"window": 0}, "~window: must be an integer >= 1, got 0"),
        ({"command_service": "bad name!"}, "~command_service: must be a ROS name"),
        ({"state_topic": ""}, "~state_topic: must be a ROS name"),
        ({"max_objects": 0}, "~max_objects: must be an integer >= 1, got 0"),
        ({"max_string": "long"}, "~max_string: must be an integer >= 1"),
        ({"master_check_period": 0}, "~master_check_period: must be a number > 0"),
        ({"diagnostic_period": -1}, "~diagnostic_period: must be a number > 0"),
        ({"journal": "/proc/nope/x.journal"}, "~journal: cannot"),
        ({"planner": "gtpyhop"}, "~planner: unknown planner 'gtpyhop' (machine, python)"),
        ({"planner": 1}, "~planner: unknown planner 1"),
        ({"max_replans": -1}, "~max_replans: must be an integer >= 0, got -1"),
    ],
)
def test_a_bad_parameter_is_named(values, text):
    with pytest.raises(ParamError) as err:
        bridge_settings(params(**values))
    assert str(err.value).startswith(text), str(err.value)


def test_simulator_parameters_are_validated():
    s = sim_settings(params(reject=["#3", "release"], reply_delay=0.5))
    assert s.reject == ("#3", "release") and s.reply_delay == 0.5 and s.world == ""
    for values, text in [
        ({"reject": "release"}, "~reject: must be a list"),
        ({"reject": ["fly"]}, "~reject: 'fly' is neither a primitive"),
        ({"reply_delay": -1}, "~reply_delay: must be a number >= 0"),
        ({"delayed_replies": -1}, "~delayed_replies: must be an integer"),
    ]:
        with pytest.raises(ParamError, match=re.escape(text)):
            sim_settings(params(**values))


# ---------------------------------------------------------------------------- journal


def test_the_journal_gives_back_what_was_acknowledged(tmp_path):
    demo = load_demo(demo_path("replace_red_with_spare_1"))
    j = Journal(tmp_path / "sub" / "b.journal")
    assert j.load() is None
    j.start(demo.name, "s-1", demo.objects)
    for i, a in enumerate(demo.actions[:5]):
        j.append(i, a)
    back = j.load()
    assert (back.demo, back.stream_id, back.objects) == (demo.name, "s-1", demo.objects)
    assert back.actions == demo.actions[:5] and not back.ended and back.problem is None
    assert isinstance(back.actions[3].args[2], float)  # press_dock_toggle's 2.0 stays a float
    j.end()
    assert j.load().ended
    # a new environment replaces the journal
    j.start("other", "s-2", {"a": {"n": 1}})
    assert j.load().actions == [] and j.load().objects == {"a": {"n": 1}}
    assert not (tmp_path / "sub" / "b.journal.tmp").exists()


def test_a_torn_last_line_is_dropped_and_said(tmp_path):
    demo = load_demo(demo_path("remove_red_drive_1"))
    j = Journal(tmp_path / "b.journal")
    j.start(demo.name, "", demo.objects)
    for i, a in enumerate(demo.actions[:3]):
        j.append(i, a)
    text = j.path.read_text()
    j.path.write_text(text[:-15])  # killed while writing action 2
    back = j.load()
    assert back.actions == demo.actions[:2]
    assert "b.journal:4: a torn last line (never acknowledged)" in back.problem
    j.path.write_text(text.replace('"index":1', '"index":7'))
    back = j.load()
    assert back.actions == demo.actions[:1] and "bad record (expected action 1)" in back.problem
    j.path.write_text("{not json\n")
    with pytest.raises(ValueError, match="b.journal:1: bad environment record"):
        j.load()
    bad = j.set_aside("unreadable")
    assert bad.name == "b.journal.bad" and not j.path.exists() and j.load() is None


def test_the_default_journal_is_under_ros_home(monkeypatch, tmp_path):
    monkeypatch.setenv("ROS_HOME", str(tmp_path))
    assert default_path("/neuroceril/bridge") == tmp_path / "neuroceril" / (
        "neuroceril.bridge.journal"
    )
    monkeypatch.delenv("ROS_HOME")
    assert default_path("/b").parent == Path.home() / ".ros" / "neuroceril"


# ---------------------------------------------------------------------------- diagnostics


def test_the_bridge_modules_import_one_way():
    # diagnostics and execution are below the bridge node: they name what they use of it
    # (a callable, the Host protocol) instead of importing it, even for type hints
    from plan_support import import_cycle

    assert import_cycle(ROS_PKG / "ros", "neuroceril.ros") == []


def test_the_diagnostic_status_levels_and_values():
    from neuroceril.ros.diagnostics import status_fields

    info = {
        "backend": "emulated",
        "kb": "il",
        "demo": "d",
        "actions": 5,
        "broken": None,
        "last_latency": 0.0123,
        "last_inference": None,
        "execution": "succeeded",
        "executions": 2,
        "commands_sent": 9,
        "planner": "machine",
        "replans": 3,
        "refused": 1,
        "duplicates": 0,
        "journal": "/tmp/j",
        "restored": "",
    }
    level, message, values = status_fields(info)
    assert level == 0 and message == "5 actions of d explained; execution succeeded"
    got = dict(values)
    assert got["last latency (ms)"] == "12.3" and got["last inference (ms)"] == "-"
    assert got["actions explained"] == "5" and got["execution state"] == "succeeded"
    assert got["journal"] == "/tmp/j" and got["resumed"] == "-"
    assert (got["planner"], got["replans"]) == ("machine", "3")
    assert status_fields({**info, "execution": "aborted"})[:2] == (1, "last execution aborted")
    assert status_fields({**info, "broken": "out of memory"})[:2] == (
        2,
        "inference machine stopped: out of memory",
    )
    assert status_fields({"execution": "idle"})[1] == (
        "waiting for a demonstration; execution idle"
    )


# ---------------------------------------------------------------------------- machine planner


class WorldRobot:
    """A robot made of the World simulator's rules (primitives.apply), answering
    Command messages as baxter_sim does: an id runs at most once; ``reject`` holds
    primitives or ``#N`` (the N-th command received) to refuse; ``after[N](before,
    after)`` returns the world the robot then reports (a failed grasp, someone moving
    something)."""

    def __init__(self, world, reject=(), after=None):
        self.world = world.copy()
        self.reject = set(reject)
        self.after = dict(after or {})
        self.received = []  # (id, primitive, args) of each command run or refused
        self.outcomes = {}

    def call(self, msg):
        from neuroceril.robot.primitives import Rejected, apply

        if msg.id in self.outcomes:
            ok, text = self.outcomes[msg.id]
            return Reply(ok, True, text)
        k = len(self.received)
        prim, args = command_from_msg(msg, self.world)
        self.received.append((msg.id, prim, args))
        try:
            if prim in self.reject or f"#{k}" in self.reject:
                raise Rejected(prim, args, "rejected by fault injection")
            before, self.world = self.world, apply(self.world, prim, args)
            if k in self.after:
                self.world = self.after[k](before, self.world)
            self.outcomes[msg.id] = (True, f"executed {prim}")
        except Rejected as err:
            self.outcomes[msg.id] = (False, str(err))
        ok, text = self.outcomes[msg.id]
        return Reply(ok, False, text)


def demo_and_world(name):
    from neuroceril.robot.world import load_world, world_for_demo

    demo = load_demo(demo_path(name))
    wf = ROS_PKG.parents[1] / "worlds" / f"{name}.world"
    return demo, world_for_demo(demo, load_world(wf)[1] if wf.is_file() else None)


def run_on_machine(name, kb, robot=None, world=None, max_replans=8, cancel=lambda: False):
    """Plan `name` on the machine for the robot's world and run it watched, as the
    bridge's execute does; return (Watched, robot, feedback, demo)."""
    from neuroceril.ros.watched import WatchedRun, plan_on_machine

    demo, start = demo_and_world(name)
    start = world if world is not None else start
    robot = robot or WorldRobot(start)
    feedback = []
    ids = iter(range(10_000))
    imi, steps = plan_on_machine(demo, kb, "emulated", robot.world)
    sender = CommandSender(
        robot.call,
        attempted=lambda i, c, outcome, attempt, msg: feedback.append((i, outcome, c.id, msg)),
        cancel=cancel,
    )
    run = WatchedRun(
        imi,
        sender,
        lambda: robot.world.copy(),
        lambda c: command_to_msg(f"t-{next(ids)}", c, TYPES),
        max_replans=max_replans,
        replanned=lambda i, total, c, text: feedback.append(
            (i, "replanned", c.id if c is not None else None, text)
        ),
    )
    out = run.run(robot.world, run.messages(steps, robot.world))
    return out, robot, feedback, demo


def goal_met(demo, world):
    from neuroceril.robot.world import goal_of, unmet_goals

    return unmet_goals(world, goal_of(demo, demo_and_world(demo.name)[1])) == []


@pytest.mark.parametrize("name", ["remove_red_drive_1", "replace_red_with_spare_1"])
def test_the_machines_plan_for_a_demonstrations_world_reaches_its_goal(kb, name):
    out, robot, feedback, demo = run_on_machine(name, kb)
    assert out.outcome.state == "succeeded" and out.replans == []
    assert out.outcome.done == len(out.commands) == len(robot.received) > 0
    assert [o for _, o, _, _ in feedback] == ["accepted"] * len(robot.received)
    assert goal_met(demo, robot.world)  # judged by the World simulator, not the machine
    assert not goal_met(demo, demo_and_world(name)[1])  # (it did not hold at the start)


def test_a_rejected_command_is_replanned_and_the_replan_reported(kb):
    demo, world = demo_and_world("remove_red_drive_1")
    robot = WorldRobot(world, reject=["#2"])  # the third command received is refused
    out, robot, feedback, _ = run_on_machine("remove_red_drive_1", kb, robot)
    i, outcome, refused_id, _ = feedback[2]
    assert (i, outcome) == (2, "rejected")
    assert feedback[3][:2] == (2, "replanned") and "refused" in feedback[3][3]
    assert out.replans == [feedback[3][3]]
    # the new plan's command 2 is sent under a new id (the robot remembers the refused one)
    assert feedback[4][:2] == (2, "accepted") and feedback[4][2] != refused_id
    assert out.outcome.state == "succeeded" and "1 replan" in out.outcome.message
    assert goal_met(demo, robot.world)
    assert len({r[0] for r in robot.received}) == len(robot.received)


def test_a_grasp_that_failed_is_seen_and_the_machine_grasps_again(kb):
    demo, world = demo_and_world("remove_red_drive_1")
    # the fifth command grasps the drive c4; the robot says it ran, the hand stays empty
    robot = WorldRobot(world, after={4: lambda before, after: before})
    out, robot, feedback, _ = run_on_machine("remove_red_drive_1", kb, robot)
    assert robot.received[4][1:] == ("move_arm_and_grasp", ("right_gripper", "c4"))
    assert len(out.replans) == 1 and [f[1] for f in feedback].count("replanned") == 1
    grasps = [r for r in robot.received if r[1:] == robot.received[4][1:]]
    assert len(grasps) == 2  # grasped again after the replan
    assert out.outcome.state == "succeeded" and goal_met(demo, robot.world)


def test_a_robot_that_keeps_refusing_ends_the_goal_aborted_after_the_replans(kb):
    demo, world = demo_and_world("remove_red_drive_1")
    robot = WorldRobot(world, reject=["release"])
    out, robot, feedback, _ = run_on_machine("remove_red_drive_1", kb, robot, max_replans=2)
    assert (out.outcome.state, out.outcome.done, out.outcome.failed) == ("aborted", 2, 2)
    assert "more than 2 replan(s)" in out.outcome.message
    assert "rejected by fault injection" in out.outcome.message
    assert [f[1] for f in feedback].count("replanned") == 2 and len(out.replans) == 3
    assert not goal_met(demo, robot.world)


def test_no_plan_is_the_machines_named_error_before_and_after_a_replan(kb):
    from neuroceril.robot.plan import PlanError
    from neuroceril.ros.watched import plan_on_machine

    demo, world = demo_and_world("remove_red_drive_1")
    stuck = world.copy()
    stuck.objects["c4"]["fixed"] = "true"
    with pytest.raises(PlanError) as err:
        plan_on_machine(demo, kb, "emulated", stuck)
    assert str(err.value).startswith(
        "no plan for discard_object(c4): move_arm_and_grasp(right_gripper, c4): "
        "c4 is fixed and cannot be grasped"
    )

    def cover(before, after):  # someone puts the discard bin onto the drive meanwhile
        after = after.copy()
        after.objects["discard-bin"]["at"] = "c4"
        return after

    robot = WorldRobot(world, after={0: cover})
    out, robot, feedback, _ = run_on_machine("remove_red_drive_1", kb, robot)
    assert (out.outcome.state, out.outcome.done, out.outcome.failed) == ("failed", 1, -1)
    assert out.outcome.message.startswith("no plan for discard_object(c4): ")
    assert "discard-bin rests on c4" in out.outcome.message
    assert feedback[-1] == (1, "replanned", None, "(seen discard-bin at c4)")
    assert len(robot.received) == 1  # nothing sent after the no-plan


def test_a_cancel_stops_the_watched_run_before_its_next_command(kb):
    sent = []
    out, robot, _, _ = run_on_machine(
        "remove_red_drive_1", kb, cancel=lambda: len(sent) >= 1 or (sent.append(1) and False)
    )
    assert (out.outcome.state, out.outcome.done) == ("preempted", 1)
    assert len(robot.received) == 1 and "6 command(s) not sent" in out.outcome.message
