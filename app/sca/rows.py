"""Self-collision rows of the centralized two-arm IK (thesis Eq. 4.5.1, 4.5.2d), three sources.

Every source turns the arms' state into rows C q̇ <= u over the stacked 14 joint velocities
(arm 0's seven first), which `controllers.velocity_ik.VelocityIK` keeps hard up to a slack:

- ``"learned"`` (A): the learned clearance d̂(features) of `controllers.sca_boundary`, one
  row, through the barrier below. ∇_q d̂ = J_fᵀ ∂d̂/∂f with the feature points' (36, 14)
  Jacobian J_f (the thesis' Σ_k J_{p_k}ᵀ ∂Γ/∂p_k).
- ``"exact"`` (B): the exact pair distances d_i of `app.sca.geometry`, one row through the
  same barrier on their soft minimum d_β = d_min - ln Σ_i exp(-β(d_i - d_min)) / β, whose
  gradient Σ_i w_i nᵢᵀ(J_b - J_a) (w the softmax weights) blends the witness-point
  Jacobians of the pairs near the minimum. It isolates the learning error of A. Deviation
  (ours, measured): a row on the hard minimum alone switches between pairs that are nearly
  as close, each step pushing one apart while the other closes, and 4 of 20 crossing runs
  penetrated (-2.3 mm); the soft minimum is smooth, as the thesis' Γ is, and never larger
  than d_min (by at most ln(k)/β for k tied pairs).
- ``"pairs"`` (C): mink-style rows, one per close geom pair (mink's
  `CollisionAvoidanceLimit`): -nᵀ(J_b - J_a) q̇ <= gain (d - d_min) / dt for the pairs within
  ``d_min + detection`` of each other, the closest first, at most ``max_rows``.
- ``"off"``: no row.

The barrier (A and B). We map a clearance d (m) to Γ = 1 + d / d_safe. Then Γ = 1 at contact
(the thesis' boundary, Eq. 4.5.1) and Γ = 2 at d = d_safe. The row of (4.5.2d),
-∇Γᵀ q̇ <= λ log(Γ - 1), reads ḋ >= -λ d_safe log(d / d_safe): it allows the arms to approach
while d > d_safe, ever slower, forbids it at d = d_safe and pushes them apart below. Its
invariant level is therefore Γ = 2, not 1 (SPEC), and the scaling puts that level at the
clearance we mean to keep, d_safe, with the contact Γ = 1 a safety margin d_safe below it.
λ and the clamp are the authors' (λ = 10; for Γ < 1.2 the right-hand side is λ log 0.2,
the thesis' "large negative number", so that it stays finite inside the boundary).

Gradient (deviation from the authors, who normalised ∇Γ per arm): we keep the true
gradient. With it the row is a bound on the clearance rate in m/s, the same quantity for A,
B and C; normalising per arm would turn it into a rate in rad/s along an arbitrary unit
direction of each arm, and would magnify the learned gradient where the clearance saturates
(beyond the model's clip ∂d̂/∂q ≈ 0 and the row is rightly void).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Literal, NamedTuple

import mujoco
import numpy as np

from app.sca.features import SCAFeatures
from app.sca.geometry import ArmArmGeometry, PairDistances
from app.sim.robot import Arm
from controllers.sca_boundary import SCABoundary
from controllers.timing import CONTROL_PERIOD
from controllers.velocity_ik import LinearInequalities

CollisionSource = Literal["off", "learned", "exact", "pairs"]
COLLISION_SOURCES: tuple[CollisionSource, ...] = ("off", "learned", "exact", "pairs")

CLEARANCE_KEPT = 0.05
"""d_safe (m), the clearance all three sources keep (ours): above the learned clearance's
held-out error (2.7 cm mean below 15 cm for the shipped model, see its provenance), and
small against the arms' 0.06-0.075 m link radii. The learned clearance is conservative by
its own margin on top (`controllers.sca_boundary`), so source A keeps the arms further."""


@dataclasses.dataclass(frozen=True)
class BarrierParams:
    """The barrier -∇Γᵀ q̇ <= λ log(Γ - 1) with Γ = 1 + d / d_safe (sources A and B)."""

    safe_distance: float = CLEARANCE_KEPT
    gain: float = 10.0
    """λ, the authors' value (later 5)."""
    clamp_gamma: float = 1.2
    """Below this Γ the right-hand side stays at λ log(clamp_gamma - 1) (the authors')."""

    def __post_init__(self) -> None:
        if not (self.safe_distance > 0 and self.gain > 0 and 1.0 < self.clamp_gamma < 2.0):
            raise ValueError("barrier needs d_safe > 0, λ > 0 and 1 < clamp Γ < 2")

    def gamma(self, clearance: float) -> float:
        return 1.0 + clearance / self.safe_distance

    def right_hand_side(self, gamma: float) -> float:
        """λ log(Γ - 1), clamped below ``clamp_gamma``."""
        return self.gain * math.log(max(gamma, self.clamp_gamma) - 1.0)


