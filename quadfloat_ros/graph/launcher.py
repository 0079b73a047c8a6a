# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Bring up the node graph, as ``ros2 launch`` would: a process per node, or all in one.

:func:`run_graph` is what ``quadfloat sim`` and ``quadfloat paper`` call; a
:class:`Supervisor` starts, watches and stops the processes.  Not the graph's description
(:mod:`quadfloat_ros.graph.description`), nor how a process runs its nodes
(:mod:`quadfloat_ros.ros.process`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
import os
from pathlib import Path
import signal
import subprocess
import sys
import time
from types import FrameType

# The graph's one description (also the launch file's): which nodes, in which order, with
# which parameters and remaps.
from quadfloat_ros.graph.description import GRAPH_NODES, Graph, NodeLaunch, ros_args
from quadfloat_ros.ros.process import child_env

__all__ = [
    'GRAPH_NODES',
    'NodeLaunch',
    'Supervisor',
    'ros_args',
    'node_command',
    'run_graph',
    'run_graph_processes',
    'run_graph_in_process',
    'run_recorded_processes',
    'drive_lifecycle',
]

#: The nodes whose exit 0 ends a graph's run (a graph has one of them at most).
FINISHERS = ('scenario', 'mission')
GRACE_S = 5.0
POLL_S = 0.05
#: Where the supervisor's own lines go.
Log = Callable[[str], None]
#: Wall seconds the recorder may take to open its bag before a recorded run gives up.
RECORDER_START_TIMEOUT_S = 60.0


def _stderr(text: str) -> None:
    print(text, file=sys.stderr, flush=True)


class Supervisor:
    """Start processes, watch them, stop them all.

    The nodes get the YAML through ``--ros-args --params-file`` and the namespace through
    ``-r __ns:=``, exactly what ``ros2 run`` would give them.  The graph stops when the
    scenario node finishes (exit 0) or, naming it, as soon as any node dies (non-zero);
    Ctrl-C / SIGTERM go to the nodes, SIGKILL after a grace period.  No orphan is left:
    the children run in their own session, are killed by the kernel if the supervisor
    itself dies (PR_SET_PDEATHSIG, :func:`~quadfloat_ros.ros.process.child_env`), and are
    reaped before it returns.
    """

    def __init__(self, log: Log = print) -> None:
        self._procs: dict[str, subprocess.Popen] = {}
        self._log = log
        self._stop_requested: int | None = None

    def start(self, name: str, argv: Sequence[str], env: dict[str, str] | None = None) -> None:
        """Start one child process under the name ``name``."""
        # No preexec_fn (unsafe with threads): the child sets its own death signal.
        self._procs[name] = subprocess.Popen(
            list(argv),
            env=child_env(env),
            start_new_session=True,
            stdin=subprocess.DEVNULL,
        )

    def _on_signal(self, signum: int, _frame: FrameType | None) -> None:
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

    def stop_all(self, grace_s: float = GRACE_S) -> None:
        """SIGINT every child still running, then SIGKILL after ``grace_s``."""
        alive = [p for p in self._procs.values() if p.poll() is None]
        for p in alive:
            try:
                os.killpg(p.pid, signal.SIGINT)
            except ProcessLookupError:
                pass
        deadline = time.monotonic() + grace_s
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
    def procs(self) -> dict[str, subprocess.Popen]:
        """The child process of each name."""
        return dict(self._procs)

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
    log: Log = print,
) -> int:
    """Run the graph with each node in its own process; return the exit code."""
    sup = Supervisor(log=log)
    try:
        for node in nodes:
            sup.start(
                node.name,
                node_command(node.name)
                + ros_args(config, namespace, node.overrides, node.log_level, node.remaps),
                env=env,
            )
    except BaseException:
        sup.stop_all()
        raise
    managed = [n for n in nodes if n.transitions]
    if managed:
        procs = sup.procs
        up = drive_lifecycle(
            managed,
            namespace,
            alive=lambda: all(p.poll() is None for p in procs.values()),
            log=log,
        )
        if not up:
            sup.stop_all()
            return 1
    # The node whose end is the run's: the scenario, or a mission graph's mission.
    finisher = next((n.name for n in nodes if n.name in FINISHERS), None)
    return sup.wait(finisher, timeout_s)


def drive_lifecycle(
    nodes: Sequence[NodeLaunch],
    namespace: str,
    *,
    alive: Callable[[], bool],
    log: Log,
) -> bool:
    """Drive the managed nodes' startup transitions through their services.

    :return: whether every one succeeded (see :func:`quadfloat_ros.graph.lifecycle.
        drive_transitions`).
    """
    from quadfloat_ros.graph.lifecycle import drive_transitions

    return drive_transitions(nodes, namespace, alive=alive, log=log)


