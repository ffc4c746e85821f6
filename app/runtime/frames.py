"""What the browsers see, read from the simulation as data: no viser here.

A `Frame` holds plain values and numpy arrays (body poses, overlay poses, plot series, the
panel's readouts, the runtime's state), so that it can cross a pipe: the simulation may run
in the server's interpreter (a physics thread) or in a worker process
(`app.runtime.worker`), and both read frames with this module's `FrameReader` between
steps, at the rates of `FrameSchedule`. The server shows them (`app.web.frame_pump`,
`app.web.scene_view`, `app.web.panel`): one reading, one showing, whichever process the
task lives in.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import TYPE_CHECKING, TypeVar

import numpy as np

from app.core.overlays import (
    Gizmo,
    Overlay,
    Plot,
    Polyline,
    Slab,
    Sphere,
    Status,
    clipped,
    steady_y_range,
)
from app.core.scene import Scene
from app.core.task import HISTORY_SECONDS, Task
from app.runtime.state import State
from controllers.so3 import matrix_quaternion

if TYPE_CHECKING:
    from app.runtime.demo_app import DemoApp

RENDER_HZ = 30.0
"""Pose updates sent to the browsers per second (ours: smooth motion, light on the link)."""
PLOT_HZ = 10.0
"""Plot updates per second (ours: plenty for a trace a person reads)."""
READOUT_HZ = 2.0
"""Readout (time, speed, real-time factor) updates per second (ours: a number a person reads)."""
PLOT_WINDOWS = {"2 s": 2.0, "5 s": 5.0, f"{HISTORY_SECONDS:g} s": HISTORY_SECONDS}
"""The plots' time windows (ours: an impact, a throw or touch, and all the tasks keep); the
first is the default."""
PLOT_POINTS = 400
"""Samples sent per plot update (ours: about one per pixel of the panel's plot width)."""

OverlayKind = TypeVar("OverlayKind", bound=Overlay)


def overlays_of(scene: Scene, kind: type[OverlayKind]) -> list[OverlayKind]:
    """The scene's overlays of one kind, in the scene's order (the reader's order and the
    panel's handles' order: one source)."""
    return [overlay for overlay in scene.overlays if isinstance(overlay, kind)]


@dataclasses.dataclass(frozen=True)
class Poses:
    """Every body's pose (mjviser's batched arrays, one environment) and the mouse spring."""

    xpos: np.ndarray
    """(1, nbody, 3)."""
    xmat: np.ndarray
    """(1, nbody, 3, 3)."""
    mocap: tuple[np.ndarray, ...]
    """(mocap_pos (1, nmocap, 3), mocap_quat (1, nmocap, 4)), or () without mocap bodies."""
    spring: np.ndarray | None
    """(1, 2, 3): from the grabbed point to the pointer, or None without a perturbation."""


@dataclasses.dataclass(frozen=True)
class PanelData:
    """The panel's overlays, status lines, widgets' values in force and gizmo poses, each
    list in the order of `overlays_of` (and of the table, for ``widgets``)."""

    status: list[str]
    markers: list[tuple[tuple[float, float, float] | None, tuple[int, int, int] | None]]
    """Per sphere: its position (None: hidden) and colour (None: its own)."""
    lines: list[tuple[np.ndarray | None, np.ndarray | None]]
    """Per polyline: its (N-1, 2, 3) segments (None: hidden) and their colours."""
    slabs: list[tuple[tuple[tuple, tuple, tuple] | None]]
    """Per slab: (centre, wxyz, dimensions), or None (hidden)."""
    widgets: list[tuple[object, str | None]]
    """Per table entry: the value in force, and what decides it (None: the user does)."""
    gizmos: list[tuple[np.ndarray, np.ndarray]]
    """Per gizmo: position and wxyz."""


@dataclasses.dataclass(frozen=True)
class PlotData:
    """One plot's update: its series (time before the newest sample, then each column)
    and its axes (window, y range)."""

    key: str
    series: tuple[np.ndarray, ...]
    axes: tuple[float, tuple[float, float]]


@dataclasses.dataclass(frozen=True)
class Readout:
    """The runtime's state for the readout line and the Play/Pause toggle."""

    time: float
    state: State
    speed: float
    realtime_factor: float
    fault: str | None


@dataclasses.dataclass(frozen=True)
class Frame:
    """The parts of one frame that were due, read at the same simulated ``time``.

    ``scene`` counts the scenes the simulation has loaded (a frame of a replaced scene is
    not shown); ``applied`` counts the commands it has applied (the panel syncs its widgets
    only when every command sent is applied: `app.web.panel.ScenePanel.show`)."""

    scene: int
    applied: int
    time: float
    poses: Poses | None = None
    panel: PanelData | None = None
    plots: list[PlotData] | None = None
    readout: Readout | None = None

    def merged(self, newer: Frame) -> Frame:
        """``newer``, with the parts it lacks taken from this older frame (of the same scene):
        a frame not yet shown is replaced by the newest, its other parts kept."""
        if newer.scene != self.scene:
            return newer
        return dataclasses.replace(
            newer,
            **{
                name: getattr(self, name)
                for name in ("poses", "panel", "plots", "readout")
                if getattr(newer, name) is None
            },
        )


class FrameSchedule:
    """Which parts of a frame are due: poses at RENDER_HZ, plots at PLOT_HZ, the readout
    at READOUT_HZ."""

    def __init__(self, now: float) -> None:
        self.next_render = self.next_plot = self.next_readout = now

    def due(self, now: float) -> tuple[bool, bool, bool]:
        """(render, plot, readout) due at ``now``; each one's next time moves on."""
        render, plot = now >= self.next_render, now >= self.next_plot
        readout = now >= self.next_readout
        if render:
            self.next_render = now + 1.0 / RENDER_HZ
        if plot:
            self.next_plot = now + 1.0 / PLOT_HZ
        if readout:
            self.next_readout = now + 1.0 / READOUT_HZ
        return render, plot, readout


def read_poses(task: Task) -> Poses:
    data, model = task.sim.data, task.sim.model
    mocap = (data.mocap_pos.copy()[None], data.mocap_quat.copy()[None]) if model.nmocap else ()
    grab = task.sim.grab_point()
    spring = None
    if grab is not None:
        assert task.sim.spring is not None
        spring = np.array([[grab, task.sim.spring.target]])
    return Poses(data.xpos.copy()[None], data.xmat.reshape(-1, 3, 3).copy()[None], mocap, spring)


def read_panel(scene: Scene, task: Task) -> PanelData:
    markers = []
    for sphere in overlays_of(scene, Sphere):
        position = sphere.position(task)
        position = None if position is None else tuple(float(x) for x in position)
        color = sphere.color_of(task) if position is not None and sphere.color_of else None
        markers.append((position, color))
    lines = []
    for line in overlays_of(scene, Polyline):
        points = line.points(task)
        segments = colors = None
        if points is not None and len(points) > 1:
            segments = np.stack([points[:-1], points[1:]], axis=1)
            if line.color_of is not None:
                color = np.array(line.color_of(task), dtype=np.uint8)
                colors = np.broadcast_to(color, segments.shape).copy()
        lines.append((segments, colors))
    slabs = []
    for slab in overlays_of(scene, Slab):
        pose = slab.pose(task)
        if pose is not None:
            centre, rotation, dimensions = pose
            pose = (tuple(centre), tuple(matrix_quaternion(rotation)), tuple(dimensions))
        slabs.append(pose)
    gizmos = []
    for gizmo in overlays_of(scene, Gizmo):
        position, rotation = gizmo.pose(task)
        gizmos.append((np.array(position), matrix_quaternion(rotation)))
    table = scene.table
    return PanelData(
        status=[overlay.text(task) for overlay in overlays_of(scene, Status)],
        markers=markers,
        lines=lines,
        slabs=slabs,
        widgets=[(entry.get(task), table.decided(task, entry.key)) for entry in table],
        gizmos=gizmos,
    )


def read_readout(app: DemoApp) -> Readout:
    runtime = app.runtime
    return Readout(
        app.task.sim.time, runtime.state, runtime.speed, runtime.realtime_factor, runtime.fault
    )


class FrameReader:
    """Reads one scene's frames from its task; keeps each plot's y axis between reads
    (`steady_y_range`), so a reader lives as long as its scene does."""

    def __init__(self, scene: Scene) -> None:
        self.scene = scene
        self._plot_axes: dict[str, tuple[float, tuple[float, float]]] = {}

    def read(
        self,
        app: DemoApp,
        scene_count: int,
        parts: tuple[bool, bool, bool],
        plot_window: float,
    ) -> Frame:
        """The parts (render, plot, readout) of ``app``'s frame now (between steps: copies)."""
        render, plot, readout = parts
        task = app.task
        return Frame(
            scene=scene_count,
            applied=app.commands_applied,
            time=task.sim.time,
            poses=read_poses(task) if render else None,
            panel=read_panel(self.scene, task) if render else None,
            plots=self.read_plots(task, plot_window) if plot else None,
            readout=read_readout(app) if readout else None,
        )

    def read_plots(self, task: Task, window: float) -> list[PlotData]:
        """The last ``window`` seconds of each plot, decimated to about PLOT_POINTS, with its
        axes: a fixed x range (time before the newest sample, in [-window, 0]: why, in
        `app.web.panel.ScenePanel.show_plots`) and a y range that changes rarely
        (`steady_y_range`)."""
        updates = []
        histories: dict[Callable, np.ndarray] = {}  # plots of one history read it once
        for plot in overlays_of(self.scene, Plot):
            if plot.history not in histories:
                histories[plot.history] = plot.history(task)
            data = histories[plot.history]
            if len(data) == 0:
                continue
            data = data[data[:, 0] >= data[-1, 0] - window]
            data = data[:: max(1, len(data) // PLOT_POINTS)]
            columns = [clipped(plot, data[:, s.column]) for s in plot.series]
            previous = self._plot_axes.get(plot.key)
            y_range = steady_y_range(
                plot, np.concatenate(columns), None if previous is None else previous[1]
            )
            self._plot_axes[plot.key] = (window, y_range)
            # A non-finite sample is drawn at 0 (uPlot's paths take no NaN).
            series = (
                data[:, 0] - data[-1, 0],
                *(np.where(np.isfinite(c), c, 0.0) for c in columns),
            )
            updates.append(PlotData(plot.key, series, (window, y_range)))
        return updates
