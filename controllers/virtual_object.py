"""The virtual object that couples the arms, and its coordination parameter γ (Eq. 4.4.8-4.4.14).

The virtual object x^V = [ξ^V; ξ̇^V] is a point that all arms track through their reaching
points ξ_i^V = ξ^V + o_i (o_i: reaching point i relative to the object's centre, measured;
ξ̇_i^V = ξ̇^V as Appendix B.3 assumes). With the origin at the intercept point ξ^O(T*), it
follows the blend γξ^O of the intercept point (γ = 0) and the real object (γ = 1):

    (1 + Σ_i τ_i) ξ̈^V = q̈ + A^V_1(ξ^V - q) + A^V_2(ξ̇^V - q̇) + Σ_i U_i,            (4.4.8)
    q = γξ^O,  q̇ = γξ̇^O + γ̇ξ^O,  q̈ = γξ̈^O + 2γ̇ξ̇^O + γ̈ξ^O

(the acceleration row of 4.4.8 with the target whose velocity is the derivative of its
position, as in the limit 4.4.11 and Eq. 3.3.5; the printed row drops γ̇ξ^O, which would
leave the virtual object lagging γξ^O while γ grows). U_i is the effect of arm i's MEASURED
motion (4.4.9): the arm's acceleration minus what its own DS (4.4.1) explains,

    U_i = ξ̈_i^R - A_1(θ)(ξ_i^R - p_i) - A_2(θ)(ξ̇_i^R - ṗ_i) - 2τ̇_i ξ̇^V - τ̈_i(ξ_i^V - ξ_i^d),

so U_i = τ_i ξ̈^V while the arm follows its DS and (4.4.8) reduces to
ξ̈^V = q̈ + A^V(x^V - [q; q̇]) (4.4.10, Theorem 3). When a person pushes arm i, U_i carries the
push into the virtual object and every arm with τ > 0 follows it: no master, no slave
(Fig. 4.7). The authors' code computes U_i from the desired states, which removes this
coupling; we follow the thesis.

A^V (the thesis gives none): A^V = [[0, I], [-g²I, -2gI]], the critically damped form of the
authors' RSS-16 code, with g our choice (`VirtualObjectParams.gain`); (4.4.12) holds for any
g > 0 (`virtual_object_certificate`).

Coordination parameter (4.4.14), r = ‖ξ^O‖ in the intercept frame:

    γ̇ = (1 - γ) c / (r + ε),  γ(0) = γ₀ (0 in §4.6.1.2; 0.5 for the fast rod, §4.6.1.3)

c = 1 m/s is the unit the printed equation leaves implicit (the RSS-16 code used 0.1). At a
constant approach speed v, 1 - γ = (1 - γ₀)((r + ε)/(r₀ + ε))^{c/v}. We integrate ln(1 - γ),
which keeps γ below 1. The authors' later code used γ = exp(-0.1‖ξ° - ξ^IC‖²) instead.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
import scipy.linalg

from controllers.dual_behaviour import Allocation, Attractor
from controllers.lpv import StabilityCertificate, certify


@dataclasses.dataclass(frozen=True)
class VirtualObjectParams:
    """A^V's gain and the coordination law's γ(0), ε and rate unit."""

    # g of A^V (rad/s) (ours): critically damped, it settles to 2 % in 5.8/g ≈ 1.2 s, faster
    # than the learned arm DS (about 1.8 s to 1 cm), so the virtual object has converged
    # before the arms arrive (the thesis' footnote 3 asks this of it).
    gain: float = 5.0
    gamma0: float = 0.0  # §4.6.1.2 (0.5 for the fast rod, §4.6.1.3)
    epsilon: float = 0.01  # ε of Eq. 4.4.14 (m) (ours): 1 cm, the grasp tolerance's order
    rate: float = 1.0  # c (m/s): the printed equation's implicit unit

    def __post_init__(self) -> None:
        for name in ("gain", "epsilon", "rate"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be positive, got {value}")
        if not 0.0 <= self.gamma0 < 1.0:
            raise ValueError(f"γ(0) must lie in [0, 1), got {self.gamma0}")


def virtual_object_matrix(gain: float) -> np.ndarray:
    """A^V = [[0, I], [-g²I, -2gI]] (6 × 6)."""
    eye = np.eye(3)
    return np.block([[np.zeros((3, 3)), eye], [-gain * gain * eye, -2.0 * gain * eye]])


def virtual_object_certificate(gain: float) -> StabilityCertificate:
    """Eq. 4.4.12 for A^V: P^V solves A^Vᵀ P + P A^V = -I."""
    a = virtual_object_matrix(gain)
    p = scipy.linalg.solve_continuous_lyapunov(a.T, -np.eye(6))
    return certify(a[None], 0.5 * (p + p.T))


class Coordination(NamedTuple):
    """γ and its first two time derivatives (Eq. 4.4.14)."""

    gamma: float
    gamma_dot: float
    gamma_ddot: float


class CoordinationParameter:
    """γ of Eq. 4.4.14, integrated in ln(1 - γ)."""

    def __init__(self, params: VirtualObjectParams | None = None) -> None:
        self.params = params or VirtualObjectParams()
        self.reset()

    def reset(self) -> None:
        self._log_rest = math.log1p(-self.params.gamma0)  # ln(1 - γ)

    @property
    def gamma(self) -> float:
        return -math.expm1(self._log_rest)

    def rates(self, position: np.ndarray, velocity: np.ndarray) -> Coordination:
        """γ, γ̇ and γ̈ = -c(γ̇ + (1 - γ)ṙ/(r + ε))/(r + ε), the object in the intercept frame."""
        p = self.params
        r = math.hypot(*position.tolist())
        r_dot = float(position @ velocity) / r if r > 0 else 0.0
        rest = math.exp(self._log_rest)
        denominator = r + p.epsilon
        gamma_dot = rest * p.rate / denominator
        gamma_ddot = -p.rate * (gamma_dot + rest * r_dot / denominator) / denominator
        return Coordination(1.0 - rest, gamma_dot, gamma_ddot)

    def step(self, distance: float, dt: float) -> None:
        """d ln(1 - γ)/dt = -c/(r + ε) over one step."""
        self._log_rest -= dt * self.params.rate / (distance + self.params.epsilon)


def gamma_closed_form(r0: float, r: float, speed: float, params: VirtualObjectParams) -> float:
    """γ after an approach at constant speed from r₀ to r."""
    e = params.epsilon
    return 1.0 - (1.0 - params.gamma0) * ((r + e) / (r0 + e)) ** (params.rate / speed)


class ObjectMotion(NamedTuple):
    """ξ^O, ξ̇^O, ξ̈^O of the object's centre in the intercept frame."""

    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray


