# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The water's surface: the pool's sloshing modes, excited by the hull, and ambient waves.

Linear potential flow in a round pool of radius ``R`` and depth ``h``: the modes
``J_m(k r) cos/sin(m theta)`` with ``k = j'_mn / R`` (``j'_mn`` the zeros of ``J_m'``,
no flow through the wall) and ``omega^2 = g k tanh(k h)``.  The floating hull is a
pressure patch of total force ``m g`` at its position; docs/waves.md derives the modal
equations, the coupling and the limits.  Ambient waves are seeded plane-wave components
of linear theory.  What acts on the hull is the surface's slope at its position (the
plant turns it into restoring moments about the surface normal and a drift force:
:meth:`~quadfloat_ros.model.dynamics.PlantModel.wave_forcing`).  Bessel functions and
the dispersion relation's root are scipy's; the rest is ours.  No rclpy.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
import math

import numpy as np
from scipy.optimize import brentq
from scipy.special import jn_zeros, jnp_zeros, jv

from quadfloat_ros.model.errors import WaveError
from quadfloat_ros.params import EnvironmentParams, VehicleParams

__all__ = [
    'AmbientWaves',
    'BatchSurfaceWaves',
    'PoolWaves',
    'SloshingMode',
    'SurfaceWaves',
    'WaveSettings',
    'sloshing_modes',
    'surface_waves',
    'wavenumber',
]


@dataclass(frozen=True)
class SloshingMode:
    """One mode ``J_m(k r) {cos, sin}(m theta)`` of the round pool."""

    m: int  # azimuthal order
    n: int  # radial order (1: the first zero of J_m')
    k_rad_m: float  # wavenumber
    omega_rad_s: float  # natural frequency

    @property
    def period_s(self) -> float:
        return 2.0 * math.pi / self.omega_rad_s


def sloshing_modes(
    radius_m: float, depth_m: float, m_max: int, n_max: int, gravity_m_s2: float = 9.81
) -> list[SloshingMode]:
    """The pool's modes up to azimuthal order ``m_max`` and radial order ``n_max``,
    slowest first (``m = 0`` starts at the first non-zero root: the zero root is the
    still level).

    :raises WaveError: on a radius or depth that is not > 0, or orders below 0 / 1.
    """
    for name, value in (('radius_m', radius_m), ('depth_m', depth_m)):
        if not (math.isfinite(value) and value > 0.0):
            raise WaveError(f'{name} = {value!r}: must be > 0')
    if m_max < 0 or n_max < 1:
        raise WaveError(f'm_max = {m_max}, n_max = {n_max}: need m_max >= 0 and n_max >= 1')
    modes = []
    for m in range(m_max + 1):
        # J_0' = -J_1: the non-zero roots of J_0' are those of J_1.
        roots = jn_zeros(1, n_max) if m == 0 else jnp_zeros(m, n_max)
        for n, root in enumerate(roots, start=1):
            k = float(root) / radius_m
            omega = math.sqrt(gravity_m_s2 * k * math.tanh(k * depth_m))
            modes.append(SloshingMode(m, n, k, omega))
    return sorted(modes, key=lambda mode: mode.omega_rad_s)


@dataclass(frozen=True)
class WaveSettings:
    """What the pool's modes need (SI units).

    :param hull_mass_kg: the pressure patch's mass: the hull's times the coupling
        (``environment.waves_hull_coupling``; 1: the hull's weight).
    :param damping_ratio: of every mode (the pool's viscous and wall losses).
    """

    radius_m: float
    depth_m: float
    hull_mass_kg: float
    water_density_kg_m3: float = 1000.0
    gravity_m_s2: float = 9.81
    m_max: int = 3
    n_max: int = 3
    damping_ratio: float = 0.02


