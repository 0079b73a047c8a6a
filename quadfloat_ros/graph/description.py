# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The one description of the node graph: which executables, parameters and remaps.

``quadfloat sim`` (:mod:`quadfloat_ros.graph.launcher`, through ``cli._graph``) and the launch
file ``launch/quadfloat.launch.py`` (``ros2 launch quadfloat_ros quadfloat.launch.py``)
both start what :func:`describe_graph` returns, so they cannot drift apart:

- the nodes, in start order: the recorder (with a bag to record), then ``scenario``,
  ``mixer``, ``controller`` (closed-loop scenarios only), the drivers and the plant
  (unless a bridge or another simulator provides the boundary topics);
- for every node the same parameters, in the same order of precedence: the parameters
  file, then :data:`COMMON_PARAMETERS` (``use_sim_time``), then the node's own values
  (:attr:`NodeLaunch.overrides`: ``plant.mode`` for all, the scenario's name and length,
  the plant's stop time, seed, stats file, the topics it waits for and, with a recorder,
  its /clock at the control rate);
- the namespace, and the remap of the absolute ``/clock`` into it
  (:func:`remappings`), so that two vehicles keep their own sim time.

The launch file's arguments (:data:`LAUNCH_ARGUMENTS`) are the options of ``quadfloat
sim``, with the same defaults; :func:`launch_options` reads them.  This module imports
neither rclpy nor launch.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
import json
from pathlib import Path
from typing import Any

from quadfloat_ros.params.schema import ConfigError, default_config_path, load_config
from quadfloat_ros.sim.scenario import Scenario, build_scenario
from quadfloat_ros.sim.waypoints import load_waypoints_yaml

__all__ = [
    'PACKAGE',
    'GRAPH_NODES',
    'COMMON_PARAMETERS',
    'MODES',
    'NodeLaunch',
    'LIFECYCLE_STARTUP',
    'TRANSITION_GOALS',
    'GraphOptions',
    'Graph',
    'describe_graph',
    'remappings',
    'ros_args',
    'parameter_text',
    'LAUNCH_ARGUMENTS',
    'launch_options',
]

PACKAGE = 'quadfloat_ros'

# Node executables of the graph, in start order (the plant last, so that the rest of the
# graph is subscribed when it publishes its first sample).
GRAPH_NODES = ('scenario', 'mixer', 'controller', 'lidar_driver', 'imu_driver', 'plant')

#: Parameters every node of the graph gets after the parameters file.
COMMON_PARAMETERS: Mapping[str, Any] = {'use_sim_time': True}

MODES = ('lockstep', 'realtime')


@dataclass(frozen=True)
class NodeLaunch:
    """One node to start: its executable name and its own parameter values.

    :ivar overrides: ``{name: value}`` given after the parameters file (``-p``).  A
        string is passed as written (YAML text, as ``-p NAME:=TEXT`` takes it); other
        values are typed.
    :ivar transitions: a managed (lifecycle) node: the transitions to drive once it
        has started, in order (:data:`LIFECYCLE_STARTUP`); ``()``: a plain node.
    """

    name: str
    overrides: dict[str, Any] = field(default_factory=dict)
    transitions: tuple[str, ...] = ()


#: The managed (lifecycle) nodes of the graph and the transitions that bring each up:
#: ``quadfloat sim`` calls them through the node's ``change_state`` service (in one
#: process: directly), the launch file emits them as launch_ros ChangeState events,
#: each once the previous one has reached its goal state (:data:`TRANSITION_GOALS`).
LIFECYCLE_STARTUP: Mapping[str, tuple[str, ...]] = {'teensy_bridge': ('configure', 'activate')}
#: The state each startup transition ends in (lifecycle_msgs' labels).
TRANSITION_GOALS: Mapping[str, str] = {'configure': 'inactive', 'activate': 'active'}


@dataclass(frozen=True)
class GraphOptions:
    """What ``quadfloat sim`` and the launch file let a user choose.

    :ivar scenario: a registered scenario (ignored for the setpoints with ``waypoints``).
    :ivar duration_s: sim seconds to run; ``None`` (or 0): the scenario's own length.
    :ivar mode: ``lockstep`` or ``realtime`` (``plant.mode`` of every node).
    :ivar namespace: of every node, e.g. ``/qf1``; ``''``: none.
    :ivar use_plant: ``False`` leaves the plant out (a bridge provides its topics).
    :ivar params_file: the parameters file; ``None``: the package's default.
    :ivar waypoints: a waypoint YAML file instead of a named scenario.
    :ivar seed: overrides ``plant.seed``.
    :ivar stats: the plant writes its counters (JSON) here.
    :ivar record: record every topic into this new bag directory.
    :ivar bridge: the Teensy's serial device: ``teensy_bridge`` replaces the plant,
        every node runs on the wall clock (no ``/clock``; ``realtime`` only),
        ``supervisor.auto_arm`` is forced off (a user arms: the mixer's ``arm`` service)
        and the battery and IMU calibration pre-arm checks are required.
    :ivar view: serve the graph to Foxglove on this port (the ``view`` node, started
        first; 0: any free port); ``None``: no view.
    """

    scenario: str = 'y-step'
    duration_s: float | None = None
    mode: str = 'lockstep'
    namespace: str = ''
    use_plant: bool = True
    params_file: Path | None = None
    waypoints: Path | None = None
    seed: int | None = None
    stats: Path | None = None
    record: Path | None = None
    bridge: str | None = None
    view: int | None = None


