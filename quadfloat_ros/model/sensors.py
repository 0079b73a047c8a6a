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

The code is in :mod:`~quadfloat_ros.model.imu`, :mod:`~quadfloat_ros.model.lidar` and
:mod:`~quadfloat_ros.model.sensor_noise`; every name is importable from here.
"""

from __future__ import annotations

from quadfloat_ros.model.imu import CorrectedImu, ImuModel, ImuSample, correct_imu
from quadfloat_ros.model.lidar import LidarModel, LidarRay, LidarReading, lidar_beams, lidar_rays
from quadfloat_ros.model.sensor_noise import (
    RADIATION_TYPE_INFRARED,
    STATE_SIZE,
    SensorInputError,
    quantise,
)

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
