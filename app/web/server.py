"""The browser demo: a viser server showing the live MuJoCo scene with its controls.

The server composes its concerns, one module each: who drives (`app.web.presenter`), each
browser's own view and how many are served (`app.web.client_views`), the 3-D scene, its
panel and mouse perturbation (`app.web.scene_view`), the frame pump
(`app.web.frame_pump`), the Record button (`app.web.record`), memory hygiene
(`app.web.memory`), one encoding of each frame for all clients (`app.web.fanout`) and the
calls onto viser's loop (`app.web.event_loop`). This module adds the shared controls (Play /
Pause / Step / Reset, speed, the readout, the plot window, the scene selector).

Where the simulation runs: in a worker process (``worker=True``, what `serve` uses:
`app.runtime.worker`), so that the physics has an interpreter of its own and this one only
speaks viser; or on a physics thread here (the default of `DemoServer`, what the tests reach
into: `app.runtime.in_process`). Either way one `app.runtime.physics_loop.PhysicsLoop`
applies the commands and steps the simulation, and between steps reads frames of data that
this server shows; this server is its `SimulationListener`.

Threads: every call into viser runs on viser's event loop (`app.web.event_loop`); every
GUI callback is a coroutine that only validates, sends commands and answers the sender.
Every browser connected to the server sees the same simulation. A fault (an exception in a
step, MuJoCo's instability warning, a worker process that died) stops the simulation
(`app.runtime.state.State.FAULTED`) and is shown to every browser until someone who drives
presses Reset.
"""

from __future__ import annotations

import contextlib
import logging
import threading
import time
from collections.abc import Callable

import viser

from app.core.side_by_side import SideBySide
from app.core.task import Task
from app.registry import SCENES, SIDE_BY_SIDE, scene_named
from app.runtime import commands as cmd
from app.runtime.demo_app import DemoApp
from app.runtime.frames import PLOT_WINDOWS, Frame, Readout
from app.runtime.in_process import InProcessLink
from app.runtime.live_recording import FinishedRecording
from app.runtime.pacing import SPEED_MAX, SPEED_MIN, STEP_SIZES
from app.runtime.state import State
from app.runtime.worker import WorkerLink
from app.web import fanout, memory
from app.web.client_views import MAX_CLIENTS, ClientViews
from app.web.event_loop import LoopCalls
from app.web.frame_pump import FramePump
from app.web.panel import ScenePanel
from app.web.presenter import WATCHING, PresenterAccess
from app.web.record import RecordControl
from app.web.scene_view import SceneView

log = logging.getLogger(__name__)

__all__ = ["PLOT_WINDOWS", "DemoServer"]


