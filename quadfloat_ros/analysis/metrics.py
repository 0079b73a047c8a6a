# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Step-response metrics of a recorded time series, as the paper's Table 1 reports them.

:func:`step_metrics` and :func:`staircase_metrics`: the 0-100 % rise time, peak time,
peak and 2 % settling time, interpolated so that no result depends on the time grid, with
noise handled by an automatic zero-phase filter; the definitions: docs/paper.md, Table 1's
metrics.  The checks, the filter and the crossings are in
:mod:`~quadfloat_ros.analysis.signals`.  No rclpy.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from quadfloat_ros.analysis.signals import (
    MIN_SAMPLES,
    FloatArray,
    Smoothing,
    StepMetricsError,
    _as_finite,
    _as_positive,
    _as_signal,
    _as_time,
    _auto_window_s,
    _band_entry,
    _check_rise,
    _check_smoothing,
    _find_peak,
    _rise_times,
    _savgol_window_samples,
    estimate_noise_std,
    smooth_signal,
)

__all__ = [
    'StepMetricsError',
    'StepMetrics',
    'StepSegment',
    'step_metrics',
    'segment_steps',
    'staircase_metrics',
    'deviation_pct',
    'estimate_noise_std',
    'smooth_signal',
    'MIN_SAMPLES',
    'DEFAULT_WINDOW_FRACTION',
    'DEFAULT_HOLD_FRACTION',
]

#: Default length of the windows averaged for the initial and final values, as a fraction
#: of the analysed window (step to end): averages noise, yet short against the response.
DEFAULT_WINDOW_FRACTION = 0.1
#: Default time the response must stay in the band before the end of the record to count
#: as settled, as a fraction of the analysed window.
DEFAULT_HOLD_FRACTION = 0.05


@dataclass(frozen=True)
class StepMetrics:
    """Metrics of one step response.

    ``step_time_s`` and ``end_time_s`` are absolute times, as passed to
    :func:`step_metrics`; every other time is measured from the step.

    :ivar rise_time_s: time from the ``rise[0]`` crossing to the ``rise[1]`` crossing
        (0-100 %: step to first crossing of the target); ``None`` if never reached.
    :ivar rise_start_s: time of the ``rise[0]`` crossing (0.0 for the 0-100 % definition).
    :ivar rise_end_s: time of the ``rise[1]`` crossing, ``None`` if never reached.
    :ivar peak_time_s: time of the extreme in the direction of the step.
    :ivar peak: absolute value of the response at that extreme, in signal units
        (0.16 m for a 0.1 m step from 0 that overshoots by 60 %).
    :ivar peak_value: the signed response value at the extreme.
    :ivar overshoot_pct: excursion beyond the target in % of the step size (>= 0).
    :ivar undershoot_pct: largest excursion against the step direction, % of the step.
    :ivar settling_time_s: entry into the band for good; ``None`` when not settled.
    :ivar settled: the response stays within the band until the end of the window.
    :ivar final_value: mean of the response over the final window.
    :ivar initial_value: response level before the step.
    :ivar target: the step's final reference value.
    :ivar step_size: ``target - initial_value``.
    :ivar step_time_s: absolute time of the step.
    :ivar end_time_s: absolute end of the analysed window (the run's end, or the next
        stair's step); :attr:`window_s` after the step is what the paper prints in
        parentheses when the response never settled.
    :ivar rise_limits: the ``rise`` fractions used.
    :ivar settling_band: the band half-width as a fraction of ``|step_size|``.
    :ivar smoothing_window_s: length of the Savitzky-Golay window used (0.0: none).
    :ivar noise_std: estimated noise standard deviation of the window, signal units.
    """

    rise_time_s: float | None
    rise_start_s: float | None
    rise_end_s: float | None
    peak_time_s: float
    peak: float
    peak_value: float
    overshoot_pct: float
    undershoot_pct: float
    settling_time_s: float | None
    settled: bool
    final_value: float
    initial_value: float
    target: float
    step_size: float
    step_time_s: float
    end_time_s: float
    rise_limits: tuple[float, float]
    settling_band: float
    smoothing_window_s: float
    noise_std: float

    @property
    def window_s(self) -> float:
        """Length of the analysed window after the step, s."""
        return self.end_time_s - self.step_time_s

    @property
    def settling_report_s(self) -> float:
        """Settling time, or the window's end time when the response never settled.

        This is the number the paper's Table 1 uses (in parentheses when not settled) and
        from which it computes the percentage deviation.

        :return: time in s from the step.
        """
        if self.settling_time_s is not None:
            return self.settling_time_s
        return self.window_s

    def format_settling(self, digits: int = 2) -> str:
        """Format the settling time as the paper prints it.

        :param digits: decimals to print.
        :return: e.g. ``'148.00'`` when settled, ``'(71.35)'`` when not.
        """
        text = f'{self.settling_report_s:.{digits}f}'
        return text if self.settled else f'({text})'

    def as_dict(self) -> dict[str, Any]:
        """Return the fields as a plain dictionary (for logs and JSON).

        :return: field name to value.
        """
        return asdict(self)


