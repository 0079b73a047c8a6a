# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""What a verb of ``quadfloat`` is (:class:`Verb`), and :func:`add_verbs`, which puts a table
of them on a parser (the top one, or a group's: ``bag``, ``teensy``)."""

from __future__ import annotations

import argparse
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

__all__ = ['Verb', 'add_verbs']


@dataclass(frozen=True)
class Verb:
    """One verb: its texts in the help, its arguments, and what it runs.

    :ivar name: the word on the command line.
    :ivar help: its line in the list of verbs.
    :ivar description: the text under its usage line.
    :ivar add_arguments: adds its options and positionals to its parser.
    :ivar main: runs it on the parsed arguments and returns the exit code; ``None`` for
        a group (``bag``, ``teensy``), each of whose verbs has its own.
    :ivar reads_bags: the bag layer's warnings print as one line each
        (:func:`~quadfloat_ros.cli.errors.bag_warnings_as_lines`).
    :ivar parser_options: further ``add_parser`` keywords (``aliases``, ``epilog``, ...).
    """

    name: str
    help: str
    description: str
    add_arguments: Callable[[argparse.ArgumentParser], None]
    main: Callable[[argparse.Namespace], int] | None
    reads_bags: bool = False
    parser_options: Mapping[str, Any] = field(default_factory=dict)


def add_verbs(
    parser: argparse.ArgumentParser,
    verbs: Sequence[Verb],
    *,
    dest: str,
    metavar: str,
    prefix: str = '',
) -> None:
    """Add one required sub-parser per verb, in order, to ``parser``.

    Each parsed command line carries its verb (``args.verb``) and its full name
    (``args.command``, e.g. ``'bag record'``: ``prefix`` and the verb's name).
    """
    sub = parser.add_subparsers(dest=dest, metavar=metavar)
    sub.required = True
    for verb in verbs:
        p = sub.add_parser(
            verb.name, help=verb.help, description=verb.description, **verb.parser_options
        )
        verb.add_arguments(p)
        p.set_defaults(verb=verb, command=prefix + verb.name)
