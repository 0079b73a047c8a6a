# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The live view: its scene against known geometry, its Foxglove messages, its server.

The scene tests need neither rclpy nor a server.  The live tests connect a ``websockets``
client to the foxglove-sdk server with the protocol's subprotocol, read the channel
advertisements, subscribe, and decode what arrives (CDR with rosbags, the scene and
transforms with protobuf from the schemas the server advertised).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from quadfloat_ros.model.frames import compose
from quadfloat_ros.model.geometry import rotation_matrix_from_quaternion
from quadfloat_ros.model.sensors import lidar_rays
from quadfloat_ros.params.schema import load_config
from quadfloat_ros.view.scene import Scene, SceneState, beam_ranges

CONFIG = load_config(None)


def _scene(**environment: object) -> Scene:
    cfg = CONFIG
    env = dataclasses.replace(cfg.environment, **environment) if environment else cfg.environment
    return Scene(cfg.vehicle, env, cfg.imu, cfg.lidar, arrow_m_per_n=0.1)


def _entity(entities, name):
    return next(e for e in entities if e.id == name)


def _apply(tf, point):
    r = rotation_matrix_from_quaternion(tf.rotation)
    return r @ np.asarray(point) + np.asarray(tf.translation)


def test_rotors_sit_at_the_mixer_motor_positions():
    scene = _scene()
    v = CONFIG.vehicle
    a, b = 0.5 * v.arm_lx_m, 0.5 * v.arm_ly_m
    # Motor 1 rear-right, 2 rear-left, 3 front-right, 4 front-left (model/mixer.py).
    np.testing.assert_allclose(scene.motor_xy, [(-b, -a), (-b, a), (b, -a), (b, a)])
    hull = _entity(scene.entities(SceneState()), 'hull')
    assert hull.frame_id == 'base_link'
    discs = hull.of_kind('cylinder')
    np.testing.assert_allclose([d.pose.position[:2] for d in discs], scene.motor_xy)
    # The rotor tips reach hull_radius_m from base_link.
    tip = math.hypot(a, b) + 0.5 * discs[0].size[0]
    assert tip == pytest.approx(v.hull_radius_m)
    (box,) = hull.of_kind('cube')
    # Keel at the rest draft below the waterline.
    assert box.pose.position[2] - 0.5 * box.size[2] == pytest.approx(-v.draft_m)


def test_thrust_arrows_point_up_and_scale_with_each_command():
    scene = _scene()
    thrusts = (0.5, 1.0, 0.0, 100.0)
    arrows = _entity(scene.entities(SceneState(thrusts_n=thrusts)), 'thrust').of_kind('arrow')
    # No arrow for a zero command; a command past the limit is drawn at the limit.
    assert [a.size[0] for a in arrows] == pytest.approx([0.05, 0.1, 0.1 * scene.thrust_max_n])
    for arrow in arrows:
        r = rotation_matrix_from_quaternion(arrow.pose.orientation)
        assert r @ [1.0, 0.0, 0.0] == pytest.approx([0.0, 0.0, 1.0])
        assert arrow.pose.position[2] == pytest.approx(scene.deck_z_m)
    assert _entity(scene.entities(SceneState()), 'thrust').primitives == ()


def test_beams_end_on_the_pool_wall_where_the_lidar_model_hits_it():
    scene = _scene()
    env = scene.environment
    # Level, near the wall, turned: both beams meet the wall.
    state = [0.3, 0.2, 0.0, 0.0, 0.0, 0.4] + [0.0] * 6
    ranges = beam_ranges(state, scene.lidar)
    st = SceneState.from_plant_state(state, ranges_m=ranges)
    (odom_base,) = scene.transforms(st)
    beams = [e for e in scene.entities(st) if e.id.startswith('beam_')]
    rays = lidar_rays(state, CONFIG.lidar)
    for entity, mount, ray, distance in zip(beams, scene.static[1:], rays, ranges):
        assert entity.frame_id == mount.child
        (line,) = entity.of_kind('line')
        (sphere,) = entity.of_kind('sphere')
        assert line.points[-1] == pytest.approx((distance, 0.0, 0.0))
        assert sphere.pose.position == pytest.approx((distance, 0.0, 0.0))
        chain = compose(odom_base, mount)
        origin = _apply(chain, (0.0, 0.0, 0.0))
        hit = _apply(chain, (distance, 0.0, 0.0))
        # The frame's origin and +x are the LiDAR model's ray; the end is on the wall.
        assert origin == pytest.approx(ray.origin)
        assert (hit - origin) / distance == pytest.approx(ray.direction)
        assert math.hypot(hit[0] - env.centre_x_m, hit[1] - env.centre_y_m) == pytest.approx(
            env.radius_m
        )


