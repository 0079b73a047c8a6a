# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""PI loops for sailing: x, y and yaw (eq. control_eta with K_* a PI controller).

:func:`pi_step` (one saturated PI step with anti-windup, state in and out; the loop
itself in :mod:`~quadfloat_ros.control.pi`), :class:`PoseController` (the paper's three
loops on a pose) and :class:`ControlLoop` (the ``controller`` node's answer to one IMU
sample, which the pure closed loop runs too).  Signs, anti-windup and the block diagram:
docs/control.md; what the answer waits for in lockstep: docs/lockstep.md.  No rclpy.
"""

from __future__ import annotations

import bisect
import collections
from collections.abc import Mapping, Sequence
import dataclasses
from dataclasses import dataclass
import math
from typing import Any, NamedTuple

from quadfloat_ros.control.pi import (
    ACHIEVED_TOLERANCE_FRACTION,
    PI,
    ControlError,
    PIGains,
    PIState,
    finite_float,
    pi_reset,
    pi_retune,
    pi_step,
)
from quadfloat_ros.model.geometry import wrap_angle
from quadfloat_ros.model.plant_constants import plant_coefficients
from quadfloat_ros.params import ControllerParams, VehicleParams, build_section
from quadfloat_ros.sim.schedule import NS_PER_S

__all__ = [
    'ControlError',
    'PIGains',
    'PIState',
    'PI',
    'pi_step',
    'pi_reset',
    'pi_retune',
    'Wrench',
    'PoseControllerState',
    'PoseController',
    'wrap_angle',
    'tracking_errors',
    'ControlOutput',
    'ControlLoop',
    'TiltStiffness',
    'feedforward_outputs',
    'turn_integrals',
    'ACHIEVED_TOLERANCE_FRACTION',
    'POSE_HISTORY',
]

#: LiDAR positions a :class:`ControlLoop` keeps (unmeasured ones included): 3 s at 33 Hz,
#: far beyond any ``sensor_timeout_s`` that flies.
POSE_HISTORY = 100


# --------------------------------------------------------------------------------------
# The three loops of the paper
# --------------------------------------------------------------------------------------


class Wrench(NamedTuple):
    """(T_tot, tau_phi, tau_theta, tau_psi) of eq. motor_total, in N and N m."""

    thrust_n: float
    tau_phi_n_m: float
    tau_theta_n_m: float
    tau_psi_n_m: float


@dataclass(frozen=True)
class PoseControllerState:
    """States of the x, y and yaw loops and the errors of the last step.

    ``last_error`` is (body x error m, body y error m, yaw error rad); it is what a gain
    change is made bumpless against.  ``last_yaw_rad`` is the heading of the last step
    (None before the first): the body frame the x and y integrals are in, which
    ``integral_frame: odom`` turns them from at the next step.
    """

    x: PIState = PIState()  # noqa: RUF009 (frozen: one shared zero state is safe)
    y: PIState = PIState()  # noqa: RUF009
    yaw: PIState = PIState()  # noqa: RUF009
    last_error: tuple[float, float, float] = (0.0, 0.0, 0.0)
    last_yaw_rad: float | None = None


def _triple(
    name: str, fields: tuple[str, str, str], values: Sequence[float]
) -> tuple[float, float, float]:
    if len(values) != 3:
        raise ControlError(f'{name} = {values!r}: must have 3 elements ({", ".join(fields)})')
    return (
        finite_float(f'{name}.{fields[0]}', values[0]),
        finite_float(f'{name}.{fields[1]}', values[1]),
        finite_float(f'{name}.{fields[2]}', values[2]),
    )


def tracking_errors(
    setpoint: Sequence[float], pose: Sequence[float]
) -> tuple[float, float, float]:
    """Errors of eq. control_eta, with the position error in the body frame.

    :param setpoint: (x_d m, y_d m, psi_d rad) in the world frame (odom).
    :param pose: (x m, y m, psi rad) in the world frame.
    :return: (e_x body m, e_y body m, e_psi rad in (-pi, pi]).
    :raises ControlError: naming a non-finite or missing field.
    """
    x_d, y_d, psi_d = _triple('setpoint', ('x_m', 'y_m', 'psi_rad'), setpoint)
    x, y, psi = _triple('pose', ('x_m', 'y_m', 'psi_rad'), pose)
    ex_w, ey_w = x_d - x, y_d - y
    c, s = math.cos(psi), math.sin(psi)
    # Rotation by -psi: world -> body (roll and pitch are small; the loops keep them so).
    return c * ex_w + s * ey_w, -s * ex_w + c * ey_w, wrap_angle(psi_d - psi)


def turn_integrals(
    x: PIState, y: PIState, dpsi_rad: float, limit: float
) -> tuple[PIState, PIState]:
    """The x and y integrals of a heading turned by ``dpsi_rad``: held still in odom.

    The two integrals are a body-frame vector (the x loop's output tilts the thrust to
    body +x, the y loop's to body +y), so the vector at the new heading is the old one
    rotated by ``-dpsi``; each component is clipped to the loops' shared ``limit``.  It
    turns torques, so it turns forces where the pitch and roll stiffness are equal (the
    configured vehicle: equal metacentric heights); a difference is left to the
    integrals to absorb.

    :param x: the x loop's state at the old heading.
    :param y: the y loop's state at the old heading.
    :param dpsi_rad: new heading minus old.
    :param limit: the x and y loops' output limit.
    :return: the two states at the new heading (last outputs unchanged).
    """
    c, s = math.cos(dpsi_rad), math.sin(dpsi_rad)
    ix = c * x.integral + s * y.integral
    iy = -s * x.integral + c * y.integral
    return (
        PIState(min(max(ix, -limit), limit), x.last_output),
        PIState(min(max(iy, -limit), limit), y.last_output),
    )


def pi_gains(params: ControllerParams) -> tuple[PIGains, PIGains, PIGains]:
    """The x, y and yaw PI gains (with their output limits) of the ``controller`` section."""
    tilt = params.torque_limit_roll_pitch_n_m
    return (
        PIGains(params.kp_x, params.ki_x, tilt),
        PIGains(params.kp_y, params.ki_y, tilt),
        PIGains(params.kp_yaw, params.ki_yaw, params.torque_limit_yaw_n_m),
    )


class PoseController:
    """x -> tau_theta, y -> -tau_phi and yaw -> tau_psi PI loops at constant T_tot.

    The object holds the loops' state between calls (:attr:`state`, a frozen value); the
    arithmetic is :func:`pi_step`.

    :param params: validated controller section.
    :param state: start state (default: all zero).
    """

    def __init__(self, params: ControllerParams, state: PoseControllerState | None = None) -> None:
        if not isinstance(params, ControllerParams):
            raise ControlError(f'params = {params!r}: must be a ControllerParams')
        self._params = params
        self._gains = pi_gains(params)
        self._state = state if state is not None else PoseControllerState()

    @property
    def params(self) -> ControllerParams:
        """The controller section in use."""
        return self._params

    @property
    def gains(self) -> tuple[PIGains, PIGains, PIGains]:
        """Gains of the (x, y, yaw) loops."""
        return self._gains

    @property
    def state(self) -> PoseControllerState:
        """State after the last :meth:`update`."""
        return self._state

    def update(
        self,
        setpoint: Sequence[float],
        pose: Sequence[float],
        dt: float,
        achieved_wrench: Sequence[float] | None = None,
        feedforward: Sequence[float] | None = None,
    ) -> Wrench:
        """Run the three loops once.

        :param setpoint: (x_d m, y_d m, psi_d rad) in odom.
        :param pose: measured (x m, y m, psi rad) in odom.
        :param dt: time since the previous update in s (> 0).
        :param achieved_wrench: (T_tot, tau_phi, tau_theta, tau_psi) the mixer actually
            delivered for the previous command, or None.  T_tot is not used (it is not
            a loop output).
        :param feedforward: (x, y, yaw) added to the loops' requests in loop units
            (:func:`feedforward_outputs`), or None.
        :return: the commanded wrench.
        :raises ControlError: naming a non-finite setpoint/pose/achieved field or a bad dt.
        """
        ex, ey, epsi = tracking_errors(setpoint, pose)
        got_x = got_y = got_yaw = None
        if achieved_wrench is not None:
            _, tau_phi, tau_theta, tau_psi = (
                finite_float('achieved_wrench.' + n, v)
                for n, v in zip(
                    ('thrust_n', 'tau_phi_n_m', 'tau_theta_n_m', 'tau_psi_n_m'),
                    _four(achieved_wrench),
                )
            )
            # Back into loop coordinates: the y loop's output is -tau_phi.
            got_x, got_y, got_yaw = tau_theta, -tau_phi, tau_psi
        gx, gy, gyaw = self._gains
        fx, fy, fyaw = (None, None, None) if feedforward is None else feedforward
        state_x, state_y = self._state.x, self._state.y
        psi = float(pose[2])  # finite: tracking_errors checked it
        last_yaw = self._state.last_yaw_rad
        if self._params.integral_frame == 'odom' and last_yaw is not None:
            state_x, state_y = turn_integrals(state_x, state_y, psi - last_yaw, gx.limit)
        ux, sx = pi_step(gx, state_x, ex, dt, got_x, fx)
        uy, sy = pi_step(gy, state_y, ey, dt, got_y, fy)
        upsi, spsi = pi_step(gyaw, self._state.yaw, epsi, dt, got_yaw, fyaw)
        self._state = PoseControllerState(
            x=sx, y=sy, yaw=spsi, last_error=(ex, ey, epsi), last_yaw_rad=psi
        )
        # y error > 0 (target on the left) needs a negative roll: F_by = -T sin(phi).
        return Wrench(self._params.base_thrust_n, -uy, ux, upsi)

    def reset(self, hold_output: bool = False) -> None:
        """Start a new setpoint sequence.

        :param hold_output: False (default): integrals and last outputs to zero, the
            state of a vehicle at rest (what the paper's runs start from).  True: each
            integral takes its loop's last output, so at zero error the command continues
            where it was (bumpless hand-over between sequences mid-run).
        """
        if not hold_output:
            self._state = PoseControllerState()
            return
        gx, gy, gyaw = self._gains
        s = self._state
        self._state = PoseControllerState(
            x=pi_reset(gx, s.x.last_output),
            y=pi_reset(gy, s.y.last_output),
            yaw=pi_reset(gyaw, s.yaw.last_output),
            last_yaw_rad=s.last_yaw_rad,
        )

    def shift_integrals(self, delta: Sequence[float]) -> None:
        """Add ``delta`` (x, y, yaw, loop units) to the integrals, each clipped to its
        limit: a feed-forward switched on or off is taken over by the integral so that
        the output does not jump."""
        s = self._state
        loops = zip(self._gains, (s.x, s.y, s.yaw), delta)
        x, y, yaw = (
            PIState(min(max(st.integral + d, -g.limit), g.limit), st.last_output)
            for g, st, d in loops
        )
        self._state = PoseControllerState(
            x=x, y=y, yaw=yaw, last_error=s.last_error, last_yaw_rad=s.last_yaw_rad
        )

    def with_params(self, params: ControllerParams | Mapping[str, Any]) -> PoseController:
        """Return a controller with new parameters and the state carried bumplessly.

        :param params: a full :class:`ControllerParams`, or a mapping of changed keys
            that is merged with the current values and validated by
            :func:`quadfloat_ros.params.build_section`.
        :return: a new controller; this one is unchanged.
        :raises quadfloat_ros.params.ConfigError: on an invalid key or value.
        """
        if isinstance(params, ControllerParams):
            new_params = build_section(ControllerParams, dataclasses.asdict(params), 'controller')
        else:
            merged = dataclasses.asdict(self._params)
            merged.update(params)
            new_params = build_section(ControllerParams, merged, 'controller')
        new_gains = pi_gains(new_params)
        s = self._state
        ex, ey, epsi = s.last_error
        carried = PoseControllerState(
            x=pi_retune(self._gains[0], new_gains[0], s.x, ex),
            y=pi_retune(self._gains[1], new_gains[1], s.y, ey),
            yaw=pi_retune(self._gains[2], new_gains[2], s.yaw, epsi),
            last_error=s.last_error,
            last_yaw_rad=s.last_yaw_rad,
        )
        return PoseController(new_params, carried)


def _four(values: Sequence[float]) -> Sequence[float]:
    if len(values) != 4:
        raise ControlError(
            f'achieved_wrench = {values!r}: must have 4 elements '
            '(thrust_n, tau_phi_n_m, tau_theta_n_m, tau_psi_n_m)'
        )
    return values


# --------------------------------------------------------------------------------------
# Feed-forward of an estimated disturbance
# --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class TiltStiffness:
    """The hull's roll and pitch restoring stiffness (N m/rad), rho g nabla GM.

    A steady roll or pitch torque tau holds the tilt tau / K (eq. restoring_forces), and
    the tilted thrust T gives the horizontal force T tau / K: what turns a force into
    the x and y loops' torques.
    """

    roll_n_m_rad: float
    pitch_n_m_rad: float

    @classmethod
    def of_vehicle(cls, vehicle: VehicleParams) -> TiltStiffness:
        """The stiffness of the ``vehicle`` section (the plant's own coefficients)."""
        c = plant_coefficients(vehicle)
        return cls(float(c.kt), float(c.kl))


def feedforward_outputs(
    force_odom_n: tuple[float, float],
    torque_z_n_m: float,
    yaw_rad: float,
    thrust_n: float,
    stiffness: TiltStiffness,
) -> tuple[float, float, float]:
    """The loop outputs that cancel an external force and yaw torque at steady tilt.

    The odom force is turned into the body frame by ``-yaw`` (as :func:`tracking_errors`
    turns the position error); the x loop's torque ``tau_theta`` tilts the thrust into
    body ``F_x = T tau_theta / K_theta``, the y loop's ``-tau_phi`` into
    ``F_y = T (-tau_phi) / K_phi``; the yaw loop commands the torque itself.

    :param force_odom_n: the estimated external force (x, y) in odom, N.
    :param torque_z_n_m: the estimated external yaw torque, N m.
    :param yaw_rad: the vehicle's heading.
    :param thrust_n: the collective thrust held (> 0).
    :param stiffness: the hull's tilt stiffness.
    :return: (x, y, yaw) loop outputs, N m, to add to the loops' requests.
    :raises ControlError: on a non-finite input or a thrust that is not > 0.
    """
    fx = finite_float('force_x_n', force_odom_n[0])
    fy = finite_float('force_y_n', force_odom_n[1])
    tz = finite_float('torque_z_n_m', torque_z_n_m)
    thrust = finite_float('thrust_n', thrust_n)
    yaw = finite_float('yaw_rad', yaw_rad)
    if thrust <= 0.0:
        raise ControlError(f'thrust_n = {thrust_n!r}: must be > 0 to tilt a force')
    c, s = math.cos(yaw), math.sin(yaw)
    body_x, body_y = c * fx + s * fy, -s * fx + c * fy
    return (
        -stiffness.pitch_n_m_rad * body_x / thrust,
        -stiffness.roll_n_m_rad * body_y / thrust,
        -tz,
    )


# --------------------------------------------------------------------------------------
# One answer of the controller
# --------------------------------------------------------------------------------------

Setpoint = tuple[float, float, float]
#: (stamp ns, x m, y m, measured): a LiDAR position; ``measured`` False marks a sample
#: the driver could not turn into a position (it only says the sample was taken).
PoseEntry = tuple[int, float, float, bool]
#: (stamp ns, force x N, force y N, torque z N m): a disturbance estimate, odom.
EstimateEntry = tuple[int, float, float, float]


class ControlOutput(NamedTuple):
    """One answer of :meth:`ControlLoop.step`.

    :ivar command: (T_tot, tau_phi, tau_theta, tau_psi) for the mixer.
    :ivar setpoint: (x_d, y_d, psi_d) in force at the sample.
    :ivar position: the (x, y) the loops used, None when the position was stale.
    :ivar pose_stamp_ns: stamp of the newest measured position before the sample (None
        if there is none).
    :ivar stale: no position for ``sensor_timeout_s``: roll and pitch torques are zero.
    :ivar feedforward: the (x, y, yaw) feed-forward added to the loops, None when off.
    """

    command: tuple[float, float, float, float]
    setpoint: Setpoint
    position: tuple[float, float] | None
    pose_stamp_ns: int | None
    stale: bool
    feedforward: tuple[float, float, float] | None = None


class ControlLoop:
    """What the controller does with each IMU sample, in the node and the closed loop.

    Holds the setpoints by stamp (each holds from its stamp on), the recent LiDAR
    positions and disturbance estimates, the PI loops (:class:`PoseController`) and the
    stamp of the last answer.  With ``disturbance_feedforward`` on, the newest estimate
    stamped before the sample is fed forward (:func:`feedforward_outputs`); switching it
    on or off hands the difference to the integrals (bumpless).

    :param params: validated controller section.
    :param pose_history: LiDAR positions (and estimates) kept.
    :param stiffness: the hull's tilt stiffness, needed for the feed-forward (None:
        feed-forward unavailable; turning it on then raises).
    :raises ControlError: feed-forward on without a stiffness.
    """

    def __init__(
        self,
        params: ControllerParams,
        pose_history: int = POSE_HISTORY,
        stiffness: TiltStiffness | None = None,
    ) -> None:
        self._stiffness = stiffness
        self._check_feedforward(params)
        self._pi = PoseController(params)
        #: The newest disturbance estimates, in arrival order; read-only outside.
        self.estimates: collections.deque[EstimateEntry] = collections.deque(maxlen=pose_history)
        self._last_ff: tuple[float, float, float] | None = None
        self._ff_switched = False
        self._stamps: list[int] = []
        #: (stamp ns, setpoint), by stamp; read-only outside (use :meth:`add_setpoint`).
        self.setpoints: list[tuple[int, Setpoint]] = []
        #: The newest LiDAR positions, in arrival order; read-only outside.
        self.poses: collections.deque[PoseEntry] = collections.deque(maxlen=pose_history)
        self._last_added_ns: int | None = None
        self._last_t_ns: int | None = None

    @property
    def params(self) -> ControllerParams:
        """The controller section in use."""
        return self._pi.params

    @property
    def last_t_ns(self) -> int | None:
        """Stamp of the last sample answered (None before the first)."""
        return self._last_t_ns

    def _check_feedforward(self, params: ControllerParams) -> None:
        if params.disturbance_feedforward and self._stiffness is None:
            raise ControlError(
                'controller.disturbance_feedforward = true: this ControlLoop has no '
                'tilt stiffness to turn a force into torques'
            )

    def retune(self, params: ControllerParams | Mapping[str, Any]) -> None:
        """Change gains and limits bumplessly (:meth:`PoseController.with_params`).

        A change of ``disturbance_feedforward`` is bumpless too: at the next step the
        integrals take over the feed-forward that appears or goes.

        :param params: a full section or the changed keys.
        :raises quadfloat_ros.params.ConfigError: on an invalid key or value.
        :raises ControlError: feed-forward on without a stiffness; nothing changes then.
        """
        new = self._pi.with_params(params)
        self._check_feedforward(new.params)
        if new.params.disturbance_feedforward != self._pi.params.disturbance_feedforward:
            self._ff_switched = True
        self._pi = new

    def add_estimate(
        self, stamp_ns: int, force_x_n: float, force_y_n: float, torque_z_n_m: float
    ) -> None:
        """Add a disturbance estimate (odom force, yaw torque) made at ``stamp_ns``."""
        self.estimates.append((stamp_ns, force_x_n, force_y_n, torque_z_n_m))

    def estimate_taken(self, stamp_ns: int) -> bool:
        """Whether the estimate stamped ``stamp_ns``, or a newer one, is in."""
        return any(entry[0] >= stamp_ns for entry in reversed(self.estimates))

    def estimate_before(self, t_ns: int) -> EstimateEntry | None:
        """Return the newest estimate stamped strictly before ``t_ns`` (as the pose)."""
        for entry in reversed(self.estimates):
            if entry[0] < t_ns:
                return entry
        return None

    def _feedforward(self, t_ns: int, yaw_rad: float) -> tuple[float, float, float] | None:
        params = self._pi.params
        if not params.disturbance_feedforward or self._stiffness is None:
            return None
        est = self.estimate_before(t_ns)
        if est is None or params.base_thrust_n <= 0.0:
            return None
        return feedforward_outputs(
            (est[1], est[2]), est[3], yaw_rad, params.base_thrust_n, self._stiffness
        )

    def add_setpoint(self, stamp_ns: int, setpoint: Setpoint) -> bool:
        """Add a setpoint holding from ``stamp_ns`` (replacing one of the same stamp).

        A setpoint stamped before the last one added starts a new sequence: the older
        ones are dropped and the loops reset bumplessly.

        :param stamp_ns: its stamp.
        :param setpoint: (x_d m, y_d m, psi_d rad) in odom.
        :return: True when it started a new sequence.
        """
        restart = self._last_added_ns is not None and stamp_ns < self._last_added_ns
        if restart:
            self._stamps.clear()
            self.setpoints.clear()
            self._pi.reset(hold_output=True)
            if self._last_ff is not None:  # the output held includes the feed-forward
                self._pi.shift_integrals(tuple(-v for v in self._last_ff))
        self._last_added_ns = stamp_ns
        i = bisect.bisect_left(self._stamps, stamp_ns)
        if i < len(self._stamps) and self._stamps[i] == stamp_ns:
            self.setpoints[i] = (stamp_ns, setpoint)
        else:
            self._stamps.insert(i, stamp_ns)
            self.setpoints.insert(i, (stamp_ns, setpoint))
        return restart

    def setpoint_at(self, t_ns: int) -> Setpoint | None:
        """Return the setpoint in force at ``t_ns`` (the newest stamped at or before it).

        :param t_ns: the sample's stamp.
        :return: the setpoint, or None before the first.
        """
        i = bisect.bisect_right(self._stamps, t_ns)
        return self.setpoints[i - 1][1] if i > 0 else None

    def add_pose(self, stamp_ns: int, x_m: float, y_m: float, measured: bool = True) -> None:
        """Add a LiDAR position.

        :param stamp_ns: the LiDAR sample's stamp.
        :param x_m: x in odom.
        :param y_m: y in odom.
        :param measured: False for a sample with no position (it counts as taken).
        """
        self.poses.append((stamp_ns, x_m, y_m, measured))

    def pose_taken(self, stamp_ns: int) -> bool:
        """Whether the LiDAR sample stamped ``stamp_ns``, or a newer one, is in.

        Measured or not: a sample with no position also counts as taken.

        :param stamp_ns: the LiDAR sample's stamp.
        """
        return any(entry[0] >= stamp_ns for entry in reversed(self.poses))

    def pose_before(self, t_ns: int) -> PoseEntry | None:
        """Return the newest measured position stamped strictly before ``t_ns``.

        The VL53L0X answer comes one tick late on the vehicle, so a pair sampled with
        the IMU sample ``t_ns`` is not used for it.

        :param t_ns: the sample's stamp.
        :return: the entry, or None.
        """
        for entry in reversed(self.poses):
            if entry[0] < t_ns and entry[3]:
                return entry
        return None

    def step(
        self, t_ns: int, yaw_rad: float, achieved: Sequence[float] | None = None
    ) -> ControlOutput:
        """Answer the IMU sample stamped ``t_ns``.

        :param t_ns: the sample's stamp, after the last answered one.
        :param yaw_rad: the yaw of the sample.
        :param achieved: the mixer's achieved wrench for the previous answer, or None.
        :return: the command and what it was made from.
        :raises ControlError: no setpoint at ``t_ns``, a non-finite input or a ``t_ns``
            not after the last answer; nothing changes then.
        """
        setpoint = self.setpoint_at(t_ns)
        if setpoint is None:
            raise ControlError(f'no setpoint at t = {t_ns / NS_PER_S:.3f} s')
        params = self._pi.params
        last = self._last_t_ns
        # The first dt: one controller period.
        dt_ns = t_ns - last if last is not None else int(NS_PER_S / params.rate_hz)
        pose = self.pose_before(t_ns)
        stale = pose is None or (t_ns - pose[0]) / NS_PER_S > params.sensor_timeout_s
        position = None if stale or pose is None else (pose[1], pose[2])
        xy = (setpoint[0], setpoint[1]) if position is None else position
        ff = self._feedforward(t_ns, yaw_rad)
        before = self._pi.state
        if self._ff_switched:
            # Bumpless: what the feed-forward gave (or will give) moves into the integrals.
            old, new = self._last_ff or (0.0, 0.0, 0.0), ff or (0.0, 0.0, 0.0)
            self._pi.shift_integrals(tuple(o - n for o, n in zip(old, new)))
        try:
            w = self._pi.update(setpoint, (xy[0], xy[1], yaw_rad), dt_ns / NS_PER_S, achieved, ff)
        except ControlError:
            self._pi = PoseController(params, before)  # nothing changes on a bad input
            raise
        self._ff_switched = False
        self._last_ff = ff
        # No position: hold the attitude level rather than steer on a guess.
        command = (
            (w.thrust_n, 0.0, 0.0, w.tau_psi_n_m)
            if stale
            else (w.thrust_n, w.tau_phi_n_m, w.tau_theta_n_m, w.tau_psi_n_m)
        )
        self._last_t_ns = t_ns
        return ControlOutput(
            command, setpoint, position, pose[0] if pose is not None else None, stale, ff
        )
