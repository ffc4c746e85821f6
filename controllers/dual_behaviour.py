"""The dual-behaviour arm DS and its synchronisation allocation τ (thesis Eq. 4.4.1-4.4.7).

Each arm i moves between two behaviours (4.4.1): reaching its own static target ξ_i^d
(τ_i = 0, asynchronous, 4.4.5) and tracking its reaching point ξ_i^V on the virtual object
(τ_i = 1, synchronous, 4.4.6). Its attractor is the blend

    p_i = ξ_i^d + τ_i(ξ_i^V - ξ_i^d),    x_i^R → [p_i, ṗ_i]          (Theorem 2, 4.4.3)

and A_i(θ) (4.4.2) is a certified second-order LPV system (4.4.4), here the learned catching
DS (`app.sim.learned_models`, Table 3.4 on this arm, the demonstrations of §3.4.2 the thesis
names for Chapter 4 too), optionally run κ times faster (`SoftCatchingDS.matrices`).

Second-order form. Eq. 4.4.1 is printed on x = [ξ; ξ̇]; its position row then reads
ξ̇ = ξ̇ + τ̇(ξ^V - ξ^d) and holds only while τ̇ = 0, and its velocity row drops the τ̇ and τ̈
terms of d²p/dt². We integrate the acceleration

    ξ̈_i^R = p̈_i + A_1(θ)(ξ_i^R - p_i) + A_2(θ)(ξ̇_i^R - ṗ_i),                     (4.4.1)
    ṗ_i = τ_i ξ̇_i^V + τ̇_i(ξ_i^V - ξ_i^d),  p̈_i = τ_i ξ̈_i^V + 2τ̇_i ξ̇_i^V + τ̈_i(ξ_i^V - ξ_i^d)

(the form of Eq. 3.3.5 in Chapter 3), which equals the acceleration row of 4.4.1 whenever τ
is held and makes the error e = [ξ - p; ξ̇ - ṗ] obey ė = A(θ)e exactly for any C² τ(t), so
Theorem 2 holds as stated. θ is evaluated at e: the model was learned in its attractor's
frame (the thesis writes θ_i(x_i^R)).

Synchronisation allocation (4.4.7), with r = ‖ξ^O - ξ^O(T*)‖:

    τ̇ = τ(1 - τ)G/k,  τ(0) = ε_τ,  G = -ξ̇^Oᵀ(ξ^O - ξ^O(T*)) / (ε + r²) = -½ d/dt ln(ε + r²)

so logit τ(t) = logit ε_τ + ln[(ε + r₀²)/(ε + r²)]/(2k): τ rises while the object approaches
its intercept point and falls when it leaves. We integrate logit τ (exact for G constant
over a step), which keeps τ in (0, 1) without a clamp. The authors' code instead uses
τ̇ = 10τ(1 - τ)ẋ°_x/‖ξ° - ξ^V‖ clamped to [0.001, 0.99]; we follow the thesis.
"""

from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import numpy as np

from controllers.box_ik_kernel import checked_kernel
from controllers.lpv import SecondOrderLPV, StabilityCertificate, certify
from controllers.soft_catching import SoftCatchingDS


@dataclasses.dataclass(frozen=True)
class SynchronisationParams:
    """k, τ(0) and the ε of G in Eq. 4.4.7 (the thesis gives no values)."""

    k: float = 0.1  # the authors' code: 1/k = 10
    tau0: float = 1e-4  # τ(0) = ε: the authors' code
    # ε of G (m²) (ours): (10 cm)², the distance under which the object counts as arrived.
    # It must exceed the square of the perceived position's jitter (Fig. 4.20's noise up to
    # ±5 cm, a carrier's sway of a few cm): G ~ ξ̇ᵀs/(ε + r²) turns that jitter into swings of
    # logit τ of ln(ε + r²)/(2k) as the object stands by its intercept point, the chattering
    # between behaviours of §4.6.2.2.
    epsilon: float = 0.01

    def __post_init__(self) -> None:
        if not (math.isfinite(self.k) and self.k > 0):
            raise ValueError(f"k must be positive, got {self.k}")
        if not 0.0 < self.tau0 < 1.0:
            raise ValueError(f"τ(0) must lie in (0, 1), got {self.tau0}")
        if not (math.isfinite(self.epsilon) and self.epsilon > 0):
            raise ValueError(f"ε must be positive, got {self.epsilon}")


def _logit(p: float) -> float:
    return math.log(p) - math.log1p(-p)


def _expit(z: float) -> float:
    return 1.0 / (1.0 + math.exp(-z)) if z >= 0 else math.exp(z) / (1.0 + math.exp(z))


def coupling(
    position: np.ndarray, velocity: np.ndarray, acceleration: np.ndarray, epsilon: float
) -> tuple[float, float]:
    """G of Eq. 4.4.7 and its time derivative Ġ, the object in the intercept frame."""
    s = np.asarray(position, dtype=float)
    v = np.asarray(velocity, dtype=float)
    a = np.asarray(acceleration, dtype=float)
    denominator = epsilon + float(s @ s)
    sv = float(v @ s)
    g = -sv / denominator
    g_dot = -(float(a @ s) + float(v @ v)) / denominator + 2.0 * sv * sv / denominator**2
    return g, g_dot


class Allocation(NamedTuple):
    """τ_i and its first two time derivatives (from Eq. 4.4.7)."""

    tau: float
    tau_dot: float
    tau_ddot: float


