# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Signal handling under the step metrics: input checks, noise estimate, filter, crossings.

The engine of :mod:`~quadfloat_ros.analysis.metrics`, which is the API (the definitions:
docs/paper.md, Table 1's metrics).  scipy's ``savgol_filter`` is the filter; the rest is
ours.  No rclpy.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.signal import savgol_filter

FloatArray = NDArray[np.float64]
Smoothing = str | float | None

#: Fewest samples accepted in a record and in the analysed window after the step.
MIN_SAMPLES = 5
#: Savitzky-Golay polynomial order: cubic keeps peaks and inflexions in place.
_SAVGOL_ORDER = 3
#: Smallest Savitzky-Golay window (samples) of the cubic filter that actually smooths.
_SAVGOL_MIN_WINDOW = 5
#: 'auto' leaves data unsmoothed when noise std is below this fraction of the band.
_AUTO_NOISE_FREE_RATIO = 0.05
#: 'auto' aims for a residual noise std of this fraction of the band half-width: a
#: response grazing the band by 1 % of the step is then 5 residual sigma from it.
_AUTO_RESIDUAL_RATIO = 0.1
#: 'auto' never uses a filter window longer than this fraction of the analysed window.
_AUTO_MAX_WINDOW_FRACTION = 0.02
#: Local maxima within this fraction of the step of the highest sample are refined.
_PEAK_CANDIDATE_TOL = 0.01
#: Refined peaks within this fraction of the step of the highest count as equal.
_PEAK_TIE_TOL = 1e-6
#: A grid is treated as uniform when its steps differ by less than this relative amount.
_UNIFORM_GRID_RTOL = 1e-3
#: Median absolute deviation to standard deviation for Gaussian noise.
_MAD_TO_STD = 1.4826
#: Variance of the third difference of unit white noise: 1 + 9 + 9 + 1.
_THIRD_DIFF_VARIANCE = 20.0


class StepMetricsError(ValueError):
    """Input to the step-metric functions is invalid; the message names the argument."""


# --------------------------------------------------------------------------- validation


def _as_series(name: str, values: ArrayLike) -> FloatArray:
    """A one-dimensional, finite float array, or an error naming ``name``."""
    try:
        arr = np.asarray(values, dtype=float)
    except (TypeError, ValueError) as exc:
        raise StepMetricsError(f'{name}: not convertible to an array of float ({exc})') from exc
    if arr.ndim != 1:
        raise StepMetricsError(f'{name}: must be one-dimensional, got shape {arr.shape}')
    if not np.all(np.isfinite(arr)):
        raise StepMetricsError(
            f'{name}: contains non-finite values at index '
            f'{int(np.flatnonzero(~np.isfinite(arr))[0])}'
        )
    return arr


def _as_time(t: ArrayLike) -> FloatArray:
    arr = _as_series('t', t)
    if arr.size < MIN_SAMPLES:
        raise StepMetricsError(f't: needs at least {MIN_SAMPLES} samples, got {arr.size}')
    steps = np.diff(arr)
    if np.any(steps <= 0.0):
        k = int(np.flatnonzero(steps <= 0.0)[0])
        raise StepMetricsError(
            f't: must be strictly increasing, but t[{k}]={arr[k]!r} and t[{k + 1}]={arr[k + 1]!r}'
        )
    return arr


def _as_signal(name: str, y: ArrayLike, n: int) -> FloatArray:
    arr = _as_series(name, y)
    if arr.size != n:
        raise StepMetricsError(f'{name}: has {arr.size} samples but t has {n}')
    return arr


def _as_finite(name: str, value: float) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise StepMetricsError(f'{name}={value!r}: must be a number') from exc
    if not math.isfinite(v):
        raise StepMetricsError(f'{name}={value!r}: must be finite')
    return v


def _as_positive(name: str, value: float | None) -> float | None:
    if value is None:
        return None
    v = _as_finite(name, value)
    if v <= 0.0:
        raise StepMetricsError(f'{name}={value!r}: must be > 0')
    return v


def _check_rise(rise: tuple[float, float]) -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in rise)
    except (TypeError, ValueError) as exc:
        raise StepMetricsError(f'rise={rise!r}: must be a pair (lo, hi) of fractions') from exc
    if not (0.0 <= lo < hi <= 1.0):
        raise StepMetricsError(f'rise={rise!r}: must satisfy 0 <= lo < hi <= 1')
    return lo, hi


def _check_smoothing(smoothing: Smoothing) -> Smoothing:
    if isinstance(smoothing, bool):
        raise StepMetricsError(
            f"smoothing={smoothing!r}: must be 'auto', None or a window length in s"
        )
    if smoothing is None or isinstance(smoothing, str):
        if smoothing not in (None, 'auto'):
            raise StepMetricsError(
                f"smoothing={smoothing!r}: must be 'auto', None or a window length in s"
            )
        return smoothing
    v = _as_finite('smoothing', smoothing)
    if v < 0.0:
        raise StepMetricsError(f'smoothing={smoothing!r}: window length must be >= 0 s')
    return v


