# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""``quadfloat teensy``: the Teensy without hardware (``emulate``, ``build``) and the bring-up
tools (``fit-curve``, ``motor-test``, ``esc-calibrate``, ``monitor``).

The rules are the firmware's (``firmware/teensy/``) and :mod:`quadfloat_ros.bridge`'s;
these verbs parse, talk to the serial port (pyserial) and print.
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import select
import signal
import sys
import threading
import time
from typing import TYPE_CHECKING

import serial

from quadfloat_ros.bridge import protocol as p
from quadfloat_ros.bridge.bringup import (
    BringupSession,
    esc_calibration_request,
    motor_test_request,
    sensor_report,
)
from quadfloat_ros.bridge.emulator import Emulator, build_firmware, firmware_command
from quadfloat_ros.bridge.link import ImuOut, LidarOut, Link, LinkParams
from quadfloat_ros.cli.errors import ExitCode, UsageError
from quadfloat_ros.cli.options import add_config_option
from quadfloat_ros.cli.verb import Verb, add_verbs
from quadfloat_ros.params import load_config

if TYPE_CHECKING:
    from collections.abc import Callable

# The thrust curve module loads scipy: the functions import it, so that --help does not.

__all__ = ['TEENSY_VERBS', 'VERB', 'add_arguments']

#: Why ``motor-test`` refuses to start without ``--props-off``.
PROPS_OFF = (
    'this spins a motor: take every propeller off, keep hands and cables clear, then add '
    '--props-off'
)
#: Why ``esc-calibrate`` refuses to start without both confirmations.
ESC_POWER_OFF = (
    'every ESC goes to FULL throttle: take every propeller off, disconnect the ESC power '
    '(battery), then add --props-off --esc-power-off'
)


# ----------------------------------------------------------------------------- emulate, build
def emulate_main(args: argparse.Namespace) -> int:
    """Run the host firmware on a pty wired to the plant model until a signal or
    ``--duration``; then write the ground truth and the counters (``--stats``)."""
    config = load_config(args.config)
    command, what = firmware_command()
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
                raise UsageError(f'--link {link}: exists and is not a symlink')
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
    return ExitCode.OK


def build_main(args: argparse.Namespace) -> int:
    """Compile the host firmware and print its path (no g++: ``FirmwareBuildError``)."""
    print(build_firmware(args.out))
    return ExitCode.OK


# ----------------------------------------------------------------------------- fit-curve
def fit_curve_main(args: argparse.Namespace) -> int:
    """Fit the thrust curve to the stand's readings, print it, and write it with ``--write``."""
    from quadfloat_ros.bridge.thrust_curve import fit_thrust_curve, read_stand_csv, write_curve

    fit = fit_thrust_curve(*read_stand_csv(args.csv))
    print(f'{fit.readings} readings, table RMS error {fit.rms_n * 1000:.1f} mN')
    print('thrust_curve_pulse_us: [' + ', '.join(f'{u:.1f}' for u in fit.pulse_us) + ']')
    print('thrust_curve_thrust_n: [' + ', '.join(f'{t:.3f}' for t in fit.thrust_n) + ']')
    if args.write is not None:
        write_curve(args.write, fit)
        print(f'written to {args.write} (teensy section): the bridge sends it at the handshake')
    return ExitCode.OK


# ----------------------------------------------------------------------------- the serial link
def _link_for(config_path: Path | None) -> tuple[Link, str]:
    """A Link with the configuration's handshake (thrust curve, fusion) and its port."""
    from quadfloat_ros.bridge.thrust_curve import curve_message, sensor_config_message

    t = load_config(config_path).teensy
    params = LinkParams(
        hello_period_s=t.hello_period_s,
        heartbeat_period_s=t.heartbeat_period_s,
        link_timeout_s=t.link_timeout_s,
        thrust_curve=curve_message(t.thrust_curve_pulse_us, t.thrust_curve_thrust_n),
        sensor_config=sensor_config_message(t.imu_fusion),
    )
    return Link(params), t.port


