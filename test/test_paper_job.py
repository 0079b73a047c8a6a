# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""A shortened end-to-end ``quadfloat paper`` run on the node graph."""

import csv
from pathlib import Path
import subprocess
import sys

import pytest
from rosprobe import unclean_markers

from quadfloat_ros.analysis import paper
from quadfloat_ros.bag import open_bag

QUADFLOAT = Path(sys.executable).with_name('quadfloat')
#: Wall seconds the shortened paper job may take before its subprocess is killed.
PAPER_RUN_TIMEOUT_S = 600
#: Wall seconds beyond the job for the rest of the test that sets up the module fixture.
SETUP_MARGIN_S = 60

# pytest-timeout (setup.cfg: 300 s) counts fixture set-up, and the whole paper job runs in
# the set-up of whichever test of this module comes first: with the default limit,
# pytest-timeout would kill the run at 300 s and the job's own timeout above could never
# fire.  Every test here gets the job's limit plus a margin.
pytestmark = [pytest.mark.timeout(PAPER_RUN_TIMEOUT_S + SETUP_MARGIN_S), pytest.mark.slow]


@pytest.fixture(scope='module')
def short_run(tmp_path_factory):
    """40 s of y step and 12 s of psi staircase: too short for y to settle (~125 s)."""
    import os

    from quadfloat_ros.ros.domains import claim_domain

    domain, lock = claim_domain()
    out = tmp_path_factory.mktemp('paper')
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_LOG_DIR=str(out / 'log'))
    try:
        proc = subprocess.run(
            [
                str(QUADFLOAT),
                'paper',
                '--out',
                str(out / 'job'),
                '--y-duration',
                '40',
                '--psi-duration',
                '12',
                '--single-process',
                '--jobs',
                '2',
            ],
            env=env,
            capture_output=True,
            text=True,
            timeout=PAPER_RUN_TIMEOUT_S,
        )
    finally:
        lock.close()
    return proc, out / 'job'


def test_writes_table1_csv_with_every_metric(short_run):
    _proc, out = short_run
    with open(out / 'table1.csv') as f:
        rows = list(csv.DictReader(f))
    assert list(rows[0]) == [
        'signal',
        'metric',
        'paper_sim',
        'paper_exp',
        'ours',
        'deviation_pct',
        'ours_exp',
        'deviation_exp_pct',
    ]
    assert [(r['signal'], r['metric']) for r in rows] == [
        (r.signal, r.metric) for r in paper.TABLE_1
    ]
    by_key = {(r['signal'], r['metric']): r for r in rows}
    # The fast metrics are already right on a short run (the paper's simulation column).
    for key in (
        ('y', 'rise_time_0_100_s'),
        ('y', 'peak_time_s'),
        ('y', 'peak'),
        ('psi', 'rise_time_0_100_s'),
        ('psi', 'peak_time_s'),
        ('psi', 'peak'),
    ):
        assert abs(float(by_key[key]['deviation_pct'])) <= 20.0, by_key[key]
    # The paper's parentheses: the experiment's y never settled.
    assert by_key[('y', 'settling_time_2pct_s')]['paper_exp'] == '(71.35)'


def test_fails_naming_the_metric_out_of_tolerance(short_run):
    proc, _ = short_run
    # 40 s is far too short for the 2 % settling of y (148 s in the paper).
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert 'y settling_time_2pct_s' in proc.stderr
    assert 'psi peak' not in proc.stderr


def test_ends_cleanly(short_run):
    # Seven graph runs (five on paper-sim, the two control runs again on the default
    # configuration), each ended by its scenario: no traceback, no fatal log, no use
    # of a dead ROS context in anything the job or its nodes printed.
    proc, out = short_run
    logs = sorted((out / 'bags').glob('*.log'))  # each run's own output
    assert len(logs) == 7, logs
    for text in [proc.stdout + proc.stderr] + [log.read_text() for log in logs]:
        assert not unclean_markers(text), text


def test_plots_and_bags_of_every_run(short_run):
    _, out = short_run
    for name in ('y_step', 'psi_staircase', 'roll-impulse', 'pitch-impulse', 'yaw-impulse'):
        png = out / f'{name}.png'
        assert png.is_file() and png.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n', name
        svg = png.with_suffix('.svg')  # the vector twin, for print
        assert svg.is_file() and b'<svg' in svg.read_bytes()[:1000], name
    for name in ('y-step', 'psi-staircase', 'roll-impulse', 'pitch-impulse', 'yaw-impulse'):
        with open_bag(out / 'bags' / name) as bag:
            assert bag.topics['/sim/ground_truth'].message_count > 0
            assert '/motors/thrust_cmd' in bag.topics


def test_refuses_to_overwrite_an_earlier_run(short_run):
    _, out = short_run
    proc = subprocess.run(
        [str(QUADFLOAT), 'paper', '--out', str(out)], capture_output=True, text=True, timeout=60
    )
    assert proc.returncode == 2 and 'earlier run' in proc.stderr


def test_time_limits_are_consistent(request):
    """The job's own timeout must be able to fire before pytest-timeout's."""
    marker = request.node.get_closest_marker('timeout')
    limit = float(marker.args[0]) if marker else float(request.config.getini('timeout'))
    # 30 s at least for the rest of the set-up (domain claim, reading the results).
    assert limit >= PAPER_RUN_TIMEOUT_S + 30, (
        f"pytest-timeout {limit} s leaves the job's {PAPER_RUN_TIMEOUT_S} s no time to fire"
    )


def test_runs_at_once_need_a_domain_each(tmp_path, capsys):
    from quadfloat_ros.cli.main import main

    assert main(['paper', '--out', str(tmp_path), '--jobs', '2', '--domain-id', '5']) == 2
    err = capsys.readouterr().err
    assert '--jobs 2 with --domain-id: runs at once need a domain each' in err
    assert main(['paper', '--out', str(tmp_path), '--jobs', '0']) == 2
    assert '--jobs 0: must be at least 1' in capsys.readouterr().err
