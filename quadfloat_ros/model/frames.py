# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The vehicle's coordinate frames as transforms (what ``/tf`` and ``/tf_static`` carry).

The tree ``odom -> base_link -> imu_link, lidar_front, lidar_left``, each frame id
optionally prefixed: docs/frames.md.  A transform ``parent -> child`` holds the child's
origin and orientation in the parent, as ``geometry_msgs/TransformStamped`` does.
Imports neither rclpy nor rosbags.
"""

from __future__ import annotations

from collections.abc import Sequence
import math
import re
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from quadfloat_ros.model.errors import FrameError
from quadfloat_ros.model.geometry import (
    normalized_flat,
    quaternion_from_euler_flat,
    rotation_from_quaternion_flat,
)
from quadfloat_ros.params import ImuParams, LidarParams

__all__ = [
    'FrameError',
    'Transform',
    'ODOM',
    'BASE_LINK',
    'IMU_LINK',
    'LIDAR_FRONT',
    'LIDAR_LEFT',
    'LIDAR_LEFT_YAW_RAD',
    'IMU_POSITION_M',
    'check_prefix',
    'frame_id',
    'odom_to_base',
    'odom_to_base_from_state',
    'static_transforms',
    'compose',
]

ODOM = 'odom'
BASE_LINK = 'base_link'
IMU_LINK = 'imu_link'
LIDAR_FRONT = 'lidar_front'
LIDAR_LEFT = 'lidar_left'
#: Yaw of ``lidar_left`` in ``base_link``: its +x (the Range axis) is body +y.
LIDAR_LEFT_YAW_RAD = 0.5 * math.pi
#: Origin of ``imu_link`` in ``base_link``: the IMU model has no lever arm.
IMU_POSITION_M = (0.0, 0.0, 0.0)

# A frame id is a TF name: no leading '/', letters, digits, '_' and '/' between names.
_PREFIX = re.compile(r'^([A-Za-z0-9_]+/)*$')

# |q|^2 - 1 below which a quaternion is taken as unit (rounding of a normalised one).
_UNIT_TOLERANCE = 1e-12

Vector3 = tuple[float, float, float]
Quaternion = tuple[float, float, float, float]


class Transform(NamedTuple):
    """One ``parent -> child`` transform (a TransformStamped without its stamp).

    :ivar parent: frame id of the parent (``header.frame_id``).
    :ivar child: frame id of the child (``child_frame_id``).
    :ivar translation: the child's origin in the parent, m.
    :ivar rotation: unit quaternion (x, y, z, w) of the child's orientation in the parent.
    """

    parent: str
    child: str
    translation: Vector3
    rotation: Quaternion


def check_prefix(prefix: str) -> str:
    """Return ``prefix`` if it is a valid frame prefix ('' or names each ending in '/').

    :raises FrameError: e.g. ``'qf1'`` (no trailing '/'), ``'/qf1/'`` (tf2 frame ids
        carry no leading '/'), or characters outside ``[A-Za-z0-9_/]``.
    """
    if not isinstance(prefix, str) or not _PREFIX.match(prefix):
        raise FrameError(
            f'frame prefix {prefix!r}: must be empty or names of letters, digits '
            f"and '_', each followed by '/' (e.g. 'qf1/'), without a leading '/'"
        )
    return prefix


def frame_id(name: str, prefix: str = '') -> str:
    """Return the frame id of ``name`` with ``prefix`` (``frame_id('odom', 'qf1/')``)."""
    return check_prefix(prefix) + name


def _finite(values: Sequence[float], length: int, what: str) -> tuple[float, ...]:
    out = tuple(float(v) for v in values)
    if len(out) != length or not all(math.isfinite(v) for v in out):
        raise FrameError(f'{what} = {list(values)!r}: must be {length} finite numbers')
    return out


def odom_to_base(
    position: Sequence[float], quat_xyzw: Sequence[float], prefix: str = ''
) -> Transform:
    """Return ``odom -> base_link`` of a pose (position and orientation in odom).

    :param position: (x, y, z) of ``base_link`` in odom, m.
    :param quat_xyzw: orientation of ``base_link`` in odom (normalised here unless it is
        a unit quaternion already, which is kept as given).
    :param prefix: frame prefix.
    :raises FrameError: non-finite values, a zero quaternion or a bad prefix.
    """
    x, y, z = _finite(position, 3, 'position')
    q = _finite(quat_xyzw, 4, 'quaternion')
    if not any(q):
        raise FrameError('quaternion = [0, 0, 0, 0]: not a rotation')
    # A unit quaternion is passed on as it is (a bag's /tf then equals its source).
    unit = abs(sum(v * v for v in q) - 1.0) < _UNIT_TOLERANCE
    return Transform(
        frame_id(ODOM, prefix),
        frame_id(BASE_LINK, prefix),
        (x, y, z),
        (q[0], q[1], q[2], q[3]) if unit else normalized_flat(*q),
    )


def odom_to_base_from_state(state: ArrayLike, prefix: str = '') -> Transform:
    """Return ``odom -> base_link`` of a plant state (x, y, z, phi, theta, psi first).

    :param state: the plant state (at least its six pose entries).
    :param prefix: frame prefix.
    :raises FrameError: fewer than six entries, non-finite values or a bad prefix.
    """
    try:
        values = np.asarray(state, dtype=float).ravel()[:6].tolist()
    except (TypeError, ValueError):
        raise FrameError(f'state = {state!r}: must be numbers') from None
    x, y, z, phi, theta, psi = _finite(values, 6, 'state[:6]')
    return odom_to_base((x, y, z), quaternion_from_euler_flat(phi, theta, psi), prefix)


def static_transforms(imu: ImuParams, lidar: LidarParams, prefix: str = '') -> list[Transform]:
    """Return the sensor mounts: ``base_link`` to ``imu.frame_id``, lidar_front, lidar_left.

    :param imu: the ``imu`` section (``mounting_rpy_rad``, ``frame_id``).
    :param lidar: the ``lidar`` section (``front_offset_m``, ``left_offset_m``).
    :param prefix: frame prefix (applied to every frame id).
    """
    base = frame_id(BASE_LINK, prefix)
    rpy = _finite(imu.mounting_rpy_rad, 3, 'imu.mounting_rpy_rad')
    front = _finite(lidar.front_offset_m, 3, 'lidar.front_offset_m')
    left = _finite(lidar.left_offset_m, 3, 'lidar.left_offset_m')
    half = 0.5 * LIDAR_LEFT_YAW_RAD
    return [
        Transform(
            base, frame_id(imu.frame_id, prefix), IMU_POSITION_M, quaternion_from_euler_flat(*rpy)
        ),
        Transform(
            base,
            frame_id(LIDAR_FRONT, prefix),
            (front[0], front[1], front[2]),
            (0.0, 0.0, 0.0, 1.0),
        ),
        Transform(
            base,
            frame_id(LIDAR_LEFT, prefix),
            (left[0], left[1], left[2]),
            (0.0, 0.0, math.sin(half), math.cos(half)),
        ),
    ]


def _quat_multiply(a: Quaternion, b: Quaternion) -> Quaternion:
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    )


def compose(first: Transform, second: Transform) -> Transform:
    """Chain ``a -> b`` and ``b -> c`` into ``a -> c`` (what a TF lookup does).

    :raises FrameError: ``second.parent`` is not ``first.child``.
    """
    if second.parent != first.child:
        raise FrameError(
            f'cannot chain {first.parent} -> {first.child} with {second.parent} -> {second.child}'
        )
    r = rotation_from_quaternion_flat(*first.rotation)
    sx, sy, sz = second.translation
    tx, ty, tz = first.translation
    translation = (
        tx + r[0] * sx + r[1] * sy + r[2] * sz,
        ty + r[3] * sx + r[4] * sy + r[5] * sz,
        tz + r[6] * sx + r[7] * sy + r[8] * sz,
    )
    return Transform(
        first.parent,
        second.child,
        translation,
        normalized_flat(*_quat_multiply(first.rotation, second.rotation)),
    )
