# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Bring up the node graph, as ``ros2 launch`` would, and keep it honest.

``quadfloat sim`` starts every node of the graph from one configuration file, each as
its own process (default) or all in one process with one executor.  The supervisor:

- passes the YAML through ``--ros-args --params-file`` and the namespace through
  ``-r __ns:=``, so the processes see exactly what ``ros2 run`` would give them;
- stops everything when the scenario node finishes (exit 0);
- exits non-zero, naming the node, as soon as any node dies, and stops the others;
- forwards Ctrl-C / SIGTERM to the nodes, escalating to SIGKILL after a grace period;
- leaves no orphan: children run in their own session, are killed by the kernel if the
  supervisor itself dies (PR_SET_PDEATHSIG), and are reaped before it returns.
"""

from __future__ import annotations

from collections.abc import Sequence
import ctypes
import os
from pathlib import Path
import signal
import subprocess
import sys
import time

# The graph's one description (also the launch file's): which nodes, in which order, with
# which parameters and remaps.
from quadfloat_ros.graph.description import GRAPH_NODES, NodeLaunch, ros_args

__all__ = [
    'GRAPH_NODES',
    'NodeLaunch',
    'Supervisor',
    'ros_args',
    'node_command',
    'run_graph_processes',
    'run_graph_in_process',
]

GRACE_S = 5.0
POLL_S = 0.05


def die_with_parent() -> None:
    # Runs in the child between fork and exec: ask the kernel for SIGKILL when the
    # supervisor dies, so even a SIGKILLed supervisor leaves nothing running.
    try:
        libc = ctypes.CDLL('libc.so.6', use_errno=True)
        libc.prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except OSError:
        pass


class Supervisor:
    """Start processes, watch them, stop them all."""

    def __init__(self, log=print) -> None:
        self._procs: dict[str, subprocess.Popen] = {}
        self._log = log
        self._stop_requested: int | None = None

    def start(self, name: str, argv: Sequence[str], env: dict[str, str] | None = None) -> None:
        """Start one child process under the name ``name``."""
        self._procs[name] = subprocess.Popen(
            list(argv),
            env=env,
            start_new_session=True,
            preexec_fn=die_with_parent,
            stdin=subprocess.DEVNULL,
        )

    def _on_signal(self, signum, _frame) -> None:
        self._stop_requested = signum

    def wait(self, finisher: str | None, timeout_s: float | None = None) -> int:
        """Wait until ``finisher`` exits 0, a node dies, a signal, or the timeout.

        :return: 0 when the finisher ended normally (or on Ctrl-C), 1 when a node died
            or the timeout passed.
        """
        old = {s: signal.signal(s, self._on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
        deadline = None if timeout_s is None else time.monotonic() + timeout_s
        code = 0
        try:
            while True:
                if self._stop_requested is not None:
                    self._log(f'received signal {self._stop_requested}: stopping the graph')
                    code = 130 if self._stop_requested == signal.SIGINT else 143
                    break
                done = {n: p.returncode for n, p in self._procs.items() if p.poll() is not None}
                if finisher is not None and done.get(finisher) == 0:
                    break
                failed = {n: c for n, c in done.items() if n != finisher or c != 0}
                if failed:
                    name, rc = next(iter(failed.items()))
                    how = f'killed by signal {-rc}' if rc < 0 else f'exited with code {rc}'
                    self._log(f'node {name!r} {how}: stopping the graph')
                    # A bad parameter (2) stays 2, so scripts can tell it from a crash.
                    code = 2 if rc == 2 else 1
                    break
                if deadline is not None and time.monotonic() > deadline:
                    self._log(f'graph did not finish within {timeout_s:.0f} s: stopping it')
                    code = 1
                    break
                time.sleep(POLL_S)
        finally:
            self.stop_all()
            for s, handler in old.items():
                signal.signal(s, handler)
        return code

    def stop_all(self) -> None:
        """SIGINT every child still running, then SIGKILL after the grace period."""
        alive = [p for p in self._procs.values() if p.poll() is None]
        for p in alive:
            try:
                os.killpg(p.pid, signal.SIGINT)
            except ProcessLookupError:
                pass
        deadline = time.monotonic() + GRACE_S
        for p in alive:
            try:
                p.wait(timeout=max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                pass
        for p in self._procs.values():
            if p.poll() is None:
                try:
                    os.killpg(p.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
                p.wait()

    @property
    def pids(self) -> dict[str, int]:
        """Process id of each child."""
        return {n: p.pid for n, p in self._procs.items()}


def node_command(name: str) -> list[str]:
    """Return the argv that starts node ``name`` with this interpreter."""
    return [sys.executable, '-m', f'quadfloat_ros.nodes.{name}']


def run_graph_processes(
    nodes: Sequence[NodeLaunch],
    config: Path,
    namespace: str,
    timeout_s: float | None = None,
    env: dict[str, str] | None = None,
    log=print,
) -> int:
    """Run the graph with each node in its own process; return the exit code."""
    sup = Supervisor(log=log)
    try:
        for node in nodes:
            sup.start(
                node.name,
                node_command(node.name) + ros_args(config, namespace, node.overrides),
                env=env,
            )
    except BaseException:
        sup.stop_all()
        raise
    finisher = 'scenario' if any(n.name == 'scenario' for n in nodes) else None
    return sup.wait(finisher, timeout_s)


def run_graph_in_process(
    nodes: Sequence[NodeLaunch],
    config: Path,
    namespace: str,
    timeout_s: float | None = None,
    log=print,
) -> int:
    """Run the graph with every node in this process on one executor."""
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from quadfloat_ros.nodes.runner import SignalStop

    with SignalStop() as stop:
        # Our handlers, not rclpy's: the context stays up until every node is closed.
        rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)
        return _run_in_process(nodes, config, namespace, timeout_s, log, stop)


def _run_in_process(
    nodes: Sequence[NodeLaunch], config: Path, namespace: str, timeout_s: float | None, log, stop
) -> int:
    import importlib

    import rclpy
    from rclpy.executors import ExternalShutdownException

    from quadfloat_ros.nodes import NODES
    from quadfloat_ros.nodes.runner import make_executor, spin_until_finished, tear_down
    from quadfloat_ros.params.schema import ConfigError

    executor = make_executor()
    built = []
    code = 0
    try:
        for spec in nodes:
            module, cls = NODES[spec.name]
            node_cls = getattr(importlib.import_module(module), cls)
            node = node_cls(cli_args=ros_args(config, namespace, spec.overrides))
            built.append(node)
            executor.add_node(node)
        finisher = next((n for n in built if getattr(n, 'finished', None) is not None), None)
        result = spin_until_finished(
            executor,
            finisher.finished if finisher else None,
            context=rclpy.get_default_context(),
            timeout_s=timeout_s,
            stop=stop,
        )
        if result is None:
            log(f'graph did not finish within {timeout_s} s')
            code = 1
        else:
            code = result
    except (KeyboardInterrupt, ExternalShutdownException):
        code = 130
    except ConfigError as exc:
        log(f'bad parameter: {exc}')
        code = 2
    except Exception as exc:
        log(f'graph stopped by an error: {type(exc).__name__}: {exc}')
        code = 1
    finally:
        tear_down(executor, built)
    return code
