"""The physics loop: commands, real-time steps and frames, wherever the simulation runs.

One loop for both places the simulation may live: a thread of the server's interpreter
(`app.web.simulation_link.InProcessLink`) or the main thread of a worker process
(`app.runtime.worker`). It applies the queued commands and steps the task at real-time
pace (`app.runtime.pacing.Runtime`, stopping at the next frame's time), captures the
recording's frames, and at `FrameSchedule`'s rates reads a `Frame` of data. What it has to
say goes to a `SimulationListener`: the server itself in-process, a pipe to it from the
worker; so the listener's arguments are plain data (they pickle).
"""

from __future__ import annotations

import logging
import threading
import time
from typing import Protocol

from app.core.scene import Scene
from app.core.side_by_side import SideBySide
from app.core.task import Task
from app.registry import SIDE_BY_SIDE
from app.runtime.demo_app import DemoApp
from app.runtime.frames import Frame, FrameReader, FrameSchedule
from app.runtime.live_recording import FinishedRecording
from app.web import memory

log = logging.getLogger(__name__)

IDLE_SLEEP = 0.005
"""s the loop sleeps at most between ticks (ours: a fifth of a 30 Hz frame; the runtime's own
`time_to_next_step` is shorter while steps are due)."""


class SimulationListener(Protocol):
    """What the simulation tells the server (from the physics thread or the worker's pipe)."""

    def frame(self, frame: Frame) -> None: ...

    def error(self, message: str) -> None: ...

    def refusal(self, message: str) -> None: ...

    def scene_loaded(self, name: str, count: int) -> None: ...

    def recording_started(self, client_id: int | None) -> None: ...

    def recording_finished(self, finished: FinishedRecording) -> None: ...

    def comparison(self, count: int, result: SideBySide | str) -> None: ...


class PhysicsLoop:
    """Runs ``app`` and tells ``listener`` what the browsers see.

    ``scene_count`` numbers the scenes loaded (a restarted worker goes on counting from the
    server's count), so that a frame of a replaced scene is told apart."""

    def __init__(self, app: DemoApp, listener: SimulationListener, scene_count: int = 0) -> None:
        self.app, self.listener = app, listener
        self.scene_count = scene_count
        self.reader = FrameReader(app.scene)
        self.schedule = FrameSchedule(app.clock())
        self._comparison: SideBySide | str = ""
        app.on_error.append(listener.error)
        app.on_refusal.append(listener.refusal)
        app.on_scene_loaded.append(self._scene_loaded)
        app.recording.on_started.append(listener.recording_started)
        app.recording.on_finished.append(listener.recording_finished)

    def _scene_loaded(self, scene: Scene, task: Task) -> None:
        self.scene_count += 1
        self.reader = FrameReader(scene)
        self._comparison = ""
        self.listener.scene_loaded(scene.name, self.scene_count)
        memory.freeze_long_lived()

    def run(self, stop: threading.Event) -> None:
        """Until ``stop`` is set: commands, the steps due, a frame when one is due."""
        app = self.app
        collector = memory.PeriodicCollector(app.clock())
        while not stop.is_set():
            try:
                # Steps stop at the next frame's time; failed commands and faults reach
                # the listener via on_error.
                app.tick(until=self.schedule.next_render)
                app.recording.capture()
            except Exception:  # the loop must survive anything a scene does wrong
                log.exception("physics loop error; resetting the scene")
                app.reset()
            now = app.clock()
            self.poll(now)
            collector.poll(now)
            time.sleep(min(app.runtime.time_to_next_step(), IDLE_SLEEP))

    def poll(self, now: float) -> None:
        """The frame's parts due at ``now``, and a new side-by-side result (between steps)."""
        parts = self.schedule.due(now)
        if not any(parts):
            return
        try:  # a frame that fails to read is skipped: the simulation is not touched
            frame = self.reader.read(self.app, self.scene_count, parts, self.app.plot_window)
        except Exception:
            log.exception("reading a frame failed; the frame is skipped")
            return
        self.listener.frame(frame)
        comparison = SIDE_BY_SIDE.get(self.app.scene.name)
        if parts[0] and comparison is not None:
            result = comparison.result(self.app.task)
            if result is not self._comparison:
                self._comparison = result
                self.listener.comparison(self.scene_count, result)
