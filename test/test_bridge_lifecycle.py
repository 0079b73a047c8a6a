# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""``teensy_bridge`` is a managed (lifecycle) node (docs/bridge.md).

Walked transition by transition against the host build of the firmware on a pty
(``bridge/emulator.py``, as test_hil.py does), checking what the ESCs get at each:
unconfigured, no port; configure opens it and handshakes, nothing published and no
command forwarded while inactive; activate publishes and forwards (but never arms: an
arming request older than it must go false and true again); deactivate sends zero
thrust disarmed at once; cleanup closes the port (no file descriptor of this process on
the device any more); shutdown from active stops the motors and closes the port.  And
configure fails, saying why, on a missing device, a Teensy of another protocol version
and a port where no Teensy answers.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
import shutil
import threading
import time

import pytest
from rclpy.lifecycle import TransitionCallbackReturn
from rclpy.parameter import Parameter
from rosprobe import thrust_cdr
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Bool, UInt8

from quadfloat_ros.bridge import protocol as p
from quadfloat_ros.bridge.emulator import Emulator, build_firmware, open_pty
from quadfloat_ros.params import default_config_path, load_config
from quadfloat_ros.ros import qos

CFG = load_config()
SUCCESS = TransitionCallbackReturn.SUCCESS
FAILURE = TransitionCallbackReturn.FAILURE
ZERO = (0.0, 0.0, 0.0, 0.0)
THRUSTS = (0.5, 1.0, 1.5, 2.0)


@pytest.fixture(scope='module')
def cpp_firmware(tmp_path_factory):
    if shutil.which('g++') is None:
        pytest.skip('g++ not installed: the host firmware cannot be built')
    return build_firmware(tmp_path_factory.mktemp('firmware'))


@pytest.fixture
def emulator(cpp_firmware):
    # A 0.5 s command watchdog: what is tested is the bridge's transitions, and a loaded
    # test machine can hold a command back for more than the firmware's 0.1 s.
    emu = Emulator(CFG, cpp_firmware, command_timeout_s=0.5).start()
    try:
        yield emu
    finally:
        emu.stop()


def make_bridge(ros, port: str, **params):
    from quadfloat_ros.nodes.teensy_bridge import TeensyBridgeNode

    overrides = [Parameter('teensy.port', value=port)]
    overrides += [Parameter(k, value=v) for k, v in params.items()]
    return ros.add(
        TeensyBridgeNode(
            context=ros.context,
            cli_args=['--ros-args', '--params-file', str(default_config_path())],
            parameter_overrides=overrides,
        )
    )


def fds_on(device: str) -> list[str]:
    """This process's file descriptors open on ``device`` (a pty slave)."""
    target = os.path.realpath(device)
    out = []
    for fd in os.listdir('/proc/self/fd'):
        try:
            if os.readlink(f'/proc/self/fd/{fd}') == target:
                out.append(fd)
        except OSError:
            pass
    return out


