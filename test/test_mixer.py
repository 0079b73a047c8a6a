# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Mixer: round trips, each saturation case, motor geometry and spin from first principles."""

import dataclasses
import math

import numpy as np
import pytest

from quadfloat_ros.model.mixer import (
    MOTOR_NAMES,
    POLICIES,
    SPIN_DIRECTIONS,
    Mixer,
    MixerError,
    MixResult,
)
from quadfloat_ros.params import load_config


@pytest.fixture(scope='module')
def vehicle():
    return load_config().vehicle


@pytest.fixture(params=POLICIES)
def mixer(request, vehicle):
    return Mixer(vehicle, request.param)


def envelope(vehicle):
    """Largest roll, pitch and yaw torque (two motors at the limit, two at zero)."""
    tmax = vehicle.motor_thrust_max_n
    return (
        2 * tmax * vehicle.arm_lx_m / 2,
        2 * tmax * vehicle.arm_ly_m / 2,
        2 * tmax * vehicle.yaw_torque_per_thrust_m,
    )


def test_roll_and_pitch_rows_are_the_papers_and_the_matrix_is_invertible(vehicle):
    m = Mixer(vehicle)
    a, b, k = vehicle.arm_lx_m / 2, vehicle.arm_ly_m / 2, vehicle.yaw_torque_per_thrust_m
    # eq. motor_total as printed: (-T1 - T3 + T2 + T4) l_x/2 and (T1 + T2 - T3 - T4) l_y/2.
    np.testing.assert_allclose(m.allocation_matrix[1], [-a, a, -a, a])
    np.testing.assert_allclose(m.allocation_matrix[2], [b, b, -b, -b])
    np.testing.assert_allclose(m.allocation_matrix[3], [k, -k, -k, k])
    assert np.linalg.matrix_rank(m.allocation_matrix) == 4
    # The printed yaw row (1, -1, 1, -1) is minus the roll row: rank 3, no inverse.
    printed = m.allocation_matrix.copy()
    printed[3] = [k, -k, k, -k]
    assert np.linalg.matrix_rank(printed) == 3
    with pytest.raises(ValueError):
        m.allocation_matrix[0, 0] = 2.0  # read-only


def test_motor_positions_and_spins_reproduce_the_rows_from_first_principles(vehicle):
    m = Mixer(vehicle)
    positions = m.motor_positions_m()
    # 1 rear-right, 2 rear-left, 3 front-right, 4 front-left (x forward, y left).
    signs = [(np.sign(x), np.sign(y)) for x, y in positions]
    assert signs == [(-1, -1), (-1, 1), (1, -1), (1, 1)]
    k = vehicle.yaw_torque_per_thrust_m
    for i, ((x, y), spin) in enumerate(zip(positions, SPIN_DIRECTIONS)):
        thrusts = np.zeros(4)
        thrusts[i] = 1.0
        torque = np.cross([x, y, 0.0], [0.0, 0.0, 1.0])
        # A propeller turning clockwise seen from above is dragged back counter-clockwise
        # by the air; its motor pushes the body the other way: +z (counter-clockwise).
        reaction = k if spin == 'cw' else -k
        np.testing.assert_allclose(
            m.forward(thrusts), [1.0, torque[0], torque[1], reaction], atol=1e-15
        )
    assert abs(positions[1][1] - positions[0][1]) == pytest.approx(vehicle.arm_lx_m)
    assert abs(positions[2][0] - positions[0][0]) == pytest.approx(vehicle.arm_ly_m)


@pytest.mark.parametrize('axis, raised', [(1, (2, 4)), (2, (1, 2)), (3, (1, 4))])
def test_pure_positive_torques_raise_the_expected_motors(vehicle, axis, raised):
    """Roll lifts the left side (2, 4), pitch puts the nose down (rear 1, 2 push)."""
    m = Mixer(vehicle)
    wrench = [vehicle.hover_thrust_n, 0.0, 0.0, 0.0]
    wrench[axis] = 0.05
    t = m.allocate(wrench).thrusts_n
    hover = vehicle.hover_thrust_n / 4
    for i in range(4):
        if i + 1 in raised:
            assert t[i] > hover
        else:
            assert t[i] < hover
    assert MOTOR_NAMES == ('motor_1', 'motor_2', 'motor_3', 'motor_4')


def test_round_trip_inside_the_envelope(mixer):
    rng = np.random.default_rng(1)
    tmax = mixer.thrust_max_n
    for _ in range(200):
        thrusts = rng.uniform(0.01 * tmax, 0.99 * tmax, 4)
        wrench = mixer.forward(thrusts)
        res = mixer.allocate(wrench)
        np.testing.assert_allclose(res.thrusts_n, thrusts, rtol=0, atol=1e-12)
        np.testing.assert_allclose(res.achieved, wrench, rtol=0, atol=1e-12)
        assert res.saturated == (False, False, False, False)
        assert not res.any_saturated


