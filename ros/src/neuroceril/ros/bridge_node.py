"""The bridge node: demonstrations in, explanations out, plans to the robot.

Topics and services (names relative to the node's namespace; ros/README.md has the
table): subscribes ``demo/environment``, ``demo/action``, ``demo/end``; publishes
``demo/ack`` (one Ack per input message), ``explanation`` (latched, after every action)
and ``execution`` (latched); services ``explain_demo`` and ``execute``.  It sends plans to
``~command_service`` and reads the robot's world from ``~state_service`` (falling back to
the latest message on ``~state_topic``).

Parameters: ``~kb`` (a .kb path or a bundled KB name, default ``il``), ``~backend``
(emulated | neural | check), ``~sizes`` (``{mem: 4096, ns: 4096}`` or ``"mem=4096,ns=4096"``;
empty: the machine's default), ``~seed``, ``~command_timeout`` (s), ``~command_retries``,
``~retry_backoff`` (s), ``~master_check_period`` (s).

Bad input never stops the node: it is logged and answered with an Ack whose ``ok`` is
false and whose ``field``/``error`` say what was wrong.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import rospy

from neuroceril import msg as types
from neuroceril import srv
from neuroceril.data import kb_path
from neuroceril.demo import Action, load_demo
from neuroceril.errors import FormatError, InputError
from neuroceril.explanation import Tree
from neuroceril.infer import OnlineInference, explain
from neuroceril.kb import KB, load_kb
from neuroceril.plan import PlanError, plan
from neuroceril.vm.build import Sizes
from neuroceril.vm.machine import MachineError
from neuroceril.world import World

from .convert import (
    action_from_msg,
    command_to_msg,
    demo_from_msgs,
    fill_explanation,
    objects_from_msgs,
)
from .master import MasterWatch
from .sender import CommandSender, Reply, call_with_timeout

__all__ = ["Bridge", "parse_sizes", "resolve_kb", "main"]


def parse_sizes(value: Any) -> Sizes | None:
    """Take the ~sizes parameter (dict, ``"mem=4096,ns=4096"`` or empty); return Sizes
    (None: the machine's default). Raises ValueError naming the bad key."""
    if value in (None, "", {}):
        return None
    if isinstance(value, str):
        pairs = {}
        for part in value.split(","):
            key, sep, num = part.partition("=")
            if not sep:
                raise ValueError(f"~sizes: expected key=value, got {part!r}")
            pairs[key.strip()] = num.strip()
        value = pairs
    if not isinstance(value, dict):
        raise ValueError(f"~sizes: expected a dict or 'mem=N,ns=N', got {value!r}")
    known = {f.name: f.type for f in fields(Sizes)}
    out: dict[str, Any] = {}
    for key, num in value.items():
        if key not in known:
            raise ValueError(f"~sizes.{key}: unknown size (known: {', '.join(known)})")
        try:
            out[key] = float(num) if key == "bctx_lambda" else int(num)
        except (TypeError, ValueError):
            raise ValueError(f"~sizes.{key}: not a number: {num!r}") from None
    return Sizes(**out)


def resolve_kb(value: str) -> Path:
    """Take the ~kb parameter (a path, or a bundled KB name); return the file's path."""
    p = Path(value)
    return p if p.suffix == ".kb" or p.exists() else kb_path(value)


@dataclass
class Session:
    """One streamed demonstration: its name, objects, machine and progress."""

    demo: str
    objects: dict[str, dict[str, Any]]
    online: OnlineInference
    actions: list[Action] = field(default_factory=list)
    trees: list[Tree] = field(default_factory=list)
    broken: str | None = None


class Bridge:
    """The bridge node's state and handlers (see the module docstring)."""

    def __init__(self) -> None:
        self.kb_file = resolve_kb(str(rospy.get_param("~kb", "il")))
        self.kb: KB = load_kb(self.kb_file)
        self.backend = str(rospy.get_param("~backend", "emulated"))
        if self.backend not in ("emulated", "neural", "check"):
            raise ValueError(f"~backend: unknown backend {self.backend!r} "
                             "(emulated, neural or check)")
        self.sizes = parse_sizes(rospy.get_param("~sizes", ""))
        self.seed = int(rospy.get_param("~seed", 0))
        self.command_service = str(rospy.get_param("~command_service", "baxter/command"))
        self.state_service = str(rospy.get_param("~state_service", "baxter/get_state"))
        self.state_topic = str(rospy.get_param("~state_topic", "baxter/state"))
        self.timeout = float(rospy.get_param("~command_timeout", 5.0))
        self.retries = int(rospy.get_param("~command_retries", 2))
        self.backoff = float(rospy.get_param("~retry_backoff", 0.2))
        self.lock = threading.Lock()          # the current session
        self.exec_lock = threading.Lock()     # one execution at a time
        self.session: Session | None = None
        self.last_state: Any = None
        self.run_id = f"{rospy.get_name().strip('/').replace('/', '.')}-{time.time_ns():x}"
        self.executions = 0

        self.ack_pub = rospy.Publisher("demo/ack", types.Ack, queue_size=100)
        self.expl_pub = rospy.Publisher("explanation", types.Explanation, queue_size=100,
                                        latch=True)
        self.exec_pub = rospy.Publisher("execution", types.Execution, queue_size=10,
                                        latch=True)
        rospy.Subscriber("demo/environment", types.Environment, self.on_environment,
                         queue_size=None)
        rospy.Subscriber("demo/action", types.Action, self.on_action, queue_size=None)
        rospy.Subscriber("demo/end", types.DemoEnd, self.on_end, queue_size=None)
        rospy.Subscriber(self.state_topic, types.WorldState, self.on_state, queue_size=1)
        rospy.Service("explain_demo", srv.ExplainDemo, self.on_explain_demo)
        rospy.Service("execute", srv.Execute, self.on_execute)

    # -------------------------------------------------------------------- replies
    def ack(self, demo: str, kind: str, index: int, error: InputError | str | None = None
            ) -> None:
        a = types.Ack(demo=demo, kind=kind, index=index, ok=error is None)
        a.header.stamp = rospy.Time.now()
        if isinstance(error, InputError):
            a.field, a.error = error.field, error.message
        elif error is not None:
            a.field, a.error = kind, str(error)
        if error is not None:
            rospy.logerr("bad %s message (demo %r, index %d): %s", kind, demo, index,
                         f"{a.field}: {a.error}")
        self.ack_pub.publish(a)

    def publish_explanation(self, s: Session, stamp: Any, seconds: float) -> None:
        m = types.Explanation()
        m.header.stamp = stamp
        fill_explanation(m, s.demo, len(s.actions), s.trees, types, seconds)
        self.expl_pub.publish(m)

    # ---------------------------------------------------------------- streaming
    def on_environment(self, msg: Any) -> None:
        stamp = rospy.Time.now()
        # Building the machine takes the session lock: actions that arrive meanwhile wait
        # for it (clients should still wait for this message's Ack before streaming).
        with self.lock:
            try:
                if not msg.demo.strip():
                    raise InputError("missing demonstration name", "demo")
                objects = objects_from_msgs(msg.objects)
                online = OnlineInference(self.kb, objects, self.backend, seed=self.seed,
                                         sizes=self.sizes)
            except (InputError, MachineError, ValueError) as err:
                self.ack(msg.demo, "environment", -1, err if isinstance(err, InputError) else
                         f"{type(err).__name__}: {err}")
                return
            self.session = Session(msg.demo, objects, online)
            self.publish_explanation(self.session, stamp, 0.0)
        rospy.loginfo("demonstration %r: environment of %d objects", msg.demo, len(objects))
        self.ack(msg.demo, "environment", -1)

    def on_action(self, msg: Any) -> None:
        stamp = rospy.Time.now()
        with self.lock:
            s = self.session
            try:
                if s is None or s.demo != msg.demo:
                    current = f" (the current one is {s.demo!r})" if s is not None else ""
                    raise InputError(f"action before the initial environment of demonstration "
                                     f"{msg.demo!r}{current}", "demo")
                if s.broken:
                    raise InputError(f"the inference machine stopped ({s.broken}); send a new "
                                     "environment", "demo")
                if msg.index != len(s.actions):
                    raise InputError(f"expected action {len(s.actions)} next, got {msg.index}",
                                     "index")
                action = action_from_msg(msg, s.objects, self.kb)
                t0 = time.perf_counter()
                try:
                    trees = s.online.observe(action)
                except MachineError as err:
                    s.broken = str(err)
                    raise InputError(str(err), "demo") from None
                seconds = time.perf_counter() - t0
            except InputError as err:
                self.ack(msg.demo, "action", msg.index, err)
                return
            s.actions.append(action)
            s.trees = list(trees)
            self.publish_explanation(s, stamp, seconds)
        self.ack(msg.demo, "action", msg.index)

    def on_end(self, msg: Any) -> None:
        with self.lock:
            s = self.session
            if s is None or s.demo != msg.demo:
                self.ack(msg.demo, "end", -1, InputError(
                    f"end of demonstration {msg.demo!r}, which was not started", "demo"))
                return
        self.ack(msg.demo, "end", -1)
        rospy.loginfo("demonstration %r ended after %d actions: %s", s.demo, len(s.actions),
                      ", ".join(t.label() for t in s.trees) or "(nothing)")
        if msg.execute:
            threading.Thread(target=self.execute, args=(False,), daemon=True,
                             name="execute").start()

    def on_state(self, msg: Any) -> None:
        self.last_state = msg

    # ---------------------------------------------------------------- offline
    def on_explain_demo(self, req: Any) -> Any:
        try:
            if req.path:
                demo = load_demo(req.path)
            else:
                demo = demo_from_msgs(req.environment, req.actions, self.kb)
            inf = explain(demo, self.kb, self.backend, seed=self.seed, sizes=self.sizes)
            run = inf.run
            if run.error or run.mismatch or (demo.actions and not inf.trees):
                why = run.error or (run.mismatch and f"check mismatch: {run.mismatch}")
                raise MachineError(f"the inference machine stopped: {why or run.reason}")
        except (OSError, FormatError, InputError, MachineError) as err:
            rospy.logerr("explain_demo: %s", err)
            return srv.ExplainDemoResponse(ok=False, error=str(err))
        m = types.Explanation()
        m.header.stamp = rospy.Time.now()
        fill_explanation(m, demo.name, len(demo.actions), inf.trees, types)
        return srv.ExplainDemoResponse(ok=True, explanation=m)

    # ---------------------------------------------------------------- execution
    def fetch_world(self) -> World:
        """Return the robot's current world (state service, else the state topic)."""
        try:
            proxy = rospy.ServiceProxy(self.state_service, srv.GetWorld)
            state = call_with_timeout(proxy, self.timeout).state
        except Exception as err:  # noqa: BLE001 - unreachable service: use the topic
            if self.last_state is None:
                raise PlanError(f"no world state: {self.state_service} failed ({err}) and "
                                f"nothing was received on {self.state_topic}") from None
            rospy.logwarn("world from %s (service failed: %s)", self.state_topic, err)
            state = self.last_state
        try:
            return World(objects_from_msgs(state.objects, "state.objects"))
        except InputError as err:
            raise PlanError(f"bad world state from the robot: {err}") from None

    def send(self, command: Any) -> Reply:
        proxy = rospy.ServiceProxy(self.command_service, srv.BaxterCommand)
        r = proxy(command=command)
        return Reply(bool(r.accepted), bool(r.duplicate), str(r.message))

    def report(self, demo: str, state: str, commands: list[Any], done: int, failed: int,
               message: str) -> None:
        m = types.Execution(demo=demo, state=state, commands=commands, done=done,
                            failed=failed, message=message)
        m.header.stamp = rospy.Time.now()
        self.exec_pub.publish(m)

    def execute(self, dry_run: bool) -> tuple[bool, str, str, list[Any]]:
        """Plan the current explanation for the robot's world and send it; return
        (ok, state, message, commands)."""
        if not self.exec_lock.acquire(blocking=False):
            return False, "failed", "an execution is already running", []
        try:
            with self.lock:
                s = self.session
                trees = list(s.trees) if s is not None else []
                demo = s.demo if s is not None else ""
            if not trees:
                msg = "nothing to execute: no explanation yet"
                self.report(demo, "failed", [], 0, -1, msg)
                return False, "failed", msg, []
            try:
                world = self.fetch_world()
                p = plan(trees, self.kb, world)
            except PlanError as err:
                rospy.logerr("cannot plan %r: %s", demo, err)
                self.report(demo, "failed", [], 0, -1, str(err))
                return False, "failed", str(err), []
            self.executions += 1
            cmds = [command_to_msg(f"{self.run_id}-{self.executions}-{k}", c, types)
                    for k, c in enumerate(p.commands())]
            skipped = f"; skipped as already achieved: {[trees[i].label() for i in p.skipped]}"
            rospy.loginfo("plan for %r: %d commands%s", demo, len(cmds),
                          skipped if p.skipped else "")
            if dry_run:
                return True, "planned", f"{len(cmds)} command(s) planned", cmds
            self.report(demo, "running", cmds, 0, -1, f"sending {len(cmds)} command(s)")

            def log(level: str, text: str) -> None:
                (rospy.logerr if level == "error" else rospy.logwarn)("%s", text)

            sender = CommandSender(
                self.send, timeout=self.timeout, retries=self.retries, backoff=self.backoff,
                label=lambda c: f"{c.primitive}[{c.arm}]({', '.join(c.args)}) id={c.id}",
                log=log, stop=rospy.is_shutdown,
                progress=lambda d: self.report(demo, "running", cmds, d, -1, "running"))
            out = sender.send_all(cmds)
            self.report(demo, out.state, cmds, out.done, out.failed, out.message)
            (rospy.loginfo if out.state == "succeeded" else rospy.logerr)(
                "execution of %r %s: %s", demo, out.state, out.message)
            return out.state == "succeeded", out.state, out.message, cmds
        finally:
            self.exec_lock.release()

    def on_execute(self, req: Any) -> Any:
        ok, state, message, cmds = self.execute(bool(req.dry_run))
        return srv.ExecuteResponse(ok=ok, state=state, message=message, commands=cmds)


def main() -> None:
    rospy.init_node("neuroceril_bridge")
    try:
        bridge = Bridge()
    except (OSError, FormatError, ValueError) as err:
        rospy.logfatal("bridge: bad parameters: %s", err)
        raise SystemExit(2) from None
    MasterWatch(float(rospy.get_param("~master_check_period", 0.5))).start()
    rospy.loginfo("NeuroCERIL bridge ready: KB %s, backend %s, commands to %s",
                  bridge.kb_file, bridge.backend, rospy.resolve_name(bridge.command_service))
    rospy.spin()
