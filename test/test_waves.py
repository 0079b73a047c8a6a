# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The water surface: the pool's sloshing modes, ambient waves, and what they do to the hull."""

from __future__ import annotations

import dataclasses
import hashlib
import math

import numpy as np
import pytest

from quadfloat_ros.model.dynamics import IPHI, IPSI, ITHETA, IVX, IVY, PlantModel
from quadfloat_ros.model.errors import WaveError
from quadfloat_ros.model.waves import (
    AmbientWaves,
    PoolWaves,
    WaveSettings,
    sloshing_modes,
    surface_waves,
    wavenumber,
)
from quadfloat_ros.params import ConfigError, load_config
from quadfloat_ros.sim.closed_loop import simulate
from quadfloat_ros.sim.scenario import build_scenario

# The paper's pool: 1.5 m across, 8 cm of water; the hull's 0.8319 kg.
POOL = WaveSettings(radius_m=0.75, depth_m=0.08, hull_mass_kg=0.8319)
G = 9.81


def test_mode_frequencies_follow_the_dispersion_relation_on_bessel_roots():
    """omega^2 = g k tanh(k h), k = j'_mn / R: roots of J_m' from the tables
    (Abramowitz and Stegun 9.5): j'_11 = 1.8412, j'_21 = 3.0542, j'_01 = j_11 = 3.8317."""
    modes = sloshing_modes(0.75, 0.08, 2, 1)
    roots = {(1, 1): 1.841184, (2, 1): 3.054237, (0, 1): 3.831706}
    assert [(m.m, m.n) for m in modes] == [(1, 1), (2, 1), (0, 1)]
    for mode in modes:
        k = roots[(mode.m, mode.n)] / 0.75
        assert mode.k_rad_m == pytest.approx(k, rel=1e-6)
        assert mode.omega_rad_s == pytest.approx(math.sqrt(G * k * math.tanh(k * 0.08)), rel=1e-6)
    # The slowest: 2.908 s, above the shallow-water 2 pi R / (j'_11 sqrt(g h)) = 2.889 s.
    assert modes[0].period_s == pytest.approx(2.908, abs=0.001)
    assert modes[0].period_s > 2 * math.pi * 0.75 / (1.841184 * math.sqrt(G * 0.08))


def test_a_still_hull_makes_no_waves_and_feels_none():
    waves = PoolWaves(POOL, 0.1, -0.2)
    start = waves.amplitude.copy()
    for _ in range(500):
        waves.step(0.01, 0.1, -0.2)
    np.testing.assert_allclose(waves.amplitude, start, rtol=0, atol=1e-15)
    assert waves.slope(0.1, -0.2) == pytest.approx((0.0, 0.0), abs=1e-15)


def test_shape_gradients_are_the_derivatives_of_the_shapes():
    waves = PoolWaves(POOL)
    for x, y in ((0.3, 0.1), (-0.2, 0.55), (1e-6, 0.0), (0.0, 0.0)):
        h = 1e-6
        fd = np.stack(
            [
                (waves.shape_values(x + h, y) - waves.shape_values(x - h, y)) / (2 * h),
                (waves.shape_values(x, y + h) - waves.shape_values(x, y - h)) / (2 * h),
            ],
            axis=1,
        )
        np.testing.assert_allclose(waves.shape_gradients(x, y), fd, rtol=1e-5, atol=1e-5)


def test_waves_a_moving_hull_leaves_ring_on_and_decay_at_zeta_omega():
    """The hull sails 0.25 m in 5 s (about the paper's y step) and stops: the pool keeps
    sloshing, and each mode's energy decays as exp(-2 zeta omega t)."""
    waves = PoolWaves(POOL)
    dt = 0.01
    for k in range(500):
        waves.step(dt, 0.0, 0.25 * 0.5 * (1 - math.cos(math.pi * k / 500)))
    moving = np.abs(waves.dynamic_amplitudes(0.0, 0.25)).max()
    assert moving > 1e-5  # tenths of a mm: a few mrad of slope near the hull
    slowest = waves.modes[0]
    i = next(j for j, (mo, phase) in enumerate(waves.shapes) if mo is slowest and phase == 1)

    def energy():
        a = waves.dynamic_amplitudes(0.0, 0.25)[i]
        return (slowest.omega_rad_s * a) ** 2 + waves.rate[i] ** 2

    e0 = energy()
    for _ in range(1000):
        waves.step(dt, 0.0, 0.25)
    decay = math.exp(-2 * POOL.damping_ratio * slowest.omega_rad_s * 10.0)
    assert energy() / e0 == pytest.approx(decay, rel=0.05)


