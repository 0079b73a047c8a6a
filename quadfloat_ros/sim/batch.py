# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The closed loop of :mod:`~quadfloat_ros.sim.closed_loop` for N vehicles at once.

:func:`simulate_batch` runs one scenario on a fleet, every step a numpy operation over
it, on :class:`FleetPlant` (the plant's batch kernel with per-vehicle constants);
:func:`check_fleet` says what the vehicles must share.  No wall contact: a vehicle that
reaches the wall is stopped and reported (docs/montecarlo.md, The batched closed loop).
Ours: the fleet loop; every rule is the scalar modules'.  No rclpy.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
import dataclasses
from dataclasses import dataclass
import math
from typing import Any

import numpy as np
import numpy.typing as npt

from quadfloat_ros.control.batch import BatchControlLoop
from quadfloat_ros.control.batch_disturbance import BatchDisturbanceEstimator
from quadfloat_ros.control.controllers import TiltStiffness
from quadfloat_ros.control.disturbance_observer import estimator_enabled
from quadfloat_ros.model.batch_kernel import BatchKernel, BatchWorkspace
from quadfloat_ros.model.current import water_current
from quadfloat_ros.model.dynamics import (
    STATE_NAMES,
    STATE_SIZE,
    step_rows_on_waves,
    wave_forcing_rows,
)
from quadfloat_ros.model.environment import Environment
from quadfloat_ros.model.mixer import Mixer
from quadfloat_ros.model.plant_constants import plant_coefficients
from quadfloat_ros.params import Config, EnvironmentParams, VehicleParams
from quadfloat_ros.safety.limits import check_wrench
from quadfloat_ros.sim.batch_sensors import BatchSensors
from quadfloat_ros.sim.closed_loop import (
    ClosedLoopError,
    Trajectory,
    check_run_args,
    setpoint_schedule,
)
from quadfloat_ros.sim.scenario import Scenario
from quadfloat_ros.sim.schedule import NS_PER_S, LidarSchedule, period_ns

__all__ = ['BatchRun', 'FleetPlant', 'check_fleet', 'simulate_batch', 'STATUSES']

FloatArray = npt.NDArray[np.float64]

#: Values of :attr:`BatchRun.status`.
STATUSES = ('ok', 'wall', 'diverged')
# Constants of the heave equation the fleet shares (relative agreement required).
_SHARED_REL = 1e-12
_MIXER_KEYS = ('arm_lx_m', 'arm_ly_m', 'yaw_torque_per_thrust_m', 'motor_thrust_max_n')


def check_fleet(vehicles: Sequence[VehicleParams]) -> None:
    """Raise :class:`ClosedLoopError` unless the vehicles can share one batch.

    They must agree on the mixer geometry (one allocation for the fleet), the restoring
    model, whether any damping is quadratic, and the draft ``m / (rho A_wp)``, the fade
    band and the hull height (the batch kernel's heave constants are shared: perturb the
    waterplane area with the mass).

    :param vehicles: at least one.
    :raises ClosedLoopError: naming the first parameter that differs.
    """
    if not vehicles or not all(isinstance(v, VehicleParams) for v in vehicles):
        raise ClosedLoopError('vehicles: must be one or more VehicleParams')
    v0 = vehicles[0]
    for i, v in enumerate(vehicles[1:], start=1):
        for key in _MIXER_KEYS + ('restoring_model',):
            if getattr(v, key) != getattr(v0, key):
                raise ClosedLoopError(
                    f'vehicles[{i}].{key} = {getattr(v, key)!r}: the fleet shares one '
                    f'value ({getattr(v0, key)!r})'
                )
        if any(q != 0.0 for q in v.damping_quadratic) != any(
            q != 0.0 for q in v0.damping_quadratic
        ):
            raise ClosedLoopError(
                f'vehicles[{i}].damping_quadratic: quadratic damping on some vehicles only'
            )
        for key in ('draft_m', 'water_fade_band_m', 'hull_height_m'):
            a, b = float(getattr(v, key)), float(getattr(v0, key))
            if abs(a - b) > _SHARED_REL * abs(b):
                raise ClosedLoopError(
                    f'vehicles[{i}].{key} = {a!r}: the fleet shares one value ({b!r}); '
                    'scale waterplane_area_m2 with mass_kg'
                )


class FleetPlant:
    """RK4 steps of N different vehicles (the batch kernel, per-vehicle constants).

    :param vehicles: one :class:`VehicleParams` per vehicle (:func:`check_fleet`).
    :raises ClosedLoopError: if they cannot share a batch.
    """

    def __init__(self, vehicles: Sequence[VehicleParams]) -> None:
        check_fleet(vehicles)
        cs = [plant_coefficients(v) for v in vehicles]
        c0 = cs[0]
        self._n = n = len(cs)

        def column(values: Sequence[float]) -> FloatArray:
            return np.array(values, dtype=np.float64)

        def rows(get: Any) -> FloatArray:
            return np.array([get(c) for c in cs], dtype=np.float64).T.copy()

        isotropic = all(c.isotropic for c in cs)
        per_vehicle: Mapping[str, Any] = {
            'inv_m': column([c.inv_m for c in cs]),
            'damp_m': tuple(column([c.damp_m[j] for c in cs]) for j in range(3)),
            'damp_q_m': tuple(column([c.damp_q_m[j] for c in cs]) for j in range(3)),
            'isotropic': isotropic,
        }
        fleet = dataclasses.replace(c0, **per_vehicle)
        self._kernel = BatchKernel(fleet, None)
        ws = BatchWorkspace(c0, n, None)
        ws.damp[...] = rows(lambda c: (c.damp_m[0], c.damp_m[0], c.damp_m[2]))
        ws.damp_rot[...] = rows(lambda c: c.damp_rot)
        ws.damp_rot_q[...] = rows(lambda c: c.damp_rot_q)
        ws.stiff[...] = rows(lambda c: (c.kt, c.kl, 0.0))
        ws.ninv[...] = rows(lambda c: [-i for i in c.inv_inertia])
        ws.inv[...] = rows(lambda c: c.inv_inertia)
        ws.gyro_coef[...] = rows(lambda c: c.gyro_i)
        self._ws = ws
        # The waves' forcing: each vehicle's restoring stiffness and gravity, the
        # shared draft and fade band (check_fleet).
        self._kt, self._kl = column([c.kt for c in cs]), column([c.kl for c in cs])
        self._gravity = column([v.gravity_m_s2 for v in vehicles])
        self._draft, self._inv_band = c0.draft, c0.inv_band

    @property
    def n(self) -> int:
        """Number of vehicles."""
        return self._n

    def step(
        self,
        states: FloatArray,
        wrenches: FloatArray,
        dt_s: float,
        current: FloatArray | None = None,
        wave: FloatArray | None = None,
    ) -> FloatArray:
        """One RK4 step of every vehicle, the wrench held (no input checks: the loop's).

        :param states: (N, 12).
        :param wrenches: (N, 4).
        :param dt_s: step, s.
        :param current: (N, 2) the water's odom velocity at each vehicle, held over the
            step; None: still water.
        :param wave: (N, 2) the surface slope at each hull, held over the step
            (:meth:`PlantModel.step`'s forcing and splitting); None: flat water.
        :return: new (N, 12) array.
        """
        if wave is None:
            return self._kernel._step(self._ws, states, wrenches, dt_s, current)
        forcing = wave_forcing_rows(
            states, wave, self._kt, self._kl, self._draft, self._inv_band, self._gravity
        )
        return step_rows_on_waves(self._step_flat, states, wrenches, dt_s, current, forcing)

    def _step_flat(
        self, states: FloatArray, wrenches: FloatArray, dt_s: float, current: FloatArray | None
    ) -> FloatArray:
        return self._kernel._step(self._ws, states, wrenches, dt_s, current)


@dataclass(frozen=True)
class BatchRun:
    """One scenario run by a fleet, sampled at the control ticks.

    :ivar t_s: (T,) tick times.
    :ivar setpoints: (T, 3) the scenario's (x_d, y_d, psi_d) (NaN when open loop).
    :ivar states: state name -> (T, N) of the recorded state variables.
    :ivar max_tilt_rad: (N,) largest |phi| or |theta| from ``tilt_from_s`` on.
    :ivar status: per vehicle 'ok', 'wall' (the hull reached the pool wall) or
        'diverged' (the state stopped being finite); stopped vehicles are frozen.
    :ivar stop_time_s: (N,) when a vehicle was stopped (NaN if 'ok').
    :ivar lidar_ticks: ticks at which the LiDAR pairs were sampled.
    :ivar scenario_name: the scenario.
    :ivar sensors: 'ideal' or 'models'.
    """

    t_s: FloatArray
    setpoints: FloatArray
    states: Mapping[str, FloatArray]
    max_tilt_rad: FloatArray
    status: tuple[str, ...]
    stop_time_s: FloatArray
    lidar_ticks: tuple[int, ...]
    scenario_name: str
    sensors: str

    @property
    def n(self) -> int:
        """Number of vehicles."""
        return len(self.status)

    def trajectory(self, i: int) -> Trajectory:
        """Vehicle ``i`` as a :class:`~quadfloat_ros.sim.closed_loop.Trajectory`.

        State variables that were not recorded, and the measured, commanded and thrust
        columns, are NaN; the metrics of :mod:`~quadfloat_ros.analysis.paper` read only
        the time, the setpoints and the recorded states.

        :param i: vehicle index.
        :return: a read-only trajectory.
        """
        if not 0 <= i < self.n:
            raise ClosedLoopError(f'vehicle {i}: the run has {self.n} vehicles')
        t = self.t_s.size
        states = np.full((t, STATE_SIZE), math.nan)
        for name, values in self.states.items():
            states[:, STATE_NAMES.index(name)] = values[:, i]
        nan3, nan4 = np.full((t, 3), math.nan), np.full((t, 4), math.nan)
        for arr in (states, nan3, nan4):
            arr.setflags(write=False)
        return Trajectory(
            t_s=self.t_s,
            states=states,
            setpoints=self.setpoints,
            measured=nan3,
            wrench_commanded=nan4,
            wrench_achieved=nan4,
            thrusts_n=nan4,
            lidar_ticks=self.lidar_ticks,
            scenario_name=self.scenario_name,
            sensors=self.sensors,
            physics_dt_s=math.nan,
        )


def _forward(mixer: Mixer, thrusts: FloatArray) -> FloatArray:
    """Mixer.forward of each row, in its order (allocate_batch writes it out the same)."""
    m = mixer.allocation_matrix  # rows 1-3 of motor 1: -a, b, k (exact)
    a, b, k = -m[1, 0], m[2, 0], m[3, 0]
    t1, t2, t3, t4 = thrusts.T
    return np.column_stack(
        [
            t1 + t2 + t3 + t4,
            (t2 + t4 - t1 - t3) * a,
            (t1 + t2 - t3 - t4) * b,
            (t1 + t4 - t2 - t3) * k,
        ]
    )


def _motors(vehicles: Sequence[VehicleParams], n: int, dt_s: float) -> Any:
    """The fleet's motor model, or None when every motor is ideal."""
    taus = [float(getattr(v, 'motor_time_constant_s', 0.0)) for v in vehicles]
    delays = [float(getattr(v, 'motor_delay_s', 0.0)) for v in vehicles]
    if not any(taus) and not any(delays):
        return None
    from quadfloat_ros.model.actuator import BatchMotorDynamics

    # MotorDynamics (the scalar plant) makes a command due ``delay`` after it was given
    # act from the first step starting at or after that: ceil(delay / step) steps.
    # BatchMotorDynamics rounds delay / step, so it gets the whole steps.
    step_ns = int(round(dt_s * NS_PER_S))
    steps = [-(-int(round(d * NS_PER_S)) // step_ns) for d in delays]
    return BatchMotorDynamics(n, dt_s, np.array(taus), np.array(steps, dtype=np.float64) * dt_s)


def simulate_batch(
    config: Config,
    vehicles: Sequence[VehicleParams],
    scenario: Scenario,
    *,
    duration_s: float | None = None,
    sensors: str = 'ideal',
    seeds: Sequence[int] | None = None,
    record: Sequence[str] = STATE_NAMES,
    tilt_from_s: float = 0.0,
    currents: Sequence[EnvironmentParams] | None = None,
) -> BatchRun:
    """Run one scenario on N vehicles, as N runs of the scalar closed loop would.

    :param config: everything but the vehicle section (controller, mixer policy, rates,
        sensors, environment).
    :param vehicles: one vehicle section per vehicle (:func:`check_fleet`).
    :param scenario: closed loop (setpoints) or open loop (wrench).
    :param duration_s: run length (default the scenario's).
    :param sensors: 'ideal' or 'models' (:mod:`~quadfloat_ros.sim.batch_sensors`).
    :param seeds: each vehicle's sensor seed (default ``config.plant.seed`` for all).
    :param record: state variables kept for every tick.
    :param tilt_from_s: :attr:`BatchRun.max_tilt_rad` counts from this time.
    :param currents: each vehicle's water current, as the ``current_*`` keys of an
        ``environment`` section; default ``config.environment``'s
        for every vehicle.  Each vehicle's field is its own (its gusts from its own
        ``current_seed``), read at its position at each tick, as the scalar plant does.
    :return: the run.
    :raises ClosedLoopError: on an invalid argument.
    """
    duration, n_ticks = check_run_args(config, scenario, duration_s, sensors)
    if config.controller.integral_frame != 'body':
        raise ClosedLoopError(
            f'controller.integral_frame = {config.controller.integral_frame!r}: the batch '
            "runner's loops hold their integrals in the body frame only; set it body"
        )
    n = len(vehicles)
    if currents is not None and len(currents) != n:
        raise ClosedLoopError(f'currents: {len(currents)} sections for {n} vehicles')
    fields = [water_current(e) for e in (currents or [config.environment] * n)]
    water = [f for f in fields if f is not None]
    if water and len(water) != n:
        raise ClosedLoopError('currents: some vehicles in still water, some not: run them apart')
    plant = FleetPlant(vehicles)
    # Each vehicle's own surface, driven by its own hull (the scalar plant's waves).
    waves = None
    if config.environment.waves_enabled:
        from quadfloat_ros.model.waves import BatchSurfaceWaves, surface_waves

        surfaces = [surface_waves(config.environment, v) for v in vehicles]
        if all(w is not None for w in surfaces):
            waves = BatchSurfaceWaves([w for w in surfaces if w is not None])
    if seeds is None:
        seeds = [config.plant.seed] * n
    if len(seeds) != n or any(int(s) < 0 for s in seeds):
        raise ClosedLoopError(f'seeds: must be {n} integers >= 0')
    unknown = [name for name in record if name not in STATE_NAMES]
    if unknown:
        raise ClosedLoopError(f'record: unknown state variables {unknown}')
    p = config.plant
    mixer = Mixer(vehicles[0], config.mixer.saturation_policy)
    sense = BatchSensors(config, list(seeds) if sensors == 'models' else None)
    env = Environment(config.environment)
    start = env.start_pose()
    states = np.zeros((n, STATE_SIZE))
    states[:, 0], states[:, 1], states[:, 5] = start.x_m, start.y_m, start.yaw_rad
    tick_ns = period_ns(p.control_rate_hz)
    span_s = tick_ns / NS_PER_S
    substeps = max(1, int(round(span_s * p.physics_rate_hz)))
    dt_s = span_s / substeps
    motors = _motors(vehicles, n, dt_s)
    lidar = LidarSchedule(p.control_rate_hz, config.lidar.rate_hz)
    open_loop = scenario.is_open_loop
    tilt_stiffness = None  # each vehicle's tilt stiffness: the feed-forward's force to torque
    if config.controller.disturbance_feedforward:
        stiffness = [TiltStiffness.of_vehicle(v) for v in vehicles]
        tilt_stiffness = (
            np.array([k.roll_n_m_rad for k in stiffness]),
            np.array([k.pitch_n_m_rad for k in stiffness]),
        )
    control = BatchControlLoop(config.controller, n, tilt_stiffness)
    # Each vehicle's disturbance estimator as its node runs it (sim/closed_loop.py):
    # corrected by the pose of tick k, its estimate fed forward from k + 1, then advanced
    # over tick k with the attitude and the achieved wrench of k.
    estimator = (
        BatchDisturbanceEstimator(vehicles, p, config.disturbance_estimator)
        if estimator_enabled(config)
        else None
    )
    sp_stamps: list[int] = []
    sp_values: list[tuple[float, float, float]] = []
    if not open_loop:
        sp_stamps, sp_values = setpoint_schedule(scenario, duration)
    # Room of the hull centre: the water's radius (pipe: half-width) less the hull's.
    free = np.array([env.water_half_width_m - v.hull_radius_m for v in vehicles])
    pool = env.geometry == 'pool'

    columns = [STATE_NAMES.index(name) for name in record]
    rec = np.empty((n_ticks + 1, n, len(columns)))
    setpoints = np.full((n_ticks + 1, 3), math.nan)
    tilt = np.zeros(n)
    status = np.zeros(n, dtype=np.int64)
    stop_time = np.full(n, math.nan)
    lidar_ticks: list[int] = []
    achieved: FloatArray | None = None
    i_sp = -1
    for k in range(n_ticks + 1):
        t_ns = k * tick_ns
        attitude = sense.attitude(states)
        if lidar.is_sample(t_ns):
            lidar_ticks.append(k)
            xy = sense.position(states, attitude)
        else:
            xy = None
        if open_loop:
            command = np.broadcast_to(
                np.array(check_wrench(scenario.wrench_at(t_ns / NS_PER_S))), (n, 4)
            )
        else:
            while i_sp + 1 < len(sp_stamps) and sp_stamps[i_sp + 1] <= t_ns:
                i_sp += 1
            if i_sp < 0:
                raise ClosedLoopError(f'no setpoint at t = {t_ns / NS_PER_S:.3f} s')
            setpoints[k] = sp_values[i_sp]
            command, _ = control.step(t_ns, sp_values[i_sp], attitude[2], achieved)
        if xy is not None:  # stamped t_k: the controller uses it from t_{k+1} on
            control.add_poses(t_ns, *xy)
        if estimator is not None and xy is not None:
            control.add_estimates(t_ns, *estimator.correct(*xy, attitude[2]))
        thrusts, achieved, _ = mixer.allocate_batch(command)
        if estimator is not None:
            estimator.predict(attitude, achieved)
        rec[k] = states[:, columns]
        if t_ns / NS_PER_S >= tilt_from_s:
            np.maximum(tilt, np.abs(states[:, 3:5]).max(axis=1), out=tilt)
        if k == n_ticks:
            break
        before = states
        # Each vehicle's water at the span's start, held over it (the scalar plant's rule).
        cur = None
        if water:
            t_s = t_ns / NS_PER_S
            cur = np.array(
                [w.velocity(t_s, x, y) for w, x, y in zip(water, states[:, 0], states[:, 1])]
            )
        # The slope at the hulls at the span's start, held over it; the surface then
        # moves on with the hulls there (the scalar plant's rule).
        slope = None
        if waves is not None:
            slope = waves.advance(substeps * dt_s, states[:, 0], states[:, 1])
        if motors is None:
            for _ in range(substeps):
                states = plant.step(states, achieved, dt_s, cur, slope)
        else:
            for _ in range(substeps):
                states = plant.step(
                    states, _forward(mixer, motors.step(thrusts)), dt_s, cur, slope
                )
        # Vehicles at the wall or no longer finite stop where they were.
        finite = np.isfinite(states.sum(axis=1))  # an overflowing sum is divergence too
        if pool:
            dist = np.hypot(states[:, 0] - env.centre_x_m, states[:, 1] - env.centre_y_m)
        else:
            dist = np.abs(states[:, 1] - env.centre_y_m)
        with np.errstate(invalid='ignore'):
            stop = (status == 0) & (~finite | (dist > free))
        if stop.any():
            status[stop] = np.where(finite[stop], 1, 2)
            stop_time[stop] = (t_ns + tick_ns) / NS_PER_S
        frozen = status != 0
        if frozen.any():
            states[frozen] = before[frozen]
    t = np.arange(n_ticks + 1, dtype=np.float64) * span_s
    recorded = {name: rec[:, :, j] for j, name in enumerate(record)}
    for arr in (t, setpoints, tilt, stop_time, *recorded.values()):
        arr.setflags(write=False)
    return BatchRun(
        t_s=t,
        setpoints=setpoints,
        states=recorded,
        max_tilt_rad=tilt,
        status=tuple(STATUSES[s] for s in status),
        stop_time_s=stop_time,
        lidar_ticks=tuple(lidar_ticks),
        scenario_name=scenario.name,
        sensors=sensors,
    )
