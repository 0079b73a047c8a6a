# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Positioning in a pipe against closed forms and against the LiDAR model in the pipe."""

import math
from pathlib import Path

import numpy as np
import pytest

from quadfloat_ros.mission import (
    AlongPipeFilter,
    PipeLocaliser,
    PositioningInputError,
    face_fix,
    free_surface_half_width_m,
    lateral_fix,
    load_mission,
    wall_half_width_m,
)
from quadfloat_ros.model.environment import Environment
from quadfloat_ros.model.sensors import LidarModel, lidar_rays
from quadfloat_ros.params import load_config

EXAMPLE = Path(__file__).resolve().parent.parent / 'config' / 'mission_pipe.yaml'


@pytest.fixture(scope='module')
def world():
    mission = load_mission(EXAMPLE)
    config = mission.apply_to(load_config())
    env = Environment(config.environment)
    return mission, config, env


def _state(y, psi_deg, roll=0.0, pitch=0.0, x=0.0, z=0.0):
    s = np.zeros(12)
    s[0], s[1], s[2], s[3], s[4], s[5] = x, y, z, roll, pitch, math.radians(psi_deg)
    return s


def _face(env, ray):
    """The distance to the face a ray meets (the mission's faces are the environment's)."""
    hit = env.ray_hit(ray.origin, ray.direction)
    assert hit.surface == 'face'
    return hit.distance_m


def _ranges(model, state, max_range):
    """Noise-free ranges as the driver gives them (+inf beyond the range)."""
    hits = model.true_hits(state)
    return tuple(h.distance_m if h.distance_m <= max_range else math.inf for h in hits)


def test_the_wall_at_the_waterline_is_the_free_surface_half_width(world):
    _, _, env = world
    assert wall_half_width_m(env, 0.0) == pytest.approx(
        free_surface_half_width_m(0.6, 0.2), rel=1e-12
    )
    assert wall_half_width_m(env, 0.0) == pytest.approx(env.water_half_width_m, rel=1e-12)
    # At the axis height the wall is the radius; above the crown there is none.
    assert wall_half_width_m(env, env.axis_z_m) == pytest.approx(0.3)
    assert math.isnan(wall_half_width_m(env, env.axis_z_m + 0.31))


# Headings at which both rangers see a wall (the front one within its 2 m).
BOTH = [20.0, 45.0, 70.0, -20.0, -70.0, 110.0, -160.0]


@pytest.mark.parametrize('psi_deg', BOTH)
@pytest.mark.parametrize('y', [-0.06, 0.0, 0.05])
def test_two_wall_returns_give_offset_and_heading_exactly(world, psi_deg, y):
    _, config, env = world
    model = LidarModel(config.lidar, env, seed=1)
    state = _state(y, psi_deg, roll=0.03, pitch=-0.02)
    ranges = _ranges(model, state, config.lidar.max_range_m)
    assert all(math.isfinite(r) for r in ranges)
    fix = lateral_fix(ranges, 0.03, -0.02, math.radians(psi_deg + 3.0), env, config.lidar)
    assert fix.valid and fix.heading_observed and fix.rangers == ('front', 'left')
    assert fix.y_m == pytest.approx(y, abs=1e-9)
    assert fix.psi_rad == pytest.approx(math.radians(psi_deg), abs=1e-9)


@pytest.mark.parametrize('psi_deg', [0.0, 3.0, 90.0, -90.0, 180.0])
def test_one_wall_return_gives_the_offset_for_the_prior_heading(world, psi_deg):
    _, config, env = world
    model = LidarModel(config.lidar, env, seed=1)
    state = _state(0.04, psi_deg, roll=0.05, pitch=0.02)
    ranges = _ranges(model, state, config.lidar.max_range_m)
    assert sum(math.isfinite(r) for r in ranges) == 1
    exact = lateral_fix(ranges, 0.05, 0.02, math.radians(psi_deg), env, config.lidar)
    assert exact.valid and not exact.heading_observed
    assert exact.y_m == pytest.approx(0.04, abs=1e-9)  # the curved wall, tilt included
    # A prior 2 degrees off moves y by (dg/dpsi) * dpsi: within the covariance's 1 sigma
    # (the prior's std is 2 degrees), and by less than 1 mm.
    off = lateral_fix(ranges, 0.05, 0.02, math.radians(psi_deg + 2.0), env, config.lidar)
    assert abs(off.y_m - 0.04) <= math.sqrt(off.covariance[0, 0])
    assert abs(off.y_m - 0.04) < 1e-3


