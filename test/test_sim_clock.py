# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""One raw /clock subscription per process sets the sim time of every node in it."""

from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from quadfloat_ros.ros import messages, qos
from quadfloat_ros.ros.sim_clock import share_sim_clock


def _clock_subscriptions(nodes):
    return [s for n in nodes for s in n.subscriptions if s.topic_name.endswith('/clock')]


def test_every_sim_time_node_follows_one_shared_clock_subscription(ros):
    on_sim = [
        ros.add(
            Node(
                name,
                context=ros.context,
                parameter_overrides=[Parameter('use_sim_time', value=True)],
            )
        )
        for name in ('a', 'b', 'c')
    ]
    wall = ros.add(Node('wall', context=ros.context))
    # rclpy gives each sim-time node a /clock subscription of its own.
    assert len(_clock_subscriptions(on_sim)) == 3
    shared = share_sim_clock([*on_sim, wall])
    assert shared is not None
    assert len(_clock_subscriptions(on_sim + [wall])) == 1
    pub = ros.publisher(Clock, '/clock', qos.CLOCK_PUB)
    for k, ns in enumerate((1_500_000_000, 2_250_000_000)):
        pub.publish(Clock(clock=messages.ns_to_stamp(ns)))
        assert ros.spin_until(
            lambda ns=ns: all(n.get_clock().now().nanoseconds == ns for n in on_sim)
        )
        assert shared.received == k + 1
    assert wall.get_clock().now().nanoseconds > 10**18  # still the system's time
    # The QoS of rclpy's own subscription: a best-effort /clock (a bag player) matches.
    best_effort = ros.probe.create_publisher(
        Clock, '/clock', QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
    )
    assert ros.spin_until(lambda: best_effort.get_subscription_count() >= 1)
    best_effort.publish(Clock(clock=messages.ns_to_stamp(3_000_000_000)))
    assert ros.spin_until(lambda: on_sim[0].get_clock().now().nanoseconds == 3_000_000_000)


def test_no_sim_time_node_no_subscription(ros):
    node = ros.add(Node('plain', context=ros.context))
    assert share_sim_clock([node]) is None
    assert _clock_subscriptions([node]) == []


def test_the_scenario_reads_clock_from_the_shared_subscription(ros):
    from quadfloat_ros.nodes.scenario import ScenarioNode

    scenario = ros.node(ScenarioNode, {'name': 'hold', 'duration_s': 0.5})
    assert len(_clock_subscriptions([scenario])) == 2  # its own and rclpy's
    share_sim_clock([scenario])
    assert len(_clock_subscriptions([scenario])) == 1
    pub = ros.publisher(Clock, '/clock', qos.CLOCK_PUB)
    ros.wait_for_subscribers('/clock')
    pub.publish(Clock(clock=messages.ns_to_stamp(400_000_000)))
    assert ros.spin_until(lambda: scenario.get_clock().now().nanoseconds == 400_000_000)
    assert not scenario.finished.done()
    pub.publish(Clock(clock=messages.ns_to_stamp(500_000_000)))  # the end: the run is over
    assert ros.spin_until(scenario.finished.done) and scenario.finished.result() == 0
