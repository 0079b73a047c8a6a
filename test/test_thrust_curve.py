# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The thrust curve: fitted, configured, sent at the handshake.

Readings -> :func:`fit_thrust_curve` (a monotonic table) -> the configuration
(``teensy.thrust_curve_*``, validated) -> the THRUST_CURVE frame after every host HELLO
(:class:`Link`) -> the firmware, which refuses to arm until it has a valid one and then
maps thrust to pulses with it (run on the modelled board).
"""

from __future__ import annotations

import itertools
from pathlib import Path

from boardsim import MS, build_board, rx
import numpy as np
import pytest

from quadfloat_ros.bridge import protocol as p
from quadfloat_ros.bridge.link import Link, LinkParams
from quadfloat_ros.bridge.thrust_curve import (
    CurveError,
    CurveFit,
    curve_message,
    fit_thrust_curve,
    read_stand_csv,
    sensor_config_message,
    write_curve,
)
from quadfloat_ros.params import TeensyParams, default_config_path, load_config
from quadfloat_ros.params.spec import ConfigError, build_section

ROOT = Path(__file__).resolve().parent.parent


def model_thrust(u):
    """A stand's truth: a dead band to 1080 us, then T = 7.5 N x^2."""
    x = np.clip((np.asarray(u, dtype=float) - 1080.0) / 920.0, 0.0, None)
    return 7.5 * x**2


def test_fit_recovers_a_known_curve_from_noisy_readings():
    rng = np.random.default_rng(18)
    pulses = np.repeat(np.arange(1000, 2001, 25), 3)
    readings = model_thrust(pulses) + rng.normal(0.0, 0.05, pulses.size)
    fit = fit_thrust_curve(pulses, readings)
    assert fit.pulse_us == tuple(range(1000, 2001, 100))
    assert fit.thrust_n[0] == 0.0
    mn = [round(v * 1000) for v in fit.thrust_n]
    assert all(b > a for a, b in itertools.pairwise(mn))
    truth = model_thrust(fit.pulse_us)
    assert np.max(np.abs(np.array(fit.thrust_n) - truth)) < 0.08
    assert 0.03 < fit.rms_n < 0.08  # about the 0.05 N noise
    assert fit.readings == pulses.size


def test_fit_is_monotonic_through_a_dead_band_and_a_dip():
    pulses = [1000, 1100, 1200, 1300, 1400, 1500, 1600, 1700, 1800, 1900, 2000]
    thrusts = [0.0, 0.0, 0.0, 0.5, 0.4, 1.5, 2.2, 3.0, 3.9, 4.8, 6.0]  # a dip at 1400
    fit = fit_thrust_curve(pulses, thrusts)
    assert fit.thrust_n[:3] == (0.0, 0.001, 0.002)  # lifted by the wire's 1 mN
    assert fit.thrust_n[3] == pytest.approx(0.45) and fit.thrust_n[4] == pytest.approx(0.451)


def test_the_table_ends_at_the_highest_pulse_measured():
    pulses = np.arange(1000, 1801, 50)
    fit = fit_thrust_curve(pulses, model_thrust(pulses))
    assert fit.pulse_us[0] == 1000 and fit.pulse_us[-1] == 1800  # no extrapolation


@pytest.mark.parametrize(
    'pulses, thrusts, words',
    [
        ([900, *range(1000, 2001, 100)], [0.0] * 12, '1000..2000'),
        (list(range(1000, 1500, 50)), [0.0] * 10, 'distinct pulses'),
        (list(range(1000, 1400, 25)), list(range(16)), 'up to 1500'),
        (list(range(1000, 2001, 100)), [0.0] * 10 + [float('nan')], 'not finite'),
        ([1000, 1100], [0.0], 'one thrust per pulse'),
    ],
)
def test_unusable_readings_are_refused_with_the_reason(pulses, thrusts, words):
    with pytest.raises(CurveError, match=words):
        fit_thrust_curve(pulses, thrusts)


