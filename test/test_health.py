# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""NodeHealth: rates on sim time, fault rates, levels by the diagnostics thresholds."""

import pytest

from quadfloat_ros.params import ConfigError, DiagnosticsParams, build_section
from quadfloat_ros.safety.diagnostics import ERROR, OK, WARN, DiagnosticsError, RateMeter
from quadfloat_ros.safety.health import HealthThresholds, NodeHealth

MS = 1_000_000


def _health() -> NodeHealth:
    h = NodeHealth('/qf1/plant: health', hardware_id='/qf1')
    h.add_input('motors/thrust_cmd', expected_hz=100.0)
    h.add_output('imu/raw', expected_hz=100.0)
    h.add_input('setpoint')
    h.add_fault('deadline_misses')
    return h


def test_healthy_rates_are_ok_and_keys_complete() -> None:
    h = _health()
    for k in range(201):  # 2 s of 100 Hz ticks
        h.seen_in('motors/thrust_cmd', 10 * MS * k)
        h.seen_out('imu/raw', 10 * MS * k)
    e = h.entry(2000 * MS)
    assert e.level == OK, e.message
    d = e.as_dict()
    assert float(d['rate_in_hz.motors/thrust_cmd']) == pytest.approx(100.0)
    assert float(d['rate_out_hz.imu/raw']) == pytest.approx(100.0)
    assert d['rate_in_hz.setpoint'] == '0'
    assert d['deadline_misses_per_s'] == '0'
    assert d['deadline_misses_total'] == '0'
    assert float(d['sim_time_s']) == pytest.approx(2.0)
    assert e.hardware_id == '/qf1'


def test_a_stopped_input_turns_error_and_is_named() -> None:
    h = _health()
    for k in range(101):
        h.seen_in('motors/thrust_cmd', 10 * MS * k)
        h.seen_out('imu/raw', 10 * MS * k)
    for k in range(101, 201):
        h.seen_out('imu/raw', 10 * MS * k)
    e = h.entry(2000 * MS)
    assert e.level == ERROR
    assert e.message.startswith('rate_in_hz.motors/thrust_cmd = 0 Hz (ERROR at <= 50)')


def test_a_slow_input_warns() -> None:
    h = _health()
    for k in range(201):
        h.seen_out('imu/raw', 10 * MS * k)
        if k % 5:  # 80 % of the samples
            h.seen_in('motors/thrust_cmd', 10 * MS * k)
    e = h.entry(2000 * MS)
    assert e.level == WARN, e.message


def test_fault_rates_warn_then_error_and_fade() -> None:
    h = _health()
    h.fault('deadline_misses', 500 * MS)
    assert h.entry(1000 * MS, ()).as_dict()['deadline_misses_per_s'] == '1'
    levels = {m.key: m.level for m in h.metrics(1000 * MS)}
    assert levels['deadline_misses_per_s'] == WARN
    h.fault('deadline_misses', 900 * MS, count=10)
    assert {m.key: m.level for m in h.metrics(1000 * MS)}['deadline_misses_per_s'] == ERROR
    # A second later the window has moved on; the total stays.
    later = h.entry(2500 * MS)
    assert later.as_dict()['deadline_misses_per_s'] == '0'
    assert later.as_dict()['deadline_misses_total'] == '11'


def test_thresholds_from_the_diagnostics_section() -> None:
    params = build_section(
        DiagnosticsParams, {'fault_warn_per_s': 5.0, 'fault_error_per_s': 50.0}, 'diagnostics'
    )
    th = HealthThresholds.of(params)
    assert th.fault_warn_per_s == 5.0 and th.window_s == 1.0
    h = NodeHealth('n', thresholds=th)
    h.add_fault('x')
    h.fault('x', 100 * MS, count=4)
    assert h.entry(1000 * MS).level == OK


def test_bad_diagnostics_section_names_the_key() -> None:
    with pytest.raises(ConfigError, match='diagnostics.rate_error_fraction'):
        build_section(
            DiagnosticsParams,
            {'rate_warn_fraction': 0.4, 'rate_error_fraction': 0.5},
            'diagnostics',
        )


def test_unknown_topic_or_fault_is_named() -> None:
    h = _health()
    with pytest.raises(DiagnosticsError, match="'imu/data' is not a topic"):
        h.seen_in('imu/data', 0)
    with pytest.raises(DiagnosticsError, match="'misses' is not a fault"):
        h.fault('misses', 0)


def test_rate_meter_memory_is_bounded_without_reads() -> None:
    m = RateMeter(1.0, 0)
    for k in range(100_000):
        m.record(10 * MS * k)
    assert len(m._events) <= 201
    assert m.total == 100_000
    assert m.rate_hz(10 * MS * 99_999) == pytest.approx(100.0)
