# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""``quadfloat bag`` follows ``ros2 bag``: verbs, flag names, short forms, one meaning each.

What reaches the recorder and player nodes is captured at their ``main(argv)``: each flag
must become the node parameter it stands for.  The old top-level verbs still work, with
their old flags, after a one-line notice.
"""

import json
from pathlib import Path

import pytest
import yaml

from quadfloat_ros.cli.main import build_parser
from quadfloat_ros.cli.main import main as cli_main


def _node_parameters(argv: list[str]) -> dict[str, object]:
    """``{name: value}`` of the ``-p NAME:=YAML`` of a node's argv, and its remaps."""
    rest = argv[argv.index('--ros-args') + 1 :]
    out: dict[str, object] = {}
    for flag, value in zip(rest[0::2], rest[1::2]):
        key, text = value.split(':=', 1)
        out[('-r ' if flag == '-r' else '') + key] = yaml.safe_load(text)
    return out


@pytest.fixture
def captured(monkeypatch):
    """The argv each node's main() got instead of running it."""
    calls: dict[str, list[str]] = {}
    from quadfloat_ros.nodes import player, recorder

    monkeypatch.setattr(recorder, 'main', lambda argv: calls.setdefault('recorder', argv) and 0)
    monkeypatch.setattr(player, 'main', lambda argv: calls.setdefault('player', argv) and 0)
    return calls


@pytest.fixture
def bag(tmp_path):
    from rclpy.serialization import serialize_message
    from std_msgs.msg import String

    from quadfloat_ros.bag import BagWriter

    with BagWriter(tmp_path / 'in', 'mcap') as w:
        w.add_topic('/chatter', 'std_msgs/msg/String', '')
        w.write('/chatter', 0, serialize_message(String(data='hi')))
    return tmp_path / 'in'


def test_bag_record_flags_are_ros2_bags(captured, tmp_path, capsys):
    out = tmp_path / 'rec'
    assert (
        cli_main(
            [
                'bag',
                'record',
                '-o',
                str(out),
                '-s',
                'sqlite3',
                '--topics',
                '/a',
                '/b',
                '--exclude-topics',
                '/c',
                '--max-recording-duration',
                '2.5',
                '--use-sim-time',
                '--namespace',
                '/qf1',
                '--compression',
                'zstd',
            ]
        )
        == 0
    )
    params = _node_parameters(captured['recorder'])
    assert params == {
        'output': str(out),
        'storage': 'sqlite3',
        'topics': ['/a', '/b'],
        'exclude': ['/c'],
        'max_duration_s': 2.5,
        'compression': 'zstd',
        'min_free_mb': 64.0,
        'use_sim_time': True,
        '-r __ns': '/qf1',
    }
    assert capsys.readouterr().err == ''  # no notice on the current verb


def test_bag_record_tf_flags_reach_the_recorder(captured, tmp_path):
    config = tmp_path / 'vehicle.yaml'
    assert (
        cli_main(
            [
                'bag',
                'record',
                '--frame-prefix',
                'qf1/',
                '--tf-source',
                'estimate',
                '--config',
                str(config),
            ]
        )
        == 0
    )
    argv = captured['recorder']
    assert argv[argv.index('--params-file') + 1] == str(config.resolve())
    del argv[argv.index('--params-file') : argv.index('--params-file') + 2]
    params = _node_parameters(argv)
    assert (params['frame_prefix'], params['tf_source']) == ('qf1/', 'estimate')


def test_bag_record_all_is_the_default_and_excludes_topics(captured, capsys):
    assert cli_main(['bag', 'record', '-a']) == 0
    assert 'topics' not in _node_parameters(captured['recorder'])
    assert cli_main(['bag', 'record', '-a', '--topics', '/x']) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and '-a/--all and --topics' in err[0], err


def test_record_duration_has_one_meaning(capsys):
    # --duration is quadfloat sim's (sim seconds); a recording's stop is wall seconds.
    with pytest.raises(SystemExit) as info:
        build_parser().parse_args(['bag', 'record', '--duration', '5'])
    assert info.value.code == 2 and '--duration' in capsys.readouterr().err
    args = build_parser().parse_args(['sim', '--duration', '5'])
    assert args.duration == 5.0


def test_bag_play_flags_are_ros2_bags(captured, bag, capsys):
    assert (
        cli_main(
            [
                'bag',
                'play',
                str(bag),
                '-r',
                '2',
                '-l',
                '--topics',
                '/chatter',
                '-m',
                '/chatter:=/talk',
                '-d',
                '0.1',
                '--start-offset',
                '0.5',
                '--clock',
            ]
        )
        == 0
    )
    assert _node_parameters(captured['player']) == {
        'bag': str(bag),
        'rate': 2.0,
        'loop': True,
        'clock': True,
        'delay_s': 0.1,
        'start_offset_s': 0.5,
        'topics': ['/chatter'],
        'remap': ['/chatter:=/talk'],
    }
    assert capsys.readouterr().err == ''


def test_long_forms_mean_the_same(captured, bag):
    assert (
        cli_main(
            [
                'bag',
                'play',
                str(bag),
                '--rate',
                '2',
                '--loop',
                '--remap',
                '/a:=/b',
                '--delay',
                '0.1',
            ]
        )
        == 0
    )
    params = _node_parameters(captured['player'])
    assert params['rate'] == 2.0 and params['loop'] is True and params['delay_s'] == 0.1
    assert params['remap'] == ['/a:=/b']


def test_deprecated_verbs_still_work_after_a_one_line_notice(captured, bag, tmp_path, capsys):
    out = tmp_path / 'rec'
    # The old flags (--exclude, --duration) keep their old meanings there.
    assert cli_main(['record', '-o', str(out), '--exclude', '/c', '--duration', '3']) == 0
    params = _node_parameters(captured['recorder'])
    assert params['exclude'] == ['/c'] and params['max_duration_s'] == 3.0
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["quadfloat record: deprecated, use `quadfloat bag record` (ros2 bag's flags)"]
    assert cli_main(['play', str(bag), '--rate', '3']) == 0
    assert _node_parameters(captured['player'])['rate'] == 3.0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and 'quadfloat bag play' in err[0]


@pytest.mark.parametrize('verb', ['reindex', 'repair'])
def test_reindex_and_its_repair_alias(verb, bag, capsys):
    assert cli_main(['bag', verb, str(bag)]) == 0
    assert capsys.readouterr().err == ''
    assert cli_main(['bag', 'info', '--json', str(bag)]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info['messages'] == 1 and '/chatter' in info['topics']


def test_every_bag_verb_has_help(capsys):
    for verb in ('record', 'play', 'info', 'reindex', 'repair'):
        with pytest.raises(SystemExit) as info:
            build_parser().parse_args(['bag', verb, '--help'])
        assert info.value.code == 0
        assert 'usage: quadfloat bag' in capsys.readouterr().out


def test_readme_and_docs_use_the_bag_verbs():
    root = Path(__file__).resolve().parent.parent
    for doc in ('README.md', 'docs/bags.md'):
        text = (root / doc).read_text()
        for old in ('quadfloat record ', 'quadfloat play '):
            assert old not in text, f'{doc} still says {old!r}'
        assert 'quadfloat bag record' in text and 'quadfloat bag play' in text
