# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Robustness report and robust design (control/robustness.py, ``quadfloat tune``).

References: closed-form margins of textbook loops, and python-control 0.10.2
(``stability_margins``, ``disk_margins``, ``pade``) on the same transfer functions.
"""

import math
import subprocess
import sys

import control as ct
import numpy as np
import pytest

from quadfloat_ros.analysis import paper_sim
from quadfloat_ros.cli.main import main as cli_main
from quadfloat_ros.control import robustness, tuning
from quadfloat_ros.control.robustness import RobustTarget
from quadfloat_ros.control.tuning import ActuatorModel, DesignError
from quadfloat_ros.params import load_config

# The 'configured gains' of these tests are the paper-sim ones (first calibration, no
# motor model); the default file's are the second calibration, designed with the motors.
CFG = paper_sim.paper_sim_config()
VEHICLE_CFG = load_config()
ACTUATORS = robustness.paper_actuators()


def _plant(axis):
    return tuning.loop_plant(axis, CFG.vehicle, CFG.controller.base_thrust_n)


# --------------------------------------------------------------------------------------
# Textbook loops with closed-form margins
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize('k,tau', [(1.0, 0.2), (0.5, 0.5), (2.0, 0.1)])
def test_integrator_with_delay_closed_form(k, tau):
    """L = k exp(-s tau) / s: wc = k, PM = 90 deg - k tau, DM = pi/(2k) - tau,
    phase crossover pi / (2 tau), GM = pi / (2 k tau)."""
    m = robustness.frequency_margins(lambda w: k * np.exp(-1j * w * tau) / (1j * w))
    assert m.gain_crossover_rad_s == pytest.approx(k, rel=1e-9)
    assert m.phase_margin_deg == pytest.approx(90.0 - math.degrees(k * tau), abs=1e-7)
    assert m.delay_margin_s == pytest.approx(math.pi / (2 * k) - tau, rel=1e-8)
    assert m.phase_crossover_rad_s == pytest.approx(math.pi / (2 * tau), rel=1e-9)
    assert m.gain_margin == pytest.approx(math.pi / (2 * k * tau), rel=1e-8)


def test_integrator_with_delay_against_python_control_pade():
    """The same loop with the delay as a 10th-order Pade approximant, in python-control."""
    k, tau = 1.0, 0.2
    num, den = ct.pade(tau, 10)
    loop = ct.tf([k], [1.0, 0.0]) * ct.tf(num, den)
    gm, pm, _, wpc, wgc, _ = ct.stability_margins(loop)
    ours = robustness.frequency_margins(lambda w: k * np.exp(-1j * w * tau) / (1j * w))
    assert ours.phase_margin_deg == pytest.approx(pm, abs=1e-6)
    assert ours.gain_crossover_rad_s == pytest.approx(wgc, rel=1e-6)
    assert ours.gain_margin == pytest.approx(gm, rel=1e-6)
    assert ours.phase_crossover_rad_s == pytest.approx(wpc, rel=1e-6)


@pytest.mark.parametrize('k', [0.5, 1.0, 4.0])
def test_second_order_loop_closed_form(k):
    """L = k / (s (s + 1)): wc^2 = (sqrt(1 + 4 k^2) - 1) / 2, PM = 90 deg - atan(wc),
    no -180 deg crossing (GM inf); Ms and the disk margin from python-control."""
    wc = math.sqrt((math.sqrt(1.0 + 4.0 * k * k) - 1.0) / 2.0)
    m = robustness.frequency_margins(lambda w: k / (1j * w * (1j * w + 1.0)))
    assert m.gain_crossover_rad_s == pytest.approx(wc, rel=1e-9)
    assert m.phase_margin_deg == pytest.approx(90.0 - math.degrees(math.atan(wc)), abs=1e-7)
    assert math.isinf(m.gain_margin)
    assert m.delay_margin_s == pytest.approx(math.radians(m.phase_margin_deg) / wc, rel=1e-9)
    loop = ct.tf([k], [1.0, 1.0, 0.0])
    _, _, sm, _, _, _ = ct.stability_margins(loop)
    assert m.max_sensitivity == pytest.approx(1.0 / sm, rel=1e-6)
    alpha, _, dpm = ct.disk_margins(loop, robustness.FREQUENCY_GRID_RAD_S, skew=0.0)
    assert m.disk_margin == pytest.approx(alpha, rel=1e-4)
    assert m.disk_phase_margin_deg == pytest.approx(dpm, rel=1e-4)


def test_third_order_loop_gain_margin():
    """L = k / (s (s + 1)^2): -180 deg at w = 1 rad/s, where |L| = k / 2: GM = 2 / k."""
    k = 0.5
    m = robustness.frequency_margins(lambda w: k / (1j * w * (1j * w + 1.0) ** 2))
    assert m.phase_crossover_rad_s == pytest.approx(1.0, rel=1e-9)
    assert m.gain_margin == pytest.approx(2.0 / k, rel=1e-9)


def test_balanced_disk_margin_is_two_over_s_minus_t():
    """alpha = 1 / max|S - 1/2| = 2 / max|S - T| (Seiler et al. 2020), and the disk's
    phase margin is 2 atan(alpha / 2)."""
    w = robustness.FREQUENCY_GRID_RAD_S
    resp = robustness.loop_response(_plant('yaw'), CFG.controller.kp_yaw, CFG.controller.ki_yaw)
    s = 1.0 / (1.0 + resp(w))
    m = robustness.frequency_margins(resp)
    assert m.disk_margin == pytest.approx(2.0 / np.max(np.abs(s - (1.0 - s))), rel=1e-4)
    assert m.disk_phase_margin_deg == pytest.approx(
        math.degrees(2.0 * math.atan(m.disk_margin / 2.0))
    )


# --------------------------------------------------------------------------------------
# The actuator model
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize('order', [2, 4, 6, 10])
def test_pade_matches_python_control(order):
    num, den = tuning.pade_coefficients(0.18, order)
    cnum, cden = ct.pade(0.18, order)
    scale = cden[-1]
    np.testing.assert_allclose(num, np.asarray(cnum) / scale, rtol=1e-12)
    np.testing.assert_allclose(den, np.asarray(cden) / scale, rtol=1e-12)


def test_actuator_rejects_bad_values():
    with pytest.raises(DesignError, match='delay_s'):
        ActuatorModel(delay_s=-0.1)
    with pytest.raises(DesignError, match='pade_order'):
        ActuatorModel(delay_s=0.1, pade_order=3)


def test_paper_delays_per_loop():
    assert {a: m.delay_s for a, m in ACTUATORS.items()} == {'x': 0.19, 'y': 0.18, 'yaw': 0.19}
    assert robustness.paper_actuators(delay_s=0.1)['yaw'].delay_s == 0.1


# --------------------------------------------------------------------------------------
# The configured loops, against python-control on the same transfer function
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize('axis', tuning.LOOP_AXES)
@pytest.mark.parametrize('with_actuator', [False, True])
def test_configured_loops_match_python_control(axis, with_actuator):
    """Our margins of the rational loop (Pade delay) equal stability_margins' and
    disk_margins' on the same TransferFunction."""
    plant = _plant(axis)
    kp, ki = robustness.configured_gains(CFG.controller)[axis]
    act = ACTUATORS[axis] if with_actuator else None
    rational = tuning.with_actuator(plant, act)
    ours = robustness.loop_margins(rational, kp, ki)
    loop = ct.tf(
        list(np.polymul([kp, ki], rational.num)), list(np.polymul([1.0, 0.0], rational.den))
    )
    gm, pm, sm, wpc, wgc, _ = ct.stability_margins(loop)
    assert ours.phase_margin_deg == pytest.approx(pm, abs=1e-6)
    assert ours.gain_crossover_rad_s == pytest.approx(wgc, rel=1e-6)
    if math.isinf(gm):
        assert math.isinf(ours.gain_margin)
    else:
        assert ours.gain_margin == pytest.approx(gm, rel=1e-6)
        assert ours.phase_crossover_rad_s == pytest.approx(wpc, rel=1e-6)
    assert ours.max_sensitivity == pytest.approx(1.0 / sm, rel=1e-6)
    # python-control reads the disk margin on the grid it is given: a dense grid around
    # the resonance (ours refines the peak between samples, so it is at most theirs)
    w = np.sort(
        np.concatenate(
            [
                robustness.FREQUENCY_GRID_RAD_S,
                np.linspace(
                    0.8 * ours.max_sensitivity_rad_s, 1.25 * ours.max_sensitivity_rad_s, 40001
                ),
            ]
        )
    )
    alpha, _, _ = ct.disk_margins(loop, w, skew=0.0)
    assert ours.disk_margin == pytest.approx(alpha, rel=1e-6)
    assert ours.disk_margin <= alpha * (1 + 1e-12)
    # the closed-loop verdict is python-control's poles
    assert ours.stable == bool(np.all(ct.poles(ct.feedback(loop, 1)).real < 0.0))
    # the exact delay and its Pade approximant agree near the crossover
    exact = robustness.loop_margins(plant, kp, ki, act)
    assert exact.phase_margin_deg == pytest.approx(ours.phase_margin_deg, abs=0.05)