def test_stand_csv_in_grams_or_newtons(tmp_path):
    grams = tmp_path / 'g.csv'
    grams.write_text('pulse_us,thrust_g,note\n1000,0,idle\n1500,203.94,\n')
    u, t = read_stand_csv(grams)
    assert list(u) == [1000.0, 1500.0] and t[1] == pytest.approx(2.0, abs=1e-4)
    bad = tmp_path / 'bad.csv'
    bad.write_text('pwm,force\n1000,0\n')
    with pytest.raises(CurveError, match='pulse_us column'):
        read_stand_csv(bad)
    worse = tmp_path / 'worse.csv'
    worse.write_text('pulse_us,thrust_n\n1000,zero\n')
    with pytest.raises(CurveError, match=r'worse.csv:2: not a number'):
        read_stand_csv(worse)


def test_write_curve_keeps_comments_and_validates(tmp_path):
    cfg = tmp_path / 'quadfloat.yaml'
    cfg.write_text(default_config_path().read_text())
    pulses = np.arange(1000, 2001, 50)
    fit = fit_thrust_curve(pulses, model_thrust(pulses))
    write_curve(cfg, fit)
    loaded = load_config(cfg).teensy
    assert loaded.thrust_curve_pulse_us == tuple(float(u) for u in fit.pulse_us)
    assert loaded.thrust_curve_thrust_n == fit.thrust_n
    assert '# Sent to the Teensy at each handshake' in cfg.read_text()
    before = cfg.read_text()
    flat = CurveFit(fit.pulse_us, (0.0,) * 11, 0.0, 1)
    with pytest.raises(CurveError, match='thrust_curve_thrust_n'):
        write_curve(cfg, flat)
    assert cfg.read_text() == before  # untouched


@pytest.mark.parametrize(
    'key, value, words',
    [
        ('thrust_curve_thrust_n', [0.0, 1.0, 1.0] + [2.0 + i for i in range(8)], 'strictly'),
        ('thrust_curve_thrust_n', [0.1 * (i + 1) for i in range(11)], 'start at 0 N'),
        ('thrust_curve_pulse_us', [1000.0 + 99.5 * i for i in range(11)], 'whole'),
        ('thrust_curve_pulse_us', [1100.0 + 90 * i for i in range(11)], 'start at 1000'),
        ('thrust_curve_pulse_us', [1000.0 + 100 * i for i in range(10)], '11 elements'),
        ('imu_fusion', 'mag', 'one of ndof, imuplus'),
    ],
)
def test_the_configuration_refuses_a_bad_curve_naming_the_key(key, value, words):
    with pytest.raises(ConfigError, match=f'teensy.{key}.*{words}'):
        build_section(TeensyParams, {key: value}, 'teensy')


def test_every_host_hello_is_followed_by_the_curve_and_the_fusion_mode():
    t = load_config().teensy
    curve = curve_message(t.thrust_curve_pulse_us, t.thrust_curve_thrust_n)
    link = Link(LinkParams(thrust_curve=curve, sensor_config=sensor_config_message('imuplus')))
    dec = p.FrameDecoder()
    sent = [f.message for f in dec.feed(link.open(0)) if isinstance(f, p.Frame)]
    assert [type(m) for m in sent] == [p.Hello, p.ThrustCurve, p.SensorConfig]
    got = sent[1]
    assert isinstance(got, p.ThrustCurve)
    assert got.pulse_us == tuple(range(1000, 2001, 100))
    assert got.thrust_n == t.thrust_curve_thrust_n and got.curve_id == curve.curve_id != 0
    assert sent[2] == p.SensorConfig(p.FusionMode.IMUPLUS)
    # The HELLO repeated while waiting carries them again.
    again = [f.message for f in dec.feed(link.poll(2_000_000_000)) if isinstance(f, p.Frame)]
    assert [type(m) for m in again][:3] == [p.Hello, p.ThrustCurve, p.SensorConfig]


# --- the firmware: no arming without a curve; the curve's pulses once it has one -------


@pytest.fixture(scope='module')
def board(tmp_path_factory):
    return build_board(tmp_path_factory.mktemp('board_model'))


