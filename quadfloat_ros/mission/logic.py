# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The mission's state machine and its failsafes: pose and time in, setpoint and phase out.

:func:`mission_step` is a step function (the state in, the new state out, nothing
hidden); :class:`MissionLogic` keeps the state for a caller that ticks.  The setpoint
``(x, y, psi)`` is in odom, the frame the controller uses (the pipe axis along x at
``pipe.axis_y_m``).  The failsafe checks (:class:`MissionFailsafes`) name their causes
as the supervisor names its own and report the supervisor's
:class:`~quadfloat_ros.safety.supervisor_types.Trip`, so the supervisor can take them as
failsafe causes (the mixer's supervisor takes them from ``mission/status``).  Ours; no
rclpy.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
import math

from quadfloat_ros.mission.errors import MissionLogicError
from quadfloat_ros.mission.file import Mission
from quadfloat_ros.safety import supervisor_types
from quadfloat_ros.safety.supervisor_types import Trip, seconds_to_ns

__all__ = [
    'MissionLogicError',
    'PHASES',
    'MISSION_CAUSES',
    'LATERAL_DEVIATION',
    'WALL_CONTACT',
    'ALONG_UNCERTAINTY',
    'HOLD',
    'STOP',
    'MissionState',
    'MissionOutput',
    'FailsafeVerdict',
    'MissionFailsafes',
    'MissionLogic',
    'mission_start',
    'mission_step',
    'active_causes',
]

#: Phases, in the order a station goes through them.
PHASES = (
    'calibrate_turn',  # at the start: the heading setpoint ramps to calibrate_heading_deg
    'calibrate',  # hold calibrate_s there (a ranger sees the start end: the current shows)
    'calibrate_back',  # the heading setpoint ramps back to 0, then sail
    'sail',  # the setpoint moves along the centre line at the cruise speed
    'approach',  # ... at the approach speed, within slow_down_distance_m of its target
    'arrive',  # at the station: wait settle_s
    'turn',  # the heading setpoint ramps to the inspection heading
    'align',  # at the heading setpoint: until it stays within align_heading_deg (<= settle_s)
    # (after turn_back: until within heading_deg)
    'dwell',  # inspect: hold the heading dwell_s
    'turn_back',  # the heading setpoint ramps back to 0 (along the pipe), then aligns
    'return',  # after the last station, end_action return: back to the start
    'done',  # the mission is complete: hold the last setpoint
    'hold',  # a failsafe: hold where it is, on the centre line
    'stopped',  # a failsafe that lasted hold_time_s: the mission gives up (motors off)
)

#: Failsafe causes: the supervisor's names (``failsafe(<cause>)``), spelled once there.
LATERAL_DEVIATION = supervisor_types.MISSION_LATERAL_DEVIATION
WALL_CONTACT = supervisor_types.MISSION_WALL_CONTACT
ALONG_UNCERTAINTY = supervisor_types.MISSION_ALONG_UNCERTAINTY
MISSION_CAUSES = supervisor_types.MISSION_CAUSES
#: What a failsafe verdict asks for (besides None: carry on).
HOLD = 'hold'
STOP = 'stop'


def _finite(name: str, value: float) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise MissionLogicError(f'{name} = {value!r}: must be a number')
    v = float(value)
    if not math.isfinite(v):
        raise MissionLogicError(f'{name} = {value!r}: must be finite')
    return v


@dataclass(frozen=True)
class MissionState:
    """Where the mission is.

    :ivar phase: one of :data:`PHASES`.
    :ivar station: index of the station being sailed to or inspected (``len(stations)``
        once past the last one).
    :ivar heading: index of the inspection heading (during turn, align, dwell).
    :ivar x_sp_m, psi_sp_rad: the setpoint's moving parts.
    :ivar t_s: time of the last step.
    :ivar t_phase_s: when the phase (or, in align, the setpoint's arrival) began.
    :ivar align_for: in align: 'turn' (then dwell) or 'turn_back' (then go on).
    :ivar t_within_s: in align: since when the heading has been within
        ``tolerances.align_heading_deg`` without a break (NaN: it is not).
    :ivar resume_phase: the phase a hold came from (resumed when it clears).
    :ivar resume_x_sp_m: the setpoint's x before the hold (back to it at a station).
    :ivar cause: the failsafe's cause during hold and stopped, else ''.
    """

    phase: str
    station: int
    heading: int
    x_sp_m: float
    psi_sp_rad: float
    t_s: float
    t_phase_s: float
    align_for: str = ''
    t_within_s: float = math.nan
    resume_phase: str = ''
    resume_x_sp_m: float = math.nan
    cause: str = ''


@dataclass(frozen=True)
class MissionOutput:
    """What one step gives the controller and the log.

    :ivar setpoint: ``(x_m, y_m, psi_rad)`` in odom.
    :ivar phase: one of :data:`PHASES`.
    :ivar station: as :attr:`MissionState.station`.
    :ivar heading_rad: the inspection heading being turned to or held (NaN otherwise).
    :ivar cause: the failsafe's cause, or ''.
    """

    setpoint: tuple[float, float, float]
    phase: str
    station: int
    heading_rad: float
    cause: str


def mission_start(mission: Mission, t_s: float = 0.0) -> MissionState:
    """The state at the start: calibrating (unless calibrate_s is 0), then sailing."""
    t = _finite('t_s', t_s)
    phase = 'calibrate_turn' if mission.mission.calibrate_s > 0.0 else 'sail'
    return MissionState(phase, 0, 0, mission.mission.start_distance_m, 0.0, t, t)


def _toward(value: float, target: float, step: float) -> float:
    """``value`` moved toward ``target`` by at most ``step`` (>= 0)."""
    if abs(target - value) <= step:
        return target
    return value + math.copysign(step, target - value)


def _sail(mission: Mission, state: MissionState, dt: float, target: float) -> MissionState:
    """Move the setpoint toward ``target`` along the axis: cruise, then approach."""
    speeds = mission.speeds
    remaining = abs(target - state.x_sp_m)
    slow = remaining <= speeds.slow_down_distance_m
    speed = speeds.approach_m_s if slow else speeds.cruise_m_s
    x_sp = _toward(state.x_sp_m, target, speed * dt)
    phase = state.phase
    if state.phase in ('sail', 'approach'):
        phase = 'approach' if abs(target - x_sp) <= speeds.slow_down_distance_m else 'sail'
    return replace(state, x_sp_m=x_sp, phase=phase)


def _phase(state: MissionState, phase: str, t: float, **changes: object) -> MissionState:
    return replace(state, phase=phase, t_phase_s=t, **changes)  # type: ignore[arg-type]


def mission_step(
    mission: Mission, state: MissionState, t_s: float, pose: tuple[float, float, float]
) -> tuple[MissionState, MissionOutput]:
    """One step of the mission: advance the setpoint, change phase when it is time.

    :param mission: the mission.
    :param state: the state after the last step (:func:`mission_start` first).
    :param t_s: now (not before the last step).
    :param pose: the estimated ``(x_m, y_m, psi_rad)`` in odom.
    :return: the new state and the output.
    :raises MissionLogicError: a non-finite or backward time, a non-finite pose.
    """
    t = _finite('t_s', t_s)
    if t < state.t_s:
        raise MissionLogicError(f't_s = {t_s!r}: before the last step ({state.t_s!r})')
    x, _, psi = (_finite(f'pose[{i}]', v) for i, v in enumerate(pose))
    dt = t - state.t_s
    state = replace(state, t_s=t)
    tol = mission.tolerances
    speeds = mission.speeds
    stations = mission.stations
    turn_step = math.radians(speeds.turn_rate_deg_s) * dt
    # A dwell begins well inside the heading tolerance, not at its edge: the heading is
    # still coming in when it first crosses it, and the dwell is judged from its start.
    align_tol = math.radians(tol.align_heading_deg)
    heading_tol = math.radians(tol.heading_deg)
    phase = state.phase
    if phase in ('calibrate_turn', 'calibrate_back'):
        goal = math.radians(mission.mission.calibrate_heading_deg)
        goal = goal if phase == 'calibrate_turn' else 0.0
        state = replace(state, psi_sp_rad=_toward(state.psi_sp_rad, goal, turn_step))
        if state.psi_sp_rad == goal:
            state = _phase(state, 'calibrate' if phase == 'calibrate_turn' else 'sail', t)
    elif phase == 'calibrate':
        if t - state.t_phase_s >= mission.mission.calibrate_s:
            state = _phase(state, 'calibrate_back', t)
    elif phase in ('sail', 'approach'):
        target = stations[state.station].distance_m
        state = _sail(mission, state, dt, target)
        if state.x_sp_m == target and abs(x - target) <= tol.along_m:
            state = _phase(state, 'arrive', t)
    elif phase == 'arrive':
        if t - state.t_phase_s >= speeds.settle_s:
            state = _phase(state, 'turn', t, heading=0)
    elif phase in ('turn', 'turn_back'):
        station = stations[state.station]
        goal = station.inspection_headings_rad[state.heading] if phase == 'turn' else 0.0
        state = replace(state, psi_sp_rad=_toward(state.psi_sp_rad, goal, turn_step))
        if state.psi_sp_rad == goal:
            state = _phase(state, 'align', t, align_for=phase)
    elif phase == 'align':
        goal = state.psi_sp_rad
        error = abs(math.remainder(psi - goal, 2.0 * math.pi))
        # Before a dwell the heading must settle (the dwell is judged from its start);
        # turned back along the pipe, within the tolerance is enough to sail on.
        if state.align_for != 'turn':
            within, hold_s = error <= heading_tol, 0.0
        else:
            within, hold_s = error <= align_tol, speeds.align_hold_s
        if not within:
            since = math.nan
        elif math.isnan(state.t_within_s):
            since = t
        else:
            since = state.t_within_s
        state = replace(state, t_within_s=since)
        # The heading overshoots after a turn: it must stay within, not just come within.
        settled = within and t - since >= hold_s
        if settled or t - state.t_phase_s >= speeds.settle_s:
            state = replace(state, t_within_s=math.nan)
            if state.align_for == 'turn':
                state = _phase(state, 'dwell', t, align_for='')
            else:
                state = _next_station(mission, state, t)
    elif phase == 'dwell':
        station = stations[state.station]
        if t - state.t_phase_s >= station.dwell_s:
            if state.heading + 1 < len(station.inspection_headings_deg):
                state = _phase(state, 'turn', t, heading=state.heading + 1)
            else:
                state = _phase(state, 'turn_back', t)
    elif phase == 'return':
        target = mission.mission.start_distance_m
        state = _sail(mission, state, dt, target)
        if state.x_sp_m == target and abs(x - target) <= tol.along_m:
            state = _phase(state, 'done', t)
    return state, _output(mission, state)


def _next_station(mission: Mission, state: MissionState, t: float) -> MissionState:
    """After turning back at a station: sail to the next one, or end."""
    nxt = state.station + 1
    if nxt < len(mission.stations):
        return _phase(state, 'sail', t, station=nxt, heading=0, align_for='')
    end = 'return' if mission.mission.end_action == 'return' else 'done'
    return _phase(state, end, t, station=nxt, heading=0, align_for='')


def _output(mission: Mission, state: MissionState) -> MissionOutput:
    heading = math.nan
    if state.phase in ('turn', 'align', 'dwell') and state.station < len(mission.stations):
        if state.phase != 'align' or state.align_for == 'turn':
            heading = mission.stations[state.station].inspection_headings_rad[state.heading]
    return MissionOutput(
        (state.x_sp_m, mission.pipe.axis_y_m, state.psi_sp_rad),
        state.phase,
        state.station,
        heading,
        state.cause,
    )


def active_causes(
    mission: Mission,
    lateral_beyond_s: float,
    wall_clearance_m: float,
    along_std_m: float,
) -> list[tuple[str, str]]:
    """The mission failsafe conditions that hold now, each with its measured value.

    :param lateral_beyond_s: how long the lateral deviation has been beyond
        ``tolerances.lateral_m`` without a break (0 when within).
    :param wall_clearance_m: the hull's clearance from the wall (``Bounds.clearance_m``).
    :param along_std_m: the along-pipe standard deviation.
    :return: ``[(cause, detail), ...]`` in the order of :data:`MISSION_CAUSES`.
    """
    f = mission.failsafe
    out = []
    if lateral_beyond_s > f.lateral_time_s:
        out.append(
            (
                LATERAL_DEVIATION,
                f'lateral deviation beyond {mission.tolerances.lateral_m} m for '
                f'{lateral_beyond_s:.2f} s > failsafe.lateral_time_s = {f.lateral_time_s}',
            )
        )
    if wall_clearance_m <= f.wall_clearance_m:
        out.append(
            (
                WALL_CONTACT,
                f'hull clearance {wall_clearance_m:.3f} m <= failsafe.wall_clearance_m = '
                f'{f.wall_clearance_m}',
            )
        )
    if along_std_m > f.along_std_max_m:
        out.append(
            (
                ALONG_UNCERTAINTY,
                f'along-pipe std {along_std_m:.3f} m > failsafe.along_std_max_m = '
                f'{f.along_std_max_m}',
            )
        )
    return out


@dataclass(frozen=True)
class FailsafeVerdict:
    """What the failsafes ask for now.

    :ivar action: None (carry on), :data:`HOLD` or :data:`STOP` (latched).
    :ivar cause: the first active cause (or the one that stopped it), else ''.
    :ivar trip: a new trip, for the supervisor's log and counters, else None.
    """

    action: str | None
    cause: str
    trip: Trip | None


class MissionFailsafes:
    """The mission's failsafe timers: lateral deviation for too long, and hold then stop.

    :param mission: its ``tolerances`` and ``failsafe`` sections.
    """

    def __init__(self, mission: Mission) -> None:
        self.mission = mission
        self._beyond_since: float | None = None
        self._hold_since: float | None = None
        self._stopped: str = ''

    def check(
        self, t_s: float, lateral_deviation_m: float, wall_clearance_m: float, along_std_m: float
    ) -> FailsafeVerdict:
        """One check.

        :param t_s: now.
        :param lateral_deviation_m: the estimated offset from the centre line.
        :param wall_clearance_m: the hull's clearance from the wall.
        :param along_std_m: the along-pipe standard deviation.
        :raises MissionLogicError: a non-finite input (NaN is never "within").
        """
        t = _finite('t_s', t_s)
        dev = _finite('lateral_deviation_m', lateral_deviation_m)
        clearance = float(wall_clearance_m)
        if math.isnan(clearance):  # +inf is fine: no wall in sight
            raise MissionLogicError(f'wall_clearance_m = {wall_clearance_m!r}: must not be NaN')
        std = _finite('along_std_m', along_std_m)
        if self._stopped:
            return FailsafeVerdict(STOP, self._stopped, None)
        if abs(dev) > self.mission.tolerances.lateral_m:
            if self._beyond_since is None:
                self._beyond_since = t
        else:
            self._beyond_since = None
        beyond = 0.0 if self._beyond_since is None else t - self._beyond_since
        causes = active_causes(self.mission, beyond, clearance, std)
        if not causes:
            self._hold_since = None
            return FailsafeVerdict(None, '', None)
        cause, detail = causes[0]
        if self._hold_since is None:
            self._hold_since = t
            return FailsafeVerdict(HOLD, cause, Trip(cause, seconds_to_ns(t), detail))
        if t - self._hold_since >= self.mission.failsafe.hold_time_s:
            self._stopped = cause
            held = f'{detail}; held {t - self._hold_since:.2f} s: stop'
            return FailsafeVerdict(STOP, cause, Trip(cause, seconds_to_ns(t), held))
        return FailsafeVerdict(HOLD, cause, None)


class MissionLogic:
    """The state machine and its failsafes for a caller that ticks.

    :param mission: the mission.
    :param t0_s: the start time.
    """

    def __init__(self, mission: Mission, t0_s: float = 0.0) -> None:
        self.mission = mission
        self.state = mission_start(mission, t0_s)
        self.failsafes = MissionFailsafes(mission)
        self.trips: list[Trip] = []

    def step(
        self,
        t_s: float,
        pose: tuple[float, float, float],
        wall_clearance_m: float = math.inf,
        along_std_m: float = 0.0,
    ) -> MissionOutput:
        """One tick: the failsafes first, then the state machine (or hold / stop).

        A hold keeps the setpoint where the vehicle is along the pipe, on the centre
        line, at the heading setpoint; when the cause clears, the phase it interrupted
        goes on.  A stop is final.
        """
        m = self.mission
        pose = (
            _finite('pose[0]', pose[0]),
            _finite('pose[1]', pose[1]),
            _finite('pose[2]', pose[2]),
        )
        lateral = pose[1] - m.pipe.axis_y_m
        verdict = self.failsafes.check(t_s, lateral, wall_clearance_m, along_std_m)
        if verdict.trip is not None:
            self.trips.append(verdict.trip)
        s = self.state
        if verdict.action is None:
            if s.phase == 'hold':
                # Sailing goes on from where it held; at a station, back to the station.
                moving = s.resume_phase in ('sail', 'approach', 'return')
                x_sp = s.x_sp_m if moving else s.resume_x_sp_m
                s = replace(
                    s, phase=s.resume_phase, resume_phase='', cause='', x_sp_m=x_sp, t_s=t_s
                )
            self.state, out = mission_step(m, s, t_s, pose)
            return out
        t = _finite('t_s', t_s)
        if verdict.action == STOP:
            s = replace(s, phase='stopped', cause=verdict.cause, t_s=t)
        elif s.phase != 'hold':
            s = replace(
                s,
                phase='hold',
                resume_phase=s.phase,
                resume_x_sp_m=s.x_sp_m,
                cause=verdict.cause,
                x_sp_m=pose[0],
                t_s=t,
            )
        else:
            s = replace(s, cause=verdict.cause, t_s=t)
        self.state = s
        return _output(m, s)