class StepSegment(NamedTuple):
    """One step of a piecewise-constant reference.

    :ivar start_time: time of the first sample at the new value, s.
    :ivar end_time: time of the next step, or of the last sample, s.
    :ivar initial_ref: reference value before the step.
    :ivar target_ref: reference value after the step.
    """

    start_time: float
    end_time: float
    initial_ref: float
    target_ref: float


# -------------------------------------------------------------------------------- API


def step_metrics(
    t: ArrayLike,
    y: ArrayLike,
    *,
    step_time_s: float | None = None,
    initial: float | None = None,
    target: float | None = None,
    reference: ArrayLike | None = None,
    rise: tuple[float, float] = (0.0, 1.0),
    settling_band: float = 0.02,
    smoothing: Smoothing = 'auto',
    end_time_s: float | None = None,
    initial_window_s: float | None = None,
    final_window_s: float | None = None,
    min_hold_s: float | None = None,
) -> StepMetrics:
    """Compute rise, peak and settling metrics of one step response.

    :param t: strictly increasing sample times, s (at least :data:`MIN_SAMPLES`).
    :param y: response samples, same length as ``t``.
    :param step_time_s: absolute time of the step; default: the first step of
        ``reference`` if given, else ``t[0]``.
    :param initial: level before the step; default: mean of the response over
        ``initial_window_s`` before the step (the response at the step if there are no
        earlier samples).
    :param target: the step's final reference value; default: ``reference`` just after
        the step if given, else :attr:`StepMetrics.final_value`.
    :param reference: optional reference samples (same length as ``t``).
    :param rise: (lo, hi) fractions of the step; (0, 1) is the paper's 0-100 %,
        (0.1, 0.9) the usual 10-90 %.
    :param settling_band: band half-width as a fraction of the step size (paper: 2 %).
    :param smoothing: ``'auto'`` (see module docstring), ``None``/0 for none, or a
        Savitzky-Golay window length in s.
    :param end_time_s: absolute end of the analysed window (default ``t[-1]``).
    :param initial_window_s: length of the window averaged for ``initial``;
        default :data:`DEFAULT_WINDOW_FRACTION` of the analysed window.
    :param final_window_s: length of the window averaged for ``final_value``; same default.
    :param min_hold_s: time the response must stay in the band before the window's end to
        count as settled; default :data:`DEFAULT_HOLD_FRACTION` of the analysed window.
    :return: the metrics.
    :raises StepMetricsError: (a ValueError) naming the argument that is invalid: ``t`` not
        strictly increasing / finite / long enough, ``y`` or ``reference`` of another
        length or non-finite, ``step_time_s`` or ``end_time_s`` outside the record or
        leaving fewer than :data:`MIN_SAMPLES` samples, a zero step size, a bad ``rise``,
        ``settling_band``, ``smoothing`` or window length.
    """
    tt = _as_time(t)
    yy = _as_signal('y', y, tt.size)
    lo_frac, hi_frac = _check_rise(rise)
    band = _as_finite('settling_band', settling_band)
    if not (0.0 < band < 1.0):
        raise StepMetricsError(f'settling_band={settling_band!r}: must be in (0, 1)')
    smoothing = _check_smoothing(smoothing)
    initial_window = _as_positive('initial_window_s', initial_window_s)
    final_window = _as_positive('final_window_s', final_window_s)
    if min_hold_s is not None and _as_finite('min_hold_s', min_hold_s) < 0.0:
        raise StepMetricsError(f'min_hold_s={min_hold_s!r}: must be >= 0')

    ref_target: float | None = None
    if reference is not None:
        rr = _as_signal('reference', reference, tt.size)
        if step_time_s is None:
            segments = segment_steps(tt, rr)
            if not segments:
                raise StepMetricsError('reference: has no step; pass step_time_s')
            step_time_s = segments[0].start_time
        k_ref = int(np.searchsorted(tt, _as_finite('step_time_s', step_time_s), 'left'))
        ref_target = float(rr[min(k_ref, tt.size - 1)])
    t_step = float(tt[0]) if step_time_s is None else _as_finite('step_time_s', step_time_s)
    if not (tt[0] <= t_step < tt[-1]):
        raise StepMetricsError(
            f'step_time_s={t_step!r}: must lie in the record [{tt[0]!r}, {tt[-1]!r})'
        )
    t_end = float(tt[-1]) if end_time_s is None else _as_finite('end_time_s', end_time_s)
    if not (t_step < t_end <= tt[-1]):
        raise StepMetricsError(f'end_time_s={t_end!r}: must lie in ({t_step!r}, {tt[-1]!r}]')
    k0 = int(np.searchsorted(tt, t_step, 'left'))
    k1 = int(np.searchsorted(tt, t_end, 'right'))
    if k1 - k0 < MIN_SAMPLES:
        raise StepMetricsError(
            f'step_time_s={t_step!r}, end_time_s={t_end!r}: leave '
            f'{k1 - k0} samples, need at least {MIN_SAMPLES}'
        )
    span = t_end - t_step
    w_init = DEFAULT_WINDOW_FRACTION * span if initial_window is None else initial_window
    w_final = DEFAULT_WINDOW_FRACTION * span if final_window is None else final_window
    hold = DEFAULT_HOLD_FRACTION * span if min_hold_s is None else float(min_hold_s)
    if target is None:
        target = ref_target
    target_v = None if target is None else _as_finite('target', target)
    initial_v = None if initial is None else _as_finite('initial', initial)

    # Index ranges of the averaging windows: before the step, and at the window's end.
    i_lo = int(np.searchsorted(tt, t_step - w_init, 'left'))
    f_lo = min(int(np.searchsorted(tt, t_end - w_final, 'left')), k1 - 1)

    def levels(sig: FloatArray) -> tuple[float, float, float]:
        init = initial_v
        if init is None:
            # At least the last sample before the step; the step's own sample if none.
            init = float(np.mean(sig[min(i_lo, k0 - 1) : k0])) if k0 > 0 else float(sig[k0])
        final = float(np.mean(sig[f_lo:k1]))
        return init, final, final if target_v is None else target_v

    # First pass on the raw data: the step size sets the band, the band sets how much
    # noise is acceptable, and that sets the filter.
    init_raw, _, target_raw = levels(yy)
    if target_raw == init_raw:
        raise StepMetricsError(f'target={target_raw!r}, initial={init_raw!r}: step size is zero')
    noise = estimate_noise_std(tt[k0:k1], yy[k0:k1])
    dt_med = float(np.median(np.diff(tt)))
    if smoothing == 'auto':
        window_s = _auto_window_s(noise, band * abs(target_raw - init_raw), dt_med, span)
    else:
        window_s = 0.0 if smoothing is None else float(smoothing)
    # Report the window actually applied (odd samples; 0 when too short to smooth).
    window_s = _savgol_window_samples(window_s, dt_med, tt.size) * dt_med
    ys = smooth_signal(tt, yy, window_s) if window_s > 0.0 else yy

    init_v, final_v, target_f = levels(ys)
    step = target_f - init_v
    if step == 0.0:
        raise StepMetricsError(f'target={target_f!r}, initial={init_v!r}: step size is zero')
    tw = tt[k0:k1] - t_step
    s = (ys[k0:k1] - init_v) / step

    rise_start, rise_end = _rise_times(tw, s, lo_frac, hi_frac)
    rise_time = None if rise_end is None or rise_start is None else rise_end - rise_start
    peak_time, s_peak = _find_peak(tw, s)
    peak_value = init_v + s_peak * step
    settling = _band_entry(tw, ys[k0:k1] - target_f, band * abs(step))
    # Passing through the band just before the record ends is not settling.
    settled = settling is not None and (span - settling) >= hold
    return StepMetrics(
        rise_time_s=rise_time,
        rise_start_s=rise_start,
        rise_end_s=rise_end,
        peak_time_s=peak_time,
        peak=abs(peak_value),
        peak_value=peak_value,
        overshoot_pct=100.0 * max(0.0, s_peak - 1.0),
        undershoot_pct=100.0 * max(0.0, -float(np.min(s))),
        settling_time_s=settling if settled else None,
        settled=settled,
        final_value=final_v,
        initial_value=init_v,
        target=target_f,
        step_size=step,
        step_time_s=t_step,
        end_time_s=t_end,
        rise_limits=(lo_frac, hi_frac),
        settling_band=band,
        smoothing_window_s=window_s,
        noise_std=noise,
    )


