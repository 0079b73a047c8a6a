# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""``quadfloat params``: print every parameter as the README's markdown tables."""

from __future__ import annotations

import argparse

from quadfloat_ros.cli.errors import ExitCode
from quadfloat_ros.cli.verb import Verb
from quadfloat_ros.params.doc import parameter_tables

__all__ = ['VERB', 'add_arguments', 'main']


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """None: the tables come from the schema and the package's configuration."""


def main(args: argparse.Namespace) -> int:
    """Print the tables (:func:`~quadfloat_ros.params.doc.parameter_tables`)."""
    print(parameter_tables())
    return ExitCode.OK


VERB = Verb(
    'params',
    help='print every parameter (markdown tables)',
    description='Print the parameter tables of docs/parameters.md, generated '
    'from the schema and config/quadfloat.yaml.',
    add_arguments=add_arguments,
    main=main,
)