# ---------------------------------------------------------------------- noise and filter


def _uniform_grid(tt: FloatArray, yy: FloatArray) -> tuple[FloatArray | None, FloatArray, float]:
    """Return ``(tu, yu, dt)``: the data on a uniform grid of the median step.

    ``tu`` is ``None`` when the grid already is uniform (``yu`` is then ``yy`` itself);
    otherwise the samples are linearly interpolated onto ``tu`` (jittery, e.g.
    bag-recorded, time stamps), so that sample counts mean the same time everywhere.
    """
    dt = np.diff(tt)
    dt_med = float(np.median(dt))
    if float(np.max(np.abs(dt - dt_med))) <= _UNIFORM_GRID_RTOL * dt_med:
        return None, yy, dt_med
    tu = tt[0] + dt_med * np.arange(int(math.floor((tt[-1] - tt[0]) / dt_med)) + 1)
    return tu, np.interp(tu, tt, yy), dt_med


def estimate_noise_std(t: ArrayLike, y: ArrayLike) -> float:
    """Estimate the standard deviation of white measurement noise on a sampled signal.

    Uses the median absolute third difference: a smooth signal contributes only
    ``y''' dt^3`` to it, white noise ``sqrt(20) sigma``, and the median ignores the few
    samples around a kink or a jump.  A non-uniform grid is first interpolated onto a
    uniform one (otherwise the jitter times the slope would pass for noise); that
    interpolation averages neighbouring samples, so there the estimate is up to about
    30 % low.

    :param t: strictly increasing sample times, s (at least :data:`MIN_SAMPLES`).
    :param y: samples.
    :return: estimated noise standard deviation, in the signal's units (0.0 for
        noise-free or quantised-flat data).
    :raises StepMetricsError: if ``t`` or ``y`` is invalid.
    """
    tt = _as_time(t)
    _, yu, _ = _uniform_grid(tt, _as_signal('y', y, tt.size))
    if yu.size < 4:  # resampling a very jittery short record can leave too few samples
        return 0.0
    d3 = np.diff(yu, n=3)
    return float(_MAD_TO_STD * np.median(np.abs(d3)) / math.sqrt(_THIRD_DIFF_VARIANCE))


def _savgol_window_samples(window_s: float, dt_s: float, n: int) -> int:
    """Odd number of samples of a ``window_s`` window on a grid of step ``dt_s``.

    :return: the window in samples, or 0 when it is too short to smooth.
    """
    w = int(round(window_s / dt_s))
    w = min(w, n if n % 2 == 1 else n - 1)
    if w % 2 == 0:
        w -= 1
    return w if w >= _SAVGOL_MIN_WINDOW else 0


def _savgol(y: FloatArray, w: int) -> FloatArray:
    """Cubic Savitzky-Golay filter of ``w`` samples, edges treated asymmetrically.

    At the start the filter fits the edge samples ('interp'), which is unbiased where a
    response leaves a kink at the step.  At the end, where a settling response is flat,
    it mirrors the data instead: that has about 60 % of the edge noise of 'interp'
    (0.45 against 0.74 sigma for 21 samples), and the end samples decide "settled".
    """
    out = np.asarray(savgol_filter(y, w, _SAVGOL_ORDER, mode='interp'), dtype=float)
    half = w // 2
    # A tail of w + half samples is enough: its own left edge cannot reach the last half.
    tail = savgol_filter(y[-min(y.size, w + half) :], w, _SAVGOL_ORDER, mode='mirror')
    out[-half:] = tail[-half:]
    return out


def smooth_signal(t: ArrayLike, y: ArrayLike, window_s: float) -> FloatArray:
    """Zero-phase cubic Savitzky-Golay smoothing over a window of ``window_s`` seconds.

    The window is rounded to an odd number of samples of the median time step.  A
    non-uniform grid is resampled at its median step, filtered and interpolated back, so
    the window means the same time everywhere.  A window shorter than five samples
    returns the data unchanged.

    :param t: strictly increasing sample times, s.
    :param y: samples.
    :param window_s: filter window length, s (>= 0).
    :return: the smoothed samples (a new array; the input is not modified).
    :raises StepMetricsError: if ``t``/``y`` are invalid or ``window_s`` is negative.
    """
    tt = _as_time(t)
    yy = _as_signal('y', y, tt.size)
    window = _as_finite('window_s', window_s)
    if window < 0.0:
        raise StepMetricsError(f'window_s={window_s!r}: must be >= 0')
    tu, yu, dt_med = _uniform_grid(tt, yy)
    w = _savgol_window_samples(window, dt_med, yu.size)
    if w == 0:
        return yy.copy()
    if tu is None:
        return _savgol(yy, w)
    return np.asarray(np.interp(tt, tu, _savgol(yu, w)), dtype=float)


