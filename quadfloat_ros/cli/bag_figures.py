# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The figure and JSON outputs of the verbs that judge a recorded run (``validate``,
``analyze``): their options and where the files go."""

from __future__ import annotations

import argparse
from collections.abc import Callable
import json
from pathlib import Path
from typing import Any

from quadfloat_ros.analysis import plotting

__all__ = ['add_figure_options', 'output_dir', 'plots_dir', 'write_figures']


def add_figure_options(parser: argparse.ArgumentParser) -> None:
    """``--namespace``, ``--out DIR``, ``--no-plots`` and ``--json FILE``."""
    parser.add_argument(
        '--namespace',
        default=None,
        help="the vehicle's namespace in the bag (default: the only one)",
    )
    parser.add_argument(
        '--out',
        '--plots',
        dest='plots',
        type=Path,
        default=None,
        metavar='DIR',
        help='directory for the PNG figures (default: <bag>_plots beside the '
        'bag, e.g. runs/ystep_plots for runs/ystep); the path written is '
        'printed',
    )
    parser.add_argument('--no-plots', action='store_true', help='print the table only')
    parser.add_argument(
        '--json', type=Path, default=None, metavar='FILE', help='also write the figures as JSON'
    )


def plots_dir(args: argparse.Namespace) -> Path | None:
    """``--out DIR``, else ``<bag>_plots`` beside the bag (never the current directory);
    None with ``--no-plots``."""
    return None if args.no_plots else output_dir(args)


def output_dir(args: argparse.Namespace) -> Path:
    """``--out DIR``, else ``<bag>_plots`` beside the bag, whether plots are drawn or not."""
    if args.plots is not None:
        return Path(args.plots)
    bag = Path(args.bag)
    if bag.name in ('', '..'):  # '.', '..': the directory's own name
        bag = bag.resolve()
    return bag.with_name(f'{bag.name}_plots')


def write_figures(
    args: argparse.Namespace,
    name: str,
    draw: Callable[[], Any] | None,
    figures: Callable[[], dict[str, Any]],
) -> None:
    """Save the figure ``name`` in :func:`plots_dir` (unless ``--no-plots`` or nothing to
    draw) and, with ``--json FILE``, the bag's figures as JSON.

    :param draw: returns the figure to save; ``None``: nothing to draw.
    :param figures: returns the numbers for ``--json``.
    """
    plots = plots_dir(args)
    if plots is not None and draw is not None:
        print(f'plot: {plotting.save(draw(), plots / name)[0]}')
    if args.json is not None:
        args.json.write_text(json.dumps({'bag': str(args.bag), **figures()}, indent=2))
