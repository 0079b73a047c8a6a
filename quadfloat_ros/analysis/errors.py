# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The errors of the analysis package, each a :class:`~quadfloat_ros.errors.QuadfloatError`."""

from __future__ import annotations

from quadfloat_ros.errors import QuadfloatError

__all__ = ['ReplayError', 'StepMetricsError', 'MonteCarloError', 'PaperError']


class ReplayError(QuadfloatError, ValueError):
    """A bag cannot answer the question asked (too little data, wrong types...)."""


class StepMetricsError(QuadfloatError, ValueError):
    """Input to the step-metric functions is invalid; the message names the argument."""


class MonteCarloError(QuadfloatError, ValueError):
    """An argument of the Monte-Carlo is invalid; the message names it."""


class PaperError(QuadfloatError, ValueError):
    """A trajectory or a request that Table 1 cannot be measured on."""
