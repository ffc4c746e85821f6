"""The demo without a screen: one scene, its runtime and the command queue.

`DemoServer` (app/server.py) puts a viser GUI on top; tests and headless runs use
`DemoApp` directly.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable

from app.commands import Command, CommandQueue
from app.runtime import Runtime
from app.scenes import SCENES
from app.scenes.base import Scene

log = logging.getLogger(__name__)


class DemoApp:
    """Owns the current scene; applies queued commands and advances time."""

    def __init__(
        self,
        scene_name: str = "reach",
        seed: int = 0,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        if scene_name not in SCENES:
            raise ValueError(f"unknown scene {scene_name!r}; choose one of {sorted(SCENES)}")
        self.seed = seed
        self.clock = clock
        self.commands = CommandQueue()
        self.drag_owner: int | None = None
        self.scene_loaded: list[Callable[[Scene], None]] = []
        self.errors: list[str] = []
        self.scene: Scene = SCENES[scene_name](seed=seed)
        self.runtime = Runtime(self.scene.sim.step, self.scene.sim.control_dt, clock=clock)

    def load_scene(self, name: str) -> None:
        speed, paused = self.runtime.speed, self.runtime.paused
        self.scene = SCENES[name](seed=self.seed)
        self.runtime = Runtime(self.scene.sim.step, self.scene.sim.control_dt, clock=self.clock)
        self.runtime.speed, self.runtime.paused = speed, paused
        self.drag_owner = None
        for callback in self.scene_loaded:
            callback(self.scene)

    def submit(self, command: Command) -> None:
        self.commands.put(command)

    def process_commands(self) -> list[str]:
        """Apply every queued command; returns the messages of those that failed."""
        failures = []
        for command in self.commands.drain():
            try:
                command.apply(self)
            except ValueError as error:
                failures.append(f"{type(command).__name__}: {error}")
        self.errors.extend(failures)
        return failures

    def tick(self) -> int:
        """Commands, then the steps that are due. A diverged simulation is reset."""
        self.process_commands()
        try:
            return self.runtime.tick()
        except FloatingPointError as error:
            log.warning("%s; resetting the scene", error)
            self.errors.append(f"simulation diverged and was reset: {error}")
            self.scene.reset()
            return 0
