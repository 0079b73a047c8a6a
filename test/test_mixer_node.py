# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The mixer node alone, driven by a probe: cmd_wrench in, thrusts and achieved wrench out.

Every published number is checked against the core's :class:`Mixer` (the library the
node wraps): same thrusts, same forward map, same stamp; malformed or non-finite
requests give zero thrust and are counted; no thrust ever leaves [0, max].  The probe
also sends healthy supervisor inputs (test/mixer_probe.py), so the supervisor arms and
passes every command (test_supervisor_node.py covers the rest).
"""

import math

from geometry_msgs.msg import WrenchStamped
from mixer_probe import SupervisorInputs
import numpy as np
import pytest
from sensor_msgs.msg import JointState

from quadfloat_ros.model.mixer import POLICIES, Mixer
from quadfloat_ros.params import ConfigError, load_config
from quadfloat_ros.ros import messages, qos

CFG = load_config()
VEHICLE = CFG.vehicle
TMAX = VEHICLE.motor_thrust_max_n
MOTORS = ['motor_1', 'motor_2', 'motor_3', 'motor_4']
ZERO = [0.0, 0.0, 0.0, 0.0]


class MixerIO:
    """The mixer under test with a probe publisher and both outputs recorded."""

    def __init__(self, ros, policy=None):
        from quadfloat_ros.nodes.mixer import MixerNode

        params = {'mixer.saturation_policy': policy} if policy else None
        self.ros = ros
        self.node = ros.node(MixerNode, params)
        self.cmd = ros.listen(JointState, 'motors/thrust_cmd', qos.COMMAND)
        self.achieved = ros.listen(WrenchStamped, 'mixer/achieved_wrench', qos.COMMAND)
        self.pub = ros.publisher(WrenchStamped, 'cmd_wrench', qos.PUBLISHER)
        ros.wait_for_subscribers('cmd_wrench')
        # The supervisor's inputs, healthy: it auto-arms on the first request.
        self.inputs = SupervisorInputs(ros, self.node)
        self.inputs.setpoint(0)
        # Our listeners must be matched too, or the first answers are lost.
        assert ros.spin_until(
            lambda: (
                self.node.count_subscribers('motors/thrust_cmd') >= 1
                and self.node.count_subscribers('mixer/achieved_wrench') >= 1
            )
        )

    def send(self, ns, wrench=None, msg=None):
        """Publish one request; return (thrust_cmd, achieved_wrench) answering it."""
        if msg is None:
            msg = messages.wrench_msg(ns, wrench)
        n = len(self.cmd)
        self.inputs.tick(ns)
        self.pub.publish(msg)
        assert self.ros.spin_until(lambda: len(self.cmd) > n and len(self.achieved) > n), (
            f'no answer to cmd_wrench stamped {ns}'
        )
        assert len(self.cmd) == n + 1 and len(self.achieved) == n + 1
        return self.cmd[-1], self.achieved[-1]


def _achieved(msg):
    w = msg.wrench
    return (w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z)


@pytest.mark.parametrize('policy', POLICIES)
def test_thrusts_and_achieved_wrench_match_the_library(ros, policy):
    io = MixerIO(ros, policy)
    reference = Mixer(VEHICLE, policy)
    requests = [
        (4 * 2.33, 0.0, 0.0, 0.0),  # hover-like, no torque
        (8.0, 0.05, -0.03, 0.004),  # small torques: inside the limits
        (2.0, -0.2, 0.1, -0.02),  # controller-sized torques at base thrust
        (40.0, 0.0, 0.0, 0.0),  # collective above 4 x max: saturates
        (8.0, 2.0, 0.0, 0.0),  # roll beyond the motors' differential
        (8.0, 0.0, 0.0, 0.5),  # yaw beyond what fits
        (-3.0, 0.01, 0.0, 0.0),  # negative collective: rotors do not reverse
    ]
    for k, w in enumerate(requests):
        ns = 1_000_000_000 * k + 10_000_000 * (k + 1) + 7
        cmd, ach = io.send(ns, w)
        expected = reference.allocate(w)
        assert messages.stamp_to_ns(cmd.header.stamp) == ns
        assert messages.stamp_to_ns(ach.header.stamp) == ns
        assert list(cmd.name) == MOTORS
        assert list(cmd.effort) == pytest.approx(list(expected.thrusts_n), abs=1e-12)
        fwd = reference.forward(list(cmd.effort))
        np.testing.assert_allclose(_achieved(ach), (0.0, 0.0, *fwd), atol=1e-12)
        np.testing.assert_allclose(fwd, expected.achieved, atol=1e-12)
        assert ach.header.frame_id == 'base_link'
        if expected.any_saturated:
            # A saturating request is visibly not met: the anti-windup needs this.
            assert not np.allclose(_achieved(ach)[2:], w, atol=1e-6), (policy, w)
        else:
            np.testing.assert_allclose(_achieved(ach)[2:], w, atol=1e-12)
    assert io.node.rejected == 0


def test_saturating_request_reports_what_is_achieved(ros):
    io = MixerIO(ros)
    w = (40.0, 0.0, 0.0, 0.0)
    cmd, ach = io.send(5, w)
    # Collective 40 N on four 8 N motors: every motor at its limit, 32 N achieved.
    assert list(cmd.effort) == [TMAX] * 4
    assert ach.wrench.force.z == pytest.approx(4 * TMAX, abs=1e-12)
    assert ach.wrench.force.z != w[0]
    # A roll torque beyond the differential: attitude kept in direction, less of it.
    cmd, ach = io.send(6, (8.0, 2.0, 0.0, 0.0))
    assert 0.0 < ach.wrench.torque.x < 2.0
    assert ach.wrench.torque.y == pytest.approx(0.0, abs=1e-12)


BAD_VALUES = [math.nan, math.inf, -math.inf]
COMPONENTS = ['force.z', 'torque.x', 'torque.y', 'torque.z']


def _set(msg, component, value):
    part, axis = component.split('.')
    setattr(getattr(msg.wrench, part), axis, value)


def test_non_finite_component_gives_zero_thrust_and_is_counted(ros):
    io = MixerIO(ros)
    good = (8.0, 0.05, 0.02, 0.001)
    count = 0
    for i, component in enumerate(COMPONENTS):
        for j, bad in enumerate(BAD_VALUES):
            # A good request first: zero thrust afterwards is then the rejection, not
            # a left-over.
            cmd, _ = io.send(100 + 10 * i + j, good)
            assert sum(cmd.effort) > 0.0
            ns = 1_000_000 * (i + 1) + 1000 * (j + 1)
            msg = messages.wrench_msg(ns, good)
            _set(msg, component, bad)
            cmd, ach = io.send(ns, msg=msg)
            count += 1
            assert list(cmd.effort) == ZERO, (component, bad)
            assert list(cmd.name) == MOTORS
            assert messages.stamp_to_ns(cmd.header.stamp) == ns
            assert messages.stamp_to_ns(ach.header.stamp) == ns
            assert _achieved(ach) == (0.0,) * 6
            assert io.node.rejected == count, (component, bad)


@pytest.mark.parametrize('axis,value', [('x', 0.5), ('y', -0.1), ('x', math.nan)])
def test_lateral_force_is_rejected(ros, axis, value):
    io = MixerIO(ros)
    msg = messages.wrench_msg(42, (8.0, 0.0, 0.0, 0.0))
    setattr(msg.wrench.force, axis, value)
    cmd, ach = io.send(42, msg=msg)
    assert list(cmd.effort) == ZERO
    assert messages.stamp_to_ns(cmd.header.stamp) == 42
    assert _achieved(ach) == (0.0,) * 6
    assert io.node.rejected == 1


@pytest.mark.parametrize('policy', POLICIES)
def test_thrust_stays_within_limits_over_a_random_sweep(ros, policy):
    io = MixerIO(ros, policy)
    reference = Mixer(VEHICLE, policy)
    rng = np.random.default_rng(20260314)
    # Requests from well inside to far outside the envelope: collective from below 0
    # to above 4 x max, torques at a tenth, once and four times the motors' authority.
    n = 120
    torque = rng.uniform(-1.0, 1.0, size=(n, 3)) * np.array([0.8, 0.8, 0.15])
    torque *= rng.choice([0.1, 1.0, 4.0], size=(n, 1))
    requests = np.column_stack([rng.uniform(-2.0, 5 * TMAX, n), torque])
    saturated = 0
    for k, w in enumerate(requests):
        cmd, ach = io.send(k + 1, tuple(float(v) for v in w))
        effort = np.array(cmd.effort)
        assert np.all(effort >= 0.0) and np.all(effort <= TMAX), (w, effort)
        expected = reference.allocate(w)
        np.testing.assert_allclose(effort, expected.thrusts_n, atol=1e-12)
        forward = reference.forward(effort.tolist())
        np.testing.assert_allclose(_achieved(ach)[2:], forward, atol=1e-12)
        saturated += expected.any_saturated
    # The sweep must exercise the saturation branches, not only the linear region.
    assert 20 < saturated < len(requests)


def test_bad_policy_at_start_names_the_parameter(ros):
    from quadfloat_ros.nodes.mixer import MixerNode

    with pytest.raises(ConfigError, match='mixer.saturation_policy'):
        ros.node(MixerNode, {'mixer.saturation_policy': 'clip_everything'})


def test_bad_vehicle_parameter_at_start_names_it(ros):
    from quadfloat_ros.nodes.mixer import MixerNode

    with pytest.raises(ConfigError, match='vehicle.motor_thrust_max_n'):
        ros.node(MixerNode, {'vehicle.motor_thrust_max_n': 0.0})


def test_reference_policies_differ_on_a_saturating_request():
    # Known answer for the test table above: the two policies are distinguishable, so
    # the parametrised node test really checks that the node uses the configured one.
    w = (8.0, 0.5, 0.0, 0.2)
    a = Mixer(VEHICLE, 'prioritise_attitude').allocate(w).thrusts_n
    b = Mixer(VEHICLE, 'scale_all').allocate(w).thrusts_n
    assert not np.allclose(a, b)
