# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Each node alone, driven by a probe: inputs in, outputs checked against the core."""

import math

from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped, WrenchStamped
import numpy as np
import pytest
from rclpy.parameter import Parameter
from sensor_msgs.msg import Imu, Range

from quadfloat_ros.control.controllers import PoseController
from quadfloat_ros.control.estimation import estimate_planar_position
from quadfloat_ros.model.environment import Environment
from quadfloat_ros.model.geometry import euler_from_quaternion, quaternion_from_euler
from quadfloat_ros.model.sensors import LidarModel, correct_imu
from quadfloat_ros.params import ConfigError, load_config
from quadfloat_ros.ros import messages, qos

CFG = load_config()


def _imu(ns, quat, omega=(0.0, 0.0, 0.0), accel=(0.0, 0.0, 9.81), frame='imu_link'):
    return messages.imu_msg(ns, frame, quat, omega, accel, (1e-6,) * 3, (1e-6,) * 3, (1e-4,) * 3)


# ----------------------------------------------------------------------------- imu_driver
def test_imu_driver_corrects_mounting_and_bias(ros):
    from quadfloat_ros.nodes.imu_driver import ImuDriverNode

    mount = [0.0, 0.0, math.pi / 2]
    bias = [0.01, -0.02, 0.005]
    ros.node(ImuDriverNode, {'imu.mounting_rpy_rad': mount, 'imu.gyro_bias_rad_s': bias})
    out = ros.listen(Imu, 'imu/data', qos.SENSOR_SUB)
    pub = ros.publisher(Imu, 'imu/raw', qos.SENSOR_PUB)
    ros.wait_for_subscribers('imu/raw')
    q = quaternion_from_euler(0.05, -0.03, 0.7)
    raw = (q, (0.1, 0.2, 0.3), (0.5, -0.4, 9.7))
    pub.publish(_imu(123_000_000, *raw))
    assert ros.spin_until(lambda: len(out) == 1)
    expected = correct_imu(
        raw,
        CFG.imu.__class__(
            **{
                **CFG.imu.__dict__,
                'mounting_rpy_rad': tuple(mount),
                'gyro_bias_rad_s': tuple(bias),
            }
        ),
    )
    got = out[0]
    assert messages.stamp_to_ns(got.header.stamp) == 123_000_000
    assert got.header.frame_id == 'base_link'
    np.testing.assert_allclose(messages.imu_arrays(got)[1], expected.angular_velocity, atol=1e-12)
    np.testing.assert_allclose(messages.imu_arrays(got)[2], expected.specific_force, atol=1e-12)
    # Mounting yawed by +90 degrees: the body rates are the IMU's rotated back.
    np.testing.assert_allclose(
        expected.angular_velocity, [-(0.2 + 0.02), 0.1 - 0.01, 0.3 - 0.005], atol=1e-12
    )


def test_imu_driver_drops_non_finite_samples(ros):
    from quadfloat_ros.nodes.imu_driver import ImuDriverNode

    node = ros.node(ImuDriverNode)
    out = ros.listen(Imu, 'imu/data', qos.SENSOR_SUB)
    pub = ros.publisher(Imu, 'imu/raw', qos.SENSOR_PUB)
    ros.wait_for_subscribers('imu/raw')
    q = quaternion_from_euler(0.0, 0.0, 0.0)
    pub.publish(_imu(1, q, omega=(math.nan, 0.0, 0.0)))
    pub.publish(_imu(2, q, accel=(0.0, math.inf, 9.8)))
    pub.publish(_imu(3, q))
    assert ros.spin_until(lambda: len(out) == 1)
    assert ros.spin_until(lambda: node.rejected == 2)
    assert messages.stamp_to_ns(out[0].header.stamp) == 3


