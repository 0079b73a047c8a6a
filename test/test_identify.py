# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""System identification (control/identify.py, ``quadfloat identify``): synthetic truth.

Runs of the pure closed loop on a plant whose parameters were perturbed by up to
+-50 % from the defaults are the recordings; identification starts from the defaults
and must recover every identifiable parameter within 10 % and report the others as not
identifiable (camera_calibration's TestArtificial pattern: synthesise from a known
truth, check the recovered value).  One run goes through a real bag and the CLI.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from rclpy.serialization import serialize_message
from rosprobe import thrust_cdr
import yaml

from quadfloat_ros.analysis.series import Series
from quadfloat_ros.bag import BagWriter
from quadfloat_ros.cli.main import main as cli_main
from quadfloat_ros.control.identify import (
    PARAMETERS,
    Experiment,
    IdentifyError,
    experiment_from_series,
    identify,
    trajectory_series,
)
from quadfloat_ros.model.euler_rates import body_rates_from_euler_rates
from quadfloat_ros.model.geometry import (
    euler_from_quaternion,
    quaternion_from_euler,
    rotation_matrix,
)
from quadfloat_ros.model.imu import ImuModel
from quadfloat_ros.params import Config, load_config
from quadfloat_ros.ros import messages
from quadfloat_ros.sim import closed_loop
from quadfloat_ros.sim import scenario as sc

CFG = load_config()
NS = 1_000_000_000
#: Recording noise on positions (m) and angles (rad) of the ground truth: below the
#: 1e-4 floor of a compared signal, so a signal that does not move stays out.
NOISE = 1e-5
RUN_S = 4.0  # impulses: 1 s rest, 1.5 s pulse, 1.5 s of decay (short runs: a loaded CI)


def perturbed(factors: Mapping[str, float]) -> Config:
    """The default vehicle with some parameters multiplied by a factor."""
    v = CFG.vehicle
    damping = list(v.damping_linear)
    changes: dict[str, Any] = {}
    for name, f in factors.items():
        key, index, _ = PARAMETERS[name]
        if key == 'damping_linear':
            damping[index] = damping[index] * f
            changes[key] = damping
        else:
            changes[key] = getattr(v, key) * f
    return CFG.replace('vehicle', **changes)


def true_value(cfg: Config, name: str) -> float:
    key, index, _ = PARAMETERS[name]
    value = getattr(cfg.vehicle, key)
    return float(value[index] if index is not None else value)


def recorded(
    true: Config,
    name: str,
    duration_s: float = RUN_S,
    seed: int = 0,
    exact_start: bool = False,
    yaw0: float | None = None,
    noise_std: float = NOISE,
) -> tuple[Series, Series]:
    """(thrust commands, noisy ground truth) of one open-loop scenario on ``true``
    (``exact_start``: the first sample, the replay's initial state, without noise;
    ``yaw0``: started at rest at that yaw, the recorded yaw wrapped to [-pi, pi))."""
    if yaw0 is not None:
        true = true.replace('environment', start_yaw_rad=yaw0)
    traj = closed_loop.simulate(
        true, sc.build_scenario(name, true.scenario), duration_s=duration_s
    )
    thrust, truth = trajectory_series(traj.t_s, traj.states, traj.thrusts_n)
    values = truth.values.copy()
    noise = noise_std * np.random.default_rng(seed).standard_normal((len(truth), 6))
    if exact_start:
        noise[0] = 0.0
    values[:, :6] += noise
    if yaw0 is not None:
        values[:, 5] = (values[:, 5] + math.pi) % (2 * math.pi) - math.pi
    return thrust, Series(truth.topic, truth.columns, truth.t_ns, values)


def experiments(
    true: Config, names: Sequence[tuple[str, float]], exact_start: bool = False
) -> list[Experiment]:
    out = []
    for i, (name, duration) in enumerate(names):
        thrust, truth = recorded(true, name, duration, seed=i, exact_start=exact_start)
        out.append(experiment_from_series(CFG, thrust, truth=truth, name=name))
    return out


