# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""``launch/quadfloat.launch.py`` starts the graph ``quadfloat sim`` starts.

``launch`` and ``launch_ros`` are not installable here, so the launch file runs against
stand-ins (``launch_stubs``) that record its ``Node`` actions.  What ``quadfloat sim``
starts is captured at its supervisor (the command line of each process).  Both are
brought to one form, what a node process finally gets (executable, namespace, remaps,
parameters files, parameter values as rcl reads them), and must be equal, for each set
of options.
"""

import argparse
import dataclasses
from pathlib import Path
from typing import Any

from launch_stubs import (
    configure_failure_ends_the_launch,
    declared_arguments,
    launch_actions,
    launch_nodes,
    lifecycle_startup,
)
import pytest
import yaml

from quadfloat_ros.cli import main as cli
from quadfloat_ros.graph import launcher
from quadfloat_ros.graph.description import (
    GRAPH_ARGUMENTS,
    RUN_OPTIONS,
    GraphOptions,
    launch_options,
    launch_values,
)
from quadfloat_ros.nodes import NODES
from quadfloat_ros.params import ConfigError, default_config_path

LAUNCH_FILE = Path(__file__).resolve().parent.parent / 'launch' / 'quadfloat.launch.py'
Started = tuple[str, str, tuple[tuple[str, str], ...], tuple[str, ...], dict[str, Any]]


def _from_command(argv: list[str]) -> Started:
    """What a ``quadfloat sim`` child gets from its command line."""
    assert argv[1:3] == ['-m', argv[2]] and argv[2].startswith('quadfloat_ros.nodes.'), argv
    executable = argv[2].rsplit('.', 1)[1]
    rest = argv[argv.index('--ros-args') + 1 :]
    namespace, remaps, files, params = '', [], [], {}
    for flag, value in zip(rest[0::2], rest[1::2]):
        if flag == '--params-file':
            files.append(value)
        elif flag == '-p':
            key, text = value.split(':=', 1)
            params[key] = yaml.safe_load(text)  # as rcl reads -p NAME:=YAML
        elif flag == '--log-level':
            params['--log-level'] = value  # not a parameter: kept beside them to compare
        elif flag == '-r' and value.startswith('__ns:='):
            namespace = value.split(':=', 1)[1]
        elif flag == '-r':
            remaps.append(tuple(value.split(':=', 1)))
        else:
            raise AssertionError(f'unexpected {flag} {value} in {argv}')
    return executable, namespace, tuple(remaps), tuple(files), params


def _launch_value(value: Any) -> Any:
    # launch_ros evaluates a string in a parameter dict by YAML rules, element-wise in a list.
    if isinstance(value, str):
        return yaml.safe_load(value)
    if isinstance(value, (list, tuple)):
        return [_launch_value(v) for v in value]
    return value


def _from_launch(node: Any) -> Started:
    """What a launched node gets from its Node action."""
    assert node.package == 'quadfloat_ros', node.package
    files, params = [], {}
    for source in node.parameters:
        if isinstance(source, dict):  # launch_ros writes it to a parameters file, in order
            params.update({k: _launch_value(v) for k, v in source.items()})
        else:
            files.append(str(source))
    ros_arguments = list(node.ros_arguments or [])
    if ros_arguments:
        assert ros_arguments[0] == '--log-level' and len(ros_arguments) == 2, ros_arguments
        params['--log-level'] = ros_arguments[1]
    exits = node.kwargs.get('on_exit') or []
    assert any(
        type(a).__name__ == 'EmitEvent' and type(a.event).__name__ == 'Shutdown' for a in exits
    ), f'{node.executable}: its exit does not end the launch'
    return (
        node.executable,
        node.namespace or '',
        tuple(tuple(r) for r in node.remappings),
        tuple(files),
        params,
    )


def _sim_processes(argv: list[str], monkeypatch, driven=None) -> list[Started]:
    """The processes ``quadfloat sim ARGV`` starts, captured at its supervisor (and in
    ``driven`` the lifecycle transitions it drives, per node)."""
    started: list[list[str]] = []

    def drive(nodes, namespace, **kwargs):
        if driven is not None:
            driven.extend((n.name, n.transitions) for n in nodes)
        return True

    monkeypatch.setattr(launcher, 'drive_lifecycle', drive)
    monkeypatch.setattr(
        launcher.Supervisor,
        'start',
        lambda self, name, command, env=None: started.append(list(command)),
    )
    monkeypatch.setattr(launcher.Supervisor, 'wait', lambda self, finisher, timeout_s=None: 0)

    def recorded(nodes, config, namespace, timeout_s, log=None):
        # launcher.run_recorded_processes: the recorder, then the rest, same command lines.
        for n in nodes:
            started.append(
                launcher.node_command(n.name)
                + launcher.ros_args(config, namespace, n.overrides, n.log_level)
            )
        return 0

    monkeypatch.setattr(launcher, 'run_recorded_processes', recorded)
    assert cli.main(['sim', *argv]) == 0
    return [_from_command(c) for c in started]


def _waypoints(tmp_path: Path) -> Path:
    path = tmp_path / 'square.yaml'
    path.write_text(
        'duration_s: 8\ninterpolation: hold\nwaypoints:\n'
        '  - {t_s: 0, x_m: 0, y_m: 0, psi_rad: 0}\n'
        '  - {t_s: 2, x_m: 0.05, y_m: 0, psi_rad: 0}\n'
    )
    return path


def _params_file(tmp_path: Path) -> Path:
    doc = yaml.safe_load(default_config_path().read_text())
    doc['/**']['ros__parameters']['plant']['seed'] = 5
    path = tmp_path / 'mine.yaml'
    path.write_text(yaml.safe_dump(doc))
    return path


# (quadfloat sim options, the same as launch arguments); {tmp} is the test's directory.
CASES = {
    'defaults': ([], {}),
    'namespace-realtime': (
        [
            '--scenario',
            'psi-staircase',
            '--duration',
            '12.5',
            '--mode',
            'realtime',
            '--namespace',
            '/qf1',
            '--seed',
            '7',
        ],
        {
            'scenario': 'psi-staircase',
            'duration': '12.5',
            'mode': 'realtime',
            'namespace': '/qf1',
            'seed': '7',
        },
    ),
    'open-loop-no-plant-params-file': (
        [
            '--scenario',
            'roll-impulse',
            '--no-plant',
            '--config',
            '{tmp}/mine.yaml',
            '--stats',
            '{tmp}/stats.json',
        ],
        {
            'scenario': 'roll-impulse',
            'use_plant': 'false',
            'params_file': '{tmp}/mine.yaml',
            'stats': '{tmp}/stats.json',
        },
    ),
    'waypoints-record': (
        ['--waypoints', '{tmp}/square.yaml', '--record', '{tmp}/bag', '--duration', '3'],
        {'waypoints': '{tmp}/square.yaml', 'record': '{tmp}/bag', 'duration': '3'},
    ),
    'view-log-level-realtime-wall-clock': (
        ['--view', '0', '--log-level', 'warn', '--mode', 'realtime', '--use-sim-time', 'false'],
        {'view': '0', 'log_level': 'warn', 'mode': 'realtime', 'use_sim_time': 'false'},
    ),
    'bridge': (
        ['--bridge', '/dev/ttyACM0'],
        {'bridge': '/dev/ttyACM0', 'mode': 'realtime'},
    ),
    'current-feedforward': (
        ['--current', '0.1,1.5708', '--disturbance-feedforward', 'true'],
        {'current': '0.1,1.5708', 'disturbance_feedforward': 'true'},
    ),
}


@pytest.mark.parametrize('case', list(CASES))
def test_launch_file_starts_what_quadfloat_sim_starts(case, tmp_path, monkeypatch):
    _waypoints(tmp_path)
    _params_file(tmp_path)
    sim_argv, launch_args = CASES[case]
    sim_argv = [a.replace('{tmp}', str(tmp_path)) for a in sim_argv]
    launch_args = {k: v.replace('{tmp}', str(tmp_path)) for k, v in launch_args.items()}
    launched = [_from_launch(n) for n in launch_nodes(LAUNCH_FILE, launch_args)]
    started = _sim_processes(sim_argv, monkeypatch)
    assert launched == started
    # Known answers, so that agreement is not agreement on nothing.
    names = [s[0] for s in started]
    assert set(names) <= set(NODES) and 'scenario' in names and 'mixer' in names
    wall_clock = case in ('view-log-level-realtime-wall-clock', 'bridge')
    assert all(s[4]['use_sim_time'] is not wall_clock for s in started if s[0] != 'plant')
    assert ('plant' in names) == ('--no-plant' not in sim_argv and case != 'bridge')
    assert ('teensy_bridge' in names) == (case == 'bridge')
    assert ('view' in names) == (case == 'view-log-level-realtime-wall-clock')
    assert all(
        (s[4].get('--log-level') == 'warn') == (case == 'view-log-level-realtime-wall-clock')
        for s in started
    )
    assert ('controller' in names) == (case != 'open-loop-no-plant-params-file')
    assert ('recorder' in names) == (case == 'waypoints-record')
    # The estimator only when the feed-forward (or the estimator) is configured.
    assert ('disturbance_estimator' in names) == (case == 'current-feedforward')
    if case == 'current-feedforward':
        controller = next(s for s in started if s[0] == 'controller')
        assert controller[4]['controller.disturbance_feedforward'] is True
        assert names.index('disturbance_estimator') == names.index('controller') + 1
    if case == 'namespace-realtime':
        assert all(s[1] == '/qf1' and s[2] == (('/clock', '/qf1/clock'),) for s in started)
        assert all(s[4]['plant.mode'] == 'realtime' for s in started)
        plant = next(s for s in started if s[0] == 'plant')
        assert plant[4]['plant.seed'] == 7 and plant[4]['stop_at_s'] == 12.5
    if case == 'waypoints-record':
        plant = next(s for s in started if s[0] == 'plant')
        assert plant[4]['wait_for_topics'] == ['sim/ground_truth']
        assert names[0] == 'recorder'
    files = {s[3] for s in started}
    expected = (
        str(tmp_path / 'mine.yaml')
        if 'params_file' in launch_args
        else str(default_config_path().resolve())
    )
    assert files == {(expected,)}


def _one_sided(parser: argparse.ArgumentParser, declared: dict[str, str]) -> list[str]:
    """Options of ``quadfloat sim`` without a launch argument, and the other way round."""
    flags = {a.option_strings[0] for a in parser._actions if a.option_strings} - {'-h'}
    table = {a.flag: a.name for a in GRAPH_ARGUMENTS}
    problems = [f'{f}: no launch argument' for f in sorted(flags - set(table) - set(RUN_OPTIONS))]
    problems += [f'{table[f]}:=: no quadfloat sim option' for f in sorted(set(table) - flags)]
    problems += [
        f'{n}:=: not in GRAPH_ARGUMENTS' for n in sorted(set(declared) - set(table.values()))
    ]
    problems += [f'{n}:=: not declared' for n in sorted(set(table.values()) - set(declared))]
    return problems


def _sim_parser() -> argparse.ArgumentParser:
    sub = next(a for a in cli.build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    return sub.choices['sim']


def test_every_graph_option_is_a_launch_argument_and_back_with_its_default():
    declared = declared_arguments(LAUNCH_FILE)
    parser = _sim_parser()
    assert _one_sided(parser, declared) == []
    # The check sees an option on one side only (a new flag, an argument dropped).
    extra = _sim_parser()
    extra.add_argument('--wind', type=float)
    assert _one_sided(extra, declared) == ['--wind: no launch argument']
    assert _one_sided(parser, {k: v for k, v in declared.items() if k != 'view'}) == [
        'view:=: not declared'
    ]
    # Known answers: the view, clock, logging, bridge and recording keys among them.
    assert {'view', 'use_sim_time', 'log_level', 'bridge', 'record'} <= set(declared)
    assert set(RUN_OPTIONS) == {'--single-process', '--timeout'}
    # Same defaults: quadfloat sim's parsed defaults read as the launch's defaults.
    sim = cli.build_parser().parse_args(['sim'])
    assert launch_options(launch_values(vars(sim))) == launch_options(declared)
    assert launch_options(declared) == launch_options({})
    assert declared['scenario'] == sim.scenario == 'y-step'
    assert declared['mode'] == sim.mode == 'lockstep'
    assert declared['use_plant'] == 'true' and sim.no_plant is False


def test_every_graph_options_field_is_set_by_one_row_of_the_table():
    fields = [f.name for f in dataclasses.fields(GraphOptions)]
    set_by = [a.graph_option for a in GRAPH_ARGUMENTS]
    assert sorted(set_by) == sorted(fields)
    assert next(a for a in GRAPH_ARGUMENTS if a.name == 'duration').graph_option == 'duration_s'


# A value of each kind, as the launch argument's text and as quadfloat sim's option.
SAMPLE_VALUES = {
    'text': ('/qf2', ['/qf2']),
    'float': ('7.5', ['7.5']),
    'int': ('11', ['11']),
    'path': ('runs/x', ['runs/x']),
    'bool': ('true', ['true']),
    'negated': ('false', []),
    'port': ('9001', ['9001']),
}


@pytest.mark.parametrize('arg', GRAPH_ARGUMENTS, ids=lambda a: a.name)
def test_each_row_means_the_same_as_option_and_as_launch_argument(arg):
    """For every row of the table: ``quadfloat sim FLAG VALUE`` and ``NAME:=VALUE`` set the
    same GraphOptions field to the same value, and a value other than the default."""
    text, sim_values = (
        (arg.choices[-1], [arg.choices[-1]]) if arg.choices else SAMPLE_VALUES[arg.kind]
    )
    sim = cli.build_parser().parse_args(['sim', arg.flag, *sim_values])
    from_sim = launch_options(launch_values(vars(sim)))
    from_launch = launch_options({arg.name: text})
    assert from_sim == from_launch
    assert getattr(from_launch, arg.graph_option) != getattr(GraphOptions(), arg.graph_option)


@pytest.mark.parametrize(
    'arguments,named',
    [
        ({'mode': 'fast'}, 'mode:=fast'),
        ({'use_plant': 'maybe'}, 'use_plant:=maybe'),
        ({'duration': 'long'}, 'duration:=long'),
        ({'seed': '1.5'}, 'seed:=1.5'),
        ({'view': 'yes'}, 'view:=yes'),
        ({'log_level': 'loud'}, 'log_level:=loud'),
        ({'use_sim_time': 'false'}, 'use_sim_time false in lockstep'),
    ],
)
def test_bad_launch_argument_is_named(arguments, named):
    with pytest.raises(ConfigError, match=named):
        launch_nodes(LAUNCH_FILE, arguments)


def test_stubs_leave_no_launch_module_behind():
    import sys

    launch_nodes(LAUNCH_FILE, {})
    assert 'launch' not in sys.modules and 'launch_ros.actions' not in sys.modules


def test_with_a_bridge_both_drive_a_managed_bridge_and_never_auto_arm(tmp_path, monkeypatch):
    """``bridge:=`` and ``--bridge`` start the same graph; the bridge is a LifecycleNode
    the launch drives configure, then activate once inactive (and a failed configure
    ends the launch), the transitions quadfloat sim drives through its services; the
    mixer's auto-arm is off both ways."""
    from lifecycle_msgs.msg import Transition

    device = str(tmp_path / 'ttyACM0')
    actions = launch_actions(LAUNCH_FILE, {'bridge': device, 'mode': 'realtime'})
    nodes = [a for a in actions if hasattr(a, 'executable')]
    driven: list = []
    started = _sim_processes(['--bridge', device], monkeypatch, driven)
    assert [_from_launch(n) for n in nodes] == started
    bridge = next(n for n in nodes if n.executable == 'teensy_bridge')
    assert type(bridge).__name__ == 'LifecycleNode' and bridge.name == 'teensy_bridge'
    assert sorted(lifecycle_startup(actions, bridge), key=str) == sorted(
        [(None, Transition.TRANSITION_CONFIGURE), ('inactive', Transition.TRANSITION_ACTIVATE)],
        key=str,
    )
    assert configure_failure_ends_the_launch(actions, bridge)
    assert driven == [('teensy_bridge', ('configure', 'activate'))]
    assert all(type(n).__name__ == 'Node' for n in nodes if n is not bridge)
    mixer = next(s for s in started if s[0] == 'mixer')
    assert mixer[4]['supervisor.auto_arm'] is False
    assert next(s for s in started if s[0] == 'teensy_bridge')[4]['teensy.port'] == device