class SynchronisationAllocation:
    """τ of one arm by Eq. 4.4.7, integrated in logit space."""

    def __init__(self, params: SynchronisationParams | None = None) -> None:
        self.params = params or SynchronisationParams()
        self.reset()

    def reset(self) -> None:
        self._logit = _logit(self.params.tau0)

    @property
    def tau(self) -> float:
        return _expit(self._logit)

    def rates(self, g: float, g_dot: float) -> Allocation:
        """τ, τ̇ = τ(1 - τ)G/k and τ̈ = ((1 - 2τ)τ̇G + τ(1 - τ)Ġ)/k."""
        tau, k = self.tau, self.params.k
        spread = tau * (1.0 - tau)
        tau_dot = spread * g / k
        return Allocation(tau, tau_dot, ((1.0 - 2.0 * tau) * tau_dot * g + spread * g_dot) / k)

    def step(self, g: float, dt: float) -> None:
        """d(logit τ)/dt = G/k over one step."""
        self._logit += dt * g / self.params.k


def tau_closed_form(r0: float, r: float, params: SynchronisationParams) -> float:
    """τ once the object has moved from r₀ to r from its intercept point (any path)."""
    e = params.epsilon
    return _expit(_logit(params.tau0) + math.log((e + r0 * r0) / (e + r * r)) / (2.0 * params.k))


class VirtualPoint(NamedTuple):
    """The i-th reaching point on the virtual object: ξ_i^V, ξ̇_i^V, ξ̈_i^V."""

    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray


class Attractor(NamedTuple):
    """p_i, ṗ_i, p̈_i of the blend τ_i ξ_i^V + (1 - τ_i)ξ_i^d."""

    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray


def attractor(target: np.ndarray, virtual: VirtualPoint, allocation: Allocation) -> Attractor:
    """The point Theorem 2 says arm i converges to, with its derivatives."""
    offset = virtual.position - target
    return Attractor(
        *attractor_motion(target, offset, virtual.velocity, allocation),
        attractor_acceleration(offset, virtual.velocity, virtual.acceleration, allocation),
    )


def attractor_motion(
    target: np.ndarray, offset: np.ndarray, virtual_velocity: np.ndarray, allocation: Allocation
) -> tuple[np.ndarray, np.ndarray]:
    """p_i and ṗ_i of `attractor`, from ``offset`` = ξ_i^V - ξ_i^d (they do not depend on
    ξ̈_i^V)."""
    tau, tau_dot, _ = allocation
    return target + tau * offset, tau * virtual_velocity + tau_dot * offset


def attractor_acceleration(
    offset: np.ndarray,
    virtual_velocity: np.ndarray,
    virtual_acceleration: np.ndarray,
    allocation: Allocation,
) -> np.ndarray:
    """p̈_i = τ_i ξ̈_i^V + 2τ̇_i ξ̇_i^V + τ̈_i (ξ_i^V - ξ_i^d) of `attractor`."""
    tau, tau_dot, tau_ddot = allocation
    return tau * virtual_acceleration + 2.0 * tau_dot * virtual_velocity + tau_ddot * offset


class DualBehaviourDS:
    """Eq. 4.4.1 for one arm on a certified second-order LPV model A_i(θ)."""

    def __init__(
        self, model: SecondOrderLPV, speed_factor: float = 1.0, kernel: str = "numpy"
    ) -> None:
        if model.dim != 3:
            raise ValueError(f"the arm's DS lives in 3-D positions, the model has {model.dim}")
        self._scaled = SoftCatchingDS(model, speed_factor)
        self.model = model
        self.kernel = checked_kernel(kernel)  # of the scheduling (`SoftCatchingDS.matrices`)

    @property
    def speed_factor(self) -> float:
        return self._scaled.speed_factor

    def matrices(self, error: np.ndarray, error_dot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """A_1(θ), A_2(θ) (4.4.2) scheduled at the error e."""
        return self._scaled.matrices(error, error_dot, self.kernel)

    def acceleration(
        self,
        position: np.ndarray,
        velocity: np.ndarray,
        goal: Attractor,
        matrices: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> np.ndarray:
        """ξ̈_i^R of Eq. 4.4.1 at the arm state (ξ, ξ̇) (``matrices``: A_1(θ), A_2(θ) if
        already scheduled at this error)."""
        error = position - goal.position
        error_dot = velocity - goal.velocity
        a1, a2 = matrices if matrices is not None else self.matrices(error, error_dot)
        return goal.acceleration + a1 @ error + a2 @ error_dot

    def lyapunov(self) -> np.ndarray:
        """P of Eq. 4.4.4 in [ξ, ξ̇] for the κ-fast model: D P D with D = diag(I, I/κ)."""
        scale = np.concatenate([np.ones(3), np.full(3, 1.0 / self.speed_factor)])
        return self.model.P * np.outer(scale, scale)

    def companions(self) -> np.ndarray:
        """A_ik = [[0, I], [κ²A_1^k, κA_2^k]] (4.4.2)."""
        k = self.speed_factor
        out = self.model.companions().copy()
        out[:, 3:, :3] *= k * k
        out[:, 3:, 3:] *= k
        return out

    def certificate(self) -> StabilityCertificate:
        """The LMIs of Eq. 4.4.4 (Theorem 2) measured for this arm's A_i."""
        return certify(self.companions(), self.lyapunov())