# ----------------------------------------------------------------------------- lidar_driver
def test_lidar_driver_recovers_position_with_tilt_and_yaw(ros):
    from quadfloat_ros.nodes.lidar_driver import LidarDriverNode

    ros.node(LidarDriverNode, {'lidar.noise_std_m': 0.0, 'lidar.quantum_m': 0.0})
    out = ros.listen(PoseWithCovarianceStamped, 'lidar/pose', qos.SENSOR_SUB)
    front = ros.publisher(Range, 'lidar/front/range', qos.SENSOR_PUB)
    left = ros.publisher(Range, 'lidar/left/range', qos.SENSOR_PUB)
    imu = ros.publisher(Imu, 'imu/data', qos.SENSOR_PUB)
    for topic in ('lidar/front/range', 'lidar/left/range', 'imu/data'):
        ros.wait_for_subscribers(topic)
    lidar_p = CFG.lidar.__class__(**{**CFG.lidar.__dict__, 'noise_std_m': 0.0, 'quantum_m': 0.0})
    env = Environment(CFG.environment)
    model = LidarModel(lidar_p, env, seed=1)
    truth = (0.12, -0.08, 0.0, 0.04, -0.03, 0.6)
    state = np.array(list(truth) + [0.0] * 6)
    reading = model.sample(state)
    ns = 500_000_000
    q = quaternion_from_euler(*truth[3:6])
    # The IMU sample comes first here; the pair must still be matched to it by stamp.
    imu.publish(_imu(ns - 10_000_000, quaternion_from_euler(0.0, 0.0, 0.0), frame='base_link'))
    imu.publish(_imu(ns, q, frame='base_link'))
    for pub, r in ((front, reading.front_range_m), (left, reading.left_range_m)):
        pub.publish(messages.range_msg(ns, 'x', r, 0.44, 0.03, 2.0))
    assert ros.spin_until(lambda: len(out) == 1)
    got = out[0].pose.pose
    assert messages.stamp_to_ns(out[0].header.stamp) == ns
    assert got.position.x == pytest.approx(truth[0], abs=1e-6)
    assert got.position.y == pytest.approx(truth[1], abs=1e-6)
    assert euler_from_quaternion(
        (got.orientation.x, got.orientation.y, got.orientation.z, got.orientation.w)
    )[2] == pytest.approx(truth[5], abs=1e-9)
    # sensor_msgs/Range carries float32: the node sees the ranges rounded to it.
    expected = estimate_planar_position(
        float(np.float32(reading.front_range_m)),
        float(np.float32(reading.left_range_m)),
        *truth[3:6],
        env,
        lidar_p,
    )
    assert got.position.x == pytest.approx(expected.x_m, abs=1e-12)


def test_lidar_driver_pairs_histories_delivered_topic_by_topic(ros):
    """All front ranges, then all left ranges (as two transient-local histories reach a
    reader that matched late): every pair still gives its pose, in stamp order."""
    from quadfloat_ros.nodes.lidar_driver import LidarDriverNode

    node = ros.node(LidarDriverNode, {'lidar.noise_std_m': 0.0, 'lidar.quantum_m': 0.0})
    out = ros.listen(PoseWithCovarianceStamped, 'lidar/pose', qos.LOCKSTEP_SUB)
    pubs = {
        topic: ros.publisher(cls, topic, qos.SENSOR_PUB)
        for topic, cls in (
            ('imu/data', Imu),
            ('lidar/front/range', Range),
            ('lidar/left/range', Range),
        )
    }
    for topic in pubs:
        ros.wait_for_subscribers(topic)
    lidar_p = CFG.lidar.__class__(**{**CFG.lidar.__dict__, 'noise_std_m': 0.0, 'quantum_m': 0.0})
    model = LidarModel(lidar_p, Environment(CFG.environment), seed=1)
    period_ns = 30_000_000
    stamps = [k * period_ns for k in range(40)]
    truth = [(0.1 + 0.002 * k, -0.05 + 0.001 * k, 0.0, 0.0, 0.0, 0.01 * k) for k in range(40)]
    readings = [model.sample(np.array(list(t) + [0.0] * 6)) for t in truth]
    for ns, t in zip(stamps, truth):
        pubs['imu/data'].publish(_imu(ns, quaternion_from_euler(*t[3:6]), frame='base_link'))
    assert ros.spin_until(lambda: node.received['imu/data'] == len(stamps))
    for side in ('front', 'left'):
        topic = f'lidar/{side}/range'
        for ns, r in zip(stamps, readings):
            value = r.front_range_m if side == 'front' else r.left_range_m
            pubs[topic].publish(messages.range_msg(ns, 'x', value, 0.44, 0.03, 2.0))
        # The whole history of this topic is in before the other's first sample.
        assert ros.spin_until(lambda t=topic: node.received[t] == len(stamps))
    assert ros.spin_until(lambda: len(out) == len(stamps))
    assert [messages.stamp_to_ns(m.header.stamp) for m in out] == stamps
    for msg, t in zip(out, truth):
        assert msg.pose.pose.position.x == pytest.approx(t[0], abs=1e-5)
        assert msg.pose.pose.position.y == pytest.approx(t[1], abs=1e-5)
    assert node.unmatched_attitudes == 0


