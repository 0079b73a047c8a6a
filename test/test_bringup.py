# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Bring-up tools: the props-off motor test and the ESC calibration.

The firmware's guards (``core/bringup.cpp``) on the modelled board: the confirmation
word, disarmed only, the props-off limit and the firmware's own cap, the hard time
limit, the stop on link loss, and arming ending it.  The host side
(``bridge/bringup.py``) refuses a bad request before sending anything, and
``quadfloat teensy motor-test`` / ``esc-calibrate`` run end to end against the
host-built firmware on a pty (the emulator), watching its ESC outputs.
"""

from __future__ import annotations

from pathlib import Path
import shutil
import subprocess
import sys

from boardsim import MS, S, build_board, rx
import pytest

from quadfloat_ros.bridge import protocol as p
from quadfloat_ros.bridge.bringup import BringupError, motor_test_request
from quadfloat_ros.bridge.emulator import Emulator, build_firmware
from quadfloat_ros.params import load_config

QUADFLOAT = Path(sys.executable).with_name('quadfloat')
STOP = (1000, 1000, 1000, 1000)
CURVE = p.ThrustCurve(
    thrust_n=(0.0, 0.08, 0.32, 0.72, 1.28, 2.0, 2.88, 3.92, 5.12, 6.48, 8.0),
    pulse_us=tuple(range(1000, 2001, 100)),
    curve_id=1,
)


@pytest.fixture(scope='module')
def board(tmp_path_factory):
    return build_board(tmp_path_factory.mktemp('board_model'))


def repeat(msg: p.Message, seq0: int, seconds: float, every_ms: int = 100) -> list[str]:
    """The host's repeats of ``msg`` for ``seconds``."""
    out = []
    for k in range(round(seconds * 1000 / every_ms)):
        out += [rx(msg, seq0 + k), f'run {every_ms}']
    return out


def mt(motor=2, pulse=1150, duration_ms=1000, limit_mn=1000, confirm=p.BRINGUP_CONFIRM):
    return p.MotorTest(motor, False, pulse, duration_ms, limit_mn, confirm)


# 3.5 s: the ESCs' start-up after their power came (the firmware's ESC readiness).
BOOT = ['run 3500', rx(p.Hello(), 0), rx(CURVE, 1)]


def test_one_motor_runs_for_its_duration_then_stops(board):
    run = board([*BOOT, *repeat(mt(), 10, 2.0)])
    on = [(t, us) for t, us in run.esc if us != STOP]
    assert on and all(us == (1000, 1150, 1000, 1000) for _, us in on)
    start = on[0][0]
    stop = next(t for t, us in run.esc if t > start and us == STOP)
    assert abs((stop - start) - 1000 * MS) <= 2 * MS  # the duration, though still asked
    # Once: the host's repeats after the end (it had not seen it) start nothing again.
    assert [us for _, us in run.esc][-2:] == [(1000, 1150, 1000, 1000), STOP]
    results = [s.result for s in run.of(p.BringupStatus)]
    assert results[0] == p.BringupResult.RUNNING and results[-1] == p.BringupResult.DONE
    assert any(f.flags & p.FaultFlag.BRINGUP_ACTIVE for f in run.of(p.Fault, start, stop))
    assert not run.last_fault().flags & p.FaultFlag.BRINGUP_ACTIVE


def test_link_loss_stops_the_motor_within_the_keepalive(board):
    run = board([*BOOT, rx(mt(duration_ms=3000), 10), 'run 2000'])
    start = next(t for t, us in run.esc if us != STOP)
    stop = next(t for t, us in run.esc if t > start and us == STOP)
    assert 300 * MS <= stop - start <= 310 * MS
    assert run.of(p.BringupStatus)[-1].result == p.BringupResult.STOPPED_LINK_LOSS