def test_the_delay_breaks_the_configured_gains():
    """With the paper's delay the y loop keeps ~7 deg and GM ~2.7; yaw is
    unstable."""
    report = {
        r.axis: r for r in robustness.robustness_report(CFG.vehicle, CFG.controller, ACTUATORS)
    }
    y = report['y'].with_actuator
    assert y.stable and 6.5 < y.phase_margin_deg < 7.5 and 2.6 < y.gain_margin < 2.8
    assert report['y'].ideal.phase_margin_deg == pytest.approx(10.57, abs=0.01)
    assert not report['yaw'].with_actuator.stable
    assert report['yaw'].with_actuator.phase_margin_deg < 0.0
    # the ideal yaw loop tolerates 0.115 s of extra delay: less than the paper's motors
    assert report['yaw'].ideal.delay_margin_s == pytest.approx(0.1151, abs=1e-4)


# --------------------------------------------------------------------------------------
# Robust design
# --------------------------------------------------------------------------------------


@pytest.fixture(scope='module')
def robust():
    return robustness.robust_controller(CFG.vehicle, CFG.controller, ACTUATORS)


@pytest.mark.parametrize('axis', tuning.LOOP_AXES)
def test_robust_design_meets_target_with_the_delay(robust, axis):
    params, designs = robust
    d = designs[axis]
    assert (getattr(params, f'kp_{axis}'), getattr(params, f'ki_{axis}')) == (d.kp, d.ki)
    assert d.margins.stable
    assert d.margins.phase_margin_deg >= 45.0
    assert d.margins.max_sensitivity <= 2.0
    # independently: python-control on the Pade loop (within the Pade error)
    theirs = robustness.python_control_margins(_plant(axis), d.kp, d.ki, ACTUATORS[axis])
    assert theirs['phase_margin_deg'] >= 45.0 - 0.05
    assert theirs['max_sensitivity'] <= 2.0 + 1e-3


