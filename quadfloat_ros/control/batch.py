# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The controller's answer to an IMU sample for N vehicles at once (numpy, one row each).

:class:`BatchControlLoop` is :class:`~quadfloat_ros.control.controllers.ControlLoop`
vectorised for :mod:`~quadfloat_ros.sim.batch`, the same arithmetic in the same order, so
vehicle ``i`` gets, to rounding, the scalar loop's command; one setpoint and one set of
gains for the fleet.  Ours: the vectorisation only (the rules are the scalar module's).
No rclpy.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from quadfloat_ros.control.controllers import ACHIEVED_TOLERANCE_FRACTION, PIGains, pi_gains
from quadfloat_ros.control.errors import ControlError
from quadfloat_ros.params import ControllerParams
from quadfloat_ros.sim.schedule import NS_PER_S

__all__ = ['BatchControlLoop', 'BatchPIState', 'batch_pi_step', 'wrap_angles']

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

_TWO_PI = 2.0 * math.pi


def wrap_angles(angles: FloatArray) -> FloatArray:
    """:func:`~quadfloat_ros.model.geometry.wrap_angle` of each element, to (-pi, pi].

    ``a - 2 pi round(a / 2 pi)`` is ``math.remainder(a, 2 pi)`` exactly for |a| <= pi
    (the case of every step of a run: the angles come wrapped) and to rounding beyond.

    :param angles: any finite angles in rad.
    :return: a new array.
    """
    wrapped = angles - _TWO_PI * np.round(angles / _TWO_PI)
    return np.where(wrapped <= -math.pi, math.pi, wrapped)


class BatchPIState:
    """Integral terms and last outputs of one PI loop for N vehicles (arrays (N,))."""

    def __init__(self, n: int) -> None:
        self.integral: FloatArray = np.zeros(n)
        self.last_output: FloatArray = np.zeros(n)


def batch_pi_step(
    gains: PIGains,
    state: BatchPIState,
    error: FloatArray,
    dt: float,
    achieved: FloatArray | None,
    feedforward: FloatArray | None = None,
) -> FloatArray:
    """:func:`~quadfloat_ros.control.controllers.pi_step` for N vehicles; updates ``state``.

    :param gains: the loop's gains (common).
    :param state: the loop's state, advanced in place.
    :param error: setpoint minus measurement, (N,).
    :param dt: time since the previous step, s (> 0).
    :param achieved: what the mixer delivered for the previous outputs (N,), or None.
    :param feedforward: added to the requests (N,), or None (the arithmetic of a loop
        without one).
    :return: the saturated outputs (N,).
    """
    limit = gains.limit
    request = gains.kp * error + state.integral
    if feedforward is not None:
        request = request + feedforward
    output = np.minimum(np.maximum(request, -limit), limit)
    limited_high = request > limit
    limited_low = request < -limit
    if achieved is not None:
        tolerance = ACHIEVED_TOLERANCE_FRACTION * limit
        limited_high |= achieved < state.last_output - tolerance
        limited_low |= achieved > state.last_output + tolerance
    increment = gains.ki * error * dt
    frozen = ((increment > 0.0) & limited_high) | ((increment < 0.0) & limited_low)
    increment[frozen] = 0.0
    state.integral = np.minimum(np.maximum(state.integral + increment, -limit), limit)
    state.last_output = output
    return output


class BatchControlLoop:
    """:class:`~quadfloat_ros.control.controllers.ControlLoop` for N vehicles.

    :param params: validated controller section (gains shared by the fleet).
    :param n: number of vehicles.
    :param stiffness: each vehicle's roll and pitch tilt stiffness (N m/rad, (N,) each),
        which turns a force estimate into the x and y loops' feed-forward; needed with
        ``disturbance_feedforward`` on.
    :raises ControlError: with the feed-forward on and no stiffness.
    """

    def __init__(
        self,
        params: ControllerParams,
        n: int,
        stiffness: tuple[FloatArray, FloatArray] | None = None,
    ) -> None:
        if params.disturbance_feedforward and stiffness is None:
            raise ControlError(
                'controller.disturbance_feedforward = true: this BatchControlLoop has no '
                'tilt stiffness to turn a force into a torque'
            )
        self._params = params
        self._stiffness = stiffness
        # The newest disturbance estimates (odom force x, y, yaw torque) and their stamp,
        # and the ones before them (the loop feeds forward the newest stamped before
        # the sample, as ControlLoop.estimate_before).
        self._estimates: list[tuple[int, FloatArray, FloatArray, FloatArray]] = []
        self._gains = pi_gains(params)
        self._x, self._y, self._yaw = BatchPIState(n), BatchPIState(n), BatchPIState(n)
        self._last_t_ns: int | None = None
        # The newest measured LiDAR position of each vehicle and its stamp.
        self._pose_x = np.zeros(n)
        self._pose_y = np.zeros(n)
        self._pose_ns = np.zeros(n, dtype=np.int64)
        self._has_pose = np.zeros(n, dtype=bool)

    def add_poses(self, stamp_ns: int, x_m: FloatArray, y_m: FloatArray, valid: BoolArray) -> None:
        """Add the LiDAR positions sampled at ``stamp_ns`` of the vehicles where ``valid``.

        :param stamp_ns: the LiDAR sample's stamp (used from the next sample on).
        :param x_m: x in odom, (N,).
        :param y_m: y in odom, (N,).
        :param valid: which vehicles' driver produced a position.
        """
        self._pose_x = np.where(valid, x_m, self._pose_x)
        self._pose_y = np.where(valid, y_m, self._pose_y)
        self._pose_ns = np.where(valid, stamp_ns, self._pose_ns)
        self._has_pose |= valid

    def add_estimates(
        self, stamp_ns: int, force_x_n: FloatArray, force_y_n: FloatArray, torque_z_n_m: FloatArray
    ) -> None:
        """Add every vehicle's disturbance estimate made at ``stamp_ns`` (odom)."""
        self._estimates = [*self._estimates[-1:], (stamp_ns, force_x_n, force_y_n, torque_z_n_m)]

    def _feedforward(
        self, t_ns: int, yaw_rad: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray] | None:
        """:func:`~quadfloat_ros.control.controllers.feedforward_outputs` of the newest
        estimates stamped before ``t_ns``, row by row (None: off or none yet)."""
        params = self._params
        if not params.disturbance_feedforward or self._stiffness is None:
            return None
        before = [e for e in self._estimates if e[0] < t_ns]
        if not before or params.base_thrust_n <= 0.0:
            return None
        _, fx, fy, tz = before[-1]
        thrust = params.base_thrust_n
        c, s = np.cos(yaw_rad), np.sin(yaw_rad)
        body_x, body_y = c * fx + s * fy, -s * fx + c * fy
        roll, pitch = self._stiffness
        return -pitch * body_x / thrust, -roll * body_y / thrust, -tz

    def step(
        self,
        t_ns: int,
        setpoint: tuple[float, float, float],
        yaw_rad: FloatArray,
        achieved: FloatArray | None,
    ) -> tuple[FloatArray, BoolArray]:
        """Answer the IMU samples stamped ``t_ns``.

        Positions added with :meth:`add_poses` at ``t_ns`` itself are not used (the
        VL53L0X answer comes one tick late), as in the scalar loop.

        :param t_ns: the samples' stamp, after the last answered one.
        :param setpoint: (x_d, y_d, psi_d) in force at ``t_ns``.
        :param yaw_rad: the yaw of each vehicle's sample, (N,).
        :param achieved: the mixer's achieved wrenches (N, 4) for the previous answer,
            or None.
        :return: the commands (N, 4) and which vehicles had a stale position.
        """
        params = self._params
        last = self._last_t_ns
        dt_ns = t_ns - last if last is not None else int(NS_PER_S / params.rate_hz)
        dt = dt_ns / NS_PER_S
        stale = ~self._has_pose | ((t_ns - self._pose_ns) / NS_PER_S > params.sensor_timeout_s)
        x_d, y_d, psi_d = setpoint
        x = np.where(stale, x_d, self._pose_x)
        y = np.where(stale, y_d, self._pose_y)
        # tracking_errors: world error rotated by -psi, yaw error wrapped.
        ex_w, ey_w = x_d - x, y_d - y
        c, s = np.cos(yaw_rad), np.sin(yaw_rad)
        ex = c * ex_w + s * ey_w
        ey = -s * ex_w + c * ey_w
        epsi = wrap_angles(psi_d - yaw_rad)
        got_x = got_y = got_yaw = None
        if achieved is not None:
            got_x, got_y, got_yaw = achieved[:, 2], -achieved[:, 1], achieved[:, 3]
        gx, gy, gyaw = self._gains
        ff = self._feedforward(t_ns, yaw_rad)
        fx, fy, fyaw = (None, None, None) if ff is None else ff
        ux = batch_pi_step(gx, self._x, ex, dt, got_x, fx)
        uy = batch_pi_step(gy, self._y, ey, dt, got_y, fy)
        upsi = batch_pi_step(gyaw, self._yaw, epsi, dt, got_yaw, fyaw)
        n = yaw_rad.shape[0]
        command = np.empty((n, 4))
        command[:, 0] = params.base_thrust_n
        # y error > 0 needs a negative roll; no position: hold the attitude level.
        command[:, 1] = np.where(stale, 0.0, -uy)
        command[:, 2] = np.where(stale, 0.0, ux)
        command[:, 3] = upsi
        self._last_t_ns = t_ns
        return command, stale
