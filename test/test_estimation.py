# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Planar position from the two LiDAR ranges: round trips through the LiDAR model."""

import dataclasses
import math

import numpy as np
import pytest

from quadfloat_ros.control.estimation import (
    EstimationInputError,
    estimate_planar_position,
    naive_planar_position,
)
from quadfloat_ros.model.environment import Environment
from quadfloat_ros.model.sensors import LidarModel
from quadfloat_ros.params import EnvironmentParams, LidarParams, load_config

RADIUS = 0.75
POOL = EnvironmentParams()
DRY_POOL = dataclasses.replace(POOL, water_surface_reflects=False)
PIPE = EnvironmentParams(geometry='pipe')
EXACT = LidarParams(noise_std_m=0.0, quantum_m=0.0)
MM = LidarParams(noise_std_m=0.0, quantum_m=0.001)


def state(x=0.0, y=0.0, z=0.0, roll=0.0, pitch=0.0, yaw=0.0):
    s = np.zeros(12)
    s[:6] = (x, y, z, roll, pitch, yaw)
    return s


def random_pool_poses(n, seed, max_radius=0.6, max_tilt=0.15):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        r = max_radius * math.sqrt(rng.uniform())
        a = rng.uniform(-math.pi, math.pi)
        roll, pitch = rng.uniform(-max_tilt, max_tilt, 2)
        yield state(
            r * math.cos(a), r * math.sin(a), 0.0, roll, pitch, rng.uniform(-math.pi, math.pi)
        )


def estimate(ranges, s, env, lidar_params, **kwargs):
    return estimate_planar_position(
        ranges[0], ranges[1], s[3], s[4], s[5], env, lidar_params, z_m=s[2], **kwargs
    )


@pytest.mark.parametrize('env_params', [POOL, DRY_POOL], ids=['water', 'dry'])
def test_pool_round_trip_recovers_position_within_1_mm(env_params):
    env = Environment(env_params)
    lidar = LidarModel(EXACT, env, seed=1)
    recovered = rejected = 0
    for s in random_pool_poses(400, seed=42):
        hits = lidar.true_hits(s)
        ranges = lidar.sample(s)
        est = estimate(ranges, s, env, EXACT)
        on_wall = all(
            h.surface == 'wall' and math.isfinite(r) and r > 0 for h, r in zip(hits, ranges)
        )
        if on_wall:
            assert est.valid, (s, ranges, est.reason)
            assert math.hypot(est.x_m - s[0], est.y_m - s[1]) < 1e-3
            recovered += 1
        else:
            # A ray on the water, the floor, over the wall or too close: never a
            # silent wrong answer.
            assert not est.valid, (s, ranges, hits)
            assert est.reason
            rejected += 1
    # Both branches are exercised (tilted-down sensors see the water ~half the time).
    assert recovered >= 150 and rejected >= 10, (recovered, rejected)


def test_pool_round_trip_with_1_mm_quantisation_within_3_mm():
    env = Environment(POOL)
    lidar = LidarModel(MM, env, seed=1)
    errors = []
    for s in random_pool_poses(400, seed=7):
        est = estimate(lidar.sample(s), s, env, MM)
        if est.valid:
            errors.append(math.hypot(est.x_m - s[0], est.y_m - s[1]))
    assert len(errors) >= 150
    assert max(errors) < 3e-3
    assert 1e-4 < float(np.median(errors)) < 1e-3  # quantisation is really applied


def test_water_surface_readings_are_rejected_with_a_reason():
    env = Environment(POOL)
    lidar = LidarModel(EXACT, env, seed=1)
    s = state(0.1, 0.1, pitch=0.12)  # nose down: front sees water
    assert lidar.true_hits(s)[0].surface == 'water'
    est = estimate(lidar.sample(s), s, env, EXACT)
    assert not est.valid
    assert 'front looks down at the water surface' in est.reason
    assert math.isnan(est.x_m) and math.isnan(est.y_m)


