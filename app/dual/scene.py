"""Scene ``dual``: the coordination's parameters (τ automatic or held, k, γ(0)), the
motion-capture degradations, the collision source and solver; buttons for the box walking
in, the rod, a car part; the box gizmo; the virtual object drawn as a ghost with its
reaching points, the intercept, the arms' own targets and the predicted path; plots of τ₁,
τ₂, γ and each hand's distance to its reaching point."""

from __future__ import annotations

import dataclasses

import numpy as np

from app.core.overlays import Gizmo, Plot, Polyline, Series, Sphere, Status
from app.core.parameters import Action, Choice, Number, ParameterTable, params_field
from app.core.scene import Scene
from app.dual.attempt import verdict_text
from app.dual.objects import OBJECTS
from app.dual.task import HANDOVER_PARTS, WALK_SPEEDS, DualTask
from app.sca.rows import COLLISION_SOURCES
from app.sca.two_arm_ik import IK_SOLVERS


def _held_tau(index: int):
    def get(task: DualTask) -> float:
        """The τ_i in force: the held value, or the automatic one (then the slider is
        disabled and shows what the coordination uses)."""
        if task.params.coordination.tau_mode == "held":
            return task.params.coordination.tau_held[index]
        return float(task.coordinator.telemetry.taus[index])

    def set_(task: DualTask, value: float) -> None:
        taus = list(task.params.coordination.tau_held)
        taus[index] = value
        coordination = dataclasses.replace(task.params.coordination, tau_held=tuple(taus))
        task.set_params(dataclasses.replace(task.params, coordination=coordination))

    return get, set_


def _tau_is_held(task: DualTask) -> bool:
    return task.params.coordination.tau_mode == "held"


TABLE = ParameterTable(
    [
        Choice("tau_mode", "τ allocation", "Eq. 4.4.7 (auto) or held at the sliders",
               ("auto", "held"), *params_field("coordination.tau_mode")),
        Number("tau1", "τ₁ arm 1 held", "Eq. 4.4.1: 0 own target, 1 the virtual object",
               0.0, 1.0, 0.05, *_held_tau(0), enabled=_tau_is_held,
               decided_by="tau_mode"),
        Number("tau2", "τ₂ arm 2 held", "Eq. 4.4.1: 0 own target, 1 the virtual object",
               0.0, 1.0, 0.05, *_held_tau(1), enabled=_tau_is_held,
               decided_by="tau_mode"),
        Number("k", "k τ time constant", "Eq. 4.4.7 (the authors' code: 1/k = 10)",
               0.01, 1.0, 0.01, *params_field("coordination.synchronisation.k")),
        Number("gamma0", "γ(0) initial coordination", "Eq. 4.4.14 (0; 0.5 for the fast rod)",
               0.0, 0.95, 0.05, *params_field("coordination.virtual_object.gamma0")),
        Number("vo_gain", "g virtual-object gain (rad/s)",
               "ours: A^V = [[0, I], [−g²I, −2gI]] (the authors' RSS-16 form)",
               2.0, 20.0, 1.0, *params_field("coordination.virtual_object.gain")),
        Number("speed_factor", "κ arm DS speed factor", "ours: time scaling of the learned DS",
               1.0, 5.0, 0.5, *params_field("coordination.speed_factor")),
        Number("noise", "Motion-capture noise (m)", "§4.6.2.2: ±0.0005 to ±0.05 m",
               0.0, 0.05, 0.0005, *params_field("capture.capture.noise_m")),
        Number("dropout", "Marker dropout (share)", "ours: lost samples, i.i.d.",
               0.0, 0.8, 0.05, *params_field("capture.capture.dropout")),
        Number("unmeasured", "Unmeasured share", "Figs 4.12, 4.20: up to 85 % of the points",
               0.0, 0.85, 0.05, *params_field("capture.unmeasured_share")),
        Number("walk_speed", "Walk-in speed (m/s)", "§4.6.2.2: 0.25, 1.25, 3.75 m/s",
               WALK_SPEEDS[0], WALK_SPEEDS[-1], 0.25, *params_field("walk_speed")),
        Choice("part", "Car part", "Table 4.2", HANDOVER_PARTS, *params_field("part")),
        Choice("source", "Collision source", "§4.5: learned Γ, exact distance, pairs",
               COLLISION_SOURCES, *params_field("source")),
        Choice("solver", "IK solver", "Eq. 4.5.2 by proxsuite, or the projection DS (4.5.5)",
               IK_SOLVERS, *params_field("solver")),
    ],
    [Action("Walk in", "walk_in"), Action("Throw the rod", "throw"),
     Action("Hand over", "hand_over")],
)  # fmt: skip


def _history(task: DualTask) -> np.ndarray:
    return task.history.array()