def test_every_transition_against_the_emulator_and_what_the_escs_get(ros, emulator):
    imu = ros.listen(Imu, 'imu/raw', qos.SENSOR_SUB)
    ready = ros.listen(Bool, 'boundary/ready', qos.LATCHED)
    calibration = ros.listen(UInt8, 'imu/calibration', qos.LATCHED)
    cmd = ros.publisher(JointState, 'motors/thrust_cmd', qos.COMMAND)
    armed = ros.publisher(Bool, 'motors/armed', qos.LATCHED)
    bridge = make_bridge(ros, emulator.device)
    # The emulator's own descriptors on its pty slave, before the bridge opens it.
    own = set(fds_on(emulator.device))

    def opened() -> set[str]:
        return set(fds_on(emulator.device)) - own

    def command_for(seconds: float, thrusts=THRUSTS, until=None) -> bool:
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            cmd.publish(thrust_cdr(time.time_ns(), thrusts))
            ros.spin_until(lambda: False, 0.01)
            if until is not None and until():
                return True
        return until is None

    def at_thrust() -> bool:
        return all(abs(a - b) <= 0.03 for a, b in zip(emulator.thrusts_n, THRUSTS))

    # Unconfigured: no port, nothing out.
    assert bridge.lifecycle_state == 'unconfigured'
    assert not opened() and bridge.link_stats()['state'] == 'closed'
    assert ros.spin_until(lambda: ready) and not ready[-1].data
    # Configure: the port open, the handshake done; inactive publishes nothing and
    # forwards no command, whatever motors/armed says.
    assert bridge.trigger_configure() == SUCCESS
    assert bridge.lifecycle_state == 'inactive' and bridge.link_stats()['state'] == 'up'
    assert len(opened()) == 1
    armed.publish(Bool(data=True))
    assert ros.spin_until(lambda: bridge.link_stats()['teensy_armed'] is not None)
    command_for(0.5)
    assert emulator.thrusts_n == ZERO and not imu and not ready[-1].data
    assert bridge.inactive_commands > 0 and bridge.link_stats()['commands_sent'] == 0
    # Activate: samples out (and the calibration byte, latched), commands forwarded;
    # but activation never arms: the request that was already true is not forwarded
    # until it goes false and true again.
    assert bridge.trigger_activate() == SUCCESS
    assert bridge.lifecycle_state == 'active'
    assert ros.spin_until(lambda: len(imu) >= 10), 'no imu/raw while active'
    assert ros.spin_until(lambda: ready[-1].data) and ros.spin_until(lambda: calibration)
    assert calibration[-1].data == 0xFF
    assert command_for(0.5) and emulator.thrusts_n == ZERO
    assert bridge.link_stats()['commands_sent'] > 0

    def rearm() -> None:
        armed.publish(Bool(data=False))
        assert ros.spin_until(lambda: not bridge._armed)
        armed.publish(Bool(data=True))
        assert ros.spin_until(lambda: bridge._armed)

    rearm()
    assert command_for(10.0, until=at_thrust), emulator.thrusts_n
    # Deactivate: one command, zero thrust disarmed, at once (the host's request: the
    # firmware's watchdog would take 0.5 s here), then nothing forwarded or published.
    sent = bridge.link_stats()['commands_sent']
    assert bridge.trigger_deactivate() == SUCCESS
    assert bridge.lifecycle_state == 'inactive'
    assert bridge.link_stats()['commands_sent'] == sent + 1
    assert ros.spin_until(lambda: emulator.thrusts_n == ZERO, 5.0), emulator.thrusts_n
    assert ros.spin_until(
        lambda: (a := bridge._link.teensy_arming) is not None and a.state == p.ArmState.DISARMED
    )
    assert bridge._link.teensy_arming.reason == p.ArmReason.HOST_REQUEST
    assert ros.spin_until(lambda: not ready[-1].data)
    n = len(imu)
    ros.spin_until(lambda: False, 0.1)  # what was on its way when it deactivated
    n = len(imu)
    assert command_for(0.5) and emulator.thrusts_n == ZERO
    assert len(imu) == n and bridge.link_stats()['commands_sent'] == sent + 1
    # Active again (armed afresh), then cleanup: the port is closed.
    assert bridge.trigger_activate() == SUCCESS
    assert command_for(0.3) and emulator.thrusts_n == ZERO
    rearm()
    assert command_for(10.0, until=at_thrust), emulator.thrusts_n
    assert bridge.trigger_deactivate() == SUCCESS
    assert bridge.trigger_cleanup() == SUCCESS
    assert bridge.lifecycle_state == 'unconfigured'
    assert not opened() and bridge.link_stats()['state'] == 'closed'
    assert ros.spin_until(lambda: emulator.thrusts_n == ZERO, 5.0)
    # Configure and activate again (a new session), then shut down from active: the
    # motors stop and the port closes.
    assert bridge.trigger_configure() == SUCCESS and len(opened()) == 1
    assert bridge.trigger_activate() == SUCCESS
    rearm()
    assert command_for(10.0, until=at_thrust), emulator.thrusts_n
    assert bridge.trigger_shutdown() == SUCCESS
    assert bridge.lifecycle_state == 'finalized'
    assert not opened()
    assert ros.spin_until(lambda: emulator.thrusts_n == ZERO, 5.0)
    assert bridge._link.counters['opens'] == 2
    bridge.close()


