# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Robustness of the x / y / psi PI loops, and a PI design to a robustness target.

For each loop ``L(s) = C(s) G(s) A(s)`` (PI ``C = kp + ki/s``, the linear loop plant ``G``
of :func:`quadfloat_ros.control.tuning.loop_plant`, the motor model ``A`` of
:class:`~quadfloat_ros.control.tuning.ActuatorModel`) this module reports:

* **gain margin** GM: ``1 / |L|`` at the -180 deg crossings (smallest factor > 0);
* **phase margin** PM: ``180 + angle L`` at the 0 dB crossings (smallest);
* **delay margin** DM: the extra transport delay that first destabilises the loop,
  ``min_i PM_i / wc_i`` over the 0 dB crossings (PM in rad, wrapped to [0, 2 pi));
* **disk margin** alpha, the *balanced* (skew sigma = 0) disk margin of Seiler, Packard
  and Gahinet, "An Introduction to Disk Margins", IEEE Control Systems Magazine 40(5),
  2020: ``alpha = 1 / max_w |S - 1/2| = 2 / ||S - T||_inf``, with ``S = 1/(1+L)``,
  ``T = L S``.  The loop stays stable for any simultaneous gain and phase change in the
  disk; its real-axis ends give the disk gain margin
  ``[(1 - alpha/2)/(1 + alpha/2), (1 + alpha/2)/(1 - alpha/2)]`` and the disk phase
  margin ``2 atan(alpha/2)``.  (``1 / Ms`` is the skew sigma = +1 disk, not the balanced
  one.)  This is python-control's ``disk_margins(L, omega, skew=0.0)``;