SOFT_MINIMUM_SHARPNESS = 200.0
"""β (1/m) of source B's soft minimum (ours): two tied pairs read 3.5 mm closer than they
are, small against the 5 cm kept; pairs more than ln(1000)/β = 3.5 cm beyond the minimum
weigh under 1e-3 and are left out."""
SOFT_MINIMUM_CUTOFF = math.log(1000.0) / SOFT_MINIMUM_SHARPNESS


@dataclasses.dataclass(frozen=True)
class PairRowParams:
    """mink's collision rows (source C): its gain; d_min and the cap are ours."""

    gain: float = 0.85
    """mink's default `CollisionAvoidanceLimit` gain."""
    minimum_distance: float = CLEARANCE_KEPT
    """d_min: the same clearance as the barrier keeps, so the sources are compared alike."""
    detection_distance: float = 0.1
    """Rows are built for pairs closer than d_min + this (ours: 0.1 m is 50 control periods
    at 1 m/s of closing speed, so a pair is in the QP well before its row binds)."""
    max_rows: int = 8
    """(ours) proxsuite's dense solve grows with rows (~170 µs with 8, guide)."""
    dt: float = CONTROL_PERIOD

    def __post_init__(self) -> None:
        if not (0 < self.gain <= 1 and self.minimum_distance >= 0 and self.detection_distance > 0):
            raise ValueError("pair rows need 0 < gain <= 1, d_min >= 0, detection > 0")
        if self.max_rows < 1 or self.dt <= 0:
            raise ValueError("pair rows need max_rows >= 1 and dt > 0")


class CollisionRows(NamedTuple):
    """The rows of one control step and what they were built from."""

    inequalities: LinearInequalities | None
    """C (m, 14) and u (m,), or None for the source ``off``."""
    clearance: float
    """The source's clearance (m): d̂ (A), the exact minimum (B, C); nan for ``off``."""
    gamma: float
    """Γ = 1 + d / d_safe of the d the row uses: d̂ (A), the soft minimum (B), the exact
    minimum (C); nan for ``off``."""
    closest: PairDistances | None = None
    """The pair realising the exact minimum (`ArmArmGeometry.closest`) where the source
    measured it (B), else None."""


