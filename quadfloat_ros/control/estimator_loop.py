# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Margins of one loop with the disturbance estimator's feed-forward in it.

With ``controller.disturbance_feedforward`` on, each loop's controller is the PI plus the
estimator's path: the estimate ``d = E_z(z) p + E_u(z) f`` of the Kalman filter
(:class:`~quadfloat_ros.control.disturbance_observer.AxisObserver`, its steady-state gain
at the pose period: the converged gain of the time-varying filter the node runs), fed by
the measured position ``p`` and the force ``f`` it is told the actuators made, and fed
forward as ``u_ff = -d / g`` (``g``: the force one unit of loop output makes at steady
tilt, ``T / K``; 1 for yaw).  With the loop plant ``P = G A`` (the motors in it) and the
PI ``C``, ``u = -(C + H E_z / g) p - (H E_u / g) f(u)``, so the loop broken at the plant
input (after the achieved wrench the estimator reads, before the motors) is::

    L = P (C + H E_z / g) / (1 + H E_u f_u / g)

``H`` is the estimate's hold over the pose period and the one tick before the controller
uses it; ``f_u`` the estimator's force per unit loop output: ``g A_e`` for
``tilt_source: model`` (its own motor model, the configured vehicle's), ``T tilt(s) A``
for ``imu`` (the hull's true tilt).  The discrete filter enters at ``z = exp(s T)``
(aliasing neglected: the crossovers are 0.07 to 4 rad/s, the pose rate's Nyquist
frequency 105 rad/s).  The closed loop's verdict is the argument principle on
``F = 1 + H E_u f_u / g + (C + H E_z / g) P`` (every part is stable but the PI's and the
plant's poles at the origin, so its zeros in the right half-plane are its winding number
round the D contour); the margins are :func:`~quadfloat_ros.control.margins.frequency_margins`
on ``L``, the existing code.  numpy / scipy (``ss2tf``); the loop algebra is ours.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
import math

import numpy as np
from scipy import signal

from quadfloat_ros.control import tuning
from quadfloat_ros.control.controllers import TiltStiffness
from quadfloat_ros.control.disturbance_observer import AxisObserver, DisturbanceObserver
from quadfloat_ros.control.margins import FREQUENCY_GRID_RAD_S, LoopMargins, frequency_margins
from quadfloat_ros.control.tuning import ActuatorModel, DesignError, LinearPlant
from quadfloat_ros.params import Config
from quadfloat_ros.sim.schedule import NS_PER_S, period_ns

__all__ = [
    'ComplexResponse',
    'EstimatorPath',
    'FilterPolynomials',
    'estimator_path',
    'filter_polynomials',
    'feedforward_margins',
    'loop_gain',
    'pose_period_s',
]

#: The loop's axis -> the estimator's axis.
_OBSERVER_AXIS = {'x': 'x', 'y': 'y', 'yaw': 'psi'}
ComplexResponse = Callable[[np.ndarray], np.ndarray]


def pose_period_s(config: Config) -> float:
    """The pose period the filter corrects at: whole control ticks per LiDAR sample (a
    33 Hz LiDAR on 100 Hz ticks: 3 ticks, 0.03 s; the 4-tick gap once a second is
    neglected)."""
    tick_s = period_ns(config.plant.control_rate_hz) / NS_PER_S
    ticks = max(1, round(config.plant.control_rate_hz / config.lidar.rate_hz))
    return ticks * tick_s


@dataclass(frozen=True)
class FilterPolynomials:
    """The filter's estimate ``d = (num_z p + num_u f) / den``, polynomials in ``z``
    (highest power first), at the step ``period_s``."""

    num_z: np.ndarray
    num_u: np.ndarray
    den: np.ndarray
    period_s: float

    def response(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(E_z, E_u)`` at ``z = exp(s T)`` for complex ``s``."""
        z = np.exp(np.asarray(s, dtype=complex) * self.period_s)
        den = np.polyval(self.den, z)
        return np.polyval(self.num_z, z) / den, np.polyval(self.num_u, z) / den


def filter_polynomials(observer: AxisObserver) -> FilterPolynomials:
    """The steady-state filter of ``observer`` as a transfer function from (position,
    force) to the corrected estimate of ``d``.

    The prior ``x_{k+1} = phi (I - K h) x_k + phi K p_k + gamma f_k`` and the estimate
    ``d_k = e_3 ((I - K h) x_k + K p_k)``: :meth:`AxisObserver.update`'s arithmetic.
    """
    h = np.array([[1.0, 0.0, 0.0]])
    gain = observer.gain.reshape(3, 1)
    correct = np.eye(3) - gain @ h
    a = observer.phi @ correct
    b = np.column_stack([observer.phi @ gain, observer.gamma])
    c = correct[2:3, :]
    d = np.array([[gain[2, 0], 0.0]])
    num_z, den = signal.ss2tf(a, b, c, d, input=0)
    num_u, _ = signal.ss2tf(a, b, c, d, input=1)
    return FilterPolynomials(num_z[0], num_u[0], den, observer.dt_s)


def _plant_at(plant: LinearPlant, s: np.ndarray) -> np.ndarray:
    return np.polyval(plant.num, s) / np.polyval(plant.den, s)


def _actuator_at(actuator: ActuatorModel | None, s: np.ndarray) -> np.ndarray:
    if actuator is None or actuator.is_ideal:
        return np.ones_like(s)
    return np.exp(-actuator.delay_s * s) / (1.0 + actuator.lag_s * s)


@dataclass(frozen=True)
class EstimatorPath:
    """One loop's estimator and feed-forward, as the configuration runs them.

    :ivar filter: the filter at the pose period.
    :ivar output_gain: ``g``, the force (N) or torque (N m) per unit loop output at
        steady tilt; the feed-forward is ``-d / g``.
    :ivar tilt_plant: for ``tilt_source: imu`` on x / y, the hull's tilt per unit loop
        output (the estimator reads ``T tilt``); None: ``g A_e``.
    :ivar thrust_n: the collective thrust ``T``.
    :ivar motors: the estimator's own motor model ``A_e`` (the configured vehicle's).
    :ivar tick_s: the control tick (the estimate acts one tick after its pose).
    """

    filter: FilterPolynomials
    output_gain: float
    tilt_plant: LinearPlant | None
    thrust_n: float
    motors: ActuatorModel
    tick_s: float

    def force_per_output(self, s: np.ndarray, actuator: ActuatorModel | None) -> np.ndarray:
        """``f_u``: the force the estimator is told of per unit loop output."""
        if self.tilt_plant is None:
            return self.output_gain * _actuator_at(self.motors, s)
        return self.thrust_n * _plant_at(self.tilt_plant, s) * _actuator_at(actuator, s)

    def hold(self, s: np.ndarray) -> np.ndarray:
        """``H``: the estimate held over the pose period, used one tick after its pose."""
        t = self.filter.period_s
        return (1.0 - np.exp(-s * t)) / (s * t) * np.exp(-s * self.tick_s)


def estimator_path(config: Config, axis: str, pade_order: int = 6) -> EstimatorPath:
    """The estimator of loop ``axis`` ('x', 'y', 'yaw') in ``config``.

    :raises DesignError: on an unknown axis or a thrust that is not > 0.
    """
    if axis not in _OBSERVER_AXIS:
        raise DesignError(f'axis = {axis!r}: must be one of {", ".join(tuning.LOOP_AXES)}')
    thrust = float(config.controller.base_thrust_n)
    if axis != 'yaw' and not thrust > 0.0:
        raise DesignError(f'base_thrust_n = {thrust!r}: must be > 0 to tilt a force')
    axes = DisturbanceObserver.of_vehicle(
        config.vehicle, config.disturbance_estimator, pose_period_s(config)
    ).axes
    stiffness = TiltStiffness.of_vehicle(config.vehicle)
    tilt_plant = None
    if axis == 'yaw':
        gain = 1.0
    else:
        k = stiffness.pitch_n_m_rad if axis == 'x' else stiffness.roll_n_m_rad
        gain = thrust / k
        if config.disturbance_estimator.tilt_source == 'imu':
            tilt_plant = (
                tuning.pitch_plant(config.vehicle)
                if axis == 'x'
                else tuning.roll_plant(config.vehicle)
            )
    return EstimatorPath(
        filter=filter_polynomials(axes[_OBSERVER_AXIS[axis]]),
        output_gain=gain,
        tilt_plant=tilt_plant,
        thrust_n=thrust,
        motors=tuning.vehicle_actuator(config.vehicle, pade_order),
        tick_s=period_ns(config.plant.control_rate_hz) / NS_PER_S,
    )


def _loop_parts(
    plant: LinearPlant,
    kp: float,
    ki: float,
    actuator: ActuatorModel | None,
    path: EstimatorPath,
) -> Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """``s -> (P, C + H E_z / g, 1 + H E_u f_u / g)``."""

    def parts(s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        s = np.asarray(s, dtype=complex)
        p = _plant_at(plant, s) * _actuator_at(actuator, s)
        e_z, e_u = path.filter.response(s)
        h = path.hold(s) / path.output_gain
        return p, kp + ki / s + h * e_z, 1.0 + h * e_u * path.force_per_output(s, actuator)

    return parts


def loop_gain(
    plant: LinearPlant,
    kp: float,
    ki: float,
    actuator: ActuatorModel | None,
    path: EstimatorPath,
) -> ComplexResponse:
    """``L(j w)``, the loop broken at the plant input, as a function of ``w`` (rad/s)."""
    parts = _loop_parts(plant, kp, ki, actuator, path)

    def response(omega: np.ndarray) -> np.ndarray:
        p, c, inner = parts(1j * np.asarray(omega, dtype=float))
        return p * c / inner

    return response


def _right_half_plane_zeros(
    characteristic: ComplexResponse, w: np.ndarray, small: float, large: float
) -> int:
    """Zeros of ``characteristic`` in Re s > 0: its winding number round the D contour
    (clockwise: up the imaginary axis, round the right half-plane; indented round the
    origin), for a function with no poles inside."""
    up = 1j * w[(w >= small) & (w <= large)]
    theta = np.linspace(math.pi / 2.0, -math.pi / 2.0, 4001)
    contour = np.concatenate(
        [
            up,
            large * np.exp(1j * theta),
            np.conj(up[::-1]),
            small * np.exp(-1j * theta),
        ]
    )
    values = characteristic(contour)
    turns = np.sum(np.angle(np.roll(values, -1) / values)) / (2.0 * math.pi)
    return int(round(-turns))


def feedforward_margins(
    plant: LinearPlant,
    kp: float,
    ki: float,
    actuator: ActuatorModel | None,
    path: EstimatorPath,
    w: np.ndarray | None = None,
) -> LoopMargins:
    """GM, PM, delay and disk margins and Ms of the PI loop with the estimator's
    feed-forward, broken at the plant input.

    :param plant: the loop plant (:func:`~quadfloat_ros.control.tuning.loop_plant`).
    :param kp, ki: the PI's gains.
    :param actuator: the plant's motor model (exact delay); None: ideal.
    :param path: the estimator (:func:`estimator_path`).
    :param w: frequency grid, default :data:`FREQUENCY_GRID_RAD_S`.
    """
    w = FREQUENCY_GRID_RAD_S if w is None else np.asarray(w, dtype=float)
    parts = _loop_parts(plant, kp, ki, actuator, path)
    response = loop_gain(plant, kp, ki, actuator, path)

    def characteristic(s: np.ndarray) -> np.ndarray:
        p, c, inner = parts(s)
        return inner + c * p

    zeros = _right_half_plane_zeros(characteristic, w, small=float(w[0]), large=float(w[-1]))
    return frequency_margins(response, w, stable=zeros == 0)