def test_lifecycle_services_drive_the_bridge(ros, emulator):
    """The same transitions through the node's lifecycle services (what a launch
    file's ChangeState events and quadfloat sim call)."""
    from lifecycle_msgs.msg import Transition
    from lifecycle_msgs.srv import ChangeState, GetState

    bridge = make_bridge(ros, emulator.device)
    change = ros.probe.create_client(ChangeState, 'teensy_bridge/change_state')
    get = ros.probe.create_client(GetState, 'teensy_bridge/get_state')
    assert ros.spin_until(lambda: change.service_is_ready() and get.service_is_ready())

    def transition(tid: int) -> bool:
        future = change.call_async(ChangeState.Request(transition=Transition(id=tid)))
        assert ros.spin_until(future.done)
        return future.result().success

    def state() -> str:
        future = get.call_async(GetState.Request())
        assert ros.spin_until(future.done)
        return future.result().current_state.label

    assert state() == 'unconfigured'
    assert transition(Transition.TRANSITION_CONFIGURE) and state() == 'inactive'
    assert transition(Transition.TRANSITION_ACTIVATE) and state() == 'active'
    assert transition(Transition.TRANSITION_DEACTIVATE) and state() == 'inactive'
    assert transition(Transition.TRANSITION_CLEANUP) and state() == 'unconfigured'
    bridge.close()


def test_configure_fails_on_a_missing_device_saying_so(ros, tmp_path, capfd):
    bridge = make_bridge(ros, str(tmp_path / 'ttyNONE'))
    assert bridge.trigger_configure() == FAILURE
    assert bridge.lifecycle_state == 'unconfigured'
    err = capfd.readouterr().err
    assert f'configure failed: teensy.port {tmp_path / "ttyNONE"}: cannot open' in err, err
    bridge.close()


class FakeTeensy:
    """A pty whose other end says HELLO with ``version`` ten times a second (or never)."""

    def __init__(self, version: int | None) -> None:
        self.master, self.slave, self.device = open_pty()
        self._version = version
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        seq = 0
        while not self._stop.wait(0.1):
            try:
                os.read(self.master, 4096) if _readable(self.master) else None
                if self._version is not None:
                    os.write(self.master, p.encode(p.Hello(protocol_version=self._version), seq))
                    seq += 1
            except OSError:
                pass

    def close(self) -> None:
        self._stop.set()
        self._thread.join(2.0)
        for fd in (self.master, self.slave):
            os.close(fd)


def _readable(fd: int) -> bool:
    import select

    return bool(select.select([fd], [], [], 0)[0])


@pytest.mark.parametrize(
    'version,reason',
    [
        (
            p.PROTOCOL_VERSION + 1,
            f'configure failed: the Teensy speaks protocol version {p.PROTOCOL_VERSION + 1}, '
            f'this bridge {p.PROTOCOL_VERSION}',
        ),
        (None, 'configure failed: no HELLO from the Teensy on'),
    ],
)
def test_configure_fails_on_another_protocol_version_or_silence(ros, capfd, version, reason):
    teensy = FakeTeensy(version)
    try:
        bridge = make_bridge(ros, teensy.device, **{'teensy.handshake_timeout_s': 1.0})
        started = time.monotonic()
        assert bridge.trigger_configure() == FAILURE
        assert time.monotonic() - started < 3.0
        assert bridge.lifecycle_state == 'unconfigured'
        assert not fds_on(teensy.device)[1:]  # only the FakeTeensy's own slave fd is left
        err = capfd.readouterr().err
        assert reason in err, err
        bridge.close()
    finally:
        teensy.close()


def test_autostart_configures_and_activates_a_bridge_run_alone(ros, emulator):
    bridge = make_bridge(ros, emulator.device, autostart=True)
    assert ros.spin_until(lambda: bridge.lifecycle_state == 'active', 10.0)
    bridge.close()
    missing = make_bridge(ros, str(Path('/nonexistent') / 'tty'), autostart=True)
    assert ros.spin_until(missing.stopped.done) and missing.stopped.result() == 1
    missing.close()


