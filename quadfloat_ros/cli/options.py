# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Options that several verbs of ``quadfloat`` share, each added by one function.

As ros2bag's ``add_standard_reader_args``: a verb calls the function where the option
stands in its help.  Options of one verb only stay in that verb's module.
"""

from __future__ import annotations

import argparse
from collections.abc import Mapping, Sequence
import dataclasses
from pathlib import Path

from quadfloat_ros.graph.description import GRAPH_ARGUMENTS

__all__ = [
    'DEFAULT_CONFIG_HELP',
    'DEFAULT_VIEW_PORT',
    'add_bag_argument',
    'add_config_option',
    'add_graph_options',
    'add_run_options',
    'add_view_option',
    'say_real_vehicle',
]

#: The help of ``--config`` where the verb says no more than this.
DEFAULT_CONFIG_HELP = 'configuration file'
#: Foxglove's default WebSocket port.
DEFAULT_VIEW_PORT = 8765


def add_config_option(
    parser: argparse.ArgumentParser,
    help: str = DEFAULT_CONFIG_HELP,
    metavar: str | None = None,
    aliases: Sequence[str] = (),
) -> None:
    """Add ``--config FILE``: the parameters file (``None``: the package's default).

    :param help: what the file is for in this verb.
    :param metavar: its name in the usage line (default ``CONFIG``).
    :param aliases: other spellings of the option (the value is ``args.config``).
    """
    parser.add_argument(
        '--config', *aliases, dest='config', type=Path, default=None, metavar=metavar, help=help
    )


def add_bag_argument(parser: argparse.ArgumentParser) -> None:
    """Add the positional ``bag``: the bag directory the verb reads."""
    parser.add_argument('bag', type=Path, help='the bag directory')


def add_run_options(parser: argparse.ArgumentParser) -> None:
    """Add how a verb runs its graph (``RUN_OPTIONS``, no launch argument):
    ``--single-process`` and ``--timeout``."""
    parser.add_argument(
        '--single-process', action='store_true', help='all nodes in one process on one executor'
    )
    parser.add_argument(
        '--timeout',
        type=float,
        default=None,
        help='wall seconds after which the run is stopped as failed',
    )


def add_view_option(parser: argparse.ArgumentParser, what: str) -> None:
    """Add ``--view [PORT]``: serve ``what`` to Foxglove (``quadfloat sim``, ``bag play``)."""
    parser.add_argument(
        '--view',
        type=int,
        nargs='?',
        const=DEFAULT_VIEW_PORT,
        default=None,
        metavar='PORT',
        help=f'serve {what} to Foxglove on ws://localhost:PORT (default {DEFAULT_VIEW_PORT}; '
        'see quadfloat view)',
    )


def add_graph_options(
    parser: argparse.ArgumentParser,
    names: Sequence[str] | None = None,
    config_aliases: Sequence[str] = (),
    helps: Mapping[str, str] | None = None,
) -> None:
    """Add the options of the graph (:data:`~quadfloat_ros.graph.description.GRAPH_ARGUMENTS`,
    the table the launch file's arguments come from too), in its order.

    :param names: only these arguments (by ``GraphArgument.name``); ``None``: every one.
    :param config_aliases: other spellings of ``--config`` (``quadfloat mission --params``).
    :param helps: ``{name: help}`` where the verb's meaning differs from the table's.
    """
    types = {'float': float, 'int': int, 'path': Path}
    for arg in GRAPH_ARGUMENTS:
        if names is not None and arg.name not in names:
            continue
        default = arg.default or None
        if helps and arg.name in helps:
            arg = dataclasses.replace(arg, help=helps[arg.name])
        if arg.kind == 'port':
            add_view_option(parser, 'the run')
        elif arg.kind == 'negated':
            parser.add_argument(arg.flag, action='store_true', help=arg.help)
        elif arg.kind == 'bool':
            parser.add_argument(
                arg.flag, choices=('true', 'false'), default=None, type=str.lower, help=arg.help
            )
        elif arg.flag == '--config':
            add_config_option(parser, arg.help, aliases=config_aliases)
        else:
            parser.add_argument(
                arg.flag,
                default=default,
                choices=arg.choices or None,
                type=types.get(arg.kind, str),
                metavar='DIR' if arg.name == 'record' else None,
                help=arg.help + (f' (default: {default})' if default else ''),
            )


def say_real_vehicle(verb: str, namespace: str) -> None:
    """Say, before a graph on a real vehicle (``--bridge``) starts, that the host does not
    arm it and how a user does."""
    ns = namespace.rstrip('/')
    print(
        f'quadfloat {verb}: a real vehicle: supervisor.auto_arm is off, and the battery and '
        'IMU calibration pre-arm checks are required; arm with the '
        f'{ns}/arm service (std_srvs/SetBool, data: true)',
        flush=True,
    )
