# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""A short mission in the pure closed loop: calibrate, sail, inspect, done."""

from pathlib import Path

import pytest
import yaml

from quadfloat_ros.mission import mission_from_mapping, mission_report, simulate_mission
from quadfloat_ros.params import load_config

EXAMPLE = Path(__file__).resolve().parent.parent / 'config' / 'mission_pipe.yaml'


@pytest.mark.slow  # about 1.5 s: 60 s of mission at 100 Hz with the sensor models
def test_a_short_mission_reaches_its_station_and_knows_where_it_is():
    raw = yaml.safe_load(EXAMPLE.read_text())
    raw['mission']['calibrate_s'] = 5.0
    raw['stations'] = [{'distance_m': 1.5, 'inspection_headings_deg': [90.0], 'dwell_s': 3.0}]
    mission = mission_from_mapping(raw, source='short')
    run = simulate_mission(mission, load_config(), seed=3, max_duration_s=200.0)
    report = mission_report(mission, run.series)
    assert report['along_the_way']['final_phase'] == 'done'
    station = report['stations'][0]
    # The calibration saw the start end (0.4 m behind the left ranger at +90 degrees)...
    assert report['along_the_way']['face_fixes'] > 100
    # ... so the current was learnt and the dead reckoning over the 1 m sailed is good
    # to the goal's 5 % (measured: 1.0 %).
    assert abs(station['along_error_m']) < 0.05 * station['distance_since_face_m']
    assert run.current_estimate_m_s[-1] == pytest.approx(-0.1, abs=0.01)
    assert report['along_the_way']['wall_contacts'] == 0
    assert run.trips == ()
    (dwell,) = station['dwells']
    assert dwell['duration_s'] == pytest.approx(3.0, abs=0.02)
    assert dwell['heading_peak_deg'] < 5.0  # measured 2.9: the controller's, not ours


@pytest.mark.slow  # about 1 s: 16 s of mission with the sensor models and the estimator
def test_the_feedforward_mission_runs_the_estimator_and_it_finds_the_current_drag():
    mission = mission_from_mapping(yaml.safe_load(EXAMPLE.read_text()), source='example')
    config = load_config()
    assert simulate_mission(mission, config, max_duration_s=0.05).disturbance is None
    config = config.replace('controller', disturbance_feedforward=True)
    run = simulate_mission(mission, config, seed=1, max_duration_s=16.0)
    assert run.disturbance is not None and len(run.disturbance) == len(run.series.t_s)
    # Held at +90 degrees in the calibration (6-16 s), 0.4 m off the start end: the force on the
    # hull at rest is the current's drag, -D v_c = -0.12 N s/m * 0.1 m/s, along -x.
    held = (run.series.t_s >= 6.0) & (run.series.t_s < 16.0)
    assert {run.series.phases[i] for i in held.nonzero()[0]} == {'calibrate'}
    drag = config.vehicle.damping_linear[0] * mission.current.speed_m_s
    force_x, force_y, _ = run.disturbance[held].mean(axis=0)
    assert force_x == pytest.approx(-drag, abs=0.001)  # measured -0.0119
    assert force_y == pytest.approx(0.0, abs=0.001)
