# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The supervisor (safety/supervisor.py) against closed-form trip times.

* arming: every pre-arm check refuses with its own reason; disarm always accepted;
* disarmed, e-stopped or failed safe: every command comes out as zero thrust;
* tilt beyond 0.3 rad: zero thrust on the very sample that crosses;
* IMU stopped, LiDAR stopped (both stages), outside the bounds: each trips at the first
  evaluation after (or, for the bounds, at) stamp + timeout, is reported once and
  counted;
* e-stop latches through re-arm attempts until reset; failsafes latch until disarm;
* auto-arm arms once; non-finite and stale commands give zero thrust;
* the pure closed loop (sim/closed_loop.py) recorded and replayed through the
  supervisor: the paper's y step never trips it, a large roll impulse trips the tilt
  failsafe on the tick of the crossing.
"""

import math

import numpy as np
import pytest

from quadfloat_ros.control.estimation import estimate_planar_position
from quadfloat_ros.model.environment import Environment
from quadfloat_ros.model.geometry import quaternion_from_euler
from quadfloat_ros.model.sensors import LidarModel
from quadfloat_ros.params import ConfigError, load_config
from quadfloat_ros.safety import supervisor as sv
from quadfloat_ros.safety.supervisor import (
    ARMED,
    DISARMED,
    ESTOP,
    FAILSAFE,
    Bounds,
    Supervisor,
    SupervisorError,
    tilt_from_quaternion,
    tilt_rad,
)
from quadfloat_ros.sim.closed_loop import simulate
from quadfloat_ros.sim.scenario import build_scenario
from quadfloat_ros.sim.schedule import LidarSchedule

CFG = load_config()
NS = 1_000_000_000
TICK = int(round(NS / CFG.plant.control_rate_hz))  # 10 ms
HOVER = (0.6, 0.6, 0.6, 0.6)
RANGE_M = 0.75  # pool radius: wall ahead and left
ZERO = (0.0, 0.0, 0.0, 0.0)


def make(auto_arm=False, config=CFG, **changes):
    cfg = config.replace('supervisor', auto_arm=auto_arm, **changes)
    return Supervisor.from_config(cfg)


def ns(seconds):
    return int(round(seconds * NS))


def feed(sup, t, roll=0.0, pitch=0.0, xy=(0.0, 0.0), valid=True, imu=True, lidar=True):
    """The samples of one tick: IMU, both ranges and the position, all stamped t."""
    if imu:
        sup.imu_sample(t, roll, pitch)
    if lidar:
        sup.lidar_range('front', t, RANGE_M)
        sup.lidar_range('left', t, RANGE_M)
        sup.position_sample(t, xy[0], xy[1], valid)


def ready(sup, t=0):
    """Everything the pre-arm checks want, stamped t."""
    feed(sup, t)
    sup.setpoint_sample(t)
    sup.set_boundary_ready(True)
    return sup


def armed(**changes):
    sup = ready(make(**changes))
    accepted, reason = sup.request_arm(0)
    assert accepted, reason
    sup.pop_events()
    return sup


def trips(events, cause=None):
    return [e for e in events if e.kind == 'trip' and (cause is None or e.cause == cause)]


def first_tick_after(stamp_ns, timeout_s):
    """Closed form: the first tick t with t - stamp > timeout (ticks are k * TICK)."""
    return (stamp_ns + ns(timeout_s)) // TICK * TICK + TICK


# --------------------------------------------------------------------------------------
# Configuration and geometry
# --------------------------------------------------------------------------------------


def test_supervisor_section_defaults_and_rules():
    p = CFG.supervisor
    assert p.max_tilt_rad == 0.3  # the paper's limit
    assert p.auto_arm is True  # the sim bringup arms by itself
    assert p.lidar_motors_off_timeout_s > p.lidar_timeout_s
    assert p.lidar_timeout_s == CFG.controller.sensor_timeout_s
    with pytest.raises(ConfigError, match='supervisor.arm_max_tilt_rad.*must not exceed'):
        CFG.replace('supervisor', arm_max_tilt_rad=0.4)
    with pytest.raises(ConfigError, match='supervisor.lidar_motors_off_timeout_s.*must exceed'):
        CFG.replace('supervisor', lidar_motors_off_timeout_s=0.2)
    with pytest.raises(ConfigError, match='supervisor.max_tilt_rad'):
        CFG.replace('supervisor', max_tilt_rad=0.0)
    with pytest.raises(ConfigError, match='supervisor.auto_arm'):
        CFG.replace('supervisor', auto_arm='yes')


@pytest.mark.parametrize(
    'roll, pitch', [(0.0, 0.0), (0.2, 0.0), (0.0, -0.25), (0.2, 0.1), (-0.3, 0.3), (1.0, -0.5)]
)
def test_tilt_is_the_angle_of_body_z_from_vertical(roll, pitch):
    expected = math.acos(math.cos(roll) * math.cos(pitch))
    assert tilt_rad(roll, pitch) == pytest.approx(expected, abs=1e-12)
    for yaw in (0.0, 1.0, -2.5):
        x, y, z, w = quaternion_from_euler(roll, pitch, yaw)
        assert tilt_from_quaternion(x, y, z, w) == pytest.approx(expected, abs=1e-12)
        assert tilt_from_quaternion(3 * x, 3 * y, 3 * z, 3 * w) == pytest.approx(
            expected, abs=1e-12
        )
    assert tilt_rad(roll, 0.0) == pytest.approx(abs(roll), abs=1e-15)  # exact near 0


def test_bounds_keep_the_whole_hull_inside_the_pool_and_the_pipe():
    hull = CFG.vehicle.hull_radius_m
    pool = Bounds.from_config(CFG)
    radius = 0.5 * CFG.environment.pool_diameter_m
    assert pool.clearance_m(0.0, 0.0) == pytest.approx(radius - hull)
    edge = radius - hull
    assert pool.clearance_m(edge, 0.0) == pytest.approx(0.0, abs=1e-15)
    assert pool.clearance_m(0.0, -(edge + 0.01)) == pytest.approx(-0.01)
    assert pool.clearance_m(edge / math.sqrt(2), edge / math.sqrt(2)) == pytest.approx(0.0)
    pipe_cfg = CFG.replace('environment', geometry='pipe')
    pipe = Bounds.from_config(pipe_cfg)
    half = Environment(pipe_cfg.environment).water_half_width_m
    r, d = 0.5 * pipe_cfg.environment.pipe_diameter_m, pipe_cfg.environment.pipe_water_depth_m
    assert half == pytest.approx(math.sqrt(r * r - (r - d) ** 2))
    for x in (0.0, 100.0, -1e4):  # endless along odom x
        assert pipe.clearance_m(x, 0.0) == pytest.approx(half - hull)
        assert pipe.clearance_m(x, -(half - hull)) == pytest.approx(0.0, abs=1e-15)
    with pytest.raises(SupervisorError, match='hull_radius_m'):
        Bounds(Environment(CFG.environment), 0.0)


# --------------------------------------------------------------------------------------
# Arming
# --------------------------------------------------------------------------------------


def test_arming_is_accepted_when_every_check_passes():
    sup = ready(make())
    assert sup.prearm_failure(0) is None
    result = sup.request_arm(0)
    assert (result.accepted, result.reason, result.check) == (True, 'armed', '')
    assert sup.state == ARMED and sup.motors_enabled
    assert tuple(sup.request_arm(TICK)) == (True, 'already armed')
    events = sup.pop_events()
    assert [(e.kind, e.stamp_ns) for e in events] == [('armed', 0)]
    assert sup.pop_events() == ()  # each event is handed out once


def _trip_tilt(sup):
    sup.request_arm(0)
    sup.imu_sample(TICK, 0.5, 0.0)


# (name, how the ready state is spoiled, now, check, text in the reason)
REFUSALS = [
    ('estop latched', lambda s: s.estop(0), 0, 'estop', 'e-stop latched'),
    ('failsafe latched', _trip_tilt, TICK, 'failsafe', 'failsafe(tilt) latched: disarm'),
    ('no IMU', lambda s: None, 0, 'imu', 'IMU: no sample yet'),
    (
        'IMU not finite',
        lambda s: s.imu_sample(0, math.nan, 0.0),
        0,
        'imu',
        'IMU: the newest sample is not finite',
    ),
    (
        'IMU message not finite',
        lambda s: s.imu_sample(0, 0.0, 0.0, finite=False),
        0,
        'imu',
        'not finite',
    ),
    ('IMU stale', lambda s: None, ns(0.1) + 1, 'imu', 'IMU: no sample for 0.100 s'),
    (
        'tilted',
        lambda s: s.imu_sample(0, 0.08, 0.08),
        0,
        'attitude',
        'attitude: tilt 0.1131 rad > supervisor.arm_max_tilt_rad = 0.1 rad',
    ),
    ('no front range', lambda s: None, 0, 'lidar_front', 'LiDAR front: no range yet'),
    (
        'front beyond range',
        lambda s: s.lidar_range('front', 0, math.inf),
        0,
        'lidar_front',
        'LiDAR front: range inf is not finite',
    ),
    (
        'left below range',
        lambda s: s.lidar_range('left', 0, -math.inf),
        0,
        'lidar_left',
        'LiDAR left: range -inf is not finite',
    ),
    ('no left range', lambda s: None, 0, 'lidar_left', 'LiDAR left: no range yet'),
    ('no position', lambda s: None, 0, 'position', 'position: no LiDAR position yet'),
    (
        'position not valid',
        lambda s: s.position_sample(0, 0.0, 0.0, False),
        0,
        'position',
        'position: the newest LiDAR position is not valid',
    ),
    (
        'hull past the wall',
        lambda s: s.position_sample(0, 0.6, 0.0, True),
        0,
        'bounds',
        'bounds: at (0.600, 0.000) m the hull reaches 0.027 m past the pool wall',
    ),
    ('no setpoint', lambda s: None, 0, 'setpoint', 'setpoint: none yet'),
    (
        'setpoint only later',
        lambda s: s.setpoint_sample(ns(5.0)),
        0,
        'setpoint',
        'setpoint: none yet',
    ),
    (
        'boundary not ready',
        lambda s: s.set_boundary_ready(False),
        0,
        'boundary',
        'boundary: the plant or bridge has not reported ready',
    ),
]


def _spoiled(name, spoil):
    """A supervisor with every input but the one the case is about, then ``spoil``."""
    sup = make()
    if name not in ('no IMU',):
        sup.imu_sample(0, 0.0, 0.0)
    if name != 'no front range':
        sup.lidar_range('front', 0, RANGE_M)
    if name != 'no left range':
        sup.lidar_range('left', 0, RANGE_M)
    if name != 'no position':
        sup.position_sample(0, 0.0, 0.0, True)
    if name not in ('no setpoint', 'setpoint only later'):
        sup.setpoint_sample(0)
    sup.set_boundary_ready(True)
    if name == 'IMU stale':  # everything else fresh at the later time
        t = ns(0.1) + 1
        sup.lidar_range('front', t, RANGE_M)
        sup.lidar_range('left', t, RANGE_M)
        sup.position_sample(t, 0.0, 0.0, True)
    spoil(sup)
    return sup


@pytest.mark.parametrize(
    'name, spoil, now, check, text', REFUSALS, ids=[case[0] for case in REFUSALS]
)
def test_each_failed_prearm_check_refuses_arming_with_its_reason(name, spoil, now, check, text):
    sup = _spoiled(name, spoil)
    sup.pop_events()
    before = sup.status().arm_refusals
    result = sup.request_arm(now)
    accepted, reason = result
    assert not accepted
    assert result.check == check
    assert text in reason, reason
    assert sup.state != ARMED
    assert sup.status().arm_refusals == before + 1
    assert [(e.kind, e.message) for e in sup.pop_events()] == [('arm_refused', reason)]
    assert sup.filter_thrust(now, now, HOVER).thrusts_n == ZERO


def test_in_a_pipe_a_ranger_seeing_nothing_within_range_may_arm():
    # Looking along a pipe the front ranger sees nothing within its range: +inf (REP
    # 117) is a live reading there, not a fault; -inf (something on the lens) and NaN
    # still refuse, and in the pool (every beam meets the wall) +inf refuses as above.
    pipe = CFG.replace('environment', geometry='pipe')
    for value, accepted in ((math.inf, True), (-math.inf, False), (math.nan, False)):
        sup = ready(make(config=pipe))
        sup.lidar_range('front', 0, value)
        result = sup.request_arm(0)
        assert result.accepted == accepted, (value, result)
        if not accepted:
            assert result.check == 'lidar_front'


@pytest.mark.parametrize('sensor', ['front', 'left'])
def test_a_stale_lidar_refuses_arming(sensor):
    sup = ready(make())
    t = ns(0.2) + 1
    sup.imu_sample(t, 0.0, 0.0)
    sup.position_sample(t, 0.0, 0.0, True)
    other = 'left' if sensor == 'front' else 'front'
    sup.lidar_range(other, t, RANGE_M)
    result = sup.request_arm(t)
    assert not result.accepted and result.check == f'lidar_{sensor}'
    assert (
        f'LiDAR {sensor}: no range for 0.200 s (supervisor.lidar_timeout_s = 0.2 s)'
        in result.reason
    )
    sup.lidar_range(sensor, t, RANGE_M)
    sup.position_sample(0, 0.0, 0.0, True)  # older than the one held: ignored
    assert sup.request_arm(t).accepted


def test_a_stale_position_refuses_arming():
    sup = ready(make())
    t = ns(0.2) + 1
    sup.imu_sample(t, 0.0, 0.0)
    sup.lidar_range('front', t, RANGE_M)
    sup.lidar_range('left', t, RANGE_M)
    sup.position_sample(t, 0.0, 0.0, False)  # a sample, but not a valid one
    result = sup.request_arm(t)
    assert result.check == 'position' and 'not valid' in result.reason
    sup.position_sample(t - 1, 0.0, 0.0, True)  # older than the newest: stays invalid
    assert sup.request_arm(t).check == 'position'


def test_disarm_is_always_accepted():
    sup = make()
    assert tuple(sup.disarm(0)) == (True, 'already disarmed')
    sup = armed()
    assert tuple(sup.disarm(TICK)) == (True, 'disarmed')
    assert sup.state == DISARMED
    assert [e.kind for e in sup.pop_events()] == ['disarmed']
    sup = armed()
    sup.imu_sample(TICK, 0.5, 0.0)
    assert sup.state == FAILSAFE
    assert sup.disarm(TICK).accepted and sup.state == DISARMED
    sup.estop(TICK)
    result = sup.disarm(TICK)
    assert result.accepted and 'e-stop stays latched' in result.reason
    assert sup.state == ESTOP


# --------------------------------------------------------------------------------------
# Nothing reaches the motors unless armed
# --------------------------------------------------------------------------------------

COMMANDS = [
    HOVER,
    (8.0, 8.0, 8.0, 8.0),
    (0.0, 8.0, 0.0, 8.0),
    (-1.0, 20.0, 3.0, 0.5),
    (1e-9, 0.0, 0.0, 0.0),
]


def test_disarmed_every_command_is_zero_whatever_is_asked():
    sup = ready(make())  # every check passes, but nobody armed it
    for k in range(200):
        t = k * TICK
        feed(sup, t)
        for cmd in COMMANDS:
            out = sup.filter_thrust(t, t, cmd)
            assert out.thrusts_n == ZERO
            assert not out.motors_enabled and out.state == DISARMED
    assert sup.state == DISARMED
    assert sup.status().commands_passed == 0


def test_armed_commands_pass_unchanged():
    sup = armed()
    for k in range(1, 50):
        t = k * TICK
        feed(sup, t)
        for cmd in COMMANDS:
            out = sup.filter_thrust(t, t, cmd)
            assert out.thrusts_n == tuple(float(v) for v in cmd)  # the boundary clamps
            assert out.motors_enabled and out.position_loop_enabled and out.rejected is None
    assert sup.status().commands_passed == 49 * len(COMMANDS)
    assert sup.pop_events() == ()


# --------------------------------------------------------------------------------------
# Failsafes
# --------------------------------------------------------------------------------------


def test_a_tilt_beyond_the_limit_turns_the_motors_off_on_that_very_sample():
    sup = armed()
    limit = CFG.supervisor.max_tilt_rad
    rolls = [0.28, 0.29, limit - 1e-9, limit + 1e-9, 0.31, 0.2, 0.0]
    outputs = []
    for k, roll in enumerate(rolls, start=1):
        t = k * TICK
        feed(sup, t, roll=roll)
        outputs.append(sup.filter_thrust(t, t, HOVER))
    crossing = 4  # the first sample beyond 0.3 rad
    assert [o.thrusts_n for o in outputs[: crossing - 1]] == [HOVER] * (crossing - 1)
    assert all(o.thrusts_n == ZERO for o in outputs[crossing - 1 :])
    assert (outputs[crossing - 1].state, outputs[crossing - 1].cause) == (FAILSAFE, 'tilt')
    events = sup.pop_events()
    assert len(trips(events)) == 1
    trip = trips(events)[0]
    assert (trip.cause, trip.stamp_ns) == ('tilt', crossing * TICK)
    assert 'motors off' in trip.message and '0.3000 rad > supervisor.max_tilt_rad' in trip.message
    status = sup.status()
    assert status.trips['tilt'] == 1 and status.label == 'failsafe(tilt)'
    assert status.last_trip.cause == 'tilt' and status.last_trip.stamp_ns == crossing * TICK
    # back level: still latched, arming refused until a disarm
    assert sup.request_arm(len(rolls) * TICK).check == 'failsafe'
    assert sup.disarm(len(rolls) * TICK).accepted
    t = (len(rolls) + 1) * TICK
    feed(sup, t)
    assert sup.request_arm(t).accepted
    feed(sup, t + TICK)
    assert sup.filter_thrust(t + TICK, t + TICK, HOVER).thrusts_n == HOVER


def test_the_tilt_trips_on_the_sample_even_between_evaluations():
    """The IMU runs faster than the commands: the one sample beyond the limit counts."""
    sup = armed()
    sup.imu_sample(TICK // 2, 0.35, 0.0)  # between two ticks
    sup.imu_sample(TICK, 0.0, 0.0)
    assert sup.filter_thrust(TICK, TICK, HOVER).thrusts_n == ZERO
    assert sup.status().last_trip.stamp_ns == TICK // 2


def test_a_pitch_tilt_and_a_combined_tilt_trip_too():
    for roll, pitch in ((0.0, -0.31), (0.22, 0.22)):  # 0.22, 0.22: tilt 0.3099 rad
        sup = armed()
        feed(sup, TICK, roll=roll, pitch=pitch)
        assert sup.filter_thrust(TICK, TICK, HOVER).thrusts_n == ZERO
        assert sup.cause == 'tilt'


@pytest.mark.parametrize('stop_s', [0.5, 1.234])
def test_imu_stopped_trips_at_the_first_evaluation_past_the_timeout(stop_s):
    sup = armed()
    timeout = CFG.supervisor.imu_timeout_s
    last = None
    outputs = {}
    for k in range(1, 300):
        t = k * TICK
        feed(sup, t, imu=t <= ns(stop_s))
        if t <= ns(stop_s):
            last = t
        outputs[t] = sup.filter_thrust(t, t, HOVER)
    expected = first_tick_after(last, timeout)
    assert outputs[expected - TICK].thrusts_n == HOVER
    assert outputs[expected].thrusts_n == ZERO and outputs[expected].cause == 'imu_stale'
    assert all(o.thrusts_n == ZERO for t, o in outputs.items() if t >= expected)
    events = trips(sup.pop_events())
    assert [(e.cause, e.stamp_ns) for e in events] == [('imu_stale', expected)]
    assert (
        'no finite IMU sample for 0.110 s (supervisor.imu_timeout_s = 0.1 s)' in events[0].message
    )
    assert sup.status().trips['imu_stale'] == 1


def test_the_timeouts_are_evaluated_at_whatever_time_is_given():
    """Closed form with uneven evaluation times: the first one past stamp + timeout."""
    sup = armed()
    last = ns(0.3)
    feed(sup, last)
    times = [ns(0.333), ns(0.4), ns(0.4) + 1, ns(0.41)]
    states = []
    for t in times:
        feed(sup, t, imu=False)
        sup.step(t)
        states.append(sup.state)
    # 0.4 - 0.3 = 0.1 s is not beyond the 0.1 s timeout; one nanosecond later is.
    assert states == [ARMED, ARMED, FAILSAFE, FAILSAFE]
    assert sup.status().last_trip.stamp_ns == ns(0.4) + 1


def test_non_finite_imu_samples_count_and_do_not_keep_the_imu_alive():
    sup = armed()
    for k in range(1, 30):
        t = k * TICK
        feed(sup, t, imu=False)
        sup.imu_sample(t, math.nan, 0.0)
        sup.step(t)
    assert sup.cause == 'imu_stale'
    assert sup.status().last_trip.stamp_ns == first_tick_after(0, 0.1)
    assert sup.status().imu_nonfinite == 29


def _lidar_run(sup, stop_s, restart_s=None, end_s=4.0, invalid=False):
    """IMU every tick, positions on the plant's LiDAR schedule until ``stop_s`` (and from
    ``restart_s``); with ``invalid`` the positions keep coming but are not valid."""
    schedule = LidarSchedule(CFG.plant.control_rate_hz, CFG.lidar.rate_hz)
    last_valid = 0
    outputs = {}
    for k in range(1, int(end_s * NS) // TICK):
        t = k * TICK
        sup.imu_sample(t, 0.0, 0.0)
        if schedule.is_sample(t):
            on = t <= ns(stop_s) or (restart_s is not None and t >= ns(restart_s))
            if on or invalid:
                sup.position_sample(t, 0.0, 0.0, on)
            if on and t <= ns(stop_s):
                last_valid = t
        outputs[t] = (sup.filter_thrust(t, t, HOVER), sup.gate_wrench(t, (2.0, 0.1, -0.2, 0.03)))
    return last_valid, outputs


@pytest.mark.parametrize('invalid', [False, True], ids=['no pose', 'invalid poses'])
def test_lidar_lost_turns_the_position_loop_off_then_the_motors(invalid):
    sup = armed()
    last, outputs = _lidar_run(sup, stop_s=1.0, invalid=invalid)
    p = CFG.supervisor
    first = first_tick_after(last, p.lidar_timeout_s)
    second = first_tick_after(last, p.lidar_motors_off_timeout_s)
    before, _ = outputs[first - TICK]
    assert before.state == ARMED and before.position_loop_enabled
    assert outputs[first - TICK][1] == (2.0, 0.1, -0.2, 0.03)
    # stage 1: thrust still flows, the position loop's torques are gated off
    for t in range(first, second, TICK):
        out, wrench = outputs[t]
        assert (out.state, out.cause) == (FAILSAFE, 'lidar_lost')
        assert out.thrusts_n == HOVER and out.motors_enabled
        assert not out.position_loop_enabled
        assert wrench == (2.0, 0.0, 0.0, 0.03)  # thrust and yaw kept
    # stage 2: motors off, latched
    for t in range(second, max(outputs) + TICK, TICK):
        out, _ = outputs[t]
        assert (out.state, out.cause, out.thrusts_n) == (FAILSAFE, 'lidar_lost_motors_off', ZERO)
    events = trips(sup.pop_events())
    assert [(e.cause, e.stamp_ns) for e in events] == [
        ('lidar_lost', first),
        ('lidar_lost_motors_off', second),
    ]
    assert 'position loop off' in events[0].message and 'motors off' in events[1].message
    assert sup.status().trips['lidar_lost'] == 1
    assert sup.status().trips['lidar_lost_motors_off'] == 1


def test_lidar_back_before_the_second_timeout_restores_the_position_loop():
    sup = armed()
    last, outputs = _lidar_run(sup, stop_s=1.0, restart_s=1.5, end_s=3.0)
    first = first_tick_after(last, CFG.supervisor.lidar_timeout_s)
    back = min(
        t for t in outputs if t >= ns(1.5) and LidarSchedule(100.0, CFG.lidar.rate_hz).is_sample(t)
    )
    assert outputs[first][0].cause == 'lidar_lost'
    assert outputs[back - TICK][0].cause == 'lidar_lost'
    out, wrench = outputs[back]
    assert out.state == ARMED and out.position_loop_enabled and out.thrusts_n == HOVER
    assert wrench == (2.0, 0.1, -0.2, 0.03)
    assert all(outputs[t][0].state == ARMED for t in outputs if t >= back)
    events = sup.pop_events()
    assert [(e.kind, e.cause, e.stamp_ns) for e in events] == [
        ('trip', 'lidar_lost', first),
        ('recovered', 'lidar_lost', back),
    ]
    # a second loss is a second trip
    t0 = max(outputs)
    for k in range(1, 40):
        t = t0 + k * TICK
        sup.imu_sample(t, 0.0, 0.0)
        sup.step(t)
    assert sup.cause == 'lidar_lost' and sup.status().trips['lidar_lost'] == 2


def test_the_motors_off_stage_latches_when_the_lidar_comes_back():
    sup = armed()
    _, outputs = _lidar_run(sup, stop_s=0.5, restart_s=3.0, end_s=4.0)
    assert outputs[max(outputs)][0].cause == 'lidar_lost_motors_off'
    assert outputs[max(outputs)][0].thrusts_n == ZERO


def _walk_out(sup, speed_m_s, start_s=0.5, end_s=2.0, back_s=None, axis=0):
    """Positions on the LiDAR schedule moving along ``axis`` from ``start_s``."""
    schedule = LidarSchedule(CFG.plant.control_rate_hz, CFG.lidar.rate_hz)
    outside = []
    bounds = sup.bounds
    margin = CFG.supervisor.bounds_margin_m
    outputs = {}
    for k in range(1, int(end_s * NS) // TICK):
        t = k * TICK
        sup.imu_sample(t, 0.0, 0.0)
        if schedule.is_sample(t):
            s = max(0.0, t / NS - start_s) * speed_m_s
            if back_s is not None and t >= ns(back_s):
                s = 0.0
            xy = [0.0, 0.0]
            xy[axis] = s
            sup.position_sample(t, xy[0], xy[1], True)
            if bounds.clearance_m(*xy) < -margin:
                outside.append(t)
        outputs[t] = sup.filter_thrust(t, t, HOVER)
    return outside, outputs


@pytest.mark.parametrize('geometry, axis', [('pool', 0), ('pool', 1), ('pipe', 1)])
def test_outside_the_bounds_trips_once_the_timeout_has_passed(geometry, axis):
    config = CFG.replace('environment', geometry=geometry)
    sup = armed(config=config)
    outside, outputs = _walk_out(sup, speed_m_s=0.5, axis=axis, end_s=3.0)
    assert outside, 'the walk never left the bounds'
    # closed form: the first tick at or after the first outside sample + timeout
    t_out = outside[0]
    expected = -(-(t_out + ns(CFG.supervisor.bounds_timeout_s)) // TICK) * TICK
    assert outputs[expected - TICK].thrusts_n == HOVER
    assert (outputs[expected].cause, outputs[expected].thrusts_n) == ('out_of_bounds', ZERO)
    events = trips(sup.pop_events())
    assert [(e.cause, e.stamp_ns) for e in events] == [('out_of_bounds', expected)]
    assert f'past the {geometry} wall' in events[0].message
    assert sup.status().trips['out_of_bounds'] == 1


def test_a_brief_excursion_shorter_than_the_bounds_timeout_does_not_trip():
    sup = armed(bounds_timeout_s=0.2)
    # out at 0.5 m/s from 0.5 s: outside from ~1.7 s; back in at 1.8 s (< 0.2 s later)
    outside, outputs = _walk_out(sup, speed_m_s=0.5, back_s=1.8, end_s=3.0)
    assert outside and outside[-1] - outside[0] < ns(0.2)
    assert all(o.thrusts_n == HOVER for o in outputs.values())
    assert trips(sup.pop_events()) == []


def test_a_zero_bounds_timeout_trips_on_the_first_sample_outside():
    sup = armed(bounds_timeout_s=0.0)
    outside, outputs = _walk_out(sup, speed_m_s=0.5, end_s=3.0)
    assert outputs[outside[0] - TICK].thrusts_n == HOVER
    assert outputs[outside[0]].thrusts_n == ZERO
    assert sup.status().last_trip.stamp_ns == outside[0]


def test_failsafes_are_only_evaluated_while_armed():
    sup = ready(make())
    for k in range(1, 400):  # IMU and LiDAR gone, tilted, outside
        sup.step(k * TICK)
    sup.imu_sample(400 * TICK, 0.5, 0.0)
    sup.position_sample(400 * TICK, 0.7, 0.0, True)
    sup.step(401 * TICK)
    assert sup.state == DISARMED
    assert all(count == 0 for count in sup.status().trips.values())
    assert trips(sup.pop_events()) == []


def test_a_second_motors_off_cause_is_counted_but_the_first_names_the_state():
    sup = armed()
    feed(sup, TICK, roll=0.4)
    for k in range(2, 30):
        sup.step(k * TICK)  # then the IMU stops as well
    assert sup.status().label == 'failsafe(tilt)'
    assert [e.cause for e in trips(sup.pop_events())] == ['tilt', 'imu_stale', 'lidar_lost']
    assert sup.status().last_trip.cause == 'lidar_lost'
    assert sup.status().state_trip.cause == 'tilt'
    assert sup.status().state_trip.stamp_ns == TICK


# --------------------------------------------------------------------------------------
# E-stop and auto-arm
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize('auto_arm', [False, True])
def test_estop_latches_through_rearm_attempts_until_reset(auto_arm):
    sup = armed(auto_arm=auto_arm)
    feed(sup, TICK)
    assert sup.filter_thrust(TICK, TICK, HOVER).thrusts_n == HOVER
    assert tuple(sup.estop(TICK)) == (
        True,
        'e-stop: motors off; latched until reset_estop and a re-arm',
    )
    assert sup.filter_thrust(TICK, TICK, HOVER).thrusts_n == ZERO  # at once
    for k in range(2, 20):
        t = k * TICK
        feed(sup, t)
        result = sup.request_arm(t)
        assert not result.accepted and result.check == 'estop'
        sup.disarm(t)
        assert sup.filter_thrust(t, t, HOVER).thrusts_n == ZERO
        assert sup.state == ESTOP
    sup.estop(20 * TICK)  # again: still one trip
    assert sup.status().trips['estop'] == 1
    assert sup.status().last_trip.cause == 'estop'
    assert sup.status().state_trip == sup.status().last_trip
    assert tuple(sup.reset_estop(20 * TICK)) == (True, 'e-stop reset: disarmed; arm to run')
    assert sup.state == DISARMED and sup.status().state_trip is None
    for k in range(21, 30):  # no auto-arm after an e-stop
        t = k * TICK
        feed(sup, t)
        assert sup.filter_thrust(t, t, HOVER).thrusts_n == ZERO
    assert sup.request_arm(30 * TICK).accepted
    feed(sup, 31 * TICK)
    assert sup.filter_thrust(31 * TICK, 31 * TICK, HOVER).thrusts_n == HOVER
    kinds = [(e.kind, e.cause) for e in sup.pop_events()]
    assert kinds.count(('trip', 'estop')) == 1 and ('estop_reset', 'estop') in kinds


def test_reset_without_an_estop_is_refused_and_estop_works_disarmed():
    sup = make()
    assert not sup.reset_estop(0).accepted
    sup.estop(0)
    assert sup.state == ESTOP
    assert ready(sup).request_arm(0).check == 'estop'


def test_auto_arm_arms_on_the_first_tick_the_checks_pass_and_only_once():
    sup = make(auto_arm=True)
    sup.set_boundary_ready(True)
    sup.setpoint_sample(0)
    outputs = []
    for k in range(10):
        t = k * TICK
        feed(sup, t, imu=True, lidar=k >= 3)  # the LiDAR comes up at tick 3
        outputs.append(sup.filter_thrust(t, t, HOVER))
    assert [o.thrusts_n for o in outputs] == [ZERO] * 3 + [HOVER] * 7
    events = sup.pop_events()
    assert [(e.kind, e.stamp_ns) for e in events] == [('armed', 3 * TICK)]
    assert 'auto-arm' in events[0].message
    assert sup.status().arm_refusals == 0  # waiting is not refusing
    sup.disarm(10 * TICK)
    for k in range(11, 30):
        feed(sup, k * TICK)
        assert sup.filter_thrust(k * TICK, k * TICK, HOVER).thrusts_n == ZERO
    assert sup.state == DISARMED


def test_auto_arm_at_time_zero_lets_the_first_command_through():
    """With every input of tick 0 in, the sim's first command flows as it does today."""
    sup = ready(make(auto_arm=True))
    assert sup.filter_thrust(0, 0, HOVER).thrusts_n == HOVER


