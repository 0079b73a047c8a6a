# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The lockstep gate: requests held until every input their answer depends on is in.

In lockstep (``plant.mode``) the controller and the mixer answer the message stamped t
only once their other inputs for t have come, so the answer never depends on arrival
order.  :class:`LockstepGate` holds what waits and says what it waits for; which inputs
a stamp needs is the node's rule, passed in.  No rclpy; wall times are passed in.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator, Sequence
from typing import Generic, TypeVar

__all__ = ['KEEP_STAMPS', 'LOG_AFTER_S', 'LockstepGate', 'Missing', 'StampsSeen']

#: Wall seconds a request may wait before the watchdog says what it waits for.
LOG_AFTER_S = 1.0

#: Stamps of each input stream :class:`StampsSeen` keeps at least (the newest).
KEEP_STAMPS = 64

#: What an answer still waits for: ``(topic or thing, its stamp in ns or None)``.
Missing = Sequence[tuple[str, int | None]]

Item = TypeVar('Item')


class LockstepGate(Generic[Item]):
    """Requests by stamp, each answered, oldest first, once nothing it needs is missing.

    :param missing: the rule: what the answer to the request stamped ``t`` still waits
        for (empty: ready).  Asked again after every input, so it must be cheap.
    :param log_after_s: wall seconds before :meth:`waiting_line` speaks.
    """

    def __init__(
        self, missing: Callable[[int], Missing], log_after_s: float = LOG_AFTER_S
    ) -> None:
        self._missing = missing
        self.log_after_s = log_after_s
        self._waiting: dict[int, tuple[Item, float]] = {}

    def __len__(self) -> int:
        """How many requests wait."""
        return len(self._waiting)

    def hold(self, t_ns: int, item: Item, now: float) -> None:
        """Hold the request stamped ``t_ns`` (a repeat of a held stamp keeps the first).

        :param now: the wall time (``time.monotonic()``), for :meth:`waiting_line`.
        """
        self._waiting.setdefault(t_ns, (item, now))

    def ready(self) -> Iterator[tuple[int, Item]]:
        """Release the held requests whose inputs are in, oldest first, each once.

        Lazy: the rule is asked for the next one only after the caller has answered
        the one before (an answer may be what the next waits for).  A request stays held
        while an older one waits.
        """
        while self._waiting:
            t = min(self._waiting)
            if self._missing(t):
                return
            item, _ = self._waiting.pop(t)
            yield t, item

    def waiting_line(self, now: float) -> str | None:
        """The line to log when the oldest request has waited over ``log_after_s``.

        :param now: the wall time.
        :return: e.g. ``lockstep: the answer to t = 0.010 s waits for a setpoint and
            lidar/pose stamped 0.000 s``; None when nothing waits that long.
        """
        if not self._waiting:
            return None
        t = min(self._waiting)
        if now - self._waiting[t][1] <= self.log_after_s:
            return None
        what = [
            name if ns is None else f'{name} stamped {ns / 1e9:.3f} s'
            for name, ns in self._missing(t)
        ]
        return f'lockstep: the answer to t = {t / 1e9:.3f} s waits for {" and ".join(what)}'


class StampsSeen:
    """The stamps of the inputs in hand, per stream: what a rule of exact stamps reads.

    :param streams: the names of the streams.
    :param keep: how many of the newest stamps of each are kept at least.
    """

    def __init__(self, streams: Iterable[str], keep: int = KEEP_STAMPS) -> None:
        self.keep = keep
        self._stamps: dict[str, set[int]] = {stream: set() for stream in streams}

    def add(self, stream: str, ns: int) -> None:
        """The sample of ``stream`` stamped ``ns`` is in."""
        stamps = self._stamps[stream]
        stamps.add(ns)
        if len(stamps) > 2 * self.keep:
            # Trimmed in batches (a min() over the set at every sample cost more than
            # the sample's own work): the newest ``keep`` stay.
            for old in sorted(stamps)[: -self.keep]:
                stamps.discard(old)

    def has(self, stream: str, ns: int) -> bool:
        """Whether the sample of ``stream`` stamped ``ns`` is in (among those kept)."""
        return ns in self._stamps[stream]
