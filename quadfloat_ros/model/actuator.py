# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Motor dynamics: per-motor transport delay and first-order lag of the thrust.

:class:`MotorDynamics` (one vehicle, stamped commands) and :class:`BatchMotorDynamics`
(N vehicles on a fixed step) do the same arithmetic; the model and its exact per-step
integration are in docs/model.md, Actuator dynamics.  Ours: all of it (a dozen lines of
numpy); no library models a delayed first-order motor on a tick grid.  No rclpy.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
import math

import numpy as np
import numpy.typing as npt

from quadfloat_ros.model.errors import ActuatorError
from quadfloat_ros.params import VehicleParams

__all__ = ['ActuatorError', 'MotorDynamics', 'BatchMotorDynamics', 'N_MOTORS']

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

N_MOTORS = 4
_NS_PER_S = 1_000_000_000


def _check_time(name: str, value: float) -> float:
    v = float(value)
    if not (math.isfinite(v) and v >= 0.0):
        raise ActuatorError(f'{name} = {value!r}: must be finite and >= 0')
    return v


def _lag_factors(tau_s: float, h_s: float) -> tuple[float, float]:
    """``(a, b)``: end ``u + (T - u) a`` and mean ``u + (T - u) b`` over a step ``h``."""
    if tau_s == 0.0:
        return 0.0, 0.0
    a = math.exp(-h_s / tau_s)
    return a, tau_s * (1.0 - a) / h_s


class MotorDynamics:
    """The four motors of one vehicle: a FIFO of delayed commands and the lag state.

    :param time_constant_s: first-order lag ``tau`` (>= 0; 0: none).
    :param delay_s: transport delay (>= 0; rounded to whole nanoseconds).
    :param thrusts_n: the thrusts acting at the start (default zero).
    :raises ActuatorError: on a negative or non-finite time.
    """

    def __init__(
        self,
        time_constant_s: float,
        delay_s: float,
        thrusts_n: Sequence[float] = (0.0,) * N_MOTORS,
    ) -> None:
        self._tau = _check_time('motor_time_constant_s', time_constant_s)
        self._delay_ns = int(round(_check_time('motor_delay_s', delay_s) * _NS_PER_S))
        self._thrust = [float(v) for v in thrusts_n]
        self._input = list(self._thrust)
        self._fifo: deque[tuple[int, list[float]]] = deque()
        self._factors: tuple[float, float, float] = (math.nan, 0.0, 0.0)

    @property
    def time_constant_s(self) -> float:
        """The lag's time constant, s."""
        return self._tau

    @property
    def delay_s(self) -> float:
        """The transport delay, s."""
        return self._delay_ns / _NS_PER_S

    @property
    def is_ideal(self) -> bool:
        """True when the thrust follows the command at once (no lag, no delay)."""
        return self._tau == 0.0 and self._delay_ns == 0

    @property
    def thrusts_n(self) -> tuple[float, ...]:
        """The thrusts acting now (after the delay and the lag), motor_1 .. motor_4."""
        return tuple(self._thrust)

    def command(self, thrusts_n: Sequence[float], t_ns: int) -> None:
        """A new command held from ``t_ns`` on; it reaches the motors at ``t_ns + delay``.

        :param thrusts_n: motor_1 .. motor_4 in N.
        :param t_ns: when the command was applied (sim time, ns; not before the last).
        """
        self._fifo.append((int(t_ns) + self._delay_ns, [float(v) for v in thrusts_n]))

    def step(self, t_ns: int, h_s: float) -> list[float]:
        """Advance over ``[t_ns, t_ns + h_s)``; return the mean thrust of each motor.

        :param t_ns: the step's start (commands due by then act over the step).
        :param h_s: the step, s (> 0).
        :return: the four mean thrusts over the step (the impulse / h).
        """
        fifo = self._fifo
        while fifo and fifo[0][0] <= t_ns:
            self._input = fifo.popleft()[1]
        u = self._input
        if self._tau == 0.0:
            self._thrust = list(u)
            return list(u)
        f = self._factors
        if f[0] != h_s:
            a, b = _lag_factors(self._tau, h_s)
            f = self._factors = (h_s, a, b)
        _, a, b = f
        mean = [ui + (ti - ui) * b for ui, ti in zip(u, self._thrust)]
        self._thrust = [ui + (ti - ui) * a for ui, ti in zip(u, self._thrust)]
        return mean


