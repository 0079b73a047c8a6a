# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The firmware's build id, and its cross build for the Teensy 3.6 (``make firmware``).

:func:`firmware_id` hashes the firmware's sources (the id its HELLO reports);
:func:`cross_build` runs the vendored ``cross-build.sh`` with Debian's
``gcc-arm-none-eabi`` and the pinned core (ours: the id, the warning policy, the size
report, the reuse of a build whose inputs are unchanged; firmware/teensy/README.md).
Standard library only.
"""

from __future__ import annotations

import argparse
from dataclasses import asdict, dataclass
import hashlib
import json
import os
from pathlib import Path
import re
import shutil
import subprocess
import sys

from quadfloat_ros.bridge.errors import CrossBuildError, CrossBuildUnavailable

__all__ = [
    'FIRMWARE_DIR',
    'FLASH_BYTES',
    'RAM_BYTES',
    'CrossBuildUnavailable',
    'CrossBuildError',
    'CrossBuild',
    'firmware_sources',
    'firmware_id',
    'vendor_dir',
    'toolchain_missing',
    'cross_build',
]

REPO_DIR = Path(__file__).resolve().parent.parent.parent
FIRMWARE_DIR = REPO_DIR / 'firmware' / 'teensy'
# MK66FX1M0 (Teensy 3.6): 1 MiB flash, 256 KiB RAM.
FLASH_BYTES = 1024 * 1024
RAM_BYTES = 256 * 1024
WARNING_FLAGS = '-Wextra -Werror'  # cross-build.sh adds -Wall to every file
#: Beside the ELF: the inputs' hash and the sizes of the build that made it.
BUILD_RECORD = 'build.json'


@dataclass(frozen=True)
class CrossBuild:
    """What the cross build produced: the ELF, its sections and the build id."""

    elf: Path
    hex: Path
    text: int
    data: int
    bss: int
    firmware_id: int

    @property
    def flash_bytes(self) -> int:
        """Flash used: code and constants, plus the initial values of data."""
        return self.text + self.data

    @property
    def ram_bytes(self) -> int:
        """Static RAM used (data and bss; the stack and heap come on top)."""
        return self.data + self.bss

    def summary(self) -> str:
        return (
            f'firmware id {self.firmware_id:08x}: flash {self.flash_bytes} B of {FLASH_BYTES} '
            f'({100.0 * self.flash_bytes / FLASH_BYTES:.1f} %), RAM {self.ram_bytes} B of '
            f'{RAM_BYTES} ({100.0 * self.ram_bytes / RAM_BYTES:.1f} %) '
            f'[text {self.text}, data {self.data}, bss {self.bss}]'
        )


def firmware_sources(firmware_dir: Path = FIRMWARE_DIR) -> list[Path]:
    """The files the build id covers: ``protocol/``, ``core/`` and the sketch, sorted."""
    files = [
        f
        for sub in ('protocol', 'core', 'quadfloat_teensy')
        for f in sorted((firmware_dir / sub).glob('*'))
        if f.is_file() and f.suffix in ('.hpp', '.cpp', '.h', '.ino')
    ]
    if not files:
        raise FileNotFoundError(f'no firmware sources under {firmware_dir}')
    return files


def firmware_id(firmware_dir: Path = FIRMWARE_DIR) -> int:
    """The build id: SHA-256 over each source's relative path and bytes, first 32 bits.

    Never 0 (0 means "unknown" in HELLO).
    """
    h = hashlib.sha256()
    for f in firmware_sources(firmware_dir):
        h.update(f.relative_to(firmware_dir).as_posix().encode() + b'\0')
        h.update(f.read_bytes() + b'\0')
    return int.from_bytes(h.digest()[:4], 'big') or 1


def vendor_dir() -> Path:
    """Where the pinned Teensy core is looked for (it may not exist)."""
    env = os.environ.get('QF_TEENSY_VENDOR')
    return Path(env) if env else REPO_DIR.parent / 'shared' / 'vendor' / 'teensy'


def toolchain_missing() -> str | None:
    """Why the Debian arm-none-eabi toolchain cannot build the sketch, or None."""
    for tool in ('arm-none-eabi-gcc', 'arm-none-eabi-g++', 'arm-none-eabi-size'):
        if shutil.which(tool) is None:
            return f'{tool} not found (apt-get install gcc-arm-none-eabi)'
    for lib, package in (
        ('nano.specs', 'libnewlib-arm-none-eabi'),
        ('libstdc++.a', 'libstdc++-arm-none-eabi-newlib'),
    ):
        found = subprocess.run(
            ['arm-none-eabi-g++', '-mcpu=cortex-m4', '-mthumb', '-mfloat-abi=hard',
             '-mfpu=fpv4-sp-d16', f'-print-file-name={lib}'],
            capture_output=True,
            text=True,
        ).stdout.strip()  # fmt: skip
        if not os.path.isabs(found):
            return f'{lib} of the arm-none-eabi toolchain not found (apt-get install {package})'
    return None


def cross_build(out_dir: Path, vendor: Path | None = None) -> CrossBuild:
    """Cross-compile the sketch into ``out_dir``; return the ELF and its sizes.

    :raises CrossBuildUnavailable: no toolchain, or no vendored core (the reason says).
    :raises CrossBuildError: the build failed (its compiler output in the message).
    """
    vendor = vendor or vendor_dir()
    script = vendor / 'cross-build.sh'
    if not (script.is_file() and (vendor / 'teensy-sdk.tar.gz').is_file()):
        raise CrossBuildUnavailable(
            f'the pinned Teensy core is not at {vendor} (cross-build.sh, teensy-sdk.tar.gz; '
            'set QF_TEENSY_VENDOR or put shared/vendor/teensy beside the repository)'
        )
    why = toolchain_missing()
    if why is not None:
        raise CrossBuildUnavailable(why)
    fw_id = firmware_id()
    flags = f'{WARNING_FLAGS} -DQF_FIRMWARE_ID=0x{fw_id:08x}u'
    inputs = _inputs_hash(vendor, flags)
    reused = _reuse(out_dir, inputs)
    if reused is not None:
        return reused
    env = dict(os.environ, EXTRA_CXXFLAGS=flags)
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / BUILD_RECORD).unlink(missing_ok=True)
    result = subprocess.run(
        ['bash', str(script), str(FIRMWARE_DIR), str(out_dir)],
        capture_output=True,
        text=True,
        env=env,
    )
    if result.returncode != 0:
        raise CrossBuildError(
            f'cross build failed (exit {result.returncode}):\n'
            + (result.stderr.strip() or result.stdout.strip())[-4000:]
        )
    elf = out_dir / 'quadfloat_teensy.elf'
    # arm-none-eabi-size (Berkeley format): "text data bss dec hex filename".
    m = re.search(
        r'^\s*(\d+)\s+(\d+)\s+(\d+)\s+\d+\s+[0-9a-f]+\s+\S*\.elf\s*$', result.stdout, re.M
    )
    if m is None or not elf.is_file():
        raise CrossBuildError(f'no ELF or no size report from the cross build:\n{result.stdout}')
    build = CrossBuild(
        elf, out_dir / 'quadfloat_teensy.hex', int(m[1]), int(m[2]), int(m[3]), fw_id
    )
    record = {'inputs': inputs, **asdict(build), 'elf': elf.name, 'hex': build.hex.name}
    (out_dir / BUILD_RECORD).write_text(json.dumps(record, indent=1) + '\n')
    return build


def _inputs_hash(vendor: Path, flags: str) -> str:
    """SHA-256 of what the build depends on: the vendored script and core, our sources
    (through their id), the flags and the compiler's version."""
    h = hashlib.sha256()
    for f in (vendor / 'cross-build.sh', vendor / 'teensy-sdk.tar.gz'):
        h.update(f.read_bytes())
    version = subprocess.run(
        ['arm-none-eabi-g++', '--version'], capture_output=True, text=True
    ).stdout
    h.update(f'{flags}\0{version}'.encode())
    return h.hexdigest()


