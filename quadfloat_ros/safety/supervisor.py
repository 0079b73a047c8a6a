# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Arming, e-stop and failsafes: what may reach the motors, as a state machine of sim time.

:class:`Supervisor` never reads a clock: every input carries its stamp and every call its
``now``, so a run replays exactly.  States, failsafes, arming checks and the wiring in the
mixer: docs/supervisor.md.  The vocabulary and results are in
:mod:`~quadfloat_ros.safety.supervisor_types` (re-exported here).  No ROS.
"""

from __future__ import annotations

from collections.abc import Sequence
import math
from types import MappingProxyType

from quadfloat_ros.params import Config, SupervisorParams
from quadfloat_ros.safety import supervisor_types
from quadfloat_ros.safety.limits import ZERO_THRUST
from quadfloat_ros.safety.supervisor_types import *  # noqa: F403 (re-exported: __all__)
from quadfloat_ros.safety.supervisor_types import (
    ARMED,
    BATTERY_LOW,
    COMMAND_INVALID,
    COMMAND_STALE,
    DISARMED,
    ESTOP,
    ESTOP_CAUSE,
    FAILSAFE,
    IMU_STALE,
    LIDAR_LOST,
    LIDAR_LOST_MOTORS_OFF,
    LIDAR_SENSORS,
    MAX_EVENTS,
    MISSION_CAUSES,
    MISSION_HOLD,
    MISSION_LEVELS,
    MISSION_RUNNING,
    MISSION_STALE,
    MISSION_STOPPED,
    MOTORS_OFF_CAUSES,
    OUT_OF_BOUNDS,
    REJECTIONS,
    TILT,
    TRIP_CAUSES,
    ArmResult,
    Bounds,
    MissionReading,
    PrearmFailure,
    SupervisorError,
    SupervisorEvent,
    SupervisorOutput,
    SupervisorStatus,
    Trip,
    age_text,
    checked_stamp,
    ns_to_seconds,
    seconds_to_ns,
    tilt_rad,
)

__all__ = ['Supervisor', *supervisor_types.__all__]


class SupervisorInputs:
    """The newest sample of each stream, and the sensor pre-arm checks.

    The base of :class:`Supervisor`, whose state machine supplies ``_is_armed`` and
    ``_trip``.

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
        self._mission_timeout = seconds_to_ns(params.mission_timeout_s)  # 0: not checked
        self._mission: MissionReading | None = None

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
        beyond the maximum / below the minimum range) count as not finite, but for
        ``+inf`` in a pipe (a ranger looking along it).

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

    def mission_status(
        self, stamp_ns: int, level: int, phase: str, cause: str = '', detail: str = ''
    ) -> None:
        """One status of the mission (``mission/status``, each control tick).

        ``MISSION_HOLD`` with its cause is shown (:meth:`status`, the ``/diagnostics``
        entry's ``hold(<cause>)``) and the motors stay on; ``MISSION_STOPPED`` trips
        ``failsafe(<cause>)`` while armed (motors off, latched) and refuses arming while
        it is the newest status; ``MISSION_RUNNING`` (running or done) is neither.  From
        the first status on, ``supervisor.mission_timeout_s`` applies (``mission_stale``).
        A hold's start and end are events (``mission_hold``, ``mission_resumed``).  An
        older status than the newest one arriving late changes nothing.

        :param stamp_ns: the status's stamp (the mission's tick); a stop trips at it.
        :param level: one of :data:`MISSION_LEVELS`.
        :param phase: the mission's phase.
        :param cause: in a hold or stopped, one of :data:`MISSION_CAUSES`.
        :param detail: the trip's detail text (the mission sends it on its trip's tick;
            the newest non-empty one of a hold or stop is kept).
        :raises SupervisorError: a level not in :data:`MISSION_LEVELS`, or a hold or
            stop without a known cause.
        """
        stamp = checked_stamp('stamp_ns', stamp_ns)
        if isinstance(level, bool) or level not in MISSION_LEVELS:
            raise SupervisorError(
                f'mission level = {level!r}: must be one of {MISSION_LEVELS} '
                '(running or done, hold, stopped)'
            )
        if level != MISSION_RUNNING and cause not in MISSION_CAUSES:
            raise SupervisorError(
                f'mission cause = {cause!r} in {phase!r}: a hold or stop must name one of '
                f'{", ".join(MISSION_CAUSES)}'
            )
        held = self._mission
        if held is not None and stamp < held.stamp_ns:
            return  # an older status arriving late says nothing new
        if level == MISSION_RUNNING:
            cause, detail = '', ''
        elif not detail and held is not None and (held.level, held.cause) == (level, cause):
            detail = held.detail
        reading = MissionReading(stamp, int(level), str(phase), cause, str(detail))
        self._mission = reading
        if level == MISSION_STOPPED:
            if self._is_armed():
                self._trip(cause, stamp, detail or f'the mission stopped ({phase})')
            return
        was_held = held if held is not None and held.level == MISSION_HOLD else None
        if level == MISSION_HOLD and (was_held is None or was_held.cause != cause):
            self._event(
                stamp,
                'mission_hold',
                cause,
                f'mission {reading.label}: motors on' + (f': {detail}' if detail else ''),
            )
        elif level == MISSION_RUNNING and was_held is not None:
            self._event(
                stamp,
                'mission_resumed',
                was_held.cause,
                f'mission {phase} again after hold({was_held.cause})',
            )

    def _event(self, stamp: int, kind: str, cause: str, message: str) -> None:
        raise NotImplementedError  # the state machine's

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
            # In a pipe a ranger looking along it sees nothing within range (+inf, REP
            # 117): a live reading; in the pool every beam meets the wall, so +inf there
            # (and -inf or NaN anywhere) is a sensor that cannot be trusted yet.
            along_a_pipe = held[1] == math.inf and self.bounds.geometry == 'pipe'
            if not math.isfinite(held[1]) and not along_a_pipe:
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
        return self._battery_failure(now) or self._mission_failure(now)

    def _mission_failure(self, now: int) -> PrearmFailure | None:
        mission = self._mission
        if mission is None:
            return None
        if mission.level == MISSION_STOPPED:
            return PrearmFailure(
                'mission',
                f'mission: {mission.label}: {mission.detail or "stopped"}: '
                'start the mission again',
            )
        if self._mission_timeout and now - mission.stamp_ns > self._mission_timeout:
            return PrearmFailure(
                'mission',
                age_text(
                    'mission: no status',
                    now - mission.stamp_ns,
                    'mission_timeout_s',
                    self.params.mission_timeout_s,
                ),
            )
        return None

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


