# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""``quadfloat sim``: run the node graph for one scenario, then stop it.

The options that change the graph come from the one table of them,
:data:`~quadfloat_ros.graph.description.GRAPH_ARGUMENTS` (the launch file's arguments too).
"""

from __future__ import annotations

import argparse
import sys

from quadfloat_ros.cli.options import add_graph_options, add_run_options, say_real_vehicle
from quadfloat_ros.cli.progress import start_sim_progress
from quadfloat_ros.cli.verb import Verb
from quadfloat_ros.graph.description import Graph, describe_graph, launch_options, launch_values
from quadfloat_ros.graph.launcher import run_graph

__all__ = ['VERB', 'add_arguments', 'graph_of', 'main']


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The graph's options, then how this command runs it (``RUN_OPTIONS``: no launch argument)."""
    add_graph_options(parser)
    add_run_options(parser)


def graph_of(args: argparse.Namespace) -> Graph:
    """The graph these options start: the one the launch file starts for the same values.

    The options are read as launch argument text (:func:`launch_values`, then
    :func:`launch_options`), so both sides go through one reader; ``--bridge`` implies
    ``--mode realtime`` (the vehicle runs in real time).
    """
    values = launch_values(vars(args))
    if args.bridge:
        values['mode'] = 'realtime'
    return describe_graph(launch_options(values))


def main(args: argparse.Namespace) -> int:
    """Say what runs, then run the graph with its progress on stderr; the graph's exit code."""
    graph = graph_of(args)
    print(
        f'quadfloat sim: scenario {graph.scenario.name!r}, {graph.duration_s} s sim time, '
        f'{"realtime" if args.bridge else args.mode}, '
        f'namespace {graph.namespace or "/"}, '
        f'{"one process" if args.single_process else "one process per node"}: '
        f'{", ".join(n.name for n in graph.nodes)}',
        flush=True,
    )
    if args.bridge:
        say_real_vehicle('sim', graph.namespace)
    # Sim time, real-time factor and ETA from the graph's /clock, on stderr.
    stop_progress = start_sim_progress(graph.duration_s, graph.namespace, sys.stderr)
    try:
        return run_graph(graph, single_process=args.single_process, timeout_s=args.timeout)
    finally:
        stop_progress()


VERB = Verb(
    'sim',
    help='run the whole node graph on simulated time',
    description='Start the graph (scenario, mixer, controller, drivers, '
    'plant) from one configuration file, run one scenario, '
    'stop everything when it ends.',
    add_arguments=add_arguments,
    main=main,
)
