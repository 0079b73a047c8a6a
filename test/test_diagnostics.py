# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Diagnostics helpers (safety/diagnostics.py): rates over a window of sim time, levels by
thresholds, and the supervisor's entry with its documented keys."""

import math

import pytest

from quadfloat_ros.params import load_config
from quadfloat_ros.safety import diagnostics as dg
from quadfloat_ros.safety.diagnostics import (
    ERROR,
    OK,
    STALE,
    WARN,
    DiagnosticEntry,
    DiagnosticsError,
    Metric,
    RateMeter,
    Threshold,
    event_rate_metric,
    rate_metric,
    status_from_metrics,
    summary_lines,
    supervisor_status,
)
from quadfloat_ros.safety.supervisor import REJECTIONS, TRIP_CAUSES, Supervisor

CFG = load_config()
NS = 1_000_000_000
MS = 1_000_000


def test_levels_are_the_diagnostic_status_bytes():
    # diagnostic_msgs/DiagnosticStatus: OK=0, WARN=1, ERROR=2, STALE=3
    assert (OK, WARN, ERROR, STALE) == (0, 1, 2, 3)
    with pytest.raises(DiagnosticsError, match='level = 7'):
        DiagnosticEntry('x', 7, 'bad')


# --------------------------------------------------------------------------------------
# Rate meter
# --------------------------------------------------------------------------------------


def test_a_steady_stream_reads_its_rate_from_the_first_window_on():
    meter = RateMeter(window_s=1.0)
    for k in range(301):  # 100 Hz for 3 s, events at 0, 10 ms, ...
        t = k * 10 * MS
        meter.record(t)
        if k > 0:
            assert meter.rate_hz(t) == pytest.approx(100.0), t
    assert meter.total == 301
    assert meter.count(3 * NS) == 100


def test_the_rate_falls_when_the_stream_stops_and_is_zero_a_window_later():
    meter = RateMeter(window_s=1.0)
    for k in range(201):
        meter.record(k * 10 * MS)  # until 2.0 s
    assert meter.rate_hz(2 * NS) == pytest.approx(100.0)
    assert meter.rate_hz(2 * NS + 500 * MS) == pytest.approx(50.0)
    assert meter.rate_hz(3 * NS) == 0.0
    assert meter.total == 201


def test_rate_meter_window_edges_and_batches():
    meter = RateMeter(window_s=0.5, start_ns=10 * NS)
    assert meter.rate_hz(10 * NS) == 0.0  # no time has passed
    meter.record(10 * NS + 100 * MS, count=5)
    meter.record(10 * NS + 600 * MS, count=0)  # nothing
    assert meter.count(10 * NS + 100 * MS) == 5
    assert meter.rate_hz(10 * NS + 250 * MS) == pytest.approx(5 / 0.25)
    assert meter.count(10 * NS + 600 * MS - 1) == 5  # (now - 0.5 s, now]
    assert meter.count(10 * NS + 600 * MS) == 0
    assert meter.count(10 * NS) == 0  # older now: the newest one is used
    assert meter.total == 5
    with pytest.raises(DiagnosticsError, match='window_s'):
        RateMeter(window_s=0.0)
    with pytest.raises(DiagnosticsError, match='integer time in ns'):
        meter.record(1.5)  # type: ignore[arg-type]
    with pytest.raises(DiagnosticsError, match='count'):
        meter.record(0, count=-1)


# --------------------------------------------------------------------------------------
# Thresholds and entries
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    'value, level',
    [
        (0, OK),
        (0.9, OK),
        (1, WARN),
        (4.99, WARN),
        (5, ERROR),
        (100, ERROR),
        (math.nan, ERROR),
        (math.inf, ERROR),
    ],
)
def test_a_count_threshold(value, level):
    assert Threshold(warn=1, error=5).level(value) == level


@pytest.mark.parametrize(
    'value, level',
    [
        (100, OK),
        (90.01, OK),
        (90, WARN),
        (50.01, WARN),
        (50, ERROR),
        (0, ERROR),
        (math.nan, ERROR),
    ],
)
def test_a_rate_threshold(value, level):
    assert Threshold(warn=90, error=50, above=False).level(value) == level


