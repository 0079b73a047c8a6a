# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Where the vehicle is in a pipe: lateral offset and heading from the rangers, distance along it.

* :func:`lateral_fix`: the offset from the axis (odom y) and the heading relative to
  the axis (odom yaw: the axis runs along odom x) from the two rangers' returns off the
  curved wall.  With the attitude known, ranger ``i``'s return puts its hit point at
  ``(x, y) + Rz(psi) u_i`` horizontally and at the known height ``z + u_iz``, where
  ``u_i = R(phi, theta, 0) (a_i + r_i e_i)`` (mount ``a_i``, beam axis ``e_i``); the
  wall at that height is ``b(z) = sqrt(R^2 - (z - z_axis)^2)`` from the axis (the
  free-surface half-width at z = 0).  Two wall returns give
  ``A sin psi + B cos psi = C`` (``A, B`` the difference of the ``u_i``, ``C`` of the
  signed half-widths), solved in closed form; one return gives y for a prior heading.
* :func:`face_fix`: the distance along the pipe from a return off a face across it (an
  end, a junction chamber): ``x = x_face - (Rz(psi) u)_x``.
* :class:`AlongPipeFilter`: between faces, dead reckoning from the model, the achieved
  thrust and the current, with a covariance that grows while nothing observes x; the
  model and its discretisation are the disturbance observer's axis
  (:class:`~quadfloat_ros.control.disturbance_observer.AxisObserver`, ``[x, v, d]`` with
  ``d = D v_current``), the time-varying Kalman steps are ours.
* :class:`PipeLocaliser`: the three together, tick by tick.

What is observable and when: docs/mission.md.  Only the central beam model is
inverted (``lidar.beam_model: central``).  No rclpy.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
import math

import numpy as np
from numpy.typing import NDArray

from quadfloat_ros.control.disturbance_observer import (
    AxisObserver,
    AxisTuning,
    DisturbanceObserver,
)
from quadfloat_ros.mission.errors import PositioningInputError
from quadfloat_ros.model.environment import Environment
from quadfloat_ros.model.geometry import rotation_flat, wrap_angle
from quadfloat_ros.model.sensors import lidar_beams
from quadfloat_ros.params import LidarParams

__all__ = [
    'PositioningInputError',
    'RANGERS',
    'LateralFix',
    'FaceFix',
    'AlongPipeFilter',
    'PipePose',
    'PipeLocaliser',
    'wall_half_width_m',
    'lateral_fix',
    'face_fix',
]

FloatArray = NDArray[np.float64]

#: The rangers, in the order of their ranges.
RANGERS = ('front', 'left')
# A candidate pose must reproduce each range through the environment's ray cast to this.
RECAST_TOL_M = 1e-6
# A return counts as a face across the pipe when the wall along the ray (from the pose)
# is farther than the range by more than this.
FACE_GATE_M = 0.15
# Two wall returns give the heading only within this many prior standard deviations of
# the prior, and never less than HEADING_GATE_MIN_RAD (a face read as a wall fits a
# heading far from the true one).
HEADING_GATE_SIGMAS = 4.0
HEADING_GATE_MIN_RAD = math.radians(5.0)
# One wall return gives y only within this of the prior y (when one is given).
LATERAL_GATE_M = 0.1
# An along-pipe fix whose innovation exceeds this many standard deviations is refused.
FIX_GATE_SIGMAS = 4.0


def _finite(name: str, value: float) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise PositioningInputError(f'{name} = {value!r}: must be a number')
    v = float(value)
    if not math.isfinite(v):
        raise PositioningInputError(f'{name} = {value!r}: must be finite')
    return v


def wall_half_width_m(environment: Environment, z_m: float) -> float:
    """Distance of the pipe wall from the axis plane (odom y) at height z.

    :param environment: a pipe.
    :param z_m: odom height (0: the water surface).
    :return: ``sqrt(R^2 - (z - z_axis)^2)``; NaN above the crown or below the invert.
    """
    dz = z_m - environment.axis_z_m
    inside = environment.radius_m**2 - dz * dz
    return math.sqrt(inside) if inside > 0.0 else math.nan


