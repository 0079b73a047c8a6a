# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The ``quadfloat`` command: the table of its verbs, and the one place where an error a verb
lets through becomes an exit code.

Each verb is a module of this package (``add_arguments``, ``main``); none is written here.
"""

from __future__ import annotations

import argparse
import contextlib
import sys

from quadfloat_ros.cli import (
    analyze,
    bag,
    check_config,
    identify,
    mission,
    montecarlo,
    node,
    paper,
    params,
    sim,
    status,
    teensy,
    tune,
    urdf,
    validate,
    view,
)
from quadfloat_ros.cli.errors import ExitCode, bag_warnings_as_lines, is_bad_input
from quadfloat_ros.cli.verb import Verb, add_verbs

__all__ = ['VERBS', 'build_parser', 'main', 'run']

#: The verbs of ``quadfloat``, in the order of its help.
VERBS: tuple[Verb, ...] = (
    check_config.VERB,
    paper.VERB,
    params.VERB,
    urdf.VERB,
    node.VERB,
    sim.VERB,
    mission.VERB,
    identify.VERB,
    tune.VERB,
    bag.VERB,
    bag.DEPRECATED_RECORD,
    bag.DEPRECATED_PLAY,
    validate.VERB,
    analyze.VERB,
    view.VERB,
    teensy.VERB,
    status.VERB,
    montecarlo.VERB,
)


def build_parser() -> argparse.ArgumentParser:
    """Return the parser of every verb (each has its own ``--help``)."""
    parser = argparse.ArgumentParser(
        prog='quadfloat',
        description='Quad-float amphibious quad-rotor: simulation, control, bags.',
    )
    add_verbs(parser, VERBS, dest='command', metavar='COMMAND')
    return parser


def run(args: argparse.Namespace) -> int:
    """Run the parsed command line's verb; return its exit code.

    Bad input (:func:`~quadfloat_ros.cli.errors.is_bad_input`) ends with one line on
    stderr, ``quadfloat VERB: error: MESSAGE``, and :attr:`ExitCode.USAGE`, never a
    traceback; Ctrl-C with :attr:`ExitCode.INTERRUPTED`; any other error is a bug and
    shows as one.
    """
    verb: Verb = args.verb
    assert verb.main is not None, f'{args.command}: a group, its verb is required'
    reported = bag_warnings_as_lines(args.command) if verb.reads_bags else contextlib.nullcontext()
    try:
        with reported:
            return int(verb.main(args))
    except KeyboardInterrupt:
        return ExitCode.INTERRUPTED
    except Exception as exc:
        if not is_bad_input(exc):
            raise
        print(f'quadfloat {args.command}: error: {exc}', file=sys.stderr)
        return ExitCode.USAGE


def main(argv: list[str] | None = None) -> int:
    """Run the ``quadfloat`` command line; return the exit code."""
    return run(build_parser().parse_args(argv))


if __name__ == '__main__':
    sys.exit(main())
