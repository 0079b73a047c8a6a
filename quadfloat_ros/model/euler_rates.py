# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Body angular velocity and zyx Euler-angle rates, both ways (eq. transformation_matrix_euler).

``omega_b = W(eta) @ eta_dot`` and its closed-form inverse (eq. generalized_relationship),
which does not exist at pitch +-pi/2 (:class:`GimbalLockError`); the angles are
:mod:`~quadfloat_ros.model.geometry`'s, scalar :mod:`math` on floats.
"""

from __future__ import annotations

from collections.abc import Sequence
import math

import numpy as np
from numpy.typing import ArrayLike

from quadfloat_ros.model.errors import GimbalLockError
from quadfloat_ros.model.geometry import FloatArray, finite_components

__all__ = [
    'GimbalLockError',
    'euler_rate_matrix',
    'body_rates_from_euler_rates',
    'euler_rates_from_body_rates',
]

# |cos(theta)| below this makes W singular in practice (theta within ~1e-9 rad of
# +-pi/2): the zyx Euler rates are then undefined, whatever the body rates.
_GIMBAL_COS_EPS = 1e-9


def euler_rate_matrix(phi: float, theta: float) -> FloatArray:
    """``W(eta)`` of eq. transformation_matrix_euler: ``omega_b = W @ eta_dot``.

    :param phi: roll in rad.
    :param theta: pitch in rad.
    :return: 3x3 matrix (it does not depend on yaw).
    """
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    return np.array([[1.0, 0.0, -st], [0.0, cf, ct * sf], [0.0, -sf, ct * cf]])


def body_rates_from_euler_rates(eta: Sequence[float], eta_dot: ArrayLike) -> FloatArray:
    """Body angular velocity ``omega_b = W(eta) eta_dot``.

    :param eta: ``(phi, theta, psi)`` in rad.
    :param eta_dot: ``(phidot, thetadot, psidot)`` in rad/s.
    :return: ``omega_b`` (3,) in rad/s, resolved in ``base_link``.
    :raises GeometryError: on wrong shapes.
    """
    phi, theta, _ = finite_components(eta, 3, 'eta')
    dphi, dtheta, dpsi = finite_components(eta_dot, 3, 'eta_dot')
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    # W (euler_rate_matrix) times eta_dot, written out.
    return np.array(
        [dphi - st * dpsi, cf * dtheta + ct * sf * dpsi, -sf * dtheta + ct * cf * dpsi]
    )


def euler_rates_from_body_rates(eta: Sequence[float], omega_b: ArrayLike) -> FloatArray:
    """Euler-angle rates ``eta_dot = W(eta)^-1 omega_b`` (eq. generalized_relationship).

    :param eta: ``(phi, theta, psi)`` in rad.
    :param omega_b: body angular velocity (3,) in rad/s.
    :return: ``(phidot, thetadot, psidot)`` in rad/s.
    :raises GimbalLockError: if ``cos(theta)`` is (numerically) zero.
    :raises GeometryError: on wrong shapes.
    """
    phi, theta, _ = finite_components(eta, 3, 'eta')
    p, q, r = finite_components(omega_b, 3, 'omega_b')
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    if abs(ct) < _GIMBAL_COS_EPS:
        raise GimbalLockError(f'theta = {theta!r} rad: W(eta) is singular at pitch +-pi/2')
    # Closed-form inverse of W (no matrix solve): the usual zyx kinematic equations.
    psidot = (sf * q + cf * r) / ct
    return np.array([p + st * psidot, cf * q - sf * r, psidot])
