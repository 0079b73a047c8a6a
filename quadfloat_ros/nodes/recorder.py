# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""``recorder``: the graph's topics into a crash-safe rosbag2 bag (MCAP or SQLite).

Parameters: ``topics`` (default: every topic in the node's namespace, plus ``/clock``,
discovered at start and every ``discovery_period_s``), ``exclude``, ``output`` (the
bag directory, must not exist; default ``quadfloat_<date>_<time>``), ``storage``
(``mcap`` or ``sqlite3``), ``compression`` (``''``, ``zstd``, ``lz4`` for MCAP),
``queue_depth``, ``flush_period_s``, ``min_free_mb``, ``max_duration_s`` (wall time,
0 = until stopped), ``summary_path`` (a JSON report written at the end).

How it records:

- Each topic is subscribed with generic (``raw``) subscriptions, so the CDR bytes go
  to the bag untouched, with the reliability and durability of its publishers
  (reliable only if every publisher is; transient local only if every publisher is),
  and the publishers' offered QoS is stored in the bag's metadata.  The topics of the
  Quad-float graph are subscribed at start with the graph's QoS (``quadfloat_ros.ros.qos``)
  so that a run's first samples are not lost to discovery; a publisher that turns out
  incompatible (e.g. a best-effort micro-ROS publisher) makes the subscription be
  re-created with matching QoS.
- The subscriptions belong to a private node (``<name>_io``) that is never added to
  an executor: a thread of its own waits on them and takes every ready message in a
  batch, in arrival order.  This keeps the graph's executor (and its lockstep loop)
  free of recording work, gives the middleware's per-publisher sequence numbers (a gap
  is a dropped message, counted per topic) and keeps up with ~10x the graph's rates.
- The log time of a message is its receive time: the latest ``/clock`` received
  before it when ``use_sim_time`` is set, else the middleware's receive time (wall).
- :class:`~quadfloat_ros.bag.BagWriter` flushes every ``flush_period_s`` (0.5 s),
  so a SIGKILL loses at most that much and ``quadfloat bag repair`` rebuilds the bag.
  An output that cannot be created, or too little free space, stops the node at start
  with a message naming the parameter (exit code 2).  A write error (disk full) while
  recording is logged, the bag is closed properly and the node exits 1.
- On SIGINT / SIGTERM (or ``max_duration_s``) the queues are drained, the bag is
  closed and counts, drops and write rate are logged (and written to
  ``summary_path``); exit code 0.
