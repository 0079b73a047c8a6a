# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The mission's state machine against its own timetable, and its failsafes."""

import dataclasses
import itertools
import math
from pathlib import Path

import pytest
import yaml

from quadfloat_ros.mission import (
    MISSION_CAUSES,
    MissionFailsafes,
    MissionLogic,
    MissionLogicError,
    load_mission,
    mission_from_mapping,
)

EXAMPLE = Path(__file__).resolve().parent.parent / 'config' / 'mission_pipe.yaml'
DT = 0.01
# The timetable runs at 20 Hz (every time below is to a step or so).
STEP = 0.05


@pytest.fixture(scope='module')
def example():
    return load_mission(EXAMPLE)


@pytest.fixture(scope='module')
def mission(example):
    """The example without the calibration at the start (the timetable starts sailing)."""
    return dataclasses.replace(
        example, mission=dataclasses.replace(example.mission, calibrate_s=0.0)
    )


def _follow(mission, until_s, pose_of=None):
    """Run the logic with a vehicle that is exactly on its setpoint; return the rows."""
    logic = MissionLogic(mission)
    pose = (mission.mission.start_distance_m, 0.0, 0.0)
    rows = []
    for k in range(int(round(until_s / STEP)) + 1):
        t = k * STEP
        out = logic.step(t, pose if pose_of is None else pose_of(t, pose))
        rows.append((t, out))
        pose = out.setpoint
        if out.phase in ('done', 'stopped'):
            break
    return logic, rows


def _first(rows, phase, station):
    return next(t for t, out in rows if out.phase == phase and out.station == station)


def test_a_perfect_follower_runs_the_timetable(mission):
    _, rows = _follow(mission, 400.0)
    # 0.5 -> 2.5 m: 1.5 m at 0.1 m/s, the last 0.5 m at 0.03 m/s.
    arrive0 = 1.5 / 0.1 + 0.5 / 0.03
    assert _first(rows, 'arrive', 0) == pytest.approx(arrive0, abs=2 * STEP)
    # Then settle 3 s, turn 90 deg at 20 deg/s (4.5 s), align (on the mark: held within
    # 1 deg for align_hold_s = 1 s), dwell 10 s.
    assert _first(rows, 'dwell', 0) == pytest.approx(arrive0 + 3.0 + 4.5 + 1.0, abs=3 * STEP)
    # -90: turn 180 deg (9 s), align 1 s, dwell 10 s, turn back 90 deg (4.5 s), then sail
    # on at once (within tolerances.heading_deg is enough to sail): 43 s at a station.
    # Each change of phase lands on the next step: up to a step lost per change (8 here).
    assert _first(rows, 'sail', 1) == pytest.approx(arrive0 + 43.0, abs=8 * STEP)
    leg = 2.0 / 0.1 + 0.5 / 0.03
    done = next(t for t, out in rows if out.phase == 'done')
    assert done == pytest.approx(arrive0 + 2 * leg + 3 * 43.0, abs=30 * STEP)
    # The phases of a station, in order, each once (turn and dwell once per heading).
    station1 = [out.phase for _, out in rows if out.station == 1]
    order = [p for i, p in enumerate(station1) if i == 0 or p != station1[i - 1]]
    assert order == [
        'sail', 'approach', 'arrive', 'turn', 'align', 'dwell', 'turn', 'align', 'dwell',
        'turn_back', 'align',
    ]  # fmt: skip
    dwell = [out for _, out in rows if out.phase == 'dwell' and out.station == 2]
    assert {round(math.degrees(o.heading_rad)) for o in dwell} == {90, -90}
    assert all(o.setpoint[2] == o.heading_rad for o in dwell)
    # Always on the centre line; the heading setpoint never turns faster than the rate.
    assert all(out.setpoint[1] == 0.0 for _, out in rows)
    psi = [out.setpoint[2] for _, out in rows]
    rate = max(abs(b - a) for a, b in itertools.pairwise(psi)) / STEP
    assert rate == pytest.approx(math.radians(20.0), rel=1e-9)
    assert rows[-1][1].setpoint[0] == 7.5  # end_action stop: at the last station


def test_the_calibration_faces_the_start_end_first(example):
    _, rows = _follow(example, 60.0)
    phases = [out.phase for _, out in rows]
    order = [p for i, p in enumerate(phases) if i == 0 or p != phases[i - 1]]
    assert order[:4] == ['calibrate_turn', 'calibrate', 'calibrate_back', 'sail']
    # 90 degrees at 20 deg/s, 20 s held at +90 (x where it was put in), 90 back.
    held = [out.setpoint for _, out in rows if out.phase == 'calibrate']
    assert held[0] == (0.5, 0.0, math.pi / 2) and held[-1] == held[0]
    assert _first(rows, 'calibrate', 0) == pytest.approx(4.5, abs=2 * STEP)
    assert _first(rows, 'sail', 0) == pytest.approx(4.5 + 20.0 + 4.5, abs=4 * STEP)


