# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""System identification: the recorded experiment (signals read from a bag or a run).

The fit is :mod:`quadfloat_ros.control.identify` (its docstring has the method and the
identifiability rules).  This module does not import rclpy.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
import math
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from quadfloat_ros.analysis.series import MIN_RANGE, TOPICS, Series, read_motion
from quadfloat_ros.analysis.validation import (
    POSE_SIGNALS,
    initial_state_from_odometry,
    thrust_commands,
)
from quadfloat_ros.bag import BagReader, open_bag
from quadfloat_ros.control.errors import IdentifyError
from quadfloat_ros.control.identify_result import FloatArray, PathLike
from quadfloat_ros.model.euler_rates import euler_rates_from_body_rates
from quadfloat_ros.params import Config
from quadfloat_ros.sim.schedule import NS_PER_S

#: Smallest recorded range of a *sensor* signal that is compared (IMU attitude, LiDAR
#: position): ten times the sensors' noise (BNO055 orientation 0.002 rad std and a
#: 1/16 deg LSB, VL53L0X 3 mm std), as a still signal already spans about 6 std
#: (0.012 rad, 0.018 m) and would weigh as much as a moving one after the
#: normalisation by its range.  Ground truth uses the MIN_RANGE floor.
SENSOR_MIN_RANGE: Mapping[str, float] = {'m': 0.03, 'rad': 0.02}


#: The state columns a segment's start resets (:func:`segmented`): x, y, yaw and their
#: rates, which nothing restores (the sway and surge only damped, m / D ~ 17 s), so a
#: replay's error in them builds up into drift.  z, roll and pitch are restored by the
#: buoyancy (roll, pitch periods 0.22 s): their error rings down, and a reset would put
#: the recorded sample's noise into every segment instead (z from the 1e-5 m ground
#: truth: a coloured residual; the IMU's 0.002 rad against a y step's 0.007 rad roll).
RESET_COLUMNS = (0, 1, 5, 6, 7, 11)


@dataclass(frozen=True)
class _Signal:
    name: str
    unit: str
    column: int  # state column
    rows: NDArray[np.int64]  # indices into the experiment's grid
    measured: FloatArray
    scale: float  # recorded range (max - min), at least the MIN_RANGE floor


@dataclass(frozen=True)
class Experiment:
    """One recorded run, ready to be simulated.

    :ivar name: where it came from (a bag path).
    :ivar source: ``'ground_truth'`` or ``'sensors'``.
    :ivar cmd_t_ns: command stamps.
    :ivar thrusts: checked thrusts ``(n, 4)``.
    :ivar x0: state at ``t0_ns``.
    :ivar t0_ns: start of the replay.
    :ivar grid_ns: times the state is simulated at.
    :ivar signals: the excited signals compared (a recorded range >= the floor:
        :data:`~quadfloat_ros.analysis.series.MIN_RANGE` for ground truth,
        :data:`SENSOR_MIN_RANGE` for sensors).
    :ivar skipped: signals left out (hardly moving), one sentence each.
    :ivar states: the recorded state at each grid time ``(len(grid_ns), 12)``, NaN
        where not recorded (from sensors: attitude and its rates at the IMU's
        times, x, y held from the last LiDAR pose; z and the velocities never).
    :ivar segment_rows: grid indices after which the replay is reset to ``states``
        there (:func:`segmented`; empty: one open-loop replay of the whole run).
    """

    name: str
    source: str
    cmd_t_ns: NDArray[np.int64]
    thrusts: FloatArray
    x0: FloatArray
    t0_ns: int
    grid_ns: NDArray[np.int64]
    signals: tuple[_Signal, ...]
    skipped: tuple[str, ...]
    states: FloatArray | None = None
    segment_rows: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, dtype=np.int64))

    def resets(self) -> dict[int, FloatArray]:
        """The replay's resets: grid index -> the recorded :data:`RESET_COLUMNS` (NaN
        elsewhere: the simulated values go on)."""
        if self.states is None:
            return {}
        out = {}
        for k in self.segment_rows:
            row = np.full(self.states.shape[1], math.nan)
            row[list(RESET_COLUMNS)] = self.states[k, list(RESET_COLUMNS)]
            out[int(k)] = row
        return out


def _signal(
    name: str,
    unit: str,
    col: int,
    rows: NDArray[np.int64],
    meas: FloatArray,
    skipped: list[str],
    floors: Mapping[str, float] = MIN_RANGE,
) -> _Signal | None:
    if name == 'yaw':
        meas = np.unwrap(meas)
    span = float(np.ptp(meas)) if meas.size else 0.0
    floor = floors[unit]
    if meas.size < 3 or not np.all(np.isfinite(meas)) or span < floor:
        skipped.append(
            f'{name}: varies by {span:.3g} {unit}, below the {floor:g} {unit} floor: not compared'
        )
        return None
    return _Signal(name, unit, col, rows, meas.astype(np.float64), span)