def _reuse(out_dir: Path, inputs: str) -> CrossBuild | None:
    """The build already in ``out_dir`` if it was made from ``inputs``, else None."""
    try:
        record = json.loads((out_dir / BUILD_RECORD).read_text())
        if record['inputs'] != inputs:
            return None
        build = CrossBuild(
            out_dir / record['elf'], out_dir / record['hex'],
            int(record['text']), int(record['data']), int(record['bss']),
            int(record['firmware_id']),
        )  # fmt: skip
    except (OSError, ValueError, KeyError, TypeError):
        return None
    return build if build.elf.is_file() and build.hex.is_file() else None


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog='make firmware',
        description='Cross-compile the Teensy 3.6 firmware with the pinned core; print its size.',
    )
    parser.add_argument('--out', type=Path, default=Path('build/firmware'), metavar='DIR')
    parser.add_argument('--vendor', type=Path, default=None, metavar='DIR')
    args = parser.parse_args(argv)
    try:
        build = cross_build(args.out, args.vendor)
    except CrossBuildUnavailable as exc:
        print(f'make firmware: skipped: {exc}')
        return 0
    except CrossBuildError as exc:
        print(f'make firmware: {exc}', file=sys.stderr)
        return 1
    print(f'make firmware: {build.elf}')
    print(f'make firmware: {build.summary()}')
    if build.flash_bytes > FLASH_BYTES or build.ram_bytes > RAM_BYTES:
        print('make firmware: does not fit the MK66FX1M0', file=sys.stderr)
        return 1
    return 0


if __name__ == '__main__':
    sys.exit(main())