@dataclass(frozen=True)
class _Return:
    """One ranger's valid range, with its ray without the yaw (odom axes, position-free)."""

    name: str
    range_m: float
    ux: float  # R_tilt (a + r e): hit point relative to base_link
    uy: float
    uz: float
    ex: float  # R_tilt e: the ray's direction
    ey: float
    ez: float
    ax: float  # R_tilt a: the ranger's origin
    ay: float
    az: float


def _returns(
    ranges_m: Sequence[float], roll_rad: float, pitch_rad: float, lidar: LidarParams
) -> list[_Return | None]:
    if lidar.beam_model != 'central':
        raise PositioningInputError(
            f'lidar.beam_model = {lidar.beam_model!r}: the pipe positioning inverts the '
            "central beam only ('central')"
        )
    if len(ranges_m) != len(RANGERS):
        raise PositioningInputError(f'ranges_m = {ranges_m!r}: must be (front, left)')
    r = rotation_flat(_finite('roll_rad', roll_rad), _finite('pitch_rad', pitch_rad), 0.0)

    def rot(v: Sequence[float]) -> tuple[float, float, float]:
        return (
            r[0] * v[0] + r[1] * v[1] + r[2] * v[2],
            r[3] * v[0] + r[4] * v[1] + r[5] * v[2],
            r[6] * v[0] + r[7] * v[1] + r[8] * v[2],
        )

    out: list[_Return | None] = []
    for name, rng, (origin, rays) in zip(RANGERS, ranges_m, lidar_beams(lidar)):
        if isinstance(rng, bool) or not isinstance(rng, (int, float)) or math.isnan(rng):
            raise PositioningInputError(f'{name} range = {rng!r}: must be a number (REP 117)')
        if not lidar.min_range_m <= rng <= lidar.max_range_m:
            out.append(None)  # +inf no return, -inf too close: nothing to invert
            continue
        a, e = rot(origin), rot(rays[0])
        out.append(
            _Return(
                name,
                float(rng),
                a[0] + rng * e[0],
                a[1] + rng * e[1],
                a[2] + rng * e[2],
                *e,
                *a,
            )
        )
    return out


@dataclass(frozen=True)
class LateralFix:
    """Offset from the axis and heading from the rangers' wall returns.

    :ivar y_m: odom y of base_link (NaN if not valid).
    :ivar psi_rad: heading relative to the axis (odom yaw), the prior's when not observed.
    :ivar covariance: 2x2 of (y, psi), m^2 / rad^2 (read-only).
    :ivar valid: y was estimated.
    :ivar heading_observed: psi came from the rangers (two wall returns).
    :ivar rangers: which rangers' returns were used.
    :ivar reason: why not valid, or what was chosen.
    """

    y_m: float
    psi_rad: float
    covariance: FloatArray
    valid: bool
    heading_observed: bool
    rangers: tuple[str, ...]
    reason: str


def _matrix(values: Sequence[Sequence[float]]) -> FloatArray:
    arr = np.array(values, dtype=float)
    arr.setflags(write=False)
    return arr


def _invalid(psi_prior: float, reason: str) -> LateralFix:
    return LateralFix(
        math.nan,
        psi_prior,
        _matrix([[math.inf, 0.0], [0.0, math.inf]]),
        False,
        False,
        (),
        reason,
    )


def _recasts(
    environment: Environment, y: float, z: float, psi: float, used: Sequence[_Return]
) -> bool:
    """Whether the rays cast from (0, y, z, psi) hit the wall at every used range."""
    if not environment.contains(0.0, y):
        return False
    c, s = math.cos(psi), math.sin(psi)
    for ret in used:
        origin = (c * ret.ax - s * ret.ay, y + s * ret.ax + c * ret.ay, z + ret.az)
        direction = (c * ret.ex - s * ret.ey, s * ret.ex + c * ret.ey, ret.ez)
        norm = math.sqrt(sum(d * d for d in direction))
        # Cast at x = 0: against the walls alone, whatever faces the pipe has.
        hit = environment.walls.ray_hit(origin, tuple(d / norm for d in direction))
        if hit.surface != 'wall' or abs(hit.distance_m - ret.range_m) > RECAST_TOL_M:
            return False
    return True


