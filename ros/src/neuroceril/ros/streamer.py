"""Streaming a demonstration to the bridge, message by message, and collecting its replies
(used by scripts/stream_demo.py, the integration tests and benchmarks/ros_bench.py).

For each message it waits for the bridge's Ack (and, for an action, the Explanation that
follows it), so each latency is the time from publishing an action to receiving the
updated explanation.

**Nothing lost silently.**  A message with no Ack is published again -- at once when a
(restarted) bridge subscribes to it and its replies reach us, then every ``resend_after``
seconds, doubling up to ``resend_max`` -- until ``timeout``; then :class:`StreamError`
(or TimeoutError) says which message was lost and how often it was sent.  The bridge
acknowledges a repeat of what it already has as a ``duplicate`` and changes nothing, so
resending is safe; each stream has its own ``stream_id``, so the environment is not
mistaken for a new demonstration when it is sent again.
"""

from __future__ import annotations

import threading
import time
import uuid
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import rospy

from neuroceril import msg as types
from neuroceril.formats.demo import Demo

from .convert import action_to_msg, objects_to_msgs

__all__ = ["Streamed", "StreamError", "DemoStreamer"]


@dataclass
class Streamed:
    """What streaming one demonstration gave: acks, the explanations after each action
    and their latencies (seconds)."""

    acks: list[Any] = field(default_factory=list)
    explanations: list[Any] = field(default_factory=list)
    latencies: list[float] = field(default_factory=list)

    @property
    def last(self) -> Any:
        return self.explanations[-1] if self.explanations else None


class StreamError(RuntimeError):
    """The bridge refused a message; ``streamed`` is what was streamed before it."""

    def __init__(self, message: str, streamed: Streamed) -> None:
        super().__init__(message)
        self.streamed = streamed


class DemoStreamer:
    """Publishes demo/environment, demo/action and demo/end; listens to demo/ack and
    explanation (names relative to ``ns``)."""

    def __init__(
        self,
        ns: str = "",
        timeout: float = 60.0,
        resend_after: float = 1.0,
        resend_max: float = 8.0,
    ) -> None:
        p = ns.rstrip("/") + "/" if ns else ""
        self.timeout = timeout
        self.resend_after = resend_after
        self.resend_max = resend_max
        self.resent = 0  # messages published again, over the streamer's life
        self.cond = threading.Condition()
        self.acks: list[Any] = []
        self.explanations: list[Any] = []
        self.env_pub = rospy.Publisher(p + "demo/environment", types.Environment, queue_size=10)
        self.action_pub = rospy.Publisher(p + "demo/action", types.Action, queue_size=100)
        self.end_pub = rospy.Publisher(p + "demo/end", types.DemoEnd, queue_size=10)
        self.ack_sub = rospy.Subscriber(
            p + "demo/ack", types.Ack, self._on(self.acks), queue_size=None
        )
        self.expl_sub = rospy.Subscriber(
            p + "explanation", types.Explanation, self._on(self.explanations), queue_size=None
        )

    def _on(self, box: list[Any]) -> Callable[[Any], None]:
        def cb(msg: Any) -> None:
            with self.cond:
                box.append((time.perf_counter(), msg))
                self.cond.notify_all()

        return cb

    def wait_connected(self, timeout: float = 30.0) -> None:
        """Wait until the bridge subscribes to our three inputs and its replies (acks,
        explanations) are connected to us (TimeoutError if not)."""
        end = time.monotonic() + timeout
        ends = (self.env_pub, self.action_pub, self.end_pub, self.ack_sub, self.expl_sub)
        while any(p.get_num_connections() == 0 for p in ends):
            if time.monotonic() > end or rospy.is_shutdown():
                raise TimeoutError("the bridge did not connect to demo/* and its replies in time")
            time.sleep(0.05)

    def _wait(
        self,
        box: list[Any],
        pred: Callable[[Any], bool],
        since: int,
        what: str,
        resend: Callable[[], None] | None = None,
        pub: Any = None,
    ) -> tuple[float, Any]:
        """Wait for a message in box[since:] that satisfies pred; return (time, message).
        With ``resend``, publish again when the subscription comes back or after the
        resend interval. Raises TimeoutError after ``timeout`` seconds."""
        start = time.monotonic()
        end = start + self.timeout
        interval = self.resend_after
        next_resend = start + interval
        sends = 1
        connected = self._reachable(pub) if pub is not None else True
        with self.cond:
            while True:
                for t, m in box[since:]:
                    if pred(m):
                        return t, m
                now = time.monotonic()
                if now >= end:
                    times = "once" if sends == 1 else f"{sends} times"
                    lost = f" (sent {times}; lost)" if resend is not None else ""
                    raise TimeoutError(f"no {what} from the bridge within {self.timeout:g} s{lost}")
                if resend is not None:
                    # Only resend once the replies can reach us as well: a restarted
                    # bridge subscribes to our topics before we are subscribed to its new
                    # ack publisher, and an ack sent into that gap is lost, so the next
                    # resend would be acknowledged only as a duplicate.
                    back = self._reachable(pub)
                    if back and (not connected or now >= next_resend):
                        resend()
                        sends += 1
                        self.resent += 1
                        interval = min(interval * 2, self.resend_max)
                        next_resend = now + interval
                    connected = back
                    self.cond.wait(min(end - now, 0.05))  # the connections are polled
                else:
                    self.cond.wait(end - now)

    def _reachable(self, pub: Any) -> bool:
        """The bridge subscribes to ``pub`` and its acks and explanations reach us."""
        return all(e.get_num_connections() > 0 for e in (pub, self.ack_sub, self.expl_sub))

    def send(
        self, pub: Any, msg: Any, kind: str, demo: str, index: int, explanation: bool
    ) -> tuple[Any, Any, float]:
        """Publish msg (again until acknowledged); return (ack, explanation or None,
        seconds to the explanation)."""
        with self.cond:
            na, ne = len(self.acks), len(self.explanations)
        t0 = time.perf_counter()
        pub.publish(msg)
        _, ack = self._wait(
            self.acks,
            lambda a: a.demo == demo and a.kind == kind and a.index == index,
            na,
            f"ack of {kind} {index}",
            resend=lambda: pub.publish(msg),
            pub=pub,
        )
        if not (explanation and ack.ok):
            return ack, None, 0.0
        if ack.duplicate and ack.next_index != index + 1:
            return ack, None, 0.0  # an old action: its explanation has been superseded
        t, expl = self._wait(
            self.explanations,
            lambda e: e.demo == demo and e.actions == index + 1,
            ne,
            f"explanation after action {index}",
        )
        return ack, expl, t - t0

    def environment(
        self, demo: str, objects: dict[str, dict[str, Any]], stream_id: str | None = None
    ) -> Any:
        """Publish an environment (a new stream id unless given); return its Ack."""
        sid = stream_id if stream_id is not None else f"{demo[:40]}-{uuid.uuid4().hex[:12]}"
        m = types.Environment(demo=demo, stream_id=sid, objects=objects_to_msgs(objects, types))
        m.header.stamp = rospy.Time.now()
        return self.send(self.env_pub, m, "environment", demo, -1, False)[0]

    def action_msg(self, msg: Any) -> tuple[Any, Any, float]:
        """Publish a ready-made Action message (bad input tests); return as send."""
        return self.send(self.action_pub, msg, "action", msg.demo, msg.index, True)

    def end(self, demo: str, execute: bool = False) -> Any:
        return self.send(
            self.end_pub, types.DemoEnd(demo=demo, execute=execute), "end", demo, -1, False
        )[0]

    def stream(
        self,
        demo: Demo,
        name: str | None = None,
        execute: bool = False,
        end: bool = True,
        start: int = 0,
        environment: bool = True,
        on_action: Callable[[int, Any, float], None] | None = None,
    ) -> Streamed:
        """Stream the demonstration (environment unless ``environment`` is false, actions
        from ``start``, end); return Streamed. ``on_action(index, explanation, seconds)``
        hears each explained action. Raises StreamError (with what was streamed so far)
        at the first message the bridge does not accept, or that stays unacknowledged."""
        name = name or demo.name
        out = Streamed()
        try:
            return self._stream(demo, name, execute, end, start, environment, on_action, out)
        except TimeoutError as err:
            raise StreamError(str(err), out) from None

    def _stream(
        self,
        demo: Demo,
        name: str,
        execute: bool,
        end: bool,
        start: int,
        environment: bool,
        on_action: Callable[[int, Any, float], None] | None,
        out: Streamed,
    ) -> Streamed:
        if environment:
            ack = self.environment(name, demo.objects)
            out.acks.append(ack)
            if not ack.ok:
                raise StreamError(f"environment refused: {ack.field}: {ack.error}", out)
        for i, a in enumerate(demo.actions):
            if i < start:
                continue
            m = action_to_msg(a, name, i, types)
            m.header.stamp = rospy.Time.now()
            ack, expl, dt = self.action_msg(m)
            out.acks.append(ack)
            if not ack.ok:
                raise StreamError(f"action {i} refused: {ack.field}: {ack.error}", out)
            out.explanations.append(expl)
            out.latencies.append(dt)
            if on_action is not None:
                on_action(i, expl, dt)
        if end:
            out.acks.append(self.end(name, execute))
        return out