@pytest.mark.parametrize(
    ('kwargs', 'name'),
    [
        ({'damping_ratio': 1.0}, 'damping_ratio'),
        ({'hull_mass_kg': 0.0}, 'hull_mass_kg'),
        ({'depth_m': 0.0}, 'depth_m'),
    ],
)
def test_bad_settings_are_refused_by_name(kwargs, name):
    base = {'radius_m': 0.75, 'depth_m': 0.08, 'hull_mass_kg': 0.8319}
    with pytest.raises(WaveError, match=name):
        PoolWaves(WaveSettings(**{**base, **kwargs}))


def test_wavenumber_solves_the_dispersion_relation():
    for period, depth in ((1.5, 0.08), (0.3, 0.08), (5.0, 0.2), (0.5, 10.0)):
        w = 2 * math.pi / period
        k = wavenumber(w, depth)
        assert G * k * math.tanh(k * depth) == pytest.approx(w * w, rel=1e-10)
    # Shallow water: k -> omega / sqrt(g h); deep: omega^2 / g.
    assert wavenumber(0.1, 0.08) == pytest.approx(0.1 / math.sqrt(G * 0.08), rel=1e-3)
    assert wavenumber(20.0, 10.0) == pytest.approx(400.0 / G, rel=1e-9)
    with pytest.raises(WaveError, match='depth_m'):
        wavenumber(1.0, 0.0)


def test_one_ambient_component_is_the_plane_wave_asked_for():
    """eta = a cos(k (x cos chi + y sin chi) - omega t), a = sqrt(2) rms; slope its
    gradient."""
    amb = AmbientWaves(0.002, 1.5, 0.6, 1, 0.3, 0.08, seed=5)
    k = wavenumber(2 * math.pi / 1.5, 0.08)
    a = 0.002 * math.sqrt(2)
    for x, y, t in ((0.1, -0.3, 0.0), (0.4, 0.2, 3.7)):
        arg = k * (x * math.cos(0.6) + y * math.sin(0.6)) - 2 * math.pi / 1.5 * t
        assert amb.elevation(x, y, t) == pytest.approx(a * math.cos(arg), abs=1e-15)
        sx, sy = amb.slope(x, y, t)
        assert (sx, sy) == pytest.approx(
            (-a * k * math.sin(arg) * math.cos(0.6), -a * k * math.sin(arg) * math.sin(0.6)),
            abs=1e-15,
        )


def test_ambient_components_have_the_rms_asked_for():
    amb = AmbientWaves(0.003, 1.0, 0.0, 8, 0.5, 0.08, seed=2)
    t = np.arange(0.0, 600.0, 0.05)
    eta = [amb.elevation(0.2, -0.1, ti) for ti in t]
    assert math.sqrt(np.mean(np.square(eta))) == pytest.approx(0.003, rel=0.05)


CFG = load_config()


def _open_water_model(**vehicle) -> PlantModel:
    env = dataclasses.replace(CFG.environment, wall_contact=False)
    return PlantModel(dataclasses.replace(CFG.vehicle, **vehicle), env)


def test_the_hull_settles_along_the_surface_normal():
    """On a steady tilted surface (slope s ahead and l to the left, heading 0.4 rad) the
    linear restoring moments k (phi - phi_s) bring the hull to phi_s = atan(l) and
    theta_s = -atan(s): its z axis along the surface normal."""
    model = _open_water_model(restoring_model='linear')
    psi = 0.4
    ahead, left = 0.004, -0.003
    gx = math.cos(psi) * ahead - math.sin(psi) * left
    gy = math.sin(psi) * ahead + math.cos(psi) * left
    s = model.initial_state(yaw_rad=psi)
    w = (model.vehicle.hover_thrust_n * 0.0, 0.0, 0.0, 0.0)
    for _ in range(3000):  # 15 s: the roll and pitch decay in ~2 s
        s = model.step(s, w, 0.005, None, (gx, gy))
    assert s[IPHI] == pytest.approx(math.atan(left), rel=1e-6)
    assert s[ITHETA] == pytest.approx(-math.atan(ahead), rel=1e-6)
    assert s[IPSI] == pytest.approx(psi, abs=1e-9)


def test_the_drift_pushes_the_hull_down_the_slope_in_closed_form():
    """-m g grad eta against the linear damping D: v(t) = v_inf (1 - exp(-D t / m)),
    v_inf = -m g grad eta / D (the Strang splitting: to (D dt / m)^2 / 12)."""
    model = _open_water_model()
    slope = (0.002, -0.001)
    s = model.initial_state()
    dt, n = 0.005, 1000
    vs = []
    for _ in range(n):
        s = model.step(s, (0.0, 0.0, 0.0, 0.0), dt, None, slope)
        vs.append((s[IVX], s[IVY]))
    v = model.vehicle
    tau = v.mass_kg / v.damping_linear[0]
    t = dt * np.arange(1, n + 1)
    for i, g in enumerate(slope):
        v_inf = -v.mass_kg * G * g / v.damping_linear[0]
        np.testing.assert_allclose(
            np.array(vs)[:, i], v_inf * (1 - np.exp(-t / tau)), rtol=0, atol=1e-6 * abs(v_inf)
        )


