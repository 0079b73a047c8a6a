# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""PI design for the sailing loops: analytic linear plants and loop shaping.

The paper tuned its PI loops with MATLAB's PID Tuner (response-time target about 5 s for
x/y and 1 s for psi).  This module documents and reproduces that method in the open:

1. Linearise the floating model (eq. Final_model) about rest, straight from
   :class:`~quadfloat_ros.params.schema.VehicleParams` (no simulator involved):

   * yaw:   psi / tau_psi   = 1 / (I_zz s^2 + D_N s)
   * roll:  phi / tau_phi   = 1 / (I_xx s^2 + D_K s + K_phi),  K_phi = rho g nabla GM_T
   * pitch: theta / tau_theta = 1 / (I_yy s^2 + D_M s + K_theta), K_theta = rho g nabla GM_L
   * sway:  y / phi = -T0 / (m s^2 + D_Y s);  surge: x / theta = +T0 / (m s^2 + D_X s)
     (eq. nonlinforce for small angles at psi = 0; T0 = base_thrust_n)

   so the loop plants are x/tau_theta and y/tau_phi (fourth order) and psi/tau_psi.
   Quadratic damping has no slope at rest and drops out.

2. Choose the crossover from the response-time target.  The PID Tuner's "response time"
   is 2 / (0 dB gain crossover frequency), hence ``wc = 2 / t_response``
   (:func:`crossover_from_response_time`).  :func:`design_pi_for_rise_time` instead
   searches the wc whose closed-loop step has a given rise time.

3. Solve for the PI ``C(s) = kp + ki / s`` in closed form so that
   ``C(j wc) G(j wc) = exp(j (-pi + PM))``, i.e. ``|L| = 1`` and phase margin PM at wc:
   with ``G(j wc) = |G| exp(j theta)`` and ``phi_c = -pi + PM - theta``,

       kp = cos(phi_c) / |G|,   ki = -wc sin(phi_c) / |G|.

   A PI only lags, so this needs ``-90 deg < phi_c <= 0``.  When the plant already lags
   more than ``-180 + PM`` at wc, the request is infeasible; pidtune then keeps wc and
   gives up margin, which ``on_infeasible='lower_margin'`` reproduces (the integral
   corner goes to ``FALLBACK_INTEGRAL_RATIO * wc``).  ``'lower_crossover'`` keeps the
   margin and lowers wc instead; ``'raise'`` raises :class:`DesignError`.

4. Report the achieved margins (exact, from polynomial roots), closed-loop poles and the
   metrics of the closed-loop linear step response (:class:`PIDesign`).

