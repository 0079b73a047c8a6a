# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""System identification: the gate a fitted parameter passes before it is "identified".

The identifiability rules say whether the data *could* determine a parameter; this gate
says whether the fit *did* (fits worse, a coloured residual, an estimate on a bound):
docs/identification.md, Identifiability rule.  The Ljung-Box statistic (Ljung and Box,
1978) is written here in eight lines rather than taken from statsmodels; the quantile is
:func:`scipy.stats.chi2.ppf`.  No rclpy.
"""

from __future__ import annotations

from dataclasses import dataclass
import itertools
import math

import numpy as np

from quadfloat_ros.control.identify_result import (
    FACTOR_MAX,
    FACTOR_MIN,
    MIN_SENSITIVITY,
    FloatArray,
)

#: Lags of the whiteness test (at the plant's 100 Hz ground truth: 0.2 s, about one
#: period of the roll and pitch restoring oscillation, 0.22 s).
WHITE_LAGS = 20
#: Level of the whiteness test per signal: small, as every signal of every run is
#: tested (a white residual on 20 signals is refused with probability about 2 %).
WHITE_ALPHA = 1e-3
#: A residual whose RMS is below this fraction of its signal's range is accepted
#: whatever its colour: the first sample's error, which nothing restores on x and y
#: and which rings down on roll and pitch, leaves up to 1.2e-4 of coloured residual
#: on the 1e-5-noise ground truth of a right model (the PRBS runs' roll and pitch:
#: Q 78, 131 against 45).  Not for a run replayed in segments (its x, y offsets
#: fitted, nothing left to ring but the roll and pitch of the first sample): there an
#: unmodelled force leaves a drift of 0.09 % of the range within 2 s segments, under
#: this floor, which biased D_Y by 4.6 % (a +-0.7 % interval).
WHITE_FLOOR = 1e-3
#: The floor of a run replayed in segments: rounding.  A right model fitted to
#: noise-free ground truth leaves 1e-16 to 3e-12 of its range (the graph's bags of a
#: perturbed hull, every signal 100 % fit), coloured as rounding is; an unmodelled
#: force leaves 9e-4 (above).
SEGMENT_FLOOR = 1e-9
#: A driven signal may fit this many points worse after the fit than before (noise).
FIT_TOLERANCE_PCT = 0.5
#: An identified parameter correlated above this with a refused one is refused too.
LEAN_CORRELATION = 0.5
#: An estimate within this relative distance of a search bound is "at the bound".
BOUND_MARGIN = 1e-3
#: The verdict of a parameter the gate refuses.
REFUSED = 'refused'


def ljung_box(residual: FloatArray, lags: int = WHITE_LAGS) -> tuple[float, float]:
    """The Ljung-Box statistic of ``residual`` and its chi-square limit.

    :param residual: one signal's residual (its mean is removed here).
    :param lags: autocorrelation lags summed (fewer when the signal is short).
    :return: ``(Q, limit)``: white at level :data:`WHITE_ALPHA` when ``Q <= limit``.
    """
    from scipy.stats import chi2

    x = np.asarray(residual, dtype=np.float64) - float(np.mean(residual))
    n = x.size
    h = max(1, min(lags, n // 5))
    denom = float(x @ x)
    if n < 10 or denom == 0.0:
        return 0.0, math.inf
    rho = np.array([float(x[:-k] @ x[k:]) / denom for k in range(1, h + 1)])
    q = float(n * (n + 2) * np.sum(rho**2 / (n - np.arange(1, h + 1))))
    return q, float(chi2.ppf(1.0 - WHITE_ALPHA, h))


@dataclass(frozen=True)
class SignalCheck:
    """The gate's view of one run's one signal.

    :ivar label: ``run signal``.
    :ivar fit_before_pct: fit with the starting values.
    :ivar fit_after_pct: fit with the estimates.
    :ivar rms: residual RMS after the fit, as a fraction of the signal's range.
    :ivar q: its Ljung-Box statistic.
    :ivar q_limit: the chi-square limit of ``q``.
    :ivar floor: an RMS at or below which the residual's colour is accepted
        (:data:`WHITE_FLOOR`; :data:`SEGMENT_FLOOR` for a run replayed in segments).
    """

    label: str
    fit_before_pct: float
    fit_after_pct: float
    rms: float
    q: float
    q_limit: float
    floor: float = WHITE_FLOOR

    @property
    def worse(self) -> bool:
        """Fits worse after than before (beyond the tolerance)."""
        return self.fit_after_pct < self.fit_before_pct - FIT_TOLERANCE_PCT

    @property
    def coloured(self) -> bool:
        """Residual not white, and large enough to matter."""
        return self.q > self.q_limit and self.rms > self.floor

    def describe(self) -> str:
        """E.g. ``roll-impulse roll fit 61.2 % -> 97.6 %, residual coloured (...)``."""
        text = f'{self.label} fit {self.fit_before_pct:.1f} % -> {self.fit_after_pct:.1f} %'
        if self.coloured:
            text += (
                f', residual coloured (Ljung-Box Q {self.q:.3g} > {self.q_limit:.3g}, '
                f'{WHITE_LAGS} lags; RMS {self.rms:.2g} of its range)'
            )
        return text


def refusal(
    value_factor: float, columns: FloatArray, sizes: list[int], checks: list[SignalCheck]
) -> str:
    """Why a parameter that passed the identifiability rules is refused ('' if it is not).

    :param value_factor: estimate / configured value.
    :param columns: the parameter's column of the log-Jacobian at the solution.
    :param sizes: rows of each signal block in ``columns``, in the order of ``checks``.
    :param checks: one per signal block.
    :return: the cause, naming the signals, or ``''``.
    """
    if value_factor <= FACTOR_MIN * (1 + BOUND_MARGIN) or value_factor >= FACTOR_MAX * (
        1 - BOUND_MARGIN
    ):
        return (
            f'at the bound of the search ({value_factor:.3g} x the configured value): '
            'no minimum inside; start from a better guess'
        )
    edges = np.concatenate([[0], np.cumsum(sizes)]).astype(int)
    bad = []
    for (lo, hi), c in zip(itertools.pairwise(edges), checks):
        driven = float(np.sqrt(np.mean(columns[lo:hi] ** 2))) >= MIN_SENSITIVITY
        if driven and (c.worse or c.coloured):
            bad.append(c)
    if not bad:
        return ''
    what = '; '.join(c.describe() for c in bad)
    if any(c.worse for c in bad):
        what = 'the fit made a signal it drives worse: ' + what
    return (
        f'model mismatch: {what}; a parameter outside the fitted set differs, a force the '
        'model lacks acts (a current), or a local minimum?'
    )
