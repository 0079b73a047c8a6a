# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""``quadfloat urdf``: the vehicle's URDF (``robot_description``) for a configuration."""

from __future__ import annotations

import argparse
from pathlib import Path
import sys

from quadfloat_ros.cli.errors import ExitCode
from quadfloat_ros.cli.options import add_config_option
from quadfloat_ros.cli.verb import Verb
from quadfloat_ros.model.urdf import robot_description_of
from quadfloat_ros.params import load_config

__all__ = ['VERB', 'add_arguments', 'main']


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """``--config`` and ``-o/--output``."""
    add_config_option(parser)
    parser.add_argument('-o', '--output', type=Path, default=None, help='write here, not stdout')


def main(args: argparse.Namespace) -> int:
    """Write the URDF to ``--output`` or stdout."""
    text = robot_description_of(load_config(args.config))
    if args.output is None:
        sys.stdout.write(text)
    else:
        args.output.write_text(text)
    return ExitCode.OK


VERB = Verb(
    'urdf',
    help="print the vehicle's URDF (robot_description) for a configuration",
    description='Generate the URDF of the Quad-float (pontoon bars, arms, rotors, '
    'electronics box, IMU and the two rangers at their mounts) from a configuration; '
    'the package installs the one of config/quadfloat.yaml as '
    'share/quadfloat_ros/urdf/quadfloat.urdf.',
    add_arguments=add_arguments,
    main=main,
)
