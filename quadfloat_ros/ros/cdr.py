# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The graph's per-tick messages as CDR bytes, written and read without rclpy.

``*Writer`` fills a message built once, ``read_*`` reads any publisher's bytes: what
rclpy sends, the standard types unchanged (docs/lockstep.md, Per-tick messages as CDR
bytes).  :class:`CdrUnsupported` means fall back to rclpy, :class:`CdrError` a malformed
payload.  Ours; ``test/test_cdr.py`` checks each against rclpy's serialiser.
"""

from __future__ import annotations

from collections.abc import Collection, Sequence
import struct

from quadfloat_ros.ros.errors import CdrError
from quadfloat_ros.sim.schedule import NS_PER_S

__all__ = [
    'CdrError',
    'CdrUnsupported',
    'NS_PER_S',
    'ClockWriter',
    'ImuWriter',
    'RangeWriter',
    'OdometryWriter',
    'PoseWithCovarianceWriter',
    'WrenchWriter',
    'ForceTorqueWriter',
    'JointStateWriter',
    'read_stamp',
    'read_clock',
    'read_imu',
    'read_range',
    'read_wrench',
    'read_pose_with_covariance',
    'read_joint_state',
    'read_first_diagnostic_status',
]

_ENCAPSULATION_LE = b'\x00\x01\x00\x00'
_HEADER = 4  # encapsulation bytes; alignment counts from here
_STAMP = struct.Struct('<iI')


class CdrUnsupported(CdrError):
    """The bytes use an encapsulation these readers do not read (e.g. XCDR2)."""


# ------------------------------------------------------------------------------ writing
class _Builder:
    """Little-endian XCDR1 serialisation of a message's fields, in order."""

    def __init__(self) -> None:
        self.buf = bytearray(_ENCAPSULATION_LE)

    def align(self, size: int) -> None:
        self.buf += bytes((-(len(self.buf) - _HEADER)) % size)

    def put(self, fmt: str, *values: float) -> int:
        """Append primitives of one struct code (``'d'``, ``'f'``, ``'I'``...); return
        the offset of the first."""
        size = struct.calcsize('<' + fmt[-1])
        self.align(min(size, 8))
        offset = len(self.buf)
        self.buf += struct.pack('<' + fmt, *values)
        return offset

    def string(self, text: str) -> None:
        data = text.encode() + b'\x00'
        self.put('I', len(data))
        self.buf += data

    def header(self, frame_id: str) -> None:
        """std_msgs/Header: the stamp (at offset 4, written by ``_Writer._stamp``)."""
        self.put('iI', 0, 0)
        self.string(frame_id)


class _Writer:
    """One message's bytes, built once; ``write`` updates and returns them."""

    def __init__(self, builder: _Builder) -> None:
        self._buf = builder.buf

    def _stamp(self, ns: int) -> None:
        sec, nanosec = divmod(ns, NS_PER_S)
        _STAMP.pack_into(self._buf, _HEADER, sec, nanosec)

    @property
    def data(self) -> bytes:
        """The message as it stands (a copy)."""
        return bytes(self._buf)


class ClockWriter(_Writer):
    """rosgraph_msgs/Clock."""

    def __init__(self) -> None:
        b = _Builder()
        b.put('iI', 0, 0)
        super().__init__(b)

    def write(self, ns: int) -> bytes:
        self._stamp(ns)
        return bytes(self._buf)


_D3 = struct.Struct('<3d')
_D4 = struct.Struct('<4d')
_D2 = struct.Struct('<2d')
_D1 = struct.Struct('<d')
_F1 = struct.Struct('<f')


def _diag(variances: Sequence[float]) -> list[float]:
    out = [0.0] * 9
    out[0], out[4], out[8] = (float(v) for v in variances)
    return out


