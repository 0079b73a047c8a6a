# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""``player``: publish a bag's messages with their original timing.

It publishes the recorded bytes at their recorded times (scaled by ``rate``), with QoS
from the bag's offered profiles, and exits 0 once played.  Not a recorder
(:mod:`quadfloat_ros.nodes.recorder`), nor a bag reader (:mod:`quadfloat_ros.bag`).
Topics and parameters: ``player --help``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
import threading
import time
from typing import Any
import warnings

from rcl_interfaces.msg import ParameterDescriptor, ParameterType
from rclpy.clock import Clock as RosClock
from rclpy.clock import ClockType
from rclpy.node import Node
from rclpy.task import Future
from rosgraph_msgs.msg import Clock

from quadfloat_ros.bag import BagError, BagReader, TopicInfo, kilted_typestore, open_bag
from quadfloat_ros.errors import ExitCode
from quadfloat_ros.nodes.runner import check_numbers, run_node
from quadfloat_ros.params import ConfigError
from quadfloat_ros.params.ros import declare_config, declare_typed
from quadfloat_ros.ros import messages
from quadfloat_ros.ros.diagnostics_pub import NodeDiagnostics
from quadfloat_ros.ros.qos import playback_qos
from quadfloat_ros.ros.qos_events import WatchesQos
from quadfloat_ros.ros.types import CLOCK_TOPIC, MessageTypeImportError, import_message_type

__all__ = ['PlayerNode', 'parse_remaps', 'playback_qos', 'main']

_STATUS_PERIOD_S = 0.05


def parse_remaps(rules: Sequence[str]) -> dict[str, str]:
    """Parse ``from:=to`` rules into a mapping of absolute topic names.

    :param rules: e.g. ``['/imu/raw:=/replay/imu/raw']`` (a missing leading ``/`` is
        added).
    :return: ``{from: to}``.
    :raises ConfigError: a rule without ``:=`` or with an empty side.
    """
    out: dict[str, str] = {}
    for rule in rules:
        src, sep, dst = rule.partition(':=')
        if not sep or not src.strip() or not dst.strip():
            raise ConfigError(f'remap {rule!r}: must be FROM:=TO')
        out[_absolute(src.strip())] = _absolute(dst.strip())
    return out


def _absolute(topic: str) -> str:
    return topic if topic.startswith('/') else '/' + topic


