"""The bridge node: demonstrations in, explanations out, plans to the robot.

Names are relative to the node's namespace (the launch files put it in ``/neuroceril``;
ros/README.md has the tables).  Subscribes ``demo/environment``, ``demo/action``,
``demo/end``; publishes ``demo/ack`` (one Ack per input message), ``explanation``
(latched, after every action) and ``execution`` (latched); serves ``explain_demo`` and
the actionlib action ``execute`` (neuroceril/ExecutePlan, :mod:`.execution`); publishes
its status on ``/diagnostics`` (:mod:`.diagnostics`).  Commands go to
``~command_service``; the robot's world comes from ``~state_service`` (falling back to the
latest message on ``~state_topic``).

Parameters are validated at start (:mod:`.params`); a bad one is logged FATAL with its
name and the node exits with status 2.

Bad input never stops the node: it is logged (quoting at most a short prefix) and
answered with an Ack whose ``ok`` is false and whose ``field``/``error`` say what was
wrong; a refused message changes nothing.  What was acknowledged is in the journal
(:mod:`.journal`) before the Ack goes out; a restarted bridge resumes from it.  A message
sent again (a client that got no Ack) is acknowledged as a ``duplicate`` and changes
nothing.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field
from typing import Any

import rospy

from neuroceril import msg as types
from neuroceril import srv
from neuroceril.formats.demo import Action, Demo, load_demo
from neuroceril.formats.errors import FormatError, InputError
from neuroceril.formats.explanation import Tree
from neuroceril.formats.kb import KB, load_kb
from neuroceril.inference.infer import OnlineInference, explain
from neuroceril.vm.machine import MachineError

from .closing import publish
from .convert import (
    action_from_msg,
    check_text,
    demo_from_msgs,
    demo_name,
    fill_explanation,
    objects_from_msgs,
    shorten,
)
from .diagnostics import Diagnostics
from .execution import Executor
from .journal import Journal
from .master import MasterWatch
from .params import BridgeSettings, ParamError, bridge_settings

__all__ = ["Bridge", "Session", "main"]


@dataclass
class Session:
    """One streamed demonstration: its name, the client's stream id, objects, machine and
    progress."""

    demo: str
    stream_id: str
    objects: dict[str, dict[str, Any]]
    online: OnlineInference
    actions: list[Action] = field(default_factory=list)
    trees: list[Tree] = field(default_factory=list)
    broken: str | None = None
    ended: bool = False


@dataclass
class Stats:
    """What /diagnostics reports about streaming."""

    refused: int = 0
    duplicates: int = 0
    last_latency: float | None = None  # seconds from receiving an action to its explanation
    last_inference: float | None = None  # seconds the machine took for it
    restored: str = ""  # what was resumed from the journal at start


class Bridge:
    """The bridge node's state and handlers (see the module docstring)."""

    def __init__(self, settings: BridgeSettings, kb: KB) -> None:
        self.settings = settings
        self.limits = settings.limits
        self.kb = kb
        self.lock = threading.Lock()  # the current session
        self.session: Session | None = None
        self.stats = Stats()
        self.journal = Journal(settings.journal) if settings.journal is not None else None

        self.ack_pub = rospy.Publisher("demo/ack", types.Ack, queue_size=100)
        self.expl_pub = rospy.Publisher(
            "explanation", types.Explanation, queue_size=100, latch=True
        )
        self.executor = Executor(self)
        self.restore()
        rospy.Subscriber(
            "demo/environment", types.Environment, self.on_environment, queue_size=None
        )
        rospy.Subscriber("demo/action", types.Action, self.on_action, queue_size=None)
        rospy.Subscriber("demo/end", types.DemoEnd, self.on_end, queue_size=None)
        rospy.Service("explain_demo", srv.ExplainDemo, self.on_explain_demo)
        self.executor.start()
        self.diagnostics = Diagnostics(self.status_figures, settings.diagnostic_period)

    def diagnostics_changed(self) -> None:
        """An execution changed state: publish the status now, not at the next tick."""
        d = getattr(self, "diagnostics", None)
        if d is not None:
            d.publish()

    def status_figures(self) -> dict[str, Any]:
        """Return what /diagnostics reports (the keys of diagnostics.status_fields)."""
        s, ex = self.session, self.executor
        return {
            "backend": self.settings.backend,
            "kb": self.settings.kb_file.stem,
            "planner": self.settings.planner,
            "demo": s.demo if s is not None else "",
            "actions": len(s.actions) if s is not None else 0,
            "broken": s.broken if s is not None else None,
            "last_latency": self.stats.last_latency,
            "last_inference": self.stats.last_inference,
            "execution": ex.state,
            "executions": ex.executions,
            "commands_sent": ex.commands_sent,
            "replans": ex.replans,
            "refused": self.stats.refused,
            "duplicates": self.stats.duplicates,
            "journal": self.settings.journal,
            "restored": self.stats.restored,
        }

    # -------------------------------------------------------------------- replies
    def ack(
        self,
        demo: str,
        kind: str,
        index: int,
        error: InputError | str | None = None,
        duplicate: bool = False,
    ) -> None:
        """Publish the Ack of one input message (error None: accepted)."""
        name = demo if len(demo) <= self.limits.string else shorten(demo, self.limits.quote)
        s = self.session
        a = types.Ack(
            demo=name,
            kind=kind,
            index=index,
            ok=error is None,
            duplicate=duplicate,
            next_index=len(s.actions) if s is not None and s.demo == demo else 0,
        )
        a.header.stamp = rospy.Time.now()
        if isinstance(error, InputError):
            a.field, a.error = error.field, error.message
        elif error is not None:
            a.field, a.error = kind, str(error)
        if error is not None:
            self.stats.refused += 1
            rospy.logerr(
                "bad %s message (demo %s, index %d): %s",
                kind,
                shorten(demo, self.limits.quote),
                index,
                f"{a.field}: {a.error}",
            )
        publish(self.ack_pub, a)

    def publish_explanation(self, s: Session, stamp: Any, seconds: float) -> None:
        """Publish the session's current explanation (stamp: when its action arrived)."""
        m = types.Explanation()
        m.header.stamp = stamp
        fill_explanation(m, s.demo, len(s.actions), s.trees, types, seconds)
        publish(self.expl_pub, m)

    def new_machine(self, objects: dict[str, dict[str, Any]]) -> OnlineInference:
        return OnlineInference(
            self.kb,
            objects,
            self.settings.backend,
            seed=self.settings.seed,
            sizes=self.settings.sizes,
            max_actions=self.limits.actions,
            order=self.settings.order,
            window=self.settings.window,
        )

    # ---------------------------------------------------------------- journal
    def restore(self) -> None:
        """Resume the journal's demonstration, if there is one (a restarted bridge)."""
        if self.journal is None:
            return
        try:
            saved = self.journal.load()
        except (OSError, ValueError) as err:
            bad = self.journal.set_aside(str(err))
            rospy.logerr("journal unreadable (%s); set aside as %s; starting empty", err, bad)
            return
        if saved is None:
            return
        t0 = time.perf_counter()
        try:
            online = self.new_machine(saved.objects)
            s = Session(saved.demo, saved.stream_id, saved.objects, online, ended=saved.ended)
            for a in saved.actions:
                s.trees = list(online.observe(a))
                s.actions.append(a)
        except (InputError, MachineError, ValueError) as err:
            bad = self.journal.set_aside(str(err))
            rospy.logerr(
                "cannot resume the journal's demonstration %s (%s); set aside as %s",
                shorten(saved.demo),
                err,
                bad,
            )
            return
        self.session = s
        self.publish_explanation(s, rospy.Time.now(), 0.0)
        self.stats.restored = (
            f"{s.demo}: {len(s.actions)} actions in {time.perf_counter() - t0:.2f} s"
        )
        if saved.problem:
            rospy.logwarn("journal: %s", saved.problem)
        rospy.loginfo(
            "resumed demonstration %r from the journal %s: %d actions, next index %d",
            s.demo,
            self.journal.path,
            len(s.actions),
            len(s.actions),
        )

    # ---------------------------------------------------------------- streaming
    def on_environment(self, msg: Any) -> None:
        stamp = rospy.Time.now()
        # Building the machine takes the session lock: actions that arrive meanwhile wait
        # for it (clients should still wait for this message's Ack before streaming).
        with self.lock:
            try:
                demo = demo_name(msg.demo, "demo", self.limits)
                stream_id = check_text(msg.stream_id, "stream_id", self.limits)
                objects = objects_from_msgs(msg.objects, "objects", self.limits)
                s = self.session
                if stream_id and s is not None and (s.demo, s.stream_id) == (demo, stream_id):
                    if objects != s.objects:
                        raise InputError(
                            f"stream_id {shorten(stream_id)} of demonstration "
                            f"{shorten(demo)} was sent before with other objects",
                            "objects",
                        )
                    self.stats.duplicates += 1
                    self.ack(demo, "environment", -1, duplicate=True)
                    return
                online = self.new_machine(objects)
                if self.journal is not None:
                    self.journal.start(demo, stream_id, objects)
            except (InputError, MachineError, ValueError, OSError) as err:
                self.ack(
                    msg.demo,
                    "environment",
                    -1,
                    err if isinstance(err, InputError) else f"{type(err).__name__}: {err}",
                )
                return
            self.session = Session(demo, stream_id, objects, online)
            self.publish_explanation(self.session, stamp, 0.0)
            rospy.loginfo("demonstration %r: environment of %d objects", demo, len(objects))
            self.ack(demo, "environment", -1)

    def on_action(self, msg: Any) -> None:
        stamp = rospy.Time.now()
        t_in = time.perf_counter()
        with self.lock:
            s = self.session
            try:
                if s is None or s.demo != msg.demo:
                    current = f" (the current one is {shorten(s.demo)})" if s is not None else ""
                    raise InputError(
                        f"action before the initial environment of demonstration "
                        f"{shorten(msg.demo, self.limits.quote)}{current}",
                        "demo",
                    )
                if s.broken:
                    raise InputError(
                        f"the inference machine stopped ({s.broken}); send a new environment",
                        "demo",
                    )
                action = action_from_msg(msg, s.objects, self.kb, self.limits)
                if msg.index < len(s.actions):
                    self.duplicate_action(s, msg.index, action, stamp)
                    return
                if msg.index != len(s.actions):
                    raise InputError(
                        f"expected action {len(s.actions)} next, got {msg.index}", "index"
                    )
                t0 = time.perf_counter()
                try:
                    trees = s.online.observe(action)
                except MachineError as err:
                    s.broken = str(err)
                    raise InputError(str(err), "demo") from None
                seconds = time.perf_counter() - t0
                try:
                    if self.journal is not None:
                        self.journal.append(len(s.actions), action)
                except OSError as err:
                    # the machine has seen the action, the journal has not: refuse the rest
                    s.broken = f"journal write failed: {err}"
                    raise InputError(s.broken, "demo") from None
            except InputError as err:
                self.ack(msg.demo, "action", msg.index, err)
                return
            s.actions.append(action)
            s.trees = list(trees)
            self.publish_explanation(s, stamp, seconds)
            self.stats.last_inference = seconds
            self.stats.last_latency = time.perf_counter() - t_in
            self.ack(msg.demo, "action", msg.index)

    def duplicate_action(self, s: Session, index: int, action: Action, stamp: Any) -> None:
        """An action already acknowledged, sent again: the same one is a duplicate (Ack ok,
        and the explanation again if it was the last); another one is an error."""
        if s.actions[index] != action:
            raise InputError(
                f"action {index} was already acknowledged as "
                f"{shorten(str(s.actions[index]), 60)}; next is {len(s.actions)}",
                "index",
            )
        self.stats.duplicates += 1
        if index + 1 == len(s.actions):
            self.publish_explanation(s, stamp, 0.0)
        self.ack(s.demo, "action", index, duplicate=True)

    def on_end(self, msg: Any) -> None:
        with self.lock:
            s = self.session
            if s is None or s.demo != msg.demo:
                self.ack(
                    msg.demo,
                    "end",
                    -1,
                    InputError(
                        f"end of demonstration {shorten(msg.demo, self.limits.quote)}, which was "
                        "not started",
                        "demo",
                    ),
                )
                return
            repeat = s.ended
            if not repeat:
                try:
                    if self.journal is not None:
                        self.journal.end()
                except OSError as err:
                    rospy.logwarn("journal: cannot record the end: %s", err)
                s.ended = True
            self.ack(msg.demo, "end", -1, duplicate=repeat)
        rospy.loginfo(
            "demonstration %r ended after %d actions: %s",
            s.demo,
            len(s.actions),
            ", ".join(t.label() for t in s.trees) or "(nothing)",
        )
        if msg.execute and not repeat:
            threading.Thread(target=self.executor.run_internal, daemon=True, name="execute").start()

    def snapshot(self) -> tuple[str, list[Tree], int]:
        """Return the current demonstration's name, its explanation and its action count."""
        with self.lock:
            s = self.session
            return (s.demo, list(s.trees), len(s.actions)) if s is not None else ("", [], 0)

    def demonstration(self) -> Demo | None:
        """Return the current demonstration as acknowledged so far: its environment and
        actions (what the machine planner explains again; None: none)."""
        with self.lock:
            s = self.session
            if s is None:
                return None
            return Demo(s.demo, s.demo, s.objects, list(s.actions))

    # ---------------------------------------------------------------- offline
    def on_explain_demo(self, req: Any) -> Any:
        try:
            if req.path:
                demo = load_demo(check_text(req.path, "path", self.limits))
            else:
                demo = demo_from_msgs(req.environment, req.actions, self.kb, self.limits)
            inf = explain(
                demo,
                self.kb,
                self.settings.backend,
                seed=self.settings.seed,
                sizes=self.settings.sizes,
                order=self.settings.order,
                window=self.settings.window,
            )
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


def main() -> None:
    rospy.init_node("bridge")
    try:
        settings = bridge_settings(
            lambda name, default: rospy.get_param("~" + name, default), rospy.get_name()
        )
        kb = load_kb(settings.kb_file)
    except (ParamError, FormatError, OSError) as err:
        text = str(err) if isinstance(err, ParamError) else f"~kb: {err}"
        rospy.logfatal("bridge: bad parameter %s", text)
        raise SystemExit(2) from None
    Bridge(settings, kb)
    MasterWatch(settings.master_check_period).start()
    rospy.loginfo(
        "NeuroCERIL bridge ready: KB %s, backend %s, planner %s, commands to %s, journal %s",
        settings.kb_file,
        settings.backend,
        settings.planner,
        rospy.resolve_name(settings.command_service),
        settings.journal or "off",
    )
    rospy.spin()
