"""A Gaussian mixture's log densities compiled with numba (issue 25): the workspace test of
Alg-1-8 (thesis Eq. 3.2.1, `controllers.workspace.WorkspaceModel.contains`, also inside the
compiled softness step) and the LPV scheduling of Eq. 3.4.6 inside the compiled softness step
(`controllers.softness_kernel`).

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


@functools.cache
def compile_densities() -> None:
    """Rebinds `log_weighted_densities` and `point_inside` to their compiled selves, for
    compiled callers here and in `controllers.softness_kernel`."""
    global log_weighted_densities, point_inside
    log_weighted_densities = jit(log_weighted_densities)
    point_inside = jit(point_inside)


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
