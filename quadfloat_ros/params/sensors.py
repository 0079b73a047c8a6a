# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Configuration sections of the sensors: ``imu`` (a BNO055) and ``lidar`` (two VL53L0X).

The simulated sensors (:mod:`quadfloat_ros.model.sensors`) and the drivers read them; see
:mod:`quadfloat_ros.params.spec` for how a field is declared and checked.

This module does not import rclpy.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

from quadfloat_ros.params.spec import param, require


@dataclass(frozen=True, kw_only=True)
class ImuParams:
    """BNO055-like IMU (output of its fusion: orientation, rate, acceleration)."""

    rate_hz: float = param(
        100.0, unit='Hz', min=1.0, max=1000.0, doc='BNO055 fusion output rate (100 Hz)'
    )
    frame_id: str = param('imu_link', unit='-', doc='frame of imu/raw')
    mounting_rpy_rad: tuple[float, ...] = param(
        [0.0, 0.0, 0.0],
        unit='rad',
        length=3,
        doc='imu_link orientation in base_link (roll, pitch, yaw)',
    )
    gyro_noise_std_rad_s: float = param(
        0.002,
        unit='rad/s',
        min=0.0,
        doc='white noise per sample (BNO055 datasheet noise density x sqrt(bandwidth))',
    )
    gyro_bias_rad_s: tuple[float, ...] = param(
        [0.0, 0.0, 0.0], unit='rad/s', length=3, doc='constant gyro bias'
    )
    accel_noise_std_m_s2: float = param(0.02, unit='m/s^2', min=0.0, doc='white noise per sample')
    accel_bias_m_s2: tuple[float, ...] = param(
        [0.0, 0.0, 0.0], unit='m/s^2', length=3, doc='constant accelerometer bias'
    )
    orientation_noise_std_rad: float = param(
        0.002, unit='rad', min=0.0, doc='noise of the fused Euler angles'
    )
    orientation_quantum_rad: float = param(
        1.0 / 16.0 * math.pi / 180.0, unit='rad', min=0.0, doc='BNO055 Euler LSB: 1/16 degree'
    )
    gyro_quantum_rad_s: float = param(
        1.0 / 16.0 * math.pi / 180.0, unit='rad/s', min=0.0, doc='BNO055 gyro LSB: 1/16 dps'
    )
    accel_quantum_m_s2: float = param(
        0.01, unit='m/s^2', min=0.0, doc='BNO055 accelerometer LSB: 1 mg ~ 0.01 m/s^2'
    )
    gyro_range_rad_s: float = param(
        2000.0 * math.pi / 180.0,
        unit='rad/s',
        min=0.0,
        min_exclusive=True,
        doc='gyro full scale (BNO055 fusion modes: 2000 dps)',
    )
    accel_range_m_s2: float = param(
        4.0 * 9.80665,
        unit='m/s^2',
        min=0.0,
        min_exclusive=True,
        doc='accelerometer full scale (BNO055 fusion modes: 4 g)',
    )


@dataclass(frozen=True, kw_only=True)
class LidarParams:
    """Two VL53L0X time-of-flight rangers looking along body +x and +y."""

    rate_hz: float = param(
        33.0, unit='Hz', min=1.0, max=200.0, doc='VL53L0X ranging rate (30 ms timing budget)'
    )
    field_of_view_rad: float = param(
        0.44, unit='rad', min=0.0, min_exclusive=True, doc='VL53L0X cone: 25 degrees'
    )
    min_range_m: float = param(0.03, unit='m', min=0.0, doc='closest valid range')
    max_range_m: float = param(
        2.0, unit='m', min=0.0, min_exclusive=True, doc='farthest valid range (long-range mode)'
    )
    noise_std_m: float = param(0.003, unit='m', min=0.0, doc='range noise per sample')
    quantum_m: float = param(0.001, unit='m', min=0.0, doc='1 mm resolution')
    front_offset_m: tuple[float, ...] = param(
        [0.1, 0.0, 0.03], unit='m', length=3, doc='front sensor origin in base_link'
    )
    left_offset_m: tuple[float, ...] = param(
        [0.0, 0.1, 0.03], unit='m', length=3, doc='left sensor origin in base_link'
    )
    beam_model: str = param(
        'central',
        unit='-',
        choices=('central', 'cone_min'),
        doc='central: one ray on the axis; cone_min: nearest of the '
        'axis and cone_rays rays on the cone edge',
    )
    cone_rays: int = param(
        8, unit='-', min=1, max=64, doc='rays on the cone edge for beam_model cone_min'
    )

    def __post_init__(self) -> None:
        require(
            self.max_range_m > self.min_range_m,
            'lidar.max_range_m',
            self.max_range_m,
            f'must exceed lidar.min_range_m = {self.min_range_m}',
        )
