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
thrust curve (:mod:`quadfloat_ros.bridge.thrust_curve`); ``motor-test`` and
``esc-calibrate`` run the firmware's guarded bring-up modes over the serial port
(:mod:`quadfloat_ros.bridge.bringup`; pyserial is the shell).
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import signal
import sys
import threading
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from collections.abc import Callable

    from quadfloat_ros.bridge import protocol as p
    from quadfloat_ros.bridge.bringup import BringupSession
    from quadfloat_ros.bridge.link import Link


def _cmd_emulate(args: argparse.Namespace) -> int:
    from quadfloat_ros.bridge.emulator import Emulator, FirmwareBuildError, firmware_command
    from quadfloat_ros.params import load_config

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


PROPS_OFF = (
    'this spins a motor: take every propeller off, keep hands and cables clear, then add '
    '--props-off'
)


def _link_for(config_path: Path | None) -> tuple[Link, str]:
    """A Link with the configuration's handshake (thrust curve, fusion) and its port."""
    from quadfloat_ros.bridge.link import Link, LinkParams
    from quadfloat_ros.bridge.thrust_curve import curve_message, sensor_config_message
    from quadfloat_ros.params import load_config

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
    """Run ``session`` (a BringupSession) on the serial port until it has finished, the
    time limit, or Ctrl-C; always end with its stop request."""
    import select
    import time

    import serial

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
        except KeyboardInterrupt:
            session.error = 'interrupted (Ctrl-C): stop sent'
    finally:
        for _ in range(3):
            port.write(session.stop())
        port.flush()
        port.close()


def _describe(st: p.BringupStatus) -> str:
    from quadfloat_ros.bridge import protocol as p

    mode = p.BringupMode(st.mode).name.lower() if st.mode <= 3 else str(st.mode)
    result = p.BringupResult(st.result).name.lower() if st.result <= 8 else str(st.result)
    where = f'motor {st.motor}' if st.motor else 'all ESCs'
    if st.mode == p.BringupMode.IDLE:
        return f'idle: {result}'
    return f'{mode}: {where} at {st.pulse_us} us, {st.remaining_ms / 1000:.1f} s left ({result})'


def _cmd_motor_test(args: argparse.Namespace) -> int:
    from quadfloat_ros.bridge import protocol as p
    from quadfloat_ros.bridge.bringup import BringupError, BringupSession, motor_test_request

    if not args.props_off:
        print(f'quadfloat teensy motor-test: {PROPS_OFF}', file=sys.stderr)
        return 2
    try:
        request = motor_test_request(
            args.motor, args.duration_s, args.limit_n, args.pulse_us, args.thrust_n
        )
    except BringupError as exc:
        print(f'quadfloat teensy motor-test: {exc}', file=sys.stderr)
        return 2
    link, port = _link_for(args.config)
    port = args.port or port
    what = f'{args.pulse_us} us' if args.pulse_us is not None else f'{args.thrust_n} N'
    print(f'motor test: motor {args.motor} at {what} for {args.duration_s} s on {port} '
          f'(props-off limit {args.limit_n} N)', flush=True)  # fmt: skip
    session = BringupSession(link, request)
    _serve(port, session, args.duration_s + 5.0)
    if session.error or session.result != p.BringupResult.DONE:
        why = session.error or (
            p.BringupResult(session.result).name.lower()
            if session.result is not None
            else 'no answer from the Teensy'
        )
        print(f'quadfloat teensy motor-test: not completed: {why}', file=sys.stderr)
        return 1
    print('motor test done: motor stopped', flush=True)
    return 0


def _cmd_monitor(args: argparse.Namespace) -> int:
    import select
    import time

    import serial

    from quadfloat_ros.bridge import protocol as p
    from quadfloat_ros.bridge.bringup import sensor_report
    from quadfloat_ros.bridge.link import ImuOut, LidarOut

    link, port_path = _link_for(args.config)
    port_path = args.port or port_path
    try:
        port = serial.Serial(port_path, 115200, timeout=0, write_timeout=0.5)
    except (serial.SerialException, OSError) as exc:
        print(f'quadfloat teensy monitor: {port_path}: {exc}', file=sys.stderr)
        return 2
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
    except KeyboardInterrupt:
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
    return 0 if link.up else 1


