"""The joint reference sent to the servos: an integrated IK velocity on a short leash.

q_ref ← clip(q_ref + q̇ dt, q - ℓ, q + ℓ). Integrating q̇ keeps position accuracy; the
leash ℓ bounds how far the reference may run ahead of the measured joints, so when a
person pushes the arm the servos resist with at most k_p ℓ and the task-space DS, which
runs on the measured state, brings the arm back once released (compliance).
"""

from __future__ import annotations

import numpy as np


class JointReference:
    def __init__(self, q: np.ndarray, leash: float = 0.02) -> None:
        if not (np.isfinite(leash) and leash > 0):
            raise ValueError("leash must be finite and > 0")
        self.leash = leash
        self.q_ref = np.array(q, dtype=float)

    def reset(self, q: np.ndarray) -> None:
        self.q_ref = np.array(q, dtype=float)

    def advance(self, q: np.ndarray, qdot: np.ndarray, dt: float) -> np.ndarray:
        # np.minimum(np.maximum(...)) is np.clip's result at a third of its overhead.
        self.q_ref = np.minimum(np.maximum(self.q_ref + dt * qdot, q - self.leash), q + self.leash)
        return self.q_ref.copy()
