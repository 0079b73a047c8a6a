# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Robustness of the x / y / psi PI loops, and a PI design to a robustness target.

Gain, phase, delay and disk margins and Ms with the motor model, and :func:`robust_design`
(docs/control.md, Robustness); one loop's margins are in
:mod:`~quadfloat_ros.control.margins`, importable from here.  Ours (numpy / scipy);
python-control only checks them.  No rclpy.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
import math

import numpy as np

from quadfloat_ros.control import tuning
from quadfloat_ros.control.loop_analysis import loop_polynomials
from quadfloat_ros.control.margins import (
    FREQUENCY_GRID_RAD_S,
    LoopMargins,
    closed_loop_stable,
    frequency_margins,
    loop_margins,
    loop_response,
    python_control_margins,
)
from quadfloat_ros.control.tuning import ActuatorModel, DesignError, LinearPlant
from quadfloat_ros.params import ControllerParams, VehicleParams, build_section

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

#: Default robustness target (docs/control.md, Robustness): PM >= 45 deg ...
DEFAULT_PHASE_MARGIN_DEG = 45.0
#: ... and Ms <= 2 (6 dB), with the actuator model in the loop.
DEFAULT_MAX_SENSITIVITY = 2.0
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
    a, b = loop_polynomials(plant, kp, ki)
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