class ExecuteClient:
    """A client of the bridge's ``execute`` action (actionlib SimpleActionClient) that keeps
    every feedback message."""

    def __init__(self, ns: str = "") -> None:
        import actionlib  # only clients that execute need it

        p = ns.rstrip("/") + "/" if ns else ""
        self.client = actionlib.SimpleActionClient(p + "execute", types.ExecutePlanAction)
        self.feedback: list[tuple[float, Any]] = []

    def wait_server(self, timeout: float = 30.0) -> bool:
        """Wait until the action server is up; return whether it is."""
        return bool(self.client.wait_for_server(rospy.Duration(timeout)))

    def send(self, on_feedback: Callable[[Any], None] | None = None, **goal: Any) -> None:
        """Send a goal (ExecutePlanGoal fields: dry_run, demo, command_timeout,
        command_retries); feedback is kept and handed to on_feedback."""
        self.feedback = []

        def cb(fb: Any) -> None:
            self.feedback.append((time.perf_counter(), fb))
            if on_feedback is not None:
                on_feedback(fb)

        goal.setdefault("command_retries", -1)
        self.client.send_goal(types.ExecutePlanGoal(**goal), feedback_cb=cb)

    def result(self, timeout: float = 120.0) -> tuple[int, Any]:
        """Wait for the result; return (actionlib GoalStatus, ExecutePlanResult).
        Raises TimeoutError."""
        if not self.client.wait_for_result(rospy.Duration(timeout)):
            raise TimeoutError(f"no result of the execute goal within {timeout:g} s")
        return self.client.get_state(), self.client.get_result()

    def run(
        self, on_feedback: Callable[[Any], None] | None = None, timeout: float = 120.0, **goal: Any
    ) -> tuple[int, Any]:
        """Send a goal and wait for its result; return (GoalStatus, result)."""
        self.send(on_feedback, **goal)
        return self.result(timeout)
