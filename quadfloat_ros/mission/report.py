# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The mission report: what a run did at each station and along the way, against the goals.

:func:`mission_report` takes time series as arrays (from a pure closed loop or, later,
a bag) and gives a plain dict; :func:`report_markdown` the same as markdown tables.
Numpy for the arithmetic; the definitions are ours (docs/mission.md, The report).  No
rclpy, no plotting.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from quadfloat_ros.mission.errors import MissionReportError
from quadfloat_ros.mission.file import Mission

__all__ = ['MissionReportError', 'MissionSeries', 'mission_report', 'report_markdown']

FloatArray = NDArray[np.float64]


def _array(name: str, value: ArrayLike, shape: tuple[int, ...]) -> FloatArray:
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape != shape:
        raise MissionReportError(f'{name}: shape {arr.shape}, expected {shape}')
    return arr


@dataclass(frozen=True)
class MissionSeries:
    """One run's time series, one row per control tick (checked by :meth:`checked`).

    :ivar t_s: (N,) increasing times.
    :ivar true_pose: (N, 3) ground truth ``x, y, psi`` in odom.
    :ivar estimated_pose: (N, 3) the pose the controller used.
    :ivar setpoints: (N, 3) the mission's setpoints.
    :ivar phases: (N,) phase names (:data:`~quadfloat_ros.mission.logic.PHASES`).
    :ivar stations: (N,) the station index of each row.
    :ivar thrusts_n: (N, 4) motor thrusts.
    :ivar wall_clearance_m: (N,) the hull's true clearance from the wall.
    :ivar face_seen: (N,) a face fix was taken at that row.
    """

    t_s: ArrayLike
    true_pose: ArrayLike
    estimated_pose: ArrayLike
    setpoints: ArrayLike
    phases: Sequence[str]
    stations: ArrayLike
    thrusts_n: ArrayLike
    wall_clearance_m: ArrayLike
    face_seen: ArrayLike

    def checked(self) -> dict[str, Any]:
        """The arrays, shapes checked.

        :raises MissionReportError: naming the series whose shape does not fit, or
            times that do not increase.
        """
        t = np.asarray(self.t_s, dtype=np.float64)
        if t.ndim != 1 or t.size < 2 or not np.all(np.diff(t) > 0.0):
            raise MissionReportError('t_s: must be at least 2 increasing times')
        n = t.size
        phases = list(self.phases)
        if len(phases) != n:
            raise MissionReportError(f'phases: {len(phases)} rows, expected {n}')
        return {
            't': t,
            'true': _array('true_pose', self.true_pose, (n, 3)),
            'est': _array('estimated_pose', self.estimated_pose, (n, 3)),
            'sp': _array('setpoints', self.setpoints, (n, 3)),
            'phases': np.array(phases, dtype=object),
            'stations': _array('stations', self.stations, (n,)).astype(int),
            'thrusts': _array('thrusts_n', self.thrusts_n, (n, 4)),
            'clearance': _array('wall_clearance_m', self.wall_clearance_m, (n,)),
            'face': _array('face_seen', self.face_seen, (n,)).astype(bool),
        }


def _wrap(a: FloatArray) -> FloatArray:
    return np.asarray(np.remainder(a + np.pi, 2.0 * np.pi) - np.pi, dtype=np.float64)


def _rms(a: FloatArray) -> float:
    return float(np.sqrt(np.mean(a * a))) if a.size else math.nan


def _peak(a: FloatArray) -> float:
    return float(np.max(np.abs(a))) if a.size else math.nan


def _dwell_rows(
    phases: NDArray[Any],
    stations: NDArray[np.int_],
    heading_sp: FloatArray,
    station: int,
    heading: float,
) -> NDArray[np.int_]:
    """The rows of the station's dwell at one inspection heading (a hold between its
    parts is not dwell: it is left out)."""
    at = np.abs(_wrap(heading_sp - heading)) < 1e-9
    return np.flatnonzero((phases == 'dwell') & (stations == station) & at)


