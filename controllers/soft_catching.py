"""The soft-catching dynamical system (thesis Eq. 3.3.4-3.3.5) and its softness step (Table 3.1).

With the origin at the intercept point, the hand ξ and the object ξ° obey

    ξ̈ = γξ̈° + 2γ̇ξ̇° + γ̈ξ° + A_1(θ)(ξ - γξ°) + A_2(θ)(ξ̇ - (γξ̇° + γ̇ξ°))        (3.3.5)

so ξ → γξ° and ξ̇ → γξ̇° + γ̇ξ° (Theorem 1): the hand chases a virtual target γξ° that
meets the object at the origin at the intercept time, where the hand moves with about γ
times the object's velocity (Proposition 1). γ = 0 is pure reaching (hard catching: wait
at the intercept point), γ = 1 pure tracking. A_1(θ), A_2(θ) come from the learned LPV
system with θ evaluated at the hand's state.

Softness step. Table 3.1 maximises γ[i+1] over γ̈[i+1] at every step under
0 < γ < 1 (Alg-1-1), |γ̇| <= Υ (Alg-1-2), the Euler updates (Alg-1-3/4), the joint speed and
acceleration limits mapped to Cartesian bounds (Alg-1-6/7) and the workspace (Alg-1-8).
γ[i+1] = γ + γ̇Δt + γ̈Δt² grows with γ̈, and ξ̈[i+1], ξ̇[i+1] = ξ̇ + Δtξ̈[i+1] are affine in
γ̈ (θ depends on the hand's state only), so every constraint but Alg-1-8 is an interval of
γ̈: we intersect them, take the largest γ̈, and, if that position leaves the workspace,
bisect between it and the best feasible one. Constraints that cannot be met together with
Alg-1-1/1-2 are given up (kinematic rows first), and the step reports which ones bound it.

Alg-1-6/7 read ±J q̇_max and ±(J̇ q̇_max + J q̈_max) componentwise; we use the reachable
per-axis bounds |J| q̇_max and |J̇| q̇_max + |J| q̈_max (absolute values entrywise).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from controllers.lpv import SecondOrderLPV


@dataclasses.dataclass(frozen=True)
class SoftnessParams:
    """Initial softness, its bounds and the control period."""

    gamma0: float = 0.2  # γ(0), thesis §3.5
    gamma_dot0: float = 0.0  # γ̇(0)
    upsilon: float = 1.0  # Υ of Alg-1-2 (1/s)
    gamma_max: float = 0.98  # strictly below 1 (Alg-1-1)
    gamma_min: float = 1e-3  # strictly above 0 (Alg-1-1)
    dt: float = 0.002

    def __post_init__(self) -> None:
        if not 0.0 < self.gamma_min < self.gamma_max < 1.0:
            raise ValueError("need 0 < gamma_min < gamma_max < 1")
        if not self.gamma_min <= self.gamma0 <= self.gamma_max:
            raise ValueError(f"γ(0) must lie in (0, 1), got {self.gamma0}")
        if not (np.isfinite(self.upsilon) and self.upsilon > 0):
            raise ValueError("Υ must be positive")
        if abs(self.gamma_dot0) > self.upsilon:
            raise ValueError("|γ̇(0)| must not exceed Υ")
        if not (np.isfinite(self.dt) and self.dt > 0):
            raise ValueError("dt must be positive")


WORKSPACE_SAMPLES = 17  # samples of the γ̈ interval before bisecting for Alg-1-8


class ObjectState(NamedTuple):
    """Object position, velocity and acceleration in the intercept frame (ξ°, ξ̇°, ξ̈°)."""

    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray


class CartesianLimits(NamedTuple):
    """Per-axis bounds |ξ̇_d| <= velocity_d, |ξ̈_d| <= acceleration_d (Alg-1-6/7)."""

    velocity: np.ndarray
    acceleration: np.ndarray


def cartesian_limits(
    jacobian: np.ndarray, jacobian_dot: np.ndarray, qd_max: np.ndarray, qdd_max: np.ndarray
) -> CartesianLimits:
    """|J| q̇_max and |J̇| q̇_max + |J| q̈_max from the positional Jacobian and its derivative."""
    abs_j = np.abs(jacobian)
    return CartesianLimits(abs_j @ qd_max, np.abs(jacobian_dot) @ qd_max + abs_j @ qdd_max)


class SoftCatchingDS:
    """Eq. 3.3.5 on a learned second-order LPV system.

    ``speed_factor`` κ runs the learned system κ times faster: A_1 → κ²A_1, A_2 → κA_2 with
    θ evaluated at (ξ, ξ̇/κ). This is a change of time scale, so the model stays certified.
    """

    def __init__(self, model: SecondOrderLPV, speed_factor: float = 1.0) -> None:
        if not (np.isfinite(speed_factor) and speed_factor > 0):
            raise ValueError("speed_factor must be positive")
        self.model = model
        self.speed_factor = float(speed_factor)

    def matrices(self, xi: np.ndarray, xi_dot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        k = self.speed_factor
        a1, a2 = self.model.scheduled_matrices(xi, xi_dot / k)
        return k * k * a1, k * a2

    def acceleration(
        self,
        xi: np.ndarray,
        xi_dot: np.ndarray,
        obj: ObjectState,
        gamma: float,
        gamma_dot: float,
        gamma_ddot: float,
        matrices: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> np.ndarray:
        """ξ̈ of Eq. 3.3.5."""
        a1, a2 = matrices if matrices is not None else self.matrices(xi, xi_dot)
        target = gamma * obj.position
        target_dot = gamma * obj.velocity + gamma_dot * obj.position
        feedforward = (
            gamma * obj.acceleration + 2.0 * gamma_dot * obj.velocity + gamma_ddot * obj.position
        )
        return feedforward + a1 @ (xi - target) + a2 @ (xi_dot - target_dot)


class SoftnessStep(NamedTuple):
    """One step of Table 3.1."""

    gamma_ddot: float
    gamma: float  # γ[i+1]
    gamma_dot: float  # γ̇[i+1]
    xi_ddot: np.ndarray  # ξ̈[i+1]
    binding: str  # which constraint set γ̈ ("alg-1-1", "alg-1-7 z", "workspace", ...)
    dropped: tuple[str, ...]  # constraints that could not be met and were given up


class AffineRow(NamedTuple):
    """A constraint lo <= c + d γ̈ <= hi on one component, with its name."""

    c: float
    d: float
    lo: float
    hi: float
    name: str


def softness_rows(
    ds: SoftCatchingDS,
    xi: np.ndarray,
    xi_dot: np.ndarray,
    obj: ObjectState,
    gamma: float,
    gamma_dot: float,
    limits: CartesianLimits,
    params: SoftnessParams,
) -> tuple[list[AffineRow], np.ndarray, np.ndarray]:
    """The affine constraints of Table 3.1 in γ̈, and ξ̈[i+1] = a + b γ̈."""
    dt = params.dt
    a1, a2 = ds.matrices(xi, xi_dot)
    g_pred, gd_pred = gamma + gamma_dot * dt, gamma_dot  # γ[i+1], γ̇[i+1] at γ̈ = 0
    a = ds.acceleration(xi, xi_dot, obj, g_pred, gd_pred, 0.0, (a1, a2))
    # ∂ξ̈/∂γ̈ of Eq. 3.3.5 through γ[i+1] = γ_pred + Δt²γ̈, γ̇[i+1] = γ̇_pred + Δtγ̈ and γ̈.
    p, v = obj.position, obj.velocity
    b = p + dt * (2.0 * v - a2 @ p) + dt * dt * (obj.acceleration - a1 @ p - a2 @ v)
    rows = [
        AffineRow(g_pred, dt * dt, params.gamma_min, params.gamma_max, "alg-1-1"),
        AffineRow(gamma_dot, dt, -params.upsilon, params.upsilon, "alg-1-2"),
    ]
    # Python floats from here: eight scalar rows are cheaper than numpy scalars.
    v0, v1 = (xi_dot + dt * a).tolist(), (dt * b).tolist()
    a_list, b_list = a.tolist(), b.tolist()
    vmax, amax = limits.velocity.tolist(), limits.acceleration.tolist()
    for axis in range(len(a_list)):
        speed_name, accel_name = _row_names(axis)
        rows.append(AffineRow(v0[axis], v1[axis], -vmax[axis], vmax[axis], speed_name))
        rows.append(AffineRow(a_list[axis], b_list[axis], -amax[axis], amax[axis], accel_name))
    return rows, a, b


@functools.cache
def _row_names(axis: int) -> tuple[str, str]:
    label = "xyz"[axis] if axis < 3 else str(axis)
    return f"alg-1-6 {label}", f"alg-1-7 {label}"


def _interval(row: AffineRow) -> tuple[float, float]:
    c, d, lo, hi = row.c, row.d, row.lo, row.hi
    if abs(d) < 1e-15:
        return (-math.inf, math.inf) if lo <= c <= hi else (math.inf, -math.inf)
    first, second = (lo - c) / d, (hi - c) / d
    return (first, second) if first <= second else (second, first)


def maximise_softness(
    ds: SoftCatchingDS,
    xi: np.ndarray,
    xi_dot: np.ndarray,
    obj: ObjectState,
    gamma: float,
    gamma_dot: float,
    limits: CartesianLimits,
    params: SoftnessParams,
    position_feasible: Callable[[np.ndarray], np.ndarray] | None = None,
    bisection_steps: int = 20,
) -> SoftnessStep:
    """The γ̈ of Table 3.1, exactly: interval intersection, then a line search for Alg-1-8.

    ``position_feasible`` tests hand positions (N, 3) in the intercept frame (Alg-1-8) and
    returns N booleans.
    """
    rows, a, b = softness_rows(ds, xi, xi_dot, obj, gamma, gamma_dot, limits, params)
    lo, hi = -np.inf, np.inf
    low_name, high_name = "", ""
    dropped: list[str] = []
    for row in rows:  # Alg-1-1 and Alg-1-2 come first: they are never given up
        r_lo, r_hi = _interval(row)
        new_lo, new_hi = max(lo, r_lo), min(hi, r_hi)
        if new_lo > new_hi:
            dropped.append(row.name)
            continue
        if r_lo >= lo:
            low_name = row.name
        if r_hi <= hi:
            high_name = row.name
        lo, hi = new_lo, new_hi
    if not math.isfinite(hi):  # only possible if Alg-1-1 itself was dropped: hold γ̇
        lo = hi = -gamma_dot / params.dt
        high_name = "hold"
    choice, binding = hi, high_name

    def positions(s: np.ndarray) -> np.ndarray:
        return xi + params.dt * (xi_dot + params.dt * (a + np.outer(s, b)))

    dt = params.dt
    if (
        position_feasible is not None
        and not position_feasible((xi + dt * (xi_dot + dt * (a + hi * b)))[None])[0]
    ):
        # ξ[i+1] moves along a line as γ̈ varies: scan it, then bisect above the largest
        # feasible sample (the workspace need not be convex along that line).
        samples = np.linspace(lo, hi, WORKSPACE_SAMPLES)
        inside = np.asarray(position_feasible(positions(samples)), dtype=bool)
        if np.any(inside):
            j = int(np.flatnonzero(inside)[-1])
            feasible, infeasible = samples[j], samples[j + 1]
            for _ in range(bisection_steps):
                mid = 0.5 * (feasible + infeasible)
                if position_feasible(positions(np.array([mid])))[0]:
                    feasible = mid
                else:
                    infeasible = mid
            choice, binding = feasible, "workspace"
        else:  # no γ̈ keeps ξ in the workspace: the smallest γ pulls towards the intercept
            choice, binding = lo, f"{low_name} (workspace unreachable)"
    return SoftnessStep(
        float(choice),
        float(gamma + gamma_dot * dt + choice * dt * dt),
        float(gamma_dot + choice * dt),
        a + b * choice,
        binding,
        tuple(dropped),
    )
