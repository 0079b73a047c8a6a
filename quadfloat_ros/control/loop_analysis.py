# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Analysis of one PI loop: exact margins from polynomial roots, the closed-loop step.

Step 4 of the tuning method (:mod:`quadfloat_ros.control.tuning`).  The step metrics
are Table 1's, measured by :mod:`quadfloat_ros.analysis.metrics` on the exact
partial-fraction step response of ``L / (1 + L)``.
"""

from __future__ import annotations

from collections.abc import Sequence
import functools
import math

import numpy as np
from scipy import signal

from quadfloat_ros.analysis import metrics as core_metrics
from quadfloat_ros.analysis.metrics import StepMetrics, StepMetricsError
from quadfloat_ros.control.plants import DesignError, LinearPlant

#: Settling band of the step metrics (the paper's Table 1 uses 2 %).
SETTLING_BAND = 0.02
_MIN_STEP_SAMPLES = 2001
_MAX_STEP_SAMPLES = 100001


# --------------------------------------------------------------------------------------
# Analysis of a PI loop
# --------------------------------------------------------------------------------------


def loop_polynomials(plant: LinearPlant, kp: float, ki: float) -> tuple[np.ndarray, np.ndarray]:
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
    a, b = loop_polynomials(plant, kp, ki)
    # |A(jw)|^2 = |B(jw)|^2  <=>  A(s)A(-s) - B(s)B(-s) = 0 at s = jw (even in w).
    energy: np.ndarray = np.polysub(np.polymul(a, _mirror(a)), np.polymul(b, _mirror(b)))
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
    t: Sequence[float] | np.ndarray,
    y: Sequence[float] | np.ndarray,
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
    a, b = loop_polynomials(plant, kp, ki)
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
