# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Experiment advice (control/identify_plan.py, ``quadfloat identify --plan``).

The plan's intervals come from the sensitivities and the sensors' configured noise; a
fit on a run through the BNO055 model must give the same, and the rules' verdicts must
be the fit's (the roll impulse identifies D_K and GM_T; nothing moves the heave that
the IMU and LiDAR see, so D_Z is unidentifiable by them).
"""

from __future__ import annotations

import pytest
from test_identify import (
    CFG,
    RUN_S,
    bno055_imu,
    imu_series,
    recorded,
    roll_bag,
    run_cli,
)

from quadfloat_ros.control.identify import experiment_from_series, identify
from quadfloat_ros.control.identify_plan import plan_runs, plan_scenarios

SHORT = (('roll-impulse', RUN_S, None), ('yaw-impulse', RUN_S, None))


def test_the_roll_impulse_identifies_d_k_and_gm_t_and_no_run_excites_the_heave():
    plan = plan_scenarios(CFG, ('D_K', 'GM_T', 'D_N', 'D_Z'), SHORT)
    for name in ('D_K', 'GM_T'):
        assert plan.status('roll-impulse', name) == 'identified', plan.table()
        assert plan.status('yaw-impulse', name) == 'not excited', plan.table()
        assert plan.best(name).name == 'roll-impulse'
    assert plan.best('D_N').name == 'yaw-impulse'
    assert plan.status('roll-impulse', 'D_N') == 'not excited'
    assert {plan.status(r, 'D_Z') for r in ('roll-impulse', 'yaw-impulse')} == {'not excited'}
    assert plan.best('D_Z') is None
    table = plan.table()
    assert 'D_Z: unidentifiable by these runs (no run excites it)' in table, table
    assert 'D_K: best roll-impulse' in table and 'D_N: best yaw-impulse' in table, table
    assert plan.run('roll-impulse').rank == 2 and plan.run('all together').rank == 3


def test_the_planned_interval_is_the_one_a_fit_on_a_noisy_imu_gives():
    """The roll impulse from the IMU alone: planned D_K +-5.8 %, GM_T +-0.69 %; the fit
    on the BNO055 model's run (0.002 rad noise, 1/16 deg steps) +-6.0 %, +-0.71 %."""
    thrust, truth = recorded(CFG, 'roll-impulse', noise_std=0.0)
    clean = experiment_from_series(CFG, thrust, imu=imu_series(truth, 0.0, 0), name='roll')
    plan = plan_runs(CFG, [clean], ('D_K', 'GM_T'))
    thrust, imu = bno055_imu(CFG, 'roll-impulse', RUN_S, 0)
    fit = identify(CFG, [experiment_from_series(CFG, thrust, imu=imu)], ('D_K', 'GM_T'))
    for k, name in enumerate(('D_K', 'GM_T')):
        planned = plan.run('roll').rel_ci95[k]
        assert fit.estimate(name).rel_ci95 == pytest.approx(planned, rel=0.1), fit.table()


def test_the_thrust_scale_and_the_roll_axis_are_correlated_from_the_imu_alone():
    """As the fit says (test_inertia_and_thrust_gain_are_correlated_from_the_roll_attitude_
    alone): I_xx, D_K, GM_T and the thrust gain scaled together give the same roll."""
    thrust, truth = recorded(CFG, 'roll-impulse', noise_std=0.0)
    clean = experiment_from_series(CFG, thrust, imu=imu_series(truth, 0.0, 0), name='roll')
    plan = plan_runs(CFG, [clean], ('D_K', 'GM_T', 'I_xx', 'thrust_gain'))
    assert set(plan.run('roll').status) == {'correlated'}, plan.table()
    assert 'no single run identifies it' in plan.verdict('thrust_gain')


def test_cli_plans_from_a_bag_and_needs_bags_or_plan(tmp_path, capsys):
    bag = roll_bag(tmp_path / 'roll', CFG)
    code, out, err = run_cli(capsys, 'identify', '--plan', bag, '--params', 'D_K', 'GM_T', 'D_N')
    assert code == 0, err
    assert 'D_K: best ' in out and 'D_N: unidentifiable by these runs' in out, out
    assert not (tmp_path / 'out').exists()
    code, _, err = run_cli(capsys, 'identify', '--out', tmp_path / 'o')
    assert code == 2 and len(err) == 1 and '--plan' in err[0], err
    code, _, err = run_cli(capsys, 'identify', bag, '--segment', '0')
    assert code == 2 and len(err) == 1 and '--segment' in err[0], err
