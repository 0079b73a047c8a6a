# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""``recorder``: the graph's topics into a crash-safe rosbag2 bag (MCAP or SQLite).

Every topic of its namespace and ``/clock`` by default, each as its CDR bytes, from a
thread of its own; a SIGKILL loses at most ``flush_period_s``.  The bookkeeping is
:class:`~quadfloat_ros.nodes.recording.Recording`'s, the bag
:class:`~quadfloat_ros.bag.BagWriter`'s (docs/bags.md).  Topics and parameters:
``recorder --help``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
import json
from pathlib import Path
import threading
import time
from typing import Any

from rcl_interfaces.msg import ParameterDescriptor, ParameterType
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.subscription import MessageInfo, Subscription
from rclpy.task import Future

from quadfloat_ros.bag import (
    DEFAULT_MIN_FREE_BYTES,
    BagError,
    BagSummary,
    BagWriter,
)
from quadfloat_ros.errors import ExitCode
from quadfloat_ros.model.frames import Transform
from quadfloat_ros.nodes.recorder_subscriptions import RecorderSubscriptions, Subscribed
from quadfloat_ros.nodes.recording import (
    Recording,
    RecordingStats,
    TopicSelection,
    check_storage,
    report_text,
    tf_mounts,
)
from quadfloat_ros.nodes.runner import check_numbers, run_node
from quadfloat_ros.params import ConfigError
from quadfloat_ros.params.ros import declare_config, declare_typed
from quadfloat_ros.ros import qos as graph_qos
from quadfloat_ros.ros.diagnostics_pub import NodeDiagnostics
from quadfloat_ros.ros.qos import qos_profile_dict
from quadfloat_ros.ros.taker import RawTaker
from quadfloat_ros.ros.tf import TF_STATIC_TOPIC, TF_TOPIC, TfDeriver
from quadfloat_ros.ros.types import (
    CLOCK_TOPIC,
    CLOCK_TYPE,
    GRAPH_TOPICS,
    graph_topics,
    import_message_type,
)
from quadfloat_ros.safety.diagnostics import Value

#: Infrastructure topics every node has; recorded only when listed in ``topics``.
DEFAULT_EXCLUDE = ('/rosout', '/parameter_events')
_STATUS_PERIOD_S = 0.1
_WAIT_S = 0.05
#: After a take that found messages, the io thread lets this much (wall) pass before the
#: next one, so that each take gets a batch: a wait set rebuilt for every message or two
#: (rclpy's executor, in Python) cost ~2.5 ms of CPU per control tick of a lockstep run
#: in one process, 7x the graph's own (docs/benchmarks.md).  The queues
#: (``queue_depth``) hold far more than arrives meanwhile.
_BATCH_S = 0.02
#: While holding topics: how often the recorder says what it waits for.
_HOLD_LOG_PERIOD_S = 5.0
_TF_PROFILES = {TF_TOPIC: graph_qos.TF, TF_STATIC_TOPIC: graph_qos.TF_STATIC}


@dataclass(frozen=True)
class _Settings:
    """The recorder's parameters read only at start (see ``recorder --help``)."""

    topics: list[str]
    exclude: list[str]
    hold: list[str]
    output: Any
    storage: Any
    compression: Any
    depth: Any
    discovery: Any
    flush: Any
    min_free_mb: Any
    tf_source: Any


