# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The plant node's outputs of one tick: the sensor samples as the bytes it publishes.

:class:`PlantOutputs` holds the IMU and LiDAR models (:mod:`quadfloat_ros.model.sensors`),
the LiDAR schedule and the fault injection that silences a sensor from a sim time on, and
one CDR message per output built once (frames, covariances, limits:
:mod:`quadfloat_ros.ros.messages`' writers).  Each tick samples the sensors from the
simulator's state and writes stamps and values into those messages; the node
(:mod:`quadfloat_ros.nodes.plant`) publishes the bytes.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import cast

import numpy as np

from quadfloat_ros.model.dynamics import PlantModel
from quadfloat_ros.model.environment import Environment
from quadfloat_ros.model.frames import LIDAR_FRONT, LIDAR_LEFT
from quadfloat_ros.model.geometry import quaternion_from_euler, rotation_matrix
from quadfloat_ros.model.sensors import ImuModel, LidarModel
from quadfloat_ros.params import ImuParams, LidarParams
from quadfloat_ros.ros import messages
from quadfloat_ros.sim.schedule import LidarSchedule


def floats(values: object) -> Sequence[float]:
    """A numpy array as the ``Sequence[float]`` the writers and the model take (typing
    only: no copy on the per-tick path)."""
    return cast('Sequence[float]', values)


class PlantOutputs:
    """``/clock``, ``imu/raw``, ``lidar/front/range``, ``lidar/left/range`` and
    ``sim/ground_truth`` of each tick, as CDR bytes.

    :param model: the plant model (body rates, specific force).
    :param imu_p: the IMU's parameters.
    :param lidar_p: the LiDAR's parameters.
    :param env: the pool the LiDAR ranges are measured in.
    :param seed: the IMU's noise seed; the LiDAR's is ``seed + 1``.
    :param control_rate_hz: the tick rate.
    :param clock_rate_hz: the rate of ``/clock``.
    :param fault_stop_ns: per stream (``'imu'``, ``'lidar'``), the sim time from which it
        sends nothing, or ``None`` (never).
    :param state0: the initial state (it gives the IMU's covariances).
    :param gravity_m_s2: the gravity of the initial sample.
    """

    def __init__(
        self,
        model: PlantModel,
        imu_p: ImuParams,
        lidar_p: LidarParams,
        env: Environment,
        *,
        seed: int,
        control_rate_hz: float,
        clock_rate_hz: float,
        fault_stop_ns: Mapping[str, int | None],
        state0: Sequence[float],
        gravity_m_s2: float,
        frame_prefix: str = '',
    ) -> None:
        """Build the sensor models and the messages; ``last_clock`` is ``/clock`` at 0."""
        self._model = model
        self._fault_stop_ns = dict(fault_stop_ns)
        self._lidar = LidarModel(lidar_p, env, seed=seed + 1)
        self._lidar_schedule = LidarSchedule(control_rate_hz, lidar_p.rate_hz)
        sample0 = ImuModel(imu_p, seed=seed).sample(
            state0, (0.0, 0.0, gravity_m_s2), (0.0, 0.0, 0.0)
        )
        self._imu = ImuModel(imu_p, seed=seed)  # the noise stream from its start
        lp = lidar_p
        self._clock = messages.clock_writer()
        self._truth = messages.odometry_writer(frame_prefix)
        self._front = messages.range_writer(
            frame_prefix + LIDAR_FRONT, lp.field_of_view_rad, lp.min_range_m, lp.max_range_m
        )
        self._left = messages.range_writer(
            frame_prefix + LIDAR_LEFT, lp.field_of_view_rad, lp.min_range_m, lp.max_range_m
        )
        self._imu_out = messages.imu_writer(
            frame_prefix + imu_p.frame_id,
            floats(sample0.orientation_covariance_diag),
            floats(sample0.angular_velocity_covariance_diag),
            floats(sample0.linear_acceleration_covariance_diag),
        )
        #: The latest ``/clock`` written (repeated after the stop).
        self.last_clock = self._clock.write(0)
        self._clock_period_ns = int(round(messages.NS_PER_S / clock_rate_hz))
        self._clock_bin: int | None = None
        #: The rate [Hz] of each sensor output (``/clock`` aside).
        self.rates_hz = {
            'imu/raw': control_rate_hz,
            'lidar/front/range': lidar_p.rate_hz,
            'lidar/left/range': lidar_p.rate_hz,
            'sim/ground_truth': control_rate_hz,
        }

    def faulted(self, stream: str, ns: int) -> bool:
        """Whether fault injection silences ``stream`` (``'imu'``, ``'lidar'``) at ``ns``."""
        at = self._fault_stop_ns[stream]
        return at is not None and ns >= at

    def tick(
        self,
        ns: int,
        state: Sequence[float],
        wrench: Sequence[float],
        stopped: bool,
        current: tuple[float, float] | None = None,
        wave: tuple[float, float] | None = None,
    ) -> list[tuple[str, bytes]]:
        """Return ``(topic, bytes)`` of every output due at ``ns``, in publishing order.

        ``/clock`` on the first tick of each of its periods, and at the stop (``stopped``:
        the scenario ends the run on it): every node works on stamps, none needs a finer
        sim time.  Then the IMU sample, the LiDAR ranges when due, the ground truth.
        ``current``: the water's odom velocity acting now (the accelerometer feels its
        damping; None: still water); ``wave``: the surface slope at the hull (its drift
        is felt; None: flat water).
        """
        out: list[tuple[str, bytes]] = []
        clock_bin = ns // self._clock_period_ns
        if clock_bin != self._clock_bin or stopped:
            self._clock_bin = clock_bin
            self.last_clock = self._clock.write(ns)
            out.append(('/clock', self.last_clock))
        omega_b = self._model.body_rates(state)
        f_b = self._model.specific_force_body(state, wrench, current, wave)
        s = self._imu.sample(state, f_b, omega_b)
        if not self.faulted('imu', ns):
            imu = self._imu_out.write(
                ns,
                floats(s.orientation),
                floats(s.angular_velocity),
                floats(s.linear_acceleration),
            )
            out.append(('imu/raw', imu))
        if self._lidar_schedule.is_sample(ns):
            front, left = self._lidar.sample(state)
            if not self.faulted('lidar', ns):
                out.append(('lidar/front/range', self._front.write(ns, front)))
                out.append(('lidar/left/range', self._left.write(ns, left)))
        roll, pitch, yaw = float(state[3]), float(state[4]), float(state[5])
        v_body = rotation_matrix(roll, pitch, yaw).T @ np.asarray(state[6:9])
        truth = messages.write_odometry(
            self._truth,
            ns,
            state,
            floats(quaternion_from_euler(roll, pitch, yaw)),
            omega_b,
            floats(v_body),
        )
        out.append(('sim/ground_truth', truth))
        return out


__all__ = ['PlantOutputs', 'floats']
