# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""``quadfloat bag record|play|info|reindex``: the bag verbs, with ros2 bag's names and flags.

``record`` and ``play`` run the recorder and player nodes in this process; ``info`` and
``reindex`` work on the files alone.  Not the analysis of a bag: ``validate`` and
``analyze`` (:mod:`quadfloat_ros.cli.validate`, :mod:`quadfloat_ros.cli.analyze`).
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
import json
from pathlib import Path
import sys
from typing import Any

from quadfloat_ros.bag import BagError, open_bag, repair_bag
from quadfloat_ros.cli.errors import ExitCode, UsageError
from quadfloat_ros.cli.options import add_bag_argument, add_config_option, add_view_option
from quadfloat_ros.cli.verb import Verb, add_verbs
from quadfloat_ros.cli.view import start_view_process, stop_view_process

# The recorder and player nodes load rclpy: the mains import them, so that --help does not.

__all__ = ['BAG_VERBS', 'DEPRECATED_PLAY', 'DEPRECATED_RECORD', 'VERB', 'add_arguments']


def _yaml(value: Any) -> str:
    # JSON is YAML: strings stay strings whatever they look like (a path "123").
    return json.dumps(value)


# ----------------------------------------------------------------------------- record
def record_main(args: argparse.Namespace) -> int:
    """Run the recorder node with the flags as its parameters; its exit code."""
    from quadfloat_ros.nodes import recorder

    if args.all and args.topics:
        raise UsageError('-a/--all and --topics: give one of them')
    params = {
        'storage': args.storage,
        'compression': args.compression or '',
        'max_duration_s': float(args.max_recording_duration or 0.0),
        'min_free_mb': float(args.min_free_mb),
    }
    if args.output is not None:
        params['output'] = str(args.output)
    if args.topics:
        params['topics'] = list(args.topics)
    if args.exclude_topics:
        params['exclude'] = list(args.exclude_topics)
    if args.summary is not None:
        params['summary_path'] = str(args.summary)
    if getattr(args, 'frame_prefix', None):
        params['frame_prefix'] = args.frame_prefix
    if getattr(args, 'tf_source', None):
        params['tf_source'] = args.tf_source
    argv = ['recorder', '--ros-args']
    if getattr(args, 'config', None) is not None:  # the sensor mounts of /tf_static
        argv += ['--params-file', str(Path(args.config).resolve())]
    for key, value in params.items():
        argv += ['-p', f'{key}:={_yaml(value)}']
    if args.use_sim_time:
        argv += ['-p', 'use_sim_time:=true']
    if args.namespace:
        argv += ['-r', f'__ns:={args.namespace}']
    return recorder.main(argv)


# ----------------------------------------------------------------------------- play
def play_main(args: argparse.Namespace) -> int:
    """Run the player node on the bag (beside a view with ``--view``); its exit code."""
    from quadfloat_ros.nodes import player

    with open_bag(args.bag) as bag:  # bad input ends here, before ROS starts
        if not bag.message_count:
            raise BagError(f'bag {args.bag} holds no message to play', path=args.bag)
    params = {
        'bag': str(args.bag),
        'rate': float(args.rate),
        'loop': bool(args.loop),
        'clock': bool(args.clock),
        'delay_s': float(args.delay),
        'start_offset_s': float(args.start_offset),
    }
    if args.topics:
        params['topics'] = list(args.topics)
    if args.remap:
        params['remap'] = list(args.remap)
    argv = ['player', '--ros-args']
    for key, value in params.items():
        argv += ['-p', f'{key}:={_yaml(value)}']
    if getattr(args, 'view', None) is None:  # the deprecated ``play`` has no --view
        return player.main(argv)
    view = start_view_process(args.view)  # the played topics, live in Foxglove
    try:
        return player.main(argv)
    finally:
        stop_view_process(view)


# ----------------------------------------------------------------------------- info
def info_main(args: argparse.Namespace) -> int:
    """Print what the bag holds (``--json``: as JSON)."""
    with open_bag(args.bag) as bag:
        topics = bag.topics
        info: dict[str, Any] = {
            'bag': str(args.bag),
            'storage': bag.storage,
            'compression': bag.compression,
            'ros_distro': bag.ros_distro,
            'messages': bag.message_count,
            'start_s': bag.start_time_ns / 1e9,
            'duration_s': bag.duration_ns / 1e9,
            'topics': {
                t.name: {
                    'type': t.msgtype,
                    'messages': t.message_count,
                    'qos': [
                        f'{q["reliability"]}/{q["durability"]}' for q in t.offered_qos_profiles
                    ],
                }
                for t in topics.values()
            },
        }
        if bag.repaired is not None:
            info['repaired_copy'] = True
    if args.json:
        print(json.dumps(info, indent=2))
        return ExitCode.OK
    print(f'bag:         {info["bag"]}')
    print(
        f'storage:     {info["storage"]}'
        f'{" (" + info["compression"] + ")" if info["compression"] else ""}, '
        f'ROS {info["ros_distro"] or "unknown"}'
    )
    print(
        f'messages:    {info["messages"]} in {info["duration_s"]:.3f} s, from '
        f'{info["start_s"]:.3f} s'
    )
    width = max([len(n) for n in info['topics']] + [5])
    for name, t in sorted(info['topics'].items()):
        qos = ', '.join(sorted(set(t['qos']))) or 'QoS unknown'
        print(f'  {name:<{width}}  {t["messages"]:>8}  {t["type"]}  [{qos}]')
    return ExitCode.OK


