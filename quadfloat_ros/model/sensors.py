# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Models of the Quad-float's sensors: a BNO055-like IMU and two VL53L0X-like LiDARs.

Both models take the plant state ``[x, y, z, phi, theta, psi, xdot, ydot, zdot, phidot,
thetadot, psidot]`` (odom, zyx Euler angles, see :mod:`quadfloat_ros.model.geometry`);
the IMU also takes the specific force and the body angular velocity, which the plant
computes, so this module does not depend on the plant model.

IMU (:class:`ImuModel`): what the BNO055 fusion firmware outputs, in ``imu_link``
(mounted in ``base_link`` with ``mounting_rpy_rad``).

* orientation of ``imu_link`` in odom: the true attitude, plus white Gaussian noise on
  each fused Euler angle, quantised to the Euler LSB (1/16 degree).  The fusion's
  heading is taken as aligned with odom (the BNO055's relative-heading IMU mode
  started facing odom x); its slow drift and correlated errors are not modelled.
* angular velocity: ``R_bi^T omega_b`` + constant bias + white noise, clipped to the
  full scale, quantised to 1/16 dps.
* linear acceleration: the specific force ``R_bi^T f_b`` (+g on z at rest, level) +
  bias + noise, clipped, quantised to 0.01 m/s^2.  The IMU is assumed at the centre
  of rotation (no lever-arm terms).

Every noise draw comes from a seeded :class:`numpy.random.Generator`; the same seed
gives the same samples.  The IMU and the LiDAR use independent streams derived from
the seed (``SeedSequence(seed, spawn_key=...)``), so the same plant seed does not make
their noises equal.  :func:`correct_imu` is the inverse used by the driver: it removes
the mounting rotation and the configured biases.

