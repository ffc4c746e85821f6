"""The joint-acceleration box that KUKA's published joint torque limits allow at a posture.

The rigid-body dynamics τ = M(q) q̈ + b(q, q̇) (b: Coriolis, centrifugal and gravity torques,
armature included in M) map an acceleration box |q̈_j| ≤ a_j into torques. The box is
feasible when every corner is: the worst corner for joint i has s_j = sign(M_ij b_i), so

    max_s |Σ_j M_ij s_j a_j + b_i| = Σ_j |M_ij| a_j + |b_i| ≤ τ_max,i   for every i,

i.e. |M| a ≤ τ_max − |b| (|M| elementwise). Any box inside the torque polytope obeys this,
and so does every acceleration inside such a box (the torques are affine in q̈).

Method (ours; the issue offers "per joint with the others held, or the largest box inside
the torque polytope"): the *shape* is the per-joint bound with the other joints' accelerations
held at zero, a⁰_j = min_i (τ_max,i − |b_i|) / |M_ij|; the box is that shape scaled by the
largest s ≤ 1 with |M| s a⁰ ≤ τ_max − |b|. At s the constraint of some joint is tight, so a
larger box of the same shape exceeds that joint's torque limit at one corner.

A safety factor then shrinks the box (`ACCELERATION_SAFETY`): what it leaves of the torque is
the joint controller's authority for feedback and for disturbances the model does not see.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable

import numpy as np

from controllers.box_ik_kernel import checked_kernel, jit

ACCELERATION_SAFETY = 0.8
"""Share of the feasible box the controllers may plan with (ours: the remaining fifth of the
inertial torque at a corner stays with the joint controller's feedback and the unmodelled
contact forces; the thesis states no acceleration bound, KUKA publishes torques only)."""

_NO_COUPLING = 1e-12  # kg m²: below any link's inertia (ours, avoids dividing by zero)


def acceleration_box(
    mass_matrix: np.ndarray,
    bias: np.ndarray,
    torque_limits: np.ndarray,
    safety: float = ACCELERATION_SAFETY,
    checked: bool = True,
    kernel: str = "numpy",
) -> np.ndarray:
    """Half-widths a (rad/s², shape (n,)) of the box |q̈| ≤ a whose every corner needs torques
    within ``torque_limits`` under τ = M q̈ + b, times ``safety`` (see the module docstring).

    Zero on every joint when the bias alone exceeds a torque limit (no box is feasible).
    ``checked=False`` skips the array checks (about half the call's cost): the per-step
    calls with the model's own arrays (`app.sim.robot.Arm`: shapes and signs fixed when the
    arm was built, the state's finiteness checked by the simulation). ``kernel``
    "compiled": one numba call (`_compiled_box`), the same box to rounding.
    """
    if not 0.0 < safety <= 1.0:
        raise ValueError(f"safety must be in (0, 1], got {safety}")
    if checked:
        mass_matrix, bias, torque_limits = _checked(mass_matrix, bias, torque_limits)
    if checked_kernel(kernel) == "compiled":
        box = np.empty(torque_limits.shape[0])
        _compiled_box()(np.ascontiguousarray(mass_matrix), bias, torque_limits, safety, box)
        return box
    reserve = torque_limits - np.abs(bias)
    if float(reserve.min()) <= 0.0:
        return np.zeros_like(reserve)
    single = single_joint_bounds(mass_matrix, reserve)
    scale = float((reserve / ((np.abs(mass_matrix) + _NO_COUPLING) @ single)).min())
    return (safety * min(1.0, scale)) * single


def single_joint_bounds(mass_matrix: np.ndarray, reserve: np.ndarray) -> np.ndarray:
    """a⁰_j = min_i reserve_i / |M_ij| (rad/s²): joint j's acceleration bound with the other
    joints' accelerations held at zero, ``reserve`` the torque left to each joint (N m)."""
    # |M_ij| plus a tiny inertia: a joint that does not load joint i is unbounded by it.
    return (reserve[:, None] / (np.abs(mass_matrix) + _NO_COUPLING)).min(axis=0)


@functools.cache
def _compiled_box() -> Callable:
    return jit(_box)


def _box(mass_matrix, bias, torque_limits, safety, box):
    """Writes `acceleration_box`'s half-widths into ``box``, loop by loop."""
    n = box.shape[0]
    reserve = np.empty(n)
    for i in range(n):
        reserve[i] = torque_limits[i] - abs(bias[i])
        if reserve[i] <= 0.0:  # the bias alone exceeds a limit: no box
            box[:] = 0.0
            return
    for j in range(n):  # single_joint_bounds
        box[j] = math.inf
        for i in range(n):
            box[j] = min(box[j], reserve[i] / (abs(mass_matrix[i, j]) + _NO_COUPLING))
    scale = 1.0
    for i in range(n):
        load = 0.0
        for j in range(n):
            load += (abs(mass_matrix[i, j]) + _NO_COUPLING) * box[j]
        scale = min(scale, reserve[i] / load)
    for j in range(n):
        box[j] *= safety * scale


def _checked(
    mass_matrix: np.ndarray, bias: np.ndarray, torque_limits: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    M = np.asarray(mass_matrix, dtype=float)
    b = np.asarray(bias, dtype=float)
    tau = np.asarray(torque_limits, dtype=float)
    n = tau.shape[0] if tau.ndim == 1 else -1
    if M.shape != (n, n) or b.shape != (n,):
        raise ValueError(
            f"mass matrix {M.shape}, bias {b.shape} and torque limits {tau.shape} must agree"
        )
    if not (np.all(np.isfinite(M)) and np.all(np.isfinite(b)) and np.all(tau > 0)):
        raise ValueError("mass matrix and bias must be finite, torque limits positive")
    return M, b, tau
