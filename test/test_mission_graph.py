# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""``quadfloat mission`` on the lockstep graph equals ``simulate_mission``, tick for tick.

A short mission (one station 1 m from the start, no calibration, a 1 s dwell, in a
2.4 m pipe whose far end the front ranger sees from the start, so that the supervisor's
pre-arm check of finite ranges passes at once) run as a user runs it, in a subprocess
with its own ROS domain; the plant stops at the tick the pure loop ends on (done), and
its final state (``--stats``) is the pure loop's, bit for bit.
"""

import json
import math
from pathlib import Path
import subprocess
import sys

import pytest
import yaml

from quadfloat_ros.mission import mission_from_mapping, simulate_mission
from quadfloat_ros.params import load_config

EXAMPLE = Path(__file__).resolve().parent.parent / 'config' / 'mission_pipe.yaml'


def short_mission() -> dict:
    raw = yaml.safe_load(EXAMPLE.read_text())
    raw['mission']['calibrate_s'] = 0.0
    raw['pipe']['length_m'] = 2.4
    raw['speeds'].update(
        cruise_m_s=0.2,
        approach_m_s=0.05,
        slow_down_distance_m=0.2,
        turn_rate_deg_s=45.0,
        settle_s=1.0,
        align_hold_s=0.3,
    )
    raw['stations'] = [{'distance_m': 1.5, 'inspection_headings_deg': [90.0], 'dwell_s': 1.0}]
    return raw


@pytest.mark.slow  # about 7 s on a quiet machine: the graph's start, 16 s of mission
def test_a_short_mission_on_the_graph_is_done_where_the_pure_loop_is(ros_env, tmp_path):
    raw = short_mission()
    mission = mission_from_mapping(raw, source='short')
    run = simulate_mission(mission, load_config(), seed=1, max_duration_s=60.0)
    s = run.series
    assert s.phases[-1] == 'done' and run.trips == ()
    # The vehicle really came to the station (the truth, not the estimate): at its
    # arrival the estimate (the far end in the front ranger's view) is the truth to the
    # millimetre, and the truth passes the station while it is there.  It overshoots
    # (0.3 m at 0.2 m/s: the x loop's, not the mission's), and dwells facing +90 deg.
    arrive = [i for i, p in enumerate(s.phases) if p == 'arrive']
    assert abs(s.estimated_pose[arrive[0]][0] - s.true_pose[arrive[0]][0]) < 0.002
    assert min(abs(s.true_pose[i][0] - 1.5) for i in arrive) < 0.01
    dwell = [i for i, p in enumerate(s.phases) if p == 'dwell']
    assert all(abs(s.true_pose[i][1]) < raw['tolerances']['lateral_m'] for i in dwell)
    assert all(abs(math.degrees(s.true_pose[i][2]) - 90.0) < 5.0 for i in dwell)
    path = tmp_path / 'short.yaml'
    path.write_text(yaml.safe_dump(raw))
    stats = tmp_path / 'stats.json'
    done_s = float(s.t_s[-1])
    cmd = [
        sys.executable,
        '-m',
        'quadfloat_ros.cli.main',
        'mission',
        str(path),
        '--single-process',
        '--seed',
        '1',
        '--duration',
        f'{done_s:.2f}',  # the plant stops on the tick the mission is done
        '--stats',
        str(stats),
        '--timeout',
        '90',
    ]
    proc = subprocess.run(
        cmd, env=ros_env, capture_output=True, text=True, timeout=150, cwd=tmp_path
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert f'quadfloat mission: done at {done_s:.2f} s' in proc.stdout, proc.stdout
    assert 'approach, station 0' in proc.stdout or 'arrive, station 0' in proc.stdout
    final = json.loads(stats.read_text())
    assert final['sim_time_s'] == pytest.approx(done_s)
    x, y, _, _, _, psi = final['final_state'][:6]
    # Tick for tick: the same state after 1,590 ticks, to the last bit.
    assert (x, y, psi) == tuple(float(v) for v in s.true_pose[-1])
