# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Front and left ranges paired by equal stamp, each pair with its attitude.

:class:`LidarPairing` takes every range and IMU orientation the LiDAR driver receives and
gives back the pairs whose attitude is decided, whatever the arrival order
(docs/lockstep.md).  Ours: the pairing rules; no rclpy.
"""

from __future__ import annotations

import bisect
from collections import OrderedDict, deque
from collections.abc import Iterator
from dataclasses import dataclass

__all__ = ['SIDES', 'PairedRanges', 'LidarPairing']

#: The two rangers, in the order of :class:`PairedRanges`.
SIDES = ('front', 'left')


@dataclass(frozen=True)
class PairedRanges:
    """Both ranges of one stamp and the attitude chosen for them.

    :ivar stamp_ns: the ranges' stamp.
    :ivar front_m: front range.
    :ivar left_m: left range.
    :ivar attitude: the chosen IMU orientation (x, y, z, w).
    :ivar attitude_stamp_ns: its stamp; ``None`` when every held sample is after the
        pair's (the oldest held was used).
    """

    stamp_ns: int
    front_m: float
    left_m: float
    attitude: tuple[float, ...]
    attitude_stamp_ns: int | None

    @property
    def exact(self) -> bool:
        """The attitude has the very stamp of the ranges (always so in lockstep)."""
        return self.attitude_stamp_ns == self.stamp_ns


class LidarPairing:
    """Bounded buffers of unpaired ranges, of complete pairs and of attitudes.

    :param capacity: most ranges held per side, pairs held, and attitudes held; at
        least the history a transient-local writer can replay at once
        (``quadfloat_ros.ros.qos.HISTORY_DEPTH``).  Beyond it the oldest goes
        (:attr:`evicted` counts unpaired ranges lost so).
    """

    def __init__(self, capacity: int) -> None:
        """Empty buffers of ``capacity`` entries each."""
        if capacity < 1:
            raise ValueError(f'capacity = {capacity}: must be >= 1')
        self.capacity = capacity
        self._unpaired: dict[str, OrderedDict[int, float]] = {s: OrderedDict() for s in SIDES}
        # Complete pairs waiting for their attitude, sorted by stamp.
        self._pairs: list[tuple[int, float, float]] = []
        self._imu_t: deque[int] = deque(maxlen=capacity)
        self._imu_q: deque[tuple[float, ...]] = deque(maxlen=capacity)
        #: Unpaired ranges dropped because the buffer of their side was full.
        self.evicted = 0

    def held(self, side: str) -> int:
        """Ranges of ``side`` waiting for their partner."""
        return len(self._unpaired[side])

    @property
    def waiting(self) -> int:
        """Complete pairs waiting for their attitude."""
        return len(self._pairs)

    def add_range(self, side: str, stamp_ns: int, range_m: float) -> None:
        """Take one range of ``side`` (``'front'`` or ``'left'``).

        A second range of the same side and stamp replaces the first.

        :raises KeyError: an unknown side.
        """
        mine = self._unpaired[side]
        other = self._unpaired[SIDES[1 - SIDES.index(side)]]
        partner = other.pop(stamp_ns, None)
        if partner is None:
            mine[stamp_ns] = range_m
            if len(mine) > self.capacity:
                mine.popitem(last=False)
                self.evicted += 1
            return
        front, left = (range_m, partner) if side == 'front' else (partner, range_m)
        bisect.insort(self._pairs, (stamp_ns, front, left))
        if len(self._pairs) > self.capacity:
            self._pairs.pop(0)
            self.evicted += 2

    def add_attitude(self, stamp_ns: int, quaternion: tuple[float, ...]) -> None:
        """Take one IMU orientation (in stamp order, as one writer sends them)."""
        self._imu_t.append(stamp_ns)
        self._imu_q.append(quaternion)

    def ready(self) -> Iterator[PairedRanges]:
        """Yield (and forget) each pair, oldest first, whose attitude is decided."""
        while self._pairs:
            stamp, front, left = self._pairs[0]
            if not self._imu_t or self._imu_t[-1] < stamp:
                return
            at = bisect.bisect_right(self._imu_t, stamp) - 1
            self._pairs.pop(0)
            if at < 0:
                yield PairedRanges(stamp, front, left, self._imu_q[0], None)
            else:
                yield PairedRanges(stamp, front, left, self._imu_q[at], self._imu_t[at])