def _wall_terms(
    environment: Environment, ret: _Return, z: float, psi: float, sign: float
) -> tuple[float, float]:
    """(dg/dr, dg/dpsi) of ``g = y + sin(psi) ux + cos(psi) uy - sign b(z + uz)``."""
    c, s = math.cos(psi), math.sin(psi)
    z_hit = z + ret.uz
    b = wall_half_width_m(environment, z_hit)
    db_dz = -(z_hit - environment.axis_z_m) / b
    return s * ret.ex + c * ret.ey - sign * db_dz * ret.ez, c * ret.ux - s * ret.uy


def lateral_fix(
    ranges_m: Sequence[float],
    roll_rad: float,
    pitch_rad: float,
    psi_prior_rad: float,
    environment: Environment,
    lidar: LidarParams,
    *,
    z_m: float = 0.0,
    psi_prior_std_rad: float = math.radians(2.0),
    y_prior_m: float | None = None,
) -> LateralFix:
    """The lateral offset and heading relative to the pipe axis from the two rangers.

    Ranges are ``(front, left)`` as the LiDAR driver publishes them (REP 117: +inf no
    return, -inf too close: such a ranger is not used).  Two returns are first read as
    two wall hits (the heading then observed, within a gate around the prior); else
    each one alone as a wall hit at the prior heading, within :data:`LATERAL_GATE_M` of
    ``y_prior_m``, the most precise kept (the other may be a face across the pipe:
    :func:`face_fix`).

    :param ranges_m: ``(front, left)`` in m.
    :param roll_rad, pitch_rad: the IMU's attitude.
    :param psi_prior_rad: the heading to use when only one ranger sees the wall, and to
        choose between the solutions when both do.
    :param environment: the pipe (odom x along its axis).
    :param lidar: the rangers' mounts, beam model and ranges.
    :param z_m: base_link height (0 floating at rest).
    :param psi_prior_std_rad: standard deviation of the prior heading.
    :param y_prior_m: the prior offset: a one-return fix farther from it is refused
    (default: none, any y in the water).
    :return: the fix; ``valid`` False with the reason when no ranger sees the wall.
    :raises PositioningInputError: a non-finite attitude or prior, a NaN range, the
        cone_min beam model, or a geometry that is not a pipe.
    """
    if environment.geometry != 'pipe':
        raise PositioningInputError(f'environment.geometry = {environment.geometry!r}: not a pipe')
    psi0 = wrap_angle(_finite('psi_prior_rad', psi_prior_rad))
    var_psi = _finite('psi_prior_std_rad', psi_prior_std_rad) ** 2
    z = _finite('z_m', z_m)
    y0 = environment.centre_y_m if y_prior_m is None else _finite('y_prior_m', y_prior_m)
    var_r = lidar.noise_std_m**2 + lidar.quantum_m**2 / 12.0
    returns = [ret for ret in _returns(ranges_m, roll_rad, pitch_rad, lidar) if ret is not None]
    if not returns:
        return _invalid(psi0, 'no ranger sees the wall')
    if len(returns) == 2:
        both = _two_walls(
            environment,
            returns,
            z,
            psi0,
            max(HEADING_GATE_SIGMAS * math.sqrt(var_psi), HEADING_GATE_MIN_RAD),
            var_r,
        )
        if both is not None:
            return both
    singles = [
        fix
        for fix in (_one_wall(environment, ret, z, psi0, var_psi, var_r) for ret in returns)
        if fix is not None
        and abs(fix.y_m - y0) <= (LATERAL_GATE_M if y_prior_m is not None else math.inf)
    ]
    if not singles:
        return _invalid(psi0, 'no return fits the wall near the prior pose')
    return min(singles, key=lambda fix: float(fix.covariance[0, 0]))


