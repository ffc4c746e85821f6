"""The 36-D input of the learned self-collision boundary and its joint Jacobian (thesis §4.5).

The authors' SCA boundary (SCA-Boundary-Learning, see SPEC.md) reads 6 points per arm —
mid base–shoulder, shoulder, mid upper arm, elbow, mid forearm, end-effector — as 3
coordinates each for two arms, all in one frame: here arm 0's base frame. (The thesis'
footnote implies 42-D; the authors' data code uses these 36, SPEC.md "garbled" list.)

For the iiwa the shoulder, elbow and wrist are the centres of joints 2, 4 and 6, i.e. the
origins of bodies ``link2``, ``link4`` and ``link6``; the end-effector is the arm's tool site
(the palm). With Γ a function of the features F(q), the SCA row needs
∇_qΓ = Σ_k J_{p_k}ᵀ ∂Γ/∂p_k = (∂F/∂q)ᵀ ∂Γ/∂F, which `SCAFeatures.__call__` provides as the
(36, 14) matrix ∂F/∂q (columns: arm 0's 7 joints, then arm 1's).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import mujoco
import numpy as np

from app.sim.robot import Arm

FEATURE_POINTS = (
    "mid base-shoulder",
    "shoulder",
    "mid upper arm",
    "elbow",
    "mid forearm",
    "end-effector",
)
N_FEATURES = 2 * 3 * len(FEATURE_POINTS)

_ANCHOR_BODIES = ("link2", "link4", "link6")  # shoulder, elbow, wrist (joint centres)
# Feature points as combinations of the anchors [base, shoulder, elbow, wrist, end-effector].
_POINTS_FROM_ANCHORS = np.array(
    [
        [0.5, 0.5, 0.0, 0.0, 0.0],
        [0.0, 1.0, 0.0, 0.0, 0.0],
        [0.0, 0.5, 0.5, 0.0, 0.0],
        [0.0, 0.0, 1.0, 0.0, 0.0],
        [0.0, 0.0, 0.5, 0.5, 0.0],
        [0.0, 0.0, 0.0, 0.0, 1.0],
    ]
)


class Features(NamedTuple):
    """The feature vector and its derivative wrt the two arms' joints."""

    values: np.ndarray  # (36,): arm 0's 6 points (x, y, z each), then arm 1's, arm 0's base frame
    jacobian: np.ndarray  # (36, 14): ∂values/∂[q₀, q₁]


class SCAFeatures:
    """Feature points of two arms in one model, read from its current kinematics."""

    def __init__(self, arms: Sequence[Arm]) -> None:
        if len(arms) != 2:
            raise ValueError(f"the SCA features need exactly two arms, got {len(arms)}")
        if arms[0].model is not arms[1].model or arms[0].data is not arms[1].data:
            raise ValueError("both arms must view the same MjModel and MjData")
        self.arms = tuple(arms)
        self.model, self.data = arms[0].model, arms[0].data
        model = self.model
        self._base = [model.body(f"{arm.prefix}base").id for arm in arms]
        self._anchors = [
            [model.body(f"{arm.prefix}{name}").id for name in _ANCHOR_BODIES] for arm in arms
        ]
        self._bodies = np.array(
            [[base, *anchors] for base, anchors in zip(self._base, self._anchors, strict=True)]
        )
        self._sites = np.array([arm.tool_site for arm in arms])
        self._anchor_buffer = np.empty((2, 5, 3))
        # Every anchor's positional Jacobian over all of the model's DoFs, both arms (the
        # base rows stay zero): MuJoCo writes into it, one product maps it to the points.
        self._anchor_jac = np.zeros((2, 5, 3, model.nv))
        self._arm_dofs = np.concatenate([np.arange(model.nv)[arm.dof_adr] for arm in arms])
        self._anchor_rows = [
            ((k, row), body)
            for k, bodies in enumerate(self._anchors)
            for row, body in enumerate(bodies, start=1)
        ]

    def _anchor_positions(self) -> np.ndarray:
        """[base, shoulder, elbow, wrist, end-effector] of both arms (2, 5, 3), in a buffer
        the next call overwrites."""
        data, anchors = self.data, self._anchor_buffer
        anchors[:, :4] = data.xpos[self._bodies]
        anchors[:, 4] = data.site_xpos[self._sites]
        return anchors

    def values(self) -> np.ndarray:
        """The (36,) feature vector only (no Jacobian), e.g. for labelling samples."""
        origin, rotation = self._frame()
        return ((_POINTS_FROM_ANCHORS @ self._anchor_positions() - origin) @ rotation).ravel()

    def _frame(self) -> tuple[np.ndarray, np.ndarray]:
        base = self._base[0]
        return self.data.xpos[base], self.data.xmat[base].reshape(3, 3)

    def __call__(self) -> Features:
        """Features and their Jacobian at the current state (after ``mj_forward``, or
        ``mj_kinematics`` and ``mj_comPos``: MuJoCo's Jacobians need both).

        A point of one arm does not move with the other arm's joints, so each anchor's
        Jacobian over all DoFs, restricted to the two arms' columns at the end, is the
        (36, 14) block matrix."""
        model, data = self.model, self.data
        origin, rotation = self._frame()
        jac = self._anchor_jac
        for (k, row), body in self._anchor_rows:  # an anchor is its body's origin
            mujoco.mj_jacBody(model, data, jac[k, row], None, body)
        for k, site in enumerate(self._sites.tolist()):
            mujoco.mj_jacSite(model, data, jac[k, 4], None, site)
        values = (_POINTS_FROM_ANCHORS @ self._anchor_positions() - origin) @ rotation
        # Rᵀ J for each point: the Jacobian of its coordinates in arm 0's base frame.
        points = (_POINTS_FROM_ANCHORS @ jac.reshape(2, 5, -1)).reshape(-1, 3, model.nv)
        jacobian = (rotation.T @ points).reshape(N_FEATURES, model.nv)[:, self._arm_dofs]
        return Features(values.ravel(), jacobian)


def feature_points(arms: Sequence[Arm]) -> tuple[np.ndarray, np.ndarray]:
    """One-shot (36,) features and (36, 14) ∂features/∂q of two arms; see `SCAFeatures`."""
    return tuple(SCAFeatures(arms)())
