"""The one panel that renders any scene: widgets from its parameter table, its buttons,
its overlays and plots (viser handles), refreshed from the task.

Input rule, the same for every widget: a value the table refuses is not applied; the user
who sent it gets a notification naming the parameter, the value and the allowed range, and
the widget shows the value in force again. Widgets always show what the task uses: after
a refused value, a scripted change, or a value another setting decides (then the widget is
also disabled). That sync runs only when no command is waiting, so it never undoes a
user's change on its way to the physics thread.

Threads: the callbacks are coroutines, so viser runs them on its event loop, the one
thread that may write to viser (app/web/server.py). The simulation (a physics thread or a
worker process) reads a frame of data from the task between steps
(`app.runtime.frames.FrameReader`) and the loop shows it (`show`, `show_plots`). The task
given to the panel is read only to build it (first values, status lines, gizmo poses).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import viser
from viser.uplot import Scale
from viser.uplot import Series as UplotSeries

from app.core.overlays import Gizmo, Plot, Polyline, Slab, Sphere, Status
from app.core.parameters import Action, Choice, Flag, Number, finite_pose
from app.core.scene import Scene
from app.core.task import Task
from app.runtime import commands as cmd
from app.runtime.frames import PanelData, PlotData
from controllers.so3 import matrix_quaternion

Submit = Callable[[Any, Callable[[], cmd.Command]], bool]
Notify = Callable[[Any, str, str], None]

PLOT_TIME_LABEL = "t − now (s)"
"""The plots' x axis: seconds before the newest sample, so that the axis is fixed."""


def _same(a: object, b: object) -> bool:
    if isinstance(a, float) or isinstance(b, float):
        try:
            return math.isclose(float(a), float(b), rel_tol=1e-9, abs_tol=1e-12)  # type: ignore[arg-type]
        except (TypeError, ValueError):
            return False
    return a == b


