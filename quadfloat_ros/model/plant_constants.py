# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""State layout, input checks and the constants of the plant's equations.

Shared by :mod:`~quadfloat_ros.model.scalar_kernel`, :mod:`~quadfloat_ros.model.batch_kernel`
and :class:`~quadfloat_ros.model.dynamics.PlantModel` (docs/model.md).  No rclpy.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
import math
from typing import Any

import numpy as np
import numpy.typing as npt

from quadfloat_ros.model.errors import ModelInputError
from quadfloat_ros.params import EnvironmentParams, VehicleParams

FloatArray = npt.NDArray[np.float64]
#: A state or a wrench: a sequence of floats or a float64 array.
Vector = Sequence[float] | FloatArray
WrenchInput = Sequence[float] | FloatArray | Callable[[float, FloatArray], Sequence[float]]

STATE_SIZE = 12
WRENCH_SIZE = 4
(IX, IY, IZ, IPHI, ITHETA, IPSI, IVX, IVY, IVZ, IPHIDOT, ITHETADOT, IPSIDOT) = range(STATE_SIZE)
STATE_NAMES = (
    'x',
    'y',
    'z',
    'phi',
    'theta',
    'psi',
    'xdot',
    'ydot',
    'zdot',
    'phidot',
    'thetadot',
    'psidot',
)
WRENCH_NAMES = ('T_tot', 'tau_phi', 'tau_theta', 'tau_psi')


_F64 = np.dtype(np.float64)


def float_list(values: Any, size: int, name: str) -> list[float]:
    """Return ``values`` as a list of ``size`` Python floats.

    :raises ModelInputError: naming ``name`` if the shape or a type is wrong.
    """
    # Fast path (the hot loop passes float64 arrays of the right shape).
    if type(values) is np.ndarray and values.dtype is _F64 and values.shape == (size,):
        out: list[float] = values.tolist()
        return out
    try:
        arr = np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ModelInputError(f'{name} = {values!r}: must be {size} numbers') from exc
    if arr.shape != (size,):
        raise ModelInputError(f'{name} has shape {arr.shape}: must be ({size},)')
    return [float(v) for v in arr.tolist()]


def check_finite(values: Sequence[float], names: Sequence[str], what: str) -> None:
    """Raise :class:`ModelInputError` naming the first non-finite value of ``what``."""
    for i, v in enumerate(values):
        if not math.isfinite(v):
            raise ModelInputError(f'{what}[{i}] ({names[i]}) = {v!r}: must be finite')


def check_finite_array(arr: FloatArray, names: Sequence[str], what: str) -> None:
    """Raise :class:`ModelInputError` naming the first non-finite entry of ``arr``."""
    bad = np.argwhere(~np.isfinite(arr))
    if bad.size:
        idx = tuple(int(i) for i in bad[0])
        raise ModelInputError(
            f'{what}{list(idx)} ({names[idx[-1]]}) = {float(arr[idx])!r}: must be finite'
        )


def check_dt(dt_s: float) -> float:
    """Return the step size as a float, or raise :class:`ModelInputError` unless > 0."""
    if not dt_s > 0.0 or not math.isfinite(dt_s):
        raise ModelInputError(f'dt_s = {dt_s!r}: must be a finite step > 0 s')
    return float(dt_s)


@dataclass(frozen=True)
class PlantCoefficients:
    """Constants of the equations, derived once from :class:`VehicleParams`.

    Names follow the paper; ``_m`` means divided by the mass, ``_i`` by the inertia.
    """

    inv_m: float
    draft: float  # d = m / (rho A_wp): rest draft of the wall-sided hull
    inv_band: float  # 1 / water_fade_band_m
    z_fade: float  # d - water_fade_band_m: above it the water forces fade
    z_deck: float  # d - hull height: below it the deck is under water
    kh_m: float  # rho g A_wp / m
    kt: float  # rho g nabla GM_T
    kl: float  # rho g nabla GM_L
    inertia: tuple[float, float, float]
    inv_inertia: tuple[float, float, float]
    gyro_i: tuple[float, float, float]  # ((Iyy-Izz)/Ixx, (Izz-Ixx)/Iyy, (Ixx-Iyy)/Izz)
    damp_m: tuple[float, float, float]  # D_X/m, D_Y/m, D_Z/m
    damp_q_m: tuple[float, float, float]
    damp_rot: tuple[float, float, float]  # D_K, D_M, D_N
    damp_rot_q: tuple[float, float, float]
    linear_restoring: bool
    isotropic: bool  # D_X == D_Y and no horizontal quadratic damping
    quadratic: bool


