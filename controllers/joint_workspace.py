"""The joint reachable workspace of several arms and the feasible intercept point (Eq. 4.3.1-4.3.3).

Each arm j has its reachable-workspace GMM p_j (4.3.1, `controllers.workspace`, learned in
the arm's base frame) with threshold δ_j at 99 % of its training points. Reaching point i
of the object, seen from base j (ʲξ_i^O), is feasible for arm j when p_j > δ_j. The
workspaces are independent, so the joint likelihood of an assignment of reaching points to
arms is the product Π_j p_j(ʲξ_σ(j)^O) (4.3.2), compared with δ = Π_j δ_j (4.3.3).

- Assignment: the permutation σ with the highest joint likelihood (as the authors' code).
- Feasibility of a predicted time T: with ``require_each`` (default) every assigned point is
  inside its arm's model, p_j > δ_j for all j, which implies 4.3.3; without it, 4.3.3 alone
  (Π p_j > δ). The product alone accepts a point outside one arm's reach whenever the other
  arm's likelihood is high enough, which the thesis' text (a point is feasible for arm j when
  p_j > δ_j) does not intend; both are offered so the two readings can be compared.
- Choice: among the feasible predicted times, the one whose reaching points are closest to
  the arms' end-effectors, Σ_j ‖ξ_σ(j)^O(T) - ξ_j^R‖ (4.3.3); once an intercept exists, the
  feasible point closest to the previous one (§4.6.1.3: "chosen in the vicinity of the
  previous one"). The intercept point is the centre ξ^O(T*) = mean of the reaching points.
- Search (ours, issue 25): with ``require_each`` only the times at which every arm has a
  point within its reach (`ArmWorkspace.within_reach`) are evaluated: beyond it p_j < δ_j
  for sure, so no other time can be feasible, and the likelihood of a point does not depend
  on which others are evaluated with it, so the choice is the same, to the bit, as over
  every time (most of a carried object's 15 s path lies out of the arms' reach).
"""

from __future__ import annotations

import dataclasses
import functools
import itertools
import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from controllers.so3 import yaw_matrix
from controllers.workspace import WorkspaceModel

REACH_MARGIN = 1.0
"""Log-likelihood margin of an arm's reach (ours, `ArmWorkspace.within_reach`): beyond it
p_j < δ_j/e, far below δ_j whatever the rounding of a computed log p_j (~1e-12)."""


