# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The IMU, LiDAR and position estimate of N vehicles at once, for the batched loop.

What :mod:`~quadfloat_ros.sim.closed_loop` chains per vehicle with ``sensors='models'``, as
numpy over a fleet, each vehicle drawing from the generators its scalar run would build,
so the batch sees the same noise as N scalar runs.  The pool with ``lidar.beam_model:
central`` only; anything else raises :class:`BatchSensorError` (docs/montecarlo.md).
Ours: the vectorisation; the models are the scalar modules'.  No rclpy.
"""

from __future__ import annotations

from collections.abc import Sequence
import math
from typing import cast

import numpy as np
import numpy.typing as npt

from quadfloat_ros.control.batch import wrap_angles
from quadfloat_ros.control.estimation import (
    DEGENERATE_SIN,
    RECAST_TOL_M,
    WATER_SIGMAS,
)
from quadfloat_ros.model.environment import PARALLEL_EPS, T_MIN_M, Environment
from quadfloat_ros.model.geometry import rotation_entries, rotation_flat
from quadfloat_ros.model.lidar import lidar_beams
from quadfloat_ros.model.sensor_noise import IMU_STREAM, LIDAR_STREAM, noise_rng
from quadfloat_ros.params import Config
from quadfloat_ros.sim.errors import BatchSensorError

__all__ = ['BatchSensorError', 'BatchSensors', 'rotation_rows']

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]
Rows = tuple[FloatArray, ...]

#: Samples' worth of normals drawn per generator call.
_BLOCK_SAMPLES = 512
# Below this |pitch| (rad) the Euler angles of a level-mounted IMU need no matrices.
_FAST_PITCH_RAD = 1.5


def rotation_rows(phi: FloatArray, theta: FloatArray, psi: FloatArray) -> Rows:
    """The 9 entries of R = Rz Ry Rx (row-major) for each vehicle, as arrays (N,)."""
    return cast(
        Rows,
        rotation_entries(
            np.cos(phi), np.sin(phi), np.cos(theta), np.sin(theta), np.cos(psi), np.sin(psi)
        ),
    )


def _matmul(a: Rows, b: Sequence[float]) -> Rows:
    """``A B`` with A per vehicle (9 arrays) and B a fixed row-major 3x3."""
    return tuple(
        a[3 * i] * b[j] + a[3 * i + 1] * b[3 + j] + a[3 * i + 2] * b[6 + j]
        for i in range(3)
        for j in range(3)
    )


def _euler(r: Rows) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``_euler_from_flat`` of each vehicle's matrix: (phi, theta, psi)."""
    theta = np.arcsin(np.clip(-r[6], -1.0, 1.0))
    regular = np.hypot(r[0], r[3]) > 1e-9
    phi = np.where(regular, np.arctan2(r[7], r[8]), 0.0)
    psi = np.where(regular, np.arctan2(r[3], r[0]), np.arctan2(-r[1], r[4]))
    return wrap_angles(phi), theta, wrap_angles(psi)


def _quantise(values: FloatArray, quantum: float) -> FloatArray:
    return values if quantum <= 0.0 else np.round(values / quantum) * quantum


class _Streams:
    """Per-vehicle normals, ``count`` per sample, drawn ``_BLOCK_SAMPLES`` samples at once."""

    def __init__(self, seeds: Sequence[int], stream: int, count: int) -> None:
        self._rngs = [noise_rng(int(s), stream) for s in seeds]
        self._count = count
        # Row i: vehicle i's next samples' normals, in its generator's order.
        self._block = np.empty((len(seeds), _BLOCK_SAMPLES * count))
        self._samples = self._block.reshape(len(seeds), _BLOCK_SAMPLES, count)
        self._next = _BLOCK_SAMPLES

    def take(self) -> FloatArray:
        """The next sample's normals, (count, N)."""
        if self._next >= _BLOCK_SAMPLES:
            for rng, row in zip(self._rngs, self._block):
                rng.standard_normal(out=row)
            self._next = 0
        out = self._samples[:, self._next, :].T
        self._next += 1
        return out


