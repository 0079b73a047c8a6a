# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Tests of the step-metric library against closed forms, python-control and Table 1."""

import math

import control
import numpy as np
import pytest
from scipy.optimize import brentq

from quadfloat_ros.analysis.metrics import (
    StepMetricsError,
    deviation_pct,
    estimate_noise_std,
    segment_steps,
    smooth_signal,
    staircase_metrics,
    step_metrics,
)

BAND = 0.02
PSI_STAIR_RAD = 0.1745  # eq. psi_step: 0.1745 rad every 5 s
PSI_STAIR_S = 5.0


def second_order(t, zeta: float, wn: float, delay: float = 0.0):
    """Unit step response of wn^2 / (s^2 + 2 zeta wn s + wn^2), zero before ``delay``."""
    tau = np.maximum(np.asarray(t, dtype=float) - delay, 0.0)
    wd = wn * math.sqrt(1.0 - zeta * zeta)
    y = 1.0 - np.exp(-zeta * wn * tau) * (
        np.cos(wd * tau) + zeta / math.sqrt(1.0 - zeta * zeta) * np.sin(wd * tau)
    )
    return np.where(np.asarray(t) >= delay, y, 0.0)


def closed_forms(zeta: float, wn: float):
    """0-100 % rise time, peak time and overshoot (%) of the underdamped second order."""
    wd = wn * math.sqrt(1.0 - zeta * zeta)
    return (
        (math.pi - math.acos(zeta)) / wd,
        math.pi / wd,
        100.0 * math.exp(-zeta * math.pi / math.sqrt(1.0 - zeta * zeta)),
    )


def exact_settling(zeta: float, wn: float, band: float = BAND) -> float:
    """Last exit from |y - 1| <= band: brute force on a fine grid, then root finding."""
    # Beyond the envelope's entry the response cannot leave the band again.
    t_env = -math.log(band * math.sqrt(1.0 - zeta * zeta)) / (zeta * wn)
    t = np.linspace(0.0, t_env + 1.0 / wn, 400_001)
    err = np.abs(second_order(t, zeta, wn) - 1.0) - band
    j = int(np.flatnonzero(err > 0.0)[-1])
    return float(
        brentq(
            lambda x: abs(float(second_order(x, zeta, wn)) - 1.0) - band,
            t[j],
            t[j + 1],
            xtol=1e-12,
        )
    )


def settling_record(zeta: float, wn: float, dt: float):
    """A uniform record long enough for the settling decision (hold 5 % of the window)."""
    t_end = 1.6 * exact_settling(zeta, wn) + 4.0 / wn
    return np.arange(0.0, t_end, dt)


# ------------------------------------------------------------------ analytic references

ZETAS = [0.1, 0.2214, 0.4, 0.6, 0.8]
WNS = [0.5, 2.0, 4.738]


@pytest.mark.parametrize('zeta', ZETAS)
@pytest.mark.parametrize('wn', WNS)
def test_second_order_matches_closed_forms(zeta, wn):
    dt = 0.05 / wn  # coarse: about 125 samples per period
    t = settling_record(zeta, wn, dt)
    y = second_order(t, zeta, wn)
    m = step_metrics(t, y, target=1.0)
    t_rise, t_peak, os_pct = closed_forms(zeta, wn)
    assert m.smoothing_window_s == 0.0  # clean data are used as they are
    assert m.initial_value == 0.0
    assert m.final_value == pytest.approx(1.0, abs=1e-3)
    assert m.rise_start_s == 0.0
    assert m.rise_time_s == pytest.approx(t_rise, abs=dt)
    assert m.peak_time_s == pytest.approx(t_peak, abs=dt)
    assert m.overshoot_pct == pytest.approx(os_pct, rel=1e-3, abs=1e-4)
    assert m.peak == pytest.approx(1.0 + os_pct / 100.0, rel=1e-5)
    assert m.settled
    assert m.settling_time_s == pytest.approx(exact_settling(zeta, wn), abs=dt)


