# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""``plant``: the simulated Quad-float, owner of the hardware boundary topics.

It owns what a Teensy bridge would publish, plus ``sim/ground_truth`` and ``/clock``,
and advances on ``motors/thrust_cmd``: in lockstep one tick per command, failing the
run when none comes (:mod:`quadfloat_ros.sim.plant_wait`).  The tick is
:class:`~quadfloat_ros.sim.simulator.Simulator`'s, the samples
:class:`~quadfloat_ros.nodes.plant_outputs.PlantOutputs`'.  Topics and parameters:
``plant --help``.
"""

from __future__ import annotations

from collections.abc import Sequence
import json
import math
from pathlib import Path
import time
from typing import Any

from geometry_msgs.msg import Vector3Stamped, WrenchStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import Imu, JointState, Range
from std_msgs.msg import Bool

from quadfloat_ros.model.current import water_current
from quadfloat_ros.model.dynamics import PlantModel
from quadfloat_ros.model.environment import Environment
from quadfloat_ros.model.mixer import Mixer
from quadfloat_ros.model.waves import surface_waves
from quadfloat_ros.nodes.plant_outputs import PlantOutputs, floats
from quadfloat_ros.nodes.runner import run_node
from quadfloat_ros.params import ConfigError, check_wall_contact
from quadfloat_ros.params.ros import declare_config
from quadfloat_ros.ros import messages, qos
from quadfloat_ros.ros.diagnostics_pub import NodeDiagnostics
from quadfloat_ros.ros.qos_events import WatchesQos
from quadfloat_ros.safety.limits import ZERO_THRUST, CommandRejected, check_thrust_command
from quadfloat_ros.sim.plant_wait import AnswerWait, OtherClocks
from quadfloat_ros.sim.simulator import Simulator

WATCHDOG_PERIOD_S = 0.01
# Period of the last /clock's repeats after the stop.
RESEND_PERIOD_S = 0.2
# Wall period of the look for another /clock publisher on the domain.
OTHER_CLOCK_CHECK_PERIOD_S = 1.0
# The plant's samples and the node of the graph that reads each (what a plant started
# alone says it waits for).
BOUNDARY_READERS = {
    'imu/raw': 'imu_driver',
    'lidar/front/range': 'lidar_driver',
    'lidar/left/range': 'lidar_driver',
}


class PlantNode(WatchesQos, Node):
    """Simulated plant: rigid-body model, IMU and LiDAR models, /clock.

    Subscribes ``motors/thrust_cmd`` (sensor_msgs/JointState); publishes ``imu/raw``
    (sensor_msgs/Imu), ``lidar/front/range`` and ``lidar/left/range`` (sensor_msgs/Range),
    ``sim/ground_truth`` (nav_msgs/Odometry) and ``/clock``.  A Teensy bridge that owns the
    same topics replaces it with nothing else changed.

    Two modes (``plant.mode``):

    - ``lockstep``: publish the samples of tick t, wait for the command stamped t, then
      advance one control period.  The plant never advances without that command: while it
      waits it logs what it waits for, and after ``plant.lockstep_timeout_s`` of wall time
      the run fails (exit 1) instead of diverging (:mod:`quadfloat_ros.sim.plant_wait`).
      Every edge of the graph is reliable and transient local in this mode
      (``quadfloat_ros.ros.qos``), so same seed and configuration give bit-identical ground
      truth run after run, under any load.
    - ``realtime``: advance one control period per period of the wall clock, with a
      zero-order hold of the latest command, as hardware would see it.

    The plant is the clock, so it ignores ``use_sim_time`` for its own timers (they run on
    the steady wall clock).  The samples of a tick (sensor models, fault injection, the
    messages as CDR bytes) are :class:`~quadfloat_ros.nodes.plant_outputs.PlantOutputs`'s.
    It stops with an error when another node keeps publishing ``/clock``: a second
    simulation (or a bag played with its clock) on the same ROS domain
    (:class:`~quadfloat_ros.sim.plant_wait.OtherClocks`).
    """

    def __init__(self, **kwargs) -> None:
        super().__init__('plant', **kwargs)
        self.set_parameters([Parameter('use_sim_time', value=False)])
        cfg = declare_config(
            self, ['vehicle', 'environment', 'imu', 'lidar', 'plant', 'diagnostics', 'frames']
        )
        self._p = cfg['plant']
        self._lockstep = self._p.mode == 'lockstep'
        fault_stop_ns = self._declare_run_parameters()
        self._build_simulation(cfg, fault_stop_ns)
        self._reset_counters()
        self._create_publishers(cfg)
        self._create_diagnostics(cfg)
        self._create_inputs_and_timers()
        self.get_logger().info(
            f'plant up: {self._p.mode}, control {self._p.control_rate_hz} Hz, physics '
            f'{self._p.physics_rate_hz} Hz, seed {self._p.seed}, geometry '
            f'{cfg["environment"].geometry}'
        )

    def _declare_run_parameters(self) -> dict[str, int | None]:
        """Declare the plant's own parameters; return the fault injection's stop times."""
        self._stats_path: str = self.declare_parameter(
            'stats_path',
            '',
            ParameterDescriptor(
                description="write the run's counters and latencies (JSON) here at the end",
                read_only=True,
            ),
        ).value
        stop_at_s: float = self.declare_parameter(
            'stop_at_s',
            0.0,
            ParameterDescriptor(
                description='sim time [s] at which the plant stops advancing (0 = never), so '
                'a run ends on exactly that state',
                read_only=True,
            ),
        ).value
        self._wait_for_topics: list[str] = list(
            self.declare_parameter(
                'wait_for_topics',
                [''],
                ParameterDescriptor(
                    description='published topics (relative names: imu/raw, '
                    'lidar/front/range, lidar/left/range, sim/ground_truth) that '
                    'must have a subscriber before the first sample is sent (a '
                    'recorder, so that its bag starts at t = 0); [""] = none',
                    read_only=True,
                ),
            ).value
        )
        if stop_at_s < 0:
            raise ConfigError(f'stop_at_s = {stop_at_s}: must be >= 0')
        # Fault injection (tests, drills): a sensor stream that stops at a sim time.
        fault_stop_ns = {
            'imu': self._declare_fault_stop('fault_imu_stop_at_s'),
            'lidar': self._declare_fault_stop('fault_lidar_stop_at_s'),
        }
        self._stop_at_ns = int(round(stop_at_s * 1e9)) if stop_at_s > 0 else None
        return fault_stop_ns

    def _build_simulation(self, cfg: dict[str, Any], fault_stop_ns: dict[str, int | None]) -> None:
        """The model, the simulator's tick and the outputs of each tick (the core's)."""
        self._vehicle = cfg['vehicle']
        # The hull stops at the wall (environment.wall_contact); the rules spanning
        # sections are checked here as load_config does.
        check_wall_contact(self._vehicle, cfg['environment'], self._p)
        self._model = PlantModel(self._vehicle, cfg['environment'])
        self._mixer = Mixer(self._vehicle)
        env = Environment(cfg['environment'])
        start = env.start_pose()
        # The water current (environment.current_*; None in still water).
        self._current = water_current(cfg['environment'])
        # The moving surface (environment.waves_*; None on flat water).
        self._waves = surface_waves(cfg['environment'], self._vehicle)
        # The tick (held command, stale -> zero thrust, RK4 substeps) is the core's.
        self._sim = Simulator(
            self._model,
            self._mixer,
            floats(self._model.initial_state(x_m=start.x_m, y_m=start.y_m, yaw_rad=start.yaw_rad)),
            control_rate_hz=self._p.control_rate_hz,
            physics_rate_hz=self._p.physics_rate_hz,
            command_timeout_s=self._p.command_timeout_s,
            current=self._current,
            waves=self._waves,
        )
        self._tick_ns = self._sim.tick_ns
        # Every output as CDR bytes built once; each tick writes stamps and values into
        # them (the sensor models, the LiDAR schedule and the fault injection are there).
        self._outputs = PlantOutputs(
            self._model,
            cfg['imu'],
            cfg['lidar'],
            env,
            seed=self._p.seed,
            control_rate_hz=self._p.control_rate_hz,
            clock_rate_hz=self._p.clock_rate_hz,
            fault_stop_ns=fault_stop_ns,
            state0=self._state,
            gravity_m_s2=self._vehicle.gravity_m_s2,
            frame_prefix=cfg['frames'].prefix,
        )

    def _reset_counters(self) -> None:
        """The counters reported at the end (and in ``stats_path``), and the run's clocks."""
        self.ticks = 0
        self.deadline_misses = 0
        self.rejected_commands = 0
        self.clamped_commands = 0
        self.stale_commands = 0
        self.stale_holds = 0  # held commands that aged past the timeout: zero thrust
        self._latencies_s: list[float] = []
        self._max_tilt = [0.0, 0.0]
        self._sent_wall: dict[int, float] = {}
        self._first_sent = False
        self._started = False
        self._wall_start = time.monotonic()  # lockstep: reset at the first answer
        self._cpu_start = time.process_time()
        # Wall and process CPU time when the run reached stop_at_s (None until then).
        self._stop_times: tuple[float, float] | None = None
        self._wait = AnswerWait(self._p.lockstep_timeout_s, time.monotonic())
        self._other_clocks = OtherClocks()

    def _create_publishers(self, cfg: dict[str, Any]) -> None:
        """/clock, the hardware boundary's samples, the ground truth, boundary/ready."""
        lockstep = self._lockstep
        self._pub_clock = self.create_publisher(ClockMsg, '/clock', qos.state_pub(lockstep))
        # The hardware boundary: the Teensy bridge's profiles in real time; a user may
        # override them from a parameters file (qos.OVERRIDABLE).
        # (A profile per publisher: rclpy writes the overrides into the one it gets.)
        self._pub_imu = self.create_publisher(
            Imu, 'imu/raw', qos.sensor_pub(lockstep), qos_overriding_options=qos.OVERRIDABLE
        )
        self._pub_front = self.create_publisher(
            Range,
            'lidar/front/range',
            qos.sensor_pub(lockstep),
            qos_overriding_options=qos.OVERRIDABLE,
        )
        self._pub_left = self.create_publisher(
            Range,
            'lidar/left/range',
            qos.sensor_pub(lockstep),
            qos_overriding_options=qos.OVERRIDABLE,
        )
        self._pub_truth = self.create_publisher(
            Odometry, 'sim/ground_truth', qos.state_pub(lockstep)
        )
        # The true water current, with a current only (docs/model.md, Water current).
        self._pub_current = (
            self.create_publisher(Vector3Stamped, 'sim/current', qos.state_pub(lockstep))
            if self._current is not None
            else None
        )
        self._current_msg = Vector3Stamped()
        self._current_msg.header.frame_id = cfg['frames'].prefix + messages.ODOM_FRAME
        # The true disturbance: the wrench the moving water puts on the hull beyond
        # still, flat water, with a current or waves only (docs/waves.md).
        self._pub_disturbance = (
            self.create_publisher(WrenchStamped, 'sim/disturbance', qos.state_pub(lockstep))
            if self._current is not None or self._waves is not None
            else None
        )
        self._disturbance_msg = WrenchStamped()
        self._disturbance_msg.header.frame_id = self._current_msg.header.frame_id
        # The water surface at the hull, with waves only, while somebody reads it: what
        # the live view draws.
        self._pub_surface = (
            self.create_publisher(Vector3Stamped, 'sim/surface', qos.state_pub(lockstep))
            if self._waves is not None
            else None
        )
        self._surface_msg = Vector3Stamped()
        self._surface_msg.header.frame_id = self._current_msg.header.frame_id
        # The boundary takes commands from now on (the supervisor's pre-arm check; a
        # bridge publishes the same while its link is up).
        self._pub_ready = self.create_publisher(Bool, 'boundary/ready', qos.LATCHED)
        self._pub_ready.publish(Bool(data=True))
        by_topic = {
            'imu/raw': self._pub_imu,
            'lidar/front/range': self._pub_front,
            'lidar/left/range': self._pub_left,
            'sim/ground_truth': self._pub_truth,
        }
        self._pubs = {'/clock': self._pub_clock, **by_topic}
        unknown = [t for t in self._wait_for_topics if t and t not in by_topic]
        if unknown:
            raise ConfigError(
                f'wait_for_topics: {unknown[0]!r} is not published by the '
                f'plant (one of {", ".join(by_topic)})'
            )
        # The first sample goes out once every awaited topic has a reader (the writer
        # side of the match: reliable delivery then brings it to them).  The rest of the
        # graph needs no such wait: its late readers get the sample from the history.
        self._awaited = [by_topic[t] for t in self._wait_for_topics if t]

    def _create_diagnostics(self, cfg: dict[str, Any]) -> None:
        self._diag = NodeDiagnostics(
            self,
            cfg['diagnostics'],
            now_ns=lambda: self._t_ns,
            values=lambda: [('mode', self._p.mode), ('ticks', self.ticks)],
        )
        health = self._diag.health
        health.add_input('motors/thrust_cmd', self._p.control_rate_hz)
        for topic, hz in self._outputs.rates_hz.items():
            health.add_output(topic, hz)
        for fault in ('deadline_misses', 'commands_rejected', 'commands_clamped', 'stale_holds'):
            health.add_fault(fault)
        self._health = health

    def _create_inputs_and_timers(self) -> None:
        """The command's subscription; the first sample; the lockstep or real-time timer."""
        # Raw: the command is read from its bytes (no message object per tick).
        self.create_subscription(
            JointState,
            'motors/thrust_cmd',
            self._on_thrust_cmd,
            qos.command_sub(self._lockstep),
            raw=True,
        )
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._send_first_when_ready()
        self.create_timer(OTHER_CLOCK_CHECK_PERIOD_S, self._check_alone, clock=steady)
        if self._lockstep:
            self.create_timer(WATCHDOG_PERIOD_S, self._on_watchdog, clock=steady)
        else:
            self.create_timer(
                self._tick_ns / messages.NS_PER_S, self._on_realtime_tick, clock=steady
            )

    def _declare_fault_stop(self, name: str) -> int | None:
        at_s: float = self.declare_parameter(
            name,
            0.0,
            ParameterDescriptor(
                description='fault injection: the sensor (imu/raw; both lidar ranges) sends '
                'nothing from this sim time [s] on (0 = never); in lockstep the graph '
                'then waits for it, so use plant.mode realtime',
                read_only=True,
            ),
        ).value
        if at_s < 0:
            raise ConfigError(f'{name} = {at_s}: must be >= 0')
        return int(round(at_s * 1e9)) if at_s > 0 else None

    # The simulator's time and state.
    @property
    def _t_ns(self) -> int:
        return self._sim.t_ns

    @property
    def _state(self) -> Sequence[float]:
        return floats(self._sim.state)

    # ---------------------------------------------------------------- samples
    def _publish_samples(self) -> None:
        """Publish /clock (when due), IMU, LiDAR (when due) and ground truth for the tick
        now.

        In that order: a recorder logs a sample at the latest /clock, so /clock comes
        first; then the IMU sample, which starts the tick's chain of answers (the LiDAR
        driver pairs ranges and attitude by stamp whatever their order, and the
        controller needs this tick's pose only for the next tick's answer).
        """
        ns = self._t_ns
        sim = self._sim
        out = self._outputs.tick(
            ns, self._state, floats(sim.wrench), self._stopped(), sim.current_m_s, sim.wave_slope
        )
        for topic, _ in out:
            if topic != '/clock':
                self._health.seen_out(topic, ns)
        self._sent_wall[self._t_ns] = time.perf_counter()
        for topic, data in out:
            self._pubs[topic].publish(data)
        if self._pub_current is not None:
            msg = self._current_msg
            msg.header.stamp = messages.ns_to_stamp(ns)
            msg.vector.x, msg.vector.y = self._sim.current_m_s
            self._pub_current.publish(msg)
        if self._pub_disturbance is not None:
            self._publish_disturbance(self._pub_disturbance, ns)
        # Only while read (the view, a recorder): its queries cost ~55 us a tick.
        if self._pub_surface is not None and self._pub_surface.get_subscription_count() > 0:
            self._publish_surface(self._pub_surface, ns)
        self._wait.sent(time.monotonic())

    def _publish_disturbance(self, pub: Any, ns: int) -> None:
        """``sim/disturbance``: the water's wrench of the tick before ``ns`` (odom)."""
        fx, fy, fz, mx, my, mz = self._sim.water_wrench()
        msg = self._disturbance_msg
        msg.header.stamp = messages.ns_to_stamp(ns)
        w = msg.wrench
        w.force.x, w.force.y, w.force.z = fx, fy, fz
        w.torque.x, w.torque.y, w.torque.z = mx, my, mz
        pub.publish(msg)

    def _publish_surface(self, pub: Any, ns: int) -> None:
        """``sim/surface``: the slope (x, y) and the elevation (z, m) of the water at the
        hull at ``ns`` (odom; pure queries of the surface: the run is unchanged)."""
        waves = self._sim.waves
        assert waves is not None
        state = self._sim.state
        x, y = float(state[0]), float(state[1])
        msg = self._surface_msg
        msg.header.stamp = messages.ns_to_stamp(ns)
        msg.vector.x, msg.vector.y = waves.slope(x, y)
        msg.vector.z = waves.elevation(x, y)
        pub.publish(msg)

    def _send_first_when_ready(self) -> bool:
        """Publish the first sample once every awaited reader is there; True once sent."""
        if not self._first_sent and all(p.get_subscription_count() > 0 for p in self._awaited):
            self._first_sent = True
            self._publish_samples()
            # A subscriber counted here is matched on the writer's side only: its reader
            # may not know this writer yet, and the history (qos.HISTORY_DEPTH) would
            # roll over before it does (a bag starting at 0.16 s under load).  Wait until
            # every awaited reader has acknowledged the first sample.
            for p in self._awaited:
                if not p.wait_for_all_acked(Duration(seconds=self._p.lockstep_timeout_s)):
                    self.get_logger().warning(
                        f'{p.topic_name}: the first sample is not acknowledged within '
                        f'plant.lockstep_timeout_s = {self._p.lockstep_timeout_s} s; a '
                        'recording may miss the start'
                    )
        return self._first_sent

    def _advance(self) -> None:
        """Integrate one control period with the held command, then publish samples."""
        if self._stopped():
            return  # the run is over: hold the final state
        timed_out_s = self._sim.advance()
        if timed_out_s is not None:
            self.stale_holds += 1
            self._health.fault('stale_holds', self._t_ns)
            self.get_logger().warning(
                f'command is {timed_out_s:.3f} s old (plant.command_timeout_s = '
                f'{self._p.command_timeout_s}): motors to zero thrust'
            )
        state = self._state
        self._max_tilt = [
            max(self._max_tilt[0], abs(float(state[3]))),
            max(self._max_tilt[1], abs(float(state[4]))),
        ]
        self.ticks += 1
        self._sent_wall.pop(self._t_ns - 2 * self._tick_ns, None)
        if self._stopped():
            self._stop_times = (time.monotonic(), time.process_time())
        self._publish_samples()

    # ---------------------------------------------------------------- commands
    def _on_thrust_cmd(self, data: bytes) -> None:
        try:
            stamp_ns, names, effort = messages.thrust_cmd_from_cdr(data)
            damage: messages.MessageError | None = None
        except messages.MessageError as exc:
            # Damaged bytes: rejected as a malformed command would be, once its stamp
            # says which sample it answers.
            stamp, names, effort, damage = messages.stamp_from_cdr(data), [], [], exc
            if stamp is None:
                self.rejected_commands += 1
                self.get_logger().error(
                    f'motors/thrust_cmd rejected: {exc}; motors to zero thrust'
                )
                self._sim.zero_thrust()
                return
            stamp_ns = stamp
        if not self._first_sent:
            self.stale_commands += 1
            return  # nothing sent yet: this answers no sample of this run
        if self._lockstep and stamp_ns != self._t_ns:
            # Not the answer to the sample out now (a late one): never integrated.
            self.stale_commands += 1
            self.get_logger().warning(
                f'motors/thrust_cmd stamped {stamp_ns / 1e9:.3f} s while waiting for '
                f'{self._t_ns / 1e9:.3f} s: ignored',
                throttle_duration_sec=1.0,
            )
            return
        self._health.seen_in('motors/thrust_cmd', stamp_ns)
        sent = self._sent_wall.get(stamp_ns)
        if sent is not None:
            self._latencies_s.append(time.perf_counter() - sent)
        age_s = self._sim.age_s(stamp_ns)
        try:
            if damage is not None:
                raise CommandRejected(str(damage))
            checked = check_thrust_command(
                names, effort, self._vehicle.motor_thrust_max_n, age_s, self._p.command_timeout_s
            )
        except CommandRejected as exc:
            self.rejected_commands += 1
            self._health.fault('commands_rejected', self._t_ns)
            self.get_logger().error(f'motors/thrust_cmd rejected: {exc}; motors to zero thrust')
            self._sim.command(ZERO_THRUST, stamp_ns)
        else:
            if checked.clamped:
                self.clamped_commands += 1
                self._health.fault('commands_clamped', self._t_ns)
                self.get_logger().warning(
                    f'motors/thrust_cmd {effort} outside [0, '
                    f'{self._vehicle.motor_thrust_max_n}] N: clamped',
                    throttle_duration_sec=1.0,
                )
            self._sim.command(checked.thrusts_n, stamp_ns)
        if not self._started:
            self._started = True
            if self._lockstep:
                self._wall_start = time.monotonic()
                self._cpu_start = time.process_time()
        if self._lockstep:
            self._advance()

    # ---------------------------------------------------------------- timers
    def _stopped(self) -> bool:
        return self._stop_at_ns is not None and self._t_ns >= self._stop_at_ns

    def _resend_final_clock(self) -> None:
        """After the stop, repeat the last /clock now and then.

        The scenario ends the run when it sees that time; should the one message be
        missed, the run would otherwise never end.
        """
        if time.monotonic() - self._wait.since > RESEND_PERIOD_S:
            self._pub_clock.publish(self._outputs.last_clock)
            self._wait.sent(time.monotonic())

    def _check_alone(self) -> None:
        """Look for another ``/clock`` publisher (:class:`OtherClocks`) while running."""
        if self._stopped():
            return  # the run is over: its final /clock resends are no conflict
        names = [
            f'{i.node_namespace.rstrip("/")}/{i.node_name}'
            for i in self.get_publishers_info_by_topic('/clock')
        ]
        me = f'{self.get_namespace().rstrip("/")}/{self.get_name()}'
        if me in names:
            names.remove(me)  # this plant's own (another of the same name stays)
        self._other_clocks.update(sorted(names), time.monotonic(), self.context.get_domain_id())

    def _waiting_for(self) -> str:
        """Whom a plant with no answer yet waits for, read from the ROS graph."""
        missing = [
            f'{topic} has no reader (the {reader})'
            for topic, reader in BOUNDARY_READERS.items()
            if self._pubs[topic].get_subscription_count() == 0
        ]
        if self.count_publishers('motors/thrust_cmd') == 0:
            missing.append('motors/thrust_cmd has no publisher (the mixer)')
        if not missing and not self.qos_incompatible:
            return (
                'every boundary topic is matched but nothing answered yet (a node still '
                'starting, or stuck: see its log)'
            )
        return '; '.join(missing + self.qos_incompatible) + (
            ' (the rest of the graph without a plant: quadfloat sim --no-plant)' if missing else ''
        )

    def _on_watchdog(self) -> None:
        """Lockstep: never advance without the answer; say what is missing; fail late."""
        if self._stopped():
            self._resend_final_clock()
            return
        if not self._send_first_when_ready():
            return
        try:
            waiting = self._wait.check(
                time.monotonic(), self._started, self._t_ns, self._waiting_for
            )
        except RuntimeError as exc:
            raise RuntimeError(f'{exc}{self._other_clocks.hint()}') from None
        if waiting is not None:
            self.get_logger().warning(waiting)

    def _on_realtime_tick(self) -> None:
        if self._stopped():
            self._resend_final_clock()
            return
        if not self._send_first_when_ready():
            return
        held = self._sim.command_stamp_ns
        if held is None or held < self._t_ns:
            # Real time goes on without the answer: a counted, logged event.
            if self._started:
                self.deadline_misses += 1
                self._health.fault('deadline_misses', self._t_ns)
                hint = (
                    ' (a host too loaded for real time: the supervisor may trip imu_stale; '
                    'plant.mode lockstep, quadfloat sim --mode lockstep, never misses)'
                    if self.deadline_misses == 1
                    else ''
                )
                self.get_logger().warning(
                    f'no motors/thrust_cmd for t = {self._t_ns / 1e9:.3f} s by its tick '
                    f'(deadline misses: {self.deadline_misses}); holding the last command' + hint,
                    throttle_duration_sec=1.0,
                )
        self._advance()

    # ---------------------------------------------------------------- end
    def stats(self) -> dict:
        """Counters and latency figures of this run."""
        lat = sorted(self._latencies_s)
        end_wall, end_cpu = self._stop_times or (time.monotonic(), time.process_time())

        def pct(q: float) -> float | None:
            return lat[min(len(lat) - 1, int(math.ceil(q * len(lat))) - 1)] if lat else None

        return {
            'mode': self._p.mode,
            'ticks': self.ticks,
            'sim_time_s': self._t_ns / 1e9,
            # Wall time from the first answered sample (lockstep) or the start (realtime)
            # to the stop (stop_at_s), or to now if it was not reached; the CPU time of
            # this process (every thread: the whole graph when it runs in one process)
            # over the same span.
            'wall_time_s': end_wall - self._wall_start,
            'cpu_time_s': end_cpu - self._cpu_start,
            'deadline_misses': self.deadline_misses,
            'rejected_commands': self.rejected_commands,
            'clamped_commands': self.clamped_commands,
            'stale_commands': self.stale_commands,
            'stale_holds': self.stale_holds,
            'latency_median_s': pct(0.5),
            'latency_p99_s': pct(0.99),
            'latency_samples': len(lat),
            'final_state': [float(v) for v in self._state],
            # The true water current (odom, m/s) over the last tick: (0, 0) in still water.
            'final_current_m_s': list(self._sim.current_m_s),
            'max_abs_roll_rad': self._max_tilt[0],
            'max_abs_pitch_rad': self._max_tilt[1],
        }

    def close(self) -> None:
        """Log the run's counters; write them to ``stats_path`` if set."""
        stats = self.stats()
        self.get_logger().info('plant stats: ' + json.dumps(stats))
        if self._stats_path:
            Path(self._stats_path).write_text(json.dumps(stats, indent=2))


def main(args=None) -> int:
    """Entry point of ``ros2 run quadfloat_ros plant``."""
    return run_node('plant', __doc__.splitlines()[0], PlantNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
