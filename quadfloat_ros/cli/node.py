# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""``quadfloat node NAME``: run one node of the graph, as ``ros2 run quadfloat_ros NAME``."""

from __future__ import annotations

import argparse
import importlib

from quadfloat_ros.cli.errors import UsageError
from quadfloat_ros.cli.verb import Verb
from quadfloat_ros.nodes import NODES
from quadfloat_ros.nodes.node_help import node_list

__all__ = ['VERB', 'add_arguments', 'main']


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The node's name, then everything for the node itself."""
    parser.add_argument('name', help='the node to run: ' + ', '.join(NODES))
    parser.add_argument(
        'ros_args', nargs=argparse.REMAINDER, help='--ros-args ... passed to the node'
    )


def main(args: argparse.Namespace) -> int:
    """Run the node's ``main`` (its module is imported only now: it loads rclpy)."""
    if args.name not in NODES:
        raise UsageError(f'unknown node {args.name!r} (known: {", ".join(NODES)})')
    module = importlib.import_module(NODES[args.name][0])
    return int(module.main([args.name] + list(args.ros_args)))


VERB = Verb(
    'node',
    help='run one node (as ros2 run quadfloat_ros NAME)',
    description='Run one node of the graph; arguments after NAME\n'
    '(e.g. --ros-args --params-file FILE) go to the node;\n'
    'quadfloat node NAME --help prints its topics and '
    'parameters.',
    add_arguments=add_arguments,
    main=main,
    parser_options={
        'formatter_class': argparse.RawDescriptionHelpFormatter,
        'epilog': 'nodes:\n' + node_list(NODES),
    },
)
