# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The errors of the safety package, each a :class:`~quadfloat_ros.errors.QuadfloatError`."""

from __future__ import annotations

from quadfloat_ros.errors import QuadfloatError

__all__ = ['SupervisorError', 'CommandRejected', 'DiagnosticsError']


class SupervisorError(QuadfloatError, ValueError):
    """An input the supervisor cannot take (a bad stamp, an unknown sensor name)."""


class CommandRejected(QuadfloatError, ValueError):
    """A command that must not reach the motors; the message says why."""


class DiagnosticsError(QuadfloatError, ValueError):
    """An invalid threshold, window or time; the message names it."""
