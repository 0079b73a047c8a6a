# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Environment ray casting, IMU and LiDAR models against closed-form answers."""

import dataclasses
import math

import numpy as np
import pytest

from quadfloat_ros.model.environment import Environment, EnvironmentInputError
from quadfloat_ros.model.geometry import (
    euler_from_quaternion,
    quaternion_from_euler,
    quaternion_from_rotation_matrix,
    rotation_matrix,
)
from quadfloat_ros.model.sensors import (
    RADIATION_TYPE_INFRARED,
    ImuModel,
    LidarModel,
    SensorInputError,
    correct_imu,
    lidar_rays,
)
from quadfloat_ros.params import ConfigError, EnvironmentParams, ImuParams, LidarParams

G = 9.81
RADIUS = 0.75  # paper: 1.5 m pool
OFFSET = 0.1  # default sensor offsets along their axes
SENSOR_Z = 0.03  # default sensor height above base_link

POOL = EnvironmentParams()
PIPE = EnvironmentParams(geometry='pipe')  # D = 0.6 m, 0.2 m of water
EXACT_LIDAR = LidarParams(noise_std_m=0.0, quantum_m=0.0)
EXACT_IMU = ImuParams(
    gyro_noise_std_rad_s=0.0,
    accel_noise_std_m_s2=0.0,
    orientation_noise_std_rad=0.0,
    orientation_quantum_rad=0.0,
    gyro_quantum_rad_s=0.0,
    accel_quantum_m_s2=0.0,
)


def state(x=0.0, y=0.0, z=0.0, roll=0.0, pitch=0.0, yaw=0.0):
    s = np.zeros(12)
    s[:6] = (x, y, z, roll, pitch, yaw)
    return s


def same_rotation(q1, q2, atol=1e-12):
    return np.allclose(q1, q2, atol=atol) or np.allclose(q1, -np.asarray(q2), atol=atol)


# --------------------------------------------------------------------------------------
# Environment
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    'origin,direction,expected',
    [
        ((0, 0, 0.03), (1, 0, 0), RADIUS),
        ((0.3, 0, 0.03), (1, 0, 0), RADIUS - 0.3),
        ((0.3, 0, 0.03), (-1, 0, 0), RADIUS + 0.3),
        ((0, 0.4, 0.03), (1, 0, 0), math.sqrt(RADIUS**2 - 0.4**2)),  # chord
        ((0.2, 0.1, 0.03), (0, 1, 0), math.sqrt(RADIUS**2 - 0.2**2) - 0.1),
    ],
)
def test_pool_horizontal_rays_hit_the_wall_at_the_chord_distance(origin, direction, expected):
    hit = Environment(POOL).ray_hit(origin, direction)
    assert hit.surface == 'wall'
    assert hit.distance_m == pytest.approx(expected, abs=1e-12)


def test_pool_ray_over_the_wall_and_straight_up_see_nothing():
    env = Environment(POOL)
    wall_top = 0.3 - 0.08
    # Rising 0.3 m over 0.75 m: above the 0.22 m wall top.
    up = np.array([RADIUS, 0.0, 0.3]) / math.hypot(RADIUS, 0.3)
    assert env.ray_distance((0, 0, 0), up) == math.inf
    assert env.ray_hit((0, 0, 0.05), (0, 0, 1)).surface == 'none'
    # Just below the top still hits.
    below = np.array([RADIUS, 0.0, wall_top - 0.01]) / math.hypot(RADIUS, wall_top - 0.01)
    assert env.ray_distance((0, 0, 0), below) == pytest.approx(
        math.hypot(RADIUS, wall_top - 0.01), abs=1e-12
    )


def test_pool_downward_ray_hits_the_water_or_the_floor():
    down = np.array([math.cos(0.3), 0.0, -math.sin(0.3)])
    assert Environment(POOL).ray_hit((0, 0, 0.05), down).surface == 'water'
    assert Environment(POOL).ray_distance((0, 0, 0.05), down) == pytest.approx(
        0.05 / math.sin(0.3), abs=1e-12
    )
    dry = Environment(dataclasses.replace(POOL, water_surface_reflects=False))
    hit = dry.ray_hit((0, 0, 0.05), down)
    assert hit.surface == 'floor'
    assert hit.distance_m == pytest.approx((0.05 + 0.08) / math.sin(0.3), abs=1e-12)