class PlayerNode(WatchesQos, Node):
    """Publish a bag's topics with their recorded timing.

    Parameters: ``bag`` (the bag directory, required), ``rate`` (time factor, 1.0),
    ``loop`` (start again at the end), ``topics`` (only these; default all), ``remap``
    (``['/from:=/to', ...]``), ``clock`` (publish ``/clock`` from the bag's time instead
    of replaying the recorded ``/clock``), ``delay_s`` (wall time between creating the
    publishers and the first message, so subscribers can match), ``start_offset_s`` (skip
    the first seconds of the bag).

    - Timing: message k is published at ``start + (t_k - t_0) / rate`` of the steady wall
      clock, t being the bag's log (receive) time, from a thread of its own.  Published
      bytes are the recorded CDR, untouched.
    - QoS per topic from the bag's offered QoS profiles: best effort only if every
      recorded publisher was, transient local if any was (so a late subscriber still gets
      the latched history, e.g. the setpoint sequence), depth the largest recorded (>= 10).
    - With ``clock``, ``/clock`` is published with the bag time before every message that
      advances it, so nodes on ``use_sim_time`` follow the bag.
    - Bad input never ends in a traceback: a missing, corrupt or foreign bag, or a
      ``topics`` entry the bag lacks, stops the node at start with one line naming it
      (exit code 2); a damaged bag plays its intact part with a warning; a topic whose type
      is not installed here, or whose definition differs from this distribution's, is
      skipped with a warning naming the topic; damage found while playing stops playback
      with an error (exit code 2).  The node exits 0 when the bag has been played
      (never, with ``loop``).
    """

    def __init__(self, node_name: str = 'player', **kwargs: Any) -> None:
        """Open the bag, choose topics and QoS, create the publishers, start playing.

        :param node_name: the node's name.
        :param kwargs: passed to :class:`rclpy.node.Node`.
        :raises ConfigError: bad parameters or a bag that cannot be played (named).
        """
        super().__init__(node_name, **kwargs)
        bag, topics, remap, offset = self._declare_parameters()
        topics, remap = self._check_parameters(bag, topics, remap, offset)
        self._remap = parse_remaps([r for r in remap if r])
        self.counts: dict[str, int] = {}
        diagnostics = declare_config(self, ['diagnostics'])['diagnostics']
        #: Topics of the bag left out, with why (type not installed, other definition).
        self.skipped: dict[str, str] = {}
        self.passes = 0
        self.error: str | None = None
        self.finished: Future = Future()
        self._stop = threading.Event()
        self._closed = False
        self._reader = self._open(str(bag))
        try:
            self._pubs = self._make_publishers([_absolute(t) for t in topics if t])
        except BaseException:
            self._reader.close()
            raise
        self._start_ns = self._reader.start_time_ns + int(round(offset * 1e9))
        self._start_playing(diagnostics)

    def _declare_parameters(self) -> tuple[Any, Any, Any, Any]:
        """Declare the player's parameters; return bag, topics, remap, start_offset_s."""
        strings = ParameterType.PARAMETER_STRING_ARRAY
        bag = declare_typed(
            self,
            'bag',
            '',
            ParameterDescriptor(
                description='the bag directory to play (required)', read_only=True
            ),
        )
        self.rate = declare_typed(
            self,
            'rate',
            1.0,
            ParameterDescriptor(
                description='time factor (> 0): 2 plays twice as fast', read_only=True
            ),
        )
        self.loop = declare_typed(
            self,
            'loop',
            False,
            ParameterDescriptor(description='start again at the end', read_only=True),
        )
        topics = (
            declare_typed(
                self,
                'topics',
                [],
                ParameterDescriptor(
                    description='play only these topics; empty: all', type=strings, read_only=True
                ),
            )
            or []
        )
        remap = (
            declare_typed(
                self,
                'remap',
                [],
                ParameterDescriptor(
                    description='FROM:=TO: publish topic FROM under the name TO',
                    type=strings,
                    read_only=True,
                ),
            )
            or []
        )
        self.publish_clock = declare_typed(
            self,
            'clock',
            False,
            ParameterDescriptor(
                description='publish /clock from the bag time (the recorded /clock is then '
                'not played)',
                read_only=True,
            ),
        )
        self.delay_s = declare_typed(
            self,
            'delay_s',
            0.0,
            ParameterDescriptor(
                description='wall s between start-up and the first message (>= 0)', read_only=True
            ),
        )
        offset = declare_typed(
            self,
            'start_offset_s',
            0.0,
            ParameterDescriptor(description='skip the first s of the bag (>= 0)', read_only=True),
        )
        return bag, topics, remap, offset

    def _check_parameters(
        self, bag: Any, topics: Any, remap: Any, offset: Any
    ) -> tuple[list[str], list[str]]:
        """Check the values; return topics and remap as lists.

        :raises ConfigError: the first bad one, named.
        """
        if not isinstance(bag, (str, int, float)) or bag in ('', None) or isinstance(bag, bool):
            raise ConfigError('bag: required, the bag directory to play')
        check_numbers(
            ('rate', self.rate, '> 0'),
            ('delay_s', self.delay_s, '>= 0'),
            ('start_offset_s', offset, '>= 0'),
        )
        for name, value in (('loop', self.loop), ('clock', self.publish_clock)):
            if not isinstance(value, bool):
                raise ConfigError(f'{name} = {value!r}: must be true or false')
        topics = [topics] if isinstance(topics, str) else topics
        remap = [remap] if isinstance(remap, str) else remap
        for name, value in (('topics', topics), ('remap', remap)):
            if not isinstance(value, (list, tuple)) or not all(isinstance(v, str) for v in value):
                raise ConfigError(f'{name} = {value!r}: must be a list of strings')
        return list(topics), list(remap)

    def _start_playing(self, diagnostics: Any) -> None:
        """/clock (if asked), the playing thread, /diagnostics and the status timer."""
        self._clock_pub = (
            self.create_publisher(Clock, CLOCK_TOPIC, 10) if self.publish_clock else None
        )
        self._thread = threading.Thread(target=self._play, name='player', daemon=True)
        self._thread.start()
        # Its counters on /diagnostics at 1 Hz, like every node (made last: a node that
        # stopped at a bad parameter holds nothing that keeps it alive).
        self._diag = NodeDiagnostics(
            self,
            diagnostics,
            values=lambda: [
                ('messages', sum(self.counts.values())),
                ('topics', len(self.counts)),
            ],
        )
        self.create_timer(
            _STATUS_PERIOD_S, self._on_status, clock=RosClock(clock_type=ClockType.STEADY_TIME)
        )
        self.get_logger().info(
            f'playing {self._reader.source} ({self._reader.duration_ns / 1e9:.3f} s, '
            f'{len(self._pubs)} topics) at rate {self.rate}'
            f'{", looped" if self.loop else ""}'
            f'{", publishing /clock" if self.publish_clock else ""}'
        )

    # ---------------------------------------------------------------- set-up
    def _open(self, bag: str) -> BagReader:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter('always')
            try:
                reader = open_bag(Path(bag))
            except BagError as exc:
                raise ConfigError(f'bag = {bag!r}: {exc}') from None
        for w in caught:
            self.get_logger().warning(str(w.message))
        return reader

    def _make_publishers(self, wanted: list[str]) -> dict[str, tuple[str, Any]]:
        """Create one publisher per played topic: ``{bag topic: (out topic, pub)}``."""
        info: Mapping[str, TopicInfo] = self._reader.topics
        if missing := [t for t in wanted if t not in info]:
            raise ConfigError(
                f'topics: bag {self._reader.source} has no topic '
                f'{", ".join(map(repr, missing))}; it has '
                f'{", ".join(sorted(info)) or "no topics"}'
            )
        if unknown := [t for t in self._remap if t not in info]:
            raise ConfigError(
                f'remap: bag {self._reader.source} has no topic {", ".join(map(repr, unknown))}'
            )
        store = kilted_typestore()
        pubs: dict[str, tuple[str, Any]] = {}
        for topic in wanted or sorted(info):
            t = info[topic]
            if self.publish_clock and topic == CLOCK_TOPIC:
                self.get_logger().info(
                    'the recorded /clock is not played: clock is set, '
                    '/clock comes from the bag time'
                )
                continue
            try:
                cls = import_message_type(t.msgtype)
            except MessageTypeImportError as exc:
                self._skip(topic, str(exc))
                continue
            try:
                local = store.hash_rihs01(t.msgtype)
            except Exception:
                local = ''
            if t.type_hash and local and t.type_hash != local:
                self._skip(
                    topic,
                    f'its type {t.msgtype} was recorded with another '
                    f'definition (hash {t.type_hash}, here {local}), e.g. by '
                    f'another ROS distribution; its bytes would not decode here',
                )
                continue
            out = self._remap.get(topic, topic)
            pubs[topic] = (
                out,
                self.create_publisher(cls, out, playback_qos(t.offered_qos_profiles)),
            )
        if not pubs:
            raise ConfigError(f'bag = {str(self._reader.source)!r}: no topic left to play')
        return pubs

    def _skip(self, topic: str, reason: str) -> None:
        self.skipped[topic] = reason
        self.get_logger().warning(f'topic {topic} not played: {reason}')

    @property
    def topic_map(self) -> Mapping[str, str]:
        """Played bag topics and the names they are published under."""
        return {topic: out for topic, (out, _) in self._pubs.items()}

    # ---------------------------------------------------------------- playing
    def _play(self) -> None:
        if self._stop.wait(float(self.delay_s)):
            return
        try:
            while not self._stop.is_set():
                self._one_pass()
                self.passes += 1
                if not self.loop:
                    break
        except BagError as exc:
            self.error = str(exc)

    def _one_pass(self) -> None:
        wall0: float | None = None
        t0 = 0
        last_clock = -1
        for msg in self._reader.messages(list(self._pubs), start_ns=self._start_ns):
            if wall0 is None:
                wall0, t0 = time.monotonic(), msg.timestamp_ns
            due = wall0 + (msg.timestamp_ns - t0) / 1e9 / self.rate
            wait = due - time.monotonic()
            if wait > 0 and self._stop.wait(wait):
                return
            if self._stop.is_set():
                return
            if self._clock_pub is not None and msg.timestamp_ns > last_clock:
                self._clock_pub.publish(messages.clock_msg(msg.timestamp_ns))
                last_clock = msg.timestamp_ns
            self._pubs[msg.topic][1].publish(msg.data)
            self.counts[msg.topic] = self.counts.get(msg.topic, 0) + 1
        if wall0 is None:
            raise BagError(
                f'bag {self._reader.source}: no message to play (after start_offset_s)',
                path=self._reader.source,
            )

    def _on_status(self) -> None:
        if self.finished.done() or self._thread.is_alive():
            return
        if self.error is not None:
            self.get_logger().error(f'playback stopped: {self.error}')
            self.finished.set_result(ExitCode.USAGE)
            return
        self.get_logger().info(
            f'played {sum(self.counts.values())} messages on {len(self.counts)} topics'
            f'{f" ({self.passes} passes)" if self.passes > 1 else ""}'
        )
        self.finished.set_result(ExitCode.OK)

    def destroy_node(self) -> None:
        """Close first: the node's own thread must stop before its handles go."""
        self.close()
        super().destroy_node()

    def close(self) -> None:
        """Stop playing and close the bag; idempotent."""
        if self._closed:
            return
        self._closed = True
        self._stop.set()
        self._thread.join()
        self._reader.close()


def main(args: Sequence[str] | None = None) -> int:
    """Entry point of ``ros2 run quadfloat_ros player``; return the exit code.

    :param args: argv (default ``sys.argv``).
    :return: 0 when played (or stopped by SIGINT / SIGTERM), 2 on bad input.
    """
    return run_node(
        'player',
        __doc__.splitlines()[0],
        PlayerNode,
        args,
        signal_exit_code=0,
        executor_kind='single',
    )


if __name__ == '__main__':
    raise SystemExit(main())