def test_interpolation_beats_the_sample_grid():
    # python-control/python-control#591 on GitHub: results must not snap to samples.
    # Two unrelated grids, one 4x coarser and shifted, give the same metrics to far
    # better than a sample.
    zeta, wn = 0.3, 1.0
    t_fine = np.arange(0.0, 40.0, 0.01)
    t_coarse = np.concatenate(([0.0], np.arange(0.013, 40.0, 0.04)))
    fine = step_metrics(t_fine, second_order(t_fine, zeta, wn), target=1.0)
    coarse = step_metrics(t_coarse, second_order(t_coarse, zeta, wn), target=1.0)
    for name in ('rise_time_s', 'peak_time_s', 'settling_time_s'):
        assert getattr(coarse, name) == pytest.approx(getattr(fine, name), abs=0.004), name
    rise, peak, _ = closed_forms(zeta, wn)
    assert coarse.rise_time_s == pytest.approx(rise, abs=1e-3)
    assert coarse.peak_time_s == pytest.approx(peak, abs=1e-3)
    assert coarse.settling_time_s == pytest.approx(exact_settling(zeta, wn), abs=1e-3)


def test_ten_ninety_rise_of_first_order_is_ln9_tau():
    tau = 2.0
    t = np.arange(0.0, 20.0 * tau, 0.01)
    m = step_metrics(t, 1.0 - np.exp(-t / tau), target=1.0, rise=(0.1, 0.9))
    assert m.rise_start_s == pytest.approx(tau * math.log(1.0 / 0.9), abs=1e-4)
    assert m.rise_time_s == pytest.approx(tau * math.log(9.0), abs=1e-4)
    assert m.settling_time_s == pytest.approx(tau * math.log(1.0 / BAND), abs=1e-4)
    assert m.overshoot_pct == 0.0


# ------------------------------------------------------------------------ python-control

PC_SYSTEMS = {
    'first order': (control.tf([1.0], [1.0, 1.0]), 10.0),
    'first order, gain 2, tau 5 s': (control.tf([2.0], [5.0, 1.0]), 60.0),
    'second order': (control.tf([1.0], [1.0, 0.6, 1.0]), 40.0),
    'third order, oscillatory': (control.tf([1.0], [1.0, 1.4, 1.4, 1.0]), 80.0),
    'third order, real poles': (control.tf([6.0], [1.0, 6.0, 11.0, 6.0]), 15.0),
    'non-minimum phase': (control.tf([-1.0, 1.0], [1.0, 1.0, 1.0]), 40.0),
}


@pytest.mark.parametrize('name', sorted(PC_SYSTEMS))
def test_agrees_with_python_control_step_info(name):
    sys, t_end = PC_SYSTEMS[name]
    dt = 0.01
    t = np.arange(0.0, t_end, dt)
    _, y = control.step_response(sys, T=t)
    ref = control.step_info(y, T=t, SettlingTimeThreshold=BAND, RiseTimeLimits=(0.1, 0.9))
    m = step_metrics(t, y, rise=(0.1, 0.9), settling_band=BAND)
    # python-control snaps to samples; this library interpolates: a couple of samples.
    assert m.rise_time_s == pytest.approx(ref['RiseTime'], abs=2 * dt)
    assert m.settling_time_s == pytest.approx(ref['SettlingTime'], abs=2 * dt)
    assert m.peak_time_s == pytest.approx(ref['PeakTime'], abs=2 * dt)
    assert m.peak == pytest.approx(ref['Peak'], rel=1e-4)
    assert m.overshoot_pct == pytest.approx(ref['Overshoot'], abs=0.02)
    assert m.undershoot_pct == pytest.approx(ref['Undershoot'], abs=0.02)
    assert m.target == pytest.approx(ref['SteadyStateValue'], rel=1e-4)


# ------------------------------------------------ offsets, signs, mid-record, noise, edges