def test_tilt_ignored_estimate_is_off_by_the_computed_amount():
    # Pool centre, nose up by 0.1 rad (front beam rises to the wall, no water).
    theta = -0.1
    a_x, a_z = 0.1, 0.03
    env = Environment(POOL)
    lidar = LidarModel(EXACT, env, seed=1)
    s = state(pitch=theta)
    ranges = lidar.sample(s)
    origin_x = a_x * math.cos(theta) + a_z * math.sin(theta)
    front = (RADIUS - origin_x) / math.cos(theta)
    assert ranges[0] == pytest.approx(front, abs=1e-12)
    # Ignoring the tilt, the front wall seems a_x + front away instead of RADIUS.
    expected_dx = RADIUS - a_x - front  # -6.77 mm
    assert expected_dx == pytest.approx(-6.77e-3, abs=1e-5)
    tilt_ignored = estimate_planar_position(*ranges, 0.0, 0.0, 0.0, env, EXACT)
    assert tilt_ignored.x_m == pytest.approx(expected_dx, abs=5e-5)
    compensated = estimate(ranges, s, env, EXACT)
    assert abs(compensated.x_m) < 1e-9 and abs(compensated.y_m) < 1e-9


def test_tilt_ignored_error_at_0_1_rad_in_roll_and_pitch():
    env = Environment(POOL)
    lidar = LidarModel(EXACT, env, seed=1)
    s = state(0.2, -0.15, roll=0.1, pitch=-0.1, yaw=0.6)  # both beams rise
    ranges = lidar.sample(s)
    ignored = estimate_planar_position(*ranges, 0.0, 0.0, s[5], env, EXACT)
    full = estimate(ranges, s, env, EXACT)
    assert math.hypot(ignored.x_m - s[0], ignored.y_m - s[1]) > 5e-3
    assert math.hypot(full.x_m - s[0], full.y_m - s[1]) < 1e-9


def test_papers_naive_reading_is_off_by_centimetres_after_a_yaw():
    # Level, at (0.3, -0.2), heading 0.5 rad: the paper's x = R - a_x - front ignores
    # that the beam now runs at 0.5 rad to odom x.
    x0, y0, yaw = 0.3, -0.2, 0.5
    env = Environment(POOL)
    lidar = LidarModel(EXACT, env, seed=1)
    s = state(x0, y0, yaw=yaw)
    front, left = lidar.sample(s)
    # Independent chord distance: origin o, unit d, solve |o + t d| = R for t > 0.
    c, sn = math.cos(yaw), math.sin(yaw)
    o = np.array([x0 + 0.1 * c, y0 + 0.1 * sn])
    d = np.array([c, sn])
    t = -o @ d + math.sqrt((o @ d) ** 2 - o @ o + RADIUS**2)
    assert front == pytest.approx(t, abs=1e-12)
    naive_x, _naive_y = naive_planar_position(front, left, env, EXACT)
    assert naive_x == pytest.approx(RADIUS - 0.1 - t, abs=1e-12)
    assert abs(naive_x - x0) > 0.02
    full = estimate((front, left), s, env, EXACT)
    assert full.x_m == pytest.approx(x0, abs=1e-9)
    assert full.y_m == pytest.approx(y0, abs=1e-9)


def test_pool_covariance_matches_monte_carlo():
    params = LidarParams(noise_std_m=0.003, quantum_m=0.0)
    env = Environment(POOL)
    s = state(0.25, 0.1, roll=0.05, pitch=-0.04, yaw=2.2)
    lidar = LidarModel(params, env, seed=9)
    estimates = []
    for _ in range(3000):
        est = estimate(lidar.sample(s), s, env, params)
        assert est.valid
        estimates.append((est.x_m, est.y_m))
    sample_cov = np.cov(np.array(estimates).T)
    reported = estimate(LidarModel(EXACT, env, seed=1).sample(s), s, env, params).covariance
    # Linearisation at 3 mm noise is exact to far better than the 3000-sample spread.
    np.testing.assert_allclose(np.diag(sample_cov), np.diag(reported), rtol=0.08)
    np.testing.assert_allclose(
        sample_cov[0, 1], reported[0, 1], atol=0.08 * math.sqrt(reported[0, 0] * reported[1, 1])
    )
    np.testing.assert_allclose(
        np.mean(estimates, axis=0), s[:2], atol=4 * math.sqrt(max(np.diag(reported)) / 3000)
    )