def test_noisy_ranges_scatter_as_the_covariance_says(world):
    _, config, env = world
    model = LidarModel(config.lidar, env, seed=7)
    rows = {'y0': [], 'y45': [], 'psi45': []}
    for _ in range(400):
        f0 = lateral_fix(
            model.sample(_state(0.03, 0.0)),
            0.0,
            0.0,
            0.0,
            env,
            config.lidar,
            psi_prior_std_rad=1e-6,
        )
        f45 = lateral_fix(
            model.sample(_state(0.03, 45.0)), 0.0, 0.0, math.radians(40.0), env, config.lidar
        )
        rows['y0'].append(f0.y_m - 0.03)
        rows['y45'].append(f45.y_m - 0.03)
        rows['psi45'].append(f45.psi_rad - math.radians(45.0))
    std0 = math.sqrt(f0.covariance[0, 0])
    y45, psi45 = math.sqrt(f45.covariance[0, 0]), math.sqrt(f45.covariance[1, 1])
    # 400 samples: the sample std is within ~7 % (2 sigma) of the true one.
    assert np.std(rows['y0']) == pytest.approx(std0, rel=0.15)
    assert np.std(rows['y45']) == pytest.approx(y45, rel=0.15)
    assert np.std(rows['psi45']) == pytest.approx(psi45, rel=0.15)
    assert abs(np.mean(rows['y0'])) < 3 * std0 / math.sqrt(400) + 5e-4
    # The stated precision: 3 mm of range noise, 3 mm laterally and about 0.3 degrees.
    assert std0 < 0.0035 and y45 < 0.002 and math.degrees(psi45) < 0.4


def test_no_wall_return_is_said_and_bad_input_is_refused(world):
    _, config, env = world
    fix = lateral_fix((math.inf, -math.inf), 0.0, 0.0, 0.0, env, config.lidar)
    assert not fix.valid and fix.reason == 'no ranger sees the wall' and math.isnan(fix.y_m)
    with pytest.raises(PositioningInputError, match='left range = nan'):
        lateral_fix((0.2, math.nan), 0.0, 0.0, 0.0, env, config.lidar)
    with pytest.raises(PositioningInputError, match='roll_rad = inf'):
        lateral_fix((0.2, 0.2), math.inf, 0.0, 0.0, env, config.lidar)
    cone = config.replace('lidar', beam_model='cone_min').lidar
    with pytest.raises(PositioningInputError, match='central beam only'):
        lateral_fix((0.2, 0.2), 0.0, 0.0, 0.0, env, cone)


@pytest.mark.parametrize(
    ('x', 'psi_deg', 'ranger'), [(8.5, 0.0, 'front'), (1.2, 90.0, 'left'), (9.0, -90.0, 'left')]
)
def test_a_face_across_the_pipe_gives_the_distance_along_it(world, x, psi_deg, ranger):
    mission, config, env = world
    state = _state(0.02, psi_deg, roll=0.02, pitch=0.03, x=x)
    index = 0 if ranger == 'front' else 1
    ray = lidar_rays(state, config.lidar)[index]
    true = _face(env, ray)
    assert true < config.lidar.max_range_m
    ranges = [math.inf, math.inf]
    ranges[index] = true
    fixes = face_fix(
        ranges,
        0.02,
        0.03,
        math.radians(psi_deg),
        0.02,
        x + 0.3,
        mission.faces_x_m,
        env,
        config.lidar,
    )
    assert [f.ranger for f in fixes] == [ranger]
    assert fixes[0].x_m == pytest.approx(x, abs=1e-9)
    assert math.sqrt(fixes[0].variance_m2) < 0.004