class ImuWriter(_Writer):
    """sensor_msgs/Imu with a fixed frame and diagonal covariances."""

    def __init__(
        self,
        frame_id: str,
        cov_orientation: Sequence[float],
        cov_angular_velocity: Sequence[float],
        cov_linear_acceleration: Sequence[float],
    ) -> None:
        b = _Builder()
        b.header(frame_id)
        self._q = b.put('4d', 0.0, 0.0, 0.0, 1.0)
        b.put('9d', *_diag(cov_orientation))
        self._w = b.put('3d', 0.0, 0.0, 0.0)
        b.put('9d', *_diag(cov_angular_velocity))
        self._a = b.put('3d', 0.0, 0.0, 0.0)
        b.put('9d', *_diag(cov_linear_acceleration))
        super().__init__(b)

    def write(
        self, ns: int, quat_xyzw: Sequence[float], omega: Sequence[float], accel: Sequence[float]
    ) -> bytes:
        """Stamp, orientation (x, y, z, w), angular velocity, linear acceleration."""
        buf = self._buf
        self._stamp(ns)
        _D4.pack_into(buf, self._q, *quat_xyzw)
        _D3.pack_into(buf, self._w, *omega)
        _D3.pack_into(buf, self._a, *accel)
        return bytes(buf)


class RangeWriter(_Writer):
    """sensor_msgs/Range with a fixed frame, radiation type, cone and limits."""

    def __init__(
        self,
        frame_id: str,
        radiation_type: int,
        field_of_view_rad: float,
        min_range_m: float,
        max_range_m: float,
        variance_m2: float = 0.0,
    ) -> None:
        b = _Builder()
        b.header(frame_id)
        b.put('B', radiation_type)
        b.put('3f', field_of_view_rad, min_range_m, max_range_m)
        self._range = b.put('f', 0.0)
        b.put('f', variance_m2)
        super().__init__(b)

    def write(self, ns: int, range_m: float) -> bytes:
        self._stamp(ns)
        _F1.pack_into(self._buf, self._range, range_m)
        return bytes(self._buf)


class OdometryWriter(_Writer):
    """nav_msgs/Odometry with fixed frames and zero covariances."""

    def __init__(self, frame_id: str = 'odom', child_frame_id: str = 'base_link') -> None:
        b = _Builder()
        b.header(frame_id)
        b.string(child_frame_id)
        self._position = b.put('3d', 0.0, 0.0, 0.0)
        self._orientation = b.put('4d', 0.0, 0.0, 0.0, 1.0)
        b.put('36d', *([0.0] * 36))
        self._linear = b.put('3d', 0.0, 0.0, 0.0)
        self._angular = b.put('3d', 0.0, 0.0, 0.0)
        b.put('36d', *([0.0] * 36))
        super().__init__(b)

    def write(
        self,
        ns: int,
        position: Sequence[float],
        quat_xyzw: Sequence[float],
        linear: Sequence[float],
        angular: Sequence[float],
    ) -> bytes:
        """Stamp, pose (position, orientation x y z w), twist (linear, angular)."""
        buf = self._buf
        self._stamp(ns)
        _D3.pack_into(buf, self._position, *position)
        _D4.pack_into(buf, self._orientation, *quat_xyzw)
        _D3.pack_into(buf, self._linear, *linear)
        _D3.pack_into(buf, self._angular, *angular)
        return bytes(buf)


