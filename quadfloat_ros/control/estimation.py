# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Planar position of ``base_link`` from the two LiDAR ranges and the IMU attitude.

:func:`estimate_planar_position` inverts the ray model of
:class:`~quadfloat_ros.model.sensors.LidarModel` in closed form, compensating roll, pitch
and yaw, in the pool or the pipe, and refuses a reading it cannot trust with the reason
(docs/control.md, The position estimate).  The result record, the checks and the
re-casting are in :mod:`~quadfloat_ros.control.estimation_core`.  Ours; no rclpy.
"""

from __future__ import annotations

from collections.abc import Sequence
import math

from quadfloat_ros.control.estimation_core import (
    _DEGENERATE_SIN,
    _RECAST_TOL_M,
    _SAME_POSITION_M,
    _WATER_SIGMAS,
    EstimationInputError,
    PositionEstimate,
    Ray,
    _ambiguity,
    _Beam,
    _covariance,
    _invalid,
    _plane_problem,
    _range_problem,
    _ranges_match,
    _wall_rays,
)
from quadfloat_ros.model.environment import Environment
from quadfloat_ros.model.geometry import _rotation_flat
from quadfloat_ros.model.sensors import lidar_beams
from quadfloat_ros.params.schema import LidarParams

__all__ = [
    'EstimationInputError',
    'PositionEstimate',
    'estimate_planar_position',
    'naive_planar_position',
]

#: Constants the batch sensors (``sim/batch_sensors.py``) share with this estimator.
_SHARED = (_DEGENERATE_SIN, _RECAST_TOL_M, _WATER_SIGMAS)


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
    if sin_angle < _DEGENERATE_SIN:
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
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = _rotation_flat(roll, pitch, yaw)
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