class PoolWaves:
    """The modal amplitudes of the pool, stepped with the hull's position.

    Each mode shape (cos and sin for ``m > 0``) has an amplitude ``a`` (m) with
    ``a'' + 2 zeta omega a' + omega^2 a = -omega^2 c psi(r_hull)``, ``psi`` the shape
    normalised to 1 at the wall, ``c = m_hull / (rho N)`` and ``N = int psi^2 dA``.  The
    hull feels only the dynamic part ``a + c psi(r_hull)``: the quasi-static depression
    it carries along is its own draft, already in the hydrostatics.  A hull at rest in
    still water therefore makes no waves and feels none.

    :raises WaveError: on a setting out of range.
    """

    def __init__(self, settings: WaveSettings, x0_m: float = 0.0, y0_m: float = 0.0) -> None:
        s = settings
        if not 0.0 <= s.damping_ratio < 1.0:
            raise WaveError(f'damping_ratio = {s.damping_ratio!r}: must be in [0, 1)')
        if not s.hull_mass_kg > 0.0:
            raise WaveError(f'hull_mass_kg = {s.hull_mass_kg!r}: must be > 0')
        self.settings = s
        self.modes = sloshing_modes(s.radius_m, s.depth_m, s.m_max, s.n_max, s.gravity_m_s2)
        shapes = []  # (mode, phase): phase 0 cos, 1 sin
        for mode in self.modes:
            shapes.append((mode, 0))
            if mode.m > 0:
                shapes.append((mode, 1))
        self.shapes = shapes
        r = s.radius_m
        # N = int (J_m(kr)/J_m(kR))^2 cos^2(m t) dA = pi R^2 / 2 (1 - m^2/(kR)^2) for
        # m > 0 (J_m'(kR) = 0), pi R^2 for m = 0.
        norms = np.array(
            [
                math.pi
                * r
                * r
                * (1.0 if mo.m == 0 else 0.5 * (1.0 - (mo.m / (mo.k_rad_m * r)) ** 2))
                for mo, _ in shapes
            ]
        )
        # Per shape, as arrays (one scipy call per query, not one per shape).
        self._m = np.array([mo.m for mo, _ in shapes])
        self._k = np.array([mo.k_rad_m for mo, _ in shapes])
        self._sin = np.array([phase == 1 for _, phase in shapes])
        # J_{m-1}, J_m, J_{m+1} of every mode (not shape) in one scipy call per radius:
        # J_m' = (J_{m-1} - J_{m+1}) / 2 and J_m(x) / x = (J_{m-1} + J_{m+1}) / (2 m).
        mode_index = {id(mo): i for i, mo in enumerate(self.modes)}
        self._mode_of = np.array([mode_index[id(mo)] for mo, _ in shapes])
        mm = np.array([mo.m for mo in self.modes])
        self._orders = np.concatenate((mm - 1, mm, mm + 1)).astype(float)  # faster in jv
        self._k3 = np.tile([mo.k_rad_m for mo in self.modes], 3)
        self._bessel_at: tuple[float, np.ndarray, np.ndarray, np.ndarray] | None = None
        self._omega = np.array([mo.omega_rad_s for mo, _ in shapes])
        self._coupling = s.hull_mass_kg / (s.water_density_kg_m3 * norms)
        self._wall = jv(self._m, self._k * r)
        self.time_s = 0.0
        psi0 = self.shape_values(x0_m, y0_m)
        self.amplitude = -self._coupling * psi0  # the hull's static depression: no waves
        self.rate = np.zeros(len(shapes))
        self._factors: tuple[float, np.ndarray, np.ndarray, np.ndarray] | None = None

    def _bessel(self, rad: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per shape at radius ``rad``: ``J_m(k r)``, ``J_m'(k r)`` and ``J_m(k r) / r``
        (its limit at ``r = 0``); the last radius's are kept (the plant asks the slope
        and then steps at the same place)."""
        cached = self._bessel_at
        if cached is not None and cached[0] == rad:
            return cached[1], cached[2], cached[3]
        lower, mid, upper = jv(self._orders, self._k3 * rad).reshape(3, -1)[:, self._mode_of]
        derivative = 0.5 * (lower - upper)
        # m = 0 never uses J_0 / r (its angular derivative is 0): any finite value.
        over_r = self._k * (lower + upper) / (2.0 * np.maximum(self._m, 1))
        self._bessel_at = (rad, mid, derivative, over_r)
        return mid, derivative, over_r

    def shape_values(self, x_m: float, y_m: float) -> np.ndarray:
        """Every mode shape at a point (pool centre at the origin)."""
        rad = math.hypot(x_m, y_m)
        mt = self._m * math.atan2(y_m, x_m)
        ang = np.where(self._sin, np.sin(mt), np.cos(mt))
        return self._bessel(rad)[0] / self._wall * ang

    def shape_gradients(self, x_m: float, y_m: float) -> np.ndarray:
        """The gradient (d/dx, d/dy) of every mode shape at a point, shape (n, 2)."""
        rad = math.hypot(x_m, y_m)
        theta = math.atan2(y_m, x_m)
        ct, st = math.cos(theta), math.sin(theta)
        m = self._m
        _, derivative, over_r = self._bessel(rad)
        radial = self._k * derivative / self._wall
        mt = m * theta
        sin_mt, cos_mt = np.sin(mt), np.cos(mt)
        ang = np.where(self._sin, sin_mt, cos_mt)
        dang = np.where(self._sin, m * cos_mt, -m * sin_mt)
        tangential = over_r / self._wall * dang
        d_r = radial * ang
        return np.stack((d_r * ct - tangential * st, d_r * st + tangential * ct), axis=1)

    def step(self, dt_s: float, x_m: float, y_m: float) -> None:
        """Advance ``dt_s`` with the hull at ``(x_m, y_m)`` (held over the step: exact
        solution of each damped oscillator under a constant forcing)."""
        if not (math.isfinite(dt_s) and dt_s > 0.0):
            raise WaveError(f'dt_s = {dt_s!r}: must be > 0')
        if not math.isfinite(x_m + y_m):
            raise WaveError(f'hull position ({x_m!r}, {y_m!r}): must be finite')
        target = -self._coupling * self.shape_values(x_m, y_m)  # equilibrium under the load
        self.amplitude, self.rate, self._factors = damped_modes_step(
            self.amplitude,
            self.rate,
            target,
            dt_s,
            self.settings.damping_ratio,
            self._omega,
            self._factors,
        )
        self.time_s += dt_s

    def dynamic_amplitudes(self, x_m: float, y_m: float) -> np.ndarray:
        """The amplitudes less the hull's own quasi-static depression at ``(x, y)``."""
        return self.amplitude + self._coupling * self.shape_values(x_m, y_m)

    def elevation(self, x_m: float, y_m: float, hull_x_m: float, hull_y_m: float) -> float:
        """Surface elevation (m) at a point, without the hull's own depression."""
        return float(self.dynamic_amplitudes(hull_x_m, hull_y_m) @ self.shape_values(x_m, y_m))

    def slope(self, x_m: float, y_m: float) -> tuple[float, float]:
        """The surface slope ``(d eta/dx, d eta/dy)`` the hull at ``(x, y)`` feels."""
        g = self.dynamic_amplitudes(x_m, y_m) @ self.shape_gradients(x_m, y_m)
        return float(g[0]), float(g[1])


