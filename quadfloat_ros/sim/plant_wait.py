# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The plant's wait for the answer to its samples, and its look for another ``/clock``.

In lockstep the plant advances only with the command stamped t: :class:`AnswerWait` says
what it waits for and fails the run when no answer comes.  Not the controller's and the
mixer's gate (:mod:`quadfloat_ros.sim.lockstep`): the plant holds nothing back, it has
one sample out and a deadline.  No rclpy; wall times are passed in.
"""

from __future__ import annotations

from collections.abc import Callable

#: Wall time the graph may take to answer the very first sample (processes starting).
STARTUP_TIMEOUT_S = 60.0
#: Lockstep: log what the plant waits for after this long without the answer.
WAIT_LOG_PERIOD_S = 1.0
#: Before the first answer: say whom the plant waits for this often (wall seconds).
STARTUP_LOG_PERIOD_S = 3.0
#: Wall time another /clock publisher must stay listed to stop the plant: beyond the
#: 20 s DDS lease after which a process that died without saying so is forgotten.
OTHER_CLOCK_PERSIST_S = 25.0


class AnswerWait:
    """Wall time since the plant's last output, and the lockstep's patience.

    :meth:`check` gives a line to log every :data:`WAIT_LOG_PERIOD_S` and fails the run
    after ``plant.lockstep_timeout_s`` (the first answer, while the processes start,
    after :data:`STARTUP_TIMEOUT_S`).

    :param timeout_s: ``plant.lockstep_timeout_s``.
    :param now: the wall time at start.
    """

    def __init__(self, timeout_s: float, now: float) -> None:
        """Start waiting (for the first answer) at ``now``."""
        self.timeout_s = timeout_s
        #: When the plant last sent something (samples, or the final /clock again).
        self.since = now
        self._logged = 0
        self._startup_since = now
        self._startup_logged = 0

    def sent(self, now: float) -> None:
        """The plant sent at ``now``: the wait for the answer starts again."""
        self.since = now
        self._logged = 0

    def check(
        self, now: float, started: bool, t_ns: int, whom: Callable[[], str] | None = None
    ) -> str | None:
        """Return the line to log about the wait for the command stamped ``t_ns``, if due.

        :param now: the wall time.
        :param started: the first answer came.
        :param whom: before the first answer, what the plant waits for (which readers
            and publishers are missing); asked only when a line is due.
        :raises RuntimeError: no first answer within :data:`STARTUP_TIMEOUT_S`, or no
            answer within ``timeout_s`` (the lockstep is broken).
        """
        if not started:
            waited = now - self._startup_since
            if waited > STARTUP_TIMEOUT_S:
                raise RuntimeError(
                    f'no motors/thrust_cmd for the first sample within '
                    f'{STARTUP_TIMEOUT_S} s of start: '
                    + (whom() if whom is not None else 'is the mixer running?')
                )
            if whom is not None and waited > (self._startup_logged + 1) * STARTUP_LOG_PERIOD_S:
                self._startup_logged += 1
                return (
                    f'waiting {waited:.0f} s for the first motors/thrust_cmd (the answer to '
                    f'the sample of {t_ns / 1e9:.3f} s): {whom()}'
                )
            return None
        waited = now - self.since
        if waited > self.timeout_s:
            raise RuntimeError(
                f'lockstep broken: no motors/thrust_cmd stamped {t_ns / 1e9:.3f} s '
                f'within plant.lockstep_timeout_s = {self.timeout_s} s; the '
                f'plant never advances without it (a node of the graph stopped answering)'
            )
        if waited > (self._logged + 1) * WAIT_LOG_PERIOD_S:
            self._logged += 1
            return (
                f'waiting {waited:.1f} s for motors/thrust_cmd stamped '
                f'{t_ns / 1e9:.3f} s (lockstep: the plant does not advance without it)'
            )
        return None


class OtherClocks:
    """Other publishers of ``/clock`` on the plant's domain: a second simulation, or a bag
    played with its clock, sharing every topic with this one.

    The graph's list of publishers also holds a process that died without saying so
    (SIGKILL, a crash) until its DDS lease runs out (Fast DDS: 20 s), so an other
    publisher stops the plant only once it has been there for ``persist_s``; before
    that, :meth:`hint` adds it to a lockstep failure's message.

    :param persist_s: how long another publisher must stay listed to stop the plant.
    """

    def __init__(self, persist_s: float | None = None) -> None:
        """Nothing seen yet (``persist_s`` default: :data:`OTHER_CLOCK_PERSIST_S`)."""
        self.persist_s = OTHER_CLOCK_PERSIST_S if persist_s is None else persist_s
        self.names: list[str] = []
        self.seen: set[str] = set()  # every one listed during the run
        self._since: dict[str, float] = {}  # node name: wall time first listed

    def update(self, names: list[str], now: float, domain: int) -> None:
        """Take the other ``/clock`` publishers' node names listed at wall time ``now``.

        :raises RuntimeError: one has been listed for ``persist_s`` without a break.
        """
        self.names = names
        self.seen.update(names)
        self._since = {n: self._since.get(n, now) for n in names}
        long = sorted(n for n, t0 in self._since.items() if now - t0 >= self.persist_s)
        if long:
            listed_s = now - min(self._since[n] for n in long)
            raise RuntimeError(
                f'another node publishes /clock on ROS domain {domain} ({", ".join(long)}) '
                f'for {listed_s:.0f} s: two simulations on one domain share every '
                'topic; give one of them another ROS_DOMAIN_ID'
            )

    def hint(self) -> str:
        """What a lockstep failure's message adds about them ('' when none was seen).

        One that has gone still counts: the graphs may have answered each other's samples
        while both ran, and this one may be stuck since.
        """
        if self.names:
            return (
                f'; note: another node publishes /clock on this domain '
                f'({", ".join(self.names)}): a second simulation, or one that died in the '
                'last 20 s'
            )
        if self.seen:
            return (
                f'; note: another node published /clock on this domain during this run '
                f'({", ".join(sorted(self.seen))}): a second simulation may have answered '
                "this one's samples"
            )
        return ''


__all__ = [
    'OTHER_CLOCK_PERSIST_S',
    'STARTUP_LOG_PERIOD_S',
    'STARTUP_TIMEOUT_S',
    'WAIT_LOG_PERIOD_S',
    'AnswerWait',
    'OtherClocks',
]