@pytest.mark.parametrize(
    'front,left,needle',
    [
        (math.nan, 0.6, 'front range is NaN'),
        (math.inf, 0.6, 'front: no return'),
        (0.6, -math.inf, 'left: closer than'),
        (0.6, 5.0, 'left range 5.0 m outside'),
        (math.inf, math.inf, 'left: no return'),
    ],
)
def test_unusable_ranges_give_invalid_with_reason(front, left, needle):
    est = estimate_planar_position(front, left, 0.0, 0.0, 0.0, Environment(POOL), EXACT)
    assert not est.valid
    assert needle in est.reason
    assert not est.x_observable and not est.y_observable
    assert np.all(np.isinf(np.diag(est.covariance)))


def test_inconsistent_ranges_are_rejected():
    # Both walls 1.4 m away from the centre of a 1.5 m pool: no such place.
    est = estimate_planar_position(1.4, 1.4, 0.0, 0.0, 0.0, Environment(POOL), EXACT)
    assert not est.valid
    assert 'inconsistent' in est.reason or 'reproduces' in est.reason


def test_non_finite_attitude_raises():
    with pytest.raises(EstimationInputError, match='pitch'):
        estimate_planar_position(0.6, 0.6, 0.0, math.nan, 0.0, Environment(POOL), EXACT)


def test_estimate_is_immutable():
    est = estimate_planar_position(0.65, 0.65, 0.0, 0.0, 0.0, Environment(POOL), EXACT)
    assert est.valid and est.x_m == pytest.approx(0.0) and est.y_m == pytest.approx(0.0)
    with pytest.raises(ValueError):
        est.covariance[0, 0] = 1.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        est.x_m = 1.0


# --------------------------------------------------------------------------------------
# Pipe along odom x
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    'y0,roll,pitch', [(0.0, 0.1, 0.05), (0.08, 0.12, -0.1), (-0.1, 0.05, 0.1), (0.05, 0.0, 0.0)]
)
def test_pipe_y_from_the_left_range_with_tilt_and_x_unobservable(y0, roll, pitch):
    env = Environment(PIPE)
    lidar = LidarModel(EXACT, env, seed=1)
    s = state(3.0, y0, roll=roll, pitch=pitch, yaw=0.0)
    front, left = lidar.sample(s)
    # Heading along the axis the front beam meets no wall within range (the crown is
    # over 3 m ahead at 0.1 rad nose up), or the water when the nose is down.
    if pitch > 0:
        assert lidar.true_hits(s)[0].surface == 'water'
    else:
        assert front == math.inf
    est = estimate((front, left), s, env, EXACT)
    assert est.valid and est.y_observable and not est.x_observable
    assert math.isnan(est.x_m)
    assert est.y_m == pytest.approx(y0, abs=1e-9)
    assert 'x unobservable' in est.reason
    assert est.covariance[0, 0] == math.inf