def test_pipe_geometry_closed_forms():
    env = Environment(PIPE)
    radius, axis_z = 0.3, 0.3 - 0.2
    assert env.axis_z_m == pytest.approx(axis_z)
    assert env.water_half_width_m == pytest.approx(math.sqrt(radius**2 - axis_z**2))
    # Sideways from the water line: where the circle crosses z = 0.03.
    assert env.ray_distance((5.0, 0, 0.03), (0, 1, 0)) == pytest.approx(
        math.sqrt(radius**2 - (0.03 - axis_z) ** 2), abs=1e-12
    )
    # Along the axis: no wall, ever.
    assert env.ray_hit((0, 0, 0.03), (1, 0, 0)).surface == 'none'
    # Straight up to the crown.
    assert env.ray_distance((0, 0, 0.03), (0, 0, 1)) == pytest.approx(
        axis_z + radius - 0.03, abs=1e-12
    )
    # Down: the water; without reflection, the invert under 0.2 m of water.
    assert env.ray_hit((0, 0, 0.03), (0, 0, -1)).distance_m == pytest.approx(0.03)
    dry = Environment(dataclasses.replace(PIPE, water_surface_reflects=False))
    assert dry.ray_hit((0, 0, 0.03), (0, 0, -1)).distance_m == pytest.approx(0.23)


def test_contains_and_start_pose():
    env = Environment(dataclasses.replace(POOL, start_x_m=0.2, start_y_m=-0.1, start_yaw_rad=0.5))
    assert env.contains(0.74, 0.0) and not env.contains(0.76, 0.0)
    start = env.start_pose()
    assert (start.x_m, start.y_m, start.yaw_rad) == (0.2, -0.1, 0.5)
    np.testing.assert_array_equal(start.state(), state(0.2, -0.1, 0.0, 0.0, 0.0, 0.5))
    pipe = Environment(PIPE)
    assert pipe.contains(100.0, 0.28) and not pipe.contains(0.0, 0.29)


def test_start_outside_the_water_and_bad_rays_raise():
    # The configuration schema refuses a start off the water, naming the key.
    with pytest.raises(ConfigError, match='start_x_m'):
        Environment(dataclasses.replace(POOL, start_x_m=1.0))
    env = Environment(POOL)
    with pytest.raises(EnvironmentInputError, match='unit vector'):
        env.ray_distance((0, 0, 0), (2, 0, 0))
    with pytest.raises(EnvironmentInputError, match='shape'):
        env.ray_distance((0, 0), (1, 0, 0))


# --------------------------------------------------------------------------------------
# IMU
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    'mounting,expected_accel',
    [
        ((0.0, 0.0, 0.0), (0.0, 0.0, G)),
        ((0.0, 0.0, math.pi / 2), (0.0, 0.0, G)),
        ((math.pi, 0.0, 0.0), (0.0, 0.0, -G)),  # mounted upside down
        ((0.0, 0.2, 0.0), (-G * math.sin(0.2), 0.0, G * math.cos(0.2))),
        ((0.3, 0.0, 0.0), (0.0, G * math.sin(0.3), G * math.cos(0.3))),
    ],
)
def test_imu_at_rest_reads_g_rotated_by_the_mounting(mounting, expected_accel):
    params = dataclasses.replace(EXACT_IMU, mounting_rpy_rad=mounting)
    sample = ImuModel(params, seed=1).sample(state(), (0.0, 0.0, G), (0.0, 0.0, 0.0))
    np.testing.assert_allclose(sample.linear_acceleration, expected_accel, atol=1e-12)
    np.testing.assert_allclose(sample.angular_velocity, 0.0, atol=1e-15)


@pytest.mark.parametrize('attitude', [(0.0, 0.0, 0.0), (0.1, -0.05, 1.3), (-0.2, 0.15, -2.9)])
@pytest.mark.parametrize(
    'mounting', [(0.0, 0.0, 0.0), (0.0, 0.0, -math.pi / 2), (0.05, -0.1, 0.2)]
)
def test_imu_orientation_is_attitude_times_mounting(attitude, mounting):
    params = dataclasses.replace(EXACT_IMU, mounting_rpy_rad=mounting)
    sample = ImuModel(params, seed=1).sample(state(0.1, 0.2, 0.0, *attitude), (0, 0, G), (0, 0, 0))
    expected = quaternion_from_rotation_matrix(
        rotation_matrix(*attitude) @ rotation_matrix(*mounting)
    )
    assert same_rotation(sample.orientation, expected, atol=1e-12)
    if mounting == (0.0, 0.0, 0.0):
        assert same_rotation(sample.orientation, quaternion_from_euler(*attitude))