def mission_report(mission: Mission, series: MissionSeries) -> dict[str, Any]:
    """Per station and along the way, with the goals met or missed.

    Per station: the arrival time (first ``arrive`` row), the along-pipe error of the
    estimate then, the distance sailed (true) since the last face fix or the start,
    and per dwell the lateral, along and heading errors of the *true* pose from the
    station's point and inspection heading (RMS, peak) and the share of the dwell's
    rows within both ``tolerances.lateral_m`` and ``tolerances.heading_deg``.  Along
    the way (sail and approach rows): the lateral deviation RMS and peak.  Over the
    run: wall contacts (episodes with clearance <= 0, and their time), thrust used
    (the integral of the four thrusts), the along-pipe error of the estimate.

    :raises MissionReportError: series that do not fit together.
    """
    a = series.checked()
    t, true, est, phases, stations = a['t'], a['true'], a['est'], a['phases'], a['stations']
    dt = np.diff(t, append=t[-1])
    axis = mission.pipe.axis_y_m
    tol = mission.tolerances
    lateral = true[:, 1] - axis
    travelled = np.concatenate([[0.0], np.cumsum(np.abs(np.diff(true[:, 0])))])
    out_stations = []
    for i, station in enumerate(mission.stations):
        arrived = np.flatnonzero((phases == 'arrive') & (stations == i))
        entry: dict[str, Any] = {'station': i, 'distance_m': station.distance_m}
        if arrived.size == 0:
            entry.update(arrival_s=math.nan, reached=False, dwells=[])
            out_stations.append(entry)
            continue
        k = int(arrived[0])
        faces = np.flatnonzero(a['face'][: k + 1])
        since = travelled[k] - (travelled[int(faces[-1])] if faces.size else 0.0)
        along_err = float(est[k, 0] - true[k, 0])
        entry.update(
            arrival_s=float(t[k]),
            reached=True,
            along_error_m=along_err,
            distance_since_face_m=float(since),
            along_error_fraction=abs(along_err) / since if since > 0.0 else math.nan,
        )
        dwells = []
        for heading in station.inspection_headings_rad:
            rows = _dwell_rows(phases, stations, a['sp'][:, 2], i, heading)
            if rows.size == 0:
                continue
            lat = lateral[rows]
            along = true[rows, 0] - station.distance_m
            head = _wrap(true[rows, 2] - heading)
            ok = (np.abs(lat) <= tol.lateral_m) & (np.abs(head) <= math.radians(tol.heading_deg))
            dwells.append(
                {
                    'heading_deg': math.degrees(heading),
                    'duration_s': float(np.sum(dt[rows])),
                    'lateral_rms_m': _rms(lat),
                    'lateral_peak_m': _peak(lat),
                    'along_rms_m': _rms(along),
                    'along_peak_m': _peak(along),
                    'heading_rms_deg': math.degrees(_rms(head)),
                    'heading_peak_deg': math.degrees(_peak(head)),
                    'within_share': float(np.mean(ok)),
                }
            )
        entry['dwells'] = dwells
        out_stations.append(entry)
    moving = np.isin(phases, ['sail', 'approach', 'return'])
    contact = a['clearance'] <= 0.0
    episodes = int(np.sum(contact[1:] & ~contact[:-1]) + (1 if contact[0] else 0))
    thrust = a['thrusts'].sum(axis=1)
    along_error = est[:, 0] - true[:, 0]
    way = {
        'duration_s': float(t[-1] - t[0]),
        'final_phase': str(phases[-1]),
        'lateral_rms_m': _rms(lateral[moving]),
        'lateral_peak_m': _peak(lateral[moving]),
        'lateral_peak_all_m': _peak(lateral),
        'wall_contacts': episodes,
        'wall_contact_s': float(np.sum(dt[contact])),
        'thrust_impulse_n_s': float(np.sum(thrust * dt)),
        'thrust_mean_n': float(np.sum(thrust * dt) / max(t[-1] - t[0], 1e-12)),
        'along_error_rms_m': _rms(along_error),
        'along_error_peak_m': _peak(along_error),
        'face_fixes': int(np.sum(a['face'])),
    }
    return {
        'mission': mission.mission.name,
        'stations': out_stations,
        'along_the_way': way,
        'goals': _goals(mission, out_stations, way),
    }


