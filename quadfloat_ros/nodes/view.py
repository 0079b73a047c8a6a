# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""``view``: the graph live in Foxglove (every topic, a 3D scene, the TF tree).

A foxglove-sdk WebSocket server (``ws://view.host:view.port``) forwarding every topic of
the namespace as its CDR bytes, with a 3D scene and the TF tree, reading only what a
client looks at.  The scene is :mod:`quadfloat_ros.view.scene`'s (in a mission's pipe
once ``mission/file`` arrives).  Topics and parameters: ``view --help``.
"""

from __future__ import annotations

import bisect
from collections.abc import Sequence
import math
import time
from typing import Any

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
import yaml

from quadfloat_ros.bag.errors import UnknownMessageTypeError
from quadfloat_ros.bag.metadata import kilted_typestore
from quadfloat_ros.errors import QuadfloatError
from quadfloat_ros.mission.file import mission_from_mapping
from quadfloat_ros.model.frames import FrameError
from quadfloat_ros.model.geometry import euler_from_quaternion
from quadfloat_ros.nodes.runner import run_node
from quadfloat_ros.params import ConfigError
from quadfloat_ros.params.ros import declare_config, declare_typed
from quadfloat_ros.ros import qos as graph_qos
from quadfloat_ros.ros.cdr import (
    CdrError,
    read_clock,
    read_joint_state,
    read_pose_with_covariance,
    read_range,
)
from quadfloat_ros.ros.diagnostics_pub import NodeDiagnostics
from quadfloat_ros.ros.types import (
    CLOCK_TOPIC,
    CLOCK_TYPE,
    GRAPH_TOPICS,
    MessageTypeImportError,
    import_message_type,
)
from quadfloat_ros.view.channels import ViewServer
from quadfloat_ros.view.scene import Scene, SceneState, Track

_DISCOVERY_S = 1.0
#: Wall seconds between matching the subscriptions to what the clients subscribe.
_RECONCILE_S = 0.2
#: Infrastructure topics every node has: not served.  Nor the graph's /tf and
#: /tf_static: the view serves its own tree (``view/transforms``, from the ground truth
#: when there is one), and two sources of ``odom -> base_link`` in one Foxglove scene
#: would fight.
EXCLUDE = ('/rosout', '/parameter_events', '/tf', '/tf_static')
#: What the view reads every topic with (see the module docstring).
OBSERVER = QoSProfile(
    depth=10,
    history=HistoryPolicy.KEEP_LAST,
    reliability=ReliabilityPolicy.BEST_EFFORT,
    durability=DurabilityPolicy.VOLATILE,
)
#: Topics read as their publishers offer them (relative names).
_AS_OFFERED = {
    'setpoint': graph_qos.SETPOINT,
    'supervisor/state': graph_qos.LATCHED,
    'mission/file': graph_qos.LATCHED,
}
_NS = 1_000_000_000
#: The plant's truth of the water the scene draws (relative names; Vector3Stamped): the
#: current (x, y, m/s) and the surface at the hull (slope x, y; elevation z, m).
WATER_TOPICS = ('sim/current', 'sim/surface')
#: Topics only some runs have (a current, waves, the estimator), advertised at start
#: like the graph's so that a layout's panels find them (relative name -> type).
OPTIONAL_TOPICS = {
    'sim/current': 'geometry_msgs/msg/Vector3Stamped',
    'sim/surface': 'geometry_msgs/msg/Vector3Stamped',
    'sim/disturbance': 'geometry_msgs/msg/WrenchStamped',
    'disturbance/estimate': 'geometry_msgs/msg/WrenchStamped',
    'mission/file': 'std_msgs/msg/String',
    'mission/status': 'diagnostic_msgs/msg/DiagnosticArray',
    'mission/pose': 'geometry_msgs/msg/PoseWithCovarianceStamped',
}


class ViewNode(Node):
    """Serves the graph to Foxglove.

    A foxglove-sdk WebSocket server (:class:`~quadfloat_ros.view.channels.ViewServer`,
    ``view.host``:``view.port``) that the Foxglove app opens as ``ws://HOST:PORT``:

    - every topic of the node's namespace and ``/clock`` (the graph's topics and
      :data:`OPTIONAL_TOPICS` at start, the others as discovery finds them, every
      ``_DISCOVERY_S``), forwarded as their CDR bytes
      (generic ``raw`` subscriptions: nothing is deserialised to forward it), logged at the
      latest ``/clock`` (sim time; wall time before the first), which is also broadcast as
      the server's time; at most ``view.max_rate_hz`` messages a second (wall clock) of
      each topic (a lockstep graph runs several times faster than real time; a recorder has
      them all), and every setpoint;
    - ``view/transforms`` (``foxglove.FrameTransforms``): ``odom -> base_link`` from each
      forwarded ``sim/ground_truth`` message, with its stamp, and the static sensor mounts at
      ``view.scene_rate_hz`` (Foxglove channels keep no latched message);
    - ``view/scene`` (``foxglove.SceneUpdate``) at ``view.scene_rate_hz`` of wall time: the
      entities of :mod:`quadfloat_ros.view.scene` from the newest ground truth, motor
      commands, ranges and the setpoint of the current sim time, and with a current or
      waves the newest ``sim/current`` and ``sim/surface``; once a ``mission/file``
      arrives (latched: read always), the scene is in that mission's pipe, with its
      stations and the vehicle's recent track (the ground truth as it is drawn or sent,
      the newest ``mission/pose`` at each scene tick).

    It must not slow the graph, so it reads only what somebody looks at: every topic is
    advertised at once, but subscribed only while a client subscribes its channel (the
    scene's inputs, ground truth, motor commands and ranges, while the scene or the
    transforms are; ``/clock`` and the setpoints always), matched every ``_RECONCILE_S``.
    It reads like a light observer: best effort and volatile (compatible with every
    publisher, never asking for resends), keep last 10; only the setpoints (the scenario
    publishes the whole schedule at start) and ``supervisor/state`` (latched) are read
    reliable and transient local, as their publishers offer them.  Nothing is decoded or
    built while no client is connected (but the one mission file).  Cost measured in
    ``bench/bench_view.py``.
    """

    def __init__(self, node_name: str = 'view', **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        cfg = declare_config(
            self, ['vehicle', 'environment', 'imu', 'lidar', 'view', 'diagnostics']
        )
        view = cfg['view']
        self._build_scene(cfg)
        self._serve(view)
        self._reset_state(view)
        self._advertise_graph()
        self._create_timers_and_diagnostics(cfg)
        self.get_logger().info(
            f'Foxglove view on ws://{view.host}:{self.server.port} (protocol '
            f'foxglove.sdk.v1): every topic under {self._namespace or "/"}, '
            f'{self.server.scene_topic}, {self.server.transforms_topic}'
        )

    def _build_scene(self, cfg: dict[str, Any]) -> None:
        """Declare ``frame_prefix``; build the scene of the vehicle and the pool.

        :raises ConfigError: a bad prefix.
        """
        prefix = declare_typed(
            self,
            'frame_prefix',
            '',
            ParameterDescriptor(
                description="prefix of every frame id of the scene and transforms (e.g. 'qf1/')",
                read_only=True,
            ),
        )
        view = cfg['view']
        try:
            self.scene = Scene(
                cfg['vehicle'],
                cfg['environment'],
                cfg['imu'],
                cfg['lidar'],
                prefix=str(prefix),
                arrow_m_per_n=view.thrust_arrow_m_per_n,
            )
        except FrameError as exc:
            raise ConfigError(f'frame_prefix = {prefix!r}: {exc}') from None

    def _serve(self, view: Any) -> None:
        """Start the Foxglove server.

        :raises ConfigError: the port cannot be served.
        """
        self._namespace = self.get_namespace()
        try:
            self.server = ViewServer(view.host, view.port, self._namespace)
        except Exception as exc:  # foxglove raises its own error for a port in use
            raise ConfigError(f'view.port = {view.port}: cannot serve ({exc})') from None

    def _reset_state(self, view: Any) -> None:
        """What is read, held and forwarded (nothing yet)."""
        self._typestore = kilted_typestore()
        self._topic = {
            rel: self.resolve_topic_name(rel) for rel in (*GRAPH_TOPICS, *OPTIONAL_TOPICS)
        }
        self._subs: dict[str, Any] = {}
        self._skipped: set[str] = set()
        self._clock_ns: int | None = None
        self._latest: dict[str, bytes] = {}
        self._setpoints: list[tuple[int, tuple[float, float, float]]] = []
        self._pose: tuple[tuple[float, float, float], tuple[float, float, float, float]] | None
        self._pose = None
        # A mission's: the vehicle's recent path (truth, estimate); none without one.
        self._mission_text: str | None = None
        self._track, self._estimate_track = Track(), Track()
        self._estimate_stamp: int | None = None
        #: Messages forwarded to the clients (at most view.max_rate_hz per topic).
        self.forwarded = 0
        self._min_period_s = 1.0 / view.max_rate_hz if view.max_rate_hz > 0 else 0.0
        self._last_sent: dict[str, float] = {}

    def _advertise_graph(self) -> None:
        """Advertise the graph's topics and /clock; subscribe what is always read."""
        # /clock as the graph remaps it (into the namespace, graph.description.remappings).
        self._clock_topic = self.resolve_topic_name(CLOCK_TOPIC)
        self._gt_data: bytes | None = None  # the newest ground truth not decoded yet
        known = {self._topic[rel]: spec for rel, spec in GRAPH_TOPICS.items()}
        known[self._clock_topic] = (CLOCK_TYPE, graph_qos.CLOCK)
        self._types: dict[str, str] = {}  # advertised ROS topic -> its type
        for topic, (msgtype, _offered) in known.items():
            self._advertise(topic, msgtype)
        for rel, msgtype in OPTIONAL_TOPICS.items():
            self._advertise(self.resolve_topic_name(rel), msgtype)
        # Read whoever looks: /clock (the time of everything) and the setpoints (a
        # schedule sent once) always; the scene's inputs while the scene or the
        # transforms are subscribed; any other topic while a client subscribes it.
        self._always = {self._clock_topic, self._topic['setpoint'], self._topic['mission/file']}
        # The water's truth (a current, waves): published only when the plant has them,
        # so read once discovery finds them.
        self._water = {rel: self.resolve_topic_name(rel) for rel in WATER_TOPICS}
        self._scene_inputs = (
            {self._topic[rel] for rel in ('sim/ground_truth', 'motors/thrust_cmd', 'mission/pose')}
            | {self._topic[rel] for rel in ('lidar/front/range', 'lidar/left/range')}
            | set(self._water.values())
        )
        self._reconcile()

    def _create_timers_and_diagnostics(self, cfg: dict[str, Any]) -> None:
        view = cfg['view']
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(1.0 / view.scene_rate_hz, self._on_scene_tick, clock=steady)
        self.create_timer(_DISCOVERY_S, self._discover, clock=steady)
        self.create_timer(_RECONCILE_S, self._reconcile, clock=steady)
        # Its counters on /diagnostics at 1 Hz, like every node.
        self._diag = NodeDiagnostics(
            self,
            cfg['diagnostics'],
            values=lambda: [('forwarded', self.forwarded), ('topics', len(self._types))],
        )

    # ---------------------------------------------------------------- topics
    def _wanted(self, topic: str) -> bool:
        if topic in EXCLUDE or any(p.startswith('_') for p in topic.split('/')):
            return False
        ns = self._namespace.rstrip('/')
        return topic == self._clock_topic or not ns or topic.startswith(ns + '/')

    def _advertise(self, topic: str, msgtype: str) -> None:
        """Offer ``topic`` to the clients (read only once one subscribes it)."""
        if topic in self._types or topic in self._skipped:
            return
        try:
            import_message_type(msgtype)
            self.server.add_ros_topic(topic, msgtype)
        except (MessageTypeImportError, UnknownMessageTypeError) as exc:
            self._skipped.add(topic)
            self.get_logger().warning(f'topic {topic} not served: {exc}')
            return
        self._types[topic] = msgtype

    def _reconcile(self) -> None:
        """Subscribe the topics somebody looks at, drop the others (in the spin thread)."""
        wanted = self.server.wanted()
        needed = set(self._always) | (wanted & set(self._types))
        if {self.server.scene_topic, self.server.transforms_topic} & wanted:
            needed |= self._scene_inputs
        for topic in needed & set(self._types):
            if topic not in self._subs:
                self._subscribe(topic, self._types[topic])
        for topic in set(self._subs) - needed:
            self.destroy_subscription(self._subs.pop(topic))

    def _subscribe(self, topic: str, msgtype: str) -> None:
        cls = import_message_type(msgtype)
        rel = next((r for r, t in self._topic.items() if t == topic), None)
        profile = _AS_OFFERED.get(rel or '', OBSERVER)
        self._subs[topic] = self.create_subscription(
            cls, topic, lambda data, t=topic: self._on_message(t, data), profile, raw=True
        )

    def _discover(self) -> None:
        for topic, types in self.get_topic_names_and_types():
            if topic in self._types or topic in self._skipped or not self._wanted(topic):
                continue
            if len(types) == 1 and self.count_publishers(topic) > 0:
                self._advertise(topic, types[0])

    # ---------------------------------------------------------------- messages
    def _log_time(self) -> int:
        return self._clock_ns if self._clock_ns is not None else time.time_ns()

    def _due(self, topic: str) -> bool:
        """Whether ``topic`` may be forwarded now (``view.max_rate_hz`` of wall time)."""
        if self._min_period_s <= 0.0:
            return True
        now = time.monotonic()
        if now - self._last_sent.get(topic, -math.inf) < self._min_period_s:
            return False
        self._last_sent[topic] = now
        return True

    def _on_message(self, topic: str, data: bytes) -> None:
        if topic == self._clock_topic:
            try:
                self._clock_ns = read_clock(data)
            except CdrError:
                pass
        # The setpoints are a schedule sent once: every one is forwarded.
        due = topic == self._topic['setpoint'] or self._due(topic)
        if due:
            self.forwarded += 1
            self.server.log_ros(topic, data, self._log_time())
        if topic == self._topic['sim/ground_truth']:
            self._on_ground_truth(data, due)
        elif topic == self._topic['setpoint']:
            self._on_setpoint(data)
        elif topic == self._topic['mission/file']:
            self._on_mission_file(data)
        else:
            self._latest[topic] = data

    def _on_ground_truth(self, data: bytes, due: bool = True) -> None:
        self._gt_data = data
        if not due or not self.server.has_client():
            return  # decoded only when drawn or sent
        stamp = self._decode_pose()
        if stamp is None or self._pose is None:
            return
        state = SceneState(position=self._pose[0], orientation=self._pose[1])
        try:
            self.server.log_transforms(self.scene.transforms(state), stamp)
        except FrameError:
            pass

    def _decode_pose(self) -> int | None:
        """Decode the newest ground truth into ``_pose``; return its stamp (None: none)."""
        data, self._gt_data = self._gt_data, None
        if data is None:
            return None
        try:
            msg = self._typestore.deserialize_cdr(data, 'nav_msgs/msg/Odometry')
        except Exception:  # a malformed sample is skipped, as the recorder's TF does
            return None
        p, q = msg.pose.pose.position, msg.pose.pose.orientation
        self._pose = ((p.x, p.y, p.z), (q.x, q.y, q.z, q.w))
        if self.scene.mission is not None:
            self._track.add(p.x, p.y)
        return int(msg.header.stamp.sec * _NS + msg.header.stamp.nanosec)

    def _on_mission_file(self, data: bytes) -> None:
        """A mission file: the scene in its pipe, the tracks afresh (a text that is not
        a mission is logged and leaves the scene as it is)."""
        try:
            text = self._typestore.deserialize_cdr(data, 'std_msgs/msg/String').data
        except Exception:  # a malformed sample is skipped, as the ground truth's
            return
        if text == self._mission_text:
            return
        self._mission_text = text
        topic = self._topic['mission/file']
        try:
            raw = yaml.safe_load(text)
            if not isinstance(raw, dict):
                raise ValueError('not a mapping')
            mission = mission_from_mapping(raw, source=topic)
            self.scene = self.scene.with_mission(mission)
        except (QuadfloatError, ValueError, yaml.YAMLError) as exc:
            self.get_logger().warning(f'{topic}: not drawn, not a mission file ({exc})')
            return
        self._track.clear()
        self._estimate_track.clear()
        self.get_logger().info(f'{topic}: the scene is in the pipe of {mission.mission.name}')

    def _add_estimate(self) -> None:
        """The newest ``mission/pose`` onto the estimate's track (a mission's only)."""
        data = self._latest.get(self._topic['mission/pose'])
        if data is None or self.scene.mission is None:
            return
        try:
            stamp, values = read_pose_with_covariance(data)
        except CdrError:
            return
        if stamp != self._estimate_stamp:
            self._estimate_stamp = stamp
            self._estimate_track.add(values[0], values[1])

    def _on_setpoint(self, data: bytes) -> None:
        try:
            msg = self._typestore.deserialize_cdr(data, 'geometry_msgs/msg/PoseStamped')
        except Exception:
            return
        q = msg.pose.orientation
        _, _, psi = euler_from_quaternion([q.x, q.y, q.z, q.w])
        stamp = msg.header.stamp.sec * _NS + msg.header.stamp.nanosec
        bisect.insort(self._setpoints, (stamp, (msg.pose.position.x, msg.pose.position.y, psi)))

    def _setpoint_at(self, now_ns: int) -> tuple[float, float, float] | None:
        i = bisect.bisect_right(self._setpoints, (now_ns, (float('inf'),) * 3))
        return self._setpoints[i - 1][1] if i > 0 else None

    def _range(self, rel: str) -> float | None:
        data = self._latest.get(self._topic[rel])
        if data is None:
            return None
        try:
            return read_range(data)[1]
        except CdrError:
            return None

    def _vector(self, rel: str) -> tuple[float, float, float] | None:
        """The newest ``Vector3Stamped`` of a water topic (None: none, or malformed)."""
        data = self._latest.get(self._water[rel])
        if data is None:
            return None
        try:
            v = self._typestore.deserialize_cdr(data, 'geometry_msgs/msg/Vector3Stamped').vector
        except Exception:  # a malformed sample is skipped, as the ground truth's
            return None
        return (float(v.x), float(v.y), float(v.z))

    def state(self) -> SceneState:
        """The newest values as the scene takes them."""
        thrusts = None
        data = self._latest.get(self._topic['motors/thrust_cmd'])
        if data is not None:
            try:
                thrusts = read_joint_state(data)[4]
            except CdrError:
                thrusts = None
        self._decode_pose()
        pose = self._pose
        now = self._clock_ns
        current, surface = self._vector('sim/current'), self._vector('sim/surface')
        self._add_estimate()
        return SceneState(
            position=pose[0] if pose else None,
            orientation=pose[1] if pose else None,
            thrusts_n=tuple(thrusts) if thrusts else None,
            ranges_m=(self._range('lidar/front/range'), self._range('lidar/left/range')),
            setpoint=self._setpoint_at(now) if now is not None else None,
            current_m_s=current[:2] if current is not None else None,
            surface=surface,
            track=self._track.points,
            estimate_track=self._estimate_track.points,
        )

    def _on_scene_tick(self) -> None:
        now = self._log_time()
        if self._clock_ns is not None:
            self.server.broadcast_time(self._clock_ns)
        if not self.server.has_client():
            return
        # The mounts again for a client that joined late (odom -> base_link goes out with
        # each ground truth, at its own stamp).
        self.server.log_transforms(self.scene.static, now)
        self.server.log_scene(self.scene.entities(self.state()), now)

    def close(self) -> None:
        """Stop the server (runner.tear_down calls this before destroying the node)."""
        self.server.stop()


def main(args: Sequence[str] | None = None) -> int:
    """Entry point of ``ros2 run quadfloat_ros view``; return the exit code."""
    return run_node('view', (__doc__ or '').splitlines()[0], ViewNode, args, signal_exit_code=0)


if __name__ == '__main__':
    import sys

    sys.exit(main())
