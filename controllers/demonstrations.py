"""The fastest kinematically feasible demonstrations of thesis Table 3.4 (Alg-2-1 … Alg-2-4).

From a fixed start posture the end-effector moves along the straight line to an attractor
r_D, at every step as fast as the joints allow:

    max_{q̈[i+1]}  speed along the line
    s.t.  -q̈_max <= q̈[i+1] <= q̈_max                                   (Alg-2-1)
          -q̇_max <= q̇[i+1] <= q̇_max                                   (Alg-2-2)
          q̇[i+1] = q̇[i] + Δt q̈[i+1]                                   (Alg-2-3)
          J(q[i]) q̇[i+1] parallel to r_D - ξ[i]                         (Alg-2-4)

Per step this is a small box-constrained QP in (q̇[i+1], s) (`controllers.box_qp`):

    min  W |J q̇' - s u|² / 2 + λ |q̇' - q̇|² / 2 - s     u = (r_D - ξ) / |r_D - ξ|

with box constraints from Alg-2-1/2-2/2-3, the position limits through Eq. 4.5.3, and
0 <= s <= √(2 a_brake |r_D - ξ|). The direction condition Alg-2-4 is the heavily weighted
first term (so the QP stays feasible near singularities, where the line cannot be followed
exactly); the small λ term picks the smoothest of the fastest joint motions. The speed cap
is our addition: the thesis' rule is greedy and would cross r_D at full speed, while a
demonstration for a DS with its attractor at r_D has to come to rest there.

The forward kinematics and the Jacobian are callables, so this module does not depend on
MuJoCo; ξ̈ = J̇q̇ + Jq̈ uses a directional finite difference of J for J̇q̇.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from controllers.box_qp import solve_box_qp
from controllers.velocity_ik import JointLimits, joint_velocity_bounds

ForwardKinematics = Callable[[np.ndarray], np.ndarray]  # q -> end-effector position (3,)
Jacobian = Callable[[np.ndarray], np.ndarray]  # q -> positional Jacobian (3, m)


@dataclasses.dataclass(frozen=True)
class DemonstrationParams:
    """Step, acceleration limits and stopping rule of the demonstration generator."""

    qdd_max: float | tuple[float, ...] = 10.0  # rad/s², our choice: the thesis gives none
    dt: float = 0.002  # s, the control period of the arm
    braking_acceleration: float = 6.0  # m/s² of the speed cap near r_D
    tolerance: float = 1e-3  # m, ε of the loop condition
    max_duration: float = 4.0  # s, a demonstration that has not arrived by then is dropped
    direction_weight: float = 1e4
    smoothing: float = 1e-3

    def __post_init__(self) -> None:
        if not np.all(np.asarray(self.qdd_max) > 0):
            raise ValueError("qdd_max must be positive")
        for name in ("dt", "braking_acceleration", "tolerance", "max_duration"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be positive and finite, got {value}")


class Demonstration(NamedTuple):
    """One demonstration, sampled every dt. Positions are in the robot's base frame."""

    t: np.ndarray  # (T,)
    q: np.ndarray  # (T, m)
    qd: np.ndarray  # (T, m)
    x: np.ndarray  # (T, 3) end-effector position ξ
    xd: np.ndarray  # (T, 3) ξ̇ = J q̇
    xdd: np.ndarray  # (T, 3) ξ̈ = J̇ q̇ + J q̈
    attractor: np.ndarray  # (3,) r_D
    reached: bool


def _jdot_qdot(jacobian: Jacobian, q: np.ndarray, qd: np.ndarray, jac: np.ndarray) -> np.ndarray:
    speed = float(np.linalg.norm(qd))
    if speed == 0.0:
        return np.zeros(jac.shape[0])
    h = 1e-6 / speed
    return (jacobian(q + h * qd) - jac) @ qd / h


def fastest_demonstration(
    forward_kinematics: ForwardKinematics,
    jacobian: Jacobian,
    q0: np.ndarray,
    attractor: np.ndarray,
    limits: JointLimits,
    params: DemonstrationParams | None = None,
) -> Demonstration:
    """Run Table 3.4 from rest at q0 to the attractor r_D."""
    params = params or DemonstrationParams()
    q = np.asarray(q0, dtype=float).copy()
    target = np.asarray(attractor, dtype=float)
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(target))):
        raise ValueError("q0 and the attractor must be finite")
    m = q.size
    qd = np.zeros(m)
    accel = np.broadcast_to(np.asarray(params.qdd_max, dtype=float), (m,))
    mu = 1.0 / params.dt  # Eq. 4.5.3 with the largest gain an Euler step allows
    g = np.zeros(m + 1)
    g[m] = -1.0
    qs, qds, xs, xds, xdds = [q.copy()], [qd.copy()], [], [], []
    jac = jacobian(q)
    xs.append(forward_kinematics(q))
    xds.append(np.zeros(3))
    xdds.append(np.zeros(3))
    n_steps = round(params.max_duration / params.dt)
    reached = False
    for _ in range(n_steps):
        offset = target - xs[-1]
        distance = float(np.linalg.norm(offset))
        if distance < params.tolerance:
            reached = True
            break
        u = offset / distance
        # Rows of the direction residual J q̇' - s u, as a linear map of (q̇', s).
        residual = np.hstack([jac, -u[:, None]])
        H = params.direction_weight * residual.T @ residual
        H[:m, :m] += params.smoothing * np.eye(m)
        H[m, m] += 1e-9
        g[:m] = -params.smoothing * qd
        pos_low, pos_high = joint_velocity_bounds(q, limits, mu)
        low = np.append(np.maximum(pos_low, qd - params.dt * accel), 0.0)
        high = np.append(
            np.minimum(pos_high, qd + params.dt * accel),
            np.sqrt(2.0 * params.braking_acceleration * distance),
        )
        low[:m] = np.minimum(low[:m], high[:m])  # a joint beyond its speed bound brakes
        qd_next = solve_box_qp(H, g, low, high)[:m]
        qdd = (qd_next - qd) / params.dt
        qd = qd_next
        q = q + params.dt * qd
        jac = jacobian(q)
        qs.append(q.copy())
        qds.append(qd.copy())
        xs.append(forward_kinematics(q))
        xds.append(jac @ qd)
        xdds.append(_jdot_qdot(jacobian, q, qd, jac) + jac @ qdd)
    t = params.dt * np.arange(len(qs))
    return Demonstration(
        t, np.array(qs), np.array(qds), np.array(xs), np.array(xds), np.array(xdds), target, reached
    )


def random_attractors(
    forward_kinematics: ForwardKinematics,
    limits: JointLimits,
    rng: np.random.Generator,
    n: int,
    accept: Callable[[np.ndarray], bool],
    fraction_of_range: float = 0.8,
    max_tries: int = 100_000,
) -> np.ndarray:
    """n reachable attractors: images of random postures that ``accept`` keeps (Table 3.4,
    step 1). Postures are drawn uniformly within ``fraction_of_range`` of the joint range."""
    centre = 0.5 * (limits.q_min + limits.q_max)
    half = 0.5 * fraction_of_range * (limits.q_max - limits.q_min)
    out: list[np.ndarray] = []
    for _ in range(max_tries):
        if len(out) == n:
            break
        x = forward_kinematics(rng.uniform(centre - half, centre + half))
        if accept(x):
            out.append(x)
    if len(out) < n:
        raise ValueError(f"only {len(out)} of {n} attractors found: the acceptance is too strict")
    return np.array(out)
