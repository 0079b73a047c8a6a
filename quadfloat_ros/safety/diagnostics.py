# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Diagnostic status entries from counters and rates, without ROS.

:class:`DiagnosticEntry` has the shape of ``diagnostic_msgs/DiagnosticStatus`` (a node
packs it field by field); :class:`RateMeter`, :class:`Threshold` and :class:`Metric` make
levels from rates and counters, :func:`supervisor_status` the supervisor's entry.  The
keys and levels: docs/supervisor.md, Diagnostics.  No message import here.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
import math
import numbers
from types import MappingProxyType

from quadfloat_ros.safety.errors import DiagnosticsError
from quadfloat_ros.safety.supervisor import (
    ARMED,
    DISARMED,
    ESTOP,
    FAILSAFE,
    LIDAR_LOST,
    MISSION_HOLD,
    NS_PER_S,
    REJECTIONS,
    TRIP_CAUSES,
    SupervisorStatus,
    Trip,
)

__all__ = [
    'OK',
    'WARN',
    'ERROR',
    'STALE',
    'LEVEL_NAMES',
    'DiagnosticsError',
    'DiagnosticEntry',
    'Threshold',
    'Metric',
    'RateMeter',
    'status_from_metrics',
    'rate_metric',
    'event_rate_metric',
    'supervisor_status',
    'SUPERVISOR_KEYS',
    'format_value',
    'summary_lines',
]

#: ``diagnostic_msgs/DiagnosticStatus`` levels (the message's byte values).
OK = 0
WARN = 1
ERROR = 2
STALE = 3
#: Level -> name, as ``quadfloat status`` prints it.
LEVEL_NAMES: Mapping[int, str] = MappingProxyType(
    {OK: 'OK', WARN: 'WARN', ERROR: 'ERROR', STALE: 'STALE'}
)

Value = str | bool | int | float | None


def format_value(value: Value) -> str:
    """A key/value string as ``/diagnostics`` carries it.

    ``true``/``false``, integers as they are, floats with 6 significant digits,
    ``none`` for ``None``.
    """
    if value is None:
        return 'none'
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, numbers.Integral):
        return str(int(value))
    if isinstance(value, float):
        return f'{value:.6g}'
    return str(value)


@dataclass(frozen=True)
class DiagnosticEntry:
    """One ``diagnostic_msgs/DiagnosticStatus``: level, name, message, hardware_id, values.

    :ivar values: ``(key, value)`` string pairs, in order.
    """

    name: str
    level: int
    message: str
    hardware_id: str = ''
    values: tuple[tuple[str, str], ...] = ()

    def __post_init__(self) -> None:
        if self.level not in LEVEL_NAMES:
            raise DiagnosticsError(
                f'level = {self.level!r}: must be one of '
                f'{", ".join(f"{k} ({v})" for k, v in LEVEL_NAMES.items())}'
            )

    @property
    def level_name(self) -> str:
        """``OK``, ``WARN``, ``ERROR`` or ``STALE``."""
        return LEVEL_NAMES[self.level]

    def value(self, key: str) -> str:
        """The value of ``key``.

        :raises KeyError: naming the key and the keys there are.
        """
        for k, v in self.values:
            if k == key:
                return v
        raise KeyError(
            f'{key!r} not in {self.name!r} (keys: {", ".join(k for k, _ in self.values)})'
        )

    def as_dict(self) -> dict[str, str]:
        """The key/values as a dict."""
        return dict(self.values)


@dataclass(frozen=True)
class Threshold:
    """Where a value turns WARN and ERROR.

    ``above=True`` (counts, misses): WARN at ``value >= warn``, ERROR at
    ``value >= error``.  ``above=False`` (rates that must keep up): WARN at
    ``value <= warn``, ERROR at ``value <= error``.  A non-finite value is ERROR.

    :raises DiagnosticsError: non-finite thresholds, or ERROR before WARN.
    """

    warn: float
    error: float
    above: bool = True

    def __post_init__(self) -> None:
        if not (math.isfinite(self.warn) and math.isfinite(self.error)):
            raise DiagnosticsError(
                f'threshold warn = {self.warn!r}, error = {self.error!r}: must be finite'
            )
        if self.above and self.error < self.warn:
            raise DiagnosticsError(
                f'threshold error = {self.error} below warn = {self.warn}:'
                ' a value must reach WARN before ERROR (above=True)'
            )
        if not self.above and self.error > self.warn:
            raise DiagnosticsError(
                f'threshold error = {self.error} above warn = {self.warn}:'
                ' a value must fall to WARN before ERROR (above=False)'
            )

    def level(self, value: float) -> int:
        """OK, WARN or ERROR for ``value``."""
        v = float(value)
        if not math.isfinite(v):
            return ERROR
        if self.above:
            return ERROR if v >= self.error else WARN if v >= self.warn else OK
        return ERROR if v <= self.error else WARN if v <= self.warn else OK

    def rule(self, level: int) -> str:
        """The condition of a level as text, e.g. ``>= 5`` or ``<= 90``."""
        limit = self.error if level == ERROR else self.warn
        return f'{">=" if self.above else "<="} {limit:g}'