- TF (``tf_source``, ``frame_prefix``): the bag also gets ``/tf_static`` (the sensor
  mounts of the ``imu`` and ``lidar`` sections, from
  :func:`quadfloat_ros.model.frames.static_transforms`), written once before the first
  message with tf2_ros' static QoS (transient local), and ``/tf`` (``odom -> base_link``),
  one per ``sim/ground_truth`` message or, without it, per ``lidar/pose`` (with the
  ``imu/data`` attitude), stamped with its stamp and logged at its log time
  (:class:`~quadfloat_ros.bag.tf.TfDeriver`, in the io thread, from the CDR bytes just
  recorded).  A source that is not recorded (``topics`` leaving it out) gives no
  ``/tf``, which is logged once.  The graph's own
  ``/tf`` and ``/tf_static`` are then recorded only when listed in ``topics``, and a
  listed one is not derived.  Where ``tf2_msgs`` can be imported (a full ROS 2 install)
  the same bytes are also published live on ``/tf`` and ``/tf_static`` (tf2_ros' QoS)
  while recording; on the PyPI stack it cannot, and the log says so once.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
import contextlib
from dataclasses import dataclass, field
import importlib
import json
import math
from pathlib import Path
import struct
import threading
import time
from typing import Any

from rcl_interfaces.msg import ParameterDescriptor, ParameterType
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import InvalidHandle
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.task import Future

from quadfloat_ros.bag import (
    DEFAULT_MIN_FREE_BYTES,
    BagError,
    BagSummary,
    BagWriter,
    UnknownMessageTypeError,
    check_compression,
)
from quadfloat_ros.bag.tf import (
    TF_QOS,
    TF_SOURCES,
    TF_STATIC_QOS,
    TF_STATIC_TOPIC,
    TF_TOPIC,
    TF_TYPE,
    TfDeriver,
    encode_tf_message,
)
from quadfloat_ros.model.frames import FrameError, static_transforms
from quadfloat_ros.nodes.runner import run_node
from quadfloat_ros.params.ros import declare_config, declare_typed
from quadfloat_ros.params.schema import ConfigError
from quadfloat_ros.ros import qos as graph_qos

CLOCK_TOPIC = '/clock'
CLOCK_TYPE = 'rosgraph_msgs/msg/Clock'
#: Infrastructure topics every node has; recorded only when listed in ``topics``.
DEFAULT_EXCLUDE = ('/rosout', '/parameter_events')
#: Topics of the Quad-float graph (relative names) with their type and the QoS their
#: publishers offer: subscribed before discovery so a run's first samples are kept.
GRAPH_TOPICS: Mapping[str, tuple[str, QoSProfile]] = {
    'imu/raw': ('sensor_msgs/msg/Imu', graph_qos.SENSOR_PUB),
    'imu/data': ('sensor_msgs/msg/Imu', graph_qos.SENSOR_PUB),
    'lidar/front/range': ('sensor_msgs/msg/Range', graph_qos.SENSOR_PUB),
    'lidar/left/range': ('sensor_msgs/msg/Range', graph_qos.SENSOR_PUB),
    'lidar/pose': ('geometry_msgs/msg/PoseWithCovarianceStamped', graph_qos.SENSOR_PUB),
    'sim/ground_truth': ('nav_msgs/msg/Odometry', graph_qos.STATE),
    'setpoint': ('geometry_msgs/msg/PoseStamped', graph_qos.SETPOINT),
    'cmd_wrench': ('geometry_msgs/msg/WrenchStamped', graph_qos.COMMAND),
    'mixer/achieved_wrench': ('geometry_msgs/msg/WrenchStamped', graph_qos.COMMAND),
    'motors/thrust_cmd': ('sensor_msgs/msg/JointState', graph_qos.COMMAND),
    'supervisor/state': ('diagnostic_msgs/msg/DiagnosticStatus', graph_qos.LATCHED),
}
#: rosbag2's encoding of an infinite duration (RMW_DURATION_INFINITE) in metadata.
_INFINITE_NS = 2**63 - 1
_STATUS_PERIOD_S = 0.1
_WAIT_NS = 50_000_000

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_BAD_PARAMETER = 2


class MessageTypeImportError(ValueError):
    """A topic's type cannot be imported in this Python (package not installed)."""


def import_message_type(type_name: str) -> type:
    """Return the rclpy message class of ``type_name`` (``pkg/msg/Name``).

    :param type_name: the ROS 2 type name as the graph reports it.
    :return: the generated message class.
    :raises MessageTypeImportError: not a message type, or its package is missing.
    """
    parts = type_name.split('/')
    if len(parts) != 3 or parts[1] != 'msg' or not all(parts):
        raise MessageTypeImportError(f'{type_name!r} is not a message type (pkg/msg/Name)')
    try:
        module = importlib.import_module(f'{parts[0]}.msg')
        return getattr(module, parts[2])
    except (ImportError, AttributeError) as exc:
        raise MessageTypeImportError(
            f'message type {type_name!r} is not installed in this Python ({exc})'
        ) from None


def _duration_dict(ns: int) -> dict[str, int]:
    ns = int(ns)
    if ns >= _INFINITE_NS or ns < 0:
        ns = _INFINITE_NS
    return {'sec': ns // 1_000_000_000, 'nsec': ns % 1_000_000_000}


def qos_profile_dict(profile: QoSProfile) -> dict[str, Any]:
    """Return one offered QoS profile in the rosbag2 (version 9) metadata form.

    :param profile: a publisher's QoS from ``get_publishers_info_by_topic`` (history
        and depth are not propagated by DDS: they come back as unknown and 0).
    :return: mapping with the nine rosbag2 keys.
    """

    def name(policy: Any) -> str:
        return policy.name.lower() if hasattr(policy, 'name') else str(policy).lower()

    return {
        'history': name(profile.history),
        'depth': int(profile.depth),
        'reliability': name(profile.reliability),
        'durability': name(profile.durability),
        'deadline': _duration_dict(profile.deadline.nanoseconds),
        'lifespan': _duration_dict(profile.lifespan.nanoseconds),
        'liveliness': name(profile.liveliness),
        'liveliness_lease_duration': _duration_dict(profile.liveliness_lease_duration.nanoseconds),
        'avoid_ros_namespace_conventions': bool(profile.avoid_ros_namespace_conventions),
    }


def adapted_qos(
    offered: Sequence[QoSProfile], depth: int, default: QoSProfile | None = None
) -> QoSProfile:
    """Return the subscription QoS that matches every offered profile (as rosbag2 does).

    :param offered: the publishers' QoS; empty when none is known yet.
    :param depth: history depth of the subscription (keep last).
    :param default: QoS to use when nothing is offered (default reliable, volatile).
    :return: reliable only if every publisher is reliable, transient local only if
        every publisher is (so a late start still gets a latched history).
    """
    if not offered:
        base = default or QoSProfile(depth=depth)
        return QoSProfile(
            history=HistoryPolicy.KEEP_LAST,
            depth=depth,
            reliability=base.reliability,
            durability=base.durability,
        )
    reliable = all(p.reliability == ReliabilityPolicy.RELIABLE for p in offered)
    latched = all(p.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in offered)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )


def qos_compatible(sub: QoSProfile, offered: Sequence[QoSProfile]) -> bool:
    """Say whether a subscription with ``sub`` matches every offered profile.

    :param sub: the subscription's QoS.
    :param offered: the publishers' QoS.
    :return: False if any publisher is best effort while ``sub`` is reliable, or
        volatile while ``sub`` is transient local (DDS would not connect them).
    """
    for p in offered:
        if (
            sub.reliability == ReliabilityPolicy.RELIABLE
            and p.reliability == ReliabilityPolicy.BEST_EFFORT
        ):
            return False
        if (
            sub.durability == DurabilityPolicy.TRANSIENT_LOCAL
            and p.durability == DurabilityPolicy.VOLATILE
        ):
            return False
    return True


def _clock_ns(data: bytes) -> int | None:
    """Decode a serialised rosgraph_msgs/Clock (CDR: 4-byte header, int32, uint32)."""
    if len(data) < 12:
        return None
    fmt = '<iI' if data[1] & 1 else '>iI'
    sec, nsec = struct.unpack_from(fmt, data, 4)
    ns = sec * 1_000_000_000 + nsec
    return ns if ns >= 0 else None


@dataclass
class _Sub:
    topic: str
    msgtype: str
    msg_class: type
    qos: QoSProfile
    sub: Any
    added: bool = False


@dataclass
class RecordingStats:
    """Counters of one recording (messages written, drops, skipped topics)."""

    counts: dict[str, int] = field(default_factory=dict)
    drops: dict[str, int] = field(default_factory=dict)
    skipped: dict[str, str] = field(default_factory=dict)
    unwritten: int = 0


class RecorderNode(Node):
    """Record topics into a bag from a thread of its own; see the module docstring."""

    def __init__(self, node_name: str = 'recorder', **kwargs: Any) -> None:
        """Declare and check the parameters, open the bag, start recording.

        :param node_name: the node's name.
        :param kwargs: passed to :class:`rclpy.node.Node` (``context``, ``cli_args``...).
        :raises ConfigError: a bad parameter, an output that cannot be created or too
            little free space (the message names the parameter).
        """
        super().__init__(node_name, **kwargs)
        topics = self._string_list(
            'topics',
            [],
            'topics to record (relative names are resolved in the node namespace); empty: all',
        )
        exclude = self._string_list(
            'exclude', list(DEFAULT_EXCLUDE), 'topics never recorded unless listed in topics'
        )
        output = declare_typed(
            self,
            'output',
            '',
            ParameterDescriptor(
                description='bag directory to create (must not exist)', read_only=True
            ),
        )
        storage = declare_typed(
            self,
            'storage',
            'mcap',
            ParameterDescriptor(description='mcap or sqlite3', read_only=True),
        )
        compression = declare_typed(
            self,
            'compression',
            '',
            ParameterDescriptor(
                description="'' (none), zstd or lz4 (MCAP chunks), zstd (SQLite messages)",
                read_only=True,
            ),
        )
        depth = declare_typed(
            self,
            'queue_depth',
            10000,
            ParameterDescriptor(
                description='messages each subscription may queue before the writer takes '
                'them (>= 1)',
                read_only=True,
            ),
        )
        discovery = declare_typed(
            self,
            'discovery_period_s',
            0.2,
            ParameterDescriptor(
                description='s between looks for new topics (> 0)', read_only=True
            ),
        )
        flush = declare_typed(
            self,
            'flush_period_s',
            0.5,
            ParameterDescriptor(
                description='s between flushes to disk: at most this much is lost on a crash '
                '(> 0)',
                read_only=True,
            ),
        )
        min_free_mb = declare_typed(
            self,
            'min_free_mb',
            DEFAULT_MIN_FREE_BYTES / 2**20,
            ParameterDescriptor(
                description='MiB of free space below which it does not start, and stops',
                read_only=True,
            ),
        )
        self.max_duration_s = declare_typed(
            self,
            'max_duration_s',
            0.0,
            ParameterDescriptor(
                description='s of recording (wall clock) after which it stops; 0 = until stopped',
                read_only=True,
            ),
        )
        self.summary_path = declare_typed(
            self,
            'summary_path',
            '',
            ParameterDescriptor(
                description='write the end-of-recording report (JSON) here', read_only=True
            ),
        )
        self.frame_prefix = declare_typed(
            self,
            'frame_prefix',
            '',
            ParameterDescriptor(
                description="prefix of every frame id in /tf and /tf_static (e.g. 'qf1/'), so "
                'that two vehicles never share a frame id',
                read_only=True,
            ),
        )
        tf_source = declare_typed(
            self,
            'tf_source',
            'auto',
            ParameterDescriptor(
                description='odom -> base_link in /tf from: auto (sim/ground_truth once one '
                'arrives, else lidar/pose + imu/data), ground_truth, estimate, or '
                'none (no /tf, no /tf_static)',
                read_only=True,
            ),
        )
        cfg = declare_config(self, ['imu', 'lidar'])
        if tf_source not in TF_SOURCES + ('none',):
            raise ConfigError(
                f'tf_source = {tf_source!r}: must be one of {", ".join(TF_SOURCES + ("none",))}'
            )
        try:
            mounts = (
                static_transforms(cfg['imu'], cfg['lidar'], self.frame_prefix)
                if isinstance(self.frame_prefix, str)
                else None
            )
        except FrameError as exc:
            raise ConfigError(f'frame_prefix = {self.frame_prefix!r}: {exc}') from None
        if mounts is None:
            raise ConfigError(f'frame_prefix = {self.frame_prefix!r}: must be a string')
        for name, value, low in (
            ('queue_depth', depth, 1),
            ('discovery_period_s', discovery, 0),
            ('flush_period_s', flush, 0),
            ('min_free_mb', min_free_mb, -1),
            ('max_duration_s', self.max_duration_s, -1),
        ):
            if (
                isinstance(value, bool)
                or not isinstance(value, (int, float))
                or not math.isfinite(value)
                or value < low
                or (low == 0 and value == 0)
            ):
                raise ConfigError(
                    f'{name} = {value!r}: must be a number '
                    f'{">= 1" if low == 1 else "> 0" if low == 0 else ">= 0"}'
                )
        if (
            not isinstance(output, str)
            or not isinstance(storage, str)
            or not isinstance(compression, str)
        ):
            raise ConfigError('output, storage and compression must be strings')
        try:
            check_compression(storage, compression or None)
        except BagError as exc:
            raise ConfigError(
                f'storage = {storage!r}, compression = {compression!r}: {exc}'
            ) from None
        if not output:
            output = time.strftime('quadfloat_%Y%m%d_%H%M%S')
        self.depth = int(depth)
        self.discovery_period_s = float(discovery)
        self._explicit = [self.resolve_topic_name(t) for t in topics]
        self._exclude = set(exclude) - set(self._explicit)
        self._namespace = self.get_namespace()
        self.tf_source = str(tf_source)
        # What the recorder derives; a TF topic the graph carries and topics lists is
        # recorded as it is instead.
        self._derived = (
            {}
            if self.tf_source == 'none'
            else {
                topic: qos
                for topic, qos in ((TF_TOPIC, TF_QOS), (TF_STATIC_TOPIC, TF_STATIC_QOS))
                if topic not in self._explicit
            }
        )
        self._mounts = mounts
        self._tf: TfDeriver | None = None
        if TF_TOPIC in self._derived:
            self._tf = TfDeriver(
                self.resolve_topic_name('sim/ground_truth'),
                self.resolve_topic_name('lidar/pose'),
                self.resolve_topic_name('imu/data'),
                self.frame_prefix,
                self.tf_source,
            )
        self._static_written = TF_STATIC_TOPIC not in self._derived
        self._tf_expected = False
        self._live = self._live_tf_publishers()
        self._sim_time = bool(self.get_parameter('use_sim_time').value)
        try:
            self.writer = BagWriter(
                Path(output),
                storage=storage,
                compression=compression or None,
                flush_period_s=float(flush),
                min_free_bytes=int(min_free_mb * 2**20),
                custom_data={'quadfloat.recorder': self.get_fully_qualified_name()},
            )
        except BagError as exc:
            raise ConfigError(f'output = {output!r}: {exc}') from None
        self.stats = RecordingStats()
        self.summary: BagSummary | None = None
        self.error: str | None = None
        self.done: Future = Future()
        self._seq: dict[tuple[str, bytes], int] = {}
        self._subs: dict[str, _Sub] = {}
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._closed = False
        self._clock_ns = 0
        self._io = Node(
            f'{self.get_name()}_io',
            namespace=self._namespace,
            context=self.context,
            use_global_arguments=False,
            start_parameter_services=False,
            enable_rosout=False,
        )
        self._presubscribe()
        self._t0 = time.monotonic()
        self._thread = threading.Thread(
            target=self._run, name=f'{self.get_name()} io', daemon=True
        )
        self._thread.start()
        self.create_timer(
            _STATUS_PERIOD_S, self._on_status, clock=Clock(clock_type=ClockType.STEADY_TIME)
        )
        what = (
            ', '.join(self._explicit)
            if self._explicit
            else f'every topic under {self._namespace} and {CLOCK_TOPIC}'
        )
        self.get_logger().info(
            f'recording {what} into {self.writer.path} ({storage}'
            f'{", " + compression if compression else ""}), log time '
            f'{"/clock (sim time)" if self._sim_time else "wall clock"}'
        )
        self._log_tf_plan()

    def _log_tf_plan(self) -> None:
        """Say once what TF the bag gets, and why not when a source is not recorded."""
        if not self._derived:
            self.get_logger().info(
                f'no /tf, /tf_static derived (tf_source = '
                f'{self.tf_source!r}, or both listed in topics)'
            )
            return
        tf = self._tf
        if tf is None:
            return
        kinds = {kind: topic for topic, kind in tf.topics.items()}
        wanted = {kind: self._wanted(topic) for kind, topic in kinds.items()}
        usable = (wanted['ground_truth'] and self.tf_source != 'estimate') or (
            wanted['pose'] and self.tf_source != 'ground_truth'
        )
        self._tf_expected = usable
        if not usable:
            self.get_logger().warning(
                f'no /tf in this bag: its source ({kinds["ground_truth"]} or '
                f'{kinds["pose"]}, tf_source = {self.tf_source!r}) is not recorded; '
                f'/tf_static is'
            )
        else:
            self.get_logger().info(
                f'/tf (odom -> base_link, frame prefix {self.frame_prefix!r}) from '
                f'{kinds["ground_truth"]} or else {kinds["pose"]} + {kinds["imu"]} '
                f'(tf_source = {self.tf_source!r}), /tf_static: '
                f'{", ".join(m.child for m in self._mounts)}'
            )

    def _live_tf_publishers(self) -> dict[str, Any]:
        """Publishers of the derived TF topics where tf2_msgs exists, else none (logged)."""
        if not self._derived:
            return {}
        try:
            tf_message = import_message_type(TF_TYPE)
        except MessageTypeImportError as exc:
            self.get_logger().info(
                f'/tf, /tf_static are not published live ({exc}); the bag has them'
            )
            return {}
        qos = {
            TF_TOPIC: QoSProfile(
                depth=100,
                reliability=ReliabilityPolicy.RELIABLE,
                durability=DurabilityPolicy.VOLATILE,
            ),
            TF_STATIC_TOPIC: QoSProfile(
                depth=1,
                reliability=ReliabilityPolicy.RELIABLE,
                durability=DurabilityPolicy.TRANSIENT_LOCAL,
            ),
        }
        return {
            topic: self.create_publisher(tf_message, topic, qos[topic]) for topic in self._derived
        }

    # ---------------------------------------------------------------- parameters
    def _string_list(self, name: str, default: list[str], doc: str) -> list[str]:
        value = declare_typed(
            self,
            name,
            default,
            ParameterDescriptor(
                description=doc, type=ParameterType.PARAMETER_STRING_ARRAY, read_only=True
            ),
        )
        if value is None:
            value = []
        if isinstance(value, str):
            value = [value] if value else []
        if not isinstance(value, (list, tuple)) or not all(isinstance(v, str) for v in value):
            raise ConfigError(f'{name} = {value!r}: must be a list of topic names')
        return [v for v in value if v]

    # ---------------------------------------------------------------- topics
    def _wanted(self, topic: str) -> bool:
        if self._explicit:
            return topic in self._explicit
        if topic in self._derived:
            return False  # the recorder writes its own (see the module docstring)
        if topic in self._exclude:
            return False
        if topic == CLOCK_TOPIC:
            return True
        if any(part.startswith('_') for part in topic.split('/')):
            return False  # hidden topics, as ros2 bag record --all
        ns = self._namespace.rstrip('/')
        return not ns or topic.startswith(ns + '/')

    def _presubscribe(self) -> None:
        known = {self.resolve_topic_name(rel): spec for rel, spec in GRAPH_TOPICS.items()}
        known[CLOCK_TOPIC] = (CLOCK_TYPE, graph_qos.CLOCK)
        for topic, (msgtype, profile) in known.items():
            if self._wanted(topic):
                self._subscribe(topic, msgtype, adapted_qos([], self.depth, profile))

    def _subscribe(self, topic: str, msgtype: str, qos: QoSProfile) -> None:
        """Create (or re-create) the generic subscription of ``topic``."""
        try:
            cls = import_message_type(msgtype)
        except MessageTypeImportError as exc:
            self._skip(topic, str(exc))
            return
        old = self._subs.get(topic)
        handle = self._io.create_subscription(cls, topic, lambda _msg: None, qos, raw=True)
        with self._lock:
            self._subs[topic] = _Sub(
                topic, msgtype, cls, qos, handle, added=old.added if old else False
            )
        if old is not None:
            self._io.destroy_subscription(old.sub)

    def _skip(self, topic: str, reason: str) -> None:
        if topic not in self.stats.skipped:
            self.stats.skipped[topic] = reason
            self.get_logger().warning(f'topic {topic} not recorded: {reason}')

    def _discover(self) -> None:
        for topic, types in self._io.get_topic_names_and_types():
            if topic in self.stats.skipped or not self._wanted(topic):
                continue
            if len(types) != 1:
                self._skip(topic, f'it carries several types ({", ".join(types)})')
                continue
            infos = self._io.get_publishers_info_by_topic(topic)
            offered = [i.qos_profile for i in infos]
            entry = self._subs.get(topic)
            if entry is not None and entry.msgtype != types[0]:
                self._skip(topic, f'its type changed from {entry.msgtype} to {types[0]}')
                continue
            if entry is None:
                if not offered:
                    continue  # only subscribers so far: nothing to record yet
                self._subscribe(topic, types[0], adapted_qos(offered, self.depth))
                entry = self._subs.get(topic)
            elif offered and not qos_compatible(entry.qos, offered):
                new = adapted_qos(offered, self.depth)
                self.get_logger().info(
                    f'topic {topic}: publisher QoS {new.reliability.name.lower()}/'
                    f'{new.durability.name.lower()}: subscription re-created to match'
                )
                self._subscribe(topic, types[0], new)
                entry = self._subs.get(topic)
            if entry is not None and not entry.added and offered:
                self._add_topic(entry, offered)

    def _add_topic(self, entry: _Sub, offered: Sequence[QoSProfile]) -> bool:
        try:
            self.writer.add_topic(
                entry.topic, entry.msgtype, [qos_profile_dict(p) for p in offered]
            )
        except UnknownMessageTypeError as exc:
            self._drop_sub(entry, str(exc))
            return False
        entry.added = True
        return True

    def _drop_sub(self, entry: _Sub, reason: str) -> None:
        with self._lock:
            self._subs.pop(entry.topic, None)
        self._io.destroy_subscription(entry.sub)
        self._skip(entry.topic, reason)

    # ---------------------------------------------------------------- the io thread
    def _run(self) -> None:
        next_discovery = 0.0
        try:
            while not self._stop.is_set():
                if time.monotonic() >= next_discovery:
                    self._discover()
                    next_discovery = time.monotonic() + self.discovery_period_s
                wait_ns = int(min(_WAIT_NS, max(0.0, next_discovery - time.monotonic()) * 1e9))
                self._take(wait_ns)
        except BagError as exc:
            self.error = str(exc)
        except Exception as exc:
            if self.context.ok() and not self._stop.is_set():
                self.error = f'{type(exc).__name__}: {exc}'

    def _take(self, wait_ns: int) -> None:
        """Wait up to ``wait_ns`` for messages, take every ready one, write them."""
        from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

        with self._lock:
            subs = list(self._subs.values())
        batch: list[tuple[int, int, _Sub, bytes, dict[str, Any]]] = []
        if not subs:
            self._stop.wait(wait_ns / 1e9)
            return
        with contextlib.ExitStack() as stack:
            if wait_ns > 0:
                stack.enter_context(self.context.handle)
                for s in subs:
                    stack.enter_context(s.sub.handle)
                wait_set = _rclpy.WaitSet(len(subs), 0, 0, 0, 0, 0, self.context.handle)
                wait_set.clear_entities()
                for s in subs:
                    wait_set.add_subscription(s.sub.handle)
                wait_set.wait(wait_ns)
            for order, s in enumerate(subs):
                while True:
                    try:
                        with s.sub.handle:
                            taken = s.sub.handle.take_message(s.msg_class, True)
                    except InvalidHandle:
                        break  # re-created meanwhile
                    if taken is None:
                        break
                    data, info = taken
                    # /clock first among equal receive times: samples published right
                    # after a clock tick belong to it.
                    batch.append(
                        (
                            int(info.get('received_timestamp') or 0),
                            0 if s.topic == CLOCK_TOPIC else 1 + order,
                            s,
                            data,
                            info,
                        )
                    )
        if not batch:
            return
        batch.sort(key=lambda item: (item[0], item[1]))
        for received, _, s, data, info in batch:
            self._record(s, data, info, received)

    def _record(self, s: _Sub, data: bytes, info: Mapping[str, Any], received: int) -> None:
        gid = info.get('publisher_gid')
        seq = info.get('publication_sequence_number')
        if gid is not None and seq is not None:
            key = (s.topic, bytes(gid.get('data', b'')))
            last = self._seq.get(key)
            if last is not None and seq > last + 1:
                self.stats.drops[s.topic] = self.stats.drops.get(s.topic, 0) + seq - last - 1
            if last is None or seq > last:
                self._seq[key] = seq
        if s.topic == CLOCK_TOPIC:
            clock = _clock_ns(data)
            if clock is not None:
                self._clock_ns = clock
        if self._sim_time:
            stamp = (
                self._clock_ns if CLOCK_TOPIC in self._subs else self.get_clock().now().nanoseconds
            )
        else:
            stamp = received or time.time_ns()
        if not s.added:
            offered = [i.qos_profile for i in self._io.get_publishers_info_by_topic(s.topic)]
            if not self._add_topic(s, offered):
                return
        if not self._static_written:
            self._static_written = True
            self._write_derived(TF_STATIC_TOPIC, stamp, encode_tf_message(self._mounts, stamp))
        self._write(s.topic, stamp, data)
        if self._tf is not None:
            derived = self._tf.feed(s.topic, data)
            if derived is not None:
                self._write_derived(TF_TOPIC, stamp, derived[1])

    def _write(self, topic: str, stamp: int, data: bytes) -> None:
        try:
            self.writer.write(topic, stamp, data)
        except BagError:
            self.stats.unwritten += 1
            raise
        self.stats.counts[topic] = self.stats.counts.get(topic, 0) + 1

    def _write_derived(self, topic: str, stamp: int, data: bytes) -> None:
        """Write a /tf or /tf_static message the recorder made (adding the topic)."""
        if topic not in self.stats.counts:
            self.writer.add_topic(topic, TF_TYPE, self._derived[topic])
        self._write(topic, stamp, data)
        live = self._live.get(topic)
        if live is not None:
            with contextlib.suppress(InvalidHandle):  # destroyed while shutting down
                live.publish(data)

    @property
    def subscribed_topics(self) -> list[str]:
        """Topics subscribed so far (discovered or known in advance)."""
        with self._lock:
            return sorted(self._subs)

    # ---------------------------------------------------------------- shell side
    def _on_status(self) -> None:
        if self.done.done():
            return
        if self.error is not None:
            self.get_logger().error(f'recording stopped: {self.error}')
            self.done.set_result(EXIT_FAILED)
        elif not self._thread.is_alive() and not self._stop.is_set():
            self.done.set_result(EXIT_FAILED)
        elif self.max_duration_s and time.monotonic() - self._t0 >= self.max_duration_s:
            self.done.set_result(EXIT_OK)

    def destroy_node(self) -> None:
        """Close first: the node's own thread must stop before its handles go."""
        self.close()
        super().destroy_node()

    def close(self) -> BagSummary | None:
        """Drain what the middleware still holds, close the bag, report; idempotent.

        :return: the bag summary (``None`` if closing failed; the error is logged).
        """
        if self._closed:
            return self.summary
        self._closed = True
        self._stop.set()
        self._thread.join()
        if self.error is None and self.context.ok():
            try:
                self._take(0)
            except BagError as exc:
                self.error = str(exc)
            except Exception:
                pass
        try:
            self.summary = self.writer.close()
        except BagError as exc:
            self.error = self.error or str(exc)
            self.get_logger().error(f'closing the bag failed: {exc}')
        self._report()
        with contextlib.suppress(Exception):
            self._io.destroy_node()
        return self.summary

    def report(self) -> dict[str, Any]:
        """Return the end-of-recording report (what ``summary_path`` receives).

        :return: bag, storage, per-topic counts and drops, rates, skipped topics, error.
        """
        s = self.summary
        drops = dict(sorted(self.stats.drops.items()))
        return {
            'bag': str(self.writer.path),
            'storage': self.writer.storage,
            'compression': s.compression if s else None,
            'messages': dict(sorted(self.stats.counts.items())),
            'total_messages': sum(self.stats.counts.values()),
            'drops': drops,
            'total_drops': sum(drops.values()) + self.stats.unwritten,
            'unwritten': self.stats.unwritten,
            'skipped_topics': dict(self.stats.skipped),
            'tf': {
                'source': self._tf.using if self._tf else None,
                'frame_prefix': self.frame_prefix,
                'skipped_source_messages': self._tf.skipped if self._tf else 0,
            },
            'duration_s': s.duration_s if s else None,
            'wall_time_s': s.wall_time_s if s else None,
            'bytes_written': s.bytes_written if s else None,
            'write_rate_msgs_per_s': s.write_rate_msgs_per_s if s else None,
            'write_rate_mb_per_s': s.write_rate_mb_per_s if s else None,
            'error': self.error,
        }

    def _report(self) -> None:
        r = self.report()
        rate = (
            f'{r["write_rate_msgs_per_s"]:.0f} msg/s, {r["write_rate_mb_per_s"]:.2f} MB/s'
            if self.summary
            else 'bag not closed'
        )
        per_topic = ', '.join(
            f'{t} {n}' + (f' (-{r["drops"][t]})' if t in r['drops'] else '')
            for t, n in r['messages'].items()
        )
        text = (
            f'recorded {r["total_messages"]} messages on {len(r["messages"])} topics '
            f'into {r["bag"]} ({rate}), {r["total_drops"]} dropped'
            f'{": " + per_topic if per_topic else ""}'
        )
        # The context may be shut down already (SIGINT): rclpy logging still works.
        self.get_logger().info(text)
        if self._tf_expected and TF_TOPIC not in r['messages']:
            tf = self._tf
            self.get_logger().warning(
                f'no /tf in this bag: no usable message of '
                f'{" or ".join(t for t, k in tf.topics.items() if k != "imu") if tf else ""}'
                f' was received'
            )
        if self.summary_path:
            try:
                Path(self.summary_path).write_text(json.dumps(r, indent=2))
            except OSError as exc:
                self.get_logger().error(f'summary_path = {self.summary_path!r}: {exc}')


def main(args: Sequence[str] | None = None) -> int:
    """Entry point of ``ros2 run quadfloat_ros recorder``; return the exit code.

    :param args: argv (default ``sys.argv``).
    :return: 0 when stopped by a signal or ``max_duration_s``, 1 on a recording
        error, 2 on a bad parameter.
    """
    # A signal ends the recording normally (exit 0): close() drains and closes the bag
    # with the context still up.  The executor only runs the parameter services and a
    # status timer (recording has threads of its own), so the stock one is used.
    return run_node(
        'recorder',
        __doc__.splitlines()[0],
        RecorderNode,
        args,
        done_attr='done',
        signal_exit_code=EXIT_OK,
        executor_kind='single',
    )


if __name__ == '__main__':
    raise SystemExit(main())