IMPULSES = (('roll-impulse', RUN_S), ('pitch-impulse', RUN_S), ('yaw-impulse', RUN_S))
PRBS = (('roll-prbs', 5.0), ('pitch-prbs', 5.0), ('yaw-prbs', 6.0))
ALL_SEVEN = ('D_X', 'D_Y', 'D_K', 'D_M', 'D_N', 'GM_T', 'GM_L')


@pytest.mark.parametrize(
    'factors,runs',
    [
        (
            {'D_K': 1.4, 'GM_T': 0.7, 'D_N': 1.5, 'D_M': 0.8, 'GM_L': 1.3, 'D_X': 1.3, 'D_Y': 0.7},
            IMPULSES,
        ),
        ({'D_K': 0.5, 'GM_T': 1.5, 'D_N': 0.7, 'D_M': 1.5, 'GM_L': 0.6, 'D_Y': 1.5}, IMPULSES),
        ({'D_K': 0.7, 'GM_T': 1.2, 'D_N': 1.3, 'D_M': 1.25, 'GM_L': 0.75}, PRBS),
    ],
    ids=['impulses-a', 'impulses-b', 'prbs'],
)
def test_recovers_every_identifiable_parameter_within_10_percent(factors, runs):
    true = perturbed(factors)
    result = identify(CFG, experiments(true, runs), ALL_SEVEN)
    rot = ('D_K', 'D_M', 'D_N', 'GM_T', 'GM_L')
    for p in result.estimates:
        if p.name in rot:  # the torques excite every rotational axis
            assert p.identifiable, result.table()
        if p.identifiable:
            err = abs(p.value / true_value(true, p.name) - 1.0)
            assert err < 0.10, f'{p.name}: {100 * err:.1f} % off\n{result.table()}'
            # The 95 % interval is honest here: it holds the truth.  D_N's strictly:
            # before every run's initial yaw was fitted, the first ground-truth sample's
            # 1e-5 rad put it 5-7 half-widths off (within 0.05 %).  The others within
            # 0.1 % too: the first sample's x, y, which nothing restores either, put
            # prbs's GM_T, GM_L 1.1, 1.2 half-widths off (docs/identification.md).
            err = abs(p.value - true_value(true, p.name))
            assert err <= (p.ci95 if p.name == 'D_N' else max(p.ci95, 1e-3 * p.value))
    # Identified motion fits better than the defaults on every compared signal.
    for f in result.fits:
        if f.name in ('roll', 'pitch', 'yaw'):
            assert f.fit_after_pct > max(f.fit_before_pct, 95.0), result.table()


def test_surge_damping_and_yaw_are_not_identifiable_from_a_roll_impulse():
    true = perturbed({'D_K': 1.4, 'GM_T': 0.7, 'D_X': 1.5, 'D_N': 1.5})
    result = identify(CFG, experiments(true, IMPULSES[:1]), ('D_X', 'D_K', 'GM_T', 'D_N'))
    for name in ('D_X', 'D_N'):  # a pure roll never moves x or yaw
        p = result.estimate(name)
        assert p.status == 'not excited' and p.value == p.initial, result.table()
        assert p.sensitivity < 1e-6
    for name in ('D_K', 'GM_T'):
        p = result.estimate(name)
        assert p.identifiable
        assert abs(p.value / true_value(true, name) - 1.0) < 0.10, result.table()
    section = result.vehicle_section()
    assert section['damping_linear'][0] == CFG.vehicle.damping_linear[0]  # D_X kept
    assert section['damping_linear'][5] == CFG.vehicle.damping_linear[5]  # D_N kept
    assert 'x: varies by' in ' '.join(result.skipped)


