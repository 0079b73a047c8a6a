# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The firmware's logic in Python: the emulator's Teensy where g++ is missing.

The firmware proper is C++ (``firmware/teensy/core/firmware.cpp``), and where g++ is
installed the emulator and the tests run that.  Where it is not, ``quadfloat teensy
emulate`` runs this module instead: the same rules (HELLO at boot, at 1 Hz until the
host's and in answer to each host HELLO; thrust only while the host's ``armed`` is 1
and the versions agree; the 100 ms command watchdog, which disarms until a fresh
``armed = 1`` command; the thrust curve ``T = 8 N ((u - 1000) / 1000)^2`` on 11 points;
ARMING_STATE at 10 Hz and on change, FAULT at 1 Hz and on change, HEARTBEAT at 10 Hz)
over :mod:`.protocol`, and the same command line and stdin/stdout lines as
``firmware/teensy/host/teensy_host.cpp`` (see there).  ``test/test_hil.py`` runs its
link tests against both.

Run: ``python -m quadfloat_ros.bridge.pyfirmware --fd N [--command-timeout-ms MS]
[--clock-drift-ppm D] [--clock-start-us U]``.  No rclpy, no pyserial.
"""

from __future__ import annotations

from collections.abc import Callable
import math
import os
import select
import signal
import sys
import time

from quadfloat_ros.bridge import protocol as p

ESC_STOP_US = 1000
ESC_MAX_US = 2000
CURVE_POINTS = 11
CURVE_MAX_N = 8.0  # vehicle.motor_thrust_max_n
VERSION = (0, 1, 0)


class ThrustCurve:
    """N -> ESC pulse (µs), monotonic piecewise-linear, clamped; NaN -> stop."""

    def __init__(self) -> None:
        xs = [i / (CURVE_POINTS - 1) for i in range(CURVE_POINTS)]
        self.thrust_n = [CURVE_MAX_N * x * x for x in xs]
        self.pulse_us = [
            ESC_STOP_US + (ESC_MAX_US - ESC_STOP_US) * i // (CURVE_POINTS - 1)
            for i in range(CURVE_POINTS)
        ]

    def pulse_for(self, thrust: float) -> int:
        t, u = self.thrust_n, self.pulse_us
        if not thrust > t[0]:
            return u[0]
        if thrust >= t[-1]:
            return u[-1]
        for i in range(1, CURVE_POINTS):
            if thrust <= t[i]:
                f = (thrust - t[i - 1]) / (t[i] - t[i - 1])
                return int(math.floor(u[i - 1] + f * (u[i] - u[i - 1]) + 0.5))
        return u[-1]

    def thrust_for(self, pulse: int) -> float:
        t, u = self.thrust_n, self.pulse_us
        if pulse <= u[0]:
            return t[0]
        if pulse >= u[-1]:
            return t[-1]
        for i in range(1, CURVE_POINTS):
            if pulse <= u[i]:
                f = (pulse - u[i - 1]) / (u[i] - u[i - 1])
                return t[i - 1] + f * (t[i] - t[i - 1])
        return t[-1]


class Firmware:
    """One boot of the firmware: its session, watchdog, arming and outputs."""

    def __init__(self, fd: int, clock: Callable[[], int], command_timeout_us: int) -> None:
        self._fd = fd
        self.micros = clock
        self._timeout_us = command_timeout_us
        self.curve = ThrustCurve()
        self._decoder = p.FrameDecoder()
        self._seq = 0
        self.host_seen = False
        self.version_ok = True
        self.armed = False
        self.reason = int(p.ArmReason.BOOT)
        self._have_command = False
        self._last_command_us = 0
        self.thrust_n = [0.0] * 4
        self.esc_us = [ESC_STOP_US] * 4
        self.esc_changed = True
        self.flags = 0
        self._sent_flags = 0
        self.counters = dict.fromkeys(
            ('commands_valid', 'commands_ignored', 'commands_clamped', 'watchdog_trips',
             'host_hellos', 'frames_sent', 'imu_samples', 'lidar_samples', 'tx_dropped'),
            0,
        )  # fmt: skip
        now = self.micros()
        self._hello()
        self._next_heartbeat = self._next_arming = self._next_fault = now

    @staticmethod
    def _due(now: int, deadline: int) -> bool:
        return ((now - deadline) & 0xFFFFFFFF) < 0x80000000

    def send(self, message: p.Message) -> None:
        data = p.encode(message, self._seq)
        self._seq = (self._seq + 1) % p.SEQ_MODULO
        try:
            if os.write(self._fd, data) < len(data):
                self.counters['tx_dropped'] += 1
        except (BlockingIOError, OSError):
            self.counters['tx_dropped'] += 1
        self.counters['frames_sent'] += 1

    def _hello(self) -> None:
        self.send(p.Hello(p.PROTOCOL_VERSION, *VERSION, 0))
        self._next_hello = (self.micros() + 1_000_000) & 0xFFFFFFFF

    def _arming(self) -> None:
        now = self.micros()
        self.send(p.ArmingState(now, int(self.armed), self.reason))
        self._next_arming = (now + 100_000) & 0xFFFFFFFF

    def _fault(self) -> None:
        now = self.micros()
        s = self._decoder.stats
        bad = s.errors() - s.crc_errors
        self.send(p.Fault(now, self.flags, min(s.crc_errors, 0xFFFF), min(bad, 0xFFFF)))
        self._sent_flags = self.flags
        self._next_fault = (now + 1_000_000) & 0xFFFFFFFF

    def _flag(self, flag: p.FaultFlag, on: bool) -> None:
        self.flags = (self.flags | int(flag)) if on else (self.flags & ~int(flag))

    def _set_armed(self, armed: bool, reason: p.ArmReason) -> None:
        if armed != self.armed:
            self.armed, self.reason = armed, int(reason)
            self._arming()

    def receive(self, chunk: bytes) -> None:
        """Bytes from the host."""
        now = self.micros()
        for item in self._decoder.feed(chunk):
            if not isinstance(item, p.Frame):
                continue
            msg = item.message
            if isinstance(msg, p.Hello):
                self.counters['host_hellos'] += 1
                self.version_ok = msg.protocol_version == p.PROTOCOL_VERSION
                self._flag(p.FaultFlag.HOST_VERSION_MISMATCH, not self.version_ok)
                if not self.version_ok:
                    self._set_armed(False, p.ArmReason.FAULT)
                self.host_seen = self.version_ok
                self._hello()  # every host HELLO is answered
            elif isinstance(msg, p.MotorCommand):
                if not self.version_ok:
                    self.counters['commands_ignored'] += 1
                    continue
                self.counters['commands_valid'] += 1
                self._have_command, self._last_command_us = True, now
                self._flag(p.FaultFlag.COMMAND_TIMEOUT, False)
                clamped = any(t > CURVE_MAX_N for t in msg.thrusts_n)
                self.thrust_n = [min(t, CURVE_MAX_N) for t in msg.thrusts_n]
                self.counters['commands_clamped'] += int(clamped)
                self._flag(p.FaultFlag.COMMAND_REJECTED, clamped)
                self._set_armed(msg.armed, p.ArmReason.HOST_REQUEST)

    def outputs(self) -> None:
        """The watchdog and the ESC pulses."""
        now = self.micros()
        if self._have_command and ((now - self._last_command_us) & 0xFFFFFFFF) > self._timeout_us:
            self._have_command = False
            self.counters['watchdog_trips'] += 1
            self._flag(p.FaultFlag.COMMAND_TIMEOUT, True)
            self._set_armed(False, p.ArmReason.COMMAND_TIMEOUT)
        run = self.armed and self._have_command and self.version_ok
        out = [self.curve.pulse_for(t) if run else ESC_STOP_US for t in self.thrust_n]
        if out != self.esc_us:
            self.esc_us, self.esc_changed = out, True

    def periodic(self) -> None:
        """HELLO until the host's, HEARTBEAT, ARMING_STATE and FAULT when due."""
        now = self.micros()
        if not self.host_seen and self._due(now, self._next_hello):
            self._hello()
        if self._due(now, self._next_heartbeat):
            self.send(p.Heartbeat(now))
            self._next_heartbeat = (now + 100_000) & 0xFFFFFFFF
        if self._due(now, self._next_arming):
            self._arming()
        if self.flags != self._sent_flags or self._due(now, self._next_fault):
            self._fault()


