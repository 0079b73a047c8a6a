# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Planar position of ``base_link`` from the two LiDAR ranges and the IMU attitude.

:func:`estimate_planar_position` inverts the ray model of
:class:`~quadfloat_ros.model.sensors.LidarModel` in closed form, compensating roll, pitch
and yaw, in the pool or the pipe, and refuses a reading it cannot trust with the reason
(docs/control.md, The position estimate).  Ours; no rclpy.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
import math
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from quadfloat_ros.control.errors import EstimationInputError
from quadfloat_ros.model.environment import Environment
from quadfloat_ros.model.geometry import rotation_flat
from quadfloat_ros.model.sensors import lidar_beams
from quadfloat_ros.params import LidarParams

__all__ = [
    'EstimationInputError',
    'PositionEstimate',
    'estimate_planar_position',
    'naive_planar_position',
]


FloatArray = NDArray[np.float64]

# A re-cast ray must reproduce the measured range to this (m): the solutions are exact,
# so only rounding separates them (1 um is far below the 1 mm LSB).
RECAST_TOL_M = 1e-6
# The range is taken as the water surface when it is no shorter than the distance to
# the surface minus this many standard deviations of the range.
WATER_SIGMAS = 3.0
# |sin| of the angle between the two wall normals below this: the two circles are
# (nearly) tangent and the position is ill-conditioned.
DEGENERATE_SIN = 1e-6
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
    if beam.range_m >= t_plane - WATER_SIGMAS * sigma_m - RECAST_TOL_M:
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
            if surface != 'wall' or abs(distance - beam.range_m) > RECAST_TOL_M:
                return False
            continue
        shortest = beam.range_m - RECAST_TOL_M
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
        if best_surface != 'wall' or best - beam.range_m > RECAST_TOL_M:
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


def naive_planar_position(
    front_range_m: float, left_range_m: float, environment: Environment, lidar_params: LidarParams
) -> tuple[float, float]:
    """The paper's reading: x and y as wall distances, ignoring yaw, tilt and curvature.

    Pool: ``x = cx + radius - front_offset_x - front``, ``y = cy + radius -
    left_offset_y - left``; pipe: ``x`` NaN, ``y = yc + water half-width -
    left_offset_y - left``.  Kept as the baseline the tests compare against.

    :param front_range_m: front range in m.
    :param left_range_m: left range in m.
    :param environment: pool or pipe.
    :param lidar_params: sensor offsets.
    :return: ``(x_m, y_m)`` (NaN where a range is not finite).
    """

    def finite_or_nan(value: float) -> float:
        return value if math.isfinite(value) else math.nan

    front = finite_or_nan(front_range_m)
    left = finite_or_nan(left_range_m)
    if environment.geometry == 'pool':
        x = environment.centre_x_m + environment.radius_m - lidar_params.front_offset_m[0]
        y = environment.centre_y_m + environment.radius_m - lidar_params.left_offset_m[1]
        return x - front, y - left
    y = (
        environment.centre_y_m
        + environment.water_half_width_m
        - lidar_params.left_offset_m[1]
        - left
    )
    return math.nan, y