def plant_coefficients(v: VehicleParams) -> PlantCoefficients:
    """Derive the constants of the equations from the ``vehicle`` section."""
    rho, g, m = v.water_density_kg_m3, v.gravity_m_s2, v.mass_kg
    # Rest draft of a wall-sided hull whose buoyancy at rest equals the weight
    # (eq. weight_buoyancy_balance): z = 0 is then exactly the rest waterline.
    # (VehicleParams checks that the hull height exceeds it.)
    draft = v.draft_m
    nabla = v.displaced_volume
    ixx, iyy, izz = v.inertia_xx_kg_m2, v.inertia_yy_kg_m2, v.inertia_zz_kg_m2
    dl, dq = v.damping_linear, v.damping_quadratic
    inv_m = 1.0 / m
    return PlantCoefficients(
        inv_m=inv_m,
        draft=draft,
        inv_band=1.0 / v.water_fade_band_m,
        z_fade=draft - v.water_fade_band_m,
        z_deck=draft - v.hull_height_m,
        kh_m=rho * g * v.waterplane_area_m2 * inv_m,
        kt=rho * g * nabla * v.metacentric_height_transverse_m,
        kl=rho * g * nabla * v.metacentric_height_longitudinal_m,
        inertia=(ixx, iyy, izz),
        inv_inertia=(1.0 / ixx, 1.0 / iyy, 1.0 / izz),
        gyro_i=((iyy - izz) / ixx, (izz - ixx) / iyy, (ixx - iyy) / izz),
        damp_m=(dl[0] * inv_m, dl[1] * inv_m, dl[2] * inv_m),
        damp_q_m=(dq[0] * inv_m, dq[1] * inv_m, dq[2] * inv_m),
        damp_rot=(dl[3], dl[4], dl[5]),
        damp_rot_q=(dq[3], dq[4], dq[5]),
        linear_restoring=v.restoring_model == 'linear',
        # Horizontal hull damping acts in the heading frame (surge and sway of the
        # hull); with equal coefficients that is the paper's D_p p_dot in odom, and the
        # cheaper odom form is used.
        isotropic=dl[0] == dl[1] and dq[0] == 0.0 and dq[1] == 0.0,
        quadratic=any(c != 0.0 for c in dq),
    )


@dataclass(frozen=True)
class WallConstants:
    """Constants of the wall contact, per unit mass (see the module docstring)."""

    pool: bool  # round pool wall; else the two walls of the pipe along x
    cx: float  # pool centre x (unused for the pipe)
    cy: float  # pool centre y, or pipe axis y
    free: float  # wall radius (pipe: half-width at the waterline) - hull radius
    k_m: float  # k / m
    c_m: float  # c / m
    ct_m: float  # c_t / m
    mu: float


def wall_constants(v: VehicleParams, e: EnvironmentParams | None) -> WallConstants | None:
    """The wall contact's constants, or ``None`` when there is no wall contact."""
    if e is None or not e.wall_contact:
        return None
    inv_m = 1.0 / v.mass_kg
    if e.geometry == 'pool':
        room, cx, cy = 0.5 * e.pool_diameter_m, e.pool_centre_x_m, e.pool_centre_y_m
    else:
        # The water surface meets the pipe circle this far from the axis.
        radius = 0.5 * e.pipe_diameter_m
        room = math.sqrt(max(0.0, radius**2 - (radius - e.pipe_water_depth_m) ** 2))
        cx, cy = math.nan, e.pipe_centre_y_m
    k_m = e.wall_stiffness_n_m * inv_m
    # c = 2 zeta sqrt(k m), per unit mass 2 zeta sqrt(k / m).
    return WallConstants(
        pool=e.geometry == 'pool',
        cx=cx,
        cy=cy,
        free=room - v.hull_radius_m,
        k_m=k_m,
        c_m=2.0 * e.wall_damping_ratio * math.sqrt(k_m),
        ct_m=e.wall_friction_viscous_n_s_m * inv_m,
        mu=e.wall_friction_coefficient,
    )


AccelFn = Callable[..., tuple[float, float, float, float, float, float]]
StepFn = Callable[..., tuple[float, ...]]
PushFn = Callable[[float, float, float, float, float, float], tuple[float, float]]


def contact_kernel(walls: WallConstants) -> PushFn:
    """Return ``push(x, y, vx, vy, ax, ay) -> (ax, ay)``: the wall's acceleration added.

    ``ax, ay`` come back unchanged (the same floats) while the hull is clear of the
    wall or the normal force would pull.  The operation order is the batch kernel's.
    """
    sqrt = math.sqrt
    pool, cx, cy, free = walls.pool, walls.cx, walls.cy, walls.free
    k_m, c_m, ct_m, mu = walls.k_m, walls.c_m, walls.ct_m, walls.mu
    free2, ct2 = free * free, ct_m * ct_m

    def push_pool(
        x: float, y: float, vx: float, vy: float, ax: float, ay: float
    ) -> tuple[float, float]:
        px = x - cx
        py = y - cy
        rho2 = px * px + py * py
        if rho2 <= free2:
            return ax, ay
        rho = sqrt(rho2)
        nx = px / rho  # outward wall normal
        ny = py / rho
        vn = vx * nx + vy * ny
        fn = (rho - free) * k_m + vn * c_m
        if fn <= 0.0:
            return ax, ay
        tx = vx - vn * nx  # sliding velocity along the wall
        ty = vy - vn * ny
        limit = mu * fn
        vt2 = tx * tx + ty * ty
        ft = ct_m if vt2 * ct2 <= limit * limit else limit / sqrt(vt2)
        return ax - fn * nx - ft * tx, ay - fn * ny - ft * ty

    def push_pipe(
        x: float, y: float, vx: float, vy: float, ax: float, ay: float
    ) -> tuple[float, float]:
        py = y - cy
        depth = (py if py > 0.0 else -py) - free
        if depth <= 0.0:
            return ax, ay
        ny = 1.0 if py > 0.0 else -1.0
        fn = depth * k_m + (vy * ny) * c_m
        if fn <= 0.0:
            return ax, ay
        limit = mu * fn
        if vx * vx * ct2 <= limit * limit:
            fx = ct_m * vx
        else:
            fx = limit if vx > 0.0 else -limit
        return ax - fx, ay - fn * ny

    return push_pool if pool else push_pipe
