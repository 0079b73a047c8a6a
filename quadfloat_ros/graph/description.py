# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The one description of the node graph: which executables, parameters and remaps, and the
one table of the options that change it.

``quadfloat sim`` and ``launch/quadfloat.launch.py`` both start what :func:`describe_graph`
returns, and both take their options from :data:`GRAPH_ARGUMENTS`.  Not how the graph is
started (:mod:`quadfloat_ros.graph.launcher`); this module imports neither rclpy nor launch.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
import json
from pathlib import Path
from typing import Any

from quadfloat_ros.mission.file import Mission, load_mission
from quadfloat_ros.params import ConfigError, default_config_path, estimator_runs, load_config
from quadfloat_ros.sim.scenario import SCENARIOS, Scenario, build_scenario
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
    'LOG_LEVELS',
    'GraphArgument',
    'GRAPH_ARGUMENTS',
    'scenario_names',
    'parse_current',
    'parse_waves',
    'RUN_OPTIONS',
    'LAUNCH_ARGUMENTS',
    'launch_options',
    'launch_values',
]

PACKAGE = 'quadfloat_ros'

# Node executables of the graph, in start order (the plant last, so that the rest of the
# graph is subscribed when it publishes its first sample).
GRAPH_NODES = ('scenario', 'mixer', 'controller', 'lidar_driver', 'imu_driver', 'plant')

#: Parameters every node of the graph gets after the parameters file.
COMMON_PARAMETERS: Mapping[str, Any] = {'use_sim_time': True}

MODES = ('lockstep', 'realtime')
#: rcl's ``--log-level`` severities.
LOG_LEVELS = ('debug', 'info', 'warn', 'error', 'fatal')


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
    #: ``--log-level`` of the node (``None``: rcl's default).
    log_level: str | None = None
    #: ``(from, to)`` topic remaps of this node, after the namespace's.
    remaps: tuple[tuple[str, str], ...] = ()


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
    :ivar use_sim_time: of every node; ``None``: true, but false with ``bridge`` (the
        vehicle has no ``/clock``).  Lockstep needs it true.
    :ivar log_level: every node's ``--log-level`` (``debug`` ... ``fatal``); ``None``:
        rcl's default (info).
    :ivar frame_prefix: of every frame id (``frames.prefix``, the recorder's and view's
        ``frame_prefix``); ``None``: the namespace's (``/qf1`` -> ``qf1/``; none: '').
    :ivar current: ``'SPEED,DIRECTION'``: a steady water current (m/s, rad towards),
        the plant's ``environment.current_speed_m_s`` and ``current_direction_rad``;
        ``None``: the parameters file's.
    :ivar waves: ``'RMS[,PERIOD[,DIRECTION]]'``: waves on (``environment.waves_enabled``,
        the pool's modes driven by the hull) with ambient waves of that RMS height (m;
        0: none), central period (s) and direction (rad towards); ``None``: the file's.
    :ivar disturbance_feedforward: the controller's ``disturbance_feedforward`` (the
        ``disturbance_estimator`` node starts with it); ``None``: the parameters file's.
    :ivar mission: a mission file (docs/mission.md): the ``mission`` node in place of
        the scenario and the LiDAR driver, the mission's pipe and current in every
        node's ``environment``, the run ends with the mission (or ``duration_s``).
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
    use_sim_time: bool | None = None
    log_level: str | None = None
    frame_prefix: str | None = None
    current: str | None = None
    waves: str | None = None
    disturbance_feedforward: bool | None = None
    mission: Path | None = None


#: The topic the mission's pose replaces in a mission graph, for these nodes.
MISSION_POSE_REMAP = ('lidar/pose', 'mission/pose')
MISSION_POSE_READERS = ('controller', 'mixer', 'disturbance_estimator')


def parse_current(text: str) -> tuple[float, float]:
    """Read ``--current SPEED,DIRECTION`` (m/s, rad the water flows towards).

    :raises ConfigError: naming the option when it is not two numbers.
    """
    parts = [p.strip() for p in str(text).split(',')]
    try:
        if len(parts) != 2:
            raise ValueError
        speed, direction = float(parts[0]), float(parts[1])
    except ValueError:
        raise ConfigError(
            f'--current {text!r}: must be SPEED,DIRECTION (m/s, rad), e.g. 0.1,1.5708'
        ) from None
    return speed, direction


