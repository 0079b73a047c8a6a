# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Rigid-body plant model of the Quad-float floating on calm water.

This is the floating mode of the paper (section 'Dynamic Model of the Quad-Float'),
written so that one vehicle steps at tens of kHz in pure Python and a fleet steps as
numpy arrays.  ``docs/model.md`` derives every term and lists each deviation from the
paper with the equation label it concerns.

Frames (REP 103): ``base_link`` has x forward, y left, z up; the world frame ``odom``
is z up, and z = 0 is the rest waterline, i.e. where ``base_link`` sits when the
vehicle floats at rest without thrust.

State (numpy float64, shape ``(12,)``)::

    [x, y, z, phi, theta, psi, xdot, ydot, zdot, phidot, thetadot, psidot]

positions in odom (m), zyx Euler angles (rad), their time derivatives.  Input: the
wrench ``(T_tot [N], tau_phi, tau_theta, tau_psi [N m])`` of the mixer, torques about
the body axes, held constant over a step (zero-order hold).

Equations as implemented (``m``: mass, ``R``: eq. rotation_matrix, ``W``: eq.
transformation_matrix_euler, ``I``: eq. inertia_symetric, ``w`` the wetted fraction)::

    m p_ddot = R [0, 0, T_tot]^T - m g e_z + B(z) e_z - w D_p v - w D_pq |v| v
    J(eta) eta_ddot = W^T tau_b - C(eta, eta_dot) - w D_eta eta_dot - w g_eta(eta)

with ``B(z) = rho g A_wp (d - z)`` (wall-sided hull, ``d = m / (rho A_wp)`` the rest
draft, so ``B - m g = -rho g A_wp z``: eq. restoring_forces), ``J = W^T I W``
(eq. generalized_inertia), ``C`` of eq. Coriolis_vector, ``g_eta`` the restoring moments
``rho g nabla GM_T sin(phi)``, ``rho g nabla GM_L sin(theta)`` (or the linear ``G_eta eta``
of eq. restoring_final).  The rotational equation is integrated in the equivalent Euler
form ``I w_dot + w x I w = tau_b + W^-T Q`` (``Q`` the generalised damping and restoring
moments), ``eta_ddot`` from differentiating ``eta_dot = W^-1 w``; the tests check it
against a direct evaluation of ``J`` and ``C``.

The buoyancy of the wall-sided pontoon, ``B(z) = rho g A_wp (d - z)``, reaches zero
at ``z = d`` (keel at the surface) and stops growing at ``z = d - hull_height`` (deck
under water).  Restoring moments and damping keep their full value while the keel is
wet and fade out linearly (``w = clip((d - z) / water_fade_band_m, 0, 1)``) over the
last ``water_fade_band_m`` of draft, so the model can take off.  Gravity always acts.

Wall contact (built with an ``environment`` section whose ``wall_contact`` is on): the
hull, a circle of ``vehicle.hull_radius_m`` about base_link seen from above, meets the
round pool wall (or the pipe wall, taken vertical where it meets the water) when its
centre is farther than ``wall radius - hull radius`` from the pool centre (the pipe
axis).  A penetration ``delta`` gives a normal force ``F_n = max(0, k delta + c
delta_dot)`` (penalty spring-damper that never pulls, ``c = 2 zeta sqrt(k m)``) and a
tangential friction ``-min(c_t |v_t|, mu F_n) v_t / |v_t|`` (viscous below the Coulomb
limit, Coulomb above it), both through the centre of gravity and horizontal.  It is a continuous
force, so the same RK4 step integrates it; ``docs/model.md`` says why that and not a
velocity projection.  Each step first bounds how far the vehicle can get in one step;
only if that reaches the wall are the RK4 stages checked for contact, so far from the
wall the step is the same arithmetic as without walls, bit for bit.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
import math
import threading
from typing import Any

import numpy as np
import numpy.typing as npt

# R (eq. rotation_matrix) and W (eq. transformation_matrix_euler) are the shared ones;
# re-exported here because the model is written in their terms.
from quadfloat_ros.model.geometry import euler_rate_matrix, rotation_matrix
from quadfloat_ros.params.schema import EnvironmentParams, VehicleParams

__all__ = [
    'STATE_SIZE',
    'WRENCH_SIZE',
    'STATE_NAMES',
    'IX',
    'IY',
    'IZ',
    'IPHI',
    'ITHETA',
    'IPSI',
    'IVX',
    'IVY',
    'IVZ',
    'IPHIDOT',
    'ITHETADOT',
    'IPSIDOT',
    'ModelInputError',
    'PlantModel',
    'rotation_matrix',
    'euler_rate_matrix',
]

FloatArray = npt.NDArray[np.float64]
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


class ModelInputError(ValueError):
    """A state, wrench or step size has the wrong shape or an invalid value."""


_F64 = np.dtype(np.float64)


def _floats(values: Any, size: int, name: str) -> list[float]:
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


def _check_finite(values: Sequence[float], names: Sequence[str], what: str) -> None:
    for i, v in enumerate(values):
        if not math.isfinite(v):
            raise ModelInputError(f'{what}[{i}] ({names[i]}) = {v!r}: must be finite')


def _check_finite_array(arr: FloatArray, names: Sequence[str], what: str) -> None:
    bad = np.argwhere(~np.isfinite(arr))
    if bad.size:
        idx = tuple(int(i) for i in bad[0])
        raise ModelInputError(
            f'{what}{list(idx)} ({names[idx[-1]]}) = {float(arr[idx])!r}: must be finite'
        )


def _check_dt(dt_s: float) -> float:
    if not dt_s > 0.0 or not math.isfinite(dt_s):
        raise ModelInputError(f'dt_s = {dt_s!r}: must be a finite step > 0 s')
    return float(dt_s)


