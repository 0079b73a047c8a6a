# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The firmware built for the real target: the Teensy 3.6 cross build (``make firmware``).

Runs ``quadfloat_ros/bridge/firmware_build.py`` with Debian's arm-none-eabi toolchain and
the pinned Teensy core (``../shared/vendor/teensy`` beside the repository, or
``$QF_TEENSY_VENDOR``); skips, saying which, where either is missing.  Our own firmware
files are compiled with ``-Wall -Wextra -Werror``.
"""

from __future__ import annotations

from pathlib import Path
import shutil
import subprocess
import sys

import pytest

from quadfloat_ros.bridge import firmware_build as fb


def test_the_build_id_is_a_hash_of_the_firmware_sources(tmp_path):

    copy = tmp_path / 'teensy'
    shutil.copytree(fb.FIRMWARE_DIR, copy)
    first = fb.firmware_id(copy)
    assert first == fb.firmware_id(fb.FIRMWARE_DIR) and first != 0
    sketch = copy / 'quadfloat_teensy' / 'quadfloat_teensy.ino'
    sketch.write_text(sketch.read_text() + '\n// an edit\n')
    assert fb.firmware_id(copy) != first
    names = {f.name for f in fb.firmware_sources(copy)}
    assert {'protocol.cpp', 'firmware.hpp', 'quadfloat_teensy.ino'} <= names


@pytest.mark.slow
def test_cross_build_produces_an_elf_that_fits_the_teensy_36(tmp_path):
    try:
        build = fb.cross_build(tmp_path / 'fw')
    except fb.CrossBuildUnavailable as exc:
        pytest.skip(f'no cross build here: {exc}')
    assert build.elf.is_file() and build.hex.is_file()
    assert 10_000 < build.flash_bytes <= fb.FLASH_BYTES, build.summary()
    assert 0 < build.ram_bytes <= fb.RAM_BYTES, build.summary()
    # The build id the firmware reports is compiled in (kFirmwareId in its HELLO).
    strings = subprocess.run(
        ['arm-none-eabi-objdump', '-d', str(build.elf)], capture_output=True, text=True
    ).stdout
    assert f'{build.firmware_id:08x}' in strings, build.summary()
    # The sketch's fail-safes replace the core's weak defaults: its fault handlers are
    # not the core's fault_isr (which spins with the ESCs still pulsing), the watchdog
    # hook is its own, and the fault mark lives in RAM the startup code does not clear.
    nm = subprocess.run(
        ['arm-none-eabi-nm', str(build.elf)], capture_output=True, text=True
    ).stdout.split('\n')
    addr = {w[2]: w[0] for w in (line.split() for line in nm) if len(w) == 3}
    for isr in ('hard_fault_isr', 'usage_fault_isr', 'bus_fault_isr', 'memmanage_fault_isr'):
        assert addr[isr] != addr['fault_isr'], isr
    assert 'startup_default_early_hook' not in addr or (
        addr['startup_early_hook'] != addr['startup_default_early_hook']
    )
    sections = subprocess.run(
        ['arm-none-eabi-objdump', '-t', str(build.elf)], capture_output=True, text=True
    ).stdout
    assert any('.noinit' in line and 'g_fault_marker' in line for line in sections.split('\n'))


def test_emulate_without_gxx_fails_saying_why(tmp_path):
    """The firmware's rules exist only in C++: without g++ there is no emulated Teensy,
    and ``quadfloat teensy emulate`` says so (exit 2) instead of running something else."""
    quadfloat = Path(sys.executable).with_name('quadfloat')
    env = {'PATH': str(tmp_path / 'empty'), 'HOME': str(tmp_path), 'XDG_CACHE_HOME': str(tmp_path)}
    out = subprocess.run(
        [str(quadfloat), 'teensy', 'emulate', '--duration', '0.1'],
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert out.returncode == 2, out.stdout + out.stderr
    assert 'g++ not found' in out.stderr and 'C++ only' in out.stderr, out.stderr
