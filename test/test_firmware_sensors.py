# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Honest sensors: the firmware on a modelled board.

``firmware/teensy/host/board_model.cpp`` runs ``core/`` (``Firmware`` and its
``SensorMonitor``) on a simulated Teensy 3.6 with a simulated clock: Teensy Wire's I2C
rules and timings (``Wire.begin()`` sets 100 kHz, 9 clocks a byte, a NACK after the
address byte, 16 ms for a stuck bus), a BNO055 and two VL53L0X with their start-up
sequences, and faults injected on stdin. The frames the firmware writes are decoded
here with the host's decoder, so every assertion is about what the bridge would see.
"""

from __future__ import annotations

import itertools

from boardsim import MS, S, build_board
import pytest

from quadfloat_ros.bridge import protocol as p

IMU, FRONT, LEFT = 0, 1, 2


@pytest.fixture(scope='module')
def board(tmp_path_factory):
    """The board model, built with g++ into the test's tmp dir."""
    return build_board(tmp_path_factory.mktemp('board_model'))


def test_every_sensor_starts_and_the_bus_runs_at_400_khz(board):
    """Boot: all three sensors up within a second, the bus at 400 kHz although the
    BNO055's start calls Wire.begin() (Teensy's Wire: back to 100 kHz), and a BNO055
    read costs what 400 kHz gives (~0.85 ms) instead of ~3.2 ms at 100 kHz."""
    run = board(['run 1500', 'stats'])
    st = run.stats[0]
    assert (st['imu_state'], st['front_state'], st['left_state']) == (0, 0, 0)
    assert st['i2c_hz'] == 400_000
    assert 700 <= st['imu_read_us'] <= 1000, st['imu_read_us']
    last = run.status()[-1]
    assert [h.state for h in last.sensors] == [p.SensorState.UP] * 3
    assert last.i2c_khz == 400
    assert not run.last_fault().flags & (p.FaultFlag.I2C_SLOW | p.FaultFlag.IMU_NOT_RESPONDING)
    assert len(run.of(p.ImuSample, 1 * S)) >= 45  # 100 Hz once up
    slow = board(['run 1500', 'stats'], '--i2c-hz', '100000').stats[0]
    assert 3000 <= slow['imu_read_us'] <= 3400, slow['imu_read_us']


def test_the_clock_is_set_again_after_a_bno055_restart(board):
    """A BNO055 restart calls Wire.begin() again (100 kHz): the monitor sets the clock
    again after every start step, so the bus never stays slow."""
    run = board(['run 1500', 'fault imu nack', 'run 100', 'fault imu ok', 'run 2500', 'stats'])
    st = run.stats[0]
    assert st['imu_state'] == 0 and st['i2c_hz'] == 400_000
    assert 700 <= st['imu_read_us'] <= 1000
    assert all(s.i2c_khz == 400 for s in run.status())
    assert not any(f.flags & p.FaultFlag.I2C_SLOW for f in run.of(p.Fault))


def test_a_bno055_that_stops_answering_is_a_fault_with_its_cause_then_restarted(board):
    run = board(['run 1500', 'fault imu nack', 'run 1000', 'fault imu ok', 'run 3000', 'stats'])
    fail_at = 1500 * MS
    # Within three IMU periods: FAULT with IMU_NOT_RESPONDING, SENSOR_STATUS with the cause.
    faults = run.of(p.Fault, fail_at, fail_at + 40 * MS)
    assert any(f.flags & p.FaultFlag.IMU_NOT_RESPONDING for f in faults)
    down = [s for s in run.status(fail_at, fail_at + 40 * MS) if s.sensors[IMU].state != 0]
    assert down and down[0].sensors[IMU].cause == p.SensorCause.I2C_ADDRESS_NACK
    assert down[0].sensors[IMU].errors == 3
    # No IMU frame while it is down; frames again after the restart, with no fault.
    assert not run.of(p.ImuSample, fail_at + 30 * MS, fail_at + 1000 * MS)
    assert len(run.of(p.ImuSample, 4 * S, 5.5 * S)) >= 140
    final = run.status()[-1].sensors[IMU]
    assert final.state == p.SensorState.UP and final.starts >= 2
    assert not run.last_fault().flags & p.FaultFlag.IMU_NOT_RESPONDING