class DemoServer:
    """A viser server around the simulation: in a worker process, or on a thread here."""

    def __init__(
        self,
        scene: str = "reach",
        host: str = "127.0.0.1",
        port: int = 8080,
        seed: int = 0,
        clock: Callable[[], float] = time.monotonic,
        presenter_token: str | None = None,
        max_clients: int = MAX_CLIENTS,
        worker: bool = False,
        paused: bool = False,
    ) -> None:
        """``worker``: run the simulation in a worker process (then ``clock`` is the
        worker's own monotonic clock, and `app` is None); ``paused``: start paused."""
        self.access = PresenterAccess(presenter_token)
        if max_clients < 1:
            raise ValueError(f"max_clients must be at least 1, got {max_clients}")
        scene_named(scene)
        self.clock = clock
        self.app: DemoApp | None = None
        """The simulation, when it runs in this process (else it lives in the worker)."""
        self.link: InProcessLink | WorkerLink
        if worker:
            self.link = WorkerLink(scene, seed, self, paused=paused)
        else:
            self.app = DemoApp(scene, seed=seed, clock=clock, paused=paused)
            self.link = InProcessLink(self.app, self)
        self.scene_name, self.scene_count = scene, 0
        """The shown scene and its number (frames of another are not shown)."""
        self.last_readout = Readout(0.0, State.PAUSED if paused else State.RUNNING, 1.0, 0.0, None)
        """The simulation's state as its last frame said."""
        self.comparison_result: SideBySide | str = ""
        """The shown scene's latest side-by-side result (or status)."""
        self.on_error: list[Callable[[str], None]] = []
        """Told of each error the simulation reported to the browsers."""
        self.on_refusal: list[Callable[[str], None]] = []
        """Told of each command the simulation refused (also an error: `DemoApp.on_refusal`)."""
        fanout.install()  # one encoding of each broadcast window for every client
        self.server = viser.ViserServer(host=host, port=port, verbose=False)
        self.loop = LoopCalls(self.server)
        self.client_views = ClientViews(self.server, self.loop, self.access, max_clients)
        self.scene_view = SceneView(
            self.server, self.loop, self.access, self.link.submit, self._submit, clock,
            lambda: self.comparison_result,
        )  # fmt: skip
        self.pump = FramePump(self.loop, self._show_frame)
        self._stopped = threading.Event()
        memory.return_large_blocks_to_the_os()
        self.loop.call(self._build_global_gui)
        self.shown_task = self.link.scene_task(scene)
        """The task the shown scene's view was built from (the live one in this process,
        a description's with a worker: its model, first values and cameras only)."""
        self.loop.call(lambda: self._show_scene(self.shown_task))
        memory.freeze_long_lived()

        @self.server.on_client_disconnect
        async def _(client: viser.ClientHandle) -> None:
            # A client that leaves mid-drag must not leave its spring behind.
            # (No simulation runs to hold one after a worker died: ValueError.)
            with contextlib.suppress(ValueError):
                self.link.submit(cmd.Release(client_id=client.client_id))
            self.client_views.remove(client.client_id)
            self.access.forget(client.client_id)

        @self.server.on_client_connect
        async def _(client: viser.ClientHandle) -> None:
            if self.client_views.full():
                self.client_views.refuse(client)
            else:
                self.client_views.add(client)

    @property
    def port(self) -> int:
        return self.server.get_port()

    @property
    def task(self) -> Task:
        """The live task (in this process only: a worker's is in its own process)."""
        if self.app is None:
            raise AttributeError("the simulation runs in a worker process: its task is there")
        return self.app.task

    @property
    def realtime_factor(self) -> float:
        """As the simulation last measured it (`app.runtime.pacing.Runtime`)."""
        return self.last_readout.realtime_factor

    @property
    def panel(self) -> ScenePanel | None:
        """The shown scene's panel."""
        return self.scene_view.panel

    # -- the shared controls ---------------------------------------------------------------
    def _submit(self, event: viser.GuiEvent | None, make_command) -> bool:
        """Build a command from user input; tell that user clearly if the input is bad or
        if they only watch."""
        client_id = event.client_id if event is not None else None
        if event is not None and not self.access.may_drive(client_id):
            self.loop.notify(event.client, "Watching", WATCHING)
            return False
        try:
            self.link.submit(make_command())
        except ValueError as error:
            self.loop.notify(
                event.client if event is not None else None, "Invalid input", str(error)
            )
            return False
        return True

    def _build_global_gui(self) -> None:
        gui = self.server.gui
        gui.configure_theme(control_width="medium", dark_mode=False)
        self.server.scene.set_up_direction("+z")
        gui.add_markdown("**compliant-ds** — compliant control with dynamical systems")
        with gui.add_folder("Simulation"):
            # One toggle: it reads what a click does now (Pause while running, else Play).
            self.play_button = gui.add_button("Play", icon=viser.Icon.PLAYER_PLAY)
            self._show_play_state(self.last_readout.state is State.RUNNING)
            self.step_size = gui.add_dropdown("Step size", tuple(STEP_SIZES))
            self.step_button = gui.add_button("Step", icon=viser.Icon.PLAYER_TRACK_NEXT)
            self.reset_button = gui.add_button("Reset", icon=viser.Icon.REFRESH)
            self.speed = gui.add_slider(
                "Speed (x real time)", SPEED_MIN, SPEED_MAX, 0.25, 1.0, marks=(0.25, 1.0, 2.0, 4.0)
            )
            self.readout = gui.add_markdown("t = 0.00 s · real-time factor —")
            self.fault_text = gui.add_markdown("")
        with gui.add_folder("Recording and plots"):
            self.record = RecordControl(gui, self.server, self._submit)
            self.plot_window = gui.add_dropdown("Plot window", tuple(PLOT_WINDOWS))
        with gui.add_folder("Scene") as scene_folder:
            self.scene_selector = gui.add_dropdown(
                "Scene", list(SCENES), initial_value=self.scene_name
            )
            self.scene_text = gui.add_markdown(scene_named(self.scene_name).description)
        # The scene's own folder right below this one, above each browser's own folders.
        self.scene_view.panel_order = scene_folder.order + 0.5

        self._on_click(self.play_button, self._play_or_pause)
        self.step_seconds = STEP_SIZES[self.step_size.value]
        self.plot_seconds = PLOT_WINDOWS[self.plot_window.value]
        self._choose_from(self.step_size, STEP_SIZES, "step_seconds")
        self._choose_from(
            self.plot_window,
            PLOT_WINDOWS,
            "plot_seconds",
            cmd.SetPlotWindow,  # type: ignore[arg-type]
        )
        self._on_click(self.step_button, lambda: cmd.Step(self.step_seconds))
        self._on_click(self.reset_button, lambda: cmd.Reset())

        @self.speed.on_update
        async def _(event: viser.GuiEvent) -> None:
            if event.client is None:  # our own restore below
                return
            if not self._submit(event, lambda: cmd.SetSpeed(self.speed.value)):
                self.speed.value = self.last_readout.speed

        @self.scene_selector.on_update
        async def _(event: viser.GuiEvent) -> None:
            if event.client is None or self.scene_selector.value == self.scene_name:
                return
            if not self._submit(event, lambda: cmd.LoadScene(self.scene_selector.value)):
                self.scene_selector.value = self.scene_name

    def _on_click(self, button: viser.GuiButtonHandle, make_command) -> None:
        async def clicked(event: viser.GuiEvent) -> None:
            self._submit(event, make_command)

        button.on_click(clicked)

    def _choose_from(
        self,
        dropdown,
        choices: dict[str, float],
        attribute: str,
        tell: Callable[[float], cmd.Command] | None = None,
    ) -> None:
        """A shared dropdown of ``choices``: a value that is not one of them is refused (the
        sender is told) and the dropdown shows the value in force again. With ``tell``, the
        simulation is sent ``tell(value)`` (a view setting: watchers may change it too)."""

        @dropdown.on_update
        async def _(event: viser.GuiEvent) -> None:
            if event.client is None:
                return
            current = next(k for k, v in choices.items() if v == getattr(self, attribute))
            if dropdown.value in choices:
                setattr(self, attribute, choices[dropdown.value])
                if tell is not None:
                    try:
                        self.link.submit(tell(choices[dropdown.value]))
                    except ValueError as error:
                        self.loop.notify(event.client, "Invalid input", str(error))
            else:
                self.loop.notify(event.client, "Invalid input", f"choose one of {list(choices)}")
                dropdown.value = current

    # -- what the simulation tells (SimulationListener) --------------------------------------
    def frame(self, frame: Frame) -> None:
        self.pump.send(frame)

    def error(self, message: str) -> None:
        """Every browser is told (and `on_error`)."""
        for callback in self.on_error:
            callback(message)
        self.loop.notify(None, "Simulation", message)

    def refusal(self, message: str) -> None:
        for callback in self.on_refusal:
            callback(message)

    def scene_loaded(self, name: str, count: int) -> None:
        """A new scene (or a new worker): its view is built from its task (blocks the
        caller until the loop has built it)."""
        task = self.link.scene_task(name)
        self.scene_name, self.scene_count = name, count
        self.comparison_result = ""
        self.shown_task = task
        self.loop.call(lambda: self._show_scene(task))
        memory.freeze_long_lived()

    def recording_started(self, client_id: int | None) -> None:
        self.loop.call(self.record.show_started)

    def recording_finished(self, finished: FinishedRecording) -> None:
        self.loop.call(lambda: self.record.show_finished(finished))

    def comparison(self, count: int, result: SideBySide | str) -> None:
        if count == self.scene_count:
            self.comparison_result = result

    # -- the scene ---------------------------------------------------------------------------
    def _show_scene(self, task: Task) -> None:
        """(Re)build the 3-D scene, the scene's panel and every client's camera presets."""
        scene = scene_named(self.scene_name)
        with self.server.atomic():
            self.scene_view.show(scene, task)
            self.scene_text.content = scene.description
            self.scene_selector.value = scene.name
        self.client_views.use_presets(task.camera_presets())

    # -- frames ------------------------------------------------------------------------------
    def _show_frame(self, frame: Frame) -> bool:
        """Show a frame of the shown scene (on the loop); whether it had poses. The panel's
        widgets follow the simulation only once it has applied every command sent."""
        if frame.scene != self.scene_count:  # read before a scene switch: its view is gone
            return False
        if frame.readout is not None:
            self.last_readout = frame.readout
            self._show_readout(frame.readout)
        quiet = frame.applied >= self.link.submitted
        if frame.poses is not None:
            self.scene_view.show_poses(frame.poses)
        if frame.panel is not None and self.panel is not None:
            self.panel.show(frame.panel, quiet)
        if frame.plots is not None and self.panel is not None:
            self.panel.show_plots(frame.plots)
        return frame.poses is not None

    def _show_readout(self, readout: Readout) -> None:
        running = readout.state is State.RUNNING
        state = f"{readout.speed:g}x" if running else readout.state.value
        digits = 2 if running else 3  # paused: the millisecond a Step advances
        self.readout.content = (
            f"t = {readout.time:.{digits}f} s · {state} · "
            f"real-time factor {readout.realtime_factor:.2f}"
        )
        fault = readout.fault
        self.fault_text.content = "" if fault is None else f"⚠ **{fault}** — press **Reset**."
        self._show_play_state(running)

    def _play_or_pause(self) -> cmd.Command:
        """What the toggle's click means: what its label said when clicked."""
        return cmd.Play() if self.play_button.label == "Play" else cmd.Pause()

    def _show_play_state(self, running: bool) -> None:
        """The Play/Pause toggle shows what a click does (on the loop)."""
        self.play_button.label = "Pause" if running else "Play"
        self.play_button.icon = viser.Icon.PLAYER_PAUSE if running else viser.Icon.PLAYER_PLAY

    # -- running ---------------------------------------------------------------------------
    def start(self) -> DemoServer:
        self.link.start()
        return self

    def stop(self) -> None:
        """Stop the simulation (its thread, or its worker process and the processes it
        started), then the server."""
        self._stopped.set()
        self.link.stop()
        self.scene_view.close()
        self.server.stop()
        for used in (*SCENES.values(), *SIDE_BY_SIDE.values()):
            if used.stop_workers is not None:
                used.stop_workers()
        memory.release_frozen()  # this server's objects may be freed again

    def serve_forever(self) -> None:
        self.start()
        print(f"compliant-ds: open http://{self.server.get_host()}:{self.port} in a browser")
        if self.access.token is not None:
            print(f"compliant-ds: presenter token {self.access.token} (enter it to drive)")
        try:
            while not self._stopped.wait(0.5):
                pass
        except KeyboardInterrupt:
            pass
        finally:
            self.stop()
