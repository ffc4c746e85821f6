"""The MuJoCo simulation: physics at 1 kHz, controllers at 500 Hz, mouse springs, resets.

`Simulation` owns the MjModel/MjData pair. Only the physics loop calls its methods;
GUI callbacks queue commands instead (see `app.runtime.commands`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence

import mujoco
import numpy as np

from app.sim.joint_control import JointControlMode
from app.sim.robot import Arm
from app.sim.scene_builder import ArmPlacement, add_home_keyframe
from app.sim.tracking import TrackingRecorder
from controllers.timing import CONTROL_PERIOD

MAX_SPRING_FORCE = 400.0
"""Cap on the mouse spring's force (N), so a wild drag cannot blow the simulation up (ours:
enough to push an arm against its servos, small enough for the explicit spring force)."""


@dataclasses.dataclass
class MouseSpring:
    """A spring from a point on a body to a target point, like MuJoCo's ctrl-drag.

    The force at the grab point p is k (target - p) - c ṗ (N). The damping is capped for
    light bodies (fingers) so that the explicit force stays stable at the physics step.
    """

    body_id: int
    local_point: np.ndarray
    target: np.ndarray
    stiffness: float = 400.0  # N/m (ours: a 10 cm pull gives 40 N, a firm push)
    damping: float = 40.0  # N s/m (ours: damps the pull within a few tenths of a second)


Controller = Callable[["Simulation"], None]


class Simulation:
    """A compiled scene with its arms, stepping physics and calling a controller at 500 Hz."""

    def __init__(
        self,
        spec: mujoco.MjSpec,
        placements: Sequence[ArmPlacement],
        seed: int = 0,
        control_dt: float = CONTROL_PERIOD,
        joint_control: JointControlMode = "position",
    ) -> None:
        add_home_keyframe(spec, placements)
        self.model = spec.compile()
        if self.model.opt.timestep > control_dt:
            raise ValueError("the physics step must not be longer than the control period")
        self.substeps = max(1, round(control_dt / self.model.opt.timestep))
        self.control_dt = self.substeps * self.model.opt.timestep
        self.data = mujoco.MjData(self.model)
        self.arms = [Arm(self.model, self.data, p.prefix, joint_control) for p in placements]
        self.placements = list(placements)
        self.seed = seed
        self.rng = np.random.default_rng(seed)
        self.controller: Controller | None = None
        self.after_step: Controller | None = None
        """Called after each control period's physics (measurements of what happened)."""
        self.spring: MouseSpring | None = None
        self.tracking: TrackingRecorder | None = None
        """Samples the arms' tracking after each step once `start_tracking` was called."""
        self.control_steps = 0
        self._home_key = self.model.key("home").id
        self.reset()

    @property
    def time(self) -> float:
        return float(self.data.time)

    def reset(self, seed: int | None = None) -> None:
        """Back to the home keyframe, time zero, no spring; reseeds the generator."""
        mujoco.mj_resetDataKeyframe(self.model, self.data, self._home_key)
        for arm in self.arms:
            arm.joint_control.reset(arm.q)
            arm.set_hand_closure(0.0)
        mujoco.mj_forward(self.model, self.data)
        self.rng = np.random.default_rng(self.seed if seed is None else seed)
        self.spring = None
        self.tracking = None
        self.control_steps = 0

    def step(self) -> None:
        """One control period: the controller runs, the arms' joint controllers turn its
        references into torques, then the physics substeps."""
        if self.controller is not None:
            self.controller(self)
        for arm in self.arms:
            arm.apply_joint_control(self.control_dt)
        for _ in range(self.substeps):
            self._apply_spring()
            mujoco.mj_step(self.model, self.data)
        self.control_steps += 1
        if not self.is_finite():
            raise FloatingPointError(f"simulation state became non-finite at t={self.time:.3f}s")
        if self.tracking is not None:
            self.tracking.sample()
        if self.after_step is not None:
            self.after_step(self)

    def start_tracking(self) -> TrackingRecorder:
        """Record the arms' tracking from the next step on (an assessment's decisive phase)."""
        self.tracking = TrackingRecorder(self.arms)
        return self.tracking

    def is_finite(self) -> bool:
        d = self.data
        return bool(np.isfinite(d.qpos).all() and np.isfinite(d.qvel).all())

    # -- mouse perturbation ----------------------------------------------------------------
    def grab(self, body_id: int, world_point: np.ndarray) -> None:
        """Attach the mouse spring to ``body_id`` at ``world_point`` (world coordinates)."""
        if not 0 < body_id < self.model.nbody:
            raise ValueError(f"no movable body with id {body_id}")
        point = np.asarray(world_point, dtype=float)
        if point.shape != (3,) or not np.all(np.isfinite(point)):
            raise ValueError("grab point must be three finite numbers")
        R = self.data.xmat[body_id].reshape(3, 3)
        local = R.T @ (point - self.data.xpos[body_id])
        self.spring = MouseSpring(body_id, local, point.copy())

    def drag_to(self, world_point: np.ndarray) -> None:
        """Move the spring's far end; ignored when nothing is grabbed."""
        point = np.asarray(world_point, dtype=float)
        if point.shape != (3,) or not np.all(np.isfinite(point)):
            raise ValueError("drag point must be three finite numbers")
        if self.spring is not None:
            self.spring.target = point.copy()

    def release(self) -> None:
        self.spring = None
        self.data.xfrc_applied[:] = 0.0

    def grab_point(self) -> np.ndarray | None:
        """Current world position of the grabbed point, if any."""
        s = self.spring
        if s is None:
            return None
        R = self.data.xmat[s.body_id].reshape(3, 3)
        return self.data.xpos[s.body_id] + R @ s.local_point

    def _apply_spring(self) -> None:
        s = self.spring
        if s is None:
            return
        d, m = self.data, self.model
        p = self.grab_point()
        assert p is not None
        vel = np.zeros(6)
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_BODY, s.body_id, vel, 0)
        # mj_objectVelocity gives [ω, v] at the body frame's origin.
        point_vel = vel[3:] + np.cross(vel[:3], p - d.xpos[s.body_id])
        mass = float(m.body_subtreemass[s.body_id])
        damping = min(s.damping, 0.3 * mass / m.opt.timestep)  # c dt / m < 1: stable (ours)
        force = s.stiffness * (s.target - p) - damping * point_vel
        norm = float(np.linalg.norm(force))
        if norm > MAX_SPRING_FORCE:
            force *= MAX_SPRING_FORCE / norm
        d.xfrc_applied[:] = 0.0
        d.xfrc_applied[s.body_id, :3] = force
        d.xfrc_applied[s.body_id, 3:] = np.cross(p - d.xipos[s.body_id], force)
