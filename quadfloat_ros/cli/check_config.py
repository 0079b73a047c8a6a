# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""``quadfloat check-config``: load a configuration file and say whether it is valid."""

from __future__ import annotations

import argparse

from quadfloat_ros.cli.errors import ExitCode
from quadfloat_ros.cli.options import add_config_option
from quadfloat_ros.cli.verb import Verb
from quadfloat_ros.params import load_config

__all__ = ['VERB', 'add_arguments', 'main']


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """``--config``."""
    add_config_option(parser, 'YAML file (default: config/quadfloat.yaml)')


def main(args: argparse.Namespace) -> int:
    """Print that the file is valid and its vehicle's key figures (a bad one: ``ConfigError``)."""
    v = load_config(args.config).vehicle
    print(f'{args.config or "default configuration"}: valid')
    print(
        f'  mass {v.mass_kg} kg, displaced volume {v.displaced_volume * 1e6:.1f} cm^3, '
        f'hover thrust {v.hover_thrust_n:.3f} N'
    )
    return ExitCode.OK


VERB = Verb(
    'check-config',
    help='load and validate a configuration file',
    description='Load a configuration file and report the first error.',
    add_arguments=add_arguments,
    main=main,
)