@dataclass(frozen=True)
class Metric:
    """A value with its unit and (optionally) the threshold it is judged by."""

    key: str
    value: float
    threshold: Threshold | None = None
    unit: str = ''

    @property
    def level(self) -> int:
        """OK without a threshold; else the threshold's level."""
        return OK if self.threshold is None else self.threshold.level(self.value)

    def text(self) -> str:
        """The value as a string (:func:`format_value`)."""
        return format_value(self.value)


def status_from_metrics(
    name: str,
    metrics: Sequence[Metric],
    *,
    hardware_id: str = '',
    values: Iterable[tuple[str, Value]] = (),
    ok_message: str = 'OK',
) -> DiagnosticEntry:
    """One entry: the worst level of the metrics, a message naming every metric that is
    not OK (worst first), the metrics and then ``values`` as key/values.

    :param name: e.g. ``'plant: rates'``.
    :param metrics: judged values.
    :param hardware_id: e.g. the vehicle's namespace.
    :param values: more key/values, not judged.
    :param ok_message: the message when every metric is OK.
    """
    level = max((m.level for m in metrics), default=OK)
    bad = sorted((m for m in metrics if m.level != OK), key=lambda m: -m.level)
    message = (
        ok_message
        if not bad
        else '; '.join(
            f'{m.key} = {m.text()}{" " + m.unit if m.unit else ""} '
            f'({LEVEL_NAMES[m.level]} at {m.threshold.rule(m.level) if m.threshold else ""})'
            for m in bad
        )
    )
    pairs = [(m.key, m.text()) for m in metrics]
    pairs += [(k, format_value(v)) for k, v in values]
    return DiagnosticEntry(
        name=name, level=level, message=message, hardware_id=hardware_id, values=tuple(pairs)
    )


def _ns(name: str, value: object) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise DiagnosticsError(f'{name} = {value!r}: must be an integer time in ns')
    return int(value)


@dataclass
class RateMeter:
    """Events per second over a sliding window of sim time.

    The rate at ``now`` counts the events stamped in ``(now - span, now]`` and divides by
    ``span = min(window, now - start)``: over the first window it is the rate since the
    start, not an under-read.  Events are recorded with the time they happened (the
    arrival's sim time, or a message's stamp).  ``now`` never runs backwards: an older
    one is taken as the newest seen.

    :param window_s: length of the window (> 0).
    :param start_ns: when counting began (e.g. the node's start).
    :raises DiagnosticsError: a window that is not > 0.
    """

    window_s: float = 1.0
    start_ns: int = 0
    total: int = 0
    _events: deque[tuple[int, int]] = field(default_factory=deque, repr=False)
    _now: int | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        if (
            isinstance(self.window_s, bool)
            or not isinstance(self.window_s, (int, float))
            or not math.isfinite(self.window_s)
            or self.window_s <= 0.0
        ):
            raise DiagnosticsError(f'window_s = {self.window_s!r}: must be a time > 0 s')
        self.start_ns = _ns('start_ns', self.start_ns)
        self._window_ns = int(round(self.window_s * NS_PER_S))
        self._keep_ns = 2 * self._window_ns

    def record(self, t_ns: int, count: int = 1) -> None:
        """``count`` events at ``t_ns``."""
        # On every node's per-message path: the common case (one event, an int stamp)
        # skips the checks.
        if type(t_ns) is int and count == 1:
            t = t_ns
        else:
            t = _ns('t_ns', t_ns)
            if isinstance(count, bool) or not isinstance(count, numbers.Integral) or count < 0:
                raise DiagnosticsError(f'count = {count!r}: must be an integer >= 0')
            if count == 0:
                return
        self.total += count
        events = self._events
        events.append((t, count))
        # Bounded memory whoever reads the rate, and how seldom: an event two windows
        # older than the newest can count for no ``now`` at or after that one.
        horizon = t - self._keep_ns
        while events[0][0] <= horizon:
            events.popleft()

    def count(self, now_ns: int) -> int:
        """Events in the window ending at ``now_ns``."""
        now = self._advance(now_ns)
        low = now - self._span(now)
        return sum(c for t, c in self._events if low < t <= now)

    def rate_hz(self, now_ns: int) -> float:
        """Events per second in the window ending at ``now_ns`` (0 before any time passed)."""
        now = self._advance(now_ns)
        span = self._span(now)
        if span <= 0:
            return 0.0
        return self.count(now) / (span / NS_PER_S)

    def _span(self, now: int) -> int:
        return min(self._window_ns, now - self.start_ns)

    def _advance(self, now_ns: int) -> int:
        now = _ns('now_ns', now_ns)
        if self._now is not None and now < self._now:
            now = self._now
        self._now = now
        horizon = now - self._window_ns
        while self._events and self._events[0][0] <= horizon:
            self._events.popleft()
        return now


