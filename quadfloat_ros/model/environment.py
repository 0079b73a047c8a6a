# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Where the vehicle floats: the paper's round test pool, or a straight, partly filled pipe.

Both geometries in ``odom`` with the calm water at z = 0, and closed-form ray casting
(:meth:`Environment.ray_hit`) for the LiDAR model and the estimator: docs/model.md,
Pool, pipe and rays.  Scalar :mod:`math` on floats (numpy costs more on 3-vectors).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from quadfloat_ros.model.errors import EnvironmentInputError
from quadfloat_ros.params import EnvironmentParams

__all__ = ['EnvironmentInputError', 'Environment', 'RayHit', 'StartPose', 'SURFACES']

FloatArray = NDArray[np.float64]
_F64 = np.dtype(np.float64)

# Intersections closer than this along the ray are ignored: a ray that starts exactly
# on a surface must not hit that surface at t = 0 (1 nm, far below any sensor LSB).
T_MIN_M = 1e-9
# A ray whose component in the plane of a circular section is below this (per unit
# length) runs parallel to the wall and never meets it.
PARALLEL_EPS = 1e-12

#: Names of the surfaces a ray can hit ('face': a face across the pipe,
#: ``environment.pipe_faces_x_m``; 'none': nothing, distance is inf).
SURFACES = ('wall', 'water', 'floor', 'face', 'none')


@dataclass(frozen=True)
class RayHit:
    """The first surface a ray meets.

    :ivar distance_m: distance along the (unit) ray, ``math.inf`` if nothing is hit.
    :ivar surface: one of :data:`SURFACES`.
    """

    distance_m: float
    surface: str


@dataclass(frozen=True)
class StartPose:
    """Initial planar pose of ``base_link`` in ``odom`` (z = 0, level)."""

    x_m: float
    y_m: float
    yaw_rad: float

    def state(self) -> FloatArray:
        """Return the 12-element plant state at rest at this pose.

        :return: ``[x, y, 0, 0, 0, yaw, 0, 0, 0, 0, 0, 0]``.
        """
        s = np.zeros(12)
        s[0], s[1], s[5] = self.x_m, self.y_m, self.yaw_rad
        return s


def _three(value: ArrayLike) -> list[float] | None:
    """``value`` as 3 Python floats if it is a float64 array or a float tuple/list, else None."""
    kind = type(value)
    if kind is np.ndarray:
        if value.dtype is _F64 and value.shape == (3,):  # type: ignore[union-attr]
            return value.tolist()  # type: ignore[union-attr]
    elif (kind is tuple or kind is list) and len(value) == 3:  # type: ignore[arg-type]
        x, y, z = value  # type: ignore[misc, str-unpack]
        if type(x) is float and type(y) is float and type(z) is float:
            return [x, y, z]
    return None


def _ray(origin: ArrayLike, direction: ArrayLike) -> tuple[float, ...]:
    """Validate and return (ox, oy, oz, dx, dy, dz) of a ray with a unit direction."""
    o, d = _three(origin), _three(direction)
    if o is None or d is None:
        # Anything else goes through numpy: same conversions and messages as always.
        oa = np.array(origin, dtype=float)
        da = np.array(direction, dtype=float)
        if oa.shape != (3,) or da.shape != (3,):
            raise EnvironmentInputError(
                f'origin and direction must have shape (3,), got {oa.shape} and {da.shape}'
            )
        o, d = oa.tolist(), da.tolist()
    ox, oy, oz = o
    dx, dy, dz = d
    if not math.isfinite(ox + oy + oz + dx + dy + dz) and not all(
        math.isfinite(v) for v in (ox, oy, oz, dx, dy, dz)
    ):
        raise EnvironmentInputError(f'ray must be finite: origin {o}, direction {d}')
    norm = math.sqrt(dx * dx + dy * dy + dz * dz)
    if abs(norm - 1.0) > 1e-6:
        raise EnvironmentInputError(f'direction must be a unit vector, |d| = {norm!r}')
    return ox, oy, oz, dx, dy, dz


