# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The mission file: a pipe, its current, the stations to inspect, tolerances and failsafes.

A YAML mapping of sections (format: docs/mission.md), each declared and checked like
the configuration's (:func:`~quadfloat_ros.params.param`,
:func:`~quadfloat_ros.params.build_section`); the rules that span keys are here, and
every error is a :class:`MissionFileError` naming the file and the key.  Distances run
along the pipe axis, which is odom x, from the pipe's start end (x = 0); the vehicle
sails towards +x.  :meth:`Mission.apply_to` puts the pipe, the start and the current
into a configuration's ``environment`` section, so the mission file is the one place
they are written.  No rclpy.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
import math
from pathlib import Path
from typing import Any

import yaml

from quadfloat_ros.mission.errors import MissionFileError
from quadfloat_ros.params import Config, ConfigError, build_section, param, require

__all__ = [
    'MissionFileError',
    'MissionParams',
    'PipeParams',
    'CurrentParams',
    'SpeedParams',
    'ToleranceParams',
    'FailsafeParams',
    'StationParams',
    'Mission',
    'END_ACTIONS',
    'free_surface_half_width_m',
    'load_mission',
    'mission_from_mapping',
    'mission_from_text',
]

#: What the vehicle does after the last station.
END_ACTIONS = ('stop', 'return')
#: The controller's ``integral_frame`` choices.
INTEGRAL_FRAMES = ('body', 'odom')


def free_surface_half_width_m(diameter_m: float, water_depth_m: float) -> float:
    """Half the width of the water surface in a circular pipe filled to a depth.

    The surface is a chord of the section at ``R - h`` from the axis:
    ``b = sqrt(R^2 - (R - h)^2) = sqrt(h (D - h))``.

    :param diameter_m: inner diameter D, m.
    :param water_depth_m: depth h at the invert, ``0 <= h <= D``, m.
    :return: the half-width b, m (D/2 at half full, 0 empty or full).
    """
    return math.sqrt(max(0.0, water_depth_m * (diameter_m - water_depth_m)))


@dataclass(frozen=True, kw_only=True)
class MissionParams:
    """The mission as a whole."""

    name: str = param('pipe-inspection', unit='-', doc='what the report calls this mission')
    start_distance_m: float = param(
        unit='m', min=0.0, min_exclusive=True, doc='where the vehicle starts, from the start end'
    )
    end_action: str = param(
        'stop',
        unit='-',
        choices=END_ACTIONS,
        doc='after the last station: stop there, or sail back to the start and stop',
    )
    calibrate_s: float = param(
        20.0,
        unit='s',
        min=0.0,
        doc='at the start, hold this long facing calibrate_heading_deg: the left ranger '
        'ranges to the start end, which observes the current (0: skip)',
    )
    calibrate_heading_deg: float = param(
        90.0,
        unit='deg',
        min=-180.0,
        max=180.0,
        doc='heading held while calibrating (+90: the left ranger looks at the start end)',
    )
    integral_frame: str = param(
        'odom',
        unit='-',
        choices=INTEGRAL_FRAMES,
        doc="the controller's integral_frame for this mission: odom (the integral built "
        'against the current keeps pointing against it through the +-90 degree turns) '
        "or body (the paper's loops, which carry it into the faced wall; docs/mission.md)",
    )


@dataclass(frozen=True, kw_only=True)
class PipeParams:
    """The straight pipe: its section, its water, its length and where it can be seen."""

    diameter_m: float = param(unit='m', min=0.0, min_exclusive=True, doc='inner diameter')
    water_depth_m: float = param(
        unit='m', min=0.0, min_exclusive=True, doc='water depth at the invert'
    )
    length_m: float = param(
        unit='m', min=0.0, min_exclusive=True, doc='from the start end (x = 0) to the far end'
    )
    axis_y_m: float = param(0.0, unit='m', doc='pipe axis y in odom (the axis runs along x)')
    junctions_m: tuple[float, ...] = param(
        [],
        unit='m',
        min=0.0,
        doc='distances of faces across the pipe between its ends that the front ranger '
        'sees (junction chambers), ascending',
    )