def wavenumber(omega_rad_s: float, depth_m: float, gravity_m_s2: float = 9.81) -> float:
    """The ``k`` of ``omega^2 = g k tanh(k h)`` (scipy's ``brentq`` between the shallow-
    and the deep-water values, which bracket it).

    :raises WaveError: on a frequency or depth that is not > 0.
    """
    for name, value in (('omega_rad_s', omega_rad_s), ('depth_m', depth_m)):
        if not (math.isfinite(value) and value > 0.0):
            raise WaveError(f'{name} = {value!r}: must be > 0')
    deep = omega_rad_s * omega_rad_s / gravity_m_s2
    shallow = omega_rad_s / math.sqrt(gravity_m_s2 * depth_m)
    return float(
        brentq(
            lambda k: gravity_m_s2 * k * math.tanh(k * depth_m) - omega_rad_s**2,
            0.5 * min(deep, shallow),
            2.0 * max(deep, shallow),
        )
    )


class AmbientWaves:
    """Ambient waves: ``count`` seeded plane-wave components of linear theory.

    ``eta = sum a cos(k . x - omega t + phase)``, each ``a = rms sqrt(2 / count)`` so the
    elevation's RMS is ``rms_m``; periods evenly over ``period (1 +- 0.2)``, directions
    (where they travel towards) uniform in ``direction +- spread``, phases uniform
    (one component: exactly the period and direction); ``k`` from the dispersion
    relation at the water's depth.  They do not see the walls (docs/waves.md, Limits).

    :raises WaveError: on a setting out of range.
    """

    def __init__(
        self,
        rms_m: float,
        period_s: float,
        direction_rad: float,
        count: int,
        spread_rad: float,
        depth_m: float,
        seed: int,
        gravity_m_s2: float = 9.81,
    ) -> None:
        if not (math.isfinite(rms_m) and rms_m >= 0.0):
            raise WaveError(f'rms_m = {rms_m!r}: must be >= 0')
        if count < 1:
            raise WaveError(f'count = {count!r}: must be >= 1')
        rng = np.random.default_rng(seed)
        if count == 1:
            periods = np.array([period_s])
            heading = np.array([direction_rad])
            phase = np.zeros(1)
        else:
            periods = period_s * np.linspace(0.8, 1.2, count)
            heading = direction_rad + rng.uniform(-spread_rad, spread_rad, count)
            phase = rng.uniform(0.0, 2.0 * math.pi, count)
        self.omega = 2.0 * math.pi / periods
        k = np.array([wavenumber(w, depth_m, gravity_m_s2) for w in self.omega])
        self.kx, self.ky = k * np.cos(heading), k * np.sin(heading)
        self.amplitude = rms_m * math.sqrt(2.0 / count) * np.ones(count)
        self.phase = phase

    def _angle(self, x_m: float, y_m: float, t_s: float) -> np.ndarray:
        return self.kx * x_m + self.ky * y_m - self.omega * t_s + self.phase

    def elevation(self, x_m: float, y_m: float, t_s: float) -> float:
        """Elevation (m) at odom ``(x, y)`` and time ``t_s``."""
        return float(self.amplitude @ np.cos(self._angle(x_m, y_m, t_s)))

    def slope(self, x_m: float, y_m: float, t_s: float) -> tuple[float, float]:
        """``(d eta/dx, d eta/dy)`` at odom ``(x, y)`` and time ``t_s``."""
        s = -self.amplitude * np.sin(self._angle(x_m, y_m, t_s))
        return float(s @ self.kx), float(s @ self.ky)


