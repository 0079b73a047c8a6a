# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Allocation of the wrench (T_tot, tau_phi, tau_theta, tau_psi) to the four motors, and back.

The paper's eq. motor_total with its yaw row corrected, the motor numbering and spin,
and the two saturation policies (``prioritise_attitude``, ``scale_all``): docs/model.md,
Motors and mixer.  A negative T_tot is treated as 0 (rotors do not reverse) and
reported as saturated.  Ours; no rclpy.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
import math
from typing import Any

import numpy as np
import numpy.typing as npt

from quadfloat_ros.model.errors import MixerError
from quadfloat_ros.params import Config, VehicleParams

__all__ = [
    'MOTOR_NAMES',
    'SPIN_DIRECTIONS',
    'POLICIES',
    'WRENCH_NAMES',
    'MixerError',
    'MixResult',
    'Mixer',
]

FloatArray = npt.NDArray[np.float64]

MOTOR_NAMES = ('motor_1', 'motor_2', 'motor_3', 'motor_4')
# Propeller spin seen from above (looking down -z): fixed by the yaw row.
SPIN_DIRECTIONS = ('cw', 'ccw', 'ccw', 'cw')
POLICIES = ('prioritise_attitude', 'scale_all')
WRENCH_NAMES = ('T_tot', 'tau_phi', 'tau_theta', 'tau_psi')

# Per-motor signs of the rows of the allocation matrix (eq. motor_total, yaw fixed).
_ROLL = (-1.0, 1.0, -1.0, 1.0)
_PITCH = (1.0, 1.0, -1.0, -1.0)
_YAW = (1.0, -1.0, -1.0, 1.0)
# Relative tolerance (of each axis' full scale) below which achieved == requested.
_SAT_TOL = 1e-9
# Motor pairs (i, j), in row-major order, with _YAW[i] > _YAW[j] (tau_psi > 0) and with
# _YAW[i] < _YAW[j] (tau_psi < 0): the only pairs whose yaw terms differ.
_YAW_PAIRS_POS = tuple((i, j) for i in range(4) for j in range(4) if _YAW[i] > _YAW[j])
_YAW_PAIRS_NEG = tuple((i, j) for i in range(4) for j in range(4) if _YAW[i] < _YAW[j])


@dataclass(frozen=True)
class MixResult:
    """Outcome of one allocation.

    :ivar thrusts_n: motor thrusts (motor_1 .. motor_4), each in [0, max] N.
    :ivar achieved: ``forward(thrusts_n)``: (T_tot, tau_phi, tau_theta, tau_psi).
    :ivar saturated: per wrench axis, True where ``achieved`` differs from the request.
    :ivar requested: the wrench as requested (before treating T_tot < 0 as 0).
    """

    thrusts_n: tuple[float, float, float, float]
    achieved: tuple[float, float, float, float]
    saturated: tuple[bool, bool, bool, bool]
    requested: tuple[float, float, float, float]

    @property
    def any_saturated(self) -> bool:
        """True if any axis of the request could not be met."""
        return any(self.saturated)


_F64 = np.dtype(np.float64)


def _four(values: Any, what: str, names: Sequence[str]) -> list[float]:
    """Return 4 finite floats, or raise :class:`MixerError` naming the element."""
    # Fast path (every tick): a tuple/list of 4 Python floats or a float64 array of 4,
    # all finite (one sum is non-finite if any element is, or if it overflows: then the
    # general path below decides).  Anything else goes through numpy as before.
    kind = type(values)
    if kind is tuple or kind is list:
        if len(values) == 4:
            a, b, c, d = values
            if (
                type(a) is float
                and type(b) is float
                and type(c) is float
                and type(d) is float
                and math.isfinite(a + b + c + d)
            ):
                return [a, b, c, d]
    elif kind is np.ndarray and values.dtype is _F64 and values.shape == (4,):
        vals: list[float] = values.tolist()
        if math.isfinite(sum(vals)):
            return vals
    try:
        vals = [float(v) for v in np.asarray(values, dtype=np.float64).reshape(-1)]
    except (TypeError, ValueError) as exc:
        raise MixerError(f'{what} = {values!r}: must be 4 numbers') from exc
    if len(vals) != 4 or np.ndim(values) != 1:
        raise MixerError(f'{what} has shape {np.shape(values)}: must be (4,)')
    for i, v in enumerate(vals):
        if not math.isfinite(v):
            raise MixerError(f'{what}[{i}] ({names[i]}) = {v!r}: must be finite')
    return vals


