"""The catch scene's "Soft vs hard": the same throw met by a soft and a hard arm, side by side.

Both runs are `app.catch.trial`'s headless replay of the throw from the ready posture (its
task and judgement are the assessment's, `assess catch`), under the live scene's protocol,
run in the replay worker process (`REPLAYS`) with their poses recorded (`PoseRecorder`), so
the figures under each arm are the row `replay` returns for that throw in that mode. The hard
arm stands LANE_SPACING beyond the soft one's thrower; a camera from the side sees both.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from app.catch.controller import CatchingParams
from app.catch.protocol import DEFAULT_PROTOCOL
from app.catch.task import CatchTask
from app.catch.trial import MODES, REPLAYS, settle, settled_task, thrown_row
from app.core.side_by_side import (
    Comparison,
    Lane,
    PoseFrames,
    PoseRecorder,
    SideBySide,
    figure,
)
from app.core.task import CameraPreset
from controllers.trajectory_prediction import Throw

LANE_SPACING = 3.4
"""m between the two arms along x, the throw's axis (ours: a throw starts 1.5-2 m in front of
its arm and a bounced-out object flies off by tens of cm, so one lane's throw stays between
the two arms; seen from the side, both flights cross the picture)."""
AFTERMATH = 0.4
"""s of simulated time kept after a throw is judged (ours: where the object went)."""
LANE_MIDDLE = (0.4, 0.0, 0.3)
"""m from the soft arm's base to the middle of its lane (ours: between the arm, whose hand
ends up to ~0.9 m behind its base after a bounce, and its throw's start 1.5-2 m in front);
the view's centre is half a lane spacing further along x."""
CAMERA_OFFSET = (0.0, -3.8, 1.6)
"""m from the view's centre: from the side and above the hands, so that the floor, not the
sky, is behind the arms (ours, framed on Chromium screenshots at 1280 x 800: both arms, both
flights and the labels above and under the arms, clear of the panel and of the edges)."""


def verdict(row: dict[str, Any]) -> str:
    """A throw's outcome in words: "caught" or "missed: <cause>"."""
    return "caught" if row["success"] else f"missed: {row['failure_cause']}"


def lane_figures(row: dict[str, Any]) -> tuple[tuple[str, str], ...]:
    """The impact figures shown under an arm (names with units; values from the row)."""
    return (
        ("softness γ at interception", figure(row["gamma_at_intercept"])),
        ("relative speed at first contact (m/s)", figure(row["relative_speed_at_first_contact"])),
        ("palm / object speed at first contact", figure(row["speed_ratio_at_first_contact"])),
        ("bounces", figure(row["bounces"])),
        ("peak contact force (N)", figure(row["peak_force_N"], 0)),
    )


def recorded_replay(
    throw: Throw, object_name: str, mode: str, seed: int, params: CatchingParams | None,
    protocol_name: str = DEFAULT_PROTOCOL,
) -> tuple[dict[str, Any], PoseFrames]:  # fmt: skip
    """`app.catch.trial.replay` of the throw in ``mode`` with its poses kept (worker side)."""
    task = settled_task(object_name, mode, seed, params, protocol_name)
    recorder = PoseRecorder(task.sim)
    row = thrown_row(task, throw, seed).as_json()
    end = task.sim.time + AFTERMATH
    while task.sim.time < end:
        task.sim.step()
    return row, recorder.frames()


def soft_vs_hard(
    throw: Throw, object_name: str, seed: int, params: CatchingParams | None, base: np.ndarray,
    protocol_name: str = DEFAULT_PROTOCOL, which: str = "",
) -> SideBySide:  # fmt: skip
    """Both modes' replays of ``throw``, as lanes (runs in the replay worker); ``which`` says
    which throw it is in the caption ("throw 3, launched at t = 12.4 s", say)."""
    calls = [(throw, object_name, mode, seed, params, protocol_name) for mode in MODES]
    runs = REPLAYS.map(recorded_replay, calls)
    lanes = tuple(
        Lane(mode, verdict(row), lane_figures(row), row, frames)
        for mode, (row, frames) in zip(MODES, runs, strict=True)
    )
    speed = float(np.linalg.norm(throw.velocity))
    distance = float(np.linalg.norm((np.asarray(throw.position) - base)[:2]))
    offset = (LANE_SPACING, 0.0, 0.0)
    middle = base + np.asarray(LANE_MIDDLE) + 0.5 * np.asarray(offset)
    return SideBySide(
        scene="catch",
        caption=(
            f"{which + ': ' if which else ''}{object_name} thrown at {speed:.1f} m/s from "
            f"{distance:.1f} m (seed {seed}, {protocol_name} protocol), met by each mode from "
            "the ready posture"
        ),
        lanes=lanes,
        offset=offset,
        camera=CameraPreset(tuple(middle + CAMERA_OFFSET), tuple(middle)),
        label_position=tuple(base + [0.5, 0.0, 1.3]),
        figures_position=tuple(base + [0.5, 0.0, -0.2]),
    )


def _prepare(task: CatchTask, _press: int) -> Callable[[], SideBySide]:
    """The live scene's last throw, its object, the seed, parameters and protocol (physics
    thread)."""
    throw = task.last_throw
    if throw is None:
        raise ValueError("throw something first: Soft vs hard replays the last throw")
    name = task.object_name if task.last_row is None else task.last_row["object"]
    seed, params, base = task.sim.seed, task.params, task.base.copy()
    protocol_name = task.protocol.name
    which = "" if task.last_row is None else f"throw {task.throws}"
    if which and task.throw_time is not None:
        which += f", launched at t = {task.throw_time:.1f} s"
    return lambda: soft_vs_hard(throw, name, seed, params, base, protocol_name, which)


def first_throw(task: CatchTask) -> None:
    """For `record --compare` without a live throw: the throw `assess catch` makes for this
    task's seed (settled, then `random_throw`), made the task's last throw."""
    settle(task)
    task.last_throw = task.random_throw()


SOFT_VS_HARD = Comparison("Soft vs hard", _prepare, first_throw, REPLAYS.close)
"""The catch scene's comparison (its button and `record --compare`)."""