Only numpy and scipy are used here; the tests check the results with python-control.
"""

from __future__ import annotations

from collections.abc import Sequence
import dataclasses
from dataclasses import dataclass
import functools
import math

import numpy as np
from scipy import optimize, signal

from quadfloat_ros.analysis import metrics as core_metrics
from quadfloat_ros.analysis.metrics import StepMetrics, StepMetricsError
from quadfloat_ros.params.schema import ControllerParams, VehicleParams, build_section

__all__ = [
    'DesignError',
    'LinearPlant',
    'DesignStep',
    'PIDesign',
    'DesignTargets',
    'ControllerDesign',
    'yaw_plant',
    'roll_plant',
    'pitch_plant',
    'y_from_roll_plant',
    'x_from_pitch_plant',
    'y_plant',
    'x_plant',
    'loop_plant',
    'LOOP_AXES',
    'crossover_from_response_time',
    'max_crossover_rad_s',
    'pi_at_crossover',
    'loop_margins',
    'closed_loop_step',
    'step_metrics',
    'design_pi',
    'design_pi_for_response_time',
    'design_pi_for_rise_time',
    'design_controller',
    'PIDTUNE_DEFAULT_PHASE_MARGIN_DEG',
    'RESPONSE_TIME_CROSSOVER_PRODUCT',
    'FALLBACK_INTEGRAL_RATIO',
    'SETTLING_BAND',
    'ActuatorModel',
    'PAPER_MOTOR_DELAY_S',
    'pade_coefficients',
    'actuator_plant',
    'with_actuator',
]

#: pidtune's default target phase margin (MathWorks, "PID Tuning Algorithm").
PIDTUNE_DEFAULT_PHASE_MARGIN_DEG = 60.0
#: PID Tuner: response time = 2 / bandwidth, bandwidth = 0 dB crossover of the open loop.
RESPONSE_TIME_CROSSOVER_PRODUCT = 2.0
#: Integral corner ki/kp as a fraction of wc when the margin has to give way.  0.0175
#: reproduces MathWorks' published pidtune(1/(s+1)^3, 'PI', 1.0) (Kp 2.83, Ki 0.0495,
#: PM 44.0 deg); it is a fit to that one example, not pidtune's general rule.
FALLBACK_INTEGRAL_RATIO = 0.0175
#: Settling band of the step metrics (the paper's Table 1 uses 2 %).
SETTLING_BAND = 0.02
#: Axes of the PoseController, in its order.
LOOP_AXES = ('x', 'y', 'yaw')

_ON_INFEASIBLE = ('raise', 'lower_margin', 'lower_crossover')
_MIN_STEP_SAMPLES = 2001
_MAX_STEP_SAMPLES = 100001


class DesignError(ValueError):
    """A design target that cannot be met, or a plant that cannot be designed for."""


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
#: 0.19 s.  Linear tuning models only (issue 12 item 1 puts it into the plant).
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


# --------------------------------------------------------------------------------------
# Analysis of a PI loop
# --------------------------------------------------------------------------------------


def _loop_polys(plant: LinearPlant, kp: float, ki: float) -> tuple[np.ndarray, np.ndarray]:
    """L(s) = A(s) / B(s) with A = (kp s + ki) num, B = s den."""
    a = np.polymul([kp, ki], plant.num)
    b = np.polymul([1.0, 0.0], plant.den)
    return np.trim_zeros(a, 'f'), b


def _mirror(p: np.ndarray) -> np.ndarray:
    """Coefficients of p(-s)."""
    n = len(p) - 1
    return np.array([c * (-1.0) ** (n - i) for i, c in enumerate(p)])


def _positive_real_roots_in_w(poly_s: np.ndarray, part: str) -> np.ndarray:
    """Positive real w solving Re/Im of poly_s(j w) = 0 (part = 'real' or 'imag')."""
    n = len(poly_s) - 1
    coeffs = np.array([c * (1j ** (n - i)) for i, c in enumerate(poly_s)])
    real_poly = coeffs.real if part == 'real' else coeffs.imag
    real_poly = np.trim_zeros(real_poly, 'f')
    if real_poly.size <= 1:
        return np.array([])
    scale = np.max(np.abs(real_poly))
    roots = np.roots(real_poly / scale)
    keep = [r.real for r in roots if abs(r.imag) <= 1e-7 * max(1.0, abs(r)) and r.real > 1e-9]
    return np.array(sorted(keep))


def loop_margins(
    plant: LinearPlant, kp: float, ki: float
) -> tuple[float, float, float, float, tuple[float, ...]]:
    """Margins of ``L = (kp + ki/s) G``, from exact polynomial roots.

    :return: ``(gain_margin, phase_margin_deg, phase_crossover_rad_s, gain_crossover_rad_s,
        all_gain_crossovers)``.  The phase margin is the smallest over all 0 dB
        crossings, reported with its crossover; the gain margin is the smallest factor
        over the -180 deg crossings (inf and nan when there is none).
    """
    a, b = _loop_polys(plant, kp, ki)
    # |A(jw)|^2 = |B(jw)|^2  <=>  A(s)A(-s) - B(s)B(-s) = 0 at s = jw (even in w).
    energy = np.polysub(np.polymul(a, _mirror(a)), np.polymul(b, _mirror(b)))
    crossings = _positive_real_roots_in_w(energy, 'real')
    pm, wgc = math.inf, math.nan
    for w in crossings:
        value = np.polyval(a, 1j * w) / np.polyval(b, 1j * w)
        margin = math.degrees(np.angle(value)) + 180.0
        margin = margin - 360.0 if margin > 180.0 else margin
        if margin < pm:
            pm, wgc = margin, float(w)
    # L(jw) real  <=>  Im(A(jw) B(-jw)) = 0.
    product = np.polymul(a, _mirror(b))
    gm, wpc = math.inf, math.nan
    for w in _positive_real_roots_in_w(product, 'imag'):
        value = np.polyval(a, 1j * w) / np.polyval(b, 1j * w)
        if value.real < 0.0 and 1.0 / abs(value) < gm:
            gm, wpc = 1.0 / abs(value), float(w)
    return float(gm), float(pm), float(wpc), float(wgc), tuple(float(w) for w in crossings)


class DesignStep:
    """The closed-loop unit step of a design, measured by :mod:`~quadfloat_ros.analysis.metrics`.

    The definitions are Table 1's (:func:`quadfloat_ros.analysis.metrics.step_metrics`:
    interpolated crossings and band entry, the peak refined between samples); two rise
    times are kept: Table 1's 0-100 % and the 10-90 % of MATLAB's ``stepinfo`` and
    python-control.  Each is measured when first asked for (the rise-time search of
    :func:`design_pi_for_rise_time` reads one of them per trial design).

    :param t: sample times in s, from the step.
    :param y: the response (the step is from 0 to ``final_value``).
    :param final_value: the steady-state value.
    :param settling_band: settling tolerance as a fraction of ``|final_value|``.
    """

    def __init__(
        self, t: np.ndarray, y: np.ndarray, final_value: float, settling_band: float
    ) -> None:
        self._record = (t, y)
        self._final = final_value
        self._band = settling_band

    def _measure(self, rise: tuple[float, float]) -> StepMetrics:
        # A computed response is noise-free: no smoothing, and settled means inside the
        # band at the end of the record.
        try:
            return core_metrics.step_metrics(
                *self._record,
                initial=0.0,
                target=self._final,
                rise=rise,
                settling_band=self._band,
                smoothing=None,
                min_hold_s=0.0,
            )
        except StepMetricsError as exc:
            raise DesignError(f'step_metrics: {exc}') from exc

    @functools.cached_property
    def table1(self) -> StepMetrics:
        """The metrics with Table 1's 0-100 % rise."""
        return self._measure((0.0, 1.0))

    @functools.cached_property
    def rise_10_90(self) -> StepMetrics:
        """The metrics with the 10-90 % rise."""
        return self._measure((0.1, 0.9))

    @property
    def final_value(self) -> float:
        """The value the response settles to (the step's target)."""
        return self._final

    @property
    def rise_time_s(self) -> float | None:
        """10 % to 90 % of the final value; None if 90 % is never reached."""
        return self.rise_10_90.rise_time_s

    @property
    def rise_time_100_s(self) -> float | None:
        """First time at the final value (Table 1's "rise-time [0-100 %]"), or None."""
        return self.table1.rise_time_s

    @property
    def peak(self) -> float:
        """The response at its extreme in the direction of the step (signed)."""
        return self.table1.peak_value

    @property
    def peak_time_s(self) -> float:
        """When the peak occurs, from the step."""
        return self.table1.peak_time_s

    @property
    def overshoot_pct(self) -> float:
        """(peak - final) / final in percent, >= 0."""
        return self.table1.overshoot_pct

    @property
    def settling_time_s(self) -> float | None:
        """From then on within the band of the final value; None if outside at the end."""
        return self.table1.settling_time_s


