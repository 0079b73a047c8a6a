# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Closed-loop simulation of the node graph in plain Python (no ROS, no threads).

The reference a recorded graph run is compared with, and the fast simulator the design
and calibration run on: :func:`simulate` does tick by tick what the lockstep graph does
(docs/lockstep.md), with ideal sensors or the sensor models and the nodes' seeds.
Nothing is vectorised (that is :mod:`~quadfloat_ros.sim.batch`), so a difference from a
graph run points at the graph.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
import math

import numpy as np
import numpy.typing as npt

from quadfloat_ros.control.controllers import ControlLoop, TiltStiffness
from quadfloat_ros.control.disturbance_observer import DisturbanceEstimator, estimator_enabled
from quadfloat_ros.control.estimation import estimate_planar_position
from quadfloat_ros.model.current import WaterCurrent, water_current
from quadfloat_ros.model.dynamics import STATE_NAMES, STATE_SIZE, PlantModel
from quadfloat_ros.model.environment import Environment
from quadfloat_ros.model.geometry import euler_from_quaternion, quaternion_from_euler, wrap_angle
from quadfloat_ros.model.mixer import Mixer
from quadfloat_ros.model.sensors import ImuModel, LidarModel, correct_imu
from quadfloat_ros.model.waves import surface_waves
from quadfloat_ros.params import Config
from quadfloat_ros.safety.limits import check_wrench
from quadfloat_ros.sim.errors import ClosedLoopError
from quadfloat_ros.sim.scenario import Scenario
from quadfloat_ros.sim.schedule import NS_PER_S, LidarSchedule, lidar_tick_indices, period_ns
from quadfloat_ros.sim.simulator import Simulator

__all__ = [
    'ClosedLoopError',
    'Trajectory',
    'simulate',
    'lidar_tick_indices',
    'SENSOR_MODES',
    'RAMP_SAMPLE_S',
    'feed_estimate',
]

FloatArray = npt.NDArray[np.float64]

#: Values of the ``sensors`` argument of :func:`simulate`.
SENSOR_MODES = ('ideal', 'models')
#: A linear ramp is sent by the scenario node as holds this far apart (its RAMP_SAMPLE_S).
RAMP_SAMPLE_S = 0.05


@dataclass(frozen=True)
class Trajectory:
    """One run, sampled at the control ticks (all arrays read-only).

    Row ``k`` is tick ``t_k``: the state the plant published then, and the command
    computed from it (held by the plant over ``[t_k, t_{k+1})``; the last row's command
    is computed but never applied).

    :ivar t_s: (N,) tick times in s.
    :ivar states: (N, 12) plant state, see :mod:`~quadfloat_ros.model.dynamics`.
    :ivar setpoints: (N, 3) (x_d, y_d, psi_d) in use at each tick (NaN when open loop).
    :ivar measured: (N, 3) (x, y, yaw) the controller used (x, y the held LiDAR
        position; NaN where it had none, and when open loop).
    :ivar wrench_commanded: (N, 4) (T_tot, tau_phi, tau_theta, tau_psi) sent to the mixer.
    :ivar wrench_achieved: (N, 4) ``Mixer.forward`` of the allocated thrusts.
    :ivar thrusts_n: (N, 4) motor thrusts, motor_1 .. motor_4.
    :ivar lidar_ticks: indices of the ticks at which a LiDAR pair was sampled.
    :ivar scenario_name: name of the scenario run.
    :ivar sensors: 'ideal' or 'models'.
    :ivar physics_dt_s: RK4 step used.
    :ivar disturbance: (N, 3) the newest disturbance estimate at each tick (force x, y
        N in odom, torque z N m; NaN before the first), None without the estimator.
    """

    t_s: FloatArray
    states: FloatArray
    setpoints: FloatArray
    measured: FloatArray
    wrench_commanded: FloatArray
    wrench_achieved: FloatArray
    thrusts_n: FloatArray
    lidar_ticks: tuple[int, ...]
    scenario_name: str
    sensors: str
    physics_dt_s: float
    disturbance: FloatArray | None = None

    def column(self, name: str) -> FloatArray:
        """Return one state variable over time by its name.

        :param name: one of :data:`quadfloat_ros.model.dynamics.STATE_NAMES`.
        :return: (N,) read-only view.
        :raises ClosedLoopError: on an unknown name.
        """
        if name not in STATE_NAMES:
            raise ClosedLoopError(f'column {name!r}: unknown (known: {", ".join(STATE_NAMES)})')
        return self.states[:, STATE_NAMES.index(name)]


