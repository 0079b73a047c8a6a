# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The ``quadfloat`` command line: one entry point for every job of the stack."""

from __future__ import annotations

import argparse
import os
from pathlib import Path
import sys


def _cmd_check_config(args: argparse.Namespace) -> int:
    from quadfloat_ros.params import load_config

    cfg = load_config(args.config)
    v = cfg.vehicle
    print(f'{args.config or "default configuration"}: valid')
    print(
        f'  mass {v.mass_kg} kg, displaced volume {v.displaced_volume * 1e6:.1f} cm^3, '
        f'hover thrust {v.hover_thrust_n:.3f} N'
    )
    return 0


def _cmd_paper(args: argparse.Namespace) -> int:
    from quadfloat_ros.cli.paper import run_paper
    from quadfloat_ros.ros.domains import MAX_DOMAIN_ID, claim_domain

    # A batch job on a domain of its own: a simulation or a bag played on the same
    # domain would share its topics (the plant stops on a second /clock).
    lock = None
    try:
        if args.domain_id is None:
            domain, lock = claim_domain()  # RuntimeError when none is free
            how = 'a free one, claimed for this job'
        elif not 0 <= args.domain_id <= MAX_DOMAIN_ID:
            raise RuntimeError(f'--domain-id {args.domain_id}: must be 0..{MAX_DOMAIN_ID}')
        else:
            domain, how = args.domain_id, '--domain-id'
        os.environ['ROS_DOMAIN_ID'] = str(domain)
        print(
            f'ROS_DOMAIN_ID={domain} ({how}; watch with ROS_DOMAIN_ID={domain} quadfloat status)'
        )
        return run_paper(
            args.out,
            config=args.config,
            y_duration_s=args.y_duration,
            psi_duration_s=args.psi_duration,
            validation=not args.no_validation,
            single_process=args.single_process,
            tolerance_pct=args.tolerance,
        )
    except (FileExistsError, RuntimeError) as exc:
        print(f'quadfloat paper: {exc}', file=sys.stderr)
        return 2
    finally:
        if lock is not None:
            lock.close()


def _cmd_params(args: argparse.Namespace) -> int:
    from quadfloat_ros.params.doc import parameter_tables

    print(parameter_tables())
    return 0


def _cmd_urdf(args: argparse.Namespace) -> int:
    from quadfloat_ros.model.urdf import robot_description_of
    from quadfloat_ros.params import ConfigError, load_config

    try:
        text = robot_description_of(load_config(args.config))
    except ConfigError as exc:
        print(f'quadfloat urdf: bad configuration: {exc}', file=sys.stderr)
        return 2
    if args.output is None:
        sys.stdout.write(text)
    else:
        args.output.write_text(text)
    return 0


def _cmd_node(args: argparse.Namespace) -> int:
    import importlib

    from quadfloat_ros.nodes import NODES

    if args.name not in NODES:
        print(
            f'quadfloat node: unknown node {args.name!r} (known: {", ".join(NODES)})',
            file=sys.stderr,
        )
        return 2
    module = importlib.import_module(NODES[args.name][0])
    return int(module.main([args.name] + list(args.ros_args)))


def _cmd_identify(args: argparse.Namespace) -> int:
    from quadfloat_ros.control.identify import DEFAULT_PARAMETERS, identify_bags
    from quadfloat_ros.params import load_config

    config = load_config(args.config)
    params = args.params or list(DEFAULT_PARAMETERS)
    result = identify_bags(
        args.bags, config, params, namespace=args.namespace, sensors=args.sensors
    )
    source = 'imu/data + lidar/pose' if args.sensors else 'sim/ground_truth where present'
    print(
        f'quadfloat identify: {len(args.bags)} bag(s), parameters {", ".join(params)}, '
        f'motion from {source}'
    )
    print(result.table())
    args.out.mkdir(parents=True, exist_ok=True)
    out = args.out / 'identified.yaml'
    out.write_text(result.yaml_text())
    print(f'wrote {out}')
    return 0