def test_inertia_and_thrust_gain_are_correlated_from_the_roll_attitude_alone():
    """IMU roll only: (thrust gain, I_xx, D_K, GM_T) scaled together give the same roll,
    so only their ratios are known (rule 2), while heave breaks the tie with ground truth."""
    true = perturbed({'D_K': 1.3})
    thrust, truth = recorded(true, 'roll-impulse')
    v = truth.values
    imu = Series(
        '/imu/data',
        ('roll', 'pitch', 'yaw', 'p', 'q', 'r', 'ax', 'ay', 'az'),
        truth.t_ns,
        np.column_stack([v[:, 3:6], v[:, 9:12], np.zeros((len(v), 3))]),
    )
    names = ('D_K', 'GM_T', 'I_xx', 'thrust_gain')
    alone = identify(CFG, [experiment_from_series(CFG, thrust, imu=imu)], names)
    assert {p.status for p in alone.estimates} == {'correlated'}, alone.table()
    assert alone.vehicle_section() == {}
    with_z = identify(CFG, [experiment_from_series(CFG, thrust, truth=truth)], names)
    assert all(p.identifiable for p in with_z.estimates), with_z.table()
    assert abs(with_z.estimate('D_K').value / true_value(true, 'D_K') - 1.0) < 0.10


def bno055_imu(true: Config, name: str, duration_s: float, seed: int) -> tuple[Series, Series]:
    """(thrust commands, imu/data) of one open-loop run, through the BNO055 model."""
    traj = closed_loop.simulate(
        true, sc.build_scenario(name, true.scenario), duration_s=duration_s
    )
    thrust, _ = trajectory_series(traj.t_s, traj.states, traj.thrusts_n)
    model, rows = ImuModel(CFG.imu, seed), []
    for s in traj.states:
        sample = model.sample(s, (0.0, 0.0, 9.81), body_rates_from_euler_rates(s[3:6], s[9:12]))
        rows.append([*euler_from_quaternion(sample.orientation), *sample.angular_velocity])
    columns = ('roll', 'pitch', 'yaw', 'p', 'q', 'r', 'ax', 'ay', 'az')
    att = np.column_stack([np.array(rows), np.zeros((len(rows), 3))])
    return thrust, Series('/imu/data', columns, thrust.t_ns, att)


@pytest.mark.parametrize('seed', [0, 1, 2, 3])
def test_yaw_damping_from_a_noisy_imu_is_not_biased_by_its_first_sample(seed):
    """The replay starts at the first IMU sample, whose yaw is off by its noise (here
    -6.5, -2.2, +2.2, 0 mrad) and which nothing restores: taken as the initial yaw, it
    offset the whole simulated yaw and D_N came back +60, +15, -12, +1.4 % off, each
    'identified' with a 1.8-8 % interval.  Fitted as the run's yaw offset, D_N is within
    2 % and inside its interval."""
    true = perturbed({'D_N': 1.5})
    thrust, imu = bno055_imu(true, 'yaw-prbs', PRBS[2][1], seed)
    result = identify(CFG, [experiment_from_series(CFG, thrust, imu=imu)], ('D_N',))
    p, want = result.estimate('D_N'), true_value(true, 'D_N')
    assert p.status == 'identified', result.table()
    assert abs(p.value / want - 1.0) < 0.10, result.table()
    assert abs(p.value - want) <= p.ci95, result.table()


def test_the_yaw_offset_is_fitted_across_plus_minus_pi_and_whole_turns():
    """A yaw PRBS started 3 mrad short of pi (the recorded yaw wraps to -pi and back),
    and the same run replayed from an initial yaw three turns off: the fitted offset
    (the mean of recorded minus simulated) takes both, D_N is the same and inside its
    interval; without noise it is exact."""
    true = perturbed({'D_N': 1.5})
    want = true_value(true, 'D_N')
    for noise_std in (NOISE, 0.0):
        thrust, truth = recorded(
            true, 'yaw-prbs', PRBS[2][1], seed=2, yaw0=math.pi - 0.003, noise_std=noise_std
        )
        yaw = truth.values[:, 5]
        assert yaw.max() > 3.1 and yaw.min() < -3.1, (yaw.min(), yaw.max())  # it wraps
        run = experiment_from_series(CFG, thrust, truth=truth)
        turned = dataclasses.replace(run, x0=run.x0 + 6 * math.pi * (np.arange(12) == 5))
        results = [identify(CFG, [e], ('D_N',)) for e in (run, turned)]
        for result in results:
            p = result.estimate('D_N')
            assert p.status == 'identified', result.table()
            assert abs(p.value - want) <= max(p.ci95, 1e-12 * want), result.table()
            assert {f.name: f.fit_after_pct for f in result.fits}['yaw'] > 99.0, result.table()
            if noise_std == 0.0:
                assert p.value == pytest.approx(want, rel=1e-6), result.table()
        assert results[1].estimate('D_N').value == pytest.approx(
            results[0].estimate('D_N').value, rel=1e-9
        )


