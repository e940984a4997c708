"""Publishing while the node shuts down.

rospy raises its shutdown flag and then closes the node's topics.  A thread that checked
``rospy.is_shutdown()`` just before the flag went up can reach ``publish()`` after its
topic was closed, and rospy then raises ``ROSException: publish() to a closed topic``.
actionlib's status timer does exactly that (it checks, then publishes), so a node with an
action server could print a traceback as it exits.  At shutdown nobody is listening any
more, so a publish that fails then is not an error; at any other time it still is.

:func:`publish` is the guarded publish; :class:`ActionServer` is actionlib's server with
its three publishing paths (status timer, results, feedback) guarded the same way.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import actionlib
import rospy

__all__ = ["ActionServer", "publish", "unless_closing"]


def unless_closing(send: Callable[[], Any]) -> bool:
    """Call ``send()``; return False instead of raising if the node is shutting down
    (before the call, or when the call fails on a topic closed by the shutdown)."""
    if rospy.is_shutdown():
        return False
    try:
        send()
    except rospy.ROSException:
        if not rospy.is_shutdown():
            raise
        return False
    return True


def publish(pub: Any, msg: Any) -> bool:
    """``pub.publish(msg)``; False (nothing sent) once the node is shutting down."""
    return unless_closing(lambda: pub.publish(msg))


class ActionServer(actionlib.ActionServer):
    """actionlib's ActionServer whose status timer and goal threads stay quiet at shutdown.

    The base class calls these three methods for every status tick, result and feedback;
    its lock is a reentrant one held by the ``with`` inside them, so it is released when
    the guarded call gives up.
    """

    def publish_status(self) -> None:
        unless_closing(super().publish_status)

    def publish_result(self, status: Any, result: Any) -> None:
        unless_closing(lambda: super(ActionServer, self).publish_result(status, result))

    def publish_feedback(self, status: Any, feedback: Any) -> None:
        unless_closing(lambda: super(ActionServer, self).publish_feedback(status, feedback))