class ArmMotion(NamedTuple):
    """A measured end-effector state and its acceleration: ξ_i^R, ξ̇_i^R, ξ̈_i^R."""

    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray


def interaction(
    arm: ArmMotion,
    goal: Attractor | tuple[np.ndarray, np.ndarray],
    matrices: tuple[np.ndarray, np.ndarray],
    allocation: Allocation,
    virtual_velocity: np.ndarray,
    reaching_offset: np.ndarray,
) -> np.ndarray:
    """U_i of Eq. 4.4.9 from arm i's measured motion; ``goal`` the attractor (p_i and ṗ_i
    are read: an `Attractor` or those two alone), ``reaching_offset`` is ξ_i^V - ξ_i^d and
    ``matrices`` the A_1(θ), A_2(θ) arm i's DS uses this step (so U_i = τ_i ξ̈^V exactly
    when the arm moves as its DS says)."""
    a1, a2 = matrices
    _, tau_dot, tau_ddot = allocation
    explained = a1 @ (arm.position - goal[0]) + a2 @ (arm.velocity - goal[1])
    return (
        arm.acceleration
        - explained
        - 2.0 * tau_dot * virtual_velocity
        - tau_ddot * np.asarray(reaching_offset, dtype=float)
    )


class VirtualObject:
    """The state x^V (world frame) and the acceleration of Eq. 4.4.8."""

    def __init__(self, position: np.ndarray, params: VirtualObjectParams | None = None) -> None:
        self.params = params or VirtualObjectParams()
        self.reset(position)

    def reset(self, position: np.ndarray, velocity: np.ndarray | None = None) -> None:
        self.position = np.array(position, dtype=float)
        self.velocity = np.zeros(3) if velocity is None else np.array(velocity, dtype=float)
        if self.position.shape != (3,) or not np.all(np.isfinite(self.position)):
            raise ValueError("the virtual object's position must be 3 finite numbers")

    def target(
        self, intercept: np.ndarray, obj: ObjectMotion, coordination: Coordination
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """q, q̇, q̈ (world frame) of the blend γξ^O of intercept point and object."""
        gamma, gamma_dot, gamma_ddot = coordination
        return (
            intercept + gamma * obj.position,
            gamma * obj.velocity + gamma_dot * obj.position,
            gamma * obj.acceleration + 2.0 * gamma_dot * obj.velocity + gamma_ddot * obj.position,
        )

    def acceleration(
        self,
        intercept: np.ndarray,
        obj: ObjectMotion,
        coordination: Coordination,
        taus: Sequence[float],
        interactions: Sequence[np.ndarray],
    ) -> np.ndarray:
        """ξ̈^V of Eq. 4.4.8; with U_i = τ_i ξ̈^V for every arm it is that of 4.4.10."""
        g = self.params.gain
        q, q_dot, q_ddot = self.target(np.asarray(intercept, dtype=float), obj, coordination)
        own = q_ddot - g * g * (self.position - q) - 2.0 * g * (self.velocity - q_dot)
        if not len(interactions):
            return own / (1.0 + math.fsum(taus))
        # Σ U_i in order, as np.sum over the arms adds fewer than eight rows (the same bits
        # without building the array); Σ τ_i exactly rounded (for two arms, one addition).
        total = interactions[0]
        for u in interactions[1:]:
            total = total + u
        return (own + total) / (1.0 + math.fsum(taus))

    def step(self, acceleration: np.ndarray, dt: float) -> None:
        """Semi-implicit Euler, as the arms' desired states."""
        self.velocity = self.velocity + dt * acceleration
        self.position = self.position + dt * self.velocity