def _frozen(rows: Sequence[Sequence[float]] | Sequence[FloatArray], width: int) -> FloatArray:
    arr = np.array(rows, dtype=np.float64).reshape(-1, width)
    arr.setflags(write=False)
    return arr


def setpoint_schedule(
    scenario: Scenario, duration_s: float
) -> tuple[list[int], list[tuple[float, float, float]]]:
    """Stamps (ns) and setpoints the scenario node publishes, yaw via a quaternion."""
    if scenario.interpolation == 'hold':
        rows = [(row[0], tuple(row[1:])) for row in scenario.breakpoints]
    else:
        n = int(duration_s / RAMP_SAMPLE_S) + 1
        rows = [(i * RAMP_SAMPLE_S, scenario.setpoint_at(i * RAMP_SAMPLE_S)) for i in range(n)]
    stamps, values = [], []
    for t_s, (x, y, psi) in rows:
        # The setpoint travels as a PoseStamped: its yaw comes back from a quaternion.
        _, _, yaw = euler_from_quaternion(quaternion_from_euler(0.0, 0.0, float(psi)))
        stamps.append(int(round(t_s * NS_PER_S)))
        values.append((float(x), float(y), yaw))
    return stamps, values


class _Sensors:
    """What the IMU driver and the LiDAR driver hand to the controller."""

    def __init__(self, config: Config, mode: str, seed: int, model: PlantModel) -> None:
        self._mode = mode
        self._model = model
        self._imu_params = config.imu
        self._lidar_params = config.lidar
        self._last_xy: tuple[float, float] | None = None
        if mode == 'models':
            self._env = Environment(config.environment)
            self._imu = ImuModel(config.imu, seed=seed)
            self._lidar = LidarModel(config.lidar, self._env, seed=seed + 1)

    def imu(
        self,
        state: FloatArray,
        wrench: Sequence[float] | FloatArray,
        current: tuple[float, float] | None = None,
        wave: tuple[float, float] | None = None,
    ) -> tuple[float, float, float]:
        """(roll, pitch, yaw) of base_link from the IMU sample of this tick."""
        if self._mode == 'ideal':
            return (float(state[3]), float(state[4]), wrap_angle(float(state[5])))
        omega_b = self._model.body_rates(state)
        f_b = self._model.specific_force_body(state, wrench, current, wave)
        raw = self._imu.sample(state, f_b, omega_b)
        return euler_from_quaternion(correct_imu(raw, self._imu_params).orientation)

    def lidar(
        self, state: FloatArray, attitude: tuple[float, float, float]
    ) -> tuple[float, float] | None:
        """The LiDAR driver's (x, y) for a pair sampled now, or None if it publishes none.

        The IMU and LiDAR noises are independent streams, so the order of the draws
        within a tick does not matter.
        """
        if self._mode == 'ideal':
            return (float(state[0]), float(state[1]))
        front, left = self._lidar.sample(state)
        # sensor_msgs/Range carries the range as float32.
        front, left = float(np.float32(front)), float(np.float32(left))
        roll, pitch, yaw = attitude
        est = estimate_planar_position(
            front, left, roll, pitch, yaw, self._env, self._lidar_params, prior_xy=self._last_xy
        )
        if not est.valid:
            return None
        x = est.x_m
        if not est.x_observable or not math.isfinite(x):
            x = self._last_xy[0] if self._last_xy else 0.0
        y = est.y_m
        if not est.y_observable or not math.isfinite(y):
            y = self._last_xy[1] if self._last_xy else 0.0
        self._last_xy = (x, y)
        return (x, y)