@pytest.mark.parametrize(
    'request_, result',
    [
        (mt(confirm=0), p.BringupResult.REFUSED_CONFIRM),
        (mt(pulse=1400, limit_mn=1000), p.BringupResult.REFUSED_LIMIT),  # 1 N is 1354 us
        (mt(limit_mn=5000), p.BringupResult.REFUSED_LIMIT),  # above the firmware's 4 N
        (mt(duration_ms=6000), p.BringupResult.REFUSED_BAD_REQUEST),
        (mt(pulse=900), p.BringupResult.REFUSED_BAD_REQUEST),
        (p.MotorTest(1, True, 1500, 1000, 1000, p.BRINGUP_CONFIRM), p.BringupResult.REFUSED_LIMIT),
    ],
    ids=['no-confirm', 'over-limit', 'over-cap', 'too-long', 'bad-pulse', 'thrust-over-limit'],
)
def test_unsafe_requests_are_refused_and_nothing_spins(board, request_, result):
    run = board([*BOOT, *repeat(request_, 10, 0.5)])
    assert all(us == STOP for _, us in run.esc)
    assert run.of(p.BringupStatus)[-1].result == result


def test_no_motor_test_while_armed_and_arming_ends_one(board):
    zero = (0.0, 0.0, 0.0, 0.0)
    release, armed = p.MotorCommand(zero, armed=False), p.MotorCommand(zero, armed=True)
    arm = [rx(release, 5), 'run 10', rx(armed, 6), 'run 10']  # the firmware's arming latch
    run = board([*BOOT, *arm, rx(mt(), 7), 'run 10'])
    assert run.of(p.ArmingState)[-1].state == p.ArmState.ARMED
    assert run.of(p.BringupStatus)[-1].result == p.BringupResult.REFUSED_ARMED
    assert all(us == STOP for _, us in run.esc)
    script = [*BOOT, rx(release, 5), 'run 10', rx(mt(), 10), 'run 100', rx(armed, 11), 'run 10']
    run = board(script)
    assert run.of(p.BringupStatus)[-1].result == p.BringupResult.ABORTED
    assert run.esc[-1][1] == STOP


def test_esc_calibration_high_then_low(board):
    """Started with the ESC power off (the battery divider reads 0); the battery is
    connected during the 2000 us stage, as the procedure says."""
    high, low = p.EscCalibration(1, p.BRINGUP_CONFIRM), p.EscCalibration(2, p.BRINGUP_CONFIRM)
    boot = ['battery 0', *BOOT]
    run = board([*boot, *repeat(high, 10, 0.5), 'battery 16', *repeat(high, 15, 0.5)]
                + repeat(low, 30, 4.0))  # fmt: skip
    assert [us for _, us in run.esc][-3:] == [STOP, (2000, 2000, 2000, 2000), STOP]
    modes = [(s.mode, s.result) for s in run.of(p.BringupStatus)]
    assert (p.BringupMode.ESC_HIGH, p.BringupResult.RUNNING) in modes
    assert (p.BringupMode.ESC_LOW, p.BringupResult.RUNNING) in modes
    assert modes[-1] == (p.BringupMode.IDLE, p.BringupResult.DONE)
    # The low stage alone stores nothing: refused. The high stage alone: 20 s at most.
    assert board([*boot, *repeat(low, 10, 0.3)]).of(p.BringupStatus)[-1].result == (
        p.BringupResult.REFUSED_BAD_REQUEST
    )
    long = board([*boot, *repeat(high, 10, 22.0)])
    start = next(t for t, us in long.esc if us != STOP)
    stop = next(t for t, us in long.esc if t > start and us == STOP)
    assert abs((stop - start) - 20 * S) <= 2 * MS
    assert long.of(p.BringupStatus)[-1].result == p.BringupResult.STOPPED_TIME_LIMIT
    assert [us for _, us in long.esc][-2:] == [(2000,) * 4, STOP]  # not started again