def _cmd_tune(args: argparse.Namespace) -> int:
    from quadfloat_ros.cli.tune import run_tune
    from quadfloat_ros.control.robustness import RobustTarget, paper_actuators
    from quadfloat_ros.control.tuning import DesignError
    from quadfloat_ros.params import load_config

    try:
        target = RobustTarget(args.pm, args.ms)
        config = load_config(args.config)
        actuators = paper_actuators(args.lag, args.delay, args.pade_order, config.vehicle)
        return run_tune(
            config, actuators, target, args.out, str(args.config or 'config/quadfloat.yaml')
        )
    except DesignError as exc:
        print(f'quadfloat tune: error: {exc}', file=sys.stderr)
        return 2


def _graph_options(args: argparse.Namespace):
    """The options of ``quadfloat sim`` as the graph description takes them.

    Read by the launch file's reader (``launch_options``), so both sides agree.
    """
    from quadfloat_ros.graph.description import launch_options, launch_values

    values = launch_values(vars(args))
    if getattr(args, 'bridge', None):
        values['mode'] = 'realtime'  # the vehicle runs in real time: --bridge implies it
    return launch_options(values)


def add_graph_options(parser: argparse.ArgumentParser) -> None:
    """Add every option of the graph (``graph.description.GRAPH_ARGUMENTS``) to ``parser``."""
    from quadfloat_ros.cli.view import add_view_option
    from quadfloat_ros.graph.description import GRAPH_ARGUMENTS

    types = {'float': float, 'int': int, 'path': Path}
    for arg in GRAPH_ARGUMENTS:
        default = arg.default or None
        if arg.kind == 'port':
            add_view_option(parser, 'the run')
        elif arg.kind == 'negated':
            parser.add_argument(arg.flag, action='store_true', help=arg.help)
        elif arg.kind == 'bool':
            parser.add_argument(
                arg.flag,
                choices=('true', 'false'),
                default=None,
                type=str.lower,
                help=arg.help,
            )
        else:
            parser.add_argument(
                arg.flag,
                default=default,
                choices=arg.choices or None,
                type=types.get(arg.kind, str),
                metavar='DIR' if arg.name == 'record' else None,
                help=arg.help + (f' (default: {default})' if default else ''),
            )


def _graph(args: argparse.Namespace):
    """The node list of ``quadfloat sim`` for these options, and its scenario.

    The same description (:func:`quadfloat_ros.graph.description.describe_graph`) as the launch
    file's ``ros2 launch quadfloat_ros quadfloat.launch.py``.
    """
    from quadfloat_ros.graph.description import describe_graph

    graph = describe_graph(_graph_options(args))
    return list(graph.nodes), graph.scenario


def _cmd_sim(args: argparse.Namespace) -> int:
    from quadfloat_ros.graph.description import describe_graph
    from quadfloat_ros.graph.launcher import run_graph

    graph = describe_graph(_graph_options(args))
    print(
        f'quadfloat sim: scenario {graph.scenario.name!r}, {graph.duration_s} s sim time, '
        f'{"realtime" if getattr(args, "bridge", None) else args.mode}, '
        f'namespace {graph.namespace or "/"}, '
        f'{"one process" if args.single_process else "one process per node"}: '
        f'{", ".join(n.name for n in graph.nodes)}',
        flush=True,
    )
    if getattr(args, 'bridge', None):
        ns = graph.namespace.rstrip('/')
        print(
            'quadfloat sim: a real vehicle: supervisor.auto_arm is off, and the battery and '
            'IMU calibration pre-arm checks are required; arm with the '
            f'{ns}/arm service (std_srvs/SetBool, data: true)',
            flush=True,
        )
    from quadfloat_ros.cli.progress import start_sim_progress

    # Sim time, real-time factor and ETA from the graph's /clock, on stderr.
    stop_progress = start_sim_progress(graph.duration_s, graph.namespace, sys.stderr)
    try:
        return run_graph(graph, single_process=args.single_process, timeout_s=args.timeout)
    finally:
        stop_progress()