def test_a_wall_return_is_no_face(world):
    mission, config, env = world
    model = LidarModel(config.lidar, env, seed=1)
    ranges = _ranges(model, _state(0.0, 90.0, x=5.0), config.lidar.max_range_m)
    fixes = face_fix(ranges, 0.0, 0.0, math.pi / 2, 0.0, 5.0, mission.faces_x_m, env, config.lidar)
    assert fixes == []


def _filter(config, **kw):
    v = config.vehicle
    args = dict(
        mass_kg=v.mass_kg,
        damping_x=v.damping_linear[0],
        dt_s=0.01,
        x0_m=0.5,
        x0_std_m=0.02,
        current_x_m_s=-0.1,
        current_std_m_s=0.02,
        acceleration_std=1e-6,
        current_rate_std=1e-9,
    )
    args.update(kw)
    return AlongPipeFilter(**args)


def test_dead_reckoning_drifts_with_the_current_and_grows_its_uncertainty(world):
    _, config, _ = world
    f = _filter(config)
    for _ in range(6000):  # 60 s without thrust, nothing observed
        f.predict(0.0)
    # Let go at rest in a current v_c: M v' = -D (v - v_c), v = v_c (1 - exp(-t / tau)),
    # x = x_0 + v_c (t - tau (1 - exp(-t / tau))), tau = M / D (6.9 s).
    tau = config.vehicle.mass_kg / config.vehicle.damping_linear[0]
    lag = 60.0 - tau * (1.0 - math.exp(-60.0 / tau))
    assert f.x_m == pytest.approx(0.5 - 0.1 * lag, abs=1e-9)
    # A current known to 0.02 m/s: x known to sqrt(0.02^2 + (0.02 lag)^2).
    assert f.x_std_m == pytest.approx(math.hypot(0.02, 0.02 * lag), rel=1e-3)


def test_steady_thrust_against_the_current_reaches_the_closed_form_speed(world):
    _, config, _ = world
    f = _filter(config)
    d = config.vehicle.damping_linear[0]
    for _ in range(3000):
        f.predict(0.024)
    # M v' = F - D (v - v_c): v = v_inf (1 - exp(-t D / M)) from rest, with
    # v_inf = v_c + F / D = -0.1 + 0.2 = 0.1 m/s; at 30 s, 4.3 time constants.
    v_inf = -0.1 + 0.024 / d
    tau = config.vehicle.mass_kg / d
    assert f.state[1] == pytest.approx(v_inf * (1.0 - math.exp(-30.0 / tau)), rel=1e-9)


def test_a_fix_shrinks_the_uncertainty_and_an_outlier_is_refused(world):
    _, config, _ = world
    f = _filter(config)
    for _ in range(3000):
        f.predict(0.0)
    before = f.x_std_m
    assert not f.correct(f.x_m + 10 * before, 0.003**2)
    assert f.x_std_m == before
    assert f.correct(f.x_m + 0.5 * before, 0.003**2)
    assert f.x_std_m < 0.003
    # The fix also tells the current: the 0.5-sigma miss came from it.
    assert f.current_x_m_s == pytest.approx(-0.1 + 0.5 * before / 30.0, rel=0.05)
    with pytest.raises(PositioningInputError, match='variance_m2 = 0.0'):
        f.correct(1.0, 0.0)
    with pytest.raises(PositioningInputError, match='force_x_n = nan'):
        f.predict(math.nan)


def _localiser(world, x0):
    mission, config, env = world
    f = _filter(config, x0_m=x0, x0_std_m=0.2)
    return PipeLocaliser(env, config.lidar, f, mission.faces_x_m)