class CollisionRowBuilder:
    """Builds one source's rows from the simulation state (kinematics and comPos computed)."""

    def __init__(
        self,
        model: mujoco.MjModel,
        arms: Sequence[Arm],
        source: CollisionSource,
        geometry: ArmArmGeometry | None = None,
        boundary: SCABoundary | None = None,
        barrier: BarrierParams | None = None,
        pair_params: PairRowParams | None = None,
    ) -> None:
        """``boundary`` is needed for ``learned``; ``geometry`` (exact and pairs) is built from
        the model when not given."""
        if source not in COLLISION_SOURCES:
            raise ValueError(
                f"unknown collision source {source!r}; choose one of {COLLISION_SOURCES}"
            )
        if len(arms) != 2:
            raise ValueError(f"the centralized IK couples two arms, got {len(arms)}")
        if source == "learned" and boundary is None:
            raise ValueError("the learned source needs a boundary (controllers.sca_boundary)")
        self.model = model
        self.arms = list(arms)
        self.source = source
        self.barrier = barrier or BarrierParams()
        self.pair_params = pair_params or PairRowParams()
        self.boundary = boundary
        self.features = SCAFeatures(self.arms) if source == "learned" else None
        self.geometry = geometry
        if self.geometry is None and source in ("exact", "pairs"):
            self.geometry = ArmArmGeometry(model, self.arms)

    @property
    def max_rows(self) -> int:
        """Rows the QP must be declared with for this source."""
        return {"off": 0, "learned": 1, "exact": 1, "pairs": self.pair_params.max_rows}[self.source]

    def build(self, data: mujoco.MjData) -> CollisionRows:
        if self.source == "off":
            return CollisionRows(None, math.nan, math.nan)
        if self.source == "learned":
            clearance, gradient = self.learned_clearance(data)
            return self._barrier_row(clearance, gradient)
        if self.source == "exact":
            closest, soft, gradient = self.soft_minimum(data)
            return self._barrier_row(soft, gradient)._replace(
                clearance=float(closest.distance[0]), closest=closest
            )
        return self._pair_rows(data)

    def soft_minimum(self, data: mujoco.MjData) -> tuple[PairDistances, float, np.ndarray]:
        """The pair realising the exact minimum distance, source B's soft minimum d_β and
        ∇_q d_β (14,)."""
        closest = self.geometry.closest(data)
        minimum = float(closest.distance[0])
        within = minimum + SOFT_MINIMUM_CUTOFF
        pairs = self.geometry.distances(data, exact_within=within)
        near = np.flatnonzero(pairs.exact & (pairs.distance < within))
        subset = PairDistances(*(field[near] for field in pairs))
        if not near.size:  # (the minimum's pair is always near; this only guards rounding)
            subset = closest
        weights = np.exp(-SOFT_MINIMUM_SHARPNESS * (subset.distance - minimum))
        total = float(weights.sum())
        soft = minimum - math.log(total) / SOFT_MINIMUM_SHARPNESS
        gradient = (weights / total) @ self.geometry.distance_jacobian(data, subset)
        return closest, soft, gradient

    def learned_clearance(self, data: mujoco.MjData) -> tuple[float, np.ndarray]:
        """d̂ and ∇_q d̂ (14,) from the feature points (Eq. 4.5.2d's ∇Γ up to 1/d_safe)."""
        features, jacobian = self.features()
        value, gradient = self.boundary.value_and_gradient(features)
        return float(value), jacobian.T @ gradient

    def _barrier_row(self, clearance: float, gradient: np.ndarray) -> CollisionRows:
        barrier = self.barrier
        gamma = barrier.gamma(clearance)
        row = -(gradient / barrier.safe_distance)[None, :]
        rhs = np.array([barrier.right_hand_side(gamma)])
        return CollisionRows(LinearInequalities(row, rhs), clearance, gamma)

    def _pair_rows(self, data: mujoco.MjData) -> CollisionRows:
        p = self.pair_params
        pairs = self.geometry.distances(
            data, exact_within=p.minimum_distance + p.detection_distance
        )
        close = np.flatnonzero(pairs.distance < p.minimum_distance + p.detection_distance)
        close = close[np.argsort(pairs.distance[close])][: p.max_rows]
        subset = PairDistances(*(field[close] for field in pairs))
        C = -self.geometry.distance_jacobian(data, subset)
        u = p.gain * np.maximum(subset.distance - p.minimum_distance, 0.0) / p.dt
        clearance = float(np.min(pairs.distance))  # exact wherever below the detection range
        return CollisionRows(LinearInequalities(C, u), clearance, self.barrier.gamma(clearance))