def _goals(
    mission: Mission, stations: Sequence[dict[str, Any]], way: dict[str, Any]
) -> list[dict[str, Any]]:
    """Each goal: its limit, the value reached, met or not, and the margin."""
    tol = mission.tolerances
    dwells = [d for s in stations for d in s['dwells']]
    missing = sum(1 for s in stations if not s['reached'])
    fractions = [s['along_error_fraction'] for s in stations if s['reached']]

    def goal(name: str, value: float, limit: float, unit: str) -> dict[str, Any]:
        met = bool(value <= limit) if math.isfinite(float(value)) else False
        return {'goal': name, 'value': value, 'limit': limit, 'unit': unit, 'met': met}

    worst = max((d['heading_peak_deg'] for d in dwells), default=math.nan)
    return [
        goal('stations not reached', missing, 0, ''),
        goal('lateral deviation (peak, whole run)', way['lateral_peak_all_m'], tol.lateral_m, 'm'),
        goal('heading error during each dwell (peak)', worst, tol.heading_deg, 'deg'),
        goal(
            'along-pipe error at each station / distance since the last face (worst)',
            max(fractions, default=math.nan),
            tol.along_error_fraction,
            '',
        ),
        goal('wall contacts', way['wall_contacts'], 0, ''),
    ]


def _fmt(value: Any, digits: int = 3) -> str:
    if isinstance(value, bool):
        return 'yes' if value else 'no'
    if isinstance(value, float):
        return 'n/a' if math.isnan(value) else f'{value:.{digits}f}'
    return str(value)


def report_markdown(report: dict[str, Any]) -> str:
    """The report as markdown: the goals, each station's dwells, along the way."""
    lines = [f'### Mission `{report["mission"]}`', '', '| goal | value | limit | met |']
    lines.append('|---|---|---|---|')
    for g in report['goals']:
        lines.append(
            f'| {g["goal"]} | {_fmt(g["value"])} {g["unit"]} | {_fmt(g["limit"])} {g["unit"]} | '
            f'{"met" if g["met"] else "**missed**"} |'
        )
    lines += [
        '',
        '| station | arrival s | along error m | since face m | heading deg '
        '| lateral RMS / peak m | along RMS m | heading RMS / peak deg | within tol |',
        '|---|---|---|---|---|---|---|---|---|',
    ]
    for s in report['stations']:
        if not s['reached']:
            lines.append(f'| {s["station"]} (at {s["distance_m"]} m) | not reached |||||||')
            continue
        for d in s['dwells']:
            lines.append(
                f'| {s["station"]} (at {s["distance_m"]} m) | {_fmt(s["arrival_s"], 1)} | '
                f'{_fmt(s["along_error_m"])} | {_fmt(s["distance_since_face_m"], 2)} | '
                f'{d["heading_deg"]:+.0f} | {_fmt(d["lateral_rms_m"])} / '
                f'{_fmt(d["lateral_peak_m"])} | {_fmt(d["along_rms_m"])} | '
                f'{_fmt(d["heading_rms_deg"], 2)} / {_fmt(d["heading_peak_deg"], 2)} | '
                f'{100.0 * d["within_share"]:.0f} % |'
            )
    w = report['along_the_way']
    lines += [
        '',
        '| along the way | value |',
        '|---|---|',
        f'| duration | {_fmt(w["duration_s"], 1)} s (ends in `{w["final_phase"]}`) |',
        f'| lateral deviation sailing, RMS / peak | {_fmt(w["lateral_rms_m"])} / '
        f'{_fmt(w["lateral_peak_m"])} m |',
        f'| wall contacts | {w["wall_contacts"]} ({_fmt(w["wall_contact_s"], 2)} s) |',
        f'| thrust used | {_fmt(w["thrust_impulse_n_s"], 0)} N s (mean '
        f'{_fmt(w["thrust_mean_n"], 2)} N) |',
        f'| along-pipe error of the estimate, RMS / peak | {_fmt(w["along_error_rms_m"])} / '
        f'{_fmt(w["along_error_peak_m"])} m ({w["face_fixes"]} face fixes) |',
    ]
    return '\n'.join(lines) + '\n'
