# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The recorder node at topic level: round trips, QoS matching, crashes, bad start.

Ground truths: messages published by a probe with known values, read back from the
bag and compared field by field after decoding (never as bytes), by this stack's
reader and by the independent ``mcap`` + ``mcap_ros2`` reader; crash tests SIGKILL a
real recorder process and compare the repaired bag with what was published.
"""

from __future__ import annotations

import json
from pathlib import Path
import signal
import subprocess
import sys
import time
from typing import Any
import warnings

from geometry_msgs.msg import PoseStamped, WrenchStamped
from nav_msgs.msg import Odometry
import pytest
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from rosprobe import RosHarness, record_sim
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import String

from quadfloat_ros.bag import BagWarning, open_bag, repair_bag
from quadfloat_ros.model.geometry import quaternion_from_euler
from quadfloat_ros.nodes import recorder as recorder_module
from quadfloat_ros.nodes.recorder import RecorderNode
from quadfloat_ros.params import ConfigError
from quadfloat_ros.ros import messages
from quadfloat_ros.ros import qos as graph_qos
from quadfloat_ros.ros.types import MessageTypeImportError

BEST_EFFORT = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
RELIABLE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
LATCHED = QoSProfile(
    depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)
N = 40


def _imu(k: int) -> Imu:
    q = quaternion_from_euler(0.01 * k, -0.02 * k, 0.03 * k)
    return messages.imu_msg(
        k * 1_000_000,
        'imu_link',
        q,
        (k, -k, 0.5 * k),
        (0.1 * k, 0.2, 9.81),
        (1e-6,) * 3,
        (2e-6,) * 3,
        (3e-6,) * 3,
    )


def _joints(k: int) -> JointState:
    return messages.thrust_cmd_msg(k * 1_000_000, (k, k + 0.25, k + 0.5, k + 0.75))


def _recorder(
    ros: RosHarness, tmp_path: Path, sim_time: bool = False, namespace: str = '/rt', **params: Any
) -> RecorderNode:
    values: dict[str, Any] = {'output': str(tmp_path / 'bag'), 'flush_period_s': 0.2}
    values.update(params)
    return ros.node(RecorderNode, values, namespace=namespace, sim_time=sim_time)


def _record_probe_topics(
    ros: RosHarness, tmp_path: Path, **params: Any
) -> tuple[RecorderNode, int, int]:
    """Latched pose before the recorder starts, then N Imu and N JointState."""
    latched = ros.publisher(PoseStamped, '/rt/latched', LATCHED)
    latched.publish(messages.setpoint_msg(7, 1.25, -0.5, 0.3))
    imu = ros.publisher(Imu, '/rt/imu', BEST_EFFORT)
    joints = ros.publisher(JointState, '/rt/joints', RELIABLE)
    other = ros.publisher(Imu, '/other/imu', RELIABLE)  # outside the namespace
    rec = _recorder(ros, tmp_path, **params)
    for topic in ('/rt/imu', '/rt/joints', '/rt/latched'):
        ros.wait_for_subscribers(topic)
    t0 = time.time_ns()
    for k in range(N):
        imu.publish(_imu(k))
        joints.publish(_joints(k))
        other.publish(_imu(k))
    assert ros.spin_until(
        lambda: (
            rec.stats.counts.get('/rt/imu', 0) == N
            and rec.stats.counts.get('/rt/joints', 0) == N
            and rec.stats.counts.get('/rt/latched', 0) == 1
        ),
        10.0,
    ), rec.stats.counts
    t1 = time.time_ns()
    rec.close()
    return rec, t0, t1


def _check_imu(got: Any, k: int) -> None:
    want = _imu(k)
    assert (got.header.stamp.sec, got.header.stamp.nanosec) == (
        want.header.stamp.sec,
        want.header.stamp.nanosec,
    )
    assert got.header.frame_id == 'imu_link'
    for field in ('orientation', 'angular_velocity', 'linear_acceleration'):
        g, w = getattr(got, field), getattr(want, field)
        for axis in ('x', 'y', 'z'):
            assert getattr(g, axis) == getattr(w, axis)
    assert list(got.angular_velocity_covariance) == list(want.angular_velocity_covariance)


@pytest.mark.parametrize(
    'storage,compression', [('mcap', ''), ('mcap', 'zstd'), ('sqlite3', ''), ('sqlite3', 'zstd')]
)
def test_round_trip_decoded_values_qos_and_report(ros, tmp_path, storage, compression):
    _rec, t0, t1 = _record_probe_topics(
        ros,
        tmp_path,
        storage=storage,
        compression=compression,
        summary_path=str(tmp_path / 'summary.json'),
    )
    with warnings.catch_warnings():
        warnings.simplefilter('error', BagWarning)  # a closed bag needs no repair
        bag = open_bag(tmp_path / 'bag')
    with bag:
        assert bag.storage == storage
        assert set(bag.topics) == {'/rt/imu', '/rt/joints', '/rt/latched', '/tf_static'}
        qos = {
            t: (i.offered_qos_profiles[0]['reliability'], i.offered_qos_profiles[0]['durability'])
            for t, i in bag.topics.items()
        }
        assert qos == {
            '/rt/imu': ('best_effort', 'volatile'),
            '/rt/joints': ('reliable', 'volatile'),
            '/rt/latched': ('reliable', 'transient_local'),
            '/tf_static': ('reliable', 'transient_local'),
        }
        seen: dict[str, list[Any]] = {t: [] for t in bag.topics}
        for m in bag.messages():
            assert t0 - 5_000_000_000 <= m.timestamp_ns <= t1  # wall receive time
            seen[m.topic].append(bag.deserialize(m.data, m.msgtype))
    assert len(seen['/rt/imu']) == N and len(seen['/rt/joints']) == N
    for k, got in enumerate(seen['/rt/imu']):
        _check_imu(got, k)
    for k, got in enumerate(seen['/rt/joints']):
        assert list(got.name) == ['motor_1', 'motor_2', 'motor_3', 'motor_4']
        assert list(got.effort) == [k, k + 0.25, k + 0.5, k + 0.75]
    pose = seen['/rt/latched'][0].pose
    assert (pose.position.x, pose.position.y) == (1.25, -0.5)
    report = json.loads((tmp_path / 'summary.json').read_text())
    assert report['messages'] == {'/rt/imu': N, '/rt/joints': N, '/rt/latched': 1, '/tf_static': 1}
    assert report['total_drops'] == 0 and report['error'] is None
    assert report['write_rate_msgs_per_s'] > 0


def test_mcap_read_by_the_independent_mcap_reader(ros, tmp_path):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    _record_probe_topics(ros, tmp_path, storage='mcap', compression='lz4')
    files = list((tmp_path / 'bag').glob('*.mcap'))
    assert len(files) == 1
    got: dict[str, list[Any]] = {}
    with open(files[0], 'rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert reader.get_summary() is not None  # a finished file: summary and footer
        for _schema, channel, message, decoded in reader.iter_decoded_messages():
            got.setdefault(channel.topic, []).append((message.log_time, decoded))
    assert sorted(got) == ['/rt/imu', '/rt/joints', '/rt/latched', '/tf_static']
    for k, (_, msg) in enumerate(sorted(got['/rt/imu'], key=lambda x: x[1].header.stamp.nanosec)):
        _check_imu(msg, k)
    assert got['/rt/latched'][0][1].pose.position.x == 1.25


def test_sim_time_log_times_follow_clock(ros, tmp_path):
    rec = _recorder(ros, tmp_path, sim_time=True, namespace='/st')
    clock = ros.publisher(Clock, '/clock', RELIABLE)
    imu = ros.publisher(Imu, '/st/imu', RELIABLE)
    for topic in ('/clock', '/st/imu'):
        ros.wait_for_subscribers(topic)
    for k, sim_ns in enumerate((1_500_000_000, 2_500_000_000)):
        clock.publish(messages.clock_msg(sim_ns))
        assert ros.spin_until(lambda k=k: rec.stats.counts.get('/clock', 0) == k + 1)
        imu.publish(_imu(k))
        assert ros.spin_until(lambda k=k: rec.stats.counts.get('/st/imu', 0) == k + 1)
    rec.close()
    with open_bag(tmp_path / 'bag') as bag:
        times = [(m.topic, m.timestamp_ns) for m in bag.messages()]
    # /tf_static (the sensor mounts) once, before the first message, at its log time.
    assert times == [
        ('/tf_static', 1_500_000_000),
        ('/clock', 1_500_000_000),
        ('/st/imu', 1_500_000_000),
        ('/clock', 2_500_000_000),
        ('/st/imu', 2_500_000_000),
    ]


@pytest.mark.parametrize(
    'topic, msg_type',
    [('motors/thrust_cmd', JointState), ('cmd_wrench', WrenchStamped), ('imu/data', Imu)],
)
def test_a_recorder_started_after_a_graph_publisher_records_its_history(
    ros, tmp_path, topic, msg_type
):
    """What a graph node published before the recorder matched it is in the bag: the
    recorder subscribes each graph topic as its publishers offer it (transient local)."""
    pub = ros.publisher(msg_type, f'/lt/{topic}', graph_qos.PUBLISHER)
    for k in range(5):
        msg = msg_type()
        msg.header.stamp = messages.ns_to_stamp(k * 10_000_000)
        pub.publish(msg)
    rec = _recorder(ros, tmp_path, namespace='/lt')
    assert ros.spin_until(lambda: rec.stats.counts.get(f'/lt/{topic}', 0) == 5)
    rec.close()
    with open_bag(tmp_path / 'bag') as bag:
        stamps = [
            messages.stamp_to_ns(bag.deserialize(m.data, m.msgtype).header.stamp)
            for m in bag.messages([f'/lt/{topic}'])
        ]
    # Every one, once, in publication order: Fast DDS may deliver a history's first
    # sample after the others (seen: 70 ms after), and the recorder logs such a late
    # sample at its publication time (test_a_late_history_reads_back_in_publication_order).
    assert stamps == [k * 10_000_000 for k in range(5)]


def test_held_topic_is_subscribed_once_every_awaited_node_is_matched(ros, tmp_path):
    """hold_topics wait for wait_for_nodes: up, and each of their publishers on a recorded
    topic matched (quadfloat sim holds the ground truth the plant waits for)."""
    from rclpy.node import Node

    rec = _recorder(
        ros, tmp_path, namespace='/h', hold_topics=['sim/ground_truth'], wait_for_nodes=['talker']
    )
    assert '/h/imu/data' in rec.subscribed_topics
    assert '/h/sim/ground_truth' not in rec.subscribed_topics  # no talker yet
    talker = ros.add(Node('talker', namespace='/h', context=ros.context))
    pub = talker.create_publisher(Imu, 'imu/data', graph_qos.PUBLISHER)
    assert ros.spin_until(lambda: '/h/sim/ground_truth' in rec.subscribed_topics, 30)
    assert pub.get_subscription_count() == 1 or ros.spin_until(
        lambda: pub.get_subscription_count() == 1
    )
    rec.close()
    with pytest.raises(ConfigError, match="hold_topics: '/h/nope' is not a topic of the graph"):
        _recorder(ros, tmp_path / 'x', namespace='/h', hold_topics=['nope'])
    assert not (tmp_path / 'x').exists()  # refused before the bag was created


def test_a_late_clock_history_is_logged_at_its_own_time(tmp_path):
    """A /clock sample older than one already received (its writer's history, delivered
    after a live sample) goes into the bag at its own time and leaves the current time
    alone; nothing counts as dropped once the history has filled the gap."""
    from rclpy.serialization import serialize_message

    from quadfloat_ros.bag import BagWriter
    from quadfloat_ros.nodes.recording import Recording

    writer = BagWriter(tmp_path / 'bag')
    writer.add_topic('/clock', 'rosgraph_msgs/msg/Clock')
    writer.add_topic('/imu', 'sensor_msgs/msg/Imu')
    rec = Recording(writer, sim_time=True, tf=None, mounts=[], derived={})
    gid = {'data': b'plant'}

    def receive(topic, seq, data):
        late = rec.count_sequence(
            topic, {'publisher_gid': gid, 'publication_sequence_number': seq}
        )
        stamp = rec.log_time(topic, data, 0, 0, late)
        rec.write(topic, stamp, data)

    clock = [serialize_message(messages.clock_msg(k * 10**9)) for k in range(4)]
    receive('/clock', 4, clock[3])  # live first: the reader matched late
    receive('/imu', 1, bytes(serialize_message(_imu(1))))
    for k in range(3):  # then the history of the first three
        receive('/clock', k + 1, clock[k])
    receive('/imu', 2, bytes(serialize_message(_imu(2))))
    assert rec.stats.drops == {}
    writer.close()
    with open_bag(tmp_path / 'bag') as bag:
        times = [(m.topic, m.timestamp_ns) for m in bag.messages()]
    # Time order: each /clock at its own time, both IMU samples at the newest time.
    assert times == [
        ('/clock', 0),
        ('/clock', 10**9),
        ('/clock', 2 * 10**9),
        ('/clock', 3 * 10**9),
        ('/imu', 3 * 10**9),
        ('/imu', 3 * 10**9),
    ]


def test_log_times_never_go_backwards_when_the_node_clock_ran_ahead(tmp_path):
    """A message received before this recording's first /clock is logged at the node's
    clock, which can be ahead (its time source reads /clock on a subscription of its
    own): the messages after it are not logged earlier, so a latched state reads back in
    the order it was published (CI once read 'no sim time yet' as the last state)."""
    from rclpy.serialization import serialize_message

    from quadfloat_ros.bag import BagWriter
    from quadfloat_ros.nodes.recording import Recording

    writer = BagWriter(tmp_path / 'bag')
    writer.add_topic('/clock', 'rosgraph_msgs/msg/Clock')
    writer.add_topic('/imu', 'sensor_msgs/msg/Imu')
    rec = Recording(writer, sim_time=True, tf=None, mounts=[], derived={})
    imu = [bytes(serialize_message(_imu(k))) for k in range(3)]
    clock = [bytes(serialize_message(messages.clock_msg(k * 10_000_000))) for k in range(5)]
    received = [
        ('/imu', imu[0], 0),
        ('/imu', imu[1], 30_000_000),
        ('/clock', clock[0], 30_000_000),
    ]
    received += [('/imu', imu[2], 160_000_000)] + [('/clock', c, 160_000_000) for c in clock[1:]]
    for topic, data, node_clock_ns in received:
        rec.write(topic, rec.log_time(topic, data, 0, node_clock_ns), data)
    writer.close()
    with open_bag(tmp_path / 'bag') as bag:
        read = [(m.topic, m.timestamp_ns, m.data) for m in bag.messages()]
    assert [d for t, _, d in read if t == '/imu'] == imu  # in the order received
    assert [s for t, s, _ in read if t == '/imu'] == [0, 30_000_000, 30_000_000]
    # Each /clock at its own time; the IMU after /clock 0 waits for the clock to pass
    # the newest log time rather than going back to 0.
    assert [s for t, s, _ in read if t == '/clock'] == [k * 10_000_000 for k in range(5)]
    assert rec.log_time('/imu', imu[0], 0, 0) == 40_000_000


@pytest.mark.parametrize('sim_time', [False, True])
def test_a_late_history_reads_back_in_publication_order(tmp_path, sim_time):
    """A writer's history delivered after its live samples (sequence numbers lower than
    one received) is logged at its publication time (the source timestamp; under sim
    time the /clock current then), never after its publisher's later messages."""
    from rclpy.serialization import serialize_message

    from quadfloat_ros.bag import BagWriter
    from quadfloat_ros.nodes.recording import Recording

    writer = BagWriter(tmp_path / 'bag')
    writer.add_topic('/clock', 'rosgraph_msgs/msg/Clock')
    writer.add_topic('/imu', 'sensor_msgs/msg/Imu')
    rec = Recording(writer, sim_time=sim_time, tf=None, mounts=[], derived={})
    ms = 1_000_000
    imu = [bytes(serialize_message(_imu(k))) for k in range(6)]

    def receive(topic, gid, seq, data, source_ns, received_ns):
        info = {
            'publisher_gid': {'data': gid},
            'publication_sequence_number': seq,
            'source_timestamp': source_ns,
        }
        rec.write(topic, rec.stamp(topic, data, info, received_ns, 0), data)

    for k in range(4):  # /clock k * 10 ms, published at wall k * 100 ms
        clock = bytes(serialize_message(messages.clock_msg(k * 10 * ms)))
        receive('/clock', b'plant', k + 1, clock, k * 100 * ms, k * 100 * ms + 1)
    # IMU samples 4 and 5 live, then the history 1, 2, 3 (one of them in the same
    # /clock tick as sample 4), then sample 6.
    receive('/imu', b'imu', 4, imu[3], 310 * ms, 311 * ms)
    receive('/imu', b'imu', 5, imu[4], 320 * ms, 321 * ms)
    for k, source_ms in enumerate((10, 150, 305)):
        receive('/imu', b'imu', k + 1, imu[k], source_ms * ms, 330 * ms)
    receive('/imu', b'imu', 6, imu[5], 340 * ms, 341 * ms)
    writer.close()
    with open_bag(tmp_path / 'bag') as bag:
        read = [(m.timestamp_ns, m.data) for m in bag.messages(['/imu'])]
    assert [d for _, d in read] == imu
    if sim_time:  # the /clock of each publication time; 1 ns before sample 4's tick
        assert [t for t, _ in read] == [0, 10 * ms, 30 * ms - 1, 30 * ms, 30 * ms, 30 * ms]
    else:
        assert [t for t, _ in read] == [10 * ms, 150 * ms, 305 * ms, 311 * ms, 321 * ms, 341 * ms]
    assert rec.stats.drops == {}