def _serve(
    port_path: str,
    session: BringupSession,
    limit_s: float,
    tick: Callable[[int], None] | None = None,
) -> None:
    """Run ``session`` on the serial port until it has finished, the time limit, or Ctrl-C;
    always end with its stop request."""
    port = serial.Serial(port_path, 115200, timeout=0, write_timeout=0.5)
    try:
        port.reset_input_buffer()
        port.write(session.start(time.time_ns()))
        end = time.monotonic() + limit_s
        shown = 0
        try:
            while not session.finished and time.monotonic() < end:
                select.select([port.fileno()], [], [], 0.01)  # data, or 10 ms
                now = time.time_ns()
                if tick is not None:
                    tick(now)
                port.write(session.step(port.read(4096), now))
                for st in session.statuses[shown:]:
                    print(f'  teensy: {_describe(st)}', flush=True)
                shown = len(session.statuses)
        except KeyboardInterrupt:  # the motors must stop: the stop request follows
            session.error = 'interrupted (Ctrl-C): stop sent'
    finally:
        for _ in range(3):
            port.write(session.stop())
        port.flush()
        port.close()


def _describe(st: p.BringupStatus) -> str:
    mode = p.BringupMode(st.mode).name.lower() if st.mode <= 3 else str(st.mode)
    result = p.BringupResult(st.result).name.lower() if st.result <= 8 else str(st.result)
    where = f'motor {st.motor}' if st.motor else 'all ESCs'
    if st.mode == p.BringupMode.IDLE:
        return f'idle: {result}'
    return f'{mode}: {where} at {st.pulse_us} us, {st.remaining_ms / 1000:.1f} s left ({result})'


def _completed(session: BringupSession, command: str) -> bool:
    """Whether the Teensy reported the procedure done; if not, say why on stderr."""
    if not session.error and session.result == p.BringupResult.DONE:
        return True
    why = session.error or (
        p.BringupResult(session.result).name.lower()
        if session.result is not None
        else 'no answer from the Teensy'
    )
    print(f'quadfloat {command}: not completed: {why}', file=sys.stderr)
    return False


# ----------------------------------------------------------------------------- motor-test
def motor_test_main(args: argparse.Namespace) -> int:
    """Spin one motor (props off) for a few seconds; 1 if the Teensy did not complete it."""
    if not args.props_off:
        raise UsageError(PROPS_OFF)
    request = motor_test_request(
        args.motor, args.duration_s, args.limit_n, args.pulse_us, args.thrust_n
    )
    link, port = _link_for(args.config)
    port = args.port or port
    what = f'{args.pulse_us} us' if args.pulse_us is not None else f'{args.thrust_n} N'
    print(f'motor test: motor {args.motor} at {what} for {args.duration_s} s on {port} '
          f'(props-off limit {args.limit_n} N)', flush=True)  # fmt: skip
    session = BringupSession(link, request)
    _serve(port, session, args.duration_s + 5.0)
    if not _completed(session, args.command):
        return ExitCode.FAILURE
    print('motor test done: motor stopped', flush=True)
    return ExitCode.OK


# ----------------------------------------------------------------------------- monitor
def monitor_main(args: argparse.Namespace) -> int:
    """Open the link, print its events for ``--duration-s``, then the sensors' report;
    1 if the link never came up."""
    link, port_path = _link_for(args.config)
    port = serial.Serial(args.port or port_path, 115200, timeout=0, write_timeout=0.5)
    calibration = None
    ranges: p.LidarRanges | None = None
    try:
        port.reset_input_buffer()
        port.write(link.open(time.time_ns()))
        end = time.monotonic() + args.duration_s
        while time.monotonic() < end:
            select.select([port.fileno()], [], [], 0.01)
            now = time.time_ns()
            for out in link.receive(port.read(4096), now):
                if isinstance(out, ImuOut):
                    calibration = out.sample.calibration
                elif isinstance(out, LidarOut):
                    ranges = out.ranges
            port.write(link.poll(now))
            for event in link.pop_events():
                print(f'  {event.level}: {event.message}', flush=True)
    except KeyboardInterrupt:  # Ctrl-C ends the listening early: the report follows
        pass
    finally:
        port.close()
    for line in sensor_report(link.teensy_sensors, link.teensy_fault, calibration):
        print(line)
    if ranges is not None:

        def rng(m: float, status: int) -> str:
            name = p.RangeStatus(status).name.lower() if status in set(p.RangeStatus) else status
            return f'{m:.3f} m ({name})'

        print(
            f'last ranges: front {rng(ranges.front_m, ranges.front_status)}, '
            f'left {rng(ranges.left_m, ranges.left_status)}'
        )
    return ExitCode.OK if link.up else ExitCode.FAILURE


