# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The plant's batch RK4 kernel: N vehicles as numpy rows, the scalar kernel's order.

See :mod:`quadfloat_ros.model.dynamics` for the equations and
:mod:`~quadfloat_ros.model.scalar_kernel` for the one-vehicle form.  This module does
not import rclpy.
"""

from __future__ import annotations

from collections.abc import Sequence
import threading

import numpy as np

from quadfloat_ros.model.plant_constants import (
    IPHI,
    IPHIDOT,
    IPSI,
    IPSIDOT,
    ITHETADOT,
    IVX,
    IVY,
    IVZ,
    IX,
    IY,
    IZ,
    STATE_SIZE,
    WRENCH_SIZE,
    FloatArray,
    PlantCoefficients,
    WallConstants,
)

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


class BatchWorkspace:
    """Preallocated buffers and views of the batch kernel for N vehicles."""

    def __init__(self, c: PlantCoefficients, n: int, walls: WallConstants | None = None) -> None:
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
        # The water's velocity (rows x, y; z stays 0) and the stage's velocity relative
        # to it, used only when a current is given.
        self.current3 = np.zeros((3, n))
        self.rel = np.empty((3, n))
        self.has_current = False
        self.wall_centre = block((walls.cx, walls.cy) if walls is not None else (0.0, 0.0))


class BatchKernel:
    """RK4 over N vehicles at once, one row per state variable.

    At N ~ 1000 a numpy call costs about as much in overhead as in arithmetic, so:
    buffers and views are allocated once per N, every operation writes into a
    preallocated row (``out=``), operands have equal shapes (constants are full
    (3, N) blocks), and three components share one call where the formulas allow.
    The order of operations is the scalar kernel's, so both agree to rounding.
    """

    def __init__(self, c: PlantCoefficients, walls: WallConstants | None = None) -> None:
        self._c = c
        self._walls = walls
        self._lock = threading.Lock()
        self._cached: BatchWorkspace | None = None

    def step(
        self,
        states: FloatArray,
        wrenches: FloatArray,
        dt: float,
        current: FloatArray | None = None,
    ) -> FloatArray:
        """Return the states (N, 12) one RK4 step after ``states`` (N, 12).

        ``current`` (N, 2): the water's odom velocity per vehicle, held over the step
        (None: still water, the arithmetic of before currents, bit for bit).
        """
        n = states.shape[0]
        # One workspace is reused; a second thread meanwhile gets a fresh one.
        owned = self._lock.acquire(blocking=False)
        try:
            ws = self._cached if owned else None
            if ws is None or ws.n != n:
                ws = BatchWorkspace(self._c, n, self._walls)
                if owned:
                    self._cached = ws
            return self._step(ws, states, wrenches, dt, current)
        finally:
            if owned:
                self._lock.release()

    def _step(
        self,
        ws: BatchWorkspace,
        states: FloatArray,
        wrenches: FloatArray,
        dt: float,
        current: FloatArray | None = None,
    ) -> FloatArray:
        c = self._c
        st = ws.stages
        x = st[0].state
        np.copyto(x, states.T)
        np.copyto(ws.u, wrenches.T)
        ws.has_current = current is not None
        if current is not None:
            np.copyto(ws.current3[0:2], current.T)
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

    def _stage(self, ws: BatchWorkspace, st: _Stage) -> None:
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
        # Damping acts on the velocity relative to the water (Fossen's nu_r).
        vel = st.vel
        if ws.has_current:
            vel = np.subtract(vel, ws.current3, out=ws.rel)
        if c.isotropic and not c.quadratic:
            if floating:
                damp = mul(ws.damp, vel, out=gyro)
            else:
                damp = mul(ws.damp, wet3, out=gyro)
                damp *= vel
            acc -= damp
        else:
            self._general_translational_damping(st, vel, 1.0 if floating else wet)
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

    def _near_wall(self, ws: BatchWorkspace, x: FloatArray, dt: float) -> bool:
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

    def _general_translational_damping(
        self, st: _Stage, vel: FloatArray, wet: float | FloatArray
    ) -> None:
        """Heading-frame and quadratic damping (not the default: plain numpy).

        ``vel`` (3, N): the velocity relative to the water.
        """
        c = self._c
        (dx_m, dy_m, dz_m), (qx_m, qy_m, qz_m) = c.damp_m, c.damp_q_m
        xr = st.rows
        psi = xr[IPSI]
        spsi, cpsi = np.sin(psi), np.cos(psi)
        vx, vy, vz = vel[0], vel[1], vel[2]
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
