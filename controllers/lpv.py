"""Linear parameter-varying (LPV) dynamical systems with GMM scheduling (thesis §3.3-3.4).

A first-order LPV system moves a state ξ ∈ R^D towards the origin by

    ξ̇ = Σ_k θ^k(ξ) A^k ξ                                        (3.4.2 with b^k = 0)

and a second-order one by

    ξ̈ = Σ_k θ^k(ξ, ξ̇) (A_1^k ξ + A_2^k ξ̇)                      (3.3.1, 3.4.7)

whose companion matrices are Ā^k = [[0, I], [A_1^k, A_2^k]] (3.4.5). The scheduling
parameters θ^k are the posterior probabilities of the components of a Gaussian mixture
(3.4.3, 3.4.6): θ^k ≥ 0 and Σθ^k = 1 by construction. They are computed from log
densities with a log-sum-exp, so they stay finite and normalised far from every Gaussian
(where the component with the smallest Mahalanobis distance takes over).

Stability is certified by one symmetric matrix P ≻ 0 with Ā^kᵀP + PĀ^k ≺ 0 for every k
(3.4.9, 3.4.11): V(z) = zᵀPz then decreases along every trajectory, whatever θ does.
`certificate()` measures both conditions; the learners only return certified models.

Damping. A second-order model may also be required to be well damped: every frozen
Ā(θ) = Σθ^kĀ^k has its eigenvalues in the conic sector |Im λ| < tan φ · (-Re λ), i.e. a
damping ratio above ζ = cos φ. With the same P this is the LMI of Chilali & Gahinet (1996)

    [[sin φ (ĀᵀP + PĀ), cos φ (ĀᵀP - PĀ)], [cos φ (PĀ - ĀᵀP), sin φ (ĀᵀP + PĀ)]] ≺ 0,

affine in Ā for a fixed P, so it holds for every convex combination of modes once it
holds for each mode (`damping_lmi`, `min_damping_certified`).
"""

from __future__ import annotations

import abc
import dataclasses
import functools
import json
import os
from collections.abc import Mapping
from typing import Any, ClassVar, NamedTuple

import numpy as np
import scipy.linalg

_LOG_2PI = float(np.log(2.0 * np.pi))


def _as_batch(values: np.ndarray, dim: int, name: str) -> tuple[np.ndarray, bool]:
    """(N, dim) view of one state or a batch, and whether the input was a single state."""
    array = np.asarray(values, dtype=float)
    single = array.ndim == 1
    batch = array[None, :] if single else array
    if batch.ndim != 2 or batch.shape[1] != dim:
        raise ValueError(f"{name} must have shape ({dim},) or (N, {dim}), got {array.shape}")
    return batch, single