def _stamped(tmp_path, sim_time, received):
    """Write ``received`` ((topic, gid, seq, CDR, source ns, receive ns), in arrival
    order) through a Recording; return the IMU messages read back: (log time, CDR)."""
    from quadfloat_ros.bag import BagWriter
    from quadfloat_ros.nodes.recording import Recording

    writer = BagWriter(tmp_path / 'bag')
    writer.add_topic('/clock', 'rosgraph_msgs/msg/Clock')
    writer.add_topic('/imu', 'sensor_msgs/msg/Imu')
    rec = Recording(writer, sim_time=sim_time, tf=None, mounts=[], derived={})
    for topic, gid, seq, data, source_ns, received_ns in received:
        info = {
            'publisher_gid': {'data': gid},
            'publication_sequence_number': seq,
            'source_timestamp': source_ns,
        }
        rec.write(topic, rec.stamp(topic, data, info, received_ns, 0), data)
    writer.close()
    with open_bag(tmp_path / 'bag') as bag:
        return [(m.timestamp_ns, m.data) for m in bag.messages(['/imu'])]


@pytest.mark.parametrize(
    'sim_time, arrival',
    [(False, (2, 3, 6, 4, 5, 1)), (False, (6, 2, 3, 4, 5, 1)), (True, (6, 2, 3, 4, 5, 1))],
)
def test_a_history_in_any_arrival_order_reads_back_in_publication_order(
    tmp_path, sim_time, arrival
):
    """Samples 1-5 of a history published before the first /clock, 6 live; the first
    received may itself be a history sample, and late ones may share a log time.  (Not
    covered, as it cannot be: under sim time, 2, 3 and 6 logged in one /clock tick
    leave no log time between 3 and 6 for a later 4.)"""
    from rclpy.serialization import serialize_message

    ms = 1_000_000
    imu = [bytes(serialize_message(_imu(k))) for k in range(6)]
    clock = bytes(serialize_message(messages.clock_msg(500 * ms)))
    received = [('/clock', b'plant', 1, clock, 900 * ms, 901 * ms)]
    for k, seq in enumerate(arrival):  # published at 10 ms x seq (6: at 1 s)
        source = 1000 * ms if seq == 6 else seq * 10 * ms
        received.append(('/imu', b'imu', seq, imu[seq - 1], source, (910 + k) * ms))
    read = _stamped(tmp_path, sim_time, received)
    assert [d for _, d in read] == imu, [imu.index(d) + 1 for _, d in read]


