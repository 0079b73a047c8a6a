# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""``quadfloat view``: serve a running graph (or a bag being played) to Foxglove.

The view node runs with the graph's own command line (:func:`view_argv`), so it sees what
the graph's nodes see; ``sim --view`` and ``bag play --view`` start it beside them
(:func:`start_view_process`).  Not the node itself: :mod:`quadfloat_ros.nodes.view`.
"""

from __future__ import annotations

import argparse
from pathlib import Path
import signal
import subprocess
import sys
from typing import Any

from quadfloat_ros.cli.errors import ExitCode
from quadfloat_ros.cli.options import DEFAULT_VIEW_PORT, add_config_option
from quadfloat_ros.cli.verb import Verb
from quadfloat_ros.graph.description import ros_args
from quadfloat_ros.params import default_config_path, load_config
from quadfloat_ros.ros.process import child_env
from quadfloat_ros.view.render import render_bag
from quadfloat_ros.view.scene import Scene

# The view node loads rclpy: main imports it, so that --help does not.

__all__ = [
    'VERB',
    'add_arguments',
    'main',
    'start_view_process',
    'stop_view_process',
    'view_argv',
]


def view_argv(
    port: int | None,
    namespace: str = '',
    config: Path | None = None,
    host: str | None = None,
    frame_prefix: str = '',
) -> list[str]:
    """The argv (after the executable) that runs the view node like a node of the graph.

    :param port: ``view.port`` (None: the configuration's).
    :param namespace: the graph's namespace (``''``: none).
    :param config: the parameters file (None: the package's default).
    :param host: ``view.host`` (None: the configuration's).
    :param frame_prefix: the frame prefix of the scene and transforms.
    """
    overrides: dict[str, Any] = {}
    if port is not None:
        overrides['view.port'] = int(port)
    if host is not None:
        overrides['view.host'] = host
    if frame_prefix:
        overrides['frame_prefix'] = frame_prefix
    params = Path(config or default_config_path()).resolve()
    return ros_args(params, namespace, overrides)


def main(args: argparse.Namespace) -> int:
    """Run the view node until Ctrl-C; with ``--render BAG``, draw a recorded run instead."""
    if args.render is not None:
        scene = Scene.from_config(load_config(args.config), args.frame_prefix)
        for path in render_bag(args.render, args.out, scene, args.at, args.namespace):
            print(f'wrote {path}')
        return ExitCode.OK
    from quadfloat_ros.nodes.view import main as view_node_main

    return view_node_main(
        ['view'] + view_argv(args.port, args.namespace, args.config, args.host, args.frame_prefix)
    )


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The port and address to serve on, the graph's namespace and configuration, and
    ``--render`` with its options."""
    parser.add_argument(
        '--port',
        type=int,
        default=None,
        help=f'TCP port (default: view.port of the configuration, {DEFAULT_VIEW_PORT}; '
        '0: any free)',
    )
    parser.add_argument(
        '--host',
        default=None,
        help='address to listen on (default: view.host, 127.0.0.1: this machine only)',
    )
    parser.add_argument('--namespace', default='', help='namespace of the graph, e.g. /qf1')
    add_config_option(parser, 'configuration file (default: config/quadfloat.yaml)')
    parser.add_argument(
        '--frame-prefix',
        default='',
        help="prefix of the frame ids, as the recorder's frame_prefix (e.g. qf1/)",
    )
    parser.add_argument(
        '--render',
        type=Path,
        default=None,
        metavar='BAG',
        help='instead of serving: draw the scene of a recorded run (matplotlib) into --out',
    )
    parser.add_argument(
        '--at',
        type=float,
        default=None,
        metavar='S',
        help='with --render: sim seconds after the first ground truth (default: the end)',
    )
    parser.add_argument(
        '--out',
        type=Path,
        default=Path('out/view/scene.png'),
        metavar='PNG',
        help='with --render: the PNG (an SVG twin is written beside it)',
    )


def start_view_process(port: int, namespace: str = '') -> Any:
    """Start the view node as a child process (dies with this one); return its Popen."""
    # The child sets its own death signal at start (no preexec_fn: unsafe with threads).
    return subprocess.Popen(
        [sys.executable, '-m', 'quadfloat_ros.nodes.view'] + view_argv(port, namespace),
        env=child_env(),
        stdin=subprocess.DEVNULL,
    )


def stop_view_process(proc: Any) -> None:
    """Stop a view started by :func:`start_view_process` (SIGINT, then SIGKILL)."""
    if proc is None or proc.poll() is not None:
        return
    proc.send_signal(signal.SIGINT)
    try:
        proc.wait(timeout=10)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


VERB = Verb(
    'view',
    help='serve the running graph to Foxglove (live 3D view)',
    description='Serve every topic of a namespace, a 3D scene (pool or pipe, '
    'water, hull, rotors, thrust arrows, LiDAR beams, setpoint) and the TF tree to '
    'the Foxglove app over its WebSocket protocol (foxglove-sdk). Open '
    'ws://localhost:PORT in Foxglove and import foxglove/quadfloat.json '
    '(docs/view.md). Runs until Ctrl-C.',
    add_arguments=add_arguments,
    main=main,
)
