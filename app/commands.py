"""Commands from the GUI to the physics loop.

viser runs GUI callbacks on a thread pool, so they never touch MjData: they validate the
user's input on the spot (a bad value raises ValueError there, with a message for the
user) and queue a command; the physics loop alone applies commands, between steps.
"""

from __future__ import annotations

import dataclasses
import queue
from collections.abc import Callable
from typing import TYPE_CHECKING, Protocol

import numpy as np
import viser.transforms as vtf

from app.runtime import validate_speed

if TYPE_CHECKING:
    from app.demo_app import DemoApp
    from app.scenes.base import Scene


class Command(Protocol):
    def apply(self, app: DemoApp) -> None: ...


def finite_vector(value: object, size: int, what: str) -> np.ndarray:
    """``value`` as a float array of ``size`` finite numbers, or a ValueError naming ``what``."""
    try:
        array = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ValueError(f"{what} must be {size} numbers, got {value!r}") from None
    if array.shape != (size,):
        raise ValueError(f"{what} must be {size} numbers, got {array.size}")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{what} must be finite, got {array.tolist()}")
    return array


def finite_pose(position: object, wxyz: object, what: str) -> tuple[np.ndarray, np.ndarray]:
    """A gizmo's (position, rotation matrix) from its position and wxyz quaternion, checked:
    finite numbers and a non-zero quaternion (normalised here), or a ValueError."""
    p = finite_vector(position, 3, f"{what} position")
    q = finite_vector(wxyz, 4, f"{what} orientation")
    norm = float(np.linalg.norm(q))
    if norm < 1e-9:
        raise ValueError(f"{what} orientation must be a non-zero quaternion")
    rotation = vtf.SO3(q / norm).as_matrix()
    return p, rotation


def in_range(value: object, low: float, high: float, what: str) -> float:
    """``value`` as a float in [low, high], or a ValueError that says the range."""
    try:
        number = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ValueError(f"{what} must be a number, got {value!r}") from None
    if not (np.isfinite(number) and low <= number <= high):
        raise ValueError(f"{what} must be between {low} and {high}, got {value!r}")
    return number


@dataclasses.dataclass(frozen=True)
class Play:
    def apply(self, app: DemoApp) -> None:
        app.runtime.play()


@dataclasses.dataclass(frozen=True)
class Pause:
    def apply(self, app: DemoApp) -> None:
        app.runtime.pause()


@dataclasses.dataclass(frozen=True)
class StepOnce:
    def apply(self, app: DemoApp) -> None:
        app.runtime.request_step()


@dataclasses.dataclass(frozen=True)
class Reset:
    def apply(self, app: DemoApp) -> None:
        app.scene.reset()


@dataclasses.dataclass(frozen=True)
class SetSpeed:
    speed: float

    def __post_init__(self) -> None:
        validate_speed(self.speed)

    def apply(self, app: DemoApp) -> None:
        app.runtime.set_speed(self.speed)


@dataclasses.dataclass(frozen=True)
class LoadScene:
    name: str

    def __post_init__(self) -> None:
        from app.scenes import SCENES

        if self.name not in SCENES:
            raise ValueError(f"unknown scene {self.name!r}; choose one of {sorted(SCENES)}")

    def apply(self, app: DemoApp) -> None:
        app.load_scene(self.name)


@dataclasses.dataclass(frozen=True)
class Grab:
    """Start a mouse perturbation: a spring from ``point`` on body ``body_id``."""

    body_id: int
    point: tuple[float, float, float]
    client_id: int | None = None

    def __post_init__(self) -> None:
        finite_vector(self.point, 3, "grab point")

    def apply(self, app: DemoApp) -> None:
        app.scene.sim.grab(self.body_id, np.asarray(self.point))
        app.drag_owner = self.client_id


@dataclasses.dataclass(frozen=True)
class DragTo:
    point: tuple[float, float, float]

    def __post_init__(self) -> None:
        finite_vector(self.point, 3, "drag point")

    def apply(self, app: DemoApp) -> None:
        app.scene.sim.drag_to(np.asarray(self.point))


@dataclasses.dataclass(frozen=True)
class Release:
    """End the perturbation; with a client id, only if that client holds the spring."""

    client_id: int | None = None

    def apply(self, app: DemoApp) -> None:
        if self.client_id is None or app.drag_owner == self.client_id:
            app.scene.sim.release()
            app.drag_owner = None


@dataclasses.dataclass(frozen=True)
class SceneCall:
    """A validated scene-specific change (set a target, a gain...), applied between steps."""

    call: Callable[[Scene], None]
    scene_name: str

    def apply(self, app: DemoApp) -> None:
        # A change meant for a scene that has since been replaced is dropped.
        if app.scene.name == self.scene_name:
            self.call(app.scene)


class CommandQueue:
    """Thread-safe FIFO of commands; GUI threads put, the physics loop drains."""

    def __init__(self) -> None:
        self._queue: queue.SimpleQueue[Command] = queue.SimpleQueue()

    def put(self, command: Command) -> None:
        self._queue.put(command)

    def drain(self) -> list[Command]:
        commands = []
        while True:
            try:
                commands.append(self._queue.get_nowait())
            except queue.Empty:
                return commands
