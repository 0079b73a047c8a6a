# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""What a bag says about a run: arrays by stamp, model validation, step metrics.

Everything here works on recorded bags without ROS (no rclpy):

* **Extraction** (:func:`read_series`): the messages of a topic become a
  :class:`Series`, sorted by *header stamp* (the time of the sample a message belongs
  to, which is what the graph matches commands by), one row per stamp (the last
  message of a stamp wins: a plant re-sends its first sample while the graph starts).
  Topics are found under the vehicle's namespace (:func:`find_namespace`).
* **Comparison** (:func:`match_by_stamp`, :func:`nrmse`, :func:`fit_percent`): the
  normalised root-mean-square error of a prediction against a measurement and the fit
  that MATLAB's ``compare`` and the system-identification literature report,
  ``fit = 100 (1 - NRMSE)`` with ``NRMSE = ||y - y_hat|| / ||y - mean(y)||``.  A
  signal whose recording varies by less than :data:`MIN_RANGE` is not scored (the
  normalisation would divide by next to nothing): it is reported as not assessable,
  with the reason and its largest error.
* **Model validation** (:func:`validate_model`, the paper's section "Experimental
  Model Validation"): the recorded ``motors/thrust_cmd`` drive the plant model alone
  (:class:`~quadfloat_ros.model.dynamics.PlantModel` through the mixer's forward map,
  each command held from its stamp, motor limits and command timeout applied as the
  plant node applies them) from the recorded initial state, and the result is compared
  signal by signal with the recorded motion: ``sim/ground_truth`` when the bag has it,
  else (a real vehicle) the IMU attitude (``imu/data``) and the LiDAR position
  (``lidar/pose``).
* **Step analysis** (:func:`analyze_steps`): every step of the recorded setpoints
  (x, y, yaw) with the response of the same signal, through
  :func:`quadfloat_ros.analysis.metrics.staircase_metrics` (the paper's Table 1 metrics).

This module does not import rclpy.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
import math
from pathlib import Path
from typing import Any
import warnings

import numpy as np
from numpy.typing import NDArray

from quadfloat_ros.analysis.metrics import StepMetrics, StepMetricsError, staircase_metrics
from quadfloat_ros.bag import (
    BagReader,
    CorruptBagError,
    MissingTopicError,
    UnknownMessageTypeError,
    open_bag,
)
from quadfloat_ros.model.dynamics import PlantModel
from quadfloat_ros.model.geometry import (
    euler_from_quaternion,
    euler_rates_from_body_rates,
    rotation_matrix,
)
from quadfloat_ros.model.mixer import Mixer
from quadfloat_ros.params.schema import Config
from quadfloat_ros.safety.limits import MOTOR_NAMES, CommandRejected, check_thrust_command
from quadfloat_ros.sim.schedule import NS_PER_S
from quadfloat_ros.sim.simulator import Simulator

__all__ = [
    'ReplayError',
    'ReplayWarning',
    'Series',
    'StampMatch',
    'SignalFit',
    'ValidationResult',
    'StepRow',
    'StepAnalysis',
    'TOPICS',
    'find_namespace',
    'read_series',
    'match_by_stamp',
    'nrmse',
    'fit_percent',
    'thrust_commands',
    'initial_state_from_odometry',
    'simulate_commands',
    'validate_model',
    'validate_bag',
    'analyze_steps',
    'analyze_bag',
    'zero_order_hold',
    'MIN_RANGE',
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


class ReplayError(ValueError):
    """A bag cannot answer the question asked (too little data, wrong types...)."""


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


def read_series(reader: BagReader, topics: Sequence[str]) -> dict[str, Series]:
    """Read several topics of an open bag in one pass.

    :param reader: an open bag (see :func:`quadfloat_ros.bag.open_bag`).
    :param topics: bag topics to read; each must have a type in :data:`EXTRACTORS`.
    :return: ``{topic: Series}`` (a topic with no decodable message has 0 samples).
    :raises MissingTopicError: a topic is not in the bag.
    :raises ReplayError: a topic has a type this module does not read.
    :raises BagError: the bag is damaged beyond its readable part.
    """
    info = reader.topics
    if missing := [t for t in topics if t not in info]:
        raise MissingTopicError(
            f'bag {reader.source} has no topic '
            f'{", ".join(map(repr, missing))}; it has '
            f'{", ".join(sorted(info)) or "no topics"}',
            path=reader.source,
            topics=missing,
        )
    for t in topics:
        if info[t].msgtype not in EXTRACTORS:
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
            row = EXTRACTORS[msg.msgtype][1](decoded)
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
        cols = EXTRACTORS[info[topic].msgtype][0]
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


def nrmse(measured: Sequence[float], predicted: Sequence[float]) -> float:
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
    t_ns: Sequence[int], values: Sequence[float], at_ns: Sequence[int]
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


# ----------------------------------------------------------------------------- validation
@dataclass(frozen=True)
class SignalFit:
    """Model against measurement for one signal.

    :ivar name: ``x``, ``y``, ``z``, ``roll``, ``pitch`` or ``yaw``.
    :ivar unit: ``m`` or ``rad``.
    :ivar t_s: sample times, s.
    :ivar measured: the recorded signal.
    :ivar predicted: the model's.
    :ivar nrmse: see :func:`nrmse`; ``None`` when not assessable.
    :ivar fit_pct: ``100 (1 - nrmse)``; ``None`` with it.
    :ivar max_abs_error: largest ``|measured - predicted|`` (also when not assessable).
    :ivar reason: why the signal is not assessable (e.g. it varies by less than
        :data:`MIN_RANGE`); ``None`` when it is scored.
    """

    name: str
    unit: str
    t_s: FloatArray
    measured: FloatArray
    predicted: FloatArray
    nrmse: float | None
    fit_pct: float | None
    max_abs_error: float
    reason: str | None = None

    @property
    def assessable(self) -> bool:
        """Whether an NRMSE and a fit were computed."""
        return self.nrmse is not None


@dataclass(frozen=True)
class ValidationResult:
    """Outcome of :func:`validate_model`.

    :ivar source: ``'ground_truth'`` or ``'sensors'`` (IMU attitude + LiDAR position).
    :ivar fits: one per signal.
    :ivar commands: thrust commands applied.
    :ivar rejected_commands: commands the plant would have rejected (zero thrust).
    :ivar start_s: time the replay starts from (the recorded initial state), s.
    :ivar end_s: last compared time, s.
    """

    source: str
    fits: tuple[SignalFit, ...]
    commands: int
    rejected_commands: int
    start_s: float
    end_s: float

    def fit(self, name: str) -> SignalFit:
        """Return the fit of one signal.

        :param name: the signal name.
        :return: its :class:`SignalFit`.
        :raises KeyError: not validated.
        """
        for f in self.fits:
            if f.name == name:
                return f
        raise KeyError(name)

    def table(self) -> str:
        """Return the fits as a text table (signal, NRMSE, fit %, max error).

        A signal that is not assessable shows ``n/a`` and its reason.

        :return: lines for a terminal.
        """
        lines = [f'{"signal":<8} {"NRMSE":>9} {"fit %":>8} {"max |error|":>12}  samples']
        for f in self.fits:
            n = f'{f.nrmse:9.4f}' if f.nrmse is not None else f'{"n/a":>9}'
            p = f'{f.fit_pct:8.2f}' if f.fit_pct is not None else f'{"n/a":>8}'
            line = f'{f.name:<8} {n} {p} {f.max_abs_error:12.3g} {f.unit:<3} {f.t_s.size}'
            lines.append(line + (f'  ({f.reason})' if f.reason else ''))
        return '\n'.join(lines)


def thrust_commands(series: Series, thrust_max_n: float) -> tuple[FloatArray, int]:
    """Apply the plant's command checks to recorded thrust commands.

    :param series: ``motors/thrust_cmd`` as read by :func:`read_series`.
    :param thrust_max_n: the motor limit.
    :return: thrusts ``(n, 4)`` as the plant applies them (clamped to [0, max]; zero
        for a command it rejects) and the number rejected.
    """
    out = np.zeros((len(series), 4))
    rejected = 0
    for i, row in enumerate(series.values):
        try:
            out[i] = check_thrust_command(
                list(MOTOR_NAMES), list(row), thrust_max_n, 0.0, math.inf
            ).thrusts_n
        except CommandRejected:
            rejected += 1
    return out, rejected


def initial_state_from_odometry(row: Sequence[float]) -> FloatArray:
    """Return the plant state of a ground-truth (nav_msgs/Odometry) row.

    :param row: ``x y z roll pitch yaw vx_b vy_b vz_b p q r`` (twist in base_link).
    :return: the 12-element state (positions, Euler angles, their derivatives).
    """
    r = [float(v) for v in row]
    eta = r[3:6]
    v_world = rotation_matrix(*eta) @ np.array(r[6:9])
    eta_dot = euler_rates_from_body_rates(eta, r[9:12])
    return np.array(r[0:3] + eta + list(v_world) + list(eta_dot), dtype=np.float64)


def simulate_commands(
    model: PlantModel,
    mixer: Mixer,
    cmd_t_ns: Sequence[int],
    thrusts: FloatArray,
    x0: Sequence[float],
    t0_ns: int,
    grid_ns: Sequence[int],
    *,
    physics_rate_hz: float,
    command_timeout_s: float,
) -> FloatArray:
    """Integrate the plant model with recorded thrust commands, as the plant node does.

    Over each interval of ``grid_ns`` the command with the latest stamp at or before
    the interval's start is held (zero thrust before the first command, and once the
    command is older than ``command_timeout_s``), through ``mixer.forward``, with RK4
    steps of at most ``1 / physics_rate_hz``: the plant's tick,
    :class:`~quadfloat_ros.sim.simulator.Simulator`, over spans of any length.

    :param model: the plant model.
    :param mixer: its mixer (forward map thrusts -> wrench).
    :param cmd_t_ns: command stamps, increasing.
    :param thrusts: checked thrusts ``(n, 4)``.
    :param x0: state at ``t0_ns``.
    :param t0_ns: start time.
    :param grid_ns: increasing times > ``t0_ns`` at which the state is wanted.
    :param physics_rate_hz: integration rate.
    :param command_timeout_s: age after which a command counts as stale.
    :return: states ``(len(grid_ns), 12)``.
    :raises quadfloat_ros.sim.simulator.NonFiniteStateError: the model diverged.
    """
    cmd_t = np.asarray(cmd_t_ns, dtype=np.int64)
    sim = Simulator(
        model,
        mixer,
        x0,
        physics_rate_hz=physics_rate_hz,
        command_timeout_s=command_timeout_s,
        t_ns=int(t0_ns),
    )
    out = np.empty((len(grid_ns), sim.state.size))
    held = -1
    for k, t_next in enumerate(grid_ns):
        i = int(np.searchsorted(cmd_t, sim.t_ns, side='right')) - 1
        if i != held:
            sim.command(tuple(thrusts[i]), int(cmd_t[i]))
            held = i
        sim.advance(int(t_next))
        out[k] = sim.state
    return out


_SIGNALS = (
    ('x', 'm', 0),
    ('y', 'm', 1),
    ('z', 'm', 2),
    ('roll', 'rad', 3),
    ('pitch', 'rad', 4),
    ('yaw', 'rad', 5),
)


def _fit(
    name: str, unit: str, t_ns: IntArray, measured: FloatArray, predicted: FloatArray
) -> SignalFit:
    if name == 'yaw':
        measured, predicted = np.unwrap(measured), np.unwrap(predicted)
        # Same branch for both: the model starts from the measured heading.
        predicted = predicted + 2 * math.pi * np.round(
            (measured[0] - predicted[0]) / (2 * math.pi)
        )
    error = float(np.max(np.abs(measured - predicted))) if measured.size else 0.0
    t_s = t_ns.astype(np.float64) / NS_PER_S
    floor = MIN_RANGE[unit]
    span = float(np.ptp(measured)) if measured.size else 0.0
    reason: str | None = None
    e: float | None = None
    if measured.size >= 2 and np.all(np.isfinite(measured)) and span < floor:
        reason = (
            f'not assessable: the recorded {name} varies by only {span:.3g} {unit} '
            f'(max - min), below the {floor:g} {unit} floor of an NRMSE'
        )
    else:
        try:
            e = nrmse(measured, predicted)
        except ReplayError as exc:
            reason = f'not assessable: {exc}'
    return SignalFit(
        name,
        unit,
        t_s,
        measured,
        predicted,
        e,
        fit_percent(e) if e is not None else None,
        error,
        reason,
    )


def validate_model(
    config: Config,
    thrust: Series,
    *,
    truth: Series | None = None,
    imu: Series | None = None,
    pose: Series | None = None,
) -> ValidationResult:
    """Drive the plant model with recorded thrust commands; compare with the motion.

    :param config: the vehicle, the walls (``environment``) and the plant rates /
        timeout the model is built from.
    :param thrust: ``motors/thrust_cmd``.
    :param truth: ``sim/ground_truth`` (preferred when given).
    :param imu: ``imu/data`` (attitude; used without ``truth``).
    :param pose: ``lidar/pose`` (x, y; used without ``truth``).
    :return: the fit of x, y, z, roll, pitch, yaw (ground truth) or roll, pitch, yaw,
        x, y (sensors); a signal that varies by less than :data:`MIN_RANGE` is not
        assessable (no NRMSE, with the reason and its max error).
    :raises ReplayError: no commands, no measurement, or too few samples after the
        first command.
    """
    if len(thrust) == 0:
        raise ReplayError(f'topic {thrust.topic} has no thrust command')
    model = PlantModel(config.vehicle, config.environment)
    mixer = Mixer(config.vehicle, config.mixer.saturation_policy)
    thrusts, rejected = thrust_commands(thrust, config.vehicle.motor_thrust_max_n)
    kwargs = dict(
        physics_rate_hz=config.plant.physics_rate_hz,
        command_timeout_s=config.plant.command_timeout_s,
    )
    first_cmd = int(thrust.t_ns[0])
    if truth is not None:
        keep = truth.t_ns >= first_cmd
        if np.count_nonzero(keep) < 3:
            raise ReplayError(
                f'topic {truth.topic}: fewer than 3 samples from the first thrust command on'
            )
        t = truth.t_ns[keep]
        rows = truth.values[keep]
        states = simulate_commands(
            model,
            mixer,
            thrust.t_ns,
            thrusts,
            initial_state_from_odometry(rows[0]),
            int(t[0]),
            t[1:],
            **kwargs,
        )
        fits = tuple(
            _fit(name, unit, t[1:], rows[1:, col], states[:, col]) for name, unit, col in _SIGNALS
        )
        return ValidationResult(
            'ground_truth',
            fits,
            len(thrust),
            rejected,
            float(t[0]) / NS_PER_S,
            float(t[-1]) / NS_PER_S,
        )
    if imu is None or len(imu) == 0:
        raise ReplayError('validation needs the ground truth or the IMU attitude (imu/data)')
    keep = imu.t_ns >= first_cmd
    if np.count_nonzero(keep) < 3:
        raise ReplayError(
            f'topic {imu.topic}: fewer than 3 samples from the first thrust command on'
        )
    t_imu, att = imu.t_ns[keep], imu.values[keep]
    t0 = int(t_imu[0])
    eta = [float(v) for v in att[0, 0:3]]
    xy = [0.0, 0.0]
    t_pose = np.zeros(0, dtype=np.int64)
    pos = np.zeros((0, 3))
    if pose is not None and len(pose):
        pkeep = pose.t_ns >= t0
        t_pose, pos = pose.t_ns[pkeep], pose.values[pkeep]
        if pos.size:
            # The pose nearest the start (LiDAR is slower than the IMU).
            xy = [float(v) for v in pos[0, 0:2]]
    eta_dot = euler_rates_from_body_rates(eta, att[0, 3:6])
    x0 = np.array(xy + [0.0] + eta + [0.0, 0.0, 0.0] + list(eta_dot))
    grid = np.union1d(t_imu[1:], t_pose[t_pose > t0])
    states = simulate_commands(model, mixer, thrust.t_ns, thrusts, x0, t0, grid, **kwargs)
    at = {int(g): k for k, g in enumerate(grid)}
    fits = []
    for name, unit, col, t_m, meas in (
        ('roll', 'rad', 3, t_imu[1:], att[1:, 0]),
        ('pitch', 'rad', 4, t_imu[1:], att[1:, 1]),
        ('yaw', 'rad', 5, t_imu[1:], att[1:, 2]),
        ('x', 'm', 0, t_pose[t_pose > t0], pos[t_pose > t0, 0] if pos.size else pos[:0, 0]),
        ('y', 'm', 1, t_pose[t_pose > t0], pos[t_pose > t0, 1] if pos.size else pos[:0, 0]),
    ):
        if t_m.size < 2:
            continue
        pred = states[[at[int(v)] for v in t_m], col]
        fits.append(_fit(name, unit, t_m, meas, pred))
    return ValidationResult(
        'sensors',
        tuple(fits),
        len(thrust),
        rejected,
        t0 / NS_PER_S,
        float(grid[-1]) / NS_PER_S if grid.size else t0 / NS_PER_S,
    )


def _open(path_or_reader: PathLike | BagReader) -> tuple[BagReader, bool]:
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


def validate_bag(
    bag: PathLike | BagReader, config: Config, *, namespace: str | None = None
) -> ValidationResult:
    """Run :func:`validate_model` on a bag.

    :param bag: a bag directory or an open reader.
    :param config: vehicle and plant configuration of the model.
    :param namespace: the vehicle's namespace (default: the only one in the bag).
    :return: the fits.
    :raises BagError: the bag cannot be read, or lacks ``motors/thrust_cmd``.
    :raises ReplayError: see :func:`validate_model`.
    """
    reader, owned = _open(bag)
    try:
        motion = read_motion(reader, namespace=namespace)
        return validate_model(
            config,
            motion['thrust'],
            truth=motion.get('truth'),
            imu=motion.get('imu'),
            pose=motion.get('pose'),
        )
    finally:
        if owned:
            reader.close()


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
    reader, owned = _open(bag)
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
