# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Configuration: the default file loads, and every invalid case names key and value.

Each case starts from the real default file, changes one thing, writes it as a ROS 2
parameters file and loads it through :func:`load_config`, as a node would.
"""

import copy
import math

import pytest
import yaml

from quadfloat_ros.params import (
    Config,
    ConfigError,
    default_config_path,
    load_config,
    load_yaml_parameters,
)


@pytest.fixture(scope='module')
def default_raw():
    return load_yaml_parameters(default_config_path())


def write_params(tmp_path, raw, name='params.yaml'):
    path = tmp_path / name
    path.write_text(yaml.safe_dump({'/**': {'ros__parameters': raw}}))
    return path


def load_changed(tmp_path, default_raw, section, key, value):
    raw = copy.deepcopy(default_raw)
    raw[section][key] = value
    return load_config(write_params(tmp_path, raw))


def test_default_config_loads_with_the_values_of_the_file(default_raw):
    cfg = load_config()
    assert isinstance(cfg, Config)
    assert set(default_raw) == set(Config.sections())
    for section, values in default_raw.items():
        loaded = getattr(cfg, section)
        for key, value in values.items():
            got = getattr(loaded, key)
            if isinstance(value, list):
                assert got == pytest.approx(tuple(value))
            else:
                assert got == value, f'{section}.{key}'
    v = cfg.vehicle
    assert v.hover_thrust_n == pytest.approx(v.mass_kg * v.gravity_m_s2)
    assert v.displaced_volume == pytest.approx(v.mass_kg / v.water_density_kg_m3)
    assert v.draft_m == pytest.approx(v.mass_kg / (v.water_density_kg_m3 * v.waterplane_area_m2))


# (section, key, value, text the message must contain besides the key)
INVALID_VALUES = [
    # non-finite
    ('vehicle', 'mass_kg', math.nan, 'nan: must be finite'),
    ('vehicle', 'gravity_m_s2', math.inf, 'inf: must be finite'),
    ('imu', 'gyro_noise_std_rad_s', -math.inf, '-inf: must be finite'),
    # negative / zero where a positive value is needed
    ('vehicle', 'mass_kg', -1.0, '-1.0: must be > 0.0 kg'),
    ('vehicle', 'mass_kg', 0.0, '0.0: must be > 0.0 kg'),
    ('vehicle', 'inertia_zz_kg_m2', 0.0, '0.0: must be > 0.0'),
    ('vehicle', 'waterplane_area_m2', -0.066, '-0.066: must be > 0.0'),
    ('imu', 'gyro_noise_std_rad_s', -0.1, '-0.1: must be >= 0.0'),
    # metacentric heights: GM <= 0 capsizes
    ('vehicle', 'metacentric_height_transverse_m', 0.0, '0.0: must be > 0.0 m'),
    ('vehicle', 'metacentric_height_transverse_m', -0.05, '-0.05: must be > 0.0 m'),
    ('vehicle', 'metacentric_height_longitudinal_m', 0.0, '0.0: must be > 0.0 m'),
    ('vehicle', 'metacentric_height_longitudinal_m', -0.2, '-0.2: must be > 0.0 m'),
    # above a maximum
    ('imu', 'rate_hz', 5000.0, '5000.0: must be <= 1000.0 Hz'),
    ('lidar', 'cone_rays', 0, '0: must be >= 1'),
    # cross-field rules of the sections
    ('vehicle', 'motor_thrust_max_n', 2.0, '2.0: 4 motors must lift the weight'),
    ('vehicle', 'displaced_volume_m3', 1e-4, '0.0001: buoyancy below half the weight'),
    ('vehicle', 'hull_height_m', 0.01, '0.01: must exceed the rest draft'),
    ('vehicle', 'water_fade_band_m', 0.03, '0.03: must not exceed the rest draft'),
    ('environment', 'pipe_water_depth_m', 0.7, '0.7: must be below the pipe diameter'),
    ('environment', 'pool_water_depth_m', 0.5, '0.5: must be below'),
    ('lidar', 'max_range_m', 0.01, '0.01: must exceed lidar.min_range_m'),
    # wall contact: ranges, and the rules that span sections (Config)
    ('environment', 'wall_stiffness_n_m', 0.0, '0.0: must be > 0.0 N/m'),
    ('environment', 'wall_friction_coefficient', -0.1, '-0.1: must be >= 0.0'),
    ('vehicle', 'hull_radius_m', 0.8, '0.8: the hull does not fit inside the pool wall'),
    ('environment', 'start_x_m', 0.65, 'would start 0.100 m from the pool wall'),
    # sqrt(k / m) = 347 rad/s, or 9.9 sqrt(k / m) overdamped, or c_t / m = 601 1/s: each
    # times the 5 ms step is above 1.
    (
        'environment',
        'wall_stiffness_n_m',
        1e5,
        'fastest rate 346.7 1/s times the RK4 step is 1.73: must be <= 1.0',
    ),
    ('environment', 'wall_damping_ratio', 5.0, 'times the RK4 step is 2.43'),
    ('environment', 'wall_friction_viscous_n_s_m', 500.0, 'times the RK4 step is 3.01'),
    # wrong list length or elements
    (
        'vehicle',
        'damping_linear',
        [1.5, 1.5, 6.0, 0.12, 0.12],
        '[1.5, 1.5, 6.0, 0.12, 0.12]: must have 6 elements',
    ),
    ('vehicle', 'damping_linear', [1.5] * 7, 'must have 6 elements'),
    ('imu', 'mounting_rpy_rad', [0.0, 0.0], '[0.0, 0.0]: must have 3 elements'),
    (
        'vehicle',
        'damping_quadratic',
        [0.0, 0.0, -1.0, 0.0, 0.0, 0.0],
        'vehicle.damping_quadratic[2] = -1.0: must be >= 0.0',
    ),
    (
        'vehicle',
        'damping_linear',
        [1.5, 1.5, math.nan, 0.12, 0.12, 0.012],
        'vehicle.damping_linear[2] = nan: must be finite',
    ),
    (
        'vehicle',
        'damping_linear',
        [1.5, 'x', 6.0, 0.12, 0.12, 0.012],
        "vehicle.damping_linear[1] = 'x': must be a number",
    ),
    (
        'vehicle',
        'damping_linear',
        [0.12, 0.12, 6, 0.07423, 0.07804, 0.0712],
        '6, 0.07423, 0.07804, 0.0712]: mixes integers and decimals, which ROS 2 refuses',
    ),
    # wrong type
    ('vehicle', 'mass_kg', 'heavy', "'heavy': must be a number in kg"),
    ('vehicle', 'mass_kg', True, 'True: must be a number'),
    ('vehicle', 'mass_kg', None, 'None: a value is required'),
    ('vehicle', 'damping_linear', 3.0, '3.0: must be a list of numbers'),
    ('vehicle', 'restoring_model', 3, '3: must be a string'),
    ('plant', 'seed', 1.5, '1.5: must be an integer'),
    ('environment', 'water_surface_reflects', 'yes', "'yes': must be true or false"),
    # bad choice
    ('vehicle', 'restoring_model', 'cubic', "'cubic': must be one of nonlinear, linear"),
    (
        'mixer',
        'saturation_policy',
        'greedy',
        "'greedy': must be one of prioritise_attitude, scale_all",
    ),
    ('environment', 'geometry', 'lake', "'lake': must be one of pool, pipe"),
    ('plant', 'mode', 'fast', "'fast': must be one of lockstep, realtime"),
]


@pytest.mark.parametrize(
    'section, key, value, text',
    INVALID_VALUES,
    ids=[f'{s}.{k}={v!r}' for s, k, v, _ in INVALID_VALUES],
)
def test_invalid_value_is_rejected_naming_key_and_value(
    tmp_path, default_raw, section, key, value, text
):
    with pytest.raises(ConfigError) as info:
        load_changed(tmp_path, default_raw, section, key, value)
    message = str(info.value)
    assert f'{section}.{key}' in message
    assert text in message
    assert str(tmp_path / 'params.yaml') in message


def test_mixed_array_is_what_rcl_refuses_and_whole_numbers_alone_are_fine(tmp_path, default_raw):
    """The mixed-array rule is rcl's: its parser refuses the file; all-integer is accepted."""
    import rclpy

    raw = copy.deepcopy(default_raw)
    raw['vehicle']['damping_quadratic'] = [0, 0, 0, 0, 0, 0]
    assert load_config(write_params(tmp_path, raw)).vehicle.damping_quadratic == (0.0,) * 6
    raw['vehicle']['damping_linear'] = [0.12, 0.12, 6, 0.07423, 0.07804, 0.0712]
    path = write_params(tmp_path, raw)
    context = rclpy.Context()
    with pytest.raises(RuntimeError, match='Sequence should be of same type'):
        rclpy.init(args=['--ros-args', '--params-file', str(path)], context=context)
    rclpy.try_shutdown(context=context)


