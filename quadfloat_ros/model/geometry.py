# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Rotation helpers shared by the whole stack: zyx Euler angles, matrices, quaternions.

Conventions (the paper's and REP 103): ``R(phi, theta, psi) = Rz(psi) Ry(theta) Rx(phi)``
maps ``base_link`` to ``odom``; quaternions are ``(x, y, z, w)`` with ``w >= 0``.  Pure
functions, scalar :mod:`math` on floats for the per-tick callers (docs/model.md, Code
and speed); Euler-angle rates are in :mod:`~quadfloat_ros.model.euler_rates`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from quadfloat_ros.model.errors import GeometryError

__all__ = [
    'GeometryError',
    'rot_x',
    'rot_y',
    'rot_z',
    'rotation_matrix',
    'rotation_entries',
    'euler_from_rotation_matrix',
    'quaternion_from_euler',
    'euler_from_quaternion',
    'rotation_matrix_from_quaternion',
    'quaternion_from_rotation_matrix',
    'quaternion_multiply',
    'quaternion_conjugate',
    'normalize_quaternion',
    'wrap_angle',
]

FloatArray = NDArray[np.float64]

# A quaternion whose norm is below this cannot be normalised meaningfully.
_QUAT_NORM_EPS = 1e-12


_F64 = np.dtype(np.float64)
# Element types taken as they are on the fast path of :func:`finite_components`; anything else
# (bool, strings, numpy integers, nested sequences) goes through numpy, as it always did.
_PLAIN_NUMBERS = (float, int, np.float64)


def checked_vector(
    value: ArrayLike, length: int, name: str, error: type[Exception] = GeometryError
) -> FloatArray:
    """Return ``value`` as a new finite float array of shape ``(length,)``.

    :raises error: a wrong shape or a non-finite element, naming ``name``.
    """
    arr = np.array(value, dtype=float)
    if arr.shape != (length,):
        raise error(f'{name} must have shape ({length},), got {arr.shape}')
    if not np.all(np.isfinite(arr)):
        raise error(f'{name} must be finite, got {arr.tolist()}')
    return arr


def finite_components(
    value: ArrayLike,
    length: int,
    name: str,
    vector: Callable[[ArrayLike, int, str], FloatArray] = checked_vector,
) -> Sequence[float]:
    """Return ``value`` as ``length`` finite Python floats, or raise as ``vector`` does.

    Fast path for what the hot loops pass (a float64 array of the right shape, or a
    tuple/list of Python floats): no array is built.  Everything else, and every error,
    goes through ``vector`` (default :func:`checked_vector`; other modules pass their own, with
    their exception type) so messages and conversions stay the same.
    """
    kind = type(value)
    if kind is np.ndarray:
        if value.dtype is not _F64 or value.shape != (length,):  # type: ignore[union-attr]
            return vector(value, length, name).tolist()
        vals: Sequence[float] = value.tolist()  # type: ignore[union-attr]
    elif (kind is tuple or kind is list) and len(value) == length:  # type: ignore[arg-type]
        vals = value  # type: ignore[assignment]
        for v in vals:
            if type(v) is not float:
                if type(v) not in _PLAIN_NUMBERS:
                    return vector(value, length, name).tolist()
                vals = [float(u) for u in vals]
                break
    else:
        return vector(value, length, name).tolist()
    # One sum is non-finite if any element is (it may also overflow: then check each).
    if not math.isfinite(sum(vals)):
        return vector(value, length, name).tolist()
    return vals


def rot_x(angle_rad: float) -> FloatArray:
    """Elementary rotation about x (roll).

    :param angle_rad: rotation angle in rad, right-handed.
    :return: 3x3 rotation matrix.
    """
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(angle_rad: float) -> FloatArray:
    """Elementary rotation about y (pitch).

    :param angle_rad: rotation angle in rad, right-handed.
    :return: 3x3 rotation matrix.
    """
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(angle_rad: float) -> FloatArray:
    """Elementary rotation about z (yaw).

    :param angle_rad: rotation angle in rad, right-handed.
    :return: 3x3 rotation matrix.
    """
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rotation_matrix(phi: float, theta: float, psi: float) -> FloatArray:
    """Body-to-world rotation ``R = Rz(psi) Ry(theta) Rx(phi)`` (eq. rotation_matrix).

    Written out entry by entry (not as a product) so it is the paper's matrix verbatim.

    :param phi: roll in rad.
    :param theta: pitch in rad.
    :param psi: yaw in rad.
    :return: 3x3 rotation matrix; ``v_world = R @ v_body``.
    """
    r = rotation_flat(phi, theta, psi)
    return np.array([r[0:3], r[3:6], r[6:9]])


def rotation_flat(phi: float, theta: float, psi: float) -> tuple[float, ...]:
    """Entries of :func:`rotation_matrix`, row-major, as 9 Python floats."""
    cf, sf, ct, st = math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta)
    return rotation_entries(cf, sf, ct, st, math.cos(psi), math.sin(psi))