# ----------------------------------------------------------------------------- controller
def _controller_io(ros, params=None):
    from quadfloat_ros.nodes.controller import ControllerNode

    # Real time unless asked: samples are answered as they come (lockstep: see below).
    node = ros.node(ControllerNode, {'plant.mode': 'realtime', **(params or {})})
    out = ros.listen(WrenchStamped, 'cmd_wrench', qos.COMMAND)
    sp = ros.publisher(PoseStamped, 'setpoint', qos.SETPOINT)
    pose = ros.publisher(PoseWithCovarianceStamped, 'lidar/pose', qos.SENSOR_PUB)
    imu = ros.publisher(Imu, 'imu/data', qos.SENSOR_PUB)
    for topic in ('setpoint', 'lidar/pose', 'imu/data'):
        ros.wait_for_subscribers(topic)
    return node, out, sp, pose, imu


def test_controller_matches_core_and_waits_for_a_setpoint(ros):
    node, out, sp, pose, imu = _controller_io(ros)
    q0 = quaternion_from_euler(0.0, 0.0, 0.1)
    imu.publish(_imu(0, q0, frame='base_link'))
    # No setpoint yet: nothing may be commanded.
    assert not ros.spin_until(lambda: len(out) > 0, timeout_s=0.5)
    sp.publish(messages.setpoint_msg(0, 0.0, 0.1, 0.2))
    pose.publish(messages.planar_pose_msg(5_000_000, 0.01, -0.02, list(q0), 1e-6, 1e-6))
    assert ros.spin_until(lambda: node._ctl.setpoints and node._ctl.poses)
    reference = PoseController(CFG.controller)
    expected = []
    for k in range(1, 4):
        ns = k * 10_000_000
        imu.publish(_imu(ns, q0, frame='base_link'))
        assert ros.spin_until(lambda k=k: len(out) == k)
        w = reference.update((0.0, 0.1, 0.2), (0.01, -0.02, 0.1), 0.01)
        expected.append(w)
        got = out[-1]
        assert messages.stamp_to_ns(got.header.stamp) == ns
        np.testing.assert_allclose(messages.wrench_from_msg(got), tuple(w), atol=1e-12)
    # Target on the left (+y): negative roll torque; target yaw ahead: positive yaw torque.
    assert expected[0].tau_phi_n_m < 0 and expected[0].tau_psi_n_m > 0


