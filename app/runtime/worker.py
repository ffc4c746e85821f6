"""The simulation in a worker process (issue 25, item 1), and the server's end of its pipes.

Why: with the physics thread in the server's interpreter, viser's fan-out to every browser
and the physics take turns at one interpreter lock (`bench load --clients 32 --scene dual`:
real-time factor 0.23). In a worker process the physics has an interpreter of its own; the
server process only speaks viser.

Two one-way pipes, plain data both ways. Commands (`app.runtime.commands`, frozen
dataclasses, validated in the server before they are sent) go to the worker, whose
`PhysicsLoop` applies them between steps. Back come the `SimulationListener` calls as
``(method name, arguments)``: frames (`app.runtime.frames.Frame`), errors, refusals, scene
loads, recordings, side-by-side results. A worker-side sender thread keeps one frame slot:
a frame the pipe has not taken yet is replaced by the newest (`Frame.merged`), so neither
side ever holds a growing queue of frames, and the physics never waits for the pipe; the
other messages are few and keep their order (all that came before a frame is sent before it).

The worker is started with "spawn" (a fresh interpreter: never a fork of a process with
viser's threads), not daemonic (it starts the side-by-side replays' process). It ignores
Ctrl-C (the server stops it in order) and stops when the server closes its command pipe or
dies. A worker that dies is reported as a fault (`WorkerLink`); Reset starts a new one with
the current scene.
"""

from __future__ import annotations

import atexit
import collections
import contextlib
import gc
import logging
import multiprocessing
import pickle
import signal
import threading
from multiprocessing.connection import Connection

from app.core.side_by_side import SideBySide
from app.core.task import Task
from app.registry import SCENES, SIDE_BY_SIDE, scene_named
from app.runtime import commands as cmd
from app.runtime.demo_app import DemoApp
from app.runtime.frames import Frame, Readout
from app.runtime.live_recording import FinishedRecording
from app.runtime.physics_loop import PhysicsLoop, SimulationListener
from app.runtime.state import State
from app.web import memory

log = logging.getLogger(__name__)

STOP_TIMEOUT = 10.0
"""s the server waits for a worker to stop in order before it kills it (ours: a recording
being encoded at the moment of stopping takes a few seconds)."""

LISTENER_CALLS = frozenset(
    ("frame", "error", "refusal", "scene_loaded", "recording_started", "recording_finished",
     "comparison")
)  # fmt: skip
"""The `SimulationListener` methods a worker may call through the pipe (nothing else)."""


class ForwardedErrors(logging.Handler):
    """Sends the worker's ERROR log records to the server, which logs them as its own
    (what a log handler in the server, e.g. `bench load`'s, counts)."""

    def __init__(self, listener: PipeListener) -> None:
        super().__init__(logging.ERROR)
        self.listener = listener

    def emit(self, record: logging.LogRecord) -> None:
        self.listener.logged(f"{record.name}: {self.format(record)}")  # with its traceback


class PipeListener:
    """The worker's `SimulationListener`: sends each call down the pipe from a thread of
    its own, keeping only the newest frame not yet sent."""

    def __init__(self, conn: Connection) -> None:
        self._conn = conn
        self._ready = threading.Condition()
        self._messages: collections.deque[tuple[str, tuple]] = collections.deque()
        self._frame: Frame | None = None
        self._closed = False
        self._thread = threading.Thread(target=self._send_all, name="frames", daemon=True)
        self._thread.start()

    def frame(self, frame: Frame) -> None:
        with self._ready:
            self._frame = frame if self._frame is None else self._frame.merged(frame)
            self._ready.notify()

    def _tell(self, name: str, *args: object) -> None:
        with self._ready:
            self._messages.append((name, args))
            self._ready.notify()

    def error(self, message: str) -> None:
        self._tell("error", message)

    def refusal(self, message: str) -> None:
        self._tell("refusal", message)

    def scene_loaded(self, name: str, count: int) -> None:
        self._tell("scene_loaded", name, count)

    def recording_started(self, client_id: int | None) -> None:
        self._tell("recording_started", client_id)

    def recording_finished(self, finished: FinishedRecording) -> None:
        self._tell("recording_finished", finished)

    def comparison(self, count: int, result: SideBySide | str) -> None:
        self._tell("comparison", count, result)

    def logged(self, message: str) -> None:
        """An error the worker logged (the server logs it again: `WorkerLink`)."""
        self._tell("logged", message)

    def _send_all(self) -> None:
        while True:
            with self._ready:
                self._ready.wait_for(
                    lambda: self._messages or self._frame is not None or self._closed
                )
                messages, frame = list(self._messages), self._frame
                self._messages.clear()
                self._frame = None
                if not messages and frame is None:  # closed, everything sent
                    return
            try:
                for message in messages:
                    self._conn.send(message)
                if frame is not None:
                    self._conn.send(("frame", (frame,)))
            except OSError:  # the server is gone
                return

    def close(self) -> None:
        """Send what is waiting, then close the pipe."""
        with self._ready:
            self._closed = True
            self._ready.notify()
        self._thread.join(timeout=STOP_TIMEOUT)
        self._conn.close()


