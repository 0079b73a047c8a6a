# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Motor dynamics (delay + first-order lag) against closed forms, on the plant's tick.

Expected values: ``1 - exp(-t / tau)`` for the thrust, the exact shift of a delayed
run, the closed-form yaw rate of ``I r' + D r = tau0 (1 - exp(-t / T))``, and the scalar
motor model for the batch one.
"""

import dataclasses
import math

import numpy as np
import pytest

from quadfloat_ros.model.actuator import ActuatorError, BatchMotorDynamics, MotorDynamics
from quadfloat_ros.model.dynamics import IPSIDOT, PlantModel
from quadfloat_ros.model.mixer import Mixer
from quadfloat_ros.params import ConfigError, load_config
from quadfloat_ros.sim.schedule import NS_PER_S
from quadfloat_ros.sim.simulator import Simulator

TICK_NS = 10_000_000  # 100 Hz


@pytest.fixture(scope='module')
def config():
    return load_config()


def make_sim(config, tau_s: float, delay_s: float) -> Simulator:
    v = dataclasses.replace(config.vehicle, motor_time_constant_s=tau_s, motor_delay_s=delay_s)
    model = PlantModel(v)
    return Simulator(
        model,
        Mixer(v, config.mixer.saturation_policy),
        model.initial_state(),
        physics_rate_hz=200.0,
        command_timeout_s=1e9,
        control_rate_hz=100.0,
    )


def test_thrust_step_is_one_minus_exp_at_every_step():
    tau, h = 0.05, 0.005
    m = MotorDynamics(tau, 0.0)
    m.command([1.0, 2.0, 0.5, 0.0], 0)
    for k in range(1, 200):
        mean = m.step((k - 1) * 5_000_000, h)
        t = k * h
        want = 1.0 - math.exp(-t / tau)
        np.testing.assert_allclose(m.thrusts_n, np.array([1.0, 2.0, 0.5, 0.0]) * want, 1e-12)
        # the mean over the step is the exact integral of the exponential / h
        t0 = t - h
        integral = h - tau * (math.exp(-t0 / tau) - math.exp(-t / tau))
        np.testing.assert_allclose(mean[0], integral / h, rtol=1e-12)


def test_simulator_motor_thrust_follows_the_closed_form_lag(config):
    tau = 0.05
    sim = make_sim(config, tau, 0.0)
    thrusts = (0.6, 0.4, 0.4, 0.6)
    sim.command(thrusts, 0)
    for k in range(1, 50):
        sim.advance()
        want = 1.0 - math.exp(-k * TICK_NS / NS_PER_S / tau)
        np.testing.assert_allclose(sim.motor_thrusts_n, np.array(thrusts) * want, rtol=1e-12)
        np.testing.assert_allclose(sim.wrench, sim._mixer.forward(sim.motor_thrusts_n))
    assert sim.thrusts_n == thrusts  # the command held is unchanged


def test_yaw_rate_under_a_lagged_torque_matches_the_closed_form(config):
    # I r' + D r = tau0 (1 - exp(-t / T)) from rest:
    # r = tau0 / D (1 - e^{-ct}) - tau0 / I (e^{-t/T} - e^{-ct}) / (c - 1/T),  c = D / I
    tau_lag = 0.05
    # a yaw time constant I / D_N of 0.39 s (the paper-sim calibration), not the fit's
    d = list(config.vehicle.damping_linear)
    d[5] = 0.01036
    config = config.replace('vehicle', damping_linear=d)
    sim = make_sim(config, tau_lag, 0.0)
    v = config.vehicle
    mixer = sim._mixer
    thrusts = mixer.allocate([2.0, 0.0, 0.0, 0.004]).thrusts_n
    tau0 = float(mixer.forward(thrusts)[3])
    sim.command(thrusts, 0)
    inertia, damping = v.inertia_zz_kg_m2, v.damping_linear[5]
    c = damping / inertia
    worst = 0.0
    for k in range(1, 301):
        sim.advance()
        t = k * 0.01
        r = tau0 / damping * (1 - math.exp(-c * t)) - tau0 / inertia * (
            math.exp(-t / tau_lag) - math.exp(-c * t)
        ) / (c - 1 / tau_lag)
        worst = max(worst, abs(sim.state[IPSIDOT] - r) / (tau0 / damping))
    # RK4 holds the step's mean thrust: an O(h^2) error, 5e-6 of the final rate here
    assert worst < 2e-5
    # without the lag the rate is visibly ahead (the lag matters at this scale)
    fast = make_sim(config, 0.0, 0.0)
    fast.command(thrusts, 0)
    for _ in range(10):
        fast.advance()
    sim2 = make_sim(config, tau_lag, 0.0)
    sim2.command(thrusts, 0)
    for _ in range(10):
        sim2.advance()
    assert fast.state[IPSIDOT] > 1.5 * sim2.state[IPSIDOT]


def _run(sim: Simulator, commands, ticks: int):
    rows = [sim.state]
    for k in range(ticks):
        if k < len(commands):
            sim.command(commands[k], sim.t_ns)
        sim.advance()
        rows.append(sim.state)
    return np.array(rows)


def test_delay_is_an_exact_shift_of_the_run(config):
    rng = np.random.default_rng(4)
    commands = [tuple(0.5 + 0.1 * rng.standard_normal(4)) for _ in range(60)]
    delay_ticks = 13
    plain = _run(make_sim(config, 0.0, 0.0), commands, 60)
    late = _run(make_sim(config, 0.0, delay_ticks * 0.01), commands, 60 + delay_ticks)
    np.testing.assert_allclose(late[:delay_ticks], np.zeros((delay_ticks, 12)), atol=1e-15)
    np.testing.assert_allclose(late[delay_ticks:], plain, rtol=0, atol=1e-12)
    # with a lag as well: the lagged run, shifted
    lagged = _run(make_sim(config, 0.05, 0.0), commands, 60)
    both = _run(make_sim(config, 0.05, delay_ticks * 0.01), commands, 60 + delay_ticks)
    np.testing.assert_allclose(both[delay_ticks:], lagged, rtol=0, atol=1e-12)


def test_no_actuator_dynamics_is_the_plain_held_thrust(config):
    sim = make_sim(config, 0.0, 0.0)
    assert sim.motors is None
    sim.command((0.6, 0.4, 0.4, 0.6), 0)
    sim.advance()
    assert sim.motor_thrusts_n == (0.6, 0.4, 0.4, 0.6)


def test_batch_motors_equal_the_scalar_ones_per_vehicle():
    h = 0.005
    taus = np.array([0.0, 0.05, 0.02, 0.1])
    delays = np.array([0.0, 0.135, 0.05, 0.0])
    batch = BatchMotorDynamics(4, h, taus, delays)
    scalars = [MotorDynamics(t, d) for t, d in zip(taus, delays)]
    assert batch.delay_steps.tolist() == [0, 27, 10, 0]
    rng = np.random.default_rng(7)
    for k in range(120):
        cmd = rng.uniform(0.0, 2.0, (4, 4))
        t_ns = k * 5_000_000
        means = batch.step(cmd)
        for i, m in enumerate(scalars):
            m.command(cmd[i], t_ns)
            assert m.step(t_ns, h) == means[i].tolist()
            assert list(m.thrusts_n) == batch.thrusts_n[i].tolist()


def test_batch_motors_with_the_plant_equal_the_simulator(config):
    v = dataclasses.replace(config.vehicle, motor_time_constant_s=0.05, motor_delay_s=0.05)
    sim = make_sim(config, 0.05, 0.05)
    model = PlantModel(v)
    mixer = Mixer(v, config.mixer.saturation_policy)
    batch = BatchMotorDynamics(1, 0.005, 0.05, 0.05)
    states = model.initial_state()[None, :]
    rng = np.random.default_rng(3)
    for _ in range(40):
        cmd = tuple(rng.uniform(0.3, 0.7, 4))
        sim.command(cmd, sim.t_ns)
        sim.advance()
        for _ in range(2):
            mean = batch.step(np.array([cmd]))
            states = model.step_batch(states, mixer.forward(mean[0])[None, :], 0.005)
    np.testing.assert_allclose(states[0], sim.state, rtol=0, atol=1e-13)


@pytest.mark.parametrize(
    'args, match',
    [
        ((-0.1, 0.0), 'motor_time_constant_s'),
        ((0.0, math.nan), 'motor_delay_s'),
    ],
)
def test_bad_times_are_named(args, match):
    with pytest.raises(ActuatorError, match=match):
        MotorDynamics(*args)
    with pytest.raises(ActuatorError, match=match):
        BatchMotorDynamics(2, 0.005, *args)


def test_bad_batch_shapes_are_named():
    with pytest.raises(ActuatorError, match='motor_delay_s has shape'):
        BatchMotorDynamics(2, 0.005, 0.0, [0.1, 0.1, 0.1])
    b = BatchMotorDynamics(2, 0.005, 0.05, 0.0)
    with pytest.raises(ActuatorError, match='commands_n has shape'):
        b.step(np.zeros((3, 4)))


def test_config_rejects_a_negative_motor_lag(config):
    from quadfloat_ros.params import Config

    raw = {s: dataclasses.asdict(getattr(config, s)) for s in Config.sections()}
    raw['vehicle']['motor_time_constant_s'] = -0.01
    with pytest.raises(ConfigError, match='vehicle.motor_time_constant_s'):
        Config.from_mapping(raw)


@pytest.mark.parametrize('axis', ['x', 'y', 'yaw'])
def test_margins_with_the_vehicle_motors_agree_with_python_control(config, axis):
    import control

    from quadfloat_ros.control import robustness, tuning

    v, c = config.vehicle, config.controller
    act = tuning.vehicle_actuator(v)
    assert (act.lag_s, act.delay_s) == (v.motor_time_constant_s, v.motor_delay_s)
    plant = tuning.loop_plant(axis, v, c.base_thrust_n)
    kp, ki = robustness.configured_gains(c)[axis]
    ours = robustness.loop_margins(plant, kp, ki, act)  # the exact delay
    # python-control, built independently: its own Pade approximant of the delay
    num, den = control.pade(v.motor_delay_s, 6)
    loop = (
        control.tf(list(plant.num), list(plant.den))
        * control.tf(num, den)
        * control.tf([1.0], [v.motor_time_constant_s, 1.0])
        * control.tf([kp, ki], [1.0, 0.0])
    )
    gm, pm, _, _, wgc, _ = control.stability_margins(loop)
    assert ours.phase_margin_deg == pytest.approx(pm, abs=0.1)
    assert ours.gain_crossover_rad_s == pytest.approx(wgc, rel=1e-3)
    if math.isfinite(ours.gain_margin):
        assert ours.gain_margin == pytest.approx(gm, rel=1e-3)
    # The motors cost margin: the loop without them has more.
    assert robustness.loop_margins(plant, kp, ki, None).phase_margin_deg > ours.phase_margin_deg


def test_batch_motors_of_a_fleet_take_each_vehicles_values(config):
    fleet = [
        dataclasses.replace(config.vehicle, motor_time_constant_s=t, motor_delay_s=d)
        for t, d in ((0.0, 0.0), (0.05, 0.135), (0.1, 0.01))
    ]
    b = BatchMotorDynamics.from_vehicles(fleet, 0.005)
    assert b.delay_steps.tolist() == [0, 27, 2]
    assert b.thrusts_n.shape == (3, 4) and not b.thrusts_n.any()


def test_batch_delay_that_is_not_whole_steps_acts_as_the_scalar_one():
    # 0.0123 s at 5 ms: the command acts from the 3rd step (ceil), in both forms
    h = 0.005
    batch = BatchMotorDynamics(1, h, 0.0, 0.0123)
    scalar = MotorDynamics(0.0, 0.0123)
    assert batch.delay_steps.tolist() == [3]
    for k in range(8):
        cmd = np.full((1, 4), float(k + 1))
        scalar.command(cmd[0], k * 5_000_000)
        assert batch.step(cmd)[0].tolist() == scalar.step(k * 5_000_000, h)
