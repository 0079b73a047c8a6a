# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""``quadfloat status``: a one-screen summary of a running graph from ``/diagnostics``.

The board (:class:`StatusBoard`, :func:`render`) is pure and takes explicit times; only
:func:`run_status` listens (rclpy).  Not the diagnostics themselves:
:mod:`quadfloat_ros.safety.diagnostics`.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, replace
import shutil
import sys
import time
from typing import Any, TextIO

from quadfloat_ros.cli.errors import ExitCode, UsageError
from quadfloat_ros.cli.verb import Verb
from quadfloat_ros.safety.diagnostics import (
    ERROR,
    LEVEL_NAMES,
    STALE,
    DiagnosticEntry,
    summary_lines,
)

# rclpy: the functions that listen import it, so that --help does not.

__all__ = [
    'STALE_AFTER_S',
    'SUPERVISOR_SHOWN',
    'VERB',
    'StatusBoard',
    'add_arguments',
    'exit_code',
    'main',
    'render',
    'run_status',
]

#: An entry not refreshed for this long (wall) shows as STALE (its node stopped).
STALE_AFTER_S = 3.0
#: How long ``--once`` keeps listening after the first message, so that every node's
#: 1 Hz array is in.
GATHER_S = 1.5
#: Supervisor keys shown under the summary, in order.
SUPERVISOR_SHOWN = (
    'state',
    'motors_enabled',
    'position_loop_enabled',
    'prearm',
    'last_trip',
    'armed_since_s',
    'mission',
    'mission_detail',
)
#: Shown only when a mission is (``none``: no mission/status has come).
SHOWN_WHEN_SET = ('mission', 'mission_detail')
_CLEAR = '\x1b[H\x1b[2J'


@dataclass
class _Seen:
    entry: DiagnosticEntry
    at_s: float


class StatusBoard:
    """The newest entry of each name, and when it came (wall seconds, any origin).

    :param namespace: keep only entries of this namespace (their ``hardware_id``, or a
        name under it); ``None``: all.
    :param stale_after_s: an entry older than this reads STALE.
    """

    def __init__(self, namespace: str | None = None, stale_after_s: float = STALE_AFTER_S):
        self.namespace = _normalise(namespace) if namespace else None
        self.stale_after_s = stale_after_s
        self._seen: dict[str, _Seen] = {}
        self.arrays = 0

    def wanted(self, entry: DiagnosticEntry) -> bool:
        """Whether ``entry`` belongs to the namespace shown."""
        if self.namespace is None:
            return True
        ns = self.namespace
        return _normalise(entry.hardware_id) == ns or entry.name.startswith(ns.rstrip('/') + '/')

    def update(self, entries: Iterable[DiagnosticEntry], now_s: float) -> None:
        """One ``DiagnosticArray``'s entries, received at ``now_s``."""
        self.arrays += 1
        for entry in entries:
            if self.wanted(entry):
                self._seen[entry.name] = _Seen(entry, now_s)

    def entries(self, now_s: float) -> list[DiagnosticEntry]:
        """Every entry, STALE where too old (message saying since when)."""
        out = []
        for seen in self._seen.values():
            age = now_s - seen.at_s
            if age > self.stale_after_s:
                out.append(
                    replace(
                        seen.entry,
                        level=STALE,
                        message=f'no update for {age:.0f} s (last: '
                        f'{LEVEL_NAMES[seen.entry.level]} {seen.entry.message})',
                    )
                )
            else:
                out.append(seen.entry)
        return out


def _normalise(ns: str) -> str:
    ns = '/' + ns.strip('/')
    return ns


def exit_code(entries: Sequence[DiagnosticEntry]) -> ExitCode:
    """OK (0) when there are entries and none is ERROR or STALE, else FAILURE (1)."""
    if not entries or any(e.level >= ERROR for e in entries):
        return ExitCode.FAILURE
    return ExitCode.OK


def render(
    entries: Sequence[DiagnosticEntry], *, width: int = 99, title: str = 'quadfloat status'
) -> list[str]:
    """The screen: a header, one line per entry (worst first), the supervisors' keys."""
    if not entries:
        return [f'{title}: no /diagnostics received yet']
    worst = max(e.level for e in entries)
    counts = ', '.join(
        f'{sum(e.level == lv for e in entries)} {name}'
        for lv, name in LEVEL_NAMES.items()
        if any(e.level == lv for e in entries)
    )
    lines = [f'{title}: {LEVEL_NAMES[worst]} ({len(entries)} entries: {counts})', '']
    lines += summary_lines(entries, width)
    for sup in sorted((e for e in entries if e.name.endswith(': supervisor')), key=_name):
        values = sup.as_dict()
        lines += ['', f'{sup.name} [{sup.level_name}]']
        for key in SUPERVISOR_SHOWN:
            if key in values and not (key in SHOWN_WHEN_SET and values[key] == 'none'):
                line = f'  {key:<22} {values[key]}'
                lines.append(line if len(line) <= width else line[: width - 3] + '...')
        trips = [
            f'{k.split(".", 1)[1]} {v}'
            for k, v in values.items()
            if k.startswith('trips.') and v != '0'
        ]
        lines.append(f'  {"trips":<22} {", ".join(trips) if trips else "none"}')
    return lines