@dataclass(frozen=True)
class _Coefficients:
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


def _coefficients(v: VehicleParams) -> _Coefficients:
    rho, g, m = v.water_density_kg_m3, v.gravity_m_s2, v.mass_kg
    # Rest draft of a wall-sided hull whose buoyancy at rest equals the weight
    # (eq. weight_buoyancy_balance): z = 0 is then exactly the rest waterline.
    # (VehicleParams checks that the hull height exceeds it.)
    draft = v.draft_m
    nabla = v.displaced_volume
    ixx, iyy, izz = v.inertia_xx_kg_m2, v.inertia_yy_kg_m2, v.inertia_zz_kg_m2
    dl, dq = v.damping_linear, v.damping_quadratic
    inv_m = 1.0 / m
    return _Coefficients(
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
class _Walls:
    """Constants of the wall contact, per unit mass (see the module docstring)."""

    pool: bool  # round pool wall; else the two walls of the pipe along x
    cx: float  # pool centre x (unused for the pipe)
    cy: float  # pool centre y, or pipe axis y
    free: float  # wall radius (pipe: half-width at the waterline) - hull radius
    k_m: float  # k / m
    c_m: float  # c / m
    ct_m: float  # c_t / m
    mu: float


def _walls(v: VehicleParams, e: EnvironmentParams | None) -> _Walls | None:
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
    return _Walls(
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


def _contact_kernel(walls: _Walls) -> PushFn:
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


def _scalar_kernels(c: _Coefficients, walls: _Walls | None = None) -> tuple[AccelFn, StepFn]:
    """Return ``(accel, rk4)`` closures over plain-float constants (the hot path).

    ``accel(z, phi, theta, psi, vx, vy, vz, dphi, dtheta, dpsi, thrust_m, tx_i, ty_i,
    tz_i)`` takes the thrust divided by the mass and the body torques divided by the
    inertia (constant over a step, so scaled once).  Everything is a local or closure
    variable: attribute look-ups and small numpy arrays would cost more than the
    arithmetic.  The order of operations is the batch kernel's, so both agree to
    rounding of the trigonometric functions.
    """
    sin, cos = math.sin, math.cos
    inv_band, draft, z_deck, kh_m = c.inv_band, c.draft, c.z_deck, c.kh_m
    kt, kl = c.kt, c.kl
    ninv_x, ninv_y, ninv_z = (-i for i in c.inv_inertia)
    gx, gy, gz = c.gyro_i
    dx_m, dy_m, dz_m = c.damp_m
    qx_m, qy_m, qz_m = c.damp_q_m
    dk, dm, dn = c.damp_rot
    qk, qm, qn = c.damp_rot_q
    linear, isotropic, quadratic = c.linear_restoring, c.isotropic, c.quadratic

    def accel(
        z: float,
        phi: float,
        theta: float,
        psi: float,
        vx: float,
        vy: float,
        vz: float,
        dphi: float,
        dtheta: float,
        dpsi: float,
        tm: float,
        tx_i: float,
        ty_i: float,
        tz_i: float,
    ) -> tuple[float, float, float, float, float, float]:
        sphi = sin(phi)
        cphi = cos(phi)
        sth = sin(theta)
        cth = cos(theta)
        spsi = sin(psi)
        cpsi = cos(psi)
        # Water moments and damping fade out linearly over the last band of draft.
        wet = (draft - z) * inv_band
        if wet > 1.0:
            wet = 1.0
        elif wet < 0.0:
            wet = 0.0
        zc = z
        if zc > draft:
            zc = draft
        elif zc < z_deck:
            zc = z_deck
        # Translation: R [0, 0, T]^T (third column of eq. rotation_matrix); gravity
        # minus buoyancy is -rho g A_wp z (eq. restoring_forces) in the floating band.
        a = cphi * sth
        ax = (cpsi * a + spsi * sphi) * tm
        ay = (spsi * a - cpsi * sphi) * tm
        az = (cphi * cth) * tm - zc * kh_m
        if isotropic:
            dw = dx_m * wet
            ax -= dw * vx
            ay -= dw * vy
        else:
            u = cpsi * vx + spsi * vy
            w = cpsi * vy - spsi * vx
            fu = (dx_m + qx_m * abs(u)) * wet * u
            fw = (dy_m + qy_m * abs(w)) * wet * w
            ax -= cpsi * fu - spsi * fw
            ay -= spsi * fu + cpsi * fw
        if quadratic:
            az -= (dz_m + qz_m * abs(vz)) * wet * vz
        else:
            az -= dz_m * wet * vz
        # Rotation in Euler form.  Body rates w = W eta_dot (eq. generalized_relationship).
        cdp = cth * dpsi
        p = dphi - sth * dpsi
        q = cphi * dtheta + sphi * cdp
        r = cphi * cdp - sphi * dtheta
        # Minus the generalised damping and restoring moments (eq. Final_model), ...
        rphi, rth = (phi, theta) if linear else (sphi, sth)
        if quadratic:
            gphi = ((dk + qk * abs(dphi)) * dphi + kt * rphi) * wet
            gth = ((dm + qm * abs(dtheta)) * dtheta + kl * rth) * wet
            gpsi = ((dn + qn * abs(dpsi)) * dpsi) * wet
        else:
            gphi = (dk * dphi + kt * rphi) * wet
            gth = (dm * dtheta + kl * rth) * wet
            gpsi = (dn * dpsi) * wet
        # ... mapped to body moments W^-T Q, so that W^T (I w_dot + w x I w) = W^T tau + Q.
        ic = 1.0 / cth
        u = (sth * gphi + gpsi) * ic
        my = sphi * u + cphi * gth
        mz = cphi * u - sphi * gth
        pd = gphi * ninv_x + (q * r) * gx + tx_i
        qd = my * ninv_y + (r * p) * gy + ty_i
        rd = mz * ninv_z + (p * q) * gz + tz_i
        # eta_ddot from differentiating eta_dot = W^-1 w.
        sd = qd * sphi + rd * cphi + dphi * dtheta
        e = dpsi * dtheta
        return (
            ax,
            ay,
            az,
            (sd * sth + e) * ic + pd,
            qd * cphi - rd * sphi - dphi * cdp,
            (sth * e + sd) * ic,
        )

    inv_m = c.inv_m
    inv_x, inv_y, inv_z = c.inv_inertia
    has_walls = walls is not None
    if walls is not None:
        push = _contact_kernel(walls)
        pool, wcx, wcy, free = walls.pool, walls.cx, walls.cy, walls.free

    def rk4(
        x: float,
        y: float,
        z: float,
        phi: float,
        th: float,
        psi: float,
        vx: float,
        vy: float,
        vz: float,
        wp: float,
        wt: float,
        ws: float,
        thrust: float,
        tx: float,
        ty: float,
        tz: float,
        dt: float,
    ) -> tuple[float, ...]:
        tm = thrust * inv_m
        txi = tx * inv_x
        tyi = ty * inv_y
        tzi = tz * inv_z
        h = 0.5 * dt
        near = False
        if has_walls:
            # Within a step a stage position moves at most dt max|v_k| from (x, y), and
            # a stage speed exceeds |v| by at most dt |thrust| / m (damping only slows
            # it; the wall acts only in contact): twice that is a safe reach.
            reach = (
                (vx if vx > 0.0 else -vx)
                + (vy if vy > 0.0 else -vy)
                + dt * (tm if tm > 0.0 else -tm)
            ) * (2.0 * dt)
            if pool:
                ex = x - wcx
                ey = y - wcy
                lim = free - reach
                near = lim <= 0.0 or ex * ex + ey * ey > lim * lim
            else:
                ey = y - wcy
                near = (ey if ey > 0.0 else -ey) > free - reach
        a1x, a1y, a1z, a1p, a1t, a1s = accel(
            z, phi, th, psi, vx, vy, vz, wp, wt, ws, tm, txi, tyi, tzi
        )
        if near:
            a1x, a1y = push(x, y, vx, vy, a1x, a1y)
        vx2 = h * a1x + vx
        vy2 = h * a1y + vy
        vz2 = h * a1z + vz
        wp2 = h * a1p + wp
        wt2 = h * a1t + wt
        ws2 = h * a1s + ws
        a2x, a2y, a2z, a2p, a2t, a2s = accel(
            h * vz + z,
            h * wp + phi,
            h * wt + th,
            h * ws + psi,
            vx2,
            vy2,
            vz2,
            wp2,
            wt2,
            ws2,
            tm,
            txi,
            tyi,
            tzi,
        )
        if near:
            a2x, a2y = push(h * vx + x, h * vy + y, vx2, vy2, a2x, a2y)
        vx3 = h * a2x + vx
        vy3 = h * a2y + vy
        vz3 = h * a2z + vz
        wp3 = h * a2p + wp
        wt3 = h * a2t + wt
        ws3 = h * a2s + ws
        a3x, a3y, a3z, a3p, a3t, a3s = accel(
            h * vz2 + z,
            h * wp2 + phi,
            h * wt2 + th,
            h * ws2 + psi,
            vx3,
            vy3,
            vz3,
            wp3,
            wt3,
            ws3,
            tm,
            txi,
            tyi,
            tzi,
        )
        if near:
            a3x, a3y = push(h * vx2 + x, h * vy2 + y, vx3, vy3, a3x, a3y)
        vx4 = dt * a3x + vx
        vy4 = dt * a3y + vy
        vz4 = dt * a3z + vz
        wp4 = dt * a3p + wp
        wt4 = dt * a3t + wt
        ws4 = dt * a3s + ws
        a4x, a4y, a4z, a4p, a4t, a4s = accel(
            dt * vz3 + z,
            dt * wp3 + phi,
            dt * wt3 + th,
            dt * ws3 + psi,
            vx4,
            vy4,
            vz4,
            wp4,
            wt4,
            ws4,
            tm,
            txi,
            tyi,
            tzi,
        )
        if near:
            a4x, a4y = push(dt * vx3 + x, dt * vy3 + y, vx4, vy4, a4x, a4y)
        d6 = dt / 6.0
        return (
            ((vx2 + vx3) * 2.0 + vx + vx4) * d6 + x,
            ((vy2 + vy3) * 2.0 + vy + vy4) * d6 + y,
            ((vz2 + vz3) * 2.0 + vz + vz4) * d6 + z,
            ((wp2 + wp3) * 2.0 + wp + wp4) * d6 + phi,
            ((wt2 + wt3) * 2.0 + wt + wt4) * d6 + th,
            ((ws2 + ws3) * 2.0 + ws + ws4) * d6 + psi,
            ((a2x + a3x) * 2.0 + a1x + a4x) * d6 + vx,
            ((a2y + a3y) * 2.0 + a1y + a4y) * d6 + vy,
            ((a2z + a3z) * 2.0 + a1z + a4z) * d6 + vz,
            ((a2p + a3p) * 2.0 + a1p + a4p) * d6 + wp,
            ((a2t + a3t) * 2.0 + a1t + a4t) * d6 + wt,
            ((a2s + a3s) * 2.0 + a1s + a4s) * d6 + ws,
        )

    return accel, rk4


# Rows of the batch scratch array (each a length-N vector).
_W_SIN, _W_COS, _W_WET, _W_PQR, _W_GEN, _W_GYRO = 0, 3, 6, 9, 14, 17
_W_ZC, _W_A, _W_T1, _W_T2, _W_CDP, _W_IC, _W_U, _W_SD, _W_E = range(20, 29)
_W_ROWS = 29
# Rows of one RK4 stage buffer: the stage state (0-11) then its accelerations (12-17),
# so that rows 6-17 are the state derivative as one contiguous block.
_B_ROWS = 18


class _Stage:
    """Row views of one RK4 stage buffer (built once per workspace)."""

    def __init__(self, buf: FloatArray) -> None:
        n = buf.shape[1]
        self.state = buf[0:STATE_SIZE]
        self.deriv = buf[IVX:_B_ROWS]
        self.rows = list(buf)
        self.angles = buf[IPHI : IPSI + 1]
        self.vel = buf[IVX : IVZ + 1]
        self.vel_rates = buf[IVX:STATE_SIZE]
        self.rates = buf[IPHIDOT : IPSIDOT + 1]
        self.acc = buf[STATE_SIZE : STATE_SIZE + 3]
        # z on three rows (a stride-0 view) for the wetted fraction of three components.
        self.z3 = np.broadcast_to(buf[IZ], (3, n))


class _Workspace:
    """Preallocated buffers and views of the batch kernel for N vehicles."""

    def __init__(self, c: _Coefficients, n: int, walls: _Walls | None = None) -> None:
        self.n = n

        def block(values: Sequence[float]) -> FloatArray:
            return np.repeat(np.asarray(values, dtype=np.float64)[:, None], n, axis=1)

        # Constants as full (3, N) blocks: a (3, 1) operand would take numpy's slow
        # broadcasting path.
        self.damp = block((c.damp_m[0], c.damp_m[0], c.damp_m[2]))
        self.damp_rot = block(c.damp_rot)
        self.damp_rot_q = block(c.damp_rot_q)
        self.stiff = block((c.kt, c.kl, 0.0))
        self.ninv = block([-i for i in c.inv_inertia])
        self.inv = block(c.inv_inertia)
        self.gyro_coef = block(c.gyro_i)
        self.buf = np.empty((4, _B_ROWS, n))
        self.stages = [_Stage(self.buf[i]) for i in range(4)]
        self.u = np.empty((WRENCH_SIZE, n))
        self.thrust_src = np.broadcast_to(self.u[0], (3, n))
        self.thrust3 = np.empty((3, n))
        self.tau_i = np.empty((3, n))
        self.scratch = np.empty((_W_ROWS, n))
        s = self.scratch
        self.w = list(s)
        self.sn, self.cs, self.wet3 = (
            s[_W_SIN : _W_SIN + 3],
            s[_W_COS : _W_COS + 3],
            s[_W_WET : _W_WET + 3],
        )
        self.gen, self.gyro, self.pqr = (
            s[_W_GEN : _W_GEN + 3],
            s[_W_GYRO : _W_GYRO + 3],
            s[_W_PQR : _W_PQR + 5],
        )
        self.pqr_head, self.pqr_tail = self.pqr[0:2], self.pqr[3:5]
        self.pqr_a, self.pqr_b = self.pqr[1:4], self.pqr[2:5]
        # Wall contact reach test: scratch rows and the pool centre as a (2, N) block
        # (NaN x for the pipe, whose test uses y only).
        self.wall_tmp = np.empty((2, n))
        self.wall_centre = block((walls.cx, walls.cy) if walls is not None else (0.0, 0.0))


class _BatchKernel:
    """RK4 over N vehicles at once, one row per state variable.

    At N ~ 1000 a numpy call costs about as much in overhead as in arithmetic, so:
    buffers and views are allocated once per N, every operation writes into a
    preallocated row (``out=``), operands have equal shapes (constants are full
    (3, N) blocks), and three components share one call where the formulas allow.
    The order of operations is the scalar kernel's, so both agree to rounding.
    """

    def __init__(self, c: _Coefficients, walls: _Walls | None = None) -> None:
        self._c = c
        self._walls = walls
        self._lock = threading.Lock()
        self._cached: _Workspace | None = None

    def step(self, states: FloatArray, wrenches: FloatArray, dt: float) -> FloatArray:
        """Return the states (N, 12) one RK4 step after ``states`` (N, 12)."""
        n = states.shape[0]
        # One workspace is reused; a second thread meanwhile gets a fresh one.
        owned = self._lock.acquire(blocking=False)
        try:
            ws = self._cached if owned else None
            if ws is None or ws.n != n:
                ws = _Workspace(self._c, n, self._walls)
                if owned:
                    self._cached = ws
            return self._step(ws, states, wrenches, dt)
        finally:
            if owned:
                self._lock.release()

    def _step(
        self, ws: _Workspace, states: FloatArray, wrenches: FloatArray, dt: float
    ) -> FloatArray:
        c = self._c
        st = ws.stages
        x = st[0].state
        np.copyto(x, states.T)
        np.copyto(ws.u, wrenches.T)
        # The wrench is held over the step: thrust / m and tau / I are scaled once.
        np.multiply(ws.thrust_src, c.inv_m, out=ws.thrust3)
        np.multiply(ws.u[1:4], ws.inv, out=ws.tau_i)
        h = 0.5 * dt
        # Wall contact: checked in the stages only if some vehicle can reach the wall
        # within this step (the scalar kernel's bound, over the whole batch).
        near = self._walls is not None and self._near_wall(ws, x, dt)
        self._stage(ws, st[0])
        if near:
            self._contact(st[0])
        for i, step in ((1, h), (2, h), (3, dt)):
            np.multiply(st[i - 1].deriv, step, out=st[i].state)
            st[i].state += x
            self._stage(ws, st[i])
            if near:
                self._contact(st[i])
        # x + dt/6 (k1 + 2 (k2 + k3) + k4), in the scalar kernel's order.  (A BLAS
        # product would be faster in wall time only because OpenBLAS runs it on every
        # core and then keeps its threads spinning, taking CPU from the other nodes.)
        acc = np.add(st[1].deriv, st[2].deriv)
        acc *= 2.0
        acc += st[0].deriv
        acc += st[3].deriv
        acc *= dt / 6.0
        acc += x
        return np.ascontiguousarray(acc.T)

    def _stage(self, ws: _Workspace, st: _Stage) -> None:
        """Write the accelerations at the stage state ``st`` into its rows 12-17."""
        c = self._c
        mul = np.multiply
        xr, w = st.rows, ws.w
        sn, cs, wet3, gen, gyro = ws.sn, ws.cs, ws.wet3, ws.gen, ws.gyro
        # sin and cos from the half-angle tangent: numpy vectorises tan but not sin and
        # cos (four times slower here); agrees with math.sin/cos to ~1e-16.
        mul(st.angles, 0.5, out=sn)
        np.tan(sn, out=sn)
        mul(sn, sn, out=cs)
        cs += 1.0
        np.divide(2.0, cs, out=cs)
        sn *= cs
        cs -= 1.0
        sphi, sth, spsi = w[_W_SIN], w[_W_SIN + 1], w[_W_SIN + 2]
        cphi, cth, cpsi = w[_W_COS], w[_W_COS + 1], w[_W_COS + 2]
        wet, zc, a, t1, t2 = w[_W_WET], w[_W_ZC], w[_W_A], w[_W_T1], w[_W_T2]
        cdp, ic, uu, sd, ee = w[_W_CDP], w[_W_IC], w[_W_U], w[_W_SD], w[_W_E]
        z = xr[IZ]
        dphi, dtheta, dpsi = xr[IPHIDOT], xr[ITHETADOT], xr[IPSIDOT]
        # Every vehicle in the floating band (keel wetter than the fade band, deck
        # above water), the common case: the wetted fraction is exactly 1 and the
        # buoyancy unclipped, so those clips and products are skipped (bit for bit).
        floating = z.max() <= c.z_fade and z.min() >= c.z_deck
        if floating:
            mul(z, c.kh_m, out=zc)
        else:
            # Wetted fraction on three equal rows (it scales three components at once);
            # minimum/maximum because np.clip's Python wrapper costs three ufunc calls.
            np.subtract(c.draft, st.z3, out=wet3)
            wet3 *= c.inv_band
            np.minimum(wet3, 1.0, out=wet3)
            np.maximum(wet3, 0.0, out=wet3)
            np.minimum(z, c.draft, out=zc)
            np.maximum(zc, c.z_deck, out=zc)
            zc *= c.kh_m
        # Translation.
        acc = st.acc
        ax, ay, az = xr[12], xr[13], xr[14]
        mul(cphi, sth, out=a)
        mul(cpsi, a, out=ax)
        ax += mul(spsi, sphi, out=t1)
        mul(spsi, a, out=ay)
        ay -= mul(cpsi, sphi, out=t1)
        mul(cphi, cth, out=az)
        acc *= ws.thrust3
        az -= zc
        if c.isotropic and not c.quadratic:
            if floating:
                damp = mul(ws.damp, st.vel, out=gyro)
            else:
                damp = mul(ws.damp, wet3, out=gyro)
                damp *= st.vel
            acc -= damp
        else:
            self._general_translational_damping(st, 1.0 if floating else wet)
        # Rotation: body rates p, q, r (rows 0-2 of pqr; rows 3-4 repeat p, q so that
        # the gyroscopic products q r, r p, p q are one call).
        p, q, r = w[_W_PQR], w[_W_PQR + 1], w[_W_PQR + 2]
        mul(cth, dpsi, out=cdp)
        np.subtract(dphi, mul(sth, dpsi, out=t1), out=p)
        mul(cphi, dtheta, out=q)
        q += mul(sphi, cdp, out=t1)
        mul(cphi, cdp, out=r)
        r -= mul(sphi, dtheta, out=t1)
        np.copyto(ws.pqr_tail, ws.pqr_head)
        # Minus the generalised damping and restoring moments, wetted.
        if c.quadratic:
            np.abs(st.rates, out=gen)
            gen *= ws.damp_rot_q
            gen += ws.damp_rot
            gen *= st.rates
        else:
            mul(ws.damp_rot, st.rates, out=gen)
        gen += mul(ws.stiff, st.angles if c.linear_restoring else sn, out=gyro)
        if not floating:
            gen *= wet3
        gphi, gth, gpsi = w[_W_GEN], w[_W_GEN + 1], w[_W_GEN + 2]
        # Body moments W^-T Q.
        np.divide(1.0, cth, out=ic)
        mul(sth, gphi, out=uu)
        uu += gpsi
        uu *= ic
        mul(cphi, gth, out=t1)
        mul(sphi, gth, out=t2)
        mul(sphi, uu, out=gth)
        gth += t1
        mul(cphi, uu, out=gpsi)
        gpsi -= t2
        # Euler: w_dot = -I^-1 (minus moments) + gyroscopic + tau / I.
        mul(ws.pqr_a, ws.pqr_b, out=gyro)
        gyro *= ws.gyro_coef
        gen *= ws.ninv
        gen += gyro
        gen += ws.tau_i
        pd, qd, rd = gphi, gth, gpsi
        # eta_ddot from differentiating eta_dot = W^-1 w.
        mul(qd, sphi, out=sd)
        sd += mul(rd, cphi, out=t1)
        sd += mul(dphi, dtheta, out=t1)
        mul(dpsi, dtheta, out=ee)
        phdd, thdd, psdd = xr[15], xr[16], xr[17]
        mul(sd, sth, out=phdd)
        phdd += ee
        phdd *= ic
        phdd += pd
        mul(qd, cphi, out=thdd)
        thdd -= mul(rd, sphi, out=t1)
        thdd -= mul(dphi, cdp, out=t1)
        mul(sth, ee, out=psdd)
        psdd += sd
        psdd *= ic

    def _near_wall(self, ws: _Workspace, x: FloatArray, dt: float) -> bool:
        """Whether any vehicle may touch the wall in this step (a safe over-estimate).

        The scalar kernel's reach with ``|vx| + |vy|`` bounded by twice the largest
        horizontal velocity component of the batch; eight numpy calls, no allocation.
        """
        walls = self._walls
        assert walls is not None
        tmp = ws.wall_tmp
        np.abs(x[IVX : IVY + 1], out=tmp)
        speed = 2.0 * float(tmp.max())
        np.abs(ws.thrust3[0], out=tmp[0])
        reach = (speed + dt * float(tmp[0].max())) * (2.0 * dt)
        if walls.pool:
            lim = walls.free - reach
            if lim <= 0.0:
                return True
            np.subtract(x[IX : IY + 1], ws.wall_centre, out=tmp)
            np.multiply(tmp, tmp, out=tmp)
            np.add(tmp[0], tmp[1], out=tmp[0])
            return float(tmp[0].max()) > lim * lim
        np.subtract(x[IY], walls.cy, out=tmp[0])
        np.abs(tmp[0], out=tmp[0])
        return float(tmp[0].max()) > walls.free - reach

    def _contact(self, st: _Stage) -> None:
        """Add the wall's acceleration to the vehicles of ``st`` that touch it.

        The scalar kernel's formulas in its order, on the touching vehicles only.
        """
        walls = self._walls
        assert walls is not None
        xr = st.rows
        free, k_m, c_m, ct_m, mu = walls.free, walls.k_m, walls.c_m, walls.ct_m, walls.mu
        ct2 = ct_m * ct_m
        ax, ay = xr[12], xr[13]
        if walls.pool:
            px = xr[IX] - walls.cx
            py = xr[IY] - walls.cy
            rho2 = px * px + py * py
            idx = np.flatnonzero(rho2 > free * free)
            if idx.size == 0:
                return
            px, py = px[idx], py[idx]
            rho = np.sqrt(rho2[idx])
            nx = px / rho
            ny = py / rho
            vx, vy = xr[IVX][idx], xr[IVY][idx]
            vn = vx * nx + vy * ny
            fn = (rho - free) * k_m + vn * c_m
            on = fn > 0.0
            if not on.all():
                idx, nx, ny, vx, vy, vn, fn = (a[on] for a in (idx, nx, ny, vx, vy, vn, fn))
                if idx.size == 0:
                    return
            tx = vx - vn * nx
            ty = vy - vn * ny
            limit = mu * fn
            vt2 = tx * tx + ty * ty
            viscous = vt2 * ct2 <= limit * limit
            ft = np.where(viscous, ct_m, limit / np.sqrt(np.where(viscous, 1.0, vt2)))
            ax[idx] = ax[idx] - fn * nx - ft * tx
            ay[idx] = ay[idx] - fn * ny - ft * ty
            return
        py = xr[IY] - walls.cy
        depth = np.abs(py) - free
        idx = np.flatnonzero(depth > 0.0)
        if idx.size == 0:
            return
        ny = np.where(py[idx] > 0.0, 1.0, -1.0)
        vx = xr[IVX][idx]
        fn = depth[idx] * k_m + (xr[IVY][idx] * ny) * c_m
        on = fn > 0.0
        if not on.all():
            idx, ny, vx, fn = idx[on], ny[on], vx[on], fn[on]
            if idx.size == 0:
                return
        limit = mu * fn
        fx = np.where(vx * vx * ct2 <= limit * limit, ct_m * vx, np.where(vx > 0.0, limit, -limit))
        ax[idx] = ax[idx] - fx
        ay[idx] = ay[idx] - fn * ny

    def _general_translational_damping(self, st: _Stage, wet: float | FloatArray) -> None:
        """Heading-frame and quadratic damping (not the default: plain numpy)."""
        c = self._c
        (dx_m, dy_m, dz_m), (qx_m, qy_m, qz_m) = c.damp_m, c.damp_q_m
        xr = st.rows
        psi = xr[IPSI]
        spsi, cpsi = np.sin(psi), np.cos(psi)
        vx, vy, vz = xr[IVX], xr[IVY], xr[IVZ]
        ax, ay, az = xr[12], xr[13], xr[14]
        if c.isotropic:
            dw = dx_m * wet
            ax -= dw * vx
            ay -= dw * vy
        else:
            u = cpsi * vx + spsi * vy
            v = cpsi * vy - spsi * vx
            fu = (dx_m + qx_m * np.abs(u)) * wet * u
            fv = (dy_m + qy_m * np.abs(v)) * wet * v
            ax -= cpsi * fu - spsi * fv
            ay -= spsi * fu + cpsi * fv
        if c.quadratic:
            az -= (dz_m + qz_m * np.abs(vz)) * wet * vz
        else:
            az -= dz_m * wet * vz


class PlantModel:
    """Six-DOF floating model of one Quad-float; also steps many vehicles at once.

    All methods are pure: they return new arrays and never modify their inputs.
    The single-vehicle path is scalar ``math`` code; :meth:`step_batch` runs the same
    equations over numpy arrays and agrees with it to rounding.
    """

    def __init__(
        self, vehicle: VehicleParams, environment: EnvironmentParams | None = None
    ) -> None:
        """Precompute the constants of the equations from the vehicle parameters.

        :param vehicle: validated vehicle section of the configuration.
        :param environment: the environment section; with ``wall_contact`` on, the hull
            (``vehicle.hull_radius_m``) cannot pass its pool or pipe wall.  ``None`` (or
            ``wall_contact`` off): open water, no walls.
        """
        self._vehicle = vehicle
        self._c = _coefficients(vehicle)
        self._walls = _walls(vehicle, environment)
        self._accel, self._rk4 = _scalar_kernels(self._c, self._walls)
        self._push = _contact_kernel(self._walls) if self._walls is not None else None
        self._batch = _BatchKernel(self._c, self._walls)

    # ------------------------------------------------------------------ properties
    @property
    def vehicle(self) -> VehicleParams:
        """The vehicle parameters this model was built from."""
        return self._vehicle

    @property
    def has_walls(self) -> bool:
        """Whether the model has wall contact (an environment with ``wall_contact``)."""
        return self._walls is not None

    def wall_clearance_m(self, x_m: float, y_m: float) -> float:
        """Distance the hull centre may still move towards the wall (< 0: in contact).

        :param x_m: base_link x in odom.
        :param y_m: base_link y in odom.
        :return: ``wall radius - hull radius - distance from the pool centre`` (pipe:
            from the axis, at the waterline's half-width); ``inf`` without walls.
        """
        w = self._walls
        if w is None:
            return math.inf
        if w.pool:
            return w.free - math.hypot(x_m - w.cx, y_m - w.cy)
        return w.free - abs(y_m - w.cy)

    @property
    def draft_m(self) -> float:
        """Rest draft d = m / (rho A_wp) in m: the keel leaves the water at z = d."""
        return self._c.draft

    @property
    def heave_stiffness_n_m(self) -> float:
        """rho g A_wp in N/m (eq. restoring_forces, Z)."""
        return self._c.kh_m * self._vehicle.mass_kg

    @property
    def roll_stiffness_n_m_rad(self) -> float:
        """rho g nabla GM_T in N m/rad (eq. restoring_forces, K)."""
        return self._c.kt

    @property
    def pitch_stiffness_n_m_rad(self) -> float:
        """rho g nabla GM_L in N m/rad (eq. restoring_forces, M)."""
        return self._c.kl

    rotation_matrix = staticmethod(rotation_matrix)
    euler_rate_matrix = staticmethod(euler_rate_matrix)

    def wetted_fraction(self, z_m: float) -> float:
        """Return the factor on damping and restoring moments at height ``z_m``.

        :param z_m: height of base_link above the rest waterline in m.
        :return: 1 while the keel is deeper than ``water_fade_band_m``, falling linearly
            to 0 at ``z = d`` (keel at the surface).
        """
        w = (self._c.draft - z_m) * self._c.inv_band
        return 1.0 if w > 1.0 else (0.0 if w < 0.0 else w)

    def generalized_inertia(self, phi: float, theta: float) -> FloatArray:
        """Return J(eta) = W^T I W of eq. generalized_inertia.

        :param phi: roll in rad.
        :param theta: pitch in rad.
        :return: 3x3 symmetric positive definite matrix (away from theta = +-pi/2).
        """
        w = euler_rate_matrix(phi, theta)
        return w.T @ np.diag(self._c.inertia) @ w

    # ------------------------------------------------------------------ single vehicle
    def initial_state(
        self, x_m: float = 0.0, y_m: float = 0.0, yaw_rad: float = 0.0
    ) -> FloatArray:
        """Return the state floating at rest at the waterline.

        :param x_m: position in odom in m.
        :param y_m: position in odom in m.
        :param yaw_rad: heading psi in rad.
        :return: new state array of shape (12,).
        """
        s = np.zeros(STATE_SIZE)
        s[IX], s[IY], s[IPSI] = x_m, y_m, yaw_rad
        return s

    def _scaled_wrench(self, wrench: Any) -> list[float]:
        t, tx, ty, tz = _floats(wrench, WRENCH_SIZE, 'wrench')
        ix, iy, iz = self._c.inv_inertia
        return [t * self._c.inv_m, tx * ix, ty * iy, tz * iz]

    def derivative(self, state: Sequence[float], wrench: Sequence[float]) -> FloatArray:
        """Return the state derivative f(state, wrench).

        :param state: shape (12,), see the module docstring.
        :param wrench: ``(T_tot, tau_phi, tau_theta, tau_psi)`` (body torques).
        :return: new array of shape (12,).
        :raises ModelInputError: on a wrong shape.
        """
        s = _floats(state, STATE_SIZE, 'state')
        acc = list(self._accel(*s[IZ:], *self._scaled_wrench(wrench)))
        if self._push is not None:
            acc[0], acc[1] = self._push(s[IX], s[IY], s[IVX], s[IVY], acc[0], acc[1])
        return np.array(s[IVX:] + acc)

    def step(self, state: Sequence[float], wrench: Sequence[float], dt_s: float) -> FloatArray:
        """Advance one vehicle by one fixed RK4 step, the wrench held constant.

        :param state: shape (12,).
        :param wrench: ``(T_tot, tau_phi, tau_theta, tau_psi)``.
        :param dt_s: step in s (> 0).
        :return: the new state, a new array of shape (12,).
        :raises ModelInputError: on a wrong shape, a non-finite element or a bad step.
        """
        s = _floats(state, STATE_SIZE, 'state')
        w = _floats(wrench, WRENCH_SIZE, 'wrench')
        # One sum is non-finite if any element is (cheaper than testing each).
        if not (0.0 < dt_s < math.inf and math.isfinite(sum(s) + sum(w))):
            _check_dt(dt_s)
            _check_finite(s, STATE_NAMES, 'state')
            _check_finite(w, WRENCH_NAMES, 'wrench')
        return np.array(self._rk4(*s, *w, dt_s))

    def simulate(
        self, state: Sequence[float], wrench: WrenchInput, dt_s: float, n_steps: int
    ) -> FloatArray:
        """Integrate ``n_steps`` RK4 steps and return the whole trajectory.

        :param state: initial state, shape (12,).
        :param wrench: one wrench (4,) held throughout, one per step (n_steps, 4), or a
            callable ``f(t_s, state) -> wrench`` evaluated at the start of each step.
        :param dt_s: step in s (> 0).
        :param n_steps: number of steps (>= 0).
        :return: array (n_steps + 1, 12); row 0 is the initial state.
        :raises ModelInputError: on a wrong shape, step or count.
        """
        dt = _check_dt(dt_s)
        if isinstance(n_steps, bool) or not isinstance(n_steps, (int, np.integer)) or n_steps < 0:
            raise ModelInputError(f'n_steps = {n_steps!r}: must be an integer >= 0')
        n = int(n_steps)
        s = tuple(_floats(state, STATE_SIZE, 'state'))
        _check_finite(s, STATE_NAMES, 'state')
        rows: list[tuple[float, ...]] = [s]
        rk4 = self._rk4
        append = rows.append
        if callable(wrench):
            for k in range(n):
                w = _floats(wrench(k * dt, np.array(s)), WRENCH_SIZE, 'wrench')
                _check_finite(w, WRENCH_NAMES, f'wrench at step {k}')
                s = rk4(*s, *w, dt)
                append(s)
        else:
            arr = np.asarray(wrench, dtype=np.float64)
            _check_finite_array(arr, WRENCH_NAMES, 'wrench')
            if arr.shape == (WRENCH_SIZE,):
                w = arr.tolist()
                for _ in range(n):
                    s = rk4(*s, *w, dt)
                    append(s)
            elif arr.shape == (n, WRENCH_SIZE):
                for w in arr.tolist():
                    s = rk4(*s, *w, dt)
                    append(s)
            else:
                raise ModelInputError(
                    f'wrench has shape {arr.shape}: must be (4,) or ({n}, 4), or a callable'
                )
        return np.array(rows)

    def body_rates(self, state: Sequence[float]) -> tuple[float, float, float]:
        """Return the body angular velocity (p, q, r) = W(eta) eta_dot in rad/s.

        :param state: shape (12,).
        :return: rates about base_link x, y, z (eq. generalized_relationship).
        """
        s = _floats(state, STATE_SIZE, 'state')
        phi, theta = s[IPHI], s[ITHETA]
        dphi, dtheta, dpsi = s[IPHIDOT:]
        sphi, cphi = math.sin(phi), math.cos(phi)
        sth, cth = math.sin(theta), math.cos(theta)
        return (
            dphi - sth * dpsi,
            cphi * dtheta + sphi * cth * dpsi,
            cphi * cth * dpsi - sphi * dtheta,
        )

    def specific_force_body(self, state: Sequence[float], wrench: Sequence[float]) -> FloatArray:
        """Return what an accelerometer at base_link reads: R^T (p_ddot + g e_z).

        :param state: shape (12,).
        :param wrench: the wrench acting now.
        :return: shape (3,) in m/s^2; ``(0, 0, g)`` at rest.
        """
        s = _floats(state, STATE_SIZE, 'state')
        ax, ay, az = self._accel(*s[IZ:], *self._scaled_wrench(wrench))[:3]
        if self._push is not None:  # the wall's push is felt too
            ax, ay = self._push(s[IX], s[IY], s[IVX], s[IVY], ax, ay)
        rot = rotation_matrix(s[IPHI], s[ITHETA], s[IPSI])
        return rot.T @ np.array([ax, ay, az + self._vehicle.gravity_m_s2])

    # ------------------------------------------------------------------ many vehicles
    def step_batch(self, states: FloatArray, wrenches: FloatArray, dt_s: float) -> FloatArray:
        """Advance N vehicles by one RK4 step each (same numbers as :meth:`step`).

        :param states: shape (N, 12).
        :param wrenches: shape (N, 4), or (4,) for the same wrench on every vehicle.
        :param dt_s: step in s (> 0).
        :return: new array of shape (N, 12).
        :raises ModelInputError: on a wrong shape or step.
        """
        dt = _check_dt(dt_s)
        xs = np.asarray(states, dtype=np.float64)
        if xs.ndim != 2 or xs.shape[1] != STATE_SIZE:
            raise ModelInputError(f'states has shape {xs.shape}: must be (N, 12)')
        n = xs.shape[0]
        us = np.asarray(wrenches, dtype=np.float64)
        if us.shape == (WRENCH_SIZE,):
            us = np.broadcast_to(us, (n, WRENCH_SIZE))
        if us.shape != (n, WRENCH_SIZE):
            raise ModelInputError(f'wrenches has shape {us.shape}: must be ({n}, 4)')
        if n == 0:
            return np.empty((0, STATE_SIZE))
        # One sum is non-finite if any element is (two calls instead of eight).
        if not math.isfinite(float(xs.sum()) + float(us.sum())):
            _check_finite_array(xs, STATE_NAMES, 'states')
            _check_finite_array(us, WRENCH_NAMES, 'wrenches')
        return self._batch.step(xs, us, dt)