def _one_wall(
    environment: Environment, ret: _Return, z: float, psi: float, var_psi: float, var_r: float
) -> LateralFix | None:
    """y from one wall return at the prior heading, or None if no pose in the water fits."""
    c, s = math.cos(psi), math.sin(psi)
    sign = 1.0 if s * ret.ex + c * ret.ey >= 0.0 else -1.0
    b = wall_half_width_m(environment, z + ret.uz)
    if math.isnan(b):
        return None
    y = environment.centre_y_m + sign * b - s * ret.ux - c * ret.uy
    if not _recasts(environment, y, z, psi, [ret]):
        return None
    dg_dr, dg_dpsi = _wall_terms(environment, ret, z, psi, sign)
    var_y = dg_dr**2 * var_r + dg_dpsi**2 * var_psi
    return LateralFix(
        y,
        psi,
        _matrix([[var_y, -dg_dpsi * var_psi], [-dg_dpsi * var_psi, var_psi]]),
        True,
        False,
        (ret.name,),
        f'heading from the prior: only the {ret.name} ranger sees the wall',
    )


def _two_walls(
    environment: Environment,
    walls: Sequence[_Return],
    z: float,
    psi0: float,
    gate_rad: float,
    var_r: float,
) -> LateralFix | None:
    """y and the heading from two wall returns, or None if no pose within the gate fits.

    With ``s_i = +1`` for the left wall and -1 for the right one, each return says
    ``y + sin(psi) u_ix + cos(psi) u_iy = y_c + s_i b(z + u_iz)``; their difference is
    ``A sin(psi) + B cos(psi) = C``, ``psi = atan2(A, B) +- acos(C / hypot(A, B))``.
    """
    one, two = walls
    a_coef, b_coef = one.ux - two.ux, one.uy - two.uy
    rho = math.hypot(a_coef, b_coef)
    b1 = wall_half_width_m(environment, z + one.uz)
    b2 = wall_half_width_m(environment, z + two.uz)
    if rho < 1e-12 or math.isnan(b1) or math.isnan(b2):
        return None
    yc = environment.centre_y_m
    beta = math.atan2(a_coef, b_coef)
    # (|psi - prior|, y, psi, wall sign of the first return, of the second)
    candidates: list[tuple[float, float, float, float, float]] = []
    for s1 in (1.0, -1.0):
        for s2 in (1.0, -1.0):
            ratio = (s1 * b1 - s2 * b2) / rho
            if abs(ratio) > 1.0:
                continue
            for branch in (1.0, -1.0):
                psi = wrap_angle(beta + branch * math.acos(ratio))
                miss = abs(wrap_angle(psi - psi0))
                if miss > gate_rad:
                    continue
                y = yc + s1 * b1 - math.sin(psi) * one.ux - math.cos(psi) * one.uy
                if _recasts(environment, y, z, psi, walls):
                    candidates.append((miss, y, psi, s1, s2))
    if not candidates:
        return None
    _, y, psi, s1, s2 = min(candidates)
    r1, k1 = _wall_terms(environment, one, z, psi, s1)
    r2, k2 = _wall_terms(environment, two, z, psi, s2)
    det = k2 - k1
    if abs(det) < 1e-9:
        return None  # parallel rays: the heading is not determined
    # [1 k1; 1 k2] [dy; dpsi] = -[r1 dr1; r2 dr2]
    inv = np.array([[k2, -k1], [-1.0, 1.0]]) / det
    jac = -inv @ np.diag([r1, r2])
    cov = jac @ jac.T * var_r
    distinct = {round(c[2], 9) for c in candidates}
    reason = (
        '' if len(distinct) == 1 else f'{len(distinct)} headings fit: the one nearest the prior'
    )
    return LateralFix(y, psi, _matrix(cov.tolist()), True, True, (one.name, two.name), reason)


@dataclass(frozen=True)
class FaceFix:
    """The distance along the pipe from a return off a face across it.

    :ivar x_m: odom x of base_link.
    :ivar variance_m2: its variance.
    :ivar ranger: which ranger.
    :ivar face_x_m: the face it ranged to.
    """

    x_m: float
    variance_m2: float
    ranger: str
    face_x_m: float


