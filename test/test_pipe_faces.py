# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The faces across the pipe in the environment the LiDAR model casts against."""

import math

import numpy as np
import pytest

from quadfloat_ros.model.environment import Environment
from quadfloat_ros.model.sensors import LidarModel
from quadfloat_ros.params import ConfigError, load_config


@pytest.fixture(scope='module')
def config():
    return load_config()


def _pipe(config, faces):
    return config.replace(
        'environment', geometry='pipe', pipe_faces_x_m=faces, start_x_m=5.0
    ).environment


def _state(x, psi_deg, roll=0.0):
    s = np.zeros(12)
    s[0], s[3], s[5] = x, roll, math.radians(psi_deg)
    return s


def test_the_front_ranger_sees_the_far_end_at_its_closed_form_distance(config):
    env = Environment(_pipe(config, (0.0, 10.0)))
    lidar = LidarModel(config.lidar, env, seed=1)
    ax, ay, _ = config.lidar.front_offset_m
    # Sailing at 8.5 m: the far end is 10 - (8.5 + 0.1) = 1.4 m ahead of the front ranger.
    front, left = lidar.true_hits(_state(8.5, 0.0))
    assert front.surface == 'face' and front.distance_m == pytest.approx(10.0 - 8.5 - ax)
    assert left.surface == 'wall'
    # Turned by 10 degrees the beam is longer by 1 / cos(10 deg) (it still meets the face:
    # the wall is 0.28 m off, 1.6 m ahead at that angle).
    psi = math.radians(10.0)
    origin_x = 8.5 + ax * math.cos(psi) - ay * math.sin(psi)
    front, _ = lidar.true_hits(_state(8.5, 10.0))
    assert front.surface == 'face'
    assert front.distance_m == pytest.approx((10.0 - origin_x) / math.cos(psi), rel=1e-12)
    # At +90 degrees the left ranger looks back at the start end: x - 0.1 m.
    _, left = lidar.true_hits(_state(0.5, 90.0))
    assert left.surface == 'face' and left.distance_m == pytest.approx(0.5 - 0.1)
    # Rolled, the beam dips: still the face plane, a longer slant.
    _, left = lidar.true_hits(_state(0.5, 90.0, roll=0.05))
    assert left.surface == 'face' and left.distance_m > 0.4


def test_a_pipe_without_faces_ranges_as_before_and_a_face_behind_changes_nothing(config):
    # No faces: the endless pipe, the same code path as before (the wall, or nothing).
    endless = Environment(_pipe(config, ()))
    assert endless.faces_x_m == () and endless.walls is endless
    front, _ = LidarModel(config.lidar, endless, seed=1).true_hits(_state(8.5, 0.0))
    assert front.surface == 'none' and math.isinf(front.distance_m)
    # Faces the rays never reach (behind both) leave the noisy samples bit for bit.
    behind = Environment(_pipe(config, (-50.0, -40.0)))
    a, b = LidarModel(config.lidar, endless, seed=4), LidarModel(config.lidar, behind, seed=4)
    for x in np.linspace(1.0, 9.0, 30):
        state = _state(float(x), 37.0 * x)
        assert a.sample(state) == b.sample(state)
    # The positioning's view of it: the same pipe without its faces.
    walled = Environment(_pipe(config, (0.0, 10.0))).walls
    assert walled.faces_x_m == () and walled.radius_m == endless.radius_m


def test_faces_are_checked_by_key(config):
    with pytest.raises(ConfigError, match=r'environment.pipe_faces_x_m = \[0.0, 0.0\]'):
        _pipe(config, (0.0, 0.0))
    with pytest.raises(ConfigError, match='need environment.geometry pipe'):
        config.replace('environment', pipe_faces_x_m=(1.0,))
