# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Bring-up sessions on the Teensy link: a props-off motor test, the ESC calibration.

The host side: build and check the request, repeat it at 10 Hz over a
:class:`~quadfloat_ros.bridge.link.Link`, report how it ended from BRINGUP_STATUS; the
firmware guards the session itself (``firmware/teensy/core/bringup.cpp``;
docs/teensy_protocol.md 3.4, 3.5).  No I/O; no rclpy, no pyserial.
"""

from __future__ import annotations

import math

from quadfloat_ros.bridge import protocol as p
from quadfloat_ros.bridge.clock import NS_PER_S
from quadfloat_ros.bridge.errors import BringupError
from quadfloat_ros.bridge.link import Link

__all__ = [
    'BringupError',
    'motor_test_request',
    'esc_calibration_request',
    'BringupSession',
    'FIRMWARE_LIMIT_N',
    'MAX_DURATION_S',
    'sensor_report',
]

FIRMWARE_LIMIT_N = 4.0  # qf::fw::BringupLimits::motor_test_max_mn
MAX_DURATION_S = 5.0  # qf::fw::BringupLimits::motor_test_max_us
REPEAT_S = 0.1  # the request's repeat (the firmware stops 0.3 s after the last)
START_TIMEOUT_S = 3.0  # link up and the Teensy's answer, or give up
ESC_READY_TIMEOUT_S = 10.0  # a motor test waits this long for ESC_NOT_READY to clear


def motor_test_request(
    motor: int,
    duration_s: float,
    limit_n: float,
    pulse_us: int | None = None,
    thrust_n: float | None = None,
) -> p.MotorTest:
    """A MOTOR_TEST for one motor, checked against the firmware's own rules.

    :raises BringupError: a motor not 1..4, neither or both of pulse and thrust, a pulse
        outside 1000..2000 µs, a thrust above ``limit_n``, a limit above the firmware's
        4 N, or a duration not in (0, 5] s.
    """
    if motor not in (1, 2, 3, 4):
        raise BringupError(f'motor {motor}: must be 1, 2, 3 or 4 (README numbering)')
    if (pulse_us is None) == (thrust_n is None):
        raise BringupError('give either a pulse (us) or a thrust (N), not both or neither')
    if not (math.isfinite(duration_s) and 0.0 < duration_s <= MAX_DURATION_S):
        raise BringupError(f'duration {duration_s} s: must be in (0, {MAX_DURATION_S}] s')
    if not (math.isfinite(limit_n) and 0.0 < limit_n <= FIRMWARE_LIMIT_N):
        raise BringupError(
            f'props-off limit {limit_n} N: must be in (0, {FIRMWARE_LIMIT_N}] N '
            '(the firmware refuses more)'
        )
    limit_mn = round(limit_n * 1000)
    if thrust_n is not None:
        if not (math.isfinite(thrust_n) and 0.0 <= thrust_n <= limit_n):
            raise BringupError(f'thrust {thrust_n} N: must be in [0, {limit_n}] N (the limit)')
        by_thrust, value = True, round(thrust_n * 1000)
    else:
        assert pulse_us is not None
        if not 1000 <= pulse_us <= 2000:
            raise BringupError(f'pulse {pulse_us} us: must be in 1000..2000 us')
        by_thrust, value = False, int(pulse_us)
    return p.MotorTest(
        motor, by_thrust, value, round(duration_s * 1000), limit_mn, p.BRINGUP_CONFIRM
    )


def esc_calibration_request(stage: int) -> p.EscCalibration:
    """Stage 1: every ESC at its maximum pulse; 2: at the stop pulse; 0: abort."""
    if stage not in (0, 1, 2):
        raise BringupError(f'ESC calibration stage {stage}: must be 0, 1 or 2')
    return p.EscCalibration(stage, p.BRINGUP_CONFIRM)


class BringupSession:
    """Drives one request over a link until the Teensy says how it ended.

    Call :meth:`start`, then :meth:`step` with the bytes read and the time until
    :attr:`finished`; write what each returns.  :meth:`request` changes what is repeated
    (the ESC calibration's next stage); :meth:`stop` sends the stop request.
    """

    def __init__(self, link: Link, request: p.MotorTest | p.EscCalibration) -> None:
        self.link = link
        self._request: p.MotorTest | p.EscCalibration = request
        self._next_ns = 0
        self._started_ns = 0
        self._seen_running = False
        self.finished = False
        self.result: int | None = None
        self.error: str | None = None
        self.statuses: list[p.BringupStatus] = []

    def start(self, now_ns: int) -> bytes:
        self._started_ns = now_ns
        return self.link.open(now_ns)

    def request(self, request: p.MotorTest | p.EscCalibration, now_ns: int) -> None:
        """Repeat ``request`` from now on (sent at the next :meth:`step`)."""
        self._request = request
        self._seen_running = False
        self._next_ns = now_ns

    def stop(self) -> bytes:
        """The stop request (motor 0 / stage 0), to send a few times when quitting."""
        if isinstance(self._request, p.MotorTest):
            stop: p.MotorTest | p.EscCalibration = p.MotorTest(0, False, 0, 0, 0, 0)
        else:
            stop = p.EscCalibration(0, 0)
        return self.link.send(stop)

    def step(self, chunk: bytes, now_ns: int) -> bytes:
        """Feed what was read; return what to write (HELLO, heartbeats, the request)."""
        self.link.receive(chunk, now_ns)
        out = self.link.poll(now_ns)
        status = self.link.teensy_bringup
        if status is not None and (not self.statuses or status != self.statuses[-1]):
            self.statuses.append(status)
            if status.result == p.BringupResult.RUNNING:
                self._seen_running = True
            elif self._seen_running or status.result not in (
                p.BringupResult.DONE,
                p.BringupResult.RUNNING,
            ):
                self._finish(status.result)
        if self.finished:
            return out
        if not self.link.up:
            if now_ns - self._started_ns > START_TIMEOUT_S * NS_PER_S:
                self.error = f'no link to the Teensy after {START_TIMEOUT_S} s'
                self.finished = True
            return out
        if isinstance(self._request, p.MotorTest) and not self._esc_ready():
            # The firmware refuses a motor test until its ESCs have power and finished
            # their start-up: wait for that (the ESC calibration needs no ready ESC).
            if now_ns - self._started_ns > ESC_READY_TIMEOUT_S * NS_PER_S:
                self.error = f'the ESCs are not ready after {ESC_READY_TIMEOUT_S} s (ESC power?)'
                self.finished = True
            return out
        if now_ns >= self._next_ns:
            self._next_ns = now_ns + int(REPEAT_S * NS_PER_S)
            out += self.link.send(self._request)
        return out

    def _esc_ready(self) -> bool:
        fault = self.link.teensy_fault
        return fault is not None and not fault.flags & p.FaultFlag.ESC_NOT_READY

    def _finish(self, result: int) -> None:
        self.result = result
        self.finished = True


def _calib(byte: int) -> str:
    return f'sys {(byte >> 6) & 3} gyr {(byte >> 4) & 3} acc {(byte >> 2) & 3} mag {byte & 3}'


def sensor_report(
    status: p.SensorStatus | None, fault: p.Fault | None, calibration: int | None
) -> list[str]:
    """Lines saying what the Teensy's last SENSOR_STATUS, FAULT and IMU sample say."""
    if status is None:
        return ['no SENSOR_STATUS from the Teensy (firmware without sensor health?)']
    lines = []
    for name, h in zip(p.SENSOR_NAMES, status.sensors, strict=True):
        state = p.SensorState(h.state).name.lower() if h.state <= 2 else str(h.state)
        cause = p.SensorCause(h.cause).name.lower() if h.cause <= 11 else str(h.cause)
        extra = '' if h.cause == 0 else f', last cause {cause}'
        lines.append(f'{name}: {state} ({h.errors} read errors, {h.starts} starts{extra})')
    fusion = p.FusionMode(status.fusion).name if status.fusion <= 1 else str(status.fusion)
    store = (
        p.CalibrationStore(status.calibration).name.lower()
        if status.calibration <= 2
        else str(status.calibration)
    )
    lines.append(
        f'i2c {status.i2c_khz} kHz; loop: longest pass {status.loop_max_us} us in the last '
        f'second, {status.loop_overruns} over budget since boot'
    )
    imu = 'no IMU sample' if calibration is None else _calib(calibration)
    lines.append(f'BNO055 {fusion}: calibration {imu}; offsets in EEPROM: {store}')
    if fault is not None:
        names = [f.name.lower() for f in p.FaultFlag if fault.flags & f and f.name] or ['none']
        lines.append(f'fault flags: {", ".join(names)}')
    return lines
