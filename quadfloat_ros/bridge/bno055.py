# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The real BNO055's covariances, from its data sheet and its calibration status.

What the sensor on the vehicle is worth, per axis and sample, larger while CALIB_STAT
says uncalibrated: the rules are in docs/bridge.md, IMU covariances.  Ours: the
arithmetic; the figures are Bosch Sensortec's data sheet BST-BNO055-DS000-14 (rev. 1.4).
No rclpy; no I/O.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

__all__ = [
    'GYRO_NOISE_DENSITY_DPS_PER_SQRT_HZ',
    'GYRO_BANDWIDTH_HZ',
    'GYRO_ZERO_RATE_OFFSET_DPS',
    'ACCEL_NOISE_DENSITY_UG_PER_SQRT_HZ',
    'ACCEL_BANDWIDTH_HZ',
    'ACCEL_ZERO_G_OFFSET_MG',
    'FULLY_CALIBRATED',
    'Calibration',
    'ImuCovariances',
    'imu_covariances',
]

# BST-BNO055-DS000-14, Table 0-2 (electrical characteristics), typical values.
GYRO_NOISE_DENSITY_DPS_PER_SQRT_HZ = 0.014  # gyroscope noise density
GYRO_ZERO_RATE_OFFSET_DPS = 1.0  # gyroscope zero-rate offset, +-1 dps
ACCEL_NOISE_DENSITY_UG_PER_SQRT_HZ = 150.0  # accelerometer noise density (normal mode)
ACCEL_ZERO_G_OFFSET_MG = 80.0  # accelerometer zero-g offset, +-80 mg
# Table 3-7 (sensor configuration in the fusion modes): gyro 2000 dps range, 32 Hz
# bandwidth; accelerometer 4 g range, 62.5 Hz bandwidth.
GYRO_BANDWIDTH_HZ = 32.0
ACCEL_BANDWIDTH_HZ = 62.5
# Output LSB (Tables 3-17 and 3-22): 1/16 dps, 0.01 m/s^2.
GYRO_LSB_RAD_S = math.radians(1.0 / 16.0)
ACCEL_LSB_M_S2 = 0.01
STANDARD_GRAVITY_M_S2 = 9.80665  # the g of the data sheet's mg
#: A calibration level of 3: the sensor calls itself fully calibrated (data sheet 3.10).
FULLY_CALIBRATED = 3
#: Variance of an angle uniform on the circle: a heading nothing is known about.
UNKNOWN_ANGLE_VARIANCE_RAD2 = math.pi**2 / 3.0


@dataclass(frozen=True)
class Calibration:
    """The BNO055 CALIB_STAT register (0x35): each level 0 (not) .. 3 (fully calibrated).

    On the wire (the IMU frame's ``calibration``): ``sys << 6 | gyro << 4 | accel << 2 |
    mag``.
    """

    system: int
    gyro: int
    accel: int
    mag: int

    @classmethod
    def from_byte(cls, value: int) -> Calibration:
        """The four levels of one CALIB_STAT byte.

        :raises ValueError: a value outside 0..255.
        """
        if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value <= 0xFF:
            raise ValueError(f'CALIB_STAT {value!r}: must be a byte (0..255)')
        return cls((value >> 6) & 3, (value >> 4) & 3, (value >> 2) & 3, value & 3)

    def to_byte(self) -> int:
        """The CALIB_STAT byte of these levels."""
        return (self.system << 6) | (self.gyro << 4) | (self.accel << 2) | self.mag

    def text(self) -> str:
        """``sys 3, gyro 3, accel 1, mag 0``."""
        return f'sys {self.system}, gyro {self.gyro}, accel {self.accel}, mag {self.mag}'


@dataclass(frozen=True)
class ImuCovariances:
    """Diagonal variances of one ``sensor_msgs/Imu`` sample (x, y, z each)."""

    orientation_rad2: tuple[float, float, float]
    angular_velocity_rad2_s2: tuple[float, float, float]
    linear_acceleration_m2_s4: tuple[float, float, float]


def _white(density: float, bandwidth_hz: float, lsb: float) -> float:
    return (density * math.sqrt(bandwidth_hz)) ** 2 + lsb * lsb / 12.0


def imu_covariances(calibration: Calibration) -> ImuCovariances:
    """The covariances the bridge publishes for a sample with this calibration status.

    See the module docstring for each term and its data-sheet figure.
    """
    gyro = _white(
        math.radians(GYRO_NOISE_DENSITY_DPS_PER_SQRT_HZ), GYRO_BANDWIDTH_HZ, GYRO_LSB_RAD_S
    )
    if calibration.gyro < FULLY_CALIBRATED:
        gyro += math.radians(GYRO_ZERO_RATE_OFFSET_DPS) ** 2
    g = STANDARD_GRAVITY_M_S2
    accel_noise = _white(ACCEL_NOISE_DENSITY_UG_PER_SQRT_HZ * 1e-6 * g, ACCEL_BANDWIDTH_HZ, 0.0)
    accel = accel_noise + ACCEL_LSB_M_S2**2 / 12.0
    tilt = accel_noise / (g * g)
    if calibration.accel < FULLY_CALIBRATED:
        offset = ACCEL_ZERO_G_OFFSET_MG * 1e-3 * g
        accel += offset * offset
        tilt += (offset / g) ** 2
    heading_known = calibration.mag >= FULLY_CALIBRATED and calibration.system >= FULLY_CALIBRATED
    yaw = tilt if heading_known else UNKNOWN_ANGLE_VARIANCE_RAD2
    return ImuCovariances((tilt, tilt, yaw), (gyro,) * 3, (accel,) * 3)
