# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The plant node alone, driven by a probe that plays the rest of the graph.

In lockstep the probe answers each sample with a thrust command stamped with it; the
ground truth is then checked against the core (:class:`PlantModel` stepped
physics_rate/control_rate times per tick with the mixer's forward map of the thrusts
that may reach the motors), so every safety rule shows up as a known trajectory: a
rejected command is a tick of zero thrust, a clamped one a tick of clamped thrust.
"""

from collections.abc import Sequence
import dataclasses
import math
import time
from typing import cast

from nav_msgs.msg import Odometry
import numpy as np
import pytest
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState, Range

from quadfloat_ros.model.dynamics import PlantModel, euler_rate_matrix, rotation_matrix
from quadfloat_ros.model.environment import Environment
from quadfloat_ros.model.geometry import euler_from_quaternion
from quadfloat_ros.model.mixer import Mixer
from quadfloat_ros.model.sensors import ImuModel, LidarModel
from quadfloat_ros.params import ConfigError, load_config
from quadfloat_ros.ros import messages, qos


def _seq(values: object) -> Sequence[float]:
    """A numpy array where a signature says Sequence[float] (typing only)."""
    return cast('Sequence[float]', values)


CFG = load_config()
MOTORS = ['motor_1', 'motor_2', 'motor_3', 'motor_4']
ZERO = (0.0, 0.0, 0.0, 0.0)
TICK_NS = int(round(1e9 / CFG.plant.control_rate_hz))
TMAX = CFG.vehicle.motor_thrust_max_n
# The reference below is the paper's rigid-body model with the thrust applied at once;
# the motor lag and delay (vehicle.motor_*, on by default) are the core's, tested with
# the simulator (test_actuator), so these node tests turn them off.
IDEAL_MOTORS = {'vehicle.motor_time_constant_s': 0.0, 'vehicle.motor_delay_s': 0.0}


def _with(section, params, name):
    """``section`` with the ``name.*`` entries of ``params`` applied."""
    prefix = name + '.'
    changes = {
        k[len(prefix) :]: (tuple(v) if isinstance(v, list) else v)
        for k, v in params.items()
        if k.startswith(prefix)
    }
    return dataclasses.replace(section, **changes)


class Reference:
    """The core's answer: what the plant must do, tick by tick."""

    def __init__(self, params):
        self.vehicle = _with(CFG.vehicle, params, 'vehicle')
        self.plant = _with(CFG.plant, params, 'plant')
        self.env_p = _with(CFG.environment, params, 'environment')
        self.imu_p = _with(CFG.imu, params, 'imu')
        self.lidar_p = _with(CFG.lidar, params, 'lidar')
        self.model = PlantModel(self.vehicle)
        self.mixer = Mixer(self.vehicle)
        self.substeps = int(round(self.plant.physics_rate_hz / self.plant.control_rate_hz))
        self.dt = TICK_NS / 1e9 / self.substeps
        start = Environment(self.env_p).start_pose()
        self.state0 = self.model.initial_state(x_m=start.x_m, y_m=start.y_m, yaw_rad=start.yaw_rad)

    def tick(self, state, thrusts):
        """One control period with ``thrusts`` held."""
        wrench = self.mixer.forward(thrusts)
        for _ in range(self.substeps):
            state = self.model.step(state, _seq(wrench), self.dt)
        return state

    def run(self, thrust_per_tick):
        state = self.state0
        for thrusts in thrust_per_tick:
            state = self.tick(state, thrusts)
        return state


def state_from_odometry(msg):
    """The 12-element plant state that a ground-truth message encodes."""
    p = msg.pose.pose
    phi, theta, psi = euler_from_quaternion(
        (p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w)
    )
    t = msg.twist.twist
    v_world = rotation_matrix(phi, theta, psi) @ np.array([t.linear.x, t.linear.y, t.linear.z])
    eta_dot = np.linalg.solve(
        euler_rate_matrix(phi, theta), np.array([t.angular.x, t.angular.y, t.angular.z])
    )
    return np.array(
        [p.position.x, p.position.y, p.position.z, phi, theta, psi, *v_world, *eta_dot]
    )


