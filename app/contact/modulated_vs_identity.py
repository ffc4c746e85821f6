"""The contact scene's "Modulated vs M = I": one approach run with and without the modulation,
side by side.

Both runs are `assess contact`'s trial (`app.contact.assessment.run_trial`'s function) for
one seed, which draws the initial posture and the approach speed cap; the objective (leave
or stop) is the panel's. The trials run in a worker process of their own (`REPLAYS`) with
their poses recorded, so the figures under each arm are that trial's row. The live board's pose, the
markers and the panel's other settings do not enter: the approach is the assessment's
(said in the caption). Each press compares the next seed. The M = I arm stands LANE_SPACING
further along x, so a camera from the side sees both boards and both tools' bounces.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from app.contact.assessment import TrialSpec, _trial
from app.contact.task import SurfaceContactTask
from app.core.side_by_side import Comparison, Lane, PoseFrames, PoseRecorder, SideBySide, figure
from app.core.task import CameraPreset
from app.experiments.worker_process import WorkerProcess
from app.sim.scene_builder import BOARD_CENTRE

LANE_SPACING = 1.8
"""m between the two arms along x (ours: an arm and its 60 cm board, and a gap)."""
CAMERA_OFFSET = (0.0, -2.6, 0.3)
"""m from the lanes' middle: from the side, a little above the boards (ours, framed by eye:
both arms, both boards, the tools' height above them and the labels in one view, with a
margin left of the first arm once the browser moves the view clear of its panel)."""
VARIANTS = (("modulated", True), ("M = I", False))


def verdict(row: dict[str, Any]) -> str:
    """An approach's outcome in words."""
    impacts = row["impacts"]
    if impacts == 0:
        return "no contact"
    if row["stable"]:
        return "one touch, stays in contact"
    return f"bounced: {impacts} impacts"


def lane_figures(row: dict[str, Any]) -> tuple[tuple[str, str], ...]:
    return (
        ("impacts", figure(row["impacts"])),
        ("peak contact force (N)", figure(row["peak_force_N"], 0)),
        ("normal speed before the touch (m/s)", figure(row["pre_contact_normal_speed"])),
        ("distance of the touch from x^c (m)", figure(row["contact_error_m"], 3)),
        ("reached the leave / stop point", figure(row["reached_target"])),
    )


def recorded_trial(seed: int, objective: str, modulated: bool) -> tuple[dict[str, Any], PoseFrames]:
    """`assess contact`'s trial with its poses kept (worker side)."""
    recorders: list[PoseRecorder] = []
    spec = TrialSpec(seed, objective, modulated)
    row = _trial(spec, lambda sim: recorders.append(PoseRecorder(sim))).as_json()
    return row, recorders[0].frames()


def modulated_vs_identity(seed: int, objective: str) -> SideBySide:
    """Both variants' trials for ``seed``, as lanes (runs in the replay worker)."""
    runs = REPLAYS.map(recorded_trial, [(seed, objective, m) for _, m in VARIANTS])
    lanes = tuple(
        Lane(label, verdict(row), lane_figures(row), row, frames)
        for (label, _), (row, frames) in zip(VARIANTS, runs, strict=True)
    )
    speed = lanes[0].row["approach_speed_cap"]
    offset = (LANE_SPACING, 0.0, 0.0)
    middle = np.asarray(BOARD_CENTRE) + np.array([-0.3, 0.0, 0.25]) + 0.5 * np.asarray(offset)
    return SideBySide(
        scene="contact",
        caption=f"approach {seed} of assess contact: {objective}, speed cap {speed:.1f} m/s",
        lanes=lanes,
        offset=offset,
        camera=CameraPreset(tuple(middle + CAMERA_OFFSET), tuple(middle)),
        label_position=(0.3, 0.0, 1.7),
        figures_position=(0.3, 0.0, 0.45),
    )


def _prepare(task: SurfaceContactTask, press: int) -> Callable[[], SideBySide]:
    seed, objective = task.sim.seed + press, task.params.modulation.objective
    return lambda: modulated_vs_identity(seed, objective)


REPLAYS = WorkerProcess()
"""The worker process of this comparison's trials."""
MODULATED_VS_IDENTITY = Comparison("Modulated vs M = I", _prepare, stop_workers=REPLAYS.close)
"""The contact scene's comparison (its button and `record --compare`)."""