def parse_waves(text: str) -> dict[str, float | bool]:
    """Read ``--waves RMS[,PERIOD[,DIRECTION]]`` into ``environment.waves_*`` values.

    :raises ConfigError: naming the option when it is not one to three numbers.
    """
    parts = [p.strip() for p in str(text).split(',')]
    try:
        if not 1 <= len(parts) <= 3:
            raise ValueError
        numbers = [float(p) for p in parts]
    except ValueError:
        raise ConfigError(
            f'--waves {text!r}: must be RMS[,PERIOD[,DIRECTION]] (m, s, rad), e.g. 0.002,1.5,0'
        ) from None
    names = ('waves_ambient_amplitude_m', 'waves_ambient_period_s', 'waves_ambient_direction_rad')
    values: dict[str, float | bool] = {'waves_enabled': True}
    values.update(zip(names, numbers))
    return values


@dataclass(frozen=True)
class Graph:
    """The graph to start: nodes in start order, their shared file and namespace."""

    nodes: tuple[NodeLaunch, ...]
    params_file: Path
    namespace: str
    scenario: Scenario
    duration_s: float
    #: The mission a mission graph runs (``GraphOptions.mission``), else None.
    mission: Mission | None = None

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

    - The nodes, in start order: the recorder (with a bag to record), then ``scenario``,
      ``mixer``, ``controller`` (closed-loop scenarios only), the drivers and the plant
      (unless a bridge or another simulator provides the boundary topics).
    - For every node the same parameters, in the same order of precedence: the
      parameters file, then :data:`COMMON_PARAMETERS` (``use_sim_time``), then the
      node's own values (:attr:`NodeLaunch.overrides`: ``plant.mode`` for all, the
      scenario's name and length, the plant's stop time, seed, stats file, the topics it
      waits for and, with a recorder, its /clock at the control rate).
    - The namespace, and the remap of the absolute ``/clock`` into it
      (:func:`remappings`), so that two vehicles keep their own sim time.

    :raises ConfigError: a bad parameters file, mode, or a bag that exists already.
    :raises ScenarioError: an unknown scenario or a bad waypoint file.
    """
    if options.mode not in MODES:
        raise ConfigError(f'mode {options.mode!r}: must be one of {", ".join(MODES)}')
    if options.bridge is not None and options.mode != 'realtime':
        raise ConfigError(
            f'bridge {options.bridge}: the vehicle runs in real time, not in {options.mode}'
        )
    if options.use_sim_time is True and options.bridge is not None:
        raise ConfigError(
            f'use_sim_time true with bridge {options.bridge}: the vehicle publishes no /clock'
        )
    if options.use_sim_time is False and options.mode == 'lockstep':
        raise ConfigError(
            "use_sim_time false in lockstep: the graph's time is the plant's /clock "
            '(use mode realtime)'
        )
    if options.log_level is not None and options.log_level not in LOG_LEVELS:
        raise ConfigError(
            f'log level {options.log_level!r}: must be one of {", ".join(LOG_LEVELS)}'
        )
    params_file = Path(options.params_file or default_config_path()).resolve()
    cfg = load_config(params_file)  # validate before anything starts
    current_overrides: dict[str, float | bool] = {}
    if options.current is not None:
        speed, direction = parse_current(options.current)
        # The schema's checks (ranges) on the values the plant gets.
        cfg.replace('environment', current_speed_m_s=speed, current_direction_rad=direction)
        current_overrides = {
            'environment.current_speed_m_s': speed,
            'environment.current_direction_rad': direction,
        }
    if options.waves is not None:
        waves = parse_waves(options.waves)
        cfg.replace('environment', **waves)  # the schema's checks, naming the key
        current_overrides.update({f'environment.{k}': v for k, v in waves.items()})
    controller_overrides: dict[str, bool] = {}
    if options.disturbance_feedforward is not None:
        ff = bool(options.disturbance_feedforward)
        cfg = cfg.replace('controller', disturbance_feedforward=ff)
        controller_overrides = {'controller.disturbance_feedforward': ff}
    if options.waypoints is not None:
        scenario = load_waypoints_yaml(options.waypoints)
    else:
        scenario = build_scenario(options.scenario, cfg.scenario)
    mission = None
    if options.mission is not None:
        mission = load_mission(options.mission)
        mission.apply_to(cfg)  # the vehicle must fit the pipe (named key otherwise)
    duration = float(options.duration_s or 0.0)
    overrides: dict[str, dict[str, Any]] = {
        'scenario': {'name': options.scenario, 'duration_s': duration},
        # The plant stops at the scenario's end, so the run ends on exactly that state
        # (a mission's at its cap, if any: the mission ends the run).
        'plant': {
            'stop_at_s': duration if mission is not None else duration or scenario.duration_s
        },
    }
    if options.waypoints is not None:
        overrides['scenario']['waypoints_file'] = str(Path(options.waypoints).resolve())
    if options.seed is not None:
        overrides['plant']['plant.seed'] = int(options.seed)
    overrides['plant'].update(current_overrides)
    if options.stats is not None:
        overrides['plant']['stats_path'] = str(Path(options.stats).resolve())
    names = [
        n
        for n in GRAPH_NODES
        if not (n == 'plant' and (not options.use_plant or options.bridge is not None))
        and not (n == 'controller' and scenario.is_open_loop)
    ]
    if 'controller' in names and estimator_runs(cfg.disturbance_estimator, cfg.controller):
        # The estimator only when configured: with it off the graph is as before.
        names.insert(names.index('controller') + 1, 'disturbance_estimator')
        overrides['controller'] = dict(controller_overrides)
        overrides['disturbance_estimator'] = dict(controller_overrides)
    if mission is not None:
        _mission_graph(mission, Path(options.mission or ''), duration, names, overrides)
    elif scenario.is_open_loop and 'mixer' in names:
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
        if 'mission' in names:
            overrides['mission']['wall_clock'] = True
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
        # The graph's mode: the recorder asks for the QoS its publishers offer in it.
        overrides['recorder'] = {'output': str(record.resolve()), 'plant.mode': options.mode}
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
    prefix = frame_prefix_of(options)
    if prefix:
        for name in names:
            key = 'frame_prefix' if name in ('recorder', 'view') else 'frames.prefix'
            overrides.setdefault(name, {})[key] = prefix
    if options.use_sim_time is False:
        for name in names:
            if name != 'plant':  # the plant is the clock: its own timers are steady
                overrides.setdefault(name, {})['use_sim_time'] = False
    return Graph(
        nodes=tuple(
            NodeLaunch(
                n,
                overrides.get(n, {}),
                transitions=LIFECYCLE_STARTUP.get(n, ()),
                log_level=options.log_level,
                remaps=(MISSION_POSE_REMAP,)
                if mission is not None and n in MISSION_POSE_READERS
                else (),
            )
            for n in names
        ),
        params_file=params_file,
        namespace=options.namespace,
        scenario=scenario,
        duration_s=duration if mission is not None else duration or scenario.duration_s,
        mission=mission,
    )


def _mission_graph(
    mission: Mission,
    path: Path,
    duration_s: float,
    names: list[str],
    overrides: dict[str, dict[str, Any]],
) -> None:
    """Make ``names`` a mission graph: ``mission`` in place of ``scenario`` and
    ``lidar_driver``, the mission's environment in every node, the controller waiting
    for the setpoint of each tick."""
    names[names.index('scenario')] = 'mission'
    if 'lidar_driver' in names:
        names.remove('lidar_driver')
    overrides['mission'] = {'mission_file': str(path.resolve()), 'duration_s': duration_s}
    overrides.setdefault('controller', {})['setpoint_every_tick'] = True
    # Every node reads the one configuration: the mission's pipe, faces, start, current
    # and integral frame after the parameters file (Mission.apply_to's, as -p overrides).
    changes = {
        f'{section}.{key}': list(value) if isinstance(value, tuple) else value
        for section, keys in mission.config_changes().items()
        for key, value in keys.items()
    }
    for name in names:
        overrides.setdefault(name, {}).update(changes)


def frame_prefix_of(options: GraphOptions) -> str:
    """The graph's frame prefix: the option, else the namespace's (``/a/qf1`` -> ``a/qf1/``).

    :raises ConfigError: a prefix that is not one (``model.frames.check_prefix``).
    """
    from quadfloat_ros.model.frames import FrameError, check_prefix

    prefix = (
        options.frame_prefix
        if options.frame_prefix is not None
        else ''.join(f'{part}/' for part in options.namespace.split('/') if part)
    )
    try:
        return check_prefix(prefix)
    except FrameError as exc:
        raise ConfigError(str(exc)) from None


def remappings(namespace: str) -> list[tuple[str, str]]:
    """The remaps of every node of a graph in ``namespace`` (besides the namespace).

    /clock is absolute: without this, two vehicles would share (and fight over) one sim
    time.
    """
    return [('/clock', f'{namespace}/clock')] if namespace else []


def parameter_text(value: Any) -> str:
    """A parameter value as ``-p NAME:=TEXT`` takes it (YAML; a string as written)."""
    return value if isinstance(value, str) else json.dumps(value)


def ros_args(
    params_file: Path,
    namespace: str,
    overrides: Mapping[str, Any],
    log_level: str | None = None,
    remaps: Sequence[tuple[str, str]] = (),
) -> list[str]:
    """Return the ``--ros-args`` part of a node's command line in the graph.

    :param remaps: the node's own topic remaps (:attr:`NodeLaunch.remaps`).
    """
    args = ['--ros-args', '--params-file', str(params_file)]
    if log_level is not None:
        args += ['--log-level', log_level]
    for key, value in COMMON_PARAMETERS.items():
        args += ['-p', f'{key}:={parameter_text(value)}']
    if namespace:
        args += ['-r', f'__ns:={namespace}']
    for source, target in [*remappings(namespace), *remaps]:
        args += ['-r', f'{source}:={target}']
    for key, value in overrides.items():
        args += ['-p', f'{key}:={parameter_text(value)}']
    return args


@dataclass(frozen=True)
class GraphArgument:
    """One choice of the graph: a launch argument and the ``quadfloat sim`` option of the
    same meaning, declared once.

    :ivar name: the launch argument (``name:=value``).
    :ivar flag: the ``quadfloat sim`` option.
    :ivar kind: how the value reads: ``text``, ``float``, ``int``, ``path``, ``choice``
        (one of ``choices``), ``bool`` (``true`` / ``false``), ``negated`` (a switch
        whose presence sets the argument to false: ``--no-plant``), ``port`` (an
        optional port: ``--view [PORT]``).
    :ivar default: the launch default, as text; ``''``: not set (the option's default
        is ``None``).
    :ivar help: what it does (the launch argument's description adds the flag).
    :ivar choices: the values a ``choice`` may take.
    :ivar option: the :class:`GraphOptions` field it sets; ``''``: the same as ``name``.
    """

    name: str
    flag: str
    kind: str
    default: str
    help: str
    choices: tuple[str, ...] = ()
    option: str = ''

    @property
    def graph_option(self) -> str:
        """The :class:`GraphOptions` field this argument sets."""
        return self.option or self.name


def scenario_names() -> str:
    """The registered scenarios as a sentence, the closed-loop ones first
    (``'y-step, psi-staircase, ... or yaw-prbs'``)."""
    closed = [n for n in SCENARIOS if not build_scenario(n).is_open_loop]
    names = closed + [n for n in SCENARIOS if n not in closed]
    return ', '.join(names[:-1]) + ' or ' + names[-1]


#: Every option of the graph, once: the launch file declares each ``name`` (with
#: ``default``), ``quadfloat sim`` has each ``flag`` (:func:`quadfloat_ros.cli.options.
#: add_graph_options`), and :func:`launch_options` reads both into the
#: :class:`GraphOptions` field each sets.
GRAPH_ARGUMENTS: tuple[GraphArgument, ...] = (
    GraphArgument('scenario', '--scenario', 'text', 'y-step', scenario_names()),
    GraphArgument(
        'duration',
        '--duration',
        'float',
        '',
        "sim seconds to run; unset: the scenario's",
        option='duration_s',
    ),
    GraphArgument(
        'mode',
        '--mode',
        'choice',
        'lockstep',
        'lockstep: as fast as the graph answers; realtime: paced by the wall clock '
        '(plant.mode of every node)',
        MODES,
    ),
    GraphArgument('namespace', '--namespace', 'text', '', 'namespace of every node, e.g. /qf1'),
    GraphArgument(
        'use_plant',
        '--no-plant',
        'negated',
        'true',
        'leave the plant out (use_plant false): a bridge or another simulator provides '
        'the boundary topics',
    ),
    GraphArgument(
        'params_file', '--config', 'path', '', 'parameters file; unset: config/quadfloat.yaml'
    ),
    GraphArgument(
        'waypoints', '--waypoints', 'path', '', 'YAML waypoint file instead of a scenario'
    ),
    GraphArgument(
        'mission',
        '--mission',
        'path',
        '',
        'a pipe mission file (docs/mission.md): the mission node in place of the scenario '
        'and the LiDAR driver, run until the mission ends (quadfloat mission FILE)',
    ),
    GraphArgument('seed', '--seed', 'int', '', "overrides plant.seed; unset: the file's"),
    GraphArgument('stats', '--stats', 'path', '', 'the plant writes its counters (JSON) here'),
    GraphArgument(
        'record', '--record', 'path', '', 'record every topic into this new bag directory (MCAP)'
    ),
    GraphArgument(
        'bridge',
        '--bridge',
        'text',
        '',
        "the Teensy's serial device (or quadfloat teensy emulate's pty): teensy_bridge "
        'replaces the plant, every node on the wall clock; realtime only (quadfloat sim '
        '--bridge implies --mode realtime)',
    ),
    GraphArgument(
        'view',
        '--view',
        'port',
        '',
        'serve the run to Foxglove on ws://localhost:PORT (the view node; 0: any free '
        'port); unset: no view',
    ),
    GraphArgument(
        'use_sim_time',
        '--use-sim-time',
        'bool',
        '',
        'use_sim_time of every node but the plant; unset: true, false with a bridge '
        '(lockstep needs true)',
    ),
    GraphArgument(
        'frame_prefix',
        '--frame-prefix',
        'text',
        '',
        "prefix of every frame id (frames.prefix), e.g. qf1/; unset: the namespace's "
        '(/qf1: qf1/), none without one',
    ),
    GraphArgument(
        'current',
        '--current',
        'text',
        '',
        'SPEED,DIRECTION: a steady water current in m/s towards DIRECTION rad from odom +x '
        "(the plant's environment.current_speed_m_s, current_direction_rad); unset: the "
        "file's",
    ),
    GraphArgument(
        'waves',
        '--waves',
        'text',
        '',
        "RMS[,PERIOD[,DIRECTION]]: waves on (the pool's sloshing modes driven by the hull) "
        'plus ambient waves of RMS m (0: none), PERIOD s, towards DIRECTION rad '
        "(environment.waves_*); unset: the file's",
    ),
    GraphArgument(
        'disturbance_feedforward',
        '--disturbance-feedforward',
        'bool',
        '',
        "controller.disturbance_feedforward: the disturbance estimator's force fed "
        "forward (its node starts with it); unset: the file's",
    ),
    GraphArgument(
        'log_level',
        '--log-level',
        'choice',
        '',
        "every node's --log-level; unset: info",
        LOG_LEVELS,
    ),
)

#: ``quadfloat sim`` options about how it runs the graph, not what the graph is:
#: ``ros2 launch`` has its own ways (no launch argument).
RUN_OPTIONS = ('--single-process', '--timeout')

#: The launch file's arguments: ``(name, default, description)``.
LAUNCH_ARGUMENTS: tuple[tuple[str, str, str], ...] = tuple(
    (a.name, a.default, f'{a.help} (quadfloat sim {a.flag})') for a in GRAPH_ARGUMENTS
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
    read: dict[str, Any] = {}
    for arg in GRAPH_ARGUMENTS:
        value = text[arg.name]
        if not value:
            read[arg.name] = None
            continue
        said = f'launch argument {arg.name}:={value}'
        if arg.kind in ('float', 'int', 'port'):
            try:
                read[arg.name] = float(value) if arg.kind == 'float' else int(value)
            except ValueError:
                raise ConfigError(
                    f'{said}: must be {"a number" if arg.kind == "float" else "an integer"}'
                ) from None
        elif arg.kind in ('bool', 'negated'):
            if value.lower() not in ('true', 'false'):
                raise ConfigError(f'{said}: must be true or false')
            read[arg.name] = value.lower() == 'true'
        elif arg.kind == 'choice':
            if value not in arg.choices:
                raise ConfigError(f'{said}: must be one of {", ".join(arg.choices)}')
            read[arg.name] = value
        elif arg.kind == 'path':
            read[arg.name] = Path(value)
        else:
            read[arg.name] = value
    duration = read['duration']
    if duration is not None and duration < 0:
        raise ConfigError(f'launch argument duration:={text["duration"]}: must be >= 0')
    if read['view'] is not None and not 0 <= read['view'] <= 65535:
        raise ConfigError(f'launch argument view:={text["view"]}: must be a port, 0 to 65535')
    # An argument left unset (or empty) keeps the field's default.
    return GraphOptions(
        **{
            arg.graph_option: read[arg.name]
            for arg in GRAPH_ARGUMENTS
            if read[arg.name] is not None
        }
    )


def launch_values(options: Mapping[str, Any]) -> dict[str, str]:
    """The ``quadfloat sim`` options parsed by argparse, as launch argument text.

    :param options: ``vars()`` of the parsed options, keyed by each flag's argparse
        destination (``--no-plant``: ``no_plant``).
    :return: ``{name: text}`` for :func:`launch_options` (unset options left out), so
        that both sides are read by the one function.
    """
    values: dict[str, str] = {}
    for arg in GRAPH_ARGUMENTS:
        value = options.get(arg.flag.lstrip('-').replace('-', '_'))
        if arg.kind == 'negated':
            values[arg.name] = 'false' if value else 'true'
        elif value is not None:
            values[arg.name] = str(value).lower() if isinstance(value, bool) else str(value)
    return values