def test_scalar_and_batch_kernels_agree_on_waves():
    model = PlantModel(CFG.vehicle, CFG.environment)
    s = model.initial_state(0.1, -0.2, 0.7)
    s[IPHI], s[ITHETA], s[IVX], s[IVY] = 0.02, -0.01, 0.03, 0.01
    w = (8.0, 0.01, -0.02, 0.003)
    slope, cur = (0.003, -0.002), (0.02, 0.01)
    one = model.step(s, w, 0.005, cur, slope)
    many = model.step_batch(np.tile(s, (3, 1)), np.array(w), 0.005, np.array(cur), slope)
    np.testing.assert_allclose(many, np.tile(one, (3, 1)), rtol=0, atol=1e-15)
    assert not np.allclose(one, model.step(s, w, 0.005, cur))  # the waves did act


def test_water_wrench_is_the_currents_damping_and_the_waves_drift():
    model = _open_water_model()
    v = model.vehicle
    s = model.initial_state(yaw_rad=0.3)
    s[IVX] = 0.05
    fx, fy, fz, mx, my, mz = model.water_wrench(s, (0.1, -0.05), (0.002, 0.0))
    d = v.damping_linear[0]
    assert fx == pytest.approx(d * 0.1 - v.mass_kg * G * 0.002, rel=1e-12)
    assert fy == pytest.approx(d * -0.05, rel=1e-12)
    assert fz == 0.0
    # Level hull at heading 0.3: the moments towards the normal, -k_L atan(slope ahead)
    # about the heading's y axis and k_T atan(slope to the left) about its x axis.
    ahead, left = math.cos(0.3) * 0.002, -math.sin(0.3) * 0.002
    q_phi = model.roll_stiffness_n_m_rad * math.atan(left)
    q_theta = -model.pitch_stiffness_n_m_rad * math.atan(ahead)
    c, s_ = math.cos(0.3), math.sin(0.3)
    assert (mx, my, mz) == pytest.approx(
        (c * q_phi - s_ * q_theta, s_ * q_phi + c * q_theta, 0.0), rel=1e-12, abs=1e-15
    )
    assert model.water_wrench(s) == (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


# sha256 of the states of main's closed-loop y step (5 s, sensor models) before the
# waves came: flat water must stay this trajectory bit for bit.
FLAT_WATER_Y_STEP_SHA256 = 'f676302407005a0dcca21d56b91d39a870ac58c9bfc04e35bdef091082eddd41'


def test_flat_water_runs_the_trajectory_of_before_bit_for_bit():
    assert surface_waves(CFG.environment, CFG.vehicle) is None
    run = simulate(CFG, build_scenario('y-step', CFG.scenario), duration_s=5.0, sensors='models')
    assert hashlib.sha256(run.states.tobytes()).hexdigest() == FLAT_WATER_Y_STEP_SHA256


def test_waves_change_the_run_only_once_the_hull_moves():
    """The y step starts at 5 s: a still hull makes no waves (the runs agree bit for bit
    until then), a moving one does (the roll departs from flat water's)."""
    cfg = CFG.replace('environment', waves_enabled=True)
    waves = surface_waves(cfg.environment, cfg.vehicle)
    assert waves is not None and waves.pool is not None and waves.ambient is None
    flat = simulate(CFG, build_scenario('y-step', CFG.scenario), duration_s=8.0)
    wavy = simulate(cfg, build_scenario('y-step', cfg.scenario), duration_s=8.0)
    still = flat.t_s <= 5.0
    assert np.array_equal(wavy.states[still], flat.states[still])
    assert 1e-5 < np.abs(wavy.states[:, IPHI] - flat.states[:, IPHI]).max() < 0.01


@pytest.mark.parametrize(
    ('key', 'value'),
    [
        ('waves_damping_ratio', 1.0),
        ('waves_hull_coupling', -0.1),
        ('waves_ambient_amplitude_m', 0.5),
        ('waves_ambient_period_s', 0.0),
        ('waves_ambient_components', 0),
    ],
)
def test_wave_settings_are_checked_naming_the_key(key, value):
    with pytest.raises(ConfigError, match=f'environment.{key}'):
        CFG.replace('environment', **{key: value})


def test_a_bad_slope_is_rejected_naming_it():
    model = _open_water_model()
    s = model.initial_state()
    with pytest.raises(Exception, match='deta_dy'):
        model.step(s, (0.0, 0.0, 0.0, 0.0), 0.01, None, (0.0, math.nan))
    with pytest.raises(Exception, match='wave'):
        model.step_batch(s[None, :], np.zeros(4), 0.01, None, np.zeros((2, 2)))


def test_the_batch_runner_on_waves_is_the_scalar_closed_loop():
    """Two vehicles 30 % apart, each its own pool driven by its own hull plus the ambient
    waves: each follows its scalar run to 1e-9 (measured 3e-15), and the waves moved
    it."""
    import dataclasses

    from quadfloat_ros.analysis.montecarlo import draw_vehicles
    from quadfloat_ros.sim.batch import simulate_batch
    from quadfloat_ros.sim.closed_loop import simulate

    cfg = CFG.replace('environment', waves_enabled=True, waves_ambient_amplitude_m=0.003)
    fleet, _ = draw_vehicles(cfg.vehicle, 2, 30.0, np.random.default_rng(3))
    scenario = build_scenario('y-step', cfg.scenario)
    run = simulate_batch(cfg, fleet, scenario, duration_s=6.0)
    flat = CFG.replace('environment', waves_enabled=False)
    for i, vehicle in enumerate(fleet):
        ref = simulate(dataclasses.replace(cfg, vehicle=vehicle), scenario, duration_s=6.0)
        np.testing.assert_allclose(run.trajectory(i).states, ref.states, rtol=0, atol=1e-9)
    still = simulate(dataclasses.replace(flat, vehicle=fleet[0]), scenario, duration_s=6.0)
    assert np.max(np.abs(still.states[:, 3] - run.trajectory(0).states[:, 3])) > 1e-3


def test_sim_waves_option_reaches_the_plant():
    from quadfloat_ros.graph.description import GraphOptions, describe_graph, launch_options

    plant = describe_graph(launch_options({'waves': '0.002, 1.2'})).node('plant').overrides
    assert plant['environment.waves_enabled'] is True
    assert plant['environment.waves_ambient_amplitude_m'] == 0.002
    assert plant['environment.waves_ambient_period_s'] == 1.2
    assert 'environment.waves_ambient_direction_rad' not in plant
    with pytest.raises(ConfigError, match='--waves'):
        describe_graph(GraphOptions(waves='a,b'))
    with pytest.raises(ConfigError, match='environment.waves_ambient_amplitude_m'):
        describe_graph(GraphOptions(waves='1.0'))


def test_the_pipe_has_ambient_waves_only():
    """No round pool in a pipe: no modes; the ambient components at the pipe's depth."""
    pipe = CFG.replace(
        'environment', geometry='pipe', waves_enabled=True, waves_ambient_amplitude_m=0.001
    )
    waves = surface_waves(pipe.environment, pipe.vehicle)
    assert waves is not None and waves.pool is None and waves.ambient is not None
    depth = pipe.environment.pipe_water_depth_m
    periods = 1.5 * np.linspace(0.8, 1.2, 4)  # the default 1.5 s, +-20 %, 4 components
    k = [wavenumber(2 * math.pi / period, depth) for period in periods]
    np.testing.assert_allclose(np.hypot(waves.ambient.kx, waves.ambient.ky), k, rtol=1e-12)


def test_the_simulator_reports_the_water_wrench_it_applied():
    """Simulator.water_wrench is the model's at its state with the slope it held."""
    from quadfloat_ros.model.mixer import Mixer
    from quadfloat_ros.sim.simulator import Simulator

    cfg = CFG.replace('environment', waves_enabled=True, waves_ambient_amplitude_m=0.001)
    model = PlantModel(cfg.vehicle, cfg.environment)
    p = cfg.plant
    sim = Simulator(
        model,
        Mixer(cfg.vehicle),
        model.initial_state(),
        physics_rate_hz=p.physics_rate_hz,
        control_rate_hz=p.control_rate_hz,
        command_timeout_s=1.0,
        waves=surface_waves(cfg.environment, cfg.vehicle),
    )
    assert sim.water_wrench() == (0.0,) * 6  # before the first span: nothing held
    for _ in range(30):
        sim.advance()
    slope = sim.wave_slope
    assert slope is not None and math.hypot(*slope) > 1e-4
    fx, fy, *_ = sim.water_wrench()
    assert (fx, fy) == pytest.approx(
        (-cfg.vehicle.mass_kg * G * slope[0], -cfg.vehicle.mass_kg * G * slope[1]), rel=1e-12
    )
