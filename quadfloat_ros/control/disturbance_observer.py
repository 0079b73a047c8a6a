# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Estimate the external force on x, y and the torque on psi: an augmented-state Kalman filter.

Per axis the state ``[p, v, d]`` follows ``M v' = u - D v + d`` with ``u`` the achieved
actuator force (after the motors' lag, from the mixer's model), ``d`` the unknown
disturbance as a random walk, ``p`` measured.  Using the *achieved* wrench keeps the
0.185 s actuator lag out of the estimator; see docs/disturbances.md for the choice
against a disturbance observer and an extended state observer.  The steady-state gain
comes from scipy's discrete Riccati solver; the filter is ours.

:class:`DisturbanceEstimator` is the filter on the control tick, what the
``disturbance_estimator`` node and the pure closed loop run: the mixer's achieved wrench
goes through the motors' delay and lag (:class:`~quadfloat_ros.model.actuator.MotorDynamics`,
the plant's own model), each tick predicts with it, each LiDAR pose corrects; the
covariance is propagated (LiDAR poses come every 3 or 4 ticks).  No rclpy.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np
from scipy.linalg import expm, solve_discrete_are

from quadfloat_ros.control.errors import ObserverInputError
from quadfloat_ros.model.actuator import MotorDynamics
from quadfloat_ros.model.geometry import rotation_matrix, wrap_angle
from quadfloat_ros.model.plant_constants import plant_coefficients
from quadfloat_ros.params import (
    Config,
    DisturbanceEstimatorParams,
    PlantParams,
    VehicleParams,
    estimator_runs,
)
from quadfloat_ros.sim.schedule import NS_PER_S, period_ns

__all__ = [
    'AXES',
    'AxisObserver',
    'AxisTuning',
    'DisturbanceEstimate',
    'DisturbanceEstimator',
    'DisturbanceObserver',
    'estimator_enabled',
    'tunings',
]

#: The estimated axes: odom x and y (N), yaw (N m).
AXES = ('x', 'y', 'psi')


def _finite(name: str, value: float) -> float:
    value = float(value)
    if not math.isfinite(value):
        raise ObserverInputError(f'{name} = {value!r}: must be finite')
    return value


def _positive(name: str, value: float) -> float:
    if not _finite(name, value) > 0.0:
        raise ObserverInputError(f'{name} = {value!r}: must be > 0')
    return float(value)


@dataclass(frozen=True)
class AxisTuning:
    """Noise levels that set one axis's filter (standard deviations).

    :param measurement_std: of the measured position (m) or heading (rad).
    :param acceleration_std: white process noise on the acceleration (m/s^2 or rad/s^2
        per sqrt(Hz)): what the model leaves out.
    :param disturbance_rate_std: how fast the disturbance may wander (N/s or N m/s per
        sqrt(Hz)); larger converges faster and passes more noise.
    """

    measurement_std: float
    acceleration_std: float
    disturbance_rate_std: float