@dataclasses.dataclass(frozen=True)
class GMMScheduling:
    """Scheduling functions θ^k(z) = π^k N(z | μ^k, Σ^k) / Σ_i π^i N(z | μ^i, Σ^i).

    ``z`` is ξ for a first-order system and [ξ, ξ̇] for a second-order one.
    """

    priors: np.ndarray  # (K,)
    means: np.ndarray  # (K, n)
    covariances: np.ndarray  # (K, n, n)
    _whitening: np.ndarray = dataclasses.field(init=False, repr=False, compare=False)
    _whitening_t: np.ndarray = dataclasses.field(init=False, repr=False, compare=False)
    _log_norm: np.ndarray = dataclasses.field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        priors = np.asarray(self.priors, dtype=float)
        means = np.asarray(self.means, dtype=float)
        covariances = np.asarray(self.covariances, dtype=float)
        if priors.ndim != 1 or means.ndim != 2 or covariances.ndim != 3:
            raise ValueError("priors, means and covariances must be (K,), (K, n), (K, n, n)")
        k, n = means.shape
        if priors.shape[0] != k or covariances.shape != (k, n, n) or k == 0:
            raise ValueError(f"inconsistent GMM shapes {priors.shape}, {means.shape}, ...")
        if not all(np.all(np.isfinite(a)) for a in (priors, means, covariances)):
            raise ValueError("GMM parameters must be finite")
        if np.any(priors <= 0) or abs(priors.sum() - 1.0) > 1e-6:
            raise ValueError("GMM priors must be positive and sum to one")
        try:
            cholesky = np.linalg.cholesky(covariances)
        except np.linalg.LinAlgError as error:
            raise ValueError("every GMM covariance must be positive definite") from error
        log_det_half = np.log(np.diagonal(cholesky, axis1=1, axis2=2)).sum(axis=1)
        for name, value in (("priors", priors), ("means", means), ("covariances", covariances)):
            object.__setattr__(self, name, value)
        object.__setattr__(self, "_whitening", np.linalg.inv(cholesky))
        object.__setattr__(self, "_whitening_t", np.transpose(self._whitening, (0, 2, 1)).copy())
        object.__setattr__(self, "_log_norm", np.log(priors) - log_det_half - 0.5 * n * _LOG_2PI)

    @property
    def n_components(self) -> int:
        return int(self.priors.shape[0])

    @property
    def dim(self) -> int:
        return int(self.means.shape[1])

    @property
    def whitened(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(μ^k, W^kᵀ, c^k) with log(π^k N(z | μ^k, Σ^k)) = c^k - |(z - μ^k) W^kᵀ|²/2,
        W^k = L^k⁻¹ for Σ^k = L^k L^kᵀ: the form `log_weighted_densities` evaluates, for
        the compiled kernels (`controllers.softness_kernel`)."""
        return self.means, self._whitening_t, self._log_norm

    def log_weighted_densities(self, z: np.ndarray) -> np.ndarray:
        """log(π^k N(z | μ^k, Σ^k)) for a batch z of shape (N, n): shape (N, K)."""
        # (K, N, n): every point whitened by every component, one batched matmul.
        white = (z[None, :, :] - self.means[:, None, :]) @ self._whitening_t
        return self._log_norm - 0.5 * (white * white).sum(axis=-1).T

    def weights(self, z: np.ndarray) -> np.ndarray:
        """θ(z): shape (K,) for one state, (N, K) for a batch; rows sum to one."""
        if isinstance(z, np.ndarray) and z.shape == (self.dim,):  # one state: the 500 Hz path
            batch, single = z[None], True
        else:
            batch, single = _as_batch(z, self.dim, "z")
        if self.n_components == 1:
            theta = np.ones((batch.shape[0], 1))
        else:
            log_p = self.log_weighted_densities(batch)
            log_p -= log_p.max(axis=1, keepdims=True)
            theta = np.exp(log_p)
            theta /= theta.sum(axis=1, keepdims=True)
        return theta[0] if single else theta


class StabilityCertificate(NamedTuple):
    """The two conditions of Eq. 3.4.9 / 3.4.11, measured."""

    max_lyapunov_eigenvalue: float  # max_k λ_max(Ā^kᵀP + PĀ^k): must be < 0
    min_p_eigenvalue: float  # λ_min(P): must be > 0
    symmetric: bool

    @property
    def certified(self) -> bool:
        return self.max_lyapunov_eigenvalue < 0.0 and self.min_p_eigenvalue > 0.0 and self.symmetric


def certify(companions: np.ndarray, lyapunov: np.ndarray) -> StabilityCertificate:
    """Measure Ā^kᵀP + PĀ^k ≺ 0 for all k and P ≻ 0 (with P = Pᵀ)."""
    lyapunov = np.asarray(lyapunov, dtype=float)
    symmetric = bool(
        np.allclose(lyapunov, lyapunov.T, rtol=0.0, atol=1e-12 * np.abs(lyapunov).max())
    )
    sym_p = 0.5 * (lyapunov + lyapunov.T)
    derivative = np.transpose(companions, (0, 2, 1)) @ sym_p + sym_p @ companions
    max_eig = max(float(np.linalg.eigvalsh(0.5 * (d + d.T))[-1]) for d in derivative)
    return StabilityCertificate(max_eig, float(np.linalg.eigvalsh(sym_p)[0]), symmetric)


def damping_lmi(companion: np.ndarray, lyapunov: np.ndarray, min_damping: float) -> np.ndarray:
    """The conic-sector matrix above for one mode; ≺ 0 ⇔ poles damped by more than ζ."""
    if not 0.0 < min_damping < 1.0:
        raise ValueError(f"the damping ratio must lie in (0, 1), got {min_damping}")
    phi = np.arccos(min_damping)
    at_p = companion.T @ lyapunov
    sym, skew = at_p + at_p.T, at_p - at_p.T  # ĀᵀP + PĀ and ĀᵀP - PĀ (P symmetric)
    s, c = np.sin(phi), np.cos(phi)
    return np.block([[s * sym, c * skew], [-c * skew, s * sym]])


def min_damping_certified(companions: np.ndarray, lyapunov: np.ndarray, min_damping: float) -> bool:
    """Whether every mode, and so every frozen Ā(θ), is damped by more than ζ (with P)."""
    p = 0.5 * (lyapunov + lyapunov.T)
    return all(np.linalg.eigvalsh(damping_lmi(a, p, min_damping))[-1] < 0.0 for a in companions)


def _check_modes(matrices: np.ndarray, k: int, dim: int, name: str) -> np.ndarray:
    array = np.asarray(matrices, dtype=float)
    if array.shape != (k, dim, dim):
        raise ValueError(f"{name} must have shape ({k}, {dim}, {dim}), got {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name} must be finite")
    return array


@dataclasses.dataclass(frozen=True)
class _LPVBase(abc.ABC):
    scheduling: GMMScheduling
    P: np.ndarray
    provenance: Mapping[str, Any]

    order: ClassVar[int]

    @property
    def n_components(self) -> int:
        return self.scheduling.n_components

    @abc.abstractmethod
    def companions(self) -> np.ndarray:
        """The matrices Ā^k whose common Lyapunov matrix is P, shape (K, n, n)."""

    def certificate(self) -> StabilityCertificate:
        return certify(self.companions(), self.P)

    @abc.abstractmethod
    def _arrays(self) -> dict[str, np.ndarray]:
        """The mode matrices to save, by name."""

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the model to ``path`` (.npz) with its provenance as JSON."""
        np.savez(
            path,
            order=np.array(self.order),
            priors=self.scheduling.priors,
            means=self.scheduling.means,
            covariances=self.scheduling.covariances,
            P=self.P,
            provenance=np.array(json.dumps(dict(self.provenance), sort_keys=True)),
            **self._arrays(),
        )


@dataclasses.dataclass(frozen=True)
class FirstOrderLPV(_LPVBase):
    """ξ̇ = Σ_k θ^k(ξ) A^k ξ (Eq. 3.4.2 with b^k = 0)."""

    A: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((0, 0, 0)))
    order: ClassVar[int] = 1

    def __post_init__(self) -> None:
        dim = self.scheduling.dim
        object.__setattr__(self, "A", _check_modes(self.A, self.n_components, dim, "A"))
        object.__setattr__(self, "P", _check_modes(self.P[None], 1, dim, "P")[0])

    @property
    def dim(self) -> int:
        return self.scheduling.dim

    def companions(self) -> np.ndarray:
        return self.A

    def velocity(self, x: np.ndarray) -> np.ndarray:
        """ξ̇ for one state (D,) or a batch (N, D)."""
        batch, single = _as_batch(x, self.dim, "x")
        theta = self.scheduling.weights(batch)
        xd = np.einsum("nk,kij,nj->ni", theta, self.A, batch)
        return xd[0] if single else xd

    def rollout(self, x0: np.ndarray, dt: float, n_steps: int) -> np.ndarray:
        """Integrate from x0 (D,) or a batch (B, D) with classical Runge-Kutta.

        Returns positions of shape (n_steps + 1, D) or (n_steps + 1, B, D).
        """
        return _rk4(self.velocity, np.asarray(x0, dtype=float), dt, n_steps)

    def _arrays(self) -> dict[str, np.ndarray]:
        return {"A": self.A}