def test_pipe_level_closed_form_and_tilt_matters():
    env = Environment(PIPE)
    lidar = LidarModel(EXACT, env, seed=1)
    # Level at y0: left beam at z = 0.03 hits y = sqrt(R^2 - (0.03 - zc)^2).
    y0 = 0.05
    _, left = lidar.sample(state(0.0, y0))
    half_chord = math.sqrt(0.3**2 - (0.03 - 0.1) ** 2)
    assert left == pytest.approx(half_chord - y0 - 0.1, abs=1e-12)
    # Rolled 0.12 rad: ignoring the roll misplaces y by millimetres.
    s = state(0.0, y0, roll=0.12)
    ranges = lidar.sample(s)
    ignored = estimate_planar_position(*ranges, 0.0, 0.0, 0.0, env, EXACT)
    assert abs(ignored.y_m - y0) > 3e-3
    assert estimate(ranges, s, env, EXACT).y_m == pytest.approx(y0, abs=1e-9)


def test_pipe_fuses_front_and_left_when_yawed_and_falls_back_to_one():
    env = Environment(PIPE)
    lidar = LidarModel(EXACT, env, seed=1)
    s = state(0.0, 0.03, roll=0.05, pitch=-0.05, yaw=0.4)  # front meets the left wall
    front, left = lidar.sample(s)
    assert math.isfinite(front) and math.isfinite(left)
    est = estimate((front, left), s, env, MM)
    assert est.valid and est.y_m == pytest.approx(0.03, abs=1e-9)
    only_front = estimate((front, math.nan), s, env, MM)
    assert only_front.valid and only_front.y_m == pytest.approx(0.03, abs=1e-9)
    assert 'left range is NaN' in only_front.reason
    # Two ranges give a smaller variance than either alone.
    only_left = estimate((math.inf, left), s, env, MM)
    assert est.covariance[1, 1] < min(only_front.covariance[1, 1], only_left.covariance[1, 1])


def test_pipe_with_both_sensors_on_the_water_is_invalid():
    env = Environment(PIPE)
    lidar = LidarModel(EXACT, env, seed=1)
    s = state(0.0, 0.0, roll=-0.15, pitch=0.15, yaw=0.3)
    assert [h.surface for h in lidar.true_hits(s)] == ['water', 'water']
    est = estimate(lidar.sample(s), s, env, EXACT)
    assert not est.valid and 'water surface' in est.reason


def test_pipe_round_trip_random_poses():
    env = Environment(PIPE)
    lidar = LidarModel(MM, env, seed=1)
    rng = np.random.default_rng(11)
    recovered = 0
    for _ in range(300):
        s = state(
            rng.uniform(-5, 5),
            rng.uniform(-0.15, 0.15),
            0.0,
            *rng.uniform(-0.15, 0.15, 2),
            rng.uniform(-0.5, 0.5),
        )
        hits = lidar.true_hits(s)
        ranges = lidar.sample(s)
        est = estimate(ranges, s, env, MM)
        if est.valid:
            assert est.y_m == pytest.approx(s[1], abs=3e-3)
            recovered += 1
        else:
            assert not any(
                h.surface == 'wall' and math.isfinite(r) for h, r in zip(hits, ranges)
            ), est.reason
    assert recovered >= 200


# --------------------------------------------------------------------------------------
# beam_model cone_min: the estimator inverts the nearest hit over the cone
# --------------------------------------------------------------------------------------

CONFIGURED = load_config().lidar  # sensors 7 cm above base_link
HALF_CONE = 0.5 * CONFIGURED.field_of_view_rad
CONE = dataclasses.replace(CONFIGURED, beam_model='cone_min', noise_std_m=0.0, quantum_m=0.0)
CONE_MM = dataclasses.replace(CONE, quantum_m=0.001)
CONE_LOW = dataclasses.replace(EXACT, beam_model='cone_min')  # schema default: 3 cm
# Tolerances stated for cone_min (docs: estimation module): exact ranges give the exact
# position, or one of several that fit within 5 mm of each other; 1 mm rounding adds
# its propagated error, at most 1 cm over these sweeps (the wall is close and oblique).
CONE_EXACT_TOL_M = 5e-3
CONE_MM_TOL_M = 1e-2