def rotation_entries(cf: Any, sf: Any, ct: Any, st: Any, cp: Any, sp: Any) -> tuple[Any, ...]:
    """The 9 entries of ``Rz(psi) Ry(theta) Rx(phi)``, row-major, from the angles' cosines
    and sines: floats for one vehicle, or arrays (one element a vehicle) for a batch, the
    same products in the same order either way."""
    return (
        cp * ct,
        cp * sf * st - cf * sp,
        sf * sp + cf * cp * st,
        ct * sp,
        cf * cp + sf * sp * st,
        cf * sp * st - cp * sf,
        -st,
        ct * sf,
        cf * ct,
    )


def matmul_flat(a: Sequence[float], b: Sequence[float]) -> tuple[float, ...]:
    """Product of two row-major 3x3 matrices given as 9-sequences."""
    a00, a01, a02, a10, a11, a12, a20, a21, a22 = a
    b00, b01, b02, b10, b11, b12, b20, b21, b22 = b
    return (
        a00 * b00 + a01 * b10 + a02 * b20,
        a00 * b01 + a01 * b11 + a02 * b21,
        a00 * b02 + a01 * b12 + a02 * b22,
        a10 * b00 + a11 * b10 + a12 * b20,
        a10 * b01 + a11 * b11 + a12 * b21,
        a10 * b02 + a11 * b12 + a12 * b22,
        a20 * b00 + a21 * b10 + a22 * b20,
        a20 * b01 + a21 * b11 + a22 * b21,
        a20 * b02 + a21 * b12 + a22 * b22,
    )


def transpose_flat(a: Sequence[float]) -> tuple[float, ...]:
    """Transpose of a row-major 3x3 matrix given as a 9-sequence."""
    return (a[0], a[3], a[6], a[1], a[4], a[7], a[2], a[5], a[8])


def _rotation_flat_checked(matrix: ArrayLike, name: str) -> tuple[float, ...]:
    """Return ``matrix`` row-major as 9 floats after checking it is a rotation."""
    if type(matrix) is np.ndarray and matrix.dtype is _F64 and matrix.shape == (3, 3):
        rows = matrix.tolist()
    else:
        m = np.array(matrix, dtype=float)
        if m.shape != (3, 3):
            raise GeometryError(f'{name} must have shape (3, 3), got {m.shape}')
        rows = m.tolist()
    flat = (*rows[0], *rows[1], *rows[2])
    if not math.isfinite(sum(flat)) and not all(math.isfinite(v) for v in flat):
        raise GeometryError(f'{name} must be finite')
    a00, a01, a02, a10, a11, a12, a20, a21, a22 = flat
    # R R^T = I to numpy.allclose(atol=1e-6, rtol=1e-5): loose enough for matrices
    # built from float32 messages.
    gram = (
        (a00 * a00 + a01 * a01 + a02 * a02, 1.0),
        (a10 * a10 + a11 * a11 + a12 * a12, 1.0),
        (a20 * a20 + a21 * a21 + a22 * a22, 1.0),
        (a00 * a10 + a01 * a11 + a02 * a12, 0.0),
        (a00 * a20 + a01 * a21 + a02 * a22, 0.0),
        (a10 * a20 + a11 * a21 + a12 * a22, 0.0),
    )
    det = (
        a00 * (a11 * a22 - a12 * a21)
        - a01 * (a10 * a22 - a12 * a20)
        + a02 * (a10 * a21 - a11 * a20)
    )
    if any(abs(g - e) > 1e-6 + 1e-5 * e for g, e in gram) or det < 0.0:
        raise GeometryError(f'{name} is not a proper rotation (R R^T != I or det < 0)')
    return flat


def euler_from_rotation_matrix(
    matrix: ArrayLike, *, check: bool = True
) -> tuple[float, float, float]:
    """Recover zyx Euler angles from a rotation matrix.

    :param matrix: 3x3 body-to-world rotation.
    :param check: verify that ``matrix`` is a rotation (False: the caller built it from
        rotations, e.g. in a per-sample loop, and the check would dominate the cost).
    :return: ``(phi, theta, psi)`` with phi, psi in (-pi, pi] and theta in [-pi/2, pi/2].
        At gimbal lock (|theta| = pi/2) only phi -/+ psi is defined; phi is set to 0.
    :raises GeometryError: if ``matrix`` is not a 3x3 rotation.
    """
    if check:
        return euler_from_flat(_rotation_flat_checked(matrix, 'rotation matrix'))
    rows = np.asarray(matrix, dtype=float).tolist()
    return euler_from_flat((*rows[0], *rows[1], *rows[2]))