def test_auto_arm_does_not_rearm_after_a_failsafe():
    sup = ready(make(auto_arm=True))
    sup.step(0)
    feed(sup, TICK, roll=0.4)
    sup.disarm(2 * TICK)
    for k in range(3, 30):
        feed(sup, k * TICK)
        sup.step(k * TICK)
    assert sup.state == DISARMED


def test_without_auto_arm_nothing_arms_by_itself():
    sup = ready(make(auto_arm=False))
    for k in range(100):
        feed(sup, k * TICK)
        assert sup.filter_thrust(k * TICK, k * TICK, HOVER).thrusts_n == ZERO


# --------------------------------------------------------------------------------------
# Commands
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    'command',
    [
        (math.nan, 0.5, 0.5, 0.5),
        (0.5, math.inf, 0.5, 0.5),
        (0.5, 0.5, 0.5, -math.inf),
        (0.5, 0.5, 0.5),
        (0.5,) * 5,
        ('a', 0.5, 0.5, 0.5),
        None,
    ],
    ids=['nan', 'inf', '-inf', 'three', 'five', 'text', 'none'],
)
def test_invalid_commands_give_zero_thrust_without_a_latch(command):
    sup = armed()
    outs = []
    for k in range(1, 6):
        t = k * TICK
        feed(sup, t)
        outs.append(sup.filter_thrust(t, t, command if k in (2, 3) else HOVER))
    assert [o.thrusts_n for o in outs] == [HOVER, ZERO, ZERO, HOVER, HOVER]
    assert [o.rejected for o in outs] == [None, 'command_invalid', 'command_invalid', None, None]
    assert sup.state == ARMED
    status = sup.status()
    assert status.commands_rejected['command_invalid'] == 2
    events = sup.pop_events()
    assert [(e.kind, e.cause, e.stamp_ns) for e in events] == [
        ('command_rejected', 'command_invalid', 2 * TICK)
    ]  # a run is reported once