#: A step's decay and rotation, kept while the step stays the same: ``(dt_s, exp(-zeta w
#: dt), cos(wd dt), sin(wd dt))``.
StepFactors = tuple[float, np.ndarray, np.ndarray, np.ndarray]


def damped_modes_step(
    amplitude: np.ndarray,
    rate: np.ndarray,
    target: np.ndarray,
    dt_s: float,
    zeta: float | np.ndarray,
    omega: np.ndarray,
    factors: StepFactors | None,
) -> tuple[np.ndarray, np.ndarray, StepFactors]:
    """Damped oscillators (the sloshing modes: one pool, or a pool a vehicle) advanced
    ``dt_s`` under a forcing held over the step, whose equilibrium is ``target``: the
    exact solution.  ``factors`` of the same ``dt_s`` are reused (the same step tick
    after tick: its decay and rotation once).

    :return: the new amplitudes and rates, and the factors used.
    """
    wd = omega * np.sqrt(1.0 - zeta * zeta)
    if factors is None or factors[0] != dt_s:
        wdt = wd * dt_s
        factors = (dt_s, np.exp(-zeta * omega * dt_s), np.cos(wdt), np.sin(wdt))
    _, e, c, s = factors
    a0 = amplitude - target
    v0 = rate
    return (
        target + e * (a0 * c + (v0 + zeta * omega * a0) / wd * s),
        e * (v0 * c - (omega * omega * a0 + zeta * omega * v0) / wd * s),
        factors,
    )


