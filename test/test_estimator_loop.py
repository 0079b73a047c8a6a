# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Margins with the disturbance estimator's feed-forward in the loop (control/estimator_loop.py).

Known answers: a filter with zero gain gives the PI's own margins; the filter's transfer
function against the filter's code driven by a sinusoid; its steady-state gain at the
pose period against the time-varying filter of the node converged; the loop gain at
the crossover against the loop simulated tick by tick with the node's own estimator,
feed-forward and motor model.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy import signal

from quadfloat_ros.analysis import paper_sim
from quadfloat_ros.control import estimator_loop, robustness, tuning
from quadfloat_ros.control.controllers import TiltStiffness, feedforward_outputs
from quadfloat_ros.control.disturbance_observer import DisturbanceEstimator, DisturbanceObserver
from quadfloat_ros.model.actuator import MotorDynamics
from quadfloat_ros.params import load_config
from quadfloat_ros.sim.schedule import NS_PER_S

CFG = load_config()
ACTUATORS = robustness.paper_actuators(vehicle=CFG.vehicle)


def _loop(config, axis):
    plant = tuning.loop_plant(axis, config.vehicle, config.controller.base_thrust_n)
    return plant, *robustness.configured_gains(config.controller)[axis]


@pytest.mark.parametrize('config', [CFG, paper_sim.paper_sim_config()], ids=['default', 'paper'])
@pytest.mark.parametrize('axis', tuning.LOOP_AXES)
def test_a_filter_of_zero_gain_leaves_the_pi_margins(config, axis):
    """No estimate, no feed-forward: the PI's margins and verdict (the paper-sim yaw loop
    with the paper's 0.19 s is unstable: the winding count finds it as the poles do)."""
    plant, kp, ki = _loop(config, axis)
    path = estimator_loop.estimator_path(config, axis)
    zero = dataclasses.replace(
        path,
        filter=estimator_loop.FilterPolynomials(
            np.zeros(1), np.zeros(1), np.ones(1), path.filter.period_s
        ),
    )
    actuator = robustness.paper_actuators(vehicle=config.vehicle)[axis]
    for act in (None, actuator):
        pi = robustness.loop_margins(plant, kp, ki, act)
        ff = estimator_loop.feedforward_margins(plant, kp, ki, act, zero)
        assert ff.stable == pi.stable
        for name in ('gain_margin', 'phase_margin_deg', 'max_sensitivity', 'disk_margin'):
            assert getattr(ff, name) == pytest.approx(getattr(pi, name), rel=1e-9), name
    assert (axis, config is CFG) != ('yaw', False) or not pi.stable


def test_the_filter_transfer_function_is_the_filter_driven_by_a_sinusoid():
    """AxisObserver.update fed p = sin(w k T), f = 0.3 cos(w k T): the estimate's
    amplitude and phase at w are E_z + 0.3 j E_u ... as the polynomials say."""
    path = estimator_loop.estimator_path(CFG, 'y')
    obs = DisturbanceObserver.of_vehicle(
        CFG.vehicle, CFG.disturbance_estimator, path.filter.period_s
    ).axes['y']
    t_s = path.filter.period_s
    w = 2.0 * math.pi * 20.0 / (2000 * t_s)  # 20 whole periods in the last 2000 steps
    k = np.arange(4000)
    p, f = np.sin(w * k * t_s), 0.3 * np.cos(w * k * t_s)
    obs.reset(0.0)
    # update(p_k, f_{k-1}): the force held over the step before the position
    d = np.array([obs.update(pk, fk)[2] for pk, fk in zip(p[1:], f[:-1])])
    k = k[1:]
    tail = slice(1999, None)  # the filter settles in 2 s
    basis = np.exp(1j * w * k[tail] * t_s)
    measured = 2.0 * np.mean(d[tail] * np.conj(basis))
    e_z, e_u = path.filter.response(np.array([1j * w]))
    # sin = Im(basis), cos = Re(basis): the input's phasors are -j and 0.3
    assert measured == pytest.approx(complex(-1j * e_z[0] + 0.3 * e_u[0]), rel=1e-6)


def test_a_constant_force_is_estimated_as_its_opposite_and_a_still_offset_as_none():
    """At z = 1: E_u = -1 (the force the actuators make, position still: something
    holds it) and E_z = 0 (a position offset is no force)."""
    for axis in tuning.LOOP_AXES:
        f = estimator_loop.estimator_path(CFG, axis).filter
        assert np.polyval(f.num_u, 1.0) / np.polyval(f.den, 1.0) == pytest.approx(-1.0, abs=1e-9)
        assert np.polyval(f.num_z, 1.0) / np.polyval(f.den, 1.0) == pytest.approx(0.0, abs=1e-9)


