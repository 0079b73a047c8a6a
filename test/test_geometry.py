# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Rotation helpers against the paper's matrices and an independent implementation (scipy)."""

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from quadfloat_ros.model.euler_rates import (
    GimbalLockError,
    body_rates_from_euler_rates,
    euler_rate_matrix,
    euler_rates_from_body_rates,
)
from quadfloat_ros.model.geometry import (
    GeometryError,
    euler_from_quaternion,
    euler_from_rotation_matrix,
    normalize_quaternion,
    quaternion_conjugate,
    quaternion_from_euler,
    quaternion_from_rotation_matrix,
    quaternion_multiply,
    rot_x,
    rot_y,
    rot_z,
    rotation_matrix,
    rotation_matrix_from_quaternion,
    wrap_angle,
)

RNG_SEED = 20260101


def _random_eulers(n, seed=RNG_SEED):
    rng = np.random.default_rng(seed)
    return np.column_stack(
        [
            rng.uniform(-math.pi, math.pi, n),
            rng.uniform(-1.5, 1.5, n),
            rng.uniform(-math.pi, math.pi, n),
        ]
    )


def _same_rotation_quaternions(a, b, atol=1e-12):
    """q and -q are the same rotation."""
    return np.allclose(a, b, atol=atol) or np.allclose(a, -np.asarray(b), atol=atol)


def test_elementary_rotations_turn_axes_right_handed():
    # A quarter turn about z takes x to y; about x takes y to z; about y takes z to x.
    np.testing.assert_allclose(rot_z(math.pi / 2) @ [1, 0, 0], [0, 1, 0], atol=1e-15)
    np.testing.assert_allclose(rot_x(math.pi / 2) @ [0, 1, 0], [0, 0, 1], atol=1e-15)
    np.testing.assert_allclose(rot_y(math.pi / 2) @ [0, 0, 1], [1, 0, 0], atol=1e-15)


@pytest.mark.parametrize(
    'phi,theta,psi',
    [
        (0.0, 0.0, 0.0),
        (0.1, 0.0, 0.0),
        (0.0, 0.1, 0.0),
        (0.0, 0.0, 0.1),
        (0.3, -0.2, 2.5),
        (-1.0, 1.2, -3.0),
        (math.pi, 0.5, -math.pi / 2),
    ],
)
def test_rotation_matrix_is_rz_ry_rx_and_matches_scipy(phi, theta, psi):
    r = rotation_matrix(phi, theta, psi)
    np.testing.assert_allclose(r, rot_z(psi) @ rot_y(theta) @ rot_x(phi), atol=1e-15)
    # Intrinsic Z-Y'-X'' in scipy is the paper's z-y-x convention.
    reference = Rotation.from_euler('ZYX', [psi, theta, phi]).as_matrix()
    np.testing.assert_allclose(r, reference, atol=1e-14)


def test_rotation_matrix_entries_follow_the_paper():
    # Selected entries of eq. rotation_matrix at a generic attitude, written out here.
    phi, theta, psi = 0.3, -0.4, 1.1
    cf, sf, ct, st, cp, sp = (
        math.cos(phi),
        math.sin(phi),
        math.cos(theta),
        math.sin(theta),
        math.cos(psi),
        math.sin(psi),
    )
    r = rotation_matrix(phi, theta, psi)
    assert r[0, 0] == pytest.approx(cp * ct, abs=1e-15)
    assert r[0, 2] == pytest.approx(sf * sp + cf * cp * st, abs=1e-15)
    assert r[1, 1] == pytest.approx(cf * cp + sf * sp * st, abs=1e-15)
    assert r[1, 2] == pytest.approx(cf * sp * st - cp * sf, abs=1e-15)
    assert r[2, 0] == pytest.approx(-st, abs=1e-15)
    assert r[2, 1] == pytest.approx(ct * sf, abs=1e-15)
    # REP 103: positive pitch tilts the thrust axis (body z) towards +x (nose down),
    # positive roll tilts it towards -y (left side up).
    assert (rotation_matrix(0.0, 0.2, 0.0) @ [0, 0, 1])[0] == pytest.approx(math.sin(0.2))
    assert (rotation_matrix(0.2, 0.0, 0.0) @ [0, 0, 1])[1] == pytest.approx(-math.sin(0.2))


def test_quaternion_from_euler_matches_scipy_and_is_canonical():
    for phi, theta, psi in _random_eulers(200):
        q = quaternion_from_euler(phi, theta, psi)
        reference = Rotation.from_euler('ZYX', [psi, theta, phi]).as_quat()  # (x,y,z,w)
        assert _same_rotation_quaternions(q, reference)
        assert q[3] >= 0.0
        assert np.linalg.norm(q) == pytest.approx(1.0, abs=1e-15)


def test_euler_quaternion_matrix_round_trips():
    for phi, theta, psi in _random_eulers(500, seed=3):
        q = quaternion_from_euler(phi, theta, psi)
        np.testing.assert_allclose(euler_from_quaternion(q), (phi, theta, psi), atol=1e-9)
        r = rotation_matrix(phi, theta, psi)
        np.testing.assert_allclose(rotation_matrix_from_quaternion(q), r, atol=1e-14)
        assert _same_rotation_quaternions(quaternion_from_rotation_matrix(r), q, atol=1e-13)
        np.testing.assert_allclose(euler_from_rotation_matrix(r), (phi, theta, psi), atol=1e-9)


