# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The lockstep gate (sim/lockstep.py) alone: no rclpy, wall times passed in."""

from quadfloat_ros.sim.lockstep import LOG_AFTER_S, LockstepGate, StampsSeen

MS = 1_000_000


class Inputs:
    """A rule of the controller's kind: a setpoint, and the pose of the stamp before."""

    def __init__(self) -> None:
        self.setpoint = False
        self.poses: set[int] = set()
        self.answered: list[int] = []

    def missing(self, t: int) -> list[tuple[str, int | None]]:
        out: list[tuple[str, int | None]] = []
        if not self.setpoint:
            out.append(('a setpoint', None))
        if t > 0 and t - 10 * MS not in self.poses:
            out.append(('lidar/pose', t - 10 * MS))
        return out


def test_a_request_is_held_until_its_inputs_are_in_then_released_once():
    inputs = Inputs()
    gate: LockstepGate[str] = LockstepGate(inputs.missing)
    gate.hold(0, 'q0', now=0.0)
    assert list(gate.ready()) == [] and len(gate) == 1  # no setpoint yet
    inputs.setpoint = True
    assert list(gate.ready()) == [(0, 'q0')]
    assert len(gate) == 0 and list(gate.ready()) == []  # released once


def test_requests_are_released_oldest_first_and_a_newer_one_waits_behind_an_older():
    inputs = Inputs()
    inputs.setpoint = True
    gate: LockstepGate[str] = LockstepGate(inputs.missing)
    gate.hold(20 * MS, 'b', now=0.0)
    gate.hold(10 * MS, 'a', now=0.0)
    inputs.poses.add(10 * MS)  # what 20 ms needs is in, what 10 ms needs is not
    assert list(gate.ready()) == []
    inputs.poses.add(0)
    assert [t for t, _ in gate.ready()] == [10 * MS, 20 * MS]


def test_the_rule_is_asked_for_the_next_request_only_after_the_one_before_is_answered():
    # The answer to 10 ms is what 20 ms waits for (the controller's achieved wrench).
    answered: list[int] = []
    gate: LockstepGate[None] = LockstepGate(
        lambda t: (
            [] if t == 10 * MS or 10 * MS in answered else [('mixer/achieved_wrench', 10 * MS)]
        )
    )
    gate.hold(10 * MS, None, now=0.0)
    gate.hold(20 * MS, None, now=0.0)
    for t, _ in gate.ready():
        answered.append(t)
    assert answered == [10 * MS, 20 * MS]


def test_a_repeated_stamp_keeps_the_first_request_and_its_wait():
    inputs = Inputs()
    gate: LockstepGate[str] = LockstepGate(inputs.missing)
    gate.hold(0, 'first', now=0.0)
    gate.hold(0, 'again', now=5.0)
    assert len(gate) == 1
    assert gate.waiting_line(now=LOG_AFTER_S + 0.1) is not None  # waits since 0.0
    inputs.setpoint = True
    assert list(gate.ready()) == [(0, 'first')]


def test_the_watchdog_says_what_the_oldest_waits_for_only_after_log_after_s():
    inputs = Inputs()
    gate: LockstepGate[str] = LockstepGate(inputs.missing, log_after_s=1.0)
    assert gate.waiting_line(now=100.0) is None  # nothing held
    gate.hold(30 * MS, 'late', now=10.5)
    gate.hold(20 * MS, 'old', now=10.0)
    assert gate.waiting_line(now=11.0) is None  # held 1.0 s: not over
    assert gate.waiting_line(now=11.01) == (
        'lockstep: the answer to t = 0.020 s waits for a setpoint and lidar/pose stamped 0.010 s'
    )
    inputs.setpoint = True
    inputs.poses.update({10 * MS, 20 * MS})
    assert [t for t, _ in gate.ready()] == [20 * MS, 30 * MS]
    assert gate.waiting_line(now=50.0) is None


def test_stamps_seen_are_exact_per_stream_and_the_newest_keep_survive_the_trim():
    seen = StampsSeen(('imu', 'pose'), keep=4)
    seen.add('imu', 10 * MS)
    assert seen.has('imu', 10 * MS)
    assert not seen.has('pose', 10 * MS) and not seen.has('imu', 10 * MS + 1)
    for k in range(2, 10):  # 9 stamps in all: over 2 * keep, trimmed to the newest 4
        seen.add('imu', k * 10 * MS)
    assert [k for k in range(1, 10) if seen.has('imu', k * 10 * MS)] == [6, 7, 8, 9]
