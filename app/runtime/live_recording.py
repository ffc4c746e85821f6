"""The Record button's recording, where the simulation runs.

A press (`app.runtime.commands.Record`, applied between steps) starts a `LiveRecorder`
for the client who pressed; the physics loop captures a frame after its steps
(`capture`); a second press, a full recorder or a scene switch (the recording belongs to
the old scene's model) encodes it. Rendering and encoding happen where the simulation's
OpenGL context lives (the physics thread, or the worker process); the subscribers
(`on_started`, `on_finished`) hear of it with plain data, so the news can cross a pipe.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable

from app.core.task import Task
from app.recording.screencast import LiveRecorder


@dataclasses.dataclass(frozen=True)
class FinishedRecording:
    client_id: int | None
    """The client who started it (None: started without a browser)."""
    file_name: str
    seconds: float
    mp4: bytes
    """The file (empty if no frame was taken)."""


class LiveRecording:
    """The recording in progress, if any, and who started it."""

    def __init__(self) -> None:
        self.recorder: LiveRecorder | None = None
        self._client_id: int | None = None
        self._scene_name = ""
        self.on_started: list[Callable[[int | None], None]] = []
        self.on_finished: list[Callable[[FinishedRecording], None]] = []

    def press(self, task: Task, scene_name: str, client_id: int | None) -> None:
        if self.recorder is None:
            self.recorder = LiveRecorder(task)
            self._client_id, self._scene_name = client_id, scene_name
            for callback in self.on_started:
                callback(client_id)
        else:
            self.finish()

    def capture(self) -> None:
        """A frame if one is due (after the physics loop's steps); encodes when full."""
        if self.recorder is not None:
            self.recorder.capture()
            if self.recorder.full:
                self.finish()

    def finish(self) -> None:
        """Encode the recording in progress (none: nothing) and tell the subscribers."""
        recorder = self.recorder
        if recorder is None:
            return
        finished = FinishedRecording(
            self._client_id,
            f"compliant-ds-{self._scene_name}-{time.strftime('%Y%m%d-%H%M%S')}.mp4",
            len(recorder.frames) / recorder.params.fps,
            recorder.finish(),
        )
        self.recorder = None
        for callback in self.on_finished:
            callback(finished)
