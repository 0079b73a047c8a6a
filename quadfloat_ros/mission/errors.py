# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The errors of the mission package, each a :class:`~quadfloat_ros.errors.QuadfloatError`."""

from __future__ import annotations

from quadfloat_ros.errors import QuadfloatError
from quadfloat_ros.params.errors import ConfigError

__all__ = [
    'MissionFileError',
    'PositioningInputError',
    'MissionLogicError',
    'MissionReportError',
]


class MissionFileError(ConfigError):
    """A mission file that is missing, unreadable or breaks a rule.

    The message names the file, the key (``section.key`` or ``stations[i].key``), the
    value and the rule; a :class:`~quadfloat_ros.params.ConfigError` too, so a caller
    that catches configuration errors catches these.
    """


class PositioningInputError(QuadfloatError, ValueError):
    """An input of the pipe positioning that is not finite or of the wrong kind."""


class MissionLogicError(QuadfloatError, ValueError):
    """An input of the mission state machine (time, pose) it cannot use."""


class MissionReportError(QuadfloatError, ValueError):
    """Time series given to the mission report that do not fit together."""