def face_fix(
    ranges_m: Sequence[float],
    roll_rad: float,
    pitch_rad: float,
    psi_rad: float,
    y_m: float,
    x_prior_m: float,
    faces_x_m: Sequence[float],
    environment: Environment,
    lidar: LidarParams,
    *,
    z_m: float = 0.0,
    psi_std_rad: float = math.radians(2.0),
) -> list[FaceFix]:
    """Along-pipe fixes from the rangers whose return is a face, not the wall.

    A return is a face when the wall along the ray (from ``y_m``, ``psi_rad``) is
    farther than the range by :data:`FACE_GATE_M`; the face is the one ahead of the
    ray that puts base_link nearest ``x_prior_m``.

    :return: one fix per ranger that sees a face (none: an empty list).
    :raises PositioningInputError: on a non-finite input (as :func:`lateral_fix`).
    """
    psi = _finite('psi_rad', psi_rad)
    y = _finite('y_m', y_m)
    x0 = _finite('x_prior_m', x_prior_m)
    z = _finite('z_m', z_m)
    var_psi = _finite('psi_std_rad', psi_std_rad) ** 2
    var_r = lidar.noise_std_m**2 + lidar.quantum_m**2 / 12.0
    c, s = math.cos(psi), math.sin(psi)
    fixes = []
    for ret in _returns(ranges_m, roll_rad, pitch_rad, lidar):
        if ret is None:
            continue
        origin = (c * ret.ax - s * ret.ay, y + s * ret.ax + c * ret.ay, z + ret.az)
        direction = (c * ret.ex - s * ret.ey, s * ret.ex + c * ret.ey, ret.ez)
        norm = math.sqrt(sum(d * d for d in direction))
        wall = environment.walls.ray_hit(origin, tuple(d / norm for d in direction)).distance_m
        if wall <= ret.range_m + FACE_GATE_M:
            continue  # the wall can explain it
        along = c * ret.ux - s * ret.uy  # (Rz u)_x: from base_link to the hit point
        ahead = [xf for xf in faces_x_m if (xf - x0) * direction[0] > 0.0]
        if not ahead:
            continue
        face = min(ahead, key=lambda xf: abs(xf - along - x0))
        dx_dr = -(c * ret.ex - s * ret.ey)
        dx_dpsi = s * ret.ux + c * ret.uy
        fixes.append(
            FaceFix(face - along, dx_dr**2 * var_r + dx_dpsi**2 * var_psi, ret.name, face)
        )
    return fixes