@dataclass(frozen=True, kw_only=True)
class CurrentParams:
    """The water's flow along the pipe, as the mission expects it."""

    speed_m_s: float = param(
        0.0, unit='m/s', min=0.0, max=2.0, doc='mid-channel surface speed of the current'
    )
    direction: str = param(
        'against',
        unit='-',
        choices=('against', 'with'),
        doc='against: flows towards the start end (-x); with: towards the far end (+x)',
    )
    estimate_std_m_s: float = param(
        0.02,
        unit='m/s',
        min=0.0,
        min_exclusive=True,
        doc='how well the speed is known: the dead reckoning starts from it',
    )

    @property
    def velocity_x_m_s(self) -> float:
        """The signed mid-channel velocity along odom x, m/s."""
        return -self.speed_m_s if self.direction == 'against' else self.speed_m_s


@dataclass(frozen=True, kw_only=True)
class SpeedParams:
    """How fast the setpoint moves."""

    cruise_m_s: float = param(
        0.1, unit='m/s', min=0.0, min_exclusive=True, doc='along the pipe between stations'
    )
    approach_m_s: float = param(
        0.03, unit='m/s', min=0.0, min_exclusive=True, doc='within slow_down_distance_m'
    )
    slow_down_distance_m: float = param(
        0.5, unit='m', min=0.0, doc='before a station (or the end) the setpoint slows down'
    )
    turn_rate_deg_s: float = param(
        20.0, unit='deg/s', min=0.0, min_exclusive=True, doc='heading setpoint ramp rate'
    )
    settle_s: float = param(
        3.0, unit='s', min=0.0, doc='wait at a station or a heading before the next step'
    )
    align_hold_s: float = param(
        1.0,
        unit='s',
        min=0.0,
        doc='a dwell begins once the heading has stayed within align_heading_deg this long',
    )


@dataclass(frozen=True, kw_only=True)
class ToleranceParams:
    """What counts as on the mark (goals are checked against these)."""

    lateral_m: float = param(
        0.05, unit='m', min=0.0, min_exclusive=True, doc='from the centre line'
    )
    heading_deg: float = param(
        3.0, unit='deg', min=0.0, min_exclusive=True, doc='from the inspection heading'
    )
    along_m: float = param(
        0.05, unit='m', min=0.0, min_exclusive=True, doc='from the station, estimated'
    )
    align_heading_deg: float = param(
        1.0,
        unit='deg',
        min=0.0,
        min_exclusive=True,
        doc='a dwell begins once the estimated heading stays this close (at most settle_s)',
    )
    along_error_fraction: float = param(
        0.05,
        unit='-',
        min=0.0,
        min_exclusive=True,
        max=1.0,
        doc='along-pipe error at a station / distance sailed since the last seen face',
    )


@dataclass(frozen=True, kw_only=True)
class FailsafeParams:
    """When the mission gives up: hold, then stop."""

    lateral_time_s: float = param(
        2.0, unit='s', min=0.0, doc='lateral deviation beyond tolerance this long: hold'
    )
    wall_clearance_m: float = param(
        0.0, unit='m', min=0.0, doc='hull clearance from the wall at or below this: contact'
    )
    along_std_max_m: float = param(
        0.3, unit='m', min=0.0, min_exclusive=True, doc='along-pipe 1-sigma above this: hold'
    )
    hold_time_s: float = param(
        5.0, unit='s', min=0.0, doc='a hold that lasts this long (cause still there): stop'
    )


@dataclass(frozen=True, kw_only=True)
class StationParams:
    """One place to inspect."""

    distance_m: float = param(unit='m', min=0.0, min_exclusive=True, doc='from the start end')
    inspection_headings_deg: tuple[float, ...] = param(
        unit='deg',
        min=-180.0,
        max=180.0,
        doc='headings to turn to in turn (0: along the pipe, +90: the left wall)',
    )
    dwell_s: float = param(
        unit='s', min=0.0, min_exclusive=True, doc='time held at each inspection heading'
    )

    @property
    def inspection_headings_rad(self) -> tuple[float, ...]:
        """The inspection headings in rad."""
        return tuple(math.radians(h) for h in self.inspection_headings_deg)


#: The sections of a mission file (all but ``stations``, a list).
SECTIONS: dict[str, type[Any]] = {
    'mission': MissionParams,
    'pipe': PipeParams,
    'current': CurrentParams,
    'speeds': SpeedParams,
    'tolerances': ToleranceParams,
    'failsafe': FailsafeParams,
}