def test_imu_rotates_rates_into_imu_link():
    # imu_link yawed +90 degrees in base_link: body x appears on imu -y.
    params = dataclasses.replace(EXACT_IMU, mounting_rpy_rad=(0.0, 0.0, math.pi / 2))
    sample = ImuModel(params, seed=1).sample(state(), (1.0, 0.0, G), (0.3, 0.0, 0.1))
    np.testing.assert_allclose(sample.angular_velocity, (0.0, -0.3, 0.1), atol=1e-12)
    np.testing.assert_allclose(sample.linear_acceleration, (0.0, -1.0, G), atol=1e-12)


def _imu_series(params, n, seed=11, omega=(0.1, -0.2, 0.3), attitude=(0.05, -0.02, 0.7)):
    model = ImuModel(params, seed=seed)
    s = state(0.0, 0.0, 0.0, *attitude)
    samples = [model.sample(s, (0.0, 0.0, G), omega) for _ in range(n)]
    return (
        np.array([x.angular_velocity for x in samples]),
        np.array([x.linear_acceleration for x in samples]),
        samples,
    )


def test_imu_noise_statistics_and_bias_under_a_seeded_rng():
    n = 20000
    params = ImuParams(
        gyro_noise_std_rad_s=0.002,
        accel_noise_std_m_s2=0.02,
        gyro_bias_rad_s=(0.01, -0.02, 0.005),
        accel_bias_m_s2=(0.05, 0.0, -0.1),
    )
    omega = np.array([0.1, -0.2, 0.3])
    gyro, accel, samples = _imu_series(params, n, omega=omega)
    for data, true, bias, std, variance in (
        (
            gyro,
            omega,
            params.gyro_bias_rad_s,
            params.gyro_noise_std_rad_s,
            samples[0].angular_velocity_covariance_diag,
        ),
        (
            accel,
            np.array([0.0, 0.0, G]),
            params.accel_bias_m_s2,
            params.accel_noise_std_m_s2,
            samples[0].linear_acceleration_covariance_diag,
        ),
    ):
        np.testing.assert_allclose(data.std(axis=0), std, rtol=0.05)
        # Six means are compared: 3 sigma each would false-alarm for ~1.6 % of seeds,
        # 4 sigma keeps the family-wise rate at 0.04 % (sigma: the quantised output's).
        np.testing.assert_allclose(
            data.mean(axis=0) - true, bias, atol=4.0 * math.sqrt(variance[0]) / math.sqrt(n)
        )
    # The reported covariance is the measured variance (noise + LSB^2/12).
    np.testing.assert_allclose(
        gyro.var(axis=0), samples[0].angular_velocity_covariance_diag, rtol=0.05
    )
    np.testing.assert_allclose(
        accel.var(axis=0), samples[0].linear_acceleration_covariance_diag, rtol=0.05
    )


def test_imu_orientation_noise_statistics():
    n = 20000
    params = ImuParams(orientation_noise_std_rad=0.004)
    attitude = (0.05, -0.02, 0.7)
    _, _, samples = _imu_series(params, n, attitude=attitude)
    angles = np.array([euler_from_quaternion(x.orientation) for x in samples])
    np.testing.assert_allclose(angles.std(axis=0), 0.004, rtol=0.05)
    np.testing.assert_allclose(angles.mean(axis=0), attitude, atol=3 * 0.004 / math.sqrt(n))


def test_imu_outputs_are_quantised_to_the_lsb():
    params = ImuParams()
    gyro, accel, _samples = _imu_series(params, 2000)
    for data, lsb in ((gyro, params.gyro_quantum_rad_s), (accel, params.accel_quantum_m_s2)):
        counts = data / lsb
        np.testing.assert_allclose(counts, np.round(counts), atol=1e-6)
        steps = np.diff(np.unique(data[:, 0]))
        assert steps.min() == pytest.approx(lsb, rel=1e-6)


