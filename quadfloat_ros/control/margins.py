# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Margins of one PI loop with the motor model: GM, PM, delay margin, disk margin, Ms.

On the frequency response with the exact delay; :func:`python_control_margins` computes
the same with python-control for comparison.  The definitions:
:mod:`~quadfloat_ros.control.robustness` and docs/control.md.  No rclpy.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
import math

import numpy as np
from scipy import optimize

from quadfloat_ros.control import tuning
from quadfloat_ros.control.loop_analysis import loop_polynomials
from quadfloat_ros.control.tuning import ActuatorModel, LinearPlant

#: Frequencies the margins are searched over (rad/s): below the slowest PI corner of the
#: design grid, above the roll/pitch modes (~28 rad/s) by 1.5 decades.
FREQUENCY_GRID_RAD_S = np.logspace(-5.0, 3.0, 8001)

Response = Callable[[np.ndarray], np.ndarray]
#: The same response at one frequency (rad/s -> complex), for the root searches.
ScalarResponse = Callable[[float], complex]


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


def _phase_crossovers(
    values: np.ndarray, lw: np.ndarray, at: Callable[[float], complex]
) -> list[float]:
    """The -180 deg crossings (rad/s): Im L changes sign where Re L < 0."""
    return [
        _root(lambda g: at(g).imag, lw[i], lw[i + 1])
        for i in _sign_changes(values.imag)
        if values[i].real < 0.0 and values[i + 1].real < 0.0
    ]


def gain_margin_interval(response: Response, w: np.ndarray | None = None) -> tuple[float, float]:
    """The gain factors at the -180 deg crossings that bound a stable loop's gain:
    ``(lower, upper)``, the largest below 1 (0: none) and the smallest above 1 (inf:
    none).  :func:`frequency_margins`' GM is the smallest of all, which is the lower
    one of a conditionally stable loop (one whose phase is below -180 deg at low
    frequency, as a double integral's).
    """
    w = FREQUENCY_GRID_RAD_S if w is None else np.asarray(w, dtype=float)

    def at(logw: float) -> complex:
        return complex(response(np.array([math.exp(logw)]))[0])

    gains = [1.0 / abs(at(math.log(wp))) for wp in _phase_crossovers(response(w), np.log(w), at)]
    return (
        max((g for g in gains if g < 1.0), default=0.0),
        min((g for g in gains if g > 1.0), default=math.inf),
    )


def frequency_margins(
    response: Response,
    w: np.ndarray | None = None,
    stable: bool = True,
    response_at: ScalarResponse | None = None,
) -> LoopMargins:
    """Margins of a loop given by its frequency response ``L(j w)``.

    :param response: maps an array of w (rad/s) to complex ``L(j w)``; may contain exact
        delays.
    :param w: increasing grid (rad/s) that brackets every crossing; default
        :data:`FREQUENCY_GRID_RAD_S`.
    :param stable: the closed-loop verdict (from poles; frequency data cannot tell).
    :param response_at: the same response at one frequency (faster for the root and
        peak searches); default: ``response`` of a one-element array.
    :return: the margins (delay margin nan when ``stable`` is False).
    """
    w = FREQUENCY_GRID_RAD_S if w is None else np.asarray(w, dtype=float)
    lw = np.log(w)
    values = response(w)

    def at(logw: float) -> complex:
        if response_at is not None:
            return response_at(math.exp(logw))
        return complex(response(np.array([math.exp(logw)]))[0])

    # 0 dB crossings: sign changes of log|L|.
    mag = np.log(np.abs(values))
    gains = [_root(lambda g: math.log(abs(at(g))), lw[i], lw[i + 1]) for i in _sign_changes(mag)]
    phases = _phase_crossovers(values, lw, at)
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


def loop_response_at(
    plant: LinearPlant, kp: float, ki: float, actuator: ActuatorModel | None = None
) -> ScalarResponse:
    """:func:`loop_response` at one frequency, in Python's complex arithmetic."""
    motors = None if actuator is None or actuator.is_ideal else actuator

    def response_at(w: float) -> complex:
        value = (kp + ki / (1j * w)) * plant.response_at(w)
        if motors is not None:
            value = value * motors.response_at(w)
        return value

    return response_at


def closed_loop_stable(
    plant: LinearPlant, kp: float, ki: float, actuator: ActuatorModel | None = None
) -> bool:
    """Roots of ``den + num`` of the rational loop (delay as Pade) all in Re < 0."""
    a, b = loop_polynomials(tuning.with_actuator(plant, actuator), kp, ki)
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
        response_at=loop_response_at(plant, kp, ki, actuator),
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
    a, b = loop_polynomials(tuning.with_actuator(plant, actuator), kp, ki)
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
