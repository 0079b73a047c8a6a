# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The supervisor's vocabulary: states, causes, checks, the bounds and the results.

Split from :mod:`quadfloat_ros.safety.supervisor` (which re-exports every name here):
the constants of the state machine, :func:`tilt_rad`, :class:`Bounds` and the frozen
results :class:`ArmResult`, :class:`Trip`, :class:`SupervisorEvent`,
:class:`SupervisorOutput`, :class:`SupervisorStatus`.  No ROS, no clock.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass
import math
import numbers

from quadfloat_ros.model.environment import Environment
from quadfloat_ros.params import Config
from quadfloat_ros.safety.errors import SupervisorError
from quadfloat_ros.sim.schedule import NS_PER_S

__all__ = [
    'SupervisorError',
    'Bounds',
    'ArmResult',
    'PrearmFailure',
    'Trip',
    'SupervisorEvent',
    'SupervisorOutput',
    'SupervisorStatus',
    'tilt_rad',
    'tilt_from_quaternion',
    'DISARMED',
    'ARMED',
    'FAILSAFE',
    'ESTOP',
    'STATES',
    'TILT',
    'IMU_STALE',
    'LIDAR_LOST',
    'LIDAR_LOST_MOTORS_OFF',
    'OUT_OF_BOUNDS',
    'BATTERY_LOW',
    'MISSION_LATERAL_DEVIATION',
    'MISSION_WALL_CONTACT',
    'MISSION_ALONG_UNCERTAINTY',
    'MISSION_CAUSES',
    'MISSION_STALE',
    'MISSION_RUNNING',
    'MISSION_HOLD',
    'MISSION_STOPPED',
    'MISSION_LEVELS',
    'MissionReading',
    'ESTOP_CAUSE',
    'FAILSAFE_CAUSES',
    'MOTORS_OFF_CAUSES',
    'TRIP_CAUSES',
    'COMMAND_INVALID',
    'COMMAND_STALE',
    'REJECTIONS',
    'LIDAR_SENSORS',
    'PREARM_CHECKS',
    'EVENT_KINDS',
    'MAX_EVENTS',
    'NS_PER_S',
]

DISARMED = 'disarmed'
ARMED = 'armed'
FAILSAFE = 'failsafe'
ESTOP = 'estop'
#: Every state, in the order of the state diagram.
STATES = (DISARMED, ARMED, FAILSAFE, ESTOP)

TILT = 'tilt'
IMU_STALE = 'imu_stale'
LIDAR_LOST = 'lidar_lost'
LIDAR_LOST_MOTORS_OFF = 'lidar_lost_motors_off'
OUT_OF_BOUNDS = 'out_of_bounds'
BATTERY_LOW = 'battery_low'
#: The mission's failsafes (``mission/status``, :mod:`quadfloat_ros.mission.logic`):
#: named here, the supervisor's vocabulary, so both sides spell them once.
MISSION_LATERAL_DEVIATION = 'mission_lateral_deviation'
MISSION_WALL_CONTACT = 'mission_wall_contact'
MISSION_ALONG_UNCERTAINTY = 'mission_along_uncertainty'
MISSION_CAUSES = (MISSION_LATERAL_DEVIATION, MISSION_WALL_CONTACT, MISSION_ALONG_UNCERTAINTY)
#: No ``mission/status`` for ``supervisor.mission_timeout_s`` once one came.
MISSION_STALE = 'mission_stale'
#: A mission status's level (its ``DiagnosticStatus`` level): running or done, in
#: ``hold``, ``stopped``.
MISSION_RUNNING = 0
MISSION_HOLD = 1
MISSION_STOPPED = 2
MISSION_LEVELS = (MISSION_RUNNING, MISSION_HOLD, MISSION_STOPPED)
#: The e-stop, as the cause of a trip (counted and reported with the failsafes).
ESTOP_CAUSE = 'estop'
#: Causes of ``failsafe(cause)``.
FAILSAFE_CAUSES = (
    TILT,
    IMU_STALE,
    LIDAR_LOST,
    LIDAR_LOST_MOTORS_OFF,
    OUT_OF_BOUNDS,
    BATTERY_LOW,
    *MISSION_CAUSES,
    MISSION_STALE,
)
#: Failsafe causes that turn the motors off (all but ``lidar_lost``); they latch.
MOTORS_OFF_CAUSES = (
    TILT,
    IMU_STALE,
    LIDAR_LOST_MOTORS_OFF,
    OUT_OF_BOUNDS,
    BATTERY_LOW,
    *MISSION_CAUSES,
    MISSION_STALE,
)
#: Keys of the trip counters.
TRIP_CAUSES = FAILSAFE_CAUSES + (ESTOP_CAUSE,)

