# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Configuration sections around the loop: ``diagnostics``, ``view``, ``teensy``, ``frames``.

How each node reports its health, the live Foxglove view, the Teensy link and the frame ids;
see :mod:`quadfloat_ros.params.spec` for how a field is declared and checked.  This module
does not import rclpy.
"""

from __future__ import annotations

from dataclasses import dataclass
import itertools
import re

from quadfloat_ros.params.spec import ConfigError, param, require

__all__ = ['DiagnosticsParams', 'ViewParams', 'TeensyParams', 'FramesParams']


@dataclass(frozen=True, kw_only=True)
class DiagnosticsParams:
    """What every node publishes on ``/diagnostics`` and when its entry turns WARN or ERROR.

    ``quadfloat_ros.safety.health`` applies them; ``docs/supervisor.md`` lists the keys.
    """

    period_s: float = param(
        1.0,
        unit='s',
        min=0.05,
        doc='wall time between two DiagnosticArray messages of a node (not sim time: '
        'a lockstep run is faster than real time)',
    )
    window_s: float = param(
        1.0,
        unit='s',
        min=0.0,
        min_exclusive=True,
        doc='sim time over which rates and fault rates are measured',
    )
    rate_warn_fraction: float = param(
        0.9,
        unit='-',
        min=0.0,
        max=1.0,
        doc='a topic at or below this fraction of its expected rate: WARN',
    )
    rate_error_fraction: float = param(
        0.5,
        unit='-',
        min=0.0,
        max=1.0,
        doc='a topic at or below this fraction of its expected rate: ERROR',
    )
    fault_warn_per_s: float = param(
        1.0,
        unit='1/s',
        min=0.0,
        doc='faults (deadline misses, rejected or clamped commands, estimator '
        'rejections) at or above this rate over the window: WARN',
    )
    fault_error_per_s: float = param(
        10.0,
        unit='1/s',
        min=0.0,
        doc='faults at or above this rate over the window: ERROR',
    )

    def __post_init__(self) -> None:
        require(
            self.rate_error_fraction <= self.rate_warn_fraction,
            'diagnostics.rate_error_fraction',
            self.rate_error_fraction,
            f'must not exceed diagnostics.rate_warn_fraction = {self.rate_warn_fraction}',
        )
        require(
            self.fault_error_per_s >= self.fault_warn_per_s,
            'diagnostics.fault_error_per_s',
            self.fault_error_per_s,
            f'must not be below diagnostics.fault_warn_per_s = {self.fault_warn_per_s}',
        )


@dataclass(frozen=True, kw_only=True)
class ViewParams:
    """The live Foxglove view (``quadfloat view``, docs/view.md)."""

    host: str = param(
        '127.0.0.1',
        unit='-',
        doc='address the WebSocket server listens on (127.0.0.1: this machine only; '
        '0.0.0.0: every interface)',
    )
    port: int = param(
        8765, unit='-', min=0, max=65535, doc='TCP port of the server (0: any free port)'
    )
    scene_rate_hz: float = param(
        20.0,
        unit='Hz',
        min=0.0,
        min_exclusive=True,
        doc='wall-clock rate of the 3D scene and transforms sent to a client',
    )
    thrust_arrow_m_per_n: float = param(
        0.1, unit='m/N', min=0.0, min_exclusive=True, doc='length of a thrust arrow per N'
    )
    max_rate_hz: float = param(
        50.0,
        unit='Hz',
        min=0.0,
        doc="wall-clock rate above which a topic's messages are not all forwarded to the "
        'clients (a lockstep graph runs several times faster than real time; the bag has '
        'them all); 0: forward every message',
    )


@dataclass(frozen=True, kw_only=True)
class TeensyParams:
    """The Teensy serial bridge (``teensy_bridge``, docs/teensy_protocol.md)."""

    port: str = param(
        '/dev/ttyACM0',
        unit='-',
        doc="the Teensy's serial device (a stable /dev/serial/by-id/... path is best)",
    )
    baud: int = param(
        115200,
        unit='baud',
        min=1200,
        max=4000000,
        doc="line rate (the Teensy 3.6's USB serial ignores it; a UART would not)",
    )
    link_timeout_s: float = param(
        0.3,
        unit='s',
        min=0.0,
        min_exclusive=True,
        doc='no valid frame for this long: link down, nothing published',
    )
    heartbeat_period_s: float = param(
        0.1, unit='s', min=0.0, min_exclusive=True, doc="period of the host's HEARTBEAT"
    )
    hello_period_s: float = param(
        1.0, unit='s', min=0.0, min_exclusive=True, doc='HELLO repeat while waiting for the Teensy'
    )
    reconnect_period_s: float = param(
        0.5, unit='s', min=0.0, min_exclusive=True, doc='retry of a port that is gone'
    )
    handshake_timeout_s: float = param(
        3.0,
        unit='s',
        min=0.0,
        min_exclusive=True,
        doc="configure: the Teensy's HELLO must come within this (it repeats it at 1 Hz)",
    )
    clock_window_s: float = param(
        20.0,
        unit='s',
        min=1.0,
        doc='Teensy time the clock offset/drift fit looks back over',
    )
    clock_bin_s: float = param(
        0.5,
        unit='s',
        min=0.01,
        doc='bin of which the least-delayed sample enters the clock fit',
    )
    # ---- H2: sent to the Teensy at the handshake (THRUST_CURVE, SENSOR_CONFIG) ----
    thrust_curve_pulse_us: tuple[float, ...] = param(
        [1000.0, 1100.0, 1200.0, 1300.0, 1400.0, 1500.0, 1600.0, 1700.0, 1800.0, 1900.0, 2000.0],
        unit='us',
        min=1000.0,
        max=2000.0,
        length=11,
        doc='ESC pulse of each thrust-curve point: whole us, strictly increasing from 1000 '
        '(stop); from `quadfloat teensy fit-curve` (docs/teensy_protocol.md 3.3)',
    )
    thrust_curve_thrust_n: tuple[float, ...] = param(
        [0.0, 0.08, 0.32, 0.72, 1.28, 2.0, 2.88, 3.92, 5.12, 6.48, 8.0],
        unit='N',
        min=0.0,
        max=65.535,
        length=11,
        doc='static thrust of one motor at each pulse above: strictly increasing from 0; '
        'the default is the model T = 8 N x^2 (x the throttle), not a measurement',
    )
    imu_fusion: str = param(
        'ndof',
        unit='-',
        choices=('ndof', 'imuplus'),
        doc='BNO055 fusion mode the Teensy is told to use: ndof (with the magnetometer) or '
        'imuplus (gyro + accelerometer: no magnetometer near ESC currents and steel)',
    )

    def __post_init__(self) -> None:
        pulses, thrusts = self.thrust_curve_pulse_us, self.thrust_curve_thrust_n
        key = 'teensy.thrust_curve_pulse_us'
        require(all(u == int(u) for u in pulses), key, pulses, 'must be whole microseconds')
        require(pulses[0] == 1000.0, key, pulses, 'must start at 1000 us (the stop pulse)')
        require(
            all(b > a for a, b in itertools.pairwise(pulses)),
            key,
            pulses,
            'must increase strictly',
        )
        key = 'teensy.thrust_curve_thrust_n'
        require(thrusts[0] == 0.0, key, thrusts, 'must start at 0 N (the stop pulse)')
        # 1 mN apart at least: the wire's resolution (mN), so the firmware sees them
        # increase (compared in whole mN, as the firmware does).
        mn = [round(v * 1000.0) for v in thrusts]
        rising = all(b > a for a, b in itertools.pairwise(mn))
        require(rising, key, thrusts, 'must increase strictly, by 1 mN at least between points')

    # ---- end H2 ----


@dataclass(frozen=True, kw_only=True)
class FramesParams:
    """The frame ids of the graph (REP 105 names, ``quadfloat_ros.model.frames``)."""

    prefix: str = param(
        '',
        unit='-',
        doc="prefix of every frame id the node writes and of its transforms (e.g. 'qf1/'; "
        "quadfloat sim --namespace /qf1 sets 'qf1/'), so two vehicles never share a frame",
    )

    def __post_init__(self) -> None:
        # The rule of model.frames.check_prefix (imported there, which imports this).
        if not re.fullmatch(r'([A-Za-z0-9_]+/)*', self.prefix):
            raise ConfigError(
                f'frames.prefix = {self.prefix!r}: must be empty or names of letters, digits '
                "and '_', each followed by '/' (e.g. 'qf1/'), without a leading '/'"
            )
