# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""A Teensy without hardware: the host-compiled firmware wired to the plant model.

:class:`Emulator` runs the firmware's own logic on a pseudo-terminal that the bridge
opens as it would ``/dev/ttyACM0``, with the plant model (same models and seeds as the
``plant`` node) as its sensors and ESCs; docs/bridge.md, Hardware in the loop.  Pure
Python (``os.openpty``, ``subprocess``, threads); no rclpy, no pyserial.
"""

from __future__ import annotations

from collections.abc import Sequence
import hashlib
import math
import os
from pathlib import Path
import shutil
import subprocess
import threading
import time
import tty
from typing import IO, Any

import numpy as np

from quadfloat_ros.bridge import protocol as p
from quadfloat_ros.bridge.errors import FirmwareBuildError
from quadfloat_ros.bridge.firmware_build import FIRMWARE_DIR, firmware_id
from quadfloat_ros.model.dynamics import PlantModel
from quadfloat_ros.model.environment import Environment
from quadfloat_ros.model.mixer import Mixer
from quadfloat_ros.model.sensors import ImuModel, LidarModel
from quadfloat_ros.params import Config
from quadfloat_ros.sim.schedule import LidarSchedule
from quadfloat_ros.sim.simulator import Simulator

__all__ = [
    'FirmwareBuildError',
    'build_firmware',
    'firmware_command',
    'open_pty',
    'Emulator',
]

SOURCES = (
    'host/teensy_host.cpp',
    'core/firmware.cpp',
    'core/sensors.cpp',  # H2
    'core/bringup.cpp',  # H2
    'core/led.cpp',  # H2
    'protocol/protocol.cpp',
)
HEADERS = (
    'core/firmware.hpp',
    'core/sensors.hpp',  # H2
    'core/bringup.hpp',  # H2
    'core/led.hpp',  # H2
    'protocol/protocol.hpp',
)
# The calibration byte of a fully calibrated BNO055 (sys, gyr, acc, mag all 3).
CALIBRATED = 0xFF


def build_firmware(cache_dir: Path | None = None, compiler: str = 'g++') -> Path:
    """Compile the host firmware once per source version; return the executable.

    :param cache_dir: where the executable goes (default ``$XDG_CACHE_HOME/quadfloat`` or
        ``~/.cache/quadfloat``); named by a hash of the sources, so an edit rebuilds.
    :raises FirmwareBuildError: no compiler, missing sources, or a compile error.
    """
    cxx = shutil.which(compiler)
    if cxx is None:
        raise FirmwareBuildError(
            f'{compiler} not found: the firmware logic (firmware/teensy/core, C++ only) '
            'cannot be built for the host; install it (e.g. apt-get install g++)'
        )
    files = [FIRMWARE_DIR / f for f in SOURCES + HEADERS]
    missing = [str(f) for f in files if not f.is_file()]
    if missing:
        raise FirmwareBuildError(f'firmware source missing: {missing[0]}')
    fw_id = firmware_id()
    digest = hashlib.sha256(b''.join(f.read_bytes() for f in files)).hexdigest()[:16]
    base = cache_dir or Path(os.environ.get('XDG_CACHE_HOME', Path.home() / '.cache'))
    out_dir = Path(base) / 'quadfloat' if cache_dir is None else Path(cache_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    exe = out_dir / f'teensy_host-{digest}'
    if exe.is_file():
        return exe
    tmp = exe.with_suffix(f'.{os.getpid()}.tmp')
    cmd = [
        cxx,
        '-std=c++17',
        '-O2',
        '-Wall',
        '-Wextra',
        '-Werror',
        f'-DQF_FIRMWARE_ID=0x{fw_id:08x}u',
        '-I',
        str(FIRMWARE_DIR / 'protocol'),
        '-I',
        str(FIRMWARE_DIR / 'core'),
        *[str(FIRMWARE_DIR / s) for s in SOURCES],
        '-o',
        str(tmp),
    ]
    result = subprocess.run(cmd, capture_output=True, text=True)
    if result.returncode != 0:
        raise FirmwareBuildError(f'g++ failed: {result.stderr.strip()[:2000]}')
    tmp.replace(exe)  # atomic: a concurrent build never runs half a file
    return exe


def firmware_command() -> tuple[list[str], str]:
    """The command of the emulated Teensy and what it is.

    The firmware's rules live once, in C++ (``firmware/teensy/core``): there is no
    stand-in without g++.

    :raises FirmwareBuildError: g++ is missing or the build failed (the message says
        which).
    """
    return [str(build_firmware())], 'the firmware logic built with g++'


def open_pty() -> tuple[int, int, str]:
    """A raw pseudo-terminal: ``(master fd, slave fd, slave path)``.

    Raw (no echo, no CR/LF translation, no signals): a serial line carries bytes.
    """
    master, slave = os.openpty()
    tty.setraw(slave)
    return master, slave, os.ttyname(slave)


class Emulator:
    """The host firmware on a pty, its sensors and ESCs closed through the plant model.

    :param config: the validated configuration (vehicle, environment, sensors, plant).
    :param executable: the host firmware, or a command (default: :func:`firmware_command`).
    :param command_timeout_s: the firmware's command watchdog.
    :param clock_drift_ppm: the emulated crystal's error (the bridge's clock map sees it).
    :param clock_start_us: ``micros()`` at boot (e.g. near the 2^32 wrap).
    :param esc_arming_s: the ESCs' start-up after their power appeared (the firmware
        refuses to arm until then; 3 s as the real ESCs, less in tests).
    :param battery_v: the battery voltage the divider reads at boot.
    """

    def __init__(
        self,
        config: Config,
        executable: Path | Sequence[str] | None = None,
        *,
        command_timeout_s: float = 0.1,
        clock_drift_ppm: float = 0.0,
        clock_start_us: int = 0,
        esc_arming_s: float = 3.0,
        battery_v: float = 16.0,
    ) -> None:
        self.config = config
        if executable is None:
            self._cmd = firmware_command()[0]
        elif isinstance(executable, (str, Path)):
            self._cmd = [str(executable)]
        else:
            self._cmd = list(executable)
        self._fw_args = [
            '--command-timeout-ms',
            f'{command_timeout_s * 1000.0:g}',
            '--clock-drift-ppm',
            f'{clock_drift_ppm:g}',
            '--clock-start-us',
            str(int(clock_start_us) % (1 << 32)),
            '--esc-arming-ms',
            f'{esc_arming_s * 1000.0:g}',
            '--battery-v',
            f'{battery_v:g}',
        ]
        plant = config.plant
        self._model = PlantModel(config.vehicle, config.environment)
        env = Environment(config.environment)
        start = env.start_pose()
        # The ESCs hold their last pulse: the plant's own command timeout must not act.
        self._sim = Simulator(
            self._model,
            Mixer(config.vehicle),
            list(self._model.initial_state(x_m=start.x_m, y_m=start.y_m, yaw_rad=start.yaw_rad)),
            control_rate_hz=plant.control_rate_hz,
            physics_rate_hz=plant.physics_rate_hz,
            command_timeout_s=math.inf,
        )
        self._imu = ImuModel(config.imu, seed=plant.seed)
        self._lidar = LidarModel(config.lidar, env, seed=plant.seed + 1)
        self._schedule = LidarSchedule(plant.control_rate_hz, config.lidar.rate_hz)
        self.master, self.slave, self.device = open_pty()
        self._proc: subprocess.Popen[str] | None = None
        self._lock = threading.Lock()
        self._thrusts: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
        # (wall s since start, pulses µs, thrusts N, armed) of each ESC change.
        self.esc_events: list[tuple[float, tuple[int, ...], tuple[float, ...], bool]] = []
        self.boots: list[float] = []
        # The reset cause (protocol ResetCause) of each boot, in order.
        self.boot_causes: list[int] = []
        self._fw_stats: dict[str, int] = {}
        self._stop = threading.Event()
        self._threads: list[threading.Thread] = []
        self._t0 = 0.0
        self.ticks = 0
        self.late_ticks = 0
        #: The CALIB_STAT byte the emulated BNO055 reports (a test may change it).
        self.calibration = CALIBRATED
        # Wall time (ns) at which each IMU sample went to the firmware: its sample time.
        self.imu_written_ns: list[int] = []
        # Ground truth at each tick: t, x, y, yaw, roll, pitch.
        self.trajectory: list[tuple[float, ...]] = []

    # ------------------------------------------------------------------ life cycle
    def start(self) -> Emulator:
        """Start the firmware and the plant thread (returns at once)."""
        self._proc = subprocess.Popen(
            [*self._cmd, '--fd', str(self.master), *self._fw_args],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
            bufsize=1,
            pass_fds=(self.master,),
        )
        self._t0 = time.monotonic()
        for target in (self._read_firmware, self._run_plant):
            t = threading.Thread(target=target, name=f'emulator-{target.__name__}', daemon=True)
            t.start()
            self._threads.append(t)
        return self

    def reset_firmware(self) -> None:
        """Reboot the firmware (sequence 0, clock near 0, disarmed): a Teensy reset."""
        self._write('reset\n')

    def fail_imu(self) -> None:
        """The BNO055 stops answering for one sample."""
        self._write('imu_fail\n')

    def hang(self, ms: float) -> None:
        """The firmware's next loop pass hangs for ``ms`` (its watchdog fires at 200 ms)."""
        self._write(f'hang {ms:g}\n')

    def fault(self) -> None:
        """A HardFault in the next pass: the handler stops the ESCs, the watchdog resets."""
        self._write('fault\n')

    def set_battery(self, volts: float) -> None:
        """The battery divider now reads ``volts`` (0: the ESCs lose their power)."""
        self._write(f'battery {volts:g}\n')

    @property
    def alive(self) -> bool:
        """Whether the firmware process runs."""
        return self._proc is not None and self._proc.poll() is None

    def stop(self, timeout_s: float = 5.0) -> dict[str, Any]:
        """Stop the plant and the firmware; return the ground truth and the counters."""
        self._stop.set()
        for t in self._threads:
            if t.name.endswith('_run_plant'):
                t.join(timeout_s)
        if self._proc is not None:
            self._write('quit\n')
            try:
                self._proc.wait(timeout_s)
            except subprocess.TimeoutExpired:
                self._proc.kill()
                self._proc.wait()
        for t in self._threads:
            t.join(timeout_s)
        for fd in (self.master, self.slave):
            try:
                os.close(fd)
            except OSError:
                pass
        return self.stats()

    def __enter__(self) -> Emulator:
        return self.start()

    def __exit__(self, *_exc: object) -> None:
        self.stop()

    # ------------------------------------------------------------------ state
    @property
    def thrusts_n(self) -> tuple[float, float, float, float]:
        """The thrusts the ESCs produce now (motor_1 .. motor_4)."""
        with self._lock:
            return self._thrusts

    @property
    def state(self) -> np.ndarray:
        """The plant state now (a copy)."""
        with self._lock:
            return np.array(self._sim.state)

    @property
    def sim_time_s(self) -> float:
        """Plant time (s since the start)."""
        with self._lock:
            return self._sim.t_ns / 1e9

    def stats(self) -> dict[str, Any]:
        """Ground truth and counters (what ``--stats FILE`` writes)."""
        with self._lock:
            state = [float(v) for v in self._sim.state]
            events = list(self.esc_events)
        return {
            'device': self.device,
            'sim_time_s': self._sim.t_ns / 1e9,
            'ticks': self.ticks,
            'late_ticks': self.late_ticks,
            'final_state': state,
            'boots': len(self.boots),
            'esc_events': len(events),
            'last_esc': None
            if not events
            else {'t_s': events[-1][0], 'pulse_us': list(events[-1][1]), 'armed': events[-1][3]},
            'max_thrust_n': max((max(e[2]) for e in events), default=0.0),
            'firmware': dict(self._fw_stats),
        }

    # ------------------------------------------------------------------ threads
    def _write(self, line: str) -> None:
        proc = self._proc
        if proc is None or proc.stdin is None or proc.poll() is not None:
            return
        try:
            with self._lock:
                proc.stdin.write(line)
                proc.stdin.flush()
        except (BrokenPipeError, ValueError, OSError):
            pass

    def _read_firmware(self) -> None:
        assert self._proc is not None and self._proc.stdout is not None
        out: IO[str] = self._proc.stdout
        for line in out:
            words = line.split()
            if not words:
                continue
            now = time.monotonic() - self._t0
            if words[0] == 'esc' and len(words) == 11:
                pulses = tuple(int(w) for w in words[2:6])
                thrusts = tuple(float(w) for w in words[6:10])
                with self._lock:
                    self._thrusts = (thrusts[0], thrusts[1], thrusts[2], thrusts[3])
                    self.esc_events.append((now, pulses, thrusts, words[10] == '1'))
            elif words[0] == 'boot':
                self.boots.append(now)
                self.boot_causes.append(int(words[2]) if len(words) > 2 else 0)
            elif words[0] == 'stats':
                self._fw_stats = {
                    k: int(v) for k, v in (w.split('=', 1) for w in words[1:] if '=' in w)
                }

    def _samples(self) -> str:
        """The sensor lines of the tick now (IMU always, LiDAR when scheduled)."""
        sim = self._sim
        # Arrays where the model's hints say sequences (they take both).
        state: Any = sim.state
        wrench: Any = sim.wrench
        s = self._imu.sample(
            state,
            self._model.specific_force_body(state, wrench),
            self._model.body_rates(state),
        )
        qx, qy, qz, qw = (float(v) for v in s.orientation)
        g = [float(v) for v in s.angular_velocity]
        a = [float(v) for v in s.linear_acceleration]
        lines = (
            f'imu {qw:.9f} {qx:.9f} {qy:.9f} {qz:.9f} {g[0]:.9f} {g[1]:.9f} {g[2]:.9f} '
            f'{a[0]:.6f} {a[1]:.6f} {a[2]:.6f} {self.calibration}\n'
        )
        if self._schedule.is_sample(sim.t_ns):
            front, left = self._lidar.sample(state)
            lines += f'lidar {_range_field(front)} {_range_field(left)}\n'
        return lines

    def _run_plant(self) -> None:
        tick_s = self._sim.tick_ns / 1e9
        next_t = time.monotonic()
        while not self._stop.is_set():
            with self._lock:
                thrusts = self._thrusts
                self._sim.command(thrusts, self._sim.t_ns)
                self._sim.advance()
                lines = self._samples()
                st = self._sim.state
                self.trajectory.append(
                    (
                        self._sim.t_ns / 1e9,
                        float(st[0]),
                        float(st[1]),
                        float(st[5]),
                        float(st[3]),
                        float(st[4]),
                    )
                )
                self.ticks += 1
            self._write(lines)
            self.imu_written_ns.append(time.time_ns())
            if len(self.imu_written_ns) > 100000:
                del self.imu_written_ns[:50000]
            next_t += tick_s
            delay = next_t - time.monotonic()
            if delay > 0:
                self._stop.wait(delay)
            else:
                self.late_ticks += 1
                if delay < -10 * tick_s:
                    next_t = time.monotonic()  # far behind (a stall): do not race to catch up


def _range_field(range_m: float) -> str:
    """``RANGE_M STATUS`` of a modelled reading (REP 117 infinities as VL53L0X statuses)."""
    if math.isfinite(range_m):
        return f'{range_m:.4f} {int(p.RangeStatus.VALID)}'
    if range_m > 0:
        return f'0 {int(p.RangeStatus.PHASE_FAIL)}'
    if range_m < 0:
        return f'0 {int(p.RangeStatus.MIN_RANGE_FAIL)}'
    return f'0 {int(p.RangeStatus.SIGNAL_FAIL)}'


def summary(stats: dict[str, Any], keys: Sequence[str] = ('sim_time_s', 'ticks', 'boots')) -> str:
    """One line of the emulator's stats."""
    return ', '.join(f'{k} {stats[k]}' for k in keys if k in stats)