def _intercept_text(task: DualTask) -> str:
    intercept = task.coordinator.telemetry.intercept
    if intercept is None:
        return "no meeting point yet (the object is outside both arms' reach)"
    ahead = intercept.time - task.sim.time
    if ahead > 0:
        return f"meeting point (intercept, §4.3) in {ahead:.2f} s"
    return "meeting point (intercept, §4.3) reached"


def _status(task: DualTask) -> str:
    """What the arms do now, in words with the thesis symbols, and the last action's verdict."""
    tel = task.coordinator.telemetry
    gaps = task.history[-1][4:] if task.history else (np.nan, np.nan)
    if task.grasped:
        hands = "both hands closed, the arms stopped (Fig. 4.10)"
    else:
        hands = (
            " · ".join(
                f"hand {i + 1} {100 * g:.1f} cm from its reaching point" for i, g in enumerate(gaps)
            )
            + f" (the hands close when both are within {100 * task.params.grasp_distance:.0f} cm)"
        )
    mode = task.params.coordination.tau_mode
    lines = [
        f"**{OBJECTS[task.object_name].label}** · {_intercept_text(task)}",
        f"share of the joint task τ₁ {tel.taus[0]:.2f}, τ₂ {tel.taus[1]:.2f} "
        f"({'automatic, Eq. 4.4.7' if mode == 'auto' else 'held'}) · coordination γ "
        f"{tel.gamma:.2f} (Eq. 4.4.14)",
        hands,
    ]
    if task.attempt is not None:
        lines.append(verdict_text(task.attempt))
    return "\n\n".join(lines)


def _reaching_point(index: int):
    def position(task: DualTask) -> np.ndarray | None:
        points = task.coordinator.telemetry.reaching_points
        return None if points is None else points[index]

    return position


def _virtual_point(index: int):
    def position(task: DualTask) -> np.ndarray | None:
        tel = task.coordinator.telemetry
        return tel.virtual_points[index] if tel.object_position is not None else None

    return position


def _intercept(task: DualTask) -> np.ndarray | None:
    intercept = task.coordinator.telemetry.intercept
    return None if intercept is None else intercept.centre


def _own_target(index: int):
    return lambda task: task.coordinator.own_targets[index]


def _move_box(task: DualTask, position: np.ndarray, rotation: np.ndarray) -> None:
    task.move_object(position, rotation)


def _object_pose(task: DualTask) -> tuple[np.ndarray, np.ndarray]:
    pose = task.current_pose()
    return pose.position, pose.rotation


def _guide() -> str:
    return "\n\n".join([
        "**What you see.** Two arms reach for one object together through a virtual object "
        "(Chapter 4): τ₁, τ₂ say how much each arm follows the joint task rather than its own "
        "target (Eq. 4.4.7), γ how tightly they are coordinated (Eq. 4.4.14).",
        "**Try first:** press *Walk in* (the box carried towards the arms, §4.6.1.2): the "
        "hands close when both are within 2 cm. Then *Throw the rod* (§4.6.1.3) and *Hand "
        "over* a car part (Table 4.2); drag the box away and back with its gizmo.",
    ])  # fmt: skip


DUAL = Scene(
    DualTask,
    TABLE,
    (
        Status(_status),
        Gizmo("/dual/object", 0.35, _object_pose, _move_box),
        Polyline("/dual/predicted_path", (90, 90, 220),
                 lambda task: task.coordinator.predicted_path(task.sim.time)),
        Sphere("/dual/intercept", 0.03, (30, 200, 90), _intercept, opacity=0.6),
        Sphere("/dual/virtual_object", 0.06, (180, 180, 255),
               lambda task: task.coordinator.telemetry.virtual_position
               if task.coordinator.telemetry.object_position is not None else None, opacity=0.35),
        *(Sphere(f"/dual/virtual_point{i}", 0.02, (250, 160, 30), _virtual_point(i))
          for i in range(2)),
        *(Sphere(f"/dual/reaching_point{i}", 0.02, (40, 200, 90), _reaching_point(i))
          for i in range(2)),
        *(Sphere(f"/dual/own_target{i}", 0.02, (200, 60, 200), _own_target(i), opacity=0.7)
          for i in range(2)),
        # Drawn in this order, each narrower than the one before (ours): where they are
        # equal (at rest τ₁ = τ₂ ≈ 0 and γ = 0) each shows as a band around the next.
        Plot("coordination", (Series("τ₁", "#1f77b4", 1, width=6.0),
                              Series("τ₂", "#ff7f0e", 2, width=4.0),
                              Series("γ", "#2ca02c", 3)), _history, min_span=0.2,
             y_range=(0.0, 1.0)),
        Plot("gaps", (Series("hand 1 to its point (m)", "#1f77b4", 4),
                      Series("hand 2 to its point (m)", "#ff7f0e", 5)), _history, min_span=0.05),
    ),
    guide=_guide,
)  # fmt: skip