class ScenePanel:
    """The scene's GUI folder and 3-D overlays on one viser server."""

    def __init__(
        self,
        server: viser.ViserServer,
        scene: Scene,
        task: Task,
        submit: Submit,
        notify: Notify,
        order: float | None = None,
    ) -> None:
        """``order``: the folder's place among the page's top-level folders (viser's GUI
        order; a scene built after a browser connected would otherwise come after that
        browser's own folders)."""
        self.server, self.scene = server, scene
        self._submit, self._notify = submit, notify
        self.widgets: dict[str, Any] = {}
        self.decided_boxes: dict[str, Any] = {}
        """Number -> the disabled box shown instead of its slider while another setting
        decides it."""
        self.buttons: dict[str, Any] = {}
        self.plots: dict[str, tuple[Plot, Any]] = {}
        self._plot_axes_sent: dict[str, tuple[float, tuple[float, float]]] = {}
        """The (window, y range) each plot's last scales message carried (event loop)."""
        self.removed = False
        """Set when the panel is retired (`retire`): frames read before no longer touch its
        handles."""
        self.gizmos: dict[str, tuple[Gizmo, Any]] = {}
        self._dragging: set[str] = set()
        self._markers: list[tuple[Sphere, Any]] = []
        self._lines: list[tuple[Polyline, Any]] = []
        self._slabs: list[tuple[Slab, Any]] = []
        self._status: list[tuple[Status, Any]] = []
        self.folder = server.gui.add_folder(scene.title, order=order)
        with self.folder:
            if scene.guide is not None:  # "What you see", first in the folder
                self.guide = server.gui.add_markdown(scene.guide())
            self._build_widgets(task)
            for overlay in scene.overlays:
                if isinstance(overlay, Status):
                    self._status.append((overlay, server.gui.add_markdown(overlay.text(task))))
            for overlay in scene.overlays:
                if isinstance(overlay, Plot):
                    self.plots[overlay.key] = (overlay, self._add_plot(overlay))
        self._build_overlays(task)

    # -- widgets from the table ---------------------------------------------------------------
    def _build_widgets(self, task: Task) -> None:
        gui = self.server.gui
        for entry in self.scene.table:
            value = entry.get(task)
            if isinstance(entry, Number):
                handle = gui.add_slider(entry.label, entry.low, entry.high, entry.step, value)
                if entry.enabled is not None:
                    # viser's slider has a number box it cannot disable (client 1.1.1,
                    # Slider.tsx: no `disabled` on its NumberInput): while another setting
                    # decides this one, the slider hides and a disabled number box of the
                    # same label shows the value in force.
                    box = gui.add_number(
                        entry.label, value, min=entry.low, max=entry.high, step=entry.step,
                        disabled=True, visible=False,
                    )  # fmt: skip
                    box.on_update(self._on_widget(entry.key, box))
                    self.decided_boxes[entry.key] = box
            elif isinstance(entry, Choice):
                handle = gui.add_dropdown(entry.label, entry.options, initial_value=value)
            elif isinstance(entry, Flag):
                handle = gui.add_checkbox(entry.label, bool(value))
            else:  # pragma: no cover - the table's types are closed
                raise TypeError(f"no widget for {entry!r}")
            handle.on_update(self._on_widget(entry.key, handle))
            self.widgets[entry.key] = handle
        for action in self.scene.table.actions:
            button = gui.add_button(action.label)
            button.on_click(self._on_action(action))
            self.buttons[action.label] = button

    def _on_widget(self, key: str, handle: Any):
        async def changed(event: viser.GuiEvent) -> None:
            if event.client is None:  # our own sync of the value in force
                return
            value = handle.value
            # A refused value is restored by the next sync (the submitter notifies the user).
            self._submit(event, lambda: cmd.SetParameter(self.scene.name, key, value))

        return changed

    def _on_action(self, action: Action):
        async def clicked(event: viser.GuiEvent) -> None:
            self._submit(event, lambda: cmd.PressAction(self.scene.name, action.label))

        return clicked

    # -- overlays -------------------------------------------------------------------------------
    def _build_overlays(self, task: Task) -> None:
        scene = self.server.scene
        for overlay in self.scene.overlays:
            if isinstance(overlay, Sphere):
                handle = scene.add_icosphere(
                    overlay.name, radius=overlay.radius, color=overlay.color,
                    opacity=overlay.opacity, visible=False,
                )  # fmt: skip
                self._markers.append((overlay, handle))
            elif isinstance(overlay, Polyline):
                handle = scene.add_line_segments(
                    overlay.name, np.zeros((1, 2, 3)), overlay.color,
                    thickness=overlay.thickness, visible=False,
                )  # fmt: skip
                self._lines.append((overlay, handle))
            elif isinstance(overlay, Slab):
                handle = scene.add_box(
                    overlay.name, color=overlay.color, dimensions=(1.0, 1.0, 1.0),
                    opacity=overlay.opacity, visible=False,
                )  # fmt: skip
                self._slabs.append((overlay, handle))
            elif isinstance(overlay, Gizmo):
                position, rotation = overlay.pose(task)
                handle = scene.add_transform_controls(
                    overlay.name, scale=overlay.scale, disable_rotations=not overlay.rotations,
                    position=tuple(position), wxyz=tuple(matrix_quaternion(rotation)),
                )  # fmt: skip
                if overlay.color is not None:
                    scene.add_icosphere(f"{overlay.name}/dot", radius=0.015, color=overlay.color)
                handle.on_update(self._on_gizmo(overlay))
                self.gizmos[overlay.name] = (overlay, handle)

    def _on_gizmo(self, gizmo: Gizmo):
        async def moved(event) -> None:
            if event.client is None:
                return
            phase = getattr(event, "phase", "update")
            if phase == "start":
                self._dragging.add(gizmo.name)
            elif phase == "end":
                self._dragging.discard(gizmo.name)
            position, wxyz = event.target.position, event.target.wxyz
            try:
                finite_pose(position, wxyz, "gizmo")
            except ValueError as error:
                self._notify(event.client, "Invalid input", f"{gizmo.name}: {error}")
                return
            self._submit(
                event,
                lambda: cmd.MoveGizmo(
                    self.scene.name, gizmo.name, tuple(map(float, position)),
                    tuple(map(float, wxyz)),
                ),
            )  # fmt: skip

        return moved

    def _add_plot(self, plot: Plot):
        series = [UplotSeries(label=PLOT_TIME_LABEL)]
        series += [
            UplotSeries(label=s.label, stroke=s.css_color, width=s.width) for s in plot.series
        ]
        return self.server.gui.add_uplot(
            data=(np.zeros(1),) * len(series),
            series=tuple(series),
            scales=_plot_scales(1.0, (0.0, plot.min_span)),
            aspect=2.2,
        )

    # -- refresh from the task ---------------------------------------------------------------------
    def show(self, data: PanelData, quiet: bool) -> None:
        """Put a frame's panel data on the viser handles (on viser's event loop): overlays
        and status always, widgets and gizmos when ``quiet`` says no command is waiting."""
        if self.removed:
            return
        for (_, handle), text in zip(self._status, data.status, strict=True):
            handle.content = text
        for (_, handle), (position, color) in zip(self._markers, data.markers, strict=True):
            _show_overlay(handle, ("position", position), ("color", color))
        for (_, handle), (segments, colors) in zip(self._lines, data.lines, strict=True):
            _show_overlay(handle, ("points", segments), ("colors", colors))
        for (_, handle), pose in zip(self._slabs, data.slabs, strict=True):
            handle.visible = pose is not None
            if pose is not None:
                handle.position, handle.wxyz, handle.dimensions = pose
        if quiet:
            self._sync(data)

    def _sync(self, data: PanelData) -> None:
        for entry, (value, decided) in zip(self.scene.table, data.widgets, strict=True):
            handle = self.widgets[entry.key]
            if not _same(handle.value, value):
                handle.value = bool(value) if isinstance(entry, Flag) else value
            handle.disabled = decided is not None
            box = self.decided_boxes.get(entry.key)
            if box is not None:
                handle.visible = decided is None
                box.visible = decided is not None
                if decided is not None:
                    if not _same(box.value, value):
                        box.value = value
                    if box.hint != decided:
                        box.hint = decided
        for (name, (_, handle)), (position, wxyz) in zip(
            self.gizmos.items(), data.gizmos, strict=True
        ):
            if name in self._dragging:
                continue
            if np.abs(np.asarray(handle.position) - position).max() > 1e-6 or (
                min(np.abs(np.asarray(handle.wxyz) - wxyz).max(),
                    np.abs(np.asarray(handle.wxyz) + wxyz).max()) > 1e-6
            ):  # fmt: skip
                handle.position, handle.wxyz = tuple(position), tuple(wxyz)

    def show_plots(self, plots: list[PlotData]) -> None:
        """Send a frame's plot series (`app.runtime.frames.FrameReader.read_plots`): the
        data, and the scales only when the window or the y axis changed.

        Why a fixed x range: viser's uPlot component (viser 1.1.1,
        client/src/components/UplotComponent.tsx) keeps an auto-scaled x axis *relative* to
        the data's x extent, in an effect on [xMin, xMax] whose cleanup reads the x scale
        uPlot has just been told to set. With updates arriving faster than the browser
        redraws (10/s and more in headless Chromium, measured), the x window drifted off the
        data (x scale [1.85, 2.85] with the data in [15.2, 20.2]): the canvas showed its axes
        and no line, whatever the rate of scales messages. With a fixed x range (time before
        the newest sample, in [-window, 0]; viser pins a tuple range and skips that effect),
        three plots drew their lines at 5, 10 and 30 updates/s, data alone or with new
        scales (~1190 line pixels each). The plots are still sent at PLOT_HZ, below the
        frame rate; a y axis that changes rarely spares the client's option rebuilds."""
        if self.removed:
            return
        for update in plots:
            handle = self.plots[update.key][1]
            handle.data = update.series
            if self._plot_axes_sent.get(update.key) != update.axes:
                handle.scales = _plot_scales(*update.axes)
                self._plot_axes_sent[update.key] = update.axes

    def retire(self) -> viser.GuiFolderHandle:
        """Stop updating the panel and hide its folder (on the event loop; frames read before
        do nothing); the folder is returned, to be removed once the browsers have applied
        its last updates (`app.web.scene_view.SceneView.show`)."""
        self.removed = True
        self.folder.visible = False
        return self.folder


def _show_overlay(handle: Any, shape: tuple[str, Any], colour: tuple[str, Any]) -> None:
    """An overlay's frame: hidden when its shape (a marker's position, a line's segments) is
    None, else that shape, and its colour when the frame has one (None: unchanged)."""
    (shape_prop, shape_value), (colour_prop, colour_value) = shape, colour
    handle.visible = shape_value is not None
    if shape_value is not None:
        setattr(handle, shape_prop, shape_value)
        if colour_value is not None:
            setattr(handle, colour_prop, colour_value)


def _plot_scales(window: float, y_range: tuple[float, float]) -> dict[str, Scale]:
    """A plot's axes: the last ``window`` seconds up to now, and ``y_range``."""
    return {"x": Scale(time=False, range=(-window, 0.0)), "y": Scale(range=y_range)}
