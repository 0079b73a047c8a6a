# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The disturbance_estimator node alone: a constant injected force, found on its topic."""

from __future__ import annotations

import math

from geometry_msgs.msg import PoseWithCovarianceStamped, WrenchStamped
import numpy as np
from sensor_msgs.msg import Imu

from quadfloat_ros.model.geometry import euler_from_quaternion, quaternion_from_euler
from quadfloat_ros.params import load_config
from quadfloat_ros.ros import messages, qos
from quadfloat_ros.sim.schedule import LidarSchedule

CFG = load_config()
FORCE_N = (0.012, -0.006)  # a 0.1 m/s current at -26.6 degrees: D v_c
TORQUE_N_M = 0.0005
RUN_S = 5.0
# The filter's 2 % settling times at the defaults (AxisObserver.settling_time_s, poses
# at 33 Hz): 1.85 s on x and y, 3.89 s on yaw.
SETTLED_S = (2.0, 2.0, 4.5)
TOLERANCE = 0.02


def _damped_mass(inertia: float, damping: float, force: float, t_s: float) -> float:
    """Position of a damped mass from rest under a constant force (closed form)."""
    tau = inertia / damping
    return force / damping * (t_s - tau * (1.0 - math.exp(-t_s / tau)))


def test_the_node_finds_a_constant_injected_force_within_its_settling_time(ros):
    """No thrust tilted (level, no torque): the hull moves only under the injected force
    and yaw torque, on the damped-mass closed form; every LiDAR pose is answered by an
    estimate of its stamp in odom, within 2 % of the force after 2 s (the torque after
    4.5 s), and not long before.  Every other LiDAR tick its achieved wrench is sent
    before its pose: the node must not predict past a pose it waits for, and its
    estimates are the core's, fed in order, exactly."""
    from quadfloat_ros.control.disturbance_observer import DisturbanceEstimator
    from quadfloat_ros.nodes.disturbance_estimator import DisturbanceEstimatorNode

    v = CFG.vehicle
    node = ros.node(DisturbanceEstimatorNode, {'plant.mode': 'lockstep'})
    out = ros.listen(WrenchStamped, 'disturbance/estimate', qos.LOCKSTEP_SUB)
    imu = ros.publisher(Imu, 'imu/data', qos.PUBLISHER)
    pose = ros.publisher(PoseWithCovarianceStamped, 'lidar/pose', qos.PUBLISHER)
    achieved = ros.publisher(WrenchStamped, 'mixer/achieved_wrench', qos.PUBLISHER)
    for topic in ('imu/data', 'lidar/pose', 'mixer/achieved_wrench'):
        ros.wait_for_subscribers(topic)
    tick_ns = int(1e9 / CFG.plant.control_rate_hz)
    schedule = LidarSchedule(CFG.plant.control_rate_hz, CFG.lidar.rate_hz)
    hold = (CFG.controller.base_thrust_n, 0.0, 0.0, 0.0)
    core = DisturbanceEstimator.from_config(CFG)
    reference = []
    for k in range(int(RUN_S * CFG.plant.control_rate_hz) + 1):
        t_ns = k * tick_ns
        t = t_ns / 1e9
        x, y = (_damped_mass(v.mass_kg, v.damping_linear[i], FORCE_N[i], t) for i in (0, 1))
        psi = _damped_mass(v.inertia_zz_kg_m2, v.damping_linear[5], TORQUE_N_M, t)
        q = quaternion_from_euler(0.0, 0.0, psi)
        attitude = euler_from_quaternion(q)  # what the node reads from the message
        imu.publish(
            messages.imu_msg(
                t_ns,
                'base_link',
                q,
                (0, 0, 0),
                (0, 0, 9.81),
                (1e-6,) * 3,
                (1e-6,) * 3,
                (1e-4,) * 3,
            )
        )
        lidar_tick = schedule.is_sample(t_ns)
        early = lidar_tick and len(reference) % 2 == 1
        if early:
            achieved.publish(messages.wrench_msg(t_ns, hold))
        if lidar_tick:
            pose.publish(messages.planar_pose_msg(t_ns, x, y, list(q), 1e-6, 1e-6))
            n = len(out)
            assert ros.spin_until(lambda n=n: len(out) == n + 1), f'no estimate at {t:.2f} s'
            est = core.correct(t_ns, (x, y), attitude[2])
            reference.append((est.force_x_n, est.force_y_n, est.torque_z_n_m))
        if not early:
            achieved.publish(messages.wrench_msg(t_ns, hold))
        core.predict(t_ns, attitude, hold)
    stamps = [messages.stamp_to_ns(m.header.stamp) for m in out]
    expected = [t for t in range(0, int(RUN_S * 1e9) + 1, tick_ns) if schedule.is_sample(t)]
    assert stamps == expected  # one per pose, of its stamp
    assert {m.header.frame_id for m in out} == {'odom'}
    t_s = np.array(stamps) / 1e9
    est = np.array([(m.wrench.force.x, m.wrench.force.y, m.wrench.torque.z) for m in out])
    np.testing.assert_array_equal(est, np.array(reference))
    truth = np.array([*FORCE_N, TORQUE_N_M])
    rel = np.abs(est - truth) / np.abs(truth)
    for axis, after in enumerate(SETTLED_S):
        settled = rel[t_s >= after, axis]
        assert settled.max() < TOLERANCE, (axis, settled.max())
    assert rel[t_s < 0.5, :2].max() > 0.2  # it takes time: the test can fail
    assert node.published == len(out) and node.skipped_poses == 0