@pytest.mark.parametrize('offset,scale', [(3.0, 0.5), (3.0, -0.5), (-1.0, 2.0), (0.0, -0.1)])
def test_shifted_and_negated_steps_give_the_same_times(offset, scale):
    zeta, wn, dt = 0.3, 1.5, 0.01
    t = np.arange(0.0, 60.0, dt)  # long enough for the default target, the final value
    unit = step_metrics(t, second_order(t, zeta, wn))
    y = offset + scale * second_order(t, zeta, wn)
    m = step_metrics(t, y)
    assert m.initial_value == pytest.approx(offset)
    assert m.target == pytest.approx(offset + scale, abs=1e-6)
    assert m.step_size == pytest.approx(scale, rel=1e-6)
    for name in ('rise_time_s', 'peak_time_s', 'settling_time_s', 'overshoot_pct'):
        assert getattr(m, name) == pytest.approx(getattr(unit, name), rel=1e-9, abs=1e-9), name
    extreme = offset + scale * (1.0 + unit.overshoot_pct / 100.0)
    assert m.peak_value == pytest.approx(extreme, rel=1e-9)
    assert m.peak == pytest.approx(abs(extreme), rel=1e-9)


def test_step_in_the_middle_of_the_record():
    zeta, wn, dt, t_step = 0.4, 2.0, 0.01, 7.3
    t = np.arange(0.0, t_step + 15.0, dt)
    y = 0.25 - 0.1 * second_order(t, zeta, wn, delay=t_step)  # 0.25 before the step
    m = step_metrics(t, y, step_time_s=t_step)
    rise, peak, os_pct = closed_forms(zeta, wn)
    assert m.step_time_s == t_step
    assert m.initial_value == pytest.approx(0.25)
    assert m.target == pytest.approx(0.15, abs=1e-6)
    assert m.rise_time_s == pytest.approx(rise, abs=dt)
    assert m.peak_time_s == pytest.approx(peak, abs=dt)
    assert m.overshoot_pct == pytest.approx(os_pct, rel=1e-3)
    assert m.settling_time_s == pytest.approx(exact_settling(zeta, wn), abs=dt)
    assert m.end_time_s == t[-1]
    assert m.window_s == pytest.approx(t[-1] - t_step)


# Damping ratios whose decaying extrema stay at least 1 % of the step away from the 2 %
# band edge, so the settling time is well posed under noise (a response grazing the band
# edge makes settling jump by half a period under any noise, by definition).
NOISE_CASES = [(0.446, 2.0), (0.639, 0.5), (0.335, 1.0)]


@pytest.mark.parametrize('zeta,wn', NOISE_CASES)
@pytest.mark.parametrize('seed', [0, 1, 2])
def test_noise_of_one_percent_barely_moves_the_metrics(zeta, wn, seed):
    dt = 0.01
    t = np.arange(-2.0 / wn, 12.0 / (zeta * wn), dt)
    clean_y = second_order(t, zeta, wn)
    noisy_y = clean_y + 0.01 * np.random.default_rng(seed).standard_normal(t.size)
    clean = step_metrics(t, clean_y, step_time_s=0.0, target=1.0)
    noisy = step_metrics(t, noisy_y, step_time_s=0.0, target=1.0)
    assert noisy.noise_std == pytest.approx(0.01, rel=0.15)
    assert noisy.smoothing_window_s > 0.0
    assert noisy.initial_value == pytest.approx(0.0, abs=0.005)
    assert noisy.rise_time_s == pytest.approx(clean.rise_time_s, abs=0.05 / wn)
    assert noisy.peak_time_s == pytest.approx(clean.peak_time_s, abs=0.3 / wn)
    assert noisy.overshoot_pct == pytest.approx(clean.overshoot_pct, abs=1.0)
    assert noisy.settled
    assert noisy.settling_time_s == pytest.approx(clean.settling_time_s, abs=0.5 / wn)
    # The same data without smoothing: 1 % noise against a 2 % band never "settles".
    raw = step_metrics(t, noisy_y, step_time_s=0.0, target=1.0, smoothing=None)
    assert not raw.settled