def test_cone_min_at_the_pool_centre_is_refused_not_inverted_as_a_wall():
    # The case: level at the centre, both lower cone edges meet the water
    # h / sin(half cone) away, long before the 0.65 m wall.
    env = Environment(POOL)
    lidar = LidarModel(CONE, env, seed=1)
    s = state()
    water = CONFIGURED.front_offset_m[2] / math.sin(HALF_CONE)
    assert water == pytest.approx(0.3208, abs=1e-4)
    assert [h.surface for h in lidar.true_hits(s)] == ['water', 'water']
    ranges = lidar.sample(s)
    assert ranges == pytest.approx((water, water), abs=1e-12)
    # What inverting the central beam made of these ranges (the bug): the vehicle on
    # the diagonal where both wall points are a = offset + range away,
    # x = y = (sqrt(2 R^2 - a^2) - a) / 2, 0.39 m off, valid and without a word.
    central = estimate(ranges, s, env, dataclasses.replace(CONE, beam_model='central'))
    a = CONFIGURED.front_offset_m[0] + water
    expected = 0.5 * (math.sqrt(2.0 * RADIUS**2 - a * a) - a)
    assert central.valid and not central.reason
    assert (central.x_m, central.y_m) == pytest.approx((expected, expected), abs=1e-9)
    assert math.hypot(central.x_m, central.y_m) == pytest.approx(0.391, abs=1e-3)
    # Inverting the model it measures with: no position, and why.
    est = estimate(ranges, s, env, CONE)
    assert not est.valid and math.isnan(est.x_m) and math.isnan(est.y_m)
    for name in ('front', 'left'):
        assert (
            f'{name} looks down at the water surface with the lower edge of its cone '
            f'({water:.3f} m away along it'
        ) in est.reason
    assert 'cone_min' in est.reason
    # With the configured noise and rounding too: never a position, whatever the draw.
    noisy = dataclasses.replace(CONFIGURED, beam_model='cone_min')
    lidar = LidarModel(noisy, env, seed=3)
    for _ in range(300):
        assert not estimate(lidar.sample(s), s, env, noisy, prior_xy=(0.0, 0.0)).valid


def _pool_sweep(lidar_params, env_params, seed, n=400, prior_std_m=0.002):
    """(pose, true hits, ranges, estimate) over random poses; prior = truth + noise."""
    env = Environment(env_params)
    lidar = LidarModel(lidar_params, env, seed=1)
    rng = np.random.default_rng(seed)
    for s in random_pool_poses(n, seed=seed):
        prior = None if prior_std_m is None else tuple(s[:2] + rng.normal(0, prior_std_m, 2))
        ranges = lidar.sample(s)
        yield s, lidar.true_hits(s), ranges, estimate(ranges, s, env, lidar_params, prior_xy=prior)


@pytest.mark.parametrize('lidar_params', [CONE, CONE_LOW], ids=['7cm', '3cm'])
@pytest.mark.parametrize('env_params', [POOL, DRY_POOL], ids=['water', 'dry'])
def test_cone_min_pool_sweep_is_exact_or_refused(lidar_params, env_params):
    recovered = exact = on_wall = 0
    for s, hits, ranges, est in _pool_sweep(lidar_params, env_params, seed=42):
        wall = all(
            h.surface == 'wall' and math.isfinite(r) and r > 0 for h, r in zip(hits, ranges)
        )
        on_wall += wall
        if est.valid:
            # Only wall readings are ever inverted, and to the truth.
            assert wall, (s, hits, est)
            error = math.hypot(est.x_m - s[0], est.y_m - s[1])
            assert error < CONE_EXACT_TOL_M, (s, ranges, est)
            recovered += 1
            exact += error < 1e-9
        else:
            assert est.reason
    # The nearest hit is on the water (or over the wall) unless the wall is close: few
    # wall readings with the water reflecting, and all but a handful are recovered.
    assert recovered >= 0.9 * on_wall and exact >= 0.9 * recovered, (on_wall, recovered, exact)
    assert on_wall >= (10 if env_params is POOL else 100)