def _auto_window_s(noise_std: float, band_abs: float, dt_s: float, window_span_s: float) -> float:
    """Shortest Savitzky-Golay window that brings the noise to the target residual."""
    if noise_std <= _AUTO_NOISE_FREE_RATIO * band_abs:
        return 0.0
    # Centre-point noise gain of a quadratic/cubic Savitzky-Golay filter of w samples is
    # about sqrt(9 / (4 w)); solve for w at the wanted residual.
    ratio = noise_std / (_AUTO_RESIDUAL_RATIO * band_abs)
    w = max(float(_SAVGOL_MIN_WINDOW), math.ceil(2.25 * ratio * ratio))
    return min(w * dt_s, _AUTO_MAX_WINDOW_FRACTION * window_span_s)


# ----------------------------------------------------------------------- crossings, peak


def _first_crossing(t: FloatArray, s: FloatArray, level: float, start: int) -> float | None:
    """Interpolated time of the first upward reach of ``level`` at or after ``start``."""
    above = np.flatnonzero(s[start:] >= level)
    if above.size == 0:
        return None
    k = start + int(above[0])
    if k == 0 or s[k - 1] >= level:
        return float(t[k])
    frac = (level - s[k - 1]) / (s[k] - s[k - 1])
    return float(t[k - 1] + frac * (t[k] - t[k - 1]))


def _refine_peak(t: FloatArray, s: FloatArray, k: int) -> tuple[float, float]:
    """Vertex of the parabola through samples ``k-1, k, k+1`` (time, normalised value)."""
    if k == 0 or k == s.size - 1:
        return float(t[k]), float(s[k])
    t0, t1, t2 = t[k - 1], t[k], t[k + 1]
    s0, s1, s2 = s[k - 1], s[k], s[k + 1]
    # Divided differences of the interpolating quadratic s = s1 + b (t - t1) + c (t - t1)^2.
    d01 = (s1 - s0) / (t1 - t0)
    d12 = (s2 - s1) / (t2 - t1)
    c = (d12 - d01) / (t2 - t0)
    if c >= 0.0:
        return float(t1), float(s1)
    b = d01 + c * (t1 - t0)
    dt = min(max(-b / (2.0 * c), t0 - t1), t2 - t1)
    return float(t1 + dt), float(s1 + b * dt + c * dt * dt)


def _find_peak(t: FloatArray, s: FloatArray) -> tuple[float, float]:
    """Time and value of the first highest extreme of ``s``, refined between samples.

    Equal peaks (a sustained oscillation) must give the first one, not whichever the
    sample grid happens to favour; so every local maximum near the top is refined and
    the first within :data:`_PEAK_TIE_TOL` of the highest wins.
    """
    n = s.size
    top = float(np.max(s))
    is_max = np.zeros(n, dtype=bool)
    is_max[1:-1] = (s[1:-1] >= s[:-2]) & (s[1:-1] >= s[2:])
    is_max[0] = s[0] >= s[1]
    is_max[-1] = s[-1] >= s[-2]
    # Refinement moves a value by far less than 1 % of the step; lower maxima cannot win.
    candidates = np.flatnonzero(is_max & (s >= top - _PEAK_CANDIDATE_TOL))
    refined = [_refine_peak(t, s, int(k)) for k in candidates]
    best = max(value for _, value in refined)
    return next(p for p in refined if p[1] >= best - _PEAK_TIE_TOL)


def _rise_times(
    t: FloatArray, s: FloatArray, lo: float, hi: float
) -> tuple[float | None, float | None]:
    """Crossing times of the ``lo`` and then the ``hi`` fraction (0 % is the step itself)."""
    start = 0.0 if lo == 0.0 else _first_crossing(t, s, lo, 0)
    if start is None:
        return None, None
    k_start = min(int(np.searchsorted(t, start, 'left')), s.size - 1)
    return start, _first_crossing(t, s, hi, k_start)


def _band_entry(t: FloatArray, err: FloatArray, band_abs: float) -> float | None:
    """Interpolated time of the entry into ``|err| <= band_abs`` after its last exit.

    :return: the entry time, 0.0 if never outside, ``None`` if outside at the end.
    """
    outside = np.flatnonzero(np.abs(err) > band_abs)
    if outside.size == 0:
        return 0.0
    j = int(outside[-1])
    if j == err.size - 1:
        return None
    # Crossing of the band edge on the side where the response last was outside.
    edge = math.copysign(band_abs, err[j])
    frac = (err[j] - edge) / (err[j] - err[j + 1])
    return float(t[j] + frac * (t[j + 1] - t[j]))