def test_restarts_back_off_doubling(board):
    """A BNO055 on a stuck bus (each start fails at its first access, after Wire's
    16 ms timeout) is retried after 0.25, 0.5, 1, 2, 4 s ... (up to 8 s)."""
    run = board(['run 1500', 'fault imu bus', 'run 9000'])
    starts: list[int] = []
    prev = None
    for t, m in run.frames:
        if isinstance(m, p.SensorStatus):
            n = m.sensors[IMU].starts
            if prev is not None and n > prev:
                starts.append(t)
            prev = n
    gaps = [b - a for a, b in itertools.pairwise(starts)]
    assert len(gaps) >= 4
    for g, expected in zip(gaps, (0.5 * S, 1 * S, 2 * S, 4 * S)):
        assert abs(g - expected) < 30 * MS, (gaps, expected)


def test_a_bno055_reading_zeros_is_not_published(board):
    """The Adafruit library ignores I2C errors and returns zeros; the firmware reads
    the registers itself, but a zero quaternion (no live BNO055 gives one) is still
    taken as a failure: STUCK_DATA, no sample, restart (whose chip-id check fails)."""
    run = board(['run 1500', 'fault imu zeros', 'run 1000'])
    after = run.of(p.ImuSample, 1500 * MS)
    assert all(any(q != 0 for q in s.quaternion_wxyz) for s in after)
    states = [s.sensors[IMU] for s in run.status(1500 * MS)]
    assert states[0].cause == p.SensorCause.STUCK_DATA
    assert any(h.cause == p.SensorCause.CHIP_ID for h in states)
    assert run.last_fault().flags & p.FaultFlag.IMU_NOT_RESPONDING


@pytest.mark.parametrize(
    'kind, cause',
    [
        ('garbage', p.SensorCause.STUCK_DATA),  # reads 0xFF: "ready", then 0xFFFF mm
        ('silent', p.SensorCause.RANGE_TIMEOUT),  # never ready again
        ('nack', p.SensorCause.I2C_ADDRESS_NACK),
    ],
)
def test_a_failed_vl53l0x_is_a_hardware_fail_not_open_space(board, kind, cause):
    """The old sketch took a 0xFF read as "ready" and the 0xFFFF range as out of range,
    which the bridge publishes as +inf (open space). Now: a cause, HARDWARE_FAIL in the
    LIDAR frames (not published), and the other sensor unaffected."""
    run = board(['run 1500', f'fault front {kind}', 'run 1500'])
    late = run.of(p.LidarRanges, 1800 * MS)
    assert late
    assert all(r.front_status == p.RangeStatus.HARDWARE_FAIL for r in late)
    assert all(r.left_status == p.RangeStatus.VALID for r in late)
    assert not any(
        r.front_status == p.RangeStatus.PHASE_FAIL for r in run.of(p.LidarRanges, 1500 * MS)
    )
    first_down = next(s for s in run.status(1500 * MS) if s.sensors[FRONT].state != 0)
    assert first_down.sensors[FRONT].cause == cause
    assert run.last_fault().flags & p.FaultFlag.TOF_FRONT_FAIL
    assert not run.last_fault().flags & p.FaultFlag.TOF_LEFT_FAIL


def test_a_vl53l0x_that_reset_gets_its_address_back(board):
    """A VL53L0X that resets answers at 0x29 again, not at its address: it is taken off
    (XSHUT low), restarted and moved back to its address, and ranges again."""
    run = board(['run 1500', 'fault front reset', 'run 1500', 'stats'])
    st = run.stats[0]
    assert st['front_state'] == 0 and st['front_addr'] == 0x30 and st['left_addr'] == 0x31
    assert st['collisions'] == 0
    down = next(s for s in run.status(1500 * MS) if s.sensors[FRONT].state != 0)
    assert down.sensors[FRONT].cause == p.SensorCause.I2C_ADDRESS_NACK
    assert run.status()[-1].sensors[FRONT].starts == 2
    late = run.of(p.LidarRanges, 2500 * MS)
    assert late and all(r.front_status == p.RangeStatus.VALID for r in late)


