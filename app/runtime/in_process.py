"""The simulation on a thread of the server's own interpreter (tests, `serve --in-process`).

The same `PhysicsLoop` as the worker process (`app.runtime.worker`), with the server as
its listener, called from the physics thread; the server may also reach the live `app`
directly (the tests do).
"""

from __future__ import annotations

import threading

from app.core.task import Task
from app.runtime.commands import Command
from app.runtime.demo_app import DemoApp
from app.runtime.physics_loop import PhysicsLoop, SimulationListener

JOIN_TIMEOUT = 5.0
"""s `stop` waits for the physics thread (ours: a tick is at most a frame's steps)."""


class InProcessLink:
    """``app`` run by a `PhysicsLoop` on a physics thread, telling ``listener``."""

    fault: str | None = None
    """A thread does not die as a process does: faults are the runtime's own (`Readout`)."""

    def __init__(self, app: DemoApp, listener: SimulationListener) -> None:
        self.app = app
        self.loop = PhysicsLoop(app, listener)
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    @property
    def submitted(self) -> int:
        return self.app.commands.submitted

    def scene_task(self, name: str) -> Task:
        """The live task (the server builds its view from it; no copy is needed here)."""
        assert self.app.scene.name == name
        return self.app.task

    def submit(self, command: Command) -> None:
        self.app.submit(command)

    def start(self) -> None:
        self._thread = threading.Thread(
            target=self.loop.run, args=(self._stop,), name="physics", daemon=True
        )
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=JOIN_TIMEOUT)