class Supervisor(SupervisorInputs):
    """Arming, e-stop and failsafes of one vehicle; see the module docstring.

    Feed it every input as it arrives (:meth:`imu_sample`, :meth:`lidar_range`,
    :meth:`position_sample`, :meth:`setpoint_sample`, :meth:`set_boundary_ready`), pass
    every command through :meth:`filter_thrust` (and the wrench through
    :meth:`gate_wrench`), and call :meth:`step` on a timer so timeouts trip even when no
    command comes.  Not thread-safe: call it from one thread (the node's executor).

    :param params: the ``supervisor`` section.
    :param bounds: where the hull may be.
    """

    def __init__(self, params: SupervisorParams, bounds: Bounds) -> None:
        super().__init__(params, bounds)
        self._lidar_off_timeout = seconds_to_ns(params.lidar_motors_off_timeout_s)
        self._bounds_timeout = seconds_to_ns(params.bounds_timeout_s)
        self._command_timeout = seconds_to_ns(params.command_timeout_s)
        self._battery_low_hold = seconds_to_ns(params.battery_low_hold_s)

        self._now: int | None = None
        self._state = DISARMED
        self._cause: str | None = None
        self._tripped: dict[str, int] = {}  # cause -> stamp, since the arming
        self._armed_since: int | None = None
        self._auto_arm_pending = bool(params.auto_arm)

        self._trips = dict.fromkeys(TRIP_CAUSES, 0)
        self._rejections = dict.fromkeys(REJECTIONS, 0)
        self._rejecting: str | None = None
        self._passed = 0
        self._arm_refusals = 0
        self._time_regressions = 0
        self._last_trip: Trip | None = None
        self._state_trip: Trip | None = None
        self._events: list[SupervisorEvent] = []
        self._events_dropped = 0

    @classmethod
    def from_config(cls, config: Config) -> Supervisor:
        """A supervisor with ``config.supervisor`` and the environment's bounds."""
        return cls(config.supervisor, Bounds.from_config(config))

    # ----------------------------------------------------------------------------------
    # Requests
    # ----------------------------------------------------------------------------------

    def request_arm(self, now_ns: int) -> ArmResult:
        """Arm if every pre-arm check passes (the ``arm`` service with ``data: true``).

        :return: accepted and why; a refusal names the failing check.
        """
        now = self.step(now_ns)
        if self._state == ARMED:
            return ArmResult(True, 'already armed')
        failure = self.prearm_failure(now)
        if failure is not None:
            self._arm_refusals += 1
            reason = f'arming refused: {failure.reason}'
            self._event(now, 'arm_refused', '', reason)
            return ArmResult(False, reason, failure.check)
        self._arm(now, 'on request')
        return ArmResult(True, 'armed')

    def disarm(self, now_ns: int) -> ArmResult:
        """Disarm (the ``arm`` service with ``data: false``): always accepted.

        Clears a latched failsafe; an e-stop stays latched.  Ends auto-arm.
        """
        now = self.step(now_ns)
        self._auto_arm_pending = False
        if self._state == ESTOP:
            return ArmResult(True, 'disarmed; the e-stop stays latched until reset_estop')
        if self._state == DISARMED:
            return ArmResult(True, 'already disarmed')
        was = self._label()
        self._set_state(DISARMED, None)
        self._event(now, 'disarmed', '', f'disarmed (was {was})')
        return ArmResult(True, 'disarmed')

    def estop(self, now_ns: int) -> ArmResult:
        """E-stop (the ``estop`` service): zero thrust from now on, latched; always accepted.

        The very next :meth:`filter_thrust` returns zero.  Ends auto-arm.
        """
        now = self.step(now_ns)
        self._auto_arm_pending = False
        if self._state != ESTOP:
            was = self._label()
            self._set_state(ESTOP, None)
            self._record_trip(ESTOP_CAUSE, now, f'e-stop requested (was {was})')
            self._state_trip = self._last_trip
            self._event(
                now,
                'trip',
                ESTOP_CAUSE,
                f'estop: motors off, latched until reset_estop (was {was})',
            )
        return ArmResult(True, 'e-stop: motors off; latched until reset_estop and a re-arm')

    def reset_estop(self, now_ns: int) -> ArmResult:
        """Release a latched e-stop (the ``reset_estop`` service): the vehicle is then
        disarmed; arming is a separate request.

        :return: refused when no e-stop is latched.
        """
        now = self.step(now_ns)
        if self._state != ESTOP:
            return ArmResult(False, f'no e-stop latched (state {self._label()})')
        self._set_state(DISARMED, None)
        self._event(now, 'estop_reset', ESTOP_CAUSE, 'e-stop reset: disarmed; arm to run')
        return ArmResult(True, 'e-stop reset: disarmed; arm to run')

    # ----------------------------------------------------------------------------------
    # Evaluation and commands
    # ----------------------------------------------------------------------------------

    def step(self, now_ns: int) -> int:
        """Evaluate the timeouts at ``now_ns``, and auto-arm when due.

        Idempotent for the same ``now``.  Call it on every tick (a timer) so an input
        that stops trips even without commands; every other method calls it first.

        :param now_ns: sim time now.
        :return: the time evaluated (``now_ns``, or the newest seen if it was older).
        """
        now = self._advance(now_ns)
        if self._is_armed():
            p = self.params
            imu_age = now - self._imu_finite_ns if self._imu_finite_ns is not None else None
            if imu_age is None or imu_age > self._imu_timeout:
                self._trip(
                    IMU_STALE,
                    now,
                    age_text('no finite IMU sample', imu_age, 'imu_timeout_s', p.imu_timeout_s),
                )
            pos_age = now - self._pos_valid_ns if self._pos_valid_ns is not None else None
            if pos_age is None or pos_age > self._lidar_timeout:
                self._trip(
                    LIDAR_LOST,
                    now,
                    age_text(
                        'no valid LiDAR position', pos_age, 'lidar_timeout_s', p.lidar_timeout_s
                    ),
                )
            elif LIDAR_LOST in self._tripped and self._cause == LIDAR_LOST:
                del self._tripped[LIDAR_LOST]
                self._set_state(ARMED, None)
                self._event(
                    now,
                    'recovered',
                    LIDAR_LOST,
                    f'armed: valid LiDAR position again ({ns_to_seconds(pos_age):.3f} s old): '
                    'position loop back on',
                )
            if pos_age is None or pos_age > self._lidar_off_timeout:
                self._trip(
                    LIDAR_LOST_MOTORS_OFF,
                    now,
                    age_text(
                        'no valid LiDAR position',
                        pos_age,
                        'lidar_motors_off_timeout_s',
                        p.lidar_motors_off_timeout_s,
                    ),
                )
            if (
                self._outside_since is not None
                and now - self._outside_since >= self._bounds_timeout
            ):
                assert self._clearance is not None and self._pos is not None
                self._trip(
                    OUT_OF_BOUNDS,
                    now,
                    (
                        f'the hull reaches {-self._clearance:.3f} m past the '
                        f'{self.bounds.geometry} wall (supervisor.bounds_margin_m = '
                        f'{p.bounds_margin_m} m) for '
                        f'{ns_to_seconds(now - self._outside_since):.3f} s '
                        f'(supervisor.bounds_timeout_s = {p.bounds_timeout_s} s)'
                    ),
                )
            low_since = self._battery_low_since
            if low_since is not None and now - low_since >= self._battery_low_hold:
                assert self._battery is not None
                per_cell = self._battery[1]
                self._trip(
                    BATTERY_LOW,
                    now,
                    (
                        f'battery {per_cell:.3f} V per cell ({per_cell * p.battery_cells:.2f} V '
                        f'over {p.battery_cells} cells) < supervisor.min_cell_voltage_v = '
                        f'{p.min_cell_voltage_v} V for {ns_to_seconds(now - low_since):.3f} s '
                        f'(supervisor.battery_low_hold_s = {p.battery_low_hold_s} s)'
                    ),
                )
            mission = self._mission
            if (
                mission is not None
                and self._mission_timeout
                and now - mission.stamp_ns > self._mission_timeout
            ):
                self._trip(
                    MISSION_STALE,
                    now,
                    age_text(
                        'no mission/status',
                        now - mission.stamp_ns,
                        'mission_timeout_s',
                        p.mission_timeout_s,
                    ),
                )
        elif self._state == DISARMED and self._auto_arm_pending:
            if self._battery is not None or self._calibration is not None:
                # A real vehicle reports its battery or its IMU's calibration (a bridge
                # the graph does not know of, e.g. on another computer): never auto-armed.
                self._auto_arm_pending = False
                self._event(
                    now,
                    'auto_arm_off',
                    '',
                    'auto-arm off: a vehicle reports its battery or IMU calibration: '
                    'arm with the arm service',
                )
            elif self.prearm_failure(now) is None:
                self._arm(now, 'auto-arm: the pre-arm checks pass')
        return now

    def gate_wrench(
        self, now_ns: int, wrench: Sequence[float]
    ) -> tuple[float, float, float, float]:
        """The wrench the mixer should allocate: roll and pitch torque zero while no
        valid position is fresh (the position loop off), as the controller does itself
        after ``controller.sensor_timeout_s``.

        :param wrench: (T_tot, tau_phi, tau_theta, tau_psi).
        :return: the same, or ``(T_tot, 0, 0, tau_psi)``; the values are not checked
            (:func:`~quadfloat_ros.safety.limits.check_wrench` does that).
        """
        now = self.step(now_ns)
        thrust, roll, pitch, yaw = (float(v) for v in wrench)
        if not self._position_fresh(now):
            return (thrust, 0.0, 0.0, yaw)
        return (thrust, roll, pitch, yaw)

    def filter_thrust(
        self, now_ns: int, stamp_ns: int, thrusts_n: Sequence[float]
    ) -> SupervisorOutput:
        """The thrusts to send for one mixer command: unchanged only when the motors
        are enabled and the command is valid and fresh, else zero.

        :param now_ns: sim time now.
        :param stamp_ns: the command's stamp (the sample it answers).
        :param thrusts_n: motor_1 .. motor_4 in N (the boundary clamps the range).
        """
        now = self.step(now_ns)
        stamp = checked_stamp('stamp_ns', stamp_ns)
        rejected: str | None = None
        values: tuple[float, ...] = ()
        try:
            values = tuple(float(v) for v in thrusts_n)
        except (TypeError, ValueError):
            detail = f'thrusts {thrusts_n!r} are not numbers'
            rejected = COMMAND_INVALID
        if rejected is None:
            if len(values) != len(ZERO_THRUST):
                rejected, detail = (
                    COMMAND_INVALID,
                    (f'{len(values)} thrusts, expected {len(ZERO_THRUST)}'),
                )
            elif not all(math.isfinite(v) for v in values):
                rejected, detail = COMMAND_INVALID, f'thrusts {list(values)} not finite'
            elif now - stamp > self._command_timeout:
                rejected, detail = (
                    COMMAND_STALE,
                    (
                        f'command {ns_to_seconds(now - stamp):.3f} s old '
                        '(supervisor.command_timeout_s = '
                        f'{self.params.command_timeout_s} s)'
                    ),
                )
        if rejected is not None:
            self._rejections[rejected] += 1
            if self._rejecting != rejected:
                self._event(
                    now,
                    'command_rejected',
                    rejected,
                    f'{rejected}: {detail}: zero thrust (further ones counted)',
                )
            self._rejecting = rejected
        else:
            self._rejecting = None
        motors = self._motors_enabled()
        if motors and rejected is None:
            self._passed += 1
            out = (values[0], values[1], values[2], values[3])
        else:
            out = ZERO_THRUST
        return SupervisorOutput(
            thrusts_n=out,
            motors_enabled=motors,
            position_loop_enabled=self._position_fresh(now),
            state=self._state,
            cause=self._cause,
            rejected=rejected,
        )

    # ----------------------------------------------------------------------------------
    # Reading
    # ----------------------------------------------------------------------------------

    @property
    def state(self) -> str:
        """One of :data:`STATES`."""
        return self._state

    @property
    def cause(self) -> str | None:
        """The failsafe's cause (``None`` unless the state is ``failsafe``)."""
        return self._cause

    @property
    def motors_enabled(self) -> bool:
        """Thrust may flow: armed, or in ``failsafe(lidar_lost)``."""
        return self._motors_enabled()

    def prearm_failure(self, now_ns: int) -> PrearmFailure | None:
        """The first failing pre-arm check at ``now_ns`` (:data:`PREARM_CHECKS` order).

        Does not change the state and does not advance time.

        :return: ``None`` when every check passes.
        """
        now = checked_stamp('now_ns', now_ns)
        if self._state == ESTOP:
            return PrearmFailure('estop', 'e-stop latched: reset it (reset_estop), then arm')
        if self._state == FAILSAFE:
            return PrearmFailure('failsafe', f'{self._label()} latched: disarm, then arm')
        return self._sensor_failure(now)

    def status(self) -> SupervisorStatus:
        """A snapshot at the newest ``now`` seen (the pre-arm verdict included)."""
        now = self._now
        if now is None:
            prearm: PrearmFailure | None = PrearmFailure('clock', 'clock: no sim time yet')
        else:
            prearm = self.prearm_failure(now)
        return SupervisorStatus(
            stamp_ns=now,
            state=self._state,
            cause=self._cause,
            motors_enabled=self._motors_enabled(),
            position_loop_enabled=now is not None and self._position_fresh(now),
            armed_since_ns=self._armed_since,
            state_trip=self._state_trip,
            last_trip=self._last_trip,
            trips=MappingProxyType(dict(self._trips)),
            commands_passed=self._passed,
            commands_rejected=MappingProxyType(dict(self._rejections)),
            arm_refusals=self._arm_refusals,
            imu_nonfinite=self._imu_nonfinite,
            prearm=prearm,
            events_dropped=self._events_dropped,
            time_regressions=self._time_regressions,
            battery_cell_voltage_v=None if self._battery is None else self._battery[1],
            imu_calibration=self._calibration,
            mission=self._mission,
        )

    def pop_events(self) -> tuple[SupervisorEvent, ...]:
        """The events since the last call, oldest first (each one is returned once)."""
        events, self._events = tuple(self._events), []
        return events

    # ----------------------------------------------------------------------------------
    # Internals
    # ----------------------------------------------------------------------------------

    def _advance(self, now_ns: int) -> int:
        now = checked_stamp('now_ns', now_ns)
        if self._now is not None and now < self._now:
            self._time_regressions += 1
            return self._now
        self._now = now
        return now

    def _is_armed(self) -> bool:
        return self._state in (ARMED, FAILSAFE)

    def _motors_enabled(self) -> bool:
        return self._state == ARMED or (self._state == FAILSAFE and self._cause == LIDAR_LOST)

    def _position_fresh(self, now: int) -> bool:
        return self._pos_valid_ns is not None and now - self._pos_valid_ns <= self._lidar_timeout

    def _label(self) -> str:
        return f'{self._state}({self._cause})' if self._state == FAILSAFE else self._state

    def _set_state(self, state: str, cause: str | None) -> None:
        self._state, self._cause = state, cause
        if state in (DISARMED, ARMED):
            self._state_trip = None
        if state in (DISARMED, ESTOP):  # an arming ends: its trips are forgotten
            self._tripped = {}
            self._armed_since = None

    def _arm(self, now: int, how: str) -> None:
        self._auto_arm_pending = False
        self._state, self._cause, self._tripped = ARMED, None, {}
        self._state_trip = None
        self._armed_since = now
        self._rejecting = None
        self._event(now, 'armed', '', f'armed ({how})')

    def _record_trip(self, cause: str, stamp: int, detail: str) -> None:
        self._trips[cause] += 1
        self._last_trip = Trip(cause, stamp, detail)

    def _trip(self, cause: str, stamp: int, detail: str) -> None:
        if cause in self._tripped:
            return
        self._tripped[cause] = stamp
        self._record_trip(cause, stamp, detail)
        motors_off = cause in MOTORS_OFF_CAUSES
        if self._state == ARMED or (motors_off and self._cause == LIDAR_LOST):
            self._state, self._cause = FAILSAFE, cause
            self._state_trip = self._last_trip
        reaction = (
            'motors off' if motors_off else 'position loop off (attitude level, heading held)'
        )
        self._event(stamp, 'trip', cause, f'failsafe({cause}): {reaction}: {detail}')

    def _event(self, stamp: int, kind: str, cause: str, message: str) -> None:
        if len(self._events) >= MAX_EVENTS:
            del self._events[0]
            self._events_dropped += 1
        self._events.append(SupervisorEvent(stamp, kind, cause, message))
