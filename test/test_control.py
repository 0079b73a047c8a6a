# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""PI step, anti-windup, bumpless changes and the PoseController's sign conventions.

The closed-loop tests fly the controller on a small model written here from the paper:
eq. nonlinforce for the horizontal force, the linear roll/pitch/yaw dynamics of eq.
Final_model with the restoring moments rho g nabla GM sin(angle), integrated by RK4.
"""

import dataclasses
import math

import pytest

from quadfloat_ros.control import tuning
from quadfloat_ros.control.controllers import (
    PI,
    ControlError,
    ControlLoop,
    PIGains,
    PIState,
    PoseController,
    PoseControllerState,
    pi_reset,
    pi_retune,
    pi_step,
    tracking_errors,
    turn_integrals,
    wrap_angle,
)
from quadfloat_ros.params import ConfigError, ControllerParams, VehicleParams

VEHICLE = VehicleParams(
    mass_kg=0.95,
    inertia_xx_kg_m2=0.012,
    inertia_yy_kg_m2=0.012,
    inertia_zz_kg_m2=0.022,
    arm_lx_m=0.16,
    arm_ly_m=0.16,
    yaw_torque_per_thrust_m=0.016,
    motor_thrust_max_n=8.0,
    damping_linear=(1.5, 1.5, 6.0, 0.12, 0.12, 0.012),
    waterplane_area_m2=0.066,
    metacentric_height_transverse_m=0.2,
    metacentric_height_longitudinal_m=0.2,
)
BASE = ControllerParams(base_thrust_n=2.0)
DESIGNED = tuning.design_controller(VEHICLE, BASE).params


# --------------------------------------------------------------------------------------
# pi_step
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    'kwargs, match',
    [
        ({'kp': -1.0, 'ki': 0.0, 'limit': 1.0}, 'kp'),
        ({'kp': 1.0, 'ki': math.nan, 'limit': 1.0}, 'ki'),
        ({'kp': 1.0, 'ki': 0.0, 'limit': 0.0}, 'limit'),
        ({'kp': 1.0, 'ki': 0.0, 'limit': math.inf}, 'limit'),
    ],
)
def test_gains_are_validated(kwargs, match):
    with pytest.raises(ControlError, match=match):
        PIGains(**kwargs)


def test_pi_integrates_exactly_and_saturates_the_output():
    gains = PIGains(kp=2.0, ki=0.5, limit=1.0)
    state = PIState()
    for k in range(10):
        out, state = pi_step(gains, state, 0.1, 0.01)
        # Forward Euler: the output of step k uses the integral of the k steps before.
        assert out == pytest.approx(2.0 * 0.1 + k * 0.5 * 0.1 * 0.01, rel=1e-12)
    assert state.integral == pytest.approx(10 * 0.5 * 0.1 * 0.01, rel=1e-12)
    out, _ = pi_step(gains, state, 5.0, 0.01)
    assert out == 1.0
    out, _ = pi_step(gains, state, -5.0, 0.01)
    assert out == -1.0


def test_own_saturation_stops_the_integral_growing_but_lets_it_shrink():
    gains = PIGains(kp=0.1, ki=1.0, limit=0.5)
    state = PIState()
    trace = []
    for _ in range(200):  # 2 s of a large error: the request hits the limit quickly
        _out, state = pi_step(gains, state, 2.0, 0.01)
        trace.append(state.integral)
    # Frozen as soon as kp e + I > limit: I stops at the first value past 0.3.
    assert trace[-1] == trace[-50]
    assert 0.3 <= trace[-1] <= 0.3 + 1.0 * 2.0 * 0.01 + 1e-12
    _, shrunk = pi_step(gains, state, -0.5, 0.01)
    assert shrunk.integral == pytest.approx(state.integral - 0.005)


@pytest.mark.parametrize(
    'error, achieved_fraction, grows',
    [
        (1.0, 0.5, False),  # mixer delivered less than asked (positive): no growth up
        (-1.0, 0.5, False),  # delivered less negative than asked: no growth down
        (1.0, 1.0, True),  # delivered what was asked: integrate normally
    ],
)
def test_achieved_output_drives_the_anti_windup(error, achieved_fraction, grows):
    gains = PIGains(kp=0.1, ki=1.0, limit=10.0)  # the loop itself never saturates
    state = PIState()
    out, state = pi_step(gains, state, error, 0.01)
    before = state.integral
    for _ in range(100):
        out, state = pi_step(gains, state, error, 0.01, achieved=achieved_fraction * out)
    moved = abs(state.integral) - abs(before)
    if grows:
        assert moved == pytest.approx(100 * 0.01, rel=1e-9)
    else:
        assert moved == 0.0


def test_limited_integral_may_shrink():
    gains = PIGains(kp=0.1, ki=1.0, limit=10.0)
    state = PIState(integral=2.0, last_output=2.0)
    # Achieved below the request (limited high) and a negative error: shrink allowed.
    _, new = pi_step(gains, state, -1.0, 0.01, achieved=1.0)
    assert new.integral == pytest.approx(1.99)


def _simulate_saturated_loop(anti_windup: bool) -> tuple:
    """First-order plant dy/dt = (u - y) / 0.5 behind an actuator limited to +-0.3.

    The PI's own limit is far away (10), so only the achieved output can tell it about
    the saturation.  The naive PI (the textbook law written here, no anti-windup) is the
    comparison.  Returns (overshoot, settling time to 2 % of the 0.25 setpoint).
    """
    gains = PIGains(kp=4.0, ki=8.0, limit=10.0)
    dt, tau, actuator_limit, setpoint = 0.01, 0.5, 0.3, 0.25
    y, state, integral, achieved = 0.0, PIState(), 0.0, None
    ys = []
    for _ in range(3000):
        error = setpoint - y
        if anti_windup:
            u, state = pi_step(gains, state, error, dt, achieved)
        else:
            u = gains.kp * error + integral
            integral += gains.ki * error * dt
        achieved = max(-actuator_limit, min(actuator_limit, u))
        y += dt * (achieved - y) / tau
        ys.append(y)
    outside = [i for i, v in enumerate(ys) if abs(v - setpoint) > 0.02 * setpoint]
    return max(ys) - setpoint, (outside[-1] + 1) * dt


def test_anti_windup_recovers_faster_than_a_naive_pi():
    overshoot_aw, settle_aw = _simulate_saturated_loop(anti_windup=True)
    overshoot_naive, settle_naive = _simulate_saturated_loop(anti_windup=False)
    assert overshoot_naive > 0.01  # the wound-up integral overshoots
    assert overshoot_aw < 0.25 * overshoot_naive
    assert settle_aw < 0.7 * settle_naive


def test_integral_is_clamped_to_the_limit():
    gains = PIGains(kp=0.0, ki=100.0, limit=0.2)
    state = PIState()
    for _ in range(10):
        _, state = pi_step(gains, state, 1.0, 0.01)
    assert state.integral == 0.2


@pytest.mark.parametrize(
    'args, match',
    [
        ((math.nan, 0.01), 'error'),
        ((0.1, 0.0), 'dt'),
        ((0.1, -0.01), 'dt'),
        ((0.1, math.inf), 'dt'),
    ],
)
def test_pi_step_rejects_bad_input(args, match):
    with pytest.raises(ControlError, match=match):
        pi_step(PIGains(1.0, 1.0, 1.0), PIState(), *args)
    with pytest.raises(ControlError, match='achieved'):
        pi_step(PIGains(1.0, 1.0, 1.0), PIState(), 0.1, 0.01, achieved=math.nan)


def test_reset_zero_or_hold():
    gains = PIGains(kp=2.0, ki=1.0, limit=0.5)
    assert pi_reset(gains) == PIState(0.0, 0.0)
    held = pi_reset(gains, output_to_hold=0.3)
    out, _ = pi_step(gains, held, 0.0, 0.01)
    assert out == pytest.approx(0.3)
    assert pi_reset(gains, output_to_hold=2.0).integral == 0.5  # clipped to the limit


@pytest.mark.parametrize(
    'new', [PIGains(3.0, 0.7, 1.0), PIGains(0.5, 0.1, 1.0), PIGains(1.0, 2.0, 1.0)]
)
def test_gain_change_is_bumpless(new):
    old = PIGains(kp=1.0, ki=0.4, limit=1.0)
    state = PIState()
    error = 0.2
    for _ in range(50):
        _, state = pi_step(old, state, error, 0.01)
    expected, _ = pi_step(old, state, error, 0.01)  # what the old loop would do
    carried = pi_retune(old, new, state, error)
    got, _ = pi_step(new, carried, error, 0.01)
    assert got == pytest.approx(expected, abs=1e-12)
    naive, _ = pi_step(new, state, error, 0.01)  # no carry-over: a jump
    if new.kp != old.kp:
        assert abs(naive - expected) == pytest.approx(abs(new.kp - old.kp) * error)
    # The PI wrapper does the same.
    pi, carried2 = PI(old).retune(new, state, error)
    assert pi.gains == new and carried2 == carried


def test_retune_to_ki_zero_drops_the_integral():
    carried = pi_retune(
        PIGains(1.0, 1.0, 1.0), PIGains(1.0, 0.0, 1.0), PIState(integral=0.3, last_output=0.5), 0.2
    )
    assert carried.integral == 0.0


# --------------------------------------------------------------------------------------
# Frames and signs
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    'angle, wrapped',
    [
        (0.5, 0.5),
        (math.pi, math.pi),
        (-math.pi, math.pi),
        (3 * math.pi, math.pi),
        (-3.5, -3.5 + 2 * math.pi),
        (2 * math.pi + 0.1, 0.1),
        (-0.1, -0.1),
    ],
)
def test_wrap_angle(angle, wrapped):
    assert wrap_angle(angle) == pytest.approx(wrapped, abs=1e-12)


@pytest.mark.parametrize(
    'setpoint, pose, expected',
    [
        ((1.0, 0.0, 0.0), (0.0, 0.0, 0.0), (1.0, 0.0, 0.0)),
        ((0.0, 1.0, 0.0), (0.0, 0.0, math.pi / 2), (1.0, 0.0, -math.pi / 2)),  # ahead
        ((1.0, 0.0, 0.0), (0.0, 0.0, math.pi / 2), (0.0, -1.0, -math.pi / 2)),  # to the right
        ((0.0, 0.0, 3.0), (0.0, 0.0, -3.0), (0.0, 0.0, 6.0 - 2 * math.pi)),  # short way
    ],
)
def test_tracking_errors_are_in_the_body_frame(setpoint, pose, expected):
    assert tracking_errors(setpoint, pose) == pytest.approx(expected, abs=1e-12)


@pytest.mark.parametrize(
    'setpoint, pose, sign',
    [
        ((0.1, 0.0, 0.0), (0.0, 0.0, 0.0), (0, +1, 0)),  # target ahead: pitch nose down
        ((0.0, 0.1, 0.0), (0.0, 0.0, 0.0), (-1, 0, 0)),  # target left: negative roll
        ((0.0, 0.0, 0.2), (0.0, 0.0, 0.0), (0, 0, +1)),  # turn left: positive yaw torque
        ((0.0, 0.1, math.pi / 2), (0.0, 0.0, math.pi / 2), (0, +1, 0)),  # yawed: +y is ahead
    ],
)
def test_pose_controller_signs(setpoint, pose, sign):
    ctrl = PoseController(DESIGNED)
    w = ctrl.update(setpoint, pose, 0.01)
    assert w.thrust_n == DESIGNED.base_thrust_n
    for value, s in zip((w.tau_phi_n_m, w.tau_theta_n_m, w.tau_psi_n_m), sign):
        if s == 0:
            assert value == pytest.approx(0.0, abs=1e-12)
        else:
            assert math.copysign(1.0, value) == s and abs(value) > 1e-6


# --------------------------------------------------------------------------------------
# Closed loop on the paper's model
# --------------------------------------------------------------------------------------


def _derivatives(s, wrench, v=VEHICLE):
    _x, _y, psi, vx, vy, r, phi, theta, p, q = s
    thrust, tau_phi, tau_theta, tau_psi = wrench
    d = v.damping_linear
    k = v.water_density_kg_m3 * v.gravity_m_s2 * v.displaced_volume
    # eq. nonlinforce (world frame); D_X = D_Y, so damping in the world frame is exact.
    fx = thrust * (math.sin(phi) * math.sin(psi) + math.cos(phi) * math.cos(psi) * math.sin(theta))
    fy = -thrust * (
        math.cos(psi) * math.sin(phi) - math.cos(phi) * math.sin(psi) * math.sin(theta)
    )
    return (
        vx,
        vy,
        r,
        (fx - d[0] * vx) / v.mass_kg,
        (fy - d[1] * vy) / v.mass_kg,
        (tau_psi - d[5] * r) / v.inertia_zz_kg_m2,
        p,
        q,
        (tau_phi - d[3] * p - k * v.metacentric_height_transverse_m * math.sin(phi))
        / v.inertia_xx_kg_m2,
        (tau_theta - d[4] * q - k * v.metacentric_height_longitudinal_m * math.sin(theta))
        / v.inertia_yy_kg_m2,
    )


def _rk4(s, wrench, h):
    k1 = _derivatives(s, wrench)
    k2 = _derivatives([a + h / 2 * b for a, b in zip(s, k1)], wrench)
    k3 = _derivatives([a + h / 2 * b for a, b in zip(s, k2)], wrench)
    k4 = _derivatives([a + h * b for a, b in zip(s, k3)], wrench)
    return [
        a + h / 6 * (b1 + 2 * b2 + 2 * b3 + b4) for a, b1, b2, b3, b4 in zip(s, k1, k2, k3, k4)
    ]


def _fly(setpoint, start=(0.0, 0.0, 0.0), seconds=60.0, flip_roll=False):
    ctrl = PoseController(DESIGNED)
    s = [start[0], start[1], start[2]] + [0.0] * 7
    dt = 0.01
    max_tilt = 0.0
    for _ in range(int(seconds / dt)):
        w = ctrl.update(setpoint, (s[0], s[1], s[2]), dt)
        if flip_roll:
            w = w._replace(tau_phi_n_m=-w.tau_phi_n_m)
        s = _rk4(s, w, dt)
        max_tilt = max(max_tilt, abs(s[6]), abs(s[7]))
    return s, max_tilt


@pytest.mark.parametrize(
    'setpoint, start',
    [
        ((0.0, 0.1, 0.0), (0.0, 0.0, 0.0)),  # the paper's y step
        ((0.1, 0.0, 0.0), (0.0, 0.0, 0.0)),
        ((0.0, 0.0, 0.1745), (0.0, 0.0, 0.0)),  # one stair of the psi staircase
        ((0.0, 0.1, 1.0), (0.0, 0.0, 1.0)),  # y step while yawed by 1 rad
        ((-0.05, 0.08, -2.5), (0.0, 0.0, 2.9)),  # all three, yaw across +-pi
    ],
)
def test_pose_controller_converges_on_the_paper_model(setpoint, start):
    s, max_tilt = _fly(setpoint, start)
    assert math.hypot(s[0] - setpoint[0], s[1] - setpoint[1]) < 0.003
    assert abs(wrap_angle(s[2] - setpoint[2])) < 0.01
    assert max_tilt < 0.1  # the paper's tuning rule: phi, theta < 0.1 rad for 0.1 m


def test_flipped_roll_sign_diverges():
    # The same loop with the opposite roll torque sign runs away: the test can fail.
    s, _ = _fly((0.0, 0.1, 0.0), seconds=30.0, flip_roll=True)
    assert abs(s[1] - 0.1) > 0.3


# --------------------------------------------------------------------------------------
# PoseController bookkeeping
# --------------------------------------------------------------------------------------


def test_achieved_wrench_freezes_only_the_limited_loop():
    ctrl = PoseController(DESIGNED)
    w = ctrl.update((0.1, 0.1, 0.0), (0.0, 0.0, 0.0), 0.01)
    for _ in range(100):
        # The mixer delivered the pitch torque but no roll torque at all.
        achieved = (w.thrust_n, 0.0, w.tau_theta_n_m, w.tau_psi_n_m)
        before = ctrl.state
        w = ctrl.update((0.1, 0.1, 0.0), (0.0, 0.0, 0.0), 0.01, achieved)
    assert ctrl.state.y.integral == before.y.integral > 0.0
    assert ctrl.state.x.integral > before.x.integral


def test_control_loop_counts_a_lidar_sample_taken_measured_or_not_and_newer_ones_too():
    loop = ControlLoop(DESIGNED)
    assert not loop.pose_taken(0)
    loop.add_pose(40_000_000, 0.0, 0.0, measured=False)
    assert loop.pose_taken(0) and loop.pose_taken(40_000_000)
    assert not loop.pose_taken(40_000_001)
    assert loop.pose_before(50_000_000) is None  # taken, but no position in it


def test_reset_zero_and_hold():
    ctrl = PoseController(DESIGNED)
    for _ in range(200):
        w = ctrl.update((0.1, 0.1, 0.2), (0.0, 0.0, 0.0), 0.01)
    ctrl.reset(hold_output=True)
    held = ctrl.update((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.01)
    assert held == pytest.approx(w)
    ctrl.reset()
    assert ctrl.state == PoseControllerState()
    zero = ctrl.update((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.01)
    assert zero == (DESIGNED.base_thrust_n, 0.0, 0.0, 0.0)


def test_turn_integrals_rotates_the_body_vector_and_clips():
    # Turned +90 deg: odom +x, where body +x pointed, is now body -y.
    x, y = turn_integrals(PIState(0.2, 0.5), PIState(0.0, -0.1), math.pi / 2, 0.3)
    assert (x.integral, y.integral) == pytest.approx((0.0, -0.2), abs=1e-15)
    assert (x.last_output, y.last_output) == (0.5, -0.1)
    # (0.3, 0.3) turned -45 deg has length 0.424 along body x: clipped to the limit.
    x, y = turn_integrals(PIState(0.3), PIState(0.3), -math.pi / 4, 0.3)
    assert (x.integral, y.integral) == pytest.approx((0.0, 0.3), abs=1e-15)
    x, y = turn_integrals(PIState(0.3), PIState(0.3), math.pi / 4, 0.3)
    assert (x.integral, y.integral) == pytest.approx((0.3, 0.0), abs=1e-15)


@pytest.mark.parametrize('frame', ['body', 'odom'])
def test_integral_frame_odom_holds_the_integral_still_across_a_turn(frame):
    ctrl = PoseController(dataclasses.replace(DESIGNED, integral_frame=frame))
    for _ in range(500):  # 5 s of a 0.1 m error ahead at heading 0: the x integral builds
        ctrl.update((0.1, 0.0, 0.0), (0.0, 0.0, 0.0), 0.01)
    built = ctrl.state.x.integral
    assert built == pytest.approx(DESIGNED.ki_x * 0.1 * 5.0, rel=0.02)
    # At +90 deg on the setpoint: no error, only the integrals act.
    w = ctrl.update((0.0, 0.0, math.pi / 2), (0.0, 0.0, math.pi / 2), 0.01)
    if frame == 'body':  # the paper's loops: still a pitch, now pushing toward +y
        assert (w.tau_theta_n_m, w.tau_phi_n_m) == (built, 0.0)
    else:  # a roll that pushes toward odom +x (body -y: -tau_phi < 0), as before the turn
        assert w.tau_theta_n_m == pytest.approx(0.0, abs=1e-15)
        assert w.tau_phi_n_m == pytest.approx(built, rel=1e-12)


def test_integral_frame_odom_without_a_turn_is_the_body_loop_bit_for_bit():
    body = PoseController(DESIGNED)
    odom = PoseController(dataclasses.replace(DESIGNED, integral_frame='odom'))
    for k in range(300):
        pose = (0.01 * math.sin(0.05 * k), 0.02, 0.3)
        assert odom.update((0.1, 0.1, 0.3), pose, 0.01) == body.update((0.1, 0.1, 0.3), pose, 0.01)
    assert odom.state == body.state


def test_with_params_is_bumpless_and_leaves_the_old_controller():
    ctrl = PoseController(DESIGNED)
    for _ in range(100):
        ctrl.update((0.1, 0.1, 0.2), (0.02, 0.01, 0.05), 0.01)
    state = ctrl.state
    faster = ctrl.with_params(
        {'kp_y': 2 * DESIGNED.kp_y, 'ki_x': 3 * DESIGNED.ki_x, 'kp_yaw': 0.5 * DESIGNED.kp_yaw}
    )
    assert ctrl.state == state and ctrl.params == DESIGNED
    expected = PoseController(DESIGNED, state).update((0.1, 0.1, 0.2), (0.02, 0.01, 0.05), 0.01)
    got = faster.update((0.1, 0.1, 0.2), (0.02, 0.01, 0.05), 0.01)
    assert got == pytest.approx(expected, abs=1e-12)
    assert faster.params.kp_y == 2 * DESIGNED.kp_y
    full = ctrl.with_params(dataclasses.replace(DESIGNED, base_thrust_n=2.5))
    assert full.params.base_thrust_n == 2.5


@pytest.mark.parametrize(
    'changes, match',
    [
        ({'kp_y': -1.0}, 'controller.kp_y'),
        ({'kp_z': 1.0}, 'controller.kp_z'),
        ({'torque_limit_yaw_n_m': 0.0}, 'controller.torque_limit_yaw_n_m'),
    ],
)
def test_with_params_validates(changes, match):
    with pytest.raises(ConfigError, match=match):
        PoseController(DESIGNED).with_params(changes)


@pytest.mark.parametrize(
    'setpoint, pose, dt, achieved, match',
    [
        ((0.0, math.nan, 0.0), (0.0, 0.0, 0.0), 0.01, None, 'setpoint.y_m'),
        ((0.0, 0.0, 0.0), (0.0, 0.0, math.inf), 0.01, None, 'pose.psi_rad'),
        ((0.0, 0.0), (0.0, 0.0, 0.0), 0.01, None, 'setpoint'),
        (('0.1', 0.0, 0.0), (0.0, 0.0, 0.0), 0.01, None, 'setpoint.x_m'),
        ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0, None, 'dt'),
        (
            (0.0, 0.0, 0.0),
            (0.0, 0.0, 0.0),
            0.01,
            (2.0, math.nan, 0.0, 0.0),
            'achieved_wrench.tau_phi_n_m',
        ),
        ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.01, (2.0, 0.0), 'achieved_wrench'),
    ],
)
def test_update_rejects_bad_input(setpoint, pose, dt, achieved, match):
    ctrl = PoseController(DESIGNED)
    with pytest.raises(ValueError, match=match):
        ctrl.update(setpoint, pose, dt, achieved)
    assert ctrl.state == PoseControllerState()  # nothing half-applied