QUADFLOAT = Path(__import__('sys').executable).with_name('quadfloat')


@pytest.mark.parametrize('single_process', [False, True])
def test_quadfloat_sim_stops_when_the_bridge_cannot_configure(ros_env, tmp_path, single_process):
    """``quadfloat sim --bridge`` drives configure (through the bridge's service, or
    directly in one process); a missing device fails it: the bridge says why and the
    graph stops with exit code 1, instead of running without a vehicle."""
    import subprocess

    device = tmp_path / 'ttyNONE'
    out = subprocess.run(
        [str(QUADFLOAT), 'sim', '--scenario', 'hold', '--bridge', str(device),
         '--duration', '30', '--timeout', '60', *(['--single-process'] * single_process)],
        env=ros_env,
        capture_output=True,
        text=True,
        timeout=90,
    )  # fmt: skip
    text = out.stdout + out.stderr
    assert out.returncode == 1, text[-3000:]
    assert f'configure failed: teensy.port {device}: cannot open' in text, text[-3000:]
    assert 'teensy_bridge: configure failed (its log says why): stopping the graph' in text
    assert 'Traceback' not in text, text[-3000:]


def test_quadfloat_sim_configures_and_activates_the_bridge(ros, ros_env, emulator, tmp_path):
    """Against the emulator: ``quadfloat sim --bridge`` brings the bridge to active (its
    boundary/ready true, imu/raw flowing) and the mixer never arms by itself."""
    import subprocess

    ready = ros.listen(Bool, 'boundary/ready', qos.LATCHED)
    imu = ros.listen(Imu, 'imu/raw', qos.SENSOR_SUB)
    armed = ros.listen(Bool, 'motors/armed', qos.LATCHED)
    log = tmp_path / 'sim.log'
    proc = subprocess.Popen(
        [str(QUADFLOAT), 'sim', '--scenario', 'hold', '--bridge', emulator.device,
         '--duration', '8', '--timeout', '60'],
        env=ros_env,
        stdout=log.open('w'),
        stderr=subprocess.STDOUT,
    )  # fmt: skip
    try:
        assert ros.spin_until(lambda: ready and ready[-1].data, 40.0), log.read_text()[-3000:]
        assert ros.spin_until(lambda: len(imu) >= 50, 10.0)
        assert ros.spin_until(lambda: armed, 10.0), 'no motors/armed from the mixer'
        assert proc.wait(60) == 0, log.read_text()[-3000:]
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(10)
    text = log.read_text()
    assert 'quadfloat sim: teensy_bridge: configure -> inactive' in text, text[-3000:]
    assert 'quadfloat sim: teensy_bridge: activate -> active' in text
    assert 'supervisor: auto-arm off' in text
    assert 'quadfloat sim: a real vehicle: supervisor.auto_arm is off' in text
    assert armed and not any(m.data for m in armed)
    assert emulator.thrusts_n == ZERO


def test_battery_is_published_from_the_teensys_battery_frame(ros, emulator):
    """``battery`` (sensor_msgs/BatteryState, sensor-data QoS) follows the emulated
    divider: its voltage, ESC power as ``present``, NaN per cell (4) and for every
    quantity not measured; nothing while inactive."""
    from sensor_msgs.msg import BatteryState

    msgs = ros.listen(BatteryState, 'battery', qos.BATTERY)
    bridge = make_bridge(ros, emulator.device)
    assert bridge.trigger_configure() == SUCCESS
    ros.spin_until(lambda: False, 0.3)
    assert not msgs  # inactive: nothing published
    assert bridge.trigger_activate() == SUCCESS
    assert ros.spin_until(lambda: len(msgs) >= 3), 'no battery'
    m = msgs[-1]
    assert m.voltage == pytest.approx(16.0, abs=0.001) and m.present
    assert len(m.cell_voltage) == CFG.supervisor.battery_cells == 4
    assert all(math.isnan(v) for v in m.cell_voltage)
    assert math.isnan(m.current) and math.isnan(m.percentage)
    assert m.power_supply_status == BatteryState.POWER_SUPPLY_STATUS_DISCHARGING
    assert m.power_supply_technology == BatteryState.POWER_SUPPLY_TECHNOLOGY_LIPO
    assert m.header.frame_id == 'base_link'
    stamp = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
    assert abs(stamp - time.time()) < 1.0  # the sample time on the wall clock
    emulator.set_battery(13.2)
    assert ros.spin_until(lambda: msgs[-1].voltage == pytest.approx(13.2, abs=0.001))
    emulator.set_battery(0.0)  # the pack unplugged: no ESC power
    assert ros.spin_until(lambda: not msgs[-1].present)
    bridge.close()


