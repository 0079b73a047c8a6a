# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The errors of the bridge package, each a :class:`~quadfloat_ros.errors.QuadfloatError`."""

from __future__ import annotations

from quadfloat_ros.errors import QuadfloatError

__all__ = [
    'ProtocolError',
    'BringupError',
    'CurveError',
    'FirmwareBuildError',
    'CrossBuildUnavailable',
    'CrossBuildError',
]


class ProtocolError(QuadfloatError, ValueError):
    """A frame that cannot be decoded; ``kind`` names the counter it increments."""

    def __init__(self, kind: str, message: str) -> None:
        super().__init__(message)
        self.kind = kind


class BringupError(QuadfloatError, ValueError):
    """A bring-up request that is not sent; the message names the value and the rule."""


class CurveError(QuadfloatError, ValueError):
    """Thrust-stand readings that cannot give a curve; the message says which and why."""


class FirmwareBuildError(QuadfloatError, RuntimeError):
    """The host firmware could not be built (no g++, or a compile error)."""


class CrossBuildUnavailable(QuadfloatError, RuntimeError):
    """The cross build cannot run here (no toolchain, no vendored core): a skip."""


class CrossBuildError(QuadfloatError, RuntimeError):
    """The cross build ran and failed (a compile error, or a warning in our files)."""
