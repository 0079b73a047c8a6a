# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The thrust curve: thrust-stand readings -> a monotonic table -> the Teensy.

The firmware maps thrust to ESC pulse with an 11-point table sent at every handshake
(docs/teensy_protocol.md 3.3); this module fits it to a thrust-stand CSV and writes it
into the configuration, keeping the file's comments.  The fit is scipy's
``isotonic_regression``, the resampling numpy's ``interp``; ours are the CSV columns and
the table rules (the firmware's).  No rclpy.
"""

from __future__ import annotations

from collections.abc import Sequence
import csv
from dataclasses import dataclass
from pathlib import Path
import re
import struct
import zlib

import numpy as np
from scipy.optimize import isotonic_regression

from quadfloat_ros.bridge import protocol as p
from quadfloat_ros.bridge.errors import CurveError

__all__ = [
    'CurveError',
    'CurveFit',
    'read_stand_csv',
    'fit_thrust_curve',
    'curve_message',
    'sensor_config_message',
    'write_curve',
]

STOP_US = 1000  # qf::fw::kEscStopUs
MAX_US = 2000  # qf::fw::kEscMaxUs
MIN_STEP_N = 0.001  # 1 mN: the wire's thrust LSB
GRAM_FORCE_N = 9.80665e-3  # a thrust stand's gram reading, in N
FUSION = {'ndof': p.FusionMode.NDOF, 'imuplus': p.FusionMode.IMUPLUS}


@dataclass(frozen=True)
class CurveFit:
    """A fitted table and how well it matches the readings."""

    pulse_us: tuple[int, ...]
    thrust_n: tuple[float, ...]
    rms_n: float  # of the table (interpolated) against every reading
    readings: int


def read_stand_csv(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """The (pulse µs, thrust N) readings of a thrust-stand CSV.

    Columns: ``pulse_us`` and ``thrust_n`` (or ``thrust_g``, grams-force, as most stands
    show); other columns are ignored; repeated pulses are fine (they are averaged).

    :raises CurveError: a missing column or a value that is not a number.
    """
    with Path(path).open(newline='') as f:
        reader = csv.DictReader(f)
        cols = set(reader.fieldnames or ())
        if 'pulse_us' not in cols or not cols & {'thrust_n', 'thrust_g'}:
            raise CurveError(
                f'{path}: needs a pulse_us column and a thrust_n or thrust_g column '
                f'(has: {", ".join(sorted(cols)) or "none"})'
            )
        scale, col = (1.0, 'thrust_n') if 'thrust_n' in cols else (GRAM_FORCE_N, 'thrust_g')
        pulses, thrusts = [], []
        for line, row in enumerate(reader, start=2):
            try:
                pulses.append(float(row['pulse_us']))
                thrusts.append(float(row[col]) * scale)
            except (TypeError, ValueError) as exc:
                raise CurveError(f'{path}:{line}: not a number ({exc})') from None
    return np.asarray(pulses), np.asarray(thrusts)


def fit_thrust_curve(
    pulse_us: Sequence[float] | np.ndarray,
    thrust_n: Sequence[float] | np.ndarray,
    points: int = p.CURVE_POINTS,
) -> CurveFit:
    """The monotonic table of ``points`` pulses from 1000 µs to the highest measured.

    Thrust is fitted non-decreasing in pulse (isotonic regression over the readings,
    repeated pulses weighted by their count), resampled at evenly spaced pulses, 0 N at
    1000 µs (the stop pulse), then lifted to increase by 1 mN at least (an ESC's dead
    band reads 0 N over several points).  The table ends at the highest pulse measured:
    the firmware clamps above it, so no thrust is ever extrapolated.

    :raises CurveError: non-finite values, pulses outside 1000..2000 µs, fewer distinct
        pulses than table points, or a top reading below 1500 µs.
    """
    u = np.asarray(pulse_us, dtype=float)
    t = np.asarray(thrust_n, dtype=float)
    if u.shape != t.shape or u.ndim != 1 or u.size == 0:
        raise CurveError(f'{u.size} pulses and {t.size} thrusts: one thrust per pulse needed')
    if not (np.all(np.isfinite(u)) and np.all(np.isfinite(t))):
        raise CurveError('a pulse or thrust reading is not finite')
    if u.min() < STOP_US or u.max() > MAX_US:
        raise CurveError(
            f'pulses {u.min():.0f}..{u.max():.0f} us: the ESC range is {STOP_US}..{MAX_US} us'
        )
    levels, inverse, counts = np.unique(u, return_inverse=True, return_counts=True)
    if levels.size < points:
        raise CurveError(f'{levels.size} distinct pulses: at least {points} needed')
    if levels[-1] < 1500:
        raise CurveError(f'highest pulse {levels[-1]:.0f} us: measure up to 1500 us at least')
    means = np.bincount(inverse, weights=t) / counts
    fitted = isotonic_regression(means, weights=counts.astype(float), increasing=True).x
    table_u = np.rint(np.linspace(STOP_US, levels[-1], points)).astype(int)
    table_t = np.interp(table_u, levels, np.maximum(fitted, 0.0))
    table_t[0] = 0.0
    for i in range(1, points):
        table_t[i] = max(round(table_t[i], 3), table_t[i - 1] + MIN_STEP_N)
    table_t = np.round(table_t, 3)
    rms = float(np.sqrt(np.mean((np.interp(u, table_u, table_t) - t) ** 2)))
    return CurveFit(
        tuple(int(v) for v in table_u), tuple(float(v) for v in table_t), rms, int(u.size)
    )


def curve_message(pulse_us: Sequence[float], thrust_n: Sequence[float]) -> p.ThrustCurve:
    """The THRUST_CURVE frame of a configured table; its id is the CRC-32 of the table."""
    pulses = tuple(int(v) for v in pulse_us)
    body = struct.pack('<11H11d', *pulses, *(float(v) for v in thrust_n))
    return p.ThrustCurve(tuple(float(v) for v in thrust_n), pulses, zlib.crc32(body))


def sensor_config_message(imu_fusion: str) -> p.SensorConfig:
    """The SENSOR_CONFIG frame of ``teensy.imu_fusion`` (``ndof`` or ``imuplus``)."""
    return p.SensorConfig(FUSION[imu_fusion])


_LINE = r'^(?P<head>\s*{key}:\s*)\[[^\]\n]*\](?P<tail>[^\n]*)$'


def write_curve(config_path: Path, fit: CurveFit) -> None:
    """Replace the two thrust-curve lines of a configuration file (comments kept) and
    check the result loads; the file is untouched if it would not.

    :raises CurveError: the file has no ``thrust_curve_pulse_us`` / ``_thrust_n`` line,
        or the result does not validate (the configuration's own message).
    """
    from quadfloat_ros.params import load_config
    from quadfloat_ros.params.spec import ConfigError

    path = Path(config_path)
    text = path.read_text()
    for key, values in (
        ('thrust_curve_pulse_us', [f'{float(v):.1f}' for v in fit.pulse_us]),
        ('thrust_curve_thrust_n', [f'{v:.3f}' for v in fit.thrust_n]),  # mN: the wire's LSB
    ):
        line = f'[{", ".join(values)}]'

        def repl(m: re.Match[str], line: str = line) -> str:
            return f'{m["head"]}{line}{m["tail"]}'

        text, n = re.subn(_LINE.format(key=key), repl, text, flags=re.MULTILINE)
        if n != 1:
            raise CurveError(f'{path}: {n} lines "{key}: [...]" (one expected)')
    tmp = path.with_name(f'.{path.name}.new')
    tmp.write_text(text)
    try:
        load_config(tmp)
    except ConfigError as exc:
        tmp.unlink()
        raise CurveError(f'{path}: the fitted curve does not validate: {exc}') from None
    tmp.replace(path)