class PlantIO:
    """The plant under test, every boundary topic recorded, a thrust_cmd publisher."""

    def __init__(self, ros, params=None):
        from quadfloat_ros.nodes.plant import PlantNode

        self.ros = ros
        self.params = {**IDEAL_MOTORS, **(params or {})}
        self.ref = Reference(self.params)
        # Listeners before the plant: its first samples go out from its constructor.
        self.clock = ros.listen(Clock, '/clock', qos.CLOCK)
        self.imu = ros.listen(Imu, 'imu/raw', qos.SENSOR_SUB)
        self.front = ros.listen(Range, 'lidar/front/range', qos.SENSOR_SUB)
        self.left = ros.listen(Range, 'lidar/left/range', qos.SENSOR_SUB)
        self.truth = []
        self.arrival = {}  # stamp -> wall time of its first arrival
        # Reliable and volatile: matches the ground truth of both modes (transient local
        # in lockstep, volatile in real time); created before the plant, it misses none.
        truth_qos = QoSProfile(
            depth=qos.HISTORY_DEPTH,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.VOLATILE,
        )
        ros.probe.create_subscription(Odometry, 'sim/ground_truth', self._on_truth, truth_qos)
        self.pub = ros.publisher(JointState, 'motors/thrust_cmd', qos.PUBLISHER)
        self.node = ros.node(PlantNode, self.params)
        ros.wait_for_subscribers('motors/thrust_cmd')

    def _on_truth(self, msg):
        self.arrival.setdefault(messages.stamp_to_ns(msg.header.stamp), time.monotonic())
        self.truth.append(msg)

    def truth_at(self, ns):
        for msg in reversed(self.truth):
            if messages.stamp_to_ns(msg.header.stamp) == ns:
                return msg
        return None

    def imu_at(self, ns):
        return next((m for m in self.imu if messages.stamp_to_ns(m.header.stamp) == ns), None)

    def wait_sample(self, ns, timeout_s=10.0):
        """Spin until the ground truth and the IMU sample of ``ns`` are in."""
        ok = self.ros.spin_until(
            lambda: self.truth_at(ns) is not None and self.imu_at(ns) is not None, timeout_s
        )
        assert ok, f'no sample at t = {ns / 1e9:.3f} s (plant at {self.node.ticks} ticks)'

    def command(self, ns, efforts, names=None):
        msg = JointState()
        msg.header.stamp = messages.ns_to_stamp(ns)
        msg.name = list(MOTORS if names is None else names)
        msg.effort = [float(v) for v in efforts]
        self.pub.publish(msg)

    def answer(self, ns, efforts, names=None):
        """Wait for sample ``ns``, answer it; return once the plant has advanced."""
        self.wait_sample(ns)
        ticks = self.node.ticks
        self.command(ns, efforts, names)
        assert self.ros.spin_until(lambda: self.node.ticks > ticks), (
            f'plant did not advance after the answer to t = {ns / 1e9:.3f} s'
        )

    def state_at(self, ns):
        self.wait_sample(ns)
        return state_from_odometry(self.truth_at(ns))


# ------------------------------------------------------------------------- start-up
def test_publishes_every_boundary_topic_at_t0_and_waits(ros):
    io = PlantIO(ros)
    ref = io.ref
    io.wait_sample(0)
    assert ros.spin_until(lambda: io.clock and io.front and io.left)
    # Still waiting: nothing but t = 0, however long nobody answers (under the start-up
    # grace period, there is no deadline miss).
    ros.spin_until(lambda: False, timeout_s=0.6)
    assert io.node.ticks == 0 and io.node.deadline_misses == 0
    for topic in (io.clock, io.imu, io.front, io.left, io.truth):
        stamps = {
            messages.stamp_to_ns(m.clock if isinstance(m, Clock) else m.header.stamp)
            for m in topic
        }
        assert stamps == {0}
    # Ground truth: at rest at the start pose (the centre of the pool, heading +x).
    odom = io.truth_at(0)
    assert odom.header.frame_id == 'odom' and odom.child_frame_id == 'base_link'
    np.testing.assert_allclose(state_from_odometry(odom), ref.state0, atol=1e-15)
    # IMU: the sensor model's first sample of this seed at rest.
    state0 = ref.state0
    f_b = ref.model.specific_force_body(_seq(state0), _seq(ref.mixer.forward(ZERO)))
    expected = ImuModel(ref.imu_p, seed=ref.plant.seed).sample(
        state0, f_b, ref.model.body_rates(_seq(state0))
    )
    imu = io.imu_at(0)
    assert imu.header.frame_id == ref.imu_p.frame_id
    q = imu.orientation
    np.testing.assert_allclose((q.x, q.y, q.z, q.w), expected.orientation, atol=1e-12)
    w, a = imu.angular_velocity, imu.linear_acceleration
    np.testing.assert_allclose((w.x, w.y, w.z), expected.angular_velocity, atol=1e-12)
    np.testing.assert_allclose((a.x, a.y, a.z), expected.linear_acceleration, atol=1e-12)
    assert a.z == pytest.approx(CFG.vehicle.gravity_m_s2, abs=0.1)  # floating at rest
    # Ranges: the LiDAR model's first reading (float32 on the wire), in the pool.
    reading = LidarModel(ref.lidar_p, Environment(ref.env_p), seed=ref.plant.seed + 1).sample(
        state0
    )
    front, left = io.front[0], io.left[0]
    assert front.range == pytest.approx(float(np.float32(reading.front_range_m)), abs=0)
    assert left.range == pytest.approx(float(np.float32(reading.left_range_m)), abs=0)
    # Centre of the 1.5 m pool, sensors 0.1 m from base_link: 0.65 m to the wall.
    assert front.range == pytest.approx(0.65, abs=0.02)
    assert (front.header.frame_id, left.header.frame_id) == ('lidar_front', 'lidar_left')
    assert front.radiation_type == Range.INFRARED
    assert front.max_range == pytest.approx(ref.lidar_p.max_range_m)
    assert front.min_range == pytest.approx(ref.lidar_p.min_range_m)
    assert front.field_of_view == pytest.approx(ref.lidar_p.field_of_view_rad)