class AlongPipeFilter:
    """Dead reckoning of the distance along the pipe, corrected by face fixes.

    The state ``[x, v, d, delta]`` (m, m/s, N, -) follows
    ``M v' = F - D (1 + delta) (v - v_c)`` with ``F`` the achieved thrust's component
    along the axis, ``d = D v_c`` the current's drag (relative-velocity damping,
    docs/model.md) and ``delta`` the damping's relative error (constant).  ``d`` starts
    at the expected current and is known only as well as the mission file says, so
    without fixes the variance of x grows (as ``(sigma_c (t - tau (1 - exp(-t /
    tau))))^2``, ``tau = M / D``); ``delta`` starts at 0 with ``damping_std_fraction``
    (0: the damping is taken as exact, and the filter is the linear one).  The
    ``delta`` term ``-delta (D v - d)`` enters as a force held over the step through
    the same zero-order hold; its Jacobian, at the prior state, propagates the
    covariance (an extended Kalman filter).

    :param mass_kg, damping_x: the vehicle's mass and linear surge damping.
    :param dt_s: the step of :meth:`predict`.
    :param x0_m, x0_std_m: where it starts (at rest) and how well that is known.
    :param current_x_m_s, current_std_m_s: the expected current along x and its std.
    :param acceleration_std: process noise on the acceleration, m/s^2/sqrt(Hz): what
        the model leaves out (the default says it is right to 0.5 mm/s^2 a second).
    :param current_rate_std: how fast the current may wander, m/s/sqrt(s) (default: a
        steady current, 1 mm/s in 100 s).
    :param damping_std_fraction: how well ``damping_x`` is known, relative (0.3: +-30 %).
    :raises PositioningInputError: on a value that is not finite and positive.
    """

    def __init__(
        self,
        mass_kg: float,
        damping_x: float,
        dt_s: float,
        x0_m: float,
        x0_std_m: float,
        current_x_m_s: float,
        current_std_m_s: float,
        acceleration_std: float = 5e-4,
        current_rate_std: float = 1e-4,
        damping_std_fraction: float = 0.0,
    ) -> None:
        d = _finite('damping_x', damping_x)
        if not _finite('damping_std_fraction', damping_std_fraction) >= 0.0:
            raise PositioningInputError(
                f'damping_std_fraction = {damping_std_fraction!r}: must be >= 0'
            )
        for name, value in (
            ('mass_kg', mass_kg),
            ('dt_s', dt_s),
            ('x0_std_m', x0_std_m),
            ('current_std_m_s', current_std_m_s),
            ('acceleration_std', acceleration_std),
            ('current_rate_std', current_rate_std),
        ):
            if not _finite(name, value) > 0.0:
                raise PositioningInputError(f'{name} = {value!r}: must be > 0')
        if d <= 0.0:
            raise PositioningInputError(f'damping_x = {damping_x!r}: must be > 0')
        # The observer's discretisation of the same model (its measurement std is unused).
        axis = AxisObserver(
            mass_kg, d, dt_s, AxisTuning(1.0, acceleration_std, d * current_rate_std)
        )
        self.dt_s = float(dt_s)
        self.damping_x = d
        self._phi, self._gamma = axis.phi, axis.gamma
        self._q = np.zeros((4, 4))
        self._q[:3, :3] = axis.q
        vc = _finite('current_x_m_s', current_x_m_s)
        # At rest where it was put in (held there until it starts), the current unknown.
        self.state = np.array([_finite('x0_m', x0_m), 0.0, d * vc, 0.0])
        self.covariance = np.diag(
            [x0_std_m**2, 0.0, (d * current_std_m_s) ** 2, damping_std_fraction**2]
        )

    @property
    def x_m(self) -> float:
        """The estimated distance (odom x), m."""
        return float(self.state[0])

    @property
    def x_std_m(self) -> float:
        """Its standard deviation, m."""
        return float(math.sqrt(self.covariance[0, 0]))

    @property
    def current_x_m_s(self) -> float:
        """The estimated current along x, m/s."""
        return float(self.state[2] / self.damping_x)

    @property
    def damping_error(self) -> float:
        """The estimated relative error of ``damping_x`` (0 unless it is uncertain)."""
        return float(self.state[3])

    def predict(self, force_x_n: float) -> None:
        """One step with the force along x held over it.

        :raises PositioningInputError: a non-finite force.
        """
        u = _finite('force_x_n', force_x_n)
        _, v, d, delta = self.state
        drag_error = self.damping_x * v - d  # the damping's error makes -delta times this
        jacobian = np.eye(4)
        jacobian[:3, :3] = self._phi
        jacobian[:3, :3] += np.outer(self._gamma, [0.0, -delta * self.damping_x, delta])
        jacobian[:3, 3] = -self._gamma * drag_error
        step = self._phi @ self.state[:3] + self._gamma * (u - delta * drag_error)
        self.state = np.array([step[0], step[1], step[2], delta])
        self.covariance = jacobian @ self.covariance @ jacobian.T + self._q

    def correct(self, x_m: float, variance_m2: float) -> bool:
        """Correct with a measured x; refuse one beyond :data:`FIX_GATE_SIGMAS`.

        :return: whether the fix was taken.
        :raises PositioningInputError: a non-finite x or a variance that is not > 0.
        """
        z = _finite('x_m', x_m)
        r = _finite('variance_m2', variance_m2)
        if r <= 0.0:
            raise PositioningInputError(f'variance_m2 = {variance_m2!r}: must be > 0')
        innovation = z - self.state[0]
        s = self.covariance[0, 0] + r
        if innovation * innovation > FIX_GATE_SIGMAS**2 * s:
            return False
        gain = self.covariance[:, 0] / s
        self.state = self.state + gain * innovation
        # Joseph form keeps the covariance symmetric and positive.
        ikh = np.eye(4) - np.outer(gain, [1.0, 0.0, 0.0, 0.0])
        self.covariance = ikh @ self.covariance @ ikh.T + r * np.outer(gain, gain)
        return True