@pytest.mark.parametrize('env_params', [POOL, DRY_POOL], ids=['water', 'dry'])
def test_cone_min_pool_sweep_with_1_mm_rounding_within_1_cm(env_params):
    errors = []
    for s, hits, _ranges, est in _pool_sweep(CONE_MM, env_params, seed=7):
        if est.valid:
            assert all(h.surface == 'wall' for h in hits), (s, hits, est)
            errors.append(math.hypot(est.x_m - s[0], est.y_m - s[1]))
        else:
            assert est.reason
    assert len(errors) >= (30 if env_params is POOL else 150)
    assert max(errors) < CONE_MM_TOL_M
    assert 1e-4 < float(np.median(errors)) < 1.5e-3


def test_cone_min_inverts_the_edge_ray_that_returned_the_range():
    # Level at (0.4, 0.4) facing +x: the wall curves towards the beams, so the cone
    # edge rays leaning towards each other reach it first (0.120 m; the axes: 0.134 m).
    env = Environment(POOL)
    s = state(0.4, 0.4)
    axis_front = math.sqrt(RADIUS**2 - 0.4**2) - 0.5
    central = LidarModel(dataclasses.replace(CONE, beam_model='central'), env, seed=1)
    assert central.sample(s)[0] == pytest.approx(axis_front, abs=1e-12)
    ranges = LidarModel(CONE, env, seed=1).sample(s)
    assert ranges[0] == pytest.approx(ranges[1], abs=1e-12)  # symmetric about x = y
    assert ranges[0] < axis_front - 0.01
    est = estimate(ranges, s, env, CONE)
    assert est.valid and not est.reason
    assert (est.x_m, est.y_m) == pytest.approx((0.4, 0.4), abs=1e-12)
    # The covariance is that of the edge rays' geometry (Monte Carlo of the noise).
    noisy = dataclasses.replace(CONE, noise_std_m=0.001)
    lidar = LidarModel(noisy, env, seed=4)
    samples = []
    for _ in range(1000):
        e = estimate(lidar.sample(s), s, env, noisy, prior_xy=(0.4, 0.4))
        assert e.valid
        samples.append((e.x_m, e.y_m))
    reported = estimate(ranges, s, env, noisy).covariance
    sample_cov = np.cov(np.array(samples).T)
    # 1000 samples: a variance is estimated to 4.5 % (1 sigma).
    np.testing.assert_allclose(np.diag(sample_cov), np.diag(reported), rtol=0.15)
    np.testing.assert_allclose(
        sample_cov[0, 1], reported[0, 1], atol=0.15 * math.sqrt(reported[0, 0] * reported[1, 1])
    )


def test_cone_min_ambiguity_needs_a_prior_that_decides():
    # Tilted in the dry pool: two positions 0.10 m apart both give these two ranges as
    # the nearest hit over the cone.  No prior: refused; a prior at either: that one.
    env = Environment(DRY_POOL)
    s = state(0.54, -0.01, roll=0.08, pitch=-0.08, yaw=2.36)
    ranges = LidarModel(CONE, env, seed=1).sample(s)
    refused = estimate(ranges, s, env, CONE)
    assert not refused.valid
    assert 'positions up to 0.101 m apart fit the ranges' in refused.reason
    assert 'no prior tells them apart' in refused.reason
    chosen = estimate(ranges, s, env, CONE, prior_xy=(0.54, -0.01))
    assert chosen.valid and 'two positions fit' in chosen.reason
    assert (chosen.x_m, chosen.y_m) == pytest.approx((0.54, -0.01), abs=1e-12)
    other = [float(v) for v in chosen.reason.split('other: ')[1].rstrip(')').split(', ')]
    assert math.hypot(other[0] - 0.54, other[1] + 0.01) == pytest.approx(0.101, abs=1e-3)
    # Halfway between the two: the prior does not decide, so no position.
    middle = (0.5 * (0.54 + other[0]), 0.5 * (-0.01 + other[1]))
    undecided = estimate(ranges, s, env, CONE, prior_xy=middle)
    assert not undecided.valid and 'prior is not clearly nearer' in undecided.reason