def test_imu_saturates_at_full_scale():
    params = dataclasses.replace(EXACT_IMU)
    big = ImuModel(params, seed=1).sample(state(), (0.0, 0.0, 100.0), (50.0, -50.0, 0.0))
    np.testing.assert_allclose(
        big.angular_velocity, (params.gyro_range_rad_s, -params.gyro_range_rad_s, 0.0)
    )
    assert big.linear_acceleration[2] == pytest.approx(params.accel_range_m_s2)


def test_imu_same_seed_same_samples_other_seed_other_samples():
    params = ImuParams()
    a = _imu_series(params, 50, seed=7)
    b = _imu_series(params, 50, seed=7)
    c = _imu_series(params, 50, seed=8)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])
    assert not np.array_equal(a[0], c[0])


def test_imu_sample_is_immutable_and_inputs_untouched():
    s = state(roll=0.1)
    before = s.copy()
    sample = ImuModel(ImuParams(), seed=1).sample(s, np.array([0, 0, G]), np.zeros(3))
    np.testing.assert_array_equal(s, before)
    with pytest.raises(ValueError):
        sample.angular_velocity[0] = 1.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        sample.orientation = None


def test_correct_imu_inverts_mounting_and_bias():
    params = dataclasses.replace(
        EXACT_IMU,
        mounting_rpy_rad=(0.1, -0.2, 2.0),
        gyro_bias_rad_s=(0.01, -0.03, 0.02),
        accel_bias_m_s2=(0.2, -0.1, 0.3),
    )
    attitude = (0.12, -0.07, -1.1)
    omega_b = np.array([0.2, -0.4, 0.6])
    f_b = np.array([0.5, -0.3, 9.7])
    sample = ImuModel(params, seed=3).sample(state(0, 0, 0, *attitude), f_b, omega_b)
    for given in (
        sample,
        (sample.orientation, sample.angular_velocity, sample.linear_acceleration),
    ):
        corrected = correct_imu(given, params)
        assert same_rotation(corrected.orientation, quaternion_from_euler(*attitude))
        np.testing.assert_allclose(corrected.angular_velocity, omega_b, atol=1e-12)
        np.testing.assert_allclose(corrected.specific_force, f_b, atol=1e-12)
    # Unpacks as the (orientation, omega_b, specific force) triple.
    _q, w, _f = correct_imu(sample, params)
    np.testing.assert_allclose(w, omega_b, atol=1e-12)


@pytest.mark.parametrize(
    'call,match',
    [
        (lambda m: m.sample(np.zeros(6), (0, 0, G), (0, 0, 0)), r'state'),
        (lambda m: m.sample(np.zeros(12), (0, 0), (0, 0, 0)), 'specific_force_body'),
        (lambda m: m.sample(np.zeros(12), (0, 0, G), (0, math.nan, 0)), 'omega_body'),
    ],
)
def test_imu_bad_inputs_raise(call, match):
    with pytest.raises(SensorInputError, match=match):
        call(ImuModel(ImuParams(), seed=1))


def test_bad_seed_raises():
    with pytest.raises(SensorInputError, match='seed'):
        ImuModel(ImuParams(), seed=-1)
    with pytest.raises(SensorInputError, match='seed'):
        LidarModel(LidarParams(), Environment(POOL), seed=1.5)


# --------------------------------------------------------------------------------------
# LiDAR
# --------------------------------------------------------------------------------------


def exact_lidar(env_params=POOL, **changes):
    return LidarModel(dataclasses.replace(EXACT_LIDAR, **changes), Environment(env_params), seed=1)


@pytest.mark.parametrize('yaw', [0.0, 0.4, -1.7, math.pi])
def test_lidar_at_pool_centre_reads_radius_minus_offset_for_any_yaw(yaw):
    front, left = exact_lidar().sample(state(yaw=yaw))
    assert front == pytest.approx(RADIUS - OFFSET, abs=1e-12)
    assert left == pytest.approx(RADIUS - OFFSET, abs=1e-12)


@pytest.mark.parametrize('x,y', [(0.3, 0.0), (-0.2, 0.25), (0.1, -0.4), (-0.45, -0.3)])
def test_lidar_after_a_translation_reads_chord_distances(x, y):
    front, left = exact_lidar().sample(state(x, y))
    # Front ray along +x at height y; left ray along +y at abscissa x.
    assert front == pytest.approx(math.sqrt(RADIUS**2 - y**2) - x - OFFSET, abs=1e-12)
    assert left == pytest.approx(math.sqrt(RADIUS**2 - x**2) - y - OFFSET, abs=1e-12)