class SurfaceWaves:
    """The water surface the plant's hull rides: the pool's modes plus ambient waves.

    Positions are odom; the modes are about the pool centre.  Queries are at
    :attr:`time_s`; :meth:`step` moves it on with the hull where it was.
    """

    def __init__(
        self,
        pool: PoolWaves | None,
        ambient: AmbientWaves | None,
        pool_centre_m: tuple[float, float] = (0.0, 0.0),
    ) -> None:
        self.pool = pool
        self.ambient = ambient
        self._cx, self._cy = pool_centre_m
        self.time_s = 0.0

    def slope(self, x_m: float, y_m: float) -> tuple[float, float]:
        """The slope ``(d eta/dx, d eta/dy)`` the hull at odom ``(x, y)`` feels now."""
        gx = gy = 0.0
        if self.pool is not None:
            gx, gy = self.pool.slope(x_m - self._cx, y_m - self._cy)
        if self.ambient is not None:
            ax, ay = self.ambient.slope(x_m, y_m, self.time_s)
            gx, gy = gx + ax, gy + ay
        return gx, gy

    def elevation(self, x_m: float, y_m: float) -> float:
        """The elevation (m) under the hull at odom ``(x, y)`` now (its own depression
        left out)."""
        eta = 0.0
        if self.pool is not None:
            px, py = x_m - self._cx, y_m - self._cy
            eta = self.pool.elevation(px, py, px, py)
        if self.ambient is not None:
            eta += self.ambient.elevation(x_m, y_m, self.time_s)
        return eta

    def step(self, dt_s: float, x_m: float, y_m: float) -> None:
        """Advance ``dt_s`` with the hull at odom ``(x, y)`` over the step.

        :raises WaveError: on a bad step or position.
        """
        if self.pool is not None:
            self.pool.step(dt_s, x_m - self._cx, y_m - self._cy)
        elif not (math.isfinite(dt_s) and dt_s > 0.0):
            raise WaveError(f'dt_s = {dt_s!r}: must be > 0')
        self.time_s += dt_s


