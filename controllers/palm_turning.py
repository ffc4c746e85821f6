"""The palm's turn while catching (step 4 of the pipeline of thesis Fig. 3.2,
`app.catch.controller`): the first-order orientation DS

    ω = -k_R log(R R_dᵀ)

(the log map of `so3.rotation_error`; exponentially stable on SO(3) away from the antipodal
set), saturated at a largest angular speed and scaled down as a whole so that the joint
velocities M_ang ω the IK's map gives it use at most a share of each joint's speed bound
(ours: the rest is left for the catching motion).

``kernel`` "compiled" computes it in one numba call, the same ω to rounding (products summed
in index order); near a half turn, where the log map needs scipy, the numpy path answers.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable

import numpy as np

from controllers.box_ik_kernel import checked_kernel, jit
from controllers.so3 import rotation_error

HALF_TURN_COS = -0.99
"""cos of the turn below which `so3.rotation_error` hands the log map to scipy."""


def turning_velocity(
    R: np.ndarray,
    R_target: np.ndarray,
    turning_map: np.ndarray,
    qd_bound: np.ndarray,
    gain: float,
    max_speed: float,
    share: float,
    kernel: str = "numpy",
) -> np.ndarray:
    """ω (world frame, rad/s) turning R towards ``R_target``: -``gain`` log(R R_targetᵀ),
    at most ``max_speed``, and at most ``share`` of each joint's speed bound ``qd_bound``
    (m,) through the joint velocities ``turning_map`` ω (``turning_map``: the IK map's
    angular columns, m x 3)."""
    if checked_kernel(kernel) == "compiled":
        omega = np.empty(3)
        if compiled_turning()(R, R_target, turning_map, qd_bound, gain, max_speed, share, omega):
            return omega
    w = -gain * rotation_error(R, R_target)
    speed = math.hypot(*w.tolist())
    if speed > max_speed:
        w = w * (max_speed / speed)
    used = float(np.max(np.abs(turning_map @ w) / np.maximum(qd_bound, 1e-9)))
    return w * (share / used) if used > share else w


@functools.cache
def compiled_turning() -> Callable:
    """`_turning` compiled."""
    return jit(_turning)


def _turning(R, R_target, turning_map, qd_bound, gain, max_speed, share, out):
    """Writes ω into ``out``; False (nothing written) near a half turn."""
    E = np.empty((3, 3))  # R R_targetᵀ
    for i in range(3):
        for j in range(3):
            total = 0.0
            for k in range(3):
                total += R[i, k] * R_target[j, k]
            E[i, j] = total
    cos = min(max(0.5 * (E[0, 0] + E[1, 1] + E[2, 2] - 1.0), -1.0), 1.0)
    if cos < HALF_TURN_COS:
        return False
    sx, sy, sz = 0.5 * (E[2, 1] - E[1, 2]), 0.5 * (E[0, 2] - E[2, 0]), 0.5 * (E[1, 0] - E[0, 1])
    sin = math.sqrt(sx * sx + sy * sy + sz * sz)
    scale = -gain * (math.atan2(sin, cos) / sin if sin > 1e-12 else 1.0)
    out[0], out[1], out[2] = sx * scale, sy * scale, sz * scale
    speed = math.sqrt(out[0] * out[0] + out[1] * out[1] + out[2] * out[2])
    if speed > max_speed:
        for i in range(3):
            out[i] *= max_speed / speed
    used = 0.0
    for j in range(turning_map.shape[0]):
        joint = turning_map[j, 0] * out[0] + turning_map[j, 1] * out[1] + turning_map[j, 2] * out[2]
        used = max(used, abs(joint) / max(qd_bound[j], 1e-9))
    if used > share:
        for i in range(3):
            out[i] *= share / used
    return True