def test_thresholds_must_be_ordered():
    with pytest.raises(DiagnosticsError, match='below warn'):
        Threshold(warn=5, error=1)
    with pytest.raises(DiagnosticsError, match='above warn'):
        Threshold(warn=50, error=90, above=False)
    with pytest.raises(DiagnosticsError, match='finite'):
        Threshold(warn=math.nan, error=1)


def test_an_entry_takes_the_worst_level_and_names_every_metric_that_is_not_ok():
    metrics = [
        Metric('rate_in_hz.imu/raw', 99.0, Threshold(90, 50, above=False), 'Hz'),
        Metric('deadline_misses_per_s', 2.0, Threshold(1, 5), '1/s'),
        Metric('rejected_per_s', 7.0, Threshold(1, 5), '1/s'),
        Metric('ticks', 6000),
    ]
    entry = status_from_metrics(
        'plant: rates',
        metrics,
        hardware_id='/qf1',
        values=[('deadline_misses_total', 12), ('mode', 'lockstep')],
    )
    assert entry.level == ERROR and entry.level_name == 'ERROR'
    assert entry.message == (
        'rejected_per_s = 7 1/s (ERROR at >= 5); deadline_misses_per_s = 2 1/s (WARN at >= 1)'
    )
    assert entry.as_dict() == {
        'rate_in_hz.imu/raw': '99',
        'deadline_misses_per_s': '2',
        'rejected_per_s': '7',
        'ticks': '6000',
        'deadline_misses_total': '12',
        'mode': 'lockstep',
    }
    assert entry.hardware_id == '/qf1'
    assert status_from_metrics('plant: rates', metrics[:1] + metrics[3:]).message == 'OK'
    assert status_from_metrics('empty', []).level == OK
    with pytest.raises(KeyError, match='nope'):
        entry.value('nope')


def test_rate_and_event_metrics_from_meters():
    imu = RateMeter()
    misses = RateMeter()
    for k in range(100):
        t = k * 10 * MS
        if k % 5:  # 80 % of the 100 Hz samples arrive
            imu.record(t)
    for t in (200 * MS, 700 * MS):
        misses.record(t)
    now = 990 * MS
    rate = rate_metric('rate_in_hz.imu/raw', imu, now, 100.0)
    assert rate.value == pytest.approx(80 / 0.99)
    assert rate.level == WARN
    assert rate_metric('r', imu, now, 100.0, warn_fraction=0.7).level == OK
    assert rate_metric('r', imu, now, 200.0).level == ERROR
    missed = event_rate_metric('deadline_misses_per_s', misses, now, warn_per_s=1, error_per_s=10)
    assert missed.value == pytest.approx(2 / 0.99) and missed.level == WARN
    # a second later nothing was missed any more: back to OK
    assert event_rate_metric('d', misses, 2 * NS, warn_per_s=1, error_per_s=10).level == OK
    with pytest.raises(DiagnosticsError, match='expected_hz'):
        rate_metric('r', imu, now, 0.0)
    with pytest.raises(DiagnosticsError, match='error_fraction'):
        rate_metric('r', imu, now, 100.0, warn_fraction=0.3, error_fraction=0.5)


def test_values_are_formatted_as_diagnostics_strings():
    assert [dg.format_value(v) for v in (True, False, None, 3, 0.1 + 0.2, 'x', 1e-9)] == [
        'true',
        'false',
        'none',
        '3',
        '0.3',
        'x',
        '1e-09',
    ]


def test_summary_lines_put_the_worst_first():
    entries = [
        DiagnosticEntry('b', OK, 'fine'),
        DiagnosticEntry('a', ERROR, 'x' * 200),
        DiagnosticEntry('c', WARN, 'hm'),
    ]
    lines = summary_lines(entries, width=40)
    assert [line.split()[0] for line in lines] == ['ERROR', 'WARN', 'OK']
    assert len(lines[0]) == 40 and lines[0].endswith('...')
    assert lines[2] == 'OK     b: fine'


# --------------------------------------------------------------------------------------
# The supervisor's entry
# --------------------------------------------------------------------------------------


def _ready(sup, t):
    sup.imu_sample(t, 0.0, 0.0)
    sup.lidar_range('front', t, 0.75)
    sup.lidar_range('left', t, 0.75)
    sup.position_sample(t, 0.0, 0.0, True)
    sup.setpoint_sample(0)
    sup.set_boundary_ready(True)


def _entry(sup):
    return supervisor_status(sup.status(), name='mixer: supervisor', hardware_id='/qf1')


