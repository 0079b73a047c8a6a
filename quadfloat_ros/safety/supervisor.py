# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Arming, e-stop and failsafes: what may reach the motors, as a state machine of sim time.

The supervisor sits between the mixer and the hardware boundary (``motors/thrust_cmd``).
It is deterministic and never reads a clock: every input carries its stamp and every
evaluation its ``now`` (sim time, integer nanoseconds), so a run replays exactly.
``docs/supervisor.md`` has the state diagram, the failsafe table and the wiring.

States (:data:`STATES`)::

    disarmed --request_arm, pre-arm checks pass (or auto-arm once)--> armed
    armed --a failsafe trips--> failsafe(cause)
    failsafe(lidar_lost) --a valid position again--> armed          (position loop back)
    armed, failsafe(cause) --disarm--> disarmed
    any --estop--> estop --reset_estop--> disarmed

Failsafes (each threshold a ``supervisor.*`` parameter; they are evaluated only while
armed, each cause trips at most once per arming, is counted, and is reported once as an
event):

* ``tilt``: an IMU sample whose tilt ``acos(cos roll cos pitch)`` exceeds
  ``max_tilt_rad``: motors off on that very sample (:meth:`Supervisor.imu_sample`), so
  the command that answers the sample is already zero.
* ``imu_stale``: at the first evaluation with ``now - t_imu > imu_timeout_s`` (``t_imu``
  the newest finite IMU sample): motors off.
* ``lidar_lost``: at the first evaluation with ``now - t_pos > lidar_timeout_s``
  (``t_pos`` the newest valid position): the position loop off (roll and pitch torque
  zero, thrust and yaw kept: the hull's restoring moment levels it, the yaw loop holds
  the heading); it clears by itself when a valid position is fresh again.
* ``lidar_lost_motors_off``: ``now - t_pos > lidar_motors_off_timeout_s``: motors off.
* ``out_of_bounds``: the hull (``vehicle.hull_radius_m``) reaching more than
  ``bounds_margin_m`` past the pool or pipe wall in every valid position since ``t_out``,
  at the first evaluation with ``now - t_out >= bounds_timeout_s``: motors off.

A motors-off failsafe latches (PX4-like): the state stays ``failsafe(cause)`` (the first
motors-off cause) and arming is refused until a disarm; the re-arm then runs the
pre-arm checks again.  The e-stop latches until :meth:`Supervisor.reset_estop`, which
leaves the vehicle disarmed; arming again is a separate request.  Auto-arm
(``supervisor.auto_arm``) arms once, the first time the checks pass, and never after a
disarm, a failsafe or an e-stop (they would otherwise be undone at once).

Commands (:meth:`Supervisor.filter_thrust`): a thrust command that is non-finite or of
the wrong length (``command_invalid``) or older than ``command_timeout_s``
(``command_stale``) gives zero thrust for that command alone (no latch, as at the
boundary: :mod:`quadfloat_ros.safety.limits`); every one is counted, the first of each run
of rejections is reported as an event.

Time never runs backwards inside the supervisor: a ``now`` older than one seen before is
taken as the newest one seen (and counted in ``time_regressions``), so everything can
only become staler (the safe side).  Input stamps may arrive in any order; freshness
uses the newest stamp of each stream.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
import math
import numbers
from types import MappingProxyType

from quadfloat_ros.model.environment import Environment
from quadfloat_ros.params.schema import Config, SupervisorParams
from quadfloat_ros.safety.limits import ZERO_THRUST
from quadfloat_ros.sim.schedule import NS_PER_S

__all__ = [
    'SupervisorError',
    'Supervisor',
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
#: The e-stop, as the cause of a trip (counted and reported with the failsafes).
ESTOP_CAUSE = 'estop'
#: Causes of ``failsafe(cause)``.
FAILSAFE_CAUSES = (TILT, IMU_STALE, LIDAR_LOST, LIDAR_LOST_MOTORS_OFF, OUT_OF_BOUNDS)
#: Failsafe causes that turn the motors off (all but ``lidar_lost``); they latch.
MOTORS_OFF_CAUSES = (TILT, IMU_STALE, LIDAR_LOST_MOTORS_OFF, OUT_OF_BOUNDS)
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
    'attitude',
    'lidar_front',
    'lidar_left',
    'position',
    'bounds',
    'setpoint',
    'boundary',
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
)
#: Events kept when nobody takes them (:meth:`Supervisor.pop_events`); older ones are
#: dropped and counted.
MAX_EVENTS = 1000


class SupervisorError(ValueError):
    """An input the supervisor cannot take (a bad stamp, an unknown sensor name)."""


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

    @property
    def label(self) -> str:
        """``disarmed``, ``armed``, ``failsafe(<cause>)`` or ``estop``."""
        return f'{self.state}({self.cause})' if self.state == FAILSAFE else self.state


def _stamp(name: str, value: object) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise SupervisorError(f'{name} = {value!r}: must be an integer time in ns')
    return int(value)


def _ns(seconds: float) -> int:
    return int(round(seconds * NS_PER_S))


def _s(ns: int) -> float:
    return ns / NS_PER_S


