# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The frame tree (:mod:`quadfloat_ros.model.frames`) against closed forms and the sensor
models."""

import math

import numpy as np
import pytest

from quadfloat_ros.model.frames import (
    BASE_LINK,
    IMU_POSITION_M,
    LIDAR_FRONT,
    LIDAR_LEFT,
    ODOM,
    FrameError,
    Transform,
    check_prefix,
    compose,
    frame_id,
    odom_to_base,
    odom_to_base_from_state,
    static_transforms,
)
from quadfloat_ros.model.geometry import rotation_matrix_from_quaternion
from quadfloat_ros.model.sensors import ImuModel, lidar_rays
from quadfloat_ros.params import ImuParams, LidarParams, load_config


def _state(x=0.0, y=0.0, z=0.0, phi=0.0, theta=0.0, psi=0.0):
    return np.array([x, y, z, phi, theta, psi] + [0.0] * 6)


LIDAR = LidarParams(front_offset_m=[0.1, 0.0, 0.07], left_offset_m=[0.0, 0.1, 0.07])


@pytest.mark.parametrize('psi', [0.0, 0.3, -1.2, math.pi / 2, 3.0])
def test_known_yaw_gives_the_known_quaternion(psi):
    tf = odom_to_base_from_state(_state(1.0, -2.0, 0.01, psi=psi))
    assert tf.parent == ODOM and tf.child == BASE_LINK
    assert tf.translation == (1.0, -2.0, 0.01)
    np.testing.assert_allclose(
        tf.rotation, [0.0, 0.0, math.sin(psi / 2), math.cos(psi / 2)], atol=1e-15
    )


def test_known_roll_and_pitch_give_the_known_quaternions():
    np.testing.assert_allclose(
        odom_to_base_from_state(_state(phi=0.2)).rotation,
        [math.sin(0.1), 0.0, 0.0, math.cos(0.1)],
        atol=1e-15,
    )
    np.testing.assert_allclose(
        odom_to_base_from_state(_state(theta=-0.4)).rotation,
        [0.0, math.sin(-0.2), 0.0, math.cos(0.2)],
        atol=1e-15,
    )


def test_a_pose_is_taken_as_given():
    tf = odom_to_base((0.5, 0.25, 0.0), (0.0, 0.0, 0.0, 2.0), 'qf1/')
    assert tf == Transform('qf1/odom', 'qf1/base_link', (0.5, 0.25, 0.0), (0.0, 0.0, 0.0, 1.0))


def test_static_mounts_carry_the_config_offsets():
    imu = ImuParams(mounting_rpy_rad=[0.0, 0.0, math.pi])
    mounts = {t.child: t for t in static_transforms(imu, LIDAR)}
    assert set(mounts) == {'imu_link', LIDAR_FRONT, LIDAR_LEFT}
    assert all(t.parent == BASE_LINK for t in mounts.values())
    assert mounts['imu_link'].translation == IMU_POSITION_M == (0.0, 0.0, 0.0)
    np.testing.assert_allclose(mounts['imu_link'].rotation, [0.0, 0.0, 1.0, 0.0], atol=1e-15)
    assert mounts[LIDAR_FRONT].translation == (0.1, 0.0, 0.07)
    assert mounts[LIDAR_FRONT].rotation == (0.0, 0.0, 0.0, 1.0)
    assert mounts[LIDAR_LEFT].translation == (0.0, 0.1, 0.07)
    s = math.sqrt(0.5)
    np.testing.assert_allclose(mounts[LIDAR_LEFT].rotation, [0.0, 0.0, s, s], atol=1e-15)


@pytest.mark.parametrize(
    'pose',
    [
        dict(),
        dict(x=0.3, y=-0.1, z=0.02, psi=0.7),
        dict(x=-0.2, y=0.4, z=-0.01, phi=0.1, theta=-0.05, psi=-2.5),
    ],
)
def test_chained_mounts_put_each_sensor_where_the_sensor_model_does(pose):
    state = _state(**pose)
    base = odom_to_base_from_state(state)
    mounts = {t.child: t for t in static_transforms(ImuParams(), LIDAR)}
    for ray, name in zip(lidar_rays(state, LIDAR), (LIDAR_FRONT, LIDAR_LEFT)):
        chained = compose(base, mounts[name])
        assert (chained.parent, chained.child) == (ODOM, name)
        np.testing.assert_allclose(chained.translation, ray.origin, atol=1e-12)
        # A Range measures along its frame's +x: that axis is the model's beam.
        x_axis = rotation_matrix_from_quaternion(chained.rotation)[:, 0]
        np.testing.assert_allclose(x_axis, ray.direction, atol=1e-12)


def test_chained_imu_mount_gives_the_imu_models_orientation():
    params = ImuParams(
        mounting_rpy_rad=[0.05, -0.1, 0.3],
        orientation_noise_std_rad=0.0,
        orientation_quantum_rad=0.0,
    )
    state = _state(0.1, 0.2, 0.0, 0.1, -0.2, 1.1)
    sample = ImuModel(params, seed=1).sample(state, [0.0, 0.0, 9.81], [0.0, 0.0, 0.0])
    imu_tf = next(t for t in static_transforms(params, LIDAR) if t.child == 'imu_link')
    chained = compose(odom_to_base_from_state(state), imu_tf)
    q = np.array(chained.rotation)
    # q and -q are one rotation.
    assert min(np.abs(q - sample.orientation).max(), np.abs(q + sample.orientation).max()) < 1e-9


def test_the_prefix_applies_to_every_frame():
    frames = static_transforms(ImuParams(), LIDAR, 'qf2/') + [
        odom_to_base_from_state(_state(), 'qf2/')
    ]
    ids = {f for t in frames for f in (t.parent, t.child)}
    assert ids == {
        'qf2/odom',
        'qf2/base_link',
        'qf2/imu_link',
        'qf2/lidar_front',
        'qf2/lidar_left',
    }
    assert frame_id('odom') == 'odom'
    assert frame_id('odom', 'a/b_1/') == 'a/b_1/odom'


@pytest.mark.parametrize('bad', ['qf1', '/qf1/', 'q f/', 'qf1//', '/'])
def test_bad_prefixes_are_refused(bad):
    with pytest.raises(FrameError, match='frame prefix'):
        check_prefix(bad)


def test_bad_poses_and_unchained_frames_are_refused():
    with pytest.raises(FrameError, match='position'):
        odom_to_base((0.0, math.nan, 0.0), (0, 0, 0, 1))
    with pytest.raises(FrameError, match='not a rotation'):
        odom_to_base((0.0, 0.0, 0.0), (0, 0, 0, 0))
    with pytest.raises(FrameError, match='state'):
        odom_to_base_from_state([0.0] * 5)
    mounts = static_transforms(ImuParams(), LIDAR)
    with pytest.raises(FrameError, match='cannot chain'):
        compose(mounts[0], mounts[1])


# ----------------------------------------------------------------------------- live TF
def test_two_namespaced_lidar_drivers_broadcast_two_trees_that_do_not_collide(ros):
    """Live /tf and /tf_static from the graph's position estimator, one frame prefix per
    vehicle: every frame id of its messages and transforms carries it."""
    from geometry_msgs.msg import PoseWithCovarianceStamped
    from rclpy.qos import QoSProfile
    from sensor_msgs.msg import Imu, Range
    from tf2_msgs.msg import TFMessage

    from quadfloat_ros.model.environment import Environment
    from quadfloat_ros.model.geometry import quaternion_from_euler
    from quadfloat_ros.model.sensors import LidarModel
    from quadfloat_ros.nodes.lidar_driver import LidarDriverNode
    from quadfloat_ros.ros import messages, qos

    cfg = load_config()
    tf: list[TFMessage] = []
    static: list[TFMessage] = []
    ros.probe.create_subscription(TFMessage, '/tf', tf.append, qos.TF)
    # As tf2_ros' static listener: transient local, depth 100 (one latched message per
    # broadcaster, several broadcasters).
    static_listener = QoSProfile(
        depth=100,
        reliability=qos.TF_STATIC.reliability,
        durability=qos.TF_STATIC.durability,
    )
    ros.probe.create_subscription(TFMessage, '/tf_static', static.append, static_listener)
    lidar_p = cfg.lidar.__class__(**{**cfg.lidar.__dict__, 'noise_std_m': 0.0, 'quantum_m': 0.0})
    model = LidarModel(lidar_p, Environment(cfg.environment), seed=1)
    poses = {}
    truth = {'qf1': (0.10, -0.05, 0.3), 'qf2': (-0.08, 0.06, -0.2)}
    for name, (x, y, yaw) in truth.items():
        driver = ros.node(
            LidarDriverNode,
            {'lidar.noise_std_m': 0.0, 'lidar.quantum_m': 0.0, 'frames.prefix': f'{name}/'},
            namespace=f'/{name}',
        )
        # /tf is volatile (tf2_ros'): the probe must be matched before the pose comes.
        assert ros.spin_until(lambda d=driver: d._pub_tf.get_subscription_count() == 1)
        poses[name] = ros.listen(
            PoseWithCovarianceStamped, f'/{name}/lidar/pose', QoSProfile(depth=10)
        )
        reading = model.sample([x, y, 0.0, 0.0, 0.0, yaw] + [0.0] * 6)
        imu = ros.publisher(Imu, f'/{name}/imu/data', qos.SENSOR_PUB)
        front = ros.publisher(Range, f'/{name}/lidar/front/range', qos.SENSOR_PUB)
        left = ros.publisher(Range, f'/{name}/lidar/left/range', qos.SENSOR_PUB)
        for topic in ('imu/data', 'lidar/front/range', 'lidar/left/range'):
            ros.wait_for_subscribers(f'/{name}/{topic}')
        q = quaternion_from_euler(0.0, 0.0, yaw)
        imu.publish(
            messages.imu_msg(
                0,
                'base_link',
                q,
                (0.0,) * 3,
                (0.0, 0.0, 9.81),
                (1e-6,) * 3,
                (1e-6,) * 3,
                (1e-4,) * 3,
            )
        )
        front.publish(messages.range_msg(0, 'x', reading.front_range_m, 0.44, 0.03, 2.0))
        left.publish(messages.range_msg(0, 'x', reading.left_range_m, 0.44, 0.03, 2.0))
    assert ros.spin_until(lambda: len(tf) == 2 and len(static) == 2 and all(poses.values())), (
        len(tf),
        len(static),
        {n: len(p) for n, p in poses.items()},
    )
    # The mounts of each vehicle, once, in its own frames (the config's offsets).
    mounts = {
        frozenset((t.header.frame_id, t.child_frame_id) for t in m.transforms) for m in static
    }
    assert mounts == {
        frozenset(
            (f'{n}/base_link', f'{n}/{child}')
            for child in ('imu_link', 'lidar_front', 'lidar_left')
        )
        for n in truth
    }
    for m in static:
        front = next(t for t in m.transforms if t.child_frame_id.endswith('lidar_front'))
        offset = front.transform.translation
        assert (offset.x, offset.y, offset.z) == pytest.approx(cfg.lidar.front_offset_m)
    # odom -> base_link of each estimate, stamped as it, equal to its pose.
    by_vehicle = {m.transforms[0].header.frame_id.split('/')[0]: m.transforms[0] for m in tf}
    assert set(by_vehicle) == set(truth)
    for name, (x, y, _) in truth.items():
        t = by_vehicle[name]
        assert (t.header.frame_id, t.child_frame_id) == (f'{name}/odom', f'{name}/base_link')
        pose = poses[name][0]
        assert pose.header.frame_id == f'{name}/odom'
        assert t.header.stamp == pose.header.stamp
        assert t.transform.translation.x == pytest.approx(pose.pose.pose.position.x, abs=1e-12)
        assert t.transform.translation.x == pytest.approx(x, abs=1e-5)
        assert t.transform.translation.y == pytest.approx(y, abs=1e-5)


def test_the_graph_gives_every_node_the_namespace_frame_prefix():
    from quadfloat_ros.graph.description import GraphOptions, describe_graph

    graph = describe_graph(GraphOptions(namespace='/fleet/qf1', record=None, view=0))
    for node in graph.nodes:
        key = 'frame_prefix' if node.name in ('recorder', 'view') else 'frames.prefix'
        assert node.overrides[key] == 'fleet/qf1/', node
    plain = describe_graph(GraphOptions())
    assert all('frames.prefix' not in n.overrides for n in plain.nodes)
    chosen = describe_graph(GraphOptions(namespace='/qf1', frame_prefix='boat/'))
    assert {n.overrides['frames.prefix'] for n in chosen.nodes} == {'boat/'}
