"""Commands from the GUI to the physics loop.

viser runs GUI callbacks on a thread pool, so they never touch MjData: they validate the
user's input on the spot (a bad value raises ValueError there, with a message for the
user) and queue a command; the physics loop alone applies commands, between steps.

Commands are frozen dataclasses of plain data (names, numbers), so that they pickle and
cross to a simulation worker process (`app.runtime.worker`) unchanged: a scene's button is
named by its label (`PressAction`), a gizmo by its overlay's name (`MoveGizmo`). Only
`SceneCall` carries a function; it is for scripts and tests that run the simulation in
their own interpreter.
"""

from __future__ import annotations

import dataclasses
import queue
from collections.abc import Callable
from typing import TYPE_CHECKING, ClassVar, Protocol

import numpy as np

from app.core.overlays import Gizmo
from app.core.parameters import finite_pose, finite_vector
from app.registry import SIDE_BY_SIDE, scene_named
from app.runtime.frames import PLOT_WINDOWS
from app.runtime.pacing import validate_speed, validate_step

if TYPE_CHECKING:
    from app.core.task import Task
    from app.runtime.demo_app import DemoApp


class Command(Protocol):
    what: ClassVar[str]
    """What the command does, in the words of the GUI (a refusal or failure names it)."""

    def apply(self, app: DemoApp) -> None: ...


def plain_name(command: Command) -> str:
    """The command in the GUI's words: a button's label, else its ``what`` (else its type's
    name: a command without one must still be reported, not crash the report)."""
    label = getattr(command, "label", None)
    if label is None:
        label = getattr(getattr(command, "call", None), "label", None)
    return label if isinstance(label, str) else getattr(command, "what", type(command).__name__)


@dataclasses.dataclass(frozen=True)
class Play:
    what: ClassVar[str] = "Play"

    def apply(self, app: DemoApp) -> None:
        app.runtime.play()


@dataclasses.dataclass(frozen=True)
class Pause:
    what: ClassVar[str] = "Pause"

    def apply(self, app: DemoApp) -> None:
        app.runtime.pause()


@dataclasses.dataclass(frozen=True)
class Step:
    """Pause, then advance ``seconds`` of simulated time (whole control periods)."""

    what: ClassVar[str] = "Step"
    seconds: float

    def __post_init__(self) -> None:
        validate_step(self.seconds)

    def apply(self, app: DemoApp) -> None:
        app.runtime.request_steps(max(1, round(self.seconds / app.runtime.dt)))


@dataclasses.dataclass(frozen=True)
class Reset:
    what: ClassVar[str] = "Reset"

    def apply(self, app: DemoApp) -> None:
        app.reset()


@dataclasses.dataclass(frozen=True)
class SetSpeed:
    what: ClassVar[str] = "Speed"

    speed: float

    def __post_init__(self) -> None:
        validate_speed(self.speed)

    def apply(self, app: DemoApp) -> None:
        app.runtime.set_speed(self.speed)


@dataclasses.dataclass(frozen=True)
class LoadScene:
    what: ClassVar[str] = "Scene"

    name: str

    def __post_init__(self) -> None:
        scene_named(self.name)

    def apply(self, app: DemoApp) -> None:
        app.load_scene(self.name)


@dataclasses.dataclass(frozen=True)
class Grab:
    """Start a mouse perturbation: a spring from ``point`` on body ``body_id``."""

    what: ClassVar[str] = "Mouse grab"
    body_id: int
    point: tuple[float, float, float]
    client_id: int | None = None

    def __post_init__(self) -> None:
        if isinstance(self.body_id, bool) or not isinstance(self.body_id, int | np.integer):
            raise ValueError(f"the grabbed body must be an integer id, got {self.body_id!r}")
        finite_vector(self.point, 3, "grab point")

    def apply(self, app: DemoApp) -> None:
        app.task.sim.grab(self.body_id, np.asarray(self.point))
        app.drag_owner = self.client_id


@dataclasses.dataclass(frozen=True)
class DragTo:
    what: ClassVar[str] = "Mouse drag"

    point: tuple[float, float, float]

    def __post_init__(self) -> None:
        finite_vector(self.point, 3, "drag point")

    def apply(self, app: DemoApp) -> None:
        app.task.sim.drag_to(np.asarray(self.point))


@dataclasses.dataclass(frozen=True)
class Release:
    """End the perturbation; with a client id, only if that client holds the spring."""

    what: ClassVar[str] = "Mouse release"
    client_id: int | None = None

    def apply(self, app: DemoApp) -> None:
        if self.client_id is None or app.drag_owner == self.client_id:
            app.task.sim.release()
            app.drag_owner = None


