# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""One loop's PI by loop shaping: a crossover and a phase margin there, in closed form.

Steps 2 and 3 of the tuning method (docs/control.md, Tuning): :func:`design_pi`,
:func:`crossover_from_response_time`, :func:`design_pi_for_rise_time`.  numpy and scipy
only.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Any

import numpy as np
from scipy import optimize

from quadfloat_ros.control.loop_analysis import (
    DesignStep,
    closed_loop_step,
    loop_margins,
    loop_polynomials,
    step_metrics,
)
from quadfloat_ros.control.plants import DesignError, LinearPlant

__all__ = [
    'PIDesign',
    'crossover_from_response_time',
    'max_crossover_rad_s',
    'pi_at_crossover',
    'design_pi',
    'design_pi_for_response_time',
    'design_pi_for_rise_time',
    'PIDTUNE_DEFAULT_PHASE_MARGIN_DEG',
    'RESPONSE_TIME_CROSSOVER_PRODUCT',
    'FALLBACK_INTEGRAL_RATIO',
]

#: pidtune's default target phase margin (MathWorks, "PID Tuning Algorithm").
PIDTUNE_DEFAULT_PHASE_MARGIN_DEG = 60.0
#: PID Tuner: response time = 2 / bandwidth, bandwidth = 0 dB crossover of the open loop.
RESPONSE_TIME_CROSSOVER_PRODUCT = 2.0
#: Integral corner ki/kp as a fraction of wc when the margin has to give way.  0.0175
#: reproduces MathWorks' published pidtune(1/(s+1)^3, 'PI', 1.0) (Kp 2.83, Ki 0.0495,
#: PM 44.0 deg); it is a fit to that one example, not pidtune's general rule.
FALLBACK_INTEGRAL_RATIO = 0.0175

_ON_INFEASIBLE = ('raise', 'lower_margin', 'lower_crossover')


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
    a, b = loop_polynomials(plant, kp, ki)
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
    **kwargs: Any,
) -> PIDesign:
    """:func:`design_pi` at ``wc = 2 / response_time_s`` (the PID Tuner's slider).

    :param kwargs: passed to :func:`design_pi`.
    :return: the design.
    """
    return design_pi(
        plant,
        crossover_from_response_time(response_time_s),
        phase_margin_deg,
        **kwargs,
    )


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
