# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""One raw ``/clock`` subscription per process sets the sim time of every node in it.

:func:`share_sim_clock` detaches each node's TimeSource subscription (rclpy's public
``TimeSource.detach_node``) and feeds every clock from one ``raw=True`` subscription
with the TimeSource's own QoS: docs/lockstep.md, One /clock subscription per process.
Ours: finding each TimeSource's subscription and the raw callback; the rest is rclpy's.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable

from rclpy.clock import ROSClock
from rclpy.clock_type import ClockType
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.time import Time
from rclpy.time_source import CLOCK_TOPIC, USE_SIM_TIME_NAME, TimeSource
from rosgraph_msgs.msg import Clock

from quadfloat_ros.ros import cdr

__all__ = ['SharedSimClock', 'share_sim_clock']

#: rclpy's TimeSource subscribes ``/clock`` with this profile (time_source.py).
TIME_SOURCE_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)


class SharedSimClock:
    """The raw ``/clock`` subscription (on ``node``) that sets every attached clock.

    :param node: the node that holds the subscription (its remaps apply to ``/clock``).
    """

    def __init__(self, node: Node) -> None:
        self._clocks: list[ROSClock] = []
        self._listeners: list[Callable[[int], None]] = []
        self._last: Time | None = None
        #: ``/clock`` messages received (a damaged one is counted in ``damaged``).
        self.received = 0
        self.damaged = 0
        self.subscription = node.create_subscription(
            Clock, CLOCK_TOPIC, self._on_clock, TIME_SOURCE_QOS, raw=True
        )

    def attach(self, node: Node) -> bool:
        """Feed ``node``'s clock from here and drop its TimeSource's own subscription.

        A node that reads ``/clock`` itself (the scenario ends its run on it) may offer
        ``adopt_shared_clock() -> Callable[[int], None]``: it drops its own subscription
        and the callable is then called with every ``/clock`` (ns) here.

        :return: False when the node has no such subscription (``use_sim_time`` false:
            its clock is the system's, nothing to feed).
        """
        for sub in list(node.subscriptions):
            source = getattr(sub.callback, '__self__', None)
            if isinstance(source, TimeSource):
                source.detach_node()  # destroys its /clock subscription
                break
        else:
            return False
        clock = node.get_clock()
        if not isinstance(clock, ROSClock):
            return False
        self._clocks.append(clock)
        if self._last is not None:
            clock.set_ros_time_override(self._last)
        adopt = getattr(node, 'adopt_shared_clock', None)
        if callable(adopt):
            self._listeners.append(adopt())
        return True

    def _on_clock(self, data: bytes) -> None:
        try:
            ns = cdr.read_clock(data)
        except cdr.CdrError:
            self.damaged += 1
            return
        self.received += 1
        now = Time(nanoseconds=ns, clock_type=ClockType.ROS_TIME)
        self._last = now
        for clock in self._clocks:
            clock.set_ros_time_override(now)
        for listener in self._listeners:
            listener(ns)


def share_sim_clock(nodes: Iterable[Node]) -> SharedSimClock | None:
    """One raw ``/clock`` subscription for every node of ``nodes`` on sim time.

    Call once the nodes are built (in one process: all of them; a node's own process:
    that node).  The subscription is created on the first such node.

    :return: the shared clock, or None when no node uses sim time.
    """
    sim = [
        n
        for n in nodes
        if n.has_parameter(USE_SIM_TIME_NAME) and n.get_parameter(USE_SIM_TIME_NAME).value
    ]
    if not sim:
        return None
    shared = SharedSimClock(sim[0])
    for node in sim:
        shared.attach(node)
    return shared