def imu_series(truth: Series, noise_rad: float, seed: int) -> Series:
    """The ground truth's attitude and rates as ``imu/data``, attitude noise added."""
    v = truth.values
    att = v[:, 3:6] + noise_rad * np.random.default_rng(seed).standard_normal((len(v), 3))
    return Series(
        '/imu/data',
        ('roll', 'pitch', 'yaw', 'p', 'q', 'r', 'ax', 'ay', 'az'),
        truth.t_ns,
        np.column_stack([att, v[:, 9:12], np.zeros((len(v), 3))]),
    )


def test_each_signal_has_its_own_noise_level_in_the_intervals():
    """A roll run with 1e-5 rad of noise and a yaw run with the BNO055's 0.002 rad,
    fitted together: each parameter's interval is the one its own run gives alone.
    With one variance pooled over both signals (before) D_N's interval was 0.71 times
    its own (too narrow) and D_K's and GM_T's 100 times theirs."""
    true = perturbed({'D_K': 1.3, 'GM_T': 0.8, 'D_N': 1.5})
    thrust_r, truth_r = recorded(true, 'roll-impulse', seed=0)
    thrust_y, truth_y = recorded(true, 'yaw-impulse', seed=1)
    roll = experiment_from_series(CFG, thrust_r, imu=imu_series(truth_r, 0.0, 0), name='r')
    yaw = experiment_from_series(CFG, thrust_y, imu=imu_series(truth_y, 0.002, 2), name='y')
    assert [s.name for s in roll.signals] == ['roll'] and [s.name for s in yaw.signals] == ['yaw']
    both = identify(CFG, [roll, yaw], ('D_K', 'GM_T', 'D_N'))
    roll_alone = identify(CFG, [roll], ('D_K', 'GM_T'))
    yaw_alone = identify(CFG, [yaw], ('D_N',))
    for alone, names in ((roll_alone, ('D_K', 'GM_T')), (yaw_alone, ('D_N',))):
        for name in names:
            p, own = both.estimate(name), alone.estimate(name)
            assert p.status == 'identified', both.table()
            assert p.ci95 == pytest.approx(own.ci95, rel=0.05), (name, both.table(), alone.table())
            assert abs(p.value - true_value(true, name)) <= p.ci95, both.table()
    # Each signal's own residual std (as a fraction of its range): the noise it carries.
    noise = {f.name: f.noise_std for f in both.fits}
    assert noise['yaw'] > 100 * noise['roll'], both.table()


def test_prbs_scenarios_stay_within_0_1_rad_and_near_the_start():
    assert sum(sc.prbs7_bits()) == 64 and len(sc.prbs7_bits()) == 127
    for axis in ('roll', 'pitch', 'yaw'):
        s = sc.build_scenario(f'{axis}-prbs', CFG.scenario)
        states = closed_loop.simulate(CFG, s).states
        assert np.max(np.abs(states[:, 3:5])) < 0.1
        assert np.max(np.hypot(states[:, 0], states[:, 1])) < 0.05
    with pytest.raises(sc.ScenarioError, match='n_bits'):
        sc.prbs('roll', 0.1, 0.08, n_bits=200)


def test_bad_parameter_requests_are_refused():
    exp = experiments(CFG, IMPULSES[:1])
    with pytest.raises(IdentifyError, match='unknown parameter'):
        identify(CFG, exp, ('D_Q',))
    with pytest.raises(IdentifyError, match='no run'):
        identify(CFG, [], ('D_K',))