@pytest.mark.parametrize('tilt', [0.05, 0.1, 0.15, 0.2])
@pytest.mark.parametrize('yaw', [0.0, 1.0])
def test_tilted_sensor_reads_horizontal_distance_over_cos_tilt(tilt, yaw):
    # Sensors at base_link's origin, 5 cm above the water; nose up / left side up
    # tilts the beams upwards, onto the wall.
    lidar = exact_lidar(front_offset_m=(0.0, 0.0, 0.0), left_offset_m=(0.0, 0.0, 0.0))
    front, _ = lidar.sample(state(z=0.05, pitch=-tilt, yaw=yaw))
    _, left = lidar.sample(state(z=0.05, roll=tilt, yaw=yaw))
    assert front == pytest.approx(RADIUS / math.cos(tilt), abs=1e-12)
    assert left == pytest.approx(RADIUS / math.cos(tilt), abs=1e-12)


@pytest.mark.parametrize('tilt', [0.1, 0.2])
def test_sensor_tilted_down_reads_the_water_surface(tilt):
    lidar = exact_lidar()
    # Nose down: the front sensor's origin and beam both dip.
    s = state(pitch=tilt)
    origin_z = -OFFSET * math.sin(tilt) + SENSOR_Z * math.cos(tilt)
    hit, _ = lidar.true_hits(s)
    assert hit.surface == 'water'
    front, _ = lidar.sample(s)
    assert front == pytest.approx(origin_z / math.sin(tilt), abs=1e-12)
    # Left side down.
    origin_z = -OFFSET * math.sin(tilt) + SENSOR_Z * math.cos(tilt)
    _, left = lidar.sample(state(roll=-tilt))
    assert left == pytest.approx(origin_z / math.sin(tilt), abs=1e-12)


def test_rep117_limits():
    far = exact_lidar(dataclasses.replace(POOL, pool_diameter_m=6.0))
    assert far.sample(state()) == (math.inf, math.inf)  # 2.9 m > 2.0 m
    near = exact_lidar()
    # Front sensor 2 cm from the wall: below the 3 cm minimum.
    front, left = near.sample(state(x=RADIUS - OFFSET - 0.02))
    assert front == -math.inf
    assert math.isfinite(left)
    # Beam over the wall top: no return.
    assert near.sample(state(pitch=-0.4))[0] == math.inf


def test_lidar_noise_statistics_and_quantisation():
    params = LidarParams(noise_std_m=0.003, quantum_m=0.001)
    lidar = LidarModel(params, Environment(POOL), seed=5)
    n = 20000
    s = state(0.1, -0.2, yaw=0.3)
    true_front, true_left = exact_lidar().sample(s)
    data = np.array([lidar.sample(s) for _ in range(n)])
    np.testing.assert_allclose(data.std(axis=0), 0.003, rtol=0.05)
    np.testing.assert_allclose(data.std(axis=0), math.sqrt(lidar.variance_m2), rtol=0.05)
    np.testing.assert_allclose(
        data.mean(axis=0), (true_front, true_left), atol=3 * 0.003 / math.sqrt(n)
    )
    mm = data / 0.001
    np.testing.assert_allclose(mm, np.round(mm), atol=1e-6)
    assert np.diff(np.unique(data[:, 0])).min() == pytest.approx(0.001, rel=1e-6)


def test_lidar_same_seed_same_readings():
    def run(seed):
        lidar = LidarModel(LidarParams(), Environment(POOL), seed=seed)
        return [lidar.sample(state(0.1, 0.1, yaw=0.2)) for _ in range(30)]

    assert run(4) == run(4)
    assert run(4) != run(5)


def test_range_message_fields():
    lidar = LidarModel(LidarParams(), Environment(POOL), seed=1)
    assert lidar.radiation_type == RADIATION_TYPE_INFRARED == 1
    assert lidar.field_of_view == pytest.approx(0.44)
    assert (lidar.min_range, lidar.max_range) == (0.03, 2.0)
    assert lidar.variance_m2 == pytest.approx(0.003**2 + 0.001**2 / 12)