def euler_from_flat(r: Sequence[float]) -> tuple[float, float, float]:
    """:func:`euler_from_rotation_matrix` of a row-major 9-sequence (no check)."""
    # R[2,0] = -sin(theta); clip guards against |.| slightly above 1 from rounding
    # (written as comparisons so that NaN passes through, as numpy.clip lets it).
    sin_theta = -r[6]
    if sin_theta > 1.0:
        sin_theta = 1.0
    elif sin_theta < -1.0:
        sin_theta = -1.0
    theta = math.asin(sin_theta)
    if math.hypot(r[0], r[3]) > 1e-9:
        phi = math.atan2(r[7], r[8])
        psi = math.atan2(r[3], r[0])
    else:
        # cos(theta) = 0: R[0,1], R[1,1] then carry psi - phi (theta = +pi/2) or
        # psi + phi (theta = -pi/2); choose phi = 0.
        phi = 0.0
        psi = math.atan2(-r[1], r[4])
    return wrap_angle(phi), theta, wrap_angle(psi)


def normalize_quaternion(q: ArrayLike) -> FloatArray:
    """Return the unit quaternion of ``q`` (x, y, z, w) with ``w >= 0``.

    :param q: quaternion (x, y, z, w), any non-zero norm.
    :return: new unit quaternion with a non-negative scalar part.
    :raises GeometryError: on a wrong shape, non-finite values or zero norm.
    """
    x, y, z, w = finite_components(q, 4, 'quaternion (x, y, z, w)')
    return np.array(normalized_flat(x, y, z, w))


def normalized_flat(x: float, y: float, z: float, w: float) -> tuple[float, float, float, float]:
    """:func:`normalize_quaternion` of four finite floats."""
    norm = math.sqrt(x * x + y * y + z * z + w * w)
    if norm < _QUAT_NORM_EPS:
        raise GeometryError(f'quaternion {[x, y, z, w]} has zero norm')
    # q and -q are the same rotation; a canonical sign makes outputs comparable.
    if w / norm < 0.0:
        return -(x / norm), -(y / norm), -(z / norm), -(w / norm)
    return x / norm, y / norm, z / norm, w / norm


def quaternion_multiply(a: ArrayLike, b: ArrayLike) -> FloatArray:
    """Hamilton product ``a * b`` (apply ``b`` first, then ``a``), both (x, y, z, w).

    :param a: left quaternion (x, y, z, w).
    :param b: right quaternion (x, y, z, w).
    :return: product quaternion (x, y, z, w), not re-normalised.
    """
    ax, ay, az, aw = finite_components(a, 4, 'quaternion a')
    bx, by, bz, bw = finite_components(b, 4, 'quaternion b')
    return np.array(
        [
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz,
        ]
    )


def quaternion_conjugate(q: ArrayLike) -> FloatArray:
    """Conjugate (the inverse for a unit quaternion) of ``q`` (x, y, z, w).

    :param q: quaternion (x, y, z, w).
    :return: ``(-x, -y, -z, w)``.
    """
    x, y, z, w = finite_components(q, 4, 'quaternion (x, y, z, w)')
    return np.array([-x, -y, -z, w])


def quaternion_from_euler(phi: float, theta: float, psi: float) -> FloatArray:
    """Quaternion (x, y, z, w) of ``R(phi, theta, psi) = Rz Ry Rx``.

    :param phi: roll in rad.
    :param theta: pitch in rad.
    :param psi: yaw in rad.
    :return: unit quaternion (x, y, z, w) with ``w >= 0``.
    """
    return np.array(quaternion_from_euler_flat(phi, theta, psi))


def quaternion_from_euler_flat(
    phi: float, theta: float, psi: float
) -> tuple[float, float, float, float]:
    """:func:`quaternion_from_euler` as four floats."""
    cr, sr = math.cos(0.5 * phi), math.sin(0.5 * phi)
    cp, sp = math.cos(0.5 * theta), math.sin(0.5 * theta)
    cy, sy = math.cos(0.5 * psi), math.sin(0.5 * psi)
    # Expanded product q_z(psi) * q_y(theta) * q_x(phi).
    x = sr * cp * cy - cr * sp * sy
    y = cr * sp * cy + sr * cp * sy
    z = cr * cp * sy - sr * sp * cy
    w = cr * cp * cy + sr * sp * sy
    if not math.isfinite(x + y + z + w):
        checked_vector((x, y, z, w), 4, 'quaternion (x, y, z, w)')  # raises, naming the values
    return normalized_flat(x, y, z, w)