def test_wall_contact_off_lifts_the_wall_rules(tmp_path, default_raw):
    raw = copy.deepcopy(default_raw)
    raw['environment'].update(wall_contact=False, start_x_m=0.7, wall_stiffness_n_m=1e6)
    cfg = load_config(write_params(tmp_path, raw))
    assert cfg.environment.start_x_m == 0.7
    # The same values with the contact on are refused, naming the rule.
    with pytest.raises(ConfigError, match='must start clear'):
        cfg.replace('environment', wall_contact=True)


def test_missing_required_key_is_named(tmp_path, default_raw):
    raw = copy.deepcopy(default_raw)
    del raw['vehicle']['mass_kg']
    with pytest.raises(ConfigError, match=r'vehicle\.mass_kg: missing \(required, kg') as info:
        load_config(write_params(tmp_path, raw))
    assert 'a configuration file must be complete: copy quadfloat.yaml' in str(info.value)


def test_the_paper_sim_overlay_alone_says_it_is_not_complete():
    overlay = default_config_path().with_name('paper-sim.yaml')
    with pytest.raises(ConfigError, match='overlay such as paper-sim.yaml is applied on it'):
        load_config(overlay)


def test_missing_section_with_required_keys_names_the_first_key(tmp_path, default_raw):
    raw = copy.deepcopy(default_raw)
    del raw['vehicle']
    with pytest.raises(ConfigError, match=r'vehicle\.mass_kg: missing'):
        load_config(write_params(tmp_path, raw))


