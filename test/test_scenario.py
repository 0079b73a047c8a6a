# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Reference signals: eqs. y_step and psi_step, validation pulses, waypoints, registry."""

import dataclasses
import math

import pytest

from quadfloat_ros.params import ConfigError, ScenarioParams, build_section, load_config
from quadfloat_ros.sim import scenario as sc
from quadfloat_ros.sim import waypoints as wp


@pytest.mark.parametrize(
    't, y_d', [(0.0, 0.0), (4.999, 0.0), (5.0, 0.1), (5.001, 0.1), (199.0, 0.1), (-1.0, 0.0)]
)
def test_y_step_is_eq_y_step(t, y_d):
    s = sc.y_step(step_time_s=5.0, size_m=0.1)
    assert s.setpoint_at(t) == (0.0, y_d, 0.0)


def test_y_step_change_times_and_duration():
    s = sc.y_step(step_time_s=12.0, size_m=-0.2, duration_s=80.0)
    assert s.change_times_s == (12.0,)
    assert s.duration_s == 80.0
    assert s.setpoint_at(13.0) == (0.0, -0.2, 0.0)
    assert not s.is_open_loop


@pytest.mark.parametrize(
    't, stairs',
    [(0.0, 0), (2.5, 0), (5.0, 1), (7.5, 1), (10.0, 2), (14.99, 2), (22.0, 4), (100.0, 4)],
)
def test_psi_staircase_is_eq_psi_step(t, stairs):
    s = sc.psi_staircase(stair_rad=0.1745, period_s=5.0, n_stairs=4)
    assert s.setpoint_at(t) == pytest.approx((0.0, 0.0, stairs * 0.1745), abs=1e-15)


def test_psi_staircase_change_times():
    s = sc.psi_staircase(0.1745, 5.0, 4)
    assert s.change_times_s == (5.0, 10.0, 15.0, 20.0)
    assert s.duration_s == 25.0
    assert sc.psi_staircase(0.1, 2.0, 3, duration_s=30.0).duration_s == 30.0


@pytest.mark.parametrize('axis, index', [('roll', 1), ('pitch', 2), ('yaw', 3)])
def test_impulse_matches_the_validation_experiment(axis, index):
    torque = sc.PAPER_IMPULSE_TORQUE_N_M[axis]
    s = sc.impulse(axis, torque, start_s=1.0, duration_s=1.5, thrust_n=2.0)
    assert s.is_open_loop and s.name == f'{axis}-impulse'
    for t, on in ((0.5, False), (1.0, True), (2.49, True), (2.5, False), (9.0, False)):
        expected = [2.0, 0.0, 0.0, 0.0]
        if on:
            expected[index] = torque
        assert s.wrench_at(t) == tuple(expected)
    assert s.change_times_s == (1.0, 2.5)
    with pytest.raises(sc.ScenarioError, match='open loop'):
        s.setpoint_at(1.0)


def test_impulse_at_time_zero():
    s = sc.impulse('roll', 0.1, start_s=0.0)
    assert s.wrench_at(0.0) == (2.0, 0.1, 0.0, 0.0)
    assert s.change_times_s == (1.5,)


def test_paper_torques():
    assert dict(sc.PAPER_IMPULSE_TORQUE_N_M) == {'roll': 0.1, 'pitch': 0.1, 'yaw': 0.005}
    p = ScenarioParams()
    assert (
        p.impulse_roll_torque_n_m,
        p.impulse_pitch_torque_n_m,
        p.impulse_yaw_torque_n_m,
        p.impulse_duration_s,
    ) == (0.1, 0.1, 0.005, 1.5)
    assert (p.y_step_size_m, p.psi_stair_rad, p.psi_stair_period_s) == (0.1, 0.1745, 5.0)


def test_closed_loop_scenario_has_no_wrench():
    with pytest.raises(sc.ScenarioError, match='closed loop'):
        sc.hold().wrench_at(0.0)


