# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""System identification: the covariance of the estimates with one noise level per signal.

The sandwich ``(J^T J)^-1 (sum_i s_i^2 J_i^T J_i) (J^T J)^-1`` of the unweighted fit, each
signal's variance from its residual and its leverages, and why not a weighted refit:
docs/identification.md, Method.  Ours (numpy); no rclpy.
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
