# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Teensy microseconds to host time: an online offset and drift estimate.

:class:`ClockMap` fits the lower envelope of ``arrival - stamp`` (NTP-style one-way
synchronisation) and :class:`StreamStamps` keeps each published stream in order by
slewing: docs/teensy_protocol.md, Time.  All of it is ours (no library does one-way
clock mapping); no rclpy.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

US_MODULO = 1 << 32
NS_PER_US = 1000
NS_PER_S = 1_000_000_000
#: Teensy time the closed bins must span before a drift is fitted (offset only before).
MIN_DRIFT_BASELINE_US = 5_000_000
#: Largest drift believed (a crystal is within ~50 ppm; this bounds a bad fit).
MAX_DRIFT = 500e-6
#: Least share of a sample's Teensy spacing its stamp advances by (the slew floor).
MIN_STAMP_RATE = 0.5


class StampUnwrapper:
    """``uint32`` microsecond stamps to a monotonic 64-bit count (forward wraps only).

    A stamp more than half the range behind the previous one is taken as a wrap
    forward; a small step back (a reordered sample) stays a small step back.
    """

    def __init__(self) -> None:
        self._last: int | None = None
        self._epoch = 0

    def reset(self) -> None:
        """Forget the history (the Teensy restarted: its clock starts again near 0)."""
        self._last, self._epoch = None, 0

    def unwrap(self, stamp_us: int) -> int:
        """Return ``stamp_us`` (mod 2^32) as a count that keeps growing past the wrap."""
        stamp_us &= US_MODULO - 1
        if self._last is not None:
            delta = (stamp_us - self._last) % US_MODULO
            if delta < US_MODULO // 2 and stamp_us < self._last:
                self._epoch += US_MODULO  # wrapped forward
            elif delta >= US_MODULO // 2 and stamp_us > self._last:
                return self._epoch - US_MODULO + stamp_us  # a late sample from before a wrap
        self._last = stamp_us
        return self._epoch + stamp_us


@dataclass(frozen=True)
class ClockEstimate:
    """The current mapping: ``host_ns = offset_ns + (1 + drift) * stamp_us * 1000``."""

    offset_ns: int
    drift: float  # dimensionless (1e-6 = 1 ppm: the Teensy's clock runs slow by that)
    bins: int  # minima the fit used

    @property
    def drift_ppm(self) -> float:
        """Drift in parts per million."""
        return self.drift * 1e6