def test_lockstep_controller_answers_a_sample_once_its_scheduled_inputs_are_in(ros):
    # Lockstep: sample t waits for a setpoint, the pose of the newest LiDAR sample
    # before t (33 Hz on the 100 Hz grid: 0, 40 ms, ...) and the achieved wrench of the
    # previous answer, in whatever order they come; then it is answered exactly once.
    node, out, sp, pose, imu = _controller_io(ros, {'plant.mode': 'lockstep'})
    achieved = ros.publisher(WrenchStamped, 'mixer/achieved_wrench', qos.PUBLISHER)
    ros.wait_for_subscribers('mixer/achieved_wrench')
    q0 = quaternion_from_euler(0.0, 0.0, 0.0)
    imu.publish(_imu(0, q0, frame='base_link'))
    assert not ros.spin_until(lambda: len(out) > 0, timeout_s=0.3)  # no setpoint yet
    sp.publish(messages.setpoint_msg(0, 0.0, 0.1, 0.0))
    assert ros.spin_until(lambda: len(out) == 1)  # t = 0 needs no pose, no achieved
    imu.publish(_imu(10_000_000, q0, frame='base_link'))
    assert not ros.spin_until(lambda: len(out) > 1, timeout_s=0.3)  # pose of 0, achieved 0
    achieved.publish(messages.wrench_msg(0, messages.wrench_from_msg(out[0])))
    assert not ros.spin_until(lambda: len(out) > 1, timeout_s=0.3)  # still the pose of 0
    pose.publish(messages.planar_pose_msg(0, 0.01, 0.0, list(q0), 1e-6, 1e-6))
    assert ros.spin_until(lambda: len(out) == 2)
    assert messages.stamp_to_ns(out[1].header.stamp) == 10_000_000
    imu.publish(_imu(10_000_000, q0, frame='base_link'))  # a repeat: not answered again
    assert not ros.spin_until(lambda: len(out) > 2, timeout_s=0.3)
    assert node.updates == 2


def test_controller_rejects_a_setpoint_in_another_frame_naming_it(ros):
    node, out, sp, _pose, imu = _controller_io(ros)
    wrong = messages.setpoint_msg(0, 0.5, 0.5, 0.0)
    wrong.header.frame_id = 'base_link'
    sp.publish(wrong)
    assert ros.spin_until(lambda: node.rejected_setpoints == 1)
    assert node._ctl.setpoints == []
    # Nothing commanded on it: without a valid setpoint a sample is not answered.
    imu.publish(_imu(10_000_000, quaternion_from_euler(0.0, 0.0, 0.0), frame='base_link'))
    assert not ros.spin_until(lambda: len(out) > 0, timeout_s=0.3)
    with pytest.raises(messages.MessageError, match="frame_id = 'base_link': must be 'odom'"):
        messages.setpoint_from_msg(wrong)
    sp.publish(messages.setpoint_msg(0, 0.5, 0.5, 0.0))  # the same in odom: accepted
    assert ros.spin_until(lambda: len(node._ctl.setpoints) == 1)


def test_controller_zero_tilt_torque_without_pose(ros):
    _, out, sp, _pose, imu = _controller_io(ros)
    sp.publish(messages.setpoint_msg(0, 0.5, 0.5, 0.0))
    q0 = quaternion_from_euler(0.0, 0.0, 0.0)
    imu.publish(_imu(10_000_000, q0, frame='base_link'))
    assert ros.spin_until(lambda: len(out) == 1)
    w = messages.wrench_from_msg(out[0])
    assert w[1] == 0.0 and w[2] == 0.0
    assert w[0] == pytest.approx(CFG.controller.base_thrust_n)


def test_controller_rejects_invalid_gain_at_run_time(ros):
    node, *_ = _controller_io(ros)
    result = node.set_parameters([Parameter('controller.kp_y', value=-1.0)])[0]
    assert not result.successful and 'controller.kp_y' in result.reason
    result = node.set_parameters([Parameter('controller.kp_y', value=0.7)])[0]
    assert result.successful
    assert node._ctl.params.kp_y == 0.7


def test_bad_parameter_at_start_names_it(ros):
    from quadfloat_ros.nodes.controller import ControllerNode

    with pytest.raises(ConfigError, match='controller.torque_limit_yaw_n_m'):
        ros.node(ControllerNode, {'controller.torque_limit_yaw_n_m': -0.1})