def _pool_estimate(
    beams: Sequence[_Beam],
    environment: Environment,
    lidar_params: LidarParams,
    z_m: float,
    variance_m2: float,
    prior_xy: tuple[float, float] | None,
) -> PositionEstimate:
    """Closed-form intersection of the two position circles in the pool, per ray pair."""
    radius = environment.radius_m
    cx, cy = environment.centre_x_m, environment.centre_y_m
    front, left = beams
    r0, r1 = front.range_m, left.range_m
    # (px, py, u0x, u0y, u1x, u1y, front ray, left ray) of every position that fits.
    candidates: list[tuple[float, float, float, float, float, float, Ray, Ray]] = []
    geometry_problem: str | None = None
    intersected = False
    # cone_min: several ray pairs, whose solutions may coincide (tied rays).
    multi = len(front.rays) > 1 or len(left.rays) > 1
    hints: list[int] | None = [0, 0] if multi else None
    left_rays = _wall_rays(left, z_m, environment) if multi else left.rays
    for ray0 in _wall_rays(front, z_m, environment) if multi else front.rays:
        u0x, u0y = front.ox + r0 * ray0[0], front.oy + r0 * ray0[1]
        for ray1 in left_rays:
            u1x, u1y = left.ox + r1 * ray1[0], left.oy + r1 * ray1[1]
            # In q = p - c: |q + u_i| = radius, i.e. circles of the pool radius at -u_i.
            chord_x, chord_y = u0x - u1x, u0y - u1y  # centre(-u_1) to centre(-u_2)
            dist = math.sqrt(chord_x * chord_x + chord_y * chord_y)
            if dist > 2.0 * radius:
                if geometry_problem is None:
                    geometry_problem = (
                        f'ranges inconsistent with a pool of radius '
                        f'{radius} m (wall points {dist:.3f} m apart)'
                    )
                continue
            if dist < 1e-9:
                if geometry_problem is None:
                    geometry_problem = (
                        'front and left rays reach the same wall point: position undetermined'
                    )
                continue
            intersected = True
            mid_x, mid_y = -0.5 * (u0x + u1x), -0.5 * (u0y + u1y)
            half = math.sqrt(max(radius * radius - 0.25 * dist * dist, 0.0))
            normal_x, normal_y = -chord_y / dist, chord_x / dist
            for sign in (1.0, -1.0):
                offset = sign * half
                px, py = cx + mid_x + offset * normal_x, cy + mid_y + offset * normal_y
                if (
                    multi
                    and candidates
                    and any(
                        abs(px - c[0]) < _SAME_POSITION_M and abs(py - c[1]) < _SAME_POSITION_M
                        for c in candidates
                    )
                ):
                    continue
                if _ranges_match(environment, px, py, z_m, beams, hints):
                    candidates.append((px, py, u0x, u0y, u1x, u1y, ray0, ray1))
    if not candidates:
        if not intersected and geometry_problem is not None:
            return _invalid(geometry_problem)
        if len(front.rays) == 1 and len(left.rays) == 1:
            return _invalid('no position inside the pool reproduces both ranges on the wall')
        return _invalid(
            'no position inside the pool reproduces both ranges on the wall '
            f'as the nearest hit over the axis and {len(front.rays) - 1} '
            'cone-edge rays (lidar.beam_model cone_min)'
        )
    reason = ''
    if len(candidates) >= 2:
        if prior_xy is not None:
            ref_x, ref_y = (float(v) for v in prior_xy)
            ref_name = 'prior'
        else:
            ref_x, ref_y = naive_planar_position(r0, r1, environment, lidar_params)
            ref_name = 'naive estimate'
        candidates.sort(
            key=lambda c: math.sqrt(
                (c[0] - ref_x) * (c[0] - ref_x) + (c[1] - ref_y) * (c[1] - ref_y)
            )
        )
        if multi:
            best_x, best_y = candidates[0][0], candidates[0][1]
            problem = _ambiguity(
                [math.hypot(c[0] - ref_x, c[1] - ref_y) for c in candidates],
                max(math.hypot(c[0] - best_x, c[1] - best_y) for c in candidates[1:]),
                'prior' if prior_xy is not None else None,
                'positions',
            )
            if problem is not None:
                return _invalid(problem)
        count = 'two' if len(candidates) == 2 else str(len(candidates))
        other = 'other' if len(candidates) == 2 else 'next nearest'
        reason = (
            f'{count} positions fit the ranges; chose the one nearer the {ref_name} '
            f'({other}: {candidates[1][0]:.3f}, {candidates[1][1]:.3f})'
        )
    px, py, u0x, u0y, u1x, u1y, ray0, ray1 = candidates[0]
    # Implicit differentiation of g_i = |q + u_i|^2 - radius^2 = 0 (u_i of the rays that
    # returned the ranges): dg/dq = 2 w_i^T (w_i = wall point - centre),
    # dg/dr_i = 2 w_i . d_i,xy.
    w00, w01 = px - cx + u0x, py - cy + u0y
    w10, w11 = px - cx + u1x, py - cy + u1y
    det = w00 * w11 - w01 * w10
    sin_angle = abs(det) / (radius * radius)
    if sin_angle < DEGENERATE_SIN:
        return _invalid('wall normals of the two hits are parallel: position ill-conditioned')
    # sens = -W^-1 diag(j_0, j_1) (W's rows w_i), the 2x2 inverse written out.
    j0 = w00 * ray0[0] + w01 * ray0[1]
    j1 = w10 * ray1[0] + w11 * ray1[1]
    s00, s01 = -(w11 * j0) / det, (w01 * j1) / det
    s10, s11 = (w10 * j0) / det, -(w00 * j1) / det
    c01 = variance_m2 * (s00 * s10 + s01 * s11)
    cov = (
        (variance_m2 * (s00 * s00 + s01 * s01), c01),
        (c01, variance_m2 * (s10 * s10 + s11 * s11)),
    )
    return PositionEstimate(
        x_m=px,
        y_m=py,
        covariance=_covariance(cov),
        valid=True,
        x_observable=True,
        y_observable=True,
        reason=reason,
    )