@pytest.mark.parametrize('axis', tuning.LOOP_AXES)
def test_robust_design_is_the_fastest_on_the_grid(robust, axis):
    d = robust[1][axis]
    feasible = [c for c in d.candidates if d.target.met_by(c.margins) and c.rise_time_s]
    assert feasible
    assert d.step.rise_time_100_s <= min(c.rise_time_s for c in feasible) * (1 + 1e-3)
    # and faster designs on the grid all miss the target
    faster = [
        c
        for c in d.candidates
        if c.rise_time_s and c.rise_time_s < d.step.rise_time_100_s * (1 - 1e-3)
    ]
    assert faster and not any(d.target.met_by(c.margins) for c in faster)


def test_robust_design_is_slower_than_table_1(robust):
    """The price of robustness: the y step and the psi stair are slower than Table 1."""
    designs = robust[1]
    assert designs['y'].step.rise_time_100_s > 5.38
    assert designs['yaw'].step.rise_time_100_s > 0.38


def test_unreachable_target_raises():
    plant = _plant('yaw')
    with pytest.raises(DesignError, match='no PI on the grid'):
        robustness.robust_design(
            'yaw',
            plant,
            ACTUATORS['yaw'],
            RobustTarget(89.0, 1.01),
            crossovers_rad_s=(0.5, 1.0),
            ratios=(0.1,),
        )


@pytest.mark.parametrize('pm,ms', [(0.0, 2.0), (90.0, 2.0), (math.nan, 2.0), (45.0, 1.0)])
def test_bad_target_rejected(pm, ms):
    with pytest.raises(DesignError):
        RobustTarget(pm, ms)


# --------------------------------------------------------------------------------------
# quadfloat tune
# --------------------------------------------------------------------------------------