def experiment_from_series(
    config: Config,
    thrust: Series,
    *,
    truth: Series | None = None,
    imu: Series | None = None,
    pose: Series | None = None,
    name: str = 'run',
) -> Experiment:
    """Prepare a run from its series, as ``analysis.validation.validate_model`` does.

    :param config: gives the motor limit the commands are checked against.
    :param thrust: ``motors/thrust_cmd``.
    :param truth: ``sim/ground_truth`` (preferred).
    :param imu: ``imu/data`` (attitude; without ``truth``).
    :param pose: ``lidar/pose`` (x, y; without ``truth``).
    :param name: for reports.
    :return: the experiment.
    :raises IdentifyError: no commands, no motion, too few samples.
    """
    if len(thrust) == 0:
        raise IdentifyError(f'{name}: topic {thrust.topic} has no thrust command')
    thrusts, _ = thrust_commands(thrust, config.vehicle.motor_thrust_max_n)
    first = int(thrust.t_ns[0])
    skipped: list[str] = []
    signals: list[_Signal | None] = []
    if truth is not None and len(truth):
        keep = truth.t_ns >= first
        if np.count_nonzero(keep) < 3:
            raise IdentifyError(
                f'{name}: {truth.topic}: fewer than 3 samples from the first thrust command on'
            )
        t, rows = truth.t_ns[keep], truth.values[keep]
        grid = t[1:]
        idx = np.arange(grid.size, dtype=np.int64)
        signals = [_signal(n, u, c, idx, rows[1:, c], skipped) for n, u, c in POSE_SIGNALS]
        x0, t0, source = initial_state_from_odometry(rows[0]), int(t[0]), 'ground_truth'
        states = np.array([initial_state_from_odometry(r) for r in rows[1:]])
    else:
        if imu is None or len(imu) == 0:
            raise IdentifyError(f'{name}: needs sim/ground_truth or imu/data to compare with')
        keep = imu.t_ns >= first
        if np.count_nonzero(keep) < 3:
            raise IdentifyError(
                f'{name}: {imu.topic}: fewer than 3 samples from the first thrust command on'
            )
        t_imu, att = imu.t_ns[keep], imu.values[keep]
        t0 = int(t_imu[0])
        xy = [0.0, 0.0]
        t_pose, pos = np.zeros(0, dtype=np.int64), np.zeros((0, 3))
        if pose is not None and len(pose):
            pk = pose.t_ns > t0
            t_pose, pos = pose.t_ns[pk], pose.values[pk]
            before = pose.values[pose.t_ns >= t0]
            if before.size:
                xy = [float(v) for v in before[0, 0:2]]
        eta = [float(v) for v in att[0, 0:3]]
        x0 = np.array(
            xy
            + [0.0]
            + eta
            + [0.0, 0.0, 0.0]
            + list(euler_rates_from_body_rates(eta, att[0, 3:6]))
        )
        grid = np.union1d(t_imu[1:], t_pose)
        ii = np.searchsorted(grid, t_imu[1:]).astype(np.int64)
        ip = np.searchsorted(grid, t_pose).astype(np.int64)
        states = np.full((grid.size, 12), math.nan)
        states[ii, 3:6] = att[1:, 0:3]
        states[ii, 9:12] = [euler_rates_from_body_rates(a[0:3], a[3:6]) for a in att[1:]]
        if ip.size:  # x, y held from the last pose (the LiDAR's 33 Hz against 100)
            last = np.searchsorted(ip, np.arange(grid.size), 'right') - 1
            held = last >= 0
            states[held, 0:2] = pos[last[held], 0:2]
        f = SENSOR_MIN_RANGE
        signals = [
            _signal('roll', 'rad', 3, ii, att[1:, 0], skipped, f),
            _signal('pitch', 'rad', 4, ii, att[1:, 1], skipped, f),
            _signal('yaw', 'rad', 5, ii, att[1:, 2], skipped, f),
            _signal('x', 'm', 0, ip, pos[:, 0], skipped, f),
            _signal('y', 'm', 1, ip, pos[:, 1], skipped, f),
        ]
        source = 'sensors'
    kept = tuple(s for s in signals if s is not None)
    if not kept:
        raise IdentifyError(f'{name}: no recorded signal moves: nothing to identify from')
    return Experiment(
        name,
        source,
        thrust.t_ns.astype(np.int64),
        thrusts,
        np.asarray(x0, dtype=np.float64),
        t0,
        grid.astype(np.int64),
        kept,
        tuple(skipped),
        states,
    )