def test_the_supervisor_entry_has_every_documented_key_in_every_state():
    sup = Supervisor.from_config(CFG.replace('supervisor', auto_arm=False))
    keys = set()
    for key in dg.SUPERVISOR_KEYS:
        if key == 'trips.<cause>':
            keys |= {f'trips.{c}' for c in TRIP_CAUSES}
        elif key == 'commands_rejected.<reason>':
            keys |= {f'commands_rejected.{r}' for r in REJECTIONS}
        else:
            keys.add(key)
    seen = []
    entry = _entry(sup)
    seen.append((entry.level, entry.message))
    assert [k for k, _ in entry.values] == list(dict(entry.values))  # no key twice
    assert set(entry.as_dict()) == keys
    assert entry.value('prearm') == 'clock: no sim time yet'
    sup.step(0)
    entry = _entry(sup)
    assert (entry.level, entry.message) == (WARN, 'disarmed: pre-arm: IMU: no sample yet')
    assert entry.value('prearm_check') == 'imu'
    _ready(sup, 0)
    sup.step(0)
    entry = _entry(sup)
    assert (entry.level, entry.message) == (OK, 'disarmed: ready to arm')
    assert entry.value('prearm') == 'ok' and entry.value('prearm_check') == 'none'
    sup.request_arm(0)
    entry = _entry(sup)
    assert (entry.level, entry.message) == (OK, 'armed')
    assert entry.value('state') == 'armed' and entry.value('armed_since_s') == '0'
    assert entry.value('motors_enabled') == 'true'
    assert entry.value('last_trip') == 'none'
    assert set(entry.as_dict()) == keys and entry.hardware_id == '/qf1'


def test_supervisor_entry_levels_follow_the_state_and_name_the_cause():
    sup = Supervisor.from_config(CFG.replace('supervisor', auto_arm=False))
    _ready(sup, 0)
    sup.request_arm(0)
    for k in range(1, 30):  # LiDAR gone: stage 1 after 0.2 s
        t = k * 10 * MS
        sup.imu_sample(t, 0.0, 0.0)
        sup.step(t)
    entry = _entry(sup)
    assert entry.level == WARN
    assert entry.message.startswith('failsafe(lidar_lost): position loop off')
    assert 'no valid LiDAR position for 0.210 s' in entry.message
    assert entry.value('position_loop_enabled') == 'false'
    assert entry.value('motors_enabled') == 'true'
    sup.imu_sample(300 * MS, 0.45, 0.0)  # and now it tips over
    entry = _entry(sup)
    assert entry.level == ERROR
    assert entry.message.startswith(
        'failsafe(tilt): motors off, latched until disarm: '
        'tilt 0.4500 rad > supervisor.max_tilt_rad = 0.3 rad'
    )
    assert entry.value('cause') == 'tilt'
    assert entry.value('trips.tilt') == '1' and entry.value('trips.lidar_lost') == '1'
    assert entry.value('last_trip_cause') == 'tilt'
    assert entry.value('last_trip_time_s') == '0.3'
    assert entry.value('last_trip').startswith('tilt at 0.300 s: tilt 0.4500 rad')
    sup.estop(310 * MS)
    entry = _entry(sup)
    assert entry.level == ERROR
    assert entry.message.startswith('estop: motors off, latched until reset_estop')
    assert entry.value('state') == 'estop' and entry.value('trips.estop') == '1'
    sup.reset_estop(320 * MS)
    entry = _entry(sup)
    assert entry.level == WARN and entry.message.startswith('disarmed: pre-arm:')
    assert entry.value('last_trip_cause') == 'estop'  # kept after the reset


def test_rejected_commands_show_in_the_supervisor_entry():
    sup = Supervisor.from_config(CFG)
    _ready(sup, 0)
    sup.filter_thrust(0, 0, (math.nan, 0.0, 0.0, 0.0))
    sup.filter_thrust(0, 0, (0.5,) * 4)
    sup.filter_thrust(50 * MS, 0, (0.5,) * 4)  # 50 ms old: fresh
    sup.filter_thrust(200 * MS, 0, (0.5,) * 4)  # 200 ms old: stale
    entry = _entry(sup)
    assert entry.value('commands_rejected.command_invalid') == '1'
    assert entry.value('commands_rejected.command_stale') == '1'
    assert entry.value('commands_passed') == '2'
