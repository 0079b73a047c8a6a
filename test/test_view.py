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
from pathlib import Path
import time

import numpy as np
import pytest

from quadfloat_ros.model.frames import compose
from quadfloat_ros.model.geometry import rotation_matrix_from_quaternion
from quadfloat_ros.model.sensors import lidar_rays
from quadfloat_ros.params import load_config
from quadfloat_ros.view.scene import Scene, SceneState, beam_ranges

CONFIG = load_config(None)
MISSION_EXAMPLE = Path(__file__).resolve().parent.parent / 'config' / 'mission_pipe.yaml'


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
    bars = hull.of_kind('cube')[:2]
    for box in bars:
        # Keel at the rest draft below the waterline.
        assert box.pose.position[2] - 0.5 * box.size[2] == pytest.approx(-v.draft_m)
    # Two crossing bars: their footprint is the configured waterplane area.
    length, width = bars[0].size[0], bars[0].size[1]
    assert 2 * length * width - width**2 == pytest.approx(v.waterplane_area_m2)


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


def test_a_mission_draws_its_pipe_its_stations_and_the_track():
    """The example mission's numbers: the waterline walls at +-sqrt(h (D - h)) from end
    to end, the end faces the wetted section at x = 0 and 10 m, a station at 2.5, 5 and
    7.5 m with its +-90 degree headings; a pool scene has none of it."""
    from quadfloat_ros.mission import load_mission
    from quadfloat_ros.view.scene import STATION_ARROW_M

    mission = load_mission(MISSION_EXAMPLE)
    scene = Scene.from_config(CONFIG).with_mission(mission)
    track, estimate = ((0.5, 0.0), (1.0, 0.01), (1.5, -0.01)), ((0.5, 0.0), (1.5, 0.0))
    entities = scene.entities(SceneState(track=track, estimate_track=estimate))
    b, length = math.sqrt(0.2 * (0.6 - 0.2)), 10.0  # 0.283 m
    pipe = _entity(entities, 'pipe').of_kind('line')
    walls = sorted(line.points for line in pipe if len(line.points) == 2)
    expected = [((0, -b, 0), (length, -b, 0)), ((0, b, 0), (length, b, 0))]
    np.testing.assert_allclose(walls, expected, atol=1e-12)
    faces = [line.points for line in pipe if len(line.points) > 2]
    assert [f[0][0] for f in faces] == [0.0, length]  # the two ends, no junction
    for face in faces:
        x, y, z = np.array(face).T
        assert np.all(x == face[0][0]) and (y.min(), y.max()) == pytest.approx((-b, b))
        assert (z.min(), z.max()) == pytest.approx((-0.2, 0.0))  # the invert to the surface
        radii = np.hypot(y, z - (0.3 - 0.2))
        assert radii[:-1] == pytest.approx(0.3)  # the arc on the wall (then the chord)
    stations = _entity(entities, 'stations')
    spheres = stations.of_kind('sphere')
    assert [p.pose.position for p in spheres] == [(2.5, 0, 0), (5.0, 0, 0), (7.5, 0, 0)]
    for arrow, heading in zip(stations.of_kind('arrow'), [90.0, -90.0] * 3):
        r = rotation_matrix_from_quaternion(arrow.pose.orientation)
        assert r @ [1.0, 0.0, 0.0] == pytest.approx([0.0, math.copysign(1.0, heading), 0.0])
        assert arrow.size[0] == STATION_ARROW_M
    lines = _entity(entities, 'track').of_kind('line')
    assert [len(line.points) for line in lines] == [3, 2]  # the truth, the estimate
    assert lines[0].points[1] == (1.0, 0.01, 0.0)
    (water,) = _entity(entities, 'environment').of_kind('cube')
    assert (water.pose.position[0], water.size[0]) == (5.0, length)  # the whole pipe
    pool = [e.id for e in Scene.from_config(CONFIG).entities(SceneState(track=track))]
    assert not {'pipe', 'stations', 'track'} & set(pool)


def test_setpoint_on_the_water_along_its_heading():
    scene = _scene()
    entity = _entity(scene.entities(SceneState(setpoint=(0.1, 0.5, 0.7))), 'setpoint')
    (sphere,) = entity.of_kind('sphere')
    (arrow,) = entity.of_kind('arrow')
    assert sphere.pose.position == pytest.approx((0.1, 0.5, 0.0))
    r = rotation_matrix_from_quaternion(arrow.pose.orientation)
    assert r @ [1.0, 0.0, 0.0] == pytest.approx([math.cos(0.7), math.sin(0.7), 0.0])
    assert 'setpoint' not in [e.id for e in scene.entities(SceneState())]


