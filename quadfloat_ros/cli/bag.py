# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The bag verbs of ``quadfloat``: ``bag record|play|info|reindex`` (``validate`` and
``analyze`` are in :mod:`quadfloat_ros.cli.bag_analysis`).

``quadfloat bag`` follows ``ros2 bag``: the same verbs (``repair`` is also the name of
``reindex``) and ros2 bag's flag names and short forms where they mean the same thing
(``-o/--output``, ``-s/--storage``, ``--topics``, ``--exclude-topics``, ``-a/--all``,
``--use-sim-time``; ``-r/--rate``, ``-l/--loop``, ``-m/--remap``, ``--clock``,
``-d/--delay``, ``--start-offset``).  A flag has one meaning: ``--duration`` is only
``quadfloat sim``'s (sim seconds); a recording stops after ``--max-recording-duration``
wall seconds (the name rosbag2 proposes for it; its ``-d/--max-bag-duration`` splits
a bag, which this recorder does not do).  The old top-level ``quadfloat record`` and
``quadfloat play`` still work, with their old flags, after a one-line notice.

``bag record`` and ``bag play`` run the ``recorder`` and ``player`` nodes in this
process (the same code ``ros2 run quadfloat_ros recorder`` runs); the others work on bag
files alone, without ROS.  Bad input (a missing, corrupt or foreign bag, a missing
topic) ends with one line on stderr and exit code 2, never a traceback; warnings about
a damaged or foreign bag are printed as one line each and the readable part is used
(:func:`~quadfloat_ros.cli.guarded.guarded`).
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
import json
from pathlib import Path
import sys
from typing import Any

from quadfloat_ros.cli.guarded import guarded


def _yaml(value: Any) -> str:
    # JSON is YAML: strings stay strings whatever they look like (a path "123").
    return json.dumps(value)


# ----------------------------------------------------------------------------- record
def _cmd_record(args: argparse.Namespace) -> int:
    from quadfloat_ros.nodes import recorder
    from quadfloat_ros.params import ConfigError

    if args.all and args.topics:
        raise ConfigError('-a/--all and --topics: give one of them')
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
def _cmd_play(args: argparse.Namespace) -> int:
    from quadfloat_ros.bag import BagError, open_bag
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
    if getattr(args, 'view', None) is None:
        return player.main(argv)
    from quadfloat_ros.cli.view import start_view_process, stop_view_process

    view = start_view_process(args.view)  # the played topics, live in Foxglove
    try:
        return player.main(argv)
    finally:
        stop_view_process(view)


# ----------------------------------------------------------------------------- bag
def _cmd_bag_info(args: argparse.Namespace) -> int:
    from quadfloat_ros.bag import open_bag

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
        return 0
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
    return 0


def _cmd_bag_repair(args: argparse.Namespace) -> int:
    from quadfloat_ros.bag import repair_bag

    report = repair_bag(args.bag, args.output)
    print(report.text())
    return 0


# ----------------------------------------------------------------------------- parser
def _deprecated(
    old: str, new: str, func: Callable[[argparse.Namespace], int]
) -> Callable[[argparse.Namespace], int]:
    """``func`` after a one-line notice that ``quadfloat OLD`` is now ``quadfloat NEW``."""

    def run(args: argparse.Namespace) -> int:
        print(
            f"quadfloat {old}: deprecated, use `quadfloat {new}` (ros2 bag's flags)",
            file=sys.stderr,
        )
        return func(args)

    return run


def _record_options(p: argparse.ArgumentParser, legacy: bool = False) -> None:
    p.add_argument(
        '-o',
        '--output',
        type=Path,
        default=None,
        metavar='DIR',
        help='bag directory to create (default: quadfloat_<date>_<time>)',
    )
    p.add_argument(
        '-s',
        '--storage',
        choices=('mcap', 'sqlite3'),
        default='mcap',
        help='storage format (default: mcap)',
    )
    p.add_argument(
        '-a',
        '--all',
        action='store_true',
        help='record every topic (the default: every topic in the namespace and /clock)',
    )
    p.add_argument(
        '--topics',
        nargs='+',
        default=None,
        metavar='TOPIC',
        help='record only these topics (default: all)',
    )
    p.add_argument(
        '--exclude-topics',
        nargs='+',
        default=None,
        metavar='TOPIC',
        help='never record these (default: /rosout /parameter_events)',
    )
    p.add_argument(
        '--compression',
        choices=('zstd', 'lz4'),
        default=None,
        help='MCAP chunk compression (zstd or lz4), SQLite message compression (zstd)',
    )
    p.add_argument('--namespace', default='', help='record the graph of this namespace')
    p.add_argument(
        '--use-sim-time',
        action='store_true',
        help='log times from /clock (as in a simulation) instead of the wall clock',
    )
    p.add_argument(
        '--max-recording-duration',
        type=float,
        default=None,
        metavar='S',
        help='stop after this many wall seconds (default: until Ctrl-C)',
    )
    p.add_argument(
        '--summary',
        type=Path,
        default=None,
        metavar='FILE',
        help='write the end-of-recording report (JSON) here',
    )
    p.add_argument(
        '--min-free-mb',
        type=float,
        default=64.0,
        help='refuse to start, and stop, below this free space (default 64)',
    )
    p.add_argument(
        '--frame-prefix',
        default=None,
        metavar='PREFIX',
        help='prefix of every frame id in /tf and /tf_static, e.g. qf1/ (default: none)',
    )
    p.add_argument(
        '--tf-source',
        choices=('auto', 'ground_truth', 'estimate', 'none'),
        default=None,
        help='odom -> base_link in /tf from sim/ground_truth, '
        'the estimate (lidar/pose + imu/data), or no TF '
        '(default auto: ground truth once one arrives)',
    )
    p.add_argument(
        '--config',
        type=Path,
        default=None,
        metavar='FILE',
        help='parameters file whose imu and lidar sections give the sensor '
        "mounts in /tf_static (default: the package's config/quadfloat.yaml)",
    )
    if legacy:  # the old names, same meanings
        p.add_argument('--exclude', dest='exclude_topics', nargs='+', help=argparse.SUPPRESS)
        p.add_argument(
            '--duration', dest='max_recording_duration', type=float, help=argparse.SUPPRESS
        )


