"""A Gaussian mixture's log densities compiled with numba (issue 25): the workspace test of
Alg-1-8 (thesis Eq. 3.2.1, `controllers.workspace.WorkspaceModel.contains`, also inside the
compiled softness step) and the LPV scheduling of Eq. 3.4.6 inside the compiled softness step
(`controllers.softness_kernel`), which the two-arm coordination's kernel uses too
(`scheduled_matrices`).

The same arithmetic as `GMMScheduling.log_weighted_densities` on its whitened form
(`GMMScheduling.whitened`): log(π^k N(z | μ^k, Σ^k)) = c^k - |(z - μ^k) W^kᵀ|²/2, one point at
a time, sums in index order where numpy calls a batched matmul, so only the last bits
differ. The numpy path stays the default and the reference; the tests compare the two.

numba caches each compiled function beside its source and does not notice when a function
it calls from another module changes: delete ``controllers/__pycache__/*.nb[ci]`` after
editing this module.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable

import numpy as np

from controllers.box_ik_kernel import jit


def log_weighted_densities(z, means, whitening_t, log_norm, out):
    """Writes log(π^k N(z | μ^k, Σ^k)) of one point z (n,) into out (K,)."""
    k_count, n = means.shape
    for k in range(k_count):
        distance = 0.0
        for j in range(n):
            white = 0.0
            for i in range(n):
                white += (z[i] - means[k, i]) * whitening_t[k, i, j]
            distance += white * white
        out[k] = log_norm[k] - 0.5 * distance


def point_inside(z, means, whitening_t, log_norm, log_threshold):
    """Σ_k π^k N(z | μ^k, Σ^k) >= δ for one point z (n,), as `WorkspaceModel.contains`: the
    ratio to δ summed without the log (NaN compares False)."""
    log_p = np.empty(means.shape[0])
    log_weighted_densities(z, means, whitening_t, log_norm, log_p)
    ratio = 0.0
    for k in range(log_p.shape[0]):
        ratio += math.exp(log_p[k] - log_threshold)
    return ratio >= 1.0


def scheduled_matrices(means, whitening_t, log_norm, stacked, kappa, xi, xi_dot):
    """The LPV system's A_1(θ), A_2(θ) at [ξ, ξ̇/κ] (Eq. 3.4.7, θ the posteriors of Eq. 3.4.6
    over the modes ``stacked``, `SecondOrderLPV.stacked_modes`), times κ² and κ: the
    matrices of `SoftCatchingDS.matrices`."""
    k_count, n = means.shape
    dim = xi.shape[0]
    z = np.empty(n)
    for i in range(dim):
        z[i], z[dim + i] = xi[i], xi_dot[i] / kappa
    theta = np.empty(k_count)
    log_weighted_densities(z, means, whitening_t, log_norm, theta)
    top = -math.inf
    for k in range(k_count):
        top = max(top, theta[k])
    total = 0.0
    for k in range(k_count):
        theta[k] = math.exp(theta[k] - top)
        total += theta[k]
    a1, a2 = np.zeros((dim, dim)), np.zeros((dim, dim))
    for k in range(k_count):
        weight = theta[k] / total
        for i in range(dim):
            for j in range(dim):
                a1[i, j] += weight * stacked[k, i * dim + j]
                a2[i, j] += weight * stacked[k, dim * dim + i * dim + j]
    if kappa != 1.0:
        for i in range(dim):
            for j in range(dim):
                a1[i, j] *= kappa * kappa
                a2[i, j] *= kappa
    return a1, a2


@functools.cache
def compile_densities() -> None:
    """Rebinds `log_weighted_densities`, `point_inside` and `scheduled_matrices` to their
    compiled selves, for compiled callers here and in other modules' kernels."""
    global log_weighted_densities, point_inside, scheduled_matrices
    log_weighted_densities = jit(log_weighted_densities)
    point_inside = jit(point_inside)
    scheduled_matrices = jit(scheduled_matrices)


@functools.cache
def compiled_contains() -> Callable:
    """`_contains` compiled."""
    compile_densities()
    return jit(_contains)


def contains(
    whitened: tuple[np.ndarray, np.ndarray, np.ndarray], log_threshold: float, points: np.ndarray
) -> np.ndarray:
    """Σ_k π^k N(ξ | μ^k, Σ^k) >= δ for each row of ``points`` (N, n) by one compiled call:
    `WorkspaceModel.contains` with ``kernel="compiled"`` (never True for a non-finite row)."""
    inside = np.empty(points.shape[0], np.bool_)
    means, whitening_t, log_norm = whitened
    compiled_contains()(np.ascontiguousarray(points), means, whitening_t, log_norm,
                        float(log_threshold), inside)  # fmt: skip
    return inside


def _contains(points, means, whitening_t, log_norm, log_threshold, inside):
    """Writes each row's `point_inside` into ``inside``."""
    for r in range(points.shape[0]):
        inside[r] = point_inside(points[r], means, whitening_t, log_norm, log_threshold)