def _cmd_esc_calibrate(args: argparse.Namespace) -> int:
    import threading

    from quadfloat_ros.bridge import protocol as p
    from quadfloat_ros.bridge.bringup import BringupSession, esc_calibration_request

    if not (args.props_off and args.esc_power_off):
        print(
            'quadfloat teensy esc-calibrate: every ESC goes to FULL throttle: take every '
            'propeller off, disconnect the ESC power (battery), then add --props-off '
            '--esc-power-off',
            file=sys.stderr,
        )
        return 2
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
    if session.error or session.result != p.BringupResult.DONE:
        why = session.error or (
            p.BringupResult(session.result).name.lower()
            if session.result is not None
            else 'no answer from the Teensy'
        )
        print(f'quadfloat teensy esc-calibrate: not completed: {why}', file=sys.stderr)
        return 1
    print('ESC calibration done: the ESCs store 1000..2000 us (listen for their tones)')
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
    m = verbs.add_parser(
        'motor-test',
        help='spin ONE motor with the props off (a pulse or a thrust, for a few seconds)',
        description='Props-off motor test: the Teensy drives one ESC at a pulse (us) or a '
        'thrust (N, through the thrust curve) for a duration, only while disarmed, never '
        'above the props-off limit (and its own 4 N cap) nor longer than 5 s, and stops '
        'within 0.3 s if this command stops (Ctrl-C, a lost link).',
    )
    m.add_argument('--motor', type=int, required=True, help='1..4 (README numbering)')
    what = m.add_mutually_exclusive_group(required=True)
    what.add_argument('--pulse-us', type=int, default=None, help='ESC pulse, 1000..2000 us')
    what.add_argument('--thrust-n', type=float, default=None, help='thrust (N), via the curve')
    m.add_argument('--duration-s', type=float, default=2.0, help='how long (<= 5 s; default 2)')
    m.add_argument(
        '--limit-n', type=float, default=1.0, help='props-off thrust limit (N, <= 4; default 1)'
    )
    m.add_argument('--props-off', action='store_true', help='confirm: every propeller is off')
    m.add_argument('--port', default=None, help='serial device (default: teensy.port)')
    m.add_argument('--config', type=Path, default=None, help='configuration file')
    m.set_defaults(func=_cmd_motor_test)
    c = verbs.add_parser(
        'esc-calibrate',
        help='teach the ESCs the 1000..2000 us range (props off, ESC power off at start)',
        description='ESC throttle-range calibration: every ESC output at 2000 us; connect '
        'the ESC power, wait for the tones, press Enter; every output at 1000 us for 4 s. '
        'The Teensy refuses it while armed or while it sees ESC power at the start, ends '
        'the 2000 us stage after 20 s by itself, '
        'and stops within 0.3 s if this command stops.',
    )
    c.add_argument('--props-off', action='store_true', help='confirm: every propeller is off')
    c.add_argument(
        '--esc-power-off', action='store_true', help='confirm: the ESC power is disconnected'
    )
    c.add_argument(
        '--auto-s',
        type=float,
        default=None,
        metavar='S',
        help='go to the 1000 us stage after S seconds instead of waiting for Enter',
    )
    c.add_argument('--port', default=None, help='serial device (default: teensy.port)')
    c.add_argument('--config', type=Path, default=None, help='configuration file')
    c.set_defaults(func=_cmd_esc_calibrate)
    mon = verbs.add_parser(
        'monitor',
        help="the Teensy's link, sensors, I2C clock, loop timing and faults (no ROS)",
        description='Open the link (HELLO, thrust curve, fusion mode), print its events for '
        'a while, then what the last SENSOR_STATUS, FAULT and IMU sample say. Exit 1 if the '
        'link never came up.',
    )
    mon.add_argument('--duration-s', type=float, default=3.0, help='how long (default 3 s)')
    mon.add_argument('--port', default=None, help='serial device (default: teensy.port)')
    mon.add_argument('--config', type=Path, default=None, help='configuration file')
    mon.set_defaults(func=_cmd_monitor)
    # ---- end H2 ----
