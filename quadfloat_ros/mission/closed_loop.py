# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""A whole mission in a pure closed loop: plant, sensor models, positioning, logic, PI, mixer.

The graph's pieces as :mod:`~quadfloat_ros.sim.closed_loop` uses them (the
:class:`~quadfloat_ros.sim.simulator.Simulator` with the pipe's current, the IMU and
LiDAR models, :class:`~quadfloat_ros.control.controllers.ControlLoop`, the
:class:`~quadfloat_ros.model.mixer.Mixer`), with the mission's own positioning in place
of the LiDAR driver's estimate and the mission logic in place of the scenario (and,
when it runs, the disturbance estimator fed as there: ``feed_estimate``).  The
plant's pipe is endless: the faces across it (the mission's ends and junctions) are
added to the rangers here (:func:`~quadfloat_ros.mission.pipe_positioning.face_distance_m`,
with the LiDAR model's noise and 1 mm rounding).  No rclpy.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Any

import numpy as np

from quadfloat_ros.control.controllers import ControlLoop, TiltStiffness
from quadfloat_ros.control.disturbance_observer import DisturbanceEstimator, estimator_enabled
from quadfloat_ros.mission.file import Mission
from quadfloat_ros.mission.logic import MissionLogic
from quadfloat_ros.mission.pipe_positioning import (
    AlongPipeFilter,
    PipeLocaliser,
    face_distance_m,
)
from quadfloat_ros.mission.report import MissionSeries
from quadfloat_ros.model.current import water_current
from quadfloat_ros.model.dynamics import PlantModel
from quadfloat_ros.model.environment import Environment
from quadfloat_ros.model.geometry import euler_from_quaternion
from quadfloat_ros.model.mixer import Mixer
from quadfloat_ros.model.sensor_noise import quantise_scalar
from quadfloat_ros.model.sensors import ImuModel, LidarModel, correct_imu, lidar_rays
from quadfloat_ros.params import Config
from quadfloat_ros.safety.supervisor_types import Bounds, Trip
from quadfloat_ros.sim.closed_loop import feed_estimate
from quadfloat_ros.sim.schedule import NS_PER_S, LidarSchedule
from quadfloat_ros.sim.simulator import Simulator

__all__ = ['MissionRun', 'simulate_mission']

#: The IMU yaw's standard deviation the positioning assumes (the BNO055 fusion's
#: heading, no magnetometer drift in the model).
IMU_YAW_STD_RAD = math.radians(1.0)
#: Where the vehicle is put in: known to this (measured at the manhole).
START_STD_M = 0.02


@dataclass(frozen=True)
class MissionRun:
    """One mission run: its series for the report, the trips, the x std over time."""

    series: MissionSeries
    trips: tuple[Trip, ...]
    along_std_m: np.ndarray
    current_estimate_m_s: np.ndarray
    #: (N, 3) the disturbance estimate at each tick (force x, y N in odom, torque z
    #: N m; NaN before the first), None without the estimator.
    disturbance: np.ndarray | None = None


def _ranger(
    lidar: LidarModel,
    state: np.ndarray,
    config: Config,
    faces: tuple[float, ...],
    rng: np.random.Generator,
) -> tuple[float, float]:
    """The two ranges with the faces across the pipe (float32, as the driver has them)."""
    walls = lidar.sample(state)
    true = lidar.true_hits(state)
    out = []
    p = config.lidar
    for wall, hit, ray in zip(walls, true, lidar_rays(state, p)):
        face = face_distance_m(ray.origin, ray.direction, faces)
        noise = float(rng.standard_normal())
        if face < hit.distance_m:
            measured = quantise_scalar(face + p.noise_std_m * noise, p.quantum_m)
            if measured > p.max_range_m:
                measured = math.inf
            elif measured < p.min_range_m:
                measured = -math.inf
            wall = measured
        out.append(float(np.float32(wall)))
    return out[0], out[1]


def simulate_mission(
    mission: Mission,
    config: Config,
    *,
    seed: int = 1,
    max_duration_s: float = 600.0,
    believed: Config | None = None,
    damping_std_fraction: float = 0.0,
) -> MissionRun:
    """Run the mission in its pipe from the start to done or stopped (or the limit).

    :param mission: the mission (its pipe and current go into ``config``).
    :param config: the vehicle, controller, sensors and plant rates.
    :param seed: the sensor noise (IMU ``seed``, LiDAR ``seed + 1``, faces ``seed + 2``).
    :param max_duration_s: stop there if the mission has not ended.
    :param believed: the configuration whose vehicle (mass, surge damping) the
        dead reckoning assumes, when it is not the plant's (default: ``config``).
    :param damping_std_fraction: how well the dead reckoning takes its surge damping to
        be known (:class:`AlongPipeFilter`; 0: exact).
    :return: the run.
    """
    config = mission.apply_to(config)
    p = config.plant
    env = Environment(config.environment)
    model = PlantModel(config.vehicle, config.environment)
    mixer = Mixer(config.vehicle, config.mixer.saturation_policy)
    start = env.start_pose()
    sim = Simulator(
        model,
        mixer,
        model.initial_state(x_m=start.x_m, y_m=start.y_m, yaw_rad=start.yaw_rad),
        control_rate_hz=p.control_rate_hz,
        physics_rate_hz=p.physics_rate_hz,
        command_timeout_s=p.command_timeout_s,
        current=water_current(config.environment),
    )
    imu = ImuModel(config.imu, seed=seed)
    lidar = LidarModel(config.lidar, env, seed=seed + 1)
    face_rng = np.random.default_rng(seed + 2)
    schedule = LidarSchedule(p.control_rate_hz, config.lidar.rate_hz)
    control = ControlLoop(config.controller, stiffness=TiltStiffness.of_vehicle(config.vehicle))
    # The disturbance estimator as the pure closed loop runs it (sim.closed_loop): each
    # LiDAR tick corrects it with the mission's pose, each tick advances it.
    estimator = DisturbanceEstimator.from_config(config) if estimator_enabled(config) else None
    newest = (math.nan, math.nan, math.nan)
    disturbance = []
    logic = MissionLogic(mission)
    bounds = Bounds(env, config.vehicle.hull_radius_m)
    dt_s = 1.0 / p.control_rate_hz
    model_vehicle = (believed or config).vehicle
    filt = AlongPipeFilter(
        model_vehicle.mass_kg,
        model_vehicle.damping_linear[0],
        dt_s,
        start.x_m,
        START_STD_M,
        mission.current.velocity_x_m_s,
        mission.current.estimate_std_m_s,
        damping_std_fraction=damping_std_fraction,
    )
    localiser = PipeLocaliser(
        env, config.lidar, filt, mission.faces_x_m, imu_yaw_std_rad=IMU_YAW_STD_RAD
    )
    rows: dict[str, list[Any]] = {
        k: [] for k in ('t', 'true', 'est', 'sp', 'phase', 'station', 'thr', 'clr', 'face')
    }
    stds, currents = [], []
    last_achieved = None
    n_max = int(round(max_duration_s * p.control_rate_hz))
    for _ in range(n_max + 1):
        t_ns, state = sim.t_ns, sim.state
        f_b = model.specific_force_body(state, sim.wrench, sim.current_m_s)
        raw = imu.sample(state, f_b, model.body_rates(state))
        attitude = euler_from_quaternion(correct_imu(raw, config.imu).orientation)
        ranges = (
            _ranger(lidar, state, config, mission.faces_x_m, face_rng)
            if schedule.is_sample(t_ns)
            else None
        )
        pose = localiser.step(attitude, float(sim.wrench[0]), ranges)
        if estimator is not None and ranges is not None:
            newest = feed_estimate(estimator, control, t_ns, (pose.x_m, pose.y_m), attitude[2])
        t = t_ns / NS_PER_S
        clearance_est = bounds.clearance_m(pose.x_m, pose.y_m)
        out = logic.step(t, (pose.x_m, pose.y_m, pose.psi_rad), clearance_est, pose.x_std_m)
        control.add_setpoint(t_ns, out.setpoint)
        command = control.step(t_ns, pose.psi_rad, last_achieved).command
        control.add_pose(t_ns, pose.x_m, pose.y_m)
        if out.phase == 'stopped':
            command = (0.0, 0.0, 0.0, 0.0)
        result = mixer.allocate(command)
        last_achieved = result.achieved
        if estimator is not None:
            estimator.predict(t_ns, attitude, result.achieved)
            disturbance.append(newest)
        rows['t'].append(t)
        rows['true'].append((float(state[0]), float(state[1]), float(state[5])))
        rows['est'].append((pose.x_m, pose.y_m, pose.psi_rad))
        rows['sp'].append(out.setpoint)
        rows['phase'].append(out.phase)
        rows['station'].append(out.station)
        rows['thr'].append(result.thrusts_n)
        rows['clr'].append(bounds.clearance_m(float(state[0]), float(state[1])))
        rows['face'].append(pose.face_seen)
        stds.append(pose.x_std_m)
        currents.append(filt.current_x_m_s)
        if out.phase in ('done', 'stopped'):
            break
        sim.command(result.thrusts_n, t_ns)
        sim.advance()
    series = MissionSeries(
        t_s=np.array(rows['t']),
        true_pose=np.array(rows['true']),
        estimated_pose=np.array(rows['est']),
        setpoints=np.array(rows['sp']),
        phases=rows['phase'],
        stations=np.array(rows['station']),
        thrusts_n=np.array(rows['thr']),
        wall_clearance_m=np.array(rows['clr']),
        face_seen=np.array(rows['face']),
    )
    return MissionRun(
        series,
        tuple(logic.trips),
        np.array(stds),
        np.array(currents),
        None if estimator is None else np.array(disturbance).reshape(-1, 3),
    )
