# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The two VL53L0X-like LiDARs: their rays, their beams (central or cone) and ranges.

See :mod:`quadfloat_ros.model.sensors` for the models and their definitions.  This
module does not import rclpy.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
import math
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from quadfloat_ros.model.environment import Environment, RayHit
from quadfloat_ros.model.geometry import (
    rotation_flat,
)
from quadfloat_ros.model.imu import state_components
from quadfloat_ros.model.sensor_noise import (
    BODY_X,
    BODY_Y,
    BODY_Z,
    LIDAR_STREAM,
    RADIATION_TYPE_INFRARED,
    BlockNormals,
    FloatArray,
    ParamsCache,
    frozen_array,
    noise_rng,
    noise_variance,
    quantise_scalar,
)
from quadfloat_ros.params import LidarParams

# --------------------------------------------------------------------------------------
# LiDAR
# --------------------------------------------------------------------------------------


class LidarReading(NamedTuple):
    """Ranges of the two LiDARs in m (REP 117: +inf no return, -inf too close)."""

    front_range_m: float
    left_range_m: float


@dataclass(frozen=True)
class LidarRay:
    """A sensor's beam axis in odom for a given state (arrays are read-only)."""

    origin: FloatArray
    direction: FloatArray


def _sensor_axes(
    params: LidarParams,
) -> tuple[tuple[FloatArray, FloatArray], tuple[FloatArray, FloatArray]]:
    """((front offset, front axis), (left offset, left axis)) in ``base_link``."""
    return (
        (np.array(params.front_offset_m, dtype=float), BODY_X),
        (np.array(params.left_offset_m, dtype=float), BODY_Y),
    )


def _rotate(r: Sequence[float], x: float, y: float, z: float) -> tuple[float, float, float]:
    """``R @ (x, y, z)`` for a row-major 9-sequence ``R``."""
    return (
        r[0] * x + r[1] * y + r[2] * z,
        r[3] * x + r[4] * y + r[5] * z,
        r[6] * x + r[7] * y + r[8] * z,
    )


def lidar_rays(state: ArrayLike, params: LidarParams) -> tuple[LidarRay, LidarRay]:
    """Beam axes of the front and left sensors in odom.

    :param state: plant state (12,) (only position and attitude are used).
    :param params: the ``lidar`` section (sensor offsets).
    :return: ``(front, left)`` rays.
    :raises SensorInputError: on a wrong state shape.
    """
    s = state_components(state)
    r_wb = rotation_flat(s[3], s[4], s[5])
    rays = []
    for offset, axis in _sensor_axes(params):
        ox, oy, oz = _rotate(r_wb, *offset.tolist())
        rays.append(
            LidarRay(
                origin=frozen_array([s[0] + ox, s[1] + oy, s[2] + oz]),
                direction=frozen_array(_rotate(r_wb, *axis.tolist())),
            )
        )
    return rays[0], rays[1]


def _cone_directions(axis: FloatArray, half_angle_rad: float, count: int) -> FloatArray:
    """``count`` unit vectors on a cone of ``half_angle_rad`` around body ``axis``."""
    # Two unit vectors perpendicular to the (body x or y) axis; body z is one of them.
    perp1 = BODY_Z
    perp2 = np.cross(axis, perp1)
    angles = 2.0 * math.pi * np.arange(count) / count
    ring = np.cos(angles)[:, None] * perp1 + np.sin(angles)[:, None] * perp2
    return math.cos(half_angle_rad) * axis + math.sin(half_angle_rad) * ring


#: One sensor's beam in ``base_link``: its origin and its rays' unit directions (the
#: axis first, then the cone edge with ``cone_min``), as Python floats.
BodyBeam = tuple[tuple[float, float, float], tuple[tuple[float, float, float], ...]]


def _lidar_beams_of(params: LidarParams) -> tuple[BodyBeam, BodyBeam]:
    out = []
    for offset, axis in _sensor_axes(params):
        beam = axis[None, :]
        if params.beam_model == 'cone_min':
            ring = _cone_directions(axis, 0.5 * params.field_of_view_rad, params.cone_rays)
            beam = np.vstack([beam, ring])
        ox, oy, oz = (float(v) for v in offset.tolist())
        out.append(
            ((ox, oy, oz), tuple((float(d[0]), float(d[1]), float(d[2])) for d in beam.tolist()))
        )
    return out[0], out[1]