class Supervisor:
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
        if not isinstance(params, SupervisorParams):
            raise SupervisorError(f'params = {params!r}: must be SupervisorParams')
        self.params = params
        self.bounds = bounds
        self._imu_timeout = _ns(params.imu_timeout_s)
        self._lidar_timeout = _ns(params.lidar_timeout_s)
        self._lidar_off_timeout = _ns(params.lidar_motors_off_timeout_s)
        self._bounds_timeout = _ns(params.bounds_timeout_s)
        self._command_timeout = _ns(params.command_timeout_s)

        self._now: int | None = None
        self._state = DISARMED
        self._cause: str | None = None
        self._tripped: dict[str, int] = {}  # cause -> stamp, since the arming
        self._armed_since: int | None = None
        self._auto_arm_pending = bool(params.auto_arm)

        # Inputs: the newest of each stream.
        self._imu: tuple[int, bool, float] | None = None  # stamp, finite, tilt
        self._imu_finite_ns: int | None = None
        self._ranges: dict[str, tuple[int, float]] = {}
        self._pos: tuple[int, bool, float, float] | None = None  # stamp, valid, x, y
        self._pos_valid_ns: int | None = None
        self._clearance: float | None = None
        self._outside_since: int | None = None
        self._setpoint_ns: int | None = None
        self._boundary_ready = False

        self._trips = dict.fromkeys(TRIP_CAUSES, 0)
        self._rejections = dict.fromkeys(REJECTIONS, 0)
        self._rejecting: str | None = None
        self._passed = 0
        self._arm_refusals = 0
        self._imu_nonfinite = 0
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
    # Inputs
    # ----------------------------------------------------------------------------------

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
        stamp = _stamp('stamp_ns', stamp_ns)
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
        stamp = _stamp('stamp_ns', stamp_ns)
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
        stamp = _stamp('stamp_ns', stamp_ns)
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
        stamp = _stamp('stamp_ns', stamp_ns)
        if self._setpoint_ns is None or stamp < self._setpoint_ns:
            self._setpoint_ns = stamp

    def set_boundary_ready(self, ready: bool) -> None:
        """Whether the plant or the bridge reports it takes commands (pre-arm only)."""
        self._boundary_ready = bool(ready)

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
                    self._age_text(
                        'no finite IMU sample', imu_age, 'imu_timeout_s', p.imu_timeout_s
                    ),
                )
            pos_age = now - self._pos_valid_ns if self._pos_valid_ns is not None else None
            if pos_age is None or pos_age > self._lidar_timeout:
                self._trip(
                    LIDAR_LOST,
                    now,
                    self._age_text(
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
                    f'armed: valid LiDAR position again ({_s(pos_age):.3f} s old): '
                    'position loop back on',
                )
            if pos_age is None or pos_age > self._lidar_off_timeout:
                self._trip(
                    LIDAR_LOST_MOTORS_OFF,
                    now,
                    self._age_text(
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
                        f'{p.bounds_margin_m} m) for {_s(now - self._outside_since):.3f} s '
                        f'(supervisor.bounds_timeout_s = {p.bounds_timeout_s} s)'
                    ),
                )
        elif (
            self._state == DISARMED and self._auto_arm_pending and self.prearm_failure(now) is None
        ):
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
        stamp = _stamp('stamp_ns', stamp_ns)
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
                        f'command {_s(now - stamp):.3f} s old (supervisor.command_timeout_s = '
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

    @property
    def boundary_ready(self) -> bool:
        """What the plant or the bridge last said on ``boundary/ready``."""
        return self._boundary_ready

    def prearm_failure(self, now_ns: int) -> PrearmFailure | None:
        """The first failing pre-arm check at ``now_ns`` (:data:`PREARM_CHECKS` order).

        Does not change the state and does not advance time.

        :return: ``None`` when every check passes.
        """
        now = _stamp('now_ns', now_ns)
        p = self.params
        if self._state == ESTOP:
            return PrearmFailure('estop', 'e-stop latched: reset it (reset_estop), then arm')
        if self._state == FAILSAFE:
            return PrearmFailure('failsafe', f'{self._label()} latched: disarm, then arm')
        if self._imu is None:
            return PrearmFailure('imu', 'IMU: no sample yet')
        stamp, finite, tilt = self._imu
        if not finite:
            return PrearmFailure('imu', 'IMU: the newest sample is not finite')
        if now - stamp > self._imu_timeout:
            return PrearmFailure(
                'imu',
                self._age_text('IMU: no sample', now - stamp, 'imu_timeout_s', p.imu_timeout_s),
            )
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
                    self._age_text(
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
                self._age_text(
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
        return None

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
        )

    def pop_events(self) -> tuple[SupervisorEvent, ...]:
        """The events since the last call, oldest first (each one is returned once)."""
        events, self._events = tuple(self._events), []
        return events

    # ----------------------------------------------------------------------------------
    # Internals
    # ----------------------------------------------------------------------------------

    def _advance(self, now_ns: int) -> int:
        now = _stamp('now_ns', now_ns)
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

    @staticmethod
    def _age_text(what: str, age_ns: int | None, key: str, limit_s: float) -> str:
        if age_ns is None:
            return f'{what} since arming (supervisor.{key} = {limit_s} s)'
        return f'{what} for {_s(age_ns):.3f} s (supervisor.{key} = {limit_s} s)'