@pytest.mark.parametrize('lidar_params', [CONE, CONE_MM], ids=['exact', 'mm'])
def test_cone_min_pipe_sweep_is_exact_or_refused(lidar_params):
    env = Environment(PIPE)
    lidar = LidarModel(lidar_params, env, seed=1)
    rng = np.random.default_rng(11)
    tolerance = CONE_EXACT_TOL_M if lidar_params is CONE else CONE_MM_TOL_M
    recovered = 0
    for _ in range(300):
        s = state(
            rng.uniform(-5, 5),
            rng.uniform(-0.15, 0.15),
            0.0,
            *rng.uniform(-0.15, 0.15, 2),
            rng.uniform(-0.5, 0.5),
        )
        hits = lidar.true_hits(s)
        est = estimate(
            lidar.sample(s), s, env, lidar_params, prior_xy=(0.0, s[1] + rng.normal(0.0, 0.002))
        )
        if est.valid:
            assert any(h.surface == 'wall' for h in hits), (s, hits, est)
            assert abs(est.y_m - s[1]) < tolerance, (s, est)
            assert math.isnan(est.x_m) and not est.x_observable
            recovered += 1
        else:
            assert est.reason
    assert recovered >= 150


@pytest.mark.parametrize('seed', range(5))
def test_lidar_pairing_gives_every_pair_whatever_the_arrival_order(seed):
    """Ranges and attitudes in a random order (each writer's own in stamp order, as DDS
    delivers them): every pair comes out once, with the attitude of its own stamp."""
    from quadfloat_ros.control.lidar_pairing import LidarPairing

    rng = np.random.default_rng(seed)
    stamps = [k * 30_000_000 for k in range(60)]
    streams = {
        'front': [('front', t, 1.0 + k) for k, t in enumerate(stamps)],
        'left': [('left', t, 2.0 + k) for k, t in enumerate(stamps)],
        'imu': [('imu', t, (0.0, 0.0, 0.0, float(k))) for k, t in enumerate(stamps)],
    }
    pairing = LidarPairing(capacity=100)
    out = []
    while any(streams.values()):
        name = rng.choice([n for n, s in streams.items() if s])
        kind, t, value = streams[name].pop(0)
        if kind == 'imu':
            pairing.add_attitude(t, value)
        else:
            pairing.add_range(kind, t, value)
        out += list(pairing.ready())
    assert sorted(p.stamp_ns for p in out) == stamps
    for p in out:
        k = stamps.index(p.stamp_ns)
        assert (p.front_m, p.left_m, p.attitude[3]) == (1.0 + k, 2.0 + k, float(k))
        assert p.exact
    assert pairing.waiting == 0 and pairing.held('front') == pairing.held('left') == 0


def test_lidar_pairing_is_bounded_and_counts_what_it_drops():
    from quadfloat_ros.control.lidar_pairing import LidarPairing

    pairing = LidarPairing(capacity=3)
    for k in range(5):
        pairing.add_range('front', k, 1.0)
    assert pairing.held('front') == 3 and pairing.evicted == 2
    pairing.add_range('left', 0, 2.0)  # its partner was dropped
    assert pairing.held('left') == 1
    pairing.add_range('left', 4, 2.0)
    pairing.add_attitude(3, (0.0, 0.0, 0.0, 1.0))
    assert list(pairing.ready()) == []  # no attitude at or after 4 yet
    pairing.add_attitude(5, (0.0, 0.0, 0.0, 1.0))
    (pair,) = pairing.ready()
    assert (pair.stamp_ns, pair.attitude_stamp_ns, pair.exact) == (4, 3, False)
    with pytest.raises(ValueError, match='capacity'):
        LidarPairing(0)