def test_log_times_start_again_when_the_clock_goes_back(tmp_path):
    """A replay that loops (quadfloat bag play --clock --loop) sends /clock back to its
    start: the other topics follow it rather than piling up at the old maximum."""
    from rclpy.serialization import serialize_message

    s = 1_000_000_000
    received = []
    for k, t in enumerate((0, 5, 10, 0, 1, 2)):
        clock = bytes(serialize_message(messages.clock_msg(t * s)))
        received.append(('/clock', b'player', k + 1, clock, 0, 0))
        imu = bytes(serialize_message(_imu(k)))
        received.append(('/imu', b'player', k + 1, imu, 0, 0))
    assert [t for t, _ in _stamped(tmp_path, True, received)] == [
        t * s for t in (0, 0, 1, 2, 5, 10)
    ]


def test_best_effort_publisher_on_a_graph_topic_is_matched(ros, tmp_path):
    # imu/raw is subscribed at start as the graph publishes it (reliable); a best-effort
    # publisher (a micro-ROS bridge) makes the recorder re-subscribe to match it.
    rec = _recorder(ros, tmp_path, namespace='/qq')
    assert '/qq/imu/raw' in rec.subscribed_topics
    pub = ros.publisher(Imu, '/qq/imu/raw', BEST_EFFORT)
    ros.wait_for_subscribers('/qq/imu/raw')
    for k in range(5):
        pub.publish(_imu(k))
    assert ros.spin_until(lambda: rec.stats.counts.get('/qq/imu/raw', 0) == 5)
    rec.close()
    with open_bag(tmp_path / 'bag') as bag:
        info = bag.topics['/qq/imu/raw']
        assert info.message_count == 5
        assert info.offered_qos_profiles[0]['reliability'] == 'best_effort'