def rate_metric(
    key: str,
    meter: RateMeter,
    now_ns: int,
    expected_hz: float,
    *,
    warn_fraction: float = 0.9,
    error_fraction: float = 0.5,
) -> Metric:
    """A topic's rate against the rate it should have: WARN at or below
    ``warn_fraction`` of it, ERROR at or below ``error_fraction``.

    :param key: e.g. ``'rate_in_hz.imu/raw'``.
    :param expected_hz: e.g. ``imu.rate_hz``.
    """
    if not (math.isfinite(expected_hz) and expected_hz > 0.0):
        raise DiagnosticsError(f'expected_hz = {expected_hz!r}: must be > 0')
    if not 0.0 <= error_fraction <= warn_fraction <= 1.0:
        raise DiagnosticsError(
            f'error_fraction = {error_fraction}, warn_fraction = '
            f'{warn_fraction}: need 0 <= error <= warn <= 1'
        )
    return Metric(
        key,
        meter.rate_hz(now_ns),
        Threshold(
            warn=warn_fraction * expected_hz, error=error_fraction * expected_hz, above=False
        ),
        'Hz',
    )


def event_rate_metric(
    key: str, meter: RateMeter, now_ns: int, *, warn_per_s: float, error_per_s: float
) -> Metric:
    """How often something bad happened over the window (deadline misses, rejected or
    clamped commands, estimator rejections): WARN at ``warn_per_s``, ERROR at
    ``error_per_s``.  An event long past no longer raises the level; its total stays in
    the counter's ``<name>_total`` value.

    :param key: e.g. ``'deadline_misses_per_s'``.
    """
    return Metric(
        key,
        meter.rate_hz(now_ns),
        Threshold(warn=warn_per_s, error=error_per_s, above=True),
        '1/s',
    )


#: Keys of :func:`supervisor_status`, with their meaning (``docs/supervisor.md``).
SUPERVISOR_KEYS: Mapping[str, str] = MappingProxyType(
    {
        'state': 'disarmed / armed / failsafe(<cause>) / estop',
        'cause': 'the failsafe cause (tilt, imu_stale, lidar_lost, lidar_lost_motors_off, '
        'out_of_bounds, battery_low, mission_lateral_deviation, mission_wall_contact, '
        'mission_along_uncertainty, mission_stale), else none',
        'motors_enabled': 'true when thrust may reach the motors',
        'position_loop_enabled': 'true when a valid LiDAR position is fresh (roll and pitch '
        'torque may be sent)',
        'prearm': 'ok, or the reason of the first failing pre-arm check',
        'prearm_check': 'none, or the name of that check (clock, estop, failsafe, imu, '
        'imu_calibration, attitude, lidar_front, lidar_left, position, bounds, setpoint, '
        'boundary, battery, mission)',
        'armed_since_s': 'sim time of the current arming, else none',
        'last_trip': '<cause> at <t> s: <detail> of the newest trip, else none',
        'last_trip_cause': 'cause of the newest trip, else none',
        'last_trip_time_s': 'sim time of the newest trip, else none',
        'trips.<cause>': 'trips of each cause since the start (tilt, imu_stale, lidar_lost, '
        'lidar_lost_motors_off, out_of_bounds, battery_low, mission_lateral_deviation, '
        'mission_wall_contact, mission_along_uncertainty, mission_stale, estop)',
        'commands_passed': 'thrust commands sent on unchanged',
        'commands_rejected.<reason>': 'commands zeroed as command_invalid (non-finite, wrong '
        'length) or command_stale',
        'arm_refusals': 'arm requests refused by a pre-arm check',
        'imu_nonfinite': 'IMU samples ignored for a non-finite value',
        'events_dropped': 'events lost because the node did not take them',
        'time_regressions': 'calls whose sim time was older than one seen before',
        'battery_cell_voltage_v': 'the newest battery reading per cell (V), else none',
        'imu_calibration': 'the BNO055 calibration levels (sys, gyro, accel, mag: 0..3), '
        'else none',
        'mission': 'the newest mission/status: ok (running or done), hold(<cause>) or '
        'stopped(<cause>), else none (no mission)',
        'mission_detail': "the mission's hold or stop detail, else none",
    }
)


