# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The ``quadfloat`` command's shape: verbs from a table, one place for exit codes.

Known answers: the exit code and the one stderr line of each kind of error, the full
names the parser gives each verb, and which heavy libraries building the parser loads
(none: ``--help`` stays fast).
"""

import argparse
import importlib
from pathlib import Path
import subprocess
import sys
import warnings

import pytest

import quadfloat_ros
from quadfloat_ros.cli import main as cli
from quadfloat_ros.cli.errors import (
    ExitCode,
    JobError,
    UsageError,
    bag_warnings_as_lines,
    is_bad_input,
)
from quadfloat_ros.cli.verb import Verb, add_verbs
from quadfloat_ros.errors import QuadfloatError


def test_exit_codes_match_argparse_and_the_shell():
    assert [int(c) for c in ExitCode] == [0, 1, 2, 130]
    # argparse exits 2 on a bad option: bad input reads the same whatever found it.
    with pytest.raises(SystemExit) as done:
        cli.build_parser().parse_args(['sim', '--no-such-option'])
    assert done.value.code == ExitCode.USAGE


def test_every_error_of_the_package_is_bad_input():
    """Every error class of every subpackage's errors.py derives from the one root,
    so the one place that makes exit codes needs no list of them."""
    found = []
    for path in sorted(Path(quadfloat_ros.__file__).parent.glob('*/errors.py')):
        module = importlib.import_module(f'quadfloat_ros.{path.parent.name}.errors')
        for value in vars(module).values():
            if (
                isinstance(value, type)
                and issubclass(value, Exception)
                and not issubclass(value, Warning)
            ):
                if value.__module__ == module.__name__:
                    found.append(value)
                    assert issubclass(value, QuadfloatError), value
    assert len(found) >= 30  # the package's own errors, all of them here


def test_bad_input_is_ours_or_a_file_and_nothing_else():
    assert is_bad_input(UsageError('x')) and is_bad_input(JobError('x'))
    assert is_bad_input(FileNotFoundError(2, 'No such file')) and is_bad_input(QuadfloatError())
    # Refined built-ins: handlers of the built-in keep working.
    assert issubclass(UsageError, ValueError) and issubclass(JobError, RuntimeError)
    assert not is_bad_input(ValueError('a bug')) and not is_bad_input(KeyError('k'))
    assert not is_bad_input(RuntimeError('a bug'))


def _verb(main, reads_bags=False):
    return Verb('go', help='h', description='d', add_arguments=lambda p: None, main=main,
                reads_bags=reads_bags)  # fmt: skip


def _run(verb, command='go'):
    return cli.run(argparse.Namespace(verb=verb, command=command))


def test_run_turns_bad_input_into_one_line_and_exit_2(capsys):
    def main(args):
        raise UsageError('--x 3: must be below 2')

    assert _run(_verb(main)) == ExitCode.USAGE
    captured = capsys.readouterr()
    assert captured.err == 'quadfloat go: error: --x 3: must be below 2\n'
    assert captured.out == ''


def test_run_lets_a_bug_through_and_ctrl_c_is_130():
    def bug(args):
        return {}['missing']

    with pytest.raises(KeyError):
        _run(_verb(bug))

    def interrupted(args):
        raise KeyboardInterrupt

    assert _run(_verb(interrupted)) == ExitCode.INTERRUPTED
    assert _run(_verb(lambda args: ExitCode.FAILURE)) == 1


def test_a_bag_verb_prints_each_bag_warning_once_as_one_line(capsys):
    from quadfloat_ros.bag import BagWarning

    def main(args):
        for _ in range(3):
            warnings.warn('bag b: 2 bytes of a torn chunk skipped', BagWarning, stacklevel=1)
        return ExitCode.OK

    assert _run(_verb(main, reads_bags=True), 'bag info') == 0
    assert capsys.readouterr().err == (
        'quadfloat bag info: warning: bag b: 2 bytes of a torn chunk skipped\n'
    )


def test_bag_warnings_as_lines_still_shows_other_warnings(capsys):
    with warnings.catch_warnings(record=True) as shown:
        warnings.simplefilter('always')
        with bag_warnings_as_lines('x'):
            warnings.warn('not ours', UserWarning, stacklevel=1)
    assert [str(w.message) for w in shown] == ['not ours']
    assert capsys.readouterr().err == ''


def test_add_verbs_names_each_verb_with_its_group():
    seen = []
    leaf = Verb('record', help='r', description='', add_arguments=lambda p: None,
                main=lambda a: seen.append(a.command) or 0)  # fmt: skip
    group = Verb(
        'bag',
        help='b',
        description='',
        add_arguments=lambda p: add_verbs(p, [leaf], dest='bag_verb', metavar='V', prefix='bag '),
        main=None,
    )
    parser = argparse.ArgumentParser(prog='q')
    add_verbs(parser, [group], dest='command', metavar='C')
    args = parser.parse_args(['bag', 'record'])
    assert (args.command, args.verb) == ('bag record', leaf)
    assert cli.run(args) == 0 and seen == ['bag record']
    with pytest.raises(SystemExit):
        parser.parse_args(['bag'])  # a group's verb is required


def test_the_real_parser_names_nested_verbs_and_aliases():
    parser = cli.build_parser()
    assert parser.parse_args(['bag', 'repair', 'b']).command == 'bag reindex'
    assert parser.parse_args(['teensy', 'build']).command == 'teensy build'
    assert parser.parse_args(['params']).command == 'params'
    assert [v.name for v in cli.VERBS][:3] == ['check-config', 'paper', 'params']


def test_building_the_parser_loads_no_heavy_library():
    """``--help`` must stay fast: rclpy, scipy and matplotlib are imported by a verb's
    main, never by building the parser."""
    code = (
        'import sys; from quadfloat_ros.cli.main import build_parser; build_parser(); '
        "print(sorted(m for m in ('rclpy', 'scipy', 'matplotlib', 'control') if m in sys.modules))"
    )
    done = subprocess.run(
        [sys.executable, '-c', code], capture_output=True, text=True, timeout=60, check=True
    )
    assert done.stdout.strip() == '[]'
