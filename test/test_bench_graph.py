# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""bench/bench_graph.py: each side runs its own command line; a run's outcome is checked."""

from pathlib import Path
import subprocess
import sys

import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / 'bench'))

import bench_graph  # noqa: E402


def _stats(**changes):
    stats = {
        'mode': 'lockstep',
        'ticks': 3000,
        'sim_time_s': 30.0,
        'latency_samples': 3000,
        'final_state': [0.0, 0.06] + [0.0] * 10,
    }
    stats.update(changes)
    return stats


def test_a_complete_run_that_moved_passes():
    assert bench_graph.check_run(_stats(), 30.0) is None


@pytest.mark.parametrize(
    ('changes', 'says'),
    [
        ({'sim_time_s': 12.5}, 'stopped at 12.5 s'),
        ({'ticks': 2999}, '2999 ticks of 3000'),
        ({'latency_samples': 1200}, '1200 answered samples'),
        # The supervisor tripped (motors off): the run exits 0 but the vehicle stays.
        ({'final_state': [0.0, 0.001] + [0.0] * 10}, 'did not move'),
    ],
)
def test_an_incomplete_or_motionless_run_is_named(changes, says):
    assert says in bench_graph.check_run(_stats(**changes), 30.0)


def test_each_side_runs_the_entry_point_of_its_own_setup_py(tmp_path):
    (tmp_path / 'setup.py').write_text(
        "entry_points={'console_scripts': ['quadfloat = old_pkg.cli:main']}\n"
    )
    side = bench_graph.Side('before', tmp_path, sys.executable)
    assert side.argv[-1] == 'import sys; from old_pkg.cli import main; sys.exit(main())'
    assert side.env({'PYTHONPATH': 'x'})['PYTHONPATH'].split(':') == [str(tmp_path), 'x']
    here = bench_graph.Side('after', ROOT, sys.executable)
    assert 'quadfloat_ros.cli.main' in here.argv[-1]
    out = subprocess.run(
        [*here.argv, '--help'], env=here.env({}), capture_output=True, text=True, check=True
    )
    assert 'sim' in out.stdout