@dataclasses.dataclass(frozen=True)
class SceneCall:
    """A validated scene-specific change (a gizmo move, a button), applied between steps."""

    what: ClassVar[str] = "Scene change"
    call: Callable[[Task], None]
    scene_name: str

    def apply(self, app: DemoApp) -> None:
        # A change meant for a scene that has since been replaced is dropped.
        if app.scene.name == self.scene_name:
            self.call(app.task)


@dataclasses.dataclass(frozen=True)
class PressAction:
    """A scene's button (`app.core.parameters.Action`), named by its label."""

    what: ClassVar[str] = "Button"
    scene_name: str
    label: str

    def __post_init__(self) -> None:
        labels = [action.label for action in scene_named(self.scene_name).table.actions]
        if self.label not in labels:
            raise ValueError(f"the {self.scene_name} scene has no button {self.label!r}")

    def apply(self, app: DemoApp) -> None:
        if app.scene.name == self.scene_name:
            next(a for a in app.scene.table.actions if a.label == self.label)(app.task)


@dataclasses.dataclass(frozen=True)
class MoveGizmo:
    """A gizmo moved by the user: its overlay's name and the new pose, checked finite
    (`finite_pose`) when built; the gizmo's own ``move`` refuses what it cannot do."""

    what: ClassVar[str] = "Gizmo"
    scene_name: str
    name: str
    position: tuple[float, float, float]
    wxyz: tuple[float, float, float, float]

    def __post_init__(self) -> None:
        self.gizmo()
        finite_pose(self.position, self.wxyz, self.name)

    def gizmo(self) -> Gizmo:
        for overlay in scene_named(self.scene_name).overlays:
            if isinstance(overlay, Gizmo) and overlay.name == self.name:
                return overlay
        raise ValueError(f"the {self.scene_name} scene has no gizmo {self.name!r}")

    def apply(self, app: DemoApp) -> None:
        if app.scene.name == self.scene_name:
            position, rotation = finite_pose(self.position, self.wxyz, self.name)
            self.gizmo().move(app.task, position, rotation)


@dataclasses.dataclass(frozen=True)
class StartComparison:
    """The side-by-side view's button (`app.core.side_by_side.Comparison.start`)."""

    what: ClassVar[str] = "Comparison"
    scene_name: str

    def __post_init__(self) -> None:
        if self.scene_name not in SIDE_BY_SIDE:
            raise ValueError(f"the {self.scene_name} scene has no side-by-side comparison")

    @property
    def label(self) -> str:
        return SIDE_BY_SIDE[self.scene_name].label

    def apply(self, app: DemoApp) -> None:
        if app.scene.name == self.scene_name:
            SIDE_BY_SIDE[self.scene_name].start(app.task)


@dataclasses.dataclass(frozen=True)
class Record:
    """The Record button: start a recording for ``client_id``, or finish the one running
    (`app.runtime.live_recording`)."""

    what: ClassVar[str] = "Record"
    client_id: int | None = None

    def apply(self, app: DemoApp) -> None:
        app.recording.press(app.task, app.scene.name, self.client_id)


@dataclasses.dataclass(frozen=True)
class SetPlotWindow:
    """How many seconds the plots show (one of `PLOT_WINDOWS`)."""

    what: ClassVar[str] = "Plot window"
    seconds: float

    def __post_init__(self) -> None:
        if self.seconds not in PLOT_WINDOWS.values():
            raise ValueError(f"a plot window is one of {sorted(PLOT_WINDOWS.values())} s")

    def apply(self, app: DemoApp) -> None:
        app.plot_window = self.seconds


@dataclasses.dataclass(frozen=True)
class SetParameter:
    """One parameter of the scene's table; the value is checked when the command is built
    (the task's own checks, e.g. η̄ < ρ, run when it is applied)."""

    what: ClassVar[str] = "Setting"
    scene_name: str
    key: str
    value: object

    def __post_init__(self) -> None:
        scene_named(self.scene_name).table.check(self.key, self.value)

    def apply(self, app: DemoApp) -> None:
        if app.scene.name == self.scene_name:
            app.scene.table.set(app.task, self.key, self.value)


class CommandQueue:
    """Thread-safe FIFO of commands; GUI threads put, the physics loop drains."""

    def __init__(self) -> None:
        self._queue: queue.SimpleQueue[Command] = queue.SimpleQueue()
        self.submitted = 0
        """Commands put so far (the panel compares it with the frames' ``applied``)."""

    def put(self, command: Command) -> None:
        self.submitted += 1
        self._queue.put(command)

    def empty(self) -> bool:
        return self._queue.empty()

    def drain(self) -> list[Command]:
        commands = []
        while True:
            try:
                commands.append(self._queue.get_nowait())
            except queue.Empty:
                return commands
