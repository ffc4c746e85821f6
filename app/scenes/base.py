"""What every scene provides: a model, a controller, a GUI panel and camera presets."""

from __future__ import annotations

import abc
import dataclasses
from collections.abc import Callable
from typing import ClassVar

import mujoco
import numpy as np

from app.scene_builder import ArmPlacement
from app.simulation import Simulation
from controllers.joint_reference import JointReference


@dataclasses.dataclass(frozen=True)
class CameraPreset:
    position: tuple[float, float, float]
    look_at: tuple[float, float, float]


SceneChange = Callable[["Scene"], None]


@dataclasses.dataclass
class SceneGui:
    """What a scene's GUI panel may use: the viser server and a way to queue changes.

    ``submit(event, build)`` calls ``build()`` on the callback's thread: it validates the
    user's values (raising ValueError, which the user who sent them is shown) and returns
    the change to apply to the scene, which the physics loop then applies between steps.
    It returns whether the change was queued.
    """

    server: object
    submit: Callable[[object, Callable[[], SceneChange]], bool]


class Scene(abc.ABC):
    """A simulation plus the controllers that run it at 500 Hz."""

    name: ClassVar[str]
    title: ClassVar[str]
    description: ClassVar[str]
    joint_leash: ClassVar[float] = 0.02
    """How far (rad) the servo reference may run ahead of the joints (see JointReference)."""

    def __init__(self, seed: int = 0) -> None:
        spec, placements = self.build()
        self.sim = Simulation(spec, placements, seed=seed)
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

    def add_gui(self, gui: SceneGui) -> None:
        """Scene-specific GUI widgets (inside a folder the server removes on scene change)."""

    def update_view(self, server: object) -> None:
        """Refresh scene-specific overlays; called from the physics loop at render rate."""

    def script_actions(self) -> dict[str, Callable[..., None]]:
        """Named actions a recording script may call (keyword arguments from the script)."""
        return {"reset": self.reset}

    def default_script(self) -> list[dict[str, object]]:
        """The actions of a recording made without a script: something worth watching."""
        return []

    def camera_presets(self) -> dict[str, CameraPreset]:
        base = np.array(self.placements[0].base_position)
        centre = base + np.array([0.35, 0.0, 0.5])
        return {
            "Oblique": CameraPreset(tuple(centre + np.array([1.5, -1.3, 0.5])), tuple(centre)),
            "Front": CameraPreset(tuple(centre + np.array([2.0, 0.0, 0.4])), tuple(centre)),
            "Side": CameraPreset(tuple(centre + np.array([0.2, -2.0, 0.3])), tuple(centre)),
            "Top": CameraPreset(tuple(centre + np.array([0.01, 0.0, 2.6])), tuple(centre)),
        }
