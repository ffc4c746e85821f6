"""A stable first-order task-space dynamical system for reaching a pose.

Position: ẋ = -k_p (x - x*), scaled down uniformly when faster than v_max. The scaling
keeps the direction of the linear DS, so V = |x - x*|² / 2 still decreases strictly:
the system is globally asymptotically stable at x*.

Orientation: ω = -k_r log(R R*ᵀ)^∨, the rotation vector of the error rotation expressed
in the world frame, also saturated. With R_e = R R*ᵀ and Ṙ = [ω]× R, this gives
Ṙ_e = -k_r [log(R_e)]× R_e: the error angle decays exponentially about a fixed axis,
so R converges to R* from every orientation but the antipodal set (angle exactly π).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy.spatial.transform import Rotation


@dataclasses.dataclass(frozen=True)
class PoseDSParams:
    """Gains (1/s) and speed caps (m/s, rad/s) of the reaching DS."""

    position_gain: float = 3.0
    orientation_gain: float = 2.0
    max_speed: float = 0.6
    max_angular_speed: float = 1.5

    def __post_init__(self) -> None:
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"{field.name} must be finite and > 0, got {value}")


def norm3(v: np.ndarray) -> float:
    """‖v‖ of a vector as ``np.linalg.norm`` computes it (√(v·v), the same bits), without
    its dispatch (a third of its time)."""
    return math.sqrt(v.dot(v))


def _saturate(v: np.ndarray, limit: float) -> np.ndarray:
    norm = norm3(v)
    return v if norm <= limit else v * (limit / norm)


def cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b of two 3-vectors: ``np.cross``'s products and differences in the same order
    (so the same bits), without its axis handling (about 20 µs a call at 500 Hz)."""
    a0, a1, a2 = a.tolist()
    b0, b1, b2 = b.tolist()
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


_IDENTITY = np.eye(3)
_IDENTITY.flags.writeable = False


def aligning_rotation(current: np.ndarray, goal: np.ndarray) -> np.ndarray:
    """The smallest rotation (Rodrigues) turning unit vector ``current`` onto ``goal``;
    the identity when they coincide (or when either is zero)."""
    axis = cross3(current, goal)
    s, c = norm3(axis), min(max(float(current @ goal), -1.0), 1.0)
    if s < 1e-9:
        return np.eye(3)
    kx, ky, kz = (axis / s).tolist()
    K = np.array([[0.0, -kz, ky], [kz, 0.0, -kx], [-ky, kx, 0.0]])
    angle = np.arctan2(s, c)
    return _IDENTITY + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def rotation_error(R: np.ndarray, R_target: np.ndarray) -> np.ndarray:
    """Rotation vector (world frame) of R Rᵀ_target; zero when R equals R_target.

    The closed-form log map (scipy's Rotation costs ~100 µs per call at 500 Hz); near a
    half turn, where the skew part vanishes, it falls back to scipy.
    """
    E = (R @ R_target.T).tolist()  # scalar math below: this runs at 500 Hz
    cos = min(max(0.5 * (E[0][0] + E[1][1] + E[2][2] - 1.0), -1.0), 1.0)
    if cos < -0.99:
        return Rotation.from_matrix(np.array(E)).as_rotvec()
    sx, sy, sz = 0.5 * (E[2][1] - E[1][2]), 0.5 * (E[0][2] - E[2][0]), 0.5 * (E[1][0] - E[0][1])
    sin = math.hypot(sx, sy, sz)
    scale = math.atan2(sin, cos) / sin if sin > 1e-12 else 1.0
    return np.array([sx * scale, sy * scale, sz * scale])


def pose_ds_twist(
    x: np.ndarray,
    R: np.ndarray,
    x_target: np.ndarray,
    R_target: np.ndarray,
    params: PoseDSParams,
) -> np.ndarray:
    """Desired twist [ẋ, ω] (world frame) that moves (x, R) towards (x*, R*)."""
    v = _saturate(-params.position_gain * (x - x_target), params.max_speed)
    w = _saturate(-params.orientation_gain * rotation_error(R, R_target), params.max_angular_speed)
    return np.concatenate([v, w])
