# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The disturbance estimator of N vehicles at once, for the batched closed loop.

:class:`BatchDisturbanceEstimator` is
:class:`~quadfloat_ros.control.disturbance_observer.DisturbanceEstimator` over rows: each
vehicle's three filters (its own mass, inertia, damping and motors: the matrices of its
own :class:`~quadfloat_ros.control.disturbance_observer.AxisObserver`, stacked), the
same predict and correct in the same order, so that vehicle ``i`` gets its scalar
estimator's estimate to rounding.  Ours: the vectorisation only.  No rclpy.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from quadfloat_ros.control.batch import wrap_angles
from quadfloat_ros.control.disturbance_observer import AXES, AxisObserver, DisturbanceObserver
from quadfloat_ros.model.actuator import BatchMotorDynamics
from quadfloat_ros.model.plant_constants import plant_coefficients
from quadfloat_ros.params import DisturbanceEstimatorParams, PlantParams, VehicleParams
from quadfloat_ros.sim.batch_sensors import rotation_rows
from quadfloat_ros.sim.schedule import NS_PER_S, period_ns

__all__ = ['BatchDisturbanceEstimator']

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]


class _Axis:
    """One axis's filters of every vehicle: state (N, 3), covariance (N, 3, 3)."""

    def __init__(self, observers: Sequence[AxisObserver], angular: bool) -> None:
        self.phi = np.array([o.phi for o in observers])
        self.gamma = np.array([o.gamma for o in observers])
        self.q = np.array([o.q for o in observers])
        self.r = np.array([o.measurement_variance for o in observers])
        self.p = np.array([o.covariance for o in observers])
        self.state = np.zeros((len(observers), 3))
        self.angular = angular

    def predict(self, force: FloatArray, rows: BoolArray) -> None:
        """:meth:`AxisObserver.predict` of the vehicles in ``rows``."""
        state = np.einsum('nij,nj->ni', self.phi, self.state) + self.gamma * force[:, None]
        if self.angular:
            state[:, 0] = wrap_angles(state[:, 0])
        p = self.phi @ self.p @ self.phi.transpose(0, 2, 1) + self.q
        self.state = np.where(rows[:, None], state, self.state)
        self.p = np.where(rows[:, None, None], p, self.p)

    def correct(self, measured: FloatArray, rows: BoolArray) -> None:
        """:meth:`AxisObserver.correct` of the (started) vehicles in ``rows``."""
        innovation = measured - self.state[:, 0]
        if self.angular:
            innovation = wrap_angles(innovation)
        p = self.p
        gain = p[:, :, 0] / (p[:, 0, 0] + self.r)[:, None]
        state = self.state + gain * innovation[:, None]
        if self.angular:
            state[:, 0] = wrap_angles(state[:, 0])
        self.state = np.where(rows[:, None], state, self.state)
        self.p = np.where(rows[:, None, None], p - gain[:, :, None] * p[:, None, 0, :], p)

    def reset(self, position: FloatArray, rows: BoolArray) -> None:
        """:meth:`AxisObserver.reset` of the vehicles in ``rows``."""
        start = np.zeros_like(self.state)
        start[:, 0] = position
        self.state = np.where(rows[:, None], start, self.state)


class BatchDisturbanceEstimator:
    """Each vehicle's disturbance estimator on the control tick (the fleet shares the
    tick and the LiDAR schedule, each vehicle starts at its first position).

    :param vehicles: one vehicle section per vehicle.
    :param plant: the control and physics rates.
    :param params: the noise levels (shared).
    """

    def __init__(
        self,
        vehicles: Sequence[VehicleParams],
        plant: PlantParams,
        params: DisturbanceEstimatorParams,
    ) -> None:
        self.tick_ns = period_ns(plant.control_rate_hz)
        dt = self.tick_ns / NS_PER_S
        observers = [DisturbanceObserver.of_vehicle(v, params, dt).axes for v in vehicles]
        self._axes = {a: _Axis([o[a] for o in observers], a == 'psi') for a in AXES}
        self._substeps = max(1, int(round(plant.physics_rate_hz / plant.control_rate_hz)))
        ideal = all(v.motor_time_constant_s == 0.0 and v.motor_delay_s == 0.0 for v in vehicles)
        self._motors = (
            None if ideal else BatchMotorDynamics.from_vehicles(vehicles, dt / self._substeps)
        )
        cs = [plant_coefficients(v) for v in vehicles]
        self._stiffness = (
            (np.array([float(c.kt) for c in cs]), np.array([float(c.kl) for c in cs]))
            if params.tilt_source == 'model'
            else None
        )
        #: Which vehicles have had a first position (their filters run from then on).
        self.started = np.zeros(len(vehicles), dtype=bool)

    def predict(
        self, attitude: tuple[FloatArray, FloatArray, FloatArray], achieved: FloatArray
    ) -> None:
        """Advance every started vehicle over the tick with its achieved wrench (N, 4)
        and IMU attitude (:meth:`DisturbanceEstimator.predict`)."""
        phi, theta, psi = attitude
        if self._motors is None:
            wrench = achieved
        else:
            acting = [self._motors.step(achieved) for _ in range(self._substeps)]
            total = acting[0]
            for a in acting[1:]:
                total = total + a
            wrench = total / self._substeps
        thrust, tau_phi, tau_theta, tau_z = wrench.T
        if self._stiffness is not None:
            k_phi, k_theta = self._stiffness
            phi = np.arcsin(np.minimum(np.maximum(tau_phi / k_phi, -1.0), 1.0))
            theta = np.arcsin(np.minimum(np.maximum(tau_theta / k_theta, -1.0), 1.0))
        r = rotation_rows(phi, theta, psi)
        rows = self.started
        self._axes['x'].predict(r[2] * thrust, rows)
        self._axes['y'].predict(r[5] * thrust, rows)
        self._axes['psi'].predict(tau_z, rows)

    def correct(
        self, x_m: FloatArray, y_m: FloatArray, valid: BoolArray, yaw_rad: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Correct with each vehicle's LiDAR pose (where ``valid``) and IMU yaw of a
        LiDAR tick (:meth:`DisturbanceEstimator.correct`).

        :return: the estimates: odom force x, y (N), yaw torque (N m), zero before a
            vehicle's first position.
        """
        first = valid & ~self.started
        ax, ay, apsi = self._axes['x'], self._axes['y'], self._axes['psi']
        old = self.started
        update = valid & old
        ax.correct(x_m, update)
        ay.correct(y_m, update)
        apsi.correct(yaw_rad, old)
        ax.reset(x_m, first)
        ay.reset(y_m, first)
        apsi.reset(yaw_rad, first)
        self.started = old | first
        return ax.state[:, 2].copy(), ay.state[:, 2].copy(), apsi.state[:, 2].copy()