# ----------------------------------------------------------------------------- esc-calibrate
def esc_calibrate_main(args: argparse.Namespace) -> int:
    """Teach the ESCs the 1000..2000 us range (2000 us, then 1000 us after Enter or
    ``--auto-s``); 1 if the Teensy did not complete it."""
    if not (args.props_off and args.esc_power_off):
        raise UsageError(ESC_POWER_OFF)
    link, port = _link_for(args.config)
    port = args.port or port
    session = BringupSession(link, esc_calibration_request(1))
    go = threading.Event()
    if args.auto_s is None:
        print(
            'ESC calibration, step 1: every ESC output at 2000 us. Now connect the ESC '
            'power; when the ESCs have beeped the top of the range, press Enter.',
            flush=True,
        )

        def wait_enter() -> None:
            sys.stdin.readline()
            go.set()

        threading.Thread(target=wait_enter, daemon=True).start()
    state = {'stage': 1, 'high_at': 0}

    def tick(now: int) -> None:
        # Step 2 only once the Teensy says the 2000 us stage runs (the link may take a
        # moment to come up), and after Enter or --auto-s from then.
        if state['stage'] != 1:
            return
        if not state['high_at']:
            if any(
                st.mode == p.BringupMode.ESC_HIGH and st.result == p.BringupResult.RUNNING
                for st in session.statuses
            ):
                state['high_at'] = now
            return
        auto = args.auto_s is not None and now - state['high_at'] > args.auto_s * 1e9
        if go.is_set() or auto:
            state['stage'] = 2
            print('ESC calibration, step 2: every ESC output at 1000 us (4 s).', flush=True)
            session.request(esc_calibration_request(2), now)

    _serve(port, session, 30.0, tick)
    if not _completed(session, args.command):
        return ExitCode.FAILURE
    print('ESC calibration done: the ESCs store 1000..2000 us (listen for their tones)')
    return ExitCode.OK


# ----------------------------------------------------------------------------- parsers
def _add_serial_options(parser: argparse.ArgumentParser) -> None:
    """``--port`` and ``--config`` of the verbs that talk to a real Teensy."""
    parser.add_argument('--port', default=None, help='serial device (default: teensy.port)')
    add_config_option(parser)


def _add_props_off_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('--props-off', action='store_true', help='confirm: every propeller is off')


def add_emulate_arguments(parser: argparse.ArgumentParser) -> None:
    """The configuration, the outputs, and the emulated firmware's and ESCs' settings."""
    add_config_option(parser)
    parser.add_argument(
        '--stats', type=Path, default=None, metavar='FILE', help='JSON written here'
    )
    parser.add_argument(
        '--link',
        type=Path,
        default=None,
        metavar='PATH',
        help='also make PATH a symlink to the pty (a stable device path)',
    )
    parser.add_argument(
        '--duration',
        type=float,
        default=None,
        help='wall seconds to run (default: until a signal)',
    )
    parser.add_argument(
        '--command-timeout',
        type=float,
        default=0.1,
        metavar='S',
        help="the firmware's command watchdog (default 0.1 s)",
    )
    parser.add_argument(
        '--clock-drift-ppm',
        type=float,
        default=0.0,
        metavar='PPM',
        help="the emulated crystal's error (default 0)",
    )
    parser.add_argument(
        '--esc-arming',
        type=float,
        default=3.0,
        metavar='S',
        help="the ESCs' start-up after battery power; the firmware refuses to arm until "
        'then (default 3 s)',
    )


def add_build_arguments(parser: argparse.ArgumentParser) -> None:
    """``--out DIR``."""
    parser.add_argument('--out', type=Path, default=None, metavar='DIR', help='output directory')


def add_fit_curve_arguments(parser: argparse.ArgumentParser) -> None:
    """The stand's CSV, and the configuration file to write the curve into."""
    parser.add_argument(
        'csv', type=Path, help='thrust-stand readings (pulse_us, thrust_n|thrust_g)'
    )
    parser.add_argument(
        '--write',
        type=Path,
        default=None,
        metavar='CONFIG',
        help='replace teensy.thrust_curve_* in this YAML file (comments kept; validated)',
    )


