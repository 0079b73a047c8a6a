# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Models of the Quad-float's sensors: a BNO055-like IMU and two VL53L0X-like LiDARs.

The face of :mod:`~quadfloat_ros.model.imu`, :mod:`~quadfloat_ros.model.lidar` and
:mod:`~quadfloat_ros.model.sensor_noise` (every name importable from here).  What each
model outputs, its noise, seeding and what it leaves out: docs/model.md, Sensors.
Ours, on numpy's seeded ``Generator``; independent of the plant model, no rclpy.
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