def segmented(e: Experiment, segment_s: float) -> Experiment:
    """The run replayed in segments of ``segment_s``, each from the recorded state.

    A prediction-error fit with state resets (docs/identification.md, Closed-loop and
    long runs): at the first grid time at or after each multiple of ``segment_s``
    after the start where the recorded attitude is known, the plant's x, y, yaw and
    their rates (:data:`RESET_COLUMNS`, what was recorded of them) are set to the
    recorded ones, so that an error of the model, an unmodelled force, or the first
    sample's error cannot build up into a drift over a long run.

    :param e: the run (from :func:`experiment_from_series`).
    :param segment_s: segment length, s (> 0).
    :return: the run with its :attr:`Experiment.segment_rows`.
    :raises IdentifyError: a length that is not > 0, or a run without recorded states.
    """
    if not (segment_s > 0 and math.isfinite(segment_s)):
        raise IdentifyError(f'segment length {segment_s!r} s: must be > 0')
    if e.states is None:
        raise IdentifyError(f'{e.name}: no recorded states to reset the replay to')
    step = int(round(segment_s * NS_PER_S))
    known = np.flatnonzero(np.all(np.isfinite(e.states[:, 3:6]), axis=1))
    bounds = np.arange(e.t0_ns + step, int(e.grid_ns[-1]), step, dtype=np.int64)
    at = np.searchsorted(e.grid_ns[known], bounds, 'left')
    rows = np.unique(known[at[at < known.size]])
    return replace(e, segment_rows=rows[rows < e.grid_ns.size - 1].astype(np.int64))


def read_experiment(
    bag: PathLike | BagReader,
    config: Config,
    *,
    namespace: str | None = None,
    sensors: bool = False,
) -> Experiment:
    """Read a bag's thrust commands and motion into an :class:`Experiment`.

    :param bag: a bag directory or an open reader.
    :param config: the configuration (motor limit).
    :param namespace: the vehicle's namespace (default: the only one in the bag).
    :param sensors: compare with ``imu/data`` and ``lidar/pose`` even when the bag has
        the ground truth (what the real vehicle records).
    :return: the experiment.
    :raises BagError: the bag cannot be read or lacks ``motors/thrust_cmd``.
    :raises IdentifyError: see :func:`experiment_from_series`.
    """
    owned = not isinstance(bag, BagReader)
    reader: BagReader = bag if isinstance(bag, BagReader) else open_bag(Path(bag))
    try:
        motion = read_motion(
            reader, namespace=namespace, sensors=sensors, purpose='fit the model to'
        )
        return experiment_from_series(
            config,
            motion['thrust'],
            truth=motion.get('truth'),
            imu=motion.get('imu'),
            pose=motion.get('pose'),
            name=str(bag),
        )
    finally:
        if owned:
            reader.close()


def trajectory_series(
    t_s: Sequence[float], states: FloatArray, thrusts_n: FloatArray, *, prefix: str = ''
) -> tuple[Series, Series]:
    """Return ``(motors/thrust_cmd, sim/ground_truth)`` series of a simulated run.

    The pure closed loop's :class:`~quadfloat_ros.sim.closed_loop.Trajectory` as the
    bag recorder would hold it (for tests and the documentation's figures).

    :param t_s: tick times.
    :param states: (N, 12) states.
    :param thrusts_n: (N, 4) thrusts commanded at each tick.
    :param prefix: namespace of the topics.
    :return: the two series.
    """
    from quadfloat_ros.model.euler_rates import body_rates_from_euler_rates
    from quadfloat_ros.model.geometry import rotation_matrix
    from quadfloat_ros.safety.limits import MOTOR_NAMES

    t_ns = np.round(np.asarray(t_s) * NS_PER_S).astype(np.int64)
    rows = []
    for s in np.asarray(states):
        eta = s[3:6]
        v_body = rotation_matrix(*eta).T @ s[6:9]
        omega = body_rates_from_euler_rates(eta, s[9:12])
        rows.append(list(s[0:6]) + list(v_body) + list(omega))
    truth = Series(
        f'{prefix}/{TOPICS["truth"]}',
        ('x', 'y', 'z', 'roll', 'pitch', 'yaw', 'vx_body', 'vy_body', 'vz_body', 'p', 'q', 'r'),
        t_ns,
        np.array(rows),
    )
    thrust = Series(
        f'{prefix}/{TOPICS["thrust"]}',
        tuple(MOTOR_NAMES),
        t_ns,
        np.asarray(thrusts_n, dtype=np.float64),
    )
    return thrust, truth