def _name(e: DiagnosticEntry) -> str:
    return e.name


# ----------------------------------------------------------------------------- ROS
def _listen(
    namespace: str | None, on_array: Callable[[list[DiagnosticEntry]], None]
) -> tuple[Any, Any, Any]:
    from diagnostic_msgs.msg import DiagnosticArray
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.signals import SignalHandlerOptions

    from quadfloat_ros.ros import qos
    from quadfloat_ros.ros.diagnostics_pub import DIAGNOSTICS_TOPIC, entry_from_msg

    context = Context()
    # Python's own SIGINT handler: Ctrl-C raises KeyboardInterrupt in the loop.
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    node = Node('quadfloat_status', context=context)
    node.create_subscription(
        DiagnosticArray,
        DIAGNOSTICS_TOPIC,
        lambda msg: on_array([entry_from_msg(s) for s in msg.status]),
        qos.DIAGNOSTICS,
    )
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    return context, node, executor


def run_status(
    namespace: str | None,
    once: bool,
    timeout_s: float | None,
    out: TextIO = sys.stdout,
    refresh_s: float = 1.0,
) -> int:
    """Listen to ``/diagnostics`` and print the summary; return the exit code.

    Live, on a terminal the screen is redrawn once a second, like ``top``; otherwise (a
    pipe, a log) each refresh is a plain block.  Ctrl-C ends a live summary with 0.

    :param once: one snapshot (after the first message and :data:`GATHER_S` more), then
        exit with :func:`exit_code`.
    :param timeout_s: ``--once``: how long to wait for a message (default 5 s); live:
        stop after this long (default: until Ctrl-C).
    """
    import rclpy

    board = StatusBoard(namespace)
    context, node, executor = _listen(
        namespace, lambda entries: board.update(entries, time.monotonic())
    )
    tty = out.isatty()
    start = time.monotonic()
    title = 'quadfloat status' + (f' {board.namespace}' if board.namespace else '')
    try:
        if once:
            deadline = start + (5.0 if timeout_s is None else timeout_s)
            first: float | None = None
            while time.monotonic() < deadline:
                executor.spin_once(timeout_sec=0.05)
                if first is None and board.entries(time.monotonic()):
                    first = time.monotonic()
                if first is not None and time.monotonic() - first >= GATHER_S:
                    break
            entries = board.entries(time.monotonic())
            print('\n'.join(render(entries, title=title)), file=out, flush=True)
            return exit_code(entries)
        next_draw = start
        while timeout_s is None or time.monotonic() - start < timeout_s:
            executor.spin_once(timeout_sec=0.05)
            now = time.monotonic()
            if now < next_draw:
                continue
            next_draw = now + refresh_s
            width = shutil.get_terminal_size((99, 24)).columns if tty else 99
            lines = render(board.entries(now), width=width, title=title)
            if tty:
                out.write(_CLEAR + '\n'.join(lines) + '\n')
            else:
                stamp = time.strftime('%H:%M:%S')
                out.write(f'--- {stamp}\n' + '\n'.join(lines) + '\n\n')
            out.flush()
        return exit_code(board.entries(time.monotonic()))
    except KeyboardInterrupt:  # the way to end a live summary: not an error
        return ExitCode.OK
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """``--namespace``, ``--once`` and ``--timeout``."""
    parser.add_argument('--namespace', metavar='NS', help='only the vehicle NS (e.g. /qf1)')
    parser.add_argument(
        '--once', action='store_true', help='print one snapshot and exit (0 OK/WARN, 1 otherwise)'
    )
    parser.add_argument(
        '--timeout',
        type=float,
        metavar='S',
        help='--once: wait this long for /diagnostics (default 5 s); live: stop after S s',
    )


def main(args: argparse.Namespace) -> int:
    """:func:`run_status` with the options (a ``--timeout`` not above 0: ``UsageError``)."""
    if args.timeout is not None and args.timeout <= 0:
        raise UsageError(f'--timeout {args.timeout}: must be > 0')
    return run_status(args.namespace, args.once, args.timeout)


VERB = Verb(
    'status',
    help='live one-screen summary of a running graph from /diagnostics',
    description="For a person at the pool side: every node's entry (worst first), then the "
    "supervisor's state, why, and its last trip.  On a terminal the screen is redrawn once "
    'a second, like ``top``; otherwise (a pipe, a log) each refresh is a plain block.  '
    '``--once`` prints one snapshot and exits: 0 when every entry is OK or WARN, 1 when one '
    'is ERROR or STALE, or when nothing came within ``--timeout``.',
    add_arguments=add_arguments,
    main=main,
)