def test_stale_commands_give_zero_thrust():
    sup = armed()
    timeout = ns(CFG.supervisor.command_timeout_s)
    t = ns(1.0)
    feed(sup, t)
    assert sup.filter_thrust(t, t - timeout, HOVER).thrusts_n == HOVER  # just fresh
    out = sup.filter_thrust(t, t - timeout - 1, HOVER)
    assert out.thrusts_n == ZERO and out.rejected == 'command_stale'
    assert sup.filter_thrust(t, t + TICK, HOVER).thrusts_n == HOVER  # ahead of now
    assert sup.status().commands_rejected['command_stale'] == 1
    assert sup.state == ARMED


# --------------------------------------------------------------------------------------
# Inputs, time and status
# --------------------------------------------------------------------------------------


def test_bad_inputs_raise_and_time_never_runs_backwards():
    sup = make()
    with pytest.raises(SupervisorError, match='sensor'):
        sup.lidar_range('rear', 0, 1.0)
    with pytest.raises(SupervisorError, match='integer time in ns'):
        sup.imu_sample(0.5, 0.0, 0.0)
    with pytest.raises(SupervisorError, match='integer time in ns'):
        sup.step(True)
    sup.step(np.int64(5))
    sup = armed()
    feed(sup, ns(0.05))
    sup.step(ns(0.05))
    assert sup.step(ns(0.01)) == ns(0.05)  # taken as the newest time seen
    assert sup.status().time_regressions == 1
    assert sup.status().stamp_ns == ns(0.05)


