# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Running rclpy nodes in this process: signals, executor, spin, tear-down, exit codes.

rclpy is imported where it is used: the launcher's parent process needs only the
child helpers.

:func:`run_nodes` is the one way a process runs its nodes, one (``ros2 run``,
``quadfloat node``) or the whole graph (``quadfloat sim --single-process``); the
children the launcher starts die with it (:func:`child_env`,
:func:`die_with_parent_if_asked`).  Not the launcher itself (:mod:`quadfloat_ros.graph.
launcher`), nor any node's ``--help`` (:mod:`quadfloat_ros.nodes.runner`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
import ctypes
import os
import signal
import time
from types import FrameType
from typing import TYPE_CHECKING, cast

from quadfloat_ros.errors import ExitCode
from quadfloat_ros.ros.gc_pauses import GcPauses, freeze_after_start_up

if TYPE_CHECKING:
    from rclpy.node import Node
    from rclpy.task import Future

__all__ = [
    'PARENT_PID_ENV',
    'SPIN_SLICE_S',
    'SignalStop',
    'child_env',
    'die_with_parent',
    'die_with_parent_if_asked',
    'make_executor',
    'run_nodes',
    'spin_until_finished',
    'tear_down',
]


SPIN_SLICE_S = 0.5

#: The environment variable that tells a node which process started it (see
#: :func:`die_with_parent_if_asked`).
PARENT_PID_ENV = 'QUADFLOAT_PARENT_PID'
_PR_SET_PDEATHSIG = 1
_prctl: Callable[..., int] | None
try:
    # Loaded once here, in the parent: a child between fork and exec must do no more
    # than one foreign call.
    _prctl = ctypes.CDLL('libc.so.6', use_errno=True).prctl
except (OSError, AttributeError):
    _prctl = None


def die_with_parent() -> None:
    """Ask the kernel for SIGKILL when the parent of this process dies.

    Usable as ``preexec_fn`` only by a process without threads (Python's ``preexec_fn``
    is unsafe with threads: a lock held by another thread at the fork stays held in the
    child).  The launcher's children call it themselves instead, at their start
    (:func:`die_with_parent_if_asked`).
    """
    if _prctl is not None:
        _prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)


def child_env(env: dict[str, str] | None = None) -> dict[str, str]:
    """The environment of a child that must die with this process (this pid in it)."""
    out = dict(os.environ if env is None else env)
    out[PARENT_PID_ENV] = str(os.getpid())
    return out


def die_with_parent_if_asked() -> None:
    """In a child started with :func:`child_env`: die with that parent, even by SIGKILL.

    Set at the child's start rather than between fork and exec (``quadfloat sim`` has a
    progress reader thread when it starts the nodes); a parent that died before this
    call is seen by the parent pid having changed, and the child exits at once.
    """
    parent = os.environ.get(PARENT_PID_ENV)
    if not parent:
        return
    die_with_parent()
    if os.getppid() != int(parent):
        os._exit(1)


def make_executor(kind: str | None = None, context=None):
    """Return the executor named by ``kind`` or ``$QUADFLOAT_EXECUTOR`` (default: events).

    The EventsExecutor cuts the per-callback overhead about tenfold
    (docs/benchmarks.md); ``single`` is the stock SingleThreadedExecutor.
    """
    from rclpy.executors import SingleThreadedExecutor

    kind = kind or os.environ.get('QUADFLOAT_EXECUTOR', 'events')
    if kind == 'events':
        from rclpy.experimental.events_executor import EventsExecutor

        return EventsExecutor(context=context)
    if kind == 'single':
        return SingleThreadedExecutor(context=context)
    raise ValueError(f'QUADFLOAT_EXECUTOR={kind!r}: must be events or single')


