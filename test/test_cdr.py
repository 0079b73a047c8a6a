# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The CDR writers and readers of the per-tick path against rclpy's own serialiser.

A writer's bytes must deserialise (rclpy) into exactly the message the message
builders give for the same values, and a reader must return exactly the values of
what rclpy serialises, whatever the frame string's length (the alignment after it).
"""

import math
import struct

from geometry_msgs.msg import PoseWithCovarianceStamped, WrenchStamped
from mixer_probe import mission_status_msg
from nav_msgs.msg import Odometry
import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState, Range

from quadfloat_ros.ros import cdr, messages

FRAMES = ['', 'a', 'ab', 'abc', 'odom', 'imu_link', 'lidar_front', 'base_link_x']
STAMPS = [0, 1, 10_000_000, 1_999_999_999, 123_456_789_012]


def _rng(seed=1):
    return np.random.default_rng(seed)


def _floats(rng, n):
    return tuple(float(v) for v in rng.normal(size=n) * 10.0 ** rng.integers(-8, 4, n))


def _same(got, built):
    """``got`` equals ``built`` sent through rclpy (float32 fields rounded as on the
    wire), field by field."""
    sent = deserialize_message(serialize_message(built), type(built))
    assert got == sent, f'\n{got}\n!=\n{sent}'


# ------------------------------------------------------------------------------ writers
@pytest.mark.parametrize('frame', FRAMES)
def test_imu_writer_gives_the_message_rclpy_would(frame):
    rng = _rng(len(frame))
    cov = [_floats(rng, 3) for _ in range(3)]
    writer = messages.imu_writer(frame, *cov)
    for ns in STAMPS:
        q, w, a = _floats(rng, 4), _floats(rng, 3), _floats(rng, 3)
        got = deserialize_message(writer.write(ns, q, w, a), Imu)
        _same(got, messages.imu_msg(ns, frame, q, w, a, *cov))


def test_writers_take_numpy_floats_and_write_non_finite_values():
    writer = messages.imu_writer('imu_link', (1.0,) * 3, (2.0,) * 3, (3.0,) * 3)
    q = np.array([0.0, 0.0, math.sin(0.1), math.cos(0.1)])
    got = deserialize_message(
        writer.write(5, q, np.array([math.nan, math.inf, -math.inf]), [np.float64(1.5), 2, 3.0]),
        Imu,
    )
    assert (got.orientation.z, got.orientation.w) == (q[2], q[3])
    assert math.isnan(got.angular_velocity.x) and got.angular_velocity.y == math.inf
    assert got.linear_acceleration.y == 2.0


@pytest.mark.parametrize('frame', FRAMES)
def test_range_writer_rounds_to_float32_as_rclpy_does(frame):
    writer = messages.range_writer(frame, 0.44, 0.03, 2.0)
    for ns, value in zip(STAMPS, [0.65, 1.0 / 3.0, math.inf, -math.inf, 1e-30]):
        got = deserialize_message(writer.write(ns, value), Range)
        _same(got, messages.range_msg(ns, frame, value, 0.44, 0.03, 2.0))
        assert got.range == float(np.float32(value))


def test_odometry_writer_gives_the_message_rclpy_would():
    rng = _rng(3)
    writer = messages.odometry_writer()
    for ns in STAMPS:
        state = _floats(rng, 12)
        omega, v_body = _floats(rng, 3), _floats(rng, 3)
        quat = messages.quaternion_from_euler(*state[3:6])
        got = deserialize_message(
            messages.write_odometry(writer, ns, state, quat, omega, v_body), Odometry
        )
        _same(got, messages.odometry_msg(ns, state, omega, v_body))


def test_planar_pose_writer_gives_the_message_rclpy_would():
    rng = _rng(4)
    writer = messages.planar_pose_writer()
    for ns in STAMPS:
        x, y, var_x, var_y, var_xy = _floats(rng, 5)
        q = _floats(rng, 4)
        got = deserialize_message(
            writer.write(ns, x, y, q, var_x, var_y, var_xy), PoseWithCovarianceStamped
        )
        _same(got, messages.planar_pose_msg(ns, x, y, q, var_x, var_y, var_xy))


def test_wrench_and_thrust_writers_give_the_messages_rclpy_would():
    rng = _rng(5)
    wrench, thrust = messages.wrench_writer(), messages.thrust_cmd_writer()
    for ns in STAMPS:
        w, t = _floats(rng, 4), _floats(rng, 4)
        _same(deserialize_message(wrench.write(ns, w), WrenchStamped), messages.wrench_msg(ns, w))
        _same(deserialize_message(thrust.write(ns, t), JointState), messages.thrust_cmd_msg(ns, t))


def test_clock_writer():
    writer = messages.clock_writer()
    for ns in STAMPS:
        _same(deserialize_message(writer.write(ns), Clock), messages.clock_msg(ns))


# ------------------------------------------------------------------------------ readers
@pytest.mark.parametrize('frame', FRAMES)
def test_readers_return_exactly_what_rclpy_serialised(frame):
    rng = _rng(10 + len(frame))
    for ns in STAMPS:
        q, w, a = _floats(rng, 4), _floats(rng, 3), _floats(rng, 3)
        cov = [_floats(rng, 3) for _ in range(3)]
        imu = messages.imu_msg(ns, frame, q, w, a, *cov)
        got_ns, values = cdr.read_imu(serialize_message(imu))
        assert got_ns == ns
        assert values == (
            q
            + tuple(imu.orientation_covariance)
            + w
            + tuple(imu.angular_velocity_covariance)
            + a
            + tuple(imu.linear_acceleration_covariance)
        )

        r = float(np.float32(rng.normal()))
        assert cdr.read_range(
            serialize_message(messages.range_msg(ns, frame, r, 0.44, 0.03, 2.0))
        ) == (ns, r)

        wrench = WrenchStamped()
        wrench.header.stamp = messages.ns_to_stamp(ns)
        wrench.header.frame_id = frame
        six = _floats(rng, 6)
        (
            wrench.wrench.force.x,
            wrench.wrench.force.y,
            wrench.wrench.force.z,
            wrench.wrench.torque.x,
            wrench.wrench.torque.y,
            wrench.wrench.torque.z,
        ) = six
        assert cdr.read_wrench(serialize_message(wrench)) == (ns, six)

        pose = messages.planar_pose_msg(ns, *_floats(rng, 2), q, *_floats(rng, 3))
        pose.header.frame_id = frame
        pose.pose.pose.position.z = 0.25
        got_ns, values = cdr.read_pose_with_covariance(serialize_message(pose))
        p = pose.pose.pose
        assert (got_ns, values[:7]) == (ns, (p.position.x, p.position.y, 0.25) + q)
        assert values[7:] == tuple(pose.pose.covariance)
        assert cdr.read_stamp(serialize_message(pose)) == ns
        assert cdr.read_clock(serialize_message(messages.clock_msg(ns))) == ns


@pytest.mark.parametrize(
    'names,position,velocity,effort',
    [
        (['motor_1', 'motor_2', 'motor_3', 'motor_4'], [], [], [1.0, 2.0, 3.0, 4.0]),
        ([], [], [], []),
        (['a', 'bc', 'def', '', 'motör_5'], [0.5], [1.5, 2.5], [math.nan, math.inf, -1.0]),
        (['x' * 17], [1.0, 2.0, 3.0], [], [7.0]),
    ],
)
@pytest.mark.parametrize('frame', ['', 'abc', 'base_link'])
def test_joint_state_reader_returns_names_and_every_array(
    frame, names, position, velocity, effort
):
    msg = JointState()
    msg.header.stamp = messages.ns_to_stamp(1_500_000_000)
    msg.header.frame_id = frame
    msg.name, msg.position, msg.velocity, msg.effort = names, position, velocity, effort
    ns, got_names, p, v, e = cdr.read_joint_state(serialize_message(msg))
    assert (ns, got_names, list(p), list(v)) == (1_500_000_000, names, position, velocity)
    np.testing.assert_array_equal(e, effort)


def _big_endian_wrench(ns, frame, six):
    body = bytearray(b'\x00\x00\x00\x00')
    sec, nanosec = divmod(ns, cdr.NS_PER_S)
    name = frame.encode() + b'\x00'
    body += struct.pack('>iII', sec, nanosec, len(name)) + name
    body += bytes((-(len(body) - 4)) % 8)
    return bytes(body + struct.pack('>6d', *six))


def test_big_endian_payloads_are_read():
    six = (0.0, 0.0, 2.0, 0.1, -0.2, 0.3)
    assert cdr.read_wrench(_big_endian_wrench(7_000_000_123, 'base_link', six)) == (
        7_000_000_123,
        six,
    )


def test_other_encapsulations_and_damaged_payloads_are_refused():
    good = serialize_message(
        messages.imu_msg(
            5, 'imu_link', (0, 0, 0, 1), (0, 0, 0), (0, 0, 9.8), (1,) * 3, (1,) * 3, (1,) * 3
        )
    )
    for header in (b'\x00\x07\x00\x00', b'\x00\x03\x00\x00', b'\x01\x01\x00\x00'):
        with pytest.raises(cdr.CdrUnsupported):
            cdr.read_imu(header + good[4:])
    for damaged in (b'', good[:3], good[:20], good[:-100], good[:12] + b'\xff' * 4 + good[16:]):
        with pytest.raises(cdr.CdrError):
            cdr.read_imu(damaged)
    thrust = serialize_message(messages.thrust_cmd_msg(5, (1.0, 2.0, 3.0, 4.0)))
    for cut in (18, 30, 75, 90):
        with pytest.raises(cdr.CdrError):
            cdr.read_joint_state(thrust[:cut])
    with pytest.raises(cdr.CdrError, match='UTF-8'):
        cdr.read_joint_state(thrust.replace(b'motor_2', b'motor\xff2'))


# ------------------------------------------------------------------------------ messages
def test_message_readers_fall_back_to_rclpy_for_other_encapsulations(monkeypatch):
    imu = messages.imu_msg(
        42,
        'imu_link',
        (0.0, 0.0, 0.0, 1.0),
        (0.1, 0.2, 0.3),
        (0.0, 0.0, 9.81),
        (1e-6,) * 3,
        (1e-6,) * 3,
        (1e-4,) * 3,
    )
    data = serialize_message(imu)
    direct = messages.imu_from_cdr(data)

    def unsupported(_data):
        raise cdr.CdrUnsupported('test')

    monkeypatch.setattr(cdr, 'read_imu', unsupported)
    assert messages.imu_from_cdr(data) == direct


def test_message_readers_name_what_is_wrong():
    with pytest.raises(messages.MessageError, match='Imu'):
        messages.imu_from_cdr(b'\x00\x01\x00\x00\x00')
    nan_imu = serialize_message(
        messages.imu_msg(
            42,
            'imu_link',
            (0.0, 0.0, 0.0, 1.0),
            (math.nan, 0.2, 0.3),
            (0.0, 0.0, 9.81),
            (1e-6,) * 3,
            (1e-6,) * 3,
            (1e-4,) * 3,
        )
    )
    with pytest.raises(messages.MessageError, match='angular_velocity.x'):
        messages.imu_sample_from_cdr(nan_imu)
    lateral = WrenchStamped()
    lateral.wrench.force.y = 0.5
    with pytest.raises(messages.MessageError, match='force.x/y'):
        messages.wrench_from_cdr(serialize_message(lateral))


MISSION_VALUES = {
    'phase': 'hold',
    'station': '1',
    'heading_setpoint_deg': '90.0',
    'setpoint_x_m': '5.0',
    'setpoint_y_m': '0.0',
    'along_std_m': '0.114',
    'current_estimate_m_s': '-0.1001',
    'face_fix': '0',
    'cause': 'mission_lateral_deviation',
    'detail': 'lateral deviation beyond 0.05 m for 2.01 s > failsafe.lateral_time_s = 2.0',
}


@pytest.mark.parametrize('frame', FRAMES[:5])
@pytest.mark.parametrize('hardware_id', ['', 'p', 'example_pipe'])
@pytest.mark.parametrize('values', [MISSION_VALUES, {}, {'cause': '', 'detail': 'é'}])
def test_the_first_diagnostic_status_is_read_as_rclpy_serialised_it(frame, hardware_id, values):
    data = serialize_message(mission_status_msg(10_000_000, frame, 1, 'hold', values, hardware_id))
    assert cdr.read_first_diagnostic_status(data) == (10_000_000, 1, 'mission', 'hold', values)
    assert messages.diagnostic_status_from_cdr(data) == (10_000_000, 1, 'hold', values)


def test_diagnostic_status_reader_falls_back_to_rclpy_and_refuses_damage(monkeypatch):
    from diagnostic_msgs.msg import DiagnosticArray

    data = serialize_message(mission_status_msg(7, 'odom', 2, 'stopped', MISSION_VALUES))
    for cut in (20, 40, 80, len(data) - 10):
        with pytest.raises(cdr.CdrError):
            cdr.read_first_diagnostic_status(data[:cut])
    with pytest.raises(messages.MessageError, match='DiagnosticArray: no status'):
        messages.diagnostic_status_from_cdr(serialize_message(DiagnosticArray()))
    direct = messages.diagnostic_status_from_cdr(data)
    keys = ('phase', 'cause', 'detail', 'not_sent')
    some = messages.diagnostic_status_from_cdr(data, keys)
    assert some == (7, 2, 'stopped', {k: MISSION_VALUES[k] for k in keys[:3]})

    def unsupported(*_args):
        raise cdr.CdrUnsupported('test')

    monkeypatch.setattr(cdr, 'read_first_diagnostic_status', unsupported)
    assert messages.diagnostic_status_from_cdr(data) == direct == (7, 2, 'stopped', MISSION_VALUES)
    assert messages.diagnostic_status_from_cdr(data, keys) == some
    with pytest.raises(messages.MessageError, match='DiagnosticArray: no status'):
        messages.diagnostic_status_from_cdr(serialize_message(DiagnosticArray()))