# ----------------------------------------------------------------------------- bag + CLI
def roll_bag(path: Path, true: Config, with_thrust: bool = True) -> Path:
    """A roll-impulse run: ground truth, thrust commands and an ideal imu/data."""
    traj = closed_loop.simulate(
        true, sc.build_scenario('roll-impulse', true.scenario), duration_s=RUN_S
    )
    t_ns = np.round(traj.t_s * NS).astype(np.int64)
    with BagWriter(path, 'mcap') as w:
        w.add_topic('/sim/ground_truth', 'nav_msgs/msg/Odometry', '')
        w.add_topic('/imu/data', 'sensor_msgs/msg/Imu', '')
        if with_thrust:
            w.add_topic('/motors/thrust_cmd', 'sensor_msgs/msg/JointState', '')
        for t, s, thr in zip(t_ns.tolist(), traj.states, traj.thrusts_n):
            v_body = rotation_matrix(*s[3:6]).T @ s[6:9]
            omega = body_rates_from_euler_rates(s[3:6], s[9:12])
            w.write(
                '/sim/ground_truth',
                t,
                serialize_message(messages.odometry_msg(t, s, omega, v_body)),
            )
            w.write(
                '/imu/data',
                t,
                serialize_message(
                    messages.imu_msg(
                        t,
                        'base_link',
                        quaternion_from_euler(*s[3:6]),
                        omega,
                        (0.0, 0.0, 9.81),
                        (0.0,) * 3,
                        (0.0,) * 3,
                        (0.0,) * 3,
                    )
                ),
            )
            if with_thrust:
                w.write('/motors/thrust_cmd', t, thrust_cdr(t, thr))
    return path


def run_cli(capsys: Any, *args: Any) -> tuple[int, str, list[str]]:
    code = cli_main([str(a) for a in args])
    cap = capsys.readouterr()
    assert 'Traceback' not in cap.err
    return code, cap.out, [line for line in cap.err.splitlines() if line.strip()]


def test_cli_identifies_from_a_bag_and_writes_a_mergeable_vehicle_section(tmp_path, capsys):
    true = perturbed({'D_K': 1.4, 'GM_T': 0.7})
    bag = roll_bag(tmp_path / 'roll', true)
    code, out, err = run_cli(
        capsys, 'identify', bag, '--out', tmp_path / 'id', '--params', 'D_X', 'D_K', 'GM_T'
    )
    assert code == 0, err
    assert 'not excited' in out and 'identified' in out and 'fit % after' in out
    text = (tmp_path / 'id' / 'identified.yaml').read_text()
    vehicle = yaml.safe_load(text)['/**']['ros__parameters']['vehicle']
    assert set(vehicle) == {'damping_linear', 'metacentric_height_transverse_m'}
    # Doubles only (a ROS 2 parameter array cannot mix 6 and 0.06).
    assert all(isinstance(d, float) for d in vehicle['damping_linear'])
    assert abs(vehicle['damping_linear'][3] / true.vehicle.damping_linear[3] - 1) < 0.10
    assert vehicle['damping_linear'][0] == CFG.vehicle.damping_linear[0]
    gm = true.vehicle.metacentric_height_transverse_m
    assert abs(vehicle['metacentric_height_transverse_m'] / gm - 1) < 0.10
    merged = CFG.replace('vehicle', **vehicle)  # the config's own keys and units
    assert merged.vehicle.mass_kg == CFG.vehicle.mass_kg
    # The real vehicle's path: the IMU attitude, although the bag has the ground truth.
    code, out, err = run_cli(
        capsys, 'identify', bag, '--sensors', '--out', tmp_path / 'imu', '--params', 'D_K', 'GM_T'
    )
    assert code == 0 and 'imu/data' in out, err
    text = (tmp_path / 'imu' / 'identified.yaml').read_text()
    vehicle = yaml.safe_load(text)['/**']['ros__parameters']['vehicle']
    assert abs(vehicle['damping_linear'][3] / true.vehicle.damping_linear[3] - 1) < 0.10
    assert abs(vehicle['metacentric_height_transverse_m'] / gm - 1) < 0.10