class AxisObserver:
    """A steady-state Kalman filter of ``[p, v, d]`` for one axis, at a fixed step.

    :param inertia: mass (kg) or moment of inertia (kg m^2).
    :param damping: linear damping (N s/m or N m s/rad).
    :param dt_s: the step between updates.
    :param tuning: the noise levels.
    :param angular: the measurement is an angle: innovations are wrapped to [-pi, pi).
    :raises ObserverInputError: on a value that is not finite and positive.
    """

    def __init__(
        self,
        inertia: float,
        damping: float,
        dt_s: float,
        tuning: AxisTuning,
        angular: bool = False,
    ) -> None:
        m = _positive('inertia', inertia)
        dmp = _finite('damping', damping)
        if dmp < 0.0:
            raise ObserverInputError(f'damping = {damping!r}: must be >= 0')
        dt = self.dt_s = _positive('dt_s', dt_s)
        r = _positive('measurement_std', tuning.measurement_std) ** 2
        qa = _positive('acceleration_std', tuning.acceleration_std) ** 2
        qd = _positive('disturbance_rate_std', tuning.disturbance_rate_std) ** 2
        a = np.array([[0.0, 1.0, 0.0], [0.0, -dmp / m, 1.0 / m], [0.0, 0.0, 0.0]])
        b = np.array([[0.0], [1.0 / m], [0.0]])
        # Zero-order hold of u and Van Loan's discretisation of the process noise.
        zoh = expm(np.block([[a, b], [np.zeros((1, 4))]]) * dt)
        self.phi, self.gamma = zoh[:3, :3], zoh[:3, 3]
        qc = np.diag([0.0, qa, qd])
        van_loan = expm(np.block([[-a, qc], [np.zeros((3, 3)), a.T]]) * dt)
        self.q = self.phi @ van_loan[:3, 3:]
        self.q = 0.5 * (self.q + self.q.T)
        h = np.array([[1.0, 0.0, 0.0]])
        p_prior = solve_discrete_are(self.phi.T, h.T, self.q, np.array([[r]]))
        self.gain = (p_prior @ h.T / (h @ p_prior @ h.T + r)).ravel()
        self.covariance = p_prior - np.outer(self.gain, h @ p_prior)
        self.angular = angular
        self.state = np.zeros(3)
        #: The covariance of :attr:`state` for :meth:`predict` and :meth:`correct`
        #: (the steady-state one to start with).
        self.p = self.covariance.copy()
        self._r = r
        self._started = False

    def reset(self, position: float) -> None:
        """Start again at rest at ``position`` with no disturbance."""
        self.state = np.array([_finite('position', position), 0.0, 0.0])
        self._started = True

    def update(self, position: float, force: float) -> np.ndarray:
        """One step: predict with the force held over the last step, correct with the
        new position.  The first call starts at that position.

        :return: the state ``[p, v, d]`` (a copy).
        """
        z = _finite('position', position)
        u = _finite('force', force)
        if not self._started:
            self.reset(z)
            return self.state.copy()
        pred = self.phi @ self.state + self.gamma * u
        innovation = z - pred[0]
        if self.angular:
            innovation = wrap_angle(innovation)
        self.state = pred + self.gain * innovation
        if self.angular:
            self.state[0] = wrap_angle(self.state[0])
        return self.state.copy()

    @property
    def started(self) -> bool:
        """Whether a first position has set the state."""
        return self._started

    def predict(self, force: float) -> None:
        """Advance one step with ``force`` held over it (state and covariance)."""
        u = _finite('force', force)
        self.state = self.phi @ self.state + self.gamma * u
        if self.angular:
            self.state[0] = wrap_angle(self.state[0])
        self.p = self.phi @ self.p @ self.phi.T + self.q

    def correct(self, position: float) -> None:
        """Correct with a measured position (the Kalman update with the propagated
        covariance); the first call starts at that position."""
        z = _finite('position', position)
        if not self._started:
            self.reset(z)
            return
        innovation = z - self.state[0]
        if self.angular:
            innovation = wrap_angle(innovation)
        p = self.p
        gain = p[:, 0] / (p[0, 0] + self._r)
        self.state = self.state + gain * innovation
        if self.angular:
            self.state[0] = wrap_angle(self.state[0])
        self.p = p - np.outer(gain, p[0, :])

    @property
    def measurement_variance(self) -> float:
        """The measurement's variance (m^2 or rad^2) the corrections weigh."""
        return self._r

    @property
    def disturbance_std(self) -> float:
        """The filter's steady-state standard deviation of ``d``."""
        return float(math.sqrt(self.covariance[2, 2]))

    def settling_time_s(self, fraction: float = 0.02) -> float:
        """Time for the slowest error mode to fall to ``fraction`` of its start."""
        h = np.array([[1.0, 0.0, 0.0]])
        closed = (np.eye(3) - np.outer(self.gain, h)) @ self.phi
        rho = float(max(abs(np.linalg.eigvals(closed))))
        return self.dt_s * math.log(fraction) / math.log(rho)


@dataclass(frozen=True)
class DisturbanceEstimate:
    """External force in odom (N), yaw torque (N m), and their standard deviations."""

    force_x_n: float
    force_y_n: float
    torque_z_n_m: float
    std_force_n: tuple[float, float]
    std_torque_n_m: float