@dataclasses.dataclass(frozen=True)
class SecondOrderLPV(_LPVBase):
    """ξ̈ = Σ_k θ^k(ξ, ξ̇)(A_1^k ξ + A_2^k ξ̇) (Eq. 3.4.7); P is 2D × 2D."""

    A1: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((0, 0, 0)))
    A2: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((0, 0, 0)))
    order: ClassVar[int] = 2

    def __post_init__(self) -> None:
        if self.scheduling.dim % 2:
            raise ValueError("a second-order scheduling GMM lives on [ξ, ξ̇]: even dimension")
        dim, k = self.scheduling.dim // 2, self.n_components
        object.__setattr__(self, "A1", _check_modes(self.A1, k, dim, "A1"))
        object.__setattr__(self, "A2", _check_modes(self.A2, k, dim, "A2"))
        object.__setattr__(self, "P", _check_modes(self.P[None], 1, 2 * dim, "P")[0])

    @property
    def dim(self) -> int:
        return self.scheduling.dim // 2

    def companions(self) -> np.ndarray:
        """Ā^k = [[0, I], [A_1^k, A_2^k]] (Eq. 3.4.5), shape (K, 2D, 2D)."""
        k, d = self.n_components, self.dim
        out = np.zeros((k, 2 * d, 2 * d))
        out[:, :d, d:] = np.eye(d)
        out[:, d:, :d] = self.A1
        out[:, d:, d:] = self.A2
        return out

    def scheduled_matrices(self, x: np.ndarray, xd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """A_1(θ) = Σθ^k A_1^k and A_2(θ) = Σθ^k A_2^k at one state (Eq. 3.3.3)."""
        d = self.dim
        mixed = self.scheduling.weights(np.concatenate([x, xd])) @ self.stacked_modes
        return mixed[: d * d].reshape(d, d), mixed[d * d :].reshape(d, d)

    @functools.cached_property
    def stacked_modes(self) -> np.ndarray:
        """[vec A_1^k, vec A_2^k] per component, shape (K, 2D²): one product mixes both."""
        k = self.n_components
        return np.hstack([self.A1.reshape(k, -1), self.A2.reshape(k, -1)])

    def acceleration(self, x: np.ndarray, xd: np.ndarray) -> np.ndarray:
        """ξ̈ for one state (D,), (D,) or a batch (N, D), (N, D)."""
        xb, single = _as_batch(x, self.dim, "x")
        vb, _ = _as_batch(xd, self.dim, "xd")
        if xb.shape != vb.shape:
            raise ValueError(f"x and xd must have the same shape, got {xb.shape} and {vb.shape}")
        theta = self.scheduling.weights(np.hstack([xb, vb]))
        acc = np.einsum("nk,kij,nj->ni", theta, self.A1, xb) + np.einsum(
            "nk,kij,nj->ni", theta, self.A2, vb
        )
        return acc[0] if single else acc

    def rollout(
        self, x0: np.ndarray, xd0: np.ndarray, dt: float, n_steps: int
    ) -> tuple[np.ndarray, np.ndarray]:
        """Integrate from (x0, xd0), each (D,) or (B, D), with classical Runge-Kutta.

        Returns positions and velocities of shape (n_steps + 1, [B,] D).
        """
        d = self.dim

        def flow(z: np.ndarray) -> np.ndarray:
            return np.concatenate([z[..., d:], self.acceleration(z[..., :d], z[..., d:])], axis=-1)

        z0 = np.concatenate([np.asarray(x0, dtype=float), np.asarray(xd0, dtype=float)], axis=-1)
        states = _rk4(flow, z0, dt, n_steps)
        return states[..., :d], states[..., d:]

    def _arrays(self) -> dict[str, np.ndarray]:
        return {"A1": self.A1, "A2": self.A2}


LPVSystem = FirstOrderLPV | SecondOrderLPV


def _rk4(flow, z0: np.ndarray, dt: float, n_steps: int) -> np.ndarray:
    if not (dt > 0 and np.isfinite(dt)) or n_steps < 0:
        raise ValueError("dt must be positive and finite, n_steps non-negative")
    out = np.empty((n_steps + 1, *z0.shape))
    out[0] = z = z0
    for i in range(n_steps):
        k1 = flow(z)
        k2 = flow(z + 0.5 * dt * k1)
        k3 = flow(z + 0.5 * dt * k2)
        k4 = flow(z + dt * k3)
        out[i + 1] = z = z + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return out


def _single_mode_scheduling(dim: int) -> GMMScheduling:
    return GMMScheduling(np.ones(1), np.zeros((1, dim)), np.eye(dim)[None])


def linear(
    A: np.ndarray | None = None,
    *,
    A1: np.ndarray | None = None,
    A2: np.ndarray | None = None,
    P: np.ndarray | None = None,
    provenance: Mapping[str, Any] | None = None,
) -> LPVSystem:
    """A hand-set one-mode system: ξ̇ = Aξ, or ξ̈ = A1 ξ + A2 ξ̇ (e.g. Eq. 3.3.10).

    Without ``P`` the Lyapunov matrix solves Āᵀ P + P Ā = -I, which exists (and is
    positive definite) exactly when Ā is Hurwitz; an unstable system is refused.
    """
    first = A is not None
    if first == (A1 is not None or A2 is not None) or (not first and (A1 is None or A2 is None)):
        raise ValueError("give either A (first order) or both A1 and A2 (second order)")
    meta = dict(provenance or {"source": "linear"})
    if first:
        a = np.atleast_2d(np.asarray(A, dtype=float))
        companion = a
    else:
        a1, a2 = (np.atleast_2d(np.asarray(m, dtype=float)) for m in (A1, A2))
        d = a1.shape[0]
        companion = np.block([[np.zeros((d, d)), np.eye(d)], [a1, a2]])
    if not np.all(np.isfinite(companion)):
        raise ValueError("system matrices must be finite")
    if np.max(np.linalg.eigvals(companion).real) >= 0:
        raise ValueError("the system matrix is not Hurwitz: the origin would not be stable")
    if P is None:
        P = scipy.linalg.solve_continuous_lyapunov(companion.T, -np.eye(companion.shape[0]))
        P = 0.5 * (P + P.T)
    if first:
        return FirstOrderLPV(_single_mode_scheduling(a.shape[0]), np.asarray(P), meta, A=a[None])
    return SecondOrderLPV(
        _single_mode_scheduling(2 * a1.shape[0]), np.asarray(P), meta, A1=a1[None], A2=a2[None]
    )


def load(path: str | os.PathLike[str]) -> LPVSystem:
    """Read a model written by ``save``: first or second order, with its provenance."""
    with np.load(path, allow_pickle=False) as data:
        scheduling = GMMScheduling(data["priors"], data["means"], data["covariances"])
        provenance = json.loads(str(data["provenance"]))
        order = int(data["order"])
        if order == 1:
            return FirstOrderLPV(scheduling, data["P"], provenance, A=data["A"])
        if order == 2:
            return SecondOrderLPV(scheduling, data["P"], provenance, A1=data["A1"], A2=data["A2"])
    raise ValueError(f"{path}: unknown LPV order {order}")
