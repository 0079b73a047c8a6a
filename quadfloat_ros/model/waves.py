# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The pool's free surface: its sloshing modes, excited by the hull and by ambient motion.

Linear potential flow in a round pool of radius ``R`` and depth ``h``: the modes
``J_m(k r) cos/sin(m theta)`` with ``k = j'_mn / R`` (``j'_mn`` the zeros of ``J_m'``,
no flow through the wall) and ``omega^2 = g k tanh(k h)``.  The floating hull is a
pressure patch of total force ``m g`` at its position; docs/model.md ("Waves") derives
the modal equations, the coupling and the limits.  What acts on the hull is the
surface's slope at its position (the plant turns it into restoring moments about the
surface normal and a drift force).  Bessel functions are scipy's; the rest is ours.
No rclpy.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np
from scipy.special import jn_zeros, jnp_zeros, jv, jvp

from quadfloat_ros.model.errors import WaveError

__all__ = ['PoolWaves', 'SloshingMode', 'WaveSettings', 'sloshing_modes']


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
    """What the wave field needs (SI units).

    :param damping_ratio: of every mode (the pool's viscous and wall losses).
    :param ambient_height_m: standard deviation of the surface elevation from ambient
        motion at the pool centre when the hull is still (0: none).
    """

    radius_m: float
    depth_m: float
    hull_mass_kg: float
    water_density_kg_m3: float = 1000.0
    gravity_m_s2: float = 9.81
    m_max: int = 3
    n_max: int = 3
    damping_ratio: float = 0.02
    ambient_height_m: float = 0.0
    seed: int = 0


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
        if not (math.isfinite(s.ambient_height_m) and s.ambient_height_m >= 0.0):
            raise WaveError(f'ambient_height_m = {s.ambient_height_m!r}: must be >= 0')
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
        self._omega = np.array([mo.omega_rad_s for mo, _ in shapes])
        self._coupling = s.hull_mass_kg / (s.water_density_kg_m3 * norms)
        self._wall = np.array([jv(mo.m, mo.k_rad_m * r) for mo, _ in shapes])
        self.time_s = 0.0
        psi0 = self.shape_values(x0_m, y0_m)
        self.amplitude = -self._coupling * psi0  # the hull's static depression: no waves
        self.rate = np.zeros(len(shapes))
        if s.ambient_height_m > 0.0:
            rng = np.random.default_rng(s.seed)
            # Equal energy per shape; elevation variance at a point averages the
            # shapes' squares over the pool: a_rms^2 sum(N_i)/(pi R^2) = height^2.
            a_rms = s.ambient_height_m / math.sqrt(norms.sum() / (math.pi * r * r))
            phase = rng.uniform(0.0, 2.0 * math.pi, len(shapes))
            amp = a_rms * math.sqrt(2.0) * np.ones(len(shapes))
            self.amplitude += amp * np.cos(phase)
            self.rate += -amp * self._omega * np.sin(phase)

    def shape_values(self, x_m: float, y_m: float) -> np.ndarray:
        """Every mode shape at a point (pool centre at the origin)."""
        rad = math.hypot(x_m, y_m)
        theta = math.atan2(y_m, x_m)
        out = np.empty(len(self.shapes))
        for i, (mo, phase) in enumerate(self.shapes):
            ang = math.cos(mo.m * theta) if phase == 0 else math.sin(mo.m * theta)
            out[i] = jv(mo.m, mo.k_rad_m * rad) / self._wall[i] * ang
        return out

    def shape_gradients(self, x_m: float, y_m: float) -> np.ndarray:
        """The gradient (d/dx, d/dy) of every mode shape at a point, shape (n, 2)."""
        rad = math.hypot(x_m, y_m)
        theta = math.atan2(y_m, x_m)
        ct, st = math.cos(theta), math.sin(theta)
        out = np.empty((len(self.shapes), 2))
        for i, (mo, phase) in enumerate(self.shapes):
            kr = mo.k_rad_m * rad
            radial = mo.k_rad_m * jvp(mo.m, kr) / self._wall[i]
            if phase == 0:
                ang, dang = math.cos(mo.m * theta), -mo.m * math.sin(mo.m * theta)
            else:
                ang, dang = math.sin(mo.m * theta), mo.m * math.cos(mo.m * theta)
            # (1/r) J_m(kr) -> k/2 (J_{m-1} + J_{m+1}) ... at r = 0 only m = 1 survives.
            tangential = (
                jv(mo.m, kr) / rad if rad > 1e-12 else (0.5 * mo.k_rad_m if mo.m == 1 else 0.0)
            )
            tangential = tangential / self._wall[i] * dang
            d_r = radial * ang
            out[i] = (d_r * ct - tangential * st, d_r * st + tangential * ct)
        return out

    def step(self, dt_s: float, x_m: float, y_m: float) -> None:
        """Advance ``dt_s`` with the hull at ``(x_m, y_m)`` (held over the step: exact
        solution of each damped oscillator under a constant forcing)."""
        if not (math.isfinite(dt_s) and dt_s > 0.0):
            raise WaveError(f'dt_s = {dt_s!r}: must be > 0')
        if not math.isfinite(x_m + y_m):
            raise WaveError(f'hull position ({x_m!r}, {y_m!r}): must be finite')
        zeta = self.settings.damping_ratio
        w = self._omega
        target = -self._coupling * self.shape_values(x_m, y_m)  # equilibrium under the load
        wd = w * math.sqrt(1.0 - zeta * zeta)
        e = np.exp(-zeta * w * dt_s)
        c, s = np.cos(wd * dt_s), np.sin(wd * dt_s)
        a0 = self.amplitude - target
        v0 = self.rate
        self.amplitude = target + e * (a0 * c + (v0 + zeta * w * a0) / wd * s)
        self.rate = e * (v0 * c - (w * w * a0 + zeta * w * v0) / wd * s)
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