@dataclass(frozen=True)
class PipePose:
    """The pose the controller uses, in odom, with what was observed.

    :ivar x_m, y_m, psi_rad: the pose.
    :ivar x_std_m: along-pipe standard deviation.
    :ivar y_valid: the last LiDAR pair gave a lateral fix.
    :ivar heading_observed: the rangers gave the heading (else the IMU's).
    :ivar face_seen: a face fix was taken this tick.
    """

    x_m: float
    y_m: float
    psi_rad: float
    x_std_m: float
    y_valid: bool
    heading_observed: bool
    face_seen: bool


class PipeLocaliser:
    """Lateral fixes, face fixes and the along-pipe filter, tick by tick.

    :param environment: the pipe.
    :param lidar: the rangers.
    :param filter_: the along-pipe filter (it sets the tick).
    :param faces_x_m: the faces across the pipe (the mission's ends and junctions).
    :param imu_yaw_std_rad: how well the IMU's yaw is known: fused with the rangers'
        heading (inverse variance) when both see the wall.
    """

    def __init__(
        self,
        environment: Environment,
        lidar: LidarParams,
        filter_: AlongPipeFilter,
        faces_x_m: Sequence[float],
        imu_yaw_std_rad: float = math.radians(2.0),
    ) -> None:
        self.environment = environment
        self.imu_yaw_var = _finite('imu_yaw_std_rad', imu_yaw_std_rad) ** 2
        self.lidar = lidar
        self.filter = filter_
        self.faces_x_m = tuple(float(f) for f in faces_x_m)
        self.y_m = environment.centre_y_m
        self.psi_rad = 0.0
        self.heading_observed = False
        self.y_valid = False

    def step(
        self,
        attitude: tuple[float, float, float],
        thrust_n: float,
        ranges_m: Sequence[float] | None,
    ) -> PipePose:
        """One control tick: predict with the achieved thrust, then the LiDAR pair if any.

        :param attitude: the IMU's (roll, pitch, yaw).
        :param thrust_n: the achieved collective thrust held over the last tick.
        :param ranges_m: ``(front, left)`` when a pair was sampled this tick, else None.
        """
        roll, pitch, yaw = attitude
        fx, _ = DisturbanceObserver.planar_force(thrust_n, roll, pitch, yaw)
        self.filter.predict(fx)
        face_seen = False
        self.psi_rad = wrap_angle(yaw)
        if ranges_m is not None:
            fix = lateral_fix(
                ranges_m,
                roll,
                pitch,
                yaw,
                self.environment,
                self.lidar,
                psi_prior_std_rad=math.sqrt(self.imu_yaw_var),
                y_prior_m=self.y_m,
            )
            self.y_valid = fix.valid
            self.heading_observed = fix.heading_observed
            if fix.valid:
                self.y_m = fix.y_m
                if fix.heading_observed:
                    w = self.imu_yaw_var / (self.imu_yaw_var + float(fix.covariance[1, 1]))
                    self.psi_rad = wrap_angle(yaw + w * wrap_angle(fix.psi_rad - yaw))
            for face in face_fix(
                ranges_m,
                roll,
                pitch,
                self.psi_rad,
                self.y_m,
                self.filter.x_m,
                self.faces_x_m,
                self.environment,
                self.lidar,
            ):
                face_seen = self.filter.correct(face.x_m, face.variance_m2) or face_seen
        return PipePose(
            self.filter.x_m,
            self.y_m,
            self.psi_rad,
            self.filter.x_std_m,
            self.y_valid,
            self.heading_observed,
            face_seen,
        )
