# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""System identification: the covariance of the estimates with one noise level per signal.

The fit (:mod:`quadfloat_ros.control.identify`) minimises the plain sum of squares of
the range-normalised residual of every compared signal of every run.  The signals'
noise, relative to their range, differs (from the IMU the residual is 0.020 of the
roll's and pitch's range and 0.048 of the yaw's), so one variance pooled over them
makes the intervals of the parameters the noisier signal determines too narrow and the
others too wide.  Here each signal ``i`` (one run's one signal: a block of rows of the
residual) has its own variance::

    s_i^2 = SSR_i / (N_i - h_i - k_i)

``h_i``, the sum of the leverages (the diagonal of the hat matrix
``J (J^T J)^-1 J^T``) over the block, is the share of the ``p`` fitted parameters that
block used up (they add up to ``p``, the rank of ``J``); ``k_i`` is 1 for a run's
yaw, whose offset (the initial yaw) is fitted in closed form, else 0.  The degrees of freedom
therefore add up to the pooled ``N - p - k``.  The covariance of the estimate actually
computed (the unweighted least squares) is then the sandwich, with ``J_i`` the block's
rows of ``J``::

    cov = (J^T J)^-1 (sum_i s_i^2 J_i^T J_i) (J^T J)^-1

Why a sandwich and not a weighted refit (weights ``1 / s_i``, then
``(J^T W J)^-1``): both are first-order exact for white noise of one level per signal;
the sandwich keeps the estimate (no second fit, no second walk of the delay's profile,
the ground-truth results unchanged) and does not feed noisy weights back into the
estimate.  The weighted fit would be more efficient only where signals of different
noise share a parameter; on the sensor PRBS runs each parameter is set by one signal
(D_K, GM_T by roll, D_M, GM_L by pitch, D_N by yaw) and the weighted covariance at the
same point gives the sandwich's half-widths to three digits (``docs/identification.md``).
The correlation rule of :func:`~quadfloat_ros.control.identify.identify` stays on the
design, ``(J^T J)^-1``.  With a single signal the sandwich is ``s^2 (J^T J)^-1``.
This module does not import rclpy.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
import itertools

import numpy as np

from quadfloat_ros.control.identify_result import FloatArray


@dataclass(frozen=True)
class NoiseEstimate:
    """Per-signal residual variances and the covariance they give.

    :ivar cov: covariance of the fitted parameters (as ``J``'s columns: ln p).
    :ivar sigma: residual std of each block (normalised units: fraction of its range).
    :ivar dof: degrees of freedom of each block, ``N_i - h_i - k_i``.
    :ivar pooled_sigma: ``sqrt(SSR / (N - p - k))``, the one-variance estimate.
    """

    cov: FloatArray
    sigma: FloatArray
    dof: FloatArray
    pooled_sigma: float


def per_signal_covariance(
    jac: FloatArray, r: FloatArray, sizes: Sequence[int], extra: Sequence[int]
) -> NoiseEstimate:
    """The sandwich covariance of the unweighted fit, one variance per block of rows.

    :param jac: ``(N, p)`` Jacobian of the residual at the solution (fitted columns).
    :param r: ``(N,)`` residual at the solution.
    :param sizes: rows per block (signal), in order; they sum to ``N``.
    :param extra: degrees of freedom fitted per block besides the parameters (the yaw
        offset of a run: 1).
    :return: see :class:`NoiseEstimate`.
    """
    n, p = jac.shape
    edges = np.concatenate([[0], np.cumsum(sizes)]).astype(int)
    assert edges[-1] == n == r.size and len(extra) == len(sizes)
    leverage = np.zeros(n)
    if p:
        u, sv, _ = np.linalg.svd(jac, full_matrices=False)
        rank = int(np.sum(sv > sv[0] * max(n, p) * np.finfo(float).eps))
        leverage = np.sum(u[:, :rank] ** 2, axis=1)
    sigma, dof = np.zeros(len(sizes)), np.zeros(len(sizes))
    meat = np.zeros((p, p))
    for b, (lo, hi) in enumerate(itertools.pairwise(edges)):
        dof[b] = max(float(hi - lo - leverage[lo:hi].sum() - extra[b]), 1.0)
        rb = r[lo:hi]
        sigma[b] = np.sqrt(float(rb @ rb) / dof[b])
        jb = jac[lo:hi]
        meat += sigma[b] ** 2 * (jb.T @ jb)
    bread = np.linalg.pinv(jac.T @ jac) if p else np.zeros((0, 0))
    pooled = float(r @ r) / max(n - p - sum(extra), 1)
    return NoiseEstimate(bread @ meat @ bread, sigma, dof, float(np.sqrt(pooled)))