# ------------------------------------------------------------------------- lockstep
def test_each_answer_advances_one_period_and_matches_the_model(ros):
    # The default configuration: /clock at every control tick (docs/lockstep.md).
    assert CFG.plant.clock_rate_hz == CFG.plant.control_rate_hz
    io = PlantIO(ros)
    rng = np.random.default_rng(7)
    n = 25
    # Around hover (weight / 4 = 2.33 N) with differential thrust: the vehicle rolls,
    # pitches, yaws and heaves, so every state component is exercised.
    plan = [tuple(float(v) for v in 2.33 + rng.uniform(-1.5, 1.5, 4)) for _ in range(n)]
    clock_seen = []
    for k, thrusts in enumerate(plan):
        io.answer(k * TICK_NS, thrusts)
        assert io.node.ticks == k + 1
        clock_seen.append(messages.stamp_to_ns(io.clock[-1].clock))
    state = io.state_at(n * TICK_NS)
    expected = io.ref.run(plan)
    np.testing.assert_allclose(state, expected, rtol=0, atol=1e-9)
    np.testing.assert_allclose(io.node.stats()['final_state'], expected, rtol=0, atol=1e-12)
    # The trajectory is not trivial: it really moved away from rest.
    assert np.max(np.abs(expected[3:6])) > 1e-4 and abs(expected[2]) > 1e-5
    # /clock follows the samples exactly one period at a time.
    assert ros.spin_until(lambda: messages.stamp_to_ns(io.clock[-1].clock) == n * TICK_NS)
    assert sorted(set(clock_seen)) == [k * TICK_NS for k in range(n)]
    stats = io.node.stats()
    assert (
        stats['ticks'],
        stats['deadline_misses'],
        stats['rejected_commands'],
        stats['clamped_commands'],
    ) == (n, 0, 0, 0)


def test_clock_comes_at_its_own_rate_and_at_the_stop(ros):
    # The speed lever, 10 Hz /clock at a 100 Hz control rate: ticks 0, 10, 20, ... and the
    # stop at 0.25 s, each before the samples of its tick (a recorder logs them then).
    assert CFG.plant.control_rate_hz == 100.0
    io = PlantIO(ros, {'stop_at_s': 0.25, 'plant.clock_rate_hz': 10.0})
    for k in range(25):
        io.answer(k * TICK_NS, (2.0,) * 4)
    assert ros.spin_until(lambda: messages.stamp_to_ns(io.clock[-1].clock) == 25 * TICK_NS)
    stamps = [messages.stamp_to_ns(m.clock) for m in io.clock]
    assert sorted(set(stamps)) == [0, 10 * TICK_NS, 20 * TICK_NS, 25 * TICK_NS]
    assert stamps[:3] == [0, 10 * TICK_NS, 20 * TICK_NS]  # once each before the stop
    assert io.node.ticks == 25
    # A reader that asks for what is offered (a recorder), matched only now, still gets
    # /clock from t = 0.
    history = []
    ros.probe.create_subscription(Clock, '/clock', history.append, qos.CLOCK_PUB)
    # As a set: a history's first sample may come after the others (Fast DDS).
    expected = {0, 10 * TICK_NS, 20 * TICK_NS, 25 * TICK_NS}
    assert ros.spin_until(lambda: {messages.stamp_to_ns(m.clock) for m in history} == expected)


def test_pipe_front_range_is_plus_inf_beyond_max_range(ros):
    # In the pipe, heading +x looks along the axis: no wall within 2 m (REP 117: +inf).
    io = PlantIO(ros, {'environment.geometry': 'pipe'})
    io.wait_sample(0)
    assert ros.spin_until(lambda: io.front and io.left)
    assert io.front[0].range == math.inf
    # The left ray meets the pipe wall: finite, what the model says.
    reading = LidarModel(
        io.ref.lidar_p, Environment(io.ref.env_p), seed=io.ref.plant.seed + 1
    ).sample(io.ref.state0)
    assert math.isfinite(io.left[0].range)
    assert io.left[0].range == float(np.float32(reading.left_range_m))