# ----------------------------------------------------------------------------- reindex
def reindex_main(args: argparse.Namespace) -> int:
    """Repair the bag (in place, or into ``--output``) and print what was done."""
    print(repair_bag(args.bag, args.output).text())
    return ExitCode.OK


# ----------------------------------------------------------------------------- parsers
def add_record_arguments(parser: argparse.ArgumentParser) -> None:
    """ros2 bag record's flags where they mean the same, and the recorder's own.

    A flag has one meaning: ``--duration`` is only ``quadfloat sim``'s (sim seconds); a
    recording stops after ``--max-recording-duration`` wall seconds (rosbag2's proposed
    name; its ``-d/--max-bag-duration`` splits a bag, which this recorder does not do).
    """
    parser.add_argument(
        '-o',
        '--output',
        type=Path,
        default=None,
        metavar='DIR',
        help='bag directory to create (default: quadfloat_<date>_<time>)',
    )
    parser.add_argument(
        '-s',
        '--storage',
        choices=('mcap', 'sqlite3'),
        default='mcap',
        help='storage format (default: mcap)',
    )
    parser.add_argument(
        '-a',
        '--all',
        action='store_true',
        help='record every topic (the default: every topic in the namespace and /clock)',
    )
    parser.add_argument(
        '--topics',
        nargs='+',
        default=None,
        metavar='TOPIC',
        help='record only these topics (default: all)',
    )
    parser.add_argument(
        '--exclude-topics',
        nargs='+',
        default=None,
        metavar='TOPIC',
        help='never record these (default: /rosout /parameter_events)',
    )
    parser.add_argument(
        '--compression',
        choices=('zstd', 'lz4'),
        default=None,
        help='MCAP chunk compression (zstd or lz4), SQLite message compression (zstd)',
    )
    parser.add_argument('--namespace', default='', help='record the graph of this namespace')
    parser.add_argument(
        '--use-sim-time',
        action='store_true',
        help='log times from /clock (as in a simulation) instead of the wall clock',
    )
    parser.add_argument(
        '--max-recording-duration',
        type=float,
        default=None,
        metavar='S',
        help='stop after this many wall seconds (default: until Ctrl-C)',
    )
    parser.add_argument(
        '--summary',
        type=Path,
        default=None,
        metavar='FILE',
        help='write the end-of-recording report (JSON) here',
    )
    parser.add_argument(
        '--min-free-mb',
        type=float,
        default=64.0,
        help='refuse to start, and stop, below this free space (default 64)',
    )
    parser.add_argument(
        '--frame-prefix',
        default=None,
        metavar='PREFIX',
        help='prefix of every frame id in /tf and /tf_static, e.g. qf1/ (default: none)',
    )
    parser.add_argument(
        '--tf-source',
        choices=('auto', 'ground_truth', 'estimate', 'none'),
        default=None,
        help='odom -> base_link in /tf from sim/ground_truth, '
        'the estimate (lidar/pose + imu/data), or no TF '
        '(default auto: ground truth once one arrives)',
    )
    add_config_option(
        parser,
        'parameters file whose imu and lidar sections give the sensor '
        "mounts in /tf_static (default: the package's config/quadfloat.yaml)",
        metavar='FILE',
    )


def add_play_arguments(parser: argparse.ArgumentParser) -> None:
    """The bag, and ros2 bag play's flags where they mean the same."""
    add_bag_argument(parser)
    parser.add_argument('-r', '--rate', type=float, default=1.0, help='time factor (default 1)')
    parser.add_argument('-l', '--loop', action='store_true', help='start again at the end')
    parser.add_argument(
        '--clock',
        action='store_true',
        help='publish /clock from the bag time before each message that '
        'advances it (for nodes on use_sim_time); the recorded /clock is '
        'then not played',
    )
    parser.add_argument(
        '--topics', nargs='+', default=None, metavar='TOPIC', help='play only these topics'
    )
    parser.add_argument(
        '-m',
        '--remap',
        nargs='+',
        default=None,
        metavar='FROM:=TO',
        help='publish topic FROM under the name TO',
    )
    parser.add_argument(
        '-d',
        '--delay',
        type=float,
        default=0.5,
        metavar='S',
        help='wall seconds between start-up and the first message, for '
        'subscribers to connect (default 0.5)',
    )
    parser.add_argument(
        '--start-offset',
        type=float,
        default=0.0,
        metavar='S',
        help='skip the first S seconds of the bag',
    )