class DisturbanceObserver:
    """The three axes together: turns the achieved wrench and the attitude into the
    force on each axis, feeds each filter.

    :param mass_kg, inertia_zz_kg_m2: rigid-body values.
    :param damping_x, damping_y, damping_psi: linear damping of the planar axes.
    :param dt_s: the control step.
    :param translation, rotation: tunings of x/y and of psi.
    """

    def __init__(
        self,
        mass_kg: float,
        inertia_zz_kg_m2: float,
        damping_x: float,
        damping_y: float,
        damping_psi: float,
        dt_s: float,
        translation: AxisTuning,
        rotation: AxisTuning,
    ) -> None:
        self.axes = {
            'x': AxisObserver(mass_kg, damping_x, dt_s, translation),
            'y': AxisObserver(mass_kg, damping_y, dt_s, translation),
            'psi': AxisObserver(inertia_zz_kg_m2, damping_psi, dt_s, rotation, angular=True),
        }

    @classmethod
    def of_vehicle(
        cls, vehicle: VehicleParams, params: DisturbanceEstimatorParams, dt_s: float
    ) -> DisturbanceObserver:
        """The three filters of a vehicle (mass, yaw inertia, linear damping) with the
        ``disturbance_estimator`` tunings, at the step ``dt_s``."""
        translation, rotation = tunings(params)
        return cls(
            vehicle.mass_kg,
            vehicle.inertia_zz_kg_m2,
            vehicle.damping_linear[0],
            vehicle.damping_linear[1],
            vehicle.damping_linear[5],
            dt_s,
            translation,
            rotation,
        )

    @staticmethod
    def planar_force(thrust_n: float, phi: float, theta: float, psi: float) -> tuple[float, float]:
        """The odom x, y components of the thrust ``R [0, 0, T]``."""
        r = rotation_matrix(phi, theta, psi)
        return float(r[0, 2] * thrust_n), float(r[1, 2] * thrust_n)

    def update(
        self,
        x_m: float,
        y_m: float,
        psi_rad: float,
        thrust_n: float,
        torque_z_n_m: float,
        phi_rad: float,
        theta_rad: float,
    ) -> DisturbanceEstimate:
        """One control step: the measured pose, the achieved wrench held over the last
        step, the attitude it was applied at.

        :raises ObserverInputError: naming the first non-finite input.
        """
        for name, value in (
            ('phi_rad', phi_rad),
            ('theta_rad', theta_rad),
            ('thrust_n', thrust_n),
        ):
            _finite(name, value)
        fx, fy = self.planar_force(thrust_n, phi_rad, theta_rad, psi_rad)
        dx = self.axes['x'].update(x_m, fx)[2]
        dy = self.axes['y'].update(y_m, fy)[2]
        dpsi = self.axes['psi'].update(psi_rad, torque_z_n_m)[2]
        return DisturbanceEstimate(
            float(dx),
            float(dy),
            float(dpsi),
            (self.axes['x'].disturbance_std, self.axes['y'].disturbance_std),
            self.axes['psi'].disturbance_std,
        )


def estimator_enabled(config: Config) -> bool:
    """Whether the estimator runs: ``disturbance_estimator.enabled`` or the controller's
    ``disturbance_feedforward`` (which needs it)."""
    return estimator_runs(config.disturbance_estimator, config.controller)


def tunings(params: DisturbanceEstimatorParams) -> tuple[AxisTuning, AxisTuning]:
    """The x/y and the yaw tunings of the ``disturbance_estimator`` section."""
    return (
        AxisTuning(params.position_std_m, params.acceleration_std_m_s2, params.force_rate_std_n_s),
        AxisTuning(
            params.heading_std_rad,
            params.angular_acceleration_std_rad_s2,
            params.torque_rate_std_n_m_s,
        ),
    )