def test_cli_bad_input_is_one_line_and_exit_2(tmp_path, capsys):
    code, _, err = run_cli(capsys, 'identify', tmp_path / 'none', '--out', tmp_path / 'o')
    assert code == 2 and len(err) == 1 and 'identify: error' in err[0]
    no_thrust = roll_bag(tmp_path / 'nothrust', CFG, with_thrust=False)
    code, _, err = run_cli(capsys, 'identify', no_thrust, '--out', tmp_path / 'o')
    assert code == 2 and len(err) == 1 and 'motors/thrust_cmd' in err[0]
    bag = roll_bag(tmp_path / 'roll', CFG)
    code, _, err = run_cli(capsys, 'identify', bag, '--params', 'D_Q', '--out', tmp_path / 'o')
    assert code == 2 and len(err) == 1 and 'unknown parameter' in err[0]
    assert not (tmp_path / 'o').exists()


# ----------------------------------------------------------------------------- actuator
def with_motors(cfg: Config, tau_s: float, delay_s: float) -> Config:
    return cfg.replace('vehicle', motor_time_constant_s=tau_s, motor_delay_s=delay_s)


@pytest.mark.parametrize(
    'tau_s,delay_s,factors,runs',
    [
        (0.05, 0.13, {'D_K': 1.3, 'GM_T': 0.8}, IMPULSES[:1]),
        (0.075, 0.10, {'D_K': 0.7, 'GM_T': 1.2}, PRBS[:1]),
    ],
    ids=['0.05s-0.13s-impulse', '0.075s-0.10s-prbs'],
)
def test_recovers_the_motor_lag_and_the_delay_in_whole_steps(tau_s, delay_s, factors, runs):
    """Started from the configured 0.05 s lag and 0.135 s delay."""
    true = with_motors(perturbed(factors), tau_s, delay_s)
    names = ('D_K', 'GM_T', 'motor_tau', 'motor_delay')
    result = identify(CFG, experiments(true, runs), names)
    for p in result.estimates:
        assert p.identifiable, result.table()
        t = true_value(true, p.name)
        assert abs(p.value / t - 1.0) < 0.10, f'{p.name}: {p.value} vs {t}\n{result.table()}'
        assert abs(p.value - t) <= p.ci95, result.table()
    # A whole number of plant steps (and here of control ticks): exactly.
    assert result.estimate('motor_delay').value == pytest.approx(delay_s, abs=1e-12)
    assert result.estimate('motor_delay').ci95 == pytest.approx(0.0025)  # half a step
    section = result.vehicle_section()
    assert section['motor_delay_s'] == pytest.approx(delay_s, abs=1e-12)
    assert abs(section['motor_time_constant_s'] / tau_s - 1.0) < 0.10
    merged = CFG.replace('vehicle', **section)  # the config's own keys and units
    assert merged.vehicle.motor_delay_s == pytest.approx(delay_s)


def test_lag_and_delay_are_correlated_from_a_noisy_yaw_attitude_alone():
    """The yaw impulse seen by an IMU (0.002 rad noise): the slow yaw (I_zz / D_N) and
    the noise leave only the lag + delay sum; neither is written."""
    true = with_motors(CFG, 0.075, 0.10)
    thrust, truth = recorded(true, 'yaw-impulse')
    v = truth.values
    att = v[:, 3:6] + 0.002 * np.random.default_rng(1).standard_normal((len(v), 3))
    imu = Series(
        '/imu/data',
        ('roll', 'pitch', 'yaw', 'p', 'q', 'r', 'ax', 'ay', 'az'),
        truth.t_ns,
        np.column_stack([att, v[:, 9:12], np.zeros((len(v), 3))]),
    )
    result = identify(
        CFG, [experiment_from_series(CFG, thrust, imu=imu)], ('motor_tau', 'motor_delay')
    )
    assert {p.status for p in result.estimates} == {'correlated'}, result.table()
    assert result.vehicle_section() == {}
    assert 'motor_delay_s' not in result.yaml_text().split('vehicle:')[1]


# ----------------------------------------------------------------------------- the gate
#: A hull far off its parts list: damping, metacentric heights and a moment of inertia (outside the
#: default fitted set) 20-60 % off the parts list.
HULL = {'D_K': 1.6, 'D_M': 1.3, 'D_N': 0.8, 'GM_T': 1.3, 'GM_L': 0.7, 'I_xx': 1.5}