COMMAND_INVALID = 'command_invalid'
COMMAND_STALE = 'command_stale'
#: Why a single command was zeroed (keys of the rejection counters).
REJECTIONS = (COMMAND_INVALID, COMMAND_STALE)

#: The two rangers, as :meth:`Supervisor.lidar_range` names them.
LIDAR_SENSORS = ('front', 'left')
#: Pre-arm checks, in the order they are tried (``PrearmFailure.check``); 'clock' fails
#: only in :meth:`Supervisor.status` before the first ``now``.
PREARM_CHECKS = (
    'clock',
    'estop',
    'failsafe',
    'imu',
    'imu_calibration',
    'attitude',
    'lidar_front',
    'lidar_left',
    'position',
    'bounds',
    'setpoint',
    'boundary',
    'battery',
    'mission',
)
#: Kinds of :class:`SupervisorEvent`.
EVENT_KINDS = (
    'armed',
    'disarmed',
    'arm_refused',
    'trip',
    'recovered',
    'estop_reset',
    'command_rejected',
    'auto_arm_off',
    'mission_hold',
    'mission_resumed',
)
#: Events kept when nobody takes them (:meth:`Supervisor.pop_events`); older ones are
#: dropped and counted.
MAX_EVENTS = 1000


def tilt_rad(roll_rad: float, pitch_rad: float) -> float:
    """Angle between body z and world z, ``acos(cos roll cos pitch)``, in rad.

    Computed as ``atan2(horizontal, vertical)`` of body z in the world frame, which is
    exact near 0 (``acos`` is not) and independent of yaw.

    :param roll_rad: roll phi (ZYX Euler angles, REP 103).
    :param pitch_rad: pitch theta.
    :return: tilt in [0, pi].
    """
    cr, sr = math.cos(roll_rad), math.sin(roll_rad)
    cp, sp = math.cos(pitch_rad), math.sin(pitch_rad)
    return math.atan2(math.sqrt(sp * sp * cr * cr + sr * sr), cp * cr)


def tilt_from_quaternion(x: float, y: float, z: float, w: float) -> float:
    """Tilt of an orientation quaternion (odom <- base_link, x y z w), in rad.

    Body z in the world is ``(2(xz + wy), 2(yz - wx), w^2 + z^2 - x^2 - y^2)`` times
    the squared norm, so the quaternion need not be normalised.

    :return: tilt in [0, pi], as :func:`tilt_rad` of its roll and pitch.
    """
    horizontal = 2.0 * math.sqrt((x * x + y * y) * (z * z + w * w))
    return math.atan2(horizontal, (w * w + z * z) - (x * x + y * y))