def test_status_snapshot():
    sup = make()
    status = sup.status()
    assert status.stamp_ns is None
    assert (status.prearm.check, status.prearm.reason) == ('clock', 'clock: no sim time yet')
    assert not status.position_loop_enabled and not status.motors_enabled
    ready(sup)
    sup.step(0)
    status = sup.status()
    assert status.label == 'disarmed' and status.prearm is None
    assert set(status.trips) == set(sv.TRIP_CAUSES)
    assert set(status.commands_rejected) == set(sv.REJECTIONS)
    sup.request_arm(0)
    assert sup.status().armed_since_ns == 0
    with pytest.raises(TypeError):
        sup.status().trips['tilt'] = 3  # read-only


def test_the_event_list_is_bounded():
    sup = armed()
    for k in range(2 * sv.MAX_EVENTS + 20):  # every other command starts a run
        t = (k + 1) * TICK
        feed(sup, t)
        sup.filter_thrust(t, t, (math.nan,) * 4 if k % 2 else HOVER)
    assert len(sup.pop_events()) == sv.MAX_EVENTS
    assert sup.status().events_dropped > 0


# --------------------------------------------------------------------------------------
# The pure closed loop, recorded and replayed through the supervisor
# --------------------------------------------------------------------------------------


def _replay(config, trajectory, setpoint_stamps=(0,)):
    """Drive a supervisor (auto-arm) with a recorded closed-loop run, tick by tick.

    Tick k: the IMU sample of the state published at t_k, the LiDAR pair of the plant's
    schedule (the VL53L0X model on that state) with the driver's position estimate, then
    the command the run computed from them.  The supervisor does not feed back: the run
    is what it would have been without it, which is the point of the no-trip test and
    enough for the crossing test (the tick of the crossing is before any feedback).
    """
    env = Environment(config.environment)
    lidar = LidarModel(config.lidar, env, seed=config.plant.seed + 1)
    sup = Supervisor.from_config(config.replace('supervisor', auto_arm=True))
    sup.set_boundary_ready(True)
    for stamp in setpoint_stamps:
        sup.setpoint_sample(stamp)
    lidar_ticks = set(trajectory.lidar_ticks)
    prior = None
    outputs = []
    for k, state in enumerate(trajectory.states):
        t = k * TICK
        roll, pitch, yaw = (float(v) for v in state[3:6])
        sup.imu_sample(t, roll, pitch)
        if k in lidar_ticks:
            front, left = (float(np.float32(r)) for r in lidar.sample(state))
            sup.lidar_range('front', t, front)
            sup.lidar_range('left', t, left)
            est = estimate_planar_position(
                front, left, roll, pitch, yaw, env, config.lidar, prior_xy=prior
            )
            if est.valid:
                x = est.x_m if est.x_observable else (prior[0] if prior else 0.0)
                y = est.y_m if est.y_observable else (prior[1] if prior else 0.0)
                prior = (x, y)
                sup.position_sample(t, x, y, True)
            else:
                sup.position_sample(t, 0.0, 0.0, False)
        outputs.append(sup.filter_thrust(t, t, tuple(trajectory.thrusts_n[k])))
    return sup, outputs


