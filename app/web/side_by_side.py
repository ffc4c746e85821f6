"""The browser's side-by-side view of a scene's comparison (`app.core.side_by_side`).

A folder of its own in the panel: the button that starts the comparison (for the catch
scene's last throw, the contact scene's next approach), the playback speed, "Play again",
"Back to the live scene", and the caption and figures table of what is shown. When the
scene's comparison (the catch scene's "Soft vs hard", the contact scene's
"Modulated vs M = I") has its two runs, the view draws them as two copies of the scene's
model, each lane ``lane_offset(i)`` from the first, labelled with its variant and verdict,
its figures under it; every browser's camera is moved to see both (in the part of the view
the control panel leaves open, `open_view_camera`), and the runs play
together, in real time or in slow motion (`SPEEDS`), then hold their last frame. The lanes
stand AWAY from the live scene (which goes on where it is), on their own floor: "Back to the
live scene" brings a browser's camera back. Each lane is mjviser's `ViserMujocoScene` of a
copy of the scene's model under a node of its own (`_UnderNode`); the second lane leaves out
the world body's floor (the first lane's floor carries both).

Threads: everything here runs on viser's event loop (the playback is a task on it, which
polls the comparison's latest result at RENDER_HZ: ``result``, what the simulation last said,
`app.runtime.physics_loop.SimulationListener.comparison`); the comparison's runs happen
where the simulation runs.
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import copy
from collections.abc import Callable

import mujoco
import numpy as np
import viser
from mjviser import ViserMujocoScene

from app.core.side_by_side import SPEEDS, Comparison, SideBySide
from app.core.task import CameraPreset, Task
from app.runtime import commands as cmd
from app.runtime.frames import RENDER_HZ
from app.web.panel import Submit

ROOT = "/side_by_side"
AWAY = (0.0, -20.0, 0.0)
"""m from the live scene to the first lane (ours: the live floor is 12 m square, so the two
floors do not overlap)."""
LABEL_STEP = 0.09
"""m between the stacked figure labels under a lane (ours: one line of screen text)."""
PANEL_PX = 335.0
"""px of the view's right side the control panel covers: viser's "medium" control width,
20 em of 16 px (`app.web.server`'s theme; viser's client, controlWidth.ts), and its 15 px
margin (measured in Chromium: the panel's left edge at 945 px of 1280)."""
CLOSE_TIMEOUT = 2.0
"""s `SideBySideView.close` waits for the playback task to end (ours: it ends within one
1 / RENDER_HZ tick; a loaded machine gets many)."""
FRAMED_HEIGHT_PX = 800.0
"""The view height `open_view_camera` frames for (ours: 1280 x 800, a common laptop screen
and the narrowest open part; a larger view leaves more room on the left)."""


def _point(values: np.ndarray) -> tuple[float, float, float]:
    x, y, z = (float(v) for v in values)
    return x, y, z


def open_view_camera(camera: CameraPreset, fov: float) -> CameraPreset:
    """``camera`` moved sideways (its look-at too) so that what it centred stands in the
    middle of the part of a FRAMED_HEIGHT_PX-high view the panel leaves open, on the left;
    ``fov`` is the browser camera's vertical field of view (rad). The centre has to show
    PANEL_PX / 2 left of the view's centre: at the look-at's distance that is this many m."""
    position, look_at = np.asarray(camera.position), np.asarray(camera.look_at)
    forward = look_at - position
    right = np.cross(forward, (0.0, 0.0, 1.0))  # the browser's up is +z (`app.web.server`)
    pan = PANEL_PX * float(np.linalg.norm(forward)) * np.tan(fov / 2) / FRAMED_HEIGHT_PX
    shift = pan * right / np.linalg.norm(right)
    return CameraPreset(_point(position + shift), _point(look_at + shift))


class _UnderNode:
    """A viser server as mjviser sees it, every scene node it adds placed under ``root``."""

    def __init__(self, server: viser.ViserServer, root: str) -> None:
        self._server = server
        self.scene = _SceneUnderNode(server.scene, root)

    def __getattr__(self, name: str):
        return getattr(self._server, name)


class _SceneUnderNode:
    def __init__(self, scene: viser.SceneApi, root: str) -> None:
        self._scene, self._root = scene, root

    def __getattr__(self, name: str):
        attribute = getattr(self._scene, name)
        if not name.startswith("add_"):
            return attribute
        return lambda node, *args, **kwargs: attribute(self._root + node, *args, **kwargs)


class SideBySideView:
    """The side-by-side view of one scene's comparison on one viser server."""

    def __init__(
        self,
        server: viser.ViserServer,
        comparison: Comparison,
        scene_name: str,
        task: Task,
        clock: Callable[[], float],
        submit: Submit,
        result: Callable[[], SideBySide | str],
    ) -> None:
        """``task``: the scene's (live or description) task, for its model and cameras."""
        self.server, self.comparison, self.task, self.clock = server, comparison, task, clock
        self.result = result
        self.model = copy.deepcopy(task.sim.model)  # mjviser rescales its model's visuals
        self.data = mujoco.MjData(self.model)
        self.shown: SideBySide | str = result()
        """The comparison drawn (or the status shown) now."""
        self.lanes: list[ViserMujocoScene] = []
        self.lane_frames: list[viser.FrameHandle] = []
        self.labels: list[viser.LabelHandle] = []
        self.root = server.scene.add_frame(ROOT, show_axes=False, position=AWAY)
        self.frames_shown = 0
        self._start: float | None = None
        self._removed = False
        self.folder = server.gui.add_folder(comparison.label)
        with self.folder:
            self.start = server.gui.add_button(comparison.label)
            self.text = server.gui.add_markdown(self._status_text())
            self.speed = server.gui.add_dropdown("Playback speed", tuple(SPEEDS))
            self.again = server.gui.add_button("Play again", disabled=True)
            self.back = server.gui.add_button("Back to the live scene", disabled=True)

        @self.start.on_click
        async def _(event: viser.GuiEvent) -> None:
            # Watchers are refused and a refusal told by the submitter (the panel's rule).
            submit(event, lambda: cmd.StartComparison(scene_name))

        @self.again.on_click
        async def _(event: viser.GuiEvent) -> None:
            self._start = self.clock()

        @self.back.on_click
        async def _(event: viser.GuiEvent) -> None:
            if event.client is not None:
                preset = next(iter(self.task.camera_presets().values()))
                event.client.camera.position = preset.position
                event.client.camera.look_at = preset.look_at

        self._player = asyncio.run_coroutine_threadsafe(self._play(), server.get_event_loop())

    @property
    def speed_factor(self) -> float:
        """Simulated seconds shown per second (the dropdown's choice; 1 if it sent nonsense)."""
        return SPEEDS.get(self.speed.value, 1.0)

    @property
    def playing(self) -> bool:
        return self._start is not None

    def _status_text(self) -> str:
        if isinstance(self.shown, SideBySide):
            return f"{self.shown.caption}\n\n{self.shown.figures_table()}"
        if self.shown:
            return self.shown
        return f"Press **{self.comparison.label}** to see both runs side by side in 3-D."

    async def _play(self) -> None:
        loop = asyncio.get_running_loop()
        next_tick = loop.time()
        while not self._removed:
            try:
                self.tick()
            except Exception as error:  # the live demo goes on; the view says why it stopped
                self.text.content = f"the side-by-side view failed: {error}"
                self._start = None
            next_tick = max(next_tick + 1.0 / RENDER_HZ, loop.time())
            await asyncio.sleep(next_tick - loop.time())

    def tick(self) -> None:
        """Show a new result if one came, and the frame due now."""
        result = self.result()
        if result is not self.shown:
            self.shown = result
            self.text.content = self._status_text()
            if isinstance(result, SideBySide):
                self._show(result)
        if isinstance(self.shown, SideBySide) and self._start is not None:
            t = (self.clock() - self._start) * self.speed_factor
            self._pose(self.shown, t)
            if t > self.shown.duration:
                self._start = None  # the last frame stays

    def _show(self, shown: SideBySide) -> None:
        """Lanes, labels and cameras for a new comparison; its playback starts."""
        for label in self.labels:
            label.remove()
        self.labels = []
        while len(self.lanes) < len(shown.lanes):
            self.lanes.append(self._add_lane(len(self.lanes)))
        for i, lane in enumerate(shown.lanes):
            self.lane_frames[i].position = tuple(shown.lane_offset(i))
            at = np.asarray(shown.label_position) + shown.lane_offset(i)
            self.labels.append(self.server.scene.add_label(
                f"{ROOT}/label{i}", f"{lane.label}: {lane.verdict}", position=_point(at),
                anchor="bottom-center", font_screen_scale=1.3,
            ))  # fmt: skip
            below = np.asarray(shown.figures_position) + shown.lane_offset(i)
            for k, (name, value) in enumerate(lane.figures):
                self.labels.append(self.server.scene.add_label(
                    f"{ROOT}/label{i}_{k}", f"{name}: {value}",
                    position=_point(below - [0.0, 0.0, k * LABEL_STEP]),
                    anchor="top-center", font_screen_scale=0.8,
                ))  # fmt: skip
        self.again.disabled = self.back.disabled = False
        away = np.asarray(AWAY)
        for client in self.server.get_clients().values():
            camera = open_view_camera(shown.camera, client.camera.fov)
            client.camera.position = tuple(away + camera.position)
            client.camera.look_at = tuple(away + camera.look_at)
        self._start = self.clock()
        self._pose(shown, 0.0)

    def _add_lane(self, index: int) -> ViserMujocoScene:
        node = f"{ROOT}/lane{index}"
        self.lane_frames.append(self.server.scene.add_frame(node, show_axes=False))
        lane = ViserMujocoScene(_UnderNode(self.server, node), self.model, num_envs=1)
        lane.camera_tracking_enabled = False
        if index > 0:  # the first lane's floor carries every lane
            for (body_id, _, _), handle in lane._fixed_geom_handles.items():
                if body_id == 0:
                    handle.visible = False
        return lane

    def _pose(self, shown: SideBySide, t: float) -> None:
        for lane, scene in zip(shown.lanes, self.lanes, strict=False):
            lane.frames.pose(self.model, self.data, t)
            mocap = ()
            if self.model.nmocap:
                mocap = (self.data.mocap_pos[None].copy(), self.data.mocap_quat[None].copy())
            scene.update_from_arrays(
                self.data.xpos[None].copy(), self.data.xmat.reshape(-1, 3, 3)[None].copy(), *mocap
            )
        self.frames_shown += 1

    def close(self) -> None:
        """End the playback task before the server's event loop stops (a task left pending
        there is reported as "Task was destroyed but it is pending!"); from any thread but
        the loop's."""
        self._removed = True
        try:
            self._player.result(timeout=CLOSE_TIMEOUT)
        except concurrent.futures.TimeoutError:
            self._player.cancel()
        except concurrent.futures.CancelledError:
            pass  # retired before: cancelled then

    def retire(self) -> viser.GuiFolderHandle:
        """Stop playing and hide the view's controls (on the loop; its scene nodes go with
        the scene's reset, which comes first); the folder is returned, to be removed later
        (as `app.web.panel.ScenePanel.retire`)."""
        self._removed = True
        self._player.cancel()
        self.folder.visible = False
        return self.folder