@pytest.mark.parametrize(
    'call, match',
    [
        (lambda: sc.y_step(step_time_s=0.0), 'y_step.step_time_s'),
        (lambda: sc.y_step(size_m=math.nan), 'y_step.size_m'),
        (lambda: sc.y_step(step_time_s=10.0, duration_s=5.0), 'y_step.duration_s'),
        (lambda: sc.psi_staircase(n_stairs=0), 'n_stairs'),
        (lambda: sc.psi_staircase(n_stairs=2.5), 'n_stairs'),
        (lambda: sc.psi_staircase(period_s=-5.0), 'period_s'),
        (lambda: sc.impulse('heave', 0.1), 'impulse.axis'),
        (lambda: sc.impulse('roll', math.inf), 'impulse.torque_n_m'),
        (lambda: sc.impulse('roll', 0.1, start_s=-1.0), 'impulse.start_s'),
        (lambda: sc.impulse('roll', 0.1, thrust_n=-1.0), 'impulse.thrust_n'),
        (lambda: sc.impulse('roll', 0.1, start_s=9.0, run_duration_s=10.0), 'run_duration_s'),
        (lambda: sc.hold(duration_s=0.0), 'hold.duration_s'),
        (lambda: sc.y_step().setpoint_at(math.nan), 't'),
    ],
)
def test_factories_validate(call, match):
    with pytest.raises(sc.ScenarioError, match=match):
        call()


def test_waypoints_hold_and_linear():
    table = [(0.0, 0.0, 0.0, 0.0), (10.0, 0.2, 0.0, 0.5), (20.0, 0.2, 0.1, 0.5)]
    held = wp.waypoints(table, duration_s=30.0)
    assert held.setpoint_at(9.9) == (0.0, 0.0, 0.0)
    assert held.setpoint_at(10.0) == (0.2, 0.0, 0.5)
    assert held.setpoint_at(25.0) == (0.2, 0.1, 0.5)
    assert held.change_times_s == (10.0, 20.0)
    ramp = wp.waypoints(table, duration_s=30.0, interpolation='linear')
    assert ramp.setpoint_at(5.0) == pytest.approx((0.1, 0.0, 0.25))
    assert ramp.setpoint_at(15.0) == pytest.approx((0.2, 0.05, 0.5))
    assert ramp.setpoint_at(29.0) == (0.2, 0.1, 0.5)


@pytest.mark.parametrize(
    'table, duration, match',
    [
        ([(0.0, 0, 0, 0), (5.0, 0, 0, 0), (5.0, 1, 0, 0)], 10.0, r'waypoints\[2\]\.t_s'),
        ([(0.0, 0, 0, 0), (5.0, 0, math.nan, 0)], 10.0, r'waypoints\[1\]\.y_m'),
        ([(1.0, 0, 0, 0)], 10.0, r'waypoints\[0\]\.t_s .*0 s'),
        ([(0.0, 0, 0)], 10.0, r'waypoints\[0\]'),
        ([], 10.0, 'at least one'),
        ([(0.0, 0, 0, 0), (20.0, 0, 0, 0)], 10.0, 'duration_s'),
        ([(0.0, 0, 0, 'a')], 10.0, r'waypoints\[0\]\.psi_rad'),
    ],
)
def test_waypoints_validate(table, duration, match):
    with pytest.raises(sc.ScenarioError, match=match):
        wp.waypoints(table, duration)


def test_waypoints_yaml_round_trip(tmp_path):
    path = tmp_path / 'box.yaml'
    path.write_text(
        'duration_s: 40.0\n'
        'interpolation: linear\n'
        'waypoints:\n'
        '  - [0.0, 0.0, 0.0, 0.0]\n'
        '  - {t_s: 10.0, x_m: 0.1, y_m: 0.0, psi_rad: 0.0}\n'
        '  - [20, 0.1, 0.1, 1.5708]\n'
    )
    s = wp.load_waypoints_yaml(path)
    assert s.name == 'box' and s.duration_s == 40.0 and s.interpolation == 'linear'
    assert s.breakpoints == ((0.0, 0.0, 0.0, 0.0), (10.0, 0.1, 0.0, 0.0), (20.0, 0.1, 0.1, 1.5708))
    assert s.setpoint_at(15.0) == pytest.approx((0.1, 0.05, 0.7854))


