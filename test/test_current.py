# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Water current: relative-velocity damping, the field's profile and noise, its config."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from quadfloat_ros.model.current import GUST_STEP_S, CurrentError, WaterCurrent, water_current
from quadfloat_ros.model.dynamics import IVX, IVY, PlantModel
from quadfloat_ros.model.mixer import Mixer
from quadfloat_ros.params import ConfigError, default_config_path, load_config
from quadfloat_ros.sim.closed_loop import simulate
from quadfloat_ros.sim.scenario import build_scenario
from quadfloat_ros.sim.simulator import Simulator

CFG = load_config()


def _env(**kw):
    return dataclasses.replace(CFG.environment, **kw)


def _model() -> PlantModel:
    # Open water: the wall must not act on a drifting vehicle.
    return PlantModel(CFG.vehicle, _env(wall_contact=False))


def test_defaults_are_still_water():
    assert water_current(CFG.environment) is None


def test_relative_velocity_damping_force_both_kernels():
    """At a test point the damping term is -D (v - v_c)/m exactly, scalar and batch."""
    model = _model()
    s = model.initial_state(0.1, -0.2, 0.4)
    s[IVX], s[IVY] = 0.07, -0.02
    cur = (0.05, 0.03)
    wrench = (model.vehicle.hover_thrust_n * 0.0, 0.0, 0.0, 0.0)
    still = model.derivative(s, wrench)
    moving = model.derivative(s, wrench, cur)
    d_m = model.vehicle.damping_linear[0] / model.vehicle.mass_kg
    # Only the damping changes: the difference is +D v_c / m on x, y.
    np.testing.assert_allclose(moving[IVX] - still[IVX], d_m * cur[0], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(moving[IVY] - still[IVY], d_m * cur[1], rtol=1e-12, atol=1e-15)
    np.testing.assert_array_equal(np.delete(moving, [IVX, IVY]), np.delete(still, [IVX, IVY]))
    # Scalar and batch kernels agree to rounding with a current.
    one = model.step(s, wrench, 0.01, cur)
    many = model.step_batch(np.tile(s, (3, 1)), np.array(wrench), 0.01, np.array(cur))
    np.testing.assert_allclose(many, np.tile(one, (3, 1)), rtol=0, atol=1e-15)


def test_heading_frame_damping_uses_relative_velocity():
    """Anisotropic (heading-frame) damping: -R D R^T (v - v_c), scalar and batch."""
    v = dataclasses.replace(CFG.vehicle, damping_linear=(0.1, 0.3, 6.0, 0.07, 0.07, 0.07))
    model = PlantModel(v)
    s = model.initial_state(0.0, 0.0, 0.7)
    s[IVX], s[IVY] = 0.02, 0.01
    cur = (-0.04, 0.06)
    f = model.derivative(s, (0.0, 0.0, 0.0, 0.0), cur)
    psi = 0.7
    rot = np.array([[math.cos(psi), -math.sin(psi)], [math.sin(psi), math.cos(psi)]])
    d = np.diag([0.1, 0.3]) / v.mass_kg
    expected = -rot @ d @ rot.T @ (np.array([0.02, 0.01]) - np.array(cur))
    np.testing.assert_allclose(f[IVX : IVY + 1], expected, rtol=1e-12, atol=1e-16)
    one = model.step(s, (0.0, 0.0, 0.0, 0.0), 0.01, cur)
    many = model.step_batch(s[None, :], np.zeros(4), 0.01, np.array([cur]))
    np.testing.assert_allclose(many[0], one, rtol=0, atol=1e-15)


def test_zero_current_is_bit_identical_to_still_water():
    """(0, 0) current takes the still-water arithmetic exactly, both kernels."""
    model = _model()
    s = model.initial_state(0.1, -0.2, 0.3)
    s[IVX], s[IVY], s[11] = 0.05, -0.03, 0.2
    w = (9.0, 0.001, -0.002, 0.003)
    a, b = s, s
    for _ in range(200):
        a = model.step(a, w, 0.001)
        b = model.step(b, w, 0.001, (0.0, 0.0))
    assert a.tobytes() == b.tobytes()
    xs = np.tile(s, (4, 1))
    xs[1, IVX] = 0.1
    ya, yb = xs, xs
    for _ in range(20):
        ya = model.step_batch(ya, np.array(w), 0.001)
        yb = model.step_batch(yb, np.array(w), 0.001, np.zeros((4, 2)))
    assert ya.tobytes() == yb.tobytes()


def test_closed_loop_with_zero_field_is_bit_identical():
    """A Simulator given a zero current field runs the still-water numbers exactly."""
    model = PlantModel(CFG.vehicle, CFG.environment)
    mixer = Mixer(CFG.vehicle)
    field = WaterCurrent(_env(current_time_constant_s=5.0))  # speed 0, gust std 0
    p = CFG.plant
    sims = [
        Simulator(
            model,
            mixer,
            model.initial_state(),
            physics_rate_hz=p.physics_rate_hz,
            control_rate_hz=p.control_rate_hz,
            command_timeout_s=10.0,
            current=c,
        )
        for c in (None, field)
    ]
    for sim in sims:
        sim.command((2.1, 2.0, 2.05, 2.0), 0)
        for _ in range(100):
            sim.advance()
    assert sims[0].state.tobytes() == sims[1].state.tobytes()
    assert sims[1].current_m_s == (0.0, 0.0)


def test_unactuated_vehicle_reaches_the_current_in_closed_form():
    """v(t) = v_c + (v0 - v_c) exp(-D t / m): the drift tends to the water's velocity."""
    model = _model()
    cur = (0.06, -0.04)
    s = model.initial_state()
    dt, n = 0.01, 500
    states = [s]
    for _ in range(n):
        states.append(model.step(states[-1], (0.0, 0.0, 0.0, 0.0), dt, cur))
    traj = np.array(states)
    t = np.arange(n + 1) * dt
    tau = model.vehicle.mass_kg / model.vehicle.damping_linear[0]
    for i, c in ((IVX, cur[0]), (IVY, cur[1])):
        expected = c * (1.0 - np.exp(-t / tau))
        np.testing.assert_allclose(traj[:, i], expected, rtol=0, atol=1e-9)
    # Position: the integral, c (t - tau (1 - exp(-t/tau))).
    xe = cur[0] * (t - tau * (1.0 - np.exp(-t / tau)))
    np.testing.assert_allclose(traj[:, 0], xe, rtol=0, atol=1e-9)


def test_pipe_profile_centre_walls_and_shape():
    env = _env(geometry='pipe', current_speed_m_s=0.2, pipe_centre_y_m=0.3, start_y_m=0.3)
    field = WaterCurrent(env)
    radius = 0.5 * env.pipe_diameter_m
    half = math.sqrt(radius**2 - (radius - env.pipe_water_depth_m) ** 2)
    assert field.profile(0.3) == 1.0
    # At the wall 0 (rounding of 0.3 + half leaves d ~ 1e-17: (d / b)^(1/7) < 0.01).
    assert field.profile(0.3 + half) < 0.01
    assert (
        WaterCurrent(dataclasses.replace(env, pipe_centre_y_m=0.0, start_y_m=0.0)).profile(-half)
        == 0.0
    )
    assert field.profile(0.3 - half - 0.01) == 0.0
    # 1/7 law: at a quarter of the half-width from the wall, 0.25^(1/7).
    assert field.profile(0.3 + 0.75 * half) == pytest.approx(0.25 ** (1 / 7), rel=1e-12)
    assert field.profile(0.3 - 0.75 * half) == pytest.approx(0.25 ** (1 / 7), rel=1e-12)
    vx, vy = field.velocity(0.0, 5.0, 0.3 + 0.5 * half)
    assert vx == pytest.approx(0.2 * 0.5 ** (1 / 7), rel=1e-12) and vy == 0.0
    # Uniform in the pool.
    pool = WaterCurrent(_env(current_speed_m_s=0.1, current_direction_rad=math.pi / 2))
    assert pool.profile(0.7) == 1.0
    vx, vy = pool.velocity(0.0, 0.3, -0.6)
    assert vx == pytest.approx(0.0, abs=1e-17) and vy == pytest.approx(0.1, rel=1e-15)


def test_gust_statistics_std_and_correlation_time():
    std, tau = 0.03, 2.0
    field = WaterCurrent(_env(current_gust_std_m_s=std, current_time_constant_s=tau))
    n = 200_000  # 2000 s = 1000 correlation times
    g = np.array([field.gust(k * GUST_STEP_S) for k in range(n)])
    assert np.std(g[:, 0]) == pytest.approx(std, rel=0.08)
    assert np.std(g[:, 1]) == pytest.approx(std, rel=0.08)
    lag = int(round(tau / GUST_STEP_S))
    for j in range(2):
        x = g[:, j] - g[:, j].mean()
        rho = float(np.dot(x[:-lag], x[lag:]) / np.dot(x, x))
        assert rho == pytest.approx(math.exp(-1.0), abs=0.06)
    # The two axes are independent.
    assert abs(np.corrcoef(g[:, 0], g[:, 1])[0, 1]) < 0.1
    # Seeded: the same configuration gives the same sequence; time cannot go back.
    again = WaterCurrent(_env(current_gust_std_m_s=std, current_time_constant_s=tau))
    assert again.gust(1.0) == tuple(g[100])
    with pytest.raises(CurrentError, match='before the last query'):
        again.gust(0.5)


def test_closed_loop_drifts_with_the_current():
    """The pure closed loop holds station against a current; the true current is exposed."""
    base = simulate(CFG, build_scenario('hold', CFG.scenario), duration_s=3.0)
    cfg = dataclasses.replace(CFG, environment=_env(current_speed_m_s=0.1))
    moved = simulate(cfg, build_scenario('hold', cfg.scenario), duration_s=3.0)
    # The current pushes along +x: the vehicle is displaced that way vs still water.
    assert moved.states[-1, 0] - base.states[-1, 0] > 0.005


@pytest.mark.parametrize(
    ('key', 'value', 'match'),
    [
        ('current_speed_m_s', -0.1, 'environment.current_speed_m_s'),
        ('current_speed_m_s', 5.0, 'environment.current_speed_m_s'),
        ('current_gust_std_m_s', -0.01, 'environment.current_gust_std_m_s'),
        ('current_time_constant_s', 0.01, 'environment.current_time_constant_s'),
        ('current_direction_rad', 10.0, 'environment.current_direction_rad'),
        ('current_seed', -1, 'environment.current_seed'),
        ('current_profile_exponent', 0.5, 'environment.current_profile_exponent'),
    ],
)
def test_config_validation_names_the_key(tmp_path, key, value, match):
    text = open(_default_path()).read()
    needle = f'      {key}: '
    start = text.index(needle)
    end = text.index('\n', start)
    path = tmp_path / 'c.yaml'
    path.write_text(text[:start] + f'{needle}{value}' + text[end:])
    with pytest.raises(ConfigError, match=match):
        load_config(path)


def _default_path():
    return default_config_path()


def test_batch_runner_takes_the_configured_current():
    """The fleet in the configuration's current is the scalar plant in it (the per-vehicle
    draws are test_montecarlo's)."""
    from quadfloat_ros.sim.batch import simulate_batch
    from quadfloat_ros.sim.closed_loop import simulate

    cfg = dataclasses.replace(CFG, environment=_env(current_speed_m_s=0.05))
    scenario = build_scenario('hold', cfg.scenario)
    batch = simulate_batch(cfg, [cfg.vehicle], scenario, duration_s=2.0)
    alone = simulate(cfg, scenario, duration_s=2.0)
    np.testing.assert_allclose(batch.trajectory(0).states, alone.states, rtol=0.0, atol=1e-9)
    assert abs(alone.states[-1][0] - alone.states[0][0]) > 1e-4  # the current moved it


def test_accelerometer_feels_the_current():
    """At rest in a current the hull is pushed at D v_c / m: the accelerometer reads it."""
    model = _model()
    s = model.initial_state(yaw_rad=math.pi / 2)
    f = model.specific_force_body(s, (0.0, 0.0, 0.0, 0.0), (0.1, 0.0))
    d_m = model.vehicle.damping_linear[0] / model.vehicle.mass_kg
    # Heading +y: odom +x is body -y.
    np.testing.assert_allclose(f[:2], (0.0, -d_m * 0.1), atol=1e-15)
    still = model.specific_force_body(s, (0.0, 0.0, 0.0, 0.0))
    assert model.specific_force_body(s, (0.0, 0.0, 0.0, 0.0), (0.0, 0.0)).tobytes() == (
        still.tobytes()
    )


def test_sim_current_option_reaches_the_plant():
    from quadfloat_ros.graph.description import GraphOptions, describe_graph, launch_options

    graph = describe_graph(launch_options({'current': '0.1, 1.5'}))
    plant = graph.node('plant').overrides
    assert plant['environment.current_speed_m_s'] == 0.1
    assert plant['environment.current_direction_rad'] == 1.5
    assert (
        'environment.current_speed_m_s'
        not in describe_graph(GraphOptions()).node('plant').overrides
    )
    with pytest.raises(ConfigError, match='--current'):
        describe_graph(GraphOptions(current='0.1'))
    with pytest.raises(ConfigError, match='environment.current_speed_m_s'):
        describe_graph(GraphOptions(current='-0.1,0'))


def test_pipe_current_must_flow_along_the_axis():
    cfg = load_config()
    pipe = cfg.replace('environment', geometry='pipe', current_speed_m_s=0.1)
    assert pipe.replace('environment', current_direction_rad=math.pi).environment
    with pytest.raises(ConfigError, match='environment.current_direction_rad'):
        pipe.replace('environment', current_direction_rad=0.3)


def test_a_bad_current_is_rejected_naming_it():
    from quadfloat_ros.model.dynamics import ModelInputError

    model = _model()
    s = model.initial_state()
    with pytest.raises(ModelInputError, match='v_cy'):
        model.step(s, (0.0, 0.0, 0.0, 0.0), 0.01, (0.1, math.nan))
    with pytest.raises(ModelInputError, match='current'):
        model.step(s, (0.0, 0.0, 0.0, 0.0), 0.01, (0.1, 0.2, 0.3))
    with pytest.raises(ModelInputError, match='current'):
        model.step_batch(s[None, :], np.zeros(4), 0.01, np.zeros((2, 2)))
    # A list or an array does as well as a tuple.
    a = model.step(s, (0.0, 0.0, 0.0, 0.0), 0.01, (0.1, 0.2))
    b = model.step(s, (0.0, 0.0, 0.0, 0.0), 0.01, np.array([0.1, 0.2]))
    assert a.tobytes() == b.tobytes()