def run_recorded_processes(
    nodes: Sequence[NodeLaunch],
    config: Path,
    namespace: str,
    timeout_s: float | None,
    log: Log = _stderr,
) -> int:
    """Run the graph with a process per node, the recorder first.

    All the graph's processes start at once, and a lockstep plant runs as soon as the
    chain answers it, so a recorder started alongside would miss the first samples.
    Here the recorder starts alone; the graph starts once its bag is open (its topics
    subscribed); when the graph has stopped, the recorder gets SIGINT, closes the bag
    and reports.

    :param nodes: the graph's node list, the recorder among them.
    :param config: the parameters file.
    :param namespace: the graph's namespace.
    :param timeout_s: the graph's timeout.
    :param log: where the supervisor's own lines go.
    :return: the graph's exit code (1 if the recorder did not start or failed).
    """
    rec = next(n for n in nodes if n.name == 'recorder')
    bag = Path(rec.overrides['output'])
    recorder = Supervisor(log=log)
    recorder.start(
        'recorder',
        node_command('recorder') + ros_args(config, namespace, rec.overrides, rec.log_level),
    )
    proc = recorder.procs['recorder']
    code = 1
    try:
        deadline = time.monotonic() + RECORDER_START_TIMEOUT_S
        while not (bag / 'metadata.yaml').exists():
            if proc.poll() is not None:
                log(
                    f'quadfloat sim: the recorder stopped at start (exit code '
                    f'{proc.returncode}): not running the graph'
                )
                return proc.returncode or 1
            if time.monotonic() > deadline:
                log(
                    f'quadfloat sim: the recorder did not open {bag} within '
                    f'{RECORDER_START_TIMEOUT_S:.0f} s'
                )
                return 1
            time.sleep(POLL_S)
        rest = [n for n in nodes if n.name != 'recorder']
        code = run_graph_processes(rest, config, namespace, timeout_s=timeout_s, log=log)
    finally:
        recorder.stop_all(grace_s=2 * GRACE_S)  # closing a long bag takes a while
    if proc.returncode != 0:
        log(
            f'quadfloat sim: the recorder exited with code {proc.returncode}; '
            f'{bag} may need `quadfloat bag repair`'
        )
        return code or 1
    return code


def run_graph(
    graph: Graph,
    *,
    single_process: bool = False,
    timeout_s: float | None = None,
    log: Log = print,
) -> int:
    """Run a described graph until its scenario ends; return the exit code.

    :param graph: from :func:`quadfloat_ros.graph.description.describe_graph`.
    :param single_process: every node in this process, on one executor; otherwise a
        process per node (and the recorder, if any, first: :func:`run_recorded_processes`).
    :param timeout_s: stop (exit code 1) when the graph has not finished by then.
    :param log: where the supervisor's own lines go.
    :return: 0 when the scenario finished, 1 on a failure or the timeout, 2 on a bad
        parameter, 128 + the signal after SIGINT / SIGTERM.
    """
    nodes, config, ns = list(graph.nodes), graph.params_file, graph.namespace
    if single_process:
        return run_graph_in_process(nodes, config, ns, timeout_s=timeout_s, log=log)
    if any(n.name == 'recorder' for n in nodes):
        return run_recorded_processes(nodes, config, ns, timeout_s, log=log)
    return run_graph_processes(nodes, config, ns, timeout_s=timeout_s, log=log)


def run_graph_in_process(
    nodes: Sequence[NodeLaunch],
    config: Path,
    namespace: str,
    timeout_s: float | None = None,
    log: Log = print,
) -> int:
    """Run the graph with every node in this process on one executor."""
    import importlib

    from rclpy.lifecycle import TransitionCallbackReturn
    from rclpy.node import Node

    from quadfloat_ros.nodes import NODES
    from quadfloat_ros.ros.process import run_nodes

    def factory(spec: NodeLaunch) -> Callable[[], Node]:
        module, cls = NODES[spec.name]
        node_cls = getattr(importlib.import_module(module), cls)
        return lambda: node_cls(
            cli_args=ros_args(config, namespace, spec.overrides, remaps=spec.remaps)
        )

    def bring_up(built: Sequence[Node]) -> bool:
        for spec, node in zip(nodes, built):
            for label in spec.transitions:  # a managed node: bring it up
                if getattr(node, f'trigger_{label}')() != TransitionCallbackReturn.SUCCESS:
                    log(f'{spec.name}: {label} failed (its log says why): stopping the graph')
                    return False
        return True

    # One process: the graph's log level is the process's (rcl reads it at init).
    level = next((n.log_level for n in nodes if n.log_level), None)
    return run_nodes(
        [(spec.name, factory(spec)) for spec in nodes],
        init_args=['--ros-args', '--log-level', level] if level else [],
        label='graph',
        log=log,
        bring_up=bring_up,
        timeout_s=timeout_s,
        add_as_built=True,
    )