def commands(seq0: int, thrust_n: float, n: int) -> list[str]:
    """The host arming (``armed = 0``, then ``armed = 1`` at zero thrust: the firmware's
    latch) and then ``n`` MOTOR_COMMANDs of ``thrust_n`` on motor_1, 10 ms apart."""
    zero = (0.0, 0.0, 0.0, 0.0)
    out = [rx(p.MotorCommand(zero, armed=False), seq0), 'run 10']
    out += [rx(p.MotorCommand(zero, armed=True), seq0 + 1), 'run 10']
    for k in range(n):
        cmd = p.MotorCommand((thrust_n, 0.0, 0.0, 0.0), armed=True)
        out += [rx(cmd, seq0 + 2 + k), 'run 10']
    return out


CURVE = p.ThrustCurve(
    thrust_n=(0.0, 0.5, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0),
    pulse_us=(1000, 1100, 1150, 1250, 1350, 1450, 1550, 1650, 1750, 1850, 1950),
    curve_id=7,
)


def test_the_firmware_refuses_to_arm_without_a_curve_then_uses_the_hosts(board):
    # 3.5 s: the ESCs' start-up after their power came (the firmware's ESC readiness).
    hello = rx(p.Hello(), 0)
    script = ['run 3500', hello, *commands(1, 2.0, 20), 'stats']
    script += [rx(CURVE, 30), 'run 10', *commands(31, 2.0, 20), 'stats']
    run = board(script)
    no_curve_until = 3500 * MS + 220 * MS
    assert all(us == (1000, 1000, 1000, 1000) for t, us in run.esc if t < no_curve_until)
    arming = run.of(p.ArmingState, 0, no_curve_until)
    assert arming and all(a.state == p.ArmState.DISARMED for a in arming)
    assert run.last_fault(no_curve_until).flags & p.FaultFlag.NO_THRUST_CURVE
    # With the host's curve: armed, and 2.0 N is that curve's 1250 us (the default's 1500).
    assert run.esc[-1][1][0] == 1250
    assert run.of(p.ArmingState)[-1].state == p.ArmState.ARMED
    assert not run.last_fault().flags & p.FaultFlag.NO_THRUST_CURVE


@pytest.mark.parametrize(
    'thrust, pulse',
    [
        ((0.0, 0.5, 0.5, 2, 3, 4, 5, 6, 7, 8, 9), (1000, 1100, 1150, 1250, 1350, 1450, 1550, 1650,
                                                   1750, 1850, 1950)),
        ((0.0, 0.5, 1, 2, 3, 4, 5, 6, 7, 8, 9), (1000, 1100, 1100, 1250, 1350, 1450, 1550, 1650,
                                                 1750, 1850, 1950)),
        ((0.1, 0.5, 1, 2, 3, 4, 5, 6, 7, 8, 9), (1000, 1100, 1150, 1250, 1350, 1450, 1550, 1650,
                                                 1750, 1850, 1950)),
        ((0.0, 0.5, 1, 2, 3, 4, 5, 6, 7, 8, 9), (1000, 1100, 1150, 1250, 1350, 1450, 1550, 1650,
                                                 1750, 1850, 2100)),
    ],
    ids=['flat-thrust', 'flat-pulse', 'no-zero', 'past-2000us'],
)  # fmt: skip
def test_the_firmware_refuses_a_curve_that_is_not_one(board, thrust, pulse):
    bad = p.ThrustCurve(tuple(float(v) for v in thrust), pulse, 1)
    run = board(['run 3500', rx(p.Hello(), 0), rx(bad, 1), *commands(2, 2.0, 20)])
    assert all(us == (1000, 1000, 1000, 1000) for _, us in run.esc)
    assert run.last_fault().flags & p.FaultFlag.NO_THRUST_CURVE


def test_a_curve_is_not_replaced_while_armed(board):
    other = p.ThrustCurve(CURVE.thrust_n, (1000, *(u + 20 for u in CURVE.pulse_us[1:])), 8)
    script = ['run 3500', rx(p.Hello(), 0), rx(CURVE, 1), *commands(2, 2.0, 10)]
    script += [rx(other, 14)]
    for k in range(10):  # still armed: thrust commands only
        script += [rx(p.MotorCommand((2.0, 0.0, 0.0, 0.0), armed=True), 15 + k), 'run 10']
    run = board(script)
    assert run.esc[-1][1][0] == 1250  # still the first curve's pulse for 2.0 N