def step_metrics(
    t: Sequence[float],
    y: Sequence[float],
    final_value: float | None = None,
    settling_band: float = SETTLING_BAND,
) -> DesignStep:
    """Rise, peak and settling figures of a step response starting at t[0], y = 0.

    :param t: increasing sample times in s.
    :param y: response samples (the step is from 0 to ``final_value``).
    :param final_value: the steady-state value; default the last sample.
    :param settling_band: settling tolerance as a fraction of ``|final_value|``.
    :return: the metrics.
    :raises DesignError: on mismatched lengths, too few samples or a zero final value
        (and, when a figure is read, on what :func:`quadfloat_ros.analysis.metrics.step_metrics`
        rejects).
    """
    tt = np.asarray(t, dtype=float)
    yy = np.asarray(y, dtype=float)
    if tt.shape != yy.shape or tt.ndim != 1 or tt.size < 2:
        raise DesignError(
            f'step_metrics: t and y must be 1-D of equal length >= 2 '
            f'(got {tt.shape} and {yy.shape})'
        )
    final = float(yy[-1] if final_value is None else final_value)
    if final == 0.0 or not math.isfinite(final):
        raise DesignError(f'step_metrics: final_value = {final!r}: must be finite, non-zero')
    return DesignStep(tt, yy, final, settling_band)


