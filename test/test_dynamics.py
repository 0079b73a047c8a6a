# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Plant model against closed forms, conservation laws and independent references.

Expected values come from the parameters through textbook formulas (steady heel
asin(tau / (rho g nabla GM)), second-order decay, terminal speeds), from scipy's
rotation code, from finite differences of the Lagrangian, or from the model itself at
a finer step (convergence order): never from re-running the model's own formulas.
"""

import dataclasses
import math

import numpy as np
import pytest
from scipy.optimize import curve_fit
from scipy.spatial.transform import Rotation

from quadfloat_ros.model.dynamics import (
    IPHI,
    IPHIDOT,
    IPSI,
    IPSIDOT,
    ITHETA,
    ITHETADOT,
    IVX,
    IVY,
    IVZ,
    IX,
    IY,
    IZ,
    STATE_SIZE,
    ModelInputError,
    PlantModel,
    euler_rate_matrix,
    rotation_matrix,
)
from quadfloat_ros.params import ConfigError, load_config


@pytest.fixture(scope='module')
def vehicle():
    return load_config().vehicle


def make_model(vehicle, **changes):
    return PlantModel(dataclasses.replace(vehicle, **changes) if changes else vehicle)


def constants(v):
    """(rho g A_wp, rho g nabla GM_T, rho g nabla GM_L) from the parameters."""
    rg = v.water_density_kg_m3 * v.gravity_m_s2
    nabla = v.mass_kg / v.water_density_kg_m3
    return (
        rg * v.waterplane_area_m2,
        rg * nabla * v.metacentric_height_transverse_m,
        rg * nabla * v.metacentric_height_longitudinal_m,
    )


def state_with(**values):
    s = np.zeros(STATE_SIZE)
    names = dict(
        x=IX,
        y=IY,
        z=IZ,
        phi=IPHI,
        theta=ITHETA,
        psi=IPSI,
        vx=IVX,
        vy=IVY,
        vz=IVZ,
        dphi=IPHIDOT,
        dtheta=ITHETADOT,
        dpsi=IPSIDOT,
    )
    for k, v in values.items():
        s[names[k]] = v
    return s


# ------------------------------------------------------------------ equilibrium
@pytest.mark.parametrize('restoring', ['nonlinear', 'linear'])
def test_rest_at_the_waterline_stays_at_rest(vehicle, restoring):
    model = make_model(vehicle, restoring_model=restoring)
    s0 = model.initial_state(x_m=0.3, y_m=-0.2, yaw_rad=1.1)
    assert np.all(model.derivative(s0, [0.0, 0.0, 0.0, 0.0]) == 0.0)
    traj = model.simulate(s0, np.zeros(4), 0.001, 2000)
    assert np.max(np.abs(traj - s0)) < 1e-15
    batch = model.step_batch(np.tile(s0, (3, 1)), np.zeros(4), 0.001)
    np.testing.assert_allclose(batch, np.tile(s0, (3, 1)), atol=1e-15)


def test_accelerometer_reads_plus_g_at_rest_and_zero_in_free_fall(vehicle):
    model = make_model(vehicle)
    g = vehicle.gravity_m_s2
    np.testing.assert_allclose(
        model.specific_force_body(model.initial_state(), np.zeros(4)), [0.0, 0.0, g], atol=1e-12
    )
    # Heeled at rest (held by torque): gravity seen in the tilted body frame.
    heeled = state_with(phi=0.2, theta=-0.1)
    f = model.specific_force_body(heeled, np.zeros(4))
    np.testing.assert_allclose(
        f,
        g
        * np.array([math.sin(0.1), math.cos(0.1) * math.sin(0.2), math.cos(0.1) * math.cos(0.2)]),
        atol=1e-12,
    )
    # Out of the water: free fall reads 0, thrust reads T/m along body z.
    high = state_with(z=5.0, phi=0.3, theta=0.2, psi=1.0, vx=1.0)
    np.testing.assert_allclose(model.specific_force_body(high, np.zeros(4)), 0.0, atol=1e-12)
    np.testing.assert_allclose(
        model.specific_force_body(high, [3.0, 0.1, 0.0, 0.0]),
        [0.0, 0.0, 3.0 / vehicle.mass_kg],
        atol=1e-12,
    )


# ------------------------------------------------------------------ steady states
def settle(model, wrench, dt, seconds, s0=None):
    s0 = model.initial_state() if s0 is None else s0
    return model.simulate(s0, np.asarray(wrench, dtype=float), dt, int(round(seconds / dt)))


@pytest.mark.parametrize(
    'restoring, expected',
    [
        ('nonlinear', math.asin(0.5)),
        ('linear', 0.5),
    ],
)
@pytest.mark.parametrize('axis', ['roll', 'pitch'])
def test_steady_heel_under_constant_torque(vehicle, restoring, expected, axis):
    model = make_model(vehicle, restoring_model=restoring)
    _, k_t, k_l = constants(vehicle)
    # Half the restoring stiffness: asin(0.5) = pi/6 (nonlinear), 0.5 rad (linear).
    if axis == 'roll':
        wrench, index = [0.0, 0.5 * k_t, 0.0, 0.0], IPHI
    else:
        wrench, index = [0.0, 0.0, 0.5 * k_l, 0.0], ITHETA
    final = settle(model, wrench, 0.002, 6.0)[-1]
    assert final[index] == pytest.approx(expected, abs=1e-7)
    others = np.delete(final, index)
    assert np.max(np.abs(others)) < 1e-7


@pytest.mark.parametrize('restoring, amplitude', [('linear', 0.02), ('nonlinear', 0.005)])
@pytest.mark.parametrize('axis', ['roll', 'pitch'])
def test_free_decay_natural_frequency_and_damping_ratio(vehicle, restoring, amplitude, axis):
    model = make_model(vehicle, restoring_model=restoring)
    _, k_t, k_l = constants(vehicle)
    if axis == 'roll':
        index, stiff = IPHI, k_t
        inertia, damp = vehicle.inertia_xx_kg_m2, vehicle.damping_linear[3]
        s0 = state_with(phi=amplitude)
    else:
        index, stiff = ITHETA, k_l
        inertia, damp = vehicle.inertia_yy_kg_m2, vehicle.damping_linear[4]
        s0 = state_with(theta=amplitude)
    dt = 0.001
    traj = model.simulate(s0, np.zeros(4), dt, 2500)
    t = np.arange(len(traj)) * dt
    x = traj[:, index]
    # Initial estimates from the data: zero crossings and successive peaks.
    sign = np.signbit(x)
    idx = np.nonzero(sign[1:] != sign[:-1])[0]
    crossings = t[idx] - x[idx] * dt / (x[idx + 1] - x[idx])
    omega_d0 = math.pi / np.mean(np.diff(crossings[:4]))
    sigma0 = math.log(abs(x[0] / x[np.argmax(t > 2 * math.pi / omega_d0) - 1])) / (
        2 * math.pi / omega_d0
    )

    def decay(tt, a, sigma, omega_d, phase):
        return a * np.exp(-sigma * tt) * np.cos(omega_d * tt + phase)

    (_a, sigma, omega_d, _phase), _ = curve_fit(decay, t, x, p0=[amplitude, sigma0, omega_d0, 0])
    omega_n = math.hypot(sigma, omega_d)
    zeta = sigma / omega_n
    assert omega_n == pytest.approx(math.sqrt(stiff / inertia), rel=0.01)
    assert zeta == pytest.approx(damp / (2.0 * math.sqrt(stiff * inertia)), rel=0.01)


@pytest.mark.parametrize('thrust_fraction', [0.1, 0.3, 0.5])
def test_heave_offset_under_constant_thrust(vehicle, thrust_fraction):
    model = make_model(vehicle)
    k_h, _, _ = constants(vehicle)
    thrust = thrust_fraction * vehicle.hover_thrust_n
    # (The heave damping fades with the wetted fraction 1 - z/d: give it time.)
    final = settle(model, [thrust, 0.0, 0.0, 0.0], 0.002, 10.0)[-1]
    assert final[IZ] == pytest.approx(thrust / k_h, rel=1e-6)
    assert abs(final[IVZ]) < 1e-8


def test_thrust_above_weight_takes_off_and_then_accelerates_freely(vehicle):
    model = make_model(vehicle)
    thrust = 1.2 * vehicle.hover_thrust_n
    traj = settle(model, [thrust, 0.0, 0.0, 0.0], 0.002, 1.0)
    assert traj[-1, IZ] > 5 * model.draft_m
    # Once the keel is out, nothing but thrust and gravity act.
    high = traj[-1].copy()
    acc = model.derivative(high, [thrust, 0.0, 0.0, 0.0])
    assert acc[IVZ] == pytest.approx(thrust / vehicle.mass_kg - vehicle.gravity_m_s2, rel=1e-12)


def test_steady_yaw_rate_and_its_first_order_transient(vehicle):
    model = make_model(vehicle)
    tau = 0.005
    d_n, i_zz = vehicle.damping_linear[5], vehicle.inertia_zz_kg_m2
    tc = i_zz / d_n
    dt = tc / 100.0
    traj = settle(model, [0.0, 0.0, 0.0, tau], dt, 20.0 * tc)
    t = np.arange(len(traj)) * dt
    rate = tau / d_n * (1.0 - np.exp(-t / tc))
    angle = tau / d_n * (t - tc * (1.0 - np.exp(-t / tc)))
    np.testing.assert_allclose(traj[:, IPSIDOT], rate, rtol=1e-7, atol=1e-12 * tau / d_n)
    np.testing.assert_allclose(traj[:, IPSI], angle, rtol=1e-7, atol=1e-12 * tau / d_n * tc)
    assert traj[-1, IPSIDOT] == pytest.approx(tau / d_n, rel=1e-8)


@pytest.mark.parametrize('heading', [0.0, 0.7])
def test_surge_terminal_speed_under_held_pitch(vehicle, heading):
    model = make_model(vehicle)
    k_h, _, k_l = constants(vehicle)
    thrust, tau = 2.0, 0.1
    theta = math.asin(tau / k_l)  # the torque that balances the restoring moment
    speed = thrust * math.sin(theta) / vehicle.damping_linear[0]
    # Twelve surge time constants m / D_X: within 1e-5 of the terminal speed.
    duration = 12.0 * vehicle.mass_kg / vehicle.damping_linear[0]
    final = settle(
        model, [thrust, 0.0, tau, 0.0], 0.01, duration, s0=model.initial_state(yaw_rad=heading)
    )[-1]
    assert final[ITHETA] == pytest.approx(theta, rel=1e-7)
    assert final[IVX] == pytest.approx(speed * math.cos(heading), rel=2e-5, abs=1e-9)
    assert final[IVY] == pytest.approx(speed * math.sin(heading), rel=2e-5, abs=1e-9)
    assert final[IZ] == pytest.approx(thrust * math.cos(theta) / k_h, rel=1e-6)
    assert final[IPSI] == pytest.approx(heading, abs=1e-9)
    assert abs(final[IPHI]) < 1e-9


# ------------------------------------------------------------------ conservation
def test_free_tumble_in_the_air_conserves_energy_and_angular_momentum(vehicle):
    # Out of the water (no water forces), unequal inertias, no thrust: a free rigid body.
    model = make_model(
        vehicle, inertia_xx_kg_m2=0.010, inertia_yy_kg_m2=0.015, inertia_zz_kg_m2=0.022
    )
    inertia = np.diag([0.010, 0.015, 0.022])
    eta = np.array([0.1, -0.2, 0.3])
    omega = np.array([0.3, -0.2, 4.0])
    eta_dot = np.linalg.solve(euler_rate_matrix(*eta[:2]), omega)
    s0 = np.concatenate([[0.0, 0.0, 10.0], eta, [0.4, -0.3, 10.0], eta_dot])
    traj = model.simulate(s0, np.zeros(4), 0.001, 2000)
    m, g = vehicle.mass_kg, vehicle.gravity_m_s2
    for s in traj[::100]:
        w = np.array(model.body_rates(s))
        assert 0.5 * w @ inertia @ w == pytest.approx(0.5 * omega @ inertia @ omega, rel=1e-9)
        momentum = rotation_matrix(*s[IPHI : IPSI + 1]) @ inertia @ w
        np.testing.assert_allclose(
            momentum, rotation_matrix(*eta) @ inertia @ omega, rtol=0, atol=1e-10
        )
        energy = 0.5 * m * s[IVX : IVZ + 1] @ s[IVX : IVZ + 1] + m * g * s[IZ]
        assert energy == pytest.approx(0.5 * m * 100.25 + m * g * 10.0, rel=1e-11)
        np.testing.assert_allclose(s[IVX : IVY + 1], [0.4, -0.3], atol=1e-12)
    assert traj[:, IZ].min() > 5.0


def test_undamped_floating_conserves_energy_with_restoring_potential(vehicle):
    model = make_model(vehicle, damping_linear=(0.0,) * 6)
    _, k_t, k_l = constants(vehicle)
    inertia = np.diag(
        [vehicle.inertia_xx_kg_m2, vehicle.inertia_yy_kg_m2, vehicle.inertia_zz_kg_m2]
    )
    s0 = state_with(phi=0.25, theta=-0.15, dphi=0.5, dtheta=0.8, dpsi=1.5)

    def energy(s):
        w = np.array(model.body_rates(s))
        return (
            0.5 * w @ inertia @ w + k_t * (1 - math.cos(s[IPHI])) + k_l * (1 - math.cos(s[ITHETA]))
        )

    traj = model.simulate(s0, np.zeros(4), 0.0005, 4000)
    e0 = energy(s0)
    assert max(abs(energy(s) - e0) for s in traj[::50]) < 1e-8 * e0
    assert np.max(np.abs(traj[:, IZ])) == 0.0  # rolling alone does not heave
    # Heave alone (within the draft): 0.5 m zdot^2 + 0.5 rho g A_wp z^2 is conserved.
    k_h, _, _ = constants(vehicle)
    z0 = -0.3 * model.draft_m
    heave = model.simulate(state_with(z=z0), np.zeros(4), 0.0005, 2000)
    e = 0.5 * vehicle.mass_kg * heave[:, IVZ] ** 2 + 0.5 * k_h * heave[:, IZ] ** 2
    np.testing.assert_allclose(e, 0.5 * k_h * z0**2, rtol=1e-9)
    assert heave[:, IZ].max() == pytest.approx(-z0, rel=1e-6)


# ------------------------------------------------------------------ water fade-out
def test_water_forces_fade_out_as_the_keel_leaves_the_water(vehicle):
    model = make_model(vehicle)
    d, band = model.draft_m, vehicle.water_fade_band_m
    assert d == pytest.approx(vehicle.mass_kg / (1000.0 * vehicle.waterplane_area_m2))
    k_h, k_t, _ = constants(vehicle)
    i_xx, g, m = vehicle.inertia_xx_kg_m2, vehicle.gravity_m_s2, vehicle.mass_kg
    for z, wet in (
        (-0.01, 1.0),
        (0.0, 1.0),
        (d - band, 1.0),
        (d - 0.5 * band, 0.5),
        (d - 0.25 * band, 0.25),
        (d, 0.0),
        (2 * d, 0.0),
    ):
        assert model.wetted_fraction(z) == pytest.approx(wet, abs=1e-12)
        acc = model.derivative(state_with(z=z, phi=0.1), np.zeros(4))
        assert acc[IPHIDOT] == pytest.approx(-wet * k_t * math.sin(0.1) / i_xx, abs=1e-12)
        pitching = model.derivative(state_with(z=z, dtheta=0.2), np.zeros(4))
        assert pitching[ITHETADOT] == pytest.approx(
            -wet * vehicle.damping_linear[4] * 0.2 / vehicle.inertia_yy_kg_m2, abs=1e-12
        )
        # Buoyancy of the wall-sided hull rho g A_wp (d - z) until the keel is out.
        assert acc[IVZ] == pytest.approx(k_h * max(d - z, 0.0) / m - g, abs=1e-12)
    # Deck under water: the buoyancy stops growing.
    deep = model.derivative(state_with(z=-1.0), np.zeros(4))
    assert deep[IVZ] == pytest.approx(k_h * vehicle.hull_height_m / m - g, rel=1e-12)


@pytest.mark.parametrize('key, value', [('hull_height_m', 0.01), ('water_fade_band_m', 0.02)])
def test_hull_geometry_must_fit_the_rest_draft(vehicle, key, value):
    with pytest.raises(ConfigError, match=f'vehicle.{key} = {value}'):
        dataclasses.replace(vehicle, **{key: value})


# ------------------------------------------------------------------ kinematics
@pytest.mark.parametrize('angles', [(0.1, 0.2, 0.3), (-0.7, 0.4, 2.5), (1.2, -1.0, -3.0)])
def test_rotation_matrix_matches_scipy_zyx(angles):
    phi, theta, psi = angles
    ref = Rotation.from_euler('ZYX', [psi, theta, phi]).as_matrix()
    np.testing.assert_allclose(rotation_matrix(phi, theta, psi), ref, atol=1e-15)


def test_rotation_and_rate_matrices_spot_values():
    # Nose down 90 degrees: body x points down, body z forward (REP 103 pitch sign).
    np.testing.assert_allclose(
        rotation_matrix(0.0, math.pi / 2, 0.0), [[0, 0, 1], [0, 1, 0], [-1, 0, 0]], atol=1e-15
    )
    # Roll 90 degrees: the left side (body y) points up.
    np.testing.assert_allclose(
        rotation_matrix(math.pi / 2, 0.0, 0.0) @ [0, 1, 0], [0, 0, 1], atol=1e-15
    )
    np.testing.assert_allclose(euler_rate_matrix(0.0, 0.0), np.eye(3), atol=0)
    np.testing.assert_allclose(
        euler_rate_matrix(math.pi / 2, 0.0), [[1, 0, 0], [0, 0, 1], [0, -1, 0]], atol=1e-15
    )
    np.testing.assert_allclose(
        euler_rate_matrix(0.0, math.pi / 6),
        [[1, 0, -0.5], [0, 1, 0], [0, 0, math.sqrt(3) / 2]],
        atol=1e-15,
    )


def test_body_rates_match_the_derivative_of_the_rotation_matrix(vehicle):
    model = make_model(vehicle)
    rng = np.random.default_rng(7)
    h = 1e-6
    for _ in range(5):
        eta = rng.uniform(-1.0, 1.0, 3)
        eta_dot = rng.uniform(-2.0, 2.0, 3)
        r_dot = (rotation_matrix(*(eta + h * eta_dot)) - rotation_matrix(*(eta - h * eta_dot))) / (
            2 * h
        )
        skew = rotation_matrix(*eta).T @ r_dot  # [omega_b]_x
        omega = np.array([skew[2, 1], skew[0, 2], skew[1, 0]])
        np.testing.assert_allclose(euler_rate_matrix(*eta[:2]) @ eta_dot, omega, atol=1e-8)
        s = np.concatenate([np.zeros(3), eta, np.zeros(3), eta_dot])
        np.testing.assert_allclose(model.body_rates(s), omega, atol=1e-8)


def test_eq_nonlinforce_agrees_with_the_third_column_of_r():
    rng = np.random.default_rng(3)
    for _ in range(5):
        phi, theta, psi = rng.uniform(-1.0, 1.0, 3)
        s, c = math.sin, math.cos
        f_x = s(phi) * s(psi) + c(phi) * c(psi) * s(theta)
        f_y = -(c(psi) * s(phi) - c(phi) * s(psi) * s(theta))
        np.testing.assert_allclose(rotation_matrix(phi, theta, psi)[:2, 2], [f_x, f_y], atol=1e-15)


def test_rotational_dynamics_match_the_lagrangian_form(vehicle):
    """eta_ddot = J^-1 (W^T tau_b - C - D eta_dot - g(eta)), J and C by finite differences."""
    v = dataclasses.replace(
        vehicle, inertia_xx_kg_m2=0.010, inertia_yy_kg_m2=0.015, inertia_zz_kg_m2=0.022
    )
    model = PlantModel(v)
    inertia = np.diag([0.010, 0.015, 0.022])
    _, k_t, k_l = constants(v)
    d_eta = np.array(v.damping_linear[3:])

    def jmat(eta):
        w = euler_rate_matrix(eta[0], eta[1])
        return w.T @ inertia @ w

    rng = np.random.default_rng(11)
    h = 1e-6
    for _ in range(6):
        eta = rng.uniform(-0.8, 0.8, 3)
        eta_dot = rng.uniform(-3.0, 3.0, 3)
        tau_b = rng.uniform(-0.2, 0.2, 3)
        np.testing.assert_allclose(model.generalized_inertia(*eta[:2]), jmat(eta), atol=1e-15)
        j_dot = sum(
            (jmat(eta + h * e) - jmat(eta - h * e)) / (2 * h) * eta_dot[k]
            for k, e in enumerate(np.eye(3))
        )
        grad = np.array(
            [
                (eta_dot @ jmat(eta + h * e) @ eta_dot - eta_dot @ jmat(eta - h * e) @ eta_dot)
                / (2 * h)
                for e in np.eye(3)
            ]
        )
        coriolis = j_dot @ eta_dot - 0.5 * grad
        restoring = np.array([k_t * math.sin(eta[0]), k_l * math.sin(eta[1]), 0.0])
        generalised = euler_rate_matrix(*eta[:2]).T @ tau_b
        expected = np.linalg.solve(jmat(eta), generalised - coriolis - d_eta * eta_dot - restoring)
        s = np.concatenate([[0.0, 0.0, -0.001], eta, np.zeros(3), eta_dot])
        got = model.derivative(s, np.concatenate([[0.0], tau_b]))[IPHIDOT:]
        np.testing.assert_allclose(got, expected, rtol=1e-6, atol=1e-7)


def test_translational_dynamics_match_newton(vehicle):
    model = make_model(vehicle)
    k_h, _, _ = constants(vehicle)
    rng = np.random.default_rng(5)
    m, d = vehicle.mass_kg, np.array(vehicle.damping_linear[:3])
    for _ in range(5):
        s = np.concatenate(
            [
                rng.uniform(-1, 1, 2),
                [rng.uniform(-0.01, 0.0)],
                rng.uniform(-0.5, 0.5, 3),
                rng.uniform(-0.3, 0.3, 6),
            ]
        )
        thrust = rng.uniform(0.0, 6.0)
        force = (
            rotation_matrix(*s[IPHI : IPSI + 1]) @ [0, 0, thrust]
            - [0, 0, k_h * s[IZ]]
            - d * s[IVX : IVZ + 1]
        )
        acc = model.derivative(s, [thrust, 0.0, 0.0, 0.0])
        np.testing.assert_allclose(acc[IVX : IVZ + 1], force / m, atol=1e-12)
        np.testing.assert_array_equal(acc[:6], s[IVX:])


def test_anisotropic_damping_acts_in_the_heading_frame(vehicle):
    model = make_model(vehicle, damping_linear=(1.0, 4.0) + vehicle.damping_linear[2:])
    m = vehicle.mass_kg
    psi = 0.6
    # Moving along the heading feels D_X, sideways D_Y, whatever the heading.
    fwd = state_with(psi=psi, vx=math.cos(psi), vy=math.sin(psi))
    side = state_with(psi=psi, vx=-math.sin(psi), vy=math.cos(psi))
    np.testing.assert_allclose(
        model.derivative(fwd, np.zeros(4))[IVX : IVY + 1],
        -1.0 / m * np.array([math.cos(psi), math.sin(psi)]),
        atol=1e-12,
    )
    np.testing.assert_allclose(
        model.derivative(side, np.zeros(4))[IVX : IVY + 1],
        -4.0 / m * np.array([-math.sin(psi), math.cos(psi)]),
        atol=1e-12,
    )


# ------------------------------------------------------------------ integration
def test_rk4_global_error_is_fourth_order(vehicle):
    model = make_model(vehicle)
    k_h, _, _ = constants(vehicle)
    thrust = 3.0
    # Start heaved to equilibrium so z stays inside the smooth floating band.
    s0 = state_with(z=thrust / k_h, dphi=0.5, dtheta=-0.4, dpsi=1.0)
    wrench = np.array([thrust, 0.1, -0.05, 0.01])
    ref = model.simulate(s0, wrench, 1.0 / 6400, 6400)[-1]
    errors = [
        np.max(np.abs(model.simulate(s0, wrench, 1.0 / n, n)[-1] - ref)) for n in (100, 200, 400)
    ]
    ratios = [errors[0] / errors[1], errors[1] / errors[2]]
    assert all(13.0 < r < 19.0 for r in ratios), (errors, ratios)


def _random_states(rng, n, draft, floating=False):
    states = rng.normal(size=(n, STATE_SIZE)) * 0.3
    # Every water regime (deck under, floating, fading, keel out), or all floating
    # (the batch kernel's fast path).
    states[:, IZ] = (
        rng.uniform(-0.3, 0.3, n) * draft if floating else rng.uniform(-0.06, 2 * draft, n)
    )
    states[:, IVZ] *= 0.01 if floating else 1.0
    states[:, IPSI] = rng.uniform(-4, 4, n)
    return states


@pytest.mark.parametrize('floating', [False, True])
@pytest.mark.parametrize(
    'changes',
    [
        {},
        {'restoring_model': 'linear'},
        {
            'damping_linear': (1.0, 3.0, 6.0, 0.12, 0.1, 0.012),
            'damping_quadratic': (0.5, 0.8, 2.0, 0.01, 0.02, 0.003),
        },
        {'damping_quadratic': (0.0, 0.0, 1.0, 0.0, 0.0, 0.0)},
    ],
)
def test_batch_equals_single_steps(vehicle, changes, floating):
    model = make_model(vehicle, **changes)
    rng = np.random.default_rng(2)
    n = 64
    states = _random_states(rng, n, model.draft_m, floating)
    wrenches = np.column_stack([rng.uniform(0, 20, n), rng.normal(size=(n, 3)) * 0.2])
    states_before, wrenches_before = states.copy(), wrenches.copy()
    batch = model.step_batch(states, wrenches, 0.002)
    single = np.array([model.step(s, w, 0.002) for s, w in zip(states, wrenches)])
    np.testing.assert_allclose(batch, single, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(states, states_before)
    np.testing.assert_array_equal(wrenches, wrenches_before)
    # A second batch size reuses nothing stale; one wrench broadcasts to all.
    few = model.step_batch(states[:5], wrenches[0], 0.002)
    np.testing.assert_allclose(
        few, [model.step(s, wrenches[0], 0.002) for s in states[:5]], rtol=0, atol=1e-12
    )


def test_simulate_variants_equal_step_loops(vehicle):
    model = make_model(vehicle)
    s0 = state_with(phi=0.1, dpsi=0.3)
    wrenches = np.column_stack(
        [np.linspace(1, 3, 20), np.full(20, 0.05), np.zeros(20), np.full(20, 0.002)]
    )
    s, loop = s0, [s0]
    for w in wrenches:
        s = model.step(s, w, 0.01)
        loop.append(s)
    np.testing.assert_array_equal(model.simulate(s0, wrenches, 0.01, 20), np.array(loop))
    seen = []

    def policy(t, state):
        seen.append(t)
        return wrenches[int(round(t / 0.01))]

    np.testing.assert_array_equal(model.simulate(s0, policy, 0.01, 20), np.array(loop))
    assert seen == pytest.approx([0.01 * k for k in range(20)])
    assert model.simulate(s0, wrenches[0], 0.01, 0).shape == (1, STATE_SIZE)


def test_step_returns_a_new_array_and_never_mutates(vehicle):
    model = make_model(vehicle)
    s = state_with(phi=0.1)
    w = np.array([2.0, 0.0, 0.0, 0.0])
    before = s.copy()
    out = model.step(s, w, 0.001)
    assert out is not s and not np.shares_memory(out, s)
    np.testing.assert_array_equal(s, before)


@pytest.mark.parametrize(
    'call, match',
    [
        (lambda m, s, w: m.step(s[:11], w, 0.001), r'state has shape \(11,\)'),
        (lambda m, s, w: m.step(s, w[:3], 0.001), r'wrench has shape \(3,\)'),
        (lambda m, s, w: m.step(s, w, 0.0), 'dt_s = 0.0'),
        (lambda m, s, w: m.step(s, w, float('nan')), 'dt_s = nan'),
        (
            lambda m, s, w: m.step(s, [1.0, float('nan'), 0, 0], 0.001),
            r'wrench\[1\] \(tau_phi\) = nan',
        ),
        (
            lambda m, s, w: m.step(np.r_[s[:4], np.inf, s[5:]], w, 0.001),
            r'state\[4\] \(theta\) = inf',
        ),
        (
            lambda m, s, w: m.step_batch(np.tile(s, (2, 1)), np.ones((3, 4)), 0.001),
            r'wrenches has shape \(3, 4\)',
        ),
        (lambda m, s, w: m.step_batch(s, w, 0.001), r'states has shape \(12,\)'),
        (
            lambda m, s, w: m.step_batch(np.array([s, np.r_[s[:2], np.nan, s[3:]]]), w, 0.001),
            r'states\[1, 2\] \(z\) = nan',
        ),
        (lambda m, s, w: m.simulate(s, w, 0.001, -1), 'n_steps = -1'),
        (lambda m, s, w: m.simulate(s, np.ones((5, 4)), 0.001, 4), r'wrench has shape \(5, 4\)'),
        (lambda m, s, w: m.derivative(s, 'abcd'), 'wrench'),
    ],
)
def test_invalid_inputs_raise_naming_the_element(vehicle, call, match):
    model = make_model(vehicle)
    with pytest.raises(ModelInputError, match=match):
        call(model, model.initial_state(), np.array([1.0, 0.0, 0.0, 0.0]))


# ------------------------------------------------------------------ wall contact
# Closed forms of the penalty contact (docs/model.md, Wall contact): a critically
# damped spring-damper that never pulls, hit head-on at v0 with no other force, has
# delta(t) = v0 t exp(-w t) (w = sqrt(k / m)); the force k delta + c delta_dot =
# m v0 w exp(-w t) (2 - w t) vanishes at w t = 2, where the hull leaves at
# v0 exp(-2) (kinetic energy kept: exp(-4) = 1.8 %), after the deepest point
# v0 / (w e) at w t = 1.

ENV = load_config().environment
PIPE_ENV = dataclasses.replace(ENV, geometry='pipe')
NO_SURGE_SWAY = {'damping_linear': (0.0, 0.0, 6.0, 0.07423, 0.07804, 0.01036)}


def free_radius(vehicle, env):
    """How far the hull centre can go from the pool centre / pipe axis (parameters)."""
    if env.geometry == 'pool':
        return 0.5 * env.pool_diameter_m - vehicle.hull_radius_m
    radius = 0.5 * env.pipe_diameter_m
    half = math.sqrt(radius**2 - (radius - env.pipe_water_depth_m) ** 2)
    return half - vehicle.hull_radius_m


def walled(vehicle, env=ENV, **changes):
    return PlantModel(dataclasses.replace(vehicle, **changes) if changes else vehicle, env)


def test_far_from_the_wall_the_walled_model_is_bit_identical(vehicle):
    free = walled(vehicle)
    assert free.has_walls and not make_model(vehicle).has_walls
    rng = np.random.default_rng(8)
    states = _random_states(rng, 200, make_model(vehicle).draft_m)
    # Anywhere inside, up to 0.4 m/s: far enough that no step can reach the wall.
    r = 0.45 * np.sqrt(rng.uniform(size=200))
    a = rng.uniform(-math.pi, math.pi, 200)
    states[:, IX], states[:, IY] = r * np.cos(a), r * np.sin(a)
    states[:, IVX : IVY + 1] = rng.uniform(-0.28, 0.28, (200, 2))
    wrenches = np.column_stack([rng.uniform(0, 20, 200), rng.normal(size=(200, 3)) * 0.2])
    open_water = make_model(vehicle)
    for s, w in zip(states, wrenches):
        assert np.array_equal(free.step(s, w, 0.005), open_water.step(s, w, 0.005))
        assert np.array_equal(free.derivative(s, w), open_water.derivative(s, w))
        assert np.array_equal(free.specific_force_body(s, w), open_water.specific_force_body(s, w))
    assert np.array_equal(
        free.step_batch(states, wrenches, 0.005), open_water.step_batch(states, wrenches, 0.005)
    )
    # A whole sailing run that stays in the pool: the same trajectory, bit for bit.
    sail = np.array([2.0, 0.002, -0.001, 0.0005])
    run = free.simulate(free.initial_state(), sail, 0.005, 2000)
    assert 0.05 < np.max(np.hypot(run[:, IX], run[:, IY])) < free_radius(vehicle, ENV) - 0.2
    assert np.array_equal(run, open_water.simulate(open_water.initial_state(), sail, 0.005, 2000))
    # wall_contact off: no walls at all.
    off = walled(vehicle, dataclasses.replace(ENV, wall_contact=False))
    assert not off.has_walls and off.wall_clearance_m(5.0, 0.0) == math.inf


@pytest.mark.parametrize('env', [ENV, PIPE_ENV], ids=['pool', 'pipe'])
@pytest.mark.parametrize('dt, rtol', [(1e-4, 5e-3), (0.005, 0.1)], ids=['fine', '200Hz'])
def test_head_on_hit_is_inelastic_with_the_critically_damped_closed_form(vehicle, env, dt, rtol):
    model = walled(vehicle, env, **NO_SURGE_SWAY)
    free = free_radius(vehicle, env)
    v0, angle = 0.2, 0.7  # pool: along a radius at 0.7 rad; pipe: along +y
    n = (math.cos(angle), math.sin(angle)) if env.geometry == 'pool' else (0.0, 1.0)
    s = state_with(x=(free - 0.01) * n[0], y=(free - 0.01) * n[1], vx=v0 * n[0], vy=v0 * n[1])
    run = model.simulate(s, np.zeros(4), dt, int(round(0.3 / dt)))
    radial = run[:, IX] * n[0] + run[:, IY] * n[1]
    v_radial = run[:, IVX] * n[0] + run[:, IVY] * n[1]
    omega = math.sqrt(ENV.wall_stiffness_n_m / vehicle.mass_kg)
    assert -v_radial[-1] == pytest.approx(v0 * math.exp(-2.0), rel=rtol)
    assert radial.max() - free == pytest.approx(v0 / (omega * math.e), rel=rtol)
    # Inelastic: 98 % of the kinetic energy is gone (exp(-4) kept), none of it in
    # sliding (a head-on hit has no tangential velocity to rub).
    kept = float(np.sum(run[-1, IVX : IVY + 1] ** 2) / v0**2)
    assert kept == pytest.approx(math.exp(-4.0), rel=2.2 * rtol)
    assert abs(run[-1, IVX] * n[1] - run[-1, IVY] * n[0]) < 1e-12
    assert model.wall_clearance_m(*run[-1, IX : IY + 1]) > 0.0  # left the wall


def pressed_against_the_pipe_wall(vehicle, thrust_n, heel_rad, pitch_rad=0.0, vx=0.0):
    """State and wrench at rest against the +y pipe wall, heeled into it.

    The roll heel tilts the thrust towards the wall (F_n = T sin(-phi)), a pitch heel
    along it (F_t = T cos(phi) sin(theta)); the torque is the restoring moment
    W^-T (k_T sin phi, k_L sin theta, 0), the height the heave balance, and the hull
    sits F_n / k into the wall: every force balances except the friction.
    """
    kh, kt, kl = constants(vehicle)
    f_n = -thrust_n * math.sin(heel_rad)
    w = euler_rate_matrix(heel_rad, pitch_rad)
    tau = np.linalg.solve(w.T, [kt * math.sin(heel_rad), kl * math.sin(pitch_rad), 0.0])
    z = thrust_n * math.cos(heel_rad) * math.cos(pitch_rad) / kh
    s = state_with(
        y=free_radius(vehicle, PIPE_ENV) + f_n / PIPE_ENV.wall_stiffness_n_m,
        z=z,
        phi=heel_rad,
        theta=pitch_rad,
        vx=vx,
    )
    return s, np.array([thrust_n, *tau]), f_n


def test_sliding_along_the_wall_decelerates_at_mu_f_n_over_m(vehicle):
    # Pressed with 0.1 N (2 N heeled 0.05 rad into the wall), sliding at 0.1 m/s, no
    # hull damping: Coulomb friction mu F_n decelerates it uniformly until the speed
    # falls to mu F_n / c_t, then the viscous part takes it to rest exponentially.
    model = walled(vehicle, PIPE_ENV, **NO_SURGE_SWAY)
    v0, dt = 0.1, 0.005
    s, wrench, f_n = pressed_against_the_pipe_wall(vehicle, 2.0, -0.05, vx=v0)
    mu, c_t = PIPE_ENV.wall_friction_coefficient, PIPE_ENV.wall_friction_viscous_n_s_m
    decel = mu * f_n / vehicle.mass_kg
    assert decel == pytest.approx(0.0601, abs=1e-4)
    run = model.simulate(s, wrench, dt, 200)  # 1 s, all Coulomb
    t = np.arange(201) * dt
    np.testing.assert_allclose(run[:, IVX], v0 - decel * t, rtol=0, atol=1e-12)
    np.testing.assert_allclose(run[:, IX], v0 * t - 0.5 * decel * t * t, rtol=0, atol=1e-12)
    np.testing.assert_allclose(
        run[:, [IY, IZ, IPHI, ITHETA]], np.tile(s[[IY, IZ, IPHI, ITHETA]], (201, 1)), atol=1e-12
    )
    # The accelerometer feels the friction: -decel along body x (level in pitch).
    assert model.specific_force_body(run[100], wrench)[0] == pytest.approx(-decel, abs=1e-12)
    # To rest: Coulomb down to v_s = mu F_n / c_t at t_s, then v_s m / c_t of creep.
    v_s = mu * f_n / c_t
    t_s = (v0 - v_s) / decel
    stop = v0 * t_s - 0.5 * decel * t_s**2 + v_s * vehicle.mass_kg / c_t
    end = model.simulate(s, wrench, dt, 1000)[-1]
    assert end[IX] == pytest.approx(stop, rel=1e-6)
    assert abs(end[IVX]) < 1e-9
    # Frictionless wall (mu = 0, c_t = 0): the slide keeps its speed.
    slick = walled(
        vehicle,
        dataclasses.replace(
            PIPE_ENV, wall_friction_coefficient=0.0, wall_friction_viscous_n_s_m=0.0
        ),
        **NO_SURGE_SWAY,
    )
    assert slick.simulate(s, wrench, dt, 200)[-1, IVX] == pytest.approx(v0, abs=1e-12)


@pytest.mark.parametrize('pitch', [0.01, 0.1], ids=['below-limit', 'above-limit'])
def test_tangential_push_creeps_below_the_coulomb_limit_and_slides_above(vehicle, pitch):
    # Pressed with 0.1 N, pushed along the wall by T cos(phi) sin(theta): 0.020 N
    # (below mu F_n = 0.05 N) creeps at F_t / c_t; 0.199 N slides away at
    # (F_t - mu F_n) / m.
    model = walled(vehicle, PIPE_ENV, **NO_SURGE_SWAY)
    s, wrench, f_n = pressed_against_the_pipe_wall(vehicle, 2.0, -0.05, pitch)
    f_t = 2.0 * math.cos(-0.05) * math.sin(pitch)
    mu, c_t = PIPE_ENV.wall_friction_coefficient, PIPE_ENV.wall_friction_viscous_n_s_m
    run = model.simulate(s, wrench, 0.005, 400)
    if f_t < mu * f_n:
        # First-order approach to the creep speed, time constant m / c_t = 42 ms.
        assert run[-1, IVX] == pytest.approx(f_t / c_t, rel=1e-9)
    else:
        t = np.arange(401) * 0.005
        a = (f_t - mu * f_n) / vehicle.mass_kg
        # The creep phase of the first instants (until c_t v = mu F_n, 10 ms) aside.
        late = t > 0.2
        slope = np.polyfit(t[late], run[late, IVX], 1)[0]
        assert slope == pytest.approx(a, rel=1e-9)


@pytest.mark.parametrize('env', [ENV, PIPE_ENV], ids=['pool', 'pipe'])
def test_batch_equals_single_steps_in_wall_contact(vehicle, env):
    model = walled(vehicle, env)
    rng = np.random.default_rng(4)
    n = 300
    states = _random_states(rng, n, model.draft_m, floating=True)
    free = free_radius(vehicle, env)
    # Around the wall: clear, just touching, 5 mm in; moving in, out and along it.
    r = free + rng.uniform(-0.01, 0.005, n)
    a = rng.uniform(-math.pi, math.pi, n)
    if env.geometry == 'pool':
        states[:, IX], states[:, IY] = r * np.cos(a), r * np.sin(a)
    else:
        states[:, IX], states[:, IY] = rng.uniform(-3, 3, n), np.sign(a) * r
    states[:, IVX : IVY + 1] = rng.normal(size=(n, 2)) * 0.1
    wrenches = np.column_stack([rng.uniform(0, 10, n), rng.normal(size=(n, 3)) * 0.05])
    single = np.array([model.step(s, w, 0.005) for s, w in zip(states, wrenches)])
    np.testing.assert_allclose(
        model.step_batch(states, wrenches, 0.005), single, rtol=0, atol=1e-12
    )
    # Every regime was exercised: clear, pushed with Coulomb and with viscous
    # friction, and touching but separating (no pull).
    mu = env.wall_friction_coefficient
    kinds = set()
    for s, w in zip(states, wrenches):
        # The wall's share of the acceleration, split along the outward normal.
        a = (model.derivative(s, w) - make_model(vehicle).derivative(s, w))[IVX : IVY + 1]
        normal = (
            s[IX : IY + 1] / np.hypot(*s[IX : IY + 1])
            if env.geometry == 'pool'
            else np.array([0.0, np.sign(s[IY])])
        )
        a_n = -float(a @ normal)
        a_t = float(np.hypot(*(a + a_n * normal)))
        if model.wall_clearance_m(s[IX], s[IY]) > 0:
            assert a_n == 0.0 and a_t == 0.0
            kinds.add('clear')
        elif a_n == 0.0:
            assert a_t == 0.0
            kinds.add('separating')  # touching, but the force would pull
        elif abs(a_t - mu * a_n) < 1e-12:
            kinds.add('coulomb')
        else:
            assert a_n > 0.0 and a_t < mu * a_n
            kinds.add('viscous')
    assert kinds == {'clear', 'coulomb', 'viscous', 'separating'}
    # And a run that stays against the wall agrees step after step.
    x, xb = states[:8].copy(), states[:8].copy()
    for _ in range(200):
        x = np.array([model.step(s, w, 0.005) for s, w in zip(x, wrenches[:8])])
        xb = model.step_batch(xb, wrenches[:8], 0.005)
    np.testing.assert_allclose(xb, x, rtol=0, atol=1e-9)
    assert np.all([model.wall_clearance_m(*s[IX : IY + 1]) > -0.01 for s in x])