@dataclass(frozen=True)
class Graph:
    """The graph to start: nodes in start order, their shared file and namespace."""

    nodes: tuple[NodeLaunch, ...]
    params_file: Path
    namespace: str
    scenario: Scenario
    duration_s: float

    def node(self, name: str) -> NodeLaunch:
        """The node named ``name``.

        :raises KeyError: not in this graph.
        """
        for n in self.nodes:
            if n.name == name:
                return n
        raise KeyError(f'{name} is not in the graph ({", ".join(n.name for n in self.nodes)})')


def describe_graph(options: GraphOptions) -> Graph:
    """Return the graph that these options start (validating the configuration first).

    :raises ConfigError: a bad parameters file, mode, or a bag that exists already.
    :raises ScenarioError: an unknown scenario or a bad waypoint file.
    """
    if options.mode not in MODES:
        raise ConfigError(f'mode {options.mode!r}: must be one of {", ".join(MODES)}')
    if options.bridge is not None and options.mode != 'realtime':
        raise ConfigError(
            f'bridge {options.bridge}: the vehicle runs in real time, not in {options.mode}'
        )
    params_file = Path(options.params_file or default_config_path()).resolve()
    cfg = load_config(params_file)  # validate before anything starts
    if options.waypoints is not None:
        scenario = load_waypoints_yaml(options.waypoints)
    else:
        scenario = build_scenario(options.scenario, cfg.scenario)
    duration = float(options.duration_s or 0.0)
    overrides: dict[str, dict[str, Any]] = {
        'scenario': {'name': options.scenario, 'duration_s': duration},
        # The plant stops at the scenario's end, so the run ends on exactly that state.
        'plant': {'stop_at_s': float(options.duration_s or scenario.duration_s)},
    }
    if options.waypoints is not None:
        overrides['scenario']['waypoints_file'] = str(Path(options.waypoints).resolve())
    if options.seed is not None:
        overrides['plant']['plant.seed'] = int(options.seed)
    if options.stats is not None:
        overrides['plant']['stats_path'] = str(Path(options.stats).resolve())
    names = [
        n
        for n in GRAPH_NODES
        if not (n == 'plant' and (not options.use_plant or options.bridge is not None))
        and not (n == 'controller' and scenario.is_open_loop)
    ]
    if scenario.is_open_loop and 'mixer' in names:
        # No setpoint then: the scenario's wrench is the reference (supervisor pre-arm).
        overrides.setdefault('mixer', {})['setpoint_from_wrench'] = True
    # Every node reads plant.mode: it sets the lockstep rules and the QoS of each edge.
    for name in names:
        overrides.setdefault(name, {})['plant.mode'] = options.mode
    if options.bridge is not None:
        # The vehicle in place of the plant (last, as the plant): its bridge owns the
        # boundary topics, and with no /clock every node runs on the wall clock.
        names.append('teensy_bridge')
        overrides['teensy_bridge'] = {'teensy.port': str(options.bridge)}
        # A real vehicle is never armed by the host by itself: only the arm service
        # arms it, whatever the parameters file says (the mixer logs it at its start).
        overrides['mixer']['supervisor.auto_arm'] = False
        # And the vehicle's own pre-arm rules apply from the start: no arming before the
        # bridge has reported the battery and the BNO055's calibration.
        overrides['mixer']['supervisor.battery_required'] = True
        overrides['mixer']['supervisor.imu_calibration_required'] = True
        overrides['scenario']['wall_clock'] = True
        for name in names:
            overrides.setdefault(name, {})['use_sim_time'] = False
    if options.view is not None:
        # A light observer (quadfloat_ros.nodes.view): it does not hold the plant back.
        names.insert(0, 'view')
        overrides['view'] = {'view.port': int(options.view)}
    waited = []
    if options.record is not None:
        record = Path(options.record)
        if record.exists():
            raise ConfigError(f'--record {record}: exists already; bags are never overwritten')
        # First, so that it is subscribed before the plant publishes its first sample.
        names.insert(0, 'recorder')
        overrides['recorder'] = {'output': str(record.resolve())}
        # The plant sends its first sample once the recorder reads it: a bag from t = 0.
        waited.append('sim/ground_truth')
        # And the recorder reads it only once it has matched every other node: each
        # one's first message is then recorded live, not from a history that may have
        # rolled over when a match completes late (a loaded machine).
        overrides['recorder']['hold_topics'] = list(waited)
        overrides['recorder']['wait_for_nodes'] = [
            n for n in names if n not in ('recorder', 'view')
        ]
        # The recorder logs each message at the latest /clock: one every tick, so that
        # the bag's log times have the control period's grain.
        overrides['plant']['plant.clock_rate_hz'] = max(
            cfg.plant.clock_rate_hz, cfg.plant.control_rate_hz
        )
    if waited:
        overrides['plant']['wait_for_topics'] = waited
    return Graph(
        nodes=tuple(
            NodeLaunch(n, overrides.get(n, {}), LIFECYCLE_STARTUP.get(n, ())) for n in names
        ),
        params_file=params_file,
        namespace=options.namespace,
        scenario=scenario,
        duration_s=float(options.duration_s or scenario.duration_s),
    )