def add_motor_test_arguments(parser: argparse.ArgumentParser) -> None:
    """The motor, a pulse or a thrust, how long, the props-off limit and confirmation."""
    parser.add_argument('--motor', type=int, required=True, help='1..4 (README numbering)')
    what = parser.add_mutually_exclusive_group(required=True)
    what.add_argument('--pulse-us', type=int, default=None, help='ESC pulse, 1000..2000 us')
    what.add_argument('--thrust-n', type=float, default=None, help='thrust (N), via the curve')
    parser.add_argument(
        '--duration-s', type=float, default=2.0, help='how long (<= 5 s; default 2)'
    )
    parser.add_argument(
        '--limit-n', type=float, default=1.0, help='props-off thrust limit (N, <= 4; default 1)'
    )
    _add_props_off_option(parser)
    _add_serial_options(parser)


def add_esc_calibrate_arguments(parser: argparse.ArgumentParser) -> None:
    """The two confirmations, ``--auto-s``, and the serial port."""
    _add_props_off_option(parser)
    parser.add_argument(
        '--esc-power-off', action='store_true', help='confirm: the ESC power is disconnected'
    )
    parser.add_argument(
        '--auto-s',
        type=float,
        default=None,
        metavar='S',
        help='go to the 1000 us stage after S seconds instead of waiting for Enter',
    )
    _add_serial_options(parser)


def add_monitor_arguments(parser: argparse.ArgumentParser) -> None:
    """How long to listen, and the serial port."""
    parser.add_argument('--duration-s', type=float, default=3.0, help='how long (default 3 s)')
    _add_serial_options(parser)


#: The verbs of ``quadfloat teensy``, in the order of its help.
TEENSY_VERBS = (
    Verb(
        'emulate',
        help='the host-compiled firmware on a pty, wired to the plant model',
        description='Build and run the firmware logic (g++) on a pseudo-terminal whose path '
        'it prints, its sensors and ESCs closed through the plant model in real time; at '
        'the end write the ground truth and the counters (JSON).',
        add_arguments=add_emulate_arguments,
        main=emulate_main,
    ),
    Verb(
        'build',
        help='compile the host firmware (g++) and print its path',
        description='',
        add_arguments=add_build_arguments,
        main=build_main,
    ),
    Verb(
        'fit-curve',
        help='fit the thrust curve to thrust-stand readings (CSV) and write it to a config',
        description='Fit a monotonic 11-point thrust curve (N at ESC pulse us) to thrust-'
        'stand readings: a CSV with pulse_us and thrust_n (or thrust_g) columns, one row a '
        'reading. Prints the table; --write puts it in a configuration file, whose '
        'teensy_bridge sends it to the Teensy at every handshake.',
        add_arguments=add_fit_curve_arguments,
        main=fit_curve_main,
    ),
    Verb(
        'motor-test',
        help='spin ONE motor with the props off (a pulse or a thrust, for a few seconds)',
        description='Props-off motor test: the Teensy drives one ESC at a pulse (us) or a '
        'thrust (N, through the thrust curve) for a duration, only while disarmed, never '
        'above the props-off limit (and its own 4 N cap) nor longer than 5 s, and stops '
        'within 0.3 s if this command stops (Ctrl-C, a lost link).',
        add_arguments=add_motor_test_arguments,
        main=motor_test_main,
    ),
    Verb(
        'esc-calibrate',
        help='teach the ESCs the 1000..2000 us range (props off, ESC power off at start)',
        description='ESC throttle-range calibration: every ESC output at 2000 us; connect '
        'the ESC power, wait for the tones, press Enter; every output at 1000 us for 4 s. '
        'The Teensy refuses it while armed or while it sees ESC power at the start, ends '
        'the 2000 us stage after 20 s by itself, '
        'and stops within 0.3 s if this command stops.',
        add_arguments=add_esc_calibrate_arguments,
        main=esc_calibrate_main,
    ),
    Verb(
        'monitor',
        help="the Teensy's link, sensors, I2C clock, loop timing and faults (no ROS)",
        description='Open the link (HELLO, thrust curve, fusion mode), print its events for '
        'a while, then what the last SENSOR_STATUS, FAULT and IMU sample say. Exit 1 if the '
        'link never came up.',
        add_arguments=add_monitor_arguments,
        main=monitor_main,
    ),
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The verbs of ``quadfloat teensy`` (:data:`TEENSY_VERBS`)."""
    add_verbs(parser, TEENSY_VERBS, dest='teensy_command', metavar='VERB', prefix='teensy ')


VERB = Verb(
    'teensy',
    help='the Teensy without hardware: emulate, build the host firmware',
    description='The Teensy 3.6 side of the serial bridge (docs/teensy_protocol.md).',
    add_arguments=add_arguments,
    main=None,
)