def feed_estimate(
    estimator: DisturbanceEstimator,
    control: ControlLoop,
    t_ns: int,
    xy: tuple[float, float] | None,
    yaw_rad: float,
) -> tuple[float, float, float]:
    """Correct the estimator with the pose of a LiDAR tick and hand the estimate on.

    What the ``disturbance_estimator`` node does with a pose (docs/disturbances.md,
    "Timing"): the estimate is stamped with the pose, so the controller feeds it forward
    from the next tick on; the caller then advances the estimator over the tick
    (:meth:`DisturbanceEstimator.predict`) with the mixer's achieved wrench.

    :param xy: the pose's (x, y), None when the tick measured none.
    :param yaw_rad: the IMU yaw of the tick.
    :return: the estimate (force x N, force y N in odom, torque z N m).
    """
    est = estimator.correct(t_ns, xy, yaw_rad)
    newest = (est.force_x_n, est.force_y_n, est.torque_z_n_m)
    control.add_estimate(t_ns, *newest)
    return newest


def check_run_args(
    config: Config, scenario: Scenario, duration_s: float | None, sensors: str
) -> tuple[float, int]:
    """Check :func:`simulate`'s arguments; return the duration (s) and the tick count."""
    if not isinstance(config, Config):
        raise ClosedLoopError(f'config = {config!r}: must be a Config (load_config())')
    if not isinstance(scenario, Scenario):
        raise ClosedLoopError(f'scenario = {scenario!r}: must be a Scenario')
    if sensors not in SENSOR_MODES:
        raise ClosedLoopError(f'sensors = {sensors!r}: must be one of {", ".join(SENSOR_MODES)}')
    duration = scenario.duration_s if duration_s is None else duration_s
    if (
        isinstance(duration, bool)
        or not isinstance(duration, (int, float))
        or not math.isfinite(duration)
        or duration <= 0.0
    ):
        raise ClosedLoopError(f'duration_s = {duration_s!r}: must be a finite time > 0 s')
    p = config.plant
    ratio = p.physics_rate_hz / p.control_rate_hz
    if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
        raise ClosedLoopError(
            f'plant.physics_rate_hz = {p.physics_rate_hz}: must be a '
            f'whole multiple of plant.control_rate_hz = '
            f'{p.control_rate_hz}'
        )
    n_ticks = int(round(duration * NS_PER_S / period_ns(p.control_rate_hz)))
    return float(duration), max(n_ticks, 1)


