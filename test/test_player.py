# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The player node at topic level: values, timing, rate, clock, filters, QoS, bad input.

Ground truths: bags written here with known messages and log times; a probe checks
what the player publishes (decoded values, arrival times against the log times,
the publishers' QoS) and the command line's answer to every kind of bad bag.
"""

from __future__ import annotations

import itertools
from pathlib import Path
import time
from typing import Any

from geometry_msgs.msg import PoseStamped
import pytest
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from rosprobe import RosHarness
from sensor_msgs.msg import Imu
from test_replay import humble_range_bag, write_bag

from quadfloat_ros.bag import make_qos_yaml
from quadfloat_ros.cli.main import main as cli_main
from quadfloat_ros.model.geometry import quaternion_from_euler
from quadfloat_ros.nodes.player import PlayerNode, playback_qos
from quadfloat_ros.params import ConfigError
from quadfloat_ros.ros import messages

N = 20
SPACING_NS = 50_000_000
T0_NS = 1_700_000_000_000_000_000  # a wall-clock bag: log times since the epoch
BE = make_qos_yaml(reliability='best_effort', depth=5)
LATCHED = make_qos_yaml(durability='transient_local', depth=1)


def _imu(k: int) -> Imu:
    return messages.imu_msg(
        k * 10_000_000,
        'imu_link',
        quaternion_from_euler(0.0, 0.0, 0.1 * k),
        (k, 0.0, 0.0),
        (0.0, 0.0, 9.81),
        (0.0,) * 3,
        (0.0,) * 3,
        (0.0,) * 3,
    )


@pytest.fixture
def bag(tmp_path: Path) -> Path:
    path = tmp_path / 'in'
    write_bag(
        path,
        [
            (
                '/p/imu',
                'sensor_msgs/msg/Imu',
                BE,
                [(T0_NS + k * SPACING_NS, _imu(k)) for k in range(N)],
            ),
            (
                '/p/latched',
                'geometry_msgs/msg/PoseStamped',
                LATCHED,
                [(T0_NS, messages.setpoint_msg(0, 0.5, 0.25, 0.0))],
            ),
            (
                '/clock',
                'rosgraph_msgs/msg/Clock',
                make_qos_yaml(),
                [(T0_NS + k * SPACING_NS, messages.clock_msg(k)) for k in range(N)],
            ),
        ],
    )
    return path


def _player(ros: RosHarness, bag: Path, **params: Any) -> PlayerNode:
    overrides = [Parameter('bag', value=str(bag)), Parameter('delay_s', value=0.5)]
    overrides += [Parameter(k, value=v) for k, v in params.items()]
    return ros.add(PlayerNode(context=ros.context, parameter_overrides=overrides))


def _timed(
    ros: RosHarness, msg_type: type, topic: str, qos: QoSProfile
) -> list[tuple[float, Any]]:
    out: list[tuple[float, Any]] = []
    ros.probe.create_subscription(
        msg_type, topic, lambda m: out.append((time.monotonic(), m)), qos
    )
    return out


BEST_EFFORT = QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT)
RELIABLE = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)


def test_plays_values_with_the_recorded_timing_scaled_by_rate(ros, bag):
    imu = _timed(ros, Imu, '/p/imu', BEST_EFFORT)
    player = _player(ros, bag, rate=2.0, topics=['/p/imu'])
    assert ros.spin_until(lambda: player.finished.done(), 20.0)
    assert player.finished.result() == 0
    assert ros.spin_until(lambda: len(imu) == N, 5.0), len(imu)
    for k, (_, msg) in enumerate(imu):
        assert messages.stamp_to_ns(msg.header.stamp) == k * 10_000_000
        assert msg.angular_velocity.x == k
    # Log times 50 ms apart, played twice as fast: 19 * 25 ms from first to last.
    span = imu[-1][0] - imu[0][0]
    assert 0.40 < span < 0.75, span
    gaps = [b[0] - a[0] for a, b in itertools.pairwise(imu)]
    assert sorted(gaps)[len(gaps) // 2] == pytest.approx(0.025, abs=0.012)


def test_qos_per_topic_comes_from_the_bag(ros, bag):
    player = _player(ros, bag, topics=['/p/imu', '/p/latched'], rate=5.0)
    assert ros.spin_until(lambda: player.finished.done(), 20.0)
    imu = ros.probe.get_publishers_info_by_topic('/p/imu')[0].qos_profile
    latched = ros.probe.get_publishers_info_by_topic('/p/latched')[0].qos_profile
    assert imu.reliability == ReliabilityPolicy.BEST_EFFORT
    assert latched.durability == DurabilityPolicy.TRANSIENT_LOCAL
    # A subscriber that comes after playback still gets the latched message.
    late = ros.listen(
        PoseStamped, '/p/latched', QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    )
    assert ros.spin_until(lambda: len(late) == 1, 5.0)
    assert late[0].pose.position.x == 0.5
    assert playback_qos([]).reliability == ReliabilityPolicy.RELIABLE


def test_clock_from_bag_time_filter_and_remap(ros, bag):
    clock = _timed(ros, Clock, '/clock', RELIABLE)
    moved = _timed(ros, Imu, '/q/imu', BEST_EFFORT)
    original = _timed(ros, Imu, '/p/imu', BEST_EFFORT)
    player = _player(
        ros, bag, rate=4.0, clock=True, topics=['/p/imu', '/clock'], remap=['/p/imu:=/q/imu']
    )
    assert player.topic_map == {'/p/imu': '/q/imu'}  # the recorded /clock is not played
    assert ros.spin_until(lambda: player.finished.done(), 20.0)
    assert ros.spin_until(lambda: len(moved) == N and len(clock) == N, 5.0)
    assert not original
    # /clock carries the bag's time, one tick before each message that advances it.
    assert [messages.stamp_to_ns(m.clock) for _, m in clock] == [
        T0_NS + k * SPACING_NS for k in range(N)
    ]


def test_loop_starts_again(ros, bag):
    imu = _timed(ros, Imu, '/p/imu', BEST_EFFORT)
    player = _player(ros, bag, rate=20.0, loop=True, topics=['/p/imu'])
    assert ros.spin_until(lambda: len(imu) >= 2 * N + 1, 20.0)
    assert not player.finished.done() and player.passes >= 2
    stamps = [messages.stamp_to_ns(m.header.stamp) for _, m in imu[: 2 * N]]
    assert stamps[:N] == stamps[N:]
    player.close()


def test_type_not_installed_and_foreign_definition_are_skipped_by_name(ros, tmp_path, bag):
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    custom = tmp_path / 'custom'
    ts = get_typestore(Stores.ROS2_KILTED)
    ts.register(get_types_from_msg('float64 level', 'quadfloat_test_msgs/msg/Level'))
    level = ts.types['quadfloat_test_msgs/msg/Level']
    write_bag(
        custom,
        [
            (
                '/c/level',
                'quadfloat_test_msgs/msg/Level',
                '',
                [(T0_NS, ts.serialize_cdr(level(level=1.5), 'quadfloat_test_msgs/msg/Level'))],
            ),
            ('/c/imu', 'sensor_msgs/msg/Imu', BE, [(T0_NS, _imu(3))]),
        ],
        typestore=ts,
    )
    imu = ros.listen(Imu, '/c/imu', BEST_EFFORT)
    player = _player(ros, custom)
    assert 'not installed' in player.skipped['/c/level']
    assert ros.spin_until(lambda: player.finished.done() and len(imu) == 1, 20.0)
    humble = humble_range_bag(tmp_path / 'humble')
    player2 = _player(ros, humble)
    assert 'another definition' in player2.skipped['/h/range']
    assert list(player2.topic_map) == ['/h/imu']
    assert ros.spin_until(lambda: player2.finished.done(), 20.0)


def test_missing_topic_and_bad_parameters_name_themselves(ros, bag):
    with pytest.raises(ConfigError, match="'/nope'"):
        _player(ros, bag, topics=['/nope'])
    with pytest.raises(ConfigError, match='rate'):
        _player(ros, bag, rate=0.0)
    with pytest.raises(ConfigError, match='remap'):
        _player(ros, bag, remap=['/p/imu'])


def _cli(capsys: Any, *args: str) -> tuple[int, list[str]]:
    code = cli_main(list(args))
    err = capsys.readouterr().err
    assert 'Traceback' not in err
    return code, [line for line in err.splitlines() if line.strip()]


def test_cli_bad_bags_exit_2_with_one_line(capsys, tmp_path):
    (tmp_path / 'ros1.bag').write_bytes(b'#ROSBAG V2.0\n' + bytes(200))
    (tmp_path / 'junk').mkdir()
    (tmp_path / 'junk' / 'junk_0.mcap').write_bytes(b'\x89MCAP0\r\n' + b'\x00garbage' * 20)
    (tmp_path / 'random').mkdir()
    (tmp_path / 'random' / 'notes.txt').write_text('not a bag')
    cases = [
        (tmp_path / 'missing', 'does not exist'),
        (tmp_path / 'ros1.bag', 'ROS 1'),
        (tmp_path / 'random', 'not'),
        (tmp_path / 'junk', str(tmp_path / 'junk')),
    ]
    for path, text in cases:
        code, lines = _cli(capsys, 'bag', 'play', str(path))
        errors = [line for line in lines if 'error:' in line]
        assert code == 2 and len(errors) == 1 and text in errors[0], (path, lines)
