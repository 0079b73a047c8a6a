# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""``quadfloat view``: serve a running graph (or a bag being played) to Foxglove.

Runs the ``view`` node (:mod:`quadfloat_ros.nodes.view`) with the graph's command line
(:func:`quadfloat_ros.graph.description.ros_args`: the parameters file, sim time, the
namespace and its ``/clock`` remap), so it sees exactly what the graph's nodes see.
``quadfloat sim --view`` and ``quadfloat bag play --view`` start the same node beside
the graph or the player.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

__all__ = [
    'DEFAULT_PORT',
    'add_view_command',
    'view_argv',
    'add_view_option',
    'start_view_process',
    'stop_view_process',
]

#: Foxglove's default WebSocket port.
DEFAULT_PORT = 8765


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
    from quadfloat_ros.graph.description import ros_args
    from quadfloat_ros.params import default_config_path

    overrides: dict[str, Any] = {}
    if port is not None:
        overrides['view.port'] = int(port)
    if host is not None:
        overrides['view.host'] = host
    if frame_prefix:
        overrides['frame_prefix'] = frame_prefix
    params = Path(config or default_config_path()).resolve()
    return ros_args(params, namespace, overrides)


def _cmd_view(args: argparse.Namespace) -> int:
    if args.render is not None:
        return _render(args)
    from quadfloat_ros.nodes.view import main

    return main(
        ['view'] + view_argv(args.port, args.namespace, args.config, args.host, args.frame_prefix)
    )


def _render(args: argparse.Namespace) -> int:
    from quadfloat_ros.params import load_config
    from quadfloat_ros.view.render import render_bag
    from quadfloat_ros.view.scene import Scene

    scene = Scene.from_config(load_config(args.config), args.frame_prefix)
    for path in render_bag(args.render, args.out, scene, args.at, args.namespace):
        print(f'wrote {path}')
    return 0


def add_view_option(parser: argparse.ArgumentParser, what: str) -> None:
    """Add ``--view [PORT]`` to a command's parser (``quadfloat sim``, ``bag play``)."""
    parser.add_argument(
        '--view',
        type=int,
        nargs='?',
        const=DEFAULT_PORT,
        default=None,
        metavar='PORT',
        help=f'serve {what} to Foxglove on ws://localhost:PORT (default {DEFAULT_PORT}; '
        'see quadfloat view)',
    )


def add_view_command(sub: Any) -> None:
    """Add ``quadfloat view`` to the subcommands."""
    p = sub.add_parser(
        'view',
        help='serve the running graph to Foxglove (live 3D view)',
        description='Serve every topic of a namespace, a 3D scene (pool or pipe, '
        'water, hull, rotors, thrust arrows, LiDAR beams, setpoint) and the TF tree to '
        'the Foxglove app over its WebSocket protocol (foxglove-sdk). Open '
        'ws://localhost:PORT in Foxglove and import foxglove/quadfloat.json '
        '(docs/view.md). Runs until Ctrl-C.',
    )
    p.add_argument(
        '--port',
        type=int,
        default=None,
        help=f'TCP port (default: view.port of the configuration, {DEFAULT_PORT}; 0: any free)',
    )
    p.add_argument(
        '--host',
        default=None,
        help='address to listen on (default: view.host, 127.0.0.1: this machine only)',
    )
    p.add_argument('--namespace', default='', help='namespace of the graph, e.g. /qf1')
    p.add_argument(
        '--config',
        type=Path,
        default=None,
        help='configuration file (default: config/quadfloat.yaml)',
    )
    p.add_argument(
        '--frame-prefix',
        default='',
        help="prefix of the frame ids, as the recorder's frame_prefix (e.g. qf1/)",
    )
    p.add_argument(
        '--render',
        type=Path,
        default=None,
        metavar='BAG',
        help='instead of serving: draw the scene of a recorded run (matplotlib) into --out',
    )
    p.add_argument(
        '--at',
        type=float,
        default=None,
        metavar='S',
        help='with --render: sim seconds after the first ground truth (default: the end)',
    )
    p.add_argument(
        '--out',
        type=Path,
        default=Path('out/view/scene.png'),
        metavar='PNG',
        help='with --render: the PNG (an SVG twin is written beside it)',
    )
    p.set_defaults(func=_cmd_view)


def start_view_process(port: int, namespace: str = '') -> Any:
    """Start the view node as a child process (dies with this one); return its Popen."""
    import subprocess
    import sys

    from quadfloat_ros.graph.launcher import child_env

    # The child sets its own death signal at start (no preexec_fn: unsafe with threads).
    return subprocess.Popen(
        [sys.executable, '-m', 'quadfloat_ros.nodes.view'] + view_argv(port, namespace),
        env=child_env(),
        stdin=subprocess.DEVNULL,
    )


def stop_view_process(proc: Any) -> None:
    """Stop a view started by :func:`start_view_process` (SIGINT, then SIGKILL)."""
    import signal
    import subprocess

    if proc is None or proc.poll() is not None:
        return
    proc.send_signal(signal.SIGINT)
    try:
        proc.wait(timeout=10)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
