"""Scene ``catch``: the soft-catching task's parameters, its Throw button and its overlays.

Drawn: the predicted path, the intercept point and the virtual target γξ°. Plots: γ, the
hand-object distance and the relative speed. The status keeps caught / missed, the
constraint that binds the softness step and the impact at first contact. The last throw met
by both modes is the scene's "Soft vs hard" view (`app.catch.soft_vs_hard`).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from app.catch.controller import Phase
from app.catch.objects import OBJECTS
from app.catch.protocol import PROTOCOLS
from app.catch.task import CatchTask
from app.catch.trial import MODES, REPLAYS
from app.core.overlays import Plot, Polyline, Series, Sphere, Status
from app.core.parameters import Action, Choice, Number, ParameterTable, params_field
from app.core.scene import Scene
from app.core.side_by_side import figure


def _set_object(task: CatchTask, name: str) -> None:
    task.set_object(name)


def caption(task: CatchTask) -> str:
    """The screencast's caption: mode, object, the last throw's verdict, γ at interception
    and the relative speed at first contact (the figures of the status)."""
    if task.outcome is not None:
        verdict = "caught" if task.outcome.success else f"missed: {task.outcome.failure_cause}"
    else:
        verdict = "in flight" if task.throw_time is not None else "ready to throw"
    gamma = task.catcher.telemetry.gamma_at_intercept
    speed = task.meter.impact.relative_speed
    return (
        f"catch · {task.params.mode} · {task.object_name}: {verdict} · γ at interception "
        f"{figure(gamma)} · relative speed at first contact {figure(speed, unit=' m/s')}"
    )


TABLE = ParameterTable(
    [
        Choice("protocol", "Protocol", "§3.5, Table 3.5 (thesis) or the set-up before it (ours)",
               tuple(PROTOCOLS), lambda task: task.protocol.name,
               lambda task, name: task.set_protocol(name)),
        Choice("object", "Object", "Table 3.5: ball, brick, toy", tuple(OBJECTS),
               lambda task: task.object_name, _set_object),
        Choice("mode", "Catching mode", "§3.5: soft (Eq. 3.3.5) or hard (wait at the intercept)",
               ("soft", "hard"), *params_field("mode")),
        Number("gamma0", "γ(0) initial softness", "Table 3.1: γ(0) = 0.2",
               0.05, 0.95, 0.05, *params_field("softness.gamma0")),
        Number("upsilon", "Υ softness rate (1/s)",
               "Table 3.1, Alg-1-2: |γ̇| ≤ Υ; least giving γ 0.67 in 0.32 s (Table 3.5)",
               0.5, 200.0, 0.01, *params_field("softness.upsilon")),
        Number("noise", "Motion-capture noise (m)", "ours: uniform ± noise on each marker sample",
               0.0, 0.02, 0.001, *params_field("capture.noise_m")),
        Number("dropout", "Marker dropout (share)", "§3.5: hidden markers delay tracking",
               0.0, 0.8, 0.05, *params_field("capture.dropout")),
        Number("start_distance", "Prediction start (m of flight)",
               "§3.2.1: the prediction uses about the first 0.4 m of flight",
               0.1, 0.8, 0.05, *params_field("prediction.start_distance")),
        Number("speed_factor", "κ DS speed factor", "ours: time scaling of the learned DS",
               0.5, 8.0, 0.5, *params_field("speed_factor")),
        Number("d_open", "Fingers start closing at (m)", "§3.5 coupled finger DS on ‖ξ − ξ°‖",
               0.05, 0.15, 0.01, *params_field("fingers.d_open")),
        Number("hold_time", "Hold before letting go (s)", "ours: after the intercept time",
               1.1, 3.0, 0.1, *params_field("hold_time")),
    ],
    [Action("Throw", "throw")],
)  # fmt: skip


PHASE_WORDS = {
    Phase.READY: "ready for a throw",
    Phase.WAITING: "tracking the object until its path is predicted (§3.2)",
    Phase.CATCHING: "moving with the object towards the intercept point (Eq. 3.3.5)",
    Phase.STOPPING: "slowing down after the interception",
    Phase.HOLDING: "holding the object",
    Phase.RETURNING: "letting go and returning to the ready posture",
}


def binding_words(binding: str) -> str:
    """The constraint that set the softness step (`maximise_softness`'s name for it), in
    words with its row of Table 3.1."""
    violated = binding.endswith(" (violated)")
    unreachable = binding.endswith(" (workspace unreachable)")
    name = binding.removesuffix(" (violated)").removesuffix(" (workspace unreachable)")
    kind, _, joint = name.partition(" joint ")
    if kind in ("alg-1-6", "alg-1-7"):
        what = "speed" if kind == "alg-1-6" else "acceleration"
        row = f"Table 3.1, {kind.capitalize()}"
        if violated:
            return (
                f"no softness step keeps joint {joint} within its {what} limit ({row}): "
                "the least violation is taken"
            )
        words = f"softness γ limited by joint {joint}'s {what} ({row})"
    else:
        words = {
            "alg-1-1": "softness γ at its bound, 0 < γ < 1 (Table 3.1, Alg-1-1)",
            "alg-1-2": "softness γ limited by its rate |γ̇| ≤ Υ (Table 3.1, Alg-1-2)",
            "workspace": "softness γ limited by the workspace (Table 3.1, Alg-1-8)",
            "hold": "γ̇ held: Alg-1-1 and Alg-1-2 conflict (Table 3.1)",
            "": "—",
        }.get(name, name)
    if unreachable:
        words += "; no step keeps the hand in the workspace (Alg-1-8)"
    return words


def _throw_label(task: CatchTask, row: dict | None) -> str:
    if row is None:
        return f"throw {task.throws} ({task.object_name}, {task.params.mode})"
    return f"throw {task.throws} ({row['object']}, {row['mode']})"


def verdict_text(task: CatchTask) -> str:
    """The last judged throw in one line, from its row (`CatchTask.last_row`, the row the
    assessment makes of a throw)."""
    row = task.last_row
    if row is None:
        return ""
    verdict = "caught" if row["success"] else f"missed: {row['failure_cause']}"
    figures = [f"softness γ at interception {figure(row['gamma_at_intercept'])}"]
    if row["relative_speed_at_first_contact"] is not None:
        figures += [
            f"relative speed at first contact {row['relative_speed_at_first_contact']:.2f} m/s",
            f"{row['bounces']} bounce(s)",
            f"peak contact force {row['peak_force_N']:.0f} N",
        ]
    else:
        figures.append("no contact with the hand")
    return f"**{_throw_label(task, row)}: {verdict}** · " + " · ".join(figures)


def _status(task: CatchTask) -> str:
    """What the arm does now and the last throw's verdict, in words with the thesis'
    symbols."""
    tel = task.catcher.telemetry
    lines = [f"**Caught {task.caught} · missed {task.missed}** · the arm is "
             f"{PHASE_WORDS[task.phase]}"]  # fmt: skip
    if task.throw_time is not None and task.outcome is None:
        lines.append(
            f"{_throw_label(task, None)} under way · softness γ {tel.gamma:.2f} · "
            f"{binding_words(tel.binding)}"
        )
    verdict = verdict_text(task)
    if verdict:
        lines.append(verdict)
    if task.outcome is not None and task.violated_steps:
        share = task.violated_steps / max(task.softness_steps, 1)
        lines.append(
            f"in {100 * share:.0f} % of this throw's softness steps no γ̈ kept every joint "
            "within its limits (Table 3.1, Alg-1-6/7): the least violation was taken"
        )
    for message in (task.catcher.waiting_message, task.message):
        if message:
            lines.append(f"⚠ {message}")
    return "\n\n".join(lines)


def _history(task: CatchTask) -> np.ndarray:
    return np.array(task.history) if task.history else np.zeros((0, 4))


def _predicted_path(task: CatchTask) -> np.ndarray | None:
    predictor = task.catcher.predictor
    if not (predictor.ready and task.catcher.tracking):
        return None
    return predictor.path(task.sim.time)[1]


def _intercept(task: CatchTask) -> np.ndarray | None:
    intercept = task.catcher.telemetry.intercept
    return None if intercept is None else intercept.position


def _virtual_target(task: CatchTask) -> np.ndarray | None:
    if task.phase is not Phase.CATCHING:
        return None
    return task.catcher.telemetry.virtual_target


ASSESSMENT_JSON = Path(__file__).resolve().parents[2] / "benchmarks/results/catch_assessment.json"
"""The committed `assess catch` (read, never copied: it is rerun as the catch changes)."""


def caught_rates(path: Path = ASSESSMENT_JSON) -> str:
    """How often each object is caught in each mode, from the committed assessment."""
    try:
        result = json.loads(path.read_text())
        summary = result["summary"]
        cells = []
        for name in OBJECTS:
            rates = [
                f"{mode} {100 * summary[mode]['objects'][name]['success_rate']:.0f} %"
                for mode in MODES
            ]
            cells.append(f"{name} {' / '.join(rates)}")
        trials = summary[MODES[0]]["objects"][next(iter(OBJECTS))]["trials"]
    except (OSError, ValueError, KeyError, TypeError):
        return "How often each object is caught: no committed assessment to read."
    return (
        f"**How often each object is caught** (the committed `assess catch`, {trials} throws "
        f"per object and mode): {' · '.join(cells)}."
    )


def _guide() -> str:
    return "\n\n".join([
        "**What you see.** The arm meets the thrown object on its predicted path and moves "
        "with it while the fingers close: the softness γ (Table 3.1) is raised as far as the "
        "joints allow, so the hand arrives slower than the object and takes it gently.",
        "**Try first:** press *Throw*, then *Soft vs hard* (below) — the same throw met by a "
        "soft and a hard arm side by side (hard: the hand waits at the intercept point, "
        "§3.5). The thesis' Table 3.5 compares the two modes over 20 throws per object.",
        caught_rates(),
    ])  # fmt: skip


CATCH = Scene(
    CatchTask,
    TABLE,
    (
        Status(_status),
        Polyline("/catch/predicted_path", (90, 90, 220), _predicted_path),
        Sphere("/catch/intercept", 0.025, (30, 200, 90), _intercept, opacity=0.6),
        Sphere("/catch/virtual_target", 0.018, (250, 160, 30), _virtual_target),
        Plot("gamma", (Series("γ", "#1f77b4", 1),), _history, min_span=0.1, y_range=(0.0, 1.0)),
        # A missed object rolls away: beyond 3 m (ours: the throws start ~1.9 m from the
        # hand) it is drawn on the axis's top edge.
        Plot(
            "distance",
            (Series("hand–object (m, ≤ 3)", "#d62728", 2),),
            _history,
            min_span=0.1,
            y_range=(0.0, 0.5),
            y_clip=(0.0, 3.0),
        ),
        Plot("speed", (Series("relative speed (m/s)", "#2ca02c", 3),), _history, min_span=0.5),
    ),
    stop_workers=REPLAYS.close,
    caption=caption,
    guide=_guide,
)
