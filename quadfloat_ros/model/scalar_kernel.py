# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The plant's scalar RK4 kernel: one vehicle in plain-float closures (the hot path).

The equations are those of :mod:`quadfloat_ros.model.dynamics` (derived in
``docs/model.md``); the batch kernel (:mod:`~quadfloat_ros.model.batch_kernel`) does the
same operations in the same order over numpy rows.  This module does not import rclpy.
"""

from __future__ import annotations

import math

from quadfloat_ros.model.plant_constants import (
    AccelFn,
    PlantCoefficients,
    StepFn,
    WallConstants,
    contact_kernel,
)


def scalar_kernels(
    c: PlantCoefficients, walls: WallConstants | None = None
) -> tuple[AccelFn, StepFn]:
    """Return ``(accel, rk4)`` closures over plain-float constants (the hot path).

    ``accel(z, phi, theta, psi, vx, vy, vz, dphi, dtheta, dpsi, thrust_m, tx_i, ty_i,
    tz_i)`` takes the thrust divided by the mass and the body torques divided by the
    inertia (constant over a step, so scaled once); ``vx, vy`` are relative to the water
    (they enter only the damping).  ``rk4(..., dt, cx=0.0, cy=0.0)`` takes the current.
    Everything is a local or closure variable: attribute look-ups and small numpy
    arrays would cost more than the arithmetic.  The order of operations is the batch
    kernel's, so both agree to rounding of the trigonometric functions.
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
        push = contact_kernel(walls)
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
        cx: float = 0.0,
        cy: float = 0.0,
    ) -> tuple[float, ...]:
        # (cx, cy): the water's odom velocity, held over the step.  The damping acts on
        # the velocity relative to the water (Fossen's nu_r = nu - nu_c), so ``accel``
        # gets vx - cx, vy - cy; the wall contact keeps the absolute velocity.  With
        # cx = cy = 0.0, v - 0.0 is v exactly: the same arithmetic as still water.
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
            z, phi, th, psi, vx - cx, vy - cy, vz, wp, wt, ws, tm, txi, tyi, tzi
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
            vx2 - cx,
            vy2 - cy,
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
            vx3 - cx,
            vy3 - cy,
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
            vx4 - cx,
            vy4 - cy,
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