def test_the_localiser_fuses_the_heading_and_takes_a_face(world):
    _, config, env = world
    model = LidarModel(config.lidar, env, seed=1)
    # At 45 degrees both rangers see the wall: the heading comes from them, fused with
    # the IMU's (1 degree off here) by inverse variance: nearer the rangers' 0.3 degree.
    loc = _localiser(world, 5.0)
    state = _state(0.02, 45.0, x=5.0)
    pose = loc.step((0.0, 0.0, math.radians(46.0)), 0.0, _ranges(model, state, 2.0))
    assert pose.heading_observed and pose.y_valid and not pose.face_seen
    assert abs(math.degrees(pose.psi_rad) - 45.0) < 0.2
    assert pose.y_m == pytest.approx(0.02, abs=1e-6)
    # Sailing at 8.5 m the front ranger sees the far end 1.4 m ahead: x is corrected
    # from a 0.2 m prior to the range's millimetres.
    loc = _localiser(world, 8.3)
    state = _state(0.0, 0.0, x=8.5)
    ray = lidar_rays(state, config.lidar)[0]
    front = _face(env, ray)
    left = _ranges(model, state, 2.0)[1]
    pose = loc.step((0.0, 0.0, 0.0), 0.0, (front, left))
    assert pose.face_seen and not pose.heading_observed
    assert pose.x_m == pytest.approx(8.5, abs=0.005) and pose.x_std_m < 0.004
    # No LiDAR pair this tick: dead reckoning only, the uncertainty grows.
    before = pose.x_std_m
    assert loc.step((0.0, 0.0, 0.0), 0.0, None).x_std_m > before


@pytest.mark.parametrize(
    ('x', 'psi_deg', 'wall_ranger'), [(8.5, 0.0, 'left'), (0.5, 90.0, 'front')]
)
def test_a_face_return_is_not_read_as_the_wall(world, x, psi_deg, wall_ranger):
    # Sailing near the far end (the front ranger sees it), calibrating near the start
    # end (the left ranger sees it): the other ranger alone gives y, the face gives x.
    mission, config, env = world
    model = LidarModel(config.lidar, env, seed=1)
    state = _state(0.03, psi_deg, x=x)
    ranges = list(_ranges(model, state, config.lidar.max_range_m))
    face_index = 1 if wall_ranger == 'front' else 0
    ray = lidar_rays(state, config.lidar)[face_index]
    ranges[face_index] = _face(env, ray)
    assert all(math.isfinite(r) for r in ranges)
    psi = math.radians(psi_deg)
    fix = lateral_fix(ranges, 0.0, 0.0, psi, env, config.lidar, y_prior_m=0.0)
    assert fix.rangers == (wall_ranger,) and not fix.heading_observed
    assert fix.y_m == pytest.approx(0.03, abs=1e-9)
    (face,) = face_fix(ranges, 0.0, 0.0, psi, 0.03, x, mission.faces_x_m, env, config.lidar)
    assert face.ranger != wall_ranger and face.x_m == pytest.approx(x, abs=1e-9)


def test_an_uncertain_damping_grows_the_uncertainty_as_its_sensitivity(world):
    _, config, _ = world
    m, d = config.vehicle.mass_kg, config.vehicle.damping_linear[0]
    f = _filter(config, x0_std_m=1e-9, current_std_m_s=1e-9, damping_std_fraction=0.1)
    for _ in range(3000):  # 30 s of a steady 0.024 N against the -0.1 m/s current
        f.predict(0.024)

    def x_at(delta, t=30.0):
        # From rest, M v' = F - D (1 + delta) (v - v_c): x(t) in closed form.
        damping = d * (1.0 + delta)
        tau = m / damping
        v_inf = -0.1 + 0.024 / damping
        return 0.5 + v_inf * (t - tau * (1.0 - math.exp(-t / tau)))

    # To first order x's std is 0.1 |dx / d delta|; the mean is the exact model's.
    sensitivity = (x_at(1e-6) - x_at(-1e-6)) / 2e-6
    assert f.x_std_m == pytest.approx(0.1 * abs(sensitivity), rel=0.01)
    assert f.x_m == pytest.approx(x_at(0.0), abs=1e-9)
    assert f.damping_error == 0.0  # nothing observed it
    with pytest.raises(PositioningInputError, match='damping_std_fraction = -0.1'):
        _filter(config, damping_std_fraction=-0.1)