# ----------------------------------------------------------------------------- QoS events
def test_incompatible_qos_is_said_once_naming_topic_node_policy_and_contract(ros):
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, qos_profile_sensor_data

    from quadfloat_ros.nodes.imu_driver import ImuDriverNode
    from quadfloat_ros.ros.qos_events import IncompatibleQos

    node = ros.node(ImuDriverNode, {'plant.mode': 'realtime'})
    other = ros.add(Node('foreign_reader', context=ros.context))
    # A reliable reader of what real time publishes as sensor data (publisher side).
    other.create_subscription(Imu, 'imu/data', lambda _m: None, QoSProfile(depth=5))
    assert ros.spin_until(lambda: len(node.qos_incompatible) == 1)
    line = node.qos_incompatible[0]
    assert line.startswith('incompatible QoS on /imu/data, policy RELIABILITY: subscription ')
    assert '/foreign_reader requests reliable, volatile' in line
    assert 'offers best effort, volatile, depth 5' in line
    assert 'receives nothing from /imu_driver' in line
    assert 'plant.mode realtime' in line
    # Realtime: imu/raw is best effort here, so a sensor-data driver matches (no event).
    pub = other.create_publisher(Imu, 'imu/raw', qos_profile_sensor_data)
    assert ros.spin_until(lambda: pub.get_subscription_count() == 1)
    assert not ros.spin_until(lambda: len(node.qos_incompatible) > 1, timeout_s=0.5)

    # Lockstep: the same sensor-data publisher can never reach the driver: it stops.
    lockstep = ros.node(ImuDriverNode, {'plant.mode': 'lockstep'}, namespace='/ls')
    other.create_publisher(Imu, '/ls/imu/raw', qos_profile_sensor_data)
    with pytest.raises(IncompatibleQos, match=r'incompatible QoS on /ls/imu/raw, policy '):
        ros.spin_until(lambda: False, timeout_s=10)
    assert 'publisher /foreign_reader offers best effort, volatile' in lockstep.qos_incompatible[0]


def test_realtime_commands_are_reliable_and_volatile_with_a_short_history(ros):
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

    from quadfloat_ros.nodes.mixer import MixerNode

    node = ros.node(MixerNode, {'plant.mode': 'realtime'})
    assert ros.spin_until(lambda: ros.probe.count_publishers('/motors/thrust_cmd') == 1)
    (info,) = ros.probe.get_publishers_info_by_topic('/motors/thrust_cmd')
    assert info.qos_profile.reliability == ReliabilityPolicy.RELIABLE
    assert info.qos_profile.durability == DurabilityPolicy.VOLATILE
    # The boundary publisher's QoS is a parameter a parameters file may set.
    assert node.get_parameter('qos_overrides./motors/thrust_cmd.publisher.depth').value == 10


def test_a_stray_incompatible_publisher_beside_the_graphs_own_is_only_logged(ros):
    from rclpy.node import Node
    from rclpy.qos import qos_profile_sensor_data

    from quadfloat_ros.nodes.imu_driver import ImuDriverNode

    node = ros.node(ImuDriverNode, {'plant.mode': 'lockstep'})
    own = ros.publisher(Imu, 'imu/raw', qos.SENSOR_PUB)  # what the graph's plant offers
    ros.wait_for_subscribers('imu/raw')
    stray = ros.add(Node('stray', context=ros.context))
    stray.create_publisher(Imu, 'imu/raw', qos_profile_sensor_data)
    assert ros.spin_until(lambda: len(node.qos_incompatible) == 1)  # no IncompatibleQos
    assert 'publisher /stray offers best effort, volatile' in node.qos_incompatible[0]
    out = ros.listen(Imu, 'imu/data', qos.LOCKSTEP_SUB)
    own.publish(_imu(5, quaternion_from_euler(0.0, 0.0, 0.0)))
    assert ros.spin_until(lambda: len(out) == 1)  # the lockstep goes on
