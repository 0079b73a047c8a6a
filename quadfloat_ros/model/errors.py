# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The errors of the model package, each a :class:`~quadfloat_ros.errors.QuadfloatError`."""

from __future__ import annotations

from quadfloat_ros.errors import QuadfloatError

__all__ = [
    'GeometryError',
    'GimbalLockError',
    'FrameError',
    'ModelInputError',
    'SensorInputError',
    'EnvironmentInputError',
    'ActuatorError',
    'CurrentError',
    'MixerError',
    'WaveError',
]


class GeometryError(QuadfloatError, ValueError):
    """An input to a rotation helper has the wrong shape or is not a rotation."""


class GimbalLockError(GeometryError):
    """Pitch is at +-pi/2: zyx Euler-angle rates are undefined."""


class FrameError(QuadfloatError, ValueError):
    """A frame prefix, pose or state that no transform can be made from."""


class ModelInputError(QuadfloatError, ValueError):
    """A state, wrench or step size has the wrong shape or an invalid value."""


class SensorInputError(QuadfloatError, ValueError):
    """A sensor model input (state, force, rate, seed) has a wrong shape or value."""


class EnvironmentInputError(QuadfloatError, ValueError):
    """Invalid environment input (a start pose outside the water, a bad ray)."""


class ActuatorError(QuadfloatError, ValueError):
    """An argument of the motor model is invalid; the message names it."""


class CurrentError(QuadfloatError, ValueError):
    """A query of the current field is invalid (time going backwards, non-finite)."""


class MixerError(QuadfloatError, ValueError):
    """An invalid wrench, thrust vector or policy was given to the mixer."""


class WaveError(QuadfloatError, ValueError):
    """A wave setting or query is not usable (named in the message)."""