def test_quadfloat_sim_refuses_to_arm_uncalibrated_or_on_a_low_battery_then_arms(
    ros, ros_env, cpp_firmware, tmp_path
):
    """End to end through quadfloat sim, the bridge and the host firmware: with the
    BNO055's accelerometer uncalibrated the arm service is refused naming it; calibrated,
    with the pack at 3.5 V per cell, refused naming the battery; at 4.1 V it arms, and
    thrust reaches the ESCs (through the firmware's arming latch)."""
    import subprocess

    from std_srvs.srv import SetBool

    emu = Emulator(CFG, cpp_firmware, battery_v=14.0)
    emu.calibration = 0b11_11_01_00  # the accelerometer not calibrated yet (level 1)
    emu.start()
    log = tmp_path / 'sim.log'
    proc = subprocess.Popen(
        [str(QUADFLOAT), 'sim', '--scenario', 'hold', '--bridge', emu.device,
         '--duration', '20', '--timeout', '60'],
        env=ros_env,
        stdout=log.open('w'),
        stderr=subprocess.STDOUT,
    )  # fmt: skip
    client = ros.probe.create_client(SetBool, 'arm')

    def arm():
        future = client.call_async(SetBool.Request(data=True))
        assert ros.spin_until(future.done, 5.0), 'no answer from arm'
        return future.result()

    try:
        assert ros.spin_until(client.service_is_ready, 30.0), log.read_text()[-3000:]

        def refused_with(reason: str) -> str:
            deadline = time.monotonic() + 30.0
            answer = arm()
            while not answer.message.startswith(reason) and time.monotonic() < deadline:
                ros.spin_until(lambda: False, 0.3)  # the other checks pass once data flows
                answer = arm()
            return answer.message

        reason = 'arming refused: IMU calibration: accel 1 < supervisor.arm_min_accel_calibration'
        assert refused_with(reason).startswith(reason)
        emu.calibration = 0xFF
        reason = 'arming refused: battery: 3.500 V per cell (14.00 V over 4 cells)'
        assert refused_with(reason).startswith(reason)
        emu.set_battery(16.4)
        deadline = time.monotonic() + 20.0
        while not (answer := arm()).success and time.monotonic() < deadline:
            ros.spin_until(lambda: False, 0.3)
        assert answer.success, answer.message
        assert ros.spin_until(lambda: max(emu.thrusts_n) > 0.5, 10.0), emu.thrusts_n
    finally:
        proc.terminate()
        proc.wait(30)
        emu.stop()
    assert 'Traceback' not in log.read_text()


def test_incompatible_qos_on_a_lifecycle_publisher_is_said(ros, tmp_path):
    """The bridge's lifecycle publishers watch incompatible QoS like every other
    publisher (ros/qos_events.WatchesQos): a reliable reader of the best-effort
    ``battery`` is named in one error, in any lifecycle state."""
    from sensor_msgs.msg import BatteryState

    bridge = make_bridge(ros, str(tmp_path / 'ttyNONE'))
    ros.probe.create_subscription(BatteryState, 'battery', lambda m: None, qos.COMMAND)
    assert ros.spin_until(
        lambda: any('battery' in line for line in bridge.qos_incompatible), 10.0
    ), bridge.qos_incompatible
    bridge.close()