class RecorderNode(Node):
    """Record topics into a bag from a thread of its own.

    Parameters: ``recorder --help`` (read from the declarations below).  By default every
    topic in the node's namespace and ``/clock`` is recorded, discovered at start and every
    ``discovery_period_s``, into a new bag ``quadfloat_<date>_<time>``.

    How it records:

    - Each topic is subscribed with generic (``raw``) subscriptions
      (:class:`~quadfloat_ros.nodes.recorder_subscriptions.RecorderSubscriptions`), so the
      CDR bytes go to the bag untouched, with the reliability and durability of its
      publishers (reliable only if every publisher is; transient local only if every
      publisher is), and the publishers' offered QoS is stored in the bag's metadata.  The
      topics of the Quad-float graph are subscribed at start with the graph's QoS
      (``quadfloat_ros.ros.qos``) so that a run's first samples are not lost to discovery;
      a publisher that turns out incompatible (e.g. a best-effort micro-ROS publisher) makes
      the subscription be re-created with matching QoS.
    - The subscriptions belong to a private node (``<name>_io``) with an executor of its
      own, spun by a thread of its own (:class:`~quadfloat_ros.ros.taker.RawTaker`), and
      each batch of messages is written in arrival order.  This keeps the graph's executor
      (and its lockstep loop) free of recording work, gives the middleware's per-publisher
      sequence numbers (a gap is a dropped message, counted per topic) and keeps up with
      ~10x the graph's rates.
    - The log time of a message is its receive time: the latest ``/clock`` received
      before it when ``use_sim_time`` is set, else the middleware's receive time (wall);
      it never goes backwards (until ``/clock`` does), except for a late sample of a
      publisher's history, logged at its publication time among that publisher's messages
      (:meth:`~quadfloat_ros.nodes.recording.Recording.stamp`).
    - :class:`~quadfloat_ros.bag.BagWriter` flushes every ``flush_period_s`` (0.5 s),
      so a SIGKILL loses at most that much and ``quadfloat bag repair`` rebuilds the bag.
      An output that cannot be created, or too little free space, stops the node at start
      with a message naming the parameter (exit code 2).  A write error (disk full) while
      recording is logged, the bag is closed properly and the node exits 1.
    - On SIGINT / SIGTERM (or ``max_duration_s``) the queues are drained, the bag is
      closed and counts, drops and write rate are logged (and written to
      ``summary_path``); exit code 0.
    - TF (``tf_source``, ``frame_prefix``; docs/bags.md): the bag also gets ``/tf_static``
      (the sensor mounts, :func:`quadfloat_ros.model.frames.static_transforms`) once before
      the first message, and ``/tf`` (``odom -> base_link``) per ``sim/ground_truth`` or,
      without it, per ``lidar/pose`` with the ``imu/data`` attitude
      (:class:`~quadfloat_ros.ros.tf.TfDeriver`, from the CDR bytes just recorded; the
      bookkeeping is :class:`~quadfloat_ros.nodes.recording.Recording`).  An unrecorded
      source gives no ``/tf`` (logged once); a TF topic listed in ``topics`` is recorded as
      the graph publishes it, not derived.  The derived TF goes into the bag only: the
      live ``/tf`` is the graph's own (the LiDAR driver broadcasts it), and a second
      broadcaster of ``odom -> base_link`` would fight it.
    """

    def __init__(self, node_name: str = 'recorder', **kwargs: Any) -> None:
        """Declare and check the parameters, open the bag, start recording.

        :param node_name: the node's name.
        :param kwargs: passed to :class:`rclpy.node.Node` (``context``, ``cli_args``...).
        :raises ConfigError: a bad parameter, an output that cannot be created or too
            little free space (the message names the parameter).
        """
        super().__init__(node_name, **kwargs)
        settings = self._declare_parameters()
        cfg = declare_config(self, ['imu', 'lidar', 'diagnostics', 'plant'])
        # The graph's publishers offer their QoS by plant.mode: the pre-subscriptions
        # ask for it (quadfloat sim gives the recorder the graph's mode).
        self._graph_topics = graph_topics(cfg['plant'].mode == 'lockstep')
        mounts = tf_mounts(settings.tf_source, self.frame_prefix, cfg['imu'], cfg['lidar'])
        held = self._check_parameters(settings)
        self._select_topics(settings)
        self._open_bag(settings, mounts)
        self.summary: BagSummary | None = None
        self.error: str | None = None
        self.done: Future = Future()
        self._stop = threading.Event()
        self._closed = False
        # Its counters on /diagnostics at 1 Hz, like every node (made once the bag is
        # open: a node that stopped at a bad parameter holds nothing that keeps it alive).
        self._diag = NodeDiagnostics(self, cfg['diagnostics'], values=self._diagnostic_values)
        self._start_recording(held)
        self._log_start(settings)

    def _declare_parameters(self) -> _Settings:
        """Declare the recorder's own parameters; return those read only at start."""
        topics = self._string_list(
            'topics',
            [],
            'topics to record (relative names are resolved in the node namespace); empty: all',
        )
        exclude = self._string_list(
            'exclude', list(DEFAULT_EXCLUDE), 'topics never recorded unless listed in topics'
        )
        hold = self._string_list(
            'hold_topics',
            [],
            'graph topics subscribed only once every node of wait_for_nodes is matched '
            '(quadfloat sim: the one the plant waits for, so the run starts then)',
        )
        self._wait_for_nodes = self._string_list(
            'wait_for_nodes',
            [],
            'nodes (in this namespace) whose publishers must be matched before hold_topics '
            'are subscribed',
        )
        output = self._fixed('output', '', 'bag directory to create (must not exist)')
        storage = self._fixed('storage', 'mcap', 'mcap or sqlite3')
        compression = self._fixed(
            'compression', '', "'' (none), zstd or lz4 (MCAP chunks), zstd (SQLite messages)"
        )
        depth = self._fixed(
            'queue_depth',
            10000,
            'messages each subscription may queue before the writer takes them (>= 1)',
        )
        discovery = self._fixed('discovery_period_s', 0.2, 's between looks for new topics (> 0)')
        flush = self._fixed(
            'flush_period_s',
            0.5,
            's between flushes to disk: at most this much is lost on a crash (> 0)',
        )
        min_free_mb = self._fixed(
            'min_free_mb',
            DEFAULT_MIN_FREE_BYTES / 2**20,
            'MiB of free space below which it does not start, and stops',
        )
        self.max_duration_s = self._fixed(
            'max_duration_s',
            0.0,
            's of recording (wall clock) after which it stops; 0 = until stopped',
        )
        self.summary_path = self._fixed(
            'summary_path', '', 'write the end-of-recording report (JSON) here'
        )
        self.frame_prefix = self._fixed(
            'frame_prefix',
            '',
            "prefix of every frame id in /tf and /tf_static (e.g. 'qf1/'), so that two "
            'vehicles never share a frame id',
        )
        tf_source = self._fixed(
            'tf_source',
            'auto',
            'odom -> base_link in /tf from: auto (sim/ground_truth once one arrives, else '
            'lidar/pose + imu/data), ground_truth, estimate, or none (no /tf, no /tf_static)',
        )
        return _Settings(
            topics, exclude, hold, output, storage, compression, depth, discovery, flush,
            min_free_mb, tf_source,
        )  # fmt: skip

    def _check_parameters(self, settings: _Settings) -> set[str]:
        """Check the values; return the held topics (full names).

        :raises ConfigError: the first bad one, named.
        """
        check_numbers(
            ('queue_depth', settings.depth, '>= 1'),
            ('discovery_period_s', settings.discovery, '> 0'),
            ('flush_period_s', settings.flush, '> 0'),
            ('min_free_mb', settings.min_free_mb, '>= 0'),
            ('max_duration_s', self.max_duration_s, '>= 0'),
        )
        check_storage(settings.output, settings.storage, settings.compression)
        held = {self.resolve_topic_name(t) for t in settings.hold}
        graph = {self.resolve_topic_name(t) for t in GRAPH_TOPICS}
        if unknown := sorted(held - graph):
            raise ConfigError(f'hold_topics: {unknown[0]!r} is not a topic of the graph')
        return held

    def _select_topics(self, settings: _Settings) -> None:
        """Which topics are recorded, and which TF topics derived."""
        self.depth, self.discovery_period_s = int(settings.depth), float(settings.discovery)
        self._explicit = [self.resolve_topic_name(t) for t in settings.topics]
        self._namespace = self.get_namespace()
        self.tf_source = str(settings.tf_source)
        # What the recorder derives; a TF topic the graph carries and topics lists is
        # recorded as it is instead.
        self._derived = {
            topic: [qos_profile_dict(profile)]
            for topic, profile in _TF_PROFILES.items()
            if self.tf_source != 'none' and topic not in self._explicit
        }
        selection = TopicSelection(
            self._explicit,
            set(settings.exclude) - set(self._explicit),
            self._derived,
            self._namespace,
        )
        self._wanted = selection.wanted

    def _open_bag(self, settings: _Settings, mounts: list[Transform]) -> None:
        """Create the bag and the recording's bookkeeping.

        :raises ConfigError: the output cannot be created, or too little free space.
        """
        output = settings.output or time.strftime('quadfloat_%Y%m%d_%H%M%S')
        tf = None
        if TF_TOPIC in self._derived:
            tf = TfDeriver(
                self.resolve_topic_name('sim/ground_truth'),
                self.resolve_topic_name('lidar/pose'),
                self.resolve_topic_name('imu/data'),
                self.frame_prefix,
                self.tf_source,
            )
        try:
            writer = BagWriter(
                Path(output),
                storage=settings.storage,
                compression=settings.compression or None,
                flush_period_s=float(settings.flush),
                min_free_bytes=int(settings.min_free_mb * 2**20),
                custom_data={'quadfloat.recorder': self.get_fully_qualified_name()},
            )
        except BagError as exc:
            raise ConfigError(f'output = {output!r}: {exc}') from None
        self.writer = writer
        self.recording = Recording(
            writer,
            sim_time=bool(self.get_parameter('use_sim_time').value),
            tf=tf,
            mounts=mounts,
            derived=self._derived,
        )

    def _start_recording(self, held: set[str]) -> None:
        """The private node's subscriptions (the graph's at once), the io thread, status."""
        self._taker = RawTaker(f'{self.get_name()}_io', self._namespace, self.context)
        self._io = self._taker.node
        self._subs = RecorderSubscriptions(
            self._taker,
            self.writer,
            self.recording.stats,
            self._wanted,
            self.depth,
            self._create_subscription,
            self.get_logger(),
        )
        known = {self.resolve_topic_name(rel): spec for rel, spec in self._graph_topics.items()}
        known[CLOCK_TOPIC] = (CLOCK_TYPE, graph_qos.CLOCK_PUB)  # as the plant offers it
        self._subs.hold({t: known[t] for t in held})
        self._subs.presubscribe(known)
        self._t0 = time.monotonic()
        self._thread = threading.Thread(
            target=self._run, name=f'{self.get_name()} io', daemon=True
        )
        self._thread.start()
        self.create_timer(
            _STATUS_PERIOD_S, self._on_status, clock=Clock(clock_type=ClockType.STEADY_TIME)
        )

    def _log_start(self, settings: _Settings) -> None:
        """Say what is recorded where, and what TF the bag gets (and why not)."""
        what = (
            ', '.join(self._explicit)
            if self._explicit
            else f'every topic under {self._namespace} and {CLOCK_TOPIC}'
        )
        compression = settings.compression
        self.get_logger().info(
            f'recording {what} into {self.writer.path} ({settings.storage}'
            f'{", " + compression if compression else ""}), log time '
            f'{"/clock (sim time)" if self.recording.sim_time else "wall clock"}'
        )
        # Said once: what TF the bag gets, and why not when a source is not recorded.
        self._tf_expected, plan, warn = self.recording.tf_plan(
            self._wanted, self.tf_source, self.frame_prefix
        )
        log = self.get_logger()
        (log.warning if warn else log.info)(plan)

    def _diagnostic_values(self) -> list[tuple[str, Value]]:
        recording = getattr(self, 'recording', None)
        return [('recording', False)] if recording is None else recording.diagnostic_values()

    @property
    def stats(self) -> RecordingStats:
        """Counters of the recording so far."""
        return self.recording.stats

    # ---------------------------------------------------------------- parameters
    def _fixed(self, name: str, default: Any, doc: str) -> Any:
        """Declare a parameter read once, at start; return its value."""
        return declare_typed(
            self, name, default, ParameterDescriptor(description=doc, read_only=True)
        )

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
    def _create_subscription(
        self,
        msgtype: str,
        topic: str,
        callback: Callable[[bytes, MessageInfo], None],
        qos: QoSProfile,
    ) -> Subscription[Any]:
        """The raw subscription of a recorded topic, on the private node.

        :raises MessageTypeImportError: ``msgtype`` is not installed here.
        """
        cls = import_message_type(msgtype)
        return self._io.create_subscription(cls, topic, callback, qos, raw=True)

    # ---------------------------------------------------------------- the io thread
    def _run(self) -> None:
        next_discovery = 0.0
        next_wait_log = time.monotonic() + _HOLD_LOG_PERIOD_S
        try:
            while not self._stop.is_set():
                if time.monotonic() >= next_discovery:
                    self._subs.discover()
                    next_discovery = time.monotonic() + self.discovery_period_s
                    if self._subs.holding:
                        missing = self._subs.release_when_matched(
                            self._wait_for_nodes, self._namespace
                        )
                        if not missing:
                            self.get_logger().info(
                                f'{", ".join(self._wait_for_nodes)} matched: subscribed '
                                'the held topics (the run starts now)'
                            )
                        elif time.monotonic() >= next_wait_log:
                            next_wait_log = time.monotonic() + _HOLD_LOG_PERIOD_S
                            self.get_logger().info(f'waiting for {", ".join(missing)}')
                if self._take(min(_WAIT_S, max(0.0, next_discovery - time.monotonic()))):
                    self._stop.wait(_BATCH_S)
        except BagError as exc:
            self.error = str(exc)
        except Exception as exc:
            if self.context.ok() and not self._stop.is_set():
                self.error = f'{type(exc).__name__}: {exc}'

    def _take(self, wait_s: float) -> int:
        """Wait up to ``wait_s`` for messages, take every ready one, write them in order;
        return how many."""
        # /clock first among equal receive times (its order is 0): samples published
        # right after a clock tick belong to it.
        batch = self._taker.take(wait_s)
        for received, _, s, data, info in batch:
            self._record(s, data, info, received)
        return len(batch)

    def _record(self, s: Subscribed, data: bytes, info: Mapping[str, Any], received: int) -> None:
        rec = self.recording
        stamp = rec.stamp(s.topic, data, info, received, self.get_clock().now().nanoseconds)
        if self._subs.added(s):
            rec.write(s.topic, stamp, data)

    @property
    def subscribed_topics(self) -> list[str]:
        """Topics subscribed so far (discovered or known in advance)."""
        return self._subs.topics

    # ---------------------------------------------------------------- shell side
    def _on_status(self) -> None:
        if self.done.done():
            return
        if self.error is not None:
            self.get_logger().error(f'recording stopped: {self.error}')
            self.done.set_result(ExitCode.FAILURE)
        elif not self._thread.is_alive() and not self._stop.is_set():
            self.done.set_result(ExitCode.FAILURE)
        elif self.max_duration_s and time.monotonic() - self._t0 >= self.max_duration_s:
            self.done.set_result(ExitCode.OK)

    def destroy_node(self) -> None:
        """Close first: the node's own thread must stop before its handles go."""
        self.close()
        super().destroy_node()

    def close(self) -> BagSummary | None:
        """Drain what the middleware still holds, close the bag, report; idempotent.

        :return: the bag summary (``None`` if closing failed; the error is logged).
        """
        if not hasattr(self, '_closed'):
            return None  # stopped by a bad parameter before the bag was opened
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
        self._taker.close()
        return self.summary

    def report(self) -> dict[str, Any]:
        """Return the end-of-recording report (what ``summary_path`` receives).

        :return: bag, storage, per-topic counts and drops, rates, skipped topics, error.
        """
        return self.recording.report(self.summary, self.error, self.frame_prefix)

    def _report(self) -> None:
        r = self.report()
        # The context may be shut down already (SIGINT): rclpy logging still works.
        self.get_logger().info(report_text(r))
        tf = self.recording.tf
        if self._tf_expected and TF_TOPIC not in r['messages']:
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
        (__doc__ or '').splitlines()[0],
        RecorderNode,
        args,
        done_attr='done',
        signal_exit_code=ExitCode.OK,
        executor_kind='single',
    )


if __name__ == '__main__':
    raise SystemExit(main())
