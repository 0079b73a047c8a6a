# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The disturbance estimate of a recorded run against the truth the plant published.

``disturbance/estimate`` (the ``disturbance_estimator`` node's) and ``sim/disturbance``
(the plant's: the water's true wrench), both ``WrenchStamped`` in odom, matched by header
stamp; the error's RMS on force x, y and torque z after the estimator has settled
(docs/disturbances.md, Seen).  ``quadfloat analyze`` prints it and draws
:func:`~quadfloat_ros.analysis.plotting.draw_disturbance`.  Ours: the pairing and the
settling window; the arrays are numpy's.  No rclpy.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from quadfloat_ros.analysis.series import (
    FloatArray,
    PathLike,
    ReplayError,
    find_namespace,
    match_by_stamp,
    open_reader,
    read_series,
)
from quadfloat_ros.bag import BagReader, MissingTopicError
from quadfloat_ros.sim.schedule import NS_PER_S

__all__ = [
    'ESTIMATE_TOPIC',
    'TRUTH_TOPIC',
    'AXES',
    'DisturbanceComparison',
    'has_disturbance',
    'compare_disturbance',
    'default_settle_s',
]

#: The estimator's output and the plant's truth (relative names).
ESTIMATE_TOPIC = 'disturbance/estimate'
TRUTH_TOPIC = 'sim/disturbance'
#: The compared components: name, unit, the WrenchStamped field.
AXES: tuple[tuple[str, str, str], ...] = (
    ('force_x', 'N', 'force.x'),
    ('force_y', 'N', 'force.y'),
    ('torque_z', 'N m', 'torque.z'),
)


def _planar(msg: Any) -> list[float]:
    f, t = msg.wrench.force, msg.wrench.torque
    return [f.x, f.y, t.z]


_PLANAR = (tuple(name for name, _, _ in AXES), _planar)


@dataclass(frozen=True)
class DisturbanceComparison:
    """The estimate and the truth at the estimate's stamps.

    :ivar t_s: the matched stamps, s.
    :ivar estimate: ``(len(t_s), 3)`` force x, y (N), torque z (N m).
    :ivar truth: the same of ``sim/disturbance``.
    :ivar settle_s: the errors are taken from the first estimate + ``settle_s`` on.
    :ivar rms_error: RMS of ``estimate - truth`` per axis after the settling.
    :ivar mean_error: mean of ``estimate - truth`` per axis there (the bias).
    :ivar rms_truth: RMS of the truth per axis in the same window (the scale).
    :ivar unmatched: estimates with no truth at their stamp.
    """

    t_s: FloatArray
    estimate: FloatArray
    truth: FloatArray
    settle_s: float
    rms_error: tuple[float, float, float]
    mean_error: tuple[float, float, float]
    rms_truth: tuple[float, float, float]
    unmatched: int

    @property
    def settled(self) -> FloatArray:
        """Which samples are after the settling (boolean mask)."""
        return self.t_s >= self.t_s[0] + self.settle_s

    def table(self) -> str:
        """The RMS errors, one line per axis."""
        lines = [
            f'disturbance estimate against sim/disturbance, after {self.settle_s:.2f} s of '
            f'settling ({int(self.settled.sum())} of {self.t_s.size} estimates):'
        ]
        for (_, unit, field), err, bias, scale in zip(
            AXES, self.rms_error, self.mean_error, self.rms_truth
        ):
            lines.append(
                f'  {field:<9} RMS error {err:.4g} {unit}, mean error {bias:.3g} {unit} '
                f'(RMS of the truth {scale:.4g} {unit})'
            )
        return '\n'.join(lines)

    def as_dict(self) -> dict[str, Any]:
        """The numbers, for ``--json``."""
        return {
            'settle_s': self.settle_s,
            'samples': int(self.t_s.size),
            'settled_samples': int(self.settled.sum()),
            'unmatched': self.unmatched,
            'rms_error': {name: e for (name, _, _), e in zip(AXES, self.rms_error)},
            'mean_error': {name: e for (name, _, _), e in zip(AXES, self.mean_error)},
            'rms_truth': {name: s for (name, _, _), s in zip(AXES, self.rms_truth)},
        }


def has_disturbance(topics: Mapping[str, Any] | list[str], namespace: str = '') -> bool:
    """Whether a bag's topics hold both the estimate and the truth (under ``namespace``)."""
    return all(f'{namespace}/{t}' in topics for t in (ESTIMATE_TOPIC, TRUTH_TOPIC))


def default_settle_s() -> float:
    """The estimator's slowest 2 % settling time of the default configuration (s)."""
    from quadfloat_ros.control.disturbance_observer import DisturbanceEstimator
    from quadfloat_ros.params import load_config

    axes = DisturbanceEstimator.from_config(load_config()).observer.axes.values()
    return max(a.settling_time_s() for a in axes)


def compare_disturbance(
    bag: PathLike | BagReader, *, namespace: str | None = None, settle_s: float | None = None
) -> DisturbanceComparison:
    """Read the estimate and the truth of a bag and compare them.

    :param bag: a bag directory or an open reader.
    :param namespace: the vehicle's namespace (default: the only one in the bag).
    :param settle_s: seconds after the first estimate left out of the RMS (``None``:
        :func:`default_settle_s`).
    :return: the comparison.
    :raises MissingTopicError: the bag lacks either topic.
    :raises ReplayError: no stamp in common, a negative ``settle_s``, or nothing left
        after the settling.
    """
    if settle_s is None:
        settle_s = default_settle_s()
    if not settle_s >= 0.0:
        raise ReplayError(f'settle_s = {settle_s}: must be >= 0 s')
    reader, owned = open_reader(bag)
    try:
        ns = find_namespace(list(reader.topics), ESTIMATE_TOPIC, namespace)
        est, truth = f'{ns}/{ESTIMATE_TOPIC}', f'{ns}/{TRUTH_TOPIC}'
        if truth not in reader.topics:
            raise MissingTopicError(
                f'bag {reader.source} has {est} but no {truth} (the plant publishes it '
                'with a current or waves on): nothing to compare the estimate with',
                path=reader.source,
                topics=[truth],
            )
        s = read_series(reader, [est, truth], extractors={est: _PLANAR, truth: _PLANAR})
    finally:
        if owned:
            reader.close()
    m = match_by_stamp(s[est], s[truth])
    if m.t_ns.size == 0:
        raise ReplayError(f'{est} and {truth} share no stamp: nothing to compare')
    t_s = m.t_ns.astype(np.float64) / NS_PER_S
    window = t_s >= t_s[0] + settle_s
    if not window.any():
        raise ReplayError(
            f'no estimate after {settle_s:g} s of settling (the estimates span '
            f'{t_s[-1] - t_s[0]:.2f} s)'
        )
    err = np.sqrt(np.mean((m.a[window] - m.b[window]) ** 2, axis=0))
    bias = np.mean(m.a[window] - m.b[window], axis=0)
    scale = np.sqrt(np.mean(m.b[window] ** 2, axis=0))
    return DisturbanceComparison(
        t_s,
        m.a,
        m.b,
        float(settle_s),
        (float(err[0]), float(err[1]), float(err[2])),
        (float(bias[0]), float(bias[1]), float(bias[2])),
        (float(scale[0]), float(scale[1]), float(scale[2])),
        int(m.only_a.size),
    )