LiDAR (:class:`LidarModel`): the front sensor at ``front_offset_m`` looks along body
+x, the left one at ``left_offset_m`` along body +y.  Rays are transformed by the full
attitude and position and cast into :class:`~quadfloat_ros.model.environment.Environment`.
``beam_model = 'central'`` uses the beam axis only; ``'cone_min'`` returns the nearest
of the axis and ``cone_rays`` rays on the edge of the ``field_of_view_rad`` cone, a
pessimistic model of a wide beam (at the 7 cm mounting height of
``config/quadfloat.yaml``, level, the lower edge of the 25 degree cone meets the water
0.31 m ahead, 0.32 m along the ray, well before the wall 0.65 m away at the pool
centre; at the schema's default 3 cm, 0.13 m ahead).  The rays of either model come
from :func:`lidar_beams`, and the estimator inverts the same rays.  Readings follow
REP 117: beyond ``max_range_m`` (or no hit) is ``+inf``, below ``min_range_m`` is
``-inf``.  Range noise is Gaussian with a constant std; the VL53L0X's growth of noise
with distance and its dropouts at steep incidence are not modelled.

Speed: the plant samples the IMU every 10 ms tick and the driver corrects every sample,
so both run scalar :mod:`math` on Python floats with the per-instance constants
(mounting rotation, biases, noise scales) unpacked once; numpy builds only the returned
arrays.  Normals are drawn from the generator in blocks of many calls' worth:
``Generator.standard_normal(n * k)`` is the same stream as ``k`` successive
``standard_normal(n)`` (each normal takes its bits from the stream in turn; nothing is
kept between calls), so every call gets exactly the normals it would have drawn alone.
The LiDAR model likewise rotates its precomputed body-frame rays with floats and casts
them with the environment's unchecked kernel (the rays are unit vectors by construction).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
import math
import struct
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from quadfloat_ros.model.environment import Environment, RayHit
from quadfloat_ros.model.geometry import (
    _components,
    _euler_from_flat,
    _matmul_flat,
    _quaternion_from_euler_flat,
    _quaternion_from_rotation_flat,
    _rotation_flat,
    _rotation_from_quaternion_flat,
    _transpose_flat,
)
from quadfloat_ros.params.schema import ImuParams, LidarParams

__all__ = [
    'SensorInputError',
    'ImuSample',
    'CorrectedImu',
    'ImuModel',
    'correct_imu',
    'LidarReading',
    'LidarRay',
    'LidarModel',
    'lidar_beams',
    'lidar_rays',
    'quantise',
    'RADIATION_TYPE_INFRARED',
    'STATE_SIZE',
]

FloatArray = NDArray[np.float64]

#: Length of the plant state vector.
STATE_SIZE = 12
#: ``sensor_msgs/Range.INFRARED``.
RADIATION_TYPE_INFRARED = 1

# Independent noise streams per model (SeedSequence spawn keys).
_IMU_STREAM = 1
_LIDAR_STREAM = 2

_BODY_X = np.array([1.0, 0.0, 0.0])
_BODY_Y = np.array([0.0, 1.0, 0.0])
_BODY_Z = np.array([0.0, 0.0, 1.0])


class SensorInputError(ValueError):
    """A sensor model input (state, force, rate, seed) has a wrong shape or value."""


def _frozen(values: ArrayLike) -> FloatArray:
    """Return a new read-only float array (so frozen dataclasses stay immutable)."""
    arr = np.array(values, dtype=float)
    arr.setflags(write=False)
    return arr


def _vector(value: ArrayLike, length: int, name: str) -> FloatArray:
    """Return ``value`` as a new finite float array of shape ``(length,)`` or raise."""
    arr = np.array(value, dtype=float)
    if arr.shape != (length,):
        raise SensorInputError(f'{name} must have shape ({length},), got {arr.shape}')
    if not np.all(np.isfinite(arr)):
        raise SensorInputError(f'{name} must be finite, got {arr.tolist()}')
    return arr


def _rng(seed: int, stream: int) -> np.random.Generator:
    """Seeded generator for one model's noise stream."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise SensorInputError(f'seed = {seed!r}: must be a non-negative integer')
    return np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(stream,)))


# Calls' worth of normals drawn at once (one generator call costs as much as slicing
# tens of cached values).
_NORMAL_BLOCK_CALLS = 64


class _Normals:
    """Standard normals of one generator, handed out ``count`` per call, drawn in blocks.

    The values, and their order, are those of calling ``rng.standard_normal(count)``
    once per call (see the module docstring); only the generator runs ahead.
    """

    def __init__(self, rng: np.random.Generator, count: int) -> None:
        self._draw = rng.standard_normal
        self._count = count
        self._block = count * _NORMAL_BLOCK_CALLS
        self._buffer: list[float] = []
        self._next = 0

    def take(self) -> list[float]:
        """Return the next ``count`` normals."""
        start = self._next
        if start >= len(self._buffer):
            self._buffer = self._draw(self._block).tolist()
            start = 0
        self._next = start + self._count
        return self._buffer[start : self._next]


# From 2**52 up every float is an integer: numpy.round leaves them (and inf, NaN) as
# they are.
_ALL_INTEGERS = 4503599627370496.0


def _quantise_scalar(value: float, quantum: float) -> float:
    """:func:`quantise` of one float (same rounding: half to even, sign of zero kept)."""
    if quantum <= 0.0:
        return value
    counts = value / quantum
    # Below 2**52, round() is half-to-even like numpy.round; copysign keeps -0.0.
    if abs(counts) < _ALL_INTEGERS:
        counts = math.copysign(round(counts), counts)
    return counts * quantum


def _quantise_all(
    values: Sequence[float], quantum: float, limit: float | None = None
) -> list[float]:
    """:func:`_quantise_scalar` of each value, first clipped to [-limit, limit] if given.

    The clip is numpy.clip's ``min(max(v, -limit), limit)`` written as comparisons
    (the same for every float, NaN included); one call does a vector.
    """
    clip = limit is not None
    low = -limit if limit is not None else 0.0
    rounding = quantum > 0.0
    copysign = math.copysign
    out = []
    for value in values:
        if clip:
            if value > limit:
                value = limit
            elif value < low:
                value = low
        if rounding:
            counts = value / quantum
            if -_ALL_INTEGERS < counts < _ALL_INTEGERS:
                counts = copysign(round(counts), counts)
            value = counts * quantum
        out.append(value)
    return out


def quantise(values: ArrayLike, quantum: float) -> FloatArray:
    """Round to the nearest multiple of ``quantum`` (unchanged if ``quantum`` is 0).

    :param values: scalar or array.
    :param quantum: resolution (LSB), >= 0.
    :return: new float array of the same shape.
    """
    arr = np.array(values, dtype=float)
    if quantum <= 0.0:
        return arr
    return np.round(arr / quantum) * quantum


# Quaternion, rate and acceleration of one IMU sample as native float64 bytes.
_PACK_IMU = struct.Struct('=10d').pack


def _variance(std: float, quantum: float) -> float:
    """Variance of Gaussian noise followed by rounding (uniform error of width q)."""
    return std * std + quantum * quantum / 12.0


# --------------------------------------------------------------------------------------
# IMU
# --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ImuSample:
    """One BNO055-like output, all in ``imu_link`` (arrays are read-only).

    :ivar orientation: quaternion (x, y, z, w) of ``imu_link`` in odom.
    :ivar angular_velocity: (3,) rad/s.
    :ivar linear_acceleration: (3,) m/s^2, specific force (+g on z when level at rest).
    :ivar orientation_covariance_diag: (3,) rad^2 (roll, pitch, yaw).
    :ivar angular_velocity_covariance_diag: (3,) (rad/s)^2.
    :ivar linear_acceleration_covariance_diag: (3,) (m/s^2)^2.
    """

    orientation: FloatArray
    angular_velocity: FloatArray
    linear_acceleration: FloatArray
    orientation_covariance_diag: FloatArray
    angular_velocity_covariance_diag: FloatArray
    linear_acceleration_covariance_diag: FloatArray


class CorrectedImu(NamedTuple):
    """IMU output brought back to ``base_link`` with the biases removed.

    :ivar orientation: quaternion (x, y, z, w) of ``base_link`` in odom.
    :ivar angular_velocity: omega_b (3,) rad/s in ``base_link``.
    :ivar specific_force: (3,) m/s^2 in ``base_link``.
    """

    orientation: FloatArray
    angular_velocity: FloatArray
    specific_force: FloatArray


_STATE_NAME = 'state [x y z phi theta psi xdot ydot zdot phidot thetadot psidot]'


def _state(state: ArrayLike) -> Sequence[float]:
    """The 12 state elements as Python floats, or :class:`SensorInputError`."""
    return _components(state, STATE_SIZE, _STATE_NAME, _vector)


def _three(value: ArrayLike, name: str) -> Sequence[float]:
    """Three finite Python floats, or :class:`SensorInputError` naming ``name``."""
    return _components(value, 3, name, _vector)


class _ImuConstants(NamedTuple):
    """What :func:`correct_imu` needs from the ``imu`` section, as Python floats."""

    r_bi: tuple[float, ...]  # imu_link -> base_link, row-major
    r_bi_t: tuple[float, ...]  # its transpose
    gyro_bias: tuple[float, float, float]
    accel_bias: tuple[float, float, float]


def _imu_constants_of(params: ImuParams) -> _ImuConstants:
    r_bi = _rotation_flat(*(float(v) for v in params.mounting_rpy_rad))
    gx, gy, gz = (float(v) for v in params.gyro_bias_rad_s)
    ax, ay, az = (float(v) for v in params.accel_bias_m_s2)
    return _ImuConstants(r_bi, _transpose_flat(r_bi), (gx, gy, gz), (ax, ay, az))


# correct_imu gets the same (frozen) ImuParams every call: its constants are kept,
# keyed by identity (the params object is held, so its id cannot be reused).
_IMU_CONSTANTS: dict[int, tuple[ImuParams, _ImuConstants]] = {}
_IMU_CONSTANTS_MAX = 16


def _imu_constants(params: ImuParams) -> _ImuConstants:
    """Constants of ``params``: cached for a frozen :class:`ImuParams`, else computed."""
    if type(params) is not ImuParams:  # anything mutable: no cache
        return _imu_constants_of(params)
    hit = _IMU_CONSTANTS.get(id(params))
    if hit is not None and hit[0] is params:
        return hit[1]
    constants = _imu_constants_of(params)
    if len(_IMU_CONSTANTS) >= _IMU_CONSTANTS_MAX:
        _IMU_CONSTANTS.clear()
    _IMU_CONSTANTS[id(params)] = (params, constants)
    return constants


class ImuModel:
    """BNO055-like IMU: fused orientation, rate and acceleration with noise.

    :param params: the ``imu`` configuration section.
    :param seed: non-negative seed of the noise stream.
    :raises SensorInputError: on a bad seed.
    """

    def __init__(self, params: ImuParams, seed: int) -> None:
        self._params = params
        # Always 9 normals per sample, in a fixed order, so a zero std never shifts the
        # stream: orientation (3), gyro (3), accel (3).
        self._normals = _Normals(_rng(seed, _IMU_STREAM), 9)
        self._constants = _imu_constants_of(params)
        self._orientation_noise = (
            float(params.orientation_noise_std_rad),
            float(params.orientation_quantum_rad),
        )
        self._gyro_noise = (
            float(params.gyro_noise_std_rad_s),
            float(params.gyro_quantum_rad_s),
            float(params.gyro_range_rad_s),
        )
        self._accel_noise = (
            float(params.accel_noise_std_m_s2),
            float(params.accel_quantum_m_s2),
            float(params.accel_range_m_s2),
        )
        self._orientation_cov = _frozen(
            [_variance(params.orientation_noise_std_rad, params.orientation_quantum_rad)] * 3
        )
        self._gyro_cov = _frozen(
            [_variance(params.gyro_noise_std_rad_s, params.gyro_quantum_rad_s)] * 3
        )
        self._accel_cov = _frozen(
            [_variance(params.accel_noise_std_m_s2, params.accel_quantum_m_s2)] * 3
        )

    @property
    def params(self) -> ImuParams:
        """The configuration of this model."""
        return self._params

    @property
    def mounting_rotation(self) -> FloatArray:
        """``R_bi``: rotation of ``imu_link`` into ``base_link`` (a copy)."""
        r = self._constants.r_bi
        return np.array([r[0:3], r[3:6], r[6:9]])

    def sample(
        self, state: ArrayLike, specific_force_body: ArrayLike, omega_body: ArrayLike
    ) -> ImuSample:
        """Produce one IMU output for the given plant state.

        :param state: plant state (12,), see the module docstring.
        :param specific_force_body: specific force (3,) in ``base_link``, m/s^2.
        :param omega_body: body angular velocity omega_b (3,) in ``base_link``, rad/s.
        :return: the sample in ``imu_link``.
        :raises SensorInputError: on wrong shapes or non-finite values.
        """
        s = _state(state)
        fx, fy, fz = _three(specific_force_body, 'specific_force_body')
        wx, wy, wz = _three(omega_body, 'omega_body')
        z0, z1, z2, z3, z4, z5, z6, z7, z8 = self._normals.take()
        c = self._constants

        # Orientation of imu_link: R_wb R_bi, its Euler angles, noise, Euler LSB.
        roll, pitch, yaw = _euler_from_flat(_matmul_flat(_rotation_flat(s[3], s[4], s[5]), c.r_bi))
        std, lsb = self._orientation_noise
        orientation = _quaternion_from_euler_flat(
            *_quantise_all((roll + std * z0, pitch + std * z1, yaw + std * z2), lsb)
        )

        # Rate and specific force in imu_link: R_bi^T v + bias + noise, clipped to the
        # full scale, LSB.
        t00, t01, t02, t10, t11, t12, t20, t21, t22 = c.r_bi_t
        std, lsb, full = self._gyro_noise
        bx, by, bz = c.gyro_bias
        gyro = _quantise_all(
            (
                t00 * wx + t01 * wy + t02 * wz + bx + std * z3,
                t10 * wx + t11 * wy + t12 * wz + by + std * z4,
                t20 * wx + t21 * wy + t22 * wz + bz + std * z5,
            ),
            lsb,
            full,
        )
        std, lsb, full = self._accel_noise
        bx, by, bz = c.accel_bias
        accel = _quantise_all(
            (
                t00 * fx + t01 * fy + t02 * fz + bx + std * z6,
                t10 * fx + t11 * fy + t12 * fz + by + std * z7,
                t20 * fx + t21 * fy + t22 * fz + bz + std * z8,
            ),
            lsb,
            full,
        )
        # One read-only buffer (numpy over immutable bytes) for the 10 outputs, sliced:
        # a third of the cost of building and freezing three arrays.
        out = np.frombuffer(_PACK_IMU(*orientation, *gyro, *accel))
        return ImuSample(
            orientation=out[0:4],
            angular_velocity=out[4:7],
            linear_acceleration=out[7:10],
            orientation_covariance_diag=self._orientation_cov,
            angular_velocity_covariance_diag=self._gyro_cov,
            linear_acceleration_covariance_diag=self._accel_cov,
        )


def correct_imu(sample: Any, params: ImuParams) -> CorrectedImu:
    """Undo the IMU mounting rotation and the configured biases (what the driver does).

    :param sample: an :class:`ImuSample`, any object with ``orientation``,
        ``angular_velocity`` and ``linear_acceleration`` attributes, or a sequence of
        those three arrays (quaternion (x, y, z, w), rad/s, m/s^2, all in ``imu_link``).
    :param params: the ``imu`` section (mounting and biases).
    :return: orientation of ``base_link`` in odom, omega_b and the specific force in
        ``base_link``.
    :raises SensorInputError: on wrong shapes or a zero quaternion.
    """
    if hasattr(sample, 'orientation'):
        raw = (sample.orientation, sample.angular_velocity, sample.linear_acceleration)
    else:
        raw = tuple(sample)
        if len(raw) != 3:
            raise SensorInputError(
                'sample must be (orientation, angular_velocity, '
                f'linear_acceleration), got {len(raw)} items'
            )
    qx, qy, qz, qw = _components(raw[0], 4, 'orientation (x, y, z, w)', _vector)
    if math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw) < 1e-12:
        raise SensorInputError('orientation quaternion has zero norm')
    gx, gy, gz = _three(raw[1], 'angular_velocity')
    ax, ay, az = _three(raw[2], 'linear_acceleration')
    c = _imu_constants(params)
    # R_wb = R_wi R_bi^T; a product of rotations, so no rotation check is needed.
    r_wb = _matmul_flat(_rotation_from_quaternion_flat(qx, qy, qz, qw), c.r_bi_t)
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = c.r_bi
    bx, by, bz = c.gyro_bias
    gx, gy, gz = gx - bx, gy - by, gz - bz
    bx, by, bz = c.accel_bias
    ax, ay, az = ax - bx, ay - by, az - bz
    return CorrectedImu(
        orientation=np.array(_quaternion_from_rotation_flat(r_wb)),
        angular_velocity=np.array(
            [
                r00 * gx + r01 * gy + r02 * gz,
                r10 * gx + r11 * gy + r12 * gz,
                r20 * gx + r21 * gy + r22 * gz,
            ]
        ),
        specific_force=np.array(
            [
                r00 * ax + r01 * ay + r02 * az,
                r10 * ax + r11 * ay + r12 * az,
                r20 * ax + r21 * ay + r22 * az,
            ]
        ),
    )


# --------------------------------------------------------------------------------------
# LiDAR
# --------------------------------------------------------------------------------------


class LidarReading(NamedTuple):
    """Ranges of the two LiDARs in m (REP 117: +inf no return, -inf too close)."""

    front_range_m: float
    left_range_m: float


@dataclass(frozen=True)
class LidarRay:
    """A sensor's beam axis in odom for a given state (arrays are read-only)."""

    origin: FloatArray
    direction: FloatArray


def _sensor_axes(
    params: LidarParams,
) -> tuple[tuple[FloatArray, FloatArray], tuple[FloatArray, FloatArray]]:
    """((front offset, front axis), (left offset, left axis)) in ``base_link``."""
    return (
        (np.array(params.front_offset_m, dtype=float), _BODY_X),
        (np.array(params.left_offset_m, dtype=float), _BODY_Y),
    )


def _rotate(r: Sequence[float], x: float, y: float, z: float) -> tuple[float, float, float]:
    """``R @ (x, y, z)`` for a row-major 9-sequence ``R``."""
    return (
        r[0] * x + r[1] * y + r[2] * z,
        r[3] * x + r[4] * y + r[5] * z,
        r[6] * x + r[7] * y + r[8] * z,
    )


def lidar_rays(state: ArrayLike, params: LidarParams) -> tuple[LidarRay, LidarRay]:
    """Beam axes of the front and left sensors in odom.

    :param state: plant state (12,) (only position and attitude are used).
    :param params: the ``lidar`` section (sensor offsets).
    :return: ``(front, left)`` rays.
    :raises SensorInputError: on a wrong state shape.
    """
    s = _state(state)
    r_wb = _rotation_flat(s[3], s[4], s[5])
    rays = []
    for offset, axis in _sensor_axes(params):
        ox, oy, oz = _rotate(r_wb, *offset.tolist())
        rays.append(
            LidarRay(
                origin=_frozen([s[0] + ox, s[1] + oy, s[2] + oz]),
                direction=_frozen(_rotate(r_wb, *axis.tolist())),
            )
        )
    return rays[0], rays[1]


def _cone_directions(axis: FloatArray, half_angle_rad: float, count: int) -> FloatArray:
    """``count`` unit vectors on a cone of ``half_angle_rad`` around body ``axis``."""
    # Two unit vectors perpendicular to the (body x or y) axis; body z is one of them.
    perp1 = _BODY_Z
    perp2 = np.cross(axis, perp1)
    angles = 2.0 * math.pi * np.arange(count) / count
    ring = np.cos(angles)[:, None] * perp1 + np.sin(angles)[:, None] * perp2
    return math.cos(half_angle_rad) * axis + math.sin(half_angle_rad) * ring


#: One sensor's beam in ``base_link``: its origin and its rays' unit directions (the
#: axis first, then the cone edge with ``cone_min``), as Python floats.
BodyBeam = tuple[tuple[float, float, float], tuple[tuple[float, float, float], ...]]

# lidar_beams gets the same (frozen) LidarParams every call: its rays are kept, keyed
# by identity (the params object is held, so its id cannot be reused).
_BEAMS: dict[int, tuple[LidarParams, tuple[BodyBeam, BodyBeam]]] = {}
_BEAMS_MAX = 16


def _lidar_beams_of(params: LidarParams) -> tuple[BodyBeam, BodyBeam]:
    out = []
    for offset, axis in _sensor_axes(params):
        beam = axis[None, :]
        if params.beam_model == 'cone_min':
            ring = _cone_directions(axis, 0.5 * params.field_of_view_rad, params.cone_rays)
            beam = np.vstack([beam, ring])
        ox, oy, oz = (float(v) for v in offset.tolist())
        out.append(
            ((ox, oy, oz), tuple((float(d[0]), float(d[1]), float(d[2])) for d in beam.tolist()))
        )
    return out[0], out[1]


def lidar_beams(params: LidarParams) -> tuple[BodyBeam, BodyBeam]:
    """Origins and ray directions of the front and left beams in ``base_link``.

    ``beam_model = 'central'``: the axis only (body +x, body +y); ``'cone_min'``: the
    axis, then ``cone_rays`` rays evenly around the edge of the ``field_of_view_rad``
    cone, the first one towards body +z.  The range model takes the nearest hit over
    the rays; :mod:`~quadfloat_ros.control.estimation` inverts the same rays.

    :param params: the ``lidar`` section.
    :return: ``((front origin, front rays), (left origin, left rays))``.
    """
    if type(params) is not LidarParams:  # anything mutable: no cache
        return _lidar_beams_of(params)
    hit = _BEAMS.get(id(params))
    if hit is not None and hit[0] is params:
        return hit[1]
    beams = _lidar_beams_of(params)
    if len(_BEAMS) >= _BEAMS_MAX:
        _BEAMS.clear()
    _BEAMS[id(params)] = (params, beams)
    return beams


class LidarModel:
    """Two VL53L0X-like time-of-flight rangers (front: body +x, left: body +y).

    The attributes ``radiation_type``, ``field_of_view``, ``min_range`` and ``max_range``
    are the ``sensor_msgs/Range`` fields the node copies; ``variance_m2`` is the range
    variance (noise plus quantisation).

    :param params: the ``lidar`` configuration section.
    :param environment: the walls and water to range to.
    :param seed: non-negative seed of the noise stream.
    :raises SensorInputError: on a bad seed.
    """

    def __init__(self, params: LidarParams, environment: Environment, seed: int) -> None:
        self._params = params
        self._environment = environment
        # Two normals every call, even for a missed ray, to keep the stream aligned.
        self._normals = _Normals(_rng(seed, _LIDAR_STREAM), 2)
        self.radiation_type: int = RADIATION_TYPE_INFRARED
        self.field_of_view: float = params.field_of_view_rad
        self.min_range: float = params.min_range_m
        self.max_range: float = params.max_range_m
        self.variance_m2: float = _variance(params.noise_std_m, params.quantum_m)
        # Per sensor: its offset and its rays' directions in base_link, as Python floats
        # (the axis first; with 'cone_min' also the cone's edge).
        self._sensors: list[BodyBeam] = list(_lidar_beams_of(params))
        self._range_noise = (
            float(params.noise_std_m),
            float(params.quantum_m),
            float(params.min_range_m),
            float(params.max_range_m),
        )

    @property
    def params(self) -> LidarParams:
        """The configuration of this model."""
        return self._params

    @property
    def environment(self) -> Environment:
        """The environment the rays are cast into."""
        return self._environment

    def true_hits(self, state: ArrayLike) -> tuple[RayHit, RayHit]:
        """Noise-free first hits of the front and left beams (nearest over the beam).

        :param state: plant state (12,).
        :return: ``(front, left)`` hits with distance and surface name.
        :raises SensorInputError: on a wrong state shape.
        """
        (front, front_surface), (left, left_surface) = self._true_hits(_state(state))
        return RayHit(front, front_surface), RayHit(left, left_surface)

    def _true_hits(self, s: Sequence[float]) -> list[tuple[float, str]]:
        """``(distance_m, surface)`` of the front and left beams for a valid state."""
        x, y, z = s[0], s[1], s[2]
        r = _rotation_flat(s[3], s[4], s[5])
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = r
        cast = self._environment._cast
        hits = []
        for (ax, ay, az), beam in self._sensors:
            # Origin s[0:3] + R a and directions R e: rotations of unit vectors, so the
            # environment's input checks can be skipped.
            ox = x + (r00 * ax + r01 * ay + r02 * az)
            oy = y + (r10 * ax + r11 * ay + r12 * az)
            oz = z + (r20 * ax + r21 * ay + r22 * az)
            best: tuple[float, str] = (math.inf, 'none')
            for ex, ey, ez in beam:
                hit = cast(
                    ox,
                    oy,
                    oz,
                    r00 * ex + r01 * ey + r02 * ez,
                    r10 * ex + r11 * ey + r12 * ez,
                    r20 * ex + r21 * ey + r22 * ez,
                )
                if hit[0] < best[0]:
                    best = hit
            hits.append(best)
        return hits

    def _measure(self, distance_m: float, z: float) -> float:
        """Noise, 1 mm quantisation and REP 117 limits applied to a true distance."""
        if not math.isfinite(distance_m):
            return math.inf
        std, lsb, lowest, highest = self._range_noise
        measured = _quantise_scalar(distance_m + std * z, lsb)
        if measured > highest:
            return math.inf
        if measured < lowest:
            return -math.inf
        return measured

    def sample(self, state: ArrayLike) -> LidarReading:
        """Measure both ranges for the given plant state.

        :param state: plant state (12,).
        :return: ``(front_range_m, left_range_m)``.
        :raises SensorInputError: on a wrong state shape.
        """
        (front, _), (left, _) = self._true_hits(_state(state))
        z_front, z_left = self._normals.take()
        return LidarReading(self._measure(front, z_front), self._measure(left, z_left))
