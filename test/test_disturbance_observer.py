# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The disturbance observer: its discrete model, its gain, and the force it finds."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from quadfloat_ros.control.disturbance_observer import (
    AxisObserver,
    AxisTuning,
    DisturbanceObserver,
)
from quadfloat_ros.control.errors import ObserverInputError
from quadfloat_ros.model.dynamics import PlantModel
from quadfloat_ros.params import load_config

CFG = load_config()
DT = 0.01
TRANSLATION = AxisTuning(measurement_std=0.002, acceleration_std=0.02, disturbance_rate_std=0.05)
ROTATION = AxisTuning(measurement_std=0.002, acceleration_std=0.05, disturbance_rate_std=0.002)


def test_discrete_model_is_the_damped_mass_in_closed_form():
    """From rest under constant u: v = u/D (1 - e), p = u/D (t - m/D (1 - e)), e = exp(-D t/m)."""
    m, d = 0.8319, 0.12
    obs = AxisObserver(m, d, DT, TRANSLATION)
    e = math.exp(-d * DT / m)
    assert obs.gamma[1] == pytest.approx((1 - e) / d, rel=1e-12)
    assert obs.gamma[0] == pytest.approx((DT - m / d * (1 - e)) / d, rel=1e-10)
    assert obs.phi[1, 1] == pytest.approx(e, rel=1e-12)
    assert obs.phi[1, 2] == pytest.approx(obs.gamma[1], rel=1e-12)  # d enters as u does


def test_gain_solves_the_riccati_equation_and_the_filter_is_stable():
    obs = AxisObserver(0.8319, 0.12, DT, TRANSLATION)
    h = np.array([[1.0, 0.0, 0.0]])
    r = TRANSLATION.measurement_std**2
    p_post = obs.covariance
    p_prior = obs.phi @ p_post @ obs.phi.T + obs.q
    k = p_prior @ h.T / (h @ p_prior @ h.T + r)
    np.testing.assert_allclose(k.ravel(), obs.gain, rtol=1e-8)
    closed = (np.eye(3) - np.outer(obs.gain, h)) @ obs.phi
    assert max(abs(np.linalg.eigvals(closed))) < 1.0


def _observer() -> DisturbanceObserver:
    v = CFG.vehicle
    return DisturbanceObserver(
        v.mass_kg,
        v.inertia_zz_kg_m2,
        v.damping_linear[0],
        v.damping_linear[1],
        v.damping_linear[5],
        DT,
        TRANSLATION,
        ROTATION,
    )


def test_finds_the_force_of_a_current_on_the_real_plant():
    """A vehicle at rest in a 0.1 m/s current at 30 degrees, no thrust: the damping of
    the velocity relative to the water, -D (v - v_c), is the observer's -D v plus the
    disturbance D v_c, constant while the vehicle picks up speed.  The plant (RK4, the
    full rigid body) is not the observer's model; after the observer's own settling
    time the estimate must be within 5 % of D |v_c|."""
    model = PlantModel(CFG.vehicle, dataclasses.replace(CFG.environment, wall_contact=False))
    obs = _observer()
    d = CFG.vehicle.damping_linear[0]
    cur = (0.1 * math.cos(math.pi / 6), 0.1 * math.sin(math.pi / 6))
    settle = max(a.settling_time_s() for a in (obs.axes['x'], obs.axes['y']))
    assert 0.5 < settle < 5.0, settle
    s = model.initial_state()
    no_thrust = (0.0, 0.0, 0.0, 0.0)
    errors = []
    for k in range(int(8.0 / DT)):
        est = obs.update(s[0], s[1], s[5], no_thrust[0], no_thrust[3], s[3], s[4])
        true = (d * cur[0], d * cur[1])
        if k * DT > settle:
            errors.append(max(abs(est.force_x_n - true[0]), abs(est.force_y_n - true[1])))
        s = model.step(s, no_thrust, DT, cur)
    assert max(errors) < 0.05 * d * 0.1, (settle, max(errors), d * 0.1)


def test_heading_innovations_wrap_at_pi():
    obs = AxisObserver(0.002, 0.0712, DT, ROTATION, angular=True)
    obs.update(math.pi - 0.001, 0.0)
    state = obs.update(-math.pi + 0.001, 0.0)  # 2 mrad on, not 2 pi back
    assert abs(state[2]) < 0.01 and -math.pi <= state[0] < math.pi


@pytest.mark.parametrize(
    ('field', 'kwargs'),
    [
        ('thrust_n', {'thrust_n': math.nan}),
        ('position', {'x_m': math.inf}),
        ('force', {'torque_z_n_m': math.nan}),
    ],
)
def test_a_non_finite_input_is_refused_by_name(field, kwargs):
    obs = _observer()
    args = {
        'x_m': 0.0,
        'y_m': 0.0,
        'psi_rad': 0.0,
        'thrust_n': 0.0,
        'torque_z_n_m': 0.0,
        'phi_rad': 0.0,
        'theta_rad': 0.0,
    }
    obs.update(**args)
    with pytest.raises(ObserverInputError, match=field):
        obs.update(**{**args, **kwargs})


def test_a_bad_tuning_is_refused_by_name():
    with pytest.raises(ObserverInputError, match='disturbance_rate_std'):
        AxisObserver(1.0, 0.1, DT, AxisTuning(0.01, 0.01, 0.0))


def test_the_propagated_covariance_settles_on_the_steady_state_filter():
    """Predicted and corrected every step, the time-varying filter's covariance and gain
    reach the steady-state ones of the Riccati equation (what ``update`` runs)."""
    obs = AxisObserver(0.8319, 0.12, DT, TRANSLATION)
    obs.correct(0.0)
    obs.p = np.diag([1e-2, 1e-2, 1.0])  # far from steady state
    for _ in range(3000):
        obs.predict(0.0)
        obs.correct(0.0)
    np.testing.assert_allclose(obs.p, obs.covariance, rtol=1e-6, atol=1e-15)


def test_the_tick_estimator_finds_the_force_from_either_tilt():
    """In the pure closed loop, the PI holding station in a 0.05 m/s current (ideal
    sensors, nothing fed forward), the tick-level estimator (motors' lag, covariance
    propagated, poses every 3 or 4 ticks) finds ``D v_c`` within 3 % after 4 s from the
    IMU's tilt and from the model's asin(tau / K) alike."""
    from quadfloat_ros.control.disturbance_observer import DisturbanceEstimator
    from quadfloat_ros.sim.closed_loop import simulate
    from quadfloat_ros.sim.scenario import hold

    cfg = CFG.replace('environment', current_speed_m_s=0.05, current_direction_rad=2.0)
    d = CFG.vehicle.damping_linear[0] * 0.05
    for source in ('imu', 'model'):
        c = cfg.replace('disturbance_estimator', enabled=True, tilt_source=source)
        tr = simulate(c, hold(4.0))
        est = tr.disturbance[-1]
        assert est[:2] == pytest.approx((d * math.cos(2.0), d * math.sin(2.0)), abs=0.03 * d)
    assert DisturbanceEstimator.from_config(cfg).t_ns is None