def test_type_not_installed_here_is_skipped_with_its_topic_named(ros, tmp_path, monkeypatch):
    real = recorder_module.import_message_type

    def without_std_msgs(name: str) -> type:
        if name.startswith('std_msgs/'):
            raise MessageTypeImportError(f'message type {name!r} is not installed in this Python')
        return real(name)

    monkeypatch.setattr(recorder_module, 'import_message_type', without_std_msgs)
    text = ros.publisher(String, '/rt/text', RELIABLE)
    imu = ros.publisher(Imu, '/rt/imu', RELIABLE)
    rec = _recorder(ros, tmp_path)
    ros.wait_for_subscribers('/rt/imu')
    assert ros.spin_until(lambda: '/rt/text' in rec.stats.skipped)
    text.publish(String(data='x'))
    imu.publish(_imu(1))
    assert ros.spin_until(lambda: rec.stats.counts.get('/rt/imu', 0) == 1)
    rec.close()
    assert 'std_msgs/msg/String' in rec.report()['skipped_topics']['/rt/text']
    with open_bag(tmp_path / 'bag') as bag:
        assert sorted(bag.topics) == ['/rt/imu', '/tf_static']


@pytest.mark.parametrize(
    'params,match',
    [
        ({'storage': 'tape'}, 'storage'),
        ({'compression': 'lz4', 'storage': 'sqlite3'}, 'compression'),
        ({'queue_depth': 0}, 'queue_depth'),
        ({'min_free_mb': 1e12}, 'free'),
        ({'frame_prefix': 'qf1'}, 'frame_prefix'),
        ({'tf_source': 'gps'}, 'tf_source'),
    ],
)
def test_bad_parameters_stop_the_node_at_start(ros, tmp_path, params, match):
    with pytest.raises(ConfigError, match=match):
        _recorder(ros, tmp_path, **params)
    assert not (tmp_path / 'bag').exists()


