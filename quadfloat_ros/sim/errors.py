# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The errors of the sim package, each a :class:`~quadfloat_ros.errors.QuadfloatError`."""

from __future__ import annotations

from quadfloat_ros.errors import QuadfloatError

__all__ = [
    'ScenarioError',
    'SimulatorError',
    'NonFiniteStateError',
    'ClosedLoopError',
    'BatchSensorError',
]


class ScenarioError(QuadfloatError, ValueError):
    """A scenario definition or query that is invalid; the message names the field."""


class SimulatorError(QuadfloatError, ValueError):
    """An argument of the simulator is invalid; the message names it."""


class NonFiniteStateError(QuadfloatError, RuntimeError):
    """The plant state became non-finite: the run cannot go on."""


class ClosedLoopError(QuadfloatError, ValueError):
    """An argument of the closed-loop simulation is invalid; the message names it."""


class BatchSensorError(QuadfloatError, ValueError):
    """A configuration the batched sensors do not model; the message names the key."""