def test_current_arrow_from_the_vehicle_along_the_water_scaled_by_its_speed():
    from quadfloat_ros.view.scene import CURRENT_ARROW_M_PER_M_S

    scene = _scene()
    speed, towards = 0.1, 2.0  # m/s, rad
    st = SceneState(
        position=(0.3, -0.2, 0.01),
        orientation=(0.0, 0.0, 0.0, 1.0),
        current_m_s=(speed * math.cos(towards), speed * math.sin(towards)),
    )
    entity = _entity(scene.entities(st), 'current')
    (arrow,) = entity.primitives
    assert entity.frame_id == 'odom' and arrow.kind == 'arrow'
    assert arrow.pose.position == pytest.approx((0.3, -0.2, 0.0))
    r = rotation_matrix_from_quaternion(arrow.pose.orientation)
    assert r @ [1.0, 0.0, 0.0] == pytest.approx([math.cos(towards), math.sin(towards), 0.0])
    assert arrow.size[0] == pytest.approx(CURRENT_ARROW_M_PER_M_S * speed)
    still = dataclasses.replace(st, current_m_s=(0.0, 0.0))
    assert _entity(scene.entities(still), 'current').primitives == ()
    assert 'current' not in [
        e.id for e in scene.entities(dataclasses.replace(st, current_m_s=None))
    ]


def test_surface_disc_at_the_hull_raised_and_turned_to_the_normal():
    from quadfloat_ros.view.scene import SURFACE_EXAGGERATION as K

    scene = _scene()
    slope, eta = (0.004, -0.002), 0.003
    st = SceneState(
        position=(0.1, 0.2, 0.0), orientation=(0.0, 0.0, 0.0, 1.0), surface=(*slope, eta)
    )
    (disc,) = _entity(scene.entities(st), 'surface').primitives
    assert disc.kind == 'cylinder'
    assert disc.pose.position == pytest.approx((0.1, 0.2, K * eta))
    # Its axis is the exaggerated surface normal: every point of the disc lies on the
    # plane z = K (slope_x x + slope_y y) about its centre.
    n = np.array([-K * slope[0], -K * slope[1], 1.0])
    r = rotation_matrix_from_quaternion(disc.pose.orientation)
    assert r @ [0.0, 0.0, 1.0] == pytest.approx(n / np.linalg.norm(n))
    for u, v in ((0.1, 0.0), (0.0, 0.1), (-0.07, 0.05)):
        p = r @ [u, v, 0.0]
        assert p[2] == pytest.approx(K * (slope[0] * p[0] + slope[1] * p[1]), abs=1e-15)
    flat = dataclasses.replace(st, surface=(0.0, 0.0, 0.0))
    (level,) = _entity(scene.entities(flat), 'surface').primitives
    assert level.pose.orientation == pytest.approx((0.0, 0.0, 0.0, 1.0))
    bad = dataclasses.replace(st, surface=(math.nan, 0.0, 0.0))
    assert _entity(scene.entities(bad), 'surface').primitives == ()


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


# ---------------------------------------------------------------- live: server and client
GRAPH_TOPICS_SERVED = [
    '/sim/ground_truth',
    '/motors/thrust_cmd',
    '/lidar/front/range',
    '/lidar/left/range',
    '/setpoint',
    '/supervisor/state',
    '/imu/data',
    '/clock',
]
SCENE_TOPICS = ['/view/scene', '/view/transforms']


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return int(s.getsockname()[1])


def _quadfloat(*args: str) -> list[str]:
    import sys

    return [sys.executable, '-m', 'quadfloat_ros.cli.main', *args]


def _stop(proc) -> int:
    import signal
    import subprocess

    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    return int(proc.returncode)


def _collect(client, until, timeout_s: float) -> list:
    """Every message until ``until()`` holds (then 1 s more) or the deadline."""
    import time

    out, deadline, tail = [], time.monotonic() + timeout_s, None
    while time.monotonic() < deadline:
        msg = client.poll()
        if msg is not None:
            out.append(msg)
        if client.closed:
            break
        if tail is None and until():
            tail = time.monotonic() + 1.0
        if tail is not None and time.monotonic() > tail:
            break
    return out


