# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""PI design: linear plants, closed-form loop shaping, margins and step metrics.

References: closed forms, MathWorks' published pidtune results, and python-control 0.10.2
(an independent implementation of margins, poles and step_info).
"""

import math

import control as ct
import numpy as np
import pytest

from quadfloat_ros.control import tuning
from quadfloat_ros.params import ControllerParams, VehicleParams, load_config

# A fixed vehicle (the default values of the skeleton) so that these tests do not move
# when the configuration file is recalibrated.
VEHICLE = VehicleParams(
    mass_kg=0.95,
    inertia_xx_kg_m2=0.012,
    inertia_yy_kg_m2=0.013,
    inertia_zz_kg_m2=0.022,
    arm_lx_m=0.16,
    arm_ly_m=0.16,
    yaw_torque_per_thrust_m=0.016,
    motor_thrust_max_n=8.0,
    damping_linear=(1.5, 1.6, 6.0, 0.12, 0.11, 0.012),
    waterplane_area_m2=0.066,
    metacentric_height_transverse_m=0.2,
    metacentric_height_longitudinal_m=0.25,
)
T0 = 2.0
RHO_G_NABLA = 1000.0 * 9.81 * (0.95 / 1000.0)  # = m g (weight/buoyancy balance)


def _tf(plant):
    return ct.tf(list(plant.num), list(plant.den))


def _loop(plant, design):
    return ct.tf([design.kp, design.ki], [1.0, 0.0]) * _tf(plant)


# --------------------------------------------------------------------------------------
# Plants
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    'build, num, den',
    [
        (lambda: tuning.yaw_plant(VEHICLE), [1.0], [0.022, 0.012, 0.0]),
        (lambda: tuning.roll_plant(VEHICLE), [1.0], [0.012, 0.12, RHO_G_NABLA * 0.2]),
        (lambda: tuning.pitch_plant(VEHICLE), [1.0], [0.013, 0.11, RHO_G_NABLA * 0.25]),
        (lambda: tuning.y_from_roll_plant(VEHICLE, T0), [-T0], [0.95, 1.6, 0.0]),
        (lambda: tuning.x_from_pitch_plant(VEHICLE, T0), [T0], [0.95, 1.5, 0.0]),
    ],
)
def test_plant_coefficients_are_the_linearised_model(build, num, den):
    plant = build()
    np.testing.assert_allclose(plant.num, num, rtol=1e-12)
    np.testing.assert_allclose(plant.den, den, rtol=1e-12)


def test_roll_plant_dc_gain_is_the_hydrostatic_stiffness():
    # A steady torque tau heels the hull to phi = tau / (rho g nabla GM_T).
    g0 = tuning.roll_plant(VEHICLE).response(np.array([1e-9]))[0]
    assert g0.real == pytest.approx(1.0 / (1000.0 * 9.81 * 0.00095 * 0.2), rel=1e-6)


@pytest.mark.parametrize(
    'axis, reference',
    [
        ('x', lambda: ct.tf([T0], [0.95, 1.5, 0]) * ct.tf([1], [0.013, 0.11, RHO_G_NABLA * 0.25])),
        ('y', lambda: ct.tf([T0], [0.95, 1.6, 0]) * ct.tf([1], [0.012, 0.12, RHO_G_NABLA * 0.2])),
        ('yaw', lambda: ct.tf([1], [0.022, 0.012, 0])),
    ],
)
def test_loop_plants_match_python_control_series(axis, reference):
    plant = tuning.loop_plant(axis, VEHICLE, T0)
    w = np.logspace(-2, 2, 50)
    ref = reference()(1j * w)
    np.testing.assert_allclose(plant.response(w), ref, rtol=1e-10)


def test_y_plant_has_negative_gain_and_loop_plant_flips_it():
    assert tuning.y_plant(VEHICLE, T0).num[0] < 0.0
    assert tuning.loop_plant('y', VEHICLE, T0).num[0] > 0.0
    with pytest.raises(tuning.DesignError, match='negative gain'):
        tuning.design_pi(tuning.y_plant(VEHICLE, T0), 0.4)


def test_unwrapped_phase_is_continuous_past_minus_180():
    plant = tuning.loop_plant('y', VEHICLE, T0)
    w = np.logspace(-2, 2, 400)
    phases = np.array([plant.phase(x) for x in w])
    np.testing.assert_allclose(phases, np.unwrap(np.angle(plant.response(w))), atol=1e-9)
    assert phases[-1] < -math.pi  # the fourth-order plant lags past -180 deg


@pytest.mark.parametrize('thrust', [0.0, -1.0, math.nan])
def test_zero_thrust_cannot_steer_x_y(thrust):
    with pytest.raises(tuning.DesignError, match='base_thrust_n'):
        tuning.loop_plant('y', VEHICLE, thrust)


def test_unknown_axis_is_named():
    with pytest.raises(tuning.DesignError, match="'z'"):
        tuning.loop_plant('z', VEHICLE, T0)


# --------------------------------------------------------------------------------------
# Closed-form design against published pidtune results
# --------------------------------------------------------------------------------------

MATLAB_PLANT = tuning.LinearPlant('1/(s+1)^3', (1.0,), (1.0, 3.0, 3.0, 1.0))


def test_design_reproduces_pidtune_default_example():
    # MathWorks, "PID Controller Design at the Command Line": pidtune(sys, 'PI') picks
    # wc = 0.5205 rad/s at PM 60 deg and gives Kp = 1.14, Ki = 0.454.
    d = tuning.design_pi(MATLAB_PLANT, 0.5205, 60.0)
    assert d.kp == pytest.approx(1.14, abs=0.005)
    assert d.ki == pytest.approx(0.454, abs=0.0005)
    assert d.phase_margin_deg == pytest.approx(60.0, abs=1e-6)
    assert d.adjustment == 'none'


def test_lower_margin_reproduces_pidtune_fast_example():
    # Same page: pidtune(sys, 'PI', 1.0) gives Kp = 2.83, Ki = 0.0495, PM = 43.9973 deg.
    d = tuning.design_pi(MATLAB_PLANT, 1.0, 60.0, on_infeasible='lower_margin')
    assert d.kp == pytest.approx(2.83, abs=0.005)
    assert d.ki == pytest.approx(0.0495, abs=0.0005)
    assert d.phase_margin_deg == pytest.approx(43.9973, abs=0.05)
    assert d.wc == pytest.approx(1.0, rel=1e-9)
    assert d.adjustment == 'lower_margin'


def test_infeasible_margin_raises_with_the_reachable_crossover():
    with pytest.raises(tuning.DesignError, match=r'out of reach.*below 0\.839'):
        tuning.design_pi(MATLAB_PLANT, 1.0, 60.0)


def test_lower_crossover_keeps_the_margin():
    d = tuning.design_pi(MATLAB_PLANT, 1.0, 60.0, on_infeasible='lower_crossover')
    assert d.phase_margin_deg == pytest.approx(60.0, abs=1e-6)
    # Plant phase -3 atan(w) = -180 + 60 + atan(ratio): w = tan(40 deg - atan(ratio) / 3).
    expected = math.tan(math.radians(40.0) - math.atan(tuning.FALLBACK_INTEGRAL_RATIO) / 3)
    assert d.wc == pytest.approx(expected, rel=1e-6)
    assert d.adjustment == 'lower_crossover'


def test_max_crossover_closed_form():
    # For 1/(s+1)^3 a pure P reaches PM 60 deg up to 3 atan(w) = 120 deg.
    w = tuning.max_crossover_rad_s(MATLAB_PLANT, 60.0)
    assert w == pytest.approx(math.tan(math.radians(40.0)), rel=1e-9)


DESIGN_CASES = [
    ('x', 5.0, 60.0),
    ('y', 5.0, 60.0),
    ('y', 2.5, 45.0),
    ('y', 10.0, 70.0),
    ('yaw', 10.0, 60.0),
    ('yaw', 1.0, 10.0),
    ('yaw', 4.0, 30.0),
]


@pytest.mark.parametrize('axis, response_time_s, pm', DESIGN_CASES)
def test_design_meets_crossover_and_margin_per_python_control(axis, response_time_s, pm):
    plant = tuning.loop_plant(axis, VEHICLE, T0)
    d = tuning.design_pi_for_response_time(plant, response_time_s, pm)
    gm, pm_ref, _, wpc, wgc, _ = ct.stability_margins(_loop(plant, d))
    assert wgc == pytest.approx(2.0 / response_time_s, rel=1e-6)
    assert pm_ref == pytest.approx(pm, abs=1e-4)
    assert d.wc == pytest.approx(wgc, rel=1e-6)
    assert d.phase_margin_deg == pytest.approx(pm_ref, abs=1e-4)
    if math.isinf(d.gain_margin):
        assert not np.isfinite(gm) or gm > 1e6
    else:
        assert d.gain_margin == pytest.approx(gm, rel=1e-4)
        assert d.phase_crossover_rad_s == pytest.approx(wpc, rel=1e-4)


@pytest.mark.parametrize('axis, response_time_s, pm', DESIGN_CASES)
def test_closed_loop_poles_and_step_metrics_per_python_control(axis, response_time_s, pm):
    plant = tuning.loop_plant(axis, VEHICLE, T0)
    d = tuning.design_pi_for_response_time(plant, response_time_s, pm)
    closed = ct.feedback(_loop(plant, d), 1)
    ref_poles = np.sort_complex(ct.poles(closed))
    np.testing.assert_allclose(
        np.sort_complex(np.array(d.closed_loop_poles)), ref_poles, rtol=1e-6, atol=1e-9
    )
    assert d.stable and np.all(ref_poles.real < 0.0)
    t, _ = tuning.closed_loop_step(plant, d.kp, d.ki)
    dt = t[1] - t[0]
    info = ct.step_info(closed, T=t)
    assert d.step.rise_time_s == pytest.approx(info['RiseTime'], abs=2 * dt)
    assert d.step.settling_time_s == pytest.approx(info['SettlingTime'], abs=2 * dt)
    assert d.step.peak == pytest.approx(info['Peak'], rel=1e-4)
    assert d.step.peak_time_s == pytest.approx(info['PeakTime'], abs=2 * dt)
    assert d.step.overshoot_pct == pytest.approx(info['Overshoot'], abs=0.05)
    # Expected order: the 10-90 % rise time is a fraction of the response time 2 / wc.
    assert 0.2 * response_time_s < d.step.rise_time_s < 1.0 * response_time_s


def test_own_step_response_matches_python_control_samples():
    plant = tuning.loop_plant('y', VEHICLE, T0)
    d = tuning.design_pi(plant, 0.4)
    t, y = tuning.closed_loop_step(plant, d.kp, d.ki)
    _, y_ref = ct.step_response(ct.feedback(_loop(plant, d), 1), T=t)
    np.testing.assert_allclose(y, y_ref, atol=1e-9)


@pytest.mark.parametrize('target, definition', [(5.0, '10-90'), (5.38, '0-100'), (8.0, '10-90')])
def test_rise_time_search_hits_target(target, definition):
    plant = tuning.loop_plant('y', VEHICLE, T0)
    d = tuning.design_pi_for_rise_time(plant, target, 60.0, definition=definition)
    t, _y = tuning.closed_loop_step(plant, d.kp, d.ki)
    info = ct.step_info(
        ct.feedback(_loop(plant, d), 1),
        T=t,
        RiseTimeLimits=(0.1, 0.9) if definition == '10-90' else (0.0, 1.0),
    )
    # python-control's 0-100 rise time starts at the first sample >= 0, i.e. t = 0.
    assert info['RiseTime'] == pytest.approx(target, abs=2 * (t[1] - t[0]))


def test_rise_time_out_of_reach_is_reported():
    # PM 60 deg caps the yaw crossover near 0.31 rad/s: a 0.1 s rise is out of reach.
    with pytest.raises(tuning.DesignError, match='rise time of 0.1 s'):
        tuning.design_pi_for_rise_time(tuning.yaw_plant(VEHICLE), 0.1, 60.0)


def test_yaw_one_second_target_needs_lower_margin():
    plant = tuning.yaw_plant(VEHICLE)
    with pytest.raises(tuning.DesignError, match='out of reach'):
        tuning.design_pi_for_response_time(plant, 1.0, 60.0)
    d = tuning.design_pi_for_response_time(plant, 1.0, 60.0, on_infeasible='lower_margin')
    # 180 - 90 - atan(wc I_zz / D_N) - atan(ratio): what is left for the margin.
    expected = (
        90.0
        - math.degrees(math.atan(2.0 * 0.022 / 0.012))
        - math.degrees(math.atan(tuning.FALLBACK_INTEGRAL_RATIO))
    )
    assert d.phase_margin_deg == pytest.approx(expected, abs=1e-6)
    assert d.stable


@pytest.mark.parametrize(
    'kwargs, match',
    [
        ({'wc': 0.0}, 'wc'),
        ({'wc': math.nan}, 'wc'),
        ({'wc': 0.4, 'phase_margin_deg': 0.0}, 'phase_margin_deg'),
        ({'wc': 0.4, 'phase_margin_deg': 180.0}, 'phase_margin_deg'),
        ({'wc': 0.4, 'on_infeasible': 'ignore'}, 'on_infeasible'),
        ({'wc': 0.4, 'fallback_integral_ratio': 0.0}, 'fallback_integral_ratio'),
    ],
)
def test_invalid_design_targets_are_named(kwargs, match):
    with pytest.raises(tuning.DesignError, match=match):
        tuning.design_pi(tuning.loop_plant('x', VEHICLE, T0), **kwargs)


def test_plant_needing_more_lag_than_a_pi_is_refused():
    # 1/(s+1) lags 5.7 deg at 0.1 rad/s: PM 60 there needs a PI lag of 114 deg (> 90).
    with pytest.raises(tuning.DesignError, match='cannot lag the 114.3 deg'):
        tuning.design_pi(tuning.LinearPlant('1/(s+1)', (1.0,), (1.0, 1.0)), 0.1, 60.0)


@pytest.mark.parametrize(
    'num, den, match',
    [
        ((0.0,), (1.0, 1.0), 'zero gain'),
        ((1.0,), (0.0, 1.0), 'leading'),
        ((1.0, 0.0, 0.0), (1.0, 1.0), 'improper'),
        ((math.inf,), (1.0, 1.0), 'finite'),
    ],
)
def test_invalid_plants_are_refused(num, den, match):
    with pytest.raises(tuning.DesignError, match=match):
        tuning.LinearPlant('p', num, den)


# --------------------------------------------------------------------------------------
# Step metrics against closed forms
# --------------------------------------------------------------------------------------


def test_step_metrics_first_order_closed_form():
    tau = 2.0
    t = np.linspace(0.0, 40.0, 400001)
    m = tuning.step_metrics(t, 1.0 - np.exp(-t / tau), final_value=1.0)
    assert m.rise_time_s == pytest.approx(tau * math.log(9.0), abs=1e-4)
    assert m.settling_time_s == pytest.approx(tau * math.log(50.0), abs=1e-4)
    assert m.rise_time_100_s is None
    assert m.overshoot_pct == 0.0


@pytest.mark.parametrize(
    'zeta, wn, gain', [(0.3, 2.0, 1.0), (0.5, 1.0, -0.1), (0.15, 5.0, 0.1745)]
)
def test_step_metrics_second_order_closed_form(zeta, wn, gain):
    t = np.linspace(0.0, 60.0 / (zeta * wn), 200001)
    wd = wn * math.sqrt(1.0 - zeta**2)
    y = gain * (1.0 - np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta * wn / wd * np.sin(wd * t)))
    m = tuning.step_metrics(t, y, final_value=gain)
    dt = t[1] - t[0]
    overshoot = math.exp(-zeta * math.pi / math.sqrt(1.0 - zeta**2))
    assert m.overshoot_pct == pytest.approx(100.0 * overshoot, abs=1e-3)
    assert m.peak == pytest.approx(gain * (1.0 + overshoot), rel=1e-6)
    assert m.peak_time_s == pytest.approx(math.pi / wd, abs=dt)
    # First time at the final value: cos(wd t) + zeta wn / wd sin(wd t) = 0.
    t100 = (math.pi - math.atan2(wd, zeta * wn)) / wd
    assert m.rise_time_100_s == pytest.approx(t100, abs=dt)


def test_step_metrics_rejects_bad_input():
    with pytest.raises(tuning.DesignError, match='final_value'):
        tuning.step_metrics([0.0, 1.0], [0.0, 0.0])
    with pytest.raises(tuning.DesignError, match='equal length'):
        tuning.step_metrics([0.0, 1.0, 2.0], [0.0, 1.0])


# --------------------------------------------------------------------------------------
# The controller section
# --------------------------------------------------------------------------------------


def test_design_controller_fills_the_section():
    controller = ControllerParams(base_thrust_n=T0)
    design = tuning.design_controller(VEHICLE, controller, tuning.DesignTargets())
    p = design.params
    assert (p.kp_x, p.ki_x) == (design.x.kp, design.x.ki)
    assert (p.kp_y, p.ki_y) == (design.y.kp, design.y.ki)
    assert (p.kp_yaw, p.ki_yaw) == (design.yaw.kp, design.yaw.ki)
    assert p.torque_limit_roll_pitch_n_m == controller.torque_limit_roll_pitch_n_m
    assert design.x.wc == pytest.approx(0.4) and design.y.wc == pytest.approx(0.4)
    assert design.x.phase_margin_deg == pytest.approx(60.0, abs=1e-6)
    assert design.yaw.adjustment == 'lower_margin' and design.yaw.wc == pytest.approx(2.0)
    assert all(d.stable for d in (design.x, design.y, design.yaw))


def test_configured_gains_give_stable_loops_on_configured_vehicle():
    config = load_config()
    c = config.controller
    for axis, kp, ki in (
        ('x', c.kp_x, c.ki_x),
        ('y', c.kp_y, c.ki_y),
        ('yaw', c.kp_yaw, c.ki_yaw),
    ):
        plant = tuning.loop_plant(axis, config.vehicle, c.base_thrust_n)
        closed = ct.feedback(ct.tf([kp, ki], [1.0, 0.0]) * _tf(plant), 1)
        assert np.all(ct.poles(closed).real < 0.0), axis
        _, pm, _, _, _ = tuning.loop_margins(plant, kp, ki)
        assert pm > 10.0, axis