class SignalStop:
    """While active, SIGINT and SIGTERM only record the signal (and run callbacks).

    Use as a context manager around ``rclpy.init(..., signal_handler_options=NO)``
    and the spin; the previous handlers come back on exit.  rclpy's own handlers shut
    the context down at once, so whatever a node does on the way out (log its counters,
    close a bag) would meet "publisher's context is invalid".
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
    import rclpy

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
    from rclpy.executors import ExternalShutdownException
    from rclpy.task import Future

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
    return ExitCode.INTERRUPTED


def run_nodes(
    factories: Sequence[tuple[str, Callable[[], Node]]],
    *,
    init_args: Sequence[str],
    label: str,
    log: Callable[[str], None],
    bring_up: Callable[[Sequence[Node]], bool] | None = None,
    timeout_s: float | None = None,
    done_attr: str = 'finished',
    signal_exit_code: int | None = None,
    executor_kind: str | None = None,
    add_as_built: bool = False,
) -> int:
    """Build nodes, spin them on one executor until one is finished, tear down; the exit code.

    :param factories: ``(name, build)`` for each node, built in that order (the name
        says which one had a bad parameter).
    :param init_args: the arguments of ``rclpy.init`` (``--ros-args ...``).
    :param label: what the error lines call the whole (``'controller:'``, ``'graph'``).
    :param log: where those lines go.
    :param bring_up: called with the nodes once built (a managed node's transitions);
        False stops the run with exit code 1.
    :param timeout_s: stop with exit code 1 when nothing finished by then.
    :param done_attr: the name of the :class:`rclpy.task.Future` whose result is the
        exit code; the first node that has one ends the run (without one: a signal).
    :param signal_exit_code: exit code after SIGINT / SIGTERM (default 128 + signal).
    :param executor_kind: see :func:`make_executor`.
    :param add_as_built: give the executor each node as it is built, before the shared
        ``/clock`` subscription replaces theirs; else the nodes once it has.  Each is the
        order its caller had; measured against that revision (bench/bench_graph.py, A/B
        on a loaded VM), the other order cost the lockstep graph: in one process True
        1.13x, False 0.90-0.96x; a process per node False 1.00x, True 0.81x.
    :return: the finishing future's result; 1 on an error, the timeout, a failed bring
        up, or a node that reports an ``error`` after closing; 2 on a bad parameter.
    """
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.signals import SignalHandlerOptions

    from quadfloat_ros.params import ConfigError
    from quadfloat_ros.ros.sim_clock import share_sim_clock

    built: list[Node] = []
    executor = None
    code: int = ExitCode.OK
    pauses = GcPauses()
    # Our signal handlers, not rclpy's: the context stays up until every node is closed.
    with SignalStop() as stop:
        rclpy.init(args=list(init_args), signal_handler_options=SignalHandlerOptions.NO)
        try:
            executor = make_executor(executor_kind) if add_as_built else None
            for name, build in factories:
                try:
                    built.append(build())
                except ConfigError as exc:
                    log(f'{name}: bad parameter: {exc}')
                    return ExitCode.USAGE
                if executor is not None:
                    executor.add_node(built[-1])
            # One raw /clock subscription for the process (quadfloat_ros.ros.sim_clock).
            share_sim_clock(built)
            if executor is None:
                executor = make_executor(executor_kind)
                for node in built:
                    executor.add_node(node)
            if bring_up is not None and not bring_up(built):
                return ExitCode.FAILURE
            finishers = [getattr(n, done_attr, None) for n in built]
            # What start-up made stays: out of the collector's walks (ros/gc_pauses.py).
            freeze_after_start_up()
            pauses.start()
            result = spin_until_finished(
                executor,
                next((f for f in finishers if f is not None), None),
                rclpy.get_default_context(),
                timeout_s=timeout_s,
                stop=stop,
            )
            if result is None:
                log(f'{label} did not finish within {timeout_s} s')
                code = ExitCode.FAILURE
            else:
                code = result
            if stop.signum is not None and signal_exit_code is not None:
                code = signal_exit_code
        except (KeyboardInterrupt, ExternalShutdownException):
            code = ExitCode.INTERRUPTED
        except Exception as exc:
            log(f'{label} stopped by an error: {type(exc).__name__}: {exc}')
            code = ExitCode.FAILURE
        finally:
            pauses.stop()
            tear_down(executor, built)
    if pauses.long_pauses:
        log(f'{label} {pauses.summary()}')
    # close() may have met an error (a full disk under a recorder): not a success.
    if code == ExitCode.OK and any(getattr(n, 'error', None) is not None for n in built):
        code = ExitCode.FAILURE
    return code