class Bounds:
    """Where the hull may be: inside the pool or pipe wall at the waterline.

    The hull is the circle of ``hull_radius_m`` about base_link seen from above
    (``vehicle.hull_radius_m``); the wall is :class:`~quadfloat_ros.model.environment.
    Environment`'s: the pool circle, or the pipe's water surface (half-width
    ``water_half_width_m`` about the axis, endless along odom x).

    :param environment: the pool or pipe.
    :param hull_radius_m: plan-view radius of the vehicle.
    :raises SupervisorError: a hull radius that is not a positive number.
    """

    def __init__(self, environment: Environment, hull_radius_m: float) -> None:
        if not (
            isinstance(hull_radius_m, (int, float))
            and math.isfinite(hull_radius_m)
            and hull_radius_m > 0.0
        ):
            raise SupervisorError(f'hull_radius_m = {hull_radius_m!r}: must be > 0 m')
        self._env = environment
        self.hull_radius_m = float(hull_radius_m)

    @classmethod
    def from_config(cls, config: Config) -> Bounds:
        """Bounds of ``config.environment`` for ``config.vehicle.hull_radius_m``."""
        return cls(Environment(config.environment), config.vehicle.hull_radius_m)

    @property
    def geometry(self) -> str:
        """'pool' or 'pipe'."""
        return self._env.geometry

    def clearance_m(self, x_m: float, y_m: float) -> float:
        """Distance from the hull's edge to the wall, in m: negative past the wall.

        :param x_m: base_link x in odom.
        :param y_m: base_link y in odom.
        :return: pool: ``R - |(x, y) - centre| - r_hull``; pipe:
            ``half_width - |y - y_axis| - r_hull``.
        """
        env = self._env
        if env.geometry == 'pool':
            return (
                env.radius_m
                - math.hypot(x_m - env.centre_x_m, y_m - env.centre_y_m)
                - self.hull_radius_m
            )
        return env.water_half_width_m - abs(y_m - env.centre_y_m) - self.hull_radius_m


@dataclass(frozen=True)
class PrearmFailure:
    """The first pre-arm check that fails: its name (:data:`PREARM_CHECKS`) and why."""

    check: str
    reason: str


@dataclass(frozen=True)
class ArmResult:
    """Answer to an arm, disarm, e-stop or reset request.

    Unpacks as ``accepted, reason = supervisor.request_arm(now)`` (the ``std_srvs``
    response's ``success`` and ``message``); ``check`` names the refusing pre-arm check
    (:data:`PREARM_CHECKS`), ``''`` otherwise.
    """

    accepted: bool
    reason: str
    check: str = ''

    def __iter__(self) -> Iterator[object]:
        return iter((self.accepted, self.reason))


@dataclass(frozen=True)
class Trip:
    """One trip: its cause (:data:`TRIP_CAUSES`), when (sim ns) and the measured value."""

    cause: str
    stamp_ns: int
    detail: str


@dataclass(frozen=True)
class MissionReading:
    """The newest ``mission/status`` (:meth:`Supervisor.mission_status`).

    :ivar stamp_ns: its stamp (the mission's tick).
    :ivar level: :data:`MISSION_RUNNING`, :data:`MISSION_HOLD` or :data:`MISSION_STOPPED`.
    :ivar phase: the mission's phase (``mission.logic.PHASES``).
    :ivar cause: in a hold or stopped, one of :data:`MISSION_CAUSES`; else ``''``.
    :ivar detail: the trip's detail text: the newest non-empty one of this hold or stop
        (the mission sends it on the tick of its trip), else ``''``.
    """

    stamp_ns: int
    level: int
    phase: str
    cause: str
    detail: str

    @property
    def label(self) -> str:
        """``ok`` (running or done), ``hold(<cause>)`` or ``stopped(<cause>)``."""
        if self.level == MISSION_HOLD:
            return f'hold({self.cause})'
        if self.level == MISSION_STOPPED:
            return f'stopped({self.cause})'
        return 'ok'


@dataclass(frozen=True)
class SupervisorEvent:
    """Something to log once: kind (:data:`EVENT_KINDS`), cause (or ``''``), message."""

    stamp_ns: int
    kind: str
    cause: str
    message: str


