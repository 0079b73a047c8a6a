# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""What a bag says about a run: arrays by stamp, model validation, step metrics.

The face of :mod:`~quadfloat_ros.analysis.series` (topics as arrays by header stamp, fit
and NRMSE) and :mod:`~quadfloat_ros.analysis.validation` (the model driven by the
recorded thrusts), with the step analysis (:func:`analyze_steps`) here; every name is
importable from this module.  ``quadfloat validate`` and ``analyze``: docs/bags.md.
No rclpy.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from quadfloat_ros.analysis.metrics import StepMetrics, StepMetricsError, staircase_metrics
from quadfloat_ros.analysis.series import (
    TOPICS,
    FloatArray,
    IntArray,
    PathLike,
    ReplayError,
    Series,
    find_namespace,
    open_reader,
    read_series,
    zero_order_hold,
)
from quadfloat_ros.bag import BagReader, MissingTopicError
from quadfloat_ros.sim.schedule import NS_PER_S

__all__ = ['StepRow', 'StepAnalysis', 'analyze_steps', 'analyze_bag']


# ----------------------------------------------------------------------------- steps
@dataclass(frozen=True)
class StepRow:
    """One step of one signal.

    :ivar signal: ``x``, ``y`` or ``yaw``.
    :ivar unit: ``m`` or ``rad``.
    :ivar metrics: rise, peak and settling figures.
    """

    signal: str
    unit: str
    metrics: StepMetrics


@dataclass(frozen=True)
class StepAnalysis:
    """Outcome of :func:`analyze_steps`.

    :ivar source: ``'ground_truth'`` or ``'sensors'``.
    :ivar rows: every analysed step, by signal then time.
    :ivar skipped: one sentence per step that could not be analysed.
    :ivar traces: ``{signal: (t_s, reference, response)}`` for plots.
    """

    source: str
    rows: tuple[StepRow, ...]
    skipped: tuple[str, ...]
    traces: Mapping[str, tuple[FloatArray, FloatArray, FloatArray]] = field(default_factory=dict)

    def table(self) -> str:
        """Return the steps as a text table in the paper's Table 1 terms.

        :return: lines for a terminal.
        """
        head = (
            f'{"signal":<6} {"step at s":>9} {"from":>8} {"to":>8} {"rise s":>8} '
            f'{"peak s":>8} {"peak":>9} {"overshoot %":>11} {"settling s":>11}'
        )
        lines = [head]
        for r in self.rows:
            m = r.metrics
            rise = f'{m.rise_time_s:8.2f}' if m.rise_time_s is not None else f'{"-":>8}'
            lines.append(
                f'{r.signal:<6} {m.step_time_s:9.2f} {m.initial_value:8.4f} '
                f'{m.target:8.4f} {rise} {m.peak_time_s:8.2f} {m.peak:9.4f} '
                f'{m.overshoot_pct:11.1f} {m.format_settling():>11}'
            )
        lines += [f'skipped: {s}' for s in self.skipped]
        return '\n'.join(lines)


def analyze_steps(
    setpoint: Series,
    responses: Mapping[str, tuple[IntArray, FloatArray]],
    source: str = 'ground_truth',
    **metric_kwargs: Any,
) -> StepAnalysis:
    """Step metrics of every setpoint step against the response of the same signal.

    :param setpoint: ``setpoint`` (columns x, y, yaw), each value holding from its stamp.
    :param responses: ``{signal: (t_ns, y)}`` for signals among x, y, yaw.
    :param source: where the responses come from (reported).
    :param metric_kwargs: passed to :func:`~quadfloat_ros.analysis.metrics.staircase_metrics`
        (``rise``, ``settling_band``, ``smoothing``...).
    :return: the steps, the ones skipped (with why) and the traces.
    :raises ReplayError: no setpoint.
    """
    if len(setpoint) == 0:
        raise ReplayError(f'topic {setpoint.topic} has no setpoint')
    rows: list[StepRow] = []
    skipped: list[str] = []
    traces: dict[str, tuple[FloatArray, FloatArray, FloatArray]] = {}
    for signal, unit in (('x', 'm'), ('y', 'm'), ('yaw', 'rad')):
        if signal not in responses:
            continue
        t_ns, y = responses[signal]
        t_ns = np.asarray(t_ns, dtype=np.int64)
        y = np.asarray(y, dtype=np.float64)
        ref_values = setpoint.column(signal)
        if signal == 'yaw':
            y = np.unwrap(y)
            ref_values = np.unwrap(ref_values)
        ref = zero_order_hold(setpoint.t_ns, ref_values, t_ns)
        t_s = t_ns.astype(np.float64) / NS_PER_S
        traces[signal] = (t_s, ref, y)
        if t_s.size < 5 or float(np.ptp(ref)) == 0.0:
            continue
        try:
            found = staircase_metrics(t_s, y, ref, **metric_kwargs)
        except StepMetricsError as exc:
            skipped.append(f'{signal}: {exc}')
            continue
        rows += [StepRow(signal, unit, m) for m in found]
    return StepAnalysis(source, tuple(rows), tuple(skipped), traces)


def analyze_bag(
    bag: PathLike | BagReader, *, namespace: str | None = None, **metric_kwargs: Any
) -> StepAnalysis:
    """Run :func:`analyze_steps` on a bag: setpoints against ground truth or sensors.

    The response is ``sim/ground_truth`` when the bag has it, else ``lidar/pose`` (x, y)
    and ``imu/data`` (yaw), as on the real vehicle.

    :param bag: a bag directory or an open reader.
    :param namespace: the vehicle's namespace (default: the only one in the bag).
    :param metric_kwargs: passed to :func:`analyze_steps`.
    :return: the analysis.
    :raises BagError: the bag cannot be read, or lacks the setpoint or every response.
    :raises ReplayError: see :func:`analyze_steps`.
    """
    reader, owned = open_reader(bag)
    try:
        names = list(reader.topics)
        ns = find_namespace(names, TOPICS['setpoint'], namespace)
        sp, truth = f'{ns}/{TOPICS["setpoint"]}', f'{ns}/{TOPICS["truth"]}'
        pose, imu = f'{ns}/{TOPICS["pose"]}', f'{ns}/{TOPICS["imu"]}'
        if truth in names:
            s = read_series(reader, [sp, truth])
            g = s[truth]
            responses = {k: (g.t_ns, g.column(k)) for k in ('x', 'y', 'yaw')}
            source = 'ground_truth'
        else:
            present = [t for t in (pose, imu) if t in names]
            if not present:
                raise MissingTopicError(
                    f'bag {reader.source} has no response to the '
                    f'setpoints: none of {truth}, {pose}, {imu}',
                    path=reader.source,
                    topics=[truth, pose, imu],
                )
            s = read_series(reader, [sp] + present)
            responses = {}
            if pose in s:
                responses['x'] = (s[pose].t_ns, s[pose].column('x'))
                responses['y'] = (s[pose].t_ns, s[pose].column('y'))
            if imu in s:
                responses['yaw'] = (s[imu].t_ns, s[imu].column('yaw'))
            source = 'sensors'
        return analyze_steps(s[sp], responses, source, **metric_kwargs)
    finally:
        if owned:
            reader.close()
