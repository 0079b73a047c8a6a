# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""``scenario``: the reference of a run, then the signal that the run is over.

A closed-loop scenario publishes its setpoints at start; an open-loop one answers each
``imu/data`` sample with its wrench.  The scenarios are :mod:`quadfloat_ros.sim.scenario`'s.
Topics and parameters: ``scenario --help``.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from geometry_msgs.msg import PoseStamped, WrenchStamped
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from rclpy.subscription import Subscription
from rclpy.task import Future
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu

from quadfloat_ros.model.frames import BASE_LINK, ODOM
from quadfloat_ros.nodes.runner import run_node
from quadfloat_ros.params import ConfigError
from quadfloat_ros.params.ros import declare_config
from quadfloat_ros.ros import messages, qos
from quadfloat_ros.ros.diagnostics_pub import NodeDiagnostics
from quadfloat_ros.ros.qos_events import WatchesQos
from quadfloat_ros.sim.scenario import SCENARIOS, ScenarioError, build_scenario
from quadfloat_ros.sim.waypoints import load_waypoints_yaml

# Linear ramps are sent as holds this far apart.
RAMP_SAMPLE_S = 0.05


class ScenarioNode(WatchesQos, Node):
    """Publishes a run's reference and ends the run.

    Closed-loop scenarios (``y-step``, ``psi-staircase``, ``hold``, a waypoint file) publish
    their whole setpoint sequence at start on ``setpoint`` (geometry_msgs/PoseStamped,
    odom, each stamped with the sim time from which it holds; transient local, so a late
    controller still gets it).  Open-loop scenarios (``roll-impulse``, ``pitch-impulse``,
    ``yaw-impulse``: the paper's model validation) answer every ``imu/data`` sample with
    the scheduled ``cmd_wrench`` instead of a controller.  The node exits 0 when ``/clock``
    reaches the scenario's duration.  With ``wall_clock`` (the real vehicle: ``quadfloat sim
    --bridge`` sets it, and ``use_sim_time`` false) the scenario's times count from the
    node's start on its clock, and a timer ends the run: there is no ``/clock``.
    """

    def __init__(self, **kwargs) -> None:
        super().__init__('scenario', **kwargs)
        cfg = declare_config(self, ['scenario', 'plant', 'diagnostics', 'frames'])
        self._declare_scenario(cfg['scenario'])
        self.finished: Future = Future()
        self._last_t: int | None = None
        self._start_clock()
        self._create_diagnostics_and_clock(cfg)
        self._create_reference(cfg)
        self.get_logger().info(
            f'scenario {self.scenario.name!r} for {self.duration_s} s (sim time)'
        )

    def _declare_scenario(self, section: Any) -> None:
        """Declare the scenario's parameters; build it (``self.scenario``, ``duration_s``).

        :raises ConfigError: an unknown scenario, a bad waypoint file or duration.
        """
        name: str = self.declare_parameter(
            'name',
            'y-step',
            ParameterDescriptor(
                description='registered scenario: ' + ', '.join(SCENARIOS), read_only=True
            ),
        ).value
        file: str = self.declare_parameter(
            'waypoints_file',
            '',
            ParameterDescriptor(
                description='YAML waypoint file; overrides name when set', read_only=True
            ),
        ).value
        duration: float = self.declare_parameter(
            'duration_s',
            0.0,
            ParameterDescriptor(
                description="run length in s; 0 = the scenario's own", read_only=True
            ),
        ).value
        try:
            self.scenario = (
                load_waypoints_yaml(Path(file)) if file else build_scenario(name, section)
            )
        except ScenarioError as exc:
            raise ConfigError(f'scenario: {exc}') from None
        if duration < 0:
            raise ConfigError(f'duration_s = {duration}: must be >= 0')
        self.duration_s = duration or self.scenario.duration_s

    def _start_clock(self) -> None:
        """The scenario's t = 0 and end; with ``wall_clock``, the timer that ends it."""
        wall: bool = self.declare_parameter(
            'wall_clock',
            False,
            ParameterDescriptor(
                description="the scenario's t = 0 is the node's start on its clock, and a "
                'timer ends the run (the real vehicle, no /clock: quadfloat sim --bridge)',
                read_only=True,
            ),
        ).value
        # The scenario's t = 0: sim time 0, or the node's start (no /clock).
        self._origin_ns = self.get_clock().now().nanoseconds if wall else 0
        self._end_ns = self._origin_ns + int(round(self.duration_s * 1e9))
        if wall:
            self.create_timer(0.05, lambda: self._at_time(self.get_clock().now().nanoseconds))

    def _create_diagnostics_and_clock(self, cfg: dict[str, Any]) -> None:
        self._diag = NodeDiagnostics(
            self,
            cfg['diagnostics'],
            values=lambda: [
                ('scenario', self.scenario.name),
                ('duration_s', self.duration_s),
                ('finished', self.finished.done()),
            ],
        )
        self._health = self._diag.health
        self._health.add_input('/clock')
        # Raw subscriptions: the stamps are read from the bytes.
        self._clock_sub: Subscription | None = self.create_subscription(
            Clock, '/clock', self._on_clock, qos.CLOCK, raw=True
        )

    def _create_reference(self, cfg: dict[str, Any]) -> None:
        """Open loop: a wrench per IMU sample; else the setpoints, published at once."""
        prefix = cfg['frames'].prefix
        lockstep = cfg['plant'].mode == 'lockstep'
        if self.scenario.is_open_loop:
            self._wrench_out = messages.wrench_writer(prefix + BASE_LINK)
            self._pub_wrench = self.create_publisher(
                WrenchStamped, 'cmd_wrench', qos.command_pub(lockstep)
            )
            control_hz = cfg['plant'].control_rate_hz
            self._health.add_input('imu/data', control_hz)
            self._health.add_output('cmd_wrench', control_hz)
            self.create_subscription(
                Imu, 'imu/data', self._on_imu, qos.sensor_sub(lockstep), raw=True
            )
        else:
            schedule = self._setpoint_schedule()
            if len(schedule) > qos.SETPOINT_DEPTH:
                raise ConfigError(
                    f'scenario {self.scenario.name!r}: {len(schedule)} setpoints over '
                    f'{self.duration_s} s (ramps sampled every {RAMP_SAMPLE_S} s) exceed '
                    f'the {qos.SETPOINT_DEPTH} a late controller is sure to receive; '
                    f'shorten duration_s or use hold interpolation'
                )
            self._pub_sp = self.create_publisher(PoseStamped, 'setpoint', qos.SETPOINT)
            for t_s, (x_m, y_m, yaw_rad) in schedule:
                self._pub_sp.publish(
                    messages.setpoint_msg(
                        self._origin_ns + int(round(t_s * 1e9)), x_m, y_m, yaw_rad, prefix + ODOM
                    )
                )

    def _setpoint_schedule(self):
        s = self.scenario
        if s.interpolation == 'hold':
            return [(row[0], tuple(row[1:])) for row in s.breakpoints]
        n = int(self.duration_s / RAMP_SAMPLE_S) + 1
        return [(i * RAMP_SAMPLE_S, s.setpoint_at(i * RAMP_SAMPLE_S)) for i in range(n)]

    def _on_imu(self, data: bytes) -> None:
        try:
            t = messages.imu_from_cdr(data)[0]
        except messages.MessageError:
            return  # the imu_driver reports damaged samples
        if self._last_t is not None and t <= self._last_t:
            return  # answered already
        self._last_t = t
        self._health.seen_in('imu/data', t)
        wrench = self.scenario.wrench_at((t - self._origin_ns) / 1e9)
        self._pub_wrench.publish(self._wrench_out.write(t, wrench))
        self._health.seen_out('cmd_wrench', t)

    def _on_clock(self, data: bytes) -> None:
        try:
            t = messages.clock_from_cdr(data)
        except messages.MessageError:
            return
        self._on_clock_ns(t)

    def _on_clock_ns(self, t: int) -> None:
        self._health.seen_in('/clock', t)
        self._at_time(t)

    def adopt_shared_clock(self) -> Callable[[int], None]:
        """Read ``/clock`` from the process's one subscription (``ros/sim_clock.py``)
        instead of a second one of its own: one callback and one reader a tick fewer.

        :return: what the shared subscription calls with each ``/clock`` (ns).
        """
        if self._clock_sub is not None:
            self.destroy_subscription(self._clock_sub)
            self._clock_sub = None
        return self._on_clock_ns

    def _at_time(self, t: int) -> None:
        if not self.finished.done() and t >= self._end_ns:
            self.get_logger().info(f'scenario {self.scenario.name!r} complete')
            self.finished.set_result(0)


def main(args=None) -> int:
    """Entry point of ``ros2 run quadfloat_ros scenario``."""
    return run_node('scenario', __doc__.splitlines()[0], ScenarioNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