@dataclass(frozen=True)
class SupervisorOutput:
    """What :meth:`Supervisor.filter_thrust` lets through, and why.

    :ivar thrusts_n: motor_1 .. motor_4 in N, to publish on ``motors/thrust_cmd``.
    :ivar motors_enabled: armed (or in ``failsafe(lidar_lost)``): thrust may flow.
    :ivar position_loop_enabled: a valid position is fresh: roll and pitch torque may
        be sent (see :meth:`Supervisor.gate_wrench`).
    :ivar state: one of :data:`STATES`.
    :ivar cause: the failsafe's cause, else ``None``.
    :ivar rejected: :data:`REJECTIONS` entry when this command itself was zeroed.
    """

    thrusts_n: tuple[float, float, float, float]
    motors_enabled: bool
    position_loop_enabled: bool
    state: str
    cause: str | None
    rejected: str | None


@dataclass(frozen=True)
class SupervisorStatus:
    """A snapshot for the state topic and ``/diagnostics``.

    :ivar stamp_ns: the newest ``now`` seen (``None`` before the first).
    :ivar state: one of :data:`STATES`; ``label`` adds the cause.
    :ivar cause: the failsafe's cause, else ``None``.
    :ivar motors_enabled: thrust may flow.
    :ivar position_loop_enabled: a valid position is fresh.
    :ivar armed_since_ns: when the current arming began (``None`` when not armed).
    :ivar state_trip: the trip that put the vehicle in its ``failsafe`` or ``estop``
        state, else ``None``.
    :ivar last_trip: the newest trip (kept across disarms), else ``None``.
    :ivar trips: trip counts by :data:`TRIP_CAUSES`.
    :ivar commands_passed: commands sent on unchanged.
    :ivar commands_rejected: zeroed commands by :data:`REJECTIONS`.
    :ivar arm_refusals: refused arm requests (auto-arm attempts are not counted).
    :ivar imu_nonfinite: IMU samples with a non-finite value (ignored).
    :ivar prearm: the first failing pre-arm check at ``stamp_ns``, ``None`` when all pass.
    :ivar events_dropped: events lost because nobody took them.
    :ivar time_regressions: calls whose ``now`` was older than one seen before.
    :ivar battery_cell_voltage_v: the newest battery reading per cell, else ``None``.
    :ivar imu_calibration: the newest BNO055 calibration levels (system, gyro, accel,
        mag), else ``None``.
    :ivar mission: the newest mission status, else ``None`` (no mission seen).
    """

    stamp_ns: int | None
    state: str
    cause: str | None
    motors_enabled: bool
    position_loop_enabled: bool
    armed_since_ns: int | None
    state_trip: Trip | None
    last_trip: Trip | None
    trips: Mapping[str, int]
    commands_passed: int
    commands_rejected: Mapping[str, int]
    arm_refusals: int
    imu_nonfinite: int
    prearm: PrearmFailure | None
    events_dropped: int
    time_regressions: int
    battery_cell_voltage_v: float | None = None
    imu_calibration: tuple[int, int, int, int] | None = None
    mission: MissionReading | None = None

    @property
    def label(self) -> str:
        """``disarmed``, ``armed``, ``failsafe(<cause>)`` or ``estop``."""
        return f'{self.state}({self.cause})' if self.state == FAILSAFE else self.state


def checked_stamp(name: str, value: object) -> int:
    """Return ``value`` as integer ns, or raise :class:`SupervisorError` naming ``name``."""
    # On every input and command (several calls a tick): a plain int skips the ABC check.
    if type(value) is int:
        return value
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise SupervisorError(f'{name} = {value!r}: must be an integer time in ns')
    return int(value)


def seconds_to_ns(seconds: float) -> int:
    """A duration in seconds as integer nanoseconds (rounded)."""
    return int(round(seconds * NS_PER_S))


def ns_to_seconds(ns: int) -> float:
    """A duration in integer nanoseconds as seconds."""
    return ns / NS_PER_S


def age_text(what: str, age_ns: int | None, key: str, limit_s: float) -> str:
    """``<what> for 0.150 s (supervisor.<key> = 0.1 s)``; ``since arming`` without an age."""
    if age_ns is None:
        return f'{what} since arming (supervisor.{key} = {limit_s} s)'
    return f'{what} for {ns_to_seconds(age_ns):.3f} s (supervisor.{key} = {limit_s} s)'
