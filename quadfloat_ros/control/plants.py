# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Linear loop plants of the floating model and the motor model in series with them.

Step 1 of the tuning method (docs/control.md, Tuning): eq. Final_model linearised about
rest, and ``exp(-delay s) / (lag s + 1)``.  Only numpy; python-control checks it in the
tests.
"""

from __future__ import annotations

import cmath
from dataclasses import dataclass
import math

import numpy as np

from quadfloat_ros.control.errors import DesignError
from quadfloat_ros.params import VehicleParams

#: Axes of the PoseController, in its order.
LOOP_AXES = ('x', 'y', 'yaw')


# --------------------------------------------------------------------------------------
# Plants
# --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class LinearPlant:
    """A SISO transfer function ``num(s) / den(s)`` (coefficients, highest power first).

    :param name: what it maps, e.g. ``'y/tau_phi'``.
    :param num: numerator coefficients.
    :param den: denominator coefficients (leading one non-zero).
    :raises DesignError: on non-finite coefficients, a zero leading denominator
        coefficient, or an improper plant.
    """

    name: str
    num: tuple[float, ...]
    den: tuple[float, ...]

    def __post_init__(self) -> None:
        num = np.trim_zeros(np.asarray(self.num, dtype=float), 'f')
        den = np.asarray(self.den, dtype=float)
        if not (np.all(np.isfinite(num)) and np.all(np.isfinite(den))):
            raise DesignError(f'plant {self.name}: coefficients must be finite')
        if den.size == 0 or den[0] == 0.0:
            raise DesignError(
                f'plant {self.name}: den = {self.den!r}: leading coefficient must be non-zero'
            )
        if num.size == 0:
            raise DesignError(
                f'plant {self.name}: num = {self.num!r}: the plant has zero '
                'gain (is base_thrust_n 0?)'
            )
        if num.size > den.size:
            raise DesignError(f'plant {self.name}: improper (more zeros than poles)')
        object.__setattr__(self, 'num', tuple(float(c) for c in num))
        object.__setattr__(self, 'den', tuple(float(c) for c in den))

    def response(self, w: np.ndarray) -> np.ndarray:
        """Frequency response G(j w).

        :param w: angular frequencies in rad/s.
        :return: complex response, same shape as ``w``.
        """
        s = 1j * np.asarray(w, dtype=float)
        return np.polyval(self.num, s) / np.polyval(self.den, s)

    def response_at(self, w: float) -> complex:
        """G(j w) at one frequency, in Python's complex arithmetic (Horner, as
        ``np.polyval``; the margins' root searches call it thousands of times).
        """
        s = 1j * w
        num = den = 0j
        for c in self.num:
            num = num * s + c
        for c in self.den:
            den = den * s + c
        return num / den

    def phase(self, w: float) -> float:
        """Unwrapped phase of G(j w) in rad, continuous in w (sum of root angles).

        :param w: angular frequency in rad/s (> 0).
        :return: the phase; a pole at the origin contributes -pi/2.
        """
        s = 1j * float(w)
        angle = sum(np.angle(s - z) for z in np.roots(self.num))
        angle -= sum(np.angle(s - p) for p in np.roots(self.den))
        if self.num[0] / self.den[0] < 0.0:
            angle += math.pi
        return float(angle)

    def negated(self, name: str | None = None) -> LinearPlant:
        """Return ``-G`` (the loop plant after a sign flip in the controller)."""
        return LinearPlant(name or f'-({self.name})', tuple(-c for c in self.num), self.den)


#: The paper's measured motor delay per loop (s), section Discussion, "Model Discussion",
#: subsection phi, theta: in the open-loop roll and pitch impulse validation the
#: experiment lags the model by "~0.18 s and ~0.19 s ... for the two angles
#: respectively, ... caused by the initial build-up of thrust from the propeller".  The
#: y loop acts through roll (0.18 s), the x loop through pitch (0.19 s); the paper gives
#: no yaw figure, and the same four motors make the yaw torque, so yaw takes the larger
#: 0.19 s.  Linear tuning models only (the plant has its own, docs/model.md).
PAPER_MOTOR_DELAY_S = {'x': 0.19, 'y': 0.18, 'yaw': 0.19}


@dataclass(frozen=True)
class ActuatorModel:
    """Motor response between the controller's torque and the torque on the hull.

    ``A(s) = exp(-delay_s s) / (lag_s s + 1)``: a transport delay in series with a
    first-order lag, for the *linear* loop models only.  :meth:`response` is exact;
    :func:`actuator_plant` is the rational model (the delay as a Pade approximant of
    ``pade_order``, kept even so that the leading coefficients stay positive).

    :param lag_s: time constant of the first-order lag (0: none).
    :param delay_s: transport delay (0: none).
    :param pade_order: order of the Pade approximant of the delay (even, 2..10).
    :raises DesignError: on negative or non-finite times or a bad order.
    """

    lag_s: float = 0.0
    delay_s: float = 0.0
    pade_order: int = 6

    def __post_init__(self) -> None:
        for name in ('lag_s', 'delay_s'):
            v = float(getattr(self, name))
            if not math.isfinite(v) or v < 0.0:
                raise DesignError(
                    f'actuator {name} = {getattr(self, name)!r}: must be finite and >= 0'
                )
        if (
            not isinstance(self.pade_order, int)
            or self.pade_order % 2
            or not 2 <= self.pade_order <= 10
        ):
            raise DesignError(
                f'actuator pade_order = {self.pade_order!r}: must be an even integer in 2..10'
            )

    @property
    def is_ideal(self) -> bool:
        """True when the motors act at once (no lag, no delay)."""
        return self.lag_s == 0.0 and self.delay_s == 0.0

    def response(self, w: np.ndarray) -> np.ndarray:
        """Exact frequency response ``exp(-j w delay) / (1 + j w lag)``."""
        w = np.asarray(w, dtype=float)
        return np.exp(-1j * w * self.delay_s) / (1.0 + 1j * w * self.lag_s)

    def response_at(self, w: float) -> complex:
        """:meth:`response` at one frequency, in Python's complex arithmetic."""
        return cmath.exp(-1j * w * self.delay_s) / (1.0 + 1j * w * self.lag_s)

    def describe(self) -> str:
        """E.g. ``'delay 0.18 s'``, ``'lag 0.1 s + delay 0.18 s'`` or ``'none'``."""
        parts = []
        if self.lag_s:
            parts.append(f'lag {self.lag_s:g} s')
        if self.delay_s:
            parts.append(f'delay {self.delay_s:g} s')
        return ' + '.join(parts) or 'none'


