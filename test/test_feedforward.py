# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The disturbance feed-forward: in the PI step, in the controller's step, in the loop."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from quadfloat_ros.control.controllers import (
    ControlError,
    ControlLoop,
    PIGains,
    PIState,
    TiltStiffness,
    feedforward_outputs,
    pi_step,
)
from quadfloat_ros.model.plant_constants import plant_coefficients
from quadfloat_ros.params import load_config
from quadfloat_ros.sim.closed_loop import simulate
from quadfloat_ros.sim.scenario import hold

CFG = load_config()
STIFF = TiltStiffness.of_vehicle(CFG.vehicle)


def test_feedforward_is_part_of_the_request_and_its_saturation_stops_the_integral():
    g = PIGains(kp=1.0, ki=10.0, limit=1.0)
    out, st = pi_step(g, PIState(integral=0.2), 0.1, 0.01, feedforward=0.3)
    assert out == pytest.approx(0.1 + 0.2 + 0.3)
    assert st.integral == pytest.approx(0.2 + 10.0 * 0.1 * 0.01)
    # The feed-forward alone drives the request past the limit: the integral holds.
    out, st = pi_step(g, PIState(integral=0.2), 0.1, 0.01, feedforward=0.9)
    assert out == 1.0 and st.integral == 0.2
    # ... but may still shrink on a negative error.
    _, st = pi_step(g, PIState(integral=0.2), -0.01, 0.01, feedforward=0.9)
    assert st.integral < 0.2
    with pytest.raises(ControlError, match='feedforward'):
        pi_step(g, PIState(), 0.0, 0.01, feedforward=math.nan)


def test_feedforward_torques_tilt_the_thrust_against_the_force():
    """T tau / K of the tilt the torque holds is the force, in the body frame."""
    c = plant_coefficients(CFG.vehicle)
    assert (STIFF.roll_n_m_rad, STIFF.pitch_n_m_rad) == (c.kt, c.kl)
    t = 2.0
    ux, uy, uyaw = feedforward_outputs((0.01, 0.0), 0.002, 0.0, t, STIFF)
    assert ux == pytest.approx(-c.kl * 0.01 / t) and uy == 0.0 and uyaw == -0.002
    # Heading +90 degrees: an odom +x force is a body -y force; the y loop pushes +y.
    ux, uy, _ = feedforward_outputs((0.01, 0.0), 0.0, math.pi / 2, t, STIFF)
    assert ux == pytest.approx(0.0, abs=1e-15) and uy == pytest.approx(c.kt * 0.01 / t)
    with pytest.raises(ControlError, match='thrust_n'):
        feedforward_outputs((0.01, 0.0), 0.0, 0.0, 0.0, STIFF)


def test_feedforward_needs_a_stiffness():
    on = dataclasses.replace(CFG.controller, disturbance_feedforward=True)
    with pytest.raises(ControlError, match='stiffness'):
        ControlLoop(on)
    loop = ControlLoop(CFG.controller)
    with pytest.raises(ControlError, match='stiffness'):
        loop.retune({'disturbance_feedforward': True})
    assert not loop.params.disturbance_feedforward


def _loop_with_an_estimate() -> ControlLoop:
    loop = ControlLoop(CFG.controller, stiffness=STIFF)
    loop.add_setpoint(0, (0.1, 0.0, 0.0))
    loop.add_pose(0, 0.05, 0.02)
    loop.add_estimate(0, 0.01, -0.02, 0.001)
    return loop


def test_switching_the_feedforward_is_bumpless_and_it_acts_after_its_stamp():
    """Switched on, then off: each command is the one of a loop never switched."""
    tick = 10_000_000
    switched, steady = _loop_with_an_estimate(), _loop_with_an_estimate()
    for k in range(1, 4):
        switched.step(tick * k, 0.0)
        steady.step(tick * k, 0.0)
    switched.retune({'disturbance_feedforward': True})
    on, ref = switched.step(tick * 4, 0.0), steady.step(tick * 4, 0.0)
    assert on.feedforward is not None and on.feedforward[2] == -0.001
    assert ref.feedforward is None
    np.testing.assert_allclose(on.command, ref.command, rtol=0, atol=1e-15)
    switched.retune({'disturbance_feedforward': False})
    off, ref = switched.step(tick * 5, 0.0), steady.step(tick * 5, 0.0)
    assert off.feedforward is None
    np.testing.assert_allclose(off.command, ref.command, rtol=0, atol=1e-15)
    # A bad input changes nothing, the pending hand-over included.
    switched.retune({'disturbance_feedforward': True})
    state = switched._pi.state
    with pytest.raises(ControlError):
        switched.step(tick * 6, math.nan)
    assert switched._pi.state == state
    on, ref = switched.step(tick * 6, 0.0), steady.step(tick * 6, 0.0)
    np.testing.assert_allclose(on.command, ref.command, rtol=0, atol=1e-15)
    # An estimate is used only after its stamp (as a pose).
    assert switched.estimate_before(0) is None and switched.estimate_before(1) is not None


def _hold_in_current(feedforward: bool, duration_s: float):
    env = dataclasses.replace(
        CFG.environment, current_speed_m_s=0.1, current_direction_rad=math.pi / 2
    )
    ctl = dataclasses.replace(CFG.controller, disturbance_feedforward=feedforward)
    tr = simulate(dataclasses.replace(CFG, environment=env, controller=ctl), hold(duration_s))
    err = np.hypot(tr.column('x') - tr.setpoints[:, 0], tr.column('y') - tr.setpoints[:, 1])
    return tr, err


def test_estimator_and_feedforward_remove_the_steady_error_of_a_current_faster():
    """Hold in a 0.1 m/s current across the vehicle (the force D v_c = 12 mN): after 10 s
    the PI alone is still 18 cm off (its integral is slow: ki_y = 6e-4, kp / ki = 171 s);
    with the estimate fed forward the vehicle is back within 1 cm, its worst error is a
    seventh of the PI's, and the estimate is within 2 % of D v_c."""
    pi, e_pi = _hold_in_current(False, 10.0)
    ff, e_ff = _hold_in_current(True, 10.0)
    assert pi.disturbance is None and ff.disturbance is not None
    assert e_pi[-1] > 0.15, e_pi[-1]
    assert e_ff[-1] < 0.01, e_ff[-1]
    assert e_ff.max() < 0.2 * e_pi.max(), (e_ff.max(), e_pi.max())
    d = CFG.vehicle.damping_linear[1] * 0.1
    assert ff.disturbance[-1, 1] == pytest.approx(d, rel=0.02)
    assert np.all(np.isfinite(ff.states))