def remappings(namespace: str) -> list[tuple[str, str]]:
    """The remaps of every node of a graph in ``namespace`` (besides the namespace).

    /clock is absolute: without this, two vehicles would share (and fight over) one sim
    time.
    """
    return [('/clock', f'{namespace}/clock')] if namespace else []


def parameter_text(value: Any) -> str:
    """A parameter value as ``-p NAME:=TEXT`` takes it (YAML; a string as written)."""
    return value if isinstance(value, str) else json.dumps(value)


def ros_args(params_file: Path, namespace: str, overrides: Mapping[str, Any]) -> list[str]:
    """Return the ``--ros-args`` part of a node's command line in the graph."""
    args = ['--ros-args', '--params-file', str(params_file)]
    for key, value in COMMON_PARAMETERS.items():
        args += ['-p', f'{key}:={parameter_text(value)}']
    if namespace:
        args += ['-r', f'__ns:={namespace}']
    for source, target in remappings(namespace):
        args += ['-r', f'{source}:={target}']
    for key, value in overrides.items():
        args += ['-p', f'{key}:={parameter_text(value)}']
    return args


#: The launch file's arguments: ``(name, default, description)``; each is the ``quadfloat
#: sim`` option of the same meaning, with the same default.
LAUNCH_ARGUMENTS: tuple[tuple[str, str, str], ...] = (
    (
        'scenario',
        'y-step',
        'y-step, psi-staircase, hold, roll-impulse, pitch-impulse, '
        'yaw-impulse, roll-prbs, pitch-prbs or yaw-prbs (quadfloat sim '
        '--scenario)',
    ),
    ('duration', '', "sim seconds to run; empty: the scenario's own (--duration)"),
    ('mode', 'lockstep', 'lockstep or realtime: plant.mode of every node (--mode)'),
    ('namespace', '', 'namespace of every node, e.g. /qf1 (--namespace)'),
    (
        'use_plant',
        'true',
        'false: leave the plant out, a bridge provides the boundary topics (--no-plant)',
    ),
    ('params_file', '', "parameters file; empty: the package's config/quadfloat.yaml (--config)"),
    ('waypoints', '', 'YAML waypoint file instead of a named scenario (--waypoints)'),
    ('seed', '', "overrides plant.seed; empty: the file's (--seed)"),
    ('stats', '', 'the plant writes its counters (JSON) here (--stats)'),
    ('record', '', 'record every topic into this new bag directory (--record)'),
    (
        'bridge',
        '',
        "the Teensy's serial device: teensy_bridge replaces the plant, realtime (--bridge)",
    ),
)


def launch_options(values: Mapping[str, str]) -> GraphOptions:
    """Read the launch file's arguments (strings, as launch hands them over).

    :param values: ``{name: text}`` of :data:`LAUNCH_ARGUMENTS` (missing: the default).
    :raises ConfigError: naming the argument that is not what it must be.
    """
    known = {name for name, _, _ in LAUNCH_ARGUMENTS}
    unknown = sorted(set(values) - known)
    if unknown:
        raise ConfigError(
            f'launch argument {unknown[0]!r}: unknown (known: {", ".join(sorted(known))})'
        )
    text = {name: str(values.get(name, default)).strip() for name, default, _ in LAUNCH_ARGUMENTS}

    def number(name: str, kind: type) -> Any | None:
        if not text[name]:
            return None
        try:
            return kind(text[name])
        except ValueError:
            raise ConfigError(
                f'launch argument {name}:={text[name]}: must be '
                f'{"an integer" if kind is int else "a number"}'
            ) from None

    def path(name: str) -> Path | None:
        return Path(text[name]) if text[name] else None

    if text['use_plant'].lower() not in ('true', 'false'):
        raise ConfigError(f'launch argument use_plant:={text["use_plant"]}: must be true or false')
    if text['mode'] not in MODES:
        raise ConfigError(
            f'launch argument mode:={text["mode"]}: must be one of {", ".join(MODES)}'
        )
    duration = number('duration', float)
    if duration is not None and duration < 0:
        raise ConfigError(f'launch argument duration:={text["duration"]}: must be >= 0')
    return GraphOptions(
        scenario=text['scenario'],
        duration_s=duration,
        mode=text['mode'],
        namespace=text['namespace'],
        use_plant=text['use_plant'].lower() == 'true',
        params_file=path('params_file'),
        waypoints=path('waypoints'),
        seed=number('seed', int),
        stats=path('stats'),
        record=path('record'),
        bridge=text['bridge'] or None,
    )