def test_lidar_rays_follow_the_full_attitude():
    s = state(0.2, -0.1, 0.01, 0.1, -0.05, 0.8)
    front, left = lidar_rays(s, LidarParams())
    r = rotation_matrix(0.1, -0.05, 0.8)
    np.testing.assert_allclose(front.origin, s[:3] + r @ (0.1, 0.0, 0.03), atol=1e-15)
    np.testing.assert_allclose(front.direction, r[:, 0], atol=1e-15)
    np.testing.assert_allclose(left.origin, s[:3] + r @ (0.0, 0.1, 0.03), atol=1e-15)
    np.testing.assert_allclose(left.direction, r[:, 1], atol=1e-15)


def test_cone_min_sees_the_water_under_the_lower_edge_of_the_cone():
    # 25 degree cone, sensor 3 cm above the water: the lower edge meets the water at
    # 0.03 / tan(0.22) ahead, long before the 0.65 m wall.
    lidar = exact_lidar(beam_model='cone_min', cone_rays=8)
    front, left = lidar.sample(state())
    half = 0.22
    assert front == pytest.approx(SENSOR_Z / math.sin(half), abs=1e-12)
    assert left == pytest.approx(SENSOR_Z / math.sin(half), abs=1e-12)
    # Over dry geometry the nearest cone ray is never farther than the axis.
    dry = dataclasses.replace(
        POOL, water_surface_reflects=False, pool_water_depth_m=0.25, pool_wall_height_m=1.0
    )
    cone = exact_lidar(dry, beam_model='cone_min')
    axis = exact_lidar(dry)
    rng = np.random.default_rng(2)
    for _ in range(50):
        s = state(*rng.uniform(-0.4, 0.4, 2), 0.0, *rng.uniform(-0.1, 0.1, 2), rng.uniform(-3, 3))
        assert all(c <= a + 1e-12 for c, a in zip(cone.sample(s), axis.sample(s)))


def test_noise_streams_stay_aligned_over_many_blocks():
    # The models draw their normals in blocks; call by call they must still be exactly
    # the draws of a generator taking 9 (IMU) or 2 (LiDAR) normals per sample, over
    # several blocks, or runs would differ from the documented stream.
    from quadfloat_ros.model.sensor_noise import IMU_STREAM, LIDAR_STREAM

    std = 1e-3
    params = dataclasses.replace(EXACT_IMU, gyro_noise_std_rad_s=std, gyro_quantum_rad_s=0.0)
    imu = ImuModel(params, seed=5)
    ref = np.random.default_rng(np.random.SeedSequence(5, spawn_key=(IMU_STREAM,)))
    for _ in range(300):
        z = ref.standard_normal(9)
        sample = imu.sample(state(), (0.0, 0.0, G), (0.0, 0.0, 0.0))
        np.testing.assert_allclose(sample.angular_velocity, std * z[3:6], rtol=0, atol=1e-15)
    lidar_p = dataclasses.replace(LidarParams(), noise_std_m=std, quantum_m=0.0)
    env = Environment(EnvironmentParams())
    exact = LidarModel(dataclasses.replace(lidar_p, noise_std_m=0.0), env, seed=7)
    noisy = LidarModel(lidar_p, env, seed=7)
    ref = np.random.default_rng(np.random.SeedSequence(7, spawn_key=(LIDAR_STREAM,)))
    for _ in range(300):
        z = ref.standard_normal(2)
        truth, got = exact.sample(state()), noisy.sample(state())
        np.testing.assert_allclose(np.subtract(got, truth), std * z, rtol=0, atol=1e-12)


def test_params_cache_computes_once_per_frozen_section_and_never_for_a_stand_in():
    from quadfloat_ros.model.sensor_noise import ParamsCache

    calls = []
    cache = ParamsCache(LidarParams, lambda p: calls.append(p) or p.cone_rays, max_entries=2)
    a = LidarParams()
    assert cache(a) == a.cone_rays and cache(a) == a.cone_rays
    assert len(calls) == 1  # the same object: kept
    b = dataclasses.replace(a, cone_rays=a.cone_rays + 1)
    assert cache(b) == a.cone_rays + 1 and len(calls) == 2

    class StandIn(LidarParams):  # not the frozen section itself: computed every time
        pass

    s = StandIn()
    cache(s), cache(s)
    assert len(calls) == 4
    c = dataclasses.replace(a, cone_rays=a.cone_rays + 2)
    cache(c)  # a third object: the two held are dropped, c is held
    cache(a)
    assert len(calls) == 6
