# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""quadfloat sim's progress line: the formatter and when a report is written."""

import io

import pytest

from quadfloat_ros.cli.progress import PLAIN_PERIOD_S, TTY_PERIOD_S, Progress, progress_line


@pytest.mark.parametrize(
    'sim,total,wall,expected',
    [
        (20.0, 200.0, 2.5, 'sim 20.0 / 200.0 s (10 %), 8.0x real time, ETA 22 s'),
        (50.0, 200.0, 100.0, 'sim 50.0 / 200.0 s (25 %), 0.5x real time, ETA 5:00'),
        (1.0, 10000.0, 1.0, 'sim 1.0 / 10000.0 s (0 %), 1.0x real time, ETA 2:46:39'),
        (0.0, 200.0, 3.0, 'sim 0.0 / 200.0 s (0 %), -x real time, ETA -'),
        (250.0, 200.0, 10.0, 'sim 200.0 / 200.0 s (100 %), 20.0x real time, ETA 0 s'),
    ],
)
def test_progress_line(sim, total, wall, expected):
    assert progress_line(sim, total, wall) == expected


class _Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_a_terminal_gets_one_line_rewritten_in_place():
    out = _Tty()
    p = Progress(100.0, out, prefix='')
    assert p.update(1.0, 0.1)
    assert not p.update(2.0, 0.1 + 0.5 * TTY_PERIOD_S)  # too soon
    assert p.update(30.0, 0.1 + TTY_PERIOD_S)
    p.finish()
    text = out.getvalue()
    assert text.count('\n') == 1 and text.endswith('\n')
    reports = text.rstrip('\n').split('\r')[1:]
    assert [r.split(',')[0] for r in reports] == [
        'sim 1.0 / 100.0 s (1 %)',
        'sim 30.0 / 100.0 s (30 %)',
    ]
    # Each rewrite covers the previous one.
    assert len(reports[1]) >= len(reports[0])


def test_a_log_gets_plain_lines_every_tenth_or_period():
    out = io.StringIO()
    p = Progress(100.0, out, prefix='')
    written = [p.update(float(sim), 0.01 * sim) for sim in range(101)]
    # One at the start, then one at each 10 % step.
    assert sum(written) == 11
    lines = out.getvalue().splitlines()
    assert '\r' not in out.getvalue()
    assert lines[1].startswith('sim 10.0 / 100.0 s (10 %)')
    # A slow run still reports every PLAIN_PERIOD_S of wall time.
    slow = io.StringIO()
    q = Progress(1000.0, slow, prefix='')
    q.update(0.0, 0.0)
    assert not q.update(1.0, PLAIN_PERIOD_S - 1.0)
    assert q.update(2.0, PLAIN_PERIOD_S + 0.1)
    q.finish()
    assert slow.getvalue().count('\n') == 2