def segment_steps(
    t: ArrayLike, reference: ArrayLike, *, atol: float | None = None
) -> list[StepSegment]:
    """Find the steps of a piecewise-constant reference (e.g. the paper's psi staircase).

    A step is a change between consecutive samples larger than ``atol``; changes on
    consecutive samples (a transition spread over a few samples by resampling) are merged
    into one step.  The step time is the first sample at the new value (zero-order hold:
    that is when a controller sampling the reference sees it).

    :param t: strictly increasing sample times, s.
    :param reference: reference samples, same length.
    :param atol: smallest change counted as a step; default 1e-6 of the reference's
        peak-to-peak range.
    :return: one :class:`StepSegment` per step, in time order, each ending at the next
        step (the last at ``t[-1]``); empty for a constant reference.
    :raises StepMetricsError: if ``t`` or ``reference`` is invalid or ``atol`` < 0.
    """
    tt = _as_time(t)
    rr = _as_signal('reference', reference, tt.size)
    ptp = float(np.ptp(rr))
    tol = 1e-6 * ptp if atol is None else _as_finite('atol', atol)
    if tol < 0.0:
        raise StepMetricsError(f'atol={atol!r}: must be >= 0')
    if ptp == 0.0:
        return []
    changed = np.flatnonzero(np.abs(np.diff(rr)) > tol)
    if changed.size == 0:
        return []
    # Group runs of consecutive changing samples into one transition [first, last].
    breaks = np.flatnonzero(np.diff(changed) > 1)
    firsts = np.concatenate(([changed[0]], changed[breaks + 1]))
    lasts = np.concatenate((changed[breaks], [changed[-1]]))
    starts = [float(tt[k + 1]) for k in firsts]
    ends = starts[1:] + [float(tt[-1])]
    return [
        StepSegment(
            start_time=st, end_time=en, initial_ref=float(rr[a]), target_ref=float(rr[b + 1])
        )
        for st, en, a, b in zip(starts, ends, firsts, lasts)
    ]