@dataclass(frozen=True)
class Mission:
    """A validated mission (see :func:`load_mission`)."""

    mission: MissionParams
    pipe: PipeParams
    current: CurrentParams
    speeds: SpeedParams
    tolerances: ToleranceParams
    failsafe: FailsafeParams
    stations: tuple[StationParams, ...]
    source: str = '<mapping>'

    @property
    def half_width_m(self) -> float:
        """Half the width of the water surface, m."""
        return free_surface_half_width_m(self.pipe.diameter_m, self.pipe.water_depth_m)

    @property
    def faces_x_m(self) -> tuple[float, ...]:
        """Odom x of every face across the pipe: the start end, the junctions, the far end."""
        return (0.0, *self.pipe.junctions_m, self.pipe.length_m)

    def environment_changes(self) -> dict[str, Any]:
        """The ``environment`` keys a mission sets: the pipe, its faces, the start, the current."""
        return {
            'geometry': 'pipe',
            'pipe_diameter_m': self.pipe.diameter_m,
            'pipe_water_depth_m': self.pipe.water_depth_m,
            'pipe_centre_y_m': self.pipe.axis_y_m,
            'pipe_faces_x_m': self.faces_x_m,
            'start_x_m': self.mission.start_distance_m,
            'start_y_m': self.pipe.axis_y_m,
            'start_yaw_rad': 0.0,
            'current_speed_m_s': self.current.speed_m_s,
            'current_direction_rad': math.pi if self.current.direction == 'against' else 0.0,
        }

    def config_changes(self) -> dict[str, dict[str, Any]]:
        """Every configuration key a mission sets, by section: the pipe, its faces, the
        start and the current in ``environment`` (:meth:`environment_changes`),
        ``mission.integral_frame`` as ``controller.integral_frame``.  What
        :meth:`apply_to` writes and a mission graph gives every node."""
        return {
            'environment': self.environment_changes(),
            'controller': {'integral_frame': self.mission.integral_frame},
        }

    def apply_to(self, config: Config) -> Config:
        """Return ``config`` with :meth:`config_changes`, checked with :meth:`check_fits`.

        :raises MissionFileError: the vehicle of ``config`` does not fit (named).
        """
        out = config
        try:
            for section, changes in self.config_changes().items():
                out = out.replace(section, **changes)
        except ConfigError as exc:
            raise MissionFileError(f'{self.source}: {exc}') from None
        self.check_fits(out)
        return out

    def check_fits(self, config: Config) -> None:
        """Check that the vehicle of ``config`` fits this pipe at its start and stations.

        The hull (``vehicle.hull_radius_m``, a plan-view circle, so any heading) must
        clear the waterline's walls by the lateral tolerance, and each end by its
        radius at the start and at every station.

        :raises MissionFileError: naming the key and by how much it misses.
        """
        hull = config.vehicle.hull_radius_m
        if self.mission.calibrate_s > 0.0:
            reach = self.mission.start_distance_m - config.lidar.left_offset_m[1]
            _require(
                self,
                self.mission.calibrate_heading_deg != 90.0 or reach <= config.lidar.max_range_m,
                'mission.start_distance_m',
                self.mission.start_distance_m,
                f'calibrating at +90 deg, the left ranger is {reach:.3f} m from the start '
                f'end: beyond lidar.max_range_m = {config.lidar.max_range_m}',
            )
        room = self.half_width_m - hull
        _require(
            self,
            room > self.tolerances.lateral_m,
            'tolerances.lateral_m',
            self.tolerances.lateral_m,
            f'the hull (vehicle.hull_radius_m = {hull} m) leaves {room:.3f} m to each wall '
            f'of the {2 * self.half_width_m:.3f} m wide water surface: it must exceed the '
            'lateral tolerance',
        )
        places = [('mission.start_distance_m', self.mission.start_distance_m)] + [
            (f'stations[{i}].distance_m', s.distance_m) for i, s in enumerate(self.stations)
        ]
        for key, x in places:
            _require(
                self,
                hull < x < self.pipe.length_m - hull,
                key,
                x,
                f'the hull (radius {hull} m) must clear both ends '
                f'({hull} m to {self.pipe.length_m - hull:.3f} m)',
            )


def _require(mission_or_source: Mission | str, ok: bool, key: str, value: Any, rule: str) -> None:
    source = (
        mission_or_source.source if isinstance(mission_or_source, Mission) else mission_or_source
    )
    try:
        require(ok, key, value, rule)
    except ConfigError as exc:
        raise MissionFileError(f'{source}: {exc}') from None


