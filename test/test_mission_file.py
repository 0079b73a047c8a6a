# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The mission file: the example loads, every rule names its key and the file."""

import copy
import math
from pathlib import Path

import pytest
import yaml

from quadfloat_ros.mission import (
    MissionFileError,
    free_surface_half_width_m,
    load_mission,
    mission_from_mapping,
)
from quadfloat_ros.params import ConfigError, load_config

EXAMPLE = Path(__file__).resolve().parent.parent / 'config' / 'mission_pipe.yaml'


@pytest.fixture(scope='module')
def raw():
    return yaml.safe_load(EXAMPLE.read_text())


def test_the_example_is_the_goal_mission():
    mission = load_mission(EXAMPLE)
    assert (mission.pipe.length_m, mission.pipe.diameter_m, mission.pipe.water_depth_m) == (
        10.0,
        0.6,
        0.2,
    )
    assert mission.current.velocity_x_m_s == -0.1  # against the vehicle, which sails +x
    assert len(mission.stations) == 3
    for station in mission.stations:
        assert station.inspection_headings_rad == (math.pi / 2, -math.pi / 2)
    assert mission.faces_x_m == (0.0, 10.0)
    assert mission.source == str(EXAMPLE)


@pytest.mark.parametrize(
    ('diameter', 'depth', 'half_width'),
    [
        (0.6, 0.2, math.sqrt(0.3**2 - 0.1**2)),  # 0.2828: the chord 0.1 m below the axis
        (0.6, 0.3, 0.3),  # half full: the diameter
        (0.6, 0.4, math.sqrt(0.3**2 - 0.1**2)),  # mirror: as wide 0.1 m above the axis
        (1.0, 0.0, 0.0),
    ],
)
def test_free_surface_half_width_is_the_chord(diameter, depth, half_width):
    assert free_surface_half_width_m(diameter, depth) == pytest.approx(half_width, rel=1e-12)


def test_the_mission_puts_its_pipe_into_the_configuration():
    mission = load_mission(EXAMPLE)
    config = mission.apply_to(load_config())
    env = config.environment
    assert env.geometry == 'pipe'
    assert (env.pipe_diameter_m, env.pipe_water_depth_m, env.start_x_m) == (0.6, 0.2, 0.5)
    assert env.current_speed_m_s == 0.1 and env.current_direction_rad == math.pi
    # The mission's integral frame (odom by default), over the configuration's (body).
    assert load_config().controller.integral_frame == 'body'
    assert config.controller.integral_frame == 'odom'


def _broken(raw, path, value):
    out = copy.deepcopy(raw)
    node = out
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    return out


@pytest.mark.parametrize(
    ('path', 'value', 'message'),
    [
        (('pipe', 'water_depth_m'), 0.7, r'pipe.water_depth_m = 0.7: must be below'),
        (('pipe', 'diameter_m'), -1.0, r'pipe.diameter_m = -1.0: must be > 0'),
        (('pipe', 'colour'), 'grey', r'pipe.colour: unknown key'),
        (('mission', 'end_action'), 'fly', r'mission.end_action = .fly.: must be one of'),
        (('mission', 'start_distance_m'), 12.0, r'mission.start_distance_m = 12.0: must be'),
        (('pipe', 'junctions_m'), [4.0, 3.0], r'pipe.junctions_m\[1\] = 3.0: .*ascending'),
        (('stations', 1, 'distance_m'), 2.0, r'stations\[1\].distance_m = 2.0: must be beyond'),
        (('stations', 2, 'distance_m'), 11.0, r'stations\[2\].distance_m = 11.0: must be inside'),
        (('stations', 0, 'dwell_s'), 0.0, r'stations\[0\].dwell_s = 0.0: must be > 0'),
        (
            ('stations', 0, 'inspection_headings_deg'),
            [270.0],
            r'stations\[0\].inspection_headings_deg\[0\] = 270.0: must be <= 180',
        ),
        (('speeds', 'approach_m_s'), 0.5, r'speeds.approach_m_s = 0.5: must not exceed'),
        (('speeds', 'align_hold_s'), 4.0, r'speeds.align_hold_s = 4.0: must not exceed spe'),
        (
            ('tolerances', 'align_heading_deg'),
            5.0,
            r'tolerances.align_heading_deg = 5.0: must not exceed tolerances.heading_deg',
        ),
        (('stations',), [], r'stations = \[\]: at least one station'),
        (('weather',), {}, r"unknown section 'weather'"),
    ],
)
def test_a_broken_rule_names_the_file_and_the_key(raw, path, value, message):
    with pytest.raises(MissionFileError, match=message) as caught:
        mission_from_mapping(_broken(raw, path, value), source='my.yaml')
    assert str(caught.value).startswith('my.yaml: ')
    assert isinstance(caught.value, ConfigError)


def test_a_missing_key_is_named(raw):
    broken = copy.deepcopy(raw)
    del broken['stations'][1]['dwell_s']
    with pytest.raises(MissionFileError, match=r'my.yaml: stations\[1\].dwell_s: missing'):
        mission_from_mapping(broken, source='my.yaml')


def test_the_vehicle_must_fit_the_pipe_and_its_stations(raw):
    config = load_config()
    narrow = _broken(raw, ('pipe', 'water_depth_m'), 0.1)  # 0.458 m wide: 0.052 m room
    with pytest.raises(MissionFileError, match=r'tolerances.lateral_m = 0.05: the hull'):
        mission_from_mapping(narrow, source='m.yaml').apply_to(config)
    far = _broken(
        _broken(raw, ('mission', 'start_distance_m'), 2.2), ('stations', 0, 'distance_m'), 2.4
    )
    with pytest.raises(MissionFileError, match=r'mission.start_distance_m = 2.2: calibrating'):
        mission_from_mapping(far, source='m.yaml').apply_to(config)
    no_calibration = _broken(far, ('mission', 'calibrate_s'), 0.0)
    mission_from_mapping(no_calibration, source='m.yaml').apply_to(config)
    near_end = _broken(raw, ('stations', 2, 'distance_m'), 9.9)
    with pytest.raises(MissionFileError, match=r'stations\[2\].distance_m = 9.9: the hull'):
        mission_from_mapping(near_end, source='m.yaml').apply_to(config)


def test_a_file_that_is_not_there_or_not_yaml_is_named(tmp_path):
    with pytest.raises(MissionFileError, match='cannot read the mission file'):
        load_mission(tmp_path / 'none.yaml')
    bad = tmp_path / 'bad.yaml'
    bad.write_text('pipe: [unclosed\n')
    with pytest.raises(MissionFileError, match=f'{bad}: not valid YAML'):
        load_mission(bad)
