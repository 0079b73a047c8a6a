# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The pure-Python closed loop against independent references.

* open loop: the impulse scenarios must be exactly PlantModel.simulate with the same
  wrench schedule held over each tick;
* timing: the LiDAR is sampled where the plant node samples it (first tick at or after
  each due time) and its position is used by the controller one tick later;
* signs: the loops converge on x, y and yaw targets, also with the vehicle yawed;
* the mixer: thrusts in range, achieved wrench = forward(thrusts), saturation reported;
* sensor models: reproducible by seed.
"""

import dataclasses
import math

import numpy as np
import pytest

from quadfloat_ros.analysis import paper_sim
from quadfloat_ros.control import tuning
from quadfloat_ros.model.dynamics import PlantModel
from quadfloat_ros.model.mixer import Mixer
from quadfloat_ros.params import ConfigError
from quadfloat_ros.sim.closed_loop import ClosedLoopError, lidar_tick_indices, simulate
from quadfloat_ros.sim.scenario import build_scenario
from quadfloat_ros.sim.waypoints import waypoints

# The tick-by-tick comparisons with the bare plant below need the motors off: the
# paper-sim configuration (the motors' own tests: test_actuator.py).
CFG = paper_sim.paper_sim_config()


def _fast_settling_config(start_yaw_rad=0.0):
    """A well-damped vehicle (sway damping 1.5 N s/m) with gains designed for it.

    The default vehicle settles in ~2 minutes; this one in ~25 s, so that sign errors
    show as divergence and correct signs as convergence within a short run.
    """
    cfg = CFG.replace('vehicle', damping_linear=[1.5, 1.5, 6.0, 0.15, 0.15, 0.03])
    cfg = cfg.replace('environment', start_yaw_rad=start_yaw_rad)
    design = tuning.design_controller(
        cfg.vehicle,
        cfg.controller,
        tuning.DesignTargets(
            response_time_xy_s=5.0,
            response_time_yaw_s=1.0,
            phase_margin_xy_deg=60.0,
            phase_margin_yaw_deg=45.0,
            on_infeasible='lower_crossover',
        ),
    )
    return dataclasses.replace(cfg, controller=design.params)


# --------------------------------------------------------------------------------------
# Open loop: the same as the plain plant model
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize('name', ['roll-impulse', 'pitch-impulse', 'yaw-impulse'])
def test_impulse_scenario_is_the_plant_model_with_the_held_wrench(name):
    scenario = build_scenario(name, CFG.scenario)
    traj = simulate(CFG, scenario, duration_s=4.0)
    p = CFG.plant
    substeps = int(round(p.physics_rate_hz / p.control_rate_hz))
    dt = 1.0 / p.physics_rate_hz
    n_ticks = len(traj.t_s) - 1
    # The schedule the scenario node sends: wrench_at(t_k), held over the tick.
    schedule = np.repeat([scenario.wrench_at(t) for t in traj.t_s[:-1]], substeps, axis=0)
    model = PlantModel(CFG.vehicle)
    reference = model.simulate(model.initial_state(), schedule, dt, n_ticks * substeps)
    np.testing.assert_allclose(traj.states, reference[::substeps], rtol=0.0, atol=1e-12)
    # Unsaturated pulses: the mixer delivers what was asked.
    np.testing.assert_allclose(traj.wrench_achieved, traj.wrench_commanded, atol=1e-12)
    assert np.all(np.isnan(traj.setpoints))
    # The pulse did something: the axis it drives moved.
    axis = {'roll-impulse': 3, 'pitch-impulse': 4, 'yaw-impulse': 5}[name]
    assert np.max(np.abs(traj.states[:, axis])) > 1e-3


@pytest.mark.parametrize('name, axis', [('roll-impulse', 1), ('pitch-impulse', 0)])
def test_open_loop_impulse_stops_at_the_pool_wall(name, axis):
    # The 0.1 N m pulse sails the vehicle 1.05 m in 10 s in open water (through
    # the 0.75 m wall); with the wall the hull centre gets no farther than
    # wall radius - hull radius plus the deepest penetration of a critically damped
    # head-on hit at the impact speed v0, v0 / (sqrt(k / m) e) (0.96 mm here), within
    # the 10 % by which the 5 ms step can misplace the onset of the contact.
    scenario = build_scenario(name, CFG.scenario)
    open_water = simulate(CFG.replace('environment', wall_contact=False), scenario)
    reach = np.hypot(open_water.states[:, 0], open_water.states[:, 1])
    assert reach.max() == pytest.approx(1.05, abs=0.01)
    traj = simulate(CFG, scenario)
    r = np.hypot(traj.states[:, 0], traj.states[:, 1])
    free = 0.5 * CFG.environment.pool_diameter_m - CFG.vehicle.hull_radius_m
    hit = int(np.argmax(r > free))
    assert hit > 0 and traj.t_s[hit] == pytest.approx(5.67, abs=0.02)
    # Identical up to the contact, bit for bit.
    np.testing.assert_array_equal(traj.states[:hit], open_water.states[:hit])
    v0 = float(np.hypot(*traj.states[hit - 1, 6:8]))
    assert v0 == pytest.approx(0.128, abs=0.002)
    omega = math.sqrt(CFG.environment.wall_stiffness_n_m / CFG.vehicle.mass_kg)
    penetration = r.max() - free
    assert 0.5e-3 < penetration <= 1.1 * v0 / (omega * math.e)
    # It moves straight along the axis it was pushed (a head-on hit) and bounces back
    # at about exp(-2) of v0 (the closed form at this 5 ms step, within 10 %), then
    # drifts off the wall, slowed by the hull damping only.
    rebound = traj.states[hit + 10, 6 + axis] * np.sign(traj.states[hit, axis])
    assert -rebound == pytest.approx(v0 * math.exp(-2.0), rel=0.1)
    assert np.all(r[hit + 10 :] < free)


def test_zero_wrench_keeps_the_vehicle_at_rest():
    from quadfloat_ros.sim.scenario import Scenario

    still = Scenario(
        name='still', duration_s=1.0, kind='wrench', breakpoints=((0.0, 0.0, 0.0, 0.0, 0.0),)
    )
    traj = simulate(CFG, still)
    np.testing.assert_allclose(traj.states, 0.0, atol=1e-15)


# --------------------------------------------------------------------------------------
# Timing: LiDAR instants and the one-tick delay
# --------------------------------------------------------------------------------------


def test_lidar_ticks_are_the_plants_sampling_instants():
    ticks = lidar_tick_indices(100.0, 33.0, 1000)
    # Independent formula: sample j is due at j * round(1e9 / 33) ns and taken at the
    # first 10 ms tick at or after that.
    period_ns = round(1e9 / 33.0)
    expected = []
    j = 0
    while -(-j * period_ns // 10_000_000) < 1000:
        expected.append(-(-j * period_ns // 10_000_000))
        j += 1
    assert ticks == tuple(expected)
    gaps = set(np.diff(ticks).tolist())
    assert gaps == {3, 4}
    assert len(ticks) == 330  # ticks 0 .. 9.99 s: samples due at 0, 30.3 ms, ... 9.97 s


def test_controller_uses_the_lidar_position_one_tick_late():
    traj = simulate(CFG, build_scenario('y-step', CFG.scenario), duration_s=12.0)
    lidar = np.array(traj.lidar_ticks)
    measured_y = traj.measured[:, 1]
    true_y = traj.states[:, 1]
    assert math.isnan(measured_y[0])  # tick 0: no position stamped before it
    assert traj.wrench_commanded[0, 1] == 0.0  # ... so no roll torque
    for k in range(1, len(traj.t_s)):
        source = lidar[lidar < k].max()  # newest pair stamped strictly before t_k
        assert measured_y[k] == true_y[source], k
    # At a LiDAR tick the controller still has the previous pair; one tick later the new.
    k = int(lidar[lidar > 500][0])
    assert measured_y[k] == true_y[lidar[lidar < k].max()] != true_y[k]
    assert measured_y[k + 1] == true_y[k]


def test_lost_lidar_zeroes_the_roll_and_pitch_torque():
    cfg = CFG.replace('lidar', rate_hz=1.0).replace('controller', sensor_timeout_s=0.5)
    traj = simulate(cfg, build_scenario('y-step', cfg.scenario), duration_s=7.0)
    t = traj.t_s
    assert traj.lidar_ticks == tuple(range(0, 701, 100))
    # Age of the newest pair stamped before each tick (pairs at 0, 1, 2, ... s).
    age = t - (np.ceil(np.round(t, 9)) - 1.0)
    late = age > 0.5 + 1e-9
    assert late.sum() > 300
    assert np.all(traj.wrench_commanded[late, 1:3] == 0.0)
    assert np.all(np.isnan(traj.measured[late, 0]))
    assert np.any(traj.wrench_commanded[~late & (t > 5.0), 1] != 0.0)


# --------------------------------------------------------------------------------------
# Signs: the loops converge
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    'start_yaw, target',
    [
        (0.0, (0.08, 0.0, 0.0)),
        (0.0, (0.0, 0.08, 0.0)),
        (0.0, (0.0, -0.08, 0.0)),
        (0.0, (0.0, 0.0, 0.5)),
        (1.0, (0.05, 0.05, 1.0)),  # yawed: the position error is rotated into the body
    ],
)
def test_loops_converge_with_the_documented_signs(start_yaw, target):
    cfg = _fast_settling_config(start_yaw)
    scenario = waypoints([(0.0, 0.0, 0.0, start_yaw), (1.0,) + target], duration_s=60.0)
    traj = simulate(cfg, scenario)
    final = traj.states[-1]
    np.testing.assert_allclose([final[0], final[1], final[5]], target, atol=2e-3)
    # REP 103 and eq. nonlinforce: a target on the left (+y) needs a negative roll (left
    # side down, thrust tilted to +y), a target ahead a positive pitch (nose down).
    early = traj.states[(traj.t_s > 1.0) & (traj.t_s < 3.0)]
    if target[1] != 0.0 and start_yaw == 0.0:
        assert np.sign(early[:, 3].mean()) == -np.sign(target[1])
    if target[0] != 0.0 and start_yaw == 0.0:
        assert np.sign(early[:, 4].mean()) == np.sign(target[0])


# --------------------------------------------------------------------------------------
# Mixer in the loop
# --------------------------------------------------------------------------------------


def test_saturated_mixer_reports_the_achieved_wrench():
    # 2.1 N motors (4 x 2.1 N just lifts the 8 N vehicle) and a y gain asking for 0.5 N m:
    # more roll torque than the rotors can make, 2 a T_max = 0.336 N m.
    cfg = CFG.replace('vehicle', motor_thrust_max_n=2.1)
    cfg = cfg.replace('controller', kp_y=5.0, torque_limit_roll_pitch_n_m=1.0)
    traj = simulate(cfg, build_scenario('y-step', cfg.scenario), duration_s=6.0)
    mixer = Mixer(cfg.vehicle, cfg.mixer.saturation_policy)
    assert np.all(traj.thrusts_n >= 0.0) and np.all(traj.thrusts_n <= 2.1)
    forward = np.array([mixer.forward(t) for t in traj.thrusts_n])
    np.testing.assert_allclose(traj.wrench_achieved, forward, atol=1e-12)
    after = traj.t_s >= 5.0
    asked = np.abs(traj.wrench_commanded[after, 1])
    got = np.abs(traj.wrench_achieved[after, 1])
    roll_max = 2.1 * cfg.vehicle.arm_lx_m
    assert asked.max() > roll_max and got.max() == pytest.approx(roll_max, rel=1e-9)


# --------------------------------------------------------------------------------------
# Sensor models and arguments
# --------------------------------------------------------------------------------------


def test_sensor_models_are_reproducible_by_seed():
    scenario = build_scenario('y-step', CFG.scenario)
    a = simulate(CFG, scenario, duration_s=6.0, sensors='models', seed=3)
    b = simulate(CFG, scenario, duration_s=6.0, sensors='models', seed=3)
    c = simulate(CFG, scenario, duration_s=6.0, sensors='models', seed=4)
    np.testing.assert_array_equal(a.states, b.states)
    assert not np.array_equal(a.measured[1:], c.measured[1:])
    ideal = simulate(CFG, scenario, duration_s=6.0)
    # 3 mm LiDAR noise: the measured y is off by millimetres, not centimetres.
    err = a.measured[1:, 1] - ideal.measured[1:, 1]
    assert 0.0 < np.std(err) < 0.01


@pytest.mark.parametrize(
    'kwargs, match',
    [
        ({'sensors': 'perfect'}, 'sensors'),
        ({'duration_s': 0.0}, 'duration_s'),
        ({'duration_s': math.nan}, 'duration_s'),
        ({'seed': -1}, 'seed'),
        ({'initial_state': [0.0] * 11}, 'initial_state'),
    ],
)
def test_bad_arguments_are_named(kwargs, match):
    with pytest.raises(ClosedLoopError, match=match):
        simulate(CFG, build_scenario('hold', CFG.scenario), **kwargs)


def test_physics_rate_must_divide_into_ticks():
    # The configuration schema may already refuse it; the simulation refuses it anyway.
    with pytest.raises((ClosedLoopError, ConfigError), match='physics_rate_hz'):
        cfg = CFG.replace('plant', physics_rate_hz=250.0)
        simulate(cfg, build_scenario('hold', cfg.scenario), duration_s=1.0)
