# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Hardware in the loop without hardware: the bridge against the host-built firmware.

The firmware's own logic (``firmware/teensy/core``, compiled with g++ into the test's
tmp dir; without g++ every test here skips, saying why: the rules exist only in C++)
runs on a pseudo-terminal wired to the plant model (``bridge/emulator.py``);
the ``teensy_bridge`` node opens it as it would open the Teensy.  Checked here: samples
arrive on the plant's topics stamped with their sample times, a thrust command reaches
the ESCs (and only while the mixer's ``motors/armed`` is true), every link fault injected
by the relay (CRC error, garbage, short frame, wrong version, Teensy reset, unplug and
replug) is detected, counted and recovered from with nothing stale published, the
firmware's watchdog stops the motors when the bridge is killed, and the y step closed
through bridge and emulator settles like the simulated plant.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from rclpy.parameter import Parameter
from rosprobe import thrust_cdr, unclean_markers
from sensor_msgs.msg import Imu, JointState, Range
from std_msgs.msg import Bool

from quadfloat_ros.bridge import protocol as p
from quadfloat_ros.bridge.emulator import Emulator, build_firmware
from quadfloat_ros.bridge.firmware_build import firmware_id
from quadfloat_ros.bridge.relay import FaultRelay
from quadfloat_ros.params import default_config_path, load_config
from quadfloat_ros.ros import messages, qos

CFG = load_config()
QUADFLOAT = Path(sys.executable).with_name('quadfloat')
MS = 1_000_000
pytestmark = pytest.mark.skipif(
    shutil.which('g++') is None,
    reason='g++ not installed: the firmware (C++ only) cannot be built for the host',
)


@pytest.fixture(scope='module')
def cpp_firmware(tmp_path_factory):
    """The host build of the C++ firmware, built once for this module."""
    if shutil.which('g++') is None:
        pytest.skip('g++ not installed: the C++ firmware cannot be built')
    return build_firmware(tmp_path_factory.mktemp('firmware'))


@pytest.fixture(scope='module')
def firmware(cpp_firmware):
    """The Teensy stand-in: the C++ firmware built with g++ (the only one there is)."""
    return [str(cpp_firmware)]


@pytest.fixture
def emulator(firmware):
    # The ESCs "start" 0.2 s after boot (3 s on the vehicle): the tests need not wait.
    emu = Emulator(CFG, firmware, esc_arming_s=0.2).start()
    try:
        yield emu
    finally:
        emu.stop()


@pytest.fixture
def relay(emulator, tmp_path):
    r = FaultRelay(emulator.slave, tmp_path / 'ttyTEENSY').start()
    try:
        yield r
    finally:
        r.stop()


def test_thrust_curve_is_monotonic_clamped_and_a_nan_stops(firmware):
    """The firmware's curve (N -> ESC pulse, ``core/firmware.cpp``), asked through the
    host program: 0 N, negatives and NaN give the stop pulse, >= 8 N full throttle,
    monotonic in between, and its forward map returns the thrust within a pulse step."""
    master, slave = os.openpty()
    values = [i * 0.05 for i in range(181)] + [-1.0, float('nan'), float('inf')]
    try:
        out = subprocess.run(
            [*firmware, '--fd', str(master)],
            input=''.join(f'curve {v!r}\n' for v in values) + 'quit\n',
            capture_output=True,
            text=True,
            timeout=10,
            pass_fds=(master,),
        ).stdout
    finally:
        os.close(master)
        os.close(slave)
    rows = [line.split() for line in out.splitlines() if line.startswith('curve')]
    assert len(rows) == len(values)
    pulses = [int(r[2]) for r in rows]
    back = [float(r[3]) for r in rows]
    ramp = pulses[:181]
    assert ramp[0] == 1000 and all(b >= a for a, b in zip(ramp, ramp[1:]))  # noqa: RUF007
    assert all(u == 2000 for u, v in zip(ramp, values) if v >= 8.0)
    assert pulses[181:] == [1000, 1000, 2000]  # -1 N, NaN: stop; +inf: the clamp
    for v, t, pulse in zip(values[:161], back[:161], ramp[:161]):
        # One pulse step of the curve at that thrust: dT/du = 2 * 8 N * x / 1000 us.
        step = 16.0 * (pulse - 1000) / 1000.0 / 1000.0 + 1e-3
        assert abs(t - v) <= step, (v, t, pulse)


def test_emulate_prints_the_device_and_writes_ground_truth(ros_env, tmp_path):
    stats = tmp_path / 'emu.json'
    link = tmp_path / 'ttyTEENSY'
    out = subprocess.run(
        [str(QUADFLOAT), 'teensy', 'emulate', '--duration', '1.5', '--stats', str(stats),
         '--link', str(link)],
        env=ros_env,
        capture_output=True,
        text=True,
        timeout=60,
    )  # fmt: skip
    assert out.returncode == 0, out.stdout + out.stderr
    assert f'teensy emulator on {link}' in out.stdout
    data = json.loads(stats.read_text())
    assert data['boots'] == 1 and data['ticks'] > 50 and len(data['final_state']) == 12
    assert data['firmware']['imu_samples'] > 50 and data['firmware']['watchdog_trips'] == 0
    assert not link.exists()  # the symlink goes with the emulator


def armed_msg(enabled: bool) -> Bool:
    """What the mixer publishes latched on ``motors/armed``."""
    return Bool(data=enabled)


class Bridge:
    """The bridge node in the harness, and what the probe receives from it."""

    def __init__(self, ros, port: str) -> None:
        from quadfloat_ros.nodes.teensy_bridge import TeensyBridgeNode

        self.ros = ros
        self.node = ros.add(
            TeensyBridgeNode(
                context=ros.context,
                cli_args=['--ros-args', '--params-file', str(default_config_path())],
                parameter_overrides=[
                    Parameter('teensy.port', value=port),
                    Parameter('teensy.reconnect_period_s', value=0.1),
                ],
            )
        )
        # A managed node: configure (opens the port, handshakes) and activate, as
        # quadfloat sim and the launch file drive it.
        from rclpy.lifecycle import TransitionCallbackReturn

        assert self.node.trigger_configure() == TransitionCallbackReturn.SUCCESS
        assert self.node.trigger_activate() == TransitionCallbackReturn.SUCCESS
        self.imu: list[tuple[int, int]] = []  # (stamp ns, received ns)
        self.front: list[float] = []
        ros.probe.create_subscription(
            Imu,
            'imu/raw',
            lambda m: self.imu.append((messages.stamp_to_ns(m.header.stamp), time.time_ns())),
            qos.SENSOR_SUB,
        )
        ros.probe.create_subscription(
            Range, 'lidar/front/range', lambda m: self.front.append(m.range), qos.SENSOR_SUB
        )
        self.cmd = ros.publisher(JointState, 'motors/thrust_cmd', qos.COMMAND)
        self.armed = ros.publisher(Bool, 'motors/armed', qos.LATCHED)

    def stat(self, key: str):
        return self.node.link_stats()[key]

    def up(self) -> bool:
        return self.stat('state') == 'up'

    def wait_samples(self, n: int, timeout_s: float = 10.0) -> None:
        start = len(self.imu)
        assert self.ros.spin_until(lambda: len(self.imu) >= start + n, timeout_s), (
            f'{len(self.imu) - start} of {n} IMU samples; link {self.node.link_stats()}'
        )

    def close(self) -> None:
        self.node.close()


@pytest.fixture
def bridge(ros, relay):
    b = Bridge(ros, str(relay.link))
    try:
        assert ros.spin_until(b.up, 10.0), b.node.link_stats()
        yield b
    finally:
        b.close()


def test_samples_arrive_stamped_with_their_sample_times(ros, bridge, emulator):
    bridge.wait_samples(100)  # the clock estimate has two bins by then
    released = []
    publish = bridge.node._publish

    def spy(item):
        released.append(item)
        publish(item)

    bridge.node._publish = spy
    bridge.wait_samples(200)
    imu = [r for r in released if hasattr(r, 'sample')][-150:]
    teensy_ns = np.array([r.sample.stamp_us * 1000 for r in imu])
    stamps = np.array([r.stamp_ns for r in imu])
    arrivals = np.array([r.arrival_ns for r in imu])
    # The stamp is a function of the Teensy's own stamp (the clock map), not of the
    # arrival: stamp - teensy time is the same offset for every sample (up to the slow
    # refits of offset and drift), whatever the delay of each; never after its arrival.
    offset = stamps - teensy_ns
    assert np.ptp(offset) < 1 * MS, np.ptp(offset) / MS
    assert np.all(stamps <= arrivals) and np.all(np.diff(stamps) > 0)
    assert abs(float(bridge.stat('clock_drift_ppm'))) < 200.0
    assert bridge.front and all(0.0 < r < 2.0 for r in bridge.front)
    assert bridge.stat('errors') == 0 and bridge.stat('frames_lost') == 0


def test_the_teensys_battery_frames_are_published_as_battery_state(ros, bridge, emulator):
    """BATTERY (0x14, 10 Hz) -> ``battery`` (sensor_msgs/BatteryState): the divider's
    voltage, ``present`` = ESC power, NaN for what is not measured; a pulled battery
    plug reads low and not present."""
    import math

    from sensor_msgs.msg import BatteryState

    msgs = ros.listen(BatteryState, 'battery', qos.SENSOR_SUB)
    assert ros.spin_until(lambda: len(msgs) >= 5, 5.0), 'no battery'
    m = msgs[-1]
    assert m.voltage == pytest.approx(16.0) and m.present
    assert len(m.cell_voltage) == CFG.supervisor.battery_cells
    assert all(math.isnan(v) for v in m.cell_voltage) and math.isnan(m.percentage)
    assert m.power_supply_status == BatteryState.POWER_SUPPLY_STATUS_DISCHARGING
    stamps = [messages.stamp_to_ns(x.header.stamp) for x in msgs]
    assert all(b > a for a, b in zip(stamps, stamps[1:]))  # noqa: RUF007
    emulator.set_battery(2.0)
    assert ros.spin_until(lambda: not msgs[-1].present and msgs[-1].voltage < 2.1, 5.0)


def test_imu_covariances_are_the_bno055s_and_follow_its_calibration(ros, bridge, emulator):
    """``imu/raw`` from the bridge carries the data sheet's covariances for the
    calibration byte the Teensy sends (bridge/bno055.py), not the simulator's noise
    model; when the BNO055 reports itself uncalibrated they grow, yaw unknown."""
    from quadfloat_ros.bridge.bno055 import Calibration, imu_covariances
    from quadfloat_ros.model.sensors import ImuModel

    msgs = ros.listen(Imu, 'imu/raw', qos.SENSOR_SUB)
    assert ros.spin_until(lambda: len(msgs) >= 5), 'no imu/raw'
    cal = imu_covariances(Calibration.from_byte(0xFF))
    m = msgs[-1]
    assert [m.angular_velocity_covariance[i] for i in (0, 4, 8)] == pytest.approx(
        cal.angular_velocity_rad2_s2
    )
    assert [m.linear_acceleration_covariance[i] for i in (0, 4, 8)] == pytest.approx(
        cal.linear_acceleration_m2_s4
    )
    assert [m.orientation_covariance[i] for i in (0, 4, 8)] == pytest.approx(cal.orientation_rad2)
    sim = ImuModel(CFG.imu, seed=0).sample([0.0] * 12, (0.0, 0.0, 9.81), (0.0, 0.0, 0.0))
    assert m.angular_velocity_covariance[0] != pytest.approx(
        sim.angular_velocity_covariance_diag[0]
    )
    emulator.calibration = 0b00_00_01_00  # sys 0, gyro 0, accel 1, mag 0
    raw = imu_covariances(Calibration.from_byte(emulator.calibration))
    assert ros.spin_until(
        lambda: msgs[-1].orientation_covariance[8] == pytest.approx(raw.orientation_rad2[2])
    )
    m = msgs[-1]
    assert m.angular_velocity_covariance[0] == pytest.approx(raw.angular_velocity_rad2_s2[0])
    assert m.linear_acceleration_covariance[0] > 1000 * cal.linear_acceleration_m2_s4[0]


def command_until(ros, bridge, thrusts, condition, timeout_s=10.0, invariant=None):
    """Publish ``thrusts`` at about 100 Hz until ``condition()`` (or the deadline);
    ``invariant()`` must hold all along.  Return whether the condition came."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        bridge.cmd.publish(thrust_cdr(time.time_ns(), thrusts))
        ros.spin_until(lambda: False, 0.01)
        if invariant is not None:
            assert invariant()
        if condition():
            return True
    return False


ZERO = (0.0, 0.0, 0.0, 0.0)


def test_thrust_reaches_the_escs_only_while_motors_armed_is_true(ros, bridge, emulator):
    thrusts = (0.5, 1.0, 1.5, 2.0)

    def at_thrust() -> bool:
        # Through the firmware's thrust curve and back: within one 1 us pulse step.
        return all(abs(a - b) <= 0.03 for a, b in zip(emulator.thrusts_n, thrusts))

    bridge.armed.publish(armed_msg(False))
    # Disarmed: the firmware refuses, all along.
    command_until(ros, bridge, thrusts, lambda: False, 0.5, lambda: emulator.thrusts_n == ZERO)
    bridge.armed.publish(armed_msg(True))
    assert command_until(ros, bridge, thrusts, at_thrust), emulator.thrusts_n
    bridge.armed.publish(armed_msg(False))
    assert command_until(ros, bridge, thrusts, lambda: emulator.thrusts_n == ZERO)


def test_a_non_finite_command_is_zero_thrust(ros, bridge, emulator):
    bridge.armed.publish(armed_msg(True))
    assert command_until(ros, bridge, (1.0,) * 4, lambda: emulator.thrusts_n[0] > 0.9)
    nan = (float('nan'), 1.0, 1.0, 1.0)
    assert command_until(ros, bridge, nan, lambda: emulator.thrusts_n == ZERO)
    # And it stays there: no NaN command ever reaches a motor.
    command_until(ros, bridge, nan, lambda: False, 0.3, lambda: emulator.thrusts_n == ZERO)


def test_link_statistics_are_on_diagnostics(ros, bridge, relay):
    from diagnostic_msgs.msg import DiagnosticArray

    arrays = ros.listen(DiagnosticArray, '/diagnostics', qos.DIAGNOSTICS)
    relay.inject('crc')

    def link_entry():
        for array in arrays:
            for status in array.status:
                values = {kv.key: kv.value for kv in status.values}
                if status.name.endswith('teensy link') and values.get('crc_errors') == '1':
                    return values
        return None

    assert ros.spin_until(lambda: link_entry() is not None, 10.0), arrays[-1:]
    values = link_entry()
    assert values is not None
    assert values['state'] == 'up' and values['port'] == str(relay.link)
    for key in (
        'frames',
        'resyncs',
        'frames_lost',
        'teensy_restarts',
        'clock_offset_s',
        'clock_drift_ppm',
        'lag_median_ms',
        'rate_out_hz.imu/raw',
    ):
        assert key in values, (key, sorted(values))
    # The Teensy's reset cause and build id (a hash of the firmware's sources), and its
    # battery reading, from its HELLO and BATTERY frames.
    assert values['teensy_reset_cause'] == 'power_on', values
    assert values['teensy_firmware_id'] == f'{firmware_id():08x}', values
    assert float(values['teensy_battery_v']) == pytest.approx(16.0), values


FAULTS = {
    # fault: (counter that must grow, link state afterwards)
    'crc': 'crc_errors',
    'garbage': 'cobs_errors',
    'short': 'short_frames',
    'version': 'version_mismatches',
}


@pytest.mark.parametrize('fault', list(FAULTS))
def test_each_injected_fault_is_detected_counted_and_recovered(ros, bridge, relay, fault):
    bridge.wait_samples(20)
    before = bridge.stat(FAULTS[fault])
    relay.inject(fault)
    assert ros.spin_until(lambda: bridge.stat(FAULTS[fault]) > before, 5.0), (
        bridge.node.link_stats()
    )
    assert relay.injected[fault] == 1
    # Recovered: up again (the version fault: after the firmware's next HELLO, which the
    # bridge's repeated HELLO brings) and publishing.
    assert ros.spin_until(bridge.up, 5.0), bridge.node.link_stats()
    bridge.wait_samples(20)
    assert bridge.stat(FAULTS[fault]) == before + 1


def test_teensy_reset_mid_run_is_a_counted_restart_with_a_new_clock(ros, bridge, emulator):
    bridge.wait_samples(50)
    resets = bridge.stat('clock_resets')
    emulator.reset_firmware()
    assert ros.spin_until(lambda: bridge.stat('teensy_restarts') == 1, 5.0)
    assert bridge.stat('clock_resets') == resets + 1
    n = len(bridge.imu)
    bridge.wait_samples(50)
    # Stamps after the reset still increase and stay at their sample times (the Teensy's
    # clock restarted near 0; the old mapping would put them in 1970).
    after = np.array([s for s, _ in bridge.imu[n:]])
    received = np.array([r for _, r in bridge.imu[n:]])
    assert bool(np.all(np.diff(after) >= 0))
    assert np.all(np.abs(received - after) < 5_000 * MS)
    assert len(emulator.boots) == 2


def test_unplug_and_replug_is_detected_and_recovered(ros, bridge, relay):
    bridge.wait_samples(20)
    relay.unplug()
    assert ros.spin_until(lambda: bridge.stat('state') == 'closed', 5.0)
    closed_ns, n = time.time_ns(), len(bridge.imu)
    ros.spin_until(lambda: False, 0.5)
    # Nothing published while unplugged (what arrives now was on its way before).
    assert all(stamp < closed_ns for stamp, _ in bridge.imu[n:])
    relay.replug()
    assert ros.spin_until(bridge.up, 5.0), bridge.node.link_stats()
    bridge.wait_samples(20)
    assert (bridge.stat('opens'), bridge.stat('closes')) == (2, 1), bridge.node.link_stats()


def test_link_timeout_marks_down_and_publishes_nothing_stale(ros, bridge, emulator, relay):
    bridge.wait_samples(20)
    # The Teensy goes silent without the port closing: pause the relay's upstream by
    # unplugging only the data (stop the emulator's firmware output).
    os.kill(emulator._proc.pid, signal.SIGSTOP)
    try:
        assert ros.spin_until(lambda: bridge.stat('state') == 'down', 5.0)
        down_ns, n = time.time_ns(), len(bridge.imu)
        ros.spin_until(lambda: False, 0.3)
        assert all(stamp < down_ns for stamp, _ in bridge.imu[n:])
    finally:
        os.kill(emulator._proc.pid, signal.SIGCONT)
    assert ros.spin_until(bridge.up, 5.0)
    assert bridge.stat('link_timeouts') == 1 and bridge.stat('recoveries') == 1


# ----------------------------------------------------------------------------- processes
def test_firmware_watchdog_stops_the_motors_when_the_bridge_is_killed(
    ros, ros_env, emulator, tmp_path
):
    proc = subprocess.Popen(
        [str(QUADFLOAT), 'node', 'teensy_bridge', '--ros-args', '-p',
         f'teensy.port:={emulator.device}', '-p', 'autostart:=true'],
        env=ros_env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        start_new_session=True,
    )  # fmt: skip
    try:
        armed = ros.publisher(Bool, 'motors/armed', qos.LATCHED)
        cmd = ros.publisher(JointState, 'motors/thrust_cmd', qos.COMMAND)
        # Arm once the bridge is active (autostart): activation itself never arms.
        ready = ros.listen(Bool, 'boundary/ready', qos.LATCHED)
        assert ros.spin_until(lambda: ready and ready[-1].data, 20.0), 'bridge not active'
        armed.publish(armed_msg(True))
        deadline = time.monotonic() + 20.0
        while emulator.thrusts_n[0] < 0.9 and time.monotonic() < deadline:
            cmd.publish(thrust_cdr(time.time_ns(), (1.0, 1.0, 1.0, 1.0)))
            ros.spin_until(lambda: False, 0.01)
        assert emulator.thrusts_n[0] > 0.9, 'the command never reached the ESCs'
        for _ in range(20):  # still commanding when it dies
            cmd.publish(thrust_cdr(time.time_ns(), (1.0, 1.0, 1.0, 1.0)))
            ros.spin_until(lambda: False, 0.01)
        os.killpg(proc.pid, signal.SIGKILL)
        killed = time.monotonic()
        proc.wait(10)
        assert ros.spin_until(lambda: emulator.thrusts_n == (0.0, 0.0, 0.0, 0.0), 5.0)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(10)
    stats = emulator.stop()
    fw = stats['firmware']
    # At least the trip after the kill (a loaded machine may have delayed a command by
    # more than 100 ms before it, which trips it too: the firmware re-arms on the next).
    assert fw['watchdog_trips'] >= 1, fw
    last = stats['last_esc']
    assert last['pulse_us'] == [1000, 1000, 1000, 1000] and last['armed'] is False
    # The stop came from the watchdog: the firmware ends with COMMAND_TIMEOUT set.
    assert fw['flags'] & p.FaultFlag.COMMAND_TIMEOUT, fw
    assert stats['last_esc']['t_s'] + emulator._t0 > killed - 0.2


@pytest.mark.slow
def test_hil_y_step_through_bridge_and_emulator_settles_like_the_simulated_plant(
    ros, ros_env, cpp_firmware, tmp_path
):
    """``quadfloat sim --scenario y-step --bridge DEVICE`` against the emulator, 20 s of
    real time with the step at 1 s, checked as test_graph checks the simulated plant's
    run: y on its way to 0.1 m within [0.03, 0.2] m at the end, |roll|, |pitch| < 0.1
    rad; and against the pure closed-loop reference from the moment the supervisor armed
    (the arm service, called as soon as it accepts: a bridge forces auto-arm off)."""
    import yaml

    from quadfloat_ros.sim.closed_loop import simulate
    from quadfloat_ros.sim.scenario import build_scenario

    doc = yaml.safe_load(default_config_path().read_text())
    params = doc['/**']['ros__parameters']
    params['scenario']['y_step_time_s'] = 1.0
    # Real time on a shared test machine: stalls of a few hundred ms happen under load.
    # The staleness limits go to 0.5 s, so that such a stall does not trip a failsafe
    # (which latches motors off): what is tested is the loop through bridge and
    # firmware, whose defaults (0.1 s) the other tests check.
    params['supervisor'].update(imu_timeout_s=0.5, lidar_timeout_s=0.5, command_timeout_s=0.5)
    params['controller']['sensor_timeout_s'] = 0.5
    params['plant']['command_timeout_s'] = 0.5
    config = tmp_path / 'step.yaml'
    config.write_text(yaml.safe_dump(doc))
    cfg = load_config(config)
    duration_s = 20.0
    emu = Emulator(cfg, cpp_firmware, command_timeout_s=0.5, esc_arming_s=0.2).start()
    link = tmp_path / 'ttyTEENSY'
    link.symlink_to(emu.device)
    log = tmp_path / 'sim.log'
    try:
        proc = subprocess.Popen(
            [str(QUADFLOAT), 'sim', '--scenario', 'y-step', '--bridge', str(link),
             '--duration', str(duration_s), '--config', str(config), '--timeout', '50'],
            env=ros_env,
            stdout=log.open('w'),
            stderr=subprocess.STDOUT,
        )  # fmt: skip
        try:
            # With a bridge the host never arms by itself: arm as a user would, through
            # the mixer's service, once its pre-arm checks pass.
            accepted = ros.arm_when_ready(lambda: proc.poll() is None)
            proc.wait(timeout=60)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait(10)
    finally:
        stats = emu.stop()
    out = log.read_text()
    assert accepted is not None, 'the arm service never accepted: ' + out[-3000:]
    res = subprocess.CompletedProcess(proc.args, proc.returncode, out, '')
    out = res.stdout + res.stderr
    assert res.returncode == 0, out[-4000:]
    trips = [line for line in out.splitlines() if 'failsafe' in line or 'stale' in line]
    assert not trips, f'{len(trips)} failsafe/stale lines (late ticks of the emulator: ' + (
        f'{stats["late_ticks"]}):\n' + '\n'.join(trips[:10])
    )
    assert not unclean_markers(out), out[-4000:]
    armed = [e[0] for e in emu.esc_events if e[3]]
    assert armed, f'never armed: {json.dumps(stats)[:2000]}'
    traj = np.array(emu.trajectory)  # t, x, y, yaw, roll, pitch (plant time = wall)
    t_arm = armed[0]
    # The graph's run ends duration_s after the scenario's start; the motors stop a
    # watchdog period later.  Its last armed moment is the end of the run.
    t_end = [e[0] for e in emu.esc_events if e[3]][-1]
    y_end = float(np.interp(t_end, traj[:, 0], traj[:, 2]))
    assert 0.03 < y_end < 0.2, (y_end, t_arm, t_end)
    # The reference: the same configuration in the pure closed loop, its step at 1 s; the
    # emulated vehicle sees the step from its arming on (the setpoint is past by then).
    ref = simulate(
        cfg, build_scenario('y-step', cfg.scenario), duration_s=duration_s, sensors='models'
    )
    span = t_end - t_arm
    y_ref = float(np.interp(1.0 + span, ref.t_s, ref.states[:, 1]))
    assert y_end == pytest.approx(y_ref, abs=0.02), (y_end, y_ref, span)
    assert np.max(np.abs(traj[:, 4:6])) < 0.1
    assert stats['firmware']['commands_valid'] > 0.8 * span * CFG.plant.control_rate_hz
