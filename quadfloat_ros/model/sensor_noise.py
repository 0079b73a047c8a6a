# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The sensors' shared pieces: state size, errors, seeded streams, block normals, quantisation.

See :mod:`quadfloat_ros.model.sensors` for the models and their definitions.  This
module does not import rclpy.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
import math
import struct
from typing import Generic, TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from quadfloat_ros.model.errors import SensorInputError
from quadfloat_ros.model.geometry import checked_vector

FloatArray = NDArray[np.float64]

#: Length of the plant state vector.
STATE_SIZE = 12
#: ``sensor_msgs/Range.INFRARED``.
RADIATION_TYPE_INFRARED = 1

# Independent noise streams per model (SeedSequence spawn keys).
IMU_STREAM = 1
LIDAR_STREAM = 2

BODY_X = np.array([1.0, 0.0, 0.0])
BODY_Y = np.array([0.0, 1.0, 0.0])
BODY_Z = np.array([0.0, 0.0, 1.0])


P = TypeVar('P')
V = TypeVar('V')


class ParamsCache(Generic[P, V]):
    """``compute(params)``, kept for a frozen params section, keyed by identity.

    A model gets the same (frozen) section every call; the section object is held, so
    its id cannot be reused.  Anything but an instance of ``kind`` exactly (a mutable
    stand-in) is computed every time.  At most ``max_entries`` are kept.
    """

    def __init__(self, kind: type[P], compute: Callable[[P], V], max_entries: int = 16) -> None:
        self._kind = kind
        self._compute = compute
        self._max = max_entries
        self._held: dict[int, tuple[P, V]] = {}

    def __call__(self, params: P) -> V:
        """Return ``compute(params)``, from the cache when it holds this very object."""
        if type(params) is not self._kind:  # anything mutable: no cache
            return self._compute(params)
        hit = self._held.get(id(params))
        if hit is not None and hit[0] is params:
            return hit[1]
        value = self._compute(params)
        if len(self._held) >= self._max:
            self._held.clear()
        self._held[id(params)] = (params, value)
        return value


def frozen_array(values: ArrayLike) -> FloatArray:
    """Return a new read-only float array (so frozen dataclasses stay immutable)."""
    arr = np.array(values, dtype=float)
    arr.setflags(write=False)
    return arr


def finite_vector(value: ArrayLike, length: int, name: str) -> FloatArray:
    """Return ``value`` as a new finite float array of shape ``(length,)`` or raise."""
    return checked_vector(value, length, name, SensorInputError)


def noise_rng(seed: int, stream: int) -> np.random.Generator:
    """Seeded generator for one model's noise stream."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise SensorInputError(f'seed = {seed!r}: must be a non-negative integer')
    return np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(stream,)))


# Calls' worth of normals drawn at once (one generator call costs as much as slicing
# tens of cached values).
_NORMAL_BLOCK_CALLS = 64


class BlockNormals:
    """Standard normals of one generator, handed out ``count`` per call, drawn in blocks.

    The values, and their order, are those of calling ``rng.standard_normal(count)``
    once per call (see the module docstring); only the generator runs ahead.
    """

    def __init__(self, rng: np.random.Generator, count: int) -> None:
        self._draw = rng.standard_normal
        self._count = count
        self._block = count * _NORMAL_BLOCK_CALLS
        self._buffer: list[float] = []
        self._next = 0

    def take(self) -> list[float]:
        """Return the next ``count`` normals."""
        start = self._next
        if start >= len(self._buffer):
            self._buffer = self._draw(self._block).tolist()
            start = 0
        self._next = start + self._count
        return self._buffer[start : self._next]


# From 2**52 up every float is an integer: numpy.round leaves them (and inf, NaN) as
# they are.
_ALL_INTEGERS = 4503599627370496.0


def quantise_scalar(value: float, quantum: float) -> float:
    """:func:`quantise` of one float (same rounding: half to even, sign of zero kept)."""
    if quantum <= 0.0:
        return value
    counts = value / quantum
    # Below 2**52, round() is half-to-even like numpy.round; copysign keeps -0.0.
    if abs(counts) < _ALL_INTEGERS:
        counts = math.copysign(round(counts), counts)
    return counts * quantum


def quantise_all(
    values: Sequence[float], quantum: float, limit: float | None = None
) -> list[float]:
    """:func:`quantise_scalar` of each value, first clipped to [-limit, limit] if given.

    The clip is numpy.clip's ``min(max(v, -limit), limit)`` written as comparisons
    (the same for every float, NaN included); one call does a vector.
    """
    clip = limit is not None
    high = limit if limit is not None else 0.0
    low = -high
    rounding = quantum > 0.0
    copysign = math.copysign
    out = []
    for value in values:
        if clip:
            if value > high:
                value = high
            elif value < low:
                value = low
        if rounding:
            counts = value / quantum
            if -_ALL_INTEGERS < counts < _ALL_INTEGERS:
                counts = copysign(round(counts), counts)
            value = counts * quantum
        out.append(value)
    return out


def quantise(values: ArrayLike, quantum: float) -> FloatArray:
    """Round to the nearest multiple of ``quantum`` (unchanged if ``quantum`` is 0).

    :param values: scalar or array.
    :param quantum: resolution (LSB), >= 0.
    :return: new float array of the same shape.
    """
    arr = np.array(values, dtype=float)
    if quantum <= 0.0:
        return arr
    return np.round(arr / quantum) * quantum


# Quaternion, rate and acceleration of one IMU sample as native float64 bytes.
PACK_IMU = struct.Struct('=10d').pack


def noise_variance(std: float, quantum: float) -> float:
    """Variance of Gaussian noise followed by rounding (uniform error of width q)."""
    return std * std + quantum * quantum / 12.0