def lidar_beams(params: LidarParams) -> tuple[BodyBeam, BodyBeam]:
    """Origins and ray directions of the front and left beams in ``base_link``.

    ``beam_model = 'central'``: the axis only (body +x, body +y); ``'cone_min'``: the
    axis, then ``cone_rays`` rays evenly around the edge of the ``field_of_view_rad``
    cone, the first one towards body +z.  The range model takes the nearest hit over
    the rays; :mod:`~quadfloat_ros.control.estimation` inverts the same rays.

    :param params: the ``lidar`` section.
    :return: ``((front origin, front rays), (left origin, left rays))``.
    """
    return _beams(params)


# lidar_beams gets the same (frozen) LidarParams every call: its rays are kept.
_beams = ParamsCache(LidarParams, _lidar_beams_of)


class LidarModel:
    """Two VL53L0X-like time-of-flight rangers (front: body +x, left: body +y).

    The attributes ``radiation_type``, ``field_of_view``, ``min_range`` and ``max_range``
    are the ``sensor_msgs/Range`` fields the node copies; ``variance_m2`` is the range
    variance (noise plus quantisation).

    :param params: the ``lidar`` configuration section.
    :param environment: the walls and water to range to.
    :param seed: non-negative seed of the noise stream.
    :raises SensorInputError: on a bad seed.
    """

    def __init__(self, params: LidarParams, environment: Environment, seed: int) -> None:
        self._params = params
        self._environment = environment
        # Two normals every call, even for a missed ray, to keep the stream aligned.
        self._normals = BlockNormals(noise_rng(seed, LIDAR_STREAM), 2)
        self.radiation_type: int = RADIATION_TYPE_INFRARED
        self.field_of_view: float = params.field_of_view_rad
        self.min_range: float = params.min_range_m
        self.max_range: float = params.max_range_m
        self.variance_m2: float = noise_variance(params.noise_std_m, params.quantum_m)
        # Per sensor: its offset and its rays' directions in base_link, as Python floats
        # (the axis first; with 'cone_min' also the cone's edge).
        self._sensors: list[BodyBeam] = list(_lidar_beams_of(params))
        self._range_noise = (
            float(params.noise_std_m),
            float(params.quantum_m),
            float(params.min_range_m),
            float(params.max_range_m),
        )

    @property
    def params(self) -> LidarParams:
        """The configuration of this model."""
        return self._params

    @property
    def environment(self) -> Environment:
        """The environment the rays are cast into."""
        return self._environment

    def true_hits(self, state: ArrayLike) -> tuple[RayHit, RayHit]:
        """Noise-free first hits of the front and left beams (nearest over the beam).

        :param state: plant state (12,).
        :return: ``(front, left)`` hits with distance and surface name.
        :raises SensorInputError: on a wrong state shape.
        """
        (front, front_surface), (left, left_surface) = self._true_hits(state_components(state))
        return RayHit(front, front_surface), RayHit(left, left_surface)

    def _true_hits(self, s: Sequence[float]) -> list[tuple[float, str]]:
        """``(distance_m, surface)`` of the front and left beams for a valid state."""
        x, y, z = s[0], s[1], s[2]
        r = rotation_flat(s[3], s[4], s[5])
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = r
        cast = self._environment._cast
        hits = []
        for (ax, ay, az), beam in self._sensors:
            # Origin s[0:3] + R a and directions R e: rotations of unit vectors, so the
            # environment's input checks can be skipped.
            ox = x + (r00 * ax + r01 * ay + r02 * az)
            oy = y + (r10 * ax + r11 * ay + r12 * az)
            oz = z + (r20 * ax + r21 * ay + r22 * az)
            best: tuple[float, str] = (math.inf, 'none')
            for ex, ey, ez in beam:
                hit = cast(
                    ox,
                    oy,
                    oz,
                    r00 * ex + r01 * ey + r02 * ez,
                    r10 * ex + r11 * ey + r12 * ez,
                    r20 * ex + r21 * ey + r22 * ez,
                )
                if hit[0] < best[0]:
                    best = hit
            hits.append(best)
        return hits

    def _measure(self, distance_m: float, z: float) -> float:
        """Noise, 1 mm quantisation and REP 117 limits applied to a true distance."""
        if not math.isfinite(distance_m):
            return math.inf
        std, lsb, lowest, highest = self._range_noise
        measured = quantise_scalar(distance_m + std * z, lsb)
        if measured > highest:
            return math.inf
        if measured < lowest:
            return -math.inf
        return measured

    def sample(self, state: ArrayLike) -> LidarReading:
        """Measure both ranges for the given plant state.

        :param state: plant state (12,).
        :return: ``(front_range_m, left_range_m)``.
        :raises SensorInputError: on a wrong state shape.
        """
        (front, _), (left, _) = self._true_hits(state_components(state))
        z_front, z_left = self._normals.take()
        return LidarReading(self._measure(front, z_front), self._measure(left, z_left))