def _trip_text(trip: Trip | None) -> str:
    if trip is None:
        return 'none'
    return f'{trip.cause} at {trip.stamp_ns / NS_PER_S:.3f} s: {trip.detail}'


def supervisor_status(
    status: SupervisorStatus, *, name: str = 'supervisor', hardware_id: str = ''
) -> DiagnosticEntry:
    """The supervisor's entry: level by state, message saying why, the keys of
    :data:`SUPERVISOR_KEYS` (one ``trips.<cause>`` and ``commands_rejected.<reason>``
    per cause and reason, zeros included, so the key set never changes).

    Levels: ERROR in ``estop`` and in a motors-off ``failsafe``; WARN in
    ``failsafe(lidar_lost)`` (position loop off), when armed with the mission in a hold
    (``armed: hold(<cause>): <detail>``, the motors on) and when disarmed with a pre-arm
    check failing; OK when armed, or disarmed and ready to arm.
    """
    state = status.state
    trip = status.state_trip
    mission = status.mission
    if state == ESTOP:
        level, message = ERROR, 'estop: motors off, latched until reset_estop'
    elif state == FAILSAFE and status.cause == LIDAR_LOST:
        level = WARN
        message = f'{status.label}: position loop off (attitude level, heading held)'
    elif state == FAILSAFE:
        level = ERROR
        message = f'{status.label}: motors off, latched until disarm'
    elif state == DISARMED and status.prearm is not None:
        level, message = WARN, f'disarmed: pre-arm: {status.prearm.reason}'
    elif state == DISARMED:
        level, message = OK, 'disarmed: ready to arm'
    elif mission is not None and mission.level == MISSION_HOLD:
        assert state == ARMED, state
        level, message = WARN, f'armed: {mission.label}: motors on'
        if mission.detail:
            message += f': {mission.detail}'
    else:
        assert state == ARMED, state
        level, message = OK, 'armed'
    if trip is not None and state in (FAILSAFE, ESTOP):
        message += f': {trip.detail}'
    last = status.last_trip
    values: list[tuple[str, Value]] = [
        ('state', status.label),
        ('cause', status.cause),
        ('motors_enabled', status.motors_enabled),
        ('position_loop_enabled', status.position_loop_enabled),
        ('prearm', 'ok' if status.prearm is None else status.prearm.reason),
        ('prearm_check', None if status.prearm is None else status.prearm.check),
        (
            'armed_since_s',
            None if status.armed_since_ns is None else status.armed_since_ns / NS_PER_S,
        ),
        ('last_trip', _trip_text(last)),
        ('last_trip_cause', None if last is None else last.cause),
        ('last_trip_time_s', None if last is None else last.stamp_ns / NS_PER_S),
    ]
    values += [(f'trips.{cause}', status.trips.get(cause, 0)) for cause in TRIP_CAUSES]
    values.append(('commands_passed', status.commands_passed))
    values += [
        (f'commands_rejected.{reason}', status.commands_rejected.get(reason, 0))
        for reason in REJECTIONS
    ]
    values += [
        ('arm_refusals', status.arm_refusals),
        ('imu_nonfinite', status.imu_nonfinite),
        ('events_dropped', status.events_dropped),
        ('time_regressions', status.time_regressions),
        ('battery_cell_voltage_v', status.battery_cell_voltage_v),
        (
            'imu_calibration',
            None
            if status.imu_calibration is None
            else 'sys {}, gyro {}, accel {}, mag {}'.format(*status.imu_calibration),
        ),
        ('mission', None if mission is None else mission.label),
        ('mission_detail', None if mission is None else mission.detail or None),
    ]
    return DiagnosticEntry(
        name=name,
        level=level,
        message=message,
        hardware_id=hardware_id,
        values=tuple((k, format_value(v)) for k, v in values),
    )


def summary_lines(entries: Iterable[DiagnosticEntry], width: int = 99) -> list[str]:
    """One line per entry, worst first then by name: ``LEVEL  name: message`` cut to
    ``width`` (what ``quadfloat status`` shows a person at the pool side)."""
    ordered = sorted(entries, key=lambda e: (-e.level, e.name))
    lines = []
    for e in ordered:
        line = f'{e.level_name:<5}  {e.name}: {e.message}'
        lines.append(line if len(line) <= width else line[: width - 3] + '...')
    return lines
