# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The position estimator's pieces: its result, input checks, re-casting and ambiguity.

Used by :mod:`quadfloat_ros.control.estimation` (the method is in its docstring).
This module does not import rclpy.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
import math
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from quadfloat_ros.model.environment import Environment
from quadfloat_ros.params.schema import LidarParams

FloatArray = NDArray[np.float64]

# A re-cast ray must reproduce the measured range to this (m): the solutions are exact,
# so only rounding separates them (1 um is far below the 1 mm LSB).
_RECAST_TOL_M = 1e-6
# The range is taken as the water surface when it is no shorter than the distance to
# the surface minus this many standard deviations of the range.
_WATER_SIGMAS = 3.0
# |sin| of the angle between the two wall normals below this: the two circles are
# (nearly) tangent and the position is ill-conditioned.
_DEGENERATE_SIN = 1e-6
# Solutions from different ray pairs closer than this (m) are one position (rays that
# tie for the nearest hit give it twice).
_SAME_POSITION_M = 1e-7
# A ray whose horizontal component (per unit length) is below this cannot reach the
# vertical pool wall at a finite range.
_HORIZONTAL_EPS = 1e-9
# cone_min: positions that fit the ranges and lie within this of the chosen one are
# the same answer to the precision that matters (a few mm); farther ones are a real
# ambiguity, which only a prior that is clearly nearer to one of them resolves.
_AMBIGUOUS_SPREAD_M = 0.005
# ... clearly nearer: at most this fraction of the distance to the next one.
_CLEARLY_NEARER = 0.5

Ray = tuple[float, float, float]


class EstimationInputError(ValueError):
    """The attitude or the position prior given to the estimator is not finite."""


@dataclass(frozen=True)
class PositionEstimate:
    """Planar position of ``base_link`` in odom.

    :ivar x_m: x in m (NaN when not observable or invalid).
    :ivar y_m: y in m (NaN when invalid).
    :ivar covariance: 2x2 covariance of (x, y) in m^2 (read-only; ``inf`` on the
        diagonal of an axis that is not observed).
    :ivar valid: at least the observable axes were estimated.
    :ivar x_observable: x was estimated.
    :ivar y_observable: y was estimated.
    :ivar reason: empty when everything was estimated, otherwise why not (or which
        choice was made).
    """

    x_m: float
    y_m: float
    covariance: FloatArray
    valid: bool
    x_observable: bool
    y_observable: bool
    reason: str


def _covariance(values: Sequence[Sequence[float]]) -> FloatArray:
    arr = np.array(values, dtype=float)
    arr.setflags(write=False)
    return arr


def _invalid(reason: str) -> PositionEstimate:
    return PositionEstimate(
        x_m=math.nan,
        y_m=math.nan,
        covariance=_covariance([[math.inf, 0.0], [0.0, math.inf]]),
        valid=False,
        x_observable=False,
        y_observable=False,
        reason=reason,
    )


class _Beam(NamedTuple):
    """One sensor's ray geometry for the given attitude (odom axes, position-free)."""

    name: str
    range_m: float
    ox: float  # R a_i
    oy: float
    oz: float
    rays: tuple[Ray, ...]  # R e_ij: the axis first, then (cone_min) the cone's edge


def _range_problem(name: str, range_m: float, lidar: LidarParams) -> str | None:
    """Reason why a range is unusable, or None."""
    if math.isnan(range_m):
        return f'{name} range is NaN'
    if range_m == math.inf:
        return f'{name}: no return within {lidar.max_range_m} m (+inf)'
    if range_m == -math.inf:
        return f'{name}: closer than {lidar.min_range_m} m (-inf)'
    if not lidar.min_range_m <= range_m <= lidar.max_range_m:
        return f'{name} range {range_m} m outside [{lidar.min_range_m}, {lidar.max_range_m}] m'
    return None