class PoseWithCovarianceWriter(_Writer):
    """geometry_msgs/PoseWithCovarianceStamped of a planar position (z = 0).

    :param fixed_covariance: the 36 entries (row-major) as written when nothing else
        is given; ``write`` replaces the x/y block (entries 0, 1, 6, 7) only.
    """

    def __init__(self, frame_id: str, fixed_covariance: Sequence[float]) -> None:
        if len(fixed_covariance) != 36:
            raise ValueError(f'covariance: {len(fixed_covariance)} entries, not 36')
        b = _Builder()
        b.header(frame_id)
        self._position = b.put('3d', 0.0, 0.0, 0.0)
        self._orientation = b.put('4d', 0.0, 0.0, 0.0, 1.0)
        self._cov = b.put('36d', *fixed_covariance)
        super().__init__(b)

    def write(
        self,
        ns: int,
        x_m: float,
        y_m: float,
        quat_xyzw: Sequence[float],
        var_x: float,
        var_y: float,
        var_xy: float,
    ) -> bytes:
        buf = self._buf
        self._stamp(ns)
        _D2.pack_into(buf, self._position, x_m, y_m)
        _D4.pack_into(buf, self._orientation, *quat_xyzw)
        _D2.pack_into(buf, self._cov, var_x, var_xy)  # [0], [1]
        _D2.pack_into(buf, self._cov + 48, var_xy, var_y)  # [6], [7]
        return bytes(buf)


class WrenchWriter(_Writer):
    """geometry_msgs/WrenchStamped of a thrust along body z and three torques."""

    def __init__(self, frame_id: str = 'base_link') -> None:
        b = _Builder()
        b.header(frame_id)
        force = b.put('3d', 0.0, 0.0, 0.0)
        self._force_z = force + 16
        self._torque = b.put('3d', 0.0, 0.0, 0.0)
        super().__init__(b)

    def write(self, ns: int, wrench: Sequence[float]) -> bytes:
        """(T_tot, tau_phi, tau_theta, tau_psi) -> force.z, torque.x, .y, .z."""
        buf = self._buf
        self._stamp(ns)
        _D4.pack_into(buf, self._force_z, *wrench)  # force.z and torque are contiguous
        return bytes(buf)


class ForceTorqueWriter(_Writer):
    """geometry_msgs/WrenchStamped of a planar force (x, y) and a torque about z."""

    def __init__(self, frame_id: str) -> None:
        b = _Builder()
        b.header(frame_id)
        self._force = b.put('3d', 0.0, 0.0, 0.0)
        self._torque_z = b.put('3d', 0.0, 0.0, 0.0) + 16
        super().__init__(b)

    def write(self, ns: int, force_x: float, force_y: float, torque_z: float) -> bytes:
        """-> force.x, force.y, torque.z (the rest zero)."""
        buf = self._buf
        self._stamp(ns)
        _D2.pack_into(buf, self._force, force_x, force_y)
        _D1.pack_into(buf, self._torque_z, torque_z)
        return bytes(buf)


class JointStateWriter(_Writer):
    """sensor_msgs/JointState with fixed names, no position or velocity, one effort
    per name."""

    def __init__(self, names: Sequence[str], frame_id: str = '') -> None:
        b = _Builder()
        b.header(frame_id)
        b.put('I', len(names))
        for name in names:
            b.string(name)
        b.put('I', 0)  # position
        b.put('I', 0)  # velocity
        b.put('I', len(names))
        self._effort = b.put(f'{len(names)}d', *([0.0] * len(names)))
        self._fmt = struct.Struct(f'<{len(names)}d')
        super().__init__(b)

    def write(self, ns: int, effort: Sequence[float]) -> bytes:
        self._stamp(ns)
        self._fmt.pack_into(self._buf, self._effort, *effort)
        return bytes(self._buf)


# ------------------------------------------------------------------------------ reading
_FORMATS: dict[str, struct.Struct] = {}


def _struct(order: str, fmt: str) -> struct.Struct:
    key = order + fmt
    s = _FORMATS.get(key)
    if s is None:
        s = _FORMATS[key] = struct.Struct(key)
    return s


def _order(data: bytes) -> str:
    if len(data) < 4 or data[0] != 0 or data[1] > 1:
        raise CdrUnsupported(
            f'encapsulation {bytes(data[:2]).hex() or "(none)"}: not '
            f'XCDR1 plain CDR (00 00 / 00 01)'
        )
    return '<' if data[1] == 1 else '>'


