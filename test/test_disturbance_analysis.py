# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The disturbance estimate against the plant's truth in ``quadfloat analyze``, on a
short recorded hold in a steady cross current."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from rosprobe import record_sim

from quadfloat_ros.analysis.disturbance import compare_disturbance, default_settle_s
from quadfloat_ros.analysis.errors import ReplayError
from quadfloat_ros.cli.main import main as cli_main
from quadfloat_ros.params import load_config

#: The current of the run: 0.1 m/s towards +y (across the vehicle).
SPEED_M_S = 0.1


@pytest.fixture(scope='module')
def current_bag(tmp_path_factory) -> Path:
    """8 s of hold with the estimator fed forward, in a 0.1 m/s current towards +y."""
    d = tmp_path_factory.mktemp('current')
    return record_sim(
        d,
        '--scenario',
        'hold',
        '--duration',
        '8',
        '--current',
        f'{SPEED_M_S},1.5707963267948966',
        '--disturbance-feedforward',
        'true',
    )


def test_analyze_compares_the_estimate_with_the_truth(current_bag, tmp_path, capsys):
    plots, report = tmp_path / 'plots', tmp_path / 'a.json'
    code = cli_main(['analyze', str(current_bag), '--out', str(plots), '--json', str(report)])
    out = capsys.readouterr().out
    assert code == 0, out
    assert 'disturbance estimate against sim/disturbance' in out
    d = json.loads(report.read_text())['disturbance']
    # The truth of a vehicle held still: the linear damping of the current, D_y |v_c|
    # across (the vehicle's own drift is millimetres a second), nothing along nor in yaw.
    d_y = load_config().vehicle.damping_linear[1]
    assert d['rms_truth']['force_y'] == pytest.approx(d_y * SPEED_M_S, rel=0.05)
    assert d['rms_truth']['force_x'] < 1e-3 * d_y * SPEED_M_S
    assert d['unmatched'] == 0 and d['settled_samples'] > 100
    assert d['settle_s'] == pytest.approx(default_settle_s())
    # Settled: unbiased within a fifth of the force, its noise below the force.
    assert abs(d['mean_error']['force_y']) < 0.2 * d_y * SPEED_M_S
    assert d['rms_error']['force_y'] < d_y * SPEED_M_S
    assert (plots / 'disturbance.png').stat().st_size > 10_000


def test_nothing_left_after_the_settling_is_an_error(current_bag):
    with pytest.raises(ReplayError, match='no estimate after 60 s of settling'):
        compare_disturbance(current_bag, settle_s=60.0)