def test_pool_start_pose_beyond_max_range_gives_plus_inf(ros):
    # A 5 m pool, the vehicle started 2 m behind the centre: 4.4 m of water ahead
    # (beyond the 2 m max range: +inf), 1.5 m to the left wall (finite).
    io = PlantIO(ros, {'environment.pool_diameter_m': 5.0, 'environment.start_x_m': -2.0})
    io.wait_sample(0)
    assert ros.spin_until(lambda: io.front and io.left)
    assert io.front[0].range == math.inf
    assert io.left[0].range == pytest.approx(math.sqrt(2.5**2 - 2.0**2) - 0.1, abs=0.02)
    np.testing.assert_allclose(
        state_from_odometry(io.truth_at(0))[:3], [-2.0, 0.0, 0.0], atol=1e-15
    )


GOOD = (3.0, 2.0, 2.5, 1.5)

# (label, names, efforts): each must be rejected, counted, and turned into zero thrust.
REJECTED = [
    ('NaN effort', MOTORS, [3.0, math.nan, 2.0, 2.0]),
    ('+inf effort', MOTORS, [3.0, 2.0, math.inf, 2.0]),
    ('-inf effort', MOTORS, [-math.inf, 2.0, 2.0, 2.0]),
    ('three motors', MOTORS[:3], [3.0, 2.0, 2.0]),
    ('five motors', MOTORS + ['motor_5'], [3.0, 2.0, 2.0, 2.0, 2.0]),
    ('names shorter than efforts', MOTORS[:3], [3.0, 2.0, 2.0, 2.0]),
    ('no names', [], [3.0, 2.0, 2.0, 2.0]),
    ('unknown motor name', ['motor_1', 'motor_2', 'motor_3', 'motor_5'], list(GOOD)),
    ('duplicate names', ['motor_1', 'motor_1', 'motor_3', 'motor_4'], list(GOOD)),
    ('empty', [], []),
]


def test_malformed_commands_are_rejected_and_give_zero_thrust(ros):
    io = PlantIO(ros, {'plant.lockstep_timeout_s': 5.0})
    applied = []
    t = 0
    for i, (label, names, efforts) in enumerate(REJECTED):
        # A good tick first, so that zero thrust after the bad one is the rejection.
        io.answer(t, GOOD)
        applied.append(GOOD)
        t += TICK_NS
        io.answer(t, efforts, names)
        applied.append(ZERO)
        t += TICK_NS
        assert io.node.rejected_commands == i + 1, label
    np.testing.assert_allclose(io.state_at(t), io.ref.run(applied), rtol=0, atol=1e-9)
    # Had the bad ticks held the previous command, the trajectory would differ.
    held = [GOOD] * len(applied)
    assert not np.allclose(io.ref.run(held), io.ref.run(applied), atol=1e-6)
    assert io.node.clamped_commands == 0 and io.node.deadline_misses == 0


def test_out_of_range_thrusts_are_clamped_never_applied_beyond(ros):
    io = PlantIO(ros)
    sent = [
        (MOTORS, [9.5, -1.0, 4.0, 2.0]),  # above the limit and negative
        (MOTORS, [100.0, 100.0, 100.0, 100.0]),  # far above on every motor
        (MOTORS, [-0.5, -0.5, -0.5, -0.5]),  # negative on every motor
        (['motor_3', 'motor_1', 'motor_4', 'motor_2'], [1.0, 2.0, 3.0, 4.0]),  # any order
        (MOTORS, [TMAX, 0.0, TMAX, 0.0]),  # on the limits: not clamped
    ]
    applied = [
        (TMAX, 0.0, 4.0, 2.0),
        (TMAX,) * 4,
        ZERO,
        (2.0, 4.0, 1.0, 3.0),
        (TMAX, 0.0, TMAX, 0.0),
    ]
    for k, (names, efforts) in enumerate(sent):
        io.answer(k * TICK_NS, efforts, names)
    np.testing.assert_allclose(
        io.state_at(len(sent) * TICK_NS), io.ref.run(applied), rtol=0, atol=1e-9
    )
    assert io.node.clamped_commands == 3
    assert io.node.rejected_commands == 0