def closed_loop_step(
    plant: LinearPlant,
    kp: float,
    ki: float,
    t_end_s: float | None = None,
    samples: int | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Unit-step response of the unity-feedback loop ``T = CG / (1 + CG)``.

    :param t_end_s: record length; default 10 time constants of the slowest closed-loop
        pole, so that the 2 % settling time is inside the record.
    :param samples: number of samples; default 20 per time constant of the fastest pole
        (within [2001, 100001]).
    :return: ``(t, y)``.
    :raises DesignError: when the closed loop is unstable.
    """
    a, b = _loop_polys(plant, kp, ki)
    den = np.polyadd(a, b)
    poles = np.roots(den)
    if np.any(poles.real >= 0.0):
        raise DesignError(
            f'closed loop with kp={kp}, ki={ki} on {plant.name} is unstable '
            f'(poles {np.round(poles, 4).tolist()})'
        )
    if t_end_s is None:
        t_end_s = 10.0 / float(np.min(-poles.real))
    if samples is None:
        per_second = 20.0 * float(np.max(np.abs(poles)))
        samples = int(np.clip(t_end_s * per_second + 1, _MIN_STEP_SAMPLES, _MAX_STEP_SAMPLES))
    t = np.linspace(0.0, t_end_s, samples)
    return t, _step_response(a, den, poles, t)


def _step_response(
    num: np.ndarray, den: np.ndarray, poles: np.ndarray, t: np.ndarray
) -> np.ndarray:
    """Step response of num/den on t, by partial fractions when the poles are simple.

    y(t) = num(0)/den(0) + sum_i Re(r_i exp(p_i t)), r_i = num(p_i) / (p_i den'(p_i)):
    exact, and a hundred times faster than stepping a state-space model sample by
    sample, which matters inside the rise-time search.  Near-repeated poles make the
    residues ill-conditioned; then the state-space simulation is used.
    """
    scale = max(1.0, float(np.max(np.abs(poles))))
    gaps = [abs(p - q) for i, p in enumerate(poles) for q in poles[i + 1 :]]
    if min(gaps, default=math.inf) < 1e-4 * scale:
        _, y = signal.step((num, den), T=t)
        return np.asarray(y)
    dden = np.polyder(den)
    residues = np.polyval(num, poles) / (poles * np.polyval(dden, poles))
    y = np.full(t.shape, np.polyval(num, 0.0) / np.polyval(den, 0.0), dtype=complex)
    for r, p in zip(residues, poles):
        y += r * np.exp(p * t)
    return y.real


@dataclass(frozen=True)
class PIDesign:
    """Result of a PI design: gains, achieved margins, closed-loop poles and step metrics.

    :param plant_name: the loop plant designed for.
    :param kp: proportional gain.
    :param ki: integral gain.
    :param wc: achieved gain crossover in rad/s (where the phase margin is read).
    :param phase_margin_deg: achieved phase margin (smallest over the 0 dB crossings).
    :param gain_margin: achieved gain margin as a factor (inf: no -180 deg crossing).
    :param phase_crossover_rad_s: where the gain margin is read (nan if none).
    :param closed_loop_poles: roots of ``s den + (kp s + ki) num``.
    :param stable: all closed-loop poles in the open left half plane.
    :param step: metrics of the closed-loop unit step (None if unstable).
    :param requested_wc: the crossover asked for.
    :param requested_phase_margin_deg: the margin asked for.
    :param adjustment: 'none', 'lower_margin' or 'lower_crossover' (what gave way).
    """

    plant_name: str
    kp: float
    ki: float
    wc: float
    phase_margin_deg: float
    gain_margin: float
    phase_crossover_rad_s: float
    closed_loop_poles: tuple[complex, ...]
    stable: bool
    step: DesignStep | None
    requested_wc: float
    requested_phase_margin_deg: float
    adjustment: str = 'none'


def crossover_from_response_time(response_time_s: float) -> float:
    """PID Tuner relation: response time = 2 / wc.

    :param response_time_s: the target (> 0).
    :return: wc in rad/s.
    :raises DesignError: on a non-positive time.
    """
    t = float(response_time_s)
    if not math.isfinite(t) or t <= 0.0:
        raise DesignError(f'response_time_s = {response_time_s!r}: must be > 0')
    return RESPONSE_TIME_CROSSOVER_PRODUCT / t


def _controller_phase(plant: LinearPlant, w: float, phase_margin_deg: float) -> float:
    """Phase the PI must have at w for the requested margin: -pi + PM - angle G(jw)."""
    return -math.pi + math.radians(phase_margin_deg) - plant.phase(w)


def max_crossover_rad_s(
    plant: LinearPlant,
    phase_margin_deg: float,
    integral_ratio: float = 0.0,
    w_min: float = 1e-4,
    w_max: float = 1e4,
) -> float:
    """Highest crossover at which a PI reaches the phase margin.

    :param integral_ratio: ki / (kp wc) the PI must at least keep (0: a pure P at the
        limit).
    :param w_min: lower end of the search in rad/s.
    :param w_max: upper end of the search in rad/s.
    :return: the frequency in rad/s (``w_max`` if feasible all the way).
    :raises DesignError: if even ``w_min`` is infeasible.
    """
    lag = math.atan(integral_ratio)

    def slack(logw: float) -> float:  # >= 0 where feasible
        return -(_controller_phase(plant, math.exp(logw), phase_margin_deg) + lag)

    grid = np.linspace(math.log(w_min), math.log(w_max), 400)
    values = [slack(g) for g in grid]
    if values[0] < 0.0:
        raise DesignError(
            f'{plant.name}: phase margin {phase_margin_deg} deg is out of '
            f'reach of a PI even at {w_min} rad/s'
        )
    for i in range(1, len(grid)):
        if values[i] < 0.0:
            return math.exp(optimize.brentq(slack, grid[i - 1], grid[i], xtol=1e-12))
    return w_max


def pi_at_crossover(
    plant: LinearPlant, wc: float, controller_phase_rad: float
) -> tuple[float, float]:
    """Closed-form PI with ``|C G| = 1`` at wc and ``angle C(j wc) = controller_phase``.

    :return: ``(kp, ki)``.
    """
    gain = abs(complex(plant.response(np.array([wc]))[0]))
    return (math.cos(controller_phase_rad) / gain, -wc * math.sin(controller_phase_rad) / gain)


def design_pi(
    plant: LinearPlant,
    wc: float,
    phase_margin_deg: float = PIDTUNE_DEFAULT_PHASE_MARGIN_DEG,
    *,
    on_infeasible: str = 'raise',
    fallback_integral_ratio: float = FALLBACK_INTEGRAL_RATIO,
) -> PIDesign:
    """Design a PI by loop shaping: crossover ``wc`` with ``phase_margin_deg`` there.

    :param plant: the loop plant (positive gain: use :func:`loop_plant`).
    :param wc: target gain crossover in rad/s.
    :param phase_margin_deg: target phase margin in degrees (0, 180).
    :param on_infeasible: what gives way when a PI cannot reach the margin at wc:
        'raise', 'lower_margin' (keep wc, like pidtune) or 'lower_crossover' (keep PM).
    :param fallback_integral_ratio: ki / (kp wc) used when something gives way.
    :return: the design with its achieved figures.
    :raises DesignError: on invalid targets, an infeasible target with 'raise', or when
        nothing stabilises the loop at wc.
    """
    w = float(wc)
    if not math.isfinite(w) or w <= 0.0:
        raise DesignError(f'wc = {wc!r}: must be > 0 rad/s')
    pm = float(phase_margin_deg)
    if not 0.0 < pm < 180.0:
        raise DesignError(f'phase_margin_deg = {phase_margin_deg!r}: must be in (0, 180)')
    if on_infeasible not in _ON_INFEASIBLE:
        raise DesignError(
            f'on_infeasible = {on_infeasible!r}: must be one of {", ".join(_ON_INFEASIBLE)}'
        )
    if not 0.0 < fallback_integral_ratio < 1.0:
        raise DesignError(
            f'fallback_integral_ratio = {fallback_integral_ratio!r}: must be in (0, 1)'
        )
    if plant.num[0] / plant.den[0] < 0.0:
        raise DesignError(
            f'{plant.name}: negative gain; design for the loop plant with '
            "the controller's sign folded in (loop_plant)"
        )
    phase_c = _controller_phase(plant, w, pm)
    adjustment = 'none'
    if phase_c <= -math.pi / 2.0:
        raise DesignError(
            f'{plant.name}: at wc = {w:.4g} rad/s the plant lags only '
            f'{-math.degrees(plant.phase(w)):.1f} deg; a PI cannot lag the '
            f'{-math.degrees(phase_c):.1f} deg needed for PM {pm} deg: raise '
            'wc or the margin'
        )
    if phase_c > 0.0:
        best = 180.0 + math.degrees(plant.phase(w))
        if on_infeasible == 'raise':
            w_top = max_crossover_rad_s(plant, pm, 0.0, w_min=w * 1e-4, w_max=w)
            raise DesignError(
                f'{plant.name}: PM {pm} deg at wc = {w:.4g} rad/s is out of '
                f'reach of a PI (at most {best:.1f} deg there); lower wc '
                f'below {w_top:.4g} rad/s, ask for less margin, or pass '
                "on_infeasible='lower_margin' / 'lower_crossover'"
            )
        if on_infeasible == 'lower_margin':
            phase_c = -math.atan(fallback_integral_ratio)
            adjustment = 'lower_margin'
            if best - math.degrees(math.atan(fallback_integral_ratio)) <= 0.0:
                raise DesignError(
                    f'{plant.name}: the plant lags {-best + 180.0:.1f} deg at '
                    f'wc = {w:.4g} rad/s: no PI is stable with this crossover'
                )
        else:
            w = max_crossover_rad_s(plant, pm, fallback_integral_ratio, w_min=w * 1e-4, w_max=w)
            phase_c = _controller_phase(plant, w, pm)
            adjustment = 'lower_crossover'
    kp, ki = pi_at_crossover(plant, w, phase_c)
    return _analyse(plant, kp, ki, float(wc), pm, adjustment)


def _analyse(
    plant: LinearPlant,
    kp: float,
    ki: float,
    requested_wc: float,
    requested_pm: float,
    adjustment: str,
) -> PIDesign:
    gm, pm, wpc, wgc, _ = loop_margins(plant, kp, ki)
    a, b = _loop_polys(plant, kp, ki)
    poles = tuple(complex(p) for p in np.roots(np.polyadd(a, b)))
    stable = all(p.real < 0.0 for p in poles)
    metrics = None
    if stable:
        t, y = closed_loop_step(plant, kp, ki)
        final = float(np.polyval(a, 0.0) / np.polyval(np.polyadd(a, b), 0.0))
        metrics = step_metrics(t, y, final)
    return PIDesign(
        plant_name=plant.name,
        kp=kp,
        ki=ki,
        wc=wgc,
        phase_margin_deg=pm,
        gain_margin=gm,
        phase_crossover_rad_s=wpc,
        closed_loop_poles=poles,
        stable=stable,
        step=metrics,
        requested_wc=requested_wc,
        requested_phase_margin_deg=requested_pm,
        adjustment=adjustment,
    )


def design_pi_for_response_time(
    plant: LinearPlant,
    response_time_s: float,
    phase_margin_deg: float = PIDTUNE_DEFAULT_PHASE_MARGIN_DEG,
    **kwargs: object,
) -> PIDesign:
    """:func:`design_pi` at ``wc = 2 / response_time_s`` (the PID Tuner's slider).

    :param kwargs: passed to :func:`design_pi`.
    :return: the design.
    """
    return design_pi(
        plant, crossover_from_response_time(response_time_s), phase_margin_deg, **kwargs
    )  # type: ignore[arg-type]


def design_pi_for_rise_time(
    plant: LinearPlant,
    rise_time_s: float,
    phase_margin_deg: float = PIDTUNE_DEFAULT_PHASE_MARGIN_DEG,
    *,
    definition: str = '10-90',
    on_infeasible: str = 'raise',
    fallback_integral_ratio: float = FALLBACK_INTEGRAL_RATIO,
) -> PIDesign:
    """Search the crossover whose closed-loop step has the given rise time.

    :param rise_time_s: target in s.
    :param definition: '10-90' (MATLAB's stepinfo) or '0-100' (the paper's Table 1).
    :param on_infeasible: as in :func:`design_pi`, applied at each trial crossover.
    :return: the design (its ``requested_wc`` is the crossover found).
    :raises DesignError: when no crossover in [0.05, 20] / rise_time_s meets the target.
    """
    target = float(rise_time_s)
    if not math.isfinite(target) or target <= 0.0:
        raise DesignError(f'rise_time_s = {rise_time_s!r}: must be > 0')
    if definition not in ('10-90', '0-100'):
        raise DesignError(f'definition = {definition!r}: must be 10-90 or 0-100')

    def rise(logw: float) -> float | None:
        try:
            d = design_pi(
                plant,
                math.exp(logw),
                phase_margin_deg,
                on_infeasible=on_infeasible,
                fallback_integral_ratio=fallback_integral_ratio,
            )
        except DesignError:
            return None
        if d.step is None:
            return None
        return d.step.rise_time_s if definition == '10-90' else d.step.rise_time_100_s

    grid = np.linspace(math.log(0.05 / target), math.log(20.0 / target), 25)
    values = [rise(g) for g in grid]
    for i in range(1, len(grid)):
        lo, hi = values[i - 1], values[i]
        if lo is not None and hi is not None and (lo - target) * (hi - target) <= 0.0:

            def miss(g: float) -> float:
                r = rise(g)
                return math.inf if r is None else r - target

            logw = optimize.brentq(miss, grid[i - 1], grid[i], xtol=1e-6)
            return design_pi(
                plant,
                math.exp(logw),
                phase_margin_deg,
                on_infeasible=on_infeasible,
                fallback_integral_ratio=fallback_integral_ratio,
            )
    reached = [v for v in values if v is not None]
    span = f'{min(reached):.3g}..{max(reached):.3g} s' if reached else 'none'
    raise DesignError(
        f'{plant.name}: no PI with PM {phase_margin_deg} deg gives a '
        f'{definition} rise time of {target} s (reachable: {span})'
    )


# --------------------------------------------------------------------------------------
# The three loops of the default vehicle
# --------------------------------------------------------------------------------------

_DEFINITIONS = ('response_time', '0-100', '10-90')


@dataclass(frozen=True)
class DesignTargets:
    """Targets of the paper's tuning (section Controller Tuning).

    :param response_time_xy_s: x/y loops: the paper's "rise-time" of 5 s (after 2.5 s
        proved too aggressive on the hardware), read as the PID Tuner's response time.
    :param response_time_yaw_s: yaw loop: 1 s.
    :param phase_margin_xy_deg: pidtune's default 60 deg.
    :param phase_margin_yaw_deg: pidtune's default 60 deg.
    :param on_infeasible: 'lower_margin' like pidtune (keeps the response time).
    :param definition: meaning of the two times (see the attribute).
    :raises DesignError: on an unknown definition.
    """

    response_time_xy_s: float = 5.0
    response_time_yaw_s: float = 1.0
    phase_margin_xy_deg: float = PIDTUNE_DEFAULT_PHASE_MARGIN_DEG
    phase_margin_yaw_deg: float = PIDTUNE_DEFAULT_PHASE_MARGIN_DEG
    on_infeasible: str = 'lower_margin'
    #: How the two times are read: 'response_time' (the PID Tuner's, wc = 2 / t) or
    #: '0-100' / '10-90' (closed-loop step rise time of the design model, found by
    #: :func:`design_pi_for_rise_time`; '0-100' is Table 1's definition).
    definition: str = 'response_time'

    def __post_init__(self) -> None:
        if self.definition not in _DEFINITIONS:
            raise DesignError(
                f'DesignTargets.definition = {self.definition!r}: must be one '
                f'of {", ".join(_DEFINITIONS)}'
            )


@dataclass(frozen=True)
class ControllerDesign:
    """Designed controller section and the design of each loop."""

    params: ControllerParams
    x: PIDesign
    y: PIDesign
    yaw: PIDesign


def design_controller(
    vehicle: VehicleParams, controller: ControllerParams, targets: DesignTargets = DesignTargets()
) -> ControllerDesign:
    """Design the x, y and yaw PI loops and return the controller section with the gains.

    :param vehicle: the vehicle to linearise.
    :param controller: current section (base thrust, limits are kept).
    :param targets: response times and margins.
    :return: the new section (validated) and the three designs.
    :raises DesignError: when a target cannot be met under ``targets.on_infeasible``.
    """
    designs = {}
    for axis in LOOP_AXES:
        plant = loop_plant(axis, vehicle, controller.base_thrust_n)
        yaw = axis == 'yaw'
        time_s = targets.response_time_yaw_s if yaw else targets.response_time_xy_s
        margin = targets.phase_margin_yaw_deg if yaw else targets.phase_margin_xy_deg
        if targets.definition == 'response_time':
            designs[axis] = design_pi_for_response_time(
                plant, time_s, margin, on_infeasible=targets.on_infeasible
            )
        else:
            designs[axis] = design_pi_for_rise_time(
                plant,
                time_s,
                margin,
                definition=targets.definition,
                on_infeasible=targets.on_infeasible,
            )
    raw = dataclasses.asdict(controller)
    raw.update(
        kp_x=designs['x'].kp,
        ki_x=designs['x'].ki,
        kp_y=designs['y'].kp,
        ki_y=designs['y'].ki,
        kp_yaw=designs['yaw'].kp,
        ki_yaw=designs['yaw'].ki,
    )
    return ControllerDesign(
        params=build_section(ControllerParams, raw, 'controller'),
        x=designs['x'],
        y=designs['y'],
        yaw=designs['yaw'],
    )