@pytest.mark.parametrize(
    'kwargs, words',
    [
        ({'motor': 5, 'pulse_us': 1100}, 'motor 5'),
        ({'motor': 1}, 'either a pulse'),
        ({'motor': 1, 'pulse_us': 1100, 'thrust_n': 0.2}, 'either a pulse'),
        ({'motor': 1, 'pulse_us': 2100}, '1000..2000'),
        ({'motor': 1, 'thrust_n': 1.5}, 'the limit'),
        ({'motor': 1, 'pulse_us': 1100, 'limit_n': 5.0}, 'firmware refuses'),
        ({'motor': 1, 'pulse_us': 1100, 'duration_s': 9.0}, 'duration'),
    ],
)
def test_the_host_refuses_a_bad_request_naming_it(kwargs, words):
    args = {'duration_s': 1.0, 'limit_n': 1.0, **kwargs}
    with pytest.raises(BringupError, match=words):
        motor_test_request(**args)


# --- the CLI against the host-built firmware on a pty ----------------------------------


@pytest.fixture
def emulator(tmp_path_factory):
    if shutil.which('g++') is None:
        pytest.skip('g++ not installed: the C++ firmware cannot be built')
    exe = build_firmware(tmp_path_factory.mktemp('firmware'))
    emu = Emulator(load_config(), [str(exe)]).start()
    try:
        yield emu
    finally:
        emu.stop()


def cli(*args: str, env: dict[str, str]) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [str(QUADFLOAT), 'teensy', *args],
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
    )


def test_motor_test_cli_spins_one_motor_then_stops(emulator, ros_env):
    args = ['motor-test', '--port', emulator.device, '--motor', '2', '--pulse-us', '1150',
            '--duration-s', '0.5', '--limit-n', '1.0']  # fmt: skip
    refused = cli(*args, env=ros_env)
    assert refused.returncode == 2 and 'take every propeller off' in refused.stderr
    assert not [e for e in emulator.esc_events if e[1] != STOP]
    out = cli(*args, '--props-off', env=ros_env)
    assert out.returncode == 0, out.stdout + out.stderr
    assert 'motor_test: motor 2 at 1150 us' in out.stdout
    pulses = [e[1] for e in emulator.esc_events]
    assert (1000, 1150, 1000, 1000) in pulses and pulses[-1] == STOP
    assert {u for e in pulses for i, u in enumerate(e) if i != 1} == {1000}


def test_esc_calibration_cli(emulator, ros_env):
    emulator.set_battery(0.0)  # the procedure starts with the ESC power off
    out = cli('esc-calibrate', '--port', emulator.device, '--props-off', env=ros_env)
    assert out.returncode == 2 and 'FULL throttle' in out.stderr
    out = cli('esc-calibrate', '--port', emulator.device, '--props-off', '--esc-power-off',
              '--auto-s', '0.5', env=ros_env)  # fmt: skip
    assert out.returncode == 0, out.stdout + out.stderr
    pulses = [e[1] for e in emulator.esc_events]
    assert (2000, 2000, 2000, 2000) in pulses and pulses[-1] == STOP


def test_esc_calibration_refused_while_the_escs_have_power(board):
    """A powered, calibrated ESC takes 2000 us as full throttle: the first stage only
    starts with the ESC power off."""
    run = board([*BOOT, *repeat(p.EscCalibration(1, p.BRINGUP_CONFIRM), 10, 0.5)])
    assert all(us == STOP for _, us in run.esc)
    assert run.of(p.BringupStatus)[-1].result == p.BringupResult.REFUSED_BAD_REQUEST


def test_monitor_cli_reports_the_sensors(emulator, ros_env):
    out = cli('monitor', '--port', emulator.device, '--duration-s', '1.5', env=ros_env)
    assert out.returncode == 0, out.stdout + out.stderr
    assert 'link up' in out.stdout
    for name in ('imu: up', 'tof_front: up', 'tof_left: up', 'i2c 400 kHz'):
        assert name in out.stdout, out.stdout
    assert 'calibration sys 3 gyr 3 acc 3 mag 3' in out.stdout  # the emulator's 0xFF
    assert 'last ranges: front ' in out.stdout