def test_the_pose_period_gain_is_the_converged_gain_of_the_node_filter():
    """DisturbanceEstimator predicts every tick and corrects every third (33 Hz on
    100 Hz): its correction gain converges to the steady-state gain at 0.03 s."""
    est = DisturbanceEstimator.from_config(CFG)
    axis = est.observer.axes['y']
    est.correct(0, (0.0, 0.0), 0.0)
    for k in range(3000):
        est.predict(k * est.tick_ns, (0.0, 0.0, 0.0), (2.0, 0.0, 0.0, 0.0))
        if (k + 1) % 3 == 0:
            prior = axis.p.copy()
            est.correct((k + 1) * est.tick_ns, (0.0, 0.0), 0.0)
    gain = prior[:, 0] / (prior[0, 0] + CFG.disturbance_estimator.position_std_m**2)
    period = estimator_loop.pose_period_s(CFG)
    assert period == pytest.approx(0.03, rel=1e-12)
    steady = DisturbanceObserver.of_vehicle(CFG.vehicle, CFG.disturbance_estimator, period)
    assert gain == pytest.approx(steady.axes['y'].gain, rel=1e-6)


def _simulated_loop_gain(axis: str, w: float, seconds: float, feedforward: bool = True) -> complex:
    """``L(j w) = -U_c / V``: a sinusoid added at the plant input (after the achieved
    wrench the estimator reads), the loop simulated on the control ticks with the node's
    own estimator (:class:`DisturbanceEstimator`, poses every third tick), the
    controller's feed-forward (:func:`feedforward_outputs`), a PI, the plant's motor
    model and the linear loop plant at the physics step."""
    plant, kp, ki = _loop(CFG, axis)
    est = DisturbanceEstimator.from_config(CFG)
    tick_ns, substeps = est.tick_ns, 2
    h = tick_ns / NS_PER_S / substeps
    a, b, c, _, _ = signal.cont2discrete(signal.tf2ss(plant.num, plant.den)[:4], h)
    v_ = CFG.vehicle
    motors = MotorDynamics(v_.motor_time_constant_s, v_.motor_delay_s, (0.0,) * 4)
    stiffness = TiltStiffness.of_vehicle(v_)
    thrust = CFG.controller.base_thrust_n
    x = np.zeros(a.shape[0])
    integral, estimate = 0.0, (0.0, 0.0, 0.0)
    n = int(round(seconds * NS_PER_S / tick_ns))
    u_c, v = np.zeros(n), np.zeros(n)
    for k in range(n):
        t_ns = k * tick_ns
        p = float(c[0] @ x)
        if k % 3 == 0:  # the pose of this tick, used from the next tick on
            pose = {'x': (p, 0.0), 'y': (0.0, p), 'yaw': (0.0, 0.0)}[axis]
            new = est.correct(t_ns, pose, p if axis == 'yaw' else 0.0)
        ff = feedforward_outputs(estimate[:2], estimate[2], 0.0, thrust, stiffness)
        ff = ff if feedforward else (0.0, 0.0, 0.0)
        u_c[k] = kp * -p + ki * integral + ff[tuning.LOOP_AXES.index(axis)]
        integral -= p * tick_ns / NS_PER_S
        if k % 3 == 0:
            estimate = (new.force_x_n, new.force_y_n, new.torque_z_n_m)
        wrench = {
            'x': (thrust, 0.0, u_c[k], 0.0),
            'y': (thrust, -u_c[k], 0.0, 0.0),
            'yaw': (thrust, 0.0, 0.0, u_c[k]),
        }[axis]
        est.predict(t_ns, (0.0, 0.0, p if axis == 'yaw' else 0.0), wrench)
        v[k] = u_c[k] + 0.01 * math.sin(w * t_ns / NS_PER_S)
        motors.command((v[k], 0.0, 0.0, 0.0), t_ns)
        for i in range(substeps):
            acting = motors.step(t_ns + i * tick_ns // substeps, h)[0]
            x = a @ x + b[:, 0] * acting
    t = np.arange(n) * tick_ns / NS_PER_S
    periods = int((seconds / 2.0) * w / (2.0 * math.pi))
    tail = t >= t[-1] - periods * 2.0 * math.pi / w
    basis = np.exp(-1j * w * t[tail])
    return complex(-np.sum(u_c[tail] * basis) / np.sum(v[tail] * basis))


@pytest.mark.parametrize('axis,w', [('y', 1.2), ('yaw', 3.8)])
def test_the_loop_gain_at_the_crossover_is_the_simulated_loop(axis, w):
    """Near each loop's crossover with the feed-forward (1.18 and 3.84 rad/s) the model
    and the simulated loop agree to 3 % and 2 deg (what the model leaves out: the
    command held over the 10 ms tick, the poses' sampling)."""
    plant, kp, ki = _loop(CFG, axis)
    path = estimator_loop.estimator_path(CFG, axis)
    model = estimator_loop.loop_gain(plant, kp, ki, ACTUATORS[axis], path)(np.array([w]))[0]
    simulated = _simulated_loop_gain(axis, w, 40.0)
    assert abs(simulated) == pytest.approx(abs(model), rel=0.03)
    assert math.degrees(np.angle(simulated / model)) == pytest.approx(0.0, abs=2.0)


def test_the_tune_table_puts_the_two_side_by_side_and_names_what_got_worse():
    """One row of ``quadfloat tune``'s feed-forward table from the loop's margins: the
    default y loop with its motors keeps stable, gains phase margin and loses delay
    margin and gain margin (docs/disturbances.md)."""
    from types import SimpleNamespace

    from quadfloat_ros.cli.tune_report import feedforward_table
    from quadfloat_ros.control.margins import gain_margin_interval

    plant, kp, ki = _loop(CFG, 'y')
    path = estimator_loop.estimator_path(CFG, 'y')
    act = ACTUATORS['y']
    pi = robustness.loop_margins(plant, kp, ki, act)
    ff = estimator_loop.feedforward_margins(plant, kp, ki, act, path)
    pi_range = gain_margin_interval(robustness.loop_response(plant, kp, ki, act))
    ff_range = gain_margin_interval(estimator_loop.loop_gain(plant, kp, ki, act, path))
    assert pi_range[0] == 0.0 and pi_range[1] == pytest.approx(pi.gain_margin, rel=1e-9)
    assert 0.0 < ff_range[0] < 1.0 < ff_range[1] < pi_range[1]
    result = SimpleNamespace(
        feedforward={('configured', 'y', True): ((pi, pi_range), (ff, ff_range))},
        actuators=ACTUATORS,
    )
    row = feedforward_table(result).splitlines()[-1]  # type: ignore[arg-type]
    assert row.startswith('| configured | y | lag 0.05 s + delay 0.135 s | stable / stable |')
    assert f'| {pi.phase_margin_deg:.3g} / {ff.phase_margin_deg:.3g} |' in row
    assert row.endswith('| GM, DM |')


def test_the_plant_set_keeps_the_worst_of_each_figure_over_the_stable_loops():
    from quadfloat_ros.cli.tune_report import worst_figures

    plant, kp, ki = _loop(CFG, 'yaw')
    loops = [robustness.loop_margins(plant, kp * f, ki, ACTUATORS['yaw']) for f in (0.5, 1.0)]
    unstable = robustness.loop_margins(plant, kp * 3.0, ki, ACTUATORS['yaw'])  # GM 1.84
    assert not unstable.stable and all(m.stable for m in loops)
    worst = worst_figures([(m, (0.0, m.gain_margin)) for m in [*loops, unstable]])
    assert (worst['stable'], worst['of']) == (2, 3)
    assert worst['PM'] == min(m.phase_margin_deg for m in loops)
    assert worst['Ms'] == max(m.max_sensitivity for m in loops)
    assert worst['GM'] == min(m.gain_margin for m in loops)


@pytest.mark.parametrize('source', ['model', 'imu'])
def test_both_tilt_sources_tell_the_estimator_the_steady_force(source):
    """At DC the force the estimator is told of per unit loop output is ``T / K`` from
    the model's tilt and from the hull's (its static roll ``tau / K``), and the loop
    stays stable with either."""
    cfg = CFG.replace('disturbance_estimator', tilt_source=source)
    path = estimator_loop.estimator_path(cfg, 'y')
    s0 = np.array([1e-9j])
    assert path.force_per_output(s0, ACTUATORS['y'])[0] == pytest.approx(path.output_gain)
    assert path.output_gain == pytest.approx(
        cfg.controller.base_thrust_n / TiltStiffness.of_vehicle(cfg.vehicle).roll_n_m_rad
    )
    plant, kp, ki = _loop(cfg, 'y')
    assert estimator_loop.feedforward_margins(plant, kp, ki, ACTUATORS['y'], path).stable
