# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The garbage collector's pauses in a node process: frozen after start-up, and timed.

CPython's cyclic collector stops every thread of the process while it runs.  A full
(generation 2) collection walks every tracked object: in a node's process, after
importing rclpy, numpy, scipy and this package, about 65,000 of them, 40-50 ms on a
quiet core here and ~190 ms on a loaded one, long enough for the supervisor's 0.1 s
timeouts to trip.  :func:`freeze_after_start_up` moves what start-up made into the
permanent generation (``gc.freeze()``, Python's own remedy for long-lived processes), so
later collections only walk what the run itself keeps: a full collection then costs
microseconds.  :class:`GcPauses` times every collection (``gc.callbacks``) so a run can
say what its pauses were.  Ours: the choice of when to freeze, and the bookkeeping.

``QUADFLOAT_GC_FREEZE=0`` leaves the collector as Python sets it (to compare).
"""

from __future__ import annotations

import gc
import os
import time

__all__ = ['GC_FREEZE_ENV', 'GcPauses', 'freeze_after_start_up']

GC_FREEZE_ENV = 'QUADFLOAT_GC_FREEZE'


def freeze_after_start_up() -> bool:
    """Collect once, then freeze every object left (unless ``$QUADFLOAT_GC_FREEZE`` is
    ``0``); True when frozen.  Call it when the nodes are built, before they spin."""
    if os.environ.get(GC_FREEZE_ENV, '1') == '0':
        return False
    gc.collect()
    gc.freeze()
    return True


class GcPauses:
    """Every collection's duration, by generation, from :meth:`start` to :meth:`stop`.

    :param long_ms: a pause at least this long is counted as long.
    """

    def __init__(self, long_ms: float = 10.0) -> None:
        self.long_ms = long_ms
        self.collections = [0, 0, 0]
        self.longest_ms = [0.0, 0.0, 0.0]
        self.long_pauses = 0
        self._t0 = 0.0

    def start(self) -> GcPauses:
        gc.callbacks.append(self._callback)
        return self

    def stop(self) -> None:
        if self._callback in gc.callbacks:
            gc.callbacks.remove(self._callback)

    def _callback(self, phase: str, info: dict[str, int]) -> None:
        if phase == 'start':
            self._t0 = time.perf_counter()
            return
        ms = (time.perf_counter() - self._t0) * 1e3
        g = info['generation']
        self.collections[g] += 1
        self.longest_ms[g] = max(self.longest_ms[g], ms)
        if ms >= self.long_ms:
            self.long_pauses += 1

    def summary(self) -> str:
        """One line: collections and the longest pause of each generation."""
        gens = ', '.join(
            f'gen {g} {n} (longest {ms:.1f} ms)'
            for g, (n, ms) in enumerate(zip(self.collections, self.longest_ms))
        )
        return f'gc: {gens}; {self.long_pauses} of {self.long_ms:g} ms or more'