def _plane_problem(
    beam: _Beam, z_m: float, environment: Environment, sigma_m: float
) -> str | None:
    """Reason if the range is what the water surface (or the pool floor) returns, or None.

    A ray tilted down reaches the horizontal plane at a distance that does not depend
    on the position; the beam's range is at most the nearest such distance over its
    rays, and a range at least that long (within the noise) cannot be a wall.
    """
    oz = z_m + beam.oz
    rays = beam.rays
    dz = rays[0][2] if len(rays) == 1 else min(ray[2] for ray in rays)
    if dz >= 0.0:
        return None
    if environment.water_surface_reflects and oz > 0.0:
        plane_z, what = 0.0, 'the water surface'
    elif environment.geometry == 'pool':
        plane_z, what = environment.floor_z_m, 'the pool floor'
    else:
        return None  # in the pipe the circle itself is the invert
    if oz <= plane_z:
        return None
    # The steepest ray reaches the plane first (same height to descend).
    t_plane = (oz - plane_z) / -dz
    if beam.range_m >= t_plane - _WATER_SIGMAS * sigma_m - _RECAST_TOL_M:
        if dz == beam.rays[0][2]:
            return (
                f'{beam.name} looks down at {what} ({t_plane:.3f} m away, '
                f'range {beam.range_m:.3f} m)'
            )
        return (
            f'{beam.name} looks down at {what} with the lower edge of its cone '
            f'({t_plane:.3f} m away along it, range {beam.range_m:.3f} m; '
            f'lidar.beam_model cone_min): the range cannot be the wall'
        )
    return None


def _ranges_match(
    environment: Environment,
    x: float,
    y: float,
    z_m: float,
    beams: Sequence[_Beam],
    hints: list[int] | None = None,
) -> bool:
    """Whether (x, y) is on the water and the beams cast from it reproduce every range.

    A beam reproduces its range when the nearest hit over its rays (the model's
    range) is on a wall at that range: no ray may hit anything nearer.  The position
    check matters: outside the pool the outer face of the wall would also reproduce
    the ranges (the mirror solution of the two circles).

    :param hints: per beam, the index of the ray to cast first; updated to the ray
        that rejected the position (the ray that rejects one candidate of the cone_min
        search usually rejects the next ones too, so most cost one cast).
    """
    if not environment.contains(x, y):
        return False
    cast = environment._cast
    for i, beam in enumerate(beams):
        ox, oy = x + beam.ox, y + beam.oy
        if not environment.contains(ox, oy):
            return False
        oz = z_m + beam.oz
        rays = beam.rays
        if len(rays) == 1:  # central: one cast
            dx, dy, dz = rays[0]
            distance, surface = cast(ox, oy, oz, dx, dy, dz)
            if surface != 'wall' or abs(distance - beam.range_m) > _RECAST_TOL_M:
                return False
            continue
        shortest = beam.range_m - _RECAST_TOL_M
        if hints is not None and hints[i]:
            if cast(ox, oy, oz, *rays[hints[i]])[0] < shortest:
                return False
        best, best_surface = math.inf, 'none'
        for k, (dx, dy, dz) in enumerate(rays):
            distance, surface = cast(ox, oy, oz, dx, dy, dz)
            if distance < shortest:
                if hints is not None:
                    hints[i] = k
                return False
            if distance < best:
                best, best_surface = distance, surface
        if best_surface != 'wall' or best - beam.range_m > _RECAST_TOL_M:
            return False
    return True


def _ambiguity(
    distances: Sequence[float], spread_m: float, reference: str | None, what: str
) -> str | None:
    """Why the nearest of several fitting solutions (cone_min) cannot be trusted, or None.

    :param distances: each solution's distance to the reference, ascending.
    :param spread_m: largest distance of another solution from the nearest one.
    :param reference: what the distances are measured from (``None``: a guess such as
        the naive reading, which cannot decide).
    :param what: the solutions, for the message.
    """
    if spread_m <= _AMBIGUOUS_SPREAD_M:
        return None
    if reference is None:
        return (
            f'{len(distances)} {what} up to {spread_m:.3f} m apart fit the ranges '
            '(lidar.beam_model cone_min) and no prior tells them apart'
        )
    if distances[0] <= _CLEARLY_NEARER * distances[1]:
        return None
    return (
        f'{len(distances)} {what} up to {spread_m:.3f} m apart fit the ranges '
        f'(lidar.beam_model cone_min) and the {reference} is not clearly nearer to '
        f'one ({distances[0]:.3f} m and {distances[1]:.3f} m away)'
    )


def _wall_rays(beam: _Beam, z_m: float, environment: Environment) -> Sequence[Ray]:
    """The rays of ``beam`` that can meet the pool wall at the beam's range.

    The hit point ``z + (R a)_z + r (R e)_z`` must lie on the wall (between the floor
    and the wall top) and the ray must not be vertical; a beam's only ray is always
    kept, so that the central model reports the circle geometry's own reasons.
    """
    rays = beam.rays
    if len(rays) == 1:
        return rays
    oz, r = z_m + beam.oz, beam.range_m
    low, high = environment.floor_z_m, environment.wall_top_z_m
    return [
        ray
        for ray in rays
        if low <= oz + r * ray[2] <= high and ray[0] * ray[0] + ray[1] * ray[1] > _HORIZONTAL_EPS
    ]
