# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The errors of the params package, each a :class:`~quadfloat_ros.errors.QuadfloatError`."""

from __future__ import annotations

from quadfloat_ros.errors import QuadfloatError

__all__ = ['ConfigError', 'MissingKeyError']


class ConfigError(QuadfloatError, ValueError):
    """A configuration value is missing, unknown, or breaks a rule.

    The message always names the key (``section.key``), the value and the rule.
    """


class MissingKeyError(ConfigError):
    """A required key is absent (a file that is not a complete configuration)."""