def _start_recorder(env: dict[str, str], log: Path, *params: str) -> subprocess.Popen:
    proc = subprocess.Popen(
        [
            sys.executable,
            '-m',
            'quadfloat_ros.nodes.recorder',
            '--ros-args',
            *[a for p in params for a in ('-p', p)],
        ],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=open(log, 'wb'),
    )
    return proc


def _one_line_errors(stderr: str, prefix: str) -> list[str]:
    assert 'Traceback' not in stderr, stderr
    return [line for line in stderr.splitlines() if line.startswith(prefix)]


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_sigkill_loses_at_most_the_last_second_and_repair_completes_it(
    ros, ros_env, tmp_path, storage
):
    from quadfloat_ros.cli.main import main as cli_main

    bag = tmp_path / 'bag'
    proc = _start_recorder(
        ros_env,
        tmp_path / 'recorder.err',
        f'output:={bag}',
        f'storage:={storage}',
        'topics:=[/k/imu]',
    )
    try:
        pub = ros.publisher(Imu, '/k/imu', RELIABLE)
        ros.wait_for_subscribers('/k/imu', timeout_s=30.0)
        sent: list[float] = []
        start = time.monotonic()
        while time.monotonic() - start < 2.5:  # 200 Hz for 2.5 s
            pub.publish(_imu(len(sent)))
            sent.append(time.monotonic())
            time.sleep(max(0.0, start + len(sent) * 0.005 - time.monotonic()))
        proc.send_signal(signal.SIGKILL)
        killed = time.monotonic()
        proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert cli_main(['bag', 'reindex', str(bag)]) == 0
    with warnings.catch_warnings():
        warnings.simplefilter('error', BagWarning)  # repaired: complete and valid
        with open_bag(bag) as b:
            ks = [
                messages.stamp_to_ns(b.deserialize(m.data, m.msgtype).header.stamp) // 1_000_000
                for m in b.messages()
                if m.topic != '/tf_static'
            ]
    assert ks == list(range(len(ks))), 'a gap inside the recording'
    must_have = sum(1 for t in sent if t <= killed - 1.0)
    assert len(ks) >= must_have > 100


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_signal_closes_the_bag_with_counts_and_exit_0(ros, ros_env, tmp_path, sig):
    bag, summary = tmp_path / 'bag', tmp_path / 'summary.json'
    log = tmp_path / 'recorder.err'
    proc = _start_recorder(
        ros_env, log, f'output:={bag}', 'topics:=[/s/imu]', f'summary_path:={summary}'
    )
    try:
        pub = ros.publisher(Imu, '/s/imu', RELIABLE)
        ros.wait_for_subscribers('/s/imu', timeout_s=30.0)
        for k in range(50):
            pub.publish(_imu(k))
        from rclpy.duration import Duration

        assert pub.wait_for_all_acked(Duration(seconds=10))
        proc.send_signal(sig)
        assert proc.wait(timeout=20) == 0, log.read_text()
    finally:
        if proc.poll() is None:
            proc.kill()
    report = json.loads(summary.read_text())
    assert report['messages'] == {'/s/imu': 50, '/tf_static': 1} and report['total_drops'] == 0
    with warnings.catch_warnings():
        warnings.simplefilter('error', BagWarning)
        with open_bag(bag) as b:
            assert b.message_count == 51