def _aligned(pos: int, size: int) -> int:
    return pos + (-(pos - _HEADER)) % size


def _after_header(data: bytes, order: str) -> tuple[int, int]:
    """Stamp in ns and the offset after the frame string."""
    sec, nanosec, length = _struct(order, 'iII').unpack_from(data, _HEADER)
    end = 16 + length
    if length == 0 or end > len(data):
        raise CdrError(f'frame_id length {length} does not fit {len(data)} bytes')
    return sec * NS_PER_S + nanosec, end


def _read(what: str, data: bytes, fmt: str) -> tuple[int, tuple[float, ...]]:
    """Stamp and the doubles ``fmt`` that follow a std_msgs/Header."""
    order = _order(data)
    try:
        ns, pos = _after_header(data, order)
        return ns, _struct(order, fmt).unpack_from(data, _aligned(pos, 8))
    except struct.error as exc:
        raise CdrError(f'{what}: {exc} ({len(data)} bytes)') from None


def read_stamp(data: bytes) -> int:
    """The header stamp (ns) of any message that starts with a std_msgs/Header."""
    order = _order(data)
    try:
        sec, nanosec = _struct(order, 'iI').unpack_from(data, _HEADER)
    except struct.error as exc:
        raise CdrError(f'stamp: {exc} ({len(data)} bytes)') from None
    return sec * NS_PER_S + nanosec


def read_clock(data: bytes) -> int:
    """rosgraph_msgs/Clock -> ns."""
    return read_stamp(data)


def read_imu(data: bytes) -> tuple[int, tuple[float, ...]]:
    """sensor_msgs/Imu -> (stamp ns, 37 doubles): orientation x y z w, its 9
    covariances, angular velocity x y z, 9 covariances, linear acceleration x y z, 9
    covariances."""
    return _read('Imu', data, '37d')


def read_range(data: bytes) -> tuple[int, float]:
    """sensor_msgs/Range -> (stamp ns, range in m)."""
    order = _order(data)
    try:
        ns, pos = _after_header(data, order)
        # radiation_type (uint8), then field_of_view, min, max, range, variance (float32)
        values = _struct(order, '5f').unpack_from(data, _aligned(pos + 1, 4))
    except struct.error as exc:
        raise CdrError(f'Range: {exc} ({len(data)} bytes)') from None
    return ns, values[3]


def read_wrench(data: bytes) -> tuple[int, tuple[float, ...]]:
    """geometry_msgs/WrenchStamped -> (stamp ns, force x y z, torque x y z)."""
    return _read('WrenchStamped', data, '6d')


def read_pose_with_covariance(data: bytes) -> tuple[int, tuple[float, ...]]:
    """geometry_msgs/PoseWithCovarianceStamped -> (stamp ns, 43 doubles): position x y
    z, orientation x y z w, the 36 covariances (row-major)."""
    return _read('PoseWithCovarianceStamped', data, '43d')


def read_joint_state(
    data: bytes,
) -> tuple[int, list[str], tuple[float, ...], tuple[float, ...], tuple[float, ...]]:
    """sensor_msgs/JointState -> (stamp ns, names, positions, velocities, efforts).

    :raises CdrError: malformed, or a name that is not UTF-8.
    """
    order = _order(data)
    u32 = _struct(order, 'I')
    try:
        ns, pos = _after_header(data, order)
        pos = _aligned(pos, 4)
        (count,) = u32.unpack_from(data, pos)
        pos += 4
        if count > len(data):
            raise CdrError(f'JointState: {count} names in {len(data)} bytes')
        names = []
        for _ in range(count):
            name, pos = _string('JointState: name', data, u32, pos)
            names.append(name)
        arrays = []
        for _ in range(3):
            pos = _aligned(pos, 4)
            (count,) = u32.unpack_from(data, pos)
            pos += 4
            if count:
                pos = _aligned(pos, 8)
                if pos + 8 * count > len(data):
                    raise CdrError(f'JointState: {count} values in {len(data)} bytes')
                arrays.append(_struct(order, f'{count}d').unpack_from(data, pos))
                pos += 8 * count
            else:
                arrays.append(())
    except struct.error as exc:
        raise CdrError(f'JointState: {exc} ({len(data)} bytes)') from None
    except UnicodeDecodeError as exc:
        raise CdrError(f'JointState: a name is not UTF-8 ({exc})') from None
    return ns, names, arrays[0], arrays[1], arrays[2]