def pade_coefficients(delay_s: float, order: int) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Pade approximant of ``exp(-delay_s s)``: ``(num, den)``, highest power first.

    ``den_k = (2n - k)! n! / ((2n)! k! (n - k)!) (delay s)^k`` and ``num_k`` the same with
    ``(-delay s)^k`` (the classical diagonal approximant; python-control's ``pade``).

    :param delay_s: the delay (>= 0; 0 gives ``1 / 1``).
    :param order: numerator and denominator degree (>= 1).
    """
    if delay_s == 0.0:
        return (1.0,), (1.0,)
    n = int(order)
    c = [
        math.factorial(2 * n - k)
        * math.factorial(n)
        / (math.factorial(2 * n) * math.factorial(k) * math.factorial(n - k))
        * delay_s**k
        for k in range(n + 1)
    ]
    num = tuple(ck * (-1.0) ** k for k, ck in enumerate(c))[::-1]
    den = tuple(c)[::-1]
    return num, den


def actuator_plant(actuator: ActuatorModel) -> LinearPlant:
    """The rational actuator model ``Pade(delay) / (lag s + 1)`` as a :class:`LinearPlant`."""
    num, den = pade_coefficients(actuator.delay_s, actuator.pade_order)
    return LinearPlant('actuator', num, tuple(np.polymul(den, [actuator.lag_s, 1.0])))


def vehicle_actuator(vehicle: VehicleParams, pade_order: int = 6) -> ActuatorModel:
    """The motor model of the vehicle (``motor_time_constant_s``, ``motor_delay_s``).

    It is the plant's per-motor model (:mod:`quadfloat_ros.model.actuator`): every
    motor has the same lag and delay, and the loop torques are linear in the thrusts,
    so each loop sees exactly this ``A(s)`` (ideal when both are 0).
    """
    return ActuatorModel(
        lag_s=vehicle.motor_time_constant_s, delay_s=vehicle.motor_delay_s, pade_order=pade_order
    )


def with_actuator(plant: LinearPlant, actuator: ActuatorModel | None) -> LinearPlant:
    """``plant`` in series with the rational actuator model (unchanged if ideal or None)."""
    if actuator is None or actuator.is_ideal:
        return plant
    return _series(f'{plant.name}*A', plant, actuator_plant(actuator))


def _damping(vehicle: VehicleParams, index: int) -> float:
    return float(vehicle.damping_linear[index])


def _restoring_roll(vehicle: VehicleParams) -> float:
    return (
        vehicle.water_density_kg_m3
        * vehicle.gravity_m_s2
        * vehicle.displaced_volume
        * vehicle.metacentric_height_transverse_m
    )


def _restoring_pitch(vehicle: VehicleParams) -> float:
    return (
        vehicle.water_density_kg_m3
        * vehicle.gravity_m_s2
        * vehicle.displaced_volume
        * vehicle.metacentric_height_longitudinal_m
    )


def yaw_plant(vehicle: VehicleParams) -> LinearPlant:
    """psi / tau_psi = 1 / (I_zz s^2 + D_N s): no restoring moment in yaw."""
    return LinearPlant(
        'psi/tau_psi', (1.0,), (vehicle.inertia_zz_kg_m2, _damping(vehicle, 5), 0.0)
    )


def roll_plant(vehicle: VehicleParams) -> LinearPlant:
    """phi / tau_phi = 1 / (I_xx s^2 + D_K s + rho g nabla GM_T)."""
    return LinearPlant(
        'phi/tau_phi',
        (1.0,),
        (vehicle.inertia_xx_kg_m2, _damping(vehicle, 3), _restoring_roll(vehicle)),
    )


def pitch_plant(vehicle: VehicleParams) -> LinearPlant:
    """theta / tau_theta = 1 / (I_yy s^2 + D_M s + rho g nabla GM_L)."""
    return LinearPlant(
        'theta/tau_theta',
        (1.0,),
        (vehicle.inertia_yy_kg_m2, _damping(vehicle, 4), _restoring_pitch(vehicle)),
    )


def _thrust(base_thrust_n: float) -> float:
    t = float(base_thrust_n)
    if not math.isfinite(t) or t <= 0.0:
        raise DesignError(
            f'base_thrust_n = {base_thrust_n!r}: must be > 0, or tilting '
            'gives no horizontal force and x/y cannot be controlled'
        )
    return t


def y_from_roll_plant(vehicle: VehicleParams, base_thrust_n: float) -> LinearPlant:
    """y / phi = -T0 / (m s^2 + D_Y s)  (F_y = -T sin(phi), eq. nonlinforce at psi = 0)."""
    return LinearPlant(
        'y/phi', (-_thrust(base_thrust_n),), (vehicle.mass_kg, _damping(vehicle, 1), 0.0)
    )


def x_from_pitch_plant(vehicle: VehicleParams, base_thrust_n: float) -> LinearPlant:
    """x / theta = +T0 / (m s^2 + D_X s)  (F_x = T sin(theta), eq. nonlinforce at psi = 0)."""
    return LinearPlant(
        'x/theta', (_thrust(base_thrust_n),), (vehicle.mass_kg, _damping(vehicle, 0), 0.0)
    )


def _series(name: str, a: LinearPlant, b: LinearPlant) -> LinearPlant:
    return LinearPlant(name, tuple(np.polymul(a.num, b.num)), tuple(np.polymul(a.den, b.den)))


def y_plant(vehicle: VehicleParams, base_thrust_n: float) -> LinearPlant:
    """y / tau_phi: roll dynamics in series with y / phi (negative gain)."""
    return _series('y/tau_phi', y_from_roll_plant(vehicle, base_thrust_n), roll_plant(vehicle))


def x_plant(vehicle: VehicleParams, base_thrust_n: float) -> LinearPlant:
    """x / tau_theta: pitch dynamics in series with x / theta."""
    return _series('x/tau_theta', x_from_pitch_plant(vehicle, base_thrust_n), pitch_plant(vehicle))


def loop_plant(axis: str, vehicle: VehicleParams, base_thrust_n: float) -> LinearPlant:
    """The plant one PI loop of the PoseController sees, its sign convention included.

    The y loop commands ``tau_phi = -u_y``, so its loop plant is ``-(y/tau_phi)``, with
    positive gain like the x and yaw loops.

    :param axis: 'x', 'y' or 'yaw'.
    :raises DesignError: on an unknown axis or a zero base thrust (x, y).
    """
    if axis == 'x':
        return x_plant(vehicle, base_thrust_n)
    if axis == 'y':
        return y_plant(vehicle, base_thrust_n).negated('-y/tau_phi')
    if axis == 'yaw':
        return yaw_plant(vehicle)
    raise DesignError(f'axis = {axis!r}: must be one of {", ".join(LOOP_AXES)}')