def test_end_action_return_sails_back_to_the_start(mission):
    raw = yaml.safe_load(EXAMPLE.read_text())
    raw['mission']['end_action'] = 'return'
    raw['mission']['calibrate_s'] = 0.0
    back = mission_from_mapping(raw)
    _, rows = _follow(back, 700.0)
    assert rows[-1][1].phase == 'done'
    assert rows[-1][1].setpoint[0] == 0.5
    returning = [t for t, out in rows if out.phase == 'return']
    # 7.0 m back: 6.5 m at cruise, 0.5 m slowing down.
    assert returning[-1] - returning[0] == pytest.approx(6.5 / 0.1 + 0.5 / 0.03, abs=3 * STEP)


def test_the_heading_must_be_within_tolerance_before_the_dwell(mission):
    # A vehicle whose heading lags 5 degrees behind: align waits settle_s, then dwells.
    def lagging(t, pose):
        return (pose[0], pose[1], pose[2] - math.radians(5.0) if pose[2] else 0.0)

    _, rows = _follow(mission, 60.0, lagging)
    t_align = _first(rows, 'align', 0)
    assert _first(rows, 'dwell', 0) - t_align == pytest.approx(3.0, abs=2 * STEP)


def test_a_heading_that_overshoots_must_settle_before_the_dwell(mission):
    # The heading swings through the setpoint after the turn: within 1 deg for 0.5 s, out
    # again (1.5 deg) for 0.5 s, then on the mark: the dwell begins 1 s after it settles,
    # not when it first came within (the overshoot would count against the dwell).
    t_turned = []

    def overshooting(t, pose):
        if pose[2] == 0.0 or (not t_turned and abs(pose[2] - math.pi / 2) > 1e-9):
            return pose
        if not t_turned:
            t_turned.append(t)
        off = math.radians(1.5) if 0.5 <= t - t_turned[0] < 1.0 else 0.0
        return (pose[0], pose[1], pose[2] + off)

    _, rows = _follow(mission, 60.0, overshooting)
    t_align = _first(rows, 'align', 0)
    assert _first(rows, 'dwell', 0) - t_align == pytest.approx(2.0, abs=3 * STEP)


def test_a_lateral_deviation_for_too_long_holds_then_stops(mission):
    logic = MissionLogic(mission)
    t, outs = 0.0, []
    while t < 12.0:
        y = 0.06 if t >= 1.0 else 0.0  # beyond the 0.05 m tolerance from 1 s on
        outs.append((t, logic.step(t, (0.5 + 0.1 * t, y, 0.0))))
        t = round(t + DT, 10)
    hold = next(t for t, o in outs if o.phase == 'hold')
    stop = next(t for t, o in outs if o.phase == 'stopped')
    assert hold == pytest.approx(1.0 + 2.0 + DT, abs=1.5 * DT)  # beyond for > 2 s
    assert stop == pytest.approx(hold + 5.0, abs=1.5 * DT)  # held 5 s, cause still there
    assert [trip.cause for trip in logic.trips] == ['mission_lateral_deviation'] * 2
    assert logic.trips[0].stamp_ns == round(hold * 1e9)
    assert 'for 2.01 s > failsafe.lateral_time_s = 2.0' in logic.trips[0].detail
    # The hold keeps x where the vehicle was, on the centre line; the stop is final.
    held = next(o for _, o in outs if o.phase == 'hold')
    assert held.setpoint[:2] == (pytest.approx(0.5 + 0.1 * hold), 0.0)
    assert logic.step(20.0, (1.0, 0.0, 0.0)).phase == 'stopped'


def test_a_hold_whose_cause_clears_resumes_the_phase(mission):
    logic = MissionLogic(mission)
    assert logic.step(0.0, (0.5, 0.0, 0.0)).phase == 'sail'
    out = logic.step(1.0, (0.6, 0.0, 0.0), wall_clearance_m=0.0)
    assert (out.phase, out.cause) == ('hold', 'mission_wall_contact')
    assert logic.step(2.0, (0.6, 0.0, 0.0), wall_clearance_m=0.05).phase == 'sail'
    out = logic.step(3.0, (0.6, 0.0, 0.0), along_std_m=0.31)
    assert (out.phase, out.cause) == ('hold', 'mission_along_uncertainty')
    assert logic.step(8.5, (0.6, 0.0, 0.0), along_std_m=0.4).phase == 'stopped'
    assert {trip.cause for trip in logic.trips} <= set(MISSION_CAUSES)


def test_a_hold_at_a_station_goes_back_to_the_station(mission):
    logic, rows = _follow(mission, 45.0)
    assert rows[-1][1].phase in ('turn', 'align', 'dwell')
    t = rows[-1][0]
    out = logic.step(t + 0.1, (2.3, 0.0, 0.0), wall_clearance_m=-0.01)
    assert out.phase == 'hold' and out.setpoint[0] == 2.3  # held where it is
    out = logic.step(t + 0.2, (2.3, 0.0, 0.0))
    assert out.phase != 'hold' and out.setpoint[0] == 2.5  # the station again


def test_bad_input_is_refused(mission):
    logic = MissionLogic(mission)
    logic.step(1.0, (0.5, 0.0, 0.0))
    with pytest.raises(MissionLogicError, match=r'pose\[1\] = nan'):
        logic.step(1.1, (0.5, math.nan, 0.0))
    with pytest.raises(MissionLogicError, match='before the last step'):
        logic.step(0.5, (0.5, 0.0, 0.0))
    with pytest.raises(MissionLogicError, match='lateral_deviation_m = nan'):
        MissionFailsafes(mission).check(0.0, math.nan, 1.0, 0.0)
