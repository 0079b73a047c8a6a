# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Every node starts with no arguments, on the package's default configuration.

As ``ros2 run quadfloat_ros NAME`` would be run by someone who has never seen a
parameters file: each node of the graph is started as ``quadfloat node NAME`` from a
directory outside the source tree, with nothing else.  Together they must form a
working graph (each one publishes), declare the default file's values and name that
file in their log; a ``--params-file`` and ``-p`` still override the defaults, ``-p``
over the file.
"""

from pathlib import Path
import signal
import subprocess
import sys

from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped, WrenchStamped
import pytest
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Imu, JointState
import yaml

from quadfloat_ros.graph.launcher import GRAPH_NODES
from quadfloat_ros.params import default_config_path, load_yaml_parameters

QUADFLOAT = Path(sys.executable).with_name('quadfloat')
DEFAULTS = load_yaml_parameters(default_config_path())
# Matches every publisher of the graph (reliable, transient local) and gets what was
# published before the probe was matched (the setpoints are sent once, at start).
LATCHED = QoSProfile(
    depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)

# What each node of the graph publishes once the graph runs.
OUTPUT = {
    'scenario': ('setpoint', PoseStamped),
    'controller': ('cmd_wrench', WrenchStamped),
    'mixer': ('motors/thrust_cmd', JointState),
    'lidar_driver': ('lidar/pose', PoseWithCovarianceStamped),
    'imu_driver': ('imu/data', Imu),
    'plant': ('imu/raw', Imu),
}


class NodeProcess:
    """``quadfloat node NAME ARGS`` in a subprocess, its log in a file."""

    def __init__(self, name: str, args: list[str], env: dict[str, str], tmp: Path) -> None:
        self.name = name
        self.log_path = tmp / f'{name}.log'
        self._log = open(self.log_path, 'w')
        # cwd outside the source tree: the default file is found by the package itself.
        self.proc = subprocess.Popen(
            [str(QUADFLOAT), 'node', name, *args],
            cwd=tmp,
            env=env,
            stdout=self._log,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
        )

    def log(self) -> str:
        return self.log_path.read_text()

    def stop(self) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
        try:
            rc = self.proc.wait(timeout=20.0)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            rc = self.proc.wait()
        self._log.close()
        return rc


def _parameters(ros, node_name: str, names: list[str], timeout_s: float = 30.0):
    """``{name: value}`` of a running node, through its get_parameters service."""
    client = AsyncParameterClient(ros.probe, node_name)
    assert ros.spin_until(lambda: client.services_are_ready(), timeout_s), (
        f'{node_name}: parameter services not up within {timeout_s} s'
    )
    answer = ros.call(lambda: client.get_parameters(names), timeout_s)
    from rclpy.parameter import parameter_value_to_python

    return {n: parameter_value_to_python(v) for n, v in zip(names, answer.values)}


def _same(value, default) -> bool:
    if isinstance(default, list):
        return list(value) == pytest.approx(default)
    if isinstance(default, float) or isinstance(value, float):
        return value == pytest.approx(default)
    return value == default


def _sections(node_name: str) -> list[str]:
    from quadfloat_ros.nodes.interface import describe_node, node_class

    info = describe_node(node_name, node_class(node_name))
    # qos_overrides.* are rclpy's (qos_overriding_options), not sections of the file
    names = {p.name.split('.', 1)[0] for p in info.parameters if '.' in p.name}
    return sorted(names - {'qos_overrides'})


@pytest.mark.slow
def test_every_graph_node_starts_without_arguments_and_publishes(ros, ros_env, tmp_path):
    received = {
        name: ros.listen(msg_type, topic, LATCHED) for name, (topic, msg_type) in OUTPUT.items()
    }
    procs = {name: NodeProcess(name, [], ros_env, tmp_path) for name in GRAPH_NODES}
    try:
        # Each publishes: the whole graph runs on the defaults alone.
        assert ros.spin_until(
            lambda: (
                all(received.values()) or any(p.proc.poll() is not None for p in procs.values())
            ),
            90.0,
        )
        dead = {n: p.proc.returncode for n, p in procs.items() if p.proc.poll() is not None}
        assert not dead, f'nodes died: {dead}\n' + '\n'.join(
            f'--- {n}\n{procs[n].log()}' for n in dead
        )
        silent = [n for n, msgs in received.items() if not msgs]
        assert not silent, f'published nothing: {silent}'
        # Each declares the default file's values, for every key of its sections.
        for name in GRAPH_NODES:
            keys = [f'{s}.{k}' for s in _sections(name) for k in DEFAULTS[s]]
            assert keys, name
            values = _parameters(ros, f'/{name}', keys)
            wrong = {
                k: (v, DEFAULTS[k.split('.')[0]][k.split('.', 1)[1]])
                for k, v in values.items()
                if not _same(v, DEFAULTS[k.split('.')[0]][k.split('.', 1)[1]])
            }
            assert not wrong, f'{name}: not the default value: {wrong}'
    finally:
        codes = {name: p.stop() for name, p in procs.items()}
    # Each says which file it loaded; nothing overrode it.
    for p in procs.values():
        assert f'default parameters: {default_config_path()}\n' in p.log(), p.log()
    assert all(rc in (0, 130) for rc in codes.values()), codes


@pytest.mark.slow
def test_params_file_and_p_override_the_defaults(ros, ros_env, tmp_path):
    params = tmp_path / 'mine.yaml'
    params.write_text(
        yaml.safe_dump(
            {
                '/**': {
                    'ros__parameters': {
                        'vehicle': {'mass_kg': 0.9, 'motor_thrust_max_n': 7.5},
                        'mixer': {'saturation_policy': 'scale_all'},
                    }
                }
            }
        )
    )
    node = NodeProcess(
        'mixer',
        [
            '--ros-args',
            '--params-file',
            str(params),
            '-p',
            'vehicle.motor_thrust_max_n:=6.5',
            '-p',
            'plant.mode:=realtime',
        ],
        ros_env,
        tmp_path,
    )
    try:
        values = _parameters(
            ros,
            '/mixer',
            [
                'vehicle.mass_kg',
                'vehicle.motor_thrust_max_n',
                'mixer.saturation_policy',
                'plant.mode',
                'vehicle.arm_lx_m',
                'plant.seed',
            ],
        )
    finally:
        rc = node.stop()
    assert values['vehicle.mass_kg'] == pytest.approx(0.9)  # the params file
    assert values['vehicle.motor_thrust_max_n'] == pytest.approx(6.5)  # -p over the file
    assert values['mixer.saturation_policy'] == 'scale_all'
    assert values['plant.mode'] == 'realtime'
    # What neither sets keeps the default file's value.
    assert values['vehicle.arm_lx_m'] == pytest.approx(DEFAULTS['vehicle']['arm_lx_m'])
    assert values['plant.seed'] == DEFAULTS['plant']['seed']
    log = node.log()
    assert rc in (0, 130), log
    assert (
        f'default parameters: {default_config_path()}; set otherwise: '
        f'vehicle.mass_kg, vehicle.motor_thrust_max_n, mixer.saturation_policy, '
        f'plant.mode'
    ) in log, log


def test_no_arguments_in_process_take_the_default_file(ros):
    # The same for a node built in code with no parameters at all.
    from quadfloat_ros.nodes.controller import ControllerNode

    node = ros.add(ControllerNode(context=ros.context))
    for section in ('controller', 'lidar', 'plant'):
        for key, default in DEFAULTS[section].items():
            value = node.get_parameter(f'{section}.{key}').value
            assert _same(value, default), (f'{section}.{key}', value, default)


def test_the_installed_default_file_comes_first(tmp_path, monkeypatch):
    # A prefix as colcon installs it: the ament index marker and share/<pkg>/config.
    prefix = tmp_path / 'install'
    marker = prefix / 'share' / 'ament_index' / 'resource_index' / 'packages'
    marker.mkdir(parents=True)
    (marker / 'quadfloat_ros').write_text('')
    source = Path(__file__).resolve().parent.parent / 'config' / 'quadfloat.yaml'
    monkeypatch.delenv('AMENT_PREFIX_PATH', raising=False)
    assert default_config_path() == source  # this pip stack: no ament index entry
    monkeypatch.setenv('AMENT_PREFIX_PATH', str(prefix))
    assert default_config_path() == source  # indexed, but no installed file
    installed = prefix / 'share' / 'quadfloat_ros' / 'config' / 'quadfloat.yaml'
    installed.parent.mkdir(parents=True)
    installed.write_text(source.read_text())
    assert default_config_path() == installed
