# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""One raw ``/clock`` subscription per process sets the sim time of every node in it.

rclpy's :class:`~rclpy.time_source.TimeSource` gives every node with ``use_sim_time`` a
``/clock`` subscription of its own, whose callback deserialises a rosgraph_msgs/Clock,
builds a :class:`~rclpy.time.Time` and sets the node's clock.  With ``/clock`` at every
control tick (``plant.clock_rate_hz`` = the control rate) that is one callback per node
per tick: in a lockstep graph in one process, six callbacks a tick on the one executor
thread, about half of the graph's per-tick cost again (docs/benchmarks.md).

:func:`share_sim_clock` keeps rclpy's TimeSource of each node (it still decides whether
ROS time is active, from ``use_sim_time``, and every clock, timer and ``now()`` of the
node works as before) but removes its subscription (``TimeSource.detach_node``, public
API) and feeds the same clocks from **one** ``raw=True`` subscription for the whole
process: the stamp is read from the CDR bytes (:func:`quadfloat_ros.ros.cdr.read_clock`)
and one :class:`~rclpy.time.Time` is set on every clock
(``ROSClock.set_ros_time_override``, what the TimeSource does).  The subscription's QoS is
the TimeSource's own (best effort, keep last 1), so it matches every ``/clock``
publisher the TimeSource matched.  What is ours: the finding of each node's TimeSource
subscription (by its callback) and the raw callback; the rest is rclpy's.

One difference from rclpy's: a node's ``use_sim_time`` changed while it runs switches
its clock between ROS and system time as before, but the node gets no subscription of
its own back; the shared one keeps feeding it.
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
