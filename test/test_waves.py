# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The pool's sloshing modes: frequencies, the hull's coupling, slopes, ambient waves."""

from __future__ import annotations

import math

import numpy as np
import pytest

from quadfloat_ros.model.errors import WaveError
from quadfloat_ros.model.waves import PoolWaves, WaveSettings, sloshing_modes

# The paper's pool: 1.5 m across, 8 cm of water; the hull's 0.8319 kg.
POOL = WaveSettings(radius_m=0.75, depth_m=0.08, hull_mass_kg=0.8319)
G = 9.81


def test_mode_frequencies_follow_the_dispersion_relation_on_bessel_roots():
    """omega^2 = g k tanh(k h), k = j'_mn / R: roots of J_m' from the tables
    (Abramowitz and Stegun 9.5): j'_11 = 1.8412, j'_21 = 3.0542, j'_01 = j_11 = 3.8317."""
    modes = sloshing_modes(0.75, 0.08, 2, 1)
    roots = {(1, 1): 1.841184, (2, 1): 3.054237, (0, 1): 3.831706}
    assert [(m.m, m.n) for m in modes] == [(1, 1), (2, 1), (0, 1)]
    for mode in modes:
        k = roots[(mode.m, mode.n)] / 0.75
        assert mode.k_rad_m == pytest.approx(k, rel=1e-6)
        assert mode.omega_rad_s == pytest.approx(math.sqrt(G * k * math.tanh(k * 0.08)), rel=1e-6)
    # The slowest: 2.908 s, above the shallow-water 2 pi R / (j'_11 sqrt(g h)) = 2.889 s.
    assert modes[0].period_s == pytest.approx(2.908, abs=0.001)
    assert modes[0].period_s > 2 * math.pi * 0.75 / (1.841184 * math.sqrt(G * 0.08))


def test_a_still_hull_makes_no_waves_and_feels_none():
    waves = PoolWaves(POOL, 0.1, -0.2)
    start = waves.amplitude.copy()
    for _ in range(500):
        waves.step(0.01, 0.1, -0.2)
    np.testing.assert_allclose(waves.amplitude, start, rtol=0, atol=1e-15)
    assert waves.slope(0.1, -0.2) == pytest.approx((0.0, 0.0), abs=1e-15)


def test_shape_gradients_are_the_derivatives_of_the_shapes():
    waves = PoolWaves(POOL)
    for x, y in ((0.3, 0.1), (-0.2, 0.55), (1e-6, 0.0), (0.0, 0.0)):
        h = 1e-6
        fd = np.stack(
            [
                (waves.shape_values(x + h, y) - waves.shape_values(x - h, y)) / (2 * h),
                (waves.shape_values(x, y + h) - waves.shape_values(x, y - h)) / (2 * h),
            ],
            axis=1,
        )
        np.testing.assert_allclose(waves.shape_gradients(x, y), fd, rtol=1e-5, atol=1e-5)


def test_waves_a_moving_hull_leaves_ring_on_and_decay_at_zeta_omega():
    """The hull sails 0.25 m in 5 s (about the paper's y step) and stops: the pool keeps
    sloshing, and each mode's energy decays as exp(-2 zeta omega t)."""
    waves = PoolWaves(POOL)
    dt = 0.01
    for k in range(500):
        waves.step(dt, 0.0, 0.25 * 0.5 * (1 - math.cos(math.pi * k / 500)))
    moving = np.abs(waves.dynamic_amplitudes(0.0, 0.25)).max()
    assert moving > 1e-5  # tenths of a mm: a few mrad of slope near the hull
    slowest = waves.modes[0]
    i = next(j for j, (mo, phase) in enumerate(waves.shapes) if mo is slowest and phase == 1)

    def energy():
        a = waves.dynamic_amplitudes(0.0, 0.25)[i]
        return (slowest.omega_rad_s * a) ** 2 + waves.rate[i] ** 2

    e0 = energy()
    for _ in range(1000):
        waves.step(dt, 0.0, 0.25)
    decay = math.exp(-2 * POOL.damping_ratio * slowest.omega_rad_s * 10.0)
    assert energy() / e0 == pytest.approx(decay, rel=0.05)


def test_ambient_waves_have_the_height_asked_for():
    """Averaged over the pool and over time, the elevation's RMS is ambient_height_m."""
    settings = WaveSettings(0.75, 0.08, 0.8319, damping_ratio=0.0, ambient_height_m=0.002, seed=3)
    waves = PoolWaves(settings)
    grid = [(x, y) for x in np.linspace(-0.7, 0.7, 15) for y in np.linspace(-0.7, 0.7, 15)]
    grid = [(x, y) for x, y in grid if math.hypot(x, y) < 0.75]
    squares = []
    for _ in range(60):
        for _ in range(50):
            waves.step(0.01, 0.0, 0.0)
        squares.extend(waves.elevation(x, y, 0.0, 0.0) ** 2 for x, y in grid)
    assert math.sqrt(np.mean(squares)) == pytest.approx(0.002, rel=0.15)


@pytest.mark.parametrize(
    ('kwargs', 'name'),
    [
        ({'damping_ratio': 1.0}, 'damping_ratio'),
        ({'ambient_height_m': -1.0}, 'ambient_height_m'),
        ({'depth_m': 0.0}, 'depth_m'),
    ],
)
def test_bad_settings_are_refused_by_name(kwargs, name):
    base = {'radius_m': 0.75, 'depth_m': 0.08, 'hull_mass_kg': 0.8319}
    with pytest.raises(WaveError, match=name):
        PoolWaves(WaveSettings(**{**base, **kwargs}))
