"""The browser demo: a viser server showing the live MuJoCo scene with its controls.

mjviser converts the MuJoCo model to batched viser meshes and updates their poses; this
module adds the GUI (Play / Pause / Step / Reset, speed, real-time factor, camera presets,
scene selector, the scene's own panel) and mouse perturbation: every moving body's
meshes accept a left-drag, which becomes a spring from the grabbed point to the pointer.

Threads: viser runs callbacks on its pool; they only validate and queue commands. One
physics thread applies the commands, steps the simulation and pushes poses at ~30 Hz.
Every browser connected to the server sees and drives the same simulation.
"""

from __future__ import annotations

import collections
import logging
import threading
import time

import numpy as np
import viser
from mjviser import ViserMujocoScene

from app import commands as cmd
from app.demo_app import DemoApp
from app.recording import LiveRecorder
from app.runtime import SPEED_MAX, SPEED_MIN
from app.scenes import SCENES
from app.scenes.base import Scene, SceneGui

log = logging.getLogger(__name__)

RENDER_HZ = 30.0


class DemoServer:
    """A viser server around a `DemoApp`, with the physics loop on its own thread."""

    def __init__(
        self,
        scene: str = "reach",
        host: str = "127.0.0.1",
        port: int = 8080,
        seed: int = 0,
    ) -> None:
        self.app = DemoApp(scene, seed=seed)
        self.server = viser.ViserServer(host=host, port=port, verbose=False)
        self.server.gui.configure_theme(control_width="medium", dark_mode=False)
        self.server.scene.set_up_direction("+z")
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._mj_scene: ViserMujocoScene | None = None
        self._scene_folder = None
        self._spring_line = None
        self.frames_rendered = 0
        self.recorder: LiveRecorder | None = None
        self.last_recording = b""
        self._recording_client: viser.ClientHandle | None = None
        # Record-button presses, handled on the physics thread (it owns the GL context).
        self._record_presses: collections.deque[viser.ClientHandle | None] = collections.deque()
        self._build_global_gui()
        self.app.scene_loaded.append(self._show_scene)
        self._show_scene(self.app.scene)

        @self.server.on_client_disconnect
        def _(client: viser.ClientHandle) -> None:
            # A client that leaves mid-drag must not leave its spring behind.
            self.app.submit(cmd.Release(client_id=client.client_id))

        @self.server.on_client_connect
        def _(client: viser.ClientHandle) -> None:
            self._apply_camera(client, self.camera.value)

    @property
    def port(self) -> int:
        return self.server.get_port()

    # -- GUI -------------------------------------------------------------------------------
    def _submit(self, event: viser.GuiEvent | None, make_command) -> bool:
        """Build a command from user input; tell that user clearly if the input is bad."""
        try:
            self.app.submit(make_command())
        except ValueError as error:
            self._notify(event.client if event is not None else None, "Invalid input", str(error))
            return False
        return True

    def _notify(self, client: viser.ClientHandle | None, title: str, body: str) -> None:
        targets = [client] if client is not None else list(self.server.get_clients().values())
        for target in targets:
            target.add_notification(title, body, color="red", auto_close_seconds=6.0)

    def _build_global_gui(self) -> None:
        gui = self.server.gui
        gui.add_markdown("**compliant-ds** — compliant control with dynamical systems")
        with gui.add_folder("Simulation"):
            play = gui.add_button("Play", icon=viser.Icon.PLAYER_PLAY)
            pause = gui.add_button("Pause", icon=viser.Icon.PLAYER_PAUSE)
            step = gui.add_button("Step", icon=viser.Icon.PLAYER_TRACK_NEXT)
            reset = gui.add_button("Reset", icon=viser.Icon.REFRESH)
            self.speed = gui.add_slider(
                "Speed (x)", SPEED_MIN, SPEED_MAX, 0.25, 1.0, marks=(0.25, 1.0, 2.0, 4.0)
            )
            self.readout = gui.add_markdown("t = 0.00 s · real-time factor —")
        with gui.add_folder("View"):
            self.camera = gui.add_dropdown("Camera", list(self.app.scene.camera_presets()))
            self.record_button = gui.add_button("Record", icon=viser.Icon.VIDEO)
            self.record_status = gui.add_markdown("Record the live scene as an MP4 download.")
        self.record_button.on_click(lambda e: self._record_presses.append(e.client))
        with gui.add_folder("Scene"):
            self.scene_selector = gui.add_dropdown(
                "Scene", list(SCENES), initial_value=self.app.scene.name
            )
            self.scene_text = gui.add_markdown(self.app.scene.description)

        play.on_click(lambda e: self._submit(e, cmd.Play))
        pause.on_click(lambda e: self._submit(e, cmd.Pause))
        step.on_click(lambda e: self._submit(e, cmd.StepOnce))
        reset.on_click(lambda e: self._submit(e, cmd.Reset))

        @self.speed.on_update
        def _(event: viser.GuiEvent) -> None:
            if not self._submit(event, lambda: cmd.SetSpeed(self.speed.value)):
                self.speed.value = self.app.runtime.speed

        @self.scene_selector.on_update
        def _(event: viser.GuiEvent) -> None:
            # Restoring the dropdown below fires this callback again: nothing to load then.
            if self.scene_selector.value == self.app.scene.name:
                return
            if not self._submit(event, lambda: cmd.LoadScene(self.scene_selector.value)):
                self.scene_selector.value = self.app.scene.name

        @self.camera.on_update
        def _(event: viser.GuiEvent) -> None:
            for client in self.server.get_clients().values():
                self._apply_camera(client, self.camera.value)

    def _apply_camera(self, client: viser.ClientHandle, preset_name: str) -> None:
        preset = self.app.scene.camera_presets().get(preset_name)
        if preset is None:
            return
        client.camera.position = preset.position
        client.camera.look_at = preset.look_at

    # -- the scene in the browser ------------------------------------------------------------
    def _show_scene(self, scene: Scene) -> None:
        """(Re)build the 3-D scene and the scene's panel; runs on the physics thread."""
        if self.recorder is not None:  # the recording belongs to the old scene's model
            self._finish_recording()
        with self.server.atomic():
            self.server.scene.reset()
            if self._scene_folder is not None:
                self._scene_folder.remove()
            self._mj_scene = ViserMujocoScene(self.server, scene.sim.model, num_envs=1)
            self._mj_scene.camera_tracking_enabled = False
            self._make_bodies_draggable(self._mj_scene)
            self._spring_line = self.server.scene.add_line_segments(
                "/perturbation/spring",
                points=np.zeros((1, 2, 3)),
                colors=(255, 80, 40),
                thickness=0.006,
                visible=False,
            )
            self._scene_folder = self.server.gui.add_folder(scene.title)
            with self._scene_folder:
                scene.add_gui(SceneGui(self.server, self._scene_submitter(scene.name)))
            self.scene_text.content = scene.description
            self._mj_scene.update_from_mjdata(scene.sim.data)

    def _scene_submitter(self, scene_name: str):
        def submit(event: viser.GuiEvent | None, build) -> bool:
            return self._submit(event, lambda: cmd.SceneCall(build(), scene_name))

        return submit

    def _make_bodies_draggable(self, mj_scene: ViserMujocoScene) -> None:
        # mjviser keeps one batched mesh per distinct body geometry; instance i is body_ids[i].
        for group in mj_scene._mesh_groups:
            body_ids = [int(b) for b in group.body_ids]

            @group.handle.on_drag("left")
            async def _(event, body_ids=body_ids) -> None:
                try:
                    if event.phase == "start":
                        index = (event.instance_index or 0) % len(body_ids)
                        self.app.submit(
                            cmd.Grab(body_ids[index], tuple(event.start_position), event.client_id)
                        )
                    elif event.phase == "update":
                        self.app.submit(cmd.DragTo(tuple(event.end_position)))
                    else:
                        self.app.submit(cmd.Release(client_id=event.client_id))
                except ValueError as error:
                    self._notify(event.client, "Invalid drag", str(error))

    def _render(self) -> None:
        scene = self.app.scene
        assert self._mj_scene is not None
        self._mj_scene.update_from_mjdata(scene.sim.data)
        grab = scene.sim.grab_point()
        if grab is None:
            self._spring_line.visible = False
        else:
            assert scene.sim.spring is not None
            self._spring_line.points = np.array([[grab, scene.sim.spring.target]])
            self._spring_line.visible = True
        scene.update_view(self.server)
        self.frames_rendered += 1

    def _update_readout(self) -> None:
        runtime = self.app.runtime
        state = "paused" if runtime.paused else f"{runtime.speed:g}x"
        self.readout.content = (
            f"t = {self.app.scene.sim.time:.2f} s · {state} · "
            f"real-time factor {runtime.realtime_factor:.2f}"
        )

    # -- the physics loop --------------------------------------------------------------------
    def _loop(self) -> None:
        next_render = next_readout = 0.0
        while not self._stop.is_set():
            try:
                # tick() applies the queued commands and records what failed in errors.
                errors_before = len(self.app.errors)
                self.app.tick()
                for message in self.app.errors[errors_before:]:
                    self._notify(None, "Simulation", message)
                self._handle_recording()
                now = time.monotonic()
                if now >= next_render:
                    self._render()
                    next_render = now + 1.0 / RENDER_HZ
                if now >= next_readout:
                    self._update_readout()
                    next_readout = now + 0.5
            except Exception:  # the loop must survive anything a scene does wrong
                log.exception("physics loop error; resetting the scene")
                self.app.scene.reset()
            time.sleep(min(self.app.runtime.time_to_next_step(), 0.005))

    # -- the Record button --------------------------------------------------------------------
    def _handle_recording(self) -> None:
        while self._record_presses:
            client = self._record_presses.popleft()
            if self.recorder is None:
                self.recorder = LiveRecorder(self.app.scene)
                self._recording_client = client
                self.record_button.label = "Stop recording"
                self.record_status.content = "Recording… press again to stop and download."
            else:
                self._finish_recording()
        if self.recorder is not None:
            self.recorder.capture()
            if self.recorder.full:
                self._finish_recording()

    def _finish_recording(self) -> None:
        recorder, client = self.recorder, self._recording_client
        assert recorder is not None
        self.last_recording = recorder.finish()
        self.recorder = self._recording_client = None
        self.record_button.label = "Record"
        seconds = len(recorder.frames) / recorder.params.fps
        self.record_status.content = f"Last recording: {seconds:.1f} s."
        if self.last_recording and client is not None:
            name = f"compliant-ds-{self.app.scene.name}-{time.strftime('%Y%m%d-%H%M%S')}.mp4"
            client.send_file_download(name, self.last_recording)

    def start(self) -> DemoServer:
        self._thread = threading.Thread(target=self._loop, name="physics", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
        self.server.stop()

    def serve_forever(self) -> None:
        self.start()
        print(f"compliant-ds: open http://{self.server.get_host()}:{self.port} in a browser")
        try:
            while self._thread is not None and self._thread.is_alive():
                self._thread.join(timeout=0.5)
        except KeyboardInterrupt:
            pass
        finally:
            self.stop()