class BatchSurfaceWaves:
    """The surfaces of N runs at once, each driven by its own hull: :class:`SurfaceWaves`'
    arithmetic over rows (each vehicle's constants a row of an (N, shapes) array).

    :param surfaces: one per vehicle, as built for its scalar run (:func:`surface_waves`):
        the same parts (pool modes, ambient waves) on each, the same pool centre.
    :raises WaveError: when they differ in what they have.
    """

    def __init__(self, surfaces: Sequence[SurfaceWaves]) -> None:
        first = surfaces[0]
        for i, w in enumerate(surfaces):
            if (w.pool is None) != (first.pool is None) or (w.ambient is None) != (
                first.ambient is None
            ):
                raise WaveError(f'surfaces[{i}]: pool modes or ambient waves on some only')
            if (w._cx, w._cy) != (first._cx, first._cy):
                raise WaveError(f'surfaces[{i}]: another pool centre')
            if w.pool is not None and first.pool is not None:
                if not np.array_equal(w.pool._m, first.pool._m):
                    raise WaveError(f'surfaces[{i}]: other sloshing modes')
        self._cx, self._cy = first._cx, first._cy
        self.time_s = first.time_s
        pools = [w.pool for w in surfaces if w.pool is not None]
        self._pool = bool(pools)
        if pools:
            p0 = pools[0]
            self._m, self._sin, self._orders = p0._m, p0._sin, p0._orders
            self._mode_of, self._mmax = p0._mode_of, np.maximum(p0._m, 1)

            def rows(name: str) -> np.ndarray:
                return np.array([getattr(p, name) for p in pools])

            self._k, self._k3, self._omega = rows('_k'), rows('_k3'), rows('_omega')
            self._coupling, self._wall = rows('_coupling'), rows('_wall')
            self._zeta = np.array([[p.settings.damping_ratio] for p in pools])
            self.amplitude, self.rate = rows('amplitude'), rows('rate')
            self._factors: tuple[float, np.ndarray, np.ndarray, np.ndarray] | None = None
        ambients = [w.ambient for w in surfaces if w.ambient is not None]
        self._ambient = bool(ambients)
        if ambients:
            self._a_kx = np.array([a.kx for a in ambients])
            self._a_ky = np.array([a.ky for a in ambients])
            self._a_omega = np.array([a.omega for a in ambients])
            self._a_amp = np.array([a.amplitude for a in ambients])
            self._a_phase = np.array([a.phase for a in ambients])

    def _shapes(
        self, x_m: np.ndarray, y_m: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Every mode shape and its gradient at each hull: (N, S) values, d/dx, d/dy."""
        px, py = x_m - self._cx, y_m - self._cy
        rad = np.hypot(px, py)
        theta = np.arctan2(py, px)
        n = rad.shape[0]
        lower, mid, upper = (
            jv(self._orders, self._k3 * rad[:, None]).reshape(n, 3, -1)[:, :, self._mode_of]
        ).transpose(1, 0, 2)
        derivative = 0.5 * (lower - upper)
        over_r = self._k * (lower + upper) / (2.0 * self._mmax)
        mt = self._m * theta[:, None]
        sin_mt, cos_mt = np.sin(mt), np.cos(mt)
        ang = np.where(self._sin, sin_mt, cos_mt)
        values = mid / self._wall * ang
        ct, st = np.cos(theta)[:, None], np.sin(theta)[:, None]
        radial = self._k * derivative / self._wall
        dang = np.where(self._sin, self._m * cos_mt, -self._m * sin_mt)
        tangential = over_r / self._wall * dang
        d_r = radial * ang
        return values, d_r * ct - tangential * st, d_r * st + tangential * ct

    def advance(self, dt_s: float, x_m: np.ndarray, y_m: np.ndarray) -> np.ndarray:
        """The slope (N, 2) each hull at ``(x, y)`` feels now, then ``dt_s`` on with the
        hulls there (:meth:`SurfaceWaves.slope`, then :meth:`SurfaceWaves.step`)."""
        n = x_m.shape[0]
        gx, gy = np.zeros(n), np.zeros(n)
        values = None
        if self._pool:
            values, ddx, ddy = self._shapes(x_m, y_m)
            dynamic = self.amplitude + self._coupling * values
            gx = np.einsum('ij,ij->i', dynamic, ddx)
            gy = np.einsum('ij,ij->i', dynamic, ddy)
        if self._ambient:
            angle = (
                self._a_kx * x_m[:, None]
                + self._a_ky * y_m[:, None]
                - self._a_omega * self.time_s
                + self._a_phase
            )
            s = -self._a_amp * np.sin(angle)
            gx = gx + np.einsum('ij,ij->i', s, self._a_kx)
            gy = gy + np.einsum('ij,ij->i', s, self._a_ky)
        if values is not None:
            self.amplitude, self.rate, self._factors = damped_modes_step(
                self.amplitude,
                self.rate,
                -self._coupling * values,
                dt_s,
                self._zeta,
                self._omega,
                self._factors,
            )
        self.time_s += dt_s
        return np.column_stack((gx, gy))


def surface_waves(environment: EnvironmentParams, vehicle: VehicleParams) -> SurfaceWaves | None:
    """The surface of ``environment`` (``waves_*``), or None with waves off (the default:
    then the plant runs the arithmetic of flat water, bit for bit).

    The pool's modes need the pool and a hull coupling > 0; the pipe has ambient waves
    only (its channel's own waves are not modelled).
    """
    e = environment
    if not e.waves_enabled:
        return None
    pool = None
    if e.geometry == 'pool' and e.waves_hull_coupling > 0.0:
        settings = WaveSettings(
            radius_m=0.5 * e.pool_diameter_m,
            depth_m=e.pool_water_depth_m,
            hull_mass_kg=vehicle.mass_kg * e.waves_hull_coupling,
            water_density_kg_m3=vehicle.water_density_kg_m3,
            gravity_m_s2=vehicle.gravity_m_s2,
            damping_ratio=e.waves_damping_ratio,
        )
        pool = PoolWaves(
            settings, e.start_x_m - e.pool_centre_x_m, e.start_y_m - e.pool_centre_y_m
        )
    ambient = None
    if e.waves_ambient_amplitude_m > 0.0:
        depth = e.pool_water_depth_m if e.geometry == 'pool' else e.pipe_water_depth_m
        ambient = AmbientWaves(
            e.waves_ambient_amplitude_m,
            e.waves_ambient_period_s,
            e.waves_ambient_direction_rad,
            e.waves_ambient_components,
            e.waves_ambient_spread_rad,
            depth,
            e.waves_seed,
            vehicle.gravity_m_s2,
        )
    return SurfaceWaves(pool, ambient, (e.pool_centre_x_m, e.pool_centre_y_m))
