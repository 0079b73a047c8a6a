# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The one ``main()`` shape every node executable shares.

``ros2 run quadfloat_ros NAME [--ros-args ...]`` and ``quadfloat node NAME`` both end
here: parse ``--help``, init rclpy, build the node (a bad parameter stops it with a
message naming the parameter, exit code 2), spin until a signal or until the node says
it is finished, then tear down in the order rclpy needs.

SIGINT and SIGTERM are handled here, not by rclpy: rclpy's handlers shut the context
down at once, so whatever a node does on the way out (log its counters, close a bag)
would meet "publisher's context is invalid".  Ours only stop the spin; the context
stays up until the nodes are closed and destroyed.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
import math
import os
import signal
import sys
import time
from types import FrameType
from typing import cast

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future

from quadfloat_ros.graph.launcher import die_with_parent_if_asked
from quadfloat_ros.params import ConfigError
from quadfloat_ros.ros.sim_clock import share_sim_clock

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_BAD_PARAMETER = 2
EXIT_INTERRUPTED = 130  # 128 + SIGINT; SIGTERM gives 143


def make_executor(kind: str | None = None, context=None):
    """Return the executor named by ``kind`` or ``$QUADFLOAT_EXECUTOR`` (default: events).

    The EventsExecutor cuts the per-callback overhead about tenfold
    (docs/benchmarks.md); ``single`` is the stock SingleThreadedExecutor.
    """
    kind = kind or os.environ.get('QUADFLOAT_EXECUTOR', 'events')
    if kind == 'events':
        from rclpy.experimental.events_executor import EventsExecutor

        return EventsExecutor(context=context)
    if kind == 'single':
        return SingleThreadedExecutor(context=context)
    raise ValueError(f'QUADFLOAT_EXECUTOR={kind!r}: must be events or single')


SPIN_SLICE_S = 0.5


class SignalStop:
    """While active, SIGINT and SIGTERM only record the signal (and run callbacks).

    Use as a context manager around ``rclpy.init(..., signal_handler_options=NO)``
    and the spin; the previous handlers come back on exit.
    """

    def __init__(self) -> None:
        self.signum: int | None = None
        self.callbacks: list[Callable[[], None]] = []
        self._previous: dict[int, object] = {}

    def __enter__(self) -> SignalStop:
        for sig in (signal.SIGINT, signal.SIGTERM):
            self._previous[sig] = signal.signal(sig, self._handle)
        return self

    def __exit__(self, *_exc: object) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)  # type: ignore[arg-type]

    def _handle(self, signum: int, _frame: FrameType | None) -> None:
        self.signum = signum
        for callback in self.callbacks:
            callback()

    @property
    def exit_code(self) -> int:
        """128 + the signal number (130 for Ctrl-C)."""
        return 128 + (self.signum or signal.SIGINT)


def tear_down(executor, nodes: Sequence[Node]) -> None:
    """Stop the executor, let each node close what it holds, destroy it, shut rclpy down.

    In that order: rclpy aborts the process if the context goes before the executor.
    """
    if executor is not None:
        executor.shutdown()
    for node in nodes:
        closing = getattr(node, 'close', None)
        if closing is not None:
            closing()
        node.destroy_node()
    rclpy.try_shutdown()


def spin_until_finished(
    executor,
    finished: Future | None,
    context,
    timeout_s: float | None = None,
    stop: SignalStop | None = None,
) -> int | None:
    """Spin until ``finished`` is done, a signal (``stop``), a shutdown or the timeout.

    Spins in slices: the EventsExecutor's untimed ``spin()`` neither fires timers nor
    notices a shutdown on this rclpy, so it is never called; a signal ends the spin at
    the end of the slice it came in.

    :return: the future's result, 128 + the signal number after a signal (130 after an
        outside shutdown), None when the timeout passed first.
    """
    finished = finished if finished is not None else Future()
    # What the spin waits on: the node's future, or a signal.  A signal completes it and
    # wakes the executor: seen here, setting a flag alone did not end the EventsExecutor's
    # spin of a busy in-process graph.
    target: Future = Future()

    def end_spin(*_args: object) -> None:
        if not target.done():
            target.set_result(None)
        wake = getattr(executor, 'wake', None)
        if wake is not None:
            wake()

    finished.add_done_callback(end_spin)
    if stop is not None:
        stop.callbacks.append(end_spin)
    deadline = None if timeout_s is None else time.monotonic() + timeout_s
    while context.ok() and not finished.done() and (stop is None or stop.signum is None):
        if deadline is not None and time.monotonic() >= deadline:
            return None
        try:
            executor.spin_until_future_complete(target, timeout_sec=SPIN_SLICE_S)
        except (RuntimeError, ExternalShutdownException):
            # A signal shut the context down under the spin; the EventsExecutor then
            # sometimes raises a pybind11 conversion error instead of returning.
            if context.ok():
                raise
    if finished.done():
        return int(cast(int, finished.result()))
    if stop is not None and stop.signum is not None:
        return stop.exit_code
    return EXIT_INTERRUPTED


