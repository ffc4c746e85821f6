"""Task ``dual-reach``: two iiwa 7 arms, each hand following its own target, that never
collide (thesis §4.5).

The arms stand at Chapter 4's offset ([0.25, 1.5, −0.1] m, `app.sim.scene_builder.two_arms`,
arm-to-arm contact on in the physics). Each 500 Hz step both hands' first-order pose DS
(`controllers.task_space_ds`) give the desired twists ξ̇^R_i, and one centralized QP
(`app.sca.two_arm_ik.DualArmIK`, Eq. 4.5.2) turns them into both arms' joint velocities
within the joint limits (Eq. 4.5.3) and the self-collision row(s) of the chosen source:
``off``, ``learned`` (the boundary Γ learned from exact distances), ``exact`` (the exact
minimum distance through the same barrier) or ``pairs`` (mink-style rows, one per close
pair); solved by proxsuite or by the projection DS (Eq. 4.5.5). Telemetry per step: the
learned and exact Γ, the exact clearance and its witness points, the QP's time.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np

from app.core.parameters import finite_vector
from app.core.task import CameraPreset, Task
from app.sca.learning import BOUNDARY_MISSING, default_collision_source, shipped_boundary
from app.sca.rows import CollisionSource
from app.sca.two_arm_ik import DualArmIK, DualArmIKParams, IKSolver
from app.sim.scene_builder import ArmPlacement, two_arms
from app.sim.simulation import Simulation
from controllers.task_space_ds import PoseDSParams, pose_ds_twist

TARGET_RADIUS = 1.2
"""Targets farther than this from their arm's base are pulled back onto the sphere (m)
(ours: just beyond the iiwa 7's 1.27 m reach less the base-to-shoulder height)."""


@dataclasses.dataclass(frozen=True)
class DualReachParams:
    source: CollisionSource = "learned"
    solver: IKSolver = "proxsuite"
    ds: PoseDSParams = dataclasses.field(default_factory=PoseDSParams)


class DualReachTask(Task):
    name = "dual-reach"
    joint_control = "impedance"  # Chapter 4 (§4.6.2): FRI joint impedance mode
    title = "Two arms that never collide"
    description = (
        "Drag either target: each hand follows its own, through one QP for both arms that "
        "keeps them apart (Chapter 4.5). Switch the collision source off to see them collide; "
        "compare the learned boundary, the exact distance and per-pair rows."
    )

    def build(self) -> tuple[mujoco.MjSpec, list[ArmPlacement]]:
        return two_arms()

    def setup(self) -> None:
        self.boundary = shipped_boundary()
        source: CollisionSource = default_collision_source()
        self.params = DualReachParams(source=source)
        self.ik = DualArmIK(
            self.sim.model,
            self.sim.arms,
            DualArmIKParams(source=source, solver=self.params.solver),
            boundary=self.boundary,
        )
        self.history = self.telemetry_history(5)  # t, Γ learned, Γ exact, clearance, QP µs

    def on_reset(self) -> None:
        self.targets = [arm.site_pose() for arm in self.sim.arms]
        self.targets = [(p.copy(), R.copy()) for p, R in self.targets]
        self.telemetry = None
        self.closest = self.ik.geometry.closest(self.sim.data)
        self.closest_since_move = float(self.closest.distance[0])
        """m: the smallest clearance since the targets last moved (the swap's lesson)."""
        self.history.clear()

    def set_params(self, params: DualReachParams) -> None:
        if params.source == "learned" and self.boundary is None:
            raise ValueError(BOUNDARY_MISSING)
        if params.source != self.ik.params.source:
            self.ik.set_source(params.source)
        if params.solver != self.ik.params.solver:
            self.ik.set_solver(params.solver)
        self.params = params

    def base(self, index: int) -> np.ndarray:
        return np.asarray(self.placements[index].base_position, dtype=float)

    def set_target(self, index: int, position: np.ndarray, rotation: np.ndarray) -> None:
        """Arm ``index``'s hand target (world), pulled back within TARGET_RADIUS of its base."""
        offset = finite_vector(position, 3, f"target {index} position") - self.base(index)
        distance = float(np.linalg.norm(offset))
        if distance > TARGET_RADIUS:
            offset *= TARGET_RADIUS / distance
        self.targets[index] = (self.base(index) + offset, np.asarray(rotation, dtype=float))
        self.closest_since_move = float(self.closest.distance[0])

    def target_errors(self) -> list[float]:
        """Each hand's distance to its target position (m)."""
        return [
            float(np.linalg.norm(arm.site_pose().position - target))
            for arm, (target, _) in zip(self.sim.arms, self.targets, strict=True)
        ]

    def swap_targets(self) -> None:
        """Button and script action: each hand to where the other's target is (the arms must
        cross)."""
        (p0, R0), (p1, R1) = self.targets
        self.set_target(0, p1, R0)
        self.set_target(1, p0, R1)

    def move_targets(self, first: object, second: object) -> None:
        """Script action: both hands' target positions (world, m), orientations kept."""
        for index, position in enumerate((first, second)):
            self.set_target(index, finite_vector(position, 3, "target"), self.targets[index][1])

    def script_actions(self) -> dict:
        return {**super().script_actions(), "swap": self.swap_targets, "targets": self.move_targets}

    def default_script(self) -> list[dict[str, object]]:
        return [{"t": 0.5, "action": "swap"}]  # (ours) the arms must pass each other

    def control(self, sim: Simulation) -> None:
        twists = []
        for arm, (target, rotation) in zip(sim.arms, self.targets, strict=True):
            x, R = arm.site_pose()
            twists.append(pose_ds_twist(x, R, target, rotation, self.params.ds))
        step = self.ik.solve(sim.data, twists)
        for index in range(2):
            self.command_joint_velocities(index, step.qdot[7 * index : 7 * index + 7])
        self.telemetry = tel = step.telemetry
        # The IK measured the closest pair for its telemetry (same state): not a second time.
        self.closest = (
            step.closest if step.closest is not None else self.ik.geometry.closest(sim.data)
        )
        self.closest_since_move = min(self.closest_since_move, float(self.closest.distance[0]))
        self.history.append(
            (sim.time, tel.gamma_learned, tel.gamma_exact, float(self.closest.distance[0]),
             tel.solve_us)
        )  # fmt: skip

    def view_centre(self) -> np.ndarray:
        # (ours) over the space the two arms share, in front of the bases
        return 0.5 * (self.base(0) + self.base(1)) + np.array([0.5, 0.0, 0.4])

    view_distance = 1.9  # m (ours: both arms fill the view left of the panel)

    def scene_camera_presets(self) -> dict[str, CameraPreset]:
        centre = self.view_centre()  # from behind the bases, over the shared space
        return {"Behind": CameraPreset(tuple(centre + [-2.2, 0.0, 1.2]), tuple(centre))}
