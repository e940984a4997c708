"""The simulated Baxter: a command server with two arms and a world state.

Services (names relative to the node's namespace):

* ``baxter/command`` (neuroceril/BaxterCommand) -- execute one command. The world's
  preconditions (python/neuroceril/robot/world.py) decide acceptance; a rejected command
  changes nothing. Every command id is executed at most once: a repeated id gets the
  first outcome again, with ``duplicate`` true.
* ``baxter/get_state`` (neuroceril/GetWorld) -- the current world.
* ``baxter/reset`` (neuroceril/ResetWorld) -- a new world and fault injection (tests).

Topic ``baxter/state`` (neuroceril/WorldState, latched): the world after every change.

Parameters (validated at start; a bad one is FATAL, exit status 2): ``~world`` a .world
file (``auto``: ``worlds/<demo>.world`` when it exists), ``~demo`` a .demo file or a
bundled demo name (the world deduced from it, with the world file laid over it); neither:
a bare world with a left and a right gripper. ``~reject`` (list), ``~reply_delay``,
``~delayed_replies``: fault injection as in ResetWorld.  Every command is logged with its
outcome.
"""

from __future__ import annotations

import threading
import time
from pathlib import Path
from typing import Any

import rospy

from neuroceril import msg as types
from neuroceril import srv
from neuroceril.formats.errors import FormatError, InputError
from neuroceril.robot.primitives import apply
from neuroceril.robot.world import Rejected, World, load_world, world_for_demo

from .closing import publish
from .convert import command_from_msg, objects_from_msgs, objects_to_msgs
from .demos import load_named_demo
from .master import MasterWatch
from .params import ParamError, sim_settings

__all__ = ["BaxterSim", "initial_world", "main"]


def worlds_dir() -> Path:
    """Return the package's worlds/ folder (source tree, or install space via rospkg)."""
    here = Path(__file__).resolve().parents[3] / "worlds"
    if here.is_dir():
        return here
    import rospkg

    return Path(rospkg.RosPack().get_path("neuroceril")) / "worlds"


def initial_world(world_file: str, demo: str) -> World:
    """Take the ~world and ~demo parameters; return the starting world. With only a demo,
    ``worlds/<demo name>.world`` is used when it exists. Raises ValueError (a bad demo),
    OSError or FormatError (a bad world file)."""
    if demo:
        loaded = load_named_demo(demo)
        if not world_file and (worlds_dir() / f"{loaded.name}.world").is_file():
            world_file = str(worlds_dir() / f"{loaded.name}.world")
        desc = load_world(world_file)[1] if world_file else None
        return world_for_demo(loaded, desc)
    desc = load_world(world_file)[1] if world_file else None
    if desc is not None:
        return desc
    return World(
        {
            "left_gripper": {"arm": "left", "gripping": "none"},
            "right_gripper": {"arm": "right", "gripping": "none"},
        }
    )


class BaxterSim:
    """The simulator node's state and handlers (see the module docstring)."""

    def __init__(
        self,
        world: World,
        reject: list[str] | None = None,
        reply_delay: float = 0.0,
        delayed_replies: int = 0,
    ) -> None:
        self.lock = threading.Lock()
        self.initial = world.copy()
        self.world = world.copy()
        self.executed = 0
        self.outcomes: dict[str, tuple[bool, str]] = {}
        self.received = 0
        self.reject = list(reject or [])
        self.reply_delay = reply_delay
        self.delayed_replies = delayed_replies
        self.delay_from = 0
        self.state_pub = rospy.Publisher(
            "baxter/state", types.WorldState, queue_size=10, latch=True
        )
        rospy.Service("baxter/command", srv.BaxterCommand, self.on_command)
        rospy.Service("baxter/get_state", srv.GetWorld, self.on_get_state)
        rospy.Service("baxter/reset", srv.ResetWorld, self.on_reset)
        self.publish()

    def state_msg(self) -> Any:
        m = types.WorldState()
        m.header.stamp = rospy.Time.now()
        m.executed = self.executed
        m.objects = objects_to_msgs(self.world.objects, types)
        return m

    def publish(self) -> None:
        publish(self.state_pub, self.state_msg())

    def on_command(self, req: Any) -> Any:
        c = req.command
        with self.lock:
            delay = 0.0
            if self.delayed_replies > 0 and self.received >= self.delay_from:
                self.delayed_replies -= 1
                delay = self.reply_delay
            if c.id and c.id in self.outcomes:
                ok, message = self.outcomes[c.id]
                duplicate = True
                rospy.loginfo("command %s repeated: answering its first outcome", c.id)
            else:
                duplicate = False
                number = self.received
                self.received += 1
                try:
                    prim, args = command_from_msg(c, self.world)
                    if prim in self.reject or f"#{number}" in self.reject:
                        raise Rejected(prim, args, "rejected by fault injection")
                    self.world = apply(self.world, prim, args)
                    self.executed += 1
                    ok, message = True, f"executed {prim}[{c.arm}]({', '.join(c.args)})"
                    rospy.logdebug("command %s: %s", c.id, message)
                except (Rejected, InputError) as err:
                    ok, message = False, str(err)
                    rospy.logwarn("command %s rejected: %s", c.id, message)
                if c.id:
                    self.outcomes[c.id] = (ok, message)
                if ok:
                    self.publish()
        if delay:
            time.sleep(delay)  # the command ran; only its reply is late
        return srv.BaxterCommandResponse(accepted=ok, duplicate=duplicate, message=message)

    def on_get_state(self, req: Any) -> Any:
        with self.lock:
            return srv.GetWorldResponse(state=self.state_msg())

    def on_reset(self, req: Any) -> Any:
        try:
            objects = objects_from_msgs(req.objects) if req.objects else None
        except InputError as err:
            return srv.ResetWorldResponse(ok=False, message=str(err))
        with self.lock:
            self.world = World(objects) if objects is not None else self.initial.copy()
            self.executed = 0
            self.received = 0
            self.reject = list(req.reject)
            self.reply_delay = req.reply_delay
            self.delayed_replies = req.delayed_replies
            self.delay_from = req.delay_from
            self.publish()
        return srv.ResetWorldResponse(ok=True, message=f"{len(self.world.objects)} objects")


def main() -> None:
    rospy.init_node("baxter_sim")
    try:
        settings = sim_settings(lambda name, default: rospy.get_param("~" + name, default))
        world = initial_world(settings.world, settings.demo)
    except ParamError as err:
        rospy.logfatal("baxter_sim: bad parameter %s", err)
        raise SystemExit(2) from None
    except (OSError, FormatError, ValueError) as err:
        rospy.logfatal("baxter_sim: cannot load the world: %s", err)
        raise SystemExit(2) from None
    BaxterSim(world, list(settings.reject), settings.reply_delay, settings.delayed_replies)
    MasterWatch(settings.master_check_period).start()
    rospy.loginfo(
        "simulated Baxter ready: %d objects, arms %s", len(world.objects), ", ".join(world.arms())
    )
    rospy.spin()