@pytest.mark.slow
def test_a_client_gets_the_graph_and_its_ground_truth_is_the_bags(ros_env, tmp_path):
    """quadfloat view serves a run: the topics, the scene, the transforms, as recorded."""
    import subprocess

    from quadfloat_ros.bag.metadata import kilted_typestore
    from quadfloat_ros.bag.reader import open_bag
    from quadfloat_ros.view.channels import SUBPROTOCOL
    from quadfloat_ros.view.client import FoxgloveClient, protobuf_class

    port = _free_port()
    view = subprocess.Popen(
        _quadfloat('view', '--port', str(port)),
        env=ros_env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    sim = None
    client = None
    try:
        client = FoxgloveClient(f'ws://127.0.0.1:{port}', timeout_s=60)
        assert client.subprotocol == SUBPROTOCOL
        # The graph's topics are advertised before the graph runs (the view subscribes
        # them at start), with the scene and transforms.
        client.wait_for_topics(GRAPH_TOPICS_SERVED + SCENE_TOPICS, timeout_s=30)
        assert client.server_info is not None and 'time' in client.server_info['capabilities']
        topics = client.topics()
        gt_channel = topics['/sim/ground_truth']
        assert (gt_channel['encoding'], gt_channel['schemaName']) == (
            'cdr',
            'nav_msgs/msg/Odometry',
        )
        assert gt_channel['schemaEncoding'] == 'ros2msg'
        assert topics['/view/scene']['schemaName'] == 'foxglove.SceneUpdate'
        assert topics['/view/transforms']['schemaName'] == 'foxglove.FrameTransforms'
        # The graph's own /tf (the estimate) is not served beside the view's tree.
        assert '/tf' not in topics and '/tf_static' not in topics, sorted(topics)
        client.subscribe()
        bag = tmp_path / 'bag'
        sim = subprocess.Popen(
            # Paced by the wall clock: the view (another process) discovers the graph's
            # publishers while the run goes on; a lockstep run can end before that.
            _quadfloat(
                'sim',
                '--mode',
                'realtime',
                '--duration',
                '6',
                '--single-process',
                '--record',
                str(bag),
            ),
            env=ros_env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
        )
        received = _collect(client, lambda: sim.poll() is not None, timeout_s=180)
        _, err = sim.communicate(timeout=60)
        assert sim.returncode == 0, err[-3000:]
    finally:
        if client is not None:
            client.close()
        if sim is not None and sim.poll() is None:
            sim.kill()
        code = _stop(view)
    assert code == 0, view.stdout.read()[-3000:] if view.stdout else ''

    ts = kilted_typestore()
    with open_bag(bag) as reader:
        truth = {}
        for m in reader.messages(['/sim/ground_truth']):
            msg = reader.deserialize(m.data, m.msgtype)
            stamp = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
            p = msg.pose.pose.position
            q = msg.pose.pose.orientation
            truth[stamp] = (p.x, p.y, p.z, q.x, q.y, q.z, q.w)
    by_topic: dict[str, list] = {}
    for m in received:
        by_topic.setdefault(m.topic, []).append(m)
    # Ground truth forwarded as CDR: each one is the bag's sample of the same stamp.
    counts = {t: len(v) for t, v in by_topic.items()}
    gts = by_topic.get('/sim/ground_truth', [])
    assert len(gts) > 50, counts
    for m in gts:
        msg = ts.deserialize_cdr(m.data, 'nav_msgs/msg/Odometry')
        stamp = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
        p, q = msg.pose.pose.position, msg.pose.pose.orientation
        assert (p.x, p.y, p.z, q.x, q.y, q.z, q.w) == truth[stamp]
    # odom -> base_link of each ground truth: the bag's pose at that stamp.
    transforms = protobuf_class(topics['/view/transforms'])
    poses = 0
    static = set()
    for m in by_topic['/view/transforms']:
        for t in transforms.FromString(m.data).transforms:
            if (t.parent_frame_id, t.child_frame_id) != ('odom', 'base_link'):
                static.add((t.parent_frame_id, t.child_frame_id))
                continue
            stamp = t.timestamp.seconds * 10**9 + t.timestamp.nanos
            if stamp in truth:
                tr, r = t.translation, t.rotation
                assert (tr.x, tr.y, tr.z, r.x, r.y, r.z, r.w) == truth[stamp]
                poses += 1
    assert poses > 50
    assert static == {
        ('base_link', 'imu_link'),
        ('base_link', 'lidar_front'),
        ('base_link', 'lidar_left'),
    }
    # The scene: every entity, thrust arrows as the commands, beams drawn.
    scene = protobuf_class(topics['/view/scene'])
    updates = [scene.FromString(m.data) for m in by_topic['/view/scene']]
    last = {e.id: e for u in updates for e in u.entities}
    assert set(last) == {
        'environment',
        'hull',
        'thrust',
        'beam_lidar_front',
        'beam_lidar_left',
        'setpoint',
    }
    assert last['environment'].cylinders[0].size.x == pytest.approx(
        CONFIG.environment.pool_diameter_m
    )
    arrows = last['thrust'].arrows
    assert len(arrows) == 4
    lengths = [a.shaft_length + a.head_length for a in arrows]
    assert all(0.0 < length <= 0.1 * CONFIG.vehicle.motor_thrust_max_n for length in lengths)
    assert len(last['beam_lidar_front'].lines) == 1
    # The other topics came through too.
    for topic in ('/motors/thrust_cmd', '/lidar/front/range', '/clock', '/setpoint'):
        assert by_topic.get(topic), f'nothing received on {topic}'


@pytest.mark.slow
def test_sim_view_option_serves_the_run(ros_env):
    """quadfloat sim --view PORT starts the view beside the graph (realtime: time to look)."""
    import subprocess

    from quadfloat_ros.bag.metadata import kilted_typestore
    from quadfloat_ros.view.client import FoxgloveClient

    port = _free_port()
    sim = subprocess.Popen(
        _quadfloat('sim', '--mode', 'realtime', '--duration', '8', '--view', str(port)),
        env=ros_env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        client = FoxgloveClient(f'ws://127.0.0.1:{port}', timeout_s=60)
        try:
            client.wait_for_topics(['/sim/ground_truth', '/view/scene'], timeout_s=30)
            client.subscribe(['/sim/ground_truth', '/view/scene'])
            received = _collect(client, lambda: sim.poll() is not None, timeout_s=60)
        finally:
            client.close()
        _, err = sim.communicate(timeout=60)
    finally:
        if sim.poll() is None:
            sim.kill()
    assert sim.returncode == 0, err[-3000:]
    gts = [m for m in received if m.topic == '/sim/ground_truth']
    assert gts and any(m.topic == '/view/scene' for m in received)
    msg = kilted_typestore().deserialize_cdr(gts[-1].data, 'nav_msgs/msg/Odometry')
    # Served live to the end of the run (8 s of sim time).  Not asserted: that the
    # vehicle moved; a real-time run on a loaded machine may trip the supervisor (an
    # IMU sample 0.23 s late is imu_stale: motors off), which is its job.
    assert msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9 >= 7.9


@pytest.mark.slow
def test_bag_play_view_option_serves_the_bag(ros_env, tmp_path):
    """quadfloat bag play --view PORT: the played ground truth reaches the client as recorded."""
    import subprocess

    from rosprobe import record_sim

    from quadfloat_ros.bag.metadata import kilted_typestore
    from quadfloat_ros.bag.reader import open_bag
    from quadfloat_ros.view.client import FoxgloveClient

    bag = record_sim(tmp_path, '--duration', '3')
    ts = kilted_typestore()

    def pose(data: bytes) -> tuple[int, float, float, float, float]:
        msg = ts.deserialize_cdr(data, 'nav_msgs/msg/Odometry')
        p, q = msg.pose.pose.position, msg.pose.pose.orientation
        return (msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec, p.x, p.y, q.z, q.w)

    with open_bag(bag) as reader:
        recorded = {pose(m.data) for m in reader.messages(['/sim/ground_truth'])}
    port = _free_port()
    play = subprocess.Popen(
        # The delay gives the client time to connect before the first message.
        _quadfloat('bag', 'play', str(bag), '--delay', '5', '--view', str(port)),
        env=ros_env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        client = FoxgloveClient(f'ws://127.0.0.1:{port}', timeout_s=60)
        try:
            client.wait_for_topics(['/sim/ground_truth'], timeout_s=30)
            client.subscribe(['/sim/ground_truth'])
            received = _collect(client, lambda: play.poll() is not None, timeout_s=90)
        finally:
            client.close()
        _, err = play.communicate(timeout=60)
    finally:
        if play.poll() is None:
            play.kill()
    assert play.returncode == 0, err[-3000:]
    gts = [m.data for m in received if m.topic == '/sim/ground_truth']
    assert len(gts) > 20
    # Each played sample reaches the client as the bag holds it (stamp and pose).
    assert {pose(d) for d in gts} <= recorded


def test_the_layout_reads_topics_the_view_serves():
    """foxglove/quadfloat.json: every panel's topic is one the view advertises."""
    import json
    from pathlib import Path
    import re

    from quadfloat_ros.nodes.view import OPTIONAL_TOPICS
    from quadfloat_ros.ros.types import GRAPH_TOPICS

    layout = json.loads(
        (Path(__file__).resolve().parent.parent / 'foxglove' / 'quadfloat.json').read_text()
    )
    served = {'/' + t for t in (*GRAPH_TOPICS, *OPTIONAL_TOPICS)} | set(SCENE_TOPICS)
    served |= {'/clock'}
    panels = layout['configById']
    used = set()
    for config in panels.values():
        for path in config.get('paths', []):
            used.add(re.match(r'(/[^.]+)', path['value']).group(1))
        used |= set(config.get('topics', {}))
        if 'topicPath' in config:
            used.add(config['topicPath'])
    assert used and used <= served, used - served
    kinds = {name.split('!')[0] for name in panels}
    assert {'3D', 'Plot', 'StateTransitions'} <= kinds
    assert panels['3D!quadfloat']['topics']['/view/scene']['visible']

    def leaves(node):
        return [node] if isinstance(node, str) else leaves(node['first']) + leaves(node['second'])

    assert sorted(leaves(layout['layout'])) == sorted(panels)


def test_the_rendering_draws_every_entity(tmp_path):
    """view/render.py draws the live view's entities (the README's picture) and saves both."""
    from quadfloat_ros.analysis.plotting import save
    from quadfloat_ros.view.render import draw_scene

    scene = Scene.from_config(CONFIG)
    state = [0.1, 0.2, 0.0, 0.0, 0.0, 0.5] + [0.0] * 6
    st = SceneState.from_plant_state(
        state, thrusts_n=[0.5] * 4, ranges_m=beam_ranges(state, scene.lidar), setpoint=(0, 0, 0)
    )
    drawn = draw_scene(scene, st, path_xy=[(0.0, 0.0), (0.1, 0.2)], title='test')
    assert sorted(set(drawn.marks['entity'])) == sorted(e.id for e in scene.entities(st))
    png, svg = save(drawn, tmp_path / 'scene.png')
    assert png.stat().st_size > 10_000 and svg.stat().st_size > 10_000


def test_the_scene_draws_the_current_and_the_surface_it_reads(ros):
    """The view node in-process: once a client looks at the scene, sim/current and
    sim/surface (found by discovery) come out as the current's arrow and the surface
    disc, with the values published."""
    from geometry_msgs.msg import Vector3Stamped
    from nav_msgs.msg import Odometry

    from quadfloat_ros.nodes.view import ViewNode
    from quadfloat_ros.ros import messages, qos
    from quadfloat_ros.view.client import FoxgloveClient, protobuf_class
    from quadfloat_ros.view.scene import CURRENT_ARROW_M_PER_M_S, SURFACE_EXAGGERATION

    port = _free_port()
    node = ros.node(ViewNode, {'view.port': port, 'view.host': '127.0.0.1'}, sim_time=False)
    pubs = {
        'gt': ros.publisher(Odometry, 'sim/ground_truth', qos.STATE),
        'current': ros.publisher(Vector3Stamped, 'sim/current', qos.STATE),
        'surface': ros.publisher(Vector3Stamped, 'sim/surface', qos.STATE),
    }
    state = [0.1, 0.2, 0.0] + [0.0] * 9
    current, surface = Vector3Stamped(), Vector3Stamped()
    current.vector.x, current.vector.y = 0.0, 0.1
    surface.vector.x, surface.vector.y, surface.vector.z = 0.01, 0.0, 0.002
    client = FoxgloveClient(f'ws://127.0.0.1:{port}', timeout_s=30)
    try:
        client.wait_for_topics(['/view/scene'], timeout_s=20)
        # Advertised at start, though nothing publishes the disturbance here.
        assert {'/sim/disturbance', '/disturbance/estimate'} <= set(client.topics())
        client.subscribe(['/view/scene'])
        scene = protobuf_class(client.topics()['/view/scene'])
        seen: dict = {}
        deadline = time.monotonic() + 20.0
        while not {'current', 'surface'} <= set(seen) and time.monotonic() < deadline:
            pubs['gt'].publish(messages.odometry_msg(0, state, [0.0] * 3, [0.0] * 3))
            pubs['current'].publish(current)
            pubs['surface'].publish(surface)
            ros.spin_until(lambda: False, 0.05)
            msg = client.poll(timeout_s=0.05)
            if msg is not None and msg.topic == '/view/scene':
                for e in scene.FromString(msg.data).entities:
                    if e.id in ('current', 'surface') and (e.arrows or e.cylinders):
                        seen[e.id] = e
    finally:
        client.close()
        node.close()
    assert {'current', 'surface'} <= set(seen), sorted(seen)
    (arrow,) = seen['current'].arrows
    assert arrow.shaft_length + arrow.head_length == pytest.approx(CURRENT_ARROW_M_PER_M_S * 0.1)
    assert (arrow.pose.position.x, arrow.pose.position.y) == pytest.approx((0.1, 0.2))
    (disc,) = seen['surface'].cylinders
    assert disc.pose.position.z == pytest.approx(SURFACE_EXAGGERATION * 0.002)


def test_the_scene_is_in_the_pipe_of_the_mission_file_with_the_track(ros):
    """The view node in-process: a latched mission/file puts the scene in its pipe, with
    its stations, and the ground truth and mission/pose it reads become the tracks."""
    from geometry_msgs.msg import PoseWithCovarianceStamped
    from nav_msgs.msg import Odometry
    from std_msgs.msg import String

    from quadfloat_ros.nodes.view import ViewNode
    from quadfloat_ros.ros import messages, qos
    from quadfloat_ros.view.client import FoxgloveClient, protobuf_class

    port = _free_port()
    # View as fast as it is fed: every ground truth decoded (view.max_rate_hz 0: no limit).
    params = {'view.port': port, 'view.host': '127.0.0.1', 'view.max_rate_hz': 0.0}
    node = ros.node(ViewNode, params, sim_time=False)
    mission_pub = ros.publisher(String, 'mission/file', qos.LATCHED)
    mission_pub.publish(String(data=MISSION_EXAMPLE.read_text()))
    gt = ros.publisher(Odometry, 'sim/ground_truth', qos.STATE)
    estimate = ros.publisher(PoseWithCovarianceStamped, 'mission/pose', qos.STATE)
    client = FoxgloveClient(f'ws://127.0.0.1:{port}', timeout_s=30)
    seen: dict = {}
    try:
        client.wait_for_topics(['/view/scene'], timeout_s=20)
        client.subscribe(['/view/scene'])
        scene = protobuf_class(client.topics()['/view/scene'])
        deadline, k = time.monotonic() + 20.0, 0
        while time.monotonic() < deadline:
            x = 0.5 + 0.01 * k  # sailing: 1 cm a step
            state = [x, 0.0, 0.0] + [0.0] * 9
            gt.publish(messages.odometry_msg(k * 10_000_000, state, [0.0] * 3, [0.0] * 3))
            estimate.publish(
                messages.planar_pose_msg(k * 10_000_000, x + 0.02, 0.0, (0, 0, 0, 1), 1e-4, 1e-4)
            )
            k += 1
            ros.spin_until(lambda: False, 0.02)
            msg = client.poll(timeout_s=0.02)
            if msg is not None and msg.topic == '/view/scene':
                seen.update({e.id: e for e in scene.FromString(msg.data).entities})
                lines = seen['track'].lines if 'track' in seen else []
                if len(lines) == 2 and min(len(line.points) for line in lines) > 3:
                    break
    finally:
        client.close()
        node.close()
    assert {'pipe', 'stations', 'track'} <= set(seen), sorted(seen)
    assert [s.pose.position.x for s in seen['stations'].spheres] == [2.5, 5.0, 7.5]
    truth, est = seen['track'].lines
    xs = [p.x for p in truth.points]
    assert xs == sorted(xs) and xs[0] >= 0.5 and all(p.y == 0.0 for p in truth.points)
    assert est.points[0].x >= 0.52  # the estimate runs 2 cm ahead of the truth