def test_unknown_key_is_named(tmp_path, default_raw):
    with pytest.raises(
        ConfigError,
        match=r'vehicle\.mass_lb: unknown key \(known keys: '
        r'mass_kg, ',
    ):
        load_changed(tmp_path, default_raw, 'vehicle', 'mass_lb', 2.1)


def test_unknown_section_is_named(tmp_path, default_raw):
    raw = copy.deepcopy(default_raw)
    raw['vehicles'] = {'mass_kg': 0.95}
    with pytest.raises(ConfigError, match=r"unknown section 'vehicles' \(known: vehicle, "):
        load_config(write_params(tmp_path, raw))


def test_section_that_is_not_a_mapping_is_named(tmp_path, default_raw):
    raw = copy.deepcopy(default_raw)
    raw['mixer'] = 3
    with pytest.raises(ConfigError, match='mixer: must be a mapping of key: value, got 3'):
        load_config(write_params(tmp_path, raw))


def test_unreadable_file_names_the_path(tmp_path):
    missing = tmp_path / 'nope.yaml'
    with pytest.raises(ConfigError, match=rf'{missing}: cannot read configuration \(No such'):
        load_config(missing)
    with pytest.raises(ConfigError, match=rf'{tmp_path}: cannot read configuration'):
        load_config(tmp_path)


@pytest.mark.parametrize(
    'text, match',
    [
        ('/**:\n  ros__parameters:\n    vehicle: [unclosed\n', 'not valid YAML'),
        ('vehicle: {mass_kg: 0.95\n', 'not valid YAML'),
        ('- 1\n- 2\n', 'must be a mapping'),
        ('just text\n', 'must be a mapping'),
        ('/**:\n  parameters: {}\n', '"/\\*\\*" must hold "ros__parameters"'),
    ],
)
def test_invalid_yaml_names_the_file(tmp_path, text, match):
    path = tmp_path / 'bad.yaml'
    path.write_text(text)
    with pytest.raises(ConfigError, match=rf'{path}: {match}'):
        load_config(path)


def test_plain_mapping_without_the_ros_wrapper_loads(tmp_path, default_raw):
    path = tmp_path / 'plain.yaml'
    path.write_text(yaml.safe_dump(default_raw))
    assert load_config(path) == load_config()


def test_replace_validates_again():
    cfg = load_config()
    assert cfg.replace('vehicle', mass_kg=1.2).vehicle.mass_kg == 1.2
    with pytest.raises(ConfigError, match=r'vehicle\.mass_kg = -1: must be > 0.0 kg'):
        cfg.replace('vehicle', mass_kg=-1)
    with pytest.raises(ConfigError, match=r'vehicle\.motor_thrust_max_n = 1.0: 4 motors'):
        cfg.replace('vehicle', motor_thrust_max_n=1.0)


def test_config_error_is_a_value_error():
    assert issubclass(ConfigError, ValueError)