def check_numbers(*rules: tuple[str, object, str]) -> None:
    """Check node parameters that must be finite numbers with a bound.

    :param rules: ``(name, value, bound)``, the bound one of ``'> 0'``, ``'>= 0'``,
        ``'>= 1'``.
    :raises ConfigError: the first that is not, named with its value and its rule.
    """
    for name, value, bound in rules:
        low = 1.0 if bound == '>= 1' else 0.0
        if (
            isinstance(value, bool)
            or not isinstance(value, (int, float))
            or not math.isfinite(value)
            or value < low
            or (bound == '> 0' and value == 0)
        ):
            raise ConfigError(f'{name} = {value!r}: must be a number {bound}')


def usage(name: str, summary: str) -> str:
    """Return the ``--help`` text of a node executable: usage, topics, parameters.

    :param name: the executable name (a key of :data:`quadfloat_ros.nodes.NODES`).
    :param summary: one line on what it does.
    :return: plain text; the topics and parameters are read from the node's code (see
        :mod:`quadfloat_ros.nodes.interface`).
    """
    from quadfloat_ros.nodes.node_help import node_help

    return node_help(name, summary)


def run_node(
    name: str,
    summary: str,
    factory: Callable[..., Node],
    argv: Sequence[str] | None = None,
    *,
    done_attr: str = 'finished',
    signal_exit_code: int | None = None,
    executor_kind: str | None = None,
) -> int:
    """Run one node until it is finished or a signal comes; return the exit code.

    :param done_attr: name of the node's :class:`rclpy.task.Future` whose result is the
        exit code (a node without one runs until a signal).
    :param signal_exit_code: exit code after SIGINT / SIGTERM (default 128 + signal).
    :param executor_kind: see :func:`make_executor`.
    :return: the future's result; after a signal ``signal_exit_code``; 1 on an error (or
        when the node reports one in its ``error`` attribute after closing); 2 on a bad
        parameter.
    """
    die_with_parent_if_asked()
    args: list[str] = list(sys.argv if argv is None else argv)
    user_args = args[1 : args.index('--ros-args')] if '--ros-args' in args else args[1:]
    if '-h' in user_args or '--help' in user_args:
        print(usage(name, summary))
        return EXIT_OK
    node: Node | None = None
    executor = None
    code = EXIT_OK
    with SignalStop() as stop:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
        try:
            try:
                node = factory()
            except ConfigError as exc:
                print(f'{name}: bad parameter: {exc}', file=sys.stderr)
                return EXIT_BAD_PARAMETER
            # One raw /clock subscription instead of rclpy's (quadfloat_ros.ros.sim_clock).
            share_sim_clock([node])
            executor = make_executor(executor_kind)
            executor.add_node(node)
            code = (
                spin_until_finished(
                    executor, getattr(node, done_attr, None), node.context, stop=stop
                )
                or EXIT_OK
            )
            if stop.signum is not None and signal_exit_code is not None:
                code = signal_exit_code
        except (KeyboardInterrupt, ExternalShutdownException):
            code = EXIT_INTERRUPTED
        except Exception as exc:
            print(f'{name}: stopped by an error: {type(exc).__name__}: {exc}', file=sys.stderr)
            code = EXIT_FAILED
        finally:
            tear_down(executor, [node] if node is not None else [])
    # close() may have met an error (a full disk under a recorder): not a success.
    if node is not None and getattr(node, 'error', None) is not None and code == EXIT_OK:
        code = EXIT_FAILED
    return code
