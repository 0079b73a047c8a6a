# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The mission report from a bag: a pure closed-loop run written as the mission graph's
topics, read back, against the report of the same run computed directly."""

import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from quadfloat_ros.analysis.mission_bag import (
    MISSION_TOPICS,
    STATUS_NAME,
    mission_series_from_bag,
    read_mission_bag,
    write_mission_report,
)
from quadfloat_ros.bag import BagWriter, MissingTopicError, kilted_typestore
from quadfloat_ros.cli.main import main as cli_main
from quadfloat_ros.mission import mission_from_mapping, mission_report, simulate_mission
from quadfloat_ros.model.geometry import quaternion_from_euler
from quadfloat_ros.params import load_config
from quadfloat_ros.safety.limits import MOTOR_NAMES
from quadfloat_ros.sim.schedule import NS_PER_S, LidarSchedule

EXAMPLE = Path(__file__).resolve().parent.parent / 'config' / 'mission_pipe.yaml'
CONFIG = load_config()
TS = kilted_typestore()
T = TS.types


def _short_text(**failsafe) -> str:
    """The example cut to 17 s of mission: no calibration, one station 0.5 m ahead
    inspected at +90 degrees (the left ranger then sees the start end 1 m behind)."""
    raw = yaml.safe_load(EXAMPLE.read_text())
    raw['mission']['calibrate_s'] = 0.0
    raw['speeds'].update(settle_s=1.0, turn_rate_deg_s=45.0, slow_down_distance_m=0.1)
    raw['stations'] = [{'distance_m': 1.0, 'inspection_headings_deg': [90.0], 'dwell_s': 2.0}]
    raw['failsafe'].update(failsafe)
    return yaml.safe_dump(raw, sort_keys=False)


def _header(t_ns: int, frame: str = 'odom'):
    stamp = T['builtin_interfaces/msg/Time'](sec=t_ns // NS_PER_S, nanosec=t_ns % NS_PER_S)
    return T['std_msgs/msg/Header'](stamp=stamp, frame_id=frame)


def _pose(x: float, y: float, psi: float):
    q = quaternion_from_euler(0.0, 0.0, psi)
    return T['geometry_msgs/msg/PoseWithCovariance'](
        pose=T['geometry_msgs/msg/Pose'](
            position=T['geometry_msgs/msg/Point'](x=x, y=y, z=0.0),
            orientation=T['geometry_msgs/msg/Quaternion'](x=q[0], y=q[1], z=q[2], w=q[3]),
        ),
        covariance=np.zeros(36),
    )


def _status(t_ns, mission, phase, station, sp, face, std, current, cause, detail):
    level = {'hold': 1, 'stopped': 2}.get(phase, 0)
    values = {
        'phase': phase,
        'station': str(station),
        'heading_setpoint_deg': repr(math.degrees(sp[2])),
        'setpoint_x_m': repr(float(sp[0])),
        'setpoint_y_m': repr(float(sp[1])),
        'along_std_m': repr(float(std)),
        'current_estimate_m_s': repr(float(current)),
        'face_fix': '1' if face else '0',
        'cause': cause,
        'detail': detail,
    }
    kv = T['diagnostic_msgs/msg/KeyValue']
    return T['diagnostic_msgs/msg/DiagnosticArray'](
        header=_header(t_ns),
        status=[
            T['diagnostic_msgs/msg/DiagnosticStatus'](
                level=level,
                name=STATUS_NAME,
                message=phase,
                hardware_id=mission.mission.name,
                values=[kv(key=k, value=v) for k, v in values.items()],
            )
        ],
    )


def write_mission_bag(path: Path, text: str, mission, run) -> Path:
    """The run as the mission graph records it: the mission file once, the status, the
    truth and the thrusts every tick, the mission's pose at the LiDAR's ticks only."""
    s = run.series
    schedule = LidarSchedule(CONFIG.plant.control_rate_hz, CONFIG.lidar.rate_hz)
    vec = T['geometry_msgs/msg/Vector3']
    twist = T['geometry_msgs/msg/TwistWithCovariance'](
        twist=T['geometry_msgs/msg/Twist'](linear=vec(x=0, y=0, z=0), angular=vec(x=0, y=0, z=0)),
        covariance=np.zeros(36),
    )
    types = {
        'file': 'std_msgs/msg/String',
        'status': 'diagnostic_msgs/msg/DiagnosticArray',
        'pose': 'geometry_msgs/msg/PoseWithCovarianceStamped',
        'truth': 'nav_msgs/msg/Odometry',
        'thrust': 'sensor_msgs/msg/JointState',
    }
    topics = {**{k: '/' + v for k, v in MISSION_TOPICS.items()}}
    topics.update(truth='/sim/ground_truth', thrust='/motors/thrust_cmd')

    def write(w, kind, t_ns, msg):
        w.write(topics[kind], t_ns, TS.serialize_cdr(msg, types[kind]))

    with BagWriter(path, 'mcap') as w:
        for kind in types:
            w.add_topic(topics[kind], types[kind], '')
        write(w, 'file', 0, T['std_msgs/msg/String'](data=text))
        for i, t in enumerate(s.t_s):
            t_ns = int(round(t * NS_PER_S))
            phase = s.phases[i]
            trip = next((tr for tr in reversed(run.trips) if tr.stamp_ns <= t_ns), None)
            cause, detail = (
                (trip.cause, trip.detail) if phase in ('hold', 'stopped') and trip else ('', '')
            )
            write(
                w,
                'status',
                t_ns,
                _status(
                    t_ns, mission, phase, s.stations[i], s.setpoints[i], s.face_seen[i],
                    run.along_std_m[i], run.current_estimate_m_s[i], cause, detail,
                ),
            )  # fmt: skip
            if schedule.is_sample(t_ns):
                pose = T['geometry_msgs/msg/PoseWithCovarianceStamped'](
                    header=_header(t_ns), pose=_pose(*s.estimated_pose[i])
                )
                write(w, 'pose', t_ns, pose)
            truth = T['nav_msgs/msg/Odometry'](
                header=_header(t_ns),
                child_frame_id='base_link',
                pose=_pose(*s.true_pose[i]),
                twist=twist,
            )
            write(w, 'truth', t_ns, truth)
            thrust = T['sensor_msgs/msg/JointState'](
                header=_header(t_ns, ''),
                name=list(MOTOR_NAMES),
                position=np.zeros(0),
                velocity=np.zeros(0),
                effort=np.asarray(s.thrusts_n[i], dtype=np.float64),
            )
            write(w, 'thrust', t_ns, thrust)
    return path


@pytest.fixture(scope='module')
def done_run(tmp_path_factory):
    """The short mission to its end (17.6 s of it), and its bag."""
    text = _short_text()
    mission = mission_from_mapping(yaml.safe_load(text), source='short')
    run = simulate_mission(mission, CONFIG, seed=2, max_duration_s=60.0)
    bag = write_mission_bag(tmp_path_factory.mktemp('done') / 'bag', text, mission, run)
    return text, mission, run, bag


def _flat(value, prefix=''):
    """Every number of a nested report, by its path."""
    if isinstance(value, dict):
        items = [(f'{prefix}.{key}', item) for key, item in value.items()]
    elif isinstance(value, list):
        items = [(f'{prefix}[{i}]', item) for i, item in enumerate(value)]
    else:
        return {prefix: value}
    return {k: v for path, item in items for k, v in _flat(item, path).items()}


#: What only the estimate gives, which the bag has at the LiDAR's ticks (33 Hz) where
#: the pure loop has it every tick (the dead reckoning between): interpolated linearly
#: between them, it is 3 um off at most here (held, it would be 2.7 mm); the other
#: fields agree to 1e-9.
ESTIMATE_FIELDS = (
    'along_error_m',
    'along_error_fraction',
    'along_error_rms_m',
    'along_error_peak_m',
)


def test_the_report_from_the_bag_is_the_report_of_the_run(done_run, tmp_path):
    text, mission, run, bag = done_run
    direct = mission_report(mission, run.series)
    assert direct['along_the_way']['final_phase'] == 'done'
    assert direct['stations'][0]['reached'] and direct['along_the_way']['face_fixes'] > 10
    read_mission, series = mission_series_from_bag(bag)
    assert read_mission == mission_from_mapping(yaml.safe_load(text), source=read_mission.source)
    assert list(series.phases) == list(run.series.phases)
    np.testing.assert_allclose(series.true_pose, run.series.true_pose, atol=1e-12)
    np.testing.assert_allclose(series.setpoints, run.series.setpoints, atol=1e-12)
    np.testing.assert_allclose(series.wall_clearance_m, run.series.wall_clearance_m, atol=1e-12)
    from_bag = mission_report(read_mission, series)
    a, b = _flat(direct), _flat(from_bag)
    assert a.keys() == b.keys()
    estimate = {k for k in a if k.rsplit('.', 1)[-1] in ESTIMATE_FIELDS}
    assert len(estimate) == 4  # the station's two, along the way two
    (goal,) = [i for i, g in enumerate(direct['goals']) if g['goal'].startswith('along-pipe')]
    since = direct['stations'][0]['distance_since_face_m']
    for key, value in a.items():
        if key in estimate or key == f'.goals[{goal}].value':
            # 0.1 mm (measured: 3 um); as a fraction, 0.1 mm of the distance sailed.
            tol = 1e-4 / since if 'fraction' in key or 'goals' in key else 1e-4
            assert b[key] == pytest.approx(value, abs=tol), key
        elif isinstance(value, float):
            assert b[key] == pytest.approx(value, rel=1e-9, abs=1e-12, nan_ok=True), key
        else:
            assert b[key] == value, key


def test_a_stopped_mission_gets_its_report_saying_so(tmp_path):
    # The along-pipe 1-sigma starts at 2 cm (the start) and grows: past 3 cm, hold; 1 s on, stop.
    text = _short_text(along_std_max_m=0.03, hold_time_s=1.0)
    mission = mission_from_mapping(yaml.safe_load(text), source='stops')
    run = simulate_mission(mission, CONFIG, seed=2, max_duration_s=60.0)
    assert [t.cause for t in run.trips][-1] == 'mission_along_uncertainty'
    bag = write_mission_bag(tmp_path / 'bag', text, mission, run)
    report = write_mission_report(bag, tmp_path / 'out')
    assert report['along_the_way']['final_phase'] == 'stopped'
    assert [t['phase'] for t in report['trips']] == ['hold', 'stopped']
    stop = report['trips'][-1]
    assert stop['t_s'] == pytest.approx(run.trips[-1].stamp_ns / NS_PER_S)
    assert stop['t_s'] - report['trips'][0]['t_s'] == pytest.approx(1.0, abs=0.02)
    md = (tmp_path / 'out' / 'mission_report.md').read_text()
    assert f'`stopped` at {stop["t_s"]:.2f} s, failsafe(mission_along_uncertainty)' in md
    assert '| 0 (at 1.0 m) | not reached |' in md
    saved = json.loads((tmp_path / 'out' / 'mission_report.json').read_text())
    assert saved['stations'][0]['arrival_s'] is None  # NaN: not reached
    assert (tmp_path / 'out' / 'mission_report.png').stat().st_size > 10_000


def test_a_bag_without_the_mission_file_is_named_for_it(tmp_path):
    bag = tmp_path / 'pool'
    with BagWriter(bag, 'mcap') as w:
        w.add_topic('/motors/thrust_cmd', 'sensor_msgs/msg/JointState', '')
    with pytest.raises(MissingTopicError, match="not a mission's: it has no mission/file topic"):
        read_mission_bag(bag)


def test_analyze_writes_the_mission_report_of_a_mission_bag(done_run, tmp_path, capsys):
    *_, bag = done_run
    where = tmp_path / 'report'
    assert cli_main(['analyze', str(bag), '--out', str(where), '--no-plots']) == 0
    out = capsys.readouterr().out
    assert f'report: {where / "mission_report.md"}' in out
    assert 'The mission completed (`done`)' in (where / 'mission_report.md').read_text()
    assert not (where / 'mission_report.png').exists()  # --no-plots: the tables only


def test_the_view_draws_a_mission_bag_in_its_pipe_with_the_track(done_run):
    from quadfloat_ros.view.render import bag_mission, bag_state, draw_scene
    from quadfloat_ros.view.scene import Scene

    _, mission, run, bag = done_run
    found = bag_mission(bag)
    assert found is not None and found.stations == mission.stations and found.pipe == mission.pipe
    state, path, t_s = bag_state(bag, at_s=12.0)
    assert t_s == pytest.approx(12.0)
    # The truth's path every tick up to then; the estimate's at the LiDAR's 33 Hz.
    assert state.track == tuple(path) and len(path) == 1201
    assert len(state.estimate_track) == pytest.approx(12.0 * CONFIG.lidar.rate_hz, abs=1)
    assert state.track[-1] == pytest.approx(tuple(run.series.true_pose[1200, :2]))
    drawn = draw_scene(Scene.from_config(CONFIG).with_mission(mission), state)
    assert {'pipe', 'stations', 'track'} <= set(drawn.marks['entity'])


def test_a_status_row_is_the_interface_values_as_numbers():
    from quadfloat_ros.analysis.mission_bag import status_row
    from quadfloat_ros.mission import PHASES

    values = {
        'phase': 'dwell',
        'station': '1',
        'heading_setpoint_deg': '-90.0',
        'setpoint_x_m': '5.0',
        'setpoint_y_m': '0.0',
        'along_std_m': '0.03',
        'current_estimate_m_s': '-0.1',
        'face_fix': '1',
        'level': '0',
    }
    expected = [PHASES.index('dwell'), 1, -math.pi / 2, 5.0, 0.0, 0.03, -0.1, 1.0, 0.0]
    assert status_row(values) == pytest.approx(expected)
    assert status_row({**values, 'face_fix': '0'})[7] == 0.0
    with pytest.raises(ValueError, match="phase 'sailing' is not one of calibrate_turn"):
        status_row({**values, 'phase': 'sailing'})