def _check(mission: Mission) -> None:
    """The rules that span keys."""
    pipe, src = mission.pipe, mission.source
    _require(
        src,
        pipe.water_depth_m < pipe.diameter_m,
        'pipe.water_depth_m',
        pipe.water_depth_m,
        f'must be below pipe.diameter_m = {pipe.diameter_m}',
    )
    start = mission.mission.start_distance_m
    _require(
        src, start < pipe.length_m, 'mission.start_distance_m', start, 'must be inside the pipe'
    )
    junctions = pipe.junctions_m
    for i, x in enumerate(junctions):
        _require(
            src,
            0.0 < x < pipe.length_m and (i == 0 or x > junctions[i - 1]),
            f'pipe.junctions_m[{i}]',
            x,
            f'must be inside the pipe (0 to {pipe.length_m} m) and ascending',
        )
    _require(src, bool(mission.stations), 'stations', [], 'at least one station is needed')
    previous, previous_key = start, 'mission.start_distance_m'
    for i, station in enumerate(mission.stations):
        key = f'stations[{i}]'
        _require(
            src,
            station.distance_m > previous,
            f'{key}.distance_m',
            station.distance_m,
            f'must be beyond {previous_key} = {previous} (the vehicle sails forward)',
        )
        _require(
            src,
            station.distance_m < pipe.length_m,
            f'{key}.distance_m',
            station.distance_m,
            f'must be inside the pipe (pipe.length_m = {pipe.length_m})',
        )
        _require(
            src,
            bool(station.inspection_headings_deg),
            f'{key}.inspection_headings_deg',
            [],
            'at least one heading is needed',
        )
        previous, previous_key = station.distance_m, f'{key}.distance_m'
    tol = mission.tolerances
    _require(
        src,
        tol.align_heading_deg <= tol.heading_deg,
        'tolerances.align_heading_deg',
        tol.align_heading_deg,
        f'must not exceed tolerances.heading_deg = {tol.heading_deg} (a dwell would begin '
        'outside the tolerance it is judged by)',
    )
    speeds = mission.speeds
    _require(
        src,
        speeds.align_hold_s <= speeds.settle_s,
        'speeds.align_hold_s',
        speeds.align_hold_s,
        f'must not exceed speeds.settle_s = {speeds.settle_s} (the longest an align waits)',
    )
    _require(
        src,
        speeds.approach_m_s <= speeds.cruise_m_s,
        'speeds.approach_m_s',
        speeds.approach_m_s,
        f'must not exceed speeds.cruise_m_s = {speeds.cruise_m_s}',
    )


def mission_from_mapping(raw: Mapping[str, Any], source: str = '<mapping>') -> Mission:
    """Validate a mission given as ``{section: {key: value}, 'stations': [...]}``.

    :param raw: the parsed YAML.
    :param source: what the errors call it (the file's path).
    :raises MissionFileError: naming ``source`` and the key.
    """
    if not isinstance(raw, Mapping):
        raise MissionFileError(f'{source}: must be a mapping of sections, got {raw!r}')
    known = [*SECTIONS, 'stations']
    unknown = sorted(set(raw) - set(known))
    if unknown:
        raise MissionFileError(
            f'{source}: unknown section {unknown[0]!r} (known: {", ".join(known)})'
        )
    built: dict[str, Any] = {}
    try:
        for name, cls in SECTIONS.items():
            built[name] = build_section(cls, raw.get(name) or {}, name)
        stations = raw.get('stations')
        if not isinstance(stations, list):
            raise ConfigError(f'stations = {stations!r}: must be a list of stations')
        built['stations'] = tuple(
            build_section(StationParams, s, f'stations[{i}]') for i, s in enumerate(stations)
        )
    except MissionFileError:
        raise
    except ConfigError as exc:
        raise MissionFileError(f'{source}: {exc}') from None
    mission = Mission(**built, source=source)
    _check(mission)
    return mission


def load_mission(path: Path | str) -> Mission:
    """Read and validate a mission file.

    :param path: a YAML file (format: docs/mission.md).
    :raises MissionFileError: the file cannot be read, is not YAML, or breaks a rule
        (the message names the file and the key).
    """
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise MissionFileError(f'{path}: cannot read the mission file ({exc.strerror})') from None
    return mission_from_text(text, source=str(path))


def mission_from_text(text: str, source: str = '<text>') -> Mission:
    """Validate a mission file's YAML text (a file, a parameter, a bag's ``mission/file``).

    :param source: what the text came from, for the messages.
    :raises MissionFileError: not YAML, or it breaks a rule (naming ``source`` and the key).
    """
    try:
        raw = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise MissionFileError(f'{source}: not valid YAML ({exc})') from None
    return mission_from_mapping(raw, source=source)
