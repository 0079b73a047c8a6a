# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The supervisor's mission input (``Supervisor.mission_status``), pure.

* a hold with its cause is shown (``hold(<cause>)``, WARN) while every command passes;
* ``stopped`` trips ``failsafe(<cause>)`` at the status's own stamp: motors off,
  latched until a disarm, arming refused while the mission still says stopped;
* ``done`` (level OK) is neither;
* once a status came, none for ``supervisor.mission_timeout_s`` trips ``mission_stale``
  at the first evaluation past it (closed form); never without a mission, never with 0.
"""

import pytest
from test_supervisor import HOVER, TICK, ZERO, armed, feed, first_tick_after, make, ns, ready

from quadfloat_ros.mission.logic import MISSION_CAUSES as LOGIC_CAUSES
from quadfloat_ros.safety.diagnostics import ERROR, OK, WARN, supervisor_status
from quadfloat_ros.safety.supervisor import (
    ARMED,
    DISARMED,
    FAILSAFE,
    MISSION_CAUSES,
    MISSION_HOLD,
    MISSION_RUNNING,
    MISSION_STALE,
    MISSION_STOPPED,
    SupervisorError,
)

LATERAL, WALL, ALONG = MISSION_CAUSES
DETAIL = 'lateral deviation beyond 0.05 m for 2.01 s > failsafe.lateral_time_s = 2.0'


def entry(sup):
    e = supervisor_status(sup.status())
    return e.level, e.message, e.as_dict()


def run_ticks(sup, first, last, status=None):
    """Ticks first..last: the sensors, the mission's status (``status(k)`` gives its
    arguments after the stamp, or None), one hover command; return the thrusts sent."""
    sent = []
    for k in range(first, last + 1):
        t = k * TICK
        feed(sup, t)
        args = status(k) if status else None
        if args is not None:
            sup.mission_status(t, *args)
        sent.append(sup.filter_thrust(t, t, HOVER).thrusts_n)
    return sent


def test_the_supervisor_and_the_mission_logic_spell_the_causes_alike():
    assert LOGIC_CAUSES is MISSION_CAUSES
    assert MISSION_CAUSES == (
        'mission_lateral_deviation',
        'mission_wall_contact',
        'mission_along_uncertainty',
    )


def test_a_hold_is_shown_with_its_cause_and_every_command_still_passes():
    sup = armed()
    running = (MISSION_RUNNING, 'sail', '', '')
    assert run_ticks(sup, 1, 3, lambda k: running) == [HOVER] * 3
    assert entry(sup)[:2] == (OK, 'armed')
    assert entry(sup)[2]['mission'] == 'ok'
    # The hold: its detail on its first tick only (as MissionFailsafes reports it).
    sent = run_ticks(
        sup, 4, 8, lambda k: (MISSION_HOLD, 'hold', LATERAL, DETAIL if k == 4 else '')
    )
    assert sent == [HOVER] * 5
    assert sup.state == ARMED and sup.motors_enabled
    level, message, values = entry(sup)
    assert level == WARN
    assert message == f'armed: hold(mission_lateral_deviation): motors on: {DETAIL}'
    assert values['state'] == 'armed' and values['cause'] == 'none'
    assert values['mission'] == 'hold(mission_lateral_deviation)'
    assert values['mission_detail'] == DETAIL
    assert values['trips.mission_lateral_deviation'] == '0'  # a hold is no trip
    events = sup.pop_events()
    assert [(e.kind, e.cause, e.stamp_ns) for e in events] == [('mission_hold', LATERAL, 4 * TICK)]
    assert DETAIL in events[0].message
    # It clears: the mission sails on, the entry is OK again.
    assert run_ticks(sup, 9, 9, lambda k: running) == [HOVER]
    assert [(e.kind, e.cause) for e in sup.pop_events()] == [('mission_resumed', LATERAL)]
    assert entry(sup)[:2] == (OK, 'armed')
    assert entry(sup)[2]['mission_detail'] == 'none'


@pytest.mark.parametrize('cause', MISSION_CAUSES)
def test_stopped_trips_at_its_own_stamp_latches_and_refuses_arming(cause):
    sup = armed()
    stop_k = 6
    detail = f'{cause} detail; held 5.00 s: stop'

    def status(k):
        if k < 3:
            return (MISSION_RUNNING, 'sail', '', '')
        if k < stop_k:
            return (MISSION_HOLD, 'hold', cause, 'held' if k == 3 else '')
        return (MISSION_STOPPED, 'stopped', cause, detail if k == stop_k else '')

    sent = run_ticks(sup, 1, 9, status)
    # Not before the stop, from its very tick on.
    assert sent == [HOVER] * (stop_k - 1) + [ZERO] * 4
    assert (sup.state, sup.cause, sup.motors_enabled) == (FAILSAFE, cause, False)
    trip_events = [e for e in sup.pop_events() if e.kind == 'trip']
    assert [(e.cause, e.stamp_ns) for e in trip_events] == [(cause, stop_k * TICK)]
    assert detail in trip_events[0].message
    level, message, values = entry(sup)
    assert level == ERROR
    assert message == f'failsafe({cause}): motors off, latched until disarm: {detail}'
    assert values['state'] == f'failsafe({cause})' and values[f'trips.{cause}'] == '1'
    assert values['last_trip'] == f'{cause} at {stop_k * TICK / 1e9:.3f} s: {detail}'
    assert values['mission'] == f'stopped({cause})'
    # Latched: a mission that sails again does not bring the motors back.
    assert run_ticks(sup, 10, 10, lambda k: (MISSION_RUNNING, 'sail', '', '')) == [ZERO]
    assert sup.state == FAILSAFE
    # Reset as the other failsafes: disarm, then arm; refused while the mission says
    # it stopped, accepted once a mission runs again.
    run_ticks(sup, 11, 11, lambda k: (MISSION_STOPPED, 'stopped', cause, detail))
    accepted, reason = sup.request_arm(11 * TICK)
    assert not accepted and reason.startswith(f'arming refused: failsafe({cause}) latched')
    assert sup.disarm(11 * TICK).accepted
    result = sup.request_arm(11 * TICK)
    assert not result.accepted and result.check == 'mission'
    assert result.reason == (
        f'arming refused: mission: stopped({cause}): {detail}: start the mission again'
    )
    run_ticks(sup, 12, 12, lambda k: (MISSION_RUNNING, 'calibrate_turn', '', ''))
    assert sup.request_arm(12 * TICK).accepted
    assert run_ticks(sup, 13, 13) == [HOVER]


def test_done_is_neither_a_hold_nor_a_stop():
    sup = armed()
    sent = run_ticks(
        sup, 1, 20, lambda k: (MISSION_RUNNING, 'done' if k > 10 else 'dwell', '', '')
    )
    assert sent == [HOVER] * 20
    assert sup.state == ARMED and sup.pop_events() == ()
    level, message, values = entry(sup)
    assert (level, message, values['mission'], values['mission_detail']) == (
        OK,
        'armed',
        'ok',
        'none',
    )


def test_a_stop_while_disarmed_trips_nothing_and_refuses_arming():
    sup = ready(make())
    sup.mission_status(0, MISSION_STOPPED, 'stopped', WALL, 'hull clearance 0.000 m')
    assert sup.state == DISARMED and sup.pop_events() == ()
    result = sup.request_arm(0)
    assert (result.accepted, result.check) == (False, 'mission')
    assert sup.status().trips[WALL] == 0


@pytest.mark.parametrize('stop_s', [0.0, 0.333])
def test_no_status_for_the_timeout_trips_mission_stale_at_the_first_evaluation_past_it(stop_s):
    sup = armed(mission_timeout_s=0.2)
    last = ns(stop_s) // TICK
    trip_at = first_tick_after(last * TICK, 0.2)
    sent = run_ticks(
        sup,
        0,
        trip_at // TICK + 2,
        lambda k: (MISSION_RUNNING, 'sail', '', '') if k <= last else None,
    )
    k_trip = trip_at // TICK
    assert sent[:k_trip] == [HOVER] * k_trip and set(sent[k_trip:]) == {ZERO}
    assert (sup.state, sup.cause) == (FAILSAFE, MISSION_STALE)
    (trip,) = [e for e in sup.pop_events() if e.kind == 'trip']
    assert trip.stamp_ns == trip_at
    assert 'no mission/status for 0.210 s (supervisor.mission_timeout_s = 0.2 s)' in trip.message
    # Stale, it refuses arming too, naming the mission (two ticks later: 0.230 s).
    end = trip_at + 2 * TICK
    sup.disarm(end)
    result = sup.request_arm(end)
    assert result.check == 'mission'
    assert f'mission: no status for {(end - last * TICK) / 1e9:.3f} s' in result.reason


@pytest.mark.parametrize(
    'timeout_s, with_mission', [(0.2, False), (0.0, True)], ids=['no mission', 'not checked']
)
def test_without_a_mission_or_with_a_zero_timeout_nothing_goes_stale(timeout_s, with_mission):
    sup = armed(mission_timeout_s=timeout_s)
    first = [(MISSION_RUNNING, 'sail', '', '')]
    sent = run_ticks(sup, 0, 100, lambda k: first.pop() if first and with_mission else None)
    assert sent == [HOVER] * 101 and sup.state == ARMED
    assert entry(sup)[2]['mission'] == ('ok' if with_mission else 'none')


def test_the_shipped_timeout_and_a_negative_one():
    from quadfloat_ros.params import ConfigError

    sup = make()
    assert sup.params.mission_timeout_s == 0.2  # config/quadfloat.yaml: = lidar_timeout_s
    assert sup.params.mission_timeout_s == sup.params.lidar_timeout_s
    with pytest.raises(ConfigError, match='supervisor.mission_timeout_s'):
        make(mission_timeout_s=-0.1)


def test_a_late_older_status_changes_nothing_and_bad_statuses_raise():
    sup = armed()
    sup.mission_status(5 * TICK, MISSION_RUNNING, 'sail')
    sup.mission_status(4 * TICK, MISSION_STOPPED, 'stopped', ALONG, 'late')
    assert sup.state == ARMED and sup.status().mission.stamp_ns == 5 * TICK
    with pytest.raises(SupervisorError, match=r'mission level = 3: must be one of \(0, 1, 2\)'):
        sup.mission_status(6 * TICK, 3, 'sail')
    with pytest.raises(SupervisorError, match="mission cause = '' in 'hold'"):
        sup.mission_status(6 * TICK, MISSION_HOLD, 'hold', '')
    with pytest.raises(SupervisorError, match="mission cause = 'tilt' in 'stopped'"):
        sup.mission_status(6 * TICK, MISSION_STOPPED, 'stopped', 'tilt')
    with pytest.raises(SupervisorError, match='stamp_ns'):
        sup.mission_status(0.5, MISSION_RUNNING, 'sail')
    assert sup.state == ARMED and sup.status().mission.stamp_ns == 5 * TICK


def test_no_mission_keeps_the_entry_as_before_with_the_mission_keys_none():
    sup = armed()
    run_ticks(sup, 1, 5)
    level, message, values = entry(sup)
    assert (level, message) == (OK, 'armed')
    assert values['mission'] == 'none' and values['mission_detail'] == 'none'
    assert all(values[f'trips.{c}'] == '0' for c in (*MISSION_CAUSES, MISSION_STALE))


def test_the_example_missions_lateral_failsafe_reaches_the_motors_on_the_closed_form_tick():
    """The shipped example's ``MissionLogic`` (its failsafes: 0.05 m for 2 s, then a 5 s
    hold) turned into statuses as the interface says, into the supervisor: 6 cm off the
    centre line from 3.00 s, the hold from 5.01 s (the first tick past 2 s) with the
    motors on, the stop 5 s later with the mission's own detail, zero from that tick."""
    from quadfloat_ros.mission.file import load_mission
    from quadfloat_ros.mission.logic import MissionLogic
    from quadfloat_ros.params import default_config_path

    mission = load_mission(default_config_path().parent / 'mission_pipe.yaml')
    logic = MissionLogic(mission)
    sup = armed()
    levels = {'hold': MISSION_HOLD, 'stopped': MISSION_STOPPED}
    x, shown, sent = logic.state.x_sp_m, [], []
    for k in range(1200):
        t = k * TICK
        feed(sup, t)
        trips = len(logic.trips)
        out = logic.step(t / 1e9, (x, 0.06 if k >= 300 else 0.0, 0.0))
        x = out.setpoint[0]
        detail = logic.trips[-1].detail if len(logic.trips) > trips else ''
        sup.mission_status(t, levels.get(out.phase, MISSION_RUNNING), out.phase, out.cause, detail)
        shown.append(sup.status().mission.label)
        sent.append(sup.filter_thrust(t, t, HOVER).thrusts_n)
    hold_k, stop_k = shown.index(f'hold({LATERAL})'), shown.index(f'stopped({LATERAL})')
    assert (hold_k, stop_k) == (501, 1001)
    assert sent[:stop_k] == [HOVER] * stop_k and set(sent[stop_k:]) == {ZERO}
    (trip,) = [e for e in sup.pop_events() if e.kind == 'trip']
    assert (trip.cause, trip.stamp_ns) == (LATERAL, stop_k * TICK)
    assert trip.message.endswith(
        'lateral deviation beyond 0.05 m for 7.01 s > failsafe.lateral_time_s = 2.0; '
        'held 5.00 s: stop'
    )