def test_noise_on_a_jittered_time_grid():
    # Bag time stamps are not uniform: the filter resamples, the results stay put.
    zeta, wn, dt = 0.446, 2.0, 0.01
    rng = np.random.default_rng(7)
    t = np.arange(-1.0, 12.0, dt) + rng.uniform(-0.3 * dt, 0.3 * dt, 1300)
    y = second_order(t, zeta, wn) + 0.01 * rng.standard_normal(t.size)
    y_before = y.copy()
    m = step_metrics(t, y, step_time_s=0.0, target=1.0)
    rise, peak, os_pct = closed_forms(zeta, wn)
    assert np.array_equal(y, y_before)  # inputs are not mutated
    assert m.smoothing_window_s > 0.0
    assert m.rise_time_s == pytest.approx(rise, abs=0.03)
    assert m.peak_time_s == pytest.approx(peak, abs=0.15)
    assert m.overshoot_pct == pytest.approx(os_pct, abs=1.0)
    assert m.settling_time_s == pytest.approx(exact_settling(zeta, wn), abs=0.25)


def test_noise_estimate_ignores_a_smooth_signal():
    t = np.arange(0.0, 10.0, 0.01)
    y = np.sin(t) + 0.003 * np.random.default_rng(3).standard_normal(t.size)
    assert estimate_noise_std(t, np.sin(t)) < 1e-6
    assert estimate_noise_std(t, y) == pytest.approx(0.003, rel=0.1)
    smoothed = smooth_signal(t, y, 0.3)  # 31 samples: noise gain sqrt(9 / 124) = 0.27
    assert np.std((smoothed - np.sin(t))[50:-50]) < 0.35 * 0.003
    assert np.std(smoothed - np.sin(t)) < 0.5 * 0.003
    assert np.array_equal(smooth_signal(t, y, 0.0), y)


def test_sustained_oscillation_never_settles():
    # zeta = 0: y = 1 - cos(wn t) crosses 1 at a quarter period and peaks at 2.
    wn = 1.3
    t = np.arange(0.0, 60.0, 0.01)
    m = step_metrics(t, 1.0 - np.cos(wn * t), target=1.0)
    assert m.rise_time_s == pytest.approx(0.5 * math.pi / wn, abs=1e-4)
    assert m.peak == pytest.approx(2.0, abs=1e-6)
    assert m.peak_time_s == pytest.approx(math.pi / wn, abs=1e-4)
    assert not m.settled
    assert m.settling_time_s is None
    assert m.settling_report_s == pytest.approx(t[-1])
    assert m.format_settling() == f'({t[-1]:.2f})'


def test_passing_through_the_band_at_the_end_is_not_settled():
    # The record ends while an undamped oscillation of 10 % crosses the target.
    t = np.arange(0.0, 30.0, 0.01)
    y = 1.0 - np.exp(-t) + 0.1 * np.sin(2.0 * np.pi * (t - t[-1]) / 4.0)
    assert abs(y[-1] - 1.0) < BAND
    m = step_metrics(t, y, target=1.0)
    assert not m.settled and m.settling_time_s is None


@pytest.mark.parametrize('rise', [(0.0, 1.0), (0.1, 0.9)])
def test_never_reaching_the_target(rise):
    t = np.arange(0.0, 20.0, 0.01)
    m = step_metrics(t, 0.8 * (1.0 - np.exp(-t)), target=1.0, rise=rise)
    assert m.rise_time_s is None and m.rise_end_s is None
    assert not m.settled
    assert m.overshoot_pct == 0.0
    assert m.final_value == pytest.approx(0.8, abs=1e-6)
    partial = step_metrics(t, 0.8 * (1.0 - np.exp(-t)), target=1.0, rise=(0.1, 0.5))
    assert partial.rise_end_s == pytest.approx(-math.log(1.0 - 0.5 / 0.8), abs=1e-4)