def _args(argv: list[str]) -> dict[str, str]:
    opts = dict(zip(argv[::2], argv[1::2]))
    known = {'--fd', '--command-timeout-ms', '--clock-drift-ppm', '--clock-start-us'}
    unknown = sorted(set(opts) - known)
    if unknown or '--fd' not in opts:
        sys.exit(
            f'pyfirmware: {"unknown option " + unknown[0] if unknown else "--fd N is required"}'
        )
    return opts


def main(argv: list[str] | None = None) -> int:
    """The host program of :class:`Firmware`, as ``teensy_host`` (its lines, its options)."""
    opts = _args(list(sys.argv[1:] if argv is None else argv))
    fd = int(opts['--fd'])
    timeout_us = int(float(opts.get('--command-timeout-ms', '100')) * 1000)
    drift = float(opts.get('--clock-drift-ppm', '0')) * 1e-6
    start_us = int(opts.get('--clock-start-us', '0'))
    os.set_blocking(fd, False)
    os.set_blocking(0, False)
    stop = [False]
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda *_: stop.__setitem__(0, True))
    epoch = [time.monotonic_ns()]

    def clock() -> int:
        return (int((time.monotonic_ns() - epoch[0]) / 1000 * (1 - drift)) + start_us) & 0xFFFFFFFF

    fw = Firmware(fd, clock, timeout_us)
    boots = 1
    print(f'boot {clock()}', flush=True)
    pending = b''
    running = True
    while running and not stop[0]:
        ready, _, _ = select.select([0, fd], [], [], 0.001)
        if fd in ready:
            try:
                fw.receive(os.read(fd, 4096))
            except (BlockingIOError, OSError):
                pass
        if 0 in ready:
            data = os.read(0, 65536)
            if not data:
                break  # the plant side went away
            pending += data
        while b'\n' in pending:
            line, pending = pending.split(b'\n', 1)
            words = line.decode().split()
            if not words:
                continue
            if words[0] == 'imu' and len(words) == 12:
                v = [float(w) for w in words[1:11]]
                fw.send(p.ImuSample(clock(), (v[0], v[1], v[2], v[3]), (v[4], v[5], v[6]),
                                    (v[7], v[8], v[9]), int(words[11])))  # fmt: skip
                fw.counters['imu_samples'] += 1
            elif words[0] == 'lidar' and len(words) == 5:
                fw.send(p.LidarRanges(clock(), float(words[1]), int(words[2]),
                                      float(words[3]), int(words[4])))  # fmt: skip
                fw.counters['lidar_samples'] += 1
            elif words[0] == 'curve' and len(words) == 2:
                pulse = fw.curve.pulse_for(float(words[1]))
                print(f'curve {words[1]} {pulse} {fw.curve.thrust_for(pulse):.6f}')
            elif words[0] == 'reset':
                epoch[0] = time.monotonic_ns()
                fw = Firmware(fd, clock, timeout_us)
                boots += 1
                print(f'boot {clock()}')
            elif words[0] == 'quit':
                running = False
        fw.outputs()
        fw.periodic()
        if fw.esc_changed:
            fw.esc_changed = False
            u = fw.esc_us
            thrusts = ' '.join(f'{fw.curve.thrust_for(x):.6f}' for x in u)
            print(f'esc {clock()} {u[0]} {u[1]} {u[2]} {u[3]} {thrusts} {int(fw.armed)}')
        sys.stdout.flush()
    s = fw._decoder.stats
    c = fw.counters
    print(
        f'stats boots={boots} '
        + ' '.join(f'{k}={v}' for k, v in c.items())
        + f' rx_frames={s.frames} rx_crc_errors={s.crc_errors} rx_resyncs={s.resyncs} '
        f'flags={fw.flags} armed={int(fw.armed)}',
        flush=True,
    )
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