@pytest.mark.parametrize(
    'name', ['y-step', 'psi-staircase', 'roll-impulse', 'pitch-impulse', 'yaw-impulse']
)
def test_the_paper_experiments_never_trip_the_supervisor(name):
    """Auto-armed on tick 0, every command of the paper's runs passes unchanged."""
    scenario = build_scenario(name, CFG.scenario)
    trajectory = simulate(CFG, scenario)
    if name == 'y-step':
        assert trajectory.states[:, 1].max() > 0.15  # the step really overshoots
    stamps = (0,) if not scenario.is_open_loop else [k * TICK for k in range(len(trajectory.t_s))]
    sup, outputs = _replay(CFG, trajectory, setpoint_stamps=stamps)
    assert outputs[0].state == ARMED  # auto-armed on tick 0
    for k, out in enumerate(outputs):
        assert out.thrusts_n == tuple(trajectory.thrusts_n[k]), k
    events = sup.pop_events()
    assert [e.kind for e in events] == ['armed']
    assert all(count == 0 for count in sup.status().trips.values())


def test_a_large_roll_impulse_trips_the_tilt_failsafe_on_the_tick_of_the_crossing():
    config = CFG.replace('scenario', impulse_roll_torque_n_m=0.5)
    scenario = build_scenario('roll-impulse', config.scenario)
    trajectory = simulate(config, scenario)
    tilts = [tilt_rad(float(s[3]), float(s[4])) for s in trajectory.states]
    crossing = next(k for k, tilt in enumerate(tilts) if tilt > 0.3)
    assert trajectory.t_s[crossing] > config.scenario.impulse_start_s
    # open loop: the scenario's wrench stream is the reference (setpoint present)
    sup, outputs = _replay(
        config, trajectory, setpoint_stamps=[k * TICK for k in range(len(trajectory.t_s))]
    )
    assert outputs[0].state == ARMED
    assert all(outputs[k].thrusts_n == tuple(trajectory.thrusts_n[k]) for k in range(crossing))
    assert outputs[crossing].thrusts_n == ZERO
    assert (outputs[crossing].state, outputs[crossing].cause) == (FAILSAFE, 'tilt')
    assert all(o.thrusts_n == ZERO for o in outputs[crossing:])
    first_trip = trips(sup.pop_events())[0]
    assert (first_trip.cause, first_trip.stamp_ns) == ('tilt', crossing * TICK)
    assert sup.status().trips['tilt'] == 1