def test_unwritable_path_is_one_line_and_exit_2(ros_env, tmp_path):
    # (Too little free space is the same path: see test_bad_parameters_stop_the_node.)
    (tmp_path / 'file').write_text('a file where a directory should be')
    env = dict(ros_env, FASTDDS_BUILTIN_TRANSPORTS='UDPv4')
    target = tmp_path / 'file' / 'bag'
    done = subprocess.run(
        [
            sys.executable,
            '-m',
            'quadfloat_ros.cli.main',
            'bag',
            'record',
            '-o',
            str(target),
            '--max-recording-duration',
            '1',
        ],
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 2, done.stderr
    lines = _one_line_errors(done.stderr, 'recorder:')
    assert len(lines) == 1 and 'cannot be created' in lines[0] and str(target) in lines[0], (
        done.stderr
    )


def test_disk_full_while_recording_is_logged_and_the_bag_stays_usable(ros, ros_env, tmp_path):
    import resource

    def small_disk() -> None:  # in the child: files may not grow beyond 256 kB
        resource.setrlimit(resource.RLIMIT_FSIZE, (256 * 1024, 256 * 1024))

    bag, log = tmp_path / 'bag', tmp_path / 'recorder.err'
    proc = subprocess.Popen(
        [
            sys.executable,
            '-m',
            'quadfloat_ros.nodes.recorder',
            '--ros-args',
            '-p',
            f'output:={bag}',
            '-p',
            'topics:=[/f/imu]',
            '-p',
            'flush_period_s:=0.1',
        ],
        env=ros_env,
        stdout=subprocess.DEVNULL,
        stderr=open(log, 'wb'),
        preexec_fn=small_disk,
    )
    try:
        pub = ros.publisher(Imu, '/f/imu', RELIABLE)
        ros.wait_for_subscribers('/f/imu', timeout_s=30.0)
        deadline = time.monotonic() + 30.0
        k = 0
        while proc.poll() is None and time.monotonic() < deadline:
            for _ in range(50):
                pub.publish(_imu(k))
                k += 1
            ros.spin_until(lambda: proc.poll() is not None, 0.02)
        assert proc.wait(timeout=20) == 1
    finally:
        if proc.poll() is None:
            proc.kill()
    err = log.read_text()
    assert 'Traceback' not in err and 'recording stopped' in err and str(bag) in err, err
    repair_bag(bag)
    with open_bag(bag) as b:
        ks = [
            messages.stamp_to_ns(b.deserialize(m.data, m.msgtype).header.stamp) // 1_000_000
            for m in b.messages()
            if m.topic != '/tf_static'
        ]
    assert len(ks) > 100 and ks == list(range(len(ks)))


# ------------------------------------------------------------------ TF in the bag
def _tf_of(bag: Any) -> tuple[list[tuple[int, int, Any]], list[tuple[int, Any]]]:
    """``([(log time, stamp, transform)] of /tf, [(stamp, transform)] of /tf_static)``."""
    from quadfloat_ros.ros.tf import decode_tf_message

    dynamic, static = [], []
    for m in bag.messages(topics=['/tf', '/tf_static']):
        for stamp, tf in decode_tf_message(m.data):
            if m.topic == '/tf':
                dynamic.append((m.timestamp_ns, stamp, tf))
            else:
                static.append((stamp, tf))
    return dynamic, static


def _check_tree(transforms: Any, prefix: str = '') -> None:
    """Every child's parent exists and odom is the only root; the mounts are the config's."""
    parents = {tf.child: tf.parent for tf in transforms}
    assert set(parents) == {
        prefix + f for f in ('base_link', 'imu_link', 'lidar_front', 'lidar_left')
    }, parents
    roots = set(parents.values()) - set(parents)
    assert roots == {prefix + 'odom'}, roots
    for child in parents:
        frame, seen = child, set()
        while frame in parents:  # chained up to odom, without a loop
            assert frame not in seen
            seen.add(frame)
            frame = parents[frame]
        assert frame == prefix + 'odom'


@pytest.fixture(scope='module')
def y_step_bag(tmp_path_factory) -> Path:
    """``quadfloat sim --scenario y-step --duration 3 --record DIR`` (one process)."""
    d = tmp_path_factory.mktemp('tf')
    return record_sim(d, '--scenario', 'y-step', '--duration', '3')


def test_sim_bag_has_tf_at_the_ground_truths_rate_and_values(y_step_bag):
    from quadfloat_ros.params import load_config

    cfg = load_config(None)
    with open_bag(y_step_bag) as bag:
        info = bag.topics
        assert info['/tf'].msgtype == info['/tf_static'].msgtype == 'tf2_msgs/msg/TFMessage'
        assert info['/tf_static'].offered_qos_profiles[0]['durability'] == 'transient_local'
        dynamic, static = _tf_of(bag)
        truth = [
            (m.timestamp_ns, bag.deserialize(m.data, m.msgtype))
            for m in bag.messages(topics=['/sim/ground_truth'])
        ]
    assert len(static) == 3
    _check_tree([tf for _, _, tf in dynamic] + [tf for _, tf in static])
    # One /tf per ground truth message, at its log time, with its stamp and its pose.
    assert len(dynamic) == len(truth) == 301
    for (log_ns, stamp, tf), (truth_log_ns, odom) in zip(dynamic, truth):
        pose = odom.pose.pose
        assert (log_ns, stamp) == (truth_log_ns, messages.stamp_to_ns(odom.header.stamp))
        assert (tf.parent, tf.child) == ('odom', 'base_link')
        assert tf.translation == (pose.position.x, pose.position.y, pose.position.z)
        assert tf.rotation == (
            pose.orientation.x,
            pose.orientation.y,
            pose.orientation.z,
            pose.orientation.w,
        )
    assert {b - a for a, b in zip([s for _, s, _ in dynamic], [s for _, s, _ in dynamic[1:]])} == {
        10_000_000
    }  # the control rate, as the ground truth
    assert len({tf.translation for _, _, tf in dynamic}) > 250  # the vehicle moves
    mounts = {tf.child: tf for _, tf in static}
    assert mounts['lidar_front'].translation == tuple(cfg.lidar.front_offset_m)
    assert mounts['lidar_left'].translation == tuple(cfg.lidar.left_offset_m)
    assert mounts['imu_link'].translation == (0.0, 0.0, 0.0)
    assert static[0][0] == 0  # written once, at the bag's start


def _odometry(k: int, x: float, y: float, psi: float) -> Any:
    from nav_msgs.msg import Odometry

    msg = Odometry()
    msg.header.stamp = messages.ns_to_stamp(k * 10_000_000)
    msg.header.frame_id, msg.child_frame_id = 'odom', 'base_link'
    msg.pose.pose.position.x, msg.pose.pose.position.y = x, y
    q = quaternion_from_euler(0.0, 0.0, psi)
    o = msg.pose.pose.orientation
    o.x, o.y, o.z, o.w = (float(v) for v in q)
    return msg


def test_frame_prefix_applies_to_every_frame_id(ros, tmp_path):
    rec = _recorder(ros, tmp_path, frame_prefix='qf1/')
    pub = ros.publisher(Odometry, '/rt/sim/ground_truth', graph_qos.STATE)
    ros.wait_for_subscribers('/rt/sim/ground_truth')
    for k in range(5):
        pub.publish(_odometry(k, 0.1 * k, -0.2, 0.3))
    assert ros.spin_until(lambda: rec.stats.counts.get('/tf', 0) == 5), rec.stats.counts
    rec.close()
    assert rec.report()['tf']['source'] == 'ground_truth'
    with open_bag(tmp_path / 'bag') as bag:
        dynamic, static = _tf_of(bag)
    _check_tree([tf for _, _, tf in dynamic] + [tf for _, tf in static], prefix='qf1/')
    assert all(f.startswith('qf1/') for _, _, tf in dynamic for f in (tf.parent, tf.child))
    assert [tf.translation[0] for _, _, tf in dynamic] == [0.1 * k for k in range(5)]


def test_without_ground_truth_tf_is_the_lidar_pose_with_the_imu_attitude(ros, tmp_path):
    from geometry_msgs.msg import PoseWithCovarianceStamped

    rec = _recorder(ros, tmp_path)
    imu = ros.publisher(Imu, '/rt/imu/data', graph_qos.SENSOR_PUB)
    pose = ros.publisher(PoseWithCovarianceStamped, '/rt/lidar/pose', graph_qos.SENSOR_PUB)
    for topic in ('/rt/imu/data', '/rt/lidar/pose'):
        ros.wait_for_subscribers(topic)
    q_imu = quaternion_from_euler(0.02, -0.01, 0.5)
    for k in range(3):
        sample = _imu(k)
        o = sample.orientation
        o.x, o.y, o.z, o.w = (float(v) for v in q_imu)
        imu.publish(sample)
        msg = PoseWithCovarianceStamped()
        msg.header = sample.header
        msg.header.frame_id = 'odom'
        msg.pose.pose.position.x, msg.pose.pose.position.y = 0.5 + k, -0.25
        msg.pose.pose.orientation.w = 1.0  # not the attitude /tf takes
        assert ros.spin_until(lambda k=k: rec.stats.counts.get('/rt/imu/data', 0) == k + 1)
        pose.publish(msg)
        assert ros.spin_until(lambda k=k: rec.stats.counts.get('/tf', 0) == k + 1)
    rec.close()
    assert rec.report()['tf']['source'] == 'estimate'
    with open_bag(tmp_path / 'bag') as bag:
        dynamic, _ = _tf_of(bag)
        stamps = [
            messages.stamp_to_ns(bag.deserialize(m.data, m.msgtype).header.stamp)
            for m in bag.messages(topics=['/rt/lidar/pose'])
        ]
    assert [s for _, s, _ in dynamic] == stamps
    for k, (_, _, tf) in enumerate(dynamic):
        assert tf.translation == (0.5 + k, -0.25, 0.0)  # z: lidar/pose's, 0 (at rest)
        assert tf.rotation == tuple(float(v) for v in q_imu)


def test_topics_without_the_sources_give_no_tf_logged_once(ros, tmp_path, capfd):
    rec = _recorder(ros, tmp_path, topics=['/rt/imu'])
    pub = ros.publisher(Imu, '/rt/imu', RELIABLE)
    ros.wait_for_subscribers('/rt/imu')
    pub.publish(_imu(0))
    assert ros.spin_until(lambda: rec.stats.counts.get('/rt/imu', 0) == 1)
    rec.close()
    with open_bag(tmp_path / 'bag') as bag:
        assert sorted(bag.topics) == ['/rt/imu', '/tf_static']
    err = capfd.readouterr().err
    assert err.count('no /tf in this bag') == 1, err


def test_derived_tf_goes_into_the_bag_only(ros, tmp_path):
    # The live /tf is the graph's (lidar_driver); a second broadcaster of odom ->
    # base_link (here the ground truth) would fight it.
    rec = _recorder(ros, tmp_path / 'a')
    assert not [p for p in rec.publishers if 'tf' in p.topic_name]
    rec.close()


def test_tf_source_none_writes_no_tf_topics(ros, tmp_path):
    rec = _recorder(ros, tmp_path, tf_source='none')
    pub = ros.publisher(Odometry, '/rt/sim/ground_truth', graph_qos.STATE)
    ros.wait_for_subscribers('/rt/sim/ground_truth')
    pub.publish(_odometry(0, 0.0, 0.0, 0.0))
    assert ros.spin_until(lambda: rec.stats.counts.get('/rt/sim/ground_truth', 0) == 1)
    rec.close()
    with open_bag(tmp_path / 'bag') as bag:
        assert sorted(bag.topics) == ['/rt/sim/ground_truth']
