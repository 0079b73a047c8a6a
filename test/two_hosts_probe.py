# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Witness on the plant's side of the link: what crosses it, and when.

Run inside the plant's namespace (``ip netns exec NS python two_hosts_probe.py OUT``)
next to the plant.  Writes one line per message to OUT, flushed at once, so a test can
poll it while the run goes on:

- ``cmd STAMP_NS WALL_NS``: a ``motors/thrust_cmd`` (from the other namespace);
- ``clock CLOCK_NS WALL_NS``: a ``/clock`` (from the plant, over loopback: it goes on
  while the link is cut and tells the plant's sim time at any wall time);
- ``ready 0 WALL_NS``, once: every node of the other side is discovered (a publisher
  of each of ``GRAPH_TOPICS``), so the plant may start, as ``quadfloat sim`` starts it
  last;
- ``moved STAMP_NS WALL_NS``, once: the first ``sim/ground_truth`` off the exact rest
  state (from the plant, over loopback).  With zero thrust the floating vehicle stays
  exactly at rest, so this is the plant integrating the first command that reached it
  (STAMP_NS - one tick is the sample that command answered).

WALL_NS is ``time.time_ns()`` at reception (the clock of the ROS log lines).  Ends on
SIGINT/SIGTERM with exit code 0.
"""

import sys
import time

from nav_msgs.msg import Odometry
import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

# Reliable and volatile: matches every publisher of these topics, and never replays a
# history from before the probe's own start.
PROBE_QOS = QoSProfile(
    depth=100,
    history=HistoryPolicy.KEEP_LAST,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)


# One topic published by each node of the graph's side: scenario, controller,
# lidar_driver, imu_driver, mixer.
GRAPH_TOPICS = ('setpoint', 'cmd_wrench', 'lidar/pose', 'imu/data', 'motors/thrust_cmd')


def _ns(stamp) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def _at_rest(m: Odometry) -> bool:
    p, q, v, w = (
        m.pose.pose.position,
        m.pose.pose.orientation,
        m.twist.twist.linear,
        m.twist.twist.angular,
    )
    return not any((p.x, p.y, p.z, q.x, q.y, q.z, v.x, v.y, v.z, w.x, w.y, w.z))


def main(argv) -> int:
    """Record until a signal; return the exit code."""
    if len(argv) != 2:
        print('usage: two_hosts_probe.py OUT', file=sys.stderr)
        return 2
    rclpy.init(signal_handler_options=SignalHandlerOptions.ALL)
    out = open(argv[1], 'w', buffering=1)  # line-buffered: each line is flushed
    node = Node('link_probe')
    node.create_subscription(
        JointState,
        'motors/thrust_cmd',
        lambda m: out.write(f'cmd {_ns(m.header.stamp)} {time.time_ns()}\n'),
        PROBE_QOS,
    )
    node.create_subscription(
        Clock, '/clock', lambda m: out.write(f'clock {_ns(m.clock)} {time.time_ns()}\n'), PROBE_QOS
    )
    moved = []

    def on_truth(m: Odometry) -> None:
        if not moved and not _at_rest(m):
            moved.append(True)
            out.write(f'moved {_ns(m.header.stamp)} {time.time_ns()}\n')

    node.create_subscription(Odometry, 'sim/ground_truth', on_truth, PROBE_QOS)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    ready = False
    try:
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.05)
            if not ready and all(node.count_publishers(t) > 0 for t in GRAPH_TOPICS):
                ready = True
                out.write(f'ready 0 {time.time_ns()}\n')
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
        out.close()
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv))