# --------------------------------------------------------------------------------------
# Battery and IMU calibration (the vehicle's rules; a simulation has neither input)
# --------------------------------------------------------------------------------------


def test_battery_and_calibration_parameters_are_validated():
    p = CFG.supervisor
    assert (p.battery_required, p.imu_calibration_required) == (False, False)
    assert p.battery_cells == 4 and p.min_cell_voltage_v < p.arm_min_cell_voltage_v
    with pytest.raises(ConfigError, match='supervisor.min_cell_voltage_v.*must be below'):
        CFG.replace('supervisor', min_cell_voltage_v=3.8)
    with pytest.raises(ConfigError, match='supervisor.battery_cells'):
        CFG.replace('supervisor', battery_cells=0)
    with pytest.raises(ConfigError, match='supervisor.arm_min_gyro_calibration'):
        CFG.replace('supervisor', arm_min_gyro_calibration=4)


def test_without_battery_or_calibration_a_simulated_vehicle_still_arms():
    sup = ready(make())
    assert sup.prearm_failure(0) is None
    assert sup.request_arm(0).accepted
    status = sup.status()
    assert status.battery_cell_voltage_v is None and status.imu_calibration is None


def test_required_battery_and_calibration_refuse_arming_until_they_come():
    sup = ready(make(battery_required=True, imu_calibration_required=True))
    failure = sup.prearm_failure(0)
    assert failure is not None and failure.check == 'imu_calibration'
    assert failure.reason == 'IMU calibration: no status yet (supervisor.imu_calibration_required)'
    sup.imu_calibration(3, 3, 3, 0)
    result = sup.request_arm(0)
    assert not result.accepted and result.check == 'battery'
    assert result.reason == 'arming refused: battery: no reading yet (supervisor.battery_required)'
    sup.battery_sample(0, 16.0)
    assert sup.request_arm(0).accepted


