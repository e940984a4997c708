"""What the ROS 1 integration tests share (tests/test_ros_*.py): one roscore on loopback
(a free port) for the whole session, the simulated Baxter and the bridge started with
rosrun in the /neuroceril namespace, the test process as a node with a demo streamer and
a real actionlib SimpleActionClient, and helpers.  Importing it skips the importing
module when ROS is not there.

Needs ROS 1 (Debian's packages), the catkin workspace build/ros/ws and an interpreter that
imports rospy, neuroceril and neuroceril_cpp: scripts/install.sh sets all of it up and
scripts/test.sh runs the ROS tests with build/ros/venv/bin/python.  Anywhere else they
skip.  The test modules import the fixtures (ros, kb, nodes_alive) from here, so the
session has one graph (rospy joins one master per process).
"""

from __future__ import annotations

import os
import pkgutil
import shutil
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
WS = REPO / "build" / "ros" / "ws"
SETUP = WS / "devel" / "setup.bash"

if shutil.which("roscore") is None or shutil.which("rosrun") is None:
    pytest.skip("ROS 1 is not installed (scripts/install.sh installs it)", allow_module_level=True)
if not SETUP.is_file():
    pytest.skip(
        f"catkin workspace not built ({SETUP} missing; run scripts/install.sh)",
        allow_module_level=True,
    )
try:
    import rospy  # noqa: F401
except ImportError:
    pytest.skip(
        f"rospy is not importable by {sys.executable}; scripts/test.sh runs this file "
        "with build/ros/venv/bin/python",
        allow_module_level=True,
    )
pytest.importorskip("neuroceril_cpp")

import neuroceril  # noqa: E402

# The catkin way: `neuroceril` is one namespace of the library, the ROS nodes (ros/src) and
# the generated messages (the workspace's devel space).
neuroceril.__path__.append(str(REPO / "ros" / "src" / "neuroceril"))
from neuroceril.ros.harness import RosGraph, free_port, sourced_env  # noqa: E402

for _p in reversed(sourced_env(SETUP).get("PYTHONPATH", "").split(os.pathsep)):
    if _p and _p not in sys.path:
        sys.path.insert(1, _p)
neuroceril.__path__ = pkgutil.extend_path(neuroceril.__path__, "neuroceril")

import actionlib  # noqa: E402
import rosgraph  # noqa: E402
import rospy  # noqa: E402, F811
from actionlib_msgs.msg import GoalStatus  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from neuroceril import msg as types  # noqa: E402
from neuroceril import srv  # noqa: E402
from neuroceril.formats.data import demo_path, kb_path, list_demos  # noqa: E402
from neuroceril.formats.demo import load_demo  # noqa: E402
from neuroceril.formats.explanation import format_explanation  # noqa: E402
from neuroceril.formats.kb import load_kb  # noqa: E402
from neuroceril.inference.infer import explain  # noqa: E402
from neuroceril.robot.world import World, goal_of, load_world, unmet_goals, world_for_demo  # noqa: E402
from neuroceril.ros.convert import (  # noqa: E402
    action_to_msg,
    objects_from_msgs,
    objects_to_msgs,
    shorten,
)
from neuroceril.ros.master import MasterWatch  # noqa: E402
from neuroceril.ros.streamer import DemoStreamer, ExecuteClient, StreamError  # noqa: E402

# what the test modules take from here (besides the fixtures)
__all__ = [
    "BATTERY",
    "DOCK",
    "NS",
    "SETUP",
    "TIMEOUT",
    "DemoStreamer",
    "ExecuteClient",
    "GoalStatus",
    "StreamError",
    "World",
    "action",
    "bridge_with",
    "action_to_msg",
    "actionlib",
    "demo_labels",
    "demo_path",
    "demo_world",
    "explain",
    "format_explanation",
    "free_port",
    "goal_of",
    "kb",
    "kb_path",
    "labels",
    "load_demo",
    "load_kb",
    "nodes_alive",
    "objects_from_msgs",
    "objects_to_msgs",
    "ros",
    "rosgraph",
    "rospy",
    "shorten",
    "sourced_env",
    "srv",
    "types",
    "unmet_goals",
]

BATTERY = list_demos()
DOCK = [n for n in BATTERY if (REPO / "ros" / "worlds" / f"{n}.world").is_file()]
TIMEOUT = 1.0  # the bridge's command timeout in these tests (seconds)
NS = "/neuroceril"
BRIDGE_PARAMS = {
    "command_timeout": TIMEOUT,
    "command_retries": 2,
    "retry_backoff": 0.1,
    "retry_backoff_max": 0.1,
    "master_check_period": 0.3,
    "diagnostic_period": 0.2,
}


def demo_world(name: str) -> World:
    demo = load_demo(demo_path(name))
    wf = REPO / "ros" / "worlds" / f"{name}.world"
    return world_for_demo(demo, load_world(wf)[1] if wf.is_file() else None)


def demo_labels(name: str) -> list[str]:
    """The demonstration's actions as the commands the same world should produce."""
    world = demo_world(name)
    out = []
    for a in load_demo(demo_path(name)).actions:
        args = ", ".join(str(x) for x in a.args[1:])
        out.append(f"{a.type}[{world.arm_of(str(a.args[0]))}]({args})")
    return out


def labels(commands) -> list[str]:
    return [f"{c.primitive}[{c.arm}]({', '.join(c.args)})" for c in commands]