def _skip_string(what: str, data: bytes, u32: struct.Struct, pos: int) -> int:
    """The offset after the CDR string at ``pos`` (aligned to 4 first), undecoded.

    :raises CdrError: a length that does not fit (every string carries its NUL).
    """
    pos = _aligned(pos, 4)
    (length,) = u32.unpack_from(data, pos)
    end = pos + 4 + length
    if length == 0 or end > len(data):
        raise CdrError(f'{what} length {length} in {len(data)} bytes')
    return end


def _string(what: str, data: bytes, u32: struct.Struct, pos: int) -> tuple[str, int]:
    """The CDR string at ``pos`` (aligned to 4 first) and the offset after it.

    :raises CdrError: a length that does not fit (every string carries its NUL).
    :raises UnicodeDecodeError: bytes that are not UTF-8.
    """
    end = _skip_string(what, data, u32, pos)
    return bytes(data[_aligned(pos, 4) + 4 : end - 1]).decode(), end


def read_first_diagnostic_status(
    data: bytes, keys: Collection[str] | None = None
) -> tuple[int, int, str, str, dict[str, str]]:
    """diagnostic_msgs/DiagnosticArray -> (stamp ns, level, name, message, values) of its
    first status (``mission/status`` carries one); the hardware id is skipped.

    :param keys: the values to return (the others are skipped undecoded); None: all.
    :raises CdrError: malformed, a text that is not UTF-8, or no status at all.
    """
    order = _order(data)
    u32 = _struct(order, 'I')
    wanted = None if keys is None else {k.encode() for k in keys}
    try:
        ns, pos = _after_header(data, order)
        pos = _aligned(pos, 4)
        (count,) = u32.unpack_from(data, pos)
        if count == 0:
            raise CdrError('DiagnosticArray: no status')
        level = data[pos + 4]
        name, pos = _string('DiagnosticArray: name', data, u32, pos + 5)
        message, pos = _string('DiagnosticArray: message', data, u32, pos)
        pos = _skip_string('DiagnosticArray: hardware_id', data, u32, pos)
        pos = _aligned(pos, 4)
        (count,) = u32.unpack_from(data, pos)
        pos += 4
        if count > len(data):
            raise CdrError(f'DiagnosticArray: {count} values in {len(data)} bytes')
        values = {}
        size, unpack = len(data), u32.unpack_from
        for _ in range(count):  # inline: a status a tick, ~20 strings (~4x the calls' time)
            pos += -(pos - _HEADER) % 4
            (length,) = unpack(data, pos)
            key_at, pos = pos + 4, pos + 4 + length
            pos += -(pos - _HEADER) % 4
            (value_length,) = unpack(data, pos)
            value_at, pos = pos + 4, pos + 4 + value_length
            if length == 0 or value_length == 0 or pos > size:
                raise CdrError(f'DiagnosticArray: a key or value does not fit {size} bytes')
            key = data[key_at : key_at + length - 1]
            if wanted is None or key in wanted:
                values[key.decode()] = data[value_at : pos - 1].decode()
    except (struct.error, IndexError) as exc:
        raise CdrError(f'DiagnosticArray: {exc} ({len(data)} bytes)') from None
    except UnicodeDecodeError as exc:
        raise CdrError(f'DiagnosticArray: a text is not UTF-8 ({exc})') from None
    return ns, level, name, message, values