def add_info_arguments(parser: argparse.ArgumentParser) -> None:
    """The bag and ``--json``."""
    add_bag_argument(parser)
    parser.add_argument('--json', action='store_true', help='print JSON')


def add_reindex_arguments(parser: argparse.ArgumentParser) -> None:
    """The bag and where the repaired copy goes."""
    add_bag_argument(parser)
    parser.add_argument(
        '-o',
        '--output',
        type=Path,
        default=None,
        metavar='DIR',
        help='write the repaired bag here instead of repairing in place',
    )


def _with_view_option(parser: argparse.ArgumentParser) -> None:
    add_play_arguments(parser)
    add_view_option(parser, 'the played topics')


BAG_RECORD = Verb(
    'record',
    help='record topics into a bag (the recorder node)',
    description='Record every topic of the graph (in the namespace, plus /clock) or the '
    'ones listed into a crash-safe rosbag2 bag; Ctrl-C ends it. Counts, '
    'drops and write rate are printed at the end.',
    add_arguments=add_record_arguments,
    main=record_main,
    reads_bags=True,
)

BAG_PLAY = Verb(
    'play',
    help='publish a bag with its original timing (the player node)',
    description='Publish the messages of a bag with their recorded timing, QoS from the '
    'bag, optionally faster, looped, filtered or remapped.',
    add_arguments=_with_view_option,
    main=play_main,
    reads_bags=True,
)

BAG_INFO = Verb(
    'info',
    help='storage, duration, topics, counts and QoS',
    description='Print what a bag holds.',
    add_arguments=add_info_arguments,
    main=info_main,
    reads_bags=True,
)

BAG_REINDEX = Verb(
    'reindex',
    help='make a crashed or damaged bag complete and valid (alias: repair)',
    description='Rebuild a bag left behind by a crash (SIGKILL, '
    'power loss, full disk): intact messages are kept, '
    'the metadata is rebuilt (as ros2 bag reindex). A '
    'healthy bag is left as it is.',
    add_arguments=add_reindex_arguments,
    main=reindex_main,
    reads_bags=True,
    parser_options={'aliases': ['repair']},
)

#: The verbs of ``quadfloat bag``, in the order of its help.
BAG_VERBS = (BAG_RECORD, BAG_PLAY, BAG_INFO, BAG_REINDEX)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The verbs of ``quadfloat bag`` (:data:`BAG_VERBS`)."""
    add_verbs(parser, BAG_VERBS, dest='bag_command', metavar='VERB', prefix='bag ')


VERB = Verb(
    'bag',
    help='record, play, inspect or reindex bags (as ros2 bag)',
    description='Record, play, inspect (info) or rebuild (reindex) '
    "rosbag2 bags, with ros2 bag's verbs and flags.",
    add_arguments=add_arguments,
    main=None,
)


# ----------------------------------------------------------------------------- deprecated
def _deprecated(verb: Verb, add_arguments: Callable[[argparse.ArgumentParser], None]) -> Verb:
    """``quadfloat NAME``, the bag verb before it moved under ``quadfloat bag``: the same,
    after a one-line notice."""
    assert verb.main is not None
    run = verb.main

    def main(args: argparse.Namespace) -> int:
        print(
            f'quadfloat {verb.name}: deprecated, use `quadfloat bag {verb.name}` '
            "(ros2 bag's flags)",
            file=sys.stderr,
        )
        return run(args)

    return Verb(
        verb.name,
        help=f'deprecated: quadfloat bag {verb.name}',
        description=f'{verb.description} Deprecated: use quadfloat bag {verb.name}.',
        add_arguments=add_arguments,
        main=main,
        reads_bags=verb.reads_bags,
    )


def _legacy_record_arguments(parser: argparse.ArgumentParser) -> None:
    add_record_arguments(parser)
    # The old names, same meanings.
    parser.add_argument('--exclude', dest='exclude_topics', nargs='+', help=argparse.SUPPRESS)
    parser.add_argument(
        '--duration', dest='max_recording_duration', type=float, help=argparse.SUPPRESS
    )


DEPRECATED_RECORD = _deprecated(BAG_RECORD, _legacy_record_arguments)
DEPRECATED_PLAY = _deprecated(BAG_PLAY, add_play_arguments)  # without --view
