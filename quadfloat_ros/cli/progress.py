# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Progress of a long ``quadfloat sim``: sim time, real-time factor, ETA, on stderr.

:func:`progress_line` and :class:`Progress` are pure (the caller passes the times in);
:func:`watch_clock` feeds them from the graph's ``/clock`` (rclpy, a thread of its own).
"""

from __future__ import annotations

from collections.abc import Callable
import math
import threading
import time
from typing import Any, TextIO

# rclpy: imported when a progress line starts, so that --help does not.

__all__ = [
    'TTY_PERIOD_S',
    'PLAIN_PERIOD_S',
    'PLAIN_STEP',
    'progress_line',
    'Progress',
    'watch_topic',
    'watch_clock',
    'start_sim_progress',
]

#: Wall seconds between two rewrites of the line on a terminal.
TTY_PERIOD_S = 0.5
#: How often the progress reader takes the newest /clock (s).
POLL_S = 0.2
#: Wall seconds after which a plain line is written even without PLAIN_STEP progress.
PLAIN_PERIOD_S = 10.0
#: Fraction of the run between two plain lines.
PLAIN_STEP = 0.1


def _clock(seconds: float) -> str:
    """``'1:02:03'``, ``'2:03'`` or ``'3 s'``."""
    s = int(round(seconds))
    h, rest = divmod(s, 3600)
    m, sec = divmod(rest, 60)
    if h:
        return f'{h}:{m:02d}:{sec:02d}'
    if m:
        return f'{m}:{sec:02d}'
    return f'{sec} s'


def progress_line(sim_s: float, total_s: float, wall_s: float) -> str:
    """One report: ``'sim 12.0 / 200.0 s (6 %), 8.1x real time, ETA 23 s'``.

    :param sim_s: sim time reached, s (clipped to [0, total_s]).
    :param total_s: sim time of the whole run, s (> 0).
    :param wall_s: wall time since the sim clock started, s.
    :return: the text (no newline); the real-time factor and ETA read ``-`` until both
        times have advanced.
    """
    total = max(float(total_s), 1e-9)
    sim = min(max(float(sim_s), 0.0), total)
    pct = 100.0 * sim / total
    text = f'sim {sim:.1f} / {total:.1f} s ({pct:.0f} %)'
    if wall_s > 0.0 and sim > 0.0:
        rtf = sim / wall_s
        eta = (total - sim) / rtf
        return f'{text}, {rtf:.1f}x real time, ETA {_clock(eta)}'
    return f'{text}, -x real time, ETA -'


class Progress:
    """Writes :func:`progress_line` reports to ``out`` when they are due.

    On a terminal, one line rewritten in place (``\\r``) at most every
    :data:`TTY_PERIOD_S`; otherwise (a log file, CI) plain lines, one each
    :data:`PLAIN_STEP` of the run or :data:`PLAIN_PERIOD_S` of wall time, whichever
    comes first.

    :param total_s: sim seconds of the run.
    :param out: the stream (its ``isatty()`` chooses the form).
    :param prefix: put before each report.
    """

    def __init__(self, total_s: float, out: TextIO, prefix: str = 'quadfloat sim: ') -> None:
        self.total_s = float(total_s)
        self.out = out
        self.prefix = prefix
        self.tty = bool(getattr(out, 'isatty', lambda: False)())
        self._last_wall = -math.inf
        self._last_step = 0
        self._width = 0
        self._wrote = False

    def update(self, sim_s: float, wall_s: float) -> bool:
        """Report the time reached if a report is due; return whether one was written."""
        step = int(min(sim_s, self.total_s) / (PLAIN_STEP * self.total_s)) if self.total_s else 0
        if self.tty:
            due = wall_s - self._last_wall >= TTY_PERIOD_S
        else:
            due = step > self._last_step or wall_s - self._last_wall >= PLAIN_PERIOD_S
        if not due:
            return False
        self._last_wall, self._last_step = wall_s, max(step, self._last_step)
        text = self.prefix + progress_line(sim_s, self.total_s, wall_s)
        if self.tty:
            # Rewrite in place; pad over what a longer previous line left.
            self.out.write('\r' + text.ljust(self._width))
            self._width = len(text)
        else:
            self.out.write(text + '\n')
        self.out.flush()
        self._wrote = True
        return True

    def finish(self) -> None:
        """End the refreshing line (a newline on a terminal after a report)."""
        if self.tty and self._wrote:
            self.out.write('\n')
            self.out.flush()


def watch_topic(
    topic: str,
    msg_type_name: str,
    on_message: Callable[[Any], None],
    stop: threading.Event,
    *,
    reliable: bool = False,
    raw: bool = True,
    node_name: str = 'quadfloat_sim_progress',
    domain_id: int | None = None,
) -> threading.Thread:
    """Call ``on_message`` with the newest message of ``topic`` a few times a second.

    Runs in a daemon thread with its own rclpy context (so it neither needs nor
    disturbs the caller's, and works the same whether the graph runs in this process or
    in one process per node); the subscription is keep last 1 (best effort, or
    ``reliable``): it never holds the graph back.  Once ``stop`` is set, the newest
    message still in is taken (a last one a publisher saw acknowledged is not lost).

    :param msg_type_name: e.g. ``rosgraph_msgs/msg/Clock``.
    :param raw: ``on_message`` gets the bytes, else the message.
    """

    # Imported here, in the caller's thread, before the thread starts: two threads that
    # import rclpy at once by different submodules (this one and a graph in this
    # process) can deadlock in Python's import system.
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rclpy.signals import SignalHandlerOptions

    from quadfloat_ros.ros.types import import_message_type

    msg_type = import_message_type(msg_type_name)

    def run() -> None:
        context = rclpy.Context()
        kwargs: dict[str, Any] = {} if domain_id is None else {'domain_id': domain_id}
        # No signal handlers of rclpy's: Ctrl-C stays the graph supervisor's.
        rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO, **kwargs)
        try:
            node = rclpy.create_node(
                node_name,
                context=context,
                start_parameter_services=False,
                enable_rosout=False,
            )
            qos = QoSProfile(
                depth=1,
                reliability=ReliabilityPolicy.RELIABLE
                if reliable
                else ReliabilityPolicy.BEST_EFFORT,
            )
            node.create_subscription(msg_type, topic, on_message, qos, raw=raw)
            executor = SingleThreadedExecutor(context=context)
            executor.add_node(node)
            # Polled (the newest, keep last 1) a few times a second, not called back on
            # each: with /clock at every tick of a lockstep run that was thousands of
            # callbacks a second in the graph's own process.
            while not stop.wait(POLL_S) and context.ok():
                executor.spin_once(timeout_sec=0)
            if context.ok():
                executor.spin_once(timeout_sec=POLL_S)
            executor.shutdown()
            node.destroy_node()
        finally:
            rclpy.try_shutdown(context=context)

    thread = threading.Thread(target=run, name=f'watch {topic}', daemon=True)
    thread.start()
    return thread


def watch_clock(
    topic: str,
    on_time: Callable[[float], None],
    stop: threading.Event,
    domain_id: int | None = None,
) -> threading.Thread:
    """Call ``on_time(sim s)`` with the newest ``/clock`` of ``topic`` until ``stop`` is set
    (:func:`watch_topic`, best effort)."""
    from quadfloat_ros.ros.cdr import CdrError, read_clock

    def on_clock(data: bytes) -> None:
        try:
            on_time(read_clock(data) / 1e9)
        except CdrError:
            pass

    return watch_topic(topic, 'rosgraph_msgs/msg/Clock', on_clock, stop, domain_id=domain_id)


def start_sim_progress(total_s: float, namespace: str, out: TextIO) -> Callable[[], None]:
    """Report a ``quadfloat sim`` run's progress on ``out``; return the function that stops it.

    :param total_s: the run's sim seconds.
    :param namespace: the graph's namespace (its ``/clock`` is remapped into it).
    """
    progress = Progress(total_s, out)
    stop = threading.Event()
    first: list[float] = []

    def on_time(sim_s: float) -> None:
        now = time.monotonic()
        if not first:
            first.append(now)
        if not stop.is_set():
            progress.update(sim_s, now - first[0])

    topic = f'{namespace.rstrip("/")}/clock' if namespace else '/clock'
    thread = watch_clock(topic, on_time, stop)

    def finish() -> None:
        stop.set()
        thread.join(timeout=5.0)
        progress.finish()

    return finish
