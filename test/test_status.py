# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""``quadfloat status``: the pure board and screen, then the command against live nodes."""

from pathlib import Path
import signal
import subprocess
import sys
import threading

from diagnostic_msgs.msg import DiagnosticArray

from quadfloat_ros.cli.status import StatusBoard, exit_code, render
from quadfloat_ros.ros import qos
from quadfloat_ros.ros.diagnostics_pub import entry_from_msg
from quadfloat_ros.safety.diagnostics import ERROR, OK, STALE, WARN, DiagnosticEntry

QUADFLOAT = Path(sys.executable).with_name('quadfloat')


def _entry(name, level, message='OK', hw='/qf1', values=()):
    return DiagnosticEntry(name, level, message, hw, tuple(values))


SUP = _entry(
    '/qf1/mixer: supervisor',
    ERROR,
    'failsafe(tilt): motors off, latched until disarm: tilt 0.4500 rad',
    values=(
        ('state', 'failsafe(tilt)'),
        ('motors_enabled', 'false'),
        ('prearm', 'ok'),
        ('last_trip', 'tilt at 1.110 s: tilt 0.4500 rad'),
        ('trips.tilt', '1'),
        ('trips.estop', '0'),
    ),
)


def test_render_worst_first_with_the_supervisor_block():
    entries = [
        _entry('/qf1/plant: health', OK),
        _entry('/qf1/imu_driver: health', WARN, 'rate_in_hz.imu/raw = 80 Hz (WARN at <= 90)'),
        SUP,
    ]
    lines = render(entries, title='quadfloat status /qf1')
    assert lines[0] == 'quadfloat status /qf1: ERROR (3 entries: 1 OK, 1 WARN, 1 ERROR)'
    assert lines[2].startswith('ERROR  /qf1/mixer: supervisor: failsafe(tilt)')
    assert lines[3].startswith('WARN   /qf1/imu_driver: health: rate_in_hz.imu/raw')
    assert lines[4] == 'OK     /qf1/plant: health: OK'
    block = lines[lines.index('/qf1/mixer: supervisor [ERROR]') :]
    assert '  state                  failsafe(tilt)' in block
    assert '  last_trip              tilt at 1.110 s: tilt 0.4500 rad' in block
    assert block[-1] == '  trips                  tilt 1'
    assert not any(line.startswith('  mission') for line in block)  # no mission, not shown
    held = _entry(
        '/qf1/mixer: supervisor',
        WARN,
        'armed: hold(mission_wall_contact): motors on',
        values=(
            ('state', 'armed'),
            ('mission', 'hold(mission_wall_contact)'),
            ('mission_detail', 'hull clearance 0.000 m'),
        ),
    )
    block = render([held])
    assert '  mission                hold(mission_wall_contact)' in block
    assert '  mission_detail         hull clearance 0.000 m' in block
    assert all(len(line) <= 99 for line in lines)
    assert exit_code(entries) == 1
    assert exit_code(entries[:2]) == 0  # WARN is not a failure
    assert exit_code([]) == 1
    assert render([]) == ['quadfloat status: no /diagnostics received yet']


def test_board_keeps_the_newest_per_name_marks_stale_and_filters_the_namespace():
    board = StatusBoard('qf1/')
    board.update([_entry('/qf1/plant: health', WARN, 'slow')], 10.0)
    board.update(
        [_entry('/qf1/plant: health', OK), _entry('/qf2/plant: health', ERROR, hw='/qf2')], 11.0
    )
    (only,) = board.entries(12.0)
    assert only.name == '/qf1/plant: health' and only.level == OK
    (stale,) = board.entries(14.5)
    assert stale.level == STALE and stale.message == 'no update for 4 s (last: OK OK)'
    assert exit_code([stale]) == 1
    assert {e.name for e in StatusBoard().entries(0.0)} == set()


def _run(env, *args, timeout=30):
    return subprocess.Popen(
        [str(QUADFLOAT), 'status', *args],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def test_once_without_a_graph_says_so_and_fails(ros_env):
    done = subprocess.run(
        [str(QUADFLOAT), 'status', '--once', '--timeout', '0.5'],
        env=ros_env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 1
    assert done.stdout.strip() == 'quadfloat status: no /diagnostics received yet'
    bad = subprocess.run(
        [str(QUADFLOAT), 'status', '--timeout', '0'], env=ros_env, capture_output=True, text=True
    )
    assert bad.returncode == 2 and '--timeout 0.0: must be > 0' in bad.stderr


def test_status_of_a_live_mixer(ros, ros_env):
    """The mixer's two entries (health, supervisor), as --once and as live plain blocks."""
    from mixer_probe import SupervisorInputs

    from quadfloat_ros.nodes.mixer import MixerNode

    node = ros.node(MixerNode, {'diagnostics.period_s': 0.2})
    arrays = ros.listen(DiagnosticArray, '/diagnostics', qos.DIAGNOSTICS)
    inputs = SupervisorInputs(ros, node)
    inputs.setpoint(0)
    inputs.tick(0)
    assert ros.spin_until(lambda: len(arrays) >= 2)
    names = [s.name for s in arrays[-1].status]
    assert names == ['/mixer: health', '/mixer: supervisor']
    health = entry_from_msg(arrays[-1].status[0])
    for key in (
        'rate_in_hz.cmd_wrench',
        'rate_in_hz.imu/data',
        'rate_in_hz.lidar/pose',
        'rate_out_hz.motors/thrust_cmd',
        'wrenches_rejected_per_s',
        'wrenches_rejected_total',
        'commands_rejected_per_s',
        'sim_time_s',
    ):
        assert key in health.as_dict(), key
    # No ticks flow: the rates are ERROR and the message names them.
    assert health.level == ERROR and 'rate_in_hz.cmd_wrench = 0 Hz' in health.message
    once = _run(ros_env, '--once', '--timeout', '20')
    assert ros.spin_until(lambda: once.poll() is not None, 40)
    out = once.stdout.read()
    assert once.returncode == 1, out + once.stderr.read()
    assert out.startswith('quadfloat status: ERROR (2 entries')
    assert 'ERROR  /mixer: health: rate_in_hz.cmd_wrench = 0 Hz' in out
    assert '/mixer: supervisor [' in out and '  state ' in out
    # Live: a plain block a second until Ctrl-C.  The first blocks may come before
    # discovery (no /diagnostics yet); wait for one with the mixer in it, then stop.
    live = _run(ros_env, '--timeout', '120')
    lines: list[str] = []

    def read():
        for line in live.stdout:
            lines.append(line)

    reader = threading.Thread(target=read, daemon=True)
    reader.start()

    def blocks():
        return ''.join(lines).split('--- ')[1:]

    def mixer_seen():
        done = blocks()[:-1]  # the newest may still be arriving
        return len(done) >= 3 and any('ERROR  /mixer: health' in b for b in done)

    assert ros.spin_until(mixer_seen, 60), blocks()
    live.send_signal(signal.SIGINT)
    assert ros.spin_until(lambda: live.poll() is not None, 20)
    reader.join(10)
    err = live.stderr.read()
    assert live.returncode == 0 and 'Traceback' not in err, err  # Ctrl-C is a normal stop
    shown = blocks()
    first = next(i for i, b in enumerate(shown) if 'ERROR  /mixer: health' in b)
    # Once seen, every later block shows it (a period of 0.2 s is far from stale).
    assert all('ERROR  /mixer: health' in b for b in shown[first:-1]), shown
    assert '\x1b[' not in ''.join(shown)  # not a terminal: no screen control
