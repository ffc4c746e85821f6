"""One arm inside a compiled MuJoCo model: its joints, servos, kinematics and tool.

`Arm` is a view on (MjModel, MjData) selected by the arm's name prefix. Kinematics come
from MuJoCo: site poses, the 6x7 Jacobian (linear rows first, then angular), its time
derivative (``mj_jacDot``) and the joint limits read from the model.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import mujoco
import numpy as np

from app.sim.joint_control import JointController, JointControlMode
from app.sim.robot_models import HAND_FINGERS
from controllers.box_ik_kernel import selected_kernel
from controllers.torque_limits import ACCELERATION_SAFETY, acceleration_box
from controllers.velocity_ik import JointLimits

N_JOINTS = 7


class Pose(NamedTuple):
    """A site pose in world coordinates."""

    position: np.ndarray
    rotation: np.ndarray


def _consecutive(indices: list[int]) -> slice:
    if indices != list(range(indices[0], indices[0] + len(indices))):
        raise ValueError(f"an arm's joints must be consecutive in the model, got {indices}")
    return slice(indices[0], indices[0] + len(indices))


class Arm:
    """Joints, joint controller and kinematics of one arm (and its hand) selected by ``prefix``.

    The arm's actuators are torque motors clamped to KUKA's published torque limits; the
    `JointController` (``joint_control``, in the scene's mode) computes their torques at 500 Hz
    from the joint reference that ``command`` sets.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        prefix: str,
        joint_control: JointControlMode = "position",
    ) -> None:
        self.model = model
        self.data = data
        self.prefix = prefix
        joints = [model.joint(f"{prefix}joint{i + 1}") for i in range(N_JOINTS)]
        # An arm's joints are consecutive in qpos and qvel: slices index them without copies.
        self.qpos_adr = _consecutive([int(j.qposadr[0]) for j in joints])
        self.dof_adr = _consecutive([int(j.dofadr[0]) for j in joints])
        self.actuator_ids = np.array(
            [model.actuator(f"{prefix}servo{i + 1}").id for i in range(N_JOINTS)]
        )
        self.q_min = np.array([j.range[0] for j in joints])
        self.q_max = np.array([j.range[1] for j in joints])
        self.qd_max = np.array(model.numeric(f"{prefix}joint_speed_limits").data)
        # KUKA's published joint torque limits, the actuators' force ranges (robot_models).
        self.torque_limits = model.actuator_forcerange[self.actuator_ids, 1].copy()
        self.body_ids = np.array([model.body(f"{prefix}link{i + 1}").id for i in range(N_JOINTS)])
        self.tool_site = self._tool_site()
        self.finger_actuators = self._finger_actuators()
        self._jac = np.zeros((6, model.nv))
        self._jac_dot = np.zeros((6, model.nv))
        self._full_m = np.zeros((model.nv, model.nv))
        self._kernel = selected_kernel()  # of the acceleration box
        self.joint_control = JointController(self.q, self.qd_max, self.torque_limits, joint_control)

    def limits(self, margin: float = 0.02) -> JointLimits:
        """Position and speed limits for the IK; ``margin`` (rad) shrinks the position ones."""
        return JointLimits(self.q_min, self.q_max, self.qd_max, margin=margin)

    def _tool_site(self) -> int:
        for name in ("hand/palm", "tool/tool_tip", "flange"):
            site_id = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, self.prefix + name)
            if site_id >= 0:
                return site_id
        raise ValueError(f"arm {self.prefix!r} has no flange site")

    def _finger_actuators(self) -> np.ndarray:
        ids = [
            mujoco.mj_name2id(
                self.model, mujoco.mjtObj.mjOBJ_ACTUATOR, f"{self.prefix}hand/finger{i}_{part}"
            )
            for i in range(HAND_FINGERS)
            for part in ("proximal", "distal")
        ]
        return np.array([i for i in ids if i >= 0], dtype=int)

    @property
    def has_hand(self) -> bool:
        return self.finger_actuators.size > 0

    # -- state -----------------------------------------------------------------------------
    @property
    def q(self) -> np.ndarray:
        return self.data.qpos[self.qpos_adr].copy()

    @property
    def qd(self) -> np.ndarray:
        return self.data.qvel[self.dof_adr].copy()

    def set_state(self, q: np.ndarray, qd: np.ndarray | None = None) -> None:
        """Write joint positions (and velocities) directly; call ``mj_forward`` after."""
        self.data.qpos[self.qpos_adr] = q
        self.data.qvel[self.dof_adr] = 0.0 if qd is None else qd

    # -- kinematics ------------------------------------------------------------------------
    def site_pose(self, site_id: int | None = None) -> Pose:
        site = self.tool_site if site_id is None else site_id
        return Pose(
            self.data.site_xpos[site].copy(), self.data.site_xmat[site].reshape(3, 3).copy()
        )

    def jacobian(self, site_id: int | None = None) -> np.ndarray:
        """6x7 Jacobian of the site (rows: linear velocity, then angular velocity)."""
        site = self.tool_site if site_id is None else site_id
        mujoco.mj_jacSite(self.model, self.data, self._jac[:3], self._jac[3:], site)
        return self._jac[:, self.dof_adr].copy()

    def jacobian_dot(self, site_id: int | None = None) -> np.ndarray:
        """6x7 time derivative of the site Jacobian at the current velocities."""
        site = self.tool_site if site_id is None else site_id
        jdot = self._jac_dot
        mujoco.mj_jacDot(
            self.model,
            self.data,
            jdot[:3],
            jdot[3:],
            self.data.site_xpos[site],
            self.model.site_bodyid[site],
        )
        return jdot[:, self.dof_adr].copy()

    def mass_matrix(self) -> np.ndarray:
        """The arm's 7x7 block of M(q) (armature included; the hand's mass enters it),
        as of the last ``mj_forward`` or physics step."""
        mujoco.mj_fullM(self.model, self.data, self._full_m)
        return self._full_m[self.dof_adr, self.dof_adr]

    def acceleration_box(self, safety: float = ACCELERATION_SAFETY) -> np.ndarray:
        """The joint-acceleration box (rad/s², shape (7,)) KUKA's torque limits allow at the
        current posture and velocity (`controllers.torque_limits.acceleration_box`).

        The bias is MuJoCo's ``qfrc_bias`` (Coriolis, centrifugal and gravity): on the real
        robot the motors carry gravity, so the box holds for it; the simulated links' gravity
        compensation (``gravcomp``) makes it conservative for the simulated actuators.
        """
        bias = self.data.qfrc_bias[self.dof_adr]
        return acceleration_box(
            self.mass_matrix(), bias, self.torque_limits, safety, checked=False, kernel=self._kernel
        )

    # -- commands --------------------------------------------------------------------------
    def command(self, q_des: np.ndarray, qd_des: np.ndarray) -> None:
        """Send a joint position/velocity reference (rad, rad/s) to the joint controller."""
        self.joint_control.set_reference(q_des, qd_des)

    def apply_joint_control(self, dt: float) -> None:
        """The joint controller's torques for the next ``dt`` (s) into the arm's actuators."""
        d = self.data
        self.data.ctrl[self.actuator_ids] = self.joint_control.torques(
            d.qpos[self.qpos_adr],
            d.qvel[self.dof_adr],
            self.mass_matrix(),
            d.qfrc_bias[self.dof_adr],
            d.qfrc_passive[self.dof_adr],
            dt,
        )

    def set_hand_closure(self, closure: float) -> None:
        """Hand closure in [0, 1]: 0 open (digits nearly flat), 1 closed (curled over the palm)."""
        if not self.has_hand:
            return
        self.data.ctrl[self.finger_actuators] = hand_joint_targets(closure)

    def hand_closure(self) -> float:
        """Current closure estimated from the proximal finger joints, in [0, 1]."""
        if not self.has_hand:
            return 0.0
        angles = [
            self.data.joint(f"{self.prefix}hand/finger{i}_proximal").qpos[0]
            for i in range(HAND_FINGERS)
        ]
        return float(np.clip((np.mean(angles) - _OPEN[0]) / (_CLOSED[0] - _OPEN[0]), 0, 1))


# (ours) Allegro-like flexion (proximal, distal): open is a relaxed, nearly flat hand, so
# the closing starts when the object arrives, not from a pre-formed cage; closed curls the
# digits over the palm, on a 6 cm ball they stop short of this target.
_OPEN = np.array([0.15, 0.1])
_CLOSED = np.array([1.5, 1.2])
_HAND_OPEN = np.tile(_OPEN, HAND_FINGERS)
_HAND_TRAVEL = np.tile(_CLOSED - _OPEN, HAND_FINGERS)


def hand_joint_targets(closure: float) -> np.ndarray:
    """Finger joint targets (proximal, distal per finger) for a closure in [0, 1]."""
    c = float(closure)
    c = min(max(c, 0.0), 1.0) if math.isfinite(c) else 0.0  # scalar math: called at 500 Hz
    return _HAND_OPEN + c * _HAND_TRAVEL