def test_command_for_another_sample_is_ignored_as_stale(ros):
    io = PlantIO(ros, {'plant.lockstep_timeout_s': 5.0})
    io.answer(0, GOOD)
    io.answer(TICK_NS, GOOD)
    io.wait_sample(2 * TICK_NS)
    # Answers to the previous sample and to one not sent yet: neither is ours.
    io.command(TICK_NS, [TMAX] * 4)
    io.command(3 * TICK_NS, [TMAX] * 4)
    io.command(2 * TICK_NS + 1, [TMAX] * 4)
    assert ros.spin_until(lambda: io.node.stale_commands == 3)
    ros.spin_until(lambda: io.node.ticks > 2, timeout_s=0.5)
    assert io.node.ticks == 2, 'a stale command advanced the plant'
    io.answer(2 * TICK_NS, (1.0, 1.0, 1.0, 1.0))
    expected = io.ref.run([GOOD, GOOD, (1.0, 1.0, 1.0, 1.0)])
    np.testing.assert_allclose(io.state_at(3 * TICK_NS), expected, rtol=0, atol=1e-9)
    assert io.node.rejected_commands == 0 and io.node.deadline_misses == 0


def test_lockstep_never_advances_without_the_answer_and_fails_after_the_timeout(ros):
    # Lockstep is exact or it stops: a missing answer is waited for (never replaced by
    # the held command), and after plant.lockstep_timeout_s the run fails, naming the
    # stamp it waited for.
    timeout_s = 0.5
    io = PlantIO(ros, {'plant.lockstep_timeout_s': timeout_s})
    io.answer(0, GOOD)
    io.wait_sample(TICK_NS)
    with pytest.raises(
        RuntimeError,
        match=r'lockstep broken: no motors/thrust_cmd stamped '
        r'0\.010 s',
    ):
        ros.spin_until(lambda: False, timeout_s=10 * timeout_s)
    assert io.node.ticks == 1 and io.node.deadline_misses == 0
    # A command stamped for another tick is not the answer: ignored, counted.
    stale = io.node.stale_commands
    io.command(0, GOOD)
    assert ros.spin_until(lambda: io.node.stale_commands == stale + 1)
    assert io.node.ticks == 1


def test_a_second_clock_on_the_domain_stops_the_plant_naming_it(ros, monkeypatch):
    # Two simulations on one ROS domain answer each other's samples (seen: a paper run
    # beside another engineer's sim stalled for 60 s with 'is the mixer running?').  A
    # plant of the same name counts: only this plant's own publisher is left out.
    from quadfloat_ros.sim import plant_wait

    monkeypatch.setattr(plant_wait, 'OTHER_CLOCK_PERSIST_S', 1.5)
    io = PlantIO(ros)
    io.answer(0, GOOD)
    other = ros.add(Node('plant', context=ros.context))
    other.create_publisher(Clock, '/clock', qos.CLOCK_PUB)
    started = time.monotonic()
    with pytest.raises(
        RuntimeError,
        match=r'another node publishes /clock on ROS domain \d+ \(/plant\) for \d+ s: two '
        r'simulations on one domain share every topic; give one of them another ROS_DOMAIN_ID',
    ):
        ros.spin_until(lambda: False, timeout_s=15)
    assert time.monotonic() - started >= 1.5  # listed for persist_s first


def test_other_clocks_stop_only_once_listed_past_a_dead_processs_lease():
    from quadfloat_ros.sim.plant_wait import OtherClocks

    watch = OtherClocks(persist_s=25.0)
    assert watch.hint() == ''
    watch.update(['/plant'], 0.0, 7)
    watch.update(['/plant'], 24.0, 7)
    assert watch.hint() == (
        '; note: another node publishes /clock on this domain (/plant): a second '
        'simulation, or one that died in the last 20 s'
    )
    watch.update([], 24.5, 7)  # the lease ran out: gone, and the count starts again
    assert watch.hint() == (
        '; note: another node published /clock on this domain during this run (/plant): '
        "a second simulation may have answered this one's samples"
    )
    watch.update(['/b/plant'], 30.0, 7)
    watch.update(['/b/plant', '/c/plant'], 50.0, 7)  # each counted from its own start
    with pytest.raises(RuntimeError, match=r'ROS domain 7 \(/b/plant\) for 25 s'):
        watch.update(['/b/plant', '/c/plant'], 55.0, 7)


# ------------------------------------------------------------------------- realtime
def _applied_per_tick(io, candidates):
    """For each pair of consecutive ground-truth samples, which candidate was applied.

    :return: {tick start ns: index into candidates, or None if none fits}.
    """
    by_ns = {messages.stamp_to_ns(m.header.stamp): state_from_odometry(m) for m in io.truth}
    out = {}
    for ns, state in sorted(by_ns.items()):
        nxt = by_ns.get(ns + TICK_NS)
        if nxt is None:
            continue
        fits = [
            i
            for i, c in enumerate(candidates)
            if np.allclose(io.ref.tick(state, c), nxt, rtol=0, atol=1e-9)
        ]
        out[ns] = fits[0] if fits else None
    return out