def test_a_failed_init_does_not_leave_a_vl53l0x_at_0x29(board):
    """The front VL53L0X's init() fails at boot: it must go back to reset (XSHUT low),
    or the left one, raised next at 0x29, collides with it and never starts."""
    run = board(['fault front initfail', 'run 2000', 'stats'])
    st = run.stats[0]
    assert st['front_powered'] == 0 and st['front_state'] != 0
    assert st['left_state'] == 0 and st['left_addr'] == 0x31
    assert st['collisions'] == 0
    assert run.status()[-1].sensors[FRONT].cause == p.SensorCause.INIT_FAILED


def test_setup_never_waits_for_an_absent_bno055(board):
    """No BNO055 at boot: the loop runs from the start (heartbeats, ranges), the IMU is
    reported down with its cause, and no pass waits for it."""
    run = board(['fault imu nack', 'run 3000', 'stats'])
    st = run.stats[0]
    assert st['imu_state'] != 0 and st['front_state'] == 0 and st['left_state'] == 0
    beats = run.of(p.Heartbeat)
    assert len(beats) >= 29 and beats[0].stamp_us < 10 * MS
    assert run.of(p.LidarRanges, 0, 1 * S)
    assert run.last_fault().flags & p.FaultFlag.IMU_NOT_RESPONDING
    # It never answered: each start polled its chip id up to the 2 s deadline.
    assert run.status()[-1].sensors[IMU].cause == p.SensorCause.START_TIMEOUT


def test_both_vl53l0x_down_send_lidar_at_the_ranging_rate(board):
    """With both rangers failed the old firmware sent a LIDAR frame every loop pass."""
    run = board(['fault front nack', 'fault left nack', 'run 2000'])
    n = len(run.of(p.LidarRanges, 1 * S, 2 * S))
    assert 25 <= n <= 35, n


def test_calibration_offsets_saved_once_and_restored_at_boot(board):
    """Saved once a boot when fully calibrated (not at every calibrated sample),
    written back into the BNO055 at its next start, then saved again once refined."""
    script = ['run 1500', 'cal 255', 'run 2000', 'stats', 'reboot', 'cal 0', 'run 1000', 'stats']
    run = board(script)
    first, second = run.stats
    assert first['eeprom_writes'] == 1 and first['offsets_written'] == 0
    assert second['offsets_written'] == 1  # restored into the BNO055 at its start
    boot2 = first['t_us']
    stores = [s.calibration for s in run.status()]
    assert stores[0] == p.CalibrationStore.NONE and p.CalibrationStore.SAVED in stores
    assert p.CalibrationStore.RESTORED in [s.calibration for s in run.status(boot2)]
    assert not run.last_fault().flags & p.FaultFlag.NO_CALIBRATION_STORED
    fresh = board(['run 1500'])
    assert fresh.last_fault().flags & p.FaultFlag.NO_CALIBRATION_STORED


@pytest.mark.parametrize('fusion, uncalibrated', [('ndof', True), ('imuplus', False)])
def test_imuplus_needs_no_magnetometer_calibration(board, fusion, uncalibrated):
    """CALIB_STAT 0x3C: gyro and accelerometer 3, system and magnetometer 0."""
    run = board(['cal 60', 'run 1500', 'stats'], '--fusion', fusion)
    assert run.stats[0]['fusion'] == (1 if fusion == 'imuplus' else 0)
    assert run.status()[-1].fusion == (1 if fusion == 'imuplus' else 0)
    assert bool(run.last_fault().flags & p.FaultFlag.IMU_UNCALIBRATED) is uncalibrated
    assert {s.calibration for s in run.of(p.ImuSample, 1 * S)} == {60}