def rotation_matrix_from_quaternion(q: ArrayLike) -> FloatArray:
    """Rotation matrix of a quaternion (x, y, z, w) (normalised first).

    :param q: quaternion (x, y, z, w), non-zero.
    :return: 3x3 rotation matrix (body-to-world if ``q`` is the body orientation).
    :raises GeometryError: on a wrong shape or zero norm.
    """
    r = rotation_from_quaternion_flat(*finite_components(q, 4, 'quaternion (x, y, z, w)'))
    return np.array([r[0:3], r[3:6], r[6:9]])


def rotation_from_quaternion_flat(x: float, y: float, z: float, w: float) -> tuple[float, ...]:
    """:func:`rotation_matrix_from_quaternion` of four finite floats, row-major."""
    x, y, z, w = normalized_flat(x, y, z, w)
    return (
        1.0 - 2.0 * (y * y + z * z),
        2.0 * (x * y - z * w),
        2.0 * (x * z + y * w),
        2.0 * (x * y + z * w),
        1.0 - 2.0 * (x * x + z * z),
        2.0 * (y * z - x * w),
        2.0 * (x * z - y * w),
        2.0 * (y * z + x * w),
        1.0 - 2.0 * (x * x + y * y),
    )


def quaternion_from_rotation_matrix(matrix: ArrayLike) -> FloatArray:
    """Quaternion (x, y, z, w) of a rotation matrix (Shepperd's method).

    :param matrix: 3x3 rotation.
    :return: unit quaternion with ``w >= 0``.
    :raises GeometryError: if ``matrix`` is not a 3x3 rotation.
    """
    return np.array(
        quaternion_from_rotation_flat(_rotation_flat_checked(matrix, 'rotation matrix'))
    )


def quaternion_from_rotation_flat(m: Sequence[float]) -> tuple[float, float, float, float]:
    """:func:`quaternion_from_rotation_matrix` of a row-major 9-sequence (no check)."""
    m00, m01, m02, m10, m11, m12, m20, m21, m22 = m
    trace = m00 + m11 + m22
    # Pick the largest of 4w^2, 4x^2, 4y^2, 4z^2 to divide by: avoids cancellation.
    # Strict comparisons keep the first of equal candidates (as numpy.argmax does).
    k, best = 0, trace
    if m00 > best:
        k, best = 1, m00
    if m11 > best:
        k, best = 2, m11
    if m22 > best:
        k = 3
    if k == 0:
        s = 2.0 * math.sqrt(max(1.0 + trace, 0.0))
        q = ((m21 - m12) / s, (m02 - m20) / s, (m10 - m01) / s, 0.25 * s)
    elif k == 1:
        s = 2.0 * math.sqrt(max(1.0 + m00 - m11 - m22, 0.0))
        q = (0.25 * s, (m01 + m10) / s, (m02 + m20) / s, (m21 - m12) / s)
    elif k == 2:
        s = 2.0 * math.sqrt(max(1.0 - m00 + m11 - m22, 0.0))
        q = ((m01 + m10) / s, 0.25 * s, (m12 + m21) / s, (m02 - m20) / s)
    else:
        s = 2.0 * math.sqrt(max(1.0 - m00 - m11 + m22, 0.0))
        q = ((m02 + m20) / s, (m12 + m21) / s, 0.25 * s, (m10 - m01) / s)
    return normalized_flat(*q)


def euler_from_quaternion(q: ArrayLike) -> tuple[float, float, float]:
    """Recover zyx Euler angles ``(phi, theta, psi)`` from a quaternion (x, y, z, w).

    :param q: quaternion (x, y, z, w), non-zero.
    :return: ``(phi, theta, psi)``, same ranges as :func:`euler_from_rotation_matrix`.
    :raises GeometryError: on a wrong shape or zero norm.
    """
    # A matrix built from a normalised quaternion is a rotation: skip the check.
    return euler_from_flat(
        rotation_from_quaternion_flat(*finite_components(q, 4, 'quaternion (x, y, z, w)'))
    )


def wrap_angle(angle_rad: float) -> float:
    """Wrap an angle to (-pi, pi].

    :param angle_rad: any finite angle in rad.
    :return: the equivalent angle in (-pi, pi].
    """
    wrapped = math.remainder(angle_rad, 2.0 * math.pi)  # exact, in [-pi, pi]
    # remainder gives -pi for odd multiples of -pi; the half-open interval wants +pi.
    return math.pi if wrapped <= -math.pi else wrapped