def test_collective_too_high_keeps_attitude_and_lowers_thrust(vehicle):
    m = Mixer(vehicle, 'prioritise_attitude')
    tmax = vehicle.motor_thrust_max_n
    res = m.allocate([40.0, 0.0, 0.0, 0.0])
    assert res.thrusts_n == (tmax,) * 4
    assert res.achieved[0] == pytest.approx(4 * tmax)
    assert res.saturated == (True, False, False, False)
    # With a roll demand the roll torque is kept and the collective gives way.
    res = m.allocate([30.0, 0.2, -0.1, 0.0])
    assert res.achieved[1:3] == pytest.approx((0.2, -0.1), abs=1e-12)
    assert max(res.thrusts_n) == pytest.approx(tmax)
    assert res.achieved[0] < 30.0
    assert res.saturated == (True, False, False, False)


def test_roll_beyond_the_envelope_is_scaled_with_pitch_and_yaw_dropped(vehicle):
    m = Mixer(vehicle, 'prioritise_attitude')
    roll_max, _, _ = envelope(vehicle)
    res = m.allocate([vehicle.hover_thrust_n, 2.0 * roll_max, 0.5 * roll_max, 0.05])
    # Roll and pitch scaled by one factor: direction kept, the motor range fully used.
    ratio = res.achieved[2] / res.achieved[1]
    assert ratio == pytest.approx(0.25, rel=1e-12)
    assert max(res.thrusts_n) == pytest.approx(vehicle.motor_thrust_max_n)
    assert min(res.thrusts_n) == pytest.approx(0.0, abs=1e-12)
    assert res.achieved[3] == pytest.approx(0.0, abs=1e-12)
    assert res.saturated[1:] == (True, True, True)
    # Pure roll beyond the envelope reaches exactly the envelope.
    res = m.allocate([vehicle.hover_thrust_n, 3.0 * roll_max, 0.0, 0.0])
    assert res.achieved[1] == pytest.approx(roll_max, rel=1e-12)


def test_yaw_is_given_up_before_roll_and_pitch(vehicle):
    m = Mixer(vehicle, 'prioritise_attitude')
    roll_max, _, yaw_max = envelope(vehicle)
    res = m.allocate([vehicle.hover_thrust_n, 0.6 * roll_max, 0.1, 0.9 * yaw_max])
    assert res.achieved[1:3] == pytest.approx((0.6 * roll_max, 0.1), abs=1e-12)
    assert 0.0 < res.achieved[3] < 0.9 * yaw_max
    assert res.saturated[1:] == (False, False, True)
    assert max(res.thrusts_n) == pytest.approx(vehicle.motor_thrust_max_n)
    assert min(res.thrusts_n) == pytest.approx(0.0, abs=1e-12)
    # scale_all instead gives up part of every torque, by one factor.
    s = Mixer(vehicle, 'scale_all').allocate(
        [vehicle.hover_thrust_n, 0.6 * roll_max, 0.1, 0.9 * yaw_max]
    )
    gamma = s.achieved[1] / (0.6 * roll_max)
    assert 0.0 < gamma < 1.0
    assert s.achieved[2:] == pytest.approx((gamma * 0.1, gamma * 0.9 * yaw_max), rel=1e-12)
    assert s.achieved[0] == pytest.approx(vehicle.hover_thrust_n, rel=1e-12)


def test_scale_all_keeps_the_collective_and_scales_the_differential(vehicle):
    m = Mixer(vehicle, 'scale_all')
    roll_max, _, _ = envelope(vehicle)
    # Low thrust: the collective (1 N per motor) leaves room for a small differential.
    res = m.allocate([4.0, roll_max, 0.0, 0.0])
    assert res.achieved[0] == pytest.approx(4.0)
    assert res.achieved[1] == pytest.approx(1.0 * 2 * vehicle.arm_lx_m, rel=1e-12)
    assert min(res.thrusts_n) == pytest.approx(0.0, abs=1e-12)
    # prioritise_attitude raises the collective instead and keeps all of the roll.
    p = Mixer(vehicle).allocate([4.0, roll_max, 0.0, 0.0])
    assert p.achieved[1] == pytest.approx(roll_max)
    assert p.achieved[0] > 4.0