def test_a_beam_without_a_finite_range_is_not_drawn():
    scene = _scene()
    beams = scene.beam_entities((math.inf, None))
    assert [b.primitives for b in beams] == [(), ()]


def test_pool_water_and_wall():
    scene = _scene()
    env = scene.environment
    entity = _entity(scene.entities(SceneState()), 'environment')
    assert entity.frame_id == 'odom'
    (water,) = entity.of_kind('cylinder')
    assert water.size == pytest.approx((2 * env.radius_m, 2 * env.radius_m, -env.floor_z_m))
    # Water from the floor to the surface z = 0.
    assert water.pose.position[2] + 0.5 * water.size[2] == pytest.approx(0.0)
    circles = [line for line in entity.of_kind('line') if len(line.points) > 2]
    assert {round(p[2], 9) for c in circles for p in c.points} == {
        round(env.floor_z_m, 9),
        round(env.wall_top_z_m, 9),
    }
    for circle in circles:
        radii = [math.hypot(x - env.centre_x_m, y - env.centre_y_m) for x, y, _ in circle.points]
        assert radii == pytest.approx([env.radius_m] * len(radii))


def test_pipe_rings_have_the_pipe_radius_about_its_axis():
    scene = _scene(geometry='pipe')
    env = scene.environment
    entity = _entity(scene.entities(SceneState()), 'environment')
    (water,) = entity.of_kind('cube')
    assert water.size[1] == pytest.approx(2 * env.water_half_width_m)
    rings = [line for line in entity.of_kind('line') if len(line.points) > 2]
    assert rings
    for ring in rings:
        radii = [math.hypot(y - env.centre_y_m, z - env.axis_z_m) for _, y, z in ring.points]
        assert radii == pytest.approx([env.radius_m] * len(radii))


def test_setpoint_on_the_water_along_its_heading():
    scene = _scene()
    entity = _entity(scene.entities(SceneState(setpoint=(0.1, 0.5, 0.7))), 'setpoint')
    (sphere,) = entity.of_kind('sphere')
    (arrow,) = entity.of_kind('arrow')
    assert sphere.pose.position == pytest.approx((0.1, 0.5, 0.0))
    r = rotation_matrix_from_quaternion(arrow.pose.orientation)
    assert r @ [1.0, 0.0, 0.0] == pytest.approx([math.cos(0.7), math.sin(0.7), 0.0])
    assert 'setpoint' not in [e.id for e in scene.entities(SceneState())]


def test_frames_carry_the_prefix():
    cfg = CONFIG
    scene = Scene(cfg.vehicle, cfg.environment, cfg.imu, cfg.lidar, prefix='qf1/')
    st = SceneState.from_plant_state([0.0] * 12, ranges_m=(1.0, 1.0))
    frames = {e.frame_id for e in scene.entities(st)}
    assert frames == {'qf1/odom', 'qf1/base_link', 'qf1/lidar_front', 'qf1/lidar_left'}
    assert {(t.parent, t.child) for t in scene.transforms(st) + scene.static} == {
        ('qf1/odom', 'qf1/base_link'),
        ('qf1/base_link', 'qf1/imu_link'),
        ('qf1/base_link', 'qf1/lidar_front'),
        ('qf1/base_link', 'qf1/lidar_left'),
    }