def test_realtime_command_older_than_timeout_gives_zero_thrust(ros):
    timeout_s = 0.05
    io = PlantIO(ros, {'plant.mode': 'realtime', 'plant.command_timeout_s': timeout_s})
    # Realtime: the plant advances on the wall clock, answered or not.
    assert ros.spin_until(lambda: io.node.ticks >= 5, timeout_s=10.0)
    latest = max(messages.stamp_to_ns(m.header.stamp) for m in io.imu)
    thrust = (4.0, 4.0, 4.0, 4.0)
    io.command(latest, thrust)
    t_cmd = latest
    assert ros.spin_until(lambda: io.node.ticks * TICK_NS > t_cmd + 0.25e9, timeout_s=10.0)
    # Then a command that is already too old on arrival: rejected.
    latest = max(messages.stamp_to_ns(m.header.stamp) for m in io.imu)
    old = latest - int(0.2e9)
    rejected = io.node.rejected_commands
    io.command(old, (TMAX,) * 4)
    assert ros.spin_until(lambda: io.node.rejected_commands == rejected + 1)
    end = io.node.ticks * TICK_NS + int(0.1e9)
    assert ros.spin_until(lambda: io.node.ticks * TICK_NS > end, timeout_s=10.0)
    ros.spin_until(lambda: io.truth_at(end) is not None, timeout_s=2.0)
    applied = _applied_per_tick(io, [ZERO, thrust, (TMAX,) * 4])
    assert applied, 'no consecutive ground-truth samples'
    assert None not in applied.values(), f'a tick fits no candidate: {applied}'
    used = sorted(ns for ns, i in applied.items() if i == 1)
    assert used, 'the fresh command was never applied'
    # Zero-order hold while fresh, never once older than the timeout.
    assert all(t_cmd <= ns <= t_cmd + int(timeout_s * 1e9) for ns in used), used
    assert used == list(range(used[0], used[-1] + TICK_NS, TICK_NS))
    assert all(i == 0 for ns, i in applied.items() if ns > t_cmd + timeout_s * 1e9)
    # The stale command was never applied.
    assert 2 not in applied.values()
    # The fresh command went stale once while held: one counted switch to zero thrust.
    assert io.node.stale_holds == 1


def test_realtime_tick_without_its_answer_is_a_counted_deadline_miss(ros):
    io = PlantIO(ros, {'plant.mode': 'realtime'})
    assert ros.spin_until(lambda: io.node.ticks >= 3, timeout_s=10.0)
    assert io.node.deadline_misses == 0  # nothing answered yet: the run has not started
    k = io.node.ticks
    io.command(k * TICK_NS, GOOD)
    assert ros.spin_until(lambda: io.node.deadline_misses >= 1, timeout_s=10.0)
    # Tick k was answered: at most the ticks after it are misses.
    assert io.node.deadline_misses <= io.node.ticks - k - 1
    # From then on nothing answers: exactly one miss a tick, none lost or doubled.
    ticks, misses = io.node.ticks, io.node.deadline_misses
    assert ros.spin_until(lambda: io.node.ticks >= ticks + 10, timeout_s=10.0)
    assert io.node.deadline_misses - misses == io.node.ticks - ticks


# ------------------------------------------------------------------------- parameters
BAD_PARAMETERS = [
    ('plant.physics_rate_hz', 150.0),  # not a whole multiple of 100 Hz
    ('plant.control_rate_hz', 300.0),  # 200 Hz physics is not a multiple of it
    ('vehicle.mass_kg', 0.0),
    ('vehicle.mass_kg', -1.0),
    ('vehicle.mass_kg', 'heavy'),
    ('plant.mode', 'fast'),
    ('plant.lockstep_timeout_s', 0.0),
    ('plant.command_timeout_s', -0.1),
    ('plant.seed', -1),
    ('vehicle.damping_linear', [1.0, 2.0]),
    # Rejected by the core rather than the schema: must still be a ConfigError (exit
    # code 2 of run_node) that names the parameter.
    ('vehicle.waterplane_area_m2', 0.01),  # rest draft 0.095 m > 0.05 m hull
    ('environment.start_x_m', 5.0),  # outside the 1.5 m pool
    ('fault_imu_stop_at_s', -1.0),  # fault injection: a sim time >= 0
    ('fault_lidar_stop_at_s', -0.5),
]


@pytest.mark.parametrize('name,value', BAD_PARAMETERS)
def test_bad_parameter_at_start_raises_config_error_naming_it(ros, name, value):
    from quadfloat_ros.nodes.plant import PlantNode

    with pytest.raises(ConfigError) as info:
        ros.node(PlantNode, {name: value})
    if name == 'vehicle.waterplane_area_m2':
        assert 'vehicle.' in str(info.value)
    else:
        assert name in str(info.value)