def build_parser() -> argparse.ArgumentParser:
    """Return the parser of every subcommand (each has its own ``--help``)."""
    parser = argparse.ArgumentParser(
        prog='quadfloat',
        description='Quad-float amphibious quad-rotor: simulation, control, bags.',
    )
    sub = parser.add_subparsers(dest='command', metavar='COMMAND')
    sub.required = True

    p = sub.add_parser(
        'check-config',
        help='load and validate a configuration file',
        description='Load a configuration file and report the first error.',
    )
    p.add_argument(
        '--config', type=Path, default=None, help='YAML file (default: config/quadfloat.yaml)'
    )
    p.set_defaults(func=_cmd_check_config)

    p = sub.add_parser(
        'paper',
        help='reproduce the paper on the node graph (the main job)',
        description='Run the y step, the psi staircase and the three '
        'open-loop impulses on the node graph in lockstep, '
        'recording a bag of each; compute Table 1 from the bags; '
        'write DIR/table1.csv and PNG plots; exit 1 if a metric '
        'is out of tolerance.',
    )
    p.add_argument('--out', type=Path, default=Path('out/paper'), help='output directory')
    p.add_argument('--config', type=Path, default=None, help='configuration file')
    p.add_argument(
        '--y-duration',
        type=float,
        default=None,
        help="sim seconds of the y step (default: the scenario's, 200 s)",
    )
    p.add_argument(
        '--psi-duration',
        type=float,
        default=None,
        help="sim seconds of the psi staircase (default: the scenario's)",
    )
    p.add_argument(
        '--no-validation', action='store_true', help='skip the three open-loop impulse runs'
    )
    p.add_argument(
        '--single-process', action='store_true', help='run each graph in one process (faster)'
    )
    p.add_argument(
        '--domain-id',
        type=int,
        default=None,
        metavar='N',
        help='ROS_DOMAIN_ID of the job (default: a free one, claimed for the job, '
        'so that nothing else on this machine shares its topics)',
    )
    p.add_argument(
        '--tolerance',
        type=float,
        default=20.0,
        help="allowed deviation from the paper's simulation, %% (default 20)",
    )
    p.set_defaults(func=_cmd_paper)

    p = sub.add_parser(
        'params',
        help='print every parameter (markdown tables)',
        description='Print the parameter tables of the README, generated '
        'from the schema and config/quadfloat.yaml.',
    )
    p.set_defaults(func=_cmd_params)

    p = sub.add_parser(
        'urdf',
        help="print the vehicle's URDF (robot_description) for a configuration",
        description='Generate the URDF of the Quad-float (pontoon bars, arms, rotors, '
        'electronics box, IMU and the two rangers at their mounts) from a configuration; '
        'the package installs the one of config/quadfloat.yaml as '
        'share/quadfloat_ros/urdf/quadfloat.urdf.',
    )
    p.add_argument('--config', type=Path, default=None, help='configuration file')
    p.add_argument('-o', '--output', type=Path, default=None, help='write here, not stdout')
    p.set_defaults(func=_cmd_urdf)

    from quadfloat_ros.nodes import NODES
    from quadfloat_ros.nodes.node_help import node_list

    p = sub.add_parser(
        'node',
        help='run one node (as ros2 run quadfloat_ros NAME)',
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description='Run one node of the graph; arguments after NAME\n'
        '(e.g. --ros-args --params-file FILE) go to the node;\n'
        'quadfloat node NAME --help prints its topics and '
        'parameters.',
        epilog='nodes:\n' + node_list(NODES),
    )
    p.add_argument('name', help='the node to run: ' + ', '.join(NODES))
    p.add_argument('ros_args', nargs=argparse.REMAINDER, help='--ros-args ... passed to the node')
    p.set_defaults(func=_cmd_node)

    p = sub.add_parser(
        'sim',
        help='run the whole node graph on simulated time',
        description='Start the graph (scenario, mixer, controller, drivers, '
        'plant) from one configuration file, run one scenario, '
        'stop everything when it ends.',
    )
    add_graph_options(p)
    # How quadfloat sim runs the graph (graph.description.RUN_OPTIONS).
    p.add_argument(
        '--single-process', action='store_true', help='all nodes in one process on one executor'
    )
    p.add_argument(
        '--timeout',
        type=float,
        default=None,
        help='wall seconds after which the run is stopped as failed',
    )
    p.set_defaults(func=_cmd_sim)

    from quadfloat_ros.cli.guarded import guarded

    p = sub.add_parser(
        'identify',
        help='fit damping, restoring, inertia, thrust gain to recorded bags',
        description='System identification (docs/identification.md): the recorded '
        'motors/thrust_cmd of each bag drive the plant model; least squares '
        'fits the parameters to the recorded motion (sim/ground_truth, or IMU '
        'attitude and LiDAR position). Prints estimates with 95 % intervals, '
        'which parameters the runs do not identify, and the fit per signal; '
        'writes DIR/identified.yaml (a vehicle: section to merge).',
    )
    p.add_argument('bags', type=Path, nargs='+', metavar='BAG', help='bag directories')
    p.add_argument(
        '--out',
        type=Path,
        default=Path('out/identify'),
        metavar='DIR',
        help='output directory (default out/identify)',
    )
    p.add_argument(
        '--config',
        type=Path,
        default=None,
        help='starting values (default: config/quadfloat.yaml)',
    )
    # Names checked by the core (an unknown one: one line, exit 2), so that building
    # the parser does not import scipy and the bag layer.
    p.add_argument(
        '--params',
        nargs='+',
        default=None,
        metavar='NAME',
        help='parameters to fit (default: D_X D_Y D_K D_M D_N GM_T GM_L I_xx I_yy I_zz; '
        'also D_Z thrust_gain, motor_tau motor_delay)',
    )
    p.add_argument(
        '--namespace',
        default=None,
        help="the vehicle's namespace in the bags (default: the only one)",
    )
    p.add_argument(
        '--sensors',
        action='store_true',
        help='fit to imu/data and lidar/pose even where a bag has '
        'sim/ground_truth (as on the real vehicle)',
    )
    p.set_defaults(func=guarded('identify', _cmd_identify))

    p = sub.add_parser(
        'tune',
        help='margins of the PI loops with the motor delay; robust gains',
        description='Robustness report (docs/control.md): gain, phase, delay and disk '
        'margins and the peak sensitivity Ms of the x, y and psi loops for the '
        "configured gains, without and with the motor model (the paper's "
        'measured 0.18-0.19 s delay, linear loop models only); then the PI '
        'gains with the fastest rise time that meet the target with the motor '
        'model, their Table 1 predictions, and plots in DIR.',
    )
    p.add_argument(
        '--config',
        type=Path,
        default=None,
        help='configuration file (default: config/quadfloat.yaml)',
    )
    p.add_argument(
        '--pm',
        type=float,
        default=45.0,
        metavar='DEG',
        help='target phase margin with the motor model (default 45)',
    )
    p.add_argument(
        '--ms',
        type=float,
        default=2.0,
        metavar='MS',
        help='target peak sensitivity with the motor model (default 2)',
    )
    p.add_argument(
        '--delay',
        type=float,
        default=None,
        metavar='S',
        help="motor delay of every loop (default: the configured vehicle's motors, or "
        "without them the paper's, x 0.19 s, y 0.18 s, psi 0.19 s)",
    )
    p.add_argument(
        '--lag',
        type=float,
        default=0.0,
        metavar='S',
        help='motor first-order lag time constant (default 0)',
    )
    p.add_argument(
        '--pade-order',
        type=int,
        default=6,
        metavar='N',
        help='Pade order of the delay for poles and steps (even, default 6)',
    )
    p.add_argument(
        '--out',
        type=Path,
        default=Path('out/tune'),
        metavar='DIR',
        help='where the plots go (default out/tune)',
    )
    p.set_defaults(func=_cmd_tune)

    from quadfloat_ros.cli.bag import add_bag_commands
    from quadfloat_ros.cli.bag_analysis import add_analysis_commands
    from quadfloat_ros.cli.montecarlo import add_montecarlo_command
    from quadfloat_ros.cli.view import add_view_command

    add_bag_commands(sub)
    add_analysis_commands(sub)
    add_view_command(sub)
    from quadfloat_ros.cli.teensy import add_teensy_commands

    add_teensy_commands(sub)
    from quadfloat_ros.cli.status import add_status_command

    add_status_command(sub)
    add_montecarlo_command(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the ``quadfloat`` command line; return the exit code."""
    from quadfloat_ros.params import ConfigError
    from quadfloat_ros.sim.scenario import ScenarioError

    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except ScenarioError as exc:
        print(f'quadfloat {args.command}: scenario error: {exc}', file=sys.stderr)
        return 2
    except ConfigError as exc:
        print(f'quadfloat {args.command}: configuration error: {exc}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == '__main__':
    sys.exit(main())