def staircase_metrics(
    t: ArrayLike,
    y: ArrayLike,
    reference: ArrayLike,
    *,
    atol: float | None = None,
    initial_from_reference: bool = False,
    **kwargs: Any,
) -> list[StepMetrics]:
    """Compute :func:`step_metrics` for every stair of a piecewise-constant reference.

    Each stair is analysed on its own window, from its step to the next step; its target
    is the reference after the step and its initial value the measured response before
    it (or the reference before it with ``initial_from_reference``).  A stair too short
    to analyse (fewer than :data:`MIN_SAMPLES` samples) raises, as in :func:`step_metrics`.

    :param t: strictly increasing sample times, s.
    :param y: response samples.
    :param reference: reference samples.
    :param atol: passed to :func:`segment_steps`.
    :param initial_from_reference: use the reference's previous value as ``initial``.
    :param kwargs: other keyword arguments of :func:`step_metrics` (``rise``,
        ``settling_band``, ``smoothing``, windows); not the per-stair ones.
    :return: one :class:`StepMetrics` per stair, in time order.
    :raises StepMetricsError: for invalid inputs, or a per-stair keyword in ``kwargs``.
    """
    for name in ('step_time_s', 'end_time_s', 'target', 'reference', 'initial'):
        if name in kwargs:
            raise StepMetricsError(f'{name}: set per stair by staircase_metrics; do not pass it')
    tt = _as_time(t)
    yy = _as_signal('y', y, tt.size)
    return [
        step_metrics(
            tt,
            yy,
            step_time_s=seg.start_time,
            end_time_s=seg.end_time,
            target=seg.target_ref,
            initial=seg.initial_ref if initial_from_reference else None,
            **kwargs,
        )
        for seg in segment_steps(tt, reference, atol=atol)
    ]


def deviation_pct(reference: float, other: float) -> float:
    """Percentage deviation of ``other`` from ``reference``, as Table 1's last column.

    For a run that never settled, pass :attr:`StepMetrics.settling_report_s` (the figure
    the paper prints in parentheses): ``deviation_pct(148, 71.35)`` is 51.79 %.

    :param reference: the reference figure (the paper uses the simulation's).
    :param other: the figure compared with it.
    :return: ``100 * |other - reference| / |reference|``.
    :raises StepMetricsError: if ``reference`` is zero or either value is not finite.
    """
    ref = _as_finite('reference', reference)
    val = _as_finite('other', other)
    if ref == 0.0:
        raise StepMetricsError('reference=0.0: a deviation from zero is undefined')
    return 100.0 * abs(val - ref) / abs(ref)