# ------------------------------------------------------------------- the psi staircase


def psi_record(dt: float = 0.01, n_stairs: int = 4, zeta: float = 0.2214, wn: float = 4.738):
    n = int(round((n_stairs + 1) * PSI_STAIR_S / dt))
    t = dt * np.arange(n)
    stair = np.arange(n) // int(round(PSI_STAIR_S / dt))  # integer maths: exact stairs
    reference = PSI_STAIR_RAD * stair
    y = sum(
        PSI_STAIR_RAD * second_order(t, zeta, wn, delay=k * PSI_STAIR_S)
        for k in range(1, n_stairs + 1)
    )
    return t, reference, y


def test_segment_psi_staircase():
    t, reference, _ = psi_record()
    segments = segment_steps(t, reference)
    assert len(segments) == 4
    for k, seg in enumerate(segments, start=1):
        assert seg.start_time == pytest.approx(k * PSI_STAIR_S, abs=1e-9)
        assert seg.initial_ref == pytest.approx((k - 1) * PSI_STAIR_RAD)
        assert seg.target_ref == pytest.approx(k * PSI_STAIR_RAD)
        expected_end = (k + 1) * PSI_STAIR_S if k < 4 else t[-1]
        assert seg.end_time == pytest.approx(expected_end, abs=1e-9)
    start, end, initial, target = segments[0]  # unpacks as a plain 4-tuple
    assert (start, end, initial, target) == (5.0, 10.0, 0.0, PSI_STAIR_RAD)


def test_segment_merges_a_resampled_transition_and_ignores_a_constant():
    t = np.arange(0.0, 10.0, 0.1)
    ref = np.where(t < 4.95, 0.0, 1.0)
    ref[50] = 0.5  # the step spread over two samples by resampling
    (seg,) = segment_steps(t, ref)
    assert seg.start_time == pytest.approx(t[50]) and seg.initial_ref == 0.0
    assert seg.target_ref == 1.0
    assert segment_steps(t, np.full(t.size, 0.3)) == []
    wobble = 1e-9 * np.random.default_rng(0).standard_normal(t.size)
    assert len(segment_steps(t, ref + wobble, atol=1e-6)) == 1


def test_psi_staircase_metrics_reproduce_the_simulated_psi_row():
    # Table 1, psi_sim: peak 0.26 rad at 0.68 s for a 0.1745 rad stair fixes a second
    # order with zeta = 0.2214, wn = 4.738 rad/s; its rise time is then 0.388 s (the
    # paper prints 0.38 s) and its 2 % settling time 3.58 s (the paper: 3.75 s, from a
    # higher-order simulation).
    dt = 0.01
    zeta, wn = 0.2214, 4.738
    t, reference, y = psi_record(dt=dt, zeta=zeta, wn=wn)
    rise, peak, os_pct = closed_forms(zeta, wn)
    stairs = staircase_metrics(t, y, reference)
    assert len(stairs) == 4
    for k, m in enumerate(stairs, start=1):
        assert m.step_time_s == pytest.approx(k * PSI_STAIR_S, abs=1e-9)
        assert m.target == pytest.approx(k * PSI_STAIR_RAD)
        # The previous stair's residual oscillation (0.5 % of a stair) is all that differs.
        assert m.rise_time_s == pytest.approx(rise, abs=dt)
        assert m.peak_time_s == pytest.approx(peak, abs=dt)
        assert m.overshoot_pct == pytest.approx(os_pct, abs=1.0)
        assert m.settled
        assert m.settling_time_s == pytest.approx(exact_settling(zeta, wn), abs=dt)
        assert m.end_time_s == pytest.approx((k + 1) * PSI_STAIR_S if k < 4 else t[-1])
    first = stairs[0]
    assert first.peak == pytest.approx(0.26, abs=0.001)
    assert first.peak_time_s == pytest.approx(0.68, abs=0.005)
    assert first.rise_time_s == pytest.approx(0.38, abs=0.01)
    assert stairs[1].peak == pytest.approx(
        PSI_STAIR_RAD * (1.0 + os_pct / 100.0) + PSI_STAIR_RAD, abs=0.002
    )
    from_ref = staircase_metrics(t, y, reference, initial_from_reference=True)
    assert [m.initial_value for m in from_ref] == pytest.approx(
        [k * PSI_STAIR_RAD for k in range(4)]
    )