def _pipe_y_candidates(
    beam: _Beam, environment: Environment, z_m: float
) -> list[tuple[float, float]]:
    """``(y, dy/dr)`` pairs that put the beam's nearest hit on the pipe wall at its range.

    Each ray of the beam in turn is taken as the one that returned the range.
    """
    radius = environment.radius_m
    out: list[tuple[float, float]] = []
    for _dx, dy, dz in beam.rays:
        hit_z = z_m + beam.oz + beam.range_m * dz
        k = hit_z - environment.axis_z_m
        s_squared = radius * radius - k * k
        if s_squared <= 0.0:
            continue
        for sign in (1.0, -1.0):
            s = sign * math.sqrt(s_squared)
            y = environment.centre_y_m + s - beam.oy - beam.range_m * dy
            if out and any(abs(y - c[0]) < _SAME_POSITION_M for c in out):
                continue
            if _ranges_match(environment, 0.0, y, z_m, [beam]):
                # y = yc + s(r) - a_y - r d_y with s = +-sqrt(R^2 - k(r)^2), dk/dr = d_z.
                dy_dr = -k * dz / s - dy
                out.append((y, dy_dr))
    return out


def _pipe_estimate(
    beams: Sequence[_Beam],
    problems: Sequence[str | None],
    environment: Environment,
    z_m: float,
    variance_m2: float,
    prior_xy: tuple[float, float] | None,
) -> PositionEstimate:
    """y from every usable beam, fused by inverse variance; x is unobservable."""
    notes = ['x unobservable in a pipe along odom x']
    per_beam: list[list[tuple[float, float]]] = []
    for beam, problem in zip(beams, problems):
        if problem is not None:
            notes.append(problem)
            per_beam.append([])
            continue
        found = _pipe_y_candidates(beam, environment, z_m)
        if not found:
            notes.append(f'{beam.name}: no y in the pipe reproduces its range on the wall')
        per_beam.append(found)
    # Resolve beams with two solutions: the prior, else an unambiguous other beam.
    single = [c[0][0] for c in per_beam if len(c) == 1]
    chosen: list[tuple[float, float]] = []
    for beam, cands in zip(beams, per_beam):
        if len(cands) == 1:
            chosen.append(cands[0])
        elif len(cands) >= 2:
            if prior_xy is not None:
                ref: float | None = float(prior_xy[1])
            elif single:
                ref = single[0]
            else:
                ref = None
            if ref is None:
                count = 'two' if len(cands) == 2 else str(len(cands))
                notes.append(f'{beam.name}: {count} y fit its range and nothing tells them apart')
                continue
            ordered = sorted(cands, key=lambda c: abs(c[0] - ref))
            if len(beam.rays) > 1:
                problem = _ambiguity(
                    [abs(c[0] - ref) for c in ordered],
                    max(abs(c[0] - ordered[0][0]) for c in ordered[1:]),
                    'prior' if prior_xy is not None else "other beam's y",
                    f'{beam.name} y',
                )
                if problem is not None:
                    notes.append(problem)
                    continue
            chosen.append(ordered[0])
            count = 'two' if len(cands) == 2 else str(len(cands))
            notes.append(f'{beam.name}: {count} y fit its range; chose the nearer one')
    if not chosen:
        return _invalid('; '.join(notes))
    weights = [1.0 / max(variance_m2 * d * d, 1e-30) for _, d in chosen]
    y = sum(wt * yc for wt, (yc, _) in zip(weights, chosen)) / sum(weights)
    var_y = 1.0 / sum(weights) if variance_m2 > 0.0 else 0.0
    return PositionEstimate(
        x_m=math.nan,
        y_m=float(y),
        covariance=_covariance([[math.inf, 0.0], [0.0, var_y]]),
        valid=True,
        x_observable=False,
        y_observable=True,
        reason='; '.join(notes),
    )