def simulate(
    config: Config,
    scenario: Scenario,
    *,
    duration_s: float | None = None,
    sensors: str = 'ideal',
    seed: int | None = None,
    initial_state: Sequence[float] | None = None,
    current: WaterCurrent | None = None,
) -> Trajectory:
    """Run one scenario through plant, sensors, controller and mixer, tick by tick.

    :param config: the whole configuration (vehicle, plant rates, controller, mixer,
        sensors, environment).
    :param scenario: a closed-loop (setpoint) or open-loop (wrench) scenario.
    :param duration_s: run length; default the scenario's ``duration_s``.  The run has
        ``round(duration / tick)`` ticks of integration, ``+ 1`` rows.
    :param sensors: 'ideal' (true yaw and true x, y at the LiDAR instants) or 'models'.
    :param seed: seed of the sensor noise (default ``config.plant.seed``; the LiDAR uses
        ``seed + 1``, as the plant node does).
    :param initial_state: start state (12,); default floating at rest at the
        environment's start pose.
    :param current: a water current field in place of the environment's (e.g. one that
        changes at a time, for the disturbance bench); None: the environment's.
    :return: the trajectory.
    :raises ClosedLoopError: on an invalid argument.
    :raises quadfloat_ros.sim.simulator.NonFiniteStateError: (a RuntimeError) if the
        state becomes non-finite (as in the plant node).
    """
    duration, n_ticks = check_run_args(config, scenario, duration_s, sensors)
    p = config.plant
    model = PlantModel(config.vehicle, config.environment)
    mixer = Mixer(config.vehicle, config.mixer.saturation_policy)
    plant_seed = p.seed if seed is None else int(seed)
    if plant_seed < 0:
        raise ClosedLoopError(f'seed = {seed!r}: must be >= 0')
    sense = _Sensors(config, sensors, plant_seed, model)
    if initial_state is None:
        start = Environment(config.environment).start_pose()
        state = model.initial_state(x_m=start.x_m, y_m=start.y_m, yaw_rad=start.yaw_rad)
    else:
        state = np.array(initial_state, dtype=np.float64).reshape(-1)
        if state.shape != (STATE_SIZE,) or not np.all(np.isfinite(state)):
            raise ClosedLoopError(f'initial_state = {initial_state!r}: must be 12 finite numbers')

    sim = Simulator(
        model,
        mixer,
        state,
        control_rate_hz=p.control_rate_hz,
        physics_rate_hz=p.physics_rate_hz,
        command_timeout_s=p.command_timeout_s,
        current=water_current(config.environment) if current is None else current,
        waves=surface_waves(config.environment, config.vehicle),
    )
    lidar = LidarSchedule(p.control_rate_hz, config.lidar.rate_hz)
    open_loop = scenario.is_open_loop
    control = ControlLoop(config.controller, stiffness=TiltStiffness.of_vehicle(config.vehicle))
    # The disturbance estimator as its node runs it (docs/disturbances.md, "Timing"):
    # corrected by the LiDAR pose of tick k (the controller feeds it forward from k + 1),
    # then advanced over tick k with the IMU attitude and the achieved wrench of k.
    estimator = DisturbanceEstimator.from_config(config) if estimator_enabled(config) else None
    rows_dist: list[tuple[float, float, float]] = []
    newest = nan3 = (math.nan, math.nan, math.nan)
    if not open_loop:
        for stamp, value in zip(*setpoint_schedule(scenario, duration)):
            control.add_setpoint(stamp, value)

    rows_state: list[FloatArray] = []
    rows_sp: list[tuple[float, ...]] = []
    rows_meas: list[tuple[float, ...]] = []
    rows_cmd: list[tuple[float, ...]] = []
    rows_ach: list[tuple[float, ...]] = []
    rows_thr: list[tuple[float, ...]] = []
    lidar_ticks: list[int] = []
    last_achieved: tuple[float, float, float, float] | None = None

    for k in range(n_ticks + 1):
        t_ns, state = sim.t_ns, sim.state
        attitude = sense.imu(state, sim.wrench, sim.current_m_s, sim.wave_slope)
        if lidar.is_sample(t_ns):
            lidar_ticks.append(k)
            xy = sense.lidar(state, attitude)
            if xy is not None:
                # Stamped t_k: the controller uses it from t_{k+1} on.
                control.add_pose(t_ns, xy[0], xy[1])
            if estimator is not None:
                newest = feed_estimate(estimator, control, t_ns, xy, attitude[2])
        if estimator is not None:
            rows_dist.append(newest)
        if open_loop:
            command = check_wrench(scenario.wrench_at(t_ns / NS_PER_S))
            rows_sp.append(nan3)
            rows_meas.append(nan3)
        else:
            out = control.step(t_ns, attitude[2], last_achieved)
            command = out.command
            rows_sp.append(out.setpoint)
            rows_meas.append(
                (math.nan, math.nan, attitude[2])
                if out.position is None
                else (out.position[0], out.position[1], attitude[2])
            )
        result = mixer.allocate(command)
        last_achieved = result.achieved
        if estimator is not None:
            estimator.predict(t_ns, attitude, result.achieved)
        rows_state.append(state)
        rows_cmd.append(command)
        rows_ach.append(result.achieved)
        rows_thr.append(result.thrusts_n)
        if k == n_ticks:
            break
        # The plant holds the allocated thrusts over the tick; Mixer.forward turns them
        # into the wrench, which is what allocate() reports as achieved.
        sim.command(result.thrusts_n, t_ns)
        sim.advance()

    tick_ns = sim.tick_ns
    t = np.arange(n_ticks + 1, dtype=np.float64) * (tick_ns / NS_PER_S)
    t.setflags(write=False)
    return Trajectory(
        t_s=t,
        states=_frozen(rows_state, STATE_SIZE),
        setpoints=_frozen(rows_sp, 3),
        measured=_frozen(rows_meas, 3),
        wrench_commanded=_frozen(rows_cmd, 4),
        wrench_achieved=_frozen(rows_ach, 4),
        thrusts_n=_frozen(rows_thr, 4),
        lidar_ticks=tuple(lidar_ticks),
        scenario_name=scenario.name,
        sensors=sensors,
        physics_dt_s=sim.substeps(tick_ns)[1],
        disturbance=None if estimator is None else _frozen(rows_dist, 3),
    )
