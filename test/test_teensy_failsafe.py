# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The firmware's fail-safes and its transmit path, on the host model of the board.

The firmware's own logic (``firmware/teensy/core``) runs as ``host/teensy_host.cpp``,
built with g++ into the test's tmp dir: a pty as its USB serial port, modelled as Teensy
3's core does it (64-byte packets, ``availableForWrite()`` = room in the current packet,
at most 8 queued, the 5 ms flush, ``send_now()``), a modelled K66 watchdog, fault
handler and battery divider.  The host side is the bridge's own :class:`~quadfloat_ros.
bridge.link.Link` without ROS.  Checked: no output before a valid HELLO; arming latched
after boot, a watchdog trip, a fault or ESC power loss until ``armed = 0`` then ``armed =
1`` at zero thrust; ESC readiness timed from ESC power (and not lost at the ``micros()``
wrap); a hung loop trips the watchdog, which stops the ESCs and reports the reset cause
in HELLO (and so in the link statistics on ``/diagnostics``); the fault handler stops the
ESCs at once; no frame lost at nominal rates nor with both rangers failed, where
protocol 1's path lost many; a changed ARMING_STATE / FAULT re-sent until acknowledged;
LOOP_OVERRUN and RX_OVERFLOW set where they occur.  Skips without g++.
"""

from __future__ import annotations

import os
from pathlib import Path
import shutil
import subprocess
import threading
import time

import pytest

from quadfloat_ros.bridge import protocol as p
from quadfloat_ros.bridge.emulator import build_firmware, open_pty
from quadfloat_ros.bridge.firmware_build import FIRMWARE_DIR
from quadfloat_ros.bridge.link import Link, LinkParams
from quadfloat_ros.bridge.thrust_curve import curve_message, sensor_config_message  # H2
from quadfloat_ros.params import load_config

pytestmark = pytest.mark.skipif(
    shutil.which('g++') is None,
    reason='g++ not installed: the firmware (C++ only) cannot be built for the host',
)
NS = 1_000_000_000
ZERO = (0.0, 0.0, 0.0, 0.0)
STOP = [1000, 1000, 1000, 1000]


@pytest.fixture(scope='module')
def exe(tmp_path_factory) -> Path:
    return build_firmware(tmp_path_factory.mktemp('firmware'))


def handshake_params() -> LinkParams:
    """What the bridge sends after its HELLO (H2: the thrust curve the firmware needs
    before it arms, and the fusion mode), from the default configuration."""
    t = load_config().teensy
    return LinkParams(
        thrust_curve=curve_message(t.thrust_curve_pulse_us, t.thrust_curve_thrust_n),
        sensor_config=sensor_config_message(t.imu_fusion),
    )


class SilentLink(Link):
    """A host that never acknowledges (protocol 1's host, as far as acks go)."""

    def _ack(self) -> tuple[int, int, int]:
        return 0, 0, 0


class Rig:
    """The host firmware on a pty, the bridge's Link on the other side, and its stdout."""

    def __init__(self, exe: Path, *args: str, link: Link | None = None, hello: bool = True):
        master, self.fd, _ = open_pty()
        os.set_blocking(self.fd, False)
        self.proc = subprocess.Popen(
            [str(exe), '--fd', str(master), '--esc-arming-ms', '200', *args],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
            bufsize=1,
            pass_fds=(master,),
        )
        os.close(master)
        self.lines: list[tuple[float, list[str]]] = []
        self._lock = threading.Lock()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()
        self.link = link or Link(handshake_params())
        self.frames: list[p.Message] = []
        self.hello = hello
        self.raw_seq = 0
        if hello:
            self._write(self.link.open(time.monotonic_ns()))

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            with self._lock:
                self.lines.append((time.monotonic(), line.split()))

    def _write(self, data: bytes) -> None:
        while data:
            try:
                n = os.write(self.fd, data)
            except BlockingIOError:
                time.sleep(0.001)
                continue
            data = data[n:]

    def send(self, line: str) -> None:
        assert self.proc.stdin is not None
        self.proc.stdin.write(line + '\n')
        self.proc.stdin.flush()

    def raw(self, message: p.Message) -> None:
        """A frame straight to the firmware (no Link: e.g. before any HELLO)."""
        self._write(p.encode(message, self.raw_seq))
        self.raw_seq += 1

    def pump(self, seconds: float, until=None, thrusts=None, armed=False) -> bool:
        """Run the host side for ``seconds`` (or until ``until()``): read and decode the
        port, the Link's timers, and a command every 10 ms when ``thrusts`` is given."""
        deadline = time.monotonic() + seconds
        next_cmd = 0.0
        while time.monotonic() < deadline:
            now_ns = time.monotonic_ns()
            try:
                chunk = os.read(self.fd, 65536)
            except BlockingIOError:
                chunk = b''
            if chunk and self.hello:
                self.link.receive(chunk, now_ns)
            if chunk:
                self.frames.extend(
                    f.message
                    for f in p.FrameDecoder().feed(b'\x00' + chunk)
                    if isinstance(f, p.Frame)
                ) if not self.hello else None
            if self.hello:
                self._write(self.link.poll(now_ns))
            if thrusts is not None and time.monotonic() >= next_cmd:
                next_cmd = time.monotonic() + 0.01
                if self.hello:
                    self._write(self.link.command(thrusts, armed, None))
                else:
                    self.raw(p.MotorCommand(thrusts, armed))
            if until is not None and until():
                return True
            time.sleep(0.001)
        return until is None

    # ------------------------------------------------------------------ what it printed
    def esc(self) -> list[int] | None:
        with self._lock:
            rows = [w for _, w in self.lines if w[0] == 'esc']
        return [int(v) for v in rows[-1][2:6]] if rows else None

    def esc_lines(self) -> list[tuple[float, list[int]]]:
        with self._lock:
            return [(t, [int(v) for v in w[2:6]]) for t, w in self.lines if w[0] == 'esc']

    def boots(self) -> list[tuple[float, int]]:
        with self._lock:
            return [(t, int(w[2])) for t, w in self.lines if w[0] == 'boot']

    def running(self) -> bool:
        e = self.esc()
        return e is not None and all(v > 1000 for v in e)

    def stats(self) -> dict[str, int]:
        with self._lock:
            n = len(self.lines)
        self.send('stats')
        deadline = time.monotonic() + 5.0
        while time.monotonic() < deadline:
            with self._lock:
                new = [w for _, w in self.lines[n:] if w[0] == 'stats']
            if new:
                return {k: int(v) for k, v in (t.split('=', 1) for t in new[-1][1:])}
            self.pump(0.01)
        raise AssertionError('no stats line')

    def flags(self) -> int:
        fault = self.link.teensy_fault
        return -1 if fault is None else fault.flags

    def close(self) -> None:
        try:
            self.send('quit')
            self.proc.wait(5)
        except (BrokenPipeError, OSError, subprocess.TimeoutExpired):
            self.proc.kill()
            self.proc.wait()
        os.close(self.fd)


@pytest.fixture
def rig(exe):
    rigs: list[Rig] = []

    def make(*args: str, **kw) -> Rig:
        r = Rig(exe, *args, **kw)
        rigs.append(r)
        return r

    yield make
    for r in rigs:
        r.close()


def arm(r: Rig, thrusts=(1.0, 1.0, 1.0, 1.0)) -> None:
    """Arm through the Link's handshake and run at ``thrusts``."""
    assert r.pump(5.0, lambda: r.link.up), r.link.stats()
    r.pump(0.3, thrusts=ZERO, armed=False)  # the ESCs start (0.2 s here)
    assert r.pump(5.0, r.running, thrusts=thrusts, armed=True), (r.esc(), r.stats())


# ----------------------------------------------------------------------------- arming
def test_no_output_before_a_valid_hello(rig):
    """Commands from a host that never said HELLO (or said another version) never reach
    an ESC, whatever their arming flag and sequence."""
    r = rig(hello=False)
    r.pump(0.5, thrusts=ZERO, armed=False)
    r.pump(0.3, thrusts=ZERO, armed=True)
    r.pump(0.5, thrusts=(2.0, 2.0, 2.0, 2.0), armed=True)
    assert r.esc() in (None, STOP)
    s = r.stats()
    assert s['commands_ignored'] > 50 and s['commands_valid'] == 0 and s['armed'] == 0
    assert s['flags'] & p.FaultFlag.NO_HOST
    # Another protocol version: still nothing.
    r.raw(p.Hello(protocol_version=1))
    r.pump(0.3, thrusts=ZERO, armed=False)
    r.pump(0.5, thrusts=(2.0, 2.0, 2.0, 2.0), armed=True)
    assert r.esc() in (None, STOP) and r.stats()['commands_valid'] == 0


def test_arming_after_boot_needs_armed_0_then_armed_1_at_zero_thrust(rig):
    r = rig()
    assert r.pump(5.0, lambda: r.link.up)
    r.pump(0.4)  # the ESCs start

    # Raw commands through the Link's encoder, without its handshake.
    def cmd(thrusts, armed):
        r._write(r.link._send(p.MotorCommand(thrusts, armed)))

    for _ in range(30):
        cmd((1.0,) * 4, True)  # armed = 1 at once after boot: latched
        r.pump(0.01)
    assert r.esc() in (None, STOP) and r.flags() & p.FaultFlag.ARM_LATCHED
    cmd(ZERO, False)  # the release ...
    for _ in range(30):
        cmd((1.0,) * 4, True)  # ... but armed = 1 with thrust: refused
        r.pump(0.01)
    assert r.esc() in (None, STOP)
    assert r.pump(2.0, lambda: r.flags() & p.FaultFlag.ARM_THRUST_NOT_ZERO)
    assert not r.flags() & p.FaultFlag.ARM_LATCHED
    cmd(ZERO, True)  # armed = 1 at zero thrust: armed
    assert r.pump(2.0, lambda: r.link.teensy_arming is not None and r.link.teensy_arming.state)
    for _ in range(5):
        cmd((1.0,) * 4, True)
        r.pump(0.01)
    assert r.pump(2.0, r.running)
    assert r.stats()['arm_refused'] >= 30


def test_a_command_timeout_latches_the_stop_until_a_fresh_arming(rig):
    r = rig()
    arm(r)
    r.pump(0.3)  # no command for 300 ms: the command watchdog trips
    assert r.esc() == STOP
    # The host comes back still asking for thrust: stays stopped (latched) ...
    r.pump(0.5, thrusts=(1.0,) * 4, armed=True)
    assert r.esc() == STOP and r.flags() & p.FaultFlag.ARM_LATCHED
    assert r.link.count('teensy_self_disarms') == 1
    # ... until the request is fresh (armed false, then true): the handshake re-arms.
    r.pump(0.1, thrusts=ZERO, armed=False)
    assert r.pump(5.0, r.running, thrusts=(1.0,) * 4, armed=True)


def test_esc_readiness_is_timed_from_battery_power_and_power_loss_latches(rig):
    r = rig('--battery-v', '0')
    assert r.pump(5.0, lambda: r.link.up)
    r.pump(0.6, thrusts=ZERO, armed=True)  # no ESC power: refused all along
    assert r.esc() in (None, STOP) and r.flags() & p.FaultFlag.ESC_NOT_READY
    assert r.link.teensy_battery is not None and not r.link.teensy_battery.esc_power_present
    r.send('battery 15.2')
    t0 = time.monotonic()
    assert r.pump(5.0, lambda: not r.flags() & p.FaultFlag.ESC_NOT_READY)
    assert time.monotonic() - t0 > 0.15  # the 0.2 s start-up counts from power-up
    b = r.link.teensy_battery
    assert b is not None and b.esc_power_present and b.voltage_v == pytest.approx(15.2)
    assert r.link.stats()['teensy_battery_v'] == pytest.approx(15.2)
    r.pump(0.1, thrusts=ZERO, armed=False)
    assert r.pump(5.0, r.running, thrusts=(1.0,) * 4, armed=True)
    r.send('battery 3')  # the battery plug pulled: stop, latched
    assert r.pump(2.0, lambda: r.esc() == STOP, thrusts=(1.0,) * 4, armed=True)

    def power_lost() -> bool:
        a = r.link.teensy_arming
        return a is not None and a.reason == p.ArmReason.ESC_POWER_LOST and a.state == 0

    assert r.pump(2.0, power_lost, thrusts=(1.0,) * 4, armed=True), r.link.teensy_arming
    r.send('battery 15.2')
    r.pump(0.6, thrusts=(1.0,) * 4, armed=True)
    assert r.esc() == STOP  # power back, still latched


@pytest.fixture(scope='module')
def unit(tmp_path_factory):
    exe = tmp_path_factory.mktemp('unit') / 'failsafe_unit'
    subprocess.run(
        ['g++', '-std=c++17', '-O1', '-Wall', '-Wextra', '-Werror',
         '-I', str(FIRMWARE_DIR / 'protocol'), '-I', str(FIRMWARE_DIR / 'core'),
         str(FIRMWARE_DIR / 'host' / 'failsafe_unit.cpp'),
         *sorted(str(f) for f in (FIRMWARE_DIR / 'core').glob('*.cpp')),  # H2: sensors.cpp
         str(FIRMWARE_DIR / 'protocol' / 'protocol.cpp'), '-o', str(exe)],
        check=True,
        timeout=120,
    )  # fmt: skip

    def run(lines: list[str]) -> list[str]:
        return subprocess.run(
            [str(exe)], input='\n'.join(lines) + '\n', capture_output=True, text=True, check=True
        ).stdout.splitlines()

    return run


def test_esc_readiness_survives_the_micros_wrap(unit):
    """Power at boot, readings at 10 Hz for 75 min of micros() (mod 2^32): ready from
    3 s on and never again "not ready" (protocol 1's ``micros() - boot >= 3 s`` was not
    ready again for 3 s after 71.6 min)."""
    step = 100_000
    times = list(range(0, 75 * 60 * 1_000_000, step))
    out = unit([f'esc {t % 2**32} 16000' for t in times])
    ready = [line.endswith('ready=1') for line in out]
    first = ready.index(True)
    assert times[first] == 3_000_000 and all(ready[first:])
    old = [(t % 2**32) >= 3_000_000 for t in times]  # the old rule, same clock
    assert not all(old[first:])


def test_reset_cause_from_the_reset_controller(unit):
    out = unit(
        [
            'rcm 0x82 0 0',  # power-on (sets LVD too)
            'rcm 0x02 0 0',  # brown-out
            'rcm 0x20 0 0',  # watchdog
            'rcm 0x20 0 1',  # watchdog after the fault handler
            'rcm 0x40 0 0',  # reset pin
            'rcm 0 0x02 0',  # lockup
            'rcm 0 0x04 0',  # software
            'rcm 0x04 0 0',  # loss of clock
            'rcm 0 0 0',
        ]
    )
    C = p.ResetCause
    assert out == [
        f'cause {int(c)}'
        for c in (
            C.POWER_ON, C.LOW_VOLTAGE, C.WATCHDOG, C.FAULT, C.PIN, C.LOCKUP, C.SOFTWARE,
            C.CLOCK_LOSS, C.UNKNOWN,
        )
    ]  # fmt: skip


# ----------------------------------------------------------------------------- watchdog
def test_a_hung_loop_trips_the_watchdog_stops_the_escs_and_reports_the_cause(rig):
    r = rig()
    arm(r)
    first_id = r.link.teensy_hello.firmware_id if r.link.teensy_hello else None
    t_hang = time.monotonic()
    r.send('hang 2000')  # the next pass never completes (as far as the watchdog goes)
    assert r.pump(3.0, lambda: len(r.boots()) == 2, thrusts=(1.0,) * 4, armed=True)
    t_boot, cause = r.boots()[-1]
    assert cause == p.ResetCause.WATCHDOG
    assert 0.15 < t_boot - t_hang < 0.6, t_boot - t_hang  # 200 ms watchdog (+ the host's lag)
    stopped = [t for t, us in r.esc_lines() if t > t_hang and us in ([0] * 4, STOP)]
    assert stopped and stopped[0] <= t_boot + 0.05
    # The bridge sees the restart, the cause and the build id (its /diagnostics values).
    assert r.pump(3.0, lambda: r.link.stats()['teensy_reset_cause'] == 'watchdog',
                  thrusts=(1.0,) * 4, armed=True)  # fmt: skip
    assert r.link.count('teensy_restarts') == 1
    assert r.link.stats()['teensy_firmware_id'] == f'{first_id:08x}' and first_id
    # Still asked for thrust: the rebooted firmware stays at stop (latched, not fresh).
    r.pump(0.5, thrusts=(1.0,) * 4, armed=True)
    assert r.esc() == STOP


def test_a_fault_stops_the_escs_at_once_then_the_watchdog_resets(rig):
    r = rig()
    arm(r)
    t_fault = time.monotonic()
    r.send('fault')
    assert r.pump(3.0, lambda: len(r.boots()) == 2, thrusts=(1.0,) * 4, armed=True)
    stops = [t for t, us in r.esc_lines() if t > t_fault and us == STOP]
    t_boot, cause = r.boots()[-1]
    assert stops and stops[0] - t_fault < 0.1 and stops[0] < t_boot - 0.1
    assert cause == p.ResetCause.FAULT


def test_loop_overrun_and_rx_overflow_are_flagged(rig):
    r = rig()
    assert r.pump(5.0, lambda: r.link.up)
    r.send('hang 30')  # a 30 ms pass: overrun, no watchdog
    assert r.pump(3.0, lambda: r.flags() & p.FaultFlag.LOOP_OVERRUN)
    r._write(b'\x00' + b'\x55' * 200 + b'\x00')  # more than a frame without a delimiter
    assert r.pump(3.0, lambda: r.flags() & p.FaultFlag.RX_OVERFLOW)
    s = r.stats()
    assert s['loop_overruns'] >= 1 and s['max_pass_us'] >= 30_000 and s['boots'] == 1


# ----------------------------------------------------------------------------- transmit
def run_traffic(rig, seconds: float, *args: str, rangers_failed: bool = False) -> dict[str, int]:
    r = rig('--nominal-sensors', *args)
    assert r.pump(5.0, lambda: r.link.up)
    if rangers_failed:
        r.send('lidar_fail')
    # ARMING_STATE changes too (so resends happen): disarmed/armed a few times.
    r.pump(0.3, thrusts=ZERO, armed=False)
    end = time.monotonic() + seconds
    k = 0
    while time.monotonic() < end:
        r.pump(0.25, thrusts=(0.5,) * 4, armed=k % 2 == 0)
        k += 1
    return r.stats()


@pytest.mark.parametrize('rangers_failed', [False, True], ids=['nominal', 'rangers_failed'])
def test_no_frame_is_lost_on_a_healthy_link(rig, rangers_failed):
    s = run_traffic(rig, 3.0, rangers_failed=rangers_failed)
    assert s['tx_dropped'] == 0 and s['usb_lost'] == 0, s
    assert s['usb_frames'] == s['frames_sent'] or s['frames_sent'] - s['usb_frames'] < 10, s
    assert s['usb_imu'] > 250 and s['usb_arming'] > 30 and s['usb_fault'] >= 3, s
    if rangers_failed:
        # H2: failed rangers no longer send a LIDAR frame every pass (1 ms here): the
        # sensor monitor sends HARDWARE_FAIL at the ranging rate (33 Hz).
        assert 50 < s['usb_lidar'] < 250, s
    # One send_now() per pass: an IMU frame reaches the host within the pass (the model's
    # passes are 1 ms), not after the 5 ms flush.
    assert s['imu_latency_p50_us'] < 2000, s


@pytest.mark.parametrize('rangers_failed', [False, True], ids=['nominal', 'rangers_failed'])
def test_the_protocol_1_transmit_path_loses_frames_in_the_same_model(rig, rangers_failed):
    s = run_traffic(rig, 3.0, '--tx-direct', rangers_failed=rangers_failed)
    assert s['tx_dropped'] > 0 and 0 < s['usb_lost'] <= s['tx_dropped'], s
    lost_arming = 1.0 - s['usb_arming'] / s['arming_frames']
    # H2: with the sensor monitor, failed rangers no longer flood the link with a LIDAR
    # frame every pass, so the protocol-1 path loses what it loses at nominal rates. The
    # model's passes follow the host's wall clock, so the share moves with the machine's
    # load (4.9-26 % of ARMING_STATE seen here): what holds is that some are lost.
    assert lost_arming > 0.0, (lost_arming, s)
    if not rangers_failed:
        assert s['imu_latency_p50_us'] > 3000, s  # the 5 ms flush timer


def test_a_changed_arming_state_is_resent_until_acknowledged(rig):
    acked = run_traffic(rig, 2.0)
    silent = rig('--nominal-sensors', link=SilentLink(handshake_params()))
    assert silent.pump(5.0, lambda: silent.link.up)
    silent.pump(0.3, thrusts=ZERO, armed=False)
    end = time.monotonic() + 2.0
    k = 0
    while time.monotonic() < end:
        silent.pump(0.25, thrusts=(0.5,) * 4, armed=k % 2 == 0)
        k += 1
    unacked = silent.stats()
    # Acknowledged: few resends; never acknowledged: one every 20 ms per pending report.
    # (The host's heartbeats acknowledge; a loaded machine sends fewer in 2 s: 10 seen.)
    assert unacked['resends'] > 60 and acked['acks'] >= 5, (acked, unacked)
    assert acked['resends'] < unacked['resends'] / 3, (acked, unacked)
