# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The mission report against series with known, injected errors."""

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from quadfloat_ros.mission import (
    MissionLogic,
    MissionReportError,
    MissionSeries,
    load_mission,
    mission_report,
    report_markdown,
)

EXAMPLE = Path(__file__).resolve().parent.parent / 'config' / 'mission_pipe.yaml'
STEP = 0.05


@pytest.fixture(scope='module')
def run():
    """A perfect follower's run: every row's setpoint, phase and station."""
    example = load_mission(EXAMPLE)
    # Without the calibration at the start: the run starts sailing.
    mission = dataclasses.replace(
        example, mission=dataclasses.replace(example.mission, calibrate_s=0.0)
    )
    logic = MissionLogic(mission)
    pose = (0.5, 0.0, 0.0)
    t, sp, phases, stations = [], [], [], []
    for k in range(20000):
        out = logic.step(k * STEP, pose)
        t.append(k * STEP)
        sp.append(out.setpoint)
        phases.append(out.phase)
        stations.append(out.station)
        pose = out.setpoint
        if out.phase == 'done':
            break
    return mission, np.array(t), np.array(sp), phases, np.array(stations)


def _series(run, **changes):
    _, t, sp, phases, stations = run
    n = t.size
    true = sp.copy()
    true[:, 1] += 0.03  # 3 cm off the centre line all the way
    true[:, 2] += math.radians(1.0)  # 1 degree of heading error all the way
    est = true.copy()
    est[:, 0] += 0.01 * (true[:, 0] - 0.5)  # the estimate runs 1 % long
    face = np.zeros(n, dtype=bool)
    fields = dict(
        t_s=t,
        true_pose=true,
        estimated_pose=est,
        setpoints=sp,
        phases=phases,
        stations=stations,
        thrusts_n=np.full((n, 4), 2.0),
        wall_clearance_m=np.full(n, 0.07),
        face_seen=face,
    )
    fields.update(changes)
    return MissionSeries(**fields)


def test_known_errors_come_back_per_station_and_along_the_way(run):
    mission, t, *_ = run
    report = mission_report(mission, _series(run))
    first = report['stations'][0]
    assert first['arrival_s'] == pytest.approx(1.5 / 0.1 + 0.5 / 0.03, abs=2 * STEP)
    # From the start (no face seen) 2.0 m sailed, the estimate 1 % long: 2 cm, 1 %.
    assert first['distance_since_face_m'] == pytest.approx(2.0, abs=1e-9)
    assert first['along_error_m'] == pytest.approx(0.02, abs=1e-9)
    assert first['along_error_fraction'] == pytest.approx(0.01, abs=1e-9)
    for station in report['stations']:
        assert [d['heading_deg'] for d in station['dwells']] == [90.0, -90.0]
        for d in station['dwells']:
            assert d['duration_s'] == pytest.approx(10.0, abs=2 * STEP)
            assert d['lateral_rms_m'] == pytest.approx(0.03) and d['along_rms_m'] == 0.0
            assert d['heading_rms_deg'] == pytest.approx(1.0)
            assert d['heading_peak_deg'] == pytest.approx(1.0)
            assert d['within_share'] == 1.0
    way = report['along_the_way']
    assert way['lateral_rms_m'] == pytest.approx(0.03) and way['wall_contacts'] == 0
    assert way['thrust_impulse_n_s'] == pytest.approx(8.0 * (t[-1] - t[0]), rel=1e-9)
    assert way['along_error_peak_m'] == pytest.approx(0.01 * 7.0, abs=1e-9)
    assert all(g['met'] for g in report['goals'])


def test_a_dwell_half_out_of_tolerance_and_a_face_fix_are_counted(run):
    mission, t, sp, phases, stations = run
    series = _series(run)
    true = np.array(series.true_pose)
    dwell = [k for k, (p, s) in enumerate(zip(phases, stations)) if p == 'dwell' and s == 1]
    first_dwell = dwell[: len(dwell) // 2]  # station 1's +90 dwell
    half = first_dwell[: len(first_dwell) // 2]
    true[half, 1] = 0.06  # beyond the 5 cm tolerance for the first half of that dwell
    face = np.zeros(t.size, dtype=bool)
    k_face = int(np.searchsorted(sp[:, 0], 4.0))  # a face fix when the vehicle is at 4.0 m
    face[k_face] = True
    clearance = np.full(t.size, 0.07)
    clearance[100:110] = 0.0  # two contacts, 10 and 5 rows
    clearance[500:505] = -0.001
    report = mission_report(
        mission,
        _series(run, true_pose=true, face_seen=face, wall_clearance_m=clearance),
    )
    d = report['stations'][1]['dwells'][0]
    assert d['within_share'] == pytest.approx(len(half) / len(first_dwell))
    assert d['lateral_peak_m'] == pytest.approx(0.06)
    assert report['stations'][1]['distance_since_face_m'] == pytest.approx(
        5.0 - sp[k_face, 0], abs=1e-9
    )
    way = report['along_the_way']
    assert (way['wall_contacts'], way['wall_contact_s']) == (2, pytest.approx(15 * STEP))
    missed = {g['goal'] for g in report['goals'] if not g['met']}
    assert missed == {'lateral deviation (peak, whole run)', 'wall contacts'}
    text = report_markdown(report)
    assert '| lateral deviation (peak, whole run) | 0.060 m | 0.050 m | **missed** |' in text
    assert '| wall contacts | 2 (0.75 s) |' in text


def test_a_station_not_reached_is_a_missed_goal(run):
    mission, t, *_ = run
    cut = int(np.searchsorted(t, 60.0))
    s = _series(run)
    short = MissionSeries(
        t_s=t[:cut],
        true_pose=np.array(s.true_pose)[:cut],
        estimated_pose=np.array(s.estimated_pose)[:cut],
        setpoints=np.array(s.setpoints)[:cut],
        phases=list(s.phases)[:cut],
        stations=np.array(s.stations)[:cut],
        thrusts_n=np.array(s.thrusts_n)[:cut],
        wall_clearance_m=np.array(s.wall_clearance_m)[:cut],
        face_seen=np.array(s.face_seen)[:cut],
    )
    report = mission_report(mission, short)
    assert [st['reached'] for st in report['stations']] == [True, False, False]
    assert not report['goals'][0]['met']
    assert '| 1 (at 5.0 m) | not reached |' in report_markdown(report)


def test_series_that_do_not_fit_are_named(run):
    mission, t, *_ = run
    with pytest.raises(MissionReportError, match=r'thrusts_n: shape \(3, 4\)'):
        mission_report(mission, _series(run, thrusts_n=np.zeros((3, 4))))
    with pytest.raises(MissionReportError, match='t_s: must be at least 2 increasing'):
        mission_report(mission, _series(run, t_s=t[::-1]))


def test_the_figure_marks_every_station_and_a_stop(run):
    from quadfloat_ros.analysis.plotting import draw_mission, pyplot

    mission, *_ = run
    phases = list(_series(run).phases)
    phases[-1] = 'stopped'
    drawn = draw_mission(mission, _series(run, phases=phases), 0.177, 'test')
    try:
        assert len(drawn.marks['station']) == 3
        (stop,) = drawn.marks['stop']
        x, y = stop.get_data()
        assert (x[0], y[0]) == (7.5, 0.03)  # the last true position
        assert len(drawn.figure.axes) == 3
    finally:
        pyplot().close(drawn.figure)
