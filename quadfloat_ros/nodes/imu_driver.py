# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""``imu_driver``: ``imu/raw`` (imu_link) -> ``imu/data`` (base_link, REP 145).

Removes the IMU's mounting rotation and the configured gyro and accelerometer biases,
keeps the sample's stamp, and drops (with a logged reason, counted) any sample with a
non-finite field or a non-unit orientation, so nothing downstream sees a NaN.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import cast

from rclpy.node import Node
from sensor_msgs.msg import Imu

from quadfloat_ros.model.frames import BASE_LINK, frame_id
from quadfloat_ros.model.sensors import correct_imu
from quadfloat_ros.nodes.runner import run_node
from quadfloat_ros.params.ros import declare_config
from quadfloat_ros.ros import cdr, messages, qos
from quadfloat_ros.ros.diagnostics_pub import NodeDiagnostics
from quadfloat_ros.ros.qos_events import WatchesQos


class ImuDriverNode(WatchesQos, Node):
    """Mounting and bias correction of the BNO055 output."""

    def __init__(self, **kwargs) -> None:
        super().__init__('imu_driver', **kwargs)
        cfg = declare_config(self, ['imu', 'plant', 'diagnostics', 'frames'])
        self._base_link = frame_id(BASE_LINK, cfg['frames'].prefix)
        self._imu = cfg['imu']
        self.rejected = 0
        self._out: cdr.ImuWriter | None = None  # imu/data's CDR writer, from the first sample
        self._pub = self.create_publisher(
            Imu, 'imu/data', qos.sensor_pub(cfg['plant'].mode == 'lockstep')
        )
        self._diag = NodeDiagnostics(self, cfg['diagnostics'])
        self._health = self._diag.health
        rate_hz = cfg['plant'].control_rate_hz  # the plant samples the IMU every tick
        self._health.add_input('imu/raw', rate_hz)
        self._health.add_output('imu/data', rate_hz)
        self._health.add_fault('dropped_nonfinite')
        # Raw: the sample's bytes are read directly (no message object per sample).
        self.create_subscription(
            Imu,
            'imu/raw',
            self._on_imu_raw,
            qos.sensor_sub(cfg['plant'].mode == 'lockstep'),
            raw=True,
        )

    def _on_imu_raw(self, data: bytes) -> None:
        stamp = messages.stamp_from_cdr(data)
        if stamp is not None:
            self._health.seen_in('imu/raw', stamp)
        try:
            ns, q, w, a, covariances = messages.imu_sample_from_cdr(data)
        except messages.MessageError as exc:
            self.rejected += 1
            if stamp is not None:
                self._health.fault('dropped_nonfinite', stamp)
            self.get_logger().warning(
                f'imu/raw sample dropped: {exc} (dropped so far: {self.rejected})',
                throttle_duration_sec=1.0,
            )
            return
        fixed = correct_imu((q, w, a), self._imu)
        if self._out is None:
            # Diagonal covariances are kept as the sensor states them (they are equal
            # on all axes for the BNO055 model, so the mounting rotation leaves them).
            self._out = messages.imu_writer(self._base_link, *covariances)
        # (numpy arrays, read by the writer as sequences of floats)
        q_out, w_out, f_out = (
            cast('Sequence[float]', v)
            for v in (fixed.orientation, fixed.angular_velocity, fixed.specific_force)
        )
        self._pub.publish(self._out.write(ns, q_out, w_out, f_out))
        self._health.seen_out('imu/data', ns)


def main(args=None) -> int:
    """Entry point of ``ros2 run quadfloat_ros imu_driver``."""
    return run_node('imu_driver', __doc__.splitlines()[0], ImuDriverNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