class ClockMap:
    """Online min-delay linear fit of host arrival time against Teensy stamps.

    :param window_s: Teensy time the fit looks back over (long: a better drift; short:
        follows temperature changes of the crystal sooner).
    :param bin_s: width of a bin, of which only the least-delayed sample counts.
    :raises ValueError: on a bin that is not > 0 or a window shorter than two bins.
    """

    def __init__(self, window_s: float = 20.0, bin_s: float = 0.5) -> None:
        if not bin_s > 0:
            raise ValueError(f'bin_s = {bin_s!r}: must be > 0')
        if not window_s >= 2 * bin_s:
            raise ValueError(f'window_s = {window_s!r}: must be at least two bins ({2 * bin_s})')
        self._bin_us = int(round(bin_s * 1e6))
        self._max_bins = max(2, int(round(window_s / bin_s)))
        self._unwrap = StampUnwrapper()
        self._bins: deque[tuple[int, int, int]] = deque()  # (bin, stamp_us, arrival - stamp ns)
        self._estimate: ClockEstimate | None = None
        self._newest_arrival_ns = 0
        self.samples = 0
        self.resets = 0

    @property
    def estimate(self) -> ClockEstimate | None:
        """The current mapping (None before the first sample)."""
        return self._estimate

    def reset(self) -> None:
        """Forget everything (a Teensy restart or a reopened port): the next sample
        starts a new estimate."""
        self._unwrap.reset()
        self._bins.clear()
        self._estimate = None
        self._newest_arrival_ns = 0
        self.resets += 1

    def observe(self, stamp_us: int, arrival_ns: int) -> int:
        """Account for a sample stamped ``stamp_us`` that arrived at ``arrival_ns``.

        :return: the unwrapped stamp (µs).
        """
        t_us = self._unwrap.unwrap(stamp_us)
        lag_ns = arrival_ns - t_us * NS_PER_US
        self._newest_arrival_ns = max(self._newest_arrival_ns, arrival_ns)
        self.samples += 1
        b = t_us // self._bin_us
        if self._bins and self._bins[-1][0] == b:
            if lag_ns < self._bins[-1][2]:
                self._bins[-1] = (b, t_us, lag_ns)
                if len(self._bins) <= 2:
                    self._refit()  # offset only: the newest minimum counts at once
            return t_us
        if self._bins and b < self._bins[-1][0]:
            return t_us  # a reordered sample from an older bin: not used for the fit
        self._bins.append((b, t_us, lag_ns))
        while len(self._bins) > self._max_bins + 1:
            self._bins.popleft()
        self._refit()
        return t_us

    def _refit(self) -> None:
        # The line goes through the minima of closed bins only: the open bin's minimum
        # of a few samples may still be a delayed one, and one bad point on a short
        # baseline tilts the line far.  Until two bins are closed: the least lag so far,
        # no drift (100 ppm is 0.1 ms a second).
        pts = list(self._bins)[:-1]
        if len(pts) < 2 or (pts[-1][1] - pts[0][1]) < MIN_DRIFT_BASELINE_US:
            # Too short a baseline for a slope: a few bins whose minima scatter by a
            # millisecond (a loaded host) would give hundreds of ppm.  Offset only.
            lowest = min(self._bins, key=lambda q: q[2])
            self._estimate = ClockEstimate(lowest[2], 0.0, len(self._bins))
            return
        n = len(pts)
        y0 = pts[0][2]  # host times are ~1e18 ns: fit the small differences in floats
        t0 = pts[0][1]
        xs = [(q[1] - t0) * NS_PER_US for q in pts]
        ys = [q[2] - y0 for q in pts]
        mx = sum(xs) / n
        my = sum(ys) / n
        sxx = sum((x - mx) ** 2 for x in xs)
        slope = sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sxx if sxx > 0 else 0.0
        slope = max(-MAX_DRIFT, min(MAX_DRIFT, slope))  # beyond any crystal: a bad fit
        # The drift is the fit's slope; the offset puts the line under every minimum (the
        # lower envelope), not through their middle: a minimum is an upper bound of the
        # floor, so a bin whose samples all waited (a stalled sender or reader) lifts a
        # least-squares line above the floor, and samples at the floor would then map
        # later than they arrived.  host(t) = t + y0 + low + slope * (t - t0).
        low = min(y - slope * x for x, y in zip(xs, ys))
        offset = y0 + int(round(low - slope * t0 * NS_PER_US))
        self._estimate = ClockEstimate(offset, slope, n)

    def to_host_ns(self, t_us: int) -> int:
        """Host time (ns) of an unwrapped Teensy stamp (as :meth:`observe` returns it).

        :raises RuntimeError: before the first sample.
        """
        est = self._estimate
        if est is None:
            raise RuntimeError('no clock estimate yet: no stamped sample was observed')
        t_ns = t_us * NS_PER_US
        host = t_ns + est.offset_ns + int(round(est.drift * t_ns))
        return min(host, self._newest_arrival_ns) if self._newest_arrival_ns else host

    def to_teensy_us(self, host_ns: int) -> int:
        """The Teensy stamp (µs mod 2^32) of a host time: the inverse mapping.

        :raises RuntimeError: before the first sample.
        """
        est = self._estimate
        if est is None:
            raise RuntimeError('no clock estimate yet: no stamped sample was observed')
        return int(round((host_ns - est.offset_ns) / (1.0 + est.drift) / NS_PER_US)) % US_MODULO


class StreamStamps:
    """Keeps the published stamps of one stream (IMU, LiDAR, battery) in order.

    :meth:`stamp` takes the clock map's stamp and returns it, or, where the map moved
    back (a lower minimum lowered the offset), the previous stamp of the stream plus
    :data:`MIN_STAMP_RATE` of the Teensy spacing, but not past the sample's arrival
    unless the order needs it (then 1 ns after the previous stamp).  ``slewed`` counts
    the stamps it moved.
    """

    def __init__(self) -> None:
        self._last: tuple[int, int] | None = None  # (unwrapped stamp µs, published ns)
        self.slewed = 0

    def reset(self) -> None:
        """Forget the previous stamp (a new clock estimate: the Teensy restarted)."""
        self._last = None

    def stamp(self, t_us: int, mapped_ns: int, arrival_ns: int) -> int:
        """The stamp to publish for the sample at unwrapped Teensy time ``t_us``."""
        last = self._last
        if last is not None and t_us > last[0]:
            last_us, last_ns = last
            floor = last_ns + int((t_us - last_us) * NS_PER_US * MIN_STAMP_RATE)
            floor = min(floor, max(arrival_ns, last_ns + 1))
            if mapped_ns < floor:
                mapped_ns = floor
                self.slewed += 1
        if last is None or t_us > last[0]:
            self._last = (t_us, mapped_ns)
        return mapped_ns
