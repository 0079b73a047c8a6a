# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The status LED's patterns (``firmware/teensy/core/led.cpp``), on the host.

``host/led_pattern.cpp`` prints the LED at every 50 ms of a 2 s period for a firmware
state; the patterns are the firmware README's table.
"""

from __future__ import annotations

from pathlib import Path
import shutil
import subprocess

import pytest

from quadfloat_ros.bridge import protocol as p

FIRMWARE = Path(__file__).resolve().parent.parent / 'firmware' / 'teensy'
F = p.FaultFlag


@pytest.fixture(scope='module')
def led(tmp_path_factory):
    gxx = shutil.which('g++')
    if gxx is None:
        pytest.skip('g++ not found: the LED patterns cannot be built for the host')
    exe = tmp_path_factory.mktemp('led') / 'led_pattern'
    subprocess.run(
        [gxx, '-std=c++17', '-Wall', '-Wextra', '-Werror', '-I', str(FIRMWARE / 'protocol'),
         '-I', str(FIRMWARE / 'core'), str(FIRMWARE / 'host' / 'led_pattern.cpp'),
         str(FIRMWARE / 'core' / 'led.cpp'), '-o', str(exe)],
        check=True,
        timeout=120,
    )  # fmt: skip

    def pattern(flags: int = 0, host: bool = True, armed: bool = False, bringup: bool = False):
        line = f'{int(flags)} {int(host)} {int(armed)} {int(bringup)}\n'
        out = subprocess.run(
            [str(exe)], input=line, text=True, capture_output=True, check=True, timeout=10
        ).stdout.split()
        return out[0], int(out[1])

    return pattern


def blinks(n: int) -> str:
    """``n`` blinks of 150 ms every 300 ms, then dark to the end of the 2 s."""
    return ('###...' * n).ljust(40, '.')


def test_boot_stages(led):
    assert led(host=False)[0] == '#' * 10 + '.' * 10 + '#' * 10 + '.' * 10  # 1 Hz: no host
    assert led(F.SENSOR_RESTARTING, host=False)[0] == '##..' * 10  # 5 Hz: a sensor starting
    assert led()[0] == '##' + '.' * 38  # ready: a blip every 2 s
    assert led(F.NO_THRUST_CURVE | F.NO_CALIBRATION_STORED)[0] == '##' + '.' * 38  # not faults
    assert led(armed=True)[0] == '#' * 40


@pytest.mark.parametrize(
    'flags, code',
    [
        (F.IMU_NOT_RESPONDING | F.TOF_LEFT_FAIL, 1),  # the most urgent shows
        (F.TOF_FRONT_FAIL, 2),
        (F.TOF_LEFT_FAIL, 2),
        (F.I2C_SLOW, 3),
        (F.LOOP_OVERRUN, 3),
        (F.HOST_VERSION_MISMATCH, 4),
        (F.COMMAND_TIMEOUT, 5),
    ],
)
def test_faults_blink_their_code(led, flags, code):
    assert led(flags) == (blinks(code), code)
    assert led(flags, armed=True)[0] == blinks(code)  # armed does not hide a fault


def test_bringup_flickers_over_everything(led):
    assert led(F.IMU_NOT_RESPONDING, bringup=True)[0] == ('####..' * 7)[:40]