class BatchMotorDynamics:
    """The motors of N vehicles on one fixed step ``dt_s``.

    Call :meth:`step` once per step with the commands held over it; it returns the mean
    thrusts acting over the step.  The delay of vehicle ``i`` is
    ``ceil(delay_s[i] / dt_s)`` steps (in whole ns), as the scalar model acts it: this is
    :class:`MotorDynamics` bit for bit.

    :param n: number of vehicles.
    :param dt_s: the step, s (> 0).
    :param time_constant_s: lag per vehicle, scalar or shape (N,).
    :param delay_s: delay per vehicle, scalar or shape (N,).
    :param thrusts_n: thrusts acting at the start, (4,) or (N, 4) (default zero).
    :raises ActuatorError: on a bad shape, step, or a negative or non-finite time.
    """

    def __init__(
        self,
        n: int,
        dt_s: float,
        time_constant_s: float | npt.ArrayLike,
        delay_s: float | npt.ArrayLike,
        thrusts_n: npt.ArrayLike | None = None,
    ) -> None:
        if not (isinstance(n, (int, np.integer)) and n >= 0):
            raise ActuatorError(f'n = {n!r}: must be an integer >= 0')
        if not (math.isfinite(dt_s) and dt_s > 0.0):
            raise ActuatorError(f'dt_s = {dt_s!r}: must be > 0')
        self._n = int(n)
        tau = self._per_vehicle('motor_time_constant_s', time_constant_s)
        delay = self._per_vehicle('motor_delay_s', delay_s)
        # As MotorDynamics acts it: the delay in whole ns, the command due from the first
        # step that starts at or after it (ceil, in integer ns: 0.135 s at 5 ms is 27).
        delay_ns = np.rint(delay * _NS_PER_S).astype(np.int64)
        dt_ns = int(round(dt_s * _NS_PER_S))
        self._delay_steps: IntArray = -(-delay_ns // dt_ns)
        # math.exp, as the scalar model, so that the two agree bit for bit
        factors = np.array([_lag_factors(float(t), float(dt_s)) for t in tau]).reshape(-1, 2)
        self._a = factors[:, 0:1].copy()
        self._b = factors[:, 1:2].copy()
        self._has_lag = bool((tau > 0.0).any())
        start = np.zeros((self._n, N_MOTORS)) if thrusts_n is None else thrusts_n
        thrust = np.array(np.broadcast_to(np.asarray(start, dtype=np.float64), (self._n, 4)))
        self._thrust: FloatArray = thrust
        depth = int(self._delay_steps.max(initial=0)) + 1
        self._ring: FloatArray = np.repeat(thrust[None, :, :], depth, axis=0)
        self._k = 0
        self._rows = np.arange(self._n)

    @classmethod
    def from_vehicles(cls, vehicles: Sequence[VehicleParams], dt_s: float) -> BatchMotorDynamics:
        """The motors of a fleet: each vehicle's ``motor_time_constant_s`` and
        ``motor_delay_s``, at rest (zero thrust)."""
        return cls(
            len(vehicles),
            dt_s,
            [v.motor_time_constant_s for v in vehicles],
            [v.motor_delay_s for v in vehicles],
        )

    def _per_vehicle(self, name: str, value: float | npt.ArrayLike) -> FloatArray:
        arr = np.asarray(value, dtype=np.float64)
        if arr.ndim == 0:
            arr = np.full(self._n, float(arr))
        if arr.shape != (self._n,):
            raise ActuatorError(f'{name} has shape {arr.shape}: must be () or ({self._n},)')
        if not (np.all(np.isfinite(arr)) and np.all(arr >= 0.0)):
            raise ActuatorError(f'{name}: every value must be finite and >= 0')
        return arr

    @property
    def delay_steps(self) -> IntArray:
        """The delay of each vehicle in whole steps (a copy)."""
        return self._delay_steps.copy()

    @property
    def thrusts_n(self) -> FloatArray:
        """The thrusts acting now, (N, 4) (a copy)."""
        return self._thrust.copy()

    def step(self, commands_n: npt.ArrayLike) -> FloatArray:
        """Hold ``commands_n`` (N, 4) from this step on; advance one step.

        :return: the mean thrusts over the step, a new (N, 4) array.
        """
        u_new = np.asarray(commands_n, dtype=np.float64)
        if u_new.shape != (self._n, N_MOTORS):
            raise ActuatorError(f'commands_n has shape {u_new.shape}: must be ({self._n}, 4)')
        depth = self._ring.shape[0]
        self._ring[self._k % depth] = u_new
        u = self._ring[(self._k - self._delay_steps) % depth, self._rows]
        self._k += 1
        if not self._has_lag:
            self._thrust = u
            return u.copy()
        d = self._thrust - u
        mean = u + d * self._b
        self._thrust = u + d * self._a
        return mean