def estimate_planar_position(
    front_range_m: float,
    left_range_m: float,
    roll: float,
    pitch: float,
    yaw: float,
    environment: Environment,
    lidar_params: LidarParams,
    *,
    z_m: float = 0.0,
    prior_xy: tuple[float, float] | None = None,
) -> PositionEstimate:
    """Solve for (x, y) such that both beams from that pose return the ranges from the wall.

    The beams are those of ``lidar_params.beam_model`` (the same rays as
    :class:`~quadfloat_ros.model.sensors.LidarModel`): with ``cone_min`` a range is the
    nearest hit over the axis and the cone's edge, and a range that the water surface
    (or the pool floor) under the cone can explain is rejected, never inverted.

    :param front_range_m: front LiDAR range in m (REP 117 infinities and NaN allowed).
    :param left_range_m: left LiDAR range in m.
    :param roll: phi of ``base_link`` in rad (from the IMU).
    :param pitch: theta in rad.
    :param yaw: psi in rad (odom heading).
    :param environment: pool or pipe.
    :param lidar_params: sensor offsets, range limits, noise and quantum.
    :param z_m: height of ``base_link`` (0: floating at rest on the calm surface).
    :param prior_xy: optional previous position, used only to choose between
        positions that fit equally.
    :return: the estimate; ``valid`` is False (with a reason) when it cannot be made.
    :raises EstimationInputError: if the attitude, z or the prior is not finite.
    """
    isfinite = math.isfinite
    if not (isfinite(roll) and isfinite(pitch) and isfinite(yaw) and isfinite(z_m)):
        for name, value in (('roll', roll), ('pitch', pitch), ('yaw', yaw), ('z_m', z_m)):
            if not isfinite(value):
                raise EstimationInputError(f'{name} = {value!r}: must be finite')
    if prior_xy is not None and not all(math.isfinite(v) for v in prior_xy):
        raise EstimationInputError(f'prior_xy = {prior_xy!r}: must be finite')
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = rotation_flat(roll, pitch, yaw)
    ((fx, fy, fz), front_body), ((lx, ly, lz), left_body) = lidar_beams(lidar_params)
    # Offsets R a_i; axes R e_x and R e_y are R's first two columns; cone-edge rays R e.
    front_rays: tuple[Ray, ...] = ((r00, r10, r20),)
    left_rays: tuple[Ray, ...] = ((r01, r11, r21),)
    if len(front_body) > 1 or len(left_body) > 1:
        front_rays += tuple(
            (
                r00 * ex + r01 * ey + r02 * ez,
                r10 * ex + r11 * ey + r12 * ez,
                r20 * ex + r21 * ey + r22 * ez,
            )
            for ex, ey, ez in front_body[1:]
        )
        left_rays += tuple(
            (
                r00 * ex + r01 * ey + r02 * ez,
                r10 * ex + r11 * ey + r12 * ez,
                r20 * ex + r21 * ey + r22 * ez,
            )
            for ex, ey, ez in left_body[1:]
        )
    beams = [
        _Beam(
            'front',
            float(front_range_m),
            r00 * fx + r01 * fy + r02 * fz,
            r10 * fx + r11 * fy + r12 * fz,
            r20 * fx + r21 * fy + r22 * fz,
            front_rays,
        ),
        _Beam(
            'left',
            float(left_range_m),
            r00 * lx + r01 * ly + r02 * lz,
            r10 * lx + r11 * ly + r12 * lz,
            r20 * lx + r21 * ly + r22 * lz,
            left_rays,
        ),
    ]
    variance = lidar_params.noise_std_m**2 + lidar_params.quantum_m**2 / 12.0
    sigma = math.sqrt(variance)
    problems: list[str | None] = []
    for beam in beams:
        problem = _range_problem(beam.name, beam.range_m, lidar_params)
        if problem is None:
            problem = _plane_problem(beam, z_m, environment, sigma)
        problems.append(problem)
    if environment.geometry == 'pipe':
        return _pipe_estimate(beams, problems, environment, z_m, variance, prior_xy)
    if any(p is not None for p in problems):
        return _invalid('; '.join(p for p in problems if p is not None))
    return _pool_estimate(beams, environment, lidar_params, z_m, variance, prior_xy)
