# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The mission report rebuilt from a bag: a mission graph's topics back into a
:class:`~quadfloat_ros.mission.MissionSeries`.

A mission bag carries its mission (``mission/file``, the file's YAML text, latched) and,
every control tick, ``mission/status`` (one ``DiagnosticStatus`` named ``mission``: the
phase, the station, the setpoint, the face fix, the failsafe cause; docs/mission.md, The
mission on the graph).  :func:`read_mission_bag` turns it, with ``mission/pose`` (the
estimate), ``sim/ground_truth`` (the truth) and ``motors/thrust_cmd`` (the thrusts),
into the report's series; :func:`write_mission_report` writes the report and the figure.

The alignment: the rows are the control ticks, the header stamps of ``mission/status``
(one per tick).  Every other topic is read by header stamp
(:func:`~quadfloat_ros.analysis.series.read_series`) and sampled at each tick as the
newest message stamped at or before it
(:func:`~quadfloat_ros.analysis.series.zero_order_hold`): the truth and the thrusts,
stamped with the tick in a lockstep graph, exactly.  The estimate, published at the
LiDAR's rate (33 Hz), is interpolated linearly between its samples: held from its last
sample, it would lag the truth by up to 30 ms of motion (3 mm at 0.1 m/s: 2.7 mm of the
along-pipe error's peak in the test's run), where the dead reckoning between LiDAR
ticks is within 3 um of the straight line.  The rows start at the first tick that has
all of them.  The wall clearance is the hull's, from the true pose and the mission's
pipe (:meth:`~quadfloat_ros.safety.supervisor_types.Bounds.clearance_m`).  Ours: the
status's decoding and the alignment rule; the report is
:func:`~quadfloat_ros.mission.report.mission_report`, the figure
:func:`~quadfloat_ros.analysis.plotting.mission.draw_mission`.  No rclpy.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from quadfloat_ros.analysis.errors import ReplayError
from quadfloat_ros.analysis.series import (
    TOPICS,
    find_namespace,
    open_reader,
    read_series,
    zero_order_hold,
)
from quadfloat_ros.bag import BagReader, MissingTopicError
from quadfloat_ros.mission.file import Mission, mission_from_text
from quadfloat_ros.mission.logic import PHASES
from quadfloat_ros.mission.report import MissionSeries, mission_report, report_markdown
from quadfloat_ros.mission.status import STATUS_KEYS, STATUS_NAME
from quadfloat_ros.model.environment import Environment
from quadfloat_ros.params import Config, load_config
from quadfloat_ros.safety.supervisor_types import Bounds
from quadfloat_ros.sim.schedule import NS_PER_S

__all__ = [
    'MISSION_TOPICS',
    'STATUS_NAME',
    'STATUS_KEYS',
    'MissionBag',
    'is_mission_bag',
    'read_mission',
    'status_row',
    'read_mission_bag',
    'mission_series_from_bag',
    'write_mission_report',
]

#: The mission graph's topics the report reads (relative names).
MISSION_TOPICS = {'file': 'mission/file', 'status': 'mission/status', 'pose': 'mission/pose'}
#: The values the report cannot do without; the others, missing, are NaN or empty.
REQUIRED_KEYS = (
    'phase',
    'station',
    'heading_setpoint_deg',
    'setpoint_x_m',
    'setpoint_y_m',
    'face_fix',
)
#: The columns of a decoded status row (:func:`status_row`).
STATUS_COLUMNS = (
    'phase',
    'station',
    'heading_setpoint_rad',
    'setpoint_x_m',
    'setpoint_y_m',
    'along_std_m',
    'current_estimate_m_s',
    'face_fix',
    'level',
)
#: A heading setpoint within this of one of the mission's headings is that heading: the
#: status carries degrees as text, and the report finds a dwell's rows by its heading.
HEADING_SNAP_RAD = 1e-6
#: The figure's and the reports' names in the output directory.
REPORT_FILES = ('mission_report.md', 'mission_report.json', 'mission_report.png')

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class MissionBag:
    """A mission bag as arrays: the mission, its series and what the status said besides.

    :ivar mission: the mission of ``mission/file``.
    :ivar series: one row per control tick (the module docstring says how aligned).
    :ivar along_std_m: (N,) the along-pipe 1-sigma the mission node reported.
    :ivar current_estimate_m_s: (N,) its current estimate.
    :ivar trips: each hold or stop: ``{'t_s', 'phase', 'cause', 'detail'}``, when the
        status's phase and cause changed to it.
    :ivar namespace: the vehicle's namespace in the bag (``''``: none).
    """

    mission: Mission
    series: MissionSeries
    along_std_m: FloatArray
    current_estimate_m_s: FloatArray
    trips: tuple[dict[str, Any], ...]
    namespace: str = ''


def is_mission_bag(topics: Sequence[str]) -> bool:
    """Whether a bag's topics include a mission's ``mission/file`` (any namespace)."""
    anchor = MISSION_TOPICS['file']
    return any(t == '/' + anchor or t.endswith('/' + anchor) for t in topics)


def _values(msg: Any) -> dict[str, str]:
    """The ``mission`` status's values of a DiagnosticArray.

    :raises ValueError: no such status, or a value missing (read_series then leaves the
        message out, with a warning).
    """
    for status in msg.status:
        if status.name == STATUS_NAME:
            values = {kv.key: kv.value for kv in status.values}
            if missing := [k for k in REQUIRED_KEYS if k not in values]:
                raise ValueError(f'status {STATUS_NAME!r} has no value {", ".join(missing)}')
            for key in ('along_std_m', 'current_estimate_m_s'):
                values.setdefault(key, 'nan')
            for key in ('cause', 'detail'):
                values.setdefault(key, '')
            level = status.level  # an int from rosbags, bytes from rclpy
            values['level'] = str(level if isinstance(level, int) else ord(level))
            return values
    raise ValueError(f'no DiagnosticStatus named {STATUS_NAME!r}')


def status_row(values: dict[str, str]) -> list[float]:
    """One status's values as the numbers of :data:`STATUS_COLUMNS` (the phase as its
    index in :data:`~quadfloat_ros.mission.logic.PHASES`, the heading in rad).

    :raises ValueError: a phase that is not one of the mission's, or a number that is not.
    """
    phase = values['phase']
    if phase not in PHASES:
        raise ValueError(f'phase {phase!r} is not one of {", ".join(PHASES)}')
    return [
        float(PHASES.index(phase)),
        float(int(float(values['station']))),
        math.radians(float(values['heading_setpoint_deg'])),
        float(values['setpoint_x_m']),
        float(values['setpoint_y_m']),
        float(values['along_std_m']),
        float(values['current_estimate_m_s']),
        1.0 if values['face_fix'].strip().lower() in ('1', 'true') else 0.0,
        float(values['level']),
    ]


def read_mission(reader: BagReader, topic: str) -> Mission:
    """The mission of a bag's first ``mission/file`` message (``topic``, namespaced).

    :raises ReplayError: no message.
    :raises MissionFileError: a text that is not YAML, or a mission file that breaks a
        rule (naming the bag, the topic and the key).
    """
    for msg in reader.messages([topic]):
        text = reader.deserialize(msg.data, msg.msgtype).data
        return mission_from_text(text, source=f'bag {reader.source}: {topic}')
    raise ReplayError(f'bag {reader.source}: {topic} has no message (the mission file)')


def _snap_headings(heading: FloatArray, mission: Mission) -> FloatArray:
    """Headings within :data:`HEADING_SNAP_RAD` of the mission's (inspection, 0 along
    the pipe, the calibration's) set to them exactly."""
    targets = {0.0, math.radians(mission.mission.calibrate_heading_deg)}
    for station in mission.stations:
        targets.update(station.inspection_headings_rad)
    out = heading.copy()
    for target in targets:
        out[np.abs(out - target) < HEADING_SNAP_RAD] = target
    return out


def _interpolate(
    t_ns: NDArray[np.int64], values: FloatArray, at_ns: NDArray[np.int64]
) -> FloatArray:
    """The estimate (x, y, yaw) at each tick: linear between its samples (the heading
    unwrapped first), held before the first and after the last."""
    t, at = t_ns.astype(np.float64), at_ns.astype(np.float64)
    cols = [values[:, 0], values[:, 1], np.unwrap(values[:, 2])]
    out = np.column_stack([np.interp(at, t, c) for c in cols])
    out[:, 2] = np.remainder(out[:, 2] + np.pi, 2.0 * np.pi) - np.pi
    return out


def _trips(
    t_ns: NDArray[np.int64], text: dict[int, tuple[str, str, str]]
) -> tuple[dict[str, Any], ...]:
    """Each change to a hold or a stop with a cause, from the statuses' texts by stamp."""
    out = []
    last: tuple[str, str] | None = None
    for stamp in t_ns:
        phase, cause, detail = text.get(int(stamp), ('', '', ''))
        key = (phase, cause)
        if cause and key != last:
            out.append(
                {'t_s': int(stamp) / NS_PER_S, 'phase': phase, 'cause': cause, 'detail': detail}
            )
        last = key if cause else None
    return tuple(out)


def read_mission_bag(
    bag: Path | str | BagReader, config: Config | None = None, namespace: str | None = None
) -> MissionBag:
    """Read a mission bag into the report's series (the module docstring says how).

    :param bag: the bag directory (or an open reader).
    :param config: the vehicle's configuration (its ``vehicle.hull_radius_m`` gives the
        wall clearance); default: the package's.
    :param namespace: the vehicle's namespace (default: the only one with a mission).
    :raises MissingTopicError: not a mission's bag (no ``mission/file``, named), or a
        topic the report needs is missing (named).
    :raises ReplayError: the mission file does not parse, or no tick has every topic.
    """
    reader, opened = open_reader(bag)
    try:
        names = list(reader.topics)
        if namespace is None and not is_mission_bag(names):
            raise MissingTopicError(
                f"bag {reader.source} is not a mission's: it has no {MISSION_TOPICS['file']} "
                f'topic (the mission node publishes the mission file there, latched); it has '
                f'{", ".join(sorted(names)) or "no topics"}',
                path=reader.source,
                topics=[MISSION_TOPICS['file']],
            )
        ns = find_namespace(names, MISSION_TOPICS['file'], namespace)
        topic = {k: f'{ns}/{v}' for k, v in MISSION_TOPICS.items()}
        topic.update(truth=f'{ns}/{TOPICS["truth"]}', thrust=f'{ns}/{TOPICS["thrust"]}')
        mission = read_mission(reader, topic['file'])
        text: dict[int, tuple[str, str, str]] = {}

        def status(msg: Any) -> list[float]:
            values = _values(msg)
            stamp = int(msg.header.stamp.sec) * NS_PER_S + int(msg.header.stamp.nanosec)
            text[stamp] = (values['phase'], values['cause'], values['detail'])
            return status_row(values)

        wanted = [topic[k] for k in ('status', 'pose', 'truth', 'thrust')]
        series = read_series(reader, wanted, {topic['status']: (STATUS_COLUMNS, status)})
    finally:
        if opened:
            reader.close()
    st, pose, truth, thrust = (series[t] for t in wanted)
    for s in (st, pose, truth, thrust):
        if len(s) == 0:
            raise ReplayError(f'bag {reader.source}: {s.topic} has no message that decodes')
    first = max(int(s.t_ns[0]) for s in (pose, truth, thrust))
    keep = st.t_ns >= first
    if np.count_nonzero(keep) < 2:
        raise ReplayError(
            f'bag {reader.source}: fewer than 2 ticks of {st.topic} at or after the first '
            f'message of {pose.topic}, {truth.topic} and {thrust.topic}'
        )
    ticks = st.t_ns[keep]
    rows = st.values[keep]
    true = zero_order_hold(truth.t_ns, truth.values[:, [0, 1, 5]], ticks)
    est = _interpolate(pose.t_ns, pose.values, ticks)
    # A thrust command the plant rejects (names that are not the motors') is no thrust.
    thrusts = np.nan_to_num(zero_order_hold(thrust.t_ns, thrust.values, ticks), nan=0.0)
    config = mission.apply_to(config if config is not None else load_config())
    bounds = Bounds(Environment(config.environment), config.vehicle.hull_radius_m)
    clearance = np.array([bounds.clearance_m(float(x), float(y)) for x, y in true[:, :2]])
    heading = _snap_headings(rows[:, 2], mission)
    out = MissionSeries(
        t_s=ticks.astype(np.float64) / NS_PER_S,
        true_pose=true,
        estimated_pose=est,
        setpoints=np.column_stack([rows[:, 3], rows[:, 4], heading]),
        phases=[PHASES[int(i)] for i in rows[:, 0]],
        stations=rows[:, 1].astype(int),
        thrusts_n=thrusts,
        wall_clearance_m=clearance,
        face_seen=rows[:, 7] > 0.5,
    )
    return MissionBag(mission, out, rows[:, 5], rows[:, 6], _trips(ticks, text), ns)


def mission_series_from_bag(
    bag_dir: Path | str, config: Config | None = None, namespace: str | None = None
) -> tuple[Mission, MissionSeries]:
    """The mission and its series of a mission bag (:func:`read_mission_bag`)."""
    read = read_mission_bag(bag_dir, config, namespace)
    return read.mission, read.series


def _finite(value: Any) -> Any:
    """JSON without NaN: non-finite floats as null, recursively."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    return value


def _ending(report: dict[str, Any], trips: Sequence[dict[str, Any]]) -> str:
    """How the run ended, one sentence (a stop named with its cause)."""
    way = report['along_the_way']
    final = way['final_phase']
    if final == 'done':
        return f'The mission completed (`done`) after {way["duration_s"]:.1f} s.'
    stop = next((t for t in reversed(trips) if t['phase'] == final), None)
    if stop is not None:
        return (
            f'The mission ended early: `{final}` at {stop["t_s"]:.2f} s, '
            f'failsafe({stop["cause"]}){": " + stop["detail"] if stop["detail"] else ""}.'
        )
    return f'The mission ended early: the bag ends in `{final}` after {way["duration_s"]:.1f} s.'


def write_mission_report(
    bag_dir: Path | str | BagReader,
    out_dir: Path | str,
    *,
    config: Config | None = None,
    namespace: str | None = None,
    figure: bool = True,
) -> dict[str, Any]:
    """Write ``mission_report.md``, ``mission_report.json`` and the figure
    ``mission_report.png`` (with its SVG) of a mission bag into ``out_dir``.

    :param bag_dir: the bag directory (or an open reader).
    :param config: the vehicle's configuration (default: the package's).
    :param figure: draw the figure too.
    :return: the report (:func:`~quadfloat_ros.mission.report.mission_report`'s, with
        ``bag``, ``ending``, ``trips`` and ``files``, the paths written).
    :raises MissingTopicError: not a mission's bag (no ``mission/file``).
    """
    from quadfloat_ros.analysis.plotting import draw_mission, save

    read = read_mission_bag(bag_dir, config, namespace)
    report = mission_report(read.mission, read.series)
    source = Path(bag_dir.source if isinstance(bag_dir, BagReader) else bag_dir)
    report['bag'] = str(source)
    report['trips'] = list(read.trips)
    report['ending'] = _ending(report, read.trips)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    md, js, png = (out / name for name in REPORT_FILES)
    files = [md, js]
    if figure:
        cfg = config if config is not None else load_config()
        title = f'{read.mission.mission.name}: {source.name}'
        drawn = draw_mission(read.mission, read.series, cfg.vehicle.hull_radius_m, title)
        files += save(drawn, png)
    report['files'] = [str(f) for f in files]
    lines = [report_markdown(report), report['ending']]
    for trip in read.trips:
        detail = f': {trip["detail"]}' if trip['detail'] else ''
        lines.append(f'- {trip["t_s"]:.2f} s: `{trip["phase"]}`, {trip["cause"]}{detail}')
    md.write_text('\n'.join(lines) + '\n')
    js.write_text(json.dumps(_finite(report), indent=2) + '\n')
    return report