def _play_options(p: argparse.ArgumentParser) -> None:
    p.add_argument('bag', type=Path, help='the bag directory')
    p.add_argument('-r', '--rate', type=float, default=1.0, help='time factor (default 1)')
    p.add_argument('-l', '--loop', action='store_true', help='start again at the end')
    p.add_argument(
        '--clock',
        action='store_true',
        help='publish /clock from the bag time before each message that '
        'advances it (for nodes on use_sim_time); the recorded /clock is '
        'then not played',
    )
    p.add_argument(
        '--topics', nargs='+', default=None, metavar='TOPIC', help='play only these topics'
    )
    p.add_argument(
        '-m',
        '--remap',
        nargs='+',
        default=None,
        metavar='FROM:=TO',
        help='publish topic FROM under the name TO',
    )
    p.add_argument(
        '-d',
        '--delay',
        type=float,
        default=0.5,
        metavar='S',
        help='wall seconds between start-up and the first message, for '
        'subscribers to connect (default 0.5)',
    )
    p.add_argument(
        '--start-offset',
        type=float,
        default=0.0,
        metavar='S',
        help='skip the first S seconds of the bag',
    )


RECORD_HELP = 'record topics into a bag (the recorder node)'
RECORD_DESCRIPTION = (
    'Record every topic of the graph (in the namespace, plus /clock) or the '
    'ones listed into a crash-safe rosbag2 bag; Ctrl-C ends it. Counts, '
    'drops and write rate are printed at the end.'
)
PLAY_HELP = 'publish a bag with its original timing (the player node)'
PLAY_DESCRIPTION = (
    'Publish the messages of a bag with their recorded timing, QoS from the '
    'bag, optionally faster, looped, filtered or remapped.'
)


def add_bag_commands(subparsers: Any) -> None:
    """Add ``bag`` (record, play, info, reindex) to ``quadfloat``.

    ``record`` and ``play`` stay as deprecated top-level aliases of ``bag record`` and
    ``bag play``.

    :param subparsers: the ``add_subparsers()`` object of the main parser.
    """
    p = subparsers.add_parser(
        'bag',
        help='record, play, inspect or reindex bags (as ros2 bag)',
        description='Record, play, inspect (info) or rebuild (reindex) '
        "rosbag2 bags, with ros2 bag's verbs and flags.",
    )
    bag_sub = p.add_subparsers(dest='bag_command', metavar='VERB')
    bag_sub.required = True
    q = bag_sub.add_parser('record', help=RECORD_HELP, description=RECORD_DESCRIPTION)
    _record_options(q)
    q.set_defaults(func=guarded('bag record', _cmd_record))
    q = bag_sub.add_parser('play', help=PLAY_HELP, description=PLAY_DESCRIPTION)
    _play_options(q)
    from quadfloat_ros.cli.view import add_view_option

    add_view_option(q, 'the played topics')
    q.set_defaults(func=guarded('bag play', _cmd_play))
    q = bag_sub.add_parser(
        'info',
        help='storage, duration, topics, counts and QoS',
        description='Print what a bag holds.',
    )
    q.add_argument('bag', type=Path, help='the bag directory')
    q.add_argument('--json', action='store_true', help='print JSON')
    q.set_defaults(func=guarded('bag info', _cmd_bag_info))
    q = bag_sub.add_parser(
        'reindex',
        aliases=['repair'],
        help='make a crashed or damaged bag complete and valid (alias: repair)',
        description='Rebuild a bag left behind by a crash (SIGKILL, '
        'power loss, full disk): intact messages are kept, '
        'the metadata is rebuilt (as ros2 bag reindex). A '
        'healthy bag is left as it is.',
    )
    q.add_argument('bag', type=Path, help='the bag directory')
    q.add_argument(
        '-o',
        '--output',
        type=Path,
        default=None,
        metavar='DIR',
        help='write the repaired bag here instead of repairing in place',
    )
    q.set_defaults(func=guarded('bag reindex', _cmd_bag_repair))

    # Deprecated: the verbs before they moved under `quadfloat bag`.
    p = subparsers.add_parser(
        'record',
        help='deprecated: quadfloat bag record',
        description=RECORD_DESCRIPTION + ' Deprecated: use quadfloat bag record.',
    )
    _record_options(p, legacy=True)
    p.set_defaults(func=_deprecated('record', 'bag record', guarded('record', _cmd_record)))
    p = subparsers.add_parser(
        'play',
        help='deprecated: quadfloat bag play',
        description=PLAY_DESCRIPTION + ' Deprecated: use quadfloat bag play.',
    )
    _play_options(p)
    p.set_defaults(func=_deprecated('play', 'bag play', guarded('play', _cmd_play)))


__all__: list[str] = ['add_bag_commands']