class BatchSensors:
    """IMU attitude and LiDAR position of N vehicles, as the drivers hand them over.

    :param config: the configuration (``imu``, ``lidar``, ``environment``).
    :param seeds: each vehicle's plant seed (IMU ``seed``, LiDAR ``seed + 1``), or None
        for ideal sensors (true attitude with the yaw wrapped, true x, y).
    :raises BatchSensorError: for a geometry or beam model it does not model.
    """

    def __init__(self, config: Config, seeds: Sequence[int] | None) -> None:
        self._ideal = seeds is None
        env, lidar = config.environment, config.lidar
        if seeds is None:
            return
        if env.geometry != 'pool':
            raise BatchSensorError(
                f'environment.geometry = {env.geometry!r}: the batched sensors model the pool only'
            )
        if lidar.beam_model != 'central':
            raise BatchSensorError(
                f'lidar.beam_model = {lidar.beam_model!r}: the batched sensors model '
                "'central' only"
            )
        self._env = Environment(env)
        self._imu = config.imu
        self._lidar = lidar
        self._r_bi = rotation_flat(*(float(v) for v in config.imu.mounting_rpy_rad))
        r = self._r_bi
        self._level_mount = r == (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
        self._r_bi_t = (r[0], r[3], r[6], r[1], r[4], r[7], r[2], r[5], r[8])
        self._imu_noise = _Streams(seeds, IMU_STREAM, 9)
        self._lidar_noise = _Streams([int(s) + 1 for s in seeds], LIDAR_STREAM, 2)
        (front, _), (left, _) = lidar_beams(lidar)
        self._offsets = (front, left)
        variance = lidar.noise_std_m**2 + lidar.quantum_m**2 / 12.0
        self._sigma = math.sqrt(variance)
        self._prior: tuple[FloatArray, FloatArray, BoolArray] | None = None

    def attitude(self, states: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(roll, pitch, yaw) of base_link from each vehicle's IMU sample of this tick.

        :param states: (N, 12).
        :return: three arrays (N,).
        """
        if self._ideal:
            return states[:, 3], states[:, 4], wrap_angles(states[:, 5])
        z = self._imu_noise.take()
        imu = self._imu
        std, lsb = imu.orientation_noise_std_rad, imu.orientation_quantum_rad
        phi, theta, psi = states[:, 3], states[:, 4], states[:, 5]
        if self._level_mount and float(np.abs(theta).max()) < _FAST_PITCH_RAD:
            # IMU mounted level and |theta| < pi/2: the Euler angles of R(phi, theta, psi)
            # are the wrapped angles themselves (to rounding), before and after the noise.
            euler: tuple[FloatArray, ...] = (wrap_angles(phi), theta, wrap_angles(psi))
        else:
            euler = _euler(_matmul(rotation_rows(phi, theta, psi), self._r_bi))
        roll, pitch, yaw = (_quantise(a + std * z[i], lsb) for i, a in enumerate(euler))
        if self._level_mount and float(np.abs(pitch).max()) < _FAST_PITCH_RAD:
            return wrap_angles(roll), pitch, wrap_angles(yaw)
        return _euler(_matmul(rotation_rows(roll, pitch, yaw), self._r_bi_t))

    def _cast(self, o: Rows, d: Rows) -> tuple[FloatArray, BoolArray]:
        """Environment._cast of each vehicle's ray: (distance, hit is the wall)."""
        env = self._env
        ox, oy, oz = o
        dx, dy, dz = d
        p, q = ox - env.centre_x_m, oy - env.centre_y_m
        a = dx * dx + dy * dy
        half_b = p * dx + q * dy
        c = p * p + q * q - env.radius_m * env.radius_m
        disc = half_b * half_b - a * c
        ok = (a >= PARALLEL_EPS) & (disc >= 0.0)
        with np.errstate(invalid='ignore', divide='ignore'):
            sq = np.sqrt(np.where(ok, disc, 0.0))
            k = np.where(half_b >= 0.0, -(half_b + sq), sq - half_b)
            t1 = np.where(k == 0.0, 0.0, k / np.where(ok, a, 1.0))
            t2 = np.where(k == 0.0, 0.0, c / np.where(k == 0.0, 1.0, k))
        lo, hi = np.minimum(t1, t2), np.maximum(t1, t2)
        wall = np.full(ox.shape, math.inf)
        for t in (hi, lo):  # the nearer root that qualifies wins
            z = oz + t * dz
            good = ok & (t > T_MIN_M) & (env.floor_z_m <= z) & (z <= env.wall_top_z_m)
            wall = np.where(good, t, wall)
        # Above the water (reflecting): the surface; else the floor stops the ray.
        plane_z = np.where((oz > 0.0) & env.water_surface_reflects, 0.0, env.floor_z_m)
        with np.errstate(invalid='ignore', divide='ignore'):
            t = np.where(dz < 0.0, (oz - plane_z) / -np.where(dz < 0.0, dz, -1.0), math.inf)
            hx, hy = ox + t * dx, oy + t * dy
        on_water = np.hypot(hx - env.centre_x_m, hy - env.centre_y_m) <= env.radius_m
        plane = np.where((dz < 0.0) & (oz > plane_z) & (t > T_MIN_M) & on_water, t, math.inf)
        best = np.minimum(wall, plane)
        return best, np.isfinite(best) & (plane >= wall)

    def _ranges(self, states: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Each vehicle's (front, left) ranges as the LiDAR driver receives them."""
        r = rotation_rows(states[:, 3], states[:, 4], states[:, 5])
        z = self._lidar_noise.take()
        lidar = self._lidar
        out = []
        for b, ((ax, ay, az), column) in enumerate(zip(self._offsets, (0, 1))):
            o = tuple(
                states[:, i] + (r[3 * i] * ax + r[3 * i + 1] * ay + r[3 * i + 2] * az)
                for i in range(3)
            )
            d = (r[column], r[3 + column], r[6 + column])
            distance, _ = self._cast(o, d)
            with np.errstate(invalid='ignore'):
                measured = _quantise(distance + lidar.noise_std_m * z[b], lidar.quantum_m)
            measured = np.where(measured > lidar.max_range_m, math.inf, measured)
            measured = np.where(measured < lidar.min_range_m, -math.inf, measured)
            measured = np.where(np.isfinite(distance), measured, math.inf)
            out.append(measured.astype(np.float32).astype(np.float64))
        return out[0], out[1]

    def position(
        self, states: FloatArray, attitude: tuple[FloatArray, FloatArray, FloatArray]
    ) -> tuple[FloatArray, FloatArray, BoolArray]:
        """The LiDAR driver's (x, y) for a pair sampled now, and where it has one.

        :param states: (N, 12) true states (the rays are cast from them).
        :param attitude: the IMU attitude of this tick (the estimator's input).
        :return: x, y (NaN where invalid) and the validity mask.
        """
        if self._ideal:
            n = states.shape[0]
            return states[:, 0].copy(), states[:, 1].copy(), np.ones(n, dtype=bool)
        front, left = self._ranges(states)
        x, y, valid = self._estimate(front, left, attitude)
        if self._prior is None:
            self._prior = (x.copy(), y.copy(), valid.copy())
        else:
            px, py, has = self._prior
            self._prior = (np.where(valid, x, px), np.where(valid, y, py), has | valid)
        return x, y, valid

    def _estimate(
        self,
        r0: FloatArray,
        r1: FloatArray,
        attitude: tuple[FloatArray, FloatArray, FloatArray],
    ) -> tuple[FloatArray, FloatArray, BoolArray]:
        """estimate_planar_position, central beams in the pool, z = 0, for each vehicle."""
        env, lidar = self._env, self._lidar
        r = rotation_rows(*attitude)
        rays = ((r[0], r[3], r[6]), (r[1], r[4], r[7]))
        offs = tuple(
            tuple(r[3 * i] * ax + r[3 * i + 1] * ay + r[3 * i + 2] * az for i in range(3))
            for (ax, ay, az) in self._offsets
        )
        valid = np.ones(r0.shape, dtype=bool)
        for rng, (_, _, oz), (_, _, dz) in zip((r0, r1), offs, rays):
            valid &= np.isfinite(rng) & (lidar.min_range_m <= rng) & (rng <= lidar.max_range_m)
            # A range the water surface (or the floor) under the beam can explain.
            plane_z = np.where((oz > 0.0) & env.water_surface_reflects, 0.0, env.floor_z_m)
            with np.errstate(invalid='ignore', divide='ignore'):
                t_plane = (oz - plane_z) / -np.where(dz < 0.0, dz, -1.0)
            looks_down = (dz < 0.0) & (oz > plane_z)
            valid &= ~(looks_down & (rng >= t_plane - WATER_SIGMAS * self._sigma - RECAST_TOL_M))
        radius, cx, cy = env.radius_m, env.centre_x_m, env.centre_y_m
        u0x, u0y = offs[0][0] + r0 * rays[0][0], offs[0][1] + r0 * rays[0][1]
        u1x, u1y = offs[1][0] + r1 * rays[1][0], offs[1][1] + r1 * rays[1][1]
        chord_x, chord_y = u0x - u1x, u0y - u1y
        dist = np.sqrt(chord_x * chord_x + chord_y * chord_y)
        with np.errstate(invalid='ignore', divide='ignore'):
            valid &= (dist <= 2.0 * radius) & (dist >= 1e-9)
            mid_x, mid_y = -0.5 * (u0x + u1x), -0.5 * (u0y + u1y)
            half = np.sqrt(np.maximum(radius * radius - 0.25 * dist * dist, 0.0))
            nx, ny = -chord_y / dist, chord_x / dist
            cands = []
            for sign in (1.0, -1.0):
                px, py = cx + mid_x + sign * half * nx, cy + mid_y + sign * half * ny
                cands.append((px, py, self._ranges_match(px, py, (r0, r1), offs, rays)))
        (p0x, p0y, ok0), (p1x, p1y, ok1) = cands
        if self._prior is not None:
            ref_x = np.where(self._prior[2], self._prior[0], np.nan)
            ref_y = np.where(self._prior[2], self._prior[1], np.nan)
        else:
            ref_x = ref_y = np.full(r0.shape, np.nan)
        naive_x = cx + radius - lidar.front_offset_m[0] - r0
        naive_y = cy + radius - lidar.left_offset_m[1] - r1
        ref_x = np.where(np.isnan(ref_x), naive_x, ref_x)
        ref_y = np.where(np.isnan(ref_y), naive_y, ref_y)
        d0 = np.sqrt((p0x - ref_x) * (p0x - ref_x) + (p0y - ref_y) * (p0y - ref_y))
        d1 = np.sqrt((p1x - ref_x) * (p1x - ref_x) + (p1y - ref_y) * (p1y - ref_y))
        # Sorted by distance, stable: the + solution wins ties.
        first = ok0 & (~ok1 | (d0 <= d1))
        px, py = np.where(first, p0x, p1x), np.where(first, p0y, p1y)
        valid &= ok0 | ok1
        # The wall normals at the two hits must not be parallel.
        u0x_, u0y_ = px - cx + u0x, py - cy + u0y
        u1x_, u1y_ = px - cx + u1x, py - cy + u1y
        det = u0x_ * u1y_ - u0y_ * u1x_
        valid &= np.abs(det) / (radius * radius) >= DEGENERATE_SIN
        return np.where(valid, px, np.nan), np.where(valid, py, np.nan), valid

    def _ranges_match(
        self,
        px: FloatArray,
        py: FloatArray,
        ranges: tuple[FloatArray, FloatArray],
        offs: tuple[Rows, ...],
        rays: tuple[Rows, ...],
    ) -> BoolArray:
        """_ranges_match of the central beams: inside, and each re-cast hits the wall."""
        env = self._env
        cx, cy, radius = env.centre_x_m, env.centre_y_m, env.radius_m
        ok = np.hypot(px - cx, py - cy) < radius
        for rng, (ox, oy, oz), d in zip(ranges, offs, rays):
            bx, by = px + ox, py + oy
            ok &= np.hypot(bx - cx, by - cy) < radius
            distance, on_wall = self._cast((bx, by, np.broadcast_to(oz, bx.shape)), d)
            with np.errstate(invalid='ignore'):
                ok &= on_wall & (np.abs(distance - rng) <= RECAST_TOL_M)
        return ok