def run_worker(
    scene: str, seed: int, paused: bool, scene_count: int, commands: Connection, out: Connection
) -> None:
    """The worker process: the scene's `DemoApp` and its `PhysicsLoop`, commands from
    ``commands`` (None, or the pipe's end, stops it), the listener's calls to ``out``."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C: the server stops us in order
    memory.return_large_blocks_to_the_os()
    try:
        _simulate(scene, seed, paused, scene_count, commands, out)
    finally:
        # The scene's objects freed before the interpreter's exit, which leaves frozen
        # objects and cycles alive: nanobind (proxsuite's bindings) then printed "leaked 1
        # instances! … proxqp.dense.QP" and 20 types at a dual worker's every stop.
        memory.release_frozen()
        gc.collect()


def _simulate(
    scene: str, seed: int, paused: bool, scene_count: int, commands: Connection, out: Connection
) -> None:
    app = DemoApp(scene, seed=seed, paused=paused)
    listener = PipeListener(out)
    logging.getLogger("app").addHandler(ForwardedErrors(listener))
    loop = PhysicsLoop(app, listener, scene_count)
    memory.freeze_long_lived()
    stop = threading.Event()

    def receive() -> None:
        while True:
            try:
                command = commands.recv()
            except (EOFError, OSError):  # the server closed the pipe or died
                break
            if command is None:
                break
            app.submit(command)
        stop.set()

    threading.Thread(target=receive, name="commands", daemon=True).start()
    try:
        loop.run(stop)
    finally:
        for used in (*SCENES.values(), *SIDE_BY_SIDE.values()):
            if used.stop_workers is not None:  # the replay processes this worker started
                used.stop_workers()
        listener.close()
        commands.close()


class WorkerLink:
    """The server's end: starts the worker, sends it commands, calls ``listener`` with what
    it says (on a receiving thread), and reports its death as a fault until Reset."""

    def __init__(
        self, scene: str, seed: int, listener: SimulationListener, paused: bool = False
    ) -> None:
        scene_named(scene)
        self.scene_name, self.seed, self.listener, self.paused = scene, seed, listener, paused
        self.scene_count = 0
        self.submitted = 0
        """Commands sent to the current worker (the frames' ``applied`` counts them)."""
        self.fault: str | None = None
        """Why the worker stopped, while no new one has been started (Reset)."""
        self.process: multiprocessing.process.BaseProcess | None = None
        self._commands: Connection | None = None
        self._receiver: threading.Thread | None = None
        self._send_lock = threading.Lock()
        self._stopping = False
        self._settings: dict[type, cmd.Command] = {}
        """The last speed and plot window sent (a restarted worker is sent them again)."""
        self._last_readout = Readout(0.0, State.PAUSED if paused else State.RUNNING, 1.0, 0.0, None)

    def scene_task(self, name: str) -> Task:
        """A task of scene ``name`` built here, for its static description (the model for
        mjviser, the panel's first values, the cameras): 45-80 ms per scene on this machine,
        less than the 5.5 MB pickled model the worker would send."""
        return scene_named(name).create(self.seed)

    def start(self) -> None:
        # A server that exits without `stop` stops its worker first (multiprocessing's own
        # exit handler, registered before, would wait for it forever).
        atexit.register(self.stop)
        self._spawn(paused=self.paused)

    def _spawn(self, paused: bool) -> None:
        context = multiprocessing.get_context("spawn")
        commands_out, commands_in = context.Pipe(duplex=False)
        frames_out, frames_in = context.Pipe(duplex=False)
        process = context.Process(
            target=run_worker,
            args=(self.scene_name, self.seed, paused, self.scene_count, commands_out, frames_in),
            name="compliant-ds simulation",
            daemon=False,  # a daemonic process may not start the side-by-side replays' process
        )
        process.start()
        commands_out.close()  # the worker's ends: the pipes then end when the worker does
        frames_in.close()
        with self._send_lock:
            self.process, self._commands, self.submitted, self.fault = process, commands_in, 0, None
        self._receiver = threading.Thread(
            target=self._receive, args=(process, frames_out), name="simulation pipe", daemon=True
        )
        self._receiver.start()

    def _receive(self, process: multiprocessing.process.BaseProcess, conn: Connection) -> None:
        while True:
            try:
                name, args = conn.recv()
            except (EOFError, OSError):  # the worker ended
                break
            if name == "logged":
                log.error("the simulation process logged %s", *args)
                continue
            if name not in LISTENER_CALLS:
                log.error("the simulation process sent an unknown message %r", name)
                continue
            if name == "frame" and args[0].readout is not None:
                self._last_readout = args[0].readout
            elif name == "scene_loaded":
                self.scene_name, self.scene_count = args
            try:
                getattr(self.listener, name)(*args)
            except Exception:  # the server's showing must not stop the pipe
                log.exception("showing the simulation's %s failed", name)
        conn.close()
        process.join(timeout=STOP_TIMEOUT)
        if process is self.process and not self._stopping:
            self._died(process.exitcode)

    def _died(self, exitcode: int | None) -> None:
        how = (
            f"killed by signal {-exitcode}"
            if exitcode is not None and exitcode < 0
            else (f"exit code {exitcode}")
        )
        self.fault = f"the simulation process stopped ({how})"
        last = self._last_readout
        self.listener.frame(
            Frame(
                scene=self.scene_count,
                applied=self.submitted,
                time=last.time,
                readout=Readout(last.time, State.FAULTED, last.speed, 0.0, self.fault),
            )
        )
        self.listener.error(f"{self.fault}. Press Reset to start it again.")

    def submit(self, command: cmd.Command) -> None:
        """Send ``command`` to the worker; a ValueError if it cannot go (the worker stopped:
        only Reset, which starts a new one; a command that does not pickle)."""
        if self.fault is not None:
            if isinstance(command, cmd.Reset):
                self._restart()
                return
            raise ValueError(f"{self.fault}: press Reset")
        try:
            data = pickle.dumps(command)
        except (pickle.PicklingError, AttributeError, TypeError) as error:
            raise ValueError(
                f"{cmd.plain_name(command)} cannot be sent to the simulation process ({error})"
            ) from None
        with self._send_lock:
            assert self._commands is not None
            try:
                self._commands.send_bytes(data)
            except OSError:
                raise ValueError("the simulation process stopped: press Reset") from None
            self.submitted += 1
        if isinstance(command, cmd.SetSpeed | cmd.SetPlotWindow):
            self._settings[type(command)] = command

    def _restart(self) -> None:
        """A new worker with the current scene, paused (as after a fault's Reset), with the
        speed and plot window in force; the server rebuilds its view as for a scene switch."""
        self.scene_count += 1
        self.listener.scene_loaded(self.scene_name, self.scene_count)
        self._spawn(paused=True)
        for setting in list(self._settings.values()):
            self.submit(setting)

    def stop(self) -> None:
        """Stop the worker in order (killed after STOP_TIMEOUT) and wait for its pipe."""
        atexit.unregister(self.stop)
        self._stopping = True
        with self._send_lock:
            if self._commands is not None:
                with contextlib.suppress(OSError):
                    self._commands.send(None)
        process = self.process
        if process is not None:
            process.join(timeout=STOP_TIMEOUT)
            if process.is_alive():
                process.kill()
                process.join(timeout=STOP_TIMEOUT)
        if self._commands is not None:
            self._commands.close()
        if self._receiver is not None:
            self._receiver.join(timeout=STOP_TIMEOUT)
