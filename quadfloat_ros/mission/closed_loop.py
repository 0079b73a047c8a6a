# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""A whole mission in a pure closed loop: plant, sensor models, positioning, logic, PI, mixer.

The graph's pieces as :mod:`~quadfloat_ros.sim.closed_loop` uses them (the
:class:`~quadfloat_ros.sim.simulator.Simulator` with the pipe's current, the IMU and
LiDAR models, :class:`~quadfloat_ros.control.controllers.ControlLoop`, the
:class:`~quadfloat_ros.model.mixer.Mixer`), with the mission's own positioning in place
of the LiDAR driver's estimate and the mission logic in place of the scenario (and,
when it runs, the disturbance estimator fed as there: ``feed_estimate``).  The faces
across the pipe (the mission's ends and junctions) are the environment's
(``environment.pipe_faces_x_m``, which :meth:`Mission.apply_to` writes), so the LiDAR
model ranges to them as the plant node's does.  :class:`MissionCore` is the ``mission``
node's work, tick by tick (the node is its shell), so :func:`simulate_mission` does what
the lockstep mission graph does, tick for tick: the controller gets the IMU's yaw, the
pose of each LiDAR tick (from the next tick on) and the setpoint through a quaternion;
the dead reckoning the mixer's achieved thrust of the tick before.  No rclpy.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
import math
from typing import Any

import numpy as np

from quadfloat_ros.control.controllers import ControlLoop, TiltStiffness
from quadfloat_ros.control.disturbance_observer import DisturbanceEstimator, estimator_enabled
from quadfloat_ros.mission.file import Mission
from quadfloat_ros.mission.logic import MissionLogic, MissionOutput
from quadfloat_ros.mission.pipe_positioning import AlongPipeFilter, PipeLocaliser, PipePose
from quadfloat_ros.mission.report import MissionSeries
from quadfloat_ros.mission.status import MissionStatus
from quadfloat_ros.model.current import water_current
from quadfloat_ros.model.dynamics import PlantModel
from quadfloat_ros.model.environment import Environment
from quadfloat_ros.model.geometry import euler_from_quaternion, quaternion_from_euler
from quadfloat_ros.model.mixer import Mixer
from quadfloat_ros.model.sensors import ImuModel, LidarModel, correct_imu
from quadfloat_ros.params import (
    Config,
    EnvironmentParams,
    LidarParams,
    PlantParams,
    VehicleParams,
)
from quadfloat_ros.safety.supervisor_types import Bounds, Trip
from quadfloat_ros.sim.closed_loop import feed_estimate
from quadfloat_ros.sim.schedule import NS_PER_S, LidarSchedule
from quadfloat_ros.sim.simulator import Simulator

__all__ = ['MissionCore', 'MissionRun', 'MissionTick', 'simulate_mission', 'wire_yaw']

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


@dataclass(frozen=True)
class MissionTick:
    """What one tick of :class:`MissionCore` gives: the pose and the logic's output."""

    pose: PipePose
    output: MissionOutput
    #: Whether this tick sampled the LiDAR (the pose is then published).
    lidar_tick: bool


def wire_yaw(psi_rad: float) -> float:
    """A heading as it comes back from a quaternion (a setpoint or pose message's)."""
    return euler_from_quaternion(quaternion_from_euler(0.0, 0.0, float(psi_rad)))[2]


class MissionCore:
    """The ``mission`` node's work, tick by tick: positioning, then the mission logic.

    :param mission: the mission.
    :param environment: the ``environment`` section in the mission's pipe
        (:meth:`Mission.apply_to`; its faces are the ones the positioning knows).
    :param lidar: the rangers.
    :param vehicle: the vehicle (mass, surge damping) the dead reckoning assumes.
    :param plant: the control and LiDAR ticks' rates.
    :param damping_std_fraction: how well the dead reckoning takes its surge damping
        to be known (:class:`AlongPipeFilter`; 0: exact).
    """

    def __init__(
        self,
        mission: Mission,
        environment: EnvironmentParams,
        lidar: LidarParams,
        vehicle: VehicleParams,
        plant: PlantParams,
        *,
        damping_std_fraction: float = 0.0,
    ) -> None:
        env = Environment(environment)
        self.mission = mission
        self.schedule = LidarSchedule(plant.control_rate_hz, lidar.rate_hz)
        self.bounds = Bounds(env, vehicle.hull_radius_m)
        start = env.start_pose()
        self.filter = AlongPipeFilter(
            vehicle.mass_kg,
            vehicle.damping_linear[0],
            1.0 / plant.control_rate_hz,
            start.x_m,
            START_STD_M,
            mission.current.velocity_x_m_s,
            mission.current.estimate_std_m_s,
            damping_std_fraction=damping_std_fraction,
        )
        self.localiser = PipeLocaliser(
            env, lidar, self.filter, env.faces_x_m, imu_yaw_std_rad=IMU_YAW_STD_RAD
        )
        self.logic = MissionLogic(mission)

    def step(
        self,
        t_ns: int,
        attitude: tuple[float, float, float],
        thrust_n: float,
        ranges_m: Sequence[float] | None,
    ) -> MissionTick:
        """One control tick.

        :param t_ns: the tick's stamp.
        :param attitude: the IMU's (roll, pitch, yaw) of the tick.
        :param thrust_n: the achieved collective thrust of the tick before (0 at the first).
        :param ranges_m: ``(front, left)`` when the tick sampled the LiDAR, else None.
        """
        pose = self.localiser.step(attitude, thrust_n, ranges_m)
        clearance = self.bounds.clearance_m(pose.x_m, pose.y_m)
        out = self.logic.step(
            t_ns / NS_PER_S, (pose.x_m, pose.y_m, pose.psi_rad), clearance, pose.x_std_m
        )
        return MissionTick(pose, out, ranges_m is not None)

    def status(self, tick: MissionTick) -> MissionStatus:
        """The tick's ``mission/status`` (the trip's detail while a cause holds or stops)."""
        out, trips = tick.output, self.logic.trips
        detail = trips[-1].detail if out.cause and trips and trips[-1].cause == out.cause else ''
        return MissionStatus(
            mission=self.mission.mission.name,
            phase=out.phase,
            station=out.station if 0 <= out.station < len(self.mission.stations) else -1,
            heading_setpoint_deg=math.degrees(out.setpoint[2]),
            setpoint_x_m=out.setpoint[0],
            setpoint_y_m=out.setpoint[1],
            along_std_m=tick.pose.x_std_m,
            current_estimate_m_s=self.filter.current_x_m_s,
            face_fix=tick.pose.face_seen,
            cause=out.cause,
            detail=detail,
        )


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
    :param seed: the sensor noise (IMU ``seed``, LiDAR ``seed + 1``, as the plant node).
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
    core = MissionCore(
        mission,
        config.environment,
        config.lidar,
        (believed or config).vehicle,
        p,
        damping_std_fraction=damping_std_fraction,
    )
    control = ControlLoop(config.controller, stiffness=TiltStiffness.of_vehicle(config.vehicle))
    # The disturbance estimator as the pure closed loop runs it (sim.closed_loop): each
    # LiDAR tick corrects it with the mission's pose, each tick advances it.
    estimator = DisturbanceEstimator.from_config(config) if estimator_enabled(config) else None
    newest = (math.nan, math.nan, math.nan)
    disturbance = []
    rows: dict[str, list[Any]] = {
        k: [] for k in ('t', 'true', 'est', 'sp', 'phase', 'station', 'thr', 'clr', 'face')
    }
    stds, currents = [], []
    last_achieved: tuple[float, float, float, float] | None = None
    n_max = int(round(max_duration_s * p.control_rate_hz))
    for _ in range(n_max + 1):
        t_ns, state = sim.t_ns, sim.state
        f_b = model.specific_force_body(state, sim.wrench, sim.current_m_s)
        raw = imu.sample(state, f_b, model.body_rates(state))
        attitude = euler_from_quaternion(correct_imu(raw, config.imu).orientation)
        ranges = None
        if core.schedule.is_sample(t_ns):
            # sensor_msgs/Range carries the range as float32.
            ranges = tuple(float(np.float32(r)) for r in lidar.sample(state))
        # The mixer's achieved thrust of the tick before: what the node has of it.
        thrust = 0.0 if last_achieved is None else float(last_achieved[0])
        tick = core.step(t_ns, attitude, thrust, ranges)
        pose, out = tick.pose, tick.output
        if estimator is not None and ranges is not None:
            newest = feed_estimate(estimator, control, t_ns, (pose.x_m, pose.y_m), attitude[2])
        t = t_ns / NS_PER_S
        sp = out.setpoint
        control.add_setpoint(t_ns, (sp[0], sp[1], wire_yaw(sp[2])))
        command = control.step(t_ns, attitude[2], last_achieved).command
        if ranges is not None:
            # Published at the LiDAR tick: the controller uses it from the next tick on.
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
        rows['clr'].append(core.bounds.clearance_m(float(state[0]), float(state[1])))
        rows['face'].append(pose.face_seen)
        stds.append(pose.x_std_m)
        currents.append(core.filter.current_x_m_s)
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
        tuple(core.logic.trips),
        np.array(stds),
        np.array(currents),
        None if estimator is None else np.array(disturbance).reshape(-1, 3),
    )
