# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The firmware built for the real target: the Teensy 3.6 cross build (``make firmware``).

Runs ``quadfloat_ros/bridge/firmware_build.py`` with Debian's arm-none-eabi toolchain and
the pinned Teensy core (``../shared/vendor/teensy`` beside the repository, or
``$QF_TEENSY_VENDOR``); skips, saying which, where either is missing.  Our own firmware
files are compiled with ``-Wall -Wextra -Werror``.
"""

from __future__ import annotations

import json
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


def test_a_build_is_reused_only_for_the_same_inputs(tmp_path):
    build = fb.CrossBuild(tmp_path / 'a.elf', tmp_path / 'a.hex', 30000, 1600, 4000, 0x1234)
    record = {'inputs': 'abc', 'elf': 'a.elf', 'hex': 'a.hex', 'text': 30000, 'data': 1600,
              'bss': 4000, 'firmware_id': 0x1234}  # fmt: skip
    (tmp_path / fb.BUILD_RECORD).write_text(json.dumps(record))
    assert fb._reuse(tmp_path, 'abc') is None  # no ELF yet
    build.elf.write_bytes(b'elf')
    build.hex.write_bytes(b'hex')
    assert fb._reuse(tmp_path, 'abc') == build
    assert fb._reuse(tmp_path, 'abd') is None
    (tmp_path / fb.BUILD_RECORD).write_text('{"inputs": "abc"')
    assert fb._reuse(tmp_path, 'abc') is None


@pytest.mark.slow
def test_cross_build_produces_an_elf_that_fits_the_teensy_36():
    # Where `make firmware` builds (CI runs it first: then its build is reused).
    out = fb.REPO_DIR / 'build' / 'firmware'
    try:
        build = fb.cross_build(out)
    except fb.CrossBuildUnavailable as exc:
        pytest.skip(f'no cross build here: {exc}')
    assert fb.cross_build(out) == build  # the same inputs: the same build, reused
    assert json.loads((out / fb.BUILD_RECORD).read_text())['firmware_id'] == fb.firmware_id()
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
