# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Parameter descriptors carry the schema: real types, ranges, read-only flags.

Read as ``ros2 param describe`` and rqt read them: through the node's
``describe_parameters`` service, called from another node.  YAML's ``1`` for ``1.0`` (and
``[0, 0, 0]`` for a list of doubles) still works, at start and at run time.
"""

import dataclasses
import math
from pathlib import Path
import signal
import subprocess
import sys

import pytest
from rcl_interfaces.msg import ParameterType
from rclpy.parameter import Parameter, parameter_value_to_python
from rclpy.parameter_client import AsyncParameterClient
import yaml

from quadfloat_ros.params import (
    Config,
    ControllerParams,
    section_specs,
)

QUADFLOAT = Path(sys.executable).with_name('quadfloat')
INT64_MAX = 2**63 - 1
TYPE_OF = {
    'float': ParameterType.PARAMETER_DOUBLE,
    'int': ParameterType.PARAMETER_INTEGER,
    'str': ParameterType.PARAMETER_STRING,
    'bool': ParameterType.PARAMETER_BOOL,
    'tuple[float, ...]': ParameterType.PARAMETER_DOUBLE_ARRAY,
}


def _client(ros, node_name: str, timeout_s: float = 30.0) -> AsyncParameterClient:
    client = AsyncParameterClient(ros.probe, node_name)
    assert ros.spin_until(client.services_are_ready, timeout_s), (
        f'{node_name}: parameter services not up within {timeout_s} s'
    )
    return client


def _call(ros, send, timeout_s: float = 30.0):
    """The answer of ``send()``, a parameter service call (sent again if unanswered)."""
    return ros.call(send, timeout_s)


def _describe(ros, client, names):
    return dict(zip(names, _call(ros, lambda: client.describe_parameters(names)).descriptors))


@pytest.fixture
def controller(ros):
    from quadfloat_ros.nodes.controller import ControllerNode

    node = ros.node(ControllerNode)
    return node, _client(ros, '/controller')


def test_describe_parameters_gives_ranges_types_and_read_only(ros, controller):
    _, client = controller
    d = _describe(
        ros,
        client,
        [
            'controller.kp_y',
            'controller.torque_limit_yaw_n_m',
            'plant.seed',
            'lidar.rate_hz',
            'lidar.cone_rays',
            'lidar.front_offset_m',
            'plant.mode',
        ],
    )
    kp = d['controller.kp_y']
    assert kp.type == ParameterType.PARAMETER_DOUBLE and not kp.dynamic_typing
    assert not kp.read_only  # a gain may be changed at run time
    (rng,) = kp.floating_point_range
    assert rng.from_value == 0.0 and rng.to_value == math.inf
    assert '[N m/m]' in kp.description and kp.additional_constraints == '>= 0'
    # An exclusive bound (> 0) is the next double past it: 0 itself is out of range.
    (rng,) = d['controller.torque_limit_yaw_n_m'].floating_point_range
    assert rng.from_value == math.nextafter(0.0, 1.0) and rng.to_value == math.inf
    assert d['controller.torque_limit_yaw_n_m'].additional_constraints == '> 0'
    seed = d['plant.seed']
    assert seed.type == ParameterType.PARAMETER_INTEGER and seed.read_only
    assert (seed.integer_range[0].from_value, seed.integer_range[0].to_value) == (0, INT64_MAX)
    (rng,) = d['lidar.rate_hz'].floating_point_range
    assert (rng.from_value, rng.to_value) == (1.0, 200.0) and d['lidar.rate_hz'].read_only
    (rng,) = d['lidar.cone_rays'].integer_range
    assert (rng.from_value, rng.to_value) == (1, 64)
    offset = d['lidar.front_offset_m']
    assert offset.type == ParameterType.PARAMETER_DOUBLE_ARRAY
    assert offset.additional_constraints == '3 elements' and not offset.floating_point_range
    mode = d['plant.mode']
    assert mode.type == ParameterType.PARAMETER_STRING
    assert mode.additional_constraints == 'lockstep / realtime'


def test_every_schema_parameter_has_its_real_type(ros, controller):
    _, client = controller
    classes = Config.sections()
    fields = {
        f'{s}.{f.name}': f
        for s in ('controller', 'lidar', 'plant')
        for f in dataclasses.fields(classes[s])
    }
    d = _describe(ros, client, list(fields))
    wrong = {
        n: (d[n].type, TYPE_OF[f.type])
        for n, f in fields.items()
        if d[n].type != TYPE_OF[f.type] or d[n].dynamic_typing
    }
    assert not wrong
    # Read-only exactly where the schema says a value cannot change at run time.
    run_time = {
        n
        for n, (_, spec) in {
            f'controller.{k}': v for k, v in section_specs(ControllerParams).items()
        }.items()
        if not spec.read_only
    }
    assert {n for n in fields if not d[n].read_only} == run_time
    assert 'controller.kp_y' in run_time and 'controller.rate_hz' not in run_time


def test_run_time_changes_follow_the_descriptor(ros, controller):
    node, client = controller
    # YAML's 1 for 1.0, as `ros2 param set /controller controller.kp_y 1` sends it.
    (result,) = _call(
        ros, lambda: client.set_parameters([Parameter('controller.kp_y', value=1)])
    ).results
    assert result.successful, result.reason
    assert node.get_parameter('controller.kp_y').type_ == Parameter.Type.DOUBLE
    assert node._ctl.params.kp_y == 1.0
    (result,) = _call(
        ros, lambda: client.set_parameters([Parameter('controller.kp_y', value=-0.5)])
    ).results
    assert not result.successful and 'controller.kp_y' in result.reason
    assert node._ctl.params.kp_y == 1.0
    (result,) = _call(
        ros, lambda: client.set_parameters([Parameter('controller.rate_hz', value=50.0)])
    ).results
    assert not result.successful and 'read-only' in result.reason
    (result,) = _call(
        ros, lambda: client.set_parameters([Parameter('controller.kp_y', value='high')])
    ).results
    assert not result.successful and 'type' in result.reason.lower()


def test_yaml_integers_for_doubles_start_a_node(ros, ros_env, tmp_path):
    # A parameters file as people write it: 1 for 1.0, [0, 0, 6, 0, 0, 0] for doubles.
    doc = {
        '/**': {
            'ros__parameters': {
                'vehicle': {
                    'mass_kg': 1,
                    'damping_linear': [0, 0, 6, 0, 0, 0],
                    'motor_thrust_max_n': 8,
                },
                'plant': {'seed': 3},
            }
        }
    }
    params = tmp_path / 'ints.yaml'
    params.write_text(yaml.safe_dump(doc))
    assert 'mass_kg: 1\n' in params.read_text()
    log = tmp_path / 'mixer.log'
    with open(log, 'w') as out:
        proc = subprocess.Popen(
            [
                str(QUADFLOAT),
                'node',
                'mixer',
                '--ros-args',
                '--params-file',
                str(params),
                '-p',
                'vehicle.arm_lx_m:=1',
            ],
            env=ros_env,
            stdout=out,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
        )
        try:
            client = _client(ros, '/mixer')
            names = ['vehicle.mass_kg', 'vehicle.damping_linear', 'vehicle.arm_lx_m', 'plant.seed']
            values = _call(ros, lambda: client.get_parameters(names)).values
            d = _describe(ros, client, names)
        finally:
            proc.send_signal(signal.SIGINT)
            rc = proc.wait(timeout=30)
    got = {n: parameter_value_to_python(v) for n, v in zip(names, values)}
    assert got['vehicle.mass_kg'] == 1.0 and isinstance(got['vehicle.mass_kg'], float)
    assert list(got['vehicle.damping_linear']) == [0.0, 0.0, 6.0, 0.0, 0.0, 0.0]
    assert got['vehicle.arm_lx_m'] == 1.0 and got['plant.seed'] == 3
    assert [v.type for v in values] == [
        ParameterType.PARAMETER_DOUBLE,
        ParameterType.PARAMETER_DOUBLE_ARRAY,
        ParameterType.PARAMETER_DOUBLE,
        ParameterType.PARAMETER_INTEGER,
    ]
    assert d['vehicle.mass_kg'].type == ParameterType.PARAMETER_DOUBLE
    assert rc == 130, log.read_text()


@pytest.mark.parametrize(
    'name,value,message',
    [
        ('vehicle.mass_kg', 'heavy', "vehicle.mass_kg = 'heavy': must be a number in kg"),
        ('vehicle.mass_kg', 0, 'vehicle.mass_kg = 0.0: must be > 0.0 kg'),
        ('plant.seed', 1.5, 'plant.seed = 1.5: must be an integer'),
        ('plant.seed', -1, 'plant.seed = -1: must be >= 0'),
        ('mixer.saturation_policy', 3, 'mixer.saturation_policy = 3: must be a string'),
        ('vehicle.damping_linear', [1, 2], 'must have 6 elements'),
    ],
)
def test_wrong_type_or_range_at_start_gives_the_schema_message(ros, name, value, message):
    from quadfloat_ros.nodes.mixer import MixerNode
    from quadfloat_ros.params import ConfigError

    with pytest.raises(ConfigError) as info:
        ros.node(MixerNode, {name: value})
    assert message in str(info.value)


def test_recorder_and_player_parameters_are_typed_and_read_only(ros, tmp_path):
    from rclpy.serialization import serialize_message
    from std_msgs.msg import String

    from quadfloat_ros.bag import BagWriter
    from quadfloat_ros.nodes.player import PlayerNode
    from quadfloat_ros.nodes.recorder import RecorderNode

    with BagWriter(tmp_path / 'in', 'mcap') as w:
        w.add_topic('/chatter', 'std_msgs/msg/String', '')
        w.write('/chatter', 0, serialize_message(String(data='hi')))
    # 2 and 1 as YAML writes them for the doubles rate and flush_period_s.
    player = ros.node(PlayerNode, {'bag': str(tmp_path / 'in'), 'delay_s': 60.0, 'rate': 2})
    recorder = ros.node(RecorderNode, {'output': str(tmp_path / 'out'), 'flush_period_s': 1})
    try:
        assert player.rate == 2.0 and isinstance(player.rate, float)
        expected = {
            player: {
                'bag': 'STRING',
                'rate': 'DOUBLE',
                'loop': 'BOOL',
                'topics': 'STRING_ARRAY',
                'remap': 'STRING_ARRAY',
                'clock': 'BOOL',
                'delay_s': 'DOUBLE',
                'start_offset_s': 'DOUBLE',
            },
            recorder: {
                'topics': 'STRING_ARRAY',
                'exclude': 'STRING_ARRAY',
                'output': 'STRING',
                'storage': 'STRING',
                'compression': 'STRING',
                'queue_depth': 'INTEGER',
                'discovery_period_s': 'DOUBLE',
                'flush_period_s': 'DOUBLE',
                'min_free_mb': 'DOUBLE',
                'max_duration_s': 'DOUBLE',
                'summary_path': 'STRING',
            },
        }
        for node, types in expected.items():
            client = _client(ros, node.get_fully_qualified_name())
            d = _describe(ros, client, list(types))
            got = {
                n: (getattr(ParameterType, f'PARAMETER_{t}'), d[n].type) for n, t in types.items()
            }
            assert all(want == have for want, have in got.values()), got
            assert all(
                x.read_only and not x.dynamic_typing and x.description for x in d.values()
            ), d
    finally:
        recorder.close()
