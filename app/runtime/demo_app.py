"""The demo without a screen: one scene's task, its runtime, the command queue and events.

`DemoServer` (app/web/server.py) puts a viser GUI on top and subscribes to the events, in the
way dm_control's viewer runtime offers ``on_error`` and ``on_episode_begin``; tests and
headless runs use `DemoApp` directly.
"""

from __future__ import annotations

import collections
import logging
import time
from collections.abc import Callable

import mujoco

from app.core.scene import Scene
from app.core.task import Task
from app.registry import scene_named
from app.runtime.commands import Command, CommandQueue, plain_name
from app.runtime.frames import PLOT_WINDOWS
from app.runtime.live_recording import LiveRecording
from app.runtime.pacing import Runtime
from app.runtime.state import State

log = logging.getLogger(__name__)

MAX_ERRORS_KEPT = 50
"""Recent error messages kept for late readers (ours: a screenful; the rest is logged)."""

INSTABILITY_WARNINGS = {
    mujoco.mjtWarning.mjWARN_BADQPOS: "positions",
    mujoco.mjtWarning.mjWARN_BADQVEL: "velocities",
    mujoco.mjtWarning.mjWARN_BADQACC: "accelerations",
}
"""MuJoCo's warnings that it found the state unstable (and reset the data itself)."""


class DemoApp:
    """Owns the current scene's task; applies queued commands and advances time."""

    def __init__(
        self,
        scene_name: str = "reach",
        seed: int = 0,
        clock: Callable[[], float] = time.monotonic,
        paused: bool = False,
    ) -> None:
        """``paused``: start paused (a scripted run that only Steps is then deterministic)."""
        self.seed = seed
        self.clock = clock
        self.commands = CommandQueue()
        self.commands_applied = 0
        """Commands drained and applied (or refused) so far."""
        self.plot_window = next(iter(PLOT_WINDOWS.values()))
        """s of history the plots show (`app.runtime.commands.SetPlotWindow`)."""
        self.recording = LiveRecording()
        self.drag_owner: int | None = None
        self.errors: collections.deque[str] = collections.deque(maxlen=MAX_ERRORS_KEPT)
        self.on_error: list[Callable[[str], None]] = []
        self.on_refusal: list[Callable[[str], None]] = []
        """Told, besides on_error, of each command refused as not possible now or not valid
        (its ValueError: bad input, a button pressed while its work runs), not a fault."""
        self.on_reset: list[Callable[[Task], None]] = []
        self.on_scene_loaded: list[Callable[[Scene, Task], None]] = []
        self.scene: Scene = scene_named(scene_name)
        self.task: Task = self.scene.create(seed)
        self.runtime = Runtime(self.task.sim.step, self.task.sim.control_dt, clock=clock)
        if paused:
            self.runtime.pause()

    @property
    def state(self) -> State:
        return self.runtime.state

    @property
    def fault(self) -> str | None:
        """What stopped the simulation (an exception in a step, a MuJoCo instability)
        while the state is FAULTED: nothing runs until Reset."""
        return self.runtime.fault

    def load_scene(self, name: str) -> None:
        """The new scene runs if the old one ran, else it starts paused (a fault ends). A
        recording in progress is finished first (it belongs to the old scene's model)."""
        scene = scene_named(name)
        self.recording.finish()
        speed, running = self.runtime.speed, self.runtime.state is State.RUNNING
        self.scene, self.task = scene, scene.create(self.seed)
        self.runtime = Runtime(self.task.sim.step, self.task.sim.control_dt, clock=self.clock)
        self.runtime.speed = speed
        if not running:
            self.runtime.pause()
        self.drag_owner = None
        for callback in self.on_scene_loaded:
            callback(self.scene, self.task)

    def reset(self) -> None:
        self.task.reset()
        self.runtime.clear_fault()
        for callback in self.on_reset:
            callback(self.task)

    def report(self, message: str) -> None:
        """Keep an error message and tell every subscriber."""
        self.errors.append(message)
        for callback in self.on_error:
            callback(message)

    def submit(self, command: Command) -> None:
        self.commands.put(command)

    def process_commands(self) -> list[str]:
        """Apply every queued command; returns the messages of those that failed."""
        failures = []
        for command in self.commands.drain():
            self.commands_applied += 1
            try:
                command.apply(self)
            except ValueError as error:
                failures.append(f"{plain_name(command)}: {error}")
                for callback in self.on_refusal:
                    callback(failures[-1])
            except Exception as error:  # a bug in one command must not lose the others
                log.exception("command %s failed", type(command).__name__)
                failures.append(f"{plain_name(command)} failed: {type(error).__name__}: {error}")
        for message in failures:
            self.report(message)
        return failures

    def tick(self, until: float | None = None) -> int:
        """Commands, then the steps that are due (none once the clock reads ``until``:
        `Runtime.tick`). A step that raises, a state that is not finite, or one of MuJoCo's
        instability warnings (mjWARN_BADQACC etc.: MuJoCo resets the data itself) pauses the
        simulation with a fault until Reset; the server serves on."""
        self.process_commands()
        if self.runtime.state is State.FAULTED:
            return 0
        warnings = self._instability_warnings()
        try:
            steps = self.runtime.tick(until)
        except Exception as error:  # a controller or scene bug must not stop the demo
            log.exception("simulation step failed")
            self._stop_with_fault(f"{type(error).__name__}: {error}")
            return 0
        for kind, count in self._instability_warnings().items():
            if count > warnings[kind]:
                self._stop_with_fault(
                    f"MuJoCo found the {INSTABILITY_WARNINGS[kind]} unstable ({kind.name}) "
                    f"near t = {self.task.sim.time:.3f} s"
                )
                break
        return steps

    def _instability_warnings(self) -> dict[mujoco.mjtWarning, int]:
        warning = self.task.sim.data.warning
        return {kind: int(warning[kind].number) for kind in INSTABILITY_WARNINGS}

    def _stop_with_fault(self, message: str) -> None:
        self.runtime.stop_with_fault(message)
        self.report(f"{message}. The simulation is paused: press Reset.")