class Result:
    """An ExecutePlanResult with its goal's actionlib status (messages have __slots__)."""

    def __init__(self, status: int, result) -> None:
        self.status = status
        self.result = result

    def __getattr__(self, name: str):
        return getattr(self.result, name)


class Ros:
    """A roscore, the simulator and the bridge, as processes; the test process is a node."""

    def __init__(self, logdir: Path) -> None:
        self.graph = RosGraph(SETUP, logdir)
        self.logdir = logdir
        self.graph.start_master()
        self.graph.node("sim", "baxter_sim.py", ns=NS)
        self.start_bridge()
        rospy.init_node("neuroceril_test", anonymous=True, disable_signals=True)
        self.watch = MasterWatch(0.3)
        self.watch.start()
        self.wait_services()
        self.streamer = DemoStreamer(NS, timeout=60.0)
        self.streamer.wait_connected()
        self.client = ExecuteClient(NS)
        assert self.client.wait_server(30.0), "the execute action server did not appear"
        self.executions: list = []
        rospy.Subscriber(f"{NS}/execution", types.Execution, self.executions.append)
        self.diagnostics: list = []
        rospy.Subscriber("/diagnostics", DiagnosticArray, self.diagnostics.append)

    def start_bridge(self) -> None:
        """Start the bridge (journal: ROS_HOME/neuroceril/neuroceril.bridge.journal)."""
        self.graph.node("bridge", "bridge.py", ns=NS, **BRIDGE_PARAMS)

    @property
    def journal(self) -> Path:
        return Path(self.graph.env["ROS_HOME"]) / "neuroceril" / "neuroceril.bridge.journal"

    def restart_master(self) -> None:
        self.graph.restart_master()

    def wait_services(self, timeout: float = 60.0) -> None:
        for name in ("baxter/command", "baxter/get_state", "baxter/reset", "explain_demo"):
            try:
                rospy.wait_for_service(f"{NS}/{name}", timeout)
            except rospy.ROSException:
                raise RuntimeError(
                    f"service {NS}/{name} did not appear; logs in {self.logdir}"
                ) from None

    def alive(self) -> bool:
        return self.graph.alive("sim", "bridge")

    def close(self) -> None:
        rospy.signal_shutdown("tests done")
        self.graph.close()

    # ------------------------------------------------------------------ helpers
    def reset(
        self,
        world: World | None = None,
        reject=(),
        reply_delay: float = 0.0,
        delayed_replies: int = 0,
        delay_from: int = 0,
    ) -> None:
        res = rospy.ServiceProxy(f"{NS}/baxter/reset", srv.ResetWorld)(
            objects=objects_to_msgs(world.objects, types) if world is not None else [],
            reject=list(reject),
            reply_delay=reply_delay,
            delayed_replies=delayed_replies,
            delay_from=delay_from,
        )
        assert res.ok, res.message

    def world(self) -> tuple[World, int]:
        state = rospy.ServiceProxy(f"{NS}/baxter/get_state", srv.GetWorld)().state
        return World(objects_from_msgs(state.objects)), state.executed

    def execute(self, dry_run: bool = False, **goal):
        """Run an execute goal to its end; return the ExecutePlanResult (its actionlib
        status as .status)."""
        status, result = self.client.run(dry_run=dry_run, timeout=120.0, **goal)
        return Result(status, result)

    def stream(self, name: str, **kw):
        return self.streamer.stream(load_demo(demo_path(name)), **kw)


@contextmanager
def bridge_with(ros: Ros, **params: object) -> Iterator[None]:
    """Run the body with the bridge restarted with ``params`` over the tests' own (its
    journal is the same file), then start it again as it was."""
    ros.graph.kill("bridge")
    try:
        ros.graph.node("bridge", "bridge.py", ns=NS, **{**BRIDGE_PARAMS, **params})
        rospy.wait_for_service(f"{NS}/explain_demo", 60)
        assert ros.client.wait_server(30.0), "the restarted bridge serves no execute action"
        yield
    finally:
        ros.graph.kill("bridge")
        # `_name:=value` stays on the parameter server after the node is gone: the next
        # bridge would read it as its own setting
        for k in params:
            if rospy.has_param(f"{NS}/bridge/{k}"):
                rospy.delete_param(f"{NS}/bridge/{k}")
        ros.start_bridge()
        rospy.wait_for_service(f"{NS}/explain_demo", 60)
        assert ros.client.wait_server(30.0)


_ROS: list[Ros] = []  # the one graph of the session


@pytest.fixture(scope="session")
def ros(tmp_path_factory):
    # Each importing module gets its own copy of this fixture (pytest keys fixtures by the
    # module that holds them), so the graph is a singleton: one roscore, one bridge.
    if not _ROS:
        _ROS.append(Ros(tmp_path_factory.mktemp("ros")))
    yield _ROS[0]
    if _ROS:
        _ROS.pop().close()


@pytest.fixture(scope="session")
def kb():
    return load_kb(kb_path("il"))


@pytest.fixture(autouse=True)
def nodes_alive(request):
    yield
    if "ros" in request.fixturenames:
        r = request.getfixturevalue("ros")
        assert r.alive(), f"a node died; logs in {r.logdir}"


def action(demo: str, index: int, type_: str, *args: str, changes=()) -> object:
    return types.Action(
        demo=demo,
        index=index,
        type=type_,
        args=list(args),
        changes=[types.Change(object=o, property=p, value=v) for o, p, v in changes],
    )