def test_oscillating_stair_prints_the_stair_length_in_parentheses():
    # Table 1, psi_exp: the experiment oscillates and never settles within its 5 s stair.
    t, reference, y = psi_record(n_stairs=2)
    waves = 0.01 * np.sin(2.0 * np.pi * 1.3 * t) * (t > 5.0)  # 6 % of a stair
    stairs = staircase_metrics(t, y + waves, reference)
    assert not stairs[0].settled
    assert stairs[0].format_settling() == '(5.00)'
    assert stairs[0].rise_time_s == pytest.approx(0.39, abs=0.03)


# ------------------------------------------------------------------------- Table 1, y


def delayed_second_order_for(rise_s: float, peak_time_s: float, overshoot: float):
    """zeta, wd and dead time of the delayed second order with these three figures."""
    zeta = -math.log(overshoot) / math.sqrt(math.pi**2 + math.log(overshoot) ** 2)
    wd = math.acos(zeta) / (peak_time_s - rise_s)  # peak - rise = arccos(zeta) / wd
    delay = peak_time_s - math.pi / wd
    return zeta, wd / math.sqrt(1.0 - zeta * zeta), delay


def test_table1_y_rows_read_back():
    step_m, dt = 0.1, 0.01
    # y_sim: rise 5.38 s, peak 0.16 m at 8.9 s for the 0.1 m step of eq. y_step.
    zeta, wn, delay = delayed_second_order_for(5.38, 8.9, 0.6)
    t = np.arange(-10.0, 150.0, dt)
    sim = step_metrics(
        t, step_m * second_order(t, zeta, wn, delay), step_time_s=0.0, target=step_m
    )
    assert sim.rise_time_s == pytest.approx(5.38, abs=dt)
    assert sim.peak_time_s == pytest.approx(8.9, abs=dt)
    assert sim.peak == pytest.approx(0.16, abs=1e-4)
    assert sim.settling_time_s == pytest.approx(delay + exact_settling(zeta, wn), abs=dt)
    # y_exp: rise 5.1313 s, peak 0.15 m at 10.1373 s, then body-induced waves of 4 mm
    # (twice the 2 mm band) from 20 s on; the run ends 71.35 s after the step.
    zeta, wn, delay = delayed_second_order_for(5.1313, 10.1373, 0.5)
    t = np.arange(-10.0, 71.35 + dt / 2, dt)
    waves = 0.004 * np.sin(2.0 * np.pi * (t - 20.0) / 3.0) * (t > 20.0)
    exp = step_metrics(
        t, step_m * second_order(t, zeta, wn, delay) + waves, step_time_s=0.0, target=step_m
    )
    assert exp.rise_time_s == pytest.approx(5.1313, abs=dt)
    assert exp.peak_time_s == pytest.approx(10.1373, abs=dt)
    assert exp.peak == pytest.approx(0.15, abs=1e-4)
    assert not exp.settled
    assert exp.format_settling() == '(71.35)'
    # The table's % deviation column, the unsettled row computed from its parenthesis.
    assert deviation_pct(5.38, exp.rise_time_s) == pytest.approx(4.62, abs=0.02)
    assert deviation_pct(8.9, exp.peak_time_s) == pytest.approx(13.9, abs=0.02)
    assert deviation_pct(0.16, exp.peak) == pytest.approx(6.25, abs=0.1)
    assert deviation_pct(148.0, exp.settling_report_s) == pytest.approx(51.79, abs=0.01)
    assert deviation_pct(3.75, 5.06) == pytest.approx(34.93, abs=0.01)


