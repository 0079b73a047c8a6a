# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""``quadfloat mission FILE``: run a pipe mission on the node graph until it is done or stopped.

The graph is ``quadfloat sim``'s with ``GraphOptions.mission`` (the ``mission`` node in
place of the scenario and the LiDAR driver: docs/mission.md, The mission on the graph),
its options the graph table's (:func:`~quadfloat_ros.cli.options.add_graph_options`).
The progress (phase, station) comes from ``mission/status``; :class:`MissionProgress` is
pure (the caller passes the statuses in).
"""

from __future__ import annotations

import argparse
import importlib
from pathlib import Path
import sys
import threading
from typing import Any, TextIO

from quadfloat_ros.cli.errors import ExitCode
from quadfloat_ros.cli.options import add_graph_options, add_run_options, say_real_vehicle
from quadfloat_ros.cli.verb import Verb
from quadfloat_ros.graph.description import Graph, describe_graph, launch_options, launch_values
from quadfloat_ros.graph.launcher import run_graph
from quadfloat_ros.mission.status import MissionStatus

__all__ = ['VERB', 'MissionProgress', 'add_arguments', 'graph_of', 'main', 'outcome_code']

#: The graph's options ``quadfloat mission`` takes (``quadfloat sim``'s, by name).
MISSION_GRAPH_OPTIONS = (
    'duration',
    'mode',
    'namespace',
    'params_file',
    'seed',
    'stats',
    'record',
    'bridge',
    'view',
    'disturbance_feedforward',
    'log_level',
)
#: The module that writes a mission's report from its bag (imported when recording).
REPORT_MODULE = 'quadfloat_ros.analysis.mission_bag'


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The mission file, the graph's options it takes, how the graph runs."""
    parser.add_argument('file', type=Path, help='the mission file (YAML, docs/mission.md)')
    add_graph_options(
        parser,
        MISSION_GRAPH_OPTIONS,
        config_aliases=('--params',),
        helps={
            'duration': 'sim seconds after which the run ends if the mission has not '
            '(exit code 1); unset: until the mission is done or stopped'
        },
    )
    add_run_options(parser)


def graph_of(args: argparse.Namespace) -> Graph:
    """The mission graph these options start (``--bridge`` implies ``--mode realtime``).

    :raises ConfigError: a bad option or parameters file.
    :raises MissionFileError: a bad mission file (naming the file and the key).
    """
    values = launch_values(vars(args))
    values['mission'] = str(args.file)
    if args.bridge:
        values['mode'] = 'realtime'
    return describe_graph(launch_options(values))


class MissionProgress:
    """Lines of a mission's progress: one each time the phase or the station changes.

    :param out: where the lines go.
    """

    def __init__(self, out: TextIO) -> None:
        self._out = out
        self._shown: tuple[str, int, str] | None = None
        #: The newest status seen, and its stamp (s).
        self.last: MissionStatus | None = None
        self.last_t_s = 0.0

    def update(self, t_s: float, status: MissionStatus) -> None:
        """Take the status of sim time ``t_s``; write a line when something changed."""
        self.last, self.last_t_s = status, t_s
        key = (status.phase, status.station, status.cause)
        if key == self._shown:
            return
        self._shown = key
        where = f', station {status.station}' if status.station >= 0 else ''
        cause = f' ({status.cause})' if status.cause else ''
        self._out.write(
            f'quadfloat mission: {t_s:7.2f} s  {status.phase}{where}{cause}, '
            f'x setpoint {status.setpoint_x_m:.2f} m, along-pipe 1-sigma '
            f'{status.along_std_m:.3f} m\n'
        )
        self._out.flush()

    def outcome(self) -> str:
        """The run's last line: done, stopped with its cause, or not ended."""
        s = self.last
        if s is None:
            return 'quadfloat mission: no mission/status seen: the mission did not run'
        if s.phase == 'done':
            return f'quadfloat mission: done at {self.last_t_s:.2f} s'
        if s.phase == 'stopped':
            detail = f': {s.detail}' if s.detail else ''
            return (
                f'quadfloat mission: stopped at {self.last_t_s:.2f} s, failsafe({s.cause}){detail}'
            )
        return f'quadfloat mission: not ended at {self.last_t_s:.2f} s (phase {s.phase})'


def outcome_code(graph_code: int, last: MissionStatus | None) -> int:
    """The exit code: the graph's failure first, then 0 only when the mission is done."""
    if graph_code != 0:
        return graph_code
    return ExitCode.OK if last is not None and last.phase == 'done' else ExitCode.FAILURE


def _watch_status(namespace: str, progress: MissionProgress, stop: threading.Event) -> Any:
    """Feed ``progress`` from ``mission/status`` (reliable, the newest a few times a second)."""
    from quadfloat_ros.cli.progress import watch_topic
    from quadfloat_ros.mission.errors import MissionLogicError
    from quadfloat_ros.mission.status import status_from_entry
    from quadfloat_ros.ros.diagnostics_pub import entry_from_msg

    lock = threading.Lock()

    def on_status(msg: Any) -> None:
        try:
            status = status_from_entry(entry_from_msg(msg.status[0]))
        except (IndexError, MissionLogicError):
            return
        stamp = msg.header.stamp
        with lock:
            progress.update(stamp.sec + stamp.nanosec / 1e9, status)

    topic = f'{namespace.rstrip("/")}/mission/status' if namespace else '/mission/status'
    return watch_topic(
        topic,
        'diagnostic_msgs/msg/DiagnosticArray',
        on_status,
        stop,
        reliable=True,
        raw=False,
        node_name='quadfloat_mission_progress',
    )


def _write_report(bag: Path) -> None:
    """The mission's report beside its bag (the report module's), if this tree has it."""
    try:
        module = importlib.import_module(REPORT_MODULE)
    except ModuleNotFoundError:
        print(f'quadfloat mission: no {REPORT_MODULE} here: no report written', flush=True)
        return
    out = bag.parent / f'{bag.name}-report'
    module.write_mission_report(bag, out)
    print(f'quadfloat mission: report in {out}', flush=True)


def main(args: argparse.Namespace) -> int:
    """Say what runs, run the graph until the mission ends, say how it ended."""
    graph = graph_of(args)
    mission = graph.mission
    assert mission is not None
    mode = 'realtime' if args.bridge else args.mode
    print(
        f'quadfloat mission: {mission.mission.name!r} from {args.file}: '
        f'{len(mission.stations)} stations in a {mission.pipe.length_m} m pipe, {mode}, '
        f'{"one process" if args.single_process else "one process per node"}: '
        f'{", ".join(n.name for n in graph.nodes)}',
        flush=True,
    )
    if args.bridge:
        say_real_vehicle('mission', graph.namespace)
    progress = MissionProgress(sys.stdout)
    stop = threading.Event()
    watcher = _watch_status(graph.namespace, progress, stop)
    try:
        code = run_graph(graph, single_process=args.single_process, timeout_s=args.timeout)
    finally:
        stop.set()
        watcher.join(timeout=5.0)
    print(progress.outcome(), flush=True)
    if args.record is not None and code == 0:
        _write_report(Path(args.record))
    return outcome_code(code, progress.last)


VERB = Verb(
    'mission',
    help='run a pipe mission on the node graph',
    description='Start the mission graph (the mission node in place of the '
    "scenario and the LiDAR driver, the mission file's pipe and "
    'current in every node) and run it until the mission is done '
    'or stopped; exit code 0 only when it is done.',
    add_arguments=add_arguments,
    main=main,
)
