# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""``--help`` of every node: plain text, and the topics and parameters the node really has.

Ground truth: the node itself, built in an isolated context; every topic it publishes or
subscribes and every parameter it declares must be in its help (the help is derived
from the code, so a new topic or parameter cannot be forgotten there).
"""

import importlib
from pathlib import Path
import re

import pytest

from quadfloat_ros.cli.main import main as cli_main
from quadfloat_ros.nodes import NODES

MISSION_EXAMPLE = Path(__file__).resolve().parent.parent / 'config' / 'mission_pipe.yaml'

# Topics and parameters every rclpy node has; not the node's own.
ROS_OWN_TOPICS = {'/rosout', '/parameter_events'}
ROS_OWN_PARAMETERS = {'use_sim_time', 'start_type_description_service'}


def _node_help(name, capsys):
    module = importlib.import_module(NODES[name][0])
    assert module.main([name, '--help']) == 0
    return capsys.readouterr().out


def test_quadfloat_node_help_lists_every_node(capsys):
    with pytest.raises(SystemExit) as done:
        cli_main(['node', '--help'])
    assert done.value.code == 0
    out = capsys.readouterr().out
    for name, (module, _) in NODES.items():
        summary = importlib.import_module(module).__doc__.splitlines()[0]
        assert re.search(rf'^\s+{name}\s', out, re.M), f'{name} not listed:\n{out}'
        # Its one-line summary, in plain text.
        assert summary.split(':', 1)[1].replace('``', '').strip()[:30] in out, name
    assert '`' not in out


@pytest.mark.parametrize('name', list(NODES))
def test_node_help_is_plain_text_with_topics_and_parameters(name, capsys):
    out = _node_help(name, capsys)
    assert out.startswith(f'usage: {name} ')
    assert '`' not in out and ':class:' not in out, out
    assert 'README' not in out, out
    assert 'Topics' in out and 'Parameters' in out, out


def _own_interface(node):
    # A managed node's transition events are rclpy's (lifecycle), not the node's own.
    pubs = {p.topic_name for p in node.publishers} - ROS_OWN_TOPICS
    pubs = {t for t in pubs if not t.endswith('/transition_event')}
    subs = {s.topic_name for s in node.subscriptions} - ROS_OWN_TOPICS
    if node.get_parameter('use_sim_time').value:
        subs.discard('/clock')  # rclpy's time source subscribes it, not the node
    params = set(node._parameters) - ROS_OWN_PARAMETERS
    return pubs, subs, params


def _help_topics(out, direction):
    return {'/' + m.lstrip('/') for m in re.findall(rf'^\s+{direction}\s+(\S+)', out, re.M)}


def _help_parameters(out):
    # '  name = default unit (rules): meaning' or '  name [unit] (required, ...): meaning'
    return set(re.findall(r'^  ([a-z_][\w./]*)(?: = | \[| \()', out, re.M))


@pytest.mark.parametrize(
    'name,params',
    [
        ('plant', {}),
        ('imu_driver', {}),
        ('lidar_driver', {}),
        ('controller', {}),
        ('controller', {'controller.disturbance_feedforward': True}),  # + the estimate
        ('disturbance_estimator', {}),
        ('mixer', {}),
        ('scenario', {}),
        ('scenario', {'name': 'roll-impulse'}),
        ('mission', {'mission_file': str(MISSION_EXAMPLE)}),
        ('teensy_bridge', {}),  # its lifecycle publishers too
    ],
)
def test_help_holds_every_topic_and_parameter_of_the_live_node(name, params, ros, capsys):
    out = _node_help(name, capsys)
    node = ros.node(importlib.import_module(NODES[name][0]).__dict__[NODES[name][1]], params)
    pubs, subs, declared = _own_interface(node)
    assert pubs and pubs <= _help_topics(out, 'publishes'), (pubs, out)
    assert subs <= _help_topics(out, 'subscribes'), (subs, out)
    assert declared and declared <= _help_parameters(out), declared - _help_parameters(out)
    # Message types as ROS names them.
    for pub in node.publishers:
        if pub.topic_name in pubs:
            t = pub.msg_type
            assert f'{t.__module__.split(".")[0]}/msg/{t.__name__}' in out, (t, out)


def test_recorder_help_holds_its_parameters(ros, tmp_path, capsys):
    from quadfloat_ros.nodes.recorder import RecorderNode

    out = _node_help('recorder', capsys)
    node = ros.node(RecorderNode, {'output': str(tmp_path / 'bag')})
    try:
        _, _, declared = _own_interface(node)
        assert declared and declared <= _help_parameters(out), declared - _help_parameters(out)
        assert re.search(r'^\s+subscribes\s', out, re.M), out
    finally:
        node.close()


def test_player_help_holds_its_parameters(ros, tmp_path, capsys):
    from rclpy.serialization import serialize_message
    from std_msgs.msg import String

    from quadfloat_ros.bag import BagWriter
    from quadfloat_ros.nodes.player import PlayerNode

    with BagWriter(tmp_path / 'bag', 'mcap') as w:
        w.add_topic('/chatter', 'std_msgs/msg/String', '')
        w.write('/chatter', 0, serialize_message(String(data='hi')))
    out = _node_help('player', capsys)
    node = ros.node(PlayerNode, {'bag': str(tmp_path / 'bag'), 'delay_s': 60.0})
    try:
        _, _, declared = _own_interface(node)
        assert declared and declared <= _help_parameters(out), declared - _help_parameters(out)
        assert re.search(r'^\s+publishes\s', out, re.M), out
    finally:
        node.close()
