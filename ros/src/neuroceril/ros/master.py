"""Surviving a restart of the ROS master.

rospy registers a node's publishers, subscribers and services once, when they are
created; a restarted master knows none of them, so new nodes would not find the bridge
or the simulator (connections that already exist keep working: they are peer to peer).
:class:`MasterWatch` checks every ``period`` seconds that the master still knows this
node; when it does not (a new master, or one that lost its state), it registers every
publication, subscription and service of the node again, and hands each subscription
the publishers the master now lists.  While the master is unreachable it logs once and
keeps polling.  Parameters are read once at start-up, so a restarted master's empty
parameter server does not affect a running node.
"""

from __future__ import annotations

import threading
import time
import xmlrpc.client
from collections.abc import Callable

import rosgraph
import rospy
from rospy.impl.registration import get_service_manager, get_topic_manager

__all__ = ["MasterWatch", "reregister"]


def reregister() -> int:
    """Register this node's publications, subscriptions and services with the master
    again; return how many were registered."""
    caller = rospy.get_name()
    uri = rospy.get_node_uri()
    master = rosgraph.Master(caller)
    tm, sm = get_topic_manager(), get_service_manager()
    n = 0
    for name, dtype in tm.get_publications():
        master.registerPublisher(name, dtype, uri)
        n += 1
    for name, dtype in tm.get_subscriptions():
        publishers = master.registerSubscriber(name, dtype, uri)
        # tell our own slave API about the current publishers (it connects to new ones)
        xmlrpc.client.ServerProxy(uri).publisherUpdate("/master", name, publishers)
        n += 1
    for name, service_uri in sm.get_services():
        master.registerService(name, service_uri, uri)
        n += 1
    return n


class MasterWatch(threading.Thread):
    """A daemon thread that re-registers the node after a master restart."""

    def __init__(self, period: float = 0.5, on_restart: Callable[[], None] | None = None):
        super().__init__(daemon=True, name="master-watch")
        self.period = period
        self.on_restart = on_restart
        self.restarts = 0

    def run(self) -> None:
        master = rosgraph.Master(rospy.get_name())
        down = False
        while not rospy.is_shutdown():
            time.sleep(self.period)
            try:
                master.getPid()
            except Exception:  # noqa: BLE001 - unreachable: socket errors of all kinds
                if not down:
                    rospy.logwarn(
                        "ROS master %s unreachable; existing connections keep "
                        "working; will re-register when it is back",
                        rosgraph.get_master_uri(),
                    )
                    down = True
                continue
            try:
                known = master.lookupNode(rospy.get_name()) == rospy.get_node_uri()
            except Exception:  # noqa: BLE001 - MasterError: node unknown to this master
                known = False
            if known:
                down = False
                continue
            if rospy.is_shutdown():
                return
            try:
                n = reregister()
            except Exception as err:  # noqa: BLE001 - the master went away again
                rospy.logwarn("re-registration with the master failed: %s", err)
                continue
            down = False
            self.restarts += 1
            rospy.logwarn("ROS master restarted: re-registered %d topics and services", n)
            if self.on_restart is not None:
                self.on_restart()