class DisturbanceEstimator:
    """The disturbance observer on the control tick, fed as the graph feeds it.

    Call :meth:`predict` once per tick with the IMU attitude of the tick and the
    mixer's achieved wrench commanded at it (it advances the filter to the next tick;
    the roll and pitch that tilt the thrust are the IMU's or, ``tilt_source`` model,
    the steady tilt ``asin(tau / K)`` of the lagged torques),
    and :meth:`correct` with each LiDAR pose (stamped on a tick the filter has reached):
    the estimate stamped with the pose is what the controller feeds forward from the
    next tick on (docs/disturbances.md, "Timing").

    :param vehicle: mass, inertia, damping, motors.
    :param plant: the control and physics rates.
    :param params: the noise levels.
    """

    def __init__(
        self, vehicle: VehicleParams, plant: PlantParams, params: DisturbanceEstimatorParams
    ) -> None:
        v, p = vehicle, plant
        self.tick_ns = period_ns(p.control_rate_hz)
        self.observer = DisturbanceObserver.of_vehicle(v, params, self.tick_ns / NS_PER_S)
        motors = MotorDynamics(v.motor_time_constant_s, v.motor_delay_s, (0.0,) * 4)
        # The wrench is linear in the thrusts, so the motors' delay and lag act on it
        # as on each thrust; stepped as the plant steps them (its RK4 sub-steps).
        self._motors = None if motors.is_ideal else motors
        self._substeps = max(1, int(round(p.physics_rate_hz / p.control_rate_hz)))
        # The model's tilt: the hull's restoring stiffness rho g nabla GM (N m/rad).
        c = plant_coefficients(v)
        self._stiffness = (float(c.kt), float(c.kl)) if params.tilt_source == 'model' else None
        #: The filter's time: None before the first position, then the next tick to
        #: predict over (or the pose to correct with).
        self.t_ns: int | None = None

    @classmethod
    def from_config(cls, config: Config) -> DisturbanceEstimator:
        """The estimator of a whole configuration."""
        return cls(config.vehicle, config.plant, config.disturbance_estimator)

    def predict(
        self, t_ns: int, attitude: tuple[float, float, float], achieved: tuple[float, ...]
    ) -> None:
        """Advance over the tick ``[t_ns, t_ns + tick)`` with the wrench commanded at ``t_ns``.

        Before the first :meth:`correct` nothing happens (the filter starts at a pose).

        :param t_ns: the tick (the filter's time: the pose's, then each tick after).
        :param attitude: (roll, pitch, yaw) of the IMU sample ``t_ns``.
        :param achieved: (T_tot, tau_phi, tau_theta, tau_psi) of the mixer for ``t_ns``.
        :raises ObserverInputError: on a tick other than the filter's or a non-finite input.
        """
        if self.t_ns is None:
            return
        if t_ns != self.t_ns:
            raise ObserverInputError(
                f't_ns = {t_ns}: the filter is at {self.t_ns} (one predict per tick, in order)'
            )
        phi, theta, psi = (_finite(n, a) for n, a in zip(('phi', 'theta', 'psi'), attitude))
        wrench = [_finite('achieved', a) for a in achieved]
        if self._motors is None:
            thrust, tau_phi, tau_theta, tau_z = wrench
        else:
            self._motors.command(wrench, t_ns)
            n, h = self._substeps, self.tick_ns / NS_PER_S / self._substeps
            acting = [self._motors.step(t_ns + i * self.tick_ns // n, h) for i in range(n)]
            thrust, tau_phi, tau_theta, tau_z = (sum(a[j] for a in acting) / n for j in range(4))
        if self._stiffness is not None:
            # The tilt at which the restoring moment K sin(tilt) holds the torque.
            k_phi, k_theta = self._stiffness
            phi = math.asin(min(max(tau_phi / k_phi, -1.0), 1.0))
            theta = math.asin(min(max(tau_theta / k_theta, -1.0), 1.0))
        fx, fy = self.observer.planar_force(thrust, phi, theta, psi)
        axes = self.observer.axes
        axes['x'].predict(fx)
        axes['y'].predict(fy)
        axes['psi'].predict(tau_z)
        self.t_ns = t_ns + self.tick_ns

    def correct(
        self, t_ns: int, position: tuple[float, float] | None, yaw_rad: float
    ) -> DisturbanceEstimate:
        """Correct with the LiDAR pose stamped ``t_ns`` and the IMU yaw of that tick.

        :param position: the driver's (x, y), None when it measured none (then x and y
            only predict).
        :return: the estimate at ``t_ns`` (zero before the first position).
        :raises ObserverInputError: on a pose of a tick the filter is not at.
        """
        if self.t_ns is None:
            if position is None:
                return self.estimate()  # not started: nothing known yet (zero)
            self.t_ns = t_ns
        elif t_ns != self.t_ns:
            raise ObserverInputError(f'pose stamped {t_ns}: the filter is at {self.t_ns}')
        axes = self.observer.axes
        if position is not None:
            axes['x'].correct(position[0])
            axes['y'].correct(position[1])
        axes['psi'].correct(yaw_rad)
        return self.estimate()

    def estimate(self) -> DisturbanceEstimate:
        """The current estimate and its standard deviations."""
        ax = self.observer.axes
        return DisturbanceEstimate(
            float(ax['x'].state[2]),
            float(ax['y'].state[2]),
            float(ax['psi'].state[2]),
            (float(math.sqrt(ax['x'].p[2, 2])), float(math.sqrt(ax['y'].p[2, 2]))),
            float(math.sqrt(ax['psi'].p[2, 2])),
        )