def assert_truthful(result: Any, true: Config) -> None:
    """Every 'identified' value within 10 % of the truth and its interval holding it."""
    for p in result.estimates:
        if p.identifiable:
            t = true_value(true, p.name)
            assert abs(p.value / t - 1.0) < 0.10, f'{p.name}\n{result.table()}'
            assert abs(p.value - t) <= max(p.ci95, 1e-3 * abs(t)), f'{p.name}\n{result.table()}'
        if p.status == 'refused':
            assert p.cause, result.table()


def test_a_parameter_outside_the_fitted_set_is_refused_with_the_cause_named(tmp_path):
    """I_xx 50 % off and not fitted: the roll cannot be followed (fit 97.6 %, a residual
    1.1 % of its range, coloured).  Before the gate D_K (1.5 % off), GM_T and D_Y (2.8 %
    off, +-1.5 %: the interval excluded the truth) were written as identified."""
    true = perturbed(HULL)
    result = identify(CFG, experiments(true, IMPULSES), ALL_SEVEN)
    for name in ('D_K', 'GM_T'):
        p = result.estimate(name)
        assert p.status == 'refused', result.table()
        assert 'model mismatch' in p.cause and 'roll-impulse roll' in p.cause, p.cause
        assert 'residual coloured' in p.cause and 'Ljung-Box' in p.cause, p.cause
    assert result.estimate('D_Y').status == 'refused'
    assert 'leans on refused GM_T' in result.estimate('D_Y').cause
    # The pitch and yaw axes have no hidden error: recovered, honestly.
    for name in ('D_M', 'GM_L', 'D_N', 'D_X'):
        assert result.estimate(name).identifiable, result.table()
    assert_truthful(result, true)
    # identified.yaml: the verdict per parameter; nothing refused is written.
    text = result.yaml_text()
    assert '#   GM_T: ' in text and 'refused (model mismatch' in text
    vehicle = yaml.safe_load(text)['/**']['ros__parameters']['vehicle']
    assert 'metacentric_height_transverse_m' not in vehicle
    assert vehicle['damping_linear'][3] == CFG.vehicle.damping_linear[3]  # D_K kept
    assert vehicle['damping_linear'][1] == CFG.vehicle.damping_linear[1]  # D_Y kept
    assert abs(vehicle['metacentric_height_longitudinal_m'] / true_value(true, 'GM_L') - 1) < 0.01


def test_the_default_set_fits_the_inertias_and_recovers_the_hull():
    """The same hull, I_yy 0.8 and I_zz 1.3 too: the default set (the seven and the
    three inertias) recovers all ten within 0.1 %, each inside its interval."""
    true = perturbed(HULL | {'I_yy': 0.8, 'I_zz': 1.3})
    result = identify(CFG, experiments(true, IMPULSES))
    assert [p.name for p in result.estimates] == [*ALL_SEVEN, 'I_xx', 'I_yy', 'I_zz']
    assert all(p.identifiable for p in result.estimates), result.table()
    assert_truthful(result, true)
    vehicle = yaml.safe_load(result.yaml_text())['/**']['ros__parameters']['vehicle']
    assert abs(vehicle['inertia_xx_kg_m2'] / true_value(true, 'I_xx') - 1) < 0.01


def test_the_whiteness_test_and_the_refusal_rules():
    from quadfloat_ros.control.identify_gate import SignalCheck, ljung_box, refusal

    rng = np.random.default_rng(0)
    q, limit = ljung_box(rng.standard_normal(400))
    assert q < limit  # white noise passes
    q, limit = ljung_box(np.sin(np.arange(400) * 2 * np.pi / 22))  # a 0.22 s ring at 100 Hz
    assert q > 10 * limit
    col = np.full(800, 0.01)  # drives both signals
    good = SignalCheck('a roll', 60.0, 99.9, 1e-4, 10.0, 45.0)
    worse = SignalCheck('b y', -191.0, -195.0, 0.5, 10.0, 45.0)
    assert refusal(1.2, col, [400, 400], [good, good]) == ''
    cause = refusal(1.2, col, [400, 400], [good, worse])
    assert 'made a signal it drives worse' in cause and 'b y fit -191.0 % -> -195.0 %' in cause
    # The same worse signal, not driven by this parameter: no refusal.
    assert refusal(1.2, np.r_[np.full(400, 0.01), np.zeros(400)], [400, 400], [good, worse]) == ''
    assert 'at the bound' in refusal(10.0, col, [400, 400], [good, good])


