"""A headless task: a scene's MuJoCo build, its 500 Hz control glue, scripted actions,
telemetry and camera presets. No viser here: the browser panel, recordings, assessments
and tests all drive this same object."""

from __future__ import annotations

import abc
import dataclasses
from collections.abc import Callable
from typing import ClassVar

import mujoco
import numpy as np

from app.core.history import TelemetryHistory
from app.sim.joint_control import JointControlMode
from app.sim.scene_builder import ArmPlacement
from app.sim.simulation import Simulation
from controllers.joint_reference import JointReference

HISTORY_SECONDS = 10.0
"""s of telemetry a task keeps for the plots: the longest plot window of the panel."""


@dataclasses.dataclass(frozen=True)
class CameraPreset:
    position: tuple[float, float, float]
    look_at: tuple[float, float, float]


class Task(abc.ABC):
    """A simulation plus the controllers that run it at 500 Hz."""

    name: ClassVar[str]
    title: ClassVar[str]
    description: ClassVar[str]
    joint_leash: ClassVar[float] = 0.02
    """How far (rad) the servo reference may run ahead of the joints (see JointReference)."""
    joint_control: ClassVar[JointControlMode] = "position"
    """The arms' joint control mode (`app.sim.joint_control`): the thesis' robots ran in
    position mode in Chapter 3 (and 5), in FRI's joint impedance mode in Chapter 4; each task
    names its own."""

    def __init__(self, seed: int = 0) -> None:
        spec, placements = self.build()
        self.sim = Simulation(spec, placements, seed=seed, joint_control=self.joint_control)
        self.sim.controller = self.control
        self.placements: list[ArmPlacement] = placements
        self.joint_refs = [JointReference(arm.q, self.joint_leash) for arm in self.sim.arms]
        self.setup()
        self.on_reset()

    @abc.abstractmethod
    def build(self) -> tuple[mujoco.MjSpec, list[ArmPlacement]]:
        """The scene's MuJoCo spec and arm placements."""

    @abc.abstractmethod
    def control(self, sim: Simulation) -> None:
        """One 500 Hz controller step: read the state, write the servo commands."""

    def setup(self) -> None:
        """Create the controllers, once the simulation (and so the arms) exists."""

    def on_reset(self) -> None:
        """Re-initialise controller state after the simulation was reset."""

    @property
    def history_steps(self) -> int:
        """Control steps in HISTORY_SECONDS: the rows a telemetry history holds."""
        return round(HISTORY_SECONDS / self.sim.control_dt)

    def telemetry_history(self, columns: int) -> TelemetryHistory:
        """An empty per-step telemetry history of ``columns`` numbers a step, holding
        HISTORY_SECONDS of control steps (the plots read it whole, ten times a second)."""
        return TelemetryHistory(self.history_steps, columns)

    def reset(self) -> None:
        self.sim.reset()
        for ref, arm in zip(self.joint_refs, self.sim.arms, strict=True):
            ref.reset(arm.q)
        self.on_reset()

    def command_joint_velocities(self, index: int, qdot: np.ndarray) -> None:
        """Integrate an IK velocity into arm ``index``'s joint reference and send both."""
        arm = self.sim.arms[index]
        q_ref = self.joint_refs[index].advance(arm.q, qdot, self.sim.control_dt)
        arm.command(q_ref, qdot)

    def script_actions(self) -> dict[str, Callable[..., None]]:
        """Named actions a recording script may call (keyword arguments from the script)."""
        return {"reset": self.reset}

    def default_script(self) -> list[dict[str, object]]:
        """The actions of a recording made without a script: something worth watching."""
        return []

    def view_centre(self) -> np.ndarray:
        """What the base camera presets look at (world, m; ours: in front of the shoulder,
        where a reaching hand works)."""
        return np.asarray(self.placements[0].base_position) + np.array([0.35, 0.0, 0.5])

    view_distance: ClassVar[float] = 2.0
    """How far (m) the base presets stand from the centre (ours: the arm fills the view)."""

    def scene_camera_presets(self) -> dict[str, CameraPreset]:
        """This scene's own views; one named like a base preset replaces it."""
        return {}

    def camera_presets(self) -> dict[str, CameraPreset]:
        """Every scene's base set (Oblique, Front, Side, Top) plus its own views."""
        centre, d = self.view_centre(), self.view_distance
        # Directions in units of view_distance (ours: framed by eye, the arm in full view).
        offsets = {
            "Oblique": (0.5, -0.45, 0.4),  # the default view: ~30° from above, little sky
            "Front": (1.0, 0.0, 0.2),
            "Side": (0.1, -1.0, 0.15),
            "Top": (0.005, 0.0, 1.3),
        }
        presets = {
            name: CameraPreset(tuple(centre + d * np.array(offset)), tuple(centre))
            for name, offset in offsets.items()
        }
        return {**presets, **self.scene_camera_presets()}