@pytest.mark.parametrize('angle', [math.pi, -math.pi, math.pi - 1e-9])
def test_quaternion_from_matrix_near_half_turns(angle):
    # Trace near -1: Shepperd's branch selection keeps full precision.
    for axis in (rot_x, rot_y, rot_z):
        r = axis(angle)
        q = quaternion_from_rotation_matrix(r)
        np.testing.assert_allclose(rotation_matrix_from_quaternion(q), r, atol=1e-13)


@pytest.mark.parametrize('theta', [math.pi / 2, -math.pi / 2])
def test_gimbal_lock_euler_recovers_the_same_rotation(theta):
    r = rotation_matrix(0.4, theta, 1.0)
    phi, theta_out, psi = euler_from_rotation_matrix(r)
    assert phi == 0.0
    assert theta_out == pytest.approx(theta, abs=1e-7)
    np.testing.assert_allclose(rotation_matrix(phi, theta_out, psi), r, atol=1e-7)


def test_quaternion_product_composes_rotations():
    e = _random_eulers(2, seed=9)
    q1, q2 = quaternion_from_euler(*e[0]), quaternion_from_euler(*e[1])
    product = quaternion_multiply(q1, q2)
    np.testing.assert_allclose(
        rotation_matrix_from_quaternion(product),
        rotation_matrix_from_quaternion(q1) @ rotation_matrix_from_quaternion(q2),
        atol=1e-14,
    )
    identity = quaternion_multiply(q1, quaternion_conjugate(q1))
    np.testing.assert_allclose(identity, [0, 0, 0, 1], atol=1e-15)


def test_euler_rate_matrix_is_the_papers_w():
    phi, theta = 0.3, -0.7
    w = euler_rate_matrix(phi, theta)
    expected = [
        [1, 0, -math.sin(theta)],
        [0, math.cos(phi), math.cos(theta) * math.sin(phi)],
        [0, -math.sin(phi), math.cos(theta) * math.cos(phi)],
    ]
    np.testing.assert_allclose(w, expected, atol=1e-15)


def test_body_rates_match_numerical_differentiation_of_r():
    # Independent definition: skew(omega_b) = R^T dR/dt.
    eta = np.array([0.4, -0.3, 1.2])
    eta_dot = np.array([0.5, -0.8, 1.7])
    h = 1e-6
    r_dot = (rotation_matrix(*(eta + h * eta_dot)) - rotation_matrix(*(eta - h * eta_dot))) / (
        2 * h
    )
    skew = rotation_matrix(*eta).T @ r_dot
    omega_numeric = np.array([skew[2, 1], skew[0, 2], skew[1, 0]])
    np.testing.assert_allclose(body_rates_from_euler_rates(eta, eta_dot), omega_numeric, atol=1e-8)


def test_euler_rates_invert_body_rates():
    rng = np.random.default_rng(4)
    for eta in _random_eulers(200, seed=5):
        eta_dot = rng.normal(size=3)
        omega = body_rates_from_euler_rates(eta, eta_dot)
        np.testing.assert_allclose(euler_rates_from_body_rates(eta, omega), eta_dot, atol=1e-9)


def test_euler_rates_at_gimbal_lock_raise():
    with pytest.raises(GimbalLockError, match='theta'):
        euler_rates_from_body_rates([0.0, math.pi / 2, 0.0], [0.1, 0.2, 0.3])


@pytest.mark.parametrize(
    'angle,expected',
    [
        (0.0, 0.0),
        (math.pi, math.pi),
        (-math.pi, math.pi),
        (3 * math.pi, math.pi),
        (2 * math.pi + 0.1, 0.1),
        (-2 * math.pi - 0.1, -0.1),
        (4.0, 4.0 - 2 * math.pi),
    ],
)
def test_wrap_angle(angle, expected):
    assert wrap_angle(angle) == pytest.approx(expected, abs=1e-12)


def test_inputs_are_not_modified():
    q = np.array([0.0, 0.0, 2.0, 0.0])
    normalize_quaternion(q)
    np.testing.assert_array_equal(q, [0.0, 0.0, 2.0, 0.0])
    r = rotation_matrix(0.1, 0.2, 0.3)
    before = r.copy()
    euler_from_rotation_matrix(r)
    quaternion_from_rotation_matrix(r)
    np.testing.assert_array_equal(r, before)


@pytest.mark.parametrize(
    'call,match',
    [
        (lambda: normalize_quaternion([0, 0, 0, 0]), 'zero norm'),
        (lambda: normalize_quaternion([0, 0, 1]), r'shape \(4,\)'),
        (lambda: normalize_quaternion([0, 0, math.nan, 1]), 'finite'),
        (lambda: euler_from_rotation_matrix(np.eye(2)), r'shape \(3, 3\)'),
        (lambda: euler_from_rotation_matrix(2 * np.eye(3)), 'not a proper rotation'),
        (
            lambda: quaternion_from_rotation_matrix(np.diag([1.0, 1.0, -1.0])),
            'not a proper rotation',
        ),
        (lambda: body_rates_from_euler_rates([0, 0], [0, 0, 0]), 'eta'),
    ],
)
def test_bad_inputs_raise_geometry_error(call, match):
    with pytest.raises(GeometryError, match=match):
        call()
