# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The errors of the control package, each a :class:`~quadfloat_ros.errors.QuadfloatError`."""

from __future__ import annotations

from quadfloat_ros.analysis.errors import ReplayError
from quadfloat_ros.errors import QuadfloatError

__all__ = [
    'ControlError',
    'DesignError',
    'EstimationInputError',
    'IdentifyError',
    'ObserverInputError',
]


class ControlError(QuadfloatError, ValueError):
    """A gain, an input or a time step the controller cannot use; the message names it."""


class DesignError(QuadfloatError, ValueError):
    """A design target that cannot be met, or a plant that cannot be designed for."""


class EstimationInputError(QuadfloatError, ValueError):
    """The attitude or the position prior given to the estimator is not finite."""


class IdentifyError(ReplayError):
    """The runs cannot identify what was asked (no commands, unknown parameter...)."""


class ObserverInputError(QuadfloatError, ValueError):
    """A disturbance observer input or tuning value is not usable (named in the message)."""