class Mixer:
    """Wrench to motor thrusts of the X frame, with a saturation policy.

    See the module docstring for the motor layout and the policies.
    """

    def __init__(self, vehicle: VehicleParams, policy: str = 'prioritise_attitude') -> None:
        """Build the allocation of one vehicle.

        :param vehicle: rotor spacing ``arm_lx_m`` (left-right, roll lever l_x/2),
            ``arm_ly_m`` (front-rear, pitch lever l_y/2), ``yaw_torque_per_thrust_m`` and
            ``motor_thrust_max_n``.
        :param policy: ``'prioritise_attitude'`` or ``'scale_all'``.
        :raises MixerError: for an unknown policy.
        """
        if policy not in POLICIES:
            raise MixerError(f'policy = {policy!r}: must be one of {", ".join(POLICIES)}')
        self._policy = policy
        self._tmax = float(vehicle.motor_thrust_max_n)
        self._a = 0.5 * vehicle.arm_lx_m
        self._b = 0.5 * vehicle.arm_ly_m
        self._k = float(vehicle.yaw_torque_per_thrust_m)
        a, b, k = self._a, self._b, self._k
        mat = np.array(
            [[1.0] * 4, [a * s for s in _ROLL], [b * s for s in _PITCH], [k * s for s in _YAW]]
        )
        mat.setflags(write=False)
        self._matrix = mat
        tmax = self._tmax
        self._tol = tuple(
            _SAT_TOL * f for f in (4 * tmax, 2 * a * tmax, 2 * b * tmax, 2 * k * tmax)
        )
        # The rows are orthogonal (a Hadamard matrix scaled by row): the inverse is
        # T_i = T/4 + s_roll_i tau_phi/(4a) + s_pitch_i tau_theta/(4b) + s_yaw_i tau_psi/(4k).
        self._ia, self._ib, self._ik = 0.25 / a, 0.25 / b, 0.25 / k

    @classmethod
    def from_config(cls, config: Config) -> Mixer:
        """Build from a loaded configuration (vehicle and mixer sections).

        :param config: result of :func:`quadfloat_ros.params.load_config`.
        :return: the mixer with ``config.mixer.saturation_policy``.
        """
        return cls(config.vehicle, config.mixer.saturation_policy)

    @property
    def policy(self) -> str:
        """The saturation policy."""
        return self._policy

    @property
    def allocation_matrix(self) -> FloatArray:
        """The 4x4 matrix A with ``wrench = A @ thrusts`` (read-only)."""
        return self._matrix

    @property
    def thrust_max_n(self) -> float:
        """Thrust limit of one motor in N."""
        return self._tmax

    def motor_positions_m(self) -> tuple[tuple[float, float], ...]:
        """Return the rotor positions (x, y) in base_link implied by the rows, in m.

        :return: one (x, y) per motor: 1 rear-right, 2 rear-left, 3 front-right,
            4 front-left.
        """
        # tau_phi = sum(y_i T_i) and tau_theta = -sum(x_i T_i) (r x F with F along +z).
        return tuple((-self._b * sp, self._a * sr) for sr, sp in zip(_ROLL, _PITCH))

    def forward(self, thrusts: Sequence[float]) -> FloatArray:
        """Return the wrench (T_tot, tau_phi, tau_theta, tau_psi) of four thrusts.

        :param thrusts: motor thrusts in N (motor_1 .. motor_4).
        :return: new array of shape (4,).
        :raises MixerError: on a wrong shape or a non-finite element.
        """
        t1, t2, t3, t4 = _four(thrusts, 'thrusts', MOTOR_NAMES)
        return np.array(self._forward(t1, t2, t3, t4))

    def _forward(
        self, t1: float, t2: float, t3: float, t4: float
    ) -> tuple[float, float, float, float]:
        return (
            t1 + t2 + t3 + t4,
            (t2 + t4 - t1 - t3) * self._a,
            (t1 + t2 - t3 - t4) * self._b,
            (t1 + t4 - t2 - t3) * self._k,
        )

    def allocate(self, wrench: Sequence[float]) -> MixResult:
        """Return motor thrusts that realise ``wrench`` as well as the limits allow.

        :param wrench: (T_tot [N], tau_phi, tau_theta, tau_psi [N m]) body torques.
        :return: thrusts, the achieved wrench and which axes saturated.
        :raises MixerError: naming the element if the wrench has a non-finite value or
            the wrong shape.
        """
        thrust, tp, tt, tq = _four(wrench, 'wrench', WRENCH_NAMES)
        tmax = self._tmax
        collective = 0.25 * max(thrust, 0.0)
        # Per motor s_roll tau_phi/(4a) + s_pitch tau_theta/(4b) and s_yaw tau_psi/(4k),
        # the signs of _ROLL, _PITCH, _YAW written out ((-x) y == -(x y) exactly).
        roll, pitch, c = tp * self._ia, tt * self._ib, tq * self._ik
        rp = [-roll + pitch, roll + pitch, -roll + -pitch, roll + -pitch]
        yaw = [c, -c, -c, c]
        if self._policy == 'prioritise_attitude':
            spread = max(rp) - min(rp)
            if spread > tmax:
                # Not even roll and pitch fit: keep their direction, drop yaw.
                alpha = tmax / spread
                diff = [alpha * v for v in rp]
            else:
                # The largest yaw share that fits: min over motor pairs whose yaw terms
                # differ (yaw[i] - yaw[j] > 0) of the room left by roll and pitch.  Only
                # the pairs of opposite yaw sign can qualify; they are visited in the
                # (i, j) order of the full double loop, so ties resolve the same way.
                beta = 1.0
                for i, j in _YAW_PAIRS_POS if c > 0.0 else _YAW_PAIRS_NEG if c < 0.0 else ():
                    dy = yaw[i] - yaw[j]
                    beta = min(beta, (tmax - (rp[i] - rp[j])) / dy)
                beta = max(beta, 0.0)
                diff = [rp[0] + beta * c, rp[1] + beta * -c, rp[2] + beta * -c, rp[3] + beta * c]
            # Shift the collective as little as possible to keep every motor in range.
            lo, hi = -min(diff), tmax - max(diff)
            collective = min(max(collective, lo), hi)
        else:
            collective = min(collective, tmax)
            diff = [r + y for r, y in zip(rp, yaw)]
            gamma = 1.0
            for d in diff:
                if d > 0.0:
                    gamma = min(gamma, (tmax - collective) / d)
                elif d < 0.0:
                    gamma = min(gamma, collective / -d)
            diff = [gamma * d for d in diff]
        # Clip only rounding: the arithmetic above already keeps each motor in range.
        d1, d2, d3, d4 = diff
        t1 = min(max(collective + d1, 0.0), tmax)
        t2 = min(max(collective + d2, 0.0), tmax)
        t3 = min(max(collective + d3, 0.0), tmax)
        t4 = min(max(collective + d4, 0.0), tmax)
        achieved = self._forward(t1, t2, t3, t4)
        a1, a2, a3, a4 = achieved
        tol1, tol2, tol3, tol4 = self._tol
        return MixResult(
            thrusts_n=(t1, t2, t3, t4),
            achieved=achieved,
            saturated=(
                abs(a1 - thrust) > tol1,
                abs(a2 - tp) > tol2,
                abs(a3 - tt) > tol3,
                abs(a4 - tq) > tol4,
            ),
            requested=(thrust, tp, tt, tq),
        )

    def allocate_batch(
        self, wrenches: FloatArray
    ) -> tuple[FloatArray, FloatArray, npt.NDArray[np.bool_]]:
        """Vectorised :meth:`allocate` for wrenches of shape (N, 4).

        :param wrenches: one wrench per row.
        :return: ``(thrusts (N, 4), achieved (N, 4), saturated (N, 4) bool)``.
        :raises MixerError: on a wrong shape or a non-finite element (naming the row).
        """
        w = np.asarray(wrenches, dtype=np.float64)
        if w.ndim != 2 or w.shape[1] != 4:
            raise MixerError(f'wrenches has shape {w.shape}: must be (N, 4)')
        bad = np.argwhere(~np.isfinite(w))
        if bad.size:
            i, j = (int(v) for v in bad[0])
            raise MixerError(
                f'wrenches[{i}, {j}] ({WRENCH_NAMES[j]}) = {w[i, j]!r}: must be finite'
            )
        tmax = self._tmax
        collective = 0.25 * np.maximum(w[:, 0], 0.0)
        rp = (w[:, 1:2] * self._ia) * np.array(_ROLL) + (w[:, 2:3] * self._ib) * np.array(_PITCH)
        yaw = (w[:, 3:4] * self._ik) * np.array(_YAW)
        if self._policy == 'prioritise_attitude':
            spread = rp.max(axis=1) - rp.min(axis=1)
            over = spread > tmax
            alpha = np.where(over, tmax / np.where(over, spread, 1.0), 1.0)
            rp = rp * alpha[:, None]
            d_rp = rp[:, :, None] - rp[:, None, :]
            d_y = yaw[:, :, None] - yaw[:, None, :]
            with np.errstate(divide='ignore', invalid='ignore'):
                ratio = np.where(d_y > 0.0, (tmax - d_rp) / np.where(d_y > 0.0, d_y, 1.0), np.inf)
            beta = np.minimum(ratio.reshape(len(w), -1).min(axis=1), 1.0)
            beta = np.where(over, 0.0, np.maximum(beta, 0.0))
            diff = rp + beta[:, None] * yaw
            lo, hi = -diff.min(axis=1), tmax - diff.max(axis=1)
            collective = np.minimum(np.maximum(collective, lo), hi)
        else:
            collective = np.minimum(collective, tmax)
            diff = rp + yaw
            with np.errstate(divide='ignore', invalid='ignore'):
                limit = np.where(
                    diff > 0.0,
                    (tmax - collective[:, None]) / diff,
                    np.where(diff < 0.0, collective[:, None] / -diff, np.inf),
                )
            gamma = np.minimum(limit.min(axis=1), 1.0)
            diff = diff * gamma[:, None]
        thrusts = np.clip(collective[:, None] + diff, 0.0, tmax)
        # forward() per row, written out (a matmul would wake OpenBLAS's threads).
        t1, t2, t3, t4 = thrusts.T
        achieved = np.column_stack(
            [
                t1 + t2 + t3 + t4,
                (t2 + t4 - t1 - t3) * self._a,
                (t1 + t2 - t3 - t4) * self._b,
                (t1 + t4 - t2 - t3) * self._k,
            ]
        )
        saturated = np.abs(achieved - w) > np.array(self._tol)
        return thrusts, achieved, saturated
