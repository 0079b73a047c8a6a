# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The firmware on a modelled board (``firmware/teensy/host/board_model.cpp``), for tests.

:func:`build_board` compiles it with g++ (skipping the test, saying why, without g++)
and returns a runner: a script of stdin lines in, a :class:`Run` out, with every frame
the firmware wrote decoded by the host's own decoder, the ESC changes and the model's
counters.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
import shutil
import subprocess
from typing import Any

import pytest

from quadfloat_ros.bridge import protocol as p

FIRMWARE = Path(__file__).resolve().parent.parent / 'firmware' / 'teensy'
SOURCES = (
    'host/board_model.cpp',
    'core/firmware.cpp',
    'core/sensors.cpp',
    'core/bringup.cpp',
    'core/led.cpp',
    'protocol/protocol.cpp',
)
MS = 1000
S = 1_000_000


@dataclass
class Run:
    """What the firmware sent (decoded), the ESC changes and the model's counters."""

    frames: list[tuple[int, p.Message]] = field(default_factory=list)
    esc: list[tuple[int, tuple[int, int, int, int]]] = field(default_factory=list)
    stats: list[dict[str, int]] = field(default_factory=list)

    @classmethod
    def parse(cls, stdout: str) -> Run:
        run = cls()
        dec = p.FrameDecoder()
        for line in stdout.splitlines():
            if line.startswith('tx '):
                _, t, hex_ = line.split()
                for item in dec.feed(bytes.fromhex(hex_)):
                    assert isinstance(item, p.Frame), item
                    run.frames.append((int(t), item.message))
            elif line.startswith('esc '):
                v = [int(x) for x in line.split()[1:]]
                run.esc.append((v[0], (v[1], v[2], v[3], v[4])))
            elif line.startswith('stats '):
                run.stats.append({k: int(v) for k, v in (t.split('=') for t in line.split()[1:])})
            elif line.startswith('error'):
                raise AssertionError(line)
        return run

    def of(self, cls: type, after_us: float = 0, before_us: float = 2**63) -> list[Any]:
        return [m for t, m in self.frames if isinstance(m, cls) and after_us <= t < before_us]

    def status(self, after_us: float = 0, before_us: float = 2**63) -> list[p.SensorStatus]:
        return self.of(p.SensorStatus, after_us, before_us)

    def last_fault(self, before_us: float = 2**63) -> p.Fault:
        return self.of(p.Fault, 0, before_us)[-1]


def build_board(out_dir: Path) -> Callable[..., Run]:
    """Compile the board model into ``out_dir``; return ``run(script, *options)``."""
    gxx = shutil.which('g++')
    if gxx is None:
        pytest.skip('g++ not found: the firmware cannot be built for the host')
    exe = out_dir / 'board_model'
    subprocess.run(
        [gxx, '-std=c++17', '-O2', '-Wall', '-Wextra', '-Werror',
         '-I', str(FIRMWARE / 'protocol'), '-I', str(FIRMWARE / 'core'),
         *[str(FIRMWARE / s) for s in SOURCES], '-o', str(exe)],
        check=True,
        timeout=180,
    )  # fmt: skip

    def run(script: list[str], *options: str) -> Run:
        out = subprocess.run(
            [str(exe), *options],
            input='\n'.join(script) + '\n',
            text=True,
            capture_output=True,
            check=True,
            timeout=120,
        )
        return Run.parse(out.stdout)

    return run


def rx(message: p.Message, seq: int) -> str:
    """The script line that feeds ``message`` to the firmware as the host would send it."""
    return f'rx {p.encode(message, seq).hex()}'
