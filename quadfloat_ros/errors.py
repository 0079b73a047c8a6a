# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The root of every error quadfloat_ros raises on purpose.

``except QuadfloatError`` catches ours and nothing else; each subpackage with errors of
its own defines them in its ``errors.py``, derived from :class:`QuadfloatError` (and
from the built-in they refine, e.g. ``ValueError``, so existing handlers still work).
"""

from __future__ import annotations

import enum

__all__ = ['ExitCode', 'QuadfloatError']


class QuadfloatError(Exception):
    """An error quadfloat_ros raises on purpose, with a message naming what was wrong."""


class ExitCode(enum.IntEnum):
    """What ``quadfloat`` and every node executable exit with."""

    #: Done, and the outcome is good.
    OK = 0
    #: Ran, but the outcome failed (a metric out of tolerance, no link, a node's error).
    FAILURE = 1
    #: Bad input: an option, a parameter, a file, a bag (argparse's code for a bad option).
    USAGE = 2
    #: Ctrl-C (128 + SIGINT).
    INTERRUPTED = 130