* **peak sensitivity** ``Ms = max_w |S(jw)|`` (``1/Ms`` is the distance of the Nyquist
  curve from -1, python-control's "stability margin" ``sm``).

What is ours and what python-control does.  Ours (numpy / scipy, this file): the loop's
frequency response with the *exact* delay ``exp(-j w tau)``, the crossings on a dense
log-spaced grid refined with brentq, Ms and alpha refined around the grid peak with a
bounded scalar search, the closed-loop stability verdict (roots of the rational loop
with the delay as a Pade approximant), the robust design search and the Table 1
predictions (closed-loop steps of the rational loop by
:func:`quadfloat_ros.control.tuning.closed_loop_step`).  python-control (pinned in
``requirements.lock``) is used only in :func:`python_control_margins`, which evaluates
``control.stability_margins`` and ``control.disk_margins`` on the same rational loop
as a ``TransferFunction``: ``quadfloat tune`` prints the largest difference and the
tests compare the two.

The robust design (:func:`robust_design`) searches a grid of PI parameters: the 0 dB
crossover ``wc`` (``|C G A| = 1`` there fixes kp) times the integral corner ratio
``r = ki / (kp wc)``, keeps the stable designs that meet the target *with* the actuator
model (default PM >= 45 deg and Ms <= 2), and picks the one with the fastest 0-100 %
rise time (Table 1's definition) of the rational closed loop.

This module does not import rclpy.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
import math

import numpy as np
from scipy import optimize

from quadfloat_ros.control import tuning
from quadfloat_ros.control.tuning import ActuatorModel, DesignError, LinearPlant
from quadfloat_ros.params.schema import ControllerParams, VehicleParams, build_section

__all__ = [
    'LoopMargins',
    'RobustTarget',
    'RobustCandidate',
    'RobustDesign',
    'LoopReport',
    'frequency_margins',
    'loop_response',
    'closed_loop_stable',
    'loop_margins',
    'python_control_margins',
    'robust_design',
    'robustness_report',
    'paper_actuators',
    'configured_gains',
    'robust_controller',
    'StepPrediction',
    'predict_table1',
    'DEFAULT_PHASE_MARGIN_DEG',
    'DEFAULT_MAX_SENSITIVITY',
    'FREQUENCY_GRID_RAD_S',
    'Y_STEP_M',
    'PSI_STAIR_RAD',
    'DEFAULT_CROSSOVER_GRID_RAD_S',
    'DEFAULT_RATIO_GRID',
]

#: Default robustness target (issue 12 item 2): PM >= 45 deg ...
DEFAULT_PHASE_MARGIN_DEG = 45.0
#: ... and Ms <= 2 (6 dB), with the actuator model in the loop.
DEFAULT_MAX_SENSITIVITY = 2.0
#: Frequencies the margins are searched over (rad/s): below the slowest PI corner of the
#: design grid, above the roll/pitch modes (~28 rad/s) by 1.5 decades.
FREQUENCY_GRID_RAD_S = np.logspace(-5.0, 3.0, 8001)
#: Crossovers of the robust design search (rad/s), log-spaced.
DEFAULT_CROSSOVER_GRID_RAD_S = tuple(float(w) for w in np.logspace(-2.5, 1.0, 49))
#: Integral corner ratios ki / (kp wc) of the search; 0.0175 is the configured design's.
DEFAULT_RATIO_GRID = (0.0175, 0.05, 0.1, 0.2, 0.4)
#: Record of the rise-time measurement in the search, in units of 1 / wc, and its samples:
#: a loop that has not reached its final value by then is not a candidate for "fastest".
_RISE_RECORD_WC = 40.0
_RISE_SAMPLES = 4001
#: Table 1's y step (eq. y_step, m) and psi stair (eq. psi_step, rad).
Y_STEP_M = 0.1
PSI_STAIR_RAD = 0.1745

Response = Callable[[np.ndarray], np.ndarray]


@dataclass(frozen=True)
class LoopMargins:
    """Classical, disk and sensitivity margins of one loop.

    :ivar gain_margin: smallest ``1/|L|`` at a -180 deg crossing (inf: none).
    :ivar phase_crossover_rad_s: where it is read (nan: none).
    :ivar phase_margin_deg: smallest ``180 + angle L`` over the 0 dB crossings.
    :ivar gain_crossover_rad_s: where it is read.
    :ivar delay_margin_s: extra delay that destabilises the loop (nan if unstable).
    :ivar disk_margin: balanced disk margin alpha (sigma = 0).
    :ivar disk_gain_margin: upper real-axis end of the disk, ``(1 + a/2)/(1 - a/2)``.
    :ivar disk_phase_margin_deg: ``2 atan(alpha/2)`` in deg.
    :ivar max_sensitivity: Ms.
    :ivar max_sensitivity_rad_s: where |S| peaks.
    :ivar stable: the closed loop is stable (rational model, Pade delay).  GM and PM of
        an unstable loop say how far it is from stability (GM < 1 or PM < 0); the delay,
        disk and Ms figures mean something only for a stable loop.
    """

    gain_margin: float
    phase_crossover_rad_s: float
    phase_margin_deg: float
    gain_crossover_rad_s: float
    delay_margin_s: float
    disk_margin: float
    disk_gain_margin: float
    disk_phase_margin_deg: float
    max_sensitivity: float
    max_sensitivity_rad_s: float
    stable: bool


def _refine_peak(
    f: Callable[[float], float], w: np.ndarray, values: np.ndarray
) -> tuple[float, float]:
    """Maximum of f near the grid's largest value: ``(value, w)``."""
    i = int(np.argmax(values))
    lo, hi = math.log(w[max(i - 1, 0)]), math.log(w[min(i + 1, len(w) - 1)])
    if hi <= lo:
        return float(values[i]), float(w[i])
    res = optimize.minimize_scalar(
        lambda g: -f(math.exp(g)), bounds=(lo, hi), method='bounded', options={'xatol': 1e-10}
    )
    if -res.fun >= values[i]:
        return float(-res.fun), float(math.exp(res.x))
    return float(values[i]), float(w[i])


def _sign_changes(values: np.ndarray) -> np.ndarray:
    """Indices i where values[i] and values[i + 1] lie on different sides of 0 (0 counts
    as positive, so a sample exactly at a crossing is found once)."""
    side = values >= 0.0
    return np.nonzero(side[1:] != side[:-1])[0]


def _root(f: Callable[[float], float], lo: float, hi: float) -> float:
    """exp of the root of f in the log-frequency bracket [lo, hi]."""
    f_lo, f_hi = f(lo), f(hi)
    if f_lo == 0.0 or f_hi == 0.0 or f_lo * f_hi > 0.0:
        # a sample on the crossing (or a rounding tie at the edge): take the nearer end
        return math.exp(lo if abs(f_lo) <= abs(f_hi) else hi)
    return math.exp(optimize.brentq(f, lo, hi, xtol=1e-13))


def frequency_margins(
    response: Response, w: np.ndarray | None = None, stable: bool = True
) -> LoopMargins:
    """Margins of a loop given by its frequency response ``L(j w)``.

    :param response: maps an array of w (rad/s) to complex ``L(j w)``; may contain exact
        delays.
    :param w: increasing grid (rad/s) that brackets every crossing; default
        :data:`FREQUENCY_GRID_RAD_S`.
    :param stable: the closed-loop verdict (from poles; frequency data cannot tell).
    :return: the margins (delay margin nan when ``stable`` is False).
    """
    w = FREQUENCY_GRID_RAD_S if w is None else np.asarray(w, dtype=float)
    lw = np.log(w)
    values = response(w)

    def at(logw: float) -> complex:
        return complex(response(np.array([math.exp(logw)]))[0])

    # 0 dB crossings: sign changes of log|L|.
    mag = np.log(np.abs(values))
    gains = [_root(lambda g: math.log(abs(at(g))), lw[i], lw[i + 1]) for i in _sign_changes(mag)]
    # -180 deg crossings: Im L changes sign where Re L < 0.
    phases = [
        _root(lambda g: at(g).imag, lw[i], lw[i + 1])
        for i in _sign_changes(values.imag)
        if values[i].real < 0.0 and values[i + 1].real < 0.0
    ]
    pm, wgc, dm = math.inf, math.nan, math.inf
    for wc in gains:
        margin = float(np.remainder(math.degrees(np.angle(at(math.log(wc)))), 360.0)) - 180.0
        if margin < pm:
            pm, wgc = margin, wc
        dm = min(dm, math.radians(margin % 360.0) / wc)
    gm, wpc = math.inf, math.nan
    for wp in phases:
        g = 1.0 / abs(at(math.log(wp)))
        if g < gm:
            gm, wpc = g, wp
    s = 1.0 / (1.0 + values)
    ms, wms = _refine_peak(lambda x: abs(1.0 / (1.0 + at(math.log(x)))), w, np.abs(s))
    peak, _ = _refine_peak(lambda x: abs(1.0 / (1.0 + at(math.log(x))) - 0.5), w, np.abs(s - 0.5))
    alpha = 1.0 / peak
    half = alpha / 2.0
    dgm = math.inf if half >= 1.0 else (1.0 + half) / (1.0 - half)
    return LoopMargins(
        gain_margin=gm,
        phase_crossover_rad_s=wpc,
        phase_margin_deg=pm,
        gain_crossover_rad_s=wgc,
        delay_margin_s=dm if stable else math.nan,
        disk_margin=alpha,
        disk_gain_margin=dgm,
        disk_phase_margin_deg=math.degrees(2.0 * math.atan(half)),
        max_sensitivity=ms,
        max_sensitivity_rad_s=wms,
        stable=stable,
    )


def loop_response(
    plant: LinearPlant, kp: float, ki: float, actuator: ActuatorModel | None = None
) -> Response:
    """``L(j w) = (kp + ki/(j w)) G(j w) A(j w)``, the actuator exact (not Pade)."""

    def response(w: np.ndarray) -> np.ndarray:
        w = np.asarray(w, dtype=float)
        value = (kp + ki / (1j * w)) * plant.response(w)
        if actuator is not None and not actuator.is_ideal:
            value = value * actuator.response(w)
        return value

    return response


def _loop_polys(plant: LinearPlant, kp: float, ki: float) -> tuple[np.ndarray, np.ndarray]:
    return np.polymul([kp, ki], plant.num), np.polymul([1.0, 0.0], plant.den)


def closed_loop_stable(
    plant: LinearPlant, kp: float, ki: float, actuator: ActuatorModel | None = None
) -> bool:
    """Roots of ``den + num`` of the rational loop (delay as Pade) all in Re < 0."""
    a, b = _loop_polys(tuning.with_actuator(plant, actuator), kp, ki)
    return bool(np.all(np.roots(np.polyadd(a, b)).real < 0.0))


def loop_margins(
    plant: LinearPlant,
    kp: float,
    ki: float,
    actuator: ActuatorModel | None = None,
    w: np.ndarray | None = None,
) -> LoopMargins:
    """Margins of the PI loop on ``plant`` with the (exact) actuator model.

    :param plant: the loop plant (:func:`quadfloat_ros.control.tuning.loop_plant`).
    :param kp: proportional gain.
    :param ki: integral gain.
    :param actuator: motor model (None or ideal: none).
    :param w: frequency grid, default :data:`FREQUENCY_GRID_RAD_S`.
    """
    return frequency_margins(
        loop_response(plant, kp, ki, actuator),
        w,
        stable=closed_loop_stable(plant, kp, ki, actuator),
    )


def python_control_margins(
    plant: LinearPlant,
    kp: float,
    ki: float,
    actuator: ActuatorModel | None = None,
    w: np.ndarray | None = None,
) -> dict[str, float]:
    """python-control's figures for the rational loop (the delay as a Pade approximant).

    :return: ``gain_margin``, ``phase_margin_deg``, ``gain_crossover_rad_s``,
        ``phase_crossover_rad_s`` (``stability_margins(returnall=True)``: smallest
        GM and PM as in :func:`frequency_margins`), ``delay_margin_s`` (from the same
        crossings), ``max_sensitivity`` (``1 / sm``), ``disk_margin`` and
        ``disk_phase_margin_deg`` (``disk_margins(skew=0)``).
    """
    import control  # only here: the rest of the module is numpy / scipy

    w = FREQUENCY_GRID_RAD_S if w is None else np.asarray(w, dtype=float)
    a, b = _loop_polys(tuning.with_actuator(plant, actuator), kp, ki)
    loop = control.tf(a, b)
    gms, pms, sms, wpcs, wgcs, _ = control.stability_margins(loop, returnall=True)
    gms, pms = np.atleast_1d(gms), np.atleast_1d(pms)
    wpcs, wgcs = np.atleast_1d(wpcs), np.atleast_1d(wgcs)
    i_g = int(np.argmin(gms)) if gms.size else -1
    i_p = int(np.argmin(pms)) if pms.size else -1
    dm = min(math.radians(p % 360.0) / wc for p, wc in zip(pms, wgcs)) if pms.size else math.inf
    alpha, _, dpm = control.disk_margins(loop, w, skew=0.0)
    return {
        'gain_margin': float(gms[i_g]) if i_g >= 0 else math.inf,
        'phase_crossover_rad_s': float(wpcs[i_g]) if i_g >= 0 else math.nan,
        'phase_margin_deg': float(pms[i_p]) if i_p >= 0 else math.inf,
        'gain_crossover_rad_s': float(wgcs[i_p]) if i_p >= 0 else math.nan,
        'delay_margin_s': float(dm),
        'max_sensitivity': float(1.0 / np.min(np.atleast_1d(sms))),
        'disk_margin': float(alpha),
        'disk_phase_margin_deg': float(dpm),
    }


# --------------------------------------------------------------------------------------
# The configured loops
# --------------------------------------------------------------------------------------


def paper_actuators(
    lag_s: float = 0.0,
    delay_s: float | None = None,
    pade_order: int = 6,
    vehicle: VehicleParams | None = None,
) -> dict[str, ActuatorModel]:
    """Actuator model per loop: the vehicle's, the paper's measured delay, or ``delay_s``.

    :param lag_s: first-order lag time constant for every loop.
    :param delay_s: delay for every loop; None: :data:`tuning.PAPER_MOTOR_DELAY_S`.
    :param pade_order: Pade order of the rational model.
    :param vehicle: with ``lag_s == 0`` and ``delay_s`` None, a vehicle with motor
        dynamics (``motor_time_constant_s``, ``motor_delay_s``) gives its own model for
        every loop (:func:`tuning.vehicle_actuator`: what the simulated plant has).
    """
    if vehicle is not None and lag_s == 0.0 and delay_s is None:
        own = tuning.vehicle_actuator(vehicle, pade_order)
        if not own.is_ideal:
            return dict.fromkeys(tuning.LOOP_AXES, own)
    return {
        axis: ActuatorModel(
            lag_s=lag_s,
            pade_order=pade_order,
            delay_s=(tuning.PAPER_MOTOR_DELAY_S[axis] if delay_s is None else delay_s),
        )
        for axis in tuning.LOOP_AXES
    }


def configured_gains(controller: ControllerParams) -> dict[str, tuple[float, float]]:
    """``{axis: (kp, ki)}`` of the ``controller`` section."""
    return {
        'x': (controller.kp_x, controller.ki_x),
        'y': (controller.kp_y, controller.ki_y),
        'yaw': (controller.kp_yaw, controller.ki_yaw),
    }


@dataclass(frozen=True)
class LoopReport:
    """Margins of one loop's gains without and with the actuator model."""

    axis: str
    kp: float
    ki: float
    actuator: ActuatorModel
    ideal: LoopMargins
    with_actuator: LoopMargins


def robustness_report(
    vehicle: VehicleParams,
    controller: ControllerParams,
    actuators: Mapping[str, ActuatorModel],
    gains: Mapping[str, tuple[float, float]] | None = None,
) -> list[LoopReport]:
    """Margins of the x, y and yaw loops (``gains`` or the configured ones).

    :param vehicle: the vehicle to linearise.
    :param controller: base thrust and (unless ``gains``) the gains.
    :param actuators: the motor model per axis.
    :param gains: ``{axis: (kp, ki)}`` to analyse instead of the configured gains.
    """
    gains = configured_gains(controller) if gains is None else gains
    out = []
    for axis in tuning.LOOP_AXES:
        plant = tuning.loop_plant(axis, vehicle, controller.base_thrust_n)
        kp, ki = gains[axis]
        out.append(
            LoopReport(
                axis,
                kp,
                ki,
                actuators[axis],
                loop_margins(plant, kp, ki, None),
                loop_margins(plant, kp, ki, actuators[axis]),
            )
        )
    return out


# --------------------------------------------------------------------------------------
# Robust design
# --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class RobustTarget:
    """What a robust design must meet with the actuator model in the loop.

    :param phase_margin_deg: minimum PM, in (0, 90).
    :param max_sensitivity: maximum Ms, > 1.
    :raises DesignError: outside those ranges.
    """

    phase_margin_deg: float = DEFAULT_PHASE_MARGIN_DEG
    max_sensitivity: float = DEFAULT_MAX_SENSITIVITY

    def __post_init__(self) -> None:
        pm, ms = float(self.phase_margin_deg), float(self.max_sensitivity)
        if not (math.isfinite(pm) and 0.0 < pm < 90.0):
            raise DesignError(
                f'phase margin target {self.phase_margin_deg!r} deg: must be '
                'in (0, 90) (a PI loop cannot have more)'
            )
        if not (math.isfinite(ms) and ms > 1.0):
            raise DesignError(
                f'Ms target {self.max_sensitivity!r}: must be > 1 (|S| '
                'tends to 1 at high frequency)'
            )

    def met_by(self, m: LoopMargins) -> bool:
        """True when a stable loop has PM >= target and Ms <= target."""
        return (
            m.stable
            and m.phase_margin_deg >= self.phase_margin_deg
            and m.max_sensitivity <= self.max_sensitivity
        )


@dataclass(frozen=True)
class RobustCandidate:
    """One point of the design grid, with the actuator model.

    :ivar rise_time_s: 0-100 % rise time of the rational closed loop (None: unstable or
        not measured).
    """

    wc_rad_s: float
    ratio: float
    kp: float
    ki: float
    margins: LoopMargins
    rise_time_s: float | None


@dataclass(frozen=True)
class RobustDesign:
    """The chosen PI and the whole grid it was chosen from."""

    axis: str
    target: RobustTarget
    actuator: ActuatorModel
    kp: float
    ki: float
    margins: LoopMargins
    margins_ideal: LoopMargins
    step: tuning.DesignStep
    candidates: tuple[RobustCandidate, ...] = field(repr=False)


def _step(
    plant: LinearPlant,
    kp: float,
    ki: float,
    t_end_s: float | None = None,
    samples: int | None = None,
) -> tuning.DesignStep:
    t, y = tuning.closed_loop_step(plant, kp, ki, t_end_s=t_end_s, samples=samples)
    a, b = _loop_polys(plant, kp, ki)
    final = float(np.polyval(a, 0.0) / np.polyval(np.polyadd(a, b), 0.0))
    return tuning.step_metrics(t, y, final)


def _candidate(
    plant: LinearPlant, rational: LinearPlant, actuator: ActuatorModel, wc: float, r: float
) -> RobustCandidate:
    gain = abs(complex(plant.response(np.array([wc]))[0] * actuator.response(np.array([wc]))[0]))
    kp = 1.0 / (gain * math.sqrt(1.0 + r * r))
    ki = r * kp * wc
    m = loop_margins(plant, kp, ki, actuator)
    rise = None
    if m.stable:
        # The rise only: a short record (the settling tail of the chosen design is
        # measured on the full record afterwards).
        rise = _step(
            rational, kp, ki, t_end_s=_RISE_RECORD_WC / wc, samples=_RISE_SAMPLES
        ).rise_time_100_s
    return RobustCandidate(wc, r, kp, ki, m, rise)


def robust_design(
    axis: str,
    plant: LinearPlant,
    actuator: ActuatorModel,
    target: RobustTarget = RobustTarget(),
    crossovers_rad_s: Sequence[float] = DEFAULT_CROSSOVER_GRID_RAD_S,
    ratios: Sequence[float] = DEFAULT_RATIO_GRID,
) -> RobustDesign:
    """The fastest PI on the grid that meets ``target`` with the actuator model.

    Each grid point ``(wc, r)`` is the PI ``kp = 1 / (|G A|(j wc) sqrt(1 + r^2))``,
    ``ki = r kp wc`` (so ``|L(j wc)| = 1``).  Every stable point gets its margins (exact
    delay) and its 0-100 % rise time (rational closed loop, a record of 40 / wc); the
    fastest point meeting the target is chosen, then its crossover is refined by
    bisection towards the next grid crossover (at the same r) up to the target's
    boundary, kept only if that is faster still.

    :param axis: the loop's name, for messages.
    :param plant: its loop plant (no actuator: that is ``actuator``).
    :param actuator: the motor model the target must be met with.
    :param target: the robustness target.
    :param crossovers_rad_s: the wc grid.
    :param ratios: the r grid.
    :raises DesignError: when no grid point meets the target.
    """
    rational = tuning.with_actuator(plant, actuator)
    candidates = [
        _candidate(plant, rational, actuator, wc, r) for wc in crossovers_rad_s for r in ratios
    ]
    feasible = [c for c in candidates if target.met_by(c.margins) and c.rise_time_s]
    if not feasible:
        best = max(
            (c.margins.phase_margin_deg for c in candidates if c.margins.stable), default=math.nan
        )
        raise DesignError(
            f'{axis}: no PI on the grid meets PM >= '
            f'{target.phase_margin_deg:g} deg and Ms <= '
            f'{target.max_sensitivity:g} with actuator '
            f'{actuator.describe()} (best PM on the grid {best:.1f} deg)'
        )
    chosen = min(feasible, key=lambda c: math.inf if c.rise_time_s is None else c.rise_time_s)
    faster = [w for w in crossovers_rad_s if w > chosen.wc_rad_s]
    if faster:
        lo, hi = chosen.wc_rad_s, min(faster)
        for _ in range(12):
            mid = math.sqrt(lo * hi)
            c = _candidate(plant, rational, actuator, mid, chosen.ratio)
            if target.met_by(c.margins) and c.rise_time_s:
                lo = mid
                if chosen.rise_time_s is None or c.rise_time_s < chosen.rise_time_s:
                    chosen = c
            else:
                hi = mid
    return RobustDesign(
        axis=axis,
        target=target,
        actuator=actuator,
        kp=chosen.kp,
        ki=chosen.ki,
        margins=chosen.margins,
        margins_ideal=loop_margins(plant, chosen.kp, chosen.ki, None),
        step=_step(rational, chosen.kp, chosen.ki),
        candidates=tuple(candidates),
    )


def robust_controller(
    vehicle: VehicleParams,
    controller: ControllerParams,
    actuators: Mapping[str, ActuatorModel],
    target: RobustTarget = RobustTarget(),
    **grid: Sequence[float],
) -> tuple[ControllerParams, dict[str, RobustDesign]]:
    """Robust designs of the three loops and the controller section with their gains.

    :param grid: ``crossovers_rad_s`` / ``ratios`` passed to :func:`robust_design`.
    :raises DesignError: when a loop cannot meet the target.
    """
    designs = {
        axis: robust_design(
            axis,
            tuning.loop_plant(axis, vehicle, controller.base_thrust_n),
            actuators[axis],
            target,
            **grid,
        )
        for axis in tuning.LOOP_AXES
    }
    raw = {f.name: getattr(controller, f.name) for f in controller.__dataclass_fields__.values()}
    for axis, d in designs.items():
        raw[f'kp_{axis}'], raw[f'ki_{axis}'] = d.kp, d.ki
    return build_section(ControllerParams, raw, 'controller'), designs


# --------------------------------------------------------------------------------------
# Table 1 predictions
# --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class StepPrediction:
    """Table 1's figures of a linear closed-loop step, scaled to the step size.

    All None when the closed loop is unstable.
    """

    rise_time_0_100_s: float | None
    peak_time_s: float | None
    peak: float | None
    settling_time_2pct_s: float | None

    def value(self, metric: str) -> float | None:
        """One of ``paper.METRICS``."""
        return getattr(self, metric)


def predict_table1(
    plant: LinearPlant, kp: float, ki: float, actuator: ActuatorModel | None, step_size: float
) -> StepPrediction:
    """Rise, peak time, peak and 2 % settling of a step of ``step_size`` (linear model).

    :param plant: the loop plant; the actuator (Pade) is put in series.
    :param step_size: 0.1 m (y step) or 0.1745 rad (psi stair).
    """
    rational = tuning.with_actuator(plant, actuator)
    if not closed_loop_stable(plant, kp, ki, actuator):
        return StepPrediction(None, None, None, None)
    s = _step(rational, kp, ki)
    return StepPrediction(
        s.rise_time_100_s, s.peak_time_s, abs(s.peak) * step_size, s.settling_time_s
    )
