# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""``/tf`` and ``/tf_static`` for a bag, derived from the recorded messages' CDR bytes.

:class:`TfDeriver` turns ``sim/ground_truth``, or ``lidar/pose`` with the attitude of
``imu/data``, into ``odom -> base_link`` (the transforms of
:mod:`~quadfloat_ros.model.frames`), as docs/bags.md, TF, describes; ``tf2_msgs`` is
serialised with rosbags' Kilted typestore, since rclpy cannot import it on the PyPI
stack.  No rclpy.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Mapping, Sequence
from typing import Any

from quadfloat_ros.bag import kilted_typestore
from quadfloat_ros.model.frames import FrameError, Transform, odom_to_base
from quadfloat_ros.ros.cdr import CdrError, read_imu, read_pose_with_covariance

__all__ = [
    'TF_TOPIC',
    'TF_STATIC_TOPIC',
    'TF_TYPE',
    'TF_SOURCES',
    'encode_tf_message',
    'decode_tf_message',
    'TfDeriver',
]

TF_TOPIC = '/tf'
TF_STATIC_TOPIC = '/tf_static'
TF_TYPE = 'tf2_msgs/msg/TFMessage'
TF_SOURCES = ('auto', 'ground_truth', 'estimate')
_NS = 1_000_000_000


_IMU_KEPT = 64  # imu/data attitudes kept for pairing (0.64 s at 100 Hz)


def encode_tf_message(
    transforms: Sequence[Transform], stamp_ns: int, typestore: Any = None
) -> bytes:
    """Serialise ``transforms`` (all stamped ``stamp_ns``) as a TFMessage (CDR).

    :param transforms: from :mod:`quadfloat_ros.model.frames`.
    :param stamp_ns: header stamp of every transform, ns.
    :param typestore: rosbags typestore (default: ROS 2 Kilted).
    """
    ts = typestore if typestore is not None else kilted_typestore()
    t = ts.types
    stamp = t['builtin_interfaces/msg/Time'](sec=int(stamp_ns // _NS), nanosec=int(stamp_ns % _NS))
    stamped = [
        t['geometry_msgs/msg/TransformStamped'](
            header=t['std_msgs/msg/Header'](stamp=stamp, frame_id=tr.parent),
            child_frame_id=tr.child,
            transform=t['geometry_msgs/msg/Transform'](
                translation=t['geometry_msgs/msg/Vector3'](*tr.translation),
                rotation=t['geometry_msgs/msg/Quaternion'](*tr.rotation),
            ),
        )
        for tr in transforms
    ]
    return bytes(ts.serialize_cdr(t[TF_TYPE](transforms=stamped), TF_TYPE))


def decode_tf_message(data: bytes, typestore: Any = None) -> list[tuple[int, Transform]]:
    """Return ``(stamp ns, transform)`` of each TransformStamped of a TFMessage's CDR."""
    ts = typestore if typestore is not None else kilted_typestore()
    msg = ts.deserialize_cdr(data, TF_TYPE)
    out = []
    for s in msg.transforms:
        tr, rot = s.transform.translation, s.transform.rotation
        out.append(
            (
                s.header.stamp.sec * _NS + s.header.stamp.nanosec,
                Transform(
                    s.header.frame_id,
                    s.child_frame_id,
                    (tr.x, tr.y, tr.z),
                    (rot.x, rot.y, rot.z, rot.w),
                ),
            )
        )
    return out


class TfDeriver:
    """``odom -> base_link`` TFMessages from the pose sources' CDR bytes; see the module.

    :param ground_truth: fully qualified topic of the ground truth (nav_msgs/Odometry).
    :param pose: topic of the estimated position (PoseWithCovarianceStamped).
    :param imu: topic of the corrected IMU (sensor_msgs/Imu in base_link).
    :param prefix: frame prefix (checked by :func:`~quadfloat_ros.model.frames.frame_id`).
    :param source: one of :data:`TF_SOURCES`.
    :raises ValueError: an unknown source, or a bad prefix (FrameError).
    """

    def __init__(
        self,
        ground_truth: str,
        pose: str,
        imu: str,
        prefix: str = '',
        source: str = 'auto',
        typestore: Any = None,
    ) -> None:
        if source not in TF_SOURCES:
            raise ValueError(f'tf source {source!r}: must be one of {", ".join(TF_SOURCES)}')
        odom_to_base((0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0), prefix)  # checks the prefix
        self.prefix, self.source = prefix, source
        self.topics: Mapping[str, str] = {ground_truth: 'ground_truth', pose: 'pose', imu: 'imu'}
        self._ts = typestore if typestore is not None else kilted_typestore()
        self._attitudes: OrderedDict[int, tuple[float, ...]] = OrderedDict()
        #: Which source the /tf came from so far (None before the first one).
        self.using: str | None = None
        self.skipped = 0  # source messages that gave no transform (undecodable, non-finite)

    def feed(self, topic: str, data: bytes) -> tuple[int, bytes] | None:
        """Take one recorded message; return ``(stamp ns, TFMessage CDR)`` or None.

        :param topic: its fully qualified topic (others are ignored at once).
        :param data: its CDR bytes.
        """
        kind = self.topics.get(topic)
        if kind is None:
            return None
        try:
            if kind == 'imu':
                if self.source != 'ground_truth' and self.using != 'ground_truth':
                    stamp, values = read_imu(data)
                    self._attitudes[stamp] = values[0:4]
                    while len(self._attitudes) > _IMU_KEPT:
                        self._attitudes.popitem(last=False)
                return None
            if kind == 'ground_truth':
                if self.source == 'estimate':
                    return None
                msg = self._ts.deserialize_cdr(data, 'nav_msgs/msg/Odometry')
                stamp = msg.header.stamp.sec * _NS + msg.header.stamp.nanosec
                p, q = msg.pose.pose.position, msg.pose.pose.orientation
                tf = odom_to_base((p.x, p.y, p.z), (q.x, q.y, q.z, q.w), self.prefix)
                self.using = 'ground_truth'
            else:
                if self.source == 'ground_truth' or self.using == 'ground_truth':
                    return None
                stamp, values = read_pose_with_covariance(data)
                attitude = self._attitude(stamp) or values[3:7]
                tf = odom_to_base(values[0:3], attitude, self.prefix)
                self.using = 'estimate'
        except (CdrError, FrameError, ValueError, KeyError, IndexError):
            self.skipped += 1
            return None
        return stamp, encode_tf_message([tf], stamp, self._ts)

    def _attitude(self, stamp: int) -> tuple[float, ...] | None:
        exact = self._attitudes.get(stamp)
        if exact is not None:
            return exact
        before = [s for s in self._attitudes if s <= stamp]
        return self._attitudes[max(before)] if before else None
