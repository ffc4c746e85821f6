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
acceleration limits (Alg-1-6/7, see below) and the workspace (Alg-1-8).
γ[i+1] = γ + γ̇Δt + γ̈Δt² grows with γ̈, and ξ̈[i+1], ξ̇[i+1] = ξ̇ + Δtξ̈[i+1] are affine in
γ̈ (θ depends on the hand's state only), so every constraint but Alg-1-8 is an interval of
γ̈: we intersect them, take the largest γ̈, and, if that position leaves the workspace,
bisect between it and the best feasible one. When the joints' rows cannot all be met by
any γ̈ (the DS's own motion is more than the arm can do; Table 3.1 has no answer then),
we take the γ̈ whose largest relative violation is smallest, and on ties the one nearest
to γ̈ = 0 (ours). The step reports the constraint that bound it and those that could not
be met.

Alg-1-6/7 read ±J q̇_max and ±(J̇ q̇_max + J q̈_max) componentwise, which is no bound on a
Cartesian vector (the joints share their speed between the axes). We impose them where
they are meant, in joint space, through the map the IK applies at the current posture:
the IK's joint velocities q̇ = M(ξ̇[i+1]; ω) (M its regularised least-squares map, see
`ik_map`; ω the palm's turning) must stay within the IK's speed bounds (Alg-1-6), and the
joint accelerations of the generated motion q̈ = M_lin(ξ̈[i+1] - J̇q̇) within ±q̈_max
(Alg-1-7). Both are affine in γ̈, one row per joint, so the step stays
an interval intersection and it is tight: a γ that passes them is one the arm can follow
(`joint_space_limits`).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from controllers import box_ik_kernel, softness_kernel
from controllers.lpv import SecondOrderLPV
from controllers.workspace import WorkspaceRegion

TABLE_3_5_GAMMA = 0.67  # the largest softness at interception in Table 3.5 (the ball)
TABLE_3_5_FLIGHT_TIME = 0.32  # s from the first point to the intercept (ball and toy)


def smallest_upsilon(gamma0: float, gamma_target: float, flight_time: float) -> float:
    """The smallest Υ (1/s) with which γ can rise from ``gamma0`` to ``gamma_target`` within
    ``flight_time``: |γ̇| <= Υ (Alg-1-2) bounds the rise by Υ·flight_time, and the softness
    step reaches that bound (γ̈ is otherwise free, so γ̇ reaches Υ in one step and γ rises
    by Υ·Δt per step under the Euler updates Alg-1-3/4)."""
    if not (0.0 < gamma0 < gamma_target < 1.0 and flight_time > 0):
        raise ValueError("need 0 < gamma0 < gamma_target < 1 and a positive flight time")
    return (gamma_target - gamma0) / flight_time


@dataclasses.dataclass(frozen=True)
class SoftnessParams:
    """Initial softness, its bounds and the control period."""

    gamma0: float = 0.2  # γ(0), thesis §3.5
    gamma_dot0: float = 0.0  # γ̇(0)
    # Υ of Alg-1-2 (1/s), "a large positive number" (Table 3.1; no value given): the
    # smallest that lets γ rise from γ(0) to Table 3.5's largest softness within the
    # thesis' flight time (`smallest_upsilon`). Below it Table 3.5 is out of reach: with
    # |γ̇| <= Υ, γ(T) <= γ(0) + ΥT (Υ = 1/s, the value before issue 24, capped γ at 0.52).
    upsilon: float = dataclasses.field(
        default_factory=lambda: smallest_upsilon(0.2, TABLE_3_5_GAMMA, TABLE_3_5_FLIGHT_TIME)
    )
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


class KinematicLimits(NamedTuple):
    """Alg-1-6/7 as joint rows (one per joint j):

    velocity_low_j <= velocity_gain_j · ξ̇[i+1] + velocity_offset_j <= velocity_high_j
    -acceleration_max_j <= acceleration_gain_j · ξ̈[i+1] + acceleration_offset_j <= ...
    """

    velocity_gain: np.ndarray  # (m, D)
    velocity_offset: np.ndarray  # (m,)
    velocity_low: np.ndarray  # (m,)
    velocity_high: np.ndarray  # (m,)
    acceleration_gain: np.ndarray  # (m, D)
    acceleration_offset: np.ndarray  # (m,)
    acceleration_max: np.ndarray  # (m,)


def ik_map(
    jacobian: np.ndarray, task_weights: np.ndarray, damping: float, kernel: str = "numpy"
) -> np.ndarray:
    """M with q̇ = M ξ̇^R: the unconstrained minimiser of the IK's objective
    damping|q̇|²/2 + |S(Jq̇ - ξ̇^R)|²/2 (`controllers.velocity_ik`), (λI + JᵀS²J)⁻¹JᵀS².
    ``kernel`` "compiled": one numba call (`box_ik_kernel.ik_map`, the same map to
    rounding)."""
    if box_ik_kernel.checked_kernel(kernel) == "compiled":
        return box_ik_kernel.ik_map(jacobian, task_weights, damping)
    weighted = task_weights[:, None] ** 2 * jacobian
    hessian = damping * np.eye(jacobian.shape[1]) + jacobian.T @ weighted
    return np.linalg.solve(hessian, weighted.T)


def joint_space_limits(
    ik: np.ndarray,
    jacobian_dot: np.ndarray,
    qd: np.ndarray,
    angular_velocity: np.ndarray,
    qd_low: np.ndarray,
    qd_high: np.ndarray,
    qdd_max: np.ndarray,
    kernel: str = "numpy",
) -> KinematicLimits:
    """The rows of Alg-1-6/7 for the generated motion ξ̇[i+1], ξ̈[i+1] with the palm turning
    at ω, through the IK map ``ik`` (m x 6, linear columns first): its joint velocities
    q̇ = M_lin ξ̇[i+1] + M_ang ω must lie in [qd_low, qd_high] (the IK's own bounds,
    Eq. 4.5.3) and its joint accelerations q̈ = M_lin(ξ̈[i+1] - J̇q̇) within ±qdd_max.

    ``jacobian_dot`` is the positional J̇ (3 x m), ``qd`` the measured joint velocities. The
    tracking feedback the controller adds is not part of the generated motion (Table 3.1
    constrains ξ̇[i+1] and ξ̈[i+1]).
    """
    linear = ik[:, :3]
    if box_ik_kernel.checked_kernel(kernel) == "compiled":
        velocity_offset, acceleration_offset = softness_kernel.joint_offsets(
            ik, jacobian_dot, qd, angular_velocity
        )
    else:
        velocity_offset, acceleration_offset = (
            ik[:, 3:] @ angular_velocity,
            -linear @ (jacobian_dot @ qd),
        )
    return KinematicLimits(
        linear,
        velocity_offset,
        np.asarray(qd_low, dtype=float),
        np.asarray(qd_high, dtype=float),
        linear,
        acceleration_offset,
        np.asarray(qdd_max, dtype=float),
    )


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

    def matrices(
        self, xi: np.ndarray, xi_dot: np.ndarray, kernel: str = "numpy"
    ) -> tuple[np.ndarray, np.ndarray]:
        """A_1(θ), A_2(θ) at (ξ, ξ̇/κ), times κ² and κ; ``kernel`` "compiled": one numba call
        (`softness_kernel.scheduled_matrices`, the same matrices to rounding)."""
        if box_ik_kernel.checked_kernel(kernel) == "compiled":
            return softness_kernel.scheduled_matrices(self, xi, xi_dot)
        k = self.speed_factor
        if k == 1.0:  # the model as learned: the scalings below would change no bit
            return self.model.scheduled_matrices(xi, xi_dot)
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
    binding: str  # which constraint set γ̈ ("alg-1-1", "alg-1-7 joint 4", "workspace", ...)
    dropped: tuple[str, ...]  # constraints that could not be met and were given up


class AffineRow(NamedTuple):
    """A constraint lo <= c + d γ̈ <= hi on one component, with its name."""

    c: float
    d: float
    lo: float
    hi: float
    name: str


class SoftnessRows(NamedTuple):
    """The rows of Table 3.1 as arrays, lo <= c + d γ̈ <= hi: Alg-1-1, Alg-1-2, then for
    each joint its Alg-1-6 and Alg-1-7 row (`row_names` names them), and ξ̈[i+1] = a + bγ̈."""

    c: np.ndarray
    d: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    a: np.ndarray
    b: np.ndarray


def softness_rows(
    ds: SoftCatchingDS,
    xi: np.ndarray,
    xi_dot: np.ndarray,
    obj: ObjectState,
    gamma: float,
    gamma_dot: float,
    limits: KinematicLimits,
    params: SoftnessParams,
) -> SoftnessRows:
    """The affine constraints of Table 3.1 in γ̈, and ξ̈[i+1] = a + b γ̈."""
    dt = params.dt
    a1, a2 = ds.matrices(xi, xi_dot)
    g_pred, gd_pred = gamma + gamma_dot * dt, gamma_dot  # γ[i+1], γ̇[i+1] at γ̈ = 0
    a = ds.acceleration(xi, xi_dot, obj, g_pred, gd_pred, 0.0, (a1, a2))
    # ∂ξ̈/∂γ̈ of Eq. 3.3.5 through γ[i+1] = γ_pred + Δt²γ̈, γ̇[i+1] = γ̇_pred + Δtγ̈ and γ̈.
    p, v = obj.position, obj.velocity
    b = p + dt * (2.0 * v - a2 @ p) + dt * dt * (obj.acceleration - a1 @ p - a2 @ v)
    m = limits.velocity_gain.shape[0]
    c, d, lo, hi = np.empty((4, 2 + 2 * m))
    c[:2], d[:2] = (g_pred, gamma_dot), (dt * dt, dt)
    lo[:2], hi[:2] = (params.gamma_min, -params.upsilon), (params.gamma_max, params.upsilon)
    # ξ̇[i+1] = v0 + v1 γ̈ and ξ̈[i+1] = a + b γ̈ through each joint's rows.
    v0, v1 = xi_dot + dt * a, dt * b
    c[2::2] = limits.velocity_gain @ v0 + limits.velocity_offset
    d[2::2] = limits.velocity_gain @ v1
    lo[2::2], hi[2::2] = limits.velocity_low, limits.velocity_high
    c[3::2] = limits.acceleration_gain @ a + limits.acceleration_offset
    d[3::2] = limits.acceleration_gain @ b
    lo[3::2], hi[3::2] = -limits.acceleration_max, limits.acceleration_max
    return SoftnessRows(c, d, lo, hi, a, b)


def named_rows(rows: SoftnessRows) -> list[AffineRow]:
    """The rows of `softness_rows` one by one, with their names (for checks and solvers)."""
    names = row_names(rows.c.size)
    return [
        AffineRow(*values, name)
        for *values, name in zip(rows.c, rows.d, rows.lo, rows.hi, names, strict=True)
    ]


@functools.cache
def row_names(n_rows: int) -> tuple[str, ...]:
    """The names of `softness_rows`' rows."""
    joints = [
        (f"alg-1-6 joint {j + 1}", f"alg-1-7 joint {j + 1}") for j in range((n_rows - 2) // 2)
    ]
    return ("alg-1-1", "alg-1-2", *(name for pair in joints for name in pair))


def _intervals(rows: SoftnessRows) -> tuple[np.ndarray, np.ndarray]:
    """Each row's γ̈ interval (empty, as (inf, -inf), for a constant row that fails)."""
    c, d, lo, hi = rows.c, rows.d, rows.lo, rows.hi
    constant = np.abs(d) < 1e-15
    if not constant.any():  # the 500 Hz path: no division by zero to guard
        first, second = (lo - c) / d, (hi - c) / d
        return np.minimum(first, second), np.maximum(first, second)
    with np.errstate(divide="ignore", invalid="ignore"):
        first, second = (lo - c) / d, (hi - c) / d
    low, high = np.minimum(first, second), np.maximum(first, second)
    holds = (lo <= c) & (c <= hi)
    low[constant] = np.where(holds[constant], -math.inf, math.inf)
    high[constant] = np.where(holds[constant], math.inf, -math.inf)
    return low, high


class ViolationLines(NamedTuple):
    """The kinematic rows' violations relative to their half-width, max(p + q γ̈, 0) over
    the lines (p, q): one line above each row's upper bound (the first n), one below its
    lower bound (the last n)."""

    p: np.ndarray
    q: np.ndarray

    @classmethod
    def of(cls, rows: SoftnessRows, k: slice) -> ViolationLines:
        c, d, lo, hi = rows.c[k], rows.d[k], rows.lo[k], rows.hi[k]
        scale = np.maximum(0.5 * (hi - lo), 1e-9)
        return cls(
            np.concatenate([(c - hi) / scale, (lo - c) / scale]), np.concatenate([d, -d] / scale)
        )

    def row_violations(self, s: float) -> np.ndarray:
        """Each row's relative violation at γ̈ = s."""
        values = self.p + self.q * s
        n = values.size // 2
        return np.maximum(np.maximum(values[:n], values[n:]), 0.0)

    def least_violation(self, lo: float, hi: float) -> float:
        """The γ̈ in [lo, hi] whose largest relative row violation is smallest; on ties (rows
        that γ̈ cannot help) the one nearest to 0. The largest violation max(0, F, A, B) is
        convex: F the constant lines, A the upper envelope of the rising lines (increasing),
        B that of the falling ones (decreasing). A ≥ B exactly from s× = min_i max_j s_ij
        on, s_ij where rising line i meets falling line j, so max(A, B) is smallest at s×
        clipped to [lo, hi]; the ties are the interval where every line stays below that
        minimum."""
        p, q = self.p, self.q
        rising, falling = q > 0.0, q < 0.0
        pr, qr, pf, qf = p[rising], q[rising], p[falling], q[falling]
        if pr.size and pf.size:
            crossing = ((pf - pr[:, None]) / (qr[:, None] - qf)).max(axis=1).min()
            best = min(max(float(crossing), lo), hi)
        else:
            best = lo if pr.size else hi
        least = max(0.0, float((p + q * best).max())) + 1e-12
        left = max(lo, float(((least - pf) / qf).max())) if pf.size else lo
        right = min(hi, float(((least - pr) / qr).min())) if pr.size else hi
        return min(max(0.0, left), right) if left <= right else best


NO_ROW, HOLD_ROW = -1, -2
"""`SoftnessBounds` row codes: no row bounds γ̈ there; γ̇ held (Alg-1-1 and 1-2 both given up)."""


class SoftnessBounds(NamedTuple):
    """The γ̈ interval [lo, hi] the rows of Table 3.1 leave, the rows (indices into
    `softness_rows`' rows, or NO_ROW / HOLD_ROW) that set each end, whether the joints' rows
    were violated the least instead (then lo = hi), and the rows given up."""

    lo: float
    hi: float
    low_row: int
    high_row: int
    violated: bool
    dropped: tuple[int, ...]


def softness_bounds(rows: SoftnessRows, gamma_dot: float, dt: float) -> SoftnessBounds:
    """Intersect the rows' γ̈ intervals: Alg-1-1, then Alg-1-2 (given up if the two conflict),
    then the joints' rows, or, when no γ̈ meets those, the γ̈ that violates them the least
    (`ViolationLines.least_violation`)."""
    row_lo, row_hi = _intervals(rows)
    lo, hi = -math.inf, math.inf
    low_row = high_row = NO_ROW
    dropped: list[int] = []
    for i, (r_lo, r_hi) in enumerate(zip(row_lo[:2].tolist(), row_hi[:2].tolist(), strict=True)):
        if max(lo, r_lo) > min(hi, r_hi):
            dropped.append(i)
            continue
        lo, hi = max(lo, r_lo), min(hi, r_hi)
        low_row = high_row = i
    if not math.isfinite(hi):  # only possible if Alg-1-1 itself was dropped: hold γ̇
        lo = hi = -gamma_dot / dt
        high_row = HOLD_ROW
    if rows.c.size <= 2:
        return SoftnessBounds(lo, hi, low_row, high_row, False, tuple(dropped))
    r_lo, r_hi = row_lo[2:], row_hi[2:]
    i_lo, i_hi = int(r_lo.argmax()), int(r_hi.argmin())
    k_lo, k_hi = float(r_lo[i_lo]), float(r_hi[i_hi])
    k_low_row, k_high_row = 2 + i_lo, 2 + i_hi
    if not k_lo >= lo:
        k_lo, k_low_row = lo, low_row
    if not k_hi <= hi:
        k_hi, k_high_row = hi, high_row
    if k_lo <= k_hi:
        return SoftnessBounds(k_lo, k_hi, k_low_row, k_high_row, False, tuple(dropped))
    # the arm cannot follow whatever γ̈: violate its rows the least
    lines = ViolationLines.of(rows, slice(2, None))
    s = lines.least_violation(lo, hi)
    worst = lines.row_violations(s)
    dropped += (2 + np.flatnonzero(worst > 1e-12)).tolist()
    worst_row = 2 + int(worst.argmax())
    return SoftnessBounds(s, s, worst_row, worst_row, True, tuple(dropped))


def _binding_name(names: tuple[str, ...], row: int, violated: bool) -> str:
    if row == NO_ROW:
        return ""
    if row == HOLD_ROW:
        return "hold"
    return f"{names[row]} (violated)" if violated else names[row]


def maximise_softness(
    ds: SoftCatchingDS,
    xi: np.ndarray,
    xi_dot: np.ndarray,
    obj: ObjectState,
    gamma: float,
    gamma_dot: float,
    limits: KinematicLimits,
    params: SoftnessParams,
    position_feasible: Callable[[np.ndarray], np.ndarray] | None = None,
    bisection_steps: int = 20,
    kernel: str = "numpy",
) -> SoftnessStep:
    """The γ̈ of Table 3.1, exactly: a 1-D problem with linear rows, so an interval
    intersection (every row's γ̈ interval at once), then a line search for Alg-1-8.

    ``position_feasible`` tests hand positions (N, 3) in the intercept frame (Alg-1-8) and
    returns N booleans (a `WorkspaceRegion` does). ``kernel`` "compiled" builds the rows and
    intersects them in one numba call (`controllers.softness_kernel`; the same answer to
    rounding), with a `WorkspaceRegion` also its first workspace test, "numpy" by
    `softness_rows` and `softness_bounds`.
    """
    inside_at_hi = None
    if box_ik_kernel.checked_kernel(kernel) == "compiled":
        region = position_feasible if isinstance(position_feasible, WorkspaceRegion) else None
        a, b, fields, inside_at_hi = softness_kernel.rows_and_bounds(
            ds, xi, xi_dot, obj, gamma, gamma_dot, limits, params, region
        )
        bounds = SoftnessBounds(*fields)
        n_rows = 2 + 2 * limits.velocity_gain.shape[0]
    else:
        rows = softness_rows(ds, xi, xi_dot, obj, gamma, gamma_dot, limits, params)
        a, b, n_rows = rows.a, rows.b, rows.c.size
        bounds = softness_bounds(rows, gamma_dot, params.dt)
    names = row_names(n_rows)
    lo, hi = bounds.lo, bounds.hi
    low_name = _binding_name(names, bounds.low_row, bounds.violated)
    high_name = _binding_name(names, bounds.high_row, bounds.violated)
    dropped = [names[row] for row in bounds.dropped]
    choice, binding = hi, high_name

    dt = params.dt

    def positions(s: np.ndarray) -> np.ndarray:
        return xi + dt * (xi_dot + dt * (a + np.outer(s, b)))

    if inside_at_hi is None and position_feasible is not None:
        inside_at_hi = position_feasible((xi + dt * (xi_dot + dt * (a + hi * b)))[None])[0]
    if inside_at_hi is not None and not inside_at_hi:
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
