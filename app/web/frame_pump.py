"""The frame pump: frames of data from the simulation, shown on viser's loop.

The simulation (a physics thread, or a worker process through its pipe) reads a `Frame`
between steps at `app.runtime.frames.FrameSchedule`'s rates and hands it here without
waiting, so the physics never waits for the network. One frame waits at most: while the
loop has not shown it, a newer one replaces it (`Frame.merged`: the newest of each part), so
a busy loop shows fewer, current frames instead of a growing queue of old ones.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable

from app.runtime.frames import Frame
from app.web.event_loop import LoopCalls

log = logging.getLogger(__name__)

Show = Callable[[Frame], bool]
"""Shows a frame on viser's loop; whether it showed poses."""


class FramePump:
    """Hands the newest frame to the loop, one at a time."""

    def __init__(self, loop: LoopCalls, show: Show) -> None:
        self.loop, self.show = loop, show
        self.frames_rendered = 0
        """Frames with poses the loop has shown."""
        self.frames_dropped = 0
        """Frames replaced by a newer one before the loop showed them."""
        self._lock = threading.Lock()
        self._waiting: Frame | None = None

    def send(self, frame: Frame) -> None:
        """From any thread: the frame is shown soon, unless a newer one replaces it first."""
        with self._lock:
            if self._waiting is not None:
                self._waiting = self._waiting.merged(frame)
                self.frames_dropped += 1
                return
            self._waiting = frame
        self.loop.post(self._show_waiting)

    def _show_waiting(self) -> None:
        with self._lock:
            frame, self._waiting = self._waiting, None
        if frame is None:
            return
        try:
            self.frames_rendered += self.show(frame)
        except Exception:
            log.exception("drawing failed; the frame is skipped")