def _circle_roots(p: float, q: float, dp: float, dq: float, radius: float) -> tuple[float, ...]:
    """Solve ``(p + t dp)^2 + (q + t dq)^2 = radius^2`` for t, ascending.

    :return: the real roots (none when the line misses the circle or is parallel to
        the circle's axis).
    """
    a = dp * dp + dq * dq
    if a < PARALLEL_EPS:
        return ()
    half_b = p * dp + q * dq
    c = p * p + q * q - radius * radius
    disc = half_b * half_b - a * c
    if disc < 0.0:
        return ()
    sq = math.sqrt(disc)
    # Numerically stable pair (no cancellation between half_b and sq).
    k = -(half_b + sq) if half_b >= 0.0 else sq - half_b
    if k == 0.0:  # tangent line through the origin-centred point: double root at 0
        return (0.0, 0.0)
    t1, t2 = k / a, c / k
    return (t1, t2) if t1 <= t2 else (t2, t1)


class Environment:
    """Walls and water surface of the pool or the pipe, for ray casting.

    :param params: the ``environment`` configuration section.
    :raises EnvironmentInputError: if the start position is not on the water.
    """

    def __init__(self, params: EnvironmentParams) -> None:
        self._params = params
        self.geometry: str = params.geometry
        if params.geometry == 'pool':
            self.radius_m = 0.5 * params.pool_diameter_m
            self.centre_y_m = params.pool_centre_y_m
            self.centre_x_m = params.pool_centre_x_m
            self.floor_z_m = -params.pool_water_depth_m
            self.wall_top_z_m = params.pool_wall_height_m - params.pool_water_depth_m
            self.axis_z_m = math.nan
            self.water_half_width_m = self.radius_m
        else:
            self.radius_m = 0.5 * params.pipe_diameter_m
            self.centre_x_m = math.nan  # no centre along the axis: the pipe is endless
            self.centre_y_m = params.pipe_centre_y_m
            self.axis_z_m = self.radius_m - params.pipe_water_depth_m
            self.floor_z_m = -params.pipe_water_depth_m
            self.wall_top_z_m = self.axis_z_m + self.radius_m
            # The water surface z = 0 meets the pipe circle at y = yc +- this.
            self.water_half_width_m = math.sqrt(self.radius_m**2 - self.axis_z_m**2)
        #: Odom x of the faces across the pipe (its ends, junctions): planes x = const
        #: the rays meet within the pipe's circle; () in the pool and an endless pipe.
        self.faces_x_m: tuple[float, ...] = tuple(float(f) for f in params.pipe_faces_x_m)
        self._walls: Environment | None = None if self.faces_x_m else self
        self.water_surface_reflects: bool = params.water_surface_reflects
        start = self.start_pose()
        if not self.contains(start.x_m, start.y_m):
            raise EnvironmentInputError(
                f'environment.start_x_m, start_y_m = ({start.x_m}, {start.y_m}) is not on '
                f'the water of the {self.geometry}'
            )

    @property
    def params(self) -> EnvironmentParams:
        """The configuration this environment was built from."""
        return self._params

    @property
    def walls(self) -> Environment:
        """The same pool or pipe without the faces across the pipe (itself when it has none).

        What a positioning that tells a face from the wall casts against.
        """
        if self._walls is None:
            self._walls = Environment(dataclasses.replace(self._params, pipe_faces_x_m=()))
        return self._walls

    def start_pose(self) -> StartPose:
        """Return the configured start pose (``start_x_m``, ``start_y_m``, ``start_yaw_rad``).

        :return: the pose as a :class:`StartPose`.
        """
        p = self._params
        return StartPose(x_m=p.start_x_m, y_m=p.start_y_m, yaw_rad=p.start_yaw_rad)

    def contains(self, x_m: float, y_m: float) -> bool:
        """Whether the point (x, y) of the water surface is strictly inside the walls.

        :param x_m: odom x in m.
        :param y_m: odom y in m.
        :return: True inside the pool circle, or within the pipe's water surface width.
        """
        if self.geometry == 'pool':
            return math.hypot(x_m - self.centre_x_m, y_m - self.centre_y_m) < self.radius_m
        return abs(y_m - self.centre_y_m) < self.water_half_width_m

    def _on_water(self, hit_x: float, hit_y: float) -> bool:
        """Whether a point of the plane z = 0 is water (inside the walls, or on them)."""
        if self.geometry == 'pool':
            return math.hypot(hit_x - self.centre_x_m, hit_y - self.centre_y_m) <= self.radius_m
        return abs(hit_y - self.centre_y_m) <= self.water_half_width_m

    def _wall_distance(
        self, ox: float, oy: float, oz: float, dx: float, dy: float, dz: float
    ) -> float:
        """Nearest forward hit of the wall (pool: finite height; pipe: full circle)."""
        pool = self.geometry == 'pool'
        if pool:
            roots = _circle_roots(
                ox - self.centre_x_m, oy - self.centre_y_m, dx, dy, self.radius_m
            )
        else:
            roots = _circle_roots(oy - self.centre_y_m, oz - self.axis_z_m, dy, dz, self.radius_m)
        for t in roots:
            if t <= T_MIN_M:
                continue
            z = oz + t * dz
            # A pool ray above the wall top (or below the floor) passes the wall.
            if pool and not (self.floor_z_m <= z <= self.wall_top_z_m):
                continue
            return t
        return math.inf

    def _plane_distance(
        self, ox: float, oy: float, oz: float, dx: float, dy: float, dz: float, z_plane: float
    ) -> float:
        """Forward distance from above down to the plane z = z_plane within the walls."""
        if dz >= 0.0 or oz <= z_plane:
            return math.inf
        t = (oz - z_plane) / -dz
        if t <= T_MIN_M or not self._on_water(ox + t * dx, oy + t * dy):
            return math.inf
        return t

    def _cast(
        self, ox: float, oy: float, oz: float, dx: float, dy: float, dz: float
    ) -> tuple[float, str]:
        """:meth:`ray_hit` without the checks: ``(distance_m, surface)``.

        The direction must be a unit vector and everything finite (the caller built
        them so); nothing is validated.
        """
        best_t, best = self._wall_distance(ox, oy, oz, dx, dy, dz), 'wall'
        if self.water_surface_reflects and oz > 0.0:
            t_water = self._plane_distance(ox, oy, oz, dx, dy, dz, 0.0)
            if t_water < best_t:
                best_t, best = t_water, 'water'
        elif self.geometry == 'pool':
            # No reflection at the surface (or a submerged origin): the pool floor stops
            # the ray.  In the pipe the circle itself is the floor (the invert).
            t_floor = self._plane_distance(ox, oy, oz, dx, dy, dz, self.floor_z_m)
            if t_floor < best_t:
                best_t, best = t_floor, 'floor'
        if self.faces_x_m and (dx > PARALLEL_EPS or dx < -PARALLEL_EPS):
            # The nearest face ahead.  A face beyond the wall's hit is outside the
            # pipe's circle (the ray has left the pipe): only a nearer one counts.
            for xf in self.faces_x_m:
                t = (xf - ox) / dx
                if T_MIN_M < t < best_t:
                    best_t, best = t, 'face'
        if not math.isfinite(best_t):
            return math.inf, 'none'
        return best_t, best

    def ray_hit(self, origin: ArrayLike, direction: ArrayLike) -> RayHit:
        """Cast a ray and report the first surface it meets.

        :param origin: ray origin (3,) in odom, m.
        :param direction: unit direction (3,) in odom.
        :return: distance and surface name (``'none'`` and ``inf`` if nothing is hit).
        :raises EnvironmentInputError: on wrong shapes, non-finite values, non-unit direction.
        """
        distance, surface = self._cast(*_ray(origin, direction))
        return RayHit(distance, surface)

    def ray_distance(self, origin: ArrayLike, direction: ArrayLike) -> float:
        """Distance along a ray to the first wall or water hit (``math.inf`` if none).

        :param origin: ray origin (3,) in odom, m.
        :param direction: unit direction (3,) in odom.
        :return: distance in m.
        :raises EnvironmentInputError: on wrong shapes, non-finite values, non-unit direction.
        """
        return self.ray_hit(origin, direction).distance_m
