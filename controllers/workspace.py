"""The reachable workspace of an arm as a Gaussian mixture (thesis Eq. 3.2.1).

    p(ξ; θ^W) = Σ_l π_l N(ξ | μ_l, Σ_l)

fitted by EM to end-effector positions of sampled joint configurations. A point is
feasible when its likelihood exceeds δ, the level that 99 % of the training points exceed.
We work with log-likelihoods (log δ), which stay finite far from the arm.
"""

from __future__ import annotations

import dataclasses
import json
import os
from collections.abc import Mapping
from typing import Any

import numpy as np

from controllers import gmm_kernel
from controllers.box_ik_kernel import checked_kernel
from controllers.lpv import GMMScheduling

FEASIBLE_FRACTION = 0.99


def _log_sum_exp(log_terms: np.ndarray) -> np.ndarray:
    """log Σ_k exp(·) over the last axis, stable (numpy: scipy's adds ~50 µs per call)."""
    top = log_terms.max(axis=-1)
    return top + np.log(np.exp(log_terms - top[..., None]).sum(axis=-1))


@dataclasses.dataclass(frozen=True)
class WorkspaceModel:
    """A GMM over reachable positions and its feasibility threshold log δ."""

    gmm: GMMScheduling
    log_threshold: float
    provenance: Mapping[str, Any] = dataclasses.field(default_factory=dict)

    def log_likelihood(self, x: np.ndarray) -> np.ndarray | float:
        """log p(ξ; θ^W) for one point (3,) or a batch (N, 3)."""
        points = np.asarray(x, dtype=float)
        batch = np.atleast_2d(points)
        if batch.shape[1] != self.gmm.dim:
            raise ValueError(f"points must have {self.gmm.dim} coordinates, got {points.shape}")
        values = _log_sum_exp(self.gmm.log_weighted_densities(batch))
        values = np.where(np.all(np.isfinite(batch), axis=1), values, -np.inf)
        return float(values[0]) if points.ndim == 1 else values

    def contains(self, x: np.ndarray, kernel: str = "numpy") -> np.ndarray | bool:
        """δ <= p(ξ; θ^W) (Alg-1-8): True where ξ is a feasible position (never for a
        non-finite one). ``kernel`` "compiled" evaluates it in one numba call
        (`controllers.gmm_kernel`: the same test to rounding)."""
        points = np.asarray(x, dtype=float)
        batch = points[None] if points.ndim == 1 else points
        if batch.ndim != 2 or batch.shape[1] != self.gmm.dim:
            raise ValueError(f"points must have {self.gmm.dim} coordinates, got {points.shape}")
        if checked_kernel(kernel) == "compiled":
            inside = gmm_kernel.contains(self.gmm.whitened, self.log_threshold, batch)
        else:
            # Σ_k π^k N_k / δ >= 1 without the log: the terms are bounded above (by the
            # largest normaliser over δ), so nothing overflows; NaN compares False.
            log_ratio = self.gmm.log_weighted_densities(batch) - self.log_threshold
            inside = np.exp(log_ratio).sum(axis=1) >= 1.0
        return bool(inside[0]) if points.ndim == 1 else inside

    def save(self, path: str | os.PathLike[str]) -> None:
        np.savez(
            path,
            priors=self.gmm.priors,
            means=self.gmm.means,
            covariances=self.gmm.covariances,
            log_threshold=np.array(self.log_threshold),
            provenance=np.array(json.dumps(dict(self.provenance), sort_keys=True)),
        )


@dataclasses.dataclass(frozen=True)
class WorkspaceRegion:
    """The workspace seen from another frame (Alg-1-8 in the intercept frame): a point ξ is
    feasible when ξ + ``origin`` - ``base`` (the frame's origin and the arm's base, world
    coordinates) is. Called on points (N, 3) it answers as `WorkspaceModel.contains`; the
    compiled softness step (`controllers.softness_kernel`) also tests it in its own call."""

    model: WorkspaceModel
    origin: np.ndarray
    base: np.ndarray
    kernel: str = "numpy"

    def __call__(self, points: np.ndarray) -> np.ndarray:
        return self.model.contains((points + self.origin) - self.base, kernel=self.kernel)


def fit_workspace(
    points: np.ndarray,
    n_components: int | None = None,
    seed: int = 0,
    max_components: int = 12,
    provenance: Mapping[str, Any] | None = None,
) -> WorkspaceModel:
    """EM (k-means start, K by BIC if not given) and the 1 % quantile of the likelihood."""
    from controllers.lpv_learning import fit_scheduling  # scikit-learn: only to fit

    points = np.asarray(points, dtype=float)
    if points.ndim != 2 or points.shape[1] != 3 or not np.all(np.isfinite(points)):
        raise ValueError("workspace points must be a finite (N, 3) array")
    if points.shape[0] < 10 * (n_components or max_components):
        raise ValueError(f"{points.shape[0]} points are too few for the workspace GMM")
    gmm = fit_scheduling(points, n_components, seed, max_components)
    scheduling = GMMScheduling(gmm.weights_ / gmm.weights_.sum(), gmm.means_, gmm.covariances_)
    log_p = _log_sum_exp(scheduling.log_weighted_densities(points))
    threshold = float(np.quantile(log_p, 1.0 - FEASIBLE_FRACTION))
    meta = {"n_points": int(points.shape[0]), "n_components": gmm.n_components, "seed": seed}
    return WorkspaceModel(scheduling, threshold, {**meta, **dict(provenance or {})})


def load_workspace(path: str | os.PathLike[str]) -> WorkspaceModel:
    with np.load(path, allow_pickle=False) as data:
        gmm = GMMScheduling(data["priors"], data["means"], data["covariances"])
        return WorkspaceModel(
            gmm, float(data["log_threshold"]), json.loads(str(data["provenance"]))
        )
