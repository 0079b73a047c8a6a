# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Model validation from a bag: the recorded thrust commands drive the plant model alone.

:func:`validate_model` (the paper's "Experimental Model Validation") and
:func:`simulate_commands`, the plant's own tick from the recorded initial state, compared
signal by signal with the recorded motion (docs/bags.md, Validate).  Part of
:mod:`~quadfloat_ros.analysis.replay`, which re-exports every name.  No rclpy.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
import math
from typing import Any, cast

import numpy as np

from quadfloat_ros.analysis.series import (
    MIN_RANGE,
    FloatArray,
    IntArray,
    PathLike,
    ReplayError,
    Series,
    fit_percent,
    nrmse,
    open_reader,
    read_motion,
)
from quadfloat_ros.bag import BagReader
from quadfloat_ros.model.dynamics import PlantModel
from quadfloat_ros.model.euler_rates import euler_rates_from_body_rates
from quadfloat_ros.model.geometry import rotation_matrix
from quadfloat_ros.model.mixer import Mixer
from quadfloat_ros.params import Config
from quadfloat_ros.safety.limits import MOTOR_NAMES, CommandRejected, check_thrust_command
from quadfloat_ros.sim.schedule import NS_PER_S
from quadfloat_ros.sim.simulator import Simulator

__all__ = [
    'POSE_SIGNALS',
    'SignalFit',
    'ValidationResult',
    'thrust_commands',
    'initial_state_from_odometry',
    'simulate_commands',
    'validate_model',
    'validate_bag',
]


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
    cmd_t_ns: Sequence[int] | IntArray,
    thrusts: FloatArray,
    x0: Sequence[float] | FloatArray,
    t0_ns: int,
    grid_ns: Sequence[int] | IntArray,
    *,
    physics_rate_hz: float,
    command_timeout_s: float,
    resets: Mapping[int, FloatArray] | None = None,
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
    :param resets: grid index -> a recorded state (12,) the plant is set to once the
        state at that index is out (a segment's start; NaN components keep the
        simulated value); the commands and the motors carry on.
    :return: states ``(len(grid_ns), 12)``.
    :raises quadfloat_ros.sim.simulator.NonFiniteStateError: the model diverged.
    """
    cmd_t = np.asarray(cmd_t_ns, dtype=np.int64)
    sim = Simulator(
        model,
        mixer,
        cast(Sequence[float], x0),  # Simulator copies it into a float64 array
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
        if resets and k in resets:
            recorded = resets[k]
            sim.reset_state(np.where(np.isnan(recorded), sim.state, recorded))
    return out


#: The pose signals a run is compared on: ``(name, unit, state column)``.
POSE_SIGNALS = (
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
    kwargs: dict[str, Any] = dict(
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
            _fit(name, unit, t[1:], rows[1:, col], states[:, col])
            for name, unit, col in POSE_SIGNALS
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
    found: list[SignalFit] = []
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
        found.append(_fit(name, unit, t_m, meas, pred))
    return ValidationResult(
        'sensors',
        tuple(found),
        len(thrust),
        rejected,
        t0 / NS_PER_S,
        float(grid[-1]) / NS_PER_S if grid.size else t0 / NS_PER_S,
    )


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
    reader, owned = open_reader(bag)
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
