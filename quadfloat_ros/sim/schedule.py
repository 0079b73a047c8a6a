# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The time grid: integer-nanosecond stamps, the control tick and the LiDAR schedule.

Stamps are integer nanoseconds, so a command matches the exact sample it answers;
:func:`period_ns` is the tick, and the LiDAR pair is sampled at the first tick at or after
each due time.  The plant, the lockstep controller and the pure closed loop share this
schedule (docs/lockstep.md).
"""

from __future__ import annotations

import bisect

__all__ = ['NS_PER_S', 'period_ns', 'LidarSchedule', 'lidar_tick_indices']

#: Nanoseconds per second: stamps are integer ns.
NS_PER_S = 1_000_000_000


def period_ns(rate_hz: float) -> int:
    """Return the period of a rate on the nanosecond grid, ``round(1e9 / rate_hz)``.

    :param rate_hz: the rate (> 0).
    :return: the period in ns.
    :raises ValueError: on a rate that is not > 0.
    """
    if not rate_hz > 0:
        raise ValueError(f'rate {rate_hz} Hz: must be > 0')
    return int(round(NS_PER_S / rate_hz))


class LidarSchedule:
    """Sample stamps of a LiDAR at ``lidar_rate_hz`` on a ``control_rate_hz`` tick grid."""

    def __init__(self, control_rate_hz: float, lidar_rate_hz: float) -> None:
        if not (control_rate_hz > 0 and lidar_rate_hz > 0):
            raise ValueError(
                f'rates must be > 0: control {control_rate_hz} Hz, lidar {lidar_rate_hz} Hz'
            )
        self.tick_ns = period_ns(control_rate_hz)
        self.period_ns = period_ns(lidar_rate_hz)
        self._samples: list[int] = []
        self._next_tick = 0
        self._due = 0

    def _extend_to(self, t_ns: int) -> None:
        while self._next_tick * self.tick_ns <= t_ns:
            stamp = self._next_tick * self.tick_ns
            if stamp >= self._due:
                self._samples.append(stamp)
                self._due += self.period_ns
            self._next_tick += 1

    def is_sample(self, t_ns: int) -> bool:
        """True when the tick at ``t_ns`` samples the LiDAR."""
        self._extend_to(t_ns)
        i = bisect.bisect_left(self._samples, t_ns)
        return i < len(self._samples) and self._samples[i] == t_ns

    def latest_before(self, t_ns: int) -> int | None:
        """Stamp of the newest LiDAR sample strictly before ``t_ns`` (None if none)."""
        self._extend_to(t_ns)
        i = bisect.bisect_left(self._samples, t_ns)
        return self._samples[i - 1] if i > 0 else None


def lidar_tick_indices(
    control_rate_hz: float, lidar_rate_hz: float, n_ticks: int
) -> tuple[int, ...]:
    """Ticks at which the plant samples the LiDAR pair (:class:`LidarSchedule`).

    A 33 Hz LiDAR on a 100 Hz loop is sampled every 3 or 4 ticks, 33 times a second on
    average.

    :param control_rate_hz: tick rate.
    :param lidar_rate_hz: LiDAR rate.
    :param n_ticks: number of ticks (0 .. n_ticks - 1) to consider.
    :return: sorted tick indices.
    :raises ValueError: on a rate that is not > 0.
    """
    schedule = LidarSchedule(control_rate_hz, lidar_rate_hz)
    return tuple(k for k in range(n_ticks) if schedule.is_sample(k * schedule.tick_ns))