@pytest.mark.parametrize(
    'levels,reason',
    [
        (
            (3, 2, 3, 3),
            'gyro 2 < supervisor.arm_min_gyro_calibration = 3 (sys 3, gyro 2, accel 3, mag 3)',
        ),
        (
            (0, 3, 1, 0),
            'accel 1 < supervisor.arm_min_accel_calibration = 3 (sys 0, gyro 3, accel 1, mag 0)',
        ),
    ],
)
def test_an_uncalibrated_imu_refuses_arming_naming_the_sensor(levels, reason):
    sup = ready(make())
    sup.imu_calibration(*levels)  # once a status came, the check applies
    result = sup.request_arm(0)
    assert not result.accepted and result.check == 'imu_calibration'
    assert result.reason == 'arming refused: IMU calibration: ' + reason
    sup.imu_calibration(0, 3, 3, 0)  # the magnetometer and system are not required
    assert sup.request_arm(0).accepted
    with pytest.raises(SupervisorError, match='gyro calibration = 4: must be 0..3'):
        sup.imu_calibration(0, 4, 3, 0)


def test_battery_pre_arm_voltage_per_cell_presence_and_freshness():
    sup = ready(make())
    sup.battery_sample(0, 14.6)  # 3.65 V per cell over 4 cells
    result = sup.request_arm(0)
    assert not result.accepted and result.check == 'battery'
    assert result.reason == (
        'arming refused: battery: 3.650 V per cell (14.60 V over 4 cells) < '
        'supervisor.arm_min_cell_voltage_v = 3.7 V'
    )
    sup.battery_sample(0, 16.4, present=False)
    assert sup.prearm_failure(0).reason == 'battery: ESC power not present'
    sup.battery_sample(0, float('nan'))  # not a reading: the last one stands
    assert sup.prearm_failure(0).reason == 'battery: ESC power not present'
    sup.battery_sample(0, 16.4)
    assert sup.prearm_failure(0) is None
    # 2 s (supervisor.battery_timeout_s) without a reading: stale.
    late = ns(2.5)
    feed(sup, late)
    assert sup.prearm_failure(late).reason == (
        'battery: no reading for 2.500 s (supervisor.battery_timeout_s = 2.0 s)'
    )
    assert sup.status().battery_cell_voltage_v == pytest.approx(4.1)