def test_reference_array_sets_step_time_and_target():
    dt = 0.01
    t = np.arange(0.0, 30.0, dt)
    reference = np.where(t >= 4.0, 0.1, 0.0)
    y = 0.1 * second_order(t, 0.4, 1.0, delay=4.0)
    m = step_metrics(t, y, reference=reference)
    assert m.step_time_s == pytest.approx(4.0, abs=dt)
    assert m.target == 0.1
    assert m.rise_time_s == pytest.approx(closed_forms(0.4, 1.0)[0], abs=dt)
    d = m.as_dict()
    assert d['target'] == 0.1 and d['settled'] is m.settled


# ----------------------------------------------------------------------- invalid inputs

T_OK = np.arange(0.0, 1.0, 0.1)
Y_OK = 1.0 - np.exp(-T_OK)


def _with(arr, index, value):
    out = np.array(arr, dtype=float)
    out[index] = value
    return out


INVALID = [
    ('t', dict(t=_with(T_OK, 3, T_OK[2]))),
    ('t', dict(t=T_OK[::-1].copy())),
    ('t', dict(t=_with(T_OK, 4, np.inf))),
    ('t', dict(t=T_OK[:3], y=Y_OK[:3])),
    ('t', dict(t=np.ones((2, 5)), y=np.ones((2, 5)))),
    ('y', dict(y=Y_OK[:-1])),
    ('y', dict(y=_with(Y_OK, 2, np.nan))),
    ('step_time_s', dict(step_time_s=-0.5)),
    ('step_time_s', dict(step_time_s=0.9)),
    ('step_time_s', dict(step_time_s=0.8)),  # leaves too few samples after the step
    ('end_time_s', dict(end_time_s=2.0)),
    ('target', dict(y=np.full(10, 0.4))),
    ('target', dict(target=0.0)),
    ('target', dict(target=math.nan)),
    ('initial', dict(initial='zero')),
    ('rise', dict(rise=(0.9, 0.1))),
    ('rise', dict(rise=(0.0, 1.2))),
    ('rise', dict(rise=0.5)),
    ('settling_band', dict(settling_band=0.0)),
    ('settling_band', dict(settling_band=1.5)),
    ('smoothing', dict(smoothing='heavy')),
    ('smoothing', dict(smoothing=-1.0)),
    ('smoothing', dict(smoothing=True)),
    ('initial_window_s', dict(initial_window_s=0.0)),
    ('final_window_s', dict(final_window_s=-1.0)),
    ('min_hold_s', dict(min_hold_s=-1.0)),
    ('reference', dict(reference=np.zeros(4))),
    ('reference', dict(reference=np.zeros(10))),
]


@pytest.mark.parametrize(
    'name,kwargs', INVALID, ids=[f'{n}-{i}' for i, (n, _) in enumerate(INVALID)]
)
def test_invalid_input_names_the_argument(name, kwargs):
    args = dict(t=T_OK, y=Y_OK)
    args.update(kwargs)
    t, y = args.pop('t'), args.pop('y')
    with pytest.raises(ValueError, match=rf'^{name}\b') as info:
        step_metrics(t, y, **args)
    assert isinstance(info.value, StepMetricsError)


@pytest.mark.parametrize(
    'name,call',
    [
        ('reference', lambda: segment_steps(T_OK, Y_OK[:5])),
        ('atol', lambda: segment_steps(T_OK, Y_OK, atol=-1.0)),
        ('target', lambda: staircase_metrics(T_OK, Y_OK, Y_OK, target=1.0)),
        ('window_s', lambda: smooth_signal(T_OK, Y_OK, -0.1)),
        ('reference', lambda: deviation_pct(0.0, 1.0)),
    ],
)
def test_invalid_input_of_the_helpers(name, call):
    with pytest.raises(StepMetricsError, match=rf'^{name}\b'):
        call()
