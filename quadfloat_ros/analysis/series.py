# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""What a bag says about a run, as arrays: topics by header stamp, matched and compared.

:func:`read_series` (one row per header stamp, the last message of a stamp wins),
:func:`read_motion`, and :func:`match_by_stamp`, :func:`nrmse`, :func:`fit_percent`
(``fit = 100 (1 - NRMSE)``, as MATLAB's ``compare``); docs/bags.md, Validate.  Part of
:mod:`~quadfloat_ros.analysis.replay`, which re-exports every name.  No rclpy.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
import math
from pathlib import Path
from typing import Any
import warnings

import numpy as np
from numpy.typing import NDArray

from quadfloat_ros.analysis.errors import ReplayError
from quadfloat_ros.bag import (
    BagReader,
    CorruptBagError,
    MissingTopicError,
    UnknownMessageTypeError,
    open_bag,
)
from quadfloat_ros.model.geometry import euler_from_quaternion
from quadfloat_ros.safety.limits import MOTOR_NAMES
from quadfloat_ros.sim.schedule import NS_PER_S

__all__ = [
    'ReplayError',
    'ReplayWarning',
    'Series',
    'StampMatch',
    'TOPICS',
    'EXTRACTORS',
    'MIN_RANGE',
    'find_namespace',
    'read_series',
    'read_motion',
    'match_by_stamp',
    'nrmse',
    'fit_percent',
    'zero_order_hold',
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
PathLike = str | Path

#: Smallest range (max - min) of a recorded signal, by unit, for which an NRMSE and a
#: fit are reported: a tenth of what the vehicle's sensors resolve (VL53L0X 1 mm,
#: BNO055 1/16 deg = 1.1e-3 rad).  Below it ``||y - mean(y)||`` is rounding or sensor
#: noise and the NRMSE a meaningless number (1e10 for a yaw that stays within 1e-6 rad).
MIN_RANGE: Mapping[str, float] = {'m': 1e-4, 'rad': 1e-4}

#: Relative topic names of the graph that replay, validation and analysis read.
TOPICS: Mapping[str, str] = {
    'thrust': 'motors/thrust_cmd',
    'truth': 'sim/ground_truth',
    'imu': 'imu/data',
    'imu_raw': 'imu/raw',
    'pose': 'lidar/pose',
    'setpoint': 'setpoint',
    'wrench': 'cmd_wrench',
    'achieved': 'mixer/achieved_wrench',
    'front': 'lidar/front/range',
    'left': 'lidar/left/range',
}


class ReplayWarning(UserWarning):
    """Part of a bag was unusable (undecodable messages) and was left out."""


# ----------------------------------------------------------------------------- series
@dataclass(frozen=True)
class Series:
    """Samples of one topic by header stamp.

    :ivar topic: the bag topic.
    :ivar columns: names of the value columns.
    :ivar t_ns: header stamps, ns, strictly increasing.
    :ivar values: shape ``(len(t_ns), len(columns))``.
    """

    topic: str
    columns: tuple[str, ...]
    t_ns: IntArray
    values: FloatArray

    @property
    def t_s(self) -> FloatArray:
        """Stamps in s."""
        return self.t_ns.astype(np.float64) / NS_PER_S

    def column(self, name: str) -> FloatArray:
        """Return one column by name.

        :param name: one of :attr:`columns`.
        :return: the column (a copy).
        :raises ReplayError: unknown column.
        """
        if name not in self.columns:
            raise ReplayError(
                f'topic {self.topic}: no column {name!r} (has {", ".join(self.columns)})'
            )
        return self.values[:, self.columns.index(name)].copy()

    def __len__(self) -> int:
        """Number of samples."""
        return int(self.t_ns.size)


def _stamp(msg: Any) -> int:
    return int(msg.header.stamp.sec) * NS_PER_S + int(msg.header.stamp.nanosec)


def _quat(q: Any) -> tuple[float, float, float, float]:
    return (float(q.x), float(q.y), float(q.z), float(q.w))


def _odometry(msg: Any) -> list[float]:
    p = msg.pose.pose
    roll, pitch, yaw = euler_from_quaternion(_quat(p.orientation))
    v, w = msg.twist.twist.linear, msg.twist.twist.angular
    return [
        p.position.x,
        p.position.y,
        p.position.z,
        roll,
        pitch,
        yaw,
        v.x,
        v.y,
        v.z,
        w.x,
        w.y,
        w.z,
    ]


def _imu(msg: Any) -> list[float]:
    roll, pitch, yaw = euler_from_quaternion(_quat(msg.orientation))
    w, a = msg.angular_velocity, msg.linear_acceleration
    return [roll, pitch, yaw, w.x, w.y, w.z, a.x, a.y, a.z]


def _pose(pose: Any) -> list[float]:
    return [pose.position.x, pose.position.y, euler_from_quaternion(_quat(pose.orientation))[2]]


def _wrench(msg: Any) -> list[float]:
    w = msg.wrench
    return [w.force.z, w.torque.x, w.torque.y, w.torque.z]


def _joint_state(msg: Any) -> list[float]:
    names = list(msg.name)
    efforts = [float(e) for e in msg.effort]
    if sorted(names) != sorted(MOTOR_NAMES) or len(efforts) != len(names):
        return [math.nan] * 4  # rejected by the plant: zero thrust (see thrust_commands)
    by_name = dict(zip(names, efforts))
    return [by_name[n] for n in MOTOR_NAMES]


_Extractor = tuple[tuple[str, ...], Callable[[Any], list[float]]]
#: Message type -> (column names, row of one message).
EXTRACTORS: Mapping[str, _Extractor] = {
    'nav_msgs/msg/Odometry': (
        ('x', 'y', 'z', 'roll', 'pitch', 'yaw', 'vx_body', 'vy_body', 'vz_body', 'p', 'q', 'r'),
        _odometry,
    ),
    'sensor_msgs/msg/Imu': (('roll', 'pitch', 'yaw', 'p', 'q', 'r', 'ax', 'ay', 'az'), _imu),
    'geometry_msgs/msg/PoseWithCovarianceStamped': (
        ('x', 'y', 'yaw'),
        lambda m: _pose(m.pose.pose),
    ),
    'geometry_msgs/msg/PoseStamped': (('x', 'y', 'yaw'), lambda m: _pose(m.pose)),
    'geometry_msgs/msg/WrenchStamped': (('thrust', 'tau_phi', 'tau_theta', 'tau_psi'), _wrench),
    'sensor_msgs/msg/JointState': (MOTOR_NAMES, _joint_state),
    'sensor_msgs/msg/Range': (('range',), lambda m: [m.range]),
}


def find_namespace(
    topics: Sequence[str], anchor: str = TOPICS['thrust'], namespace: str | None = None
) -> str:
    """Return the namespace of the vehicle whose topics a bag holds.

    :param topics: the bag's topic names.
    :param anchor: a relative topic every vehicle of interest has.
    :param namespace: the namespace asked for (``None``: find it).
    :return: ``''`` for the root namespace, else e.g. ``'/qf1'``.
    :raises MissingTopicError: no topic ends with ``anchor`` (or not under ``namespace``).
    :raises ReplayError: several namespaces have it (name one).
    """
    if namespace is not None:
        ns = '/' + namespace.strip('/') if namespace.strip('/') else ''
        if f'{ns}/{anchor}' not in topics:
            raise MissingTopicError(
                f'the bag has no topic {ns}/{anchor!s}; it has '
                f'{", ".join(sorted(topics)) or "no topics"}',
                topics=[f'{ns}/{anchor}'],
            )
        return ns
    found = sorted(
        t[: -len(anchor) - 1] for t in topics if t.endswith('/' + anchor) and t.startswith('/')
    )
    if not found:
        raise MissingTopicError(
            f'the bag has no {anchor} topic (in any namespace); it has '
            f'{", ".join(sorted(topics)) or "no topics"}',
            topics=[anchor],
        )
    if len(found) > 1:
        raise ReplayError(
            f'the bag holds {anchor} of several vehicles '
            f'({", ".join(n or "/" for n in found)}): choose one with a '
            f'namespace'
        )
    return found[0]


def read_series(
    reader: BagReader,
    topics: Sequence[str],
    extractors: Mapping[str, _Extractor] | None = None,
) -> dict[str, Series]:
    """Read several topics of an open bag in one pass.

    :param reader: an open bag (see :func:`quadfloat_ros.bag.open_bag`).
    :param topics: bag topics to read; each must have a type in :data:`EXTRACTORS`
        or an extractor of its own in ``extractors``.
    :param extractors: topic -> (column names, row of one message), in place of its
        type's (e.g. the force x, y and torque z of a disturbance ``WrenchStamped``).
    :return: ``{topic: Series}`` (a topic with no decodable message has 0 samples).
    :raises MissingTopicError: a topic is not in the bag.
    :raises ReplayError: a topic has a type this module does not read.
    :raises BagError: the bag is damaged beyond its readable part.
    """
    info = reader.topics
    own = dict(extractors or {})
    if missing := [t for t in topics if t not in info]:
        raise MissingTopicError(
            f'bag {reader.source} has no topic '
            f'{", ".join(map(repr, missing))}; it has '
            f'{", ".join(sorted(info)) or "no topics"}',
            path=reader.source,
            topics=missing,
        )
    for t in topics:
        if t not in own and info[t].msgtype not in EXTRACTORS:
            raise ReplayError(
                f'bag {reader.source}: topic {t} has type {info[t].msgtype}, '
                f'which replay does not read (known: '
                f'{", ".join(sorted(EXTRACTORS))})'
            )
    rows: dict[str, dict[int, list[float]]] = {t: {} for t in topics}
    bad: dict[str, str] = {}
    for msg in reader.messages(list(topics)):
        try:
            decoded = reader.deserialize(msg.data, msg.msgtype)
            row = (own[msg.topic] if msg.topic in own else EXTRACTORS[msg.msgtype])[1](decoded)
            stamp = _stamp(decoded)
        except (CorruptBagError, UnknownMessageTypeError, AttributeError, ValueError) as exc:
            bad.setdefault(msg.topic, str(exc))
            continue
        rows[msg.topic][stamp] = row
    for topic, why in bad.items():
        warnings.warn(
            ReplayWarning(
                f'bag {reader.source}: topic {topic}: messages that do '
                f'not decode were left out ({why})'
            ),
            stacklevel=2,
        )
    out = {}
    for topic, by_stamp in rows.items():
        stamps = sorted(by_stamp)
        cols = (own[topic] if topic in own else EXTRACTORS[info[topic].msgtype])[0]
        values = np.array([by_stamp[s] for s in stamps], dtype=np.float64).reshape(-1, len(cols))
        out[topic] = Series(topic, cols, np.array(stamps, dtype=np.int64), values)
    return out


# ----------------------------------------------------------------------------- comparing
@dataclass(frozen=True)
class StampMatch:
    """Two series matched by stamp.

    :ivar t_ns: stamps present in both.
    :ivar a: rows of the first series at those stamps.
    :ivar b: rows of the second.
    :ivar only_a: stamps only the first has.
    :ivar only_b: stamps only the second has.
    """

    t_ns: IntArray
    a: FloatArray
    b: FloatArray
    only_a: IntArray
    only_b: IntArray

    @property
    def max_abs_error(self) -> float:
        """Largest ``|a - b|`` over every matched element (0.0 when nothing matched)."""
        return float(np.max(np.abs(self.a - self.b))) if self.a.size else 0.0


def match_by_stamp(a: Series, b: Series) -> StampMatch:
    """Pair the samples of two series that have the same header stamp.

    :param a: first series (e.g. recorded commands).
    :param b: second series with the same columns (e.g. replayed commands).
    :return: matched rows and the stamps each has alone.
    :raises ReplayError: the column counts differ.
    """
    if a.values.shape[1] != b.values.shape[1]:
        raise ReplayError(
            f'{a.topic} has {a.values.shape[1]} columns, {b.topic} '
            f'{b.values.shape[1]}: cannot compare'
        )
    common, ia, ib = np.intersect1d(a.t_ns, b.t_ns, assume_unique=True, return_indices=True)
    return StampMatch(
        common,
        a.values[ia],
        b.values[ib],
        np.setdiff1d(a.t_ns, common),
        np.setdiff1d(b.t_ns, common),
    )


def nrmse(
    measured: Sequence[float] | FloatArray, predicted: Sequence[float] | FloatArray
) -> float:
    """Normalised root-mean-square error ``||y - y_hat|| / ||y - mean(y)||``.

    :param measured: the measurement ``y``.
    :param predicted: the prediction ``y_hat``, same length.
    :return: 0 for a perfect prediction, 1 for predicting the mean.
    :raises ReplayError: different lengths, fewer than 2 samples, non-finite values,
        or a constant measurement (the normalisation is zero).
    """
    y = np.asarray(measured, dtype=np.float64)
    yh = np.asarray(predicted, dtype=np.float64)
    if y.shape != yh.shape or y.ndim != 1:
        raise ReplayError(
            f'measured {y.shape} and predicted {yh.shape} must be 1-D and of equal length'
        )
    if y.size < 2:
        raise ReplayError(f'{y.size} samples: need at least 2')
    if not (np.all(np.isfinite(y)) and np.all(np.isfinite(yh))):
        raise ReplayError('measured and predicted must be finite')
    scale = float(np.linalg.norm(y - np.mean(y)))
    if scale == 0.0:
        raise ReplayError('the measurement is constant: NRMSE is undefined')
    return float(np.linalg.norm(y - yh)) / scale


def fit_percent(nrmse_value: float) -> float:
    """Return the fit ``100 (1 - NRMSE)`` in % (100 perfect, may be negative).

    :param nrmse_value: from :func:`nrmse`.
    :return: the fit in %.
    """
    return 100.0 * (1.0 - float(nrmse_value))


def zero_order_hold(
    t_ns: Sequence[int] | IntArray,
    values: Sequence[float] | FloatArray,
    at_ns: Sequence[int] | IntArray,
) -> FloatArray:
    """Sample a piecewise-constant signal (each value holds from its stamp on).

    :param t_ns: stamps of the values, increasing.
    :param values: the values.
    :param at_ns: where to sample.
    :return: the value in force at each ``at_ns`` (the first value before the first
        stamp).
    """
    idx = np.searchsorted(np.asarray(t_ns), np.asarray(at_ns), side='right') - 1
    return np.asarray(values, dtype=np.float64)[np.clip(idx, 0, None)]


def open_reader(path_or_reader: PathLike | BagReader) -> tuple[BagReader, bool]:
    """Return a reader and whether the caller opened it (and must close it)."""
    if isinstance(path_or_reader, BagReader):
        return path_or_reader, False
    return open_bag(Path(path_or_reader)), True


def read_motion(
    reader: BagReader,
    *,
    namespace: str | None = None,
    sensors: bool = False,
    purpose: str = 'compare the model with',
) -> dict[str, Series]:
    """The thrust commands and the recorded motion of a bag, as validation and
    identification use them.

    :param reader: an open bag.
    :param namespace: the vehicle's namespace (default: the only one in the bag).
    :param sensors: use ``imu/data`` and ``lidar/pose`` even where the bag has the
        ground truth (what the real vehicle records).
    :param purpose: what the motion is for, in the error message.
    :return: ``{'thrust': ..., and 'truth' or 'imu' (with 'pose' if recorded)}``.
    :raises BagError: the bag cannot be read, or lacks ``motors/thrust_cmd``.
    :raises MissingTopicError: no motion to use.
    """
    names = list(reader.topics)
    ns = find_namespace(names, TOPICS['thrust'], namespace)
    want = {k: f'{ns}/{TOPICS[k]}' for k in ('thrust', 'truth', 'imu', 'pose')}
    have = {k: t for k, t in want.items() if t in names}
    if sensors:
        have.pop('truth', None)
        if 'imu' not in have:
            raise MissingTopicError(
                f'bag {reader.source} has no {want["imu"]}: no sensors to {purpose}',
                path=reader.source,
                topics=[want['imu']],
            )
    if 'truth' not in have and 'imu' not in have:
        raise MissingTopicError(
            f'bag {reader.source} has neither {want["truth"]} nor '
            f'{want["imu"]}: nothing to {purpose}',
            path=reader.source,
            topics=[want['truth'], want['imu']],
        )
    if 'truth' in have:
        have.pop('imu', None)
        have.pop('pose', None)
    series = read_series(reader, list(have.values()))
    return {k: series[t] for k, t in have.items()}
