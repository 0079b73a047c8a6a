# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""``quadfloat teensy``: the Teensy without hardware (``emulate``), builds, bring-up tools.

``quadfloat teensy emulate`` builds the host firmware (``firmware/teensy/``, g++; without
g++ it fails, saying so: the firmware's rules exist only in C++), runs it on a
pseudo-terminal wired to the plant model (:class:`~quadfloat_ros.bridge.
emulator.Emulator`), prints the device path for ``teensy.port`` (or ``quadfloat sim
--bridge DEVICE``), and at the end (Ctrl-C, SIGTERM or ``--duration``) writes the
ground truth and both sides' counters as JSON (``--stats FILE``).

Bring-up (issue 18): ``quadfloat teensy fit-curve STAND.csv [--write CONFIG]`` fits the
thrust curve (:mod:`quadfloat_ros.bridge.thrust_curve`).
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import signal
import sys
import threading


def _cmd_emulate(args: argparse.Namespace) -> int:
    from quadfloat_ros.bridge.emulator import Emulator, FirmwareBuildError, firmware_command
    from quadfloat_ros.params.schema import load_config

    config = load_config(args.config)
    try:
        command, what = firmware_command()
    except FirmwareBuildError as exc:
        print(f'quadfloat teensy emulate: {exc}', file=sys.stderr)
        return 2
    print(f'teensy emulator: {what}', flush=True)
    emulator = Emulator(
        config,
        command,
        command_timeout_s=args.command_timeout,
        clock_drift_ppm=args.clock_drift_ppm,
        esc_arming_s=args.esc_arming,
    )
    link = args.link
    if link is not None:
        if link.is_symlink() or link.exists():
            if not link.is_symlink():
                print(f'quadfloat teensy emulate: --link {link}: exists and is not a symlink')
                return 2
            link.unlink()
        link.symlink_to(emulator.device)
    done = threading.Event()

    def stop(_signum: int, _frame: object) -> None:
        done.set()

    previous = {s: signal.signal(s, stop) for s in (signal.SIGINT, signal.SIGTERM)}
    emulator.start()
    print(f'teensy emulator on {link or emulator.device}', flush=True)
    try:
        done.wait(args.duration)
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
        stats = emulator.stop()
        if link is not None and link.is_symlink():
            link.unlink()
    text = json.dumps(stats, indent=2)
    if args.stats is not None:
        tmp = args.stats.with_suffix(args.stats.suffix + f'.{os.getpid()}')
        tmp.write_text(text)
        tmp.replace(args.stats)
    print(
        f'teensy emulator: {stats["sim_time_s"]:.1f} s, {stats["ticks"]} ticks, '
        f'{stats["boots"]} boot(s), {stats["esc_events"]} ESC changes',
        flush=True,
    )
    return 0


def _cmd_build(args: argparse.Namespace) -> int:
    from quadfloat_ros.bridge.emulator import FirmwareBuildError, build_firmware

    try:
        print(build_firmware(args.out))
    except FirmwareBuildError as exc:
        print(f'quadfloat teensy build: {exc}', file=sys.stderr)
        return 2
    return 0


# ---- H2: bring-up ----
def _cmd_fit_curve(args: argparse.Namespace) -> int:
    from quadfloat_ros.bridge.thrust_curve import (
        CurveError,
        fit_thrust_curve,
        read_stand_csv,
        write_curve,
    )

    try:
        fit = fit_thrust_curve(*read_stand_csv(args.csv))
    except (CurveError, OSError) as exc:
        print(f'quadfloat teensy fit-curve: {exc}', file=sys.stderr)
        return 2
    print(f'{fit.readings} readings, table RMS error {fit.rms_n * 1000:.1f} mN')
    print('thrust_curve_pulse_us: [' + ', '.join(f'{u:.1f}' for u in fit.pulse_us) + ']')
    print('thrust_curve_thrust_n: [' + ', '.join(f'{t:.3f}' for t in fit.thrust_n) + ']')
    if args.write is not None:
        try:
            write_curve(args.write, fit)
        except (CurveError, OSError) as exc:
            print(f'quadfloat teensy fit-curve: {exc}', file=sys.stderr)
            return 2
        print(f'written to {args.write} (teensy section): the bridge sends it at the handshake')
    return 0


# ---- end H2 ----


def add_teensy_commands(sub: argparse._SubParsersAction) -> None:
    """Add ``quadfloat teensy emulate|build`` to the ``quadfloat`` parser."""
    p = sub.add_parser(
        'teensy',
        help='the Teensy without hardware: emulate, build the host firmware',
        description='The Teensy 3.6 side of the serial bridge (docs/teensy_protocol.md).',
    )
    verbs = p.add_subparsers(dest='verb', metavar='VERB')
    verbs.required = True
    e = verbs.add_parser(
        'emulate',
        help='the host-compiled firmware on a pty, wired to the plant model',
        description='Build and run the firmware logic (g++) on a pseudo-terminal whose path '
        'it prints, its sensors and ESCs closed through the plant model in real time; at '
        'the end write the ground truth and the counters (JSON).',
    )
    e.add_argument('--config', type=Path, default=None, help='configuration file')
    e.add_argument('--stats', type=Path, default=None, metavar='FILE', help='JSON written here')
    e.add_argument(
        '--link',
        type=Path,
        default=None,
        metavar='PATH',
        help='also make PATH a symlink to the pty (a stable device path)',
    )
    e.add_argument(
        '--duration',
        type=float,
        default=None,
        help='wall seconds to run (default: until a signal)',
    )
    e.add_argument(
        '--command-timeout',
        type=float,
        default=0.1,
        metavar='S',
        help="the firmware's command watchdog (default 0.1 s)",
    )
    e.add_argument(
        '--clock-drift-ppm',
        type=float,
        default=0.0,
        metavar='PPM',
        help="the emulated crystal's error (default 0)",
    )
    e.add_argument(
        '--esc-arming',
        type=float,
        default=3.0,
        metavar='S',
        help="the ESCs' start-up after battery power; the firmware refuses to arm until "
        'then (default 3 s)',
    )
    e.set_defaults(func=_cmd_emulate)
    b = verbs.add_parser(
        'build', help='compile the host firmware (g++) and print its path', description=''
    )
    b.add_argument('--out', type=Path, default=None, metavar='DIR', help='output directory')
    b.set_defaults(func=_cmd_build)
    # ---- H2: bring-up ----
    f = verbs.add_parser(
        'fit-curve',
        help='fit the thrust curve to thrust-stand readings (CSV) and write it to a config',
        description='Fit a monotonic 11-point thrust curve (N at ESC pulse us) to thrust-'
        'stand readings: a CSV with pulse_us and thrust_n (or thrust_g) columns, one row a '
        'reading. Prints the table; --write puts it in a configuration file, whose '
        'teensy_bridge sends it to the Teensy at every handshake.',
    )
    f.add_argument('csv', type=Path, help='thrust-stand readings (pulse_us, thrust_n|thrust_g)')
    f.add_argument(
        '--write',
        type=Path,
        default=None,
        metavar='CONFIG',
        help='replace teensy.thrust_curve_* in this YAML file (comments kept; validated)',
    )
    f.set_defaults(func=_cmd_fit_curve)
    # ---- end H2 ----