def test_battery_low_trips_motors_off_after_the_hold_and_a_recovery_restarts_it():
    """Below 3.5 V per cell for 10 s (supervisor.battery_low_hold_s): failsafe
    battery_low, motors off, latched; a reading above in between restarts the hold."""
    sup = armed()
    sup.battery_sample(0, 16.0)
    t, low_from = 0, ns(1.0)
    for k in range(1, 3000):
        t = k * TICK
        feed(sup, t)
        # Sagging below 14.0 V (3.5 V per cell) from 1 s on, back above once at 5 s.
        volts = 13.6 if t >= low_from and t != ns(5.0) else 15.0
        if k % 10 == 0:
            sup.battery_sample(t, volts)
        out = sup.filter_thrust(t, t, HOVER)
        if sup.state == FAILSAFE:
            break
    # The run restarted at 5.1 s (the first low reading after 5 s): trips 10 s later.
    assert t == ns(15.1), t / NS
    assert sup.cause == 'battery_low' and out.thrusts_n == ZERO
    (trip,) = trips(sup.pop_events(), 'battery_low')
    assert trip.message == (
        'failsafe(battery_low): motors off: battery 3.400 V per cell (13.60 V over 4 cells) < '
        'supervisor.min_cell_voltage_v = 3.5 V for 10.000 s '
        '(supervisor.battery_low_hold_s = 10.0 s)'
    )
    assert sup.status().trips['battery_low'] == 1
    # Latched: a full battery does not re-arm; a disarm, then the pre-arm check, does.
    sup.battery_sample(t, 16.4)
    assert not sup.request_arm(t).accepted
    assert sup.disarm(t).accepted and sup.request_arm(t).accepted


@pytest.mark.parametrize('reading', ['battery', 'calibration'])
def test_auto_arm_never_arms_a_vehicle_that_reports_its_battery_or_calibration(reading):
    """A bridge the graph does not know of (another computer, --no-plant): once a
    battery reading or a calibration status came, auto-arm is off for good; the arm
    service still arms."""
    sup = ready(make(auto_arm=True))
    if reading == 'battery':
        sup.battery_sample(0, 16.0)
    else:
        sup.imu_calibration(3, 3, 3, 3)
    assert sup.prearm_failure(0) is None
    for k in range(5):
        feed(sup, k * TICK)
        sup.step(k * TICK)
    assert sup.state == DISARMED
    (event,) = sup.pop_events()
    assert (event.kind, event.message) == (
        'auto_arm_off',
        'auto-arm off: a vehicle reports its battery or IMU calibration: arm with the arm service',
    )
    assert sup.request_arm(5 * TICK).accepted
