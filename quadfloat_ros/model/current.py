# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The water's velocity in ``odom``: a steady current, a slowly varying part, a pipe profile.

The model (a Gauss-Markov gust on a fixed grid, the 1/n power-law profile of the pipe)
and its limits are in docs/model.md, Water current; how it acts on the hull is in
:mod:`~quadfloat_ros.model.dynamics`.  The recursion and the profile are ours (a few
lines); the normal draws are numpy's ``Generator``.  No rclpy.
"""

from __future__ import annotations

import math

import numpy as np

from quadfloat_ros.model.errors import CurrentError
from quadfloat_ros.params import EnvironmentParams

__all__ = ['GUST_STEP_S', 'CurrentError', 'WaterCurrent', 'water_current']

#: Grid of the slowly varying part, s (the paper's 100 Hz control tick; the schema's
#: smallest time constant, 0.1 s, is ten of them).
GUST_STEP_S = 0.01


class WaterCurrent:
    """The current field of one environment (stateful only in its noise sequence).

    :param params: the ``environment`` section.
    """

    def __init__(self, params: EnvironmentParams) -> None:
        self._params = params
        u, chi = params.current_speed_m_s, params.current_direction_rad
        self.steady_m_s: tuple[float, float] = (u * math.cos(chi), u * math.sin(chi))
        self._std = params.current_gust_std_m_s
        self._a = math.exp(-GUST_STEP_S / params.current_time_constant_s)
        self._b = self._std * math.sqrt(1.0 - self._a * self._a)
        self._rng = np.random.default_rng(params.current_seed)
        self._k = 0
        self._gust: tuple[float, float] = (0.0, 0.0)
        if self._std > 0.0:  # a stationary start: g_0 ~ N(0, std^2)
            gx, gy = self._rng.normal(0.0, self._std, 2).tolist()
            self._gust = (gx, gy)
        self.pipe = params.geometry == 'pipe'
        radius = 0.5 * params.pipe_diameter_m
        self._half_width_m = math.sqrt(
            max(0.0, radius**2 - (radius - params.pipe_water_depth_m) ** 2)
        )
        self._axis_y_m = params.pipe_centre_y_m
        self._inv_n = 1.0 / params.current_profile_exponent

    @property
    def params(self) -> EnvironmentParams:
        """The configuration this field was built from."""
        return self._params

    def profile(self, y_m: float) -> float:
        """Return the factor ``f(y)`` on the current at odom ``y`` (1 in the pool).

        :param y_m: odom y, m.
        :return: ``(d / b)^(1/n)`` in the pipe (0 at or beyond the waterline's walls).
        """
        if not self.pipe:
            return 1.0
        d = self._half_width_m - abs(y_m - self._axis_y_m)
        if d <= 0.0:
            return 0.0
        return float((d / self._half_width_m) ** self._inv_n)

    def gust(self, t_s: float) -> tuple[float, float]:
        """Return the slowly varying part ``g(t)`` (odom x, y), m/s.

        :param t_s: time, s (>= 0, never before the last query's grid point).
        :return: the Gauss-Markov value of the grid point at or before ``t_s``.
        :raises CurrentError: on a negative, non-finite or backward time.
        """
        if not (t_s >= 0.0 and math.isfinite(t_s)):
            raise CurrentError(f't_s = {t_s!r}: must be finite and >= 0')
        k = int(math.floor(t_s / GUST_STEP_S + 1e-9))
        if k < self._k:
            raise CurrentError(
                f't_s = {t_s!r}: before the last query (grid point {self._k}); '
                'the current only moves forward in time'
            )
        if self._std > 0.0:
            a, b = self._a, self._b
            gx, gy = self._gust
            normal = self._rng.standard_normal
            for _ in range(k - self._k):
                wx, wy = normal(2).tolist()
                gx = a * gx + b * wx
                gy = a * gy + b * wy
            self._gust = (gx, gy)
        self._k = k
        return self._gust

    def velocity(self, t_s: float, x_m: float, y_m: float) -> tuple[float, float]:
        """Return the water velocity at time ``t_s`` and odom position (x, y), m/s.

        :param t_s: time, s (see :meth:`gust`).
        :param x_m: odom x, m (the field does not depend on it).
        :param y_m: odom y, m.
        :return: ``(v_cx, v_cy)`` in odom.
        :raises CurrentError: on a bad time.
        """
        gx, gy = self.gust(t_s)
        f = self.profile(y_m)
        return (f * (self.steady_m_s[0] + gx), f * (self.steady_m_s[1] + gy))


def water_current(params: EnvironmentParams) -> WaterCurrent | None:
    """Return the current field of ``params``, or None in still water (the default).

    :param params: the ``environment`` section.
    :return: None when both the steady speed and the gust std are 0: then the plant
        runs the arithmetic it ran before currents existed, bit for bit.
    """
    if params.current_speed_m_s == 0.0 and params.current_gust_std_m_s == 0.0:
        return None
    return WaterCurrent(params)