@pytest.mark.parametrize(
    'text, match',
    [
        ('waypoints: [[0, 0, 0, 0]]\n', 'duration_s: missing'),
        ('duration_s: 5\nwaypoints: [[0, 0, 0, 0]]\nspeed: 2\n', 'speed: unknown key'),
        (
            'duration_s: 5\nwaypoints: [{t_s: 0, x_m: 0, y_m: 0}]\n',
            r'waypoints\[0\]: missing '
            'psi_rad',
        ),
        ('duration_s: 5\nwaypoints: [[0, 0, 0, 0], [0, 1, 0, 0]]\n', r'waypoints\[1\]\.t_s'),
        ('duration_s: 5\nwaypoints: {a: 1}\n', 'must be a list'),
        ('duration_s: [5\n', 'not valid YAML'),
        ('- 1\n', 'must be a mapping'),
    ],
)
def test_waypoints_yaml_errors_name_the_file_and_key(tmp_path, text, match):
    path = tmp_path / 'bad.yaml'
    path.write_text(text)
    with pytest.raises(sc.ScenarioError, match=match) as info:
        wp.load_waypoints_yaml(path)
    assert 'bad.yaml' in str(info.value)


def test_missing_waypoints_file(tmp_path):
    with pytest.raises(sc.ScenarioError, match='cannot read'):
        wp.load_waypoints_yaml(tmp_path / 'none.yaml')


def test_registry_builds_every_named_scenario_from_the_config():
    assert set(sc.SCENARIOS) == {
        'y-step',
        'psi-staircase',
        'roll-impulse',
        'pitch-impulse',
        'yaw-impulse',
        'hold',
        'roll-prbs',
        'pitch-prbs',
        'yaw-prbs',
    }
    params = load_config().scenario
    for name in sc.SCENARIOS:
        s = sc.build_scenario(name, params)
        assert s.name == name and s.duration_s > 0.0
    y = sc.build_scenario('y-step', params)
    assert y.change_times_s == (params.y_step_time_s,)
    assert y.setpoint_at(params.y_step_time_s) == (0.0, params.y_step_size_m, 0.0)
    yaw = sc.build_scenario('yaw-impulse', params)
    assert yaw.wrench_at(params.impulse_start_s)[3] == params.impulse_yaw_torque_n_m


def test_registry_uses_the_given_params():
    params = dataclasses.replace(ScenarioParams(), psi_n_stairs=2, psi_stair_period_s=3.0)
    s = sc.build_scenario('psi-staircase', params)
    assert s.change_times_s == (3.0, 6.0) and s.duration_s == 9.0


def test_unknown_scenario_lists_the_known_ones():
    with pytest.raises(sc.ScenarioError, match='unknown.*y-step'):
        sc.build_scenario('x-step')


def test_scenario_params_are_validated():
    with pytest.raises(ConfigError, match='scenario.psi_n_stairs'):
        build_section(ScenarioParams, {'psi_n_stairs': 0}, 'scenario')


def test_scenarios_are_frozen_values():
    s = sc.y_step()
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.duration_s = 1.0  # type: ignore[misc]
    assert s == sc.y_step()


@pytest.mark.parametrize(
    'kwargs, match',
    [
        ({'kind': 'torque'}, 'kind'),
        ({'interpolation': 'cubic'}, 'interpolation'),
        ({'breakpoints': ()}, 'at least one'),
        ({'duration_s': -1.0}, 'duration_s'),
        ({'breakpoints': ((0.0, 1.0),)}, r'breakpoints\[0\]'),
    ],
)
def test_scenario_table_is_validated(kwargs, match):
    base = dict(name='t', duration_s=10.0, kind='setpoint', breakpoints=((0.0, 0.0, 0.0, 0.0),))
    base.update(kwargs)
    with pytest.raises(sc.ScenarioError, match=match):
        sc.Scenario(**base)
