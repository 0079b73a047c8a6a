# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Conversions between the core's plain values and standard ROS messages.

Nodes call these and nothing else touches message fields, so the hardware boundary is
written down once; stamps are integer nanoseconds.  Message objects (``*_msg``,
``*_from_msg``) and, for the per-tick path, the same messages as bytes (``*_writer``,
``*_from_cdr``, on :mod:`~quadfloat_ros.ros.cdr`).
"""

from __future__ import annotations

from collections.abc import Collection, Sequence
import math

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState, Range

from quadfloat_ros.model.geometry import euler_from_quaternion, quaternion_from_euler
from quadfloat_ros.ros import cdr
from quadfloat_ros.ros.errors import MessageError
from quadfloat_ros.safety.limits import MOTOR_NAMES
from quadfloat_ros.sim.schedule import NS_PER_S

# A variance that says 'this axis was not measured' to any consumer of a pose.
UNOBSERVED_VARIANCE_M2 = 1e6


def ns_to_stamp(ns: int) -> Time:
    """Integer nanoseconds -> builtin_interfaces/Time."""
    return Time(sec=ns // NS_PER_S, nanosec=ns % NS_PER_S)


def stamp_to_ns(stamp: Time) -> int:
    """builtin_interfaces/Time -> integer nanoseconds."""
    return stamp.sec * NS_PER_S + stamp.nanosec


def clock_msg(ns: int) -> Clock:
    """A /clock message at ``ns``."""
    return Clock(clock=ns_to_stamp(ns))


def thrust_cmd_msg(ns: int, thrusts_n: Sequence[float]) -> JointState:
    """``motors/thrust_cmd``: effort = thrust of motor_1..motor_4 in N."""
    msg = JointState()
    msg.header.stamp = ns_to_stamp(ns)
    msg.name = list(MOTOR_NAMES)
    msg.effort = [float(t) for t in thrusts_n]
    return msg


def wrench_msg(ns: int, wrench: Sequence[float], frame_id: str = 'base_link') -> WrenchStamped:
    """(T_tot, tau_phi, tau_theta, tau_psi) -> WrenchStamped (force.z, torque.xyz)."""
    msg = WrenchStamped()
    msg.header.stamp = ns_to_stamp(ns)
    msg.header.frame_id = frame_id
    msg.wrench.force.z = float(wrench[0])
    msg.wrench.torque.x = float(wrench[1])
    msg.wrench.torque.y = float(wrench[2])
    msg.wrench.torque.z = float(wrench[3])
    return msg


def wrench_from_msg(msg: WrenchStamped) -> tuple[float, float, float, float]:
    """WrenchStamped -> (T_tot, tau_phi, tau_theta, tau_psi); force.x/y must be zero.

    Values are returned as they are (the mixer's safety check rejects non-finite ones).
    """
    w = msg.wrench
    if w.force.x != 0.0 or w.force.y != 0.0:
        raise MessageError(
            f'wrench.force.x/y = ({w.force.x}, {w.force.y}): the rotors '
            f'give thrust along body z only; must be 0'
        )
    return (w.force.z, w.torque.x, w.torque.y, w.torque.z)


def imu_msg(
    ns: int,
    frame_id: str,
    quat_xyzw: Sequence[float],
    omega: Sequence[float],
    accel: Sequence[float],
    cov_orientation: Sequence[float],
    cov_omega: Sequence[float],
    cov_accel: Sequence[float],
) -> Imu:
    """Build an Imu message; covariances are given as 3 diagonal variances each."""
    msg = Imu()
    msg.header.stamp = ns_to_stamp(ns)
    msg.header.frame_id = frame_id
    (msg.orientation.x, msg.orientation.y, msg.orientation.z, msg.orientation.w) = (
        float(v) for v in quat_xyzw
    )
    (msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z) = (
        float(v) for v in omega
    )
    (msg.linear_acceleration.x, msg.linear_acceleration.y, msg.linear_acceleration.z) = (
        float(v) for v in accel
    )
    msg.orientation_covariance = _diag(cov_orientation)
    msg.angular_velocity_covariance = _diag(cov_omega)
    msg.linear_acceleration_covariance = _diag(cov_accel)
    return msg


def _diag(variances: Sequence[float]) -> list:
    out = [0.0] * 9
    out[0], out[4], out[8] = (float(v) for v in variances)
    return out


def imu_arrays(msg: Imu) -> tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...]]:
    """Imu -> (quaternion xyzw, angular velocity, linear acceleration), all finite.

    :raises MessageError: naming the first non-finite field.
    """
    q = (msg.orientation.x, msg.orientation.y, msg.orientation.z, msg.orientation.w)
    w = (msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z)
    a = (msg.linear_acceleration.x, msg.linear_acceleration.y, msg.linear_acceleration.z)
    _check_imu(q, w, a)
    return q, w, a


def _check_imu(q: tuple[float, ...], w: tuple[float, ...], a: tuple[float, ...]) -> None:
    if not all(map(math.isfinite, q + w + a)):
        for label, values in (
            ('orientation', q),
            ('angular_velocity', w),
            ('linear_acceleration', a),
        ):
            for axis, v in zip('xyzw', values):
                if not math.isfinite(v):
                    raise MessageError(f'{label}.{axis} = {v}: not finite')
    if q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3] < 0.5:
        raise MessageError(f'orientation = {q}: not a unit quaternion')


def range_msg(
    ns: int,
    frame_id: str,
    distance_m: float,
    field_of_view_rad: float,
    min_range_m: float,
    max_range_m: float,
) -> Range:
    """A VL53L0X reading as sensor_msgs/Range (REP 117: +inf beyond max range)."""
    msg = Range()
    msg.header.stamp = ns_to_stamp(ns)
    msg.header.frame_id = frame_id
    msg.radiation_type = Range.INFRARED
    msg.field_of_view = float(field_of_view_rad)
    msg.min_range = float(min_range_m)
    msg.max_range = float(max_range_m)
    msg.range = float(distance_m)
    return msg


def odometry_msg(
    ns: int, state: Sequence[float], omega_b: Sequence[float], v_body: Sequence[float]
) -> Odometry:
    """Ground truth as nav_msgs/Odometry, ``odom`` -> ``base_link``.

    Pose in odom; twist in base_link (the child frame), as nav_msgs specifies.
    """
    msg = Odometry()
    msg.header.stamp = ns_to_stamp(ns)
    msg.header.frame_id = ODOM_FRAME
    msg.child_frame_id = 'base_link'
    p = msg.pose.pose
    p.position.x, p.position.y, p.position.z = (float(state[0]), float(state[1]), float(state[2]))
    q = quaternion_from_euler(float(state[3]), float(state[4]), float(state[5]))
    p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w = (float(v) for v in q)
    t = msg.twist.twist
    t.linear.x, t.linear.y, t.linear.z = (float(v) for v in v_body)
    t.angular.x, t.angular.y, t.angular.z = (float(v) for v in omega_b)
    return msg


def setpoint_msg(
    ns: int, x_m: float, y_m: float, yaw_rad: float, frame_id: str | None = None
) -> PoseStamped:
    """A setpoint (x_d, y_d, psi_d) in odom (``frame_id``: prefixed), effective from ``ns``."""
    msg = PoseStamped()
    msg.header.stamp = ns_to_stamp(ns)
    msg.header.frame_id = ODOM_FRAME if frame_id is None else frame_id
    msg.pose.position.x = float(x_m)
    msg.pose.position.y = float(y_m)
    q = quaternion_from_euler(0.0, 0.0, float(yaw_rad))
    (
        msg.pose.orientation.x,
        msg.pose.orientation.y,
        msg.pose.orientation.z,
        msg.pose.orientation.w,
    ) = (float(v) for v in q)
    return msg


#: The frame of every position in the graph: setpoints, LiDAR poses, ground truth.
ODOM_FRAME = 'odom'


def setpoint_from_msg(msg: PoseStamped, odom: str = ODOM_FRAME) -> tuple[float, float, float]:
    """PoseStamped in odom -> (x_d, y_d, psi_d), all finite.

    :param odom: the odom frame id (with the vehicle's frame prefix).
    :raises MessageError: naming a frame other than odom (no transform is applied, so
        a setpoint in another frame would be obeyed as if it were in odom), or the first
        non-finite field.
    """
    if msg.header.frame_id != odom:
        raise MessageError(
            f'setpoint header.frame_id = {msg.header.frame_id!r}: must be '
            f'{odom!r} (setpoints are not transformed)'
        )
    p = msg.pose
    values = {
        'pose.position.x': p.position.x,
        'pose.position.y': p.position.y,
        'pose.orientation.x': p.orientation.x,
        'pose.orientation.y': p.orientation.y,
        'pose.orientation.z': p.orientation.z,
        'pose.orientation.w': p.orientation.w,
    }
    for label, v in values.items():
        if not math.isfinite(v):
            raise MessageError(f'setpoint {label} = {v}: not finite')
    _, _, yaw = euler_from_quaternion(
        (p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w)
    )
    return (p.position.x, p.position.y, yaw)


def planar_pose_msg(
    ns: int,
    x_m: float,
    y_m: float,
    quat_xyzw: Sequence[float],
    var_x: float,
    var_y: float,
    var_xy: float = 0.0,
) -> PoseWithCovarianceStamped:
    """The LiDAR position estimate in odom (orientation from the IMU)."""
    msg = PoseWithCovarianceStamped()
    msg.header.stamp = ns_to_stamp(ns)
    msg.header.frame_id = ODOM_FRAME
    pose = msg.pose.pose
    pose.position.x = float(x_m)
    pose.position.y = float(y_m)
    (pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w) = (
        float(v) for v in quat_xyzw
    )
    cov = [0.0] * 36
    cov[0], cov[1], cov[6], cov[7] = float(var_x), float(var_xy), float(var_xy), float(var_y)
    # z, roll, pitch, yaw are not estimated here: -1 on the diagonal would mean
    # 'unknown' only for some consumers, so a large variance says it plainly.
    cov[14] = cov[21] = cov[28] = cov[35] = UNOBSERVED_VARIANCE_M2
    msg.pose.covariance = cov
    return msg


# ------------------------------------------------------------------------------------
# The per-tick path as CDR bytes (quadfloat_ros.ros.cdr): writers built once per node, each
# ``write`` returns the bytes to publish; readers take the bytes of a raw subscription.
# ------------------------------------------------------------------------------------


def clock_writer() -> cdr.ClockWriter:
    """/clock."""
    return cdr.ClockWriter()


def imu_writer(
    frame_id: str,
    cov_orientation: Sequence[float],
    cov_omega: Sequence[float],
    cov_accel: Sequence[float],
) -> cdr.ImuWriter:
    """An Imu in ``frame_id`` with 3 diagonal variances each (as :func:`imu_msg`);
    ``write(ns, quat_xyzw, omega, accel)``."""
    return cdr.ImuWriter(frame_id, cov_orientation, cov_omega, cov_accel)


def range_writer(
    frame_id: str, field_of_view_rad: float, min_range_m: float, max_range_m: float
) -> cdr.RangeWriter:
    """A VL53L0X reading (as :func:`range_msg`); ``write(ns, distance_m)``."""
    return cdr.RangeWriter(frame_id, Range.INFRARED, field_of_view_rad, min_range_m, max_range_m)


def odometry_writer(prefix: str = '') -> cdr.OdometryWriter:
    """Ground truth, ``odom`` -> ``base_link`` (see :func:`write_odometry`)."""
    return cdr.OdometryWriter(prefix + ODOM_FRAME, prefix + 'base_link')


def write_odometry(
    writer: cdr.OdometryWriter,
    ns: int,
    state: Sequence[float],
    quat_xyzw: Sequence[float],
    omega_b: Sequence[float],
    v_body: Sequence[float],
) -> bytes:
    """Ground truth bytes: as :func:`odometry_msg` (pose in odom, twist in base_link)."""
    return writer.write(ns, (state[0], state[1], state[2]), quat_xyzw, v_body, omega_b)


def planar_pose_writer(frame_id: str = ODOM_FRAME) -> cdr.PoseWithCovarianceWriter:
    """The LiDAR position estimate (as :func:`planar_pose_msg`);
    ``write(ns, x_m, y_m, quat_xyzw, var_x, var_y, var_xy)``."""
    cov = [0.0] * 36
    cov[14] = cov[21] = cov[28] = cov[35] = UNOBSERVED_VARIANCE_M2
    return cdr.PoseWithCovarianceWriter(frame_id, cov)


def wrench_writer(frame_id: str = 'base_link') -> cdr.WrenchWriter:
    """(T_tot, tau_phi, tau_theta, tau_psi) as WrenchStamped (as :func:`wrench_msg`);
    ``write(ns, wrench)``."""
    return cdr.WrenchWriter(frame_id)


def disturbance_writer(frame_id: str) -> cdr.ForceTorqueWriter:
    """``disturbance/estimate``: the force x, y (N) and torque z (N m) on the hull in
    ``frame_id`` (odom); ``write(ns, force_x, force_y, torque_z)``."""
    return cdr.ForceTorqueWriter(frame_id)


def disturbance_from_cdr(data: bytes) -> tuple[int, float, float, float]:
    """``disturbance/estimate`` bytes -> (stamp ns, force x N, force y N, torque z N m).

    :raises MessageError: a damaged payload, or naming a non-finite field.
    """

    def from_msg(m: WrenchStamped):
        f, t = m.wrench.force, m.wrench.torque
        return stamp_to_ns(m.header.stamp), (f.x, f.y, f.z, t.x, t.y, t.z)

    ns, (fx, fy, _, _, _, tz) = _read_cdr(cdr.read_wrench, data, WrenchStamped, from_msg)
    for name, v in (('force.x', fx), ('force.y', fy), ('torque.z', tz)):
        if not math.isfinite(v):
            raise MessageError(f'disturbance {name} = {v}: not finite')
    return ns, fx, fy, tz


def thrust_cmd_writer() -> cdr.JointStateWriter:
    """``motors/thrust_cmd`` (as :func:`thrust_cmd_msg`); ``write(ns, thrusts_n)``."""
    return cdr.JointStateWriter(MOTOR_NAMES)


def _read_cdr(reader, data: bytes, msg_type, from_msg):
    """``reader(data)``; rclpy's deserialiser and ``from_msg`` for other encodings."""
    try:
        return reader(data)
    except cdr.CdrUnsupported:
        try:
            msg = deserialize_message(data, msg_type)
        except Exception as exc:
            raise MessageError(f'{msg_type.__name__}: not deserialisable ({exc})') from None
        return from_msg(msg)
    except cdr.CdrError as exc:
        raise MessageError(f'{msg_type.__name__}: {exc}') from None


def _imu_values(msg: Imu) -> tuple[int, tuple[float, ...]]:
    o, w, a = msg.orientation, msg.angular_velocity, msg.linear_acceleration
    return stamp_to_ns(msg.header.stamp), (
        (o.x, o.y, o.z, o.w)
        + tuple(msg.orientation_covariance)
        + (w.x, w.y, w.z)
        + tuple(msg.angular_velocity_covariance)
        + (a.x, a.y, a.z)
        + tuple(msg.linear_acceleration_covariance)
    )


def imu_from_cdr(data: bytes) -> tuple[int, tuple[float, ...]]:
    """Imu bytes -> (stamp ns, the 37 doubles of :func:`quadfloat_ros.ros.cdr.read_imu`).

    :raises MessageError: a damaged payload.
    """
    return _read_cdr(cdr.read_imu, data, Imu, _imu_values)


def imu_sample_from_cdr(data: bytes):
    """Imu bytes -> (stamp ns, quaternion xyzw, angular velocity, linear acceleration,
    (orientation, angular velocity, linear acceleration covariance diagonals)), all
    finite: the checks of :func:`imu_arrays`.

    :raises MessageError: a damaged payload, or naming the first non-finite field.
    """
    ns, v = imu_from_cdr(data)
    q, w, a = v[0:4], v[13:16], v[25:28]
    _check_imu(q, w, a)
    return ns, q, w, a, (v[4:13:4], v[16:25:4], v[28:37:4])


def range_from_cdr(data: bytes) -> tuple[int, float]:
    """Range bytes -> (stamp ns, range in m).

    :raises MessageError: a damaged payload.
    """
    return _read_cdr(cdr.read_range, data, Range, lambda m: (stamp_to_ns(m.header.stamp), m.range))


def wrench_from_cdr(data: bytes) -> tuple[int, tuple[float, float, float, float]]:
    """WrenchStamped bytes -> (stamp ns, (T_tot, tau_phi, tau_theta, tau_psi)), as
    :func:`wrench_from_msg`.

    :raises MessageError: a damaged payload, or force.x/y not zero.
    """

    def from_msg(m: WrenchStamped):
        f, t = m.wrench.force, m.wrench.torque
        return stamp_to_ns(m.header.stamp), (f.x, f.y, f.z, t.x, t.y, t.z)

    ns, (fx, fy, fz, tx, ty, tz) = _read_cdr(cdr.read_wrench, data, WrenchStamped, from_msg)
    if fx != 0.0 or fy != 0.0:
        raise MessageError(
            f'wrench.force.x/y = ({fx}, {fy}): the rotors give thrust along body z only; must be 0'
        )
    return ns, (fz, tx, ty, tz)


def planar_pose_from_cdr(data: bytes) -> tuple[int, float, float, float, float]:
    """PoseWithCovarianceStamped bytes -> (stamp ns, x, y, variance x, variance y).

    :raises MessageError: a damaged payload.
    """

    def from_msg(m: PoseWithCovarianceStamped):
        p = m.pose.pose
        return stamp_to_ns(m.header.stamp), (
            (
                p.position.x,
                p.position.y,
                p.position.z,
                p.orientation.x,
                p.orientation.y,
                p.orientation.z,
                p.orientation.w,
            )
            + tuple(m.pose.covariance)
        )

    ns, v = _read_cdr(cdr.read_pose_with_covariance, data, PoseWithCovarianceStamped, from_msg)
    return ns, v[0], v[1], v[7], v[14]


def thrust_cmd_from_cdr(data: bytes) -> tuple[int, list, list]:
    """JointState bytes -> (stamp ns, names, efforts), as they are (the plant's safety
    check judges them).

    :raises MessageError: a damaged payload.
    """

    def from_msg(m: JointState):
        return stamp_to_ns(m.header.stamp), list(m.name), (), (), tuple(m.effort)

    ns, names, _, _, effort = _read_cdr(cdr.read_joint_state, data, JointState, from_msg)
    return ns, names, list(effort)


def diagnostic_status_from_cdr(
    data: bytes, keys: Collection[str] | None = None
) -> tuple[int, int, str, dict[str, str]]:
    """DiagnosticArray bytes -> (stamp ns, level, message, values) of its first status
    (``mission/status``).

    :param keys: the values to return (the others are not decoded); None: all.
    :raises MessageError: a damaged payload, or an array without a status.
    """

    def from_msg(m: DiagnosticArray):
        if not m.status:
            raise MessageError('DiagnosticArray: no status')
        first = m.status[0]
        level = first.level[0] if isinstance(first.level, bytes) else int(first.level)
        values = {kv.key: kv.value for kv in first.values if keys is None or kv.key in keys}
        return stamp_to_ns(m.header.stamp), level, first.name, first.message, values

    ns, level, _, message, values = _read_cdr(
        lambda raw: cdr.read_first_diagnostic_status(raw, keys), data, DiagnosticArray, from_msg
    )
    return ns, level, message, values


def clock_from_cdr(data: bytes) -> int:
    """/clock bytes -> ns.

    :raises MessageError: a damaged payload.
    """
    return _read_cdr(cdr.read_clock, data, Clock, lambda m: stamp_to_ns(m.clock))


def stamp_from_cdr(data: bytes) -> int | None:
    """The header stamp (ns) of a message's bytes, None if it cannot be read."""
    try:
        return cdr.read_stamp(data)
    except cdr.CdrError:
        return None
