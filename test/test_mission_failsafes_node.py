# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The mission failsafes at topic level: the mixer alone, a probe as the mission node.

The mixer runs in lockstep (the default mode), armed by itself; the probe publishes its
inputs and ``mission/status`` as the mission node will (one ``DiagnosticStatus``, the
interface's QoS), first a hold and then a stop with one cause, and records
``motors/thrust_cmd``, ``supervisor/state`` and ``/diagnostics``.  Once a status came,
the mixer answers a request only once it holds the status of its tick, so the stop
zeroes exactly the answer to its own tick.  In real time (the probe drives ``/clock``),
a mission that goes silent trips ``mission_stale`` on the tick past the timeout.  Every
wait is a spin until a condition.
"""

from diagnostic_msgs.msg import DiagnosticArray
from mixer_probe import mission_status_msg
import pytest
from test_mixer_node import ZERO
from test_supervisor_node import TICK_NS, SupervisedMixer, _level, _values

from quadfloat_ros.ros import messages, qos
from quadfloat_ros.safety.diagnostics import ERROR, OK, WARN
from quadfloat_ros.safety.supervisor import MISSION_CAUSES

HOVER = [2.0] * 4  # the answer to (8 N, 0, 0, 0): 2 N a motor
HOLD_K, STOP_K, LAST_K = 3, 6, 8


def _status(ns, level, phase, cause='', detail=''):
    values = {
        'phase': phase,
        'station': '1',
        'heading_setpoint_deg': '90.0',
        'setpoint_x_m': '5.0',
        'setpoint_y_m': '0.0',
        'along_std_m': '0.114',
        'current_estimate_m_s': '-0.1',
        'face_fix': '0',
        'cause': cause,
        'detail': detail,
    }
    return mission_status_msg(ns, 'odom', level, phase, values)


@pytest.mark.parametrize('cause', MISSION_CAUSES)
def test_a_mission_hold_is_named_and_its_stop_zeroes_the_motors_from_its_tick(ros, cause):
    io = SupervisedMixer(ros, params={'diagnostics.period_s': 0.1})
    mission = ros.publisher(DiagnosticArray, 'mission/status', qos.state_pub(True))
    ros.wait_for_subscribers('mission/status')
    arrays = ros.listen(DiagnosticArray, '/diagnostics', qos.DIAGNOSTICS)
    io.inputs.setpoint(0)
    hold_detail = f'{cause}: beyond its limit'
    stop_detail = f'{hold_detail}; held 5.00 s: stop'

    def diagnostics_entry(predicate):
        def find():
            for array in reversed(arrays):
                for status in array.status:
                    if status.name.endswith(': supervisor') and predicate(status):
                        return status
            return None

        assert ros.spin_until(lambda: find() is not None), [
            s.message for a in arrays[-2:] for s in a.status
        ]
        return find()

    def tick(k, status, held=True):
        """The request of tick k first, held until the mission's status of k comes
        (from the first status on, until a stop: nothing comes after a final one)."""
        ns = k * TICK_NS
        n = len(io.cmd)
        io.inputs.tick(ns)
        io.pub.publish(messages.wrench_msg(ns, (8.0, 0.0, 0.0, 0.0)))
        if held:
            assert ros.spin_until(lambda: io.node.requests_held == 1)
            assert len(io.cmd) == n
        else:
            assert ros.spin_until(lambda: len(io.cmd) > n), f'no answer at tick {k}'
            if status is None:
                return list(io.cmd[-1].effort)
        mission.publish(status)
        assert ros.spin_until(lambda: len(io.cmd) > n), f'no answer at tick {k}'
        assert messages.stamp_to_ns(io.cmd[-1].header.stamp) == ns
        reading = io.node.supervisor.status
        assert ros.spin_until(
            lambda: reading().mission is not None and reading().mission.stamp_ns == ns
        )
        return list(io.cmd[-1].effort)

    sent = []
    for k in range(HOLD_K):
        sent.append(tick(k, _status(k * TICK_NS, OK, 'sail'), held=k > 0))
    for k in range(HOLD_K, STOP_K):
        detail = hold_detail if k == HOLD_K else ''
        sent.append(tick(k, _status(k * TICK_NS, WARN, 'hold', cause, detail)))
    hold = f'armed: hold({cause}): motors on: {hold_detail}'
    state = io.latest_state(lambda s: s.message == hold)
    assert _level(state) == WARN and _values(state)['state'] == 'armed'
    assert _values(state)['mission'] == f'hold({cause})'
    entry = diagnostics_entry(lambda s: _values(s)['mission'] == f'hold({cause})')
    assert (_level(entry), entry.message) == (WARN, hold)
    sent.append(tick(STOP_K, _status(STOP_K * TICK_NS, ERROR, 'stopped', cause, stop_detail)))
    for k in range(STOP_K + 1, LAST_K + 1):  # the stop is final: no status after it
        sent.append(tick(k, None, held=False))
    # Thrust until the stop, zero from the answer to its very tick on.
    assert sent == [HOVER] * STOP_K + [ZERO] * (LAST_K + 1 - STOP_K)
    state = io.latest_state(lambda s: _values(s)['state'] == f'failsafe({cause})')
    values = _values(state)
    assert _level(state) == ERROR
    assert state.message == f'failsafe({cause}): motors off, latched until disarm: {stop_detail}'
    assert (values['cause'], values[f'trips.{cause}']) == (cause, '1')
    assert float(values['last_trip_time_s']) == STOP_K * TICK_NS / 1e9
    assert values['mission'] == f'stopped({cause})' and values['motors_enabled'] == 'false'
    entry = diagnostics_entry(lambda s: _values(s)['cause'] == cause)
    assert (_level(entry), entry.message) == (ERROR, state.message)
    assert _values(entry)[f'trips.{cause}'] == '1'
    assert not io.node.supervisor.motors_enabled
    # Arming is refused while the mission says it stopped, after the disarm too.
    assert io.call('arm', False).success
    response = io.call('arm', True)
    assert not response.success
    assert response.message.startswith(f'arming refused: mission: stopped({cause})')


def test_in_real_time_a_mission_that_goes_silent_trips_mission_stale_after_its_timeout(ros):
    """Real time (the mixer's clock is sim time, the probe publishes ``/clock``): the
    mission's statuses stop after tick ``last``; the first command evaluated more than
    ``supervisor.mission_timeout_s`` (0.2 s) after the last status is zero."""
    from rosgraph_msgs.msg import Clock

    io = SupervisedMixer(ros, params={'plant.mode': 'realtime'})
    assert io.node.supervisor.params.mission_timeout_s == 0.2
    clock = ros.publisher(Clock, '/clock', qos.PUBLISHER)
    mission = ros.publisher(DiagnosticArray, 'mission/status', qos.state_pub(False))
    ros.wait_for_subscribers('/clock')
    ros.wait_for_subscribers('mission/status')
    io.inputs.setpoint(0)
    last = 5
    trip_k = last + 21  # the first tick with t - t_last > 0.2 s
    status = io.node.supervisor.status

    def clock_at(ns):
        return io.node.get_clock().now().nanoseconds == ns

    def mission_at(ns):
        return status().mission is not None and status().mission.stamp_ns == ns

    sent = []
    for k in range(trip_k + 2):
        ns = k * TICK_NS
        clock.publish(Clock(clock=messages.ns_to_stamp(ns)))
        assert ros.spin_until(lambda t=ns: clock_at(t))
        if k <= last:
            mission.publish(_status(ns, OK, 'sail'))
            assert ros.spin_until(lambda t=ns: mission_at(t))
        sent.append(list(io.tick(k).effort))
    assert sent == [HOVER] * trip_k + [ZERO] * 2
    state = io.latest_state(lambda s: _values(s)['state'] == 'failsafe(mission_stale)')
    assert _level(state) == ERROR
    assert 'no mission/status for 0.210 s (supervisor.mission_timeout_s = 0.2 s)' in state.message
