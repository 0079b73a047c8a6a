# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The one ``main()`` shape every node executable shares.

``ros2 run quadfloat_ros NAME [--ros-args ...]`` and ``quadfloat node NAME`` both end
here: ``--help``, else the node run by :func:`quadfloat_ros.ros.process.run_nodes`
(a bad parameter stops it with a message naming the parameter, exit code 2).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
import math
import sys

from rclpy.node import Node

from quadfloat_ros.errors import ExitCode
from quadfloat_ros.params import ConfigError
from quadfloat_ros.ros.process import die_with_parent_if_asked, run_nodes

__all__ = ['check_numbers', 'run_node', 'usage']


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
    :param executor_kind: see :func:`quadfloat_ros.ros.process.make_executor`.
    :return: the future's result; after a signal ``signal_exit_code``; 1 on an error (or
        when the node reports one in its ``error`` attribute after closing); 2 on a bad
        parameter.
    """
    die_with_parent_if_asked()
    args: list[str] = list(sys.argv if argv is None else argv)
    user_args = args[1 : args.index('--ros-args')] if '--ros-args' in args else args[1:]
    if '-h' in user_args or '--help' in user_args:
        print(usage(name, summary))
        return ExitCode.OK
    return run_nodes(
        [(name, factory)],
        init_args=args,
        label=f'{name}:',
        log=lambda text: print(text, file=sys.stderr),
        done_attr=done_attr,
        signal_exit_code=signal_exit_code,
        executor_kind=executor_kind,
    )
