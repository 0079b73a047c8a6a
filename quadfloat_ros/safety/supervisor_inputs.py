# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The supervisor's picture of the vehicle: the newest sample of each input stream and
the pre-arm checks on it.

:class:`SupervisorInputs` is the base of :class:`~quadfloat_ros.safety.supervisor.
Supervisor` (split from it to keep each module short): the inputs (IMU, both ranges,
the LiDAR position, the setpoint, the boundary's ready flag, the battery and the IMU's
calibration status), the sensor pre-arm checks in :data:`PREARM_CHECKS` order from
``imu`` on, the tilt trip on the very sample, and when a low battery began.
The state machine supplies ``_is_armed`` and ``_trip``.  No ROS, no clock.
"""

from __future__ import annotations

import math

from quadfloat_ros.params import SupervisorParams
from quadfloat_ros.safety.supervisor_types import (
    LIDAR_SENSORS,
    TILT,
    Bounds,
    PrearmFailure,
    SupervisorError,
    age_text,
    checked_stamp,
    seconds_to_ns,
    tilt_rad,
)

__all__ = ['SupervisorInputs']


class SupervisorInputs:
    """The newest sample of each stream, and the sensor pre-arm checks.

    :param params: the ``supervisor`` section.
    :param bounds: where the hull may be.
    """

    def __init__(self, params: SupervisorParams, bounds: Bounds) -> None:
        if not isinstance(params, SupervisorParams):
            raise SupervisorError(f'params = {params!r}: must be SupervisorParams')
        self.params = params
        self.bounds = bounds
        self._imu_timeout = seconds_to_ns(params.imu_timeout_s)
        self._lidar_timeout = seconds_to_ns(params.lidar_timeout_s)
        self._imu: tuple[int, bool, float] | None = None  # stamp, finite, tilt
        self._imu_finite_ns: int | None = None
        self._ranges: dict[str, tuple[int, float]] = {}
        self._pos: tuple[int, bool, float, float] | None = None  # stamp, valid, x, y
        self._pos_valid_ns: int | None = None
        self._clearance: float | None = None
        self._outside_since: int | None = None
        self._setpoint_ns: int | None = None
        self._boundary_ready = False
        self._imu_nonfinite = 0
        self._battery_timeout = seconds_to_ns(params.battery_timeout_s)
        self._battery: tuple[int, float, bool] | None = None  # stamp, V per cell, present
        self._battery_low_since: int | None = None
        self._calibration: tuple[int, int, int, int] | None = None

    def _is_armed(self) -> bool:
        raise NotImplementedError  # the state machine's

    def _trip(self, cause: str, stamp: int, detail: str) -> None:
        raise NotImplementedError  # the state machine's

    def imu_sample(
        self, stamp_ns: int, roll_rad: float, pitch_rad: float, finite: bool = True
    ) -> None:
        """One attitude sample (``imu/data``); trips ``tilt`` on this very sample.

        :param stamp_ns: the sample's stamp.
        :param roll_rad: roll of base_link.
        :param pitch_rad: pitch of base_link.
        :param finite: False when any field of the message was non-finite; such a
            sample (like one with a non-finite angle) is counted and otherwise ignored:
            it neither refreshes the IMU nor trips the tilt.
        """
        stamp = checked_stamp('stamp_ns', stamp_ns)
        ok = bool(finite) and math.isfinite(roll_rad) and math.isfinite(pitch_rad)
        tilt = tilt_rad(roll_rad, pitch_rad) if ok else math.nan
        if not ok:
            self._imu_nonfinite += 1
        if self._imu is None or stamp >= self._imu[0]:
            self._imu = (stamp, ok, tilt)
        if ok:
            if self._imu_finite_ns is None or stamp > self._imu_finite_ns:
                self._imu_finite_ns = stamp
            if self._is_armed() and tilt > self.params.max_tilt_rad:
                self._trip(
                    TILT,
                    stamp,
                    f'tilt {tilt:.4f} rad > supervisor.max_tilt_rad = '
                    f'{self.params.max_tilt_rad} rad',
                )

    def lidar_range(self, sensor: str, stamp_ns: int, range_m: float) -> None:
        """One range of a LiDAR (``lidar/front/range`` or ``lidar/left/range``).

        Used by the pre-arm check only (fresh and finite); ``+inf``/``-inf`` (REP 117:
        beyond the maximum / below the minimum range) count as not finite.

        :param sensor: ``'front'`` or ``'left'``.
        :raises SupervisorError: an unknown sensor name.
        """
        if sensor not in LIDAR_SENSORS:
            raise SupervisorError(
                f'sensor = {sensor!r}: must be one of {", ".join(LIDAR_SENSORS)}'
            )
        stamp = checked_stamp('stamp_ns', stamp_ns)
        held = self._ranges.get(sensor)
        if held is None or stamp >= held[0]:
            self._ranges[sensor] = (stamp, float(range_m))

    def position_sample(self, stamp_ns: int, x_m: float, y_m: float, valid: bool) -> None:
        """One LiDAR position (``lidar/pose``).

        :param valid: the driver measured at least one axis (its covariance is below
            the 'not measured' variance on x or y, as the controller reads it); an
            invalid or non-finite position does not refresh the LiDAR and leaves the
            bounds verdict as it was.
        """
        stamp = checked_stamp('stamp_ns', stamp_ns)
        ok = bool(valid) and math.isfinite(x_m) and math.isfinite(y_m)
        if self._pos is None or stamp >= self._pos[0]:
            self._pos = (stamp, ok, float(x_m), float(y_m))
        if not ok or (self._pos_valid_ns is not None and stamp < self._pos_valid_ns):
            return  # an older valid sample arriving late says nothing new
        self._pos_valid_ns = stamp
        self._clearance = self.bounds.clearance_m(x_m, y_m)
        if self._clearance < -self.params.bounds_margin_m:
            if self._outside_since is None:
                self._outside_since = stamp
        else:
            self._outside_since = None

    def setpoint_sample(self, stamp_ns: int) -> None:
        """A setpoint exists from ``stamp_ns`` on (``setpoint``; open loop: ``cmd_wrench``
        of the scenario node, whose wrench is the reference there)."""
        stamp = checked_stamp('stamp_ns', stamp_ns)
        if self._setpoint_ns is None or stamp < self._setpoint_ns:
            self._setpoint_ns = stamp

    def battery_sample(self, stamp_ns: int, voltage_v: float, present: bool = True) -> None:
        """One battery reading (``battery``, sensor_msgs/BatteryState).

        From then on the battery pre-arm check applies (as it does from the start with
        ``supervisor.battery_required``); a run of readings below
        ``min_cell_voltage_v`` per cell is timed from its first for the ``battery_low``
        failsafe.  A non-finite voltage counts as no reading.

        :param voltage_v: the pack's voltage.
        :param present: the ESC power is present (``BatteryState.present``).
        """
        stamp = checked_stamp('stamp_ns', stamp_ns)
        try:
            volts = float(voltage_v)
        except (TypeError, ValueError):
            volts = math.nan
        if not math.isfinite(volts):
            return
        if self._battery is not None and stamp < self._battery[0]:
            return  # an older reading arriving late says nothing new
        per_cell = volts / self.params.battery_cells
        self._battery = (stamp, per_cell, bool(present))
        if per_cell < self.params.min_cell_voltage_v:
            if self._battery_low_since is None:
                self._battery_low_since = stamp
        else:
            self._battery_low_since = None

    def imu_calibration(self, system: int, gyro: int, accel: int, mag: int) -> None:
        """The BNO055's calibration levels (0..3 each; the bridge's ``imu/calibration``).

        From then on the calibration pre-arm check applies (as it does from the start
        with ``supervisor.imu_calibration_required``).

        :raises SupervisorError: a level that is not an integer 0..3.
        """
        levels = (system, gyro, accel, mag)
        for name, level in zip(('system', 'gyro', 'accel', 'mag'), levels):
            if isinstance(level, bool) or not isinstance(level, int) or not 0 <= level <= 3:
                raise SupervisorError(f'{name} calibration = {level!r}: must be 0..3')
        self._calibration = (int(system), int(gyro), int(accel), int(mag))

    def set_boundary_ready(self, ready: bool) -> None:
        """Whether the plant or the bridge reports it takes commands (pre-arm only)."""
        self._boundary_ready = bool(ready)

    @property
    def boundary_ready(self) -> bool:
        """What the plant or the bridge last said on ``boundary/ready``."""
        return self._boundary_ready

    def _sensor_failure(self, now: int) -> PrearmFailure | None:
        """The first failing sensor, position, setpoint or boundary check at ``now``
        (:data:`PREARM_CHECKS` from ``imu`` on); ``None`` when every one passes."""
        p = self.params
        if self._imu is None:
            return PrearmFailure('imu', 'IMU: no sample yet')
        stamp, finite, tilt = self._imu
        if not finite:
            return PrearmFailure('imu', 'IMU: the newest sample is not finite')
        if now - stamp > self._imu_timeout:
            return PrearmFailure(
                'imu',
                age_text('IMU: no sample', now - stamp, 'imu_timeout_s', p.imu_timeout_s),
            )
        calibration = self._calibration_failure()
        if calibration is not None:
            return calibration
        if tilt > p.arm_max_tilt_rad:
            return PrearmFailure(
                'attitude',
                f'attitude: tilt {tilt:.4f} rad > '
                f'supervisor.arm_max_tilt_rad = '
                f'{p.arm_max_tilt_rad} rad',
            )
        for sensor in LIDAR_SENSORS:
            check, name = f'lidar_{sensor}', f'LiDAR {sensor}'
            held = self._ranges.get(sensor)
            if held is None:
                return PrearmFailure(check, f'{name}: no range yet')
            if now - held[0] > self._lidar_timeout:
                return PrearmFailure(
                    check,
                    age_text(
                        f'{name}: no range', now - held[0], 'lidar_timeout_s', p.lidar_timeout_s
                    ),
                )
            if not math.isfinite(held[1]):
                return PrearmFailure(
                    check,
                    f'{name}: range {held[1]} is not finite (REP 117:'
                    ' +inf beyond the maximum, -inf below the minimum)',
                )
        if self._pos is None:
            return PrearmFailure('position', 'position: no LiDAR position yet')
        if not self._pos[1]:
            return PrearmFailure('position', 'position: the newest LiDAR position is not valid')
        assert self._pos_valid_ns is not None and self._clearance is not None
        if now - self._pos_valid_ns > self._lidar_timeout:
            return PrearmFailure(
                'position',
                age_text(
                    'position: no valid LiDAR position',
                    now - self._pos_valid_ns,
                    'lidar_timeout_s',
                    p.lidar_timeout_s,
                ),
            )
        if self._clearance < 0.0:
            _, _, x, y = self._pos
            return PrearmFailure(
                'bounds',
                f'bounds: at ({x:.3f}, {y:.3f}) m the hull reaches '
                f'{-self._clearance:.3f} m past the '
                f'{self.bounds.geometry} wall',
            )
        if self._setpoint_ns is None or self._setpoint_ns > now:
            return PrearmFailure('setpoint', 'setpoint: none yet')
        if not self._boundary_ready:
            return PrearmFailure(
                'boundary', 'boundary: the plant or bridge has not reported ready'
            )
        return self._battery_failure(now)

    def _calibration_failure(self) -> PrearmFailure | None:
        p = self.params
        if self._calibration is None:
            if p.imu_calibration_required:
                return PrearmFailure(
                    'imu_calibration',
                    'IMU calibration: no status yet (supervisor.imu_calibration_required)',
                )
            return None
        levels = self._calibration
        text = 'sys {}, gyro {}, accel {}, mag {}'.format(*levels)
        for name, key, level in zip(
            ('system', 'gyro', 'accel', 'mag'),
            (
                'arm_min_system_calibration',
                'arm_min_gyro_calibration',
                'arm_min_accel_calibration',
                'arm_min_mag_calibration',
            ),
            levels,
        ):
            least = getattr(p, key)
            if level < least:
                return PrearmFailure(
                    'imu_calibration',
                    f'IMU calibration: {name} {level} < supervisor.{key} = {least} ({text})',
                )
        return None

    def _battery_failure(self, now: int) -> PrearmFailure | None:
        p = self.params
        if self._battery is None:
            if p.battery_required:
                return PrearmFailure(
                    'battery', 'battery: no reading yet (supervisor.battery_required)'
                )
            return None
        stamp, per_cell, present = self._battery
        if now - stamp > self._battery_timeout:
            return PrearmFailure(
                'battery',
                age_text(
                    'battery: no reading', now - stamp, 'battery_timeout_s', p.battery_timeout_s
                ),
            )
        if not present:
            return PrearmFailure('battery', 'battery: ESC power not present')
        if per_cell < p.arm_min_cell_voltage_v:
            return PrearmFailure(
                'battery',
                f'battery: {per_cell:.3f} V per cell ({per_cell * p.battery_cells:.2f} V over '
                f'{p.battery_cells} cells) < supervisor.arm_min_cell_voltage_v = '
                f'{p.arm_min_cell_voltage_v} V',
            )
        return None
