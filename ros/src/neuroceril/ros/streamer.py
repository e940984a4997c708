"""Streaming a demonstration to the bridge, message by message, and collecting its replies
(used by scripts/stream_demo.py, the integration tests and benchmarks/ros_bench.py).

For each message it waits for the bridge's Ack (and, for an action, the Explanation that
follows it), so each latency is the time from publishing an action to receiving the
updated explanation.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import rospy

from neuroceril import msg as types
from neuroceril.demo import Demo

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

    def __init__(self, ns: str = "", timeout: float = 60.0) -> None:
        p = ns.rstrip("/") + "/" if ns else ""
        self.timeout = timeout
        self.cond = threading.Condition()
        self.acks: list[Any] = []
        self.explanations: list[Any] = []
        self.env_pub = rospy.Publisher(p + "demo/environment", types.Environment, queue_size=10)
        self.action_pub = rospy.Publisher(p + "demo/action", types.Action, queue_size=100)
        self.end_pub = rospy.Publisher(p + "demo/end", types.DemoEnd, queue_size=10)
        self.ack_sub = rospy.Subscriber(p + "demo/ack", types.Ack, self._on(self.acks),
                                        queue_size=None)
        self.expl_sub = rospy.Subscriber(p + "explanation", types.Explanation,
                                         self._on(self.explanations), queue_size=None)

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

    def _wait(self, box: list[Any], pred: Callable[[Any], bool], since: int,
              what: str) -> tuple[float, Any]:
        end = time.monotonic() + self.timeout
        with self.cond:
            while True:
                for t, m in box[since:]:
                    if pred(m):
                        return t, m
                left = end - time.monotonic()
                if left <= 0:
                    raise TimeoutError(f"no {what} from the bridge within {self.timeout:g} s")
                self.cond.wait(left)

    def send(self, pub: Any, msg: Any, kind: str, demo: str, index: int,
             explanation: bool) -> tuple[Any, Any, float]:
        """Publish msg; return (ack, explanation or None, seconds to the explanation)."""
        with self.cond:
            na, ne = len(self.acks), len(self.explanations)
        t0 = time.perf_counter()
        pub.publish(msg)
        _, ack = self._wait(self.acks, lambda a: a.demo == demo and a.kind == kind and
                            a.index == index, na, f"ack of {kind} {index}")
        if not (explanation and ack.ok):
            return ack, None, 0.0
        t, expl = self._wait(self.explanations, lambda e: e.demo == demo and
                             e.actions == index + 1, ne, f"explanation after action {index}")
        return ack, expl, t - t0

    def environment(self, demo: str, objects: dict[str, dict[str, Any]]) -> Any:
        m = types.Environment(demo=demo, objects=objects_to_msgs(objects, types))
        m.header.stamp = rospy.Time.now()
        return self.send(self.env_pub, m, "environment", demo, -1, False)[0]

    def action_msg(self, msg: Any) -> tuple[Any, Any, float]:
        """Publish a ready-made Action message (bad input tests); return as send."""
        return self.send(self.action_pub, msg, "action", msg.demo, msg.index, True)

    def end(self, demo: str, execute: bool = False) -> Any:
        return self.send(self.end_pub, types.DemoEnd(demo=demo, execute=execute), "end", demo,
                         -1, False)[0]

    def stream(self, demo: Demo, name: str | None = None, execute: bool = False,
               end: bool = True) -> Streamed:
        """Stream the whole demonstration (environment, actions, end); return Streamed.
        Raises StreamError (with what was streamed so far) at the first message the
        bridge does not accept."""
        name = name or demo.name
        out = Streamed()
        ack = self.environment(name, demo.objects)
        out.acks.append(ack)
        if not ack.ok:
            raise StreamError(f"environment refused: {ack.field}: {ack.error}", out)
        for i, a in enumerate(demo.actions):
            m = action_to_msg(a, name, i, types)
            m.header.stamp = rospy.Time.now()
            ack, expl, dt = self.action_msg(m)
            out.acks.append(ack)
            if not ack.ok:
                raise StreamError(f"action {i} refused: {ack.field}: {ack.error}", out)
            out.explanations.append(expl)
            out.latencies.append(dt)
        if end:
            out.acks.append(self.end(name, execute))
        return out