def test_cli_prints_the_tables_and_writes_the_plots(tmp_path):
    proc = subprocess.run(
        [sys.executable, '-m', 'quadfloat_ros.cli.main', 'tune', '--out', str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout
    assert '| gains | loop | actuator | closed loop | GM | PM deg |' in out
    # the default file: its own motors, and gains designed with them
    assert '| configured | psi | lag 0.05 s + delay 0.135 s | stable |' in out
    assert '| robust | y | lag 0.05 s + delay 0.135 s | stable |' in out
    assert '| signal | metric | paper sim | paper exp |' in out
    assert '| y | rise time 0-100 % | 5.38 s | 5.1313 s |' in out
    assert 'python-control' in out
    for name in ('sensitivity.png', 'tradeoff.png'):
        data = (tmp_path / name).read_bytes()
        assert data[:8] == b'\x89PNG\r\n\x1a\n' and len(data) > 20000
        assert b'<svg' in (tmp_path / name).with_suffix('.svg').read_bytes()[:1000], name


@pytest.mark.parametrize(
    'argv,word',
    [
        (['--pm', '120'], 'phase margin'),
        (['--ms', '0.9'], 'Ms target'),
        (['--delay', '-1'], 'delay_s'),
    ],
)
def test_cli_refuses_a_bad_target(argv, word, capsys, tmp_path):
    assert cli_main(['tune', '--out', str(tmp_path)] + argv) == 2
    err = capsys.readouterr().err
    assert err.startswith('quadfloat tune: error:') and word in err
    assert err.count('\n') == 1
    assert not any(tmp_path.iterdir())


def test_delay_margin_is_the_delay_that_zeroes_the_phase_margin():
    """The ideal yaw loop with its own delay margin added as a delay: PM 0, at the same
    crossover (a delay leaves |L| unchanged)."""
    plant, (kp, ki) = _plant('yaw'), robustness.configured_gains(CFG.controller)['yaw']
    ideal = robustness.loop_margins(plant, kp, ki)
    at_limit = robustness.loop_margins(plant, kp, ki, ActuatorModel(delay_s=ideal.delay_margin_s))
    assert at_limit.phase_margin_deg == pytest.approx(0.0, abs=1e-6)
    assert at_limit.gain_crossover_rad_s == pytest.approx(ideal.gain_crossover_rad_s)


def test_predictions_without_actuator_are_the_design_steps():
    """No motor model: the Table 1 predictions are the configured design's own linear steps
    (0-100 % rise 5 s for y and 0.4 s for psi, docs/control.md), scaled to the step."""
    y = robustness.predict_table1(
        _plant('y'), CFG.controller.kp_y, CFG.controller.ki_y, None, robustness.Y_STEP_M
    )
    psi = robustness.predict_table1(
        _plant('yaw'), CFG.controller.kp_yaw, CFG.controller.ki_yaw, None, robustness.PSI_STAIR_RAD
    )
    assert y.rise_time_0_100_s == pytest.approx(5.0, rel=2e-3)
    assert y.peak == pytest.approx(0.1752, abs=2e-4)
    assert psi.rise_time_0_100_s == pytest.approx(0.4, rel=2e-3)
    unstable = robustness.predict_table1(
        _plant('yaw'), CFG.controller.kp_yaw, CFG.controller.ki_yaw, ACTUATORS['yaw'], 1.0
    )
    assert unstable.peak is None and unstable.rise_time_0_100_s is None


def test_the_default_gains_survive_their_own_motors():
    """The second calibration's gains with the vehicle's motor model (docs/control.md)."""
    acts = robustness.paper_actuators(vehicle=VEHICLE_CFG.vehicle)
    assert {a.describe() for a in acts.values()} == {'lag 0.05 s + delay 0.135 s'}
    report = {
        r.axis: r
        for r in robustness.robustness_report(VEHICLE_CFG.vehicle, VEHICLE_CFG.controller, acts)
    }
    y, psi = report['y'].with_actuator, report['yaw'].with_actuator
    assert y.stable and 17.5 < y.phase_margin_deg < 19.0 and 5.0 < y.gain_margin < 5.5
    assert psi.stable and 36.0 < psi.phase_margin_deg < 37.5 and 1.7 < psi.gain_margin < 2.0
    # without the motors the same gains have more margin in every loop
    for r in report.values():
        assert r.ideal.phase_margin_deg > r.with_actuator.phase_margin_deg