def test_negative_total_thrust_is_treated_as_zero(mixer):
    res = mixer.allocate([-3.0, 0.0, 0.0, 0.0])
    assert res.thrusts_n == (0.0, 0.0, 0.0, 0.0)
    assert res.achieved == pytest.approx((0.0, 0.0, 0.0, 0.0))
    assert res.saturated == (True, False, False, False)
    assert res.requested == (-3.0, 0.0, 0.0, 0.0)


@pytest.mark.parametrize(
    'index, name', list(enumerate(('T_tot', 'tau_phi', 'tau_theta', 'tau_psi')))
)
@pytest.mark.parametrize('bad', [math.nan, math.inf, -math.inf])
def test_non_finite_wrench_raises_naming_the_element(mixer, index, name, bad):
    wrench = [2.0, 0.0, 0.0, 0.0]
    wrench[index] = bad
    with pytest.raises(MixerError, match=rf'wrench\[{index}\] \({name}\) = {bad!r}'):
        mixer.allocate(wrench)
    with pytest.raises(MixerError, match=rf'wrenches\[1, {index}\] \({name}\)'):
        mixer.allocate_batch(np.array([[2.0, 0.0, 0.0, 0.0], wrench]))


@pytest.mark.parametrize(
    'call, match',
    [
        (lambda m: m.allocate([1.0, 2.0, 3.0]), r'wrench has shape \(3,\)'),
        (lambda m: m.allocate('abcd'), 'wrench'),
        (lambda m: m.forward([1.0, 2.0]), r'thrusts has shape \(2,\)'),
        (lambda m: m.forward([1.0, math.nan, 0.0, 0.0]), r'thrusts\[1\] \(motor_2\) = nan'),
        (lambda m: m.allocate_batch(np.zeros(4)), r'wrenches has shape \(4,\)'),
    ],
)
def test_bad_shapes_raise(mixer, call, match):
    with pytest.raises(MixerError, match=match):
        call(mixer)


def test_unknown_policy_is_rejected(vehicle):
    with pytest.raises(MixerError, match="policy = 'greedy'"):
        Mixer(vehicle, 'greedy')
    assert Mixer.from_config(load_config()).policy == load_config().mixer.saturation_policy


def test_randomised_sweep_never_leaves_the_motor_range(mixer):
    rng = np.random.default_rng(12345)
    tmax = mixer.thrust_max_n
    n = 3000
    wrenches = np.column_stack(
        [
            rng.uniform(-10, 50, n),
            rng.normal(0, 1.5, n),
            rng.normal(0, 1.5, n),
            rng.normal(0, 0.3, n),
        ]
    )
    # Some inside the envelope too.
    wrenches[:500] = np.array([mixer.forward(t) for t in rng.uniform(0, tmax, (500, 4))])
    thrusts, achieved, saturated = mixer.allocate_batch(wrenches)
    assert thrusts.min() >= 0.0 and thrusts.max() <= tmax
    np.testing.assert_allclose(achieved, thrusts @ mixer.allocation_matrix.T, atol=1e-12)
    assert not saturated[:500].any()
    assert saturated[500:].any(axis=1).mean() > 0.5
    for i in range(0, n, 37):
        res = mixer.allocate(wrenches[i])
        assert all(0.0 <= t <= tmax for t in res.thrusts_n)
        np.testing.assert_allclose(res.thrusts_n, thrusts[i], rtol=0, atol=1e-12)
        np.testing.assert_allclose(res.achieved, mixer.forward(res.thrusts_n), atol=1e-12)
        assert res.saturated == tuple(saturated[i])


def test_prioritise_attitude_keeps_roll_and_pitch_whenever_they_fit(vehicle):
    """Whenever the roll/pitch differential alone fits the thrust range, it is delivered."""
    m = Mixer(vehicle)
    rng = np.random.default_rng(99)
    a, b = vehicle.arm_lx_m / 2, vehicle.arm_ly_m / 2
    tmax = vehicle.motor_thrust_max_n
    for _ in range(500):
        w = np.array(
            [rng.uniform(-5, 40), rng.normal(0, 0.5), rng.normal(0, 0.5), rng.normal(0, 0.2)]
        )
        spread = 2 * (abs(w[1]) / (4 * a) + abs(w[2]) / (4 * b))
        res = m.allocate(w)
        if spread <= tmax:
            assert res.achieved[1:3] == pytest.approx(tuple(w[1:3]), abs=1e-12)
            assert not res.saturated[1] and not res.saturated[2]


def test_result_is_frozen(vehicle):
    res = Mixer(vehicle).allocate([2.0, 0.0, 0.0, 0.0])
    assert isinstance(res, MixResult)
    with pytest.raises(dataclasses.FrozenInstanceError):
        res.thrusts_n = (0.0,) * 4
