# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The supervisor inside the mixer node, at topic level (docs/supervisor.md).

The mixer runs alone (lockstep, the default mode); a probe publishes ``cmd_wrench`` and
the supervisor's inputs (``imu/data``, both ranges, ``lidar/pose``, ``setpoint``), calls
the ``arm`` / ``estop`` / ``reset_estop`` services and records what reaches the
boundary (``motors/thrust_cmd``) and the latched ``supervisor/state``.  Every wait is a
spin until a condition, with a deadline.
"""

from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import WrenchStamped
from mixer_probe import LEVEL, SupervisorInputs, roll_quaternion
import pytest
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool, Trigger
from test_mixer_node import CFG, ZERO

from quadfloat_ros.ros import messages, qos
from quadfloat_ros.safety.diagnostics import ERROR, OK, WARN
from quadfloat_ros.sim.schedule import period_ns

TICK_NS = period_ns(CFG.plant.control_rate_hz)
# What the controller might ask: hover-like collective with some torque.
WRENCHES = [
    (8.0, 0.0, 0.0, 0.0),
    (9.3, 0.05, -0.03, 0.004),
    (40.0, 2.0, 0.0, 0.5),
    (2.0, -0.2, 0.1, -0.02),
]


class SupervisedMixer:
    """The mixer under test, its probe publishers, listeners and service clients."""

    def __init__(self, ros, auto_arm=True, params=None):
        from quadfloat_ros.nodes.mixer import MixerNode

        self.ros = ros
        self.node = ros.node(MixerNode, {'supervisor.auto_arm': auto_arm, **(params or {})})
        self.cmd = ros.listen(JointState, 'motors/thrust_cmd', qos.COMMAND)
        self.achieved = ros.listen(WrenchStamped, 'mixer/achieved_wrench', qos.COMMAND)
        self.state = ros.listen(DiagnosticStatus, 'supervisor/state', qos.LATCHED)
        self.pub = ros.publisher(WrenchStamped, 'cmd_wrench', qos.PUBLISHER)
        ros.wait_for_subscribers('cmd_wrench')
        self.inputs = SupervisorInputs(ros, self.node)
        assert ros.spin_until(
            lambda: (
                self.node.count_subscribers('motors/thrust_cmd') >= 1
                and self.node.count_subscribers('mixer/achieved_wrench') >= 1
                and self.node.count_subscribers('supervisor/state') >= 1
            )
        )
        self.clients = {
            'arm': ros.probe.create_client(SetBool, 'arm'),
            'estop': ros.probe.create_client(Trigger, 'estop'),
            'reset_estop': ros.probe.create_client(Trigger, 'reset_estop'),
        }
        for name, client in self.clients.items():
            assert ros.spin_until(client.service_is_ready), f'no {name} service'
        # The latched state is there for a late joiner from the start.
        assert ros.spin_until(lambda: self.state), 'no supervisor/state'

    def tick(self, k, wrench=(8.0, 0.0, 0.0, 0.0), quat=LEVEL):
        """Tick k: the sensor samples, then the request; return the command answering it."""
        ns = k * TICK_NS
        self.inputs.tick(ns, quat=quat)
        n = len(self.cmd)
        self.pub.publish(messages.wrench_msg(ns, wrench))
        assert self.ros.spin_until(lambda: len(self.cmd) > n and len(self.achieved) > n), (
            f'no answer to cmd_wrench stamped {ns}'
        )
        cmd = self.cmd[-1]
        assert messages.stamp_to_ns(cmd.header.stamp) == ns
        return cmd

    def call(self, name, data=None):
        client = self.clients[name]
        request = client.srv_type.Request()
        if data is not None:
            request.data = data
        future = client.call_async(request)
        assert self.ros.spin_until(future.done), f'no answer from {name}'
        return future.result()

    def latest_state(self, predicate=lambda s: True):
        """Spin until the newest supervisor/state satisfies ``predicate``; return it."""
        assert self.ros.spin_until(lambda: self.state and predicate(self.state[-1])), (
            f'supervisor/state never matched; last: {self.state[-1] if self.state else None}'
        )
        return self.state[-1]


def _values(status):
    return {kv.key: kv.value for kv in status.values}


def _level(status):
    return status.level[0] if isinstance(status.level, bytes) else status.level


def test_disarmed_every_command_at_the_boundary_is_zero(ros):
    io = SupervisedMixer(ros, auto_arm=False)
    io.inputs.setpoint(0)
    for k, wrench in enumerate(WRENCHES * 3):
        cmd = io.tick(k, wrench)
        assert list(cmd.effort) == ZERO, (k, wrench)
        ach = io.achieved[-1].wrench
        # The controller's anti-windup sees the zero thrust really sent.
        assert (ach.force.z, ach.torque.x, ach.torque.y, ach.torque.z) == (0.0,) * 4
    state = io.latest_state(lambda s: _values(s).get('prearm') == 'ok')
    assert _values(state)['state'] == 'disarmed'
    assert _level(state) == OK and state.message == 'disarmed: ready to arm'
    assert _values(state)['commands_passed'] == '0'


def test_arming_refused_with_the_reason_then_accepted(ros):
    io = SupervisedMixer(ros, auto_arm=False)
    first = io.latest_state()
    assert _values(first)['state'] == 'disarmed'
    response = io.call('arm', True)
    assert not response.success and response.message == 'arming refused: IMU: no sample yet'
    # Healthy sensors but no setpoint yet.
    io.inputs.tick(0)
    response = io.call('arm', True)
    assert not response.success
    assert response.message == 'arming refused: setpoint: none yet'
    state = io.latest_state(lambda s: _values(s)['prearm_check'] == 'setpoint')
    assert _level(state) == WARN and 'setpoint: none yet' in state.message
    assert _values(state)['arm_refusals'] == '2'
    # A tilted vehicle is refused too, naming the attitude check.
    io.inputs.setpoint(0)
    io.inputs.tick(1 * TICK_NS, quat=roll_quaternion(0.2))
    response = io.call('arm', True)
    assert not response.success and response.message.startswith(
        'arming refused: attitude: tilt 0.2000 rad'
    )
    # Level again, with a setpoint: armed, and the request passes unchanged.
    cmd = io.tick(2)
    assert list(cmd.effort) == ZERO
    response = io.call('arm', True)
    assert response.success, response.message
    io.latest_state(lambda s: _values(s)['state'] == 'armed')
    cmd = io.tick(3, (8.0, 0.0, 0.0, 0.0))
    assert list(cmd.effort) == [2.0] * 4
    response = io.call('arm', False)
    assert response.success
    assert list(io.tick(4).effort) == ZERO


def test_tilt_beyond_the_limit_zeroes_the_command_answering_that_sample(ros):
    io = SupervisedMixer(ros)  # auto-arm, as the sim bringup
    io.inputs.setpoint(0)
    assert list(io.tick(0).effort) == [2.0] * 4
    assert list(io.tick(1, quat=roll_quaternion(0.29)).effort) == [2.0] * 4
    # 0.31 rad: the command answering this very sample is already zero.
    assert list(io.tick(2, quat=roll_quaternion(0.31)).effort) == ZERO
    state = io.latest_state(lambda s: _values(s)['state'] == 'failsafe(tilt)')
    values = _values(state)
    assert _level(state) == ERROR
    assert 'tilt 0.3100 rad > supervisor.max_tilt_rad = 0.3 rad' in state.message
    assert values['cause'] == 'tilt' and values['trips.tilt'] == '1'
    assert values['last_trip_cause'] == 'tilt'
    assert float(values['last_trip_time_s']) == 2 * TICK_NS / 1e9
    # Latched: level again, still zero; a re-arm without a disarm is refused.
    assert list(io.tick(3).effort) == ZERO
    response = io.call('arm', True)
    assert not response.success and 'failsafe(tilt) latched' in response.message
    assert io.call('arm', False).success
    assert io.call('arm', True).success
    assert list(io.tick(4).effort) == [2.0] * 4


def test_estop_latches_through_re_arm_until_reset(ros):
    io = SupervisedMixer(ros)
    io.inputs.setpoint(0)
    assert list(io.tick(0).effort) == [2.0] * 4
    response = io.call('estop')
    assert response.success
    state = io.latest_state(lambda s: _values(s)['state'] == 'estop')
    assert _level(state) == ERROR
    # The very next command is zero, and arm / disarm requests leave it latched.
    assert list(io.tick(1).effort) == ZERO
    response = io.call('arm', True)
    assert not response.success and response.message.startswith('arming refused: e-stop latched')
    assert list(io.tick(2).effort) == ZERO
    assert io.call('arm', False).success
    assert list(io.tick(3).effort) == ZERO
    assert _values(io.latest_state())['state'] == 'estop'
    # Reset: disarmed (still zero); arming is a separate request.
    assert io.call('reset_estop').success
    assert not io.call('reset_estop').success  # nothing latched any more
    assert list(io.tick(4).effort) == ZERO
    io.latest_state(lambda s: _values(s)['state'] == 'disarmed')
    assert io.call('arm', True).success
    assert list(io.tick(5).effort) == [2.0] * 4
    assert _values(io.latest_state(lambda s: _values(s)['state'] == 'armed'))['trips.estop'] == '1'


def test_arming_refused_naming_each_failed_pre_arm_check_in_turn(ros):
    """Each pre-arm check fails in turn (docs/supervisor.md, Arming), the order the
    supervisor runs them in; the reason reaches the service caller and the state."""
    from quadfloat_ros.nodes.mixer import MixerNode

    node = ros.node(MixerNode, {'supervisor.auto_arm': False})
    state = ros.listen(DiagnosticStatus, 'supervisor/state', qos.LATCHED)
    inputs = SupervisorInputs(ros, node, boundary_ready=None)
    client = ros.probe.create_client(SetBool, 'arm')
    assert ros.spin_until(client.service_is_ready)

    def refused(prefix):
        future = client.call_async(SetBool.Request(data=True))
        assert ros.spin_until(future.done)
        response = future.result()
        assert not response.success, response.message
        assert response.message.startswith('arming refused: ' + prefix), response.message
        return response.message

    nan = float('nan')
    refused('IMU: no sample yet')
    inputs.imu_sample(0, (nan, 0.0, 0.0, nan))
    refused('IMU: the newest sample is not finite')
    inputs.imu_sample(0, roll_quaternion(0.2))
    refused('attitude: tilt 0.2000 rad > supervisor.arm_max_tilt_rad = 0.1 rad')
    inputs.imu_sample(0)
    refused('LiDAR front: no range yet')
    inputs.ranges(0, left=float('inf'))
    refused('LiDAR left: range inf is not finite')
    inputs.ranges(0)
    refused('position: no LiDAR position yet')
    inputs.pose_sample(0, valid=False)
    refused('position: the newest LiDAR position is not valid')
    inputs.pose_sample(0, x=0.7)
    message = refused('bounds: at (0.700, 0.000) m the hull reaches')
    assert 'past the pool wall' in message
    inputs.pose_sample(0)
    refused('setpoint: none yet')
    inputs.setpoint(0)
    refused('boundary: the plant or bridge has not reported ready')
    inputs.ready(False)
    refused('boundary: the plant or bridge has not reported ready')
    inputs.ready(True)
    future = client.call_async(SetBool.Request(data=True))
    assert ros.spin_until(future.done) and future.result().success
    assert ros.spin_until(lambda: state and _values(state[-1])['state'] == 'armed')
    assert _values(state[-1])['arm_refusals'] == '11'


def test_with_a_bridge_only_the_arm_service_arms_and_motors_armed_follows(ros):
    """The graph with a bridge forces ``supervisor.auto_arm`` off (the default file has
    it on): every pre-arm check passes and the mixer still does not arm; the latched
    ``motors/armed`` (what the bridge forwards to the Teensy) is false from the start,
    true after the ``arm`` service, false again after a disarm."""
    from std_msgs.msg import Bool

    from quadfloat_ros.graph.description import GraphOptions, describe_graph

    assert CFG.supervisor.auto_arm is True  # the file's value, for the sim bringup
    graph = describe_graph(GraphOptions(mode='realtime', bridge='/dev/ttyACM0'))
    auto_arm = graph.node('mixer').overrides['supervisor.auto_arm']
    assert auto_arm is False
    io = SupervisedMixer(ros, auto_arm=auto_arm)
    armed = ros.listen(Bool, 'motors/armed', qos.LATCHED)
    assert ros.spin_until(lambda: armed), 'no motors/armed'
    assert [m.data for m in armed] == [False]
    io.inputs.setpoint(0)
    for k in range(5):
        assert list(io.tick(k).effort) == ZERO
    assert _values(io.latest_state(lambda s: _values(s)['prearm'] == 'ok'))['state'] == 'disarmed'
    assert [m.data for m in armed] == [False]
    assert io.call('arm', True).success
    assert ros.spin_until(lambda: armed[-1].data), [m.data for m in armed]
    assert list(io.tick(5).effort) == [2.0] * 4
    assert io.call('arm', False).success
    assert ros.spin_until(lambda: not armed[-1].data)
    assert [m.data for m in armed] == [False, True, False]


def test_with_a_bridge_battery_and_calibration_gate_arming_and_a_low_battery_trips(ros):
    """The mixer with the bridge graph's supervisor overrides: arming waits for the
    bridge's ``imu/calibration`` and ``battery``, names what is missing or too low, and
    a low battery while armed trips ``failsafe(battery_low)`` (hold 0 s here) on
    ``supervisor/state``, motors off."""
    from sensor_msgs.msg import BatteryState
    from std_msgs.msg import UInt8

    from quadfloat_ros.graph.description import GraphOptions, describe_graph

    graph = describe_graph(GraphOptions(mode='realtime', bridge='/dev/ttyACM0'))
    sup_overrides = {
        k: v for k, v in graph.node('mixer').overrides.items() if k.startswith('supervisor.')
    }
    assert sup_overrides == {
        'supervisor.auto_arm': False,
        'supervisor.battery_required': True,
        'supervisor.imu_calibration_required': True,
    }
    io = SupervisedMixer(
        ros,
        sup_overrides['supervisor.auto_arm'],
        {**sup_overrides, 'supervisor.battery_low_hold_s': 0.0},
    )
    node, state, inputs = io.node, io.state, io.inputs
    battery = ros.publisher(BatteryState, 'battery', qos.SENSOR_SUB)
    calibration = ros.publisher(UInt8, 'imu/calibration', qos.LATCHED)
    ros.wait_for_subscribers('battery')
    ros.wait_for_subscribers('imu/calibration')

    def arm():
        return io.call('arm', True)

    def battery_msg(ns, volts):
        msg = BatteryState(voltage=volts, present=True)
        msg.header.stamp = messages.ns_to_stamp(ns)
        return msg

    inputs.setpoint(0)
    assert list(io.tick(0).effort) == ZERO
    assert arm().message == (
        'arming refused: IMU calibration: no status yet (supervisor.imu_calibration_required)'
    )
    calibration.publish(UInt8(data=0b00_11_01_00))  # sys 0, gyro 3, accel 1, mag 0
    assert ros.spin_until(lambda: node.supervisor.status().imu_calibration == (0, 3, 1, 0))
    assert arm().message == (
        'arming refused: IMU calibration: accel 1 < supervisor.arm_min_accel_calibration = 3 '
        '(sys 0, gyro 3, accel 1, mag 0)'
    )
    calibration.publish(UInt8(data=0b00_11_11_00))
    assert ros.spin_until(lambda: node.supervisor.status().imu_calibration == (0, 3, 3, 0))
    assert arm().message == 'arming refused: battery: no reading yet (supervisor.battery_required)'
    battery.publish(battery_msg(0, 16.2))
    assert ros.spin_until(lambda: node.supervisor.status().battery_cell_voltage_v is not None)
    assert arm().success
    assert list(io.tick(1).effort) == [2.0] * 4
    battery.publish(battery_msg(TICK_NS, 13.2))  # 3.3 V per cell < 3.5
    assert ros.spin_until(
        lambda: node.supervisor.status().battery_cell_voltage_v == pytest.approx(3.3)
    )
    assert list(io.tick(2).effort) == ZERO  # hold 0 s: the next evaluation trips
    state = io.latest_state(lambda s: _values(s)['state'] == 'failsafe(battery_low)')
    values = _values(state)
    assert _level(state) == ERROR and values['cause'] == 'battery_low'
    assert values['trips.battery_low'] == '1' and values['battery_cell_voltage_v'] == '3.3'
    assert 'supervisor.min_cell_voltage_v = 3.5 V' in state.message
    assert not node.supervisor.motors_enabled
    # The same named cause in the mixer's /diagnostics entry (1 Hz of wall time).
    from diagnostic_msgs.msg import DiagnosticArray

    arrays = ros.listen(DiagnosticArray, '/diagnostics', qos.DIAGNOSTICS)

    def entry():
        for array in arrays:
            for status in array.status:
                if status.name.endswith(': supervisor') and _values(status)['cause'] == (
                    'battery_low'
                ):
                    return status
        return None

    assert ros.spin_until(lambda: entry() is not None, 5.0), arrays[-1:]
    assert _level(entry()) == ERROR and _values(entry())['trips.battery_low'] == '1'
