# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The LiDAR schedule shared by the plant and the controller."""

from quadfloat_ros.sim.closed_loop import lidar_tick_indices
from quadfloat_ros.sim.schedule import LidarSchedule


def test_33_hz_on_100_hz_samples_33_times_a_second():
    s = LidarSchedule(100.0, 33.0)
    ticks = [k for k in range(1000) if s.is_sample(k * 10_000_000)]
    assert len(ticks) == 330
    assert ticks[:5] == [0, 4, 7, 10, 13]  # due 0, 30.3, 60.6, 90.9, 121.2 ms


def test_same_ticks_as_the_closed_loop_reference():
    s = LidarSchedule(100.0, 33.0)
    assert tuple(k for k in range(3000) if s.is_sample(k * 10_000_000)) == lidar_tick_indices(
        100.0, 33.0, 3000
    )


def test_latest_before_is_strict():
    s = LidarSchedule(100.0, 33.0)
    assert s.latest_before(0) is None
    assert s.latest_before(10_000_000) == 0
    assert s.latest_before(40_000_000) == 0
    assert s.latest_before(50_000_000) == 40_000_000