def test_in_real_time_a_lost_pose_or_wrench_is_given_up_not_waited_for(ros):
    """Real time: the pose of 40 and 70 ms and the achieved wrench of 20 ms never come;
    the filter goes on once IMU samples REALTIME_WAIT_TICKS later are in, counting the
    poses skipped, and it waits at a pose still in that window."""
    from quadfloat_ros.nodes.disturbance_estimator import (
        REALTIME_WAIT_TICKS,
        DisturbanceEstimatorNode,
    )

    node = ros.node(DisturbanceEstimatorNode, {'plant.mode': 'realtime'})
    out = ros.listen(WrenchStamped, 'disturbance/estimate', qos.SENSOR_SUB)
    imu = ros.publisher(Imu, 'imu/data', qos.SENSOR_PUB)
    pose = ros.publisher(PoseWithCovarianceStamped, 'lidar/pose', qos.SENSOR_PUB)
    achieved = ros.publisher(WrenchStamped, 'mixer/achieved_wrench', qos.COMMAND)
    for topic in ('imu/data', 'lidar/pose', 'mixer/achieved_wrench'):
        ros.wait_for_subscribers(topic)
    tick = int(1e9 / CFG.plant.control_rate_hz)
    q = quaternion_from_euler(0.0, 0.0, 0.0)
    pose.publish(messages.planar_pose_msg(0, 0.0, 0.0, list(q), 1e-6, 1e-6))
    last = 12  # the LiDAR samples at 0, 40, 70, 100 ms, ...: 100 ms is within the window
    for k in range(last + 1):
        imu.publish(
            messages.imu_msg(
                k * tick,
                'base_link',
                q,
                (0, 0, 0),
                (0, 0, 9.81),
                (1e-6,) * 3,
                (1e-6,) * 3,
                (1e-4,) * 3,
            )
        )
        if k != 2:
            achieved.publish(messages.wrench_msg(k * tick, (2.0, 0.0, 0.0, 0.0)))
        assert ros.spin_until(lambda k=k: node._newest_imu_ns == k * tick)
    assert ros.spin_until(lambda: node._filter.t_ns == 10 * tick), node._filter.t_ns
    assert len(out) == 1 and node.skipped_poses == 2
    assert (last - 10) < REALTIME_WAIT_TICKS  # why it waits at 100 ms