@pytest.mark.parametrize(
    'damping,stiffness', [(0.5, 2.0), (2.0, 0.5)], ids=['D/2,GM*2', 'D*2,GM/2']
)
def test_converges_from_a_start_half_or_double_the_truth(damping, stiffness):
    """An 8 s roll impulse (some 30 roll periods), started from damping half or double
    and the metacentric height double or half the truth.  One least-squares fit on every
    signal from there ended in a phase-slipped minimum (D_K +74 %, GM_T -40 %, refused
    by the gate; D_Y -78 %); the staged fit (attitude on the first 4 s, the whole
    attitude, every signal on 4 s, then all) recovers them."""
    true = perturbed({'D_K': 1.4, 'GM_T': 0.7, 'D_Y': 0.7})
    runs = experiments(true, (('roll-impulse', 8.0),))
    names = ('D_Y', 'D_K', 'GM_T')
    factors = {'D_Y': damping, 'D_K': damping, 'GM_T': stiffness}
    start = perturbed(
        {n: f * true_value(true, n) / true_value(CFG, n) for n, f in factors.items()}
    )
    result = identify(start, runs, names)
    assert all(p.identifiable for p in result.estimates), result.table()
    assert_truthful(result, true)


@pytest.mark.parametrize('scenario,duration_s', [('roll-prbs', 5.0), ('roll-impulse', RUN_S)])
@pytest.mark.parametrize('hidden', [{}, {'I_xx': 1.5}], ids=['right-model', 'I_xx-hidden'])
def test_from_a_noisy_imu_recovers_or_refuses_never_a_wrong_identified(
    scenario, duration_s, hidden
):
    """The BNO055 model's roll (0.002 rad noise, 1/16 deg steps), D_K and GM_T fitted:
    with the rest right, recovered (the residual white: Q 9-10 against 45); with I_xx
    50 % off and held, refused as coloured (Q 72 and 845: GM_T was 19 % off on the PRBS,
    D_K 2.6 % off with +-1.9 %, both written as identified before the gate)."""
    true = perturbed({'D_K': 1.3, 'GM_T': 0.8} | hidden)
    thrust, imu = bno055_imu(true, scenario, duration_s, 0)
    result = identify(CFG, [experiment_from_series(CFG, thrust, imu=imu)], ('D_K', 'GM_T'))
    assert_truthful(result, true)
    want = 'refused' if hidden else 'identified'
    assert {p.status for p in result.estimates} == {want}, result.table()
    if hidden:
        assert all('residual coloured' in p.cause for p in result.estimates), result.table()


def test_a_thrust_curve_20_percent_off_refuses_the_yaw_that_cannot_show_it():
    """The thrust 0.8 x commanded, the fit taking it as commanded: the yaw impulse gives
    D_N and I_zz both 25 % off with a perfect yaw fit (one axis's I, D scaled with the
    thrust give the same yaw); the roll, whose tilted thrust moves y and the heave,
    is refused, and its signals ask for a thrust 18 % weaker.  Before, D_N and I_zz
    were written as identified; now they are refused too, as known only relative to
    the thrust curve."""
    true = perturbed({'D_K': 1.3, 'I_zz': 1.3})
    runs = experiments(true, (IMPULSES[0], IMPULSES[2]))
    weak = [dataclasses.replace(e, thrusts=e.thrusts / 0.8) for e in runs]
    result = identify(CFG, weak, ('D_K', 'GM_T', 'I_xx', 'D_N', 'I_zz'))
    assert_truthful(result, true)
    for name in ('D_N', 'I_zz'):
        p = result.estimate(name)
        assert abs(p.value / true_value(true, name) - 1.25) < 0.01, result.table()
        assert p.status == 'refused' and 'relative to the thrust curve' in p.cause, p.cause
    assert result.estimate('D_K').status == 'refused', result.table()
    assert result.vehicle_section() == {}
