# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Rigid-body plant model of the Quad-float floating on calm water (:class:`PlantModel`).

The paper's floating mode; state, equations, buoyancy, wall contact and every deviation
from the paper are in docs/model.md.  Constants and checks:
:mod:`~quadfloat_ros.model.plant_constants`; kernels: :mod:`~quadfloat_ros.model.scalar_kernel`
(one vehicle) and :mod:`~quadfloat_ros.model.batch_kernel` (a fleet).  Ours; no rclpy.
"""

from __future__ import annotations

from collections.abc import Callable
import math
from typing import Any

import numpy as np

from quadfloat_ros.model.batch_kernel import BatchKernel

# R (eq. rotation_matrix) and W (eq. transformation_matrix_euler) are the shared ones;
# re-exported here because the model is written in their terms.
from quadfloat_ros.model.euler_rates import euler_rate_matrix
from quadfloat_ros.model.geometry import rotation_matrix
from quadfloat_ros.model.plant_constants import (
    IPHI,
    IPHIDOT,
    IPSI,
    IPSIDOT,
    ITHETA,
    ITHETADOT,
    IVX,
    IVY,
    IVZ,
    IX,
    IY,
    IZ,
    STATE_NAMES,
    STATE_SIZE,
    WRENCH_NAMES,
    WRENCH_SIZE,
    FloatArray,
    ModelInputError,
    Vector,
    WrenchInput,
    check_dt,
    check_finite,
    check_finite_array,
    contact_kernel,
    float_list,
    plant_coefficients,
    wall_constants,
)
from quadfloat_ros.model.scalar_kernel import scalar_kernels
from quadfloat_ros.params import EnvironmentParams, VehicleParams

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
    'WRENCH_NAMES',
    'ModelInputError',
    'PlantModel',
    'rotation_matrix',
    'euler_rate_matrix',
    'step_rows_on_waves',
    'wave_forcing_rows',
]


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
        self._c = plant_coefficients(vehicle)
        self._walls = wall_constants(vehicle, environment)
        self._accel, self._rk4 = scalar_kernels(self._c, self._walls)
        self._push = contact_kernel(self._walls) if self._walls is not None else None
        self._batch = BatchKernel(self._c, self._walls)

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
        t, tx, ty, tz = float_list(wrench, WRENCH_SIZE, 'wrench')
        ix, iy, iz = self._c.inv_inertia
        return [t * self._c.inv_m, tx * ix, ty * iy, tz * iz]

    def derivative(
        self, state: Vector, wrench: Vector, current: tuple[float, float] | None = None
    ) -> FloatArray:
        """Return the state derivative f(state, wrench).

        :param state: shape (12,), see the module docstring.
        :param wrench: ``(T_tot, tau_phi, tau_theta, tau_psi)`` (body torques).
        :param current: the water's odom velocity ``(v_cx, v_cy)``, m/s (None: still).
        :return: new array of shape (12,).
        :raises ModelInputError: on a wrong shape.
        """
        s = float_list(state, STATE_SIZE, 'state')
        rel = s[IZ:]
        if current is not None:
            cx, cy = float_list(current, 2, 'current')
            rel[IVX - IZ] -= cx
            rel[IVY - IZ] -= cy
        acc = list(self._accel(*rel, *self._scaled_wrench(wrench)))
        if self._push is not None:
            acc[0], acc[1] = self._push(s[IX], s[IY], s[IVX], s[IVY], acc[0], acc[1])
        return np.array(s[IVX:] + acc)

    def step(
        self,
        state: Vector,
        wrench: Vector,
        dt_s: float,
        current: tuple[float, float] | None = None,
        wave: tuple[float, float] | None = None,
    ) -> FloatArray:
        """Advance one vehicle by one fixed RK4 step, the wrench held constant.

        :param state: shape (12,).
        :param wrench: ``(T_tot, tau_phi, tau_theta, tau_psi)``.
        :param dt_s: step in s (> 0).
        :param current: the water's odom velocity ``(v_cx, v_cy)`` in m/s, held over the
            step (:mod:`~quadfloat_ros.model.current`); None: still water.
        :param wave: the surface slope ``(d eta/dx, d eta/dy)`` at the hull (odom), held
            over the step (:mod:`~quadfloat_ros.model.waves`; :meth:`wave_forcing`);
            None: flat water.
        :return: the new state, a new array of shape (12,).
        :raises ModelInputError: on a wrong shape, a non-finite element or a bad step.
        """
        s = float_list(state, STATE_SIZE, 'state')
        w = float_list(wrench, WRENCH_SIZE, 'wrench')
        # One sum is non-finite if any element is (cheaper than testing each).
        if not (0.0 < dt_s < math.inf and math.isfinite(sum(s) + sum(w))):
            check_dt(dt_s)
            check_finite(s, STATE_NAMES, 'state')
            check_finite(w, WRENCH_NAMES, 'wrench')
        if wave is not None:
            return self._step_on_waves(s, w, dt_s, current, wave)
        if current is None:
            return np.array(self._rk4(*s, *w, dt_s))
        # The simulator passes a tuple of two floats each step (no numpy round trip).
        if type(current) is tuple and len(current) == 2:
            cx, cy = current
            if not (type(cx) is float and type(cy) is float):
                cx, cy = float_list(current, 2, 'current')
        else:
            cx, cy = float_list(current, 2, 'current')
        if not math.isfinite(cx + cy):
            check_finite((cx, cy), ('v_cx', 'v_cy'), 'current')
        return np.array(self._rk4(*s, *w, dt_s, cx, cy))

    def wave_forcing(
        self, state: Vector, wave: tuple[float, float]
    ) -> tuple[float, float, float, float, float]:
        """What the surface slope does to the hull now, held over a step.

        The hydrostatic restoring acts on the angle between the hull and the local
        surface normal, ``-k (phi - phi_s)``: beyond flat water that is the generalised
        moment ``k phi_s`` (``phi_s = atan`` of the slope to the left, ``theta_s = -atan``
        of the slope ahead; first order in the slope, like the waves), mapped to body
        torques by ``W^-T`` at this attitude; the drift is the horizontal pressure force
        ``-m g grad eta`` (Froude-Krylov for a hull short against the waves), both wetted.

        :param state: shape (12,).
        :param wave: the slope ``(d eta/dx, d eta/dy)`` at the hull, odom.
        :return: ``(tau_x, tau_y, tau_z)`` body torques in N m and ``(a_x, a_y)`` the
            drift's odom acceleration in m/s^2.
        :raises ModelInputError: on a wrong shape or a non-finite slope.
        """
        gx, gy = float_list(wave, 2, 'wave')
        if not math.isfinite(gx + gy):
            check_finite((gx, gy), ('deta_dx', 'deta_dy'), 'wave')
        s = float_list(state, STATE_SIZE, 'state')
        phi, theta, psi = s[IPHI], s[ITHETA], s[IPSI]
        wet = self.wetted_fraction(s[IZ])
        spsi, cpsi = math.sin(psi), math.cos(psi)
        ahead = cpsi * gx + spsi * gy
        left = cpsi * gy - spsi * gx
        q_phi = self._c.kt * wet * math.atan(left)
        q_theta = -self._c.kl * wet * math.atan(ahead)
        sphi, cphi = math.sin(phi), math.cos(phi)
        u = math.tan(theta) * q_phi
        g = self._vehicle.gravity_m_s2 * wet
        return (q_phi, sphi * u + cphi * q_theta, cphi * u - sphi * q_theta, -g * gx, -g * gy)

    def _step_on_waves(
        self,
        s: list[float],
        w: list[float],
        dt_s: float,
        current: tuple[float, float] | None,
        wave: tuple[float, float],
    ) -> FloatArray:
        """:meth:`step` with the slope's torques added to the held wrench and its drift
        as half a kick before the RK4 step and half after (Strang splitting: the drift's
        coupling with the damping is off by ``(d_X dt)^2 / 12`` relative, ~1e-7)."""
        tx, ty, tz, ax, ay = self.wave_forcing(s, wave)
        cx, cy = (0.0, 0.0) if current is None else float_list(current, 2, 'current')
        if not math.isfinite(cx + cy):
            check_finite((cx, cy), ('v_cx', 'v_cy'), 'current')
        kx, ky = 0.5 * dt_s * ax, 0.5 * dt_s * ay
        s[IVX] += kx
        s[IVY] += ky
        out = list(self._rk4(*s, w[0], w[1] + tx, w[2] + ty, w[3] + tz, dt_s, cx, cy))
        out[IVX] += kx
        out[IVY] += ky
        return np.array(out)

    def water_wrench(
        self,
        state: Vector,
        current: tuple[float, float] | None = None,
        wave: tuple[float, float] | None = None,
    ) -> tuple[float, float, float, float, float, float]:
        """The wrench the moving water puts on the hull beyond still, flat water.

        The current's part is the damping of the velocity relative to the water less
        that of the velocity itself; the waves' the drift and the moments towards the
        surface normal (:meth:`wave_forcing`).  The model's current makes no moment.

        :param state: shape (12,).
        :param current: the water's odom velocity, m/s (None: still).
        :param wave: the surface slope at the hull (None: flat).
        :return: ``(F_x, F_y, F_z, M_x, M_y, M_z)`` in odom, N and N m (``F_z = 0``: the
            heave is the hydrostatics', flat or not).
        """
        s = float_list(state, STATE_SIZE, 'state')
        m = self._vehicle.mass_kg
        fx = fy = mx = my = mz = 0.0
        if current is not None:
            zero = self._scaled_wrench((0.0, 0.0, 0.0, 0.0))
            still = self._accel(*s[IZ:], *zero)
            rel = s[IZ:]
            cx, cy = float_list(current, 2, 'current')
            rel[IVX - IZ] -= cx
            rel[IVY - IZ] -= cy
            moving = self._accel(*rel, *zero)
            fx, fy = m * (moving[0] - still[0]), m * (moving[1] - still[1])
        if wave is not None:
            tx, ty, tz, ax, ay = self.wave_forcing(s, wave)
            fx, fy = fx + m * ax, fy + m * ay
            rot = rotation_matrix(s[IPHI], s[ITHETA], s[IPSI])
            mx, my, mz = (float(v) for v in rot @ np.array([tx, ty, tz]))
        return (fx, fy, 0.0, mx, my, mz)

    def simulate(
        self, state: Vector, wrench: WrenchInput, dt_s: float, n_steps: int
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
        dt = check_dt(dt_s)
        if isinstance(n_steps, bool) or not isinstance(n_steps, (int, np.integer)) or n_steps < 0:
            raise ModelInputError(f'n_steps = {n_steps!r}: must be an integer >= 0')
        n = int(n_steps)
        s = tuple(float_list(state, STATE_SIZE, 'state'))
        check_finite(s, STATE_NAMES, 'state')
        rows: list[tuple[float, ...]] = [s]
        rk4 = self._rk4
        append = rows.append
        if callable(wrench):
            for k in range(n):
                w = float_list(wrench(k * dt, np.array(s)), WRENCH_SIZE, 'wrench')
                check_finite(w, WRENCH_NAMES, f'wrench at step {k}')
                s = rk4(*s, *w, dt)
                append(s)
        else:
            arr = np.asarray(wrench, dtype=np.float64)
            check_finite_array(arr, WRENCH_NAMES, 'wrench')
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

    def body_rates(self, state: Vector) -> tuple[float, float, float]:
        """Return the body angular velocity (p, q, r) = W(eta) eta_dot in rad/s.

        :param state: shape (12,).
        :return: rates about base_link x, y, z (eq. generalized_relationship).
        """
        s = float_list(state, STATE_SIZE, 'state')
        phi, theta = s[IPHI], s[ITHETA]
        dphi, dtheta, dpsi = s[IPHIDOT:]
        sphi, cphi = math.sin(phi), math.cos(phi)
        sth, cth = math.sin(theta), math.cos(theta)
        return (
            dphi - sth * dpsi,
            cphi * dtheta + sphi * cth * dpsi,
            cphi * cth * dpsi - sphi * dtheta,
        )

    def specific_force_body(
        self,
        state: Vector,
        wrench: Vector,
        current: tuple[float, float] | None = None,
        wave: tuple[float, float] | None = None,
    ) -> FloatArray:
        """Return what an accelerometer at base_link reads: R^T (p_ddot + g e_z).

        :param state: shape (12,).
        :param wrench: the wrench acting now.
        :param current: the water's odom velocity acting now, m/s (None: still water).
        :param wave: the surface slope at the hull now (None: flat water): its drift
            force is felt.
        :return: shape (3,) in m/s^2; ``(0, 0, g)`` at rest.
        """
        s = float_list(state, STATE_SIZE, 'state')
        rel = s[IZ:]
        if current is not None:  # the damping of the velocity relative to the water
            cx, cy = float_list(current, 2, 'current')
            rel[IVX - IZ] -= cx
            rel[IVY - IZ] -= cy
        ax, ay, az = self._accel(*rel, *self._scaled_wrench(wrench))[:3]
        if self._push is not None:  # the wall's push is felt too
            ax, ay = self._push(s[IX], s[IY], s[IVX], s[IVY], ax, ay)
        if wave is not None:
            drift = self.wave_forcing(s, wave)
            ax, ay = ax + drift[3], ay + drift[4]
        rot = rotation_matrix(s[IPHI], s[ITHETA], s[IPSI])
        return rot.T @ np.array([ax, ay, az + self._vehicle.gravity_m_s2])

    # ------------------------------------------------------------------ many vehicles
    def step_batch(
        self,
        states: FloatArray,
        wrenches: FloatArray,
        dt_s: float,
        current: FloatArray | None = None,
        wave: FloatArray | None = None,
    ) -> FloatArray:
        """Advance N vehicles by one RK4 step each (same numbers as :meth:`step`).

        :param states: shape (N, 12).
        :param wrenches: shape (N, 4), or (4,) for the same wrench on every vehicle.
        :param dt_s: step in s (> 0).
        :param current: the water's odom velocity, m/s: (N, 2), or (2,) for every
            vehicle; None: still water.
        :param wave: the surface slope at each hull (odom), (N, 2) or (2,); None: flat
            water (:meth:`wave_forcing`, row by row).
        :return: new array of shape (N, 12).
        :raises ModelInputError: on a wrong shape or step.
        """
        dt = check_dt(dt_s)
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
            check_finite_array(xs, STATE_NAMES, 'states')
            check_finite_array(us, WRENCH_NAMES, 'wrenches')
        cs: FloatArray | None = None
        if current is not None:
            cs = np.asarray(current, dtype=np.float64)
            if cs.shape == (2,):
                cs = np.broadcast_to(cs, (n, 2))
            if cs.shape != (n, 2):
                raise ModelInputError(f'current has shape {cs.shape}: must be ({n}, 2) or (2,)')
            check_finite_array(cs, ('v_cx', 'v_cy'), 'current')
        if wave is None:
            return self._batch.step(xs, us, dt, cs)
        gs = np.asarray(wave, dtype=np.float64)
        if gs.shape == (2,):
            gs = np.broadcast_to(gs, (n, 2))
        if gs.shape != (n, 2):
            raise ModelInputError(f'wave has shape {gs.shape}: must be ({n}, 2) or (2,)')
        check_finite_array(gs, ('deta_dx', 'deta_dy'), 'wave')
        c = self._c
        forcing = wave_forcing_rows(
            xs, gs, c.kt, c.kl, c.draft, c.inv_band, self._vehicle.gravity_m_s2
        )
        return step_rows_on_waves(self._batch.step, xs, us, dt, cs, forcing)


def wave_forcing_rows(
    xs: FloatArray,
    gs: FloatArray,
    kt: float | FloatArray,
    kl: float | FloatArray,
    draft: float,
    inv_band: float,
    gravity: float | FloatArray,
) -> tuple[FloatArray, FloatArray]:
    """:meth:`PlantModel.wave_forcing` over rows: body torques (N, 3) and drift (N, 2).

    :param xs: states (N, 12); :param gs: slopes (N, 2).
    :param kt, kl: roll and pitch restoring stiffness, one or (N,) (a fleet's own).
    :param draft, inv_band: the shared draft and inverse fade band of the wetted fraction.
    :param gravity: one or (N,).
    """
    wet = np.clip((draft - xs[:, IZ]) * inv_band, 0.0, 1.0)
    phi, theta, psi = xs[:, IPHI], xs[:, ITHETA], xs[:, IPSI]
    spsi, cpsi = np.sin(psi), np.cos(psi)
    gx, gy = gs[:, 0], gs[:, 1]
    q_phi = kt * wet * np.arctan(cpsi * gy - spsi * gx)
    q_theta = -kl * wet * np.arctan(cpsi * gx + spsi * gy)
    sphi, cphi = np.sin(phi), np.cos(phi)
    u = np.tan(theta) * q_phi
    torques = np.stack((q_phi, sphi * u + cphi * q_theta, cphi * u - sphi * q_theta), axis=1)
    drift = (-gravity * wet)[:, None] * gs
    return torques, drift


def step_rows_on_waves(
    step: Callable[[FloatArray, FloatArray, float, FloatArray | None], FloatArray],
    xs: FloatArray,
    us: FloatArray,
    dt: float,
    cs: FloatArray | None,
    forcing: tuple[FloatArray, FloatArray],
) -> FloatArray:
    """One batch RK4 ``step`` with the waves' torques added to the held wrenches and
    their drift as half a kick before and half after (:meth:`PlantModel.step`'s Strang
    splitting, over rows)."""
    torques, drift = forcing
    us = us.copy()
    us[:, 1:] += torques
    kick = (0.5 * dt) * drift
    xs = xs.copy()
    xs[:, IVX : IVY + 1] += kick
    out = step(xs, us, dt, cs)
    out[:, IVX : IVY + 1] += kick
    return out
