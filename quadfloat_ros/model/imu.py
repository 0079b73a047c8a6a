# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The BNO055-like IMU model and the driver's correction of its samples.

See :mod:`quadfloat_ros.model.sensors` for the models and their definitions.  This
module does not import rclpy.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
import math
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from quadfloat_ros.model.geometry import (
    euler_from_flat,
    finite_components,
    matmul_flat,
    quaternion_from_euler_flat,
    quaternion_from_rotation_flat,
    rotation_flat,
    rotation_from_quaternion_flat,
    transpose_flat,
)
from quadfloat_ros.model.sensor_noise import (
    IMU_STREAM,
    PACK_IMU,
    STATE_SIZE,
    BlockNormals,
    FloatArray,
    ParamsCache,
    SensorInputError,
    finite_vector,
    frozen_array,
    noise_rng,
    noise_variance,
    quantise_all,
)
from quadfloat_ros.params import ImuParams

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


def state_components(state: ArrayLike) -> Sequence[float]:
    """The 12 state elements as Python floats, or :class:`SensorInputError`."""
    return finite_components(state, STATE_SIZE, _STATE_NAME, finite_vector)


def _three(value: ArrayLike, name: str) -> Sequence[float]:
    """Three finite Python floats, or :class:`SensorInputError` naming ``name``."""
    return finite_components(value, 3, name, finite_vector)


class _ImuConstants(NamedTuple):
    """What :func:`correct_imu` needs from the ``imu`` section, as Python floats."""

    r_bi: tuple[float, ...]  # imu_link -> base_link, row-major
    r_bi_t: tuple[float, ...]  # its transpose
    gyro_bias: tuple[float, float, float]
    accel_bias: tuple[float, float, float]


def _imu_constants_of(params: ImuParams) -> _ImuConstants:
    r_bi = rotation_flat(*(float(v) for v in params.mounting_rpy_rad))
    gx, gy, gz = (float(v) for v in params.gyro_bias_rad_s)
    ax, ay, az = (float(v) for v in params.accel_bias_m_s2)
    return _ImuConstants(r_bi, transpose_flat(r_bi), (gx, gy, gz), (ax, ay, az))


# correct_imu gets the same (frozen) ImuParams every call: its constants are kept.
_imu_constants = ParamsCache(ImuParams, _imu_constants_of)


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
        self._normals = BlockNormals(noise_rng(seed, IMU_STREAM), 9)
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
        self._orientation_cov = frozen_array(
            [noise_variance(params.orientation_noise_std_rad, params.orientation_quantum_rad)] * 3
        )
        self._gyro_cov = frozen_array(
            [noise_variance(params.gyro_noise_std_rad_s, params.gyro_quantum_rad_s)] * 3
        )
        self._accel_cov = frozen_array(
            [noise_variance(params.accel_noise_std_m_s2, params.accel_quantum_m_s2)] * 3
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
        s = state_components(state)
        fx, fy, fz = _three(specific_force_body, 'specific_force_body')
        wx, wy, wz = _three(omega_body, 'omega_body')
        z0, z1, z2, z3, z4, z5, z6, z7, z8 = self._normals.take()
        c = self._constants

        # Orientation of imu_link: R_wb R_bi, its Euler angles, noise, Euler LSB.
        roll, pitch, yaw = euler_from_flat(matmul_flat(rotation_flat(s[3], s[4], s[5]), c.r_bi))
        std, lsb = self._orientation_noise
        orientation = quaternion_from_euler_flat(
            *quantise_all((roll + std * z0, pitch + std * z1, yaw + std * z2), lsb)
        )

        # Rate and specific force in imu_link: R_bi^T v + bias + noise, clipped to the
        # full scale, LSB.
        t00, t01, t02, t10, t11, t12, t20, t21, t22 = c.r_bi_t
        std, lsb, full = self._gyro_noise
        bx, by, bz = c.gyro_bias
        gyro = quantise_all(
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
        accel = quantise_all(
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
        out = np.frombuffer(PACK_IMU(*orientation, *gyro, *accel))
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
    qx, qy, qz, qw = finite_components(raw[0], 4, 'orientation (x, y, z, w)', finite_vector)
    if math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw) < 1e-12:
        raise SensorInputError('orientation quaternion has zero norm')
    gx, gy, gz = _three(raw[1], 'angular_velocity')
    ax, ay, az = _three(raw[2], 'linear_acceleration')
    c = _imu_constants(params)
    # R_wb = R_wi R_bi^T; a product of rotations, so no rotation check is needed.
    r_wb = matmul_flat(rotation_from_quaternion_flat(qx, qy, qz, qw), c.r_bi_t)
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = c.r_bi
    bx, by, bz = c.gyro_bias
    gx, gy, gz = gx - bx, gy - by, gz - bz
    bx, by, bz = c.accel_bias
    ax, ay, az = ax - bx, ay - by, az - bz
    return CorrectedImu(
        orientation=np.array(quaternion_from_rotation_flat(r_wb)),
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
