# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The plant's tick: hold the command, zero thrust when stale, mixer forward, RK4.

One :class:`Simulator` is what the ``plant`` node, the pure closed loop and the replay of
recorded commands all drive, so the three cannot integrate differently; it holds the motor
dynamics, the water current and the waves when the configuration has them.  Checking a
command is the caller's job (:mod:`~quadfloat_ros.safety.limits`).  No rclpy.
"""

from __future__ import annotations

from collections.abc import Sequence
import math
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from quadfloat_ros.model.actuator import MotorDynamics
from quadfloat_ros.model.current import WaterCurrent
from quadfloat_ros.model.dynamics import PlantModel
from quadfloat_ros.model.mixer import Mixer
from quadfloat_ros.safety.limits import ZERO_THRUST
from quadfloat_ros.sim.errors import NonFiniteStateError, SimulatorError
from quadfloat_ros.sim.schedule import NS_PER_S, period_ns

if TYPE_CHECKING:  # scipy (the waves' Bessel functions) only where waves are made
    from quadfloat_ros.model.waves import SurfaceWaves

__all__ = ['Simulator', 'SimulatorError', 'NonFiniteStateError']

FloatArray = npt.NDArray[np.float64]


class Simulator:
    """The plant model integrated tick by tick with a held thrust command.

    :param model: the plant model.
    :param mixer: its forward map (thrusts -> wrench).
    :param state: the state at ``t_ns`` (12,).
    :param physics_rate_hz: RK4 rate: each span is cut into ``round(span * rate)``
        equal steps (at least one).
    :param command_timeout_s: a held command older than this gives zero thrust.
    :param control_rate_hz: the tick of :meth:`advance` without a time (None: only
        :meth:`advance` to a given time).
    :param t_ns: sim time of ``state``.
    :param current: the water current field (None: still water).
    :param waves: the water surface (None: flat water); its slope at the hull is held
        over each span like the current, and the surface is advanced by the span with
        the hull where the span began.
    :raises SimulatorError: on a rate that is not > 0 or a negative timeout.
    """

    def __init__(
        self,
        model: PlantModel,
        mixer: Mixer,
        state: Sequence[float] | FloatArray,
        *,
        physics_rate_hz: float,
        command_timeout_s: float,
        control_rate_hz: float | None = None,
        t_ns: int = 0,
        current: WaterCurrent | None = None,
        waves: SurfaceWaves | None = None,
    ) -> None:
        if not (physics_rate_hz > 0 and math.isfinite(physics_rate_hz)):
            raise SimulatorError(f'physics_rate_hz = {physics_rate_hz!r}: must be > 0')
        if not command_timeout_s >= 0:
            raise SimulatorError(f'command_timeout_s = {command_timeout_s!r}: must be >= 0')
        if control_rate_hz is not None and not control_rate_hz > 0:
            raise SimulatorError(f'control_rate_hz = {control_rate_hz!r}: must be > 0')
        self._model = model
        self._mixer = mixer
        self._physics_rate_hz = float(physics_rate_hz)
        self._timeout_s = float(command_timeout_s)
        self._tick_ns = period_ns(control_rate_hz) if control_rate_hz is not None else None
        # The tick's RK4 steps, cut once (the hot path).
        self._tick_steps = self.substeps(self._tick_ns) if self._tick_ns is not None else None
        self._state: FloatArray = np.array(state, dtype=np.float64)
        self._t_ns = int(t_ns)
        self._thrusts: tuple[float, ...] = ZERO_THRUST
        self._stamp_ns: int | None = None
        self._wrench: FloatArray = mixer.forward(ZERO_THRUST)
        v = model.vehicle
        motors = MotorDynamics(v.motor_time_constant_s, v.motor_delay_s, ZERO_THRUST)
        self._motors: MotorDynamics | None = None if motors.is_ideal else motors
        self._current = current
        self._current_m_s: tuple[float, float] = (0.0, 0.0)
        self._waves = waves
        self._wave_slope: tuple[float, float] | None = None

    # ------------------------------------------------------------------ what it holds
    @property
    def t_ns(self) -> int:
        """Sim time of :attr:`state`, ns."""
        return self._t_ns

    @property
    def state(self) -> FloatArray:
        """The plant state at :attr:`t_ns` (a new array after each :meth:`advance`)."""
        return self._state

    @property
    def wrench(self) -> FloatArray:
        """The wrench that acted over the last span (zero before the first): what an
        accelerometer feels at :attr:`t_ns`."""
        return self._wrench

    @property
    def current_m_s(self) -> tuple[float, float]:
        """The water's odom velocity ``(v_cx, v_cy)`` that acted over the last span, m/s
        (the true current; ``(0, 0)`` in still water and before the first span)."""
        return self._current_m_s

    @property
    def waves(self) -> SurfaceWaves | None:
        """The water surface (None: flat water)."""
        return self._waves

    @property
    def wave_slope(self) -> tuple[float, float] | None:
        """The surface slope ``(d eta/dx, d eta/dy)`` at the hull that acted over the last
        span (None: flat water, or before the first span)."""
        return self._wave_slope

    def water_wrench(self) -> tuple[float, float, float, float, float, float]:
        """The true disturbance now: what the moving water put on the hull over the last
        span beyond still, flat water (odom force N, moment N m;
        :meth:`~quadfloat_ros.model.dynamics.PlantModel.water_wrench` at :attr:`state`);
        zeros without a current and waves."""
        current = self._current_m_s if self._current is not None else None
        return self._model.water_wrench(self._state, current, self._wave_slope)

    @property
    def thrusts_n(self) -> tuple[float, ...]:
        """The thrusts held now (motor_1 .. motor_4)."""
        return self._thrusts

    @property
    def motor_thrusts_n(self) -> tuple[float, ...]:
        """The thrusts the motors make now (after their delay and lag; without actuator
        dynamics the held ones)."""
        return self._thrusts if self._motors is None else self._motors.thrusts_n

    @property
    def motors(self) -> MotorDynamics | None:
        """The motor model (None without actuator dynamics)."""
        return self._motors

    @property
    def command_stamp_ns(self) -> int | None:
        """Stamp of the held command (None before the first)."""
        return self._stamp_ns

    @property
    def tick_ns(self) -> int:
        """The control tick, ns.

        :raises SimulatorError: when built without ``control_rate_hz``.
        """
        if self._tick_ns is None:
            raise SimulatorError('no control_rate_hz: the simulator has no tick')
        return self._tick_ns

    def substeps(self, span_ns: int) -> tuple[int, float]:
        """Return the RK4 steps a span is cut into: ``(count, step in s)``.

        :param span_ns: the span, ns (> 0).
        :return: ``round(span * physics_rate_hz)`` (at least 1) and the span / count.
        """
        span_s = span_ns / NS_PER_S
        n = max(1, int(round(span_s * self._physics_rate_hz)))
        return n, span_s / n

    def age_s(self, stamp_ns: int) -> float:
        """Return how old a stamp is at :attr:`t_ns`, s."""
        return (self._t_ns - stamp_ns) / NS_PER_S

    def reset_state(self, state: Sequence[float] | FloatArray) -> None:
        """Set the plant state at :attr:`t_ns`, keeping the held command and the motors.

        A replay's reset to a recorded state (a prediction-error fit over segments):
        the motors' delay line and lag are driven by the commands alone, so they carry
        on across it.

        :param state: the new state (12,).
        """
        self._state = np.array(state, dtype=np.float64)

    # ------------------------------------------------------------------ the tick
    def command(self, thrusts_n: Sequence[float], stamp_ns: int) -> None:
        """Hold checked thrusts from ``stamp_ns`` on (zero-order hold).

        :param thrusts_n: motor_1 .. motor_4 in N, already checked and clamped.
        :param stamp_ns: the command's stamp.
        """
        self._thrusts = tuple(thrusts_n)
        self._stamp_ns = int(stamp_ns)
        if self._motors is not None:
            self._motors.command(self._thrusts, self._t_ns)

    def zero_thrust(self) -> None:
        """Set the motors to zero thrust now (a command rejected before its stamp is known)."""
        self._thrusts = ZERO_THRUST
        if self._motors is not None:
            self._motors.command(ZERO_THRUST, self._t_ns)

    def advance(self, until_ns: int | None = None) -> float | None:
        """Integrate the held command over one tick, or up to ``until_ns``.

        :param until_ns: end of the span (> :attr:`t_ns`); default one control tick on.
        :return: the age in s of the held command when it timed out at this span's
            start and was replaced by zero thrust (for the caller to log), else None.
        :raises SimulatorError: on an end not after :attr:`t_ns`, or no tick.
        :raises NonFiniteStateError: when the state is no longer finite at the end.
        """
        if until_ns is None:
            end_ns = self._t_ns + self.tick_ns  # raises without a tick
            n, dt_s = self._tick_steps or self.substeps(self.tick_ns)
        else:
            end_ns = int(until_ns)
            if end_ns <= self._t_ns:
                raise SimulatorError(f'until_ns = {until_ns!r}: must be after t_ns = {self._t_ns}')
            n, dt_s = self.substeps(end_ns - self._t_ns)
        timed_out: float | None = None
        if self._stamp_ns is not None and self._thrusts != ZERO_THRUST:
            age_s = self.age_s(self._stamp_ns)
            if age_s > self._timeout_s:
                timed_out, self._thrusts = age_s, ZERO_THRUST
                if self._motors is not None:
                    self._motors.command(ZERO_THRUST, self._t_ns)
        state = self._state
        step = self._model.step
        motors = self._motors
        cur: tuple[float, float] | None = None
        if self._current is not None:
            cur = self._current_m_s = self._current.velocity(
                self._t_ns / NS_PER_S, float(state[0]), float(state[1])
            )
        slope: tuple[float, float] | None = None
        if self._waves is not None:
            x0, y0 = float(state[0]), float(state[1])
            slope = self._wave_slope = self._waves.slope(x0, y0)
        if motors is None:
            wrench = self._wrench = self._mixer.forward(self._thrusts)
            for _ in range(n):
                state = step(state, wrench, dt_s, cur, slope)
        else:
            forward = self._mixer.forward
            t0, span_ns = self._t_ns, end_ns - self._t_ns
            for i in range(n):
                thrusts = motors.step(t0 + i * span_ns // n, dt_s)
                state = step(state, forward(thrusts), dt_s, cur, slope)
            self._wrench = forward(motors.thrusts_n)
        if self._waves is not None:
            self._waves.step(n * dt_s, x0, y0)
        # A finite sum means every component is finite (only an overflow, which the
        # full check settles, gives a false alarm): cheaper than isfinite on each.
        if not math.isfinite(state.sum()) and not np.all(np.isfinite(state)):
            raise NonFiniteStateError(
                f'plant state became non-finite at t = {end_ns / NS_PER_S:.3f} s: {state}'
            )
        self._state = state
        self._t_ns = end_ns
        return timed_out