def test_the_host_selects_imuplus(board):
    """A SENSOR_CONFIG frame restarts the BNO055 in the mode asked for."""
    frame = p.encode(p.SensorConfig(p.FusionMode.IMUPLUS), 0).hex()
    run = board(['run 1500', f'rx {frame}', 'run 1500', 'stats'])
    assert run.stats[0]['fusion'] == 1 and run.stats[0]['imu_state'] == 0
    assert run.status()[-1].fusion == p.FusionMode.IMUPLUS


def test_loop_worst_pass(board):
    """The loop's longest pass in the model: steady state (all sensors up) is one
    BNO055 read plus a VL53L0X poll, ~1 ms at 400 kHz (~3.5 ms at 100 kHz); a VL53L0X
    restart (its init(), ~25 ms) is the longest pass and sets LOOP_OVERRUN."""
    run = board(['run 3000', 'fault front reset', 'run 1000', 'stats'])
    steady = max(s.loop_max_us for s in run.status(1200 * MS, 3000 * MS))
    assert 800 <= steady <= 1500, steady
    restart = max(s.loop_max_us for s in run.status(3000 * MS))
    assert 15_000 <= restart <= 40_000, restart
    assert any(f.flags & p.FaultFlag.LOOP_OVERRUN for f in run.of(p.Fault, 3000 * MS))
    slow = board(['run 3000'], '--i2c-hz', '100000')
    slow_steady = max(s.loop_max_us for s in slow.status(1200 * MS))
    assert slow_steady >= 3000, slow_steady
    print(f'worst pass: steady {steady} us at 400 kHz, {slow_steady} us at 100 kHz; '
          f'VL53L0X restart {restart} us')  # fmt: skip


def test_sensor_timing_across_the_micros_wrap(board):
    """micros() wraps every 71.6 min: boot 1 s before it, with the front VL53L0X missing
    (its LIDAR frames are paced by a deadline), and run across the wrap."""
    start = 2**32 - 1_000_000
    run = board(['fault front nack', 'fault left nack', 'run 3000', 'stats'],
                '--clock-start-us', str(start))  # fmt: skip
    st = run.stats[0]
    assert st['imu_state'] == 0 and st['i2c_hz'] == 400_000
    stamps = [m.stamp_us for m in run.of(p.ImuSample)]
    gaps = [(b - a) % 2**32 for a, b in itertools.pairwise(stamps)]
    assert len(stamps) >= 150 and max(gaps) <= 10_100  # 100 Hz straight through the wrap
    lidar = [t for t, m in run.frames if isinstance(m, p.LidarRanges)]
    assert 85 <= len(lidar) <= 95  # 33 Hz from boot, both down


def test_the_link_reports_the_sensor_status():
    """The bridge's Link keeps the last SENSOR_STATUS in its statistics (the node's
    /diagnostics values) and logs each change of a sensor."""
    from quadfloat_ros.bridge.link import Link

    link = Link()
    link.open(0)
    link.receive(p.encode(p.Hello(), 0), 1000)
    status = p.SensorStatus(
        5,
        (
            p.SensorHealth(p.SensorState.UP, 0, 0, 1),
            p.SensorHealth(p.SensorState.DOWN, p.SensorCause.STUCK_DATA, 4, 2),
            p.SensorHealth(p.SensorState.UP, 0, 0, 1),
        ),
        i2c_khz=400,
        loop_max_us=964,
        fusion=p.FusionMode.IMUPLUS,
    )
    link.receive(p.encode(status, 1), 2000)
    st = link.stats()
    assert st['teensy_imu'] == 'up' and st['teensy_tof_front'] == 'down (stuck_data)'
    assert (st['teensy_i2c_khz'], st['teensy_loop_max_us'], st['teensy_imu_fusion']) == (
        400,
        964,
        'imuplus',
    )
    assert [e.message for e in link.pop_events() if e.kind == 'sensor'] == [
        'Teensy tof_front: down (stuck_data)'
    ]