def test_fault_injection_stops_the_imu_or_the_lidar_at_its_time_and_ready_is_latched(ros):
    """fault_*_stop_at_s: the sensor sends nothing from that sim time on (real time, so
    the plant keeps ticking without answers); boundary/ready is true from the start."""
    from std_msgs.msg import Bool

    from quadfloat_ros.nodes.plant import PlantNode

    stop_imu_s, stop_lidar_s = 1.0, 1.5
    node = ros.node(
        PlantNode,
        {
            'plant.mode': 'realtime',
            'fault_imu_stop_at_s': stop_imu_s,
            'fault_lidar_stop_at_s': stop_lidar_s,
        },
    )
    ready = ros.listen(Bool, 'boundary/ready', qos.LATCHED)
    imu = ros.listen(Imu, 'imu/raw', qos.SENSOR_SUB)
    front = ros.listen(Range, 'lidar/front/range', qos.SENSOR_SUB)
    assert ros.spin_until(lambda: ready and [m.data for m in ready] == [True])
    # Past both stops by more than the 1 s rate window (sim time: the plant's ticks).
    assert ros.spin_until(lambda: node.ticks * 0.01 > stop_lidar_s + 1.1, 20.0)
    stamps = [messages.stamp_to_ns(m.header.stamp) for m in imu]
    assert stamps and max(stamps) < stop_imu_s * 1e9
    ranges = [messages.stamp_to_ns(m.header.stamp) for m in front]
    assert ranges and max(ranges) < stop_lidar_s * 1e9
    # Its /diagnostics entry says so.
    health = node._diag.entries()[0]
    assert health.name == '/plant: health' and health.level == 2  # ERROR
    assert 'rate_out_hz.imu/raw = 0 Hz' in health.message
    assert 'rate_out_hz.lidar/front/range = 0 Hz' in health.message


def test_a_plant_started_alone_says_whom_it_waits_for(ros, monkeypatch):
    # It sent its first sample to no one: it says so (and what would answer) instead of
    # waiting without a word, and fails at the start-up timeout naming them.
    from quadfloat_ros.nodes.plant import PlantNode
    from quadfloat_ros.sim import plant_wait

    monkeypatch.setattr(plant_wait, 'STARTUP_TIMEOUT_S', 1.0)
    ros.node(PlantNode)
    with pytest.raises(RuntimeError) as failed:
        ros.spin_until(lambda: False, timeout_s=10)
    text = str(failed.value)
    assert 'no motors/thrust_cmd for the first sample within 1.0 s' in text
    assert 'imu/raw has no reader (the imu_driver)' in text
    assert 'lidar/front/range has no reader (the lidar_driver)' in text
    assert 'motors/thrust_cmd has no publisher (the mixer)' in text
    assert 'quadfloat sim --no-plant' in text


@pytest.mark.parametrize('mode', ['lockstep', 'realtime'])
def test_boundary_qos_per_mode_and_overridable_from_parameters(ros, mode):
    # Real time (the vehicle's QoS): REP 2003's sensor data for the samples, so a late
    # joiner gets no stale history; lockstep: the reliable, transient-local history.
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

    from quadfloat_ros.nodes.plant import PlantNode

    ros.node(PlantNode, {'plant.mode': mode})

    def offered(topic):
        infos = ros.probe.get_publishers_info_by_topic(topic)
        assert len(infos) == 1, (topic, infos)
        return infos[0].qos_profile.reliability, infos[0].qos_profile.durability

    reliable, latched = ReliabilityPolicy.RELIABLE, DurabilityPolicy.TRANSIENT_LOCAL
    best_effort, volatile = ReliabilityPolicy.BEST_EFFORT, DurabilityPolicy.VOLATILE
    assert ros.spin_until(lambda: ros.probe.count_publishers('/imu/raw') == 1)
    for topic in ('/imu/raw', '/lidar/front/range', '/lidar/left/range'):
        assert offered(topic) == (
            (reliable, latched) if mode == 'lockstep' else (best_effort, volatile)
        )
    # The simulation's own topics keep their history (a recording starts on them).
    for topic in ('/sim/ground_truth', '/clock'):
        assert offered(topic) == (reliable, latched)
    assert offered('/boundary/ready') == (reliable, latched)  # latched state: both modes
    # Still, flat water (the default): no truth of the water is published.
    assert ros.probe.count_publishers('/sim/current') == 0
    assert ros.probe.count_publishers('/sim/disturbance') == 0
    assert ros.probe.count_publishers('/sim/surface') == 0


def test_a_boundary_publisher_qos_is_changed_from_a_parameter(ros):
    from rclpy.qos import ReliabilityPolicy

    from quadfloat_ros.nodes.plant import PlantNode

    ros.node(
        PlantNode,
        {'plant.mode': 'realtime', 'qos_overrides./imu/raw.publisher.reliability': 'reliable'},
    )
    assert ros.spin_until(lambda: ros.probe.count_publishers('/imu/raw') == 1)
    (info,) = ros.probe.get_publishers_info_by_topic('/imu/raw')
    assert info.qos_profile.reliability == ReliabilityPolicy.RELIABLE
    (front,) = ros.probe.get_publishers_info_by_topic('/lidar/front/range')
    assert front.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT


def test_the_surface_at_the_hull_is_published_with_waves(ros):
    """With ambient waves alone (no hull coupling): sim/surface at a tick is the plane
    waves' slope and elevation at the hull's ground-truth position and the tick's time."""
    from geometry_msgs.msg import Vector3Stamped

    from quadfloat_ros.model.waves import surface_waves

    params = {
        'environment.waves_enabled': True,
        'environment.waves_hull_coupling': 0.0,
        'environment.waves_ambient_amplitude_m': 0.003,
        'environment.waves_ambient_period_s': 1.0,
    }
    truth_qos = QoSProfile(
        depth=qos.HISTORY_DEPTH,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.VOLATILE,
    )
    seen = ros.listen(Vector3Stamped, 'sim/surface', truth_qos)
    io = PlantIO(ros, params)
    n = 10
    for k in range(n):
        io.answer(k * TICK_NS, ZERO)
    x, y = io.state_at(n * TICK_NS)[:2]
    assert ros.spin_until(
        lambda: any(messages.stamp_to_ns(m.header.stamp) == n * TICK_NS for m in seen)
    )
    got = next(m for m in seen if messages.stamp_to_ns(m.header.stamp) == n * TICK_NS)
    waves = surface_waves(io.ref.env_p, io.ref.vehicle)
    assert waves is not None and waves.pool is None and waves.ambient is not None
    t_s = n * TICK_NS / 1e9
    slope = waves.ambient.slope(x, y, t_s)
    eta = waves.ambient.elevation(x, y, t_s)
    assert got.header.frame_id == 'odom'
    assert (got.vector.x, got.vector.y, got.vector.z) == pytest.approx((*slope, eta), abs=1e-12)
    assert abs(eta) > 1e-5  # a real wave, not a zero that matches anything


def test_a_current_moves_the_plant_and_is_published_as_the_truth(ros):
    """With environment.current_*: sim/current carries the true current each tick, the
    ground truth drifts as the core's model in that current (relative-velocity damping),
    and sim/disturbance carries the water's push, D_X v_c (linear isotropic damping)."""
    from geometry_msgs.msg import Vector3Stamped, WrenchStamped

    from quadfloat_ros.model.current import water_current

    params = {'environment.current_speed_m_s': 0.1, 'environment.current_direction_rad': 0.5}
    truth_qos = QoSProfile(
        depth=qos.HISTORY_DEPTH,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.VOLATILE,
    )
    seen = ros.listen(Vector3Stamped, 'sim/current', truth_qos)
    pushed = ros.listen(WrenchStamped, 'sim/disturbance', truth_qos)
    io = PlantIO(ros, params)
    n = 10
    for k in range(n):
        io.answer(k * TICK_NS, ZERO)
    state = io.state_at(n * TICK_NS)
    ref, field = io.ref, water_current(io.ref.env_p)
    assert field is not None
    expected = ref.state0
    for _ in range(n):
        wrench = ref.mixer.forward(ZERO)
        cur = field.velocity(0.0, 0.0, 0.0)
        for _ in range(ref.substeps):
            expected = ref.model.step(expected, _seq(wrench), ref.dt, cur)
    np.testing.assert_allclose(state, expected, rtol=0, atol=1e-9)
    assert expected[0] > 1e-5 and expected[1] > 1e-5  # it drifted with the water
    assert ros.spin_until(
        lambda: any(messages.stamp_to_ns(m.header.stamp) == n * TICK_NS for m in seen)
    )
    last = next(m for m in seen if messages.stamp_to_ns(m.header.stamp) == n * TICK_NS)
    assert last.header.frame_id == 'odom'
    assert (last.vector.x, last.vector.y, last.vector.z) == pytest.approx(
        (0.1 * math.cos(0.5), 0.1 * math.sin(0.5), 0.0), abs=1e-15
    )
    assert ros.spin_until(
        lambda: any(messages.stamp_to_ns(m.header.stamp) == n * TICK_NS for m in pushed)
    )
    push = next(m for m in pushed if messages.stamp_to_ns(m.header.stamp) == n * TICK_NS)
    d_x = ref.model.vehicle.damping_linear[0]
    assert push.header.frame_id == 'odom'
    assert (push.wrench.force.x, push.wrench.force.y, push.wrench.torque.z) == pytest.approx(
        (d_x * 0.1 * math.cos(0.5), d_x * 0.1 * math.sin(0.5), 0.0), rel=1e-9, abs=1e-15
    )
