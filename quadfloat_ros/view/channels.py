# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The Foxglove side of the live view: a foxglove-sdk WebSocket server and its channels.

:class:`ViewServer` owns one ``foxglove.Context`` and its server (``foxglove.sdk.v1``):
every ROS topic as its CDR bytes with the ``ros2msg`` schema, the scene and the
transforms (docs/view.md, What is served); :meth:`ViewServer.wanted` says which channels
a client subscribes now.  Ours: the channels; the server is foxglove-sdk's.  No rclpy.
"""

from __future__ import annotations

from collections.abc import Sequence
import threading
from typing import Any

import foxglove
from foxglove import channels as fc
from foxglove import messages as fm
from foxglove.websocket import ChannelView, Client, ServerListener

from quadfloat_ros.bag.metadata import kilted_typestore, type_definition
from quadfloat_ros.model.frames import Transform
from quadfloat_ros.view.scene import Entity, Primitive

__all__ = [
    'SUBPROTOCOL',
    'SCENE_TOPIC',
    'TRANSFORMS_TOPIC',
    'ros_schema',
    'scene_update',
    'frame_transforms',
    'ViewServer',
]

#: The WebSocket subprotocol foxglove-sdk 0.30 speaks (what a client must offer).
SUBPROTOCOL = 'foxglove.sdk.v1'
SCENE_TOPIC = 'view/scene'
TRANSFORMS_TOPIC = 'view/transforms'
_NS = 1_000_000_000


def _time(stamp_ns: int) -> fm.Timestamp:
    return fm.Timestamp(int(stamp_ns // _NS), int(stamp_ns % _NS))


def ros_schema(msgtype: str, typestore: Any = None) -> foxglove.Schema:
    """The ``ros2msg`` schema of a ROS 2 type, as a bag embeds it.

    :raises UnknownMessageTypeError: the typestore does not define ``msgtype``.
    """
    ts = typestore if typestore is not None else kilted_typestore()
    text, encoding, _ = type_definition(ts, msgtype, msgtype)
    return foxglove.Schema(name=msgtype, encoding=encoding, data=text.encode())


def _pose(p: Any) -> fm.Pose:
    (x, y, z), (qx, qy, qz, qw) = p.position, p.orientation
    return fm.Pose(
        position=fm.Vector3(x=x, y=y, z=z), orientation=fm.Quaternion(x=qx, y=qy, z=qz, w=qw)
    )


def _color(c: Sequence[float]) -> fm.Color:
    return fm.Color(r=c[0], g=c[1], b=c[2], a=c[3])


def _entity(e: Entity, stamp: fm.Timestamp) -> fm.SceneEntity:
    kinds: dict[str, list[Any]] = {k: [] for k in ('cube', 'cylinder', 'sphere', 'arrow', 'line')}
    for p in e.primitives:
        kinds[p.kind].append(_primitive(p))
    return fm.SceneEntity(
        timestamp=stamp,
        frame_id=e.frame_id,
        id=e.id,
        frame_locked=True,
        cubes=kinds['cube'],
        cylinders=kinds['cylinder'],
        spheres=kinds['sphere'],
        arrows=kinds['arrow'],
        lines=kinds['line'],
    )


def _primitive(p: Primitive) -> Any:
    pose, color = _pose(p.pose), _color(p.color)
    sx, sy, sz = p.size
    if p.kind == 'cube':
        return fm.CubePrimitive(pose=pose, size=fm.Vector3(x=sx, y=sy, z=sz), color=color)
    if p.kind == 'cylinder':
        return fm.CylinderPrimitive(
            pose=pose,
            size=fm.Vector3(x=sx, y=sy, z=sz),
            bottom_scale=1.0,
            top_scale=1.0,
            color=color,
        )
    if p.kind == 'sphere':
        return fm.SpherePrimitive(pose=pose, size=fm.Vector3(x=sx, y=sy, z=sz), color=color)
    if p.kind == 'arrow':
        head = min(3.0 * sy, 0.5 * sx)
        return fm.ArrowPrimitive(
            pose=pose,
            shaft_length=sx - head,
            shaft_diameter=sy,
            head_length=head,
            head_diameter=2.0 * sy,
            color=color,
        )
    if p.kind == 'line':
        return fm.LinePrimitive(
            type=fm.LinePrimitiveLineType.LineStrip,
            pose=pose,
            thickness=sx,
            points=[fm.Point3(x=x, y=y, z=z) for x, y, z in p.points],
            color=color,
        )
    raise ValueError(f'primitive kind {p.kind!r}: not one the scene draws')


def scene_update(entities: Sequence[Entity], stamp_ns: int) -> fm.SceneUpdate:
    """A ``foxglove.SceneUpdate`` replacing each entity (by id) with its new content."""
    stamp = _time(stamp_ns)
    return fm.SceneUpdate(entities=[_entity(e, stamp) for e in entities])


def frame_transforms(transforms: Sequence[Transform], stamp_ns: int) -> fm.FrameTransforms:
    """A ``foxglove.FrameTransforms`` of ``parent -> child`` transforms, all at ``stamp_ns``."""
    stamp = _time(stamp_ns)
    return fm.FrameTransforms(
        transforms=[
            fm.FrameTransform(
                timestamp=stamp,
                parent_frame_id=t.parent,
                child_frame_id=t.child,
                translation=fm.Vector3(x=t.translation[0], y=t.translation[1], z=t.translation[2]),
                rotation=fm.Quaternion(
                    x=t.rotation[0], y=t.rotation[1], z=t.rotation[2], w=t.rotation[3]
                ),
            )
            for t in transforms
        ]
    )


class _Demand(ServerListener):
    """A foxglove-sdk ``ServerListener``: how many clients subscribe each topic.

    Its callbacks run on the server's own thread, hence the lock.
    """

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._count: dict[str, int] = {}

    def on_subscribe(self, client: Client, channel: ChannelView) -> None:
        with self._lock:
            self._count[channel.topic] = self._count.get(channel.topic, 0) + 1

    def on_unsubscribe(self, client: Client, channel: ChannelView) -> None:
        with self._lock:
            left = self._count.get(channel.topic, 0) - 1
            if left > 0:
                self._count[channel.topic] = left
            else:
                self._count.pop(channel.topic, None)

    def topics(self) -> set[str]:
        with self._lock:
            return set(self._count)


class ViewServer:
    """A foxglove-sdk WebSocket server with the view's channels; see the module.

    :param host: address to listen on (``127.0.0.1``: this machine only).
    :param port: TCP port (0: any free one, see :attr:`port`).
    :param namespace: prefix of the scene and transforms topics (``/qf1``; ``''``: none).
    :param name: the server name the app shows.
    """

    def __init__(self, host: str, port: int, namespace: str = '', name: str = 'quadfloat') -> None:
        self.context = foxglove.Context()
        self._typestore = kilted_typestore()
        ns = namespace.rstrip('/')
        self.scene_topic = f'{ns}/{SCENE_TOPIC}'
        self.transforms_topic = f'{ns}/{TRANSFORMS_TOPIC}'
        self._scene = fc.SceneUpdateChannel(self.scene_topic, context=self.context)
        self._transforms = fc.FrameTransformsChannel(self.transforms_topic, context=self.context)
        self._ros: dict[str, foxglove.Channel] = {}
        self._demand = _Demand()
        self.server = foxglove.start_server(
            name=name,
            host=host,
            port=port,
            capabilities=[foxglove.Capability.Time],
            server_listener=self._demand,
            context=self.context,
        )
        #: The port the server listens on.
        self.port = int(self.server.port)

    def add_ros_topic(self, topic: str, msgtype: str) -> None:
        """Advertise ``topic`` (CDR of ``msgtype`` with its ros2msg schema) once.

        :raises UnknownMessageTypeError: the typestore does not define ``msgtype``.
        """
        if topic not in self._ros:
            self._ros[topic] = foxglove.Channel(
                topic,
                schema=ros_schema(msgtype, self._typestore),
                message_encoding='cdr',
                context=self.context,
            )

    @property
    def ros_topics(self) -> list[str]:
        """The ROS topics advertised so far."""
        return list(self._ros)

    def log_ros(self, topic: str, data: bytes, log_time_ns: int) -> None:
        """Forward one message's CDR bytes (a topic not advertised is ignored)."""
        channel = self._ros.get(topic)
        if channel is not None:
            channel.log(data, log_time=log_time_ns)

    def wanted(self) -> set[str]:
        """The topics some client subscribes now (ROS topics, scene, transforms)."""
        return self._demand.topics()

    def has_client(self, topic: str | None = None) -> bool:
        """Whether a client subscribes the scene and transforms (or ``topic``)."""
        if topic is None:
            return self._scene.has_sinks() or self._transforms.has_sinks()
        channel = self._ros.get(topic)
        return channel is not None and channel.has_sinks()

    def log_scene(self, entities: Sequence[Entity], stamp_ns: int) -> None:
        """Send the entities (only when some client subscribes the scene)."""
        if self._scene.has_sinks():
            self._scene.log(scene_update(entities, stamp_ns), log_time=stamp_ns)

    def log_transforms(self, transforms: Sequence[Transform], stamp_ns: int) -> None:
        """Send transforms (only when some client subscribes them)."""
        if transforms and self._transforms.has_sinks():
            self._transforms.log(frame_transforms(transforms, stamp_ns), log_time=stamp_ns)

    def broadcast_time(self, stamp_ns: int) -> None:
        """Tell the clients the graph's time (sim time)."""
        self.server.broadcast_time(int(stamp_ns))

    def stop(self) -> None:
        """Stop the server (clients are disconnected)."""
        self.server.stop()
