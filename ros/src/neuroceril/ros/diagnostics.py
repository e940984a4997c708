"""The bridge's status on ``/diagnostics`` (diagnostic_msgs/DiagnosticArray), as ROS tools
(rqt_robot_monitor, diagnostic_aggregator) expect: one DiagnosticStatus named
``<node>: bridge``, hardware id ``neuroceril``, published every ``~diagnostic_period``
seconds and whenever an execution changes state.

Level: ERROR when the inference machine of the current demonstration stopped; WARN when
the last execution was aborted or failed; OK otherwise.  Values (all strings, as the
message type wants): backend, kb, demo, actions explained, last latency (ms, from
receiving an action to publishing its explanation), last inference (ms), execution
state, executions, command attempts, refused messages, duplicates, journal, resumed.

:func:`status_fields` builds the content; it imports no ROS module (it is unit-tested).
:class:`Diagnostics` asks for the figures through a callable (the bridge's
``status_figures``), so this module knows nothing of the bridge.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any

__all__ = ["status_fields", "Diagnostics"]

OK, WARN, ERROR = 0, 1, 2


def _ms(seconds: float | None) -> str:
    return "-" if seconds is None else f"{seconds * 1000:.1f}"


def status_fields(info: dict[str, Any]) -> tuple[int, str, list[tuple[str, str]]]:
    """Take the bridge's figures (backend, kb, demo, actions, broken, last_latency,
    last_inference, planner, execution, executions, commands_sent, replans, refused,
    duplicates, journal, restored); return (level, message, [(key, value), ...])."""
    demo = info.get("demo") or ""
    execution = info.get("execution", "idle")
    if info.get("broken"):
        level, message = ERROR, f"inference machine stopped: {info['broken']}"
    elif execution in ("aborted", "failed"):
        level, message = WARN, f"last execution {execution}"
    else:
        level = OK
        message = (
            f"{info.get('actions', 0)} actions of {demo} explained; execution {execution}"
            if demo
            else f"waiting for a demonstration; execution {execution}"
        )
    values = [
        ("backend", str(info.get("backend", ""))),
        ("kb", str(info.get("kb", ""))),
        ("planner", str(info.get("planner", ""))),
        ("demo", demo or "-"),
        ("actions explained", str(info.get("actions", 0))),
        ("last latency (ms)", _ms(info.get("last_latency"))),
        ("last inference (ms)", _ms(info.get("last_inference"))),
        ("execution state", execution),
        ("executions", str(info.get("executions", 0))),
        ("command attempts", str(info.get("commands_sent", 0))),
        ("replans", str(info.get("replans", 0))),
        ("refused messages", str(info.get("refused", 0))),
        ("duplicates", str(info.get("duplicates", 0))),
        ("journal", str(info.get("journal") or "off")),
        ("resumed", info.get("restored") or "-"),
    ]
    return level, message, values


class Diagnostics:
    """Publishes the bridge's status (see the module docstring): ``figures()`` returns
    what :func:`status_fields` takes, at every publication."""

    def __init__(self, figures: Callable[[], dict[str, Any]], period: float) -> None:
        import rospy
        from diagnostic_msgs.msg import DiagnosticArray

        self.rospy = rospy
        self.figures = figures
        self.name = f"{rospy.get_name().lstrip('/')}: bridge"
        self.pub = rospy.Publisher("/diagnostics", DiagnosticArray, queue_size=10)
        self.lock = threading.Lock()
        self.timer = rospy.Timer(rospy.Duration(period), lambda _event: self.publish())
        rospy.on_shutdown(self.timer.shutdown)

    def publish(self) -> None:
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

        from .closing import publish

        level, message, values = status_fields(self.figures())
        st = DiagnosticStatus(
            level=level,
            name=self.name,
            message=message,
            hardware_id="neuroceril",
            values=[KeyValue(key=k, value=v) for k, v in values],
        )
        m = DiagnosticArray(status=[st])
        m.header.stamp = self.rospy.Time.now()
        with self.lock:
            publish(self.pub, m)