@dataclasses.dataclass(frozen=True)
class ArmWorkspace:
    """One arm's workspace model placed at its base (position, yaw about z)."""

    model: WorkspaceModel
    base_position: tuple[float, float, float]
    base_yaw: float = 0.0  # rad

    def __post_init__(self) -> None:
        if len(self.base_position) != 3 or not np.all(np.isfinite(self.base_position)):
            raise ValueError("base_position must be three finite numbers (m)")
        if not math.isfinite(self.base_yaw):
            raise ValueError("base_yaw must be finite")

    def to_base(self, points: np.ndarray) -> np.ndarray:
        """ʲξ: world points (..., 3) in this arm's base frame."""
        rotation = yaw_matrix(self.base_yaw)
        # Rᵀ(p - b) for every row p: (p - b)ᵀR.
        return (np.asarray(points, dtype=float) - np.asarray(self.base_position)) @ rotation

    @functools.cached_property
    def _log_peaks(self) -> np.ndarray:
        """log π_k N̄_k, N̄_k = (2π)^(-3/2)|Σ_k|^(-1/2): each weighted component's peak."""
        gmm = self.model.gmm
        return (
            np.log(gmm.priors)
            - 0.5 * np.log(np.linalg.det(gmm.covariances))
            - 0.5 * gmm.dim * math.log(2.0 * math.pi)
        )

    def _limit(self, centres: np.ndarray, spreads: np.ndarray) -> float:
        """The smallest s (bisection, on its safe side) from which the bound
        log Σ_k π_k N̄_k exp(-(s - c_k)²/(2 σ_k²)) lies below log δ_j - REACH_MARGIN; it
        falls as s grows past max_k c_k (c_k, σ_k²: ``centres``, ``spreads``)."""
        level = self.model.log_threshold - REACH_MARGIN
        peaks = self._log_peaks

        def bound(at: float) -> float:
            terms = peaks - 0.5 * (at - centres) ** 2 / spreads
            top = float(terms.max())
            return top + math.log(float(np.exp(terms - top).sum()))

        low = high = float(centres.max())
        if bound(low) < level:
            return low
        while bound(high) >= level:
            high = 2.0 * high + 1.0
        for _ in range(60):
            middle = 0.5 * (low + high)
            low, high = (low, middle) if bound(middle) < level else (middle, high)
        return high

    @functools.cached_property
    def reach_radius(self) -> float:
        """m from the base beyond which log p_j < log δ_j - REACH_MARGIN: no point there is
        feasible for this arm. For ‖ʲξ‖ = ρ ≥ r_k = ‖μ_k‖, (ʲξ - μ_k)ᵀΣ_k⁻¹(ʲξ - μ_k) ≥
        (ρ - r_k)²/λ_max(Σ_k), so log p_j ≤ log Σ_k π_k N̄_k exp(-(ρ - r_k)²/(2λ_max(Σ_k)))."""
        gmm = self.model.gmm
        return self._limit(
            np.linalg.norm(gmm.means, axis=1), np.linalg.eigvalsh(gmm.covariances)[:, -1]
        )

    @functools.cached_property
    def reach_box(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper corners (base frame, m) of a box outside which log p_j < log δ_j -
        REACH_MARGIN. Along a unit axis u, the half-space uᵀʲξ ≥ s holds no point nearer
        μ_k than (ʲξ - μ_k)ᵀΣ_k⁻¹(ʲξ - μ_k) = (s - uᵀμ_k)²/(uᵀΣ_k u) (the quadratic's
        minimum over the half-space), so log p_j ≤ log Σ_k π_k N̄_k exp(-(s - uᵀμ_k)²/(2uᵀΣ_k u))
        there: tighter than the sphere (for the iiwa's model ±1.1 m across, from 0.24 m
        below the base to 1.48 m above it, where the sphere's radius is 1.71 m)."""
        gmm = self.model.gmm
        corners = []
        for sign in (-1.0, 1.0):
            corners.append(
                np.array([
                    sign * self._limit(sign * gmm.means[:, i], gmm.covariances[:, i, i])
                    for i in range(gmm.dim)
                ])
            )  # fmt: skip
        return corners[0], corners[1]

    def within_reach(self, points: np.ndarray) -> np.ndarray:
        """Whether world points (..., 3) lie within `reach_radius` of the base and inside
        `reach_box` (the rest are infeasible for this arm)."""
        local = self.to_base(points)
        lower, upper = self.reach_box
        inside = np.all((local > lower) & (local < upper), axis=-1)
        return inside & (np.einsum("...i,...i->...", local, local) < self.reach_radius**2)

    def log_likelihood(self, points: np.ndarray) -> np.ndarray:
        """log p_j (4.3.1) of world points (..., 3)."""
        local = self.to_base(points)
        return np.asarray(self.model.log_likelihood(local.reshape(-1, 3))).reshape(local.shape[:-1])


class JointIntercept(NamedTuple):
    """A feasible intercept: when, where, and which reaching point goes to which arm."""

    time: float
    centre: np.ndarray  # ξ^O(T*)
    points: np.ndarray  # (N_R, 3): row j is arm j's reaching point at T*
    assignment: tuple[int, ...]  # σ: arm j takes the object's reaching point σ(j)
    log_likelihood: float  # log Π_j p_j


@dataclasses.dataclass(frozen=True)
class JointWorkspace:
    """The arms' workspaces together (4.3.2-4.3.3)."""

    arms: tuple[ArmWorkspace, ...]
    require_each: bool = True

    def __post_init__(self) -> None:
        if len(self.arms) < 1:
            raise ValueError("a joint workspace needs at least one arm")

    @property
    def log_threshold(self) -> float:
        """log δ = Σ_j log δ_j (4.3.3)."""
        return float(sum(arm.model.log_threshold for arm in self.arms))

    def assignments(self) -> list[tuple[int, ...]]:
        return list(itertools.permutations(range(len(self.arms))))

    def per_arm_log_likelihood(self, points: np.ndarray) -> np.ndarray:
        """log p_j(ʲξ_i) for every arm j and object point i: (..., N_R points) → (..., N_R, N_R)
        indexed [..., j, i]."""
        points = np.asarray(points, dtype=float)
        if points.shape[-2:] != (len(self.arms), 3):
            raise ValueError(
                f"expected (..., {len(self.arms)}, 3) reaching points, got {points.shape}"
            )
        return np.stack([arm.log_likelihood(points) for arm in self.arms], axis=-2)

    def evaluate(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """For reaching points (T, N_R, 3): the best assignment's index, its joint
        log-likelihood and its feasibility, each of shape (T,)."""
        per_arm = self.per_arm_log_likelihood(points)  # (T, j, i)
        perms = np.array(self.assignments())  # (P, N_R)
        arms = np.arange(len(self.arms))
        terms = per_arm[:, arms[None, :], perms]  # (T, P, N_R): log p_j(ξ_σ(j))
        joint = terms.sum(axis=-1)
        best = np.argmax(joint, axis=1)
        rows = np.arange(len(best))
        if self.require_each:
            thresholds = np.array([arm.model.log_threshold for arm in self.arms])
            feasible = np.all(terms[rows, best] > thresholds, axis=-1)
        else:
            feasible = joint[rows, best] > self.log_threshold
        return best, joint[rows, best], feasible

    def choose_intercept(
        self,
        times: np.ndarray,
        points: np.ndarray,
        hands: np.ndarray,
        previous: JointIntercept | None = None,
    ) -> JointIntercept | None:
        """The feasible intercept among predicted reaching points (T, N_R, 3) at ``times``
        (4.3.3): nearest the hands (first choice) or the previous intercept; None if none."""
        times = np.asarray(times, dtype=float)
        points = np.asarray(points, dtype=float)
        hands = np.asarray(hands, dtype=float)
        if times.ndim != 1 or points.shape[0] != times.shape[0]:
            raise ValueError("need one set of reaching points per candidate time")
        if hands.shape != (len(self.arms), 3):
            raise ValueError(f"hands must be ({len(self.arms)}, 3), got {hands.shape}")
        rows = self.searched_times(points)
        best, joint, feasible = self.evaluate(points[rows])
        feasible_rows = np.flatnonzero(feasible)  # into rows
        if feasible_rows.size == 0:
            return None
        candidates = rows[feasible_rows]
        perms = np.array(self.assignments())
        assigned = points[candidates[:, None], perms[best[feasible_rows]]]  # (C, N_R, 3)
        if previous is None:
            cost = np.linalg.norm(assigned - hands, axis=-1).sum(axis=-1)
        else:
            cost = np.linalg.norm(assigned.mean(axis=1) - previous.centre, axis=-1)
        pick = int(np.argmin(cost))
        k = feasible_rows[pick]
        t = rows[k]
        return JointIntercept(
            float(times[t]),
            points[t].mean(axis=0),
            assigned[pick].copy(),
            tuple(int(i) for i in perms[best[k]]),
            float(joint[k]),
        )

    def searched_times(self, points: np.ndarray) -> np.ndarray:
        """The indices of the candidate times (reaching points (T, N_R, 3)) that can be
        feasible: with ``require_each`` those at which every arm has a point within its
        reach radius, else all (the product alone may accept a point out of one's reach)."""
        if not self.require_each:
            return np.arange(len(points))
        reachable = np.ones(len(points), dtype=bool)
        for arm in self.arms:
            reachable &= arm.within_reach(points).any(axis=-1)
        return np.flatnonzero(reachable)


def place_workspaces(
    model: WorkspaceModel, bases: Sequence[Sequence[float]], yaws: Sequence[float] | None = None
) -> JointWorkspace:
    """The same arm model at every base (the two iiwa 7 of the dual scene)."""
    yaws = [0.0] * len(bases) if yaws is None else list(yaws)
    if len(yaws) != len(bases):
        raise ValueError("give one yaw per base")
    return JointWorkspace(
        tuple(
            ArmWorkspace(model, tuple(float(v) for v in b), y)
            for b, y in zip(bases, yaws, strict=True)
        )
    )
