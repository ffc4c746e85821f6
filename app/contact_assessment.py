"""Systematic assessment of contact transitions: `compliant-ds assess contact` (Tables 5.2-5.3).

Each trial starts the arm from a random posture (the home posture with the shoulder,
elbow and wrist perturbed, which spreads the tool over about ±0.15 m), runs the contact
scene for TRIAL_SECONDS and records the impacts, the normal speeds before contact and on
entering the transition region, and the errors at the contact point and at the leaving
(or stopping) point. The stability rule is `app.contact_task.stable_contact`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

import mujoco
import numpy as np

from app.contact_task import stable_contact
from app.trial_runner import run_trials

TRIAL_SECONDS = 8.0
POSTURE_SPREAD = np.array([0.25, 0.15, 0.25, 0.2, 0.2, 0.15, 0.0])  # rad per joint


def run_trial(seed: int, mode: str, modulated: bool = True, eta_bar: float = 0.0) -> dict[str, Any]:
    from app.scenes.contact import ContactScene

    scene = ContactScene(seed=seed)
    arm = scene.sim.arms[0]
    rng = np.random.default_rng(seed + 7919)
    q0 = arm.q + rng.uniform(-1.0, 1.0, 7) * POSTURE_SPREAD
    arm.set_state(q0, np.zeros(7))
    scene.joint_refs[0].reset(q0)
    arm.command(q0, np.zeros(7))
    controller = scene.controller
    params = controller.params
    modulation = dataclasses.replace(params.modulation, objective=mode)
    if eta_bar > 0:  # Proposition 5: regulate the approach to δ/2 until the board is met
        modulation = dataclasses.replace(modulation, impact="uncertain", nu=-modulation.delta / 2)
    controller.set_params(
        dataclasses.replace(params, modulation=modulation, modulated=modulated, eta_bar=eta_bar)
    )
    if eta_bar > 0:  # the nominal target must lie inside the region wherever the board is
        controller.target_local[2] = min(
            controller.target_local[2], modulation.rho - eta_bar - 0.01
        )
    mujoco.mj_forward(scene.sim.model, scene.sim.data)
    controller.reset()
    start = arm.site_pose().position
    seconds = TRIAL_SECONDS * (2.0 if eta_bar > 0 else 1.0)  # the approach is slower then
    for _ in range(round(seconds / scene.sim.control_dt)):
        scene.sim.step()
    tel = controller.telemetry
    contact_point = controller.world(controller.contact_local)
    goal = controller.world(controller.leave_local)
    end = tel.departure if mode == "leave" else arm.site_pose().position
    return {
        "seed": seed,
        "mode": mode,
        "modulated": modulated,
        "eta": controller.eta,
        "initial_position": (start - scene.placements[0].base_position).tolist(),
        "stable": stable_contact(tel),
        "impacts": tel.impacts,
        "pre_contact_normal_speed": None
        if tel.pre_contact_normal_speed is None
        else abs(tel.pre_contact_normal_speed),
        "pre_transition_normal_speed": None
        if tel.pre_transition_normal_speed is None
        else abs(tel.pre_transition_normal_speed),
        "contact_error_m": None
        if tel.first_contact is None
        else float(np.linalg.norm(tel.first_contact - contact_point)),
        "leave_or_stop_error_m": None if end is None else float(np.linalg.norm(end - goal)),
        "finite": scene.sim.is_finite(),
    }


def _run(job: tuple) -> dict[str, Any]:
    return run_trial(*job)


def _stats(rows: list[dict[str, Any]], key: str) -> tuple[float | None, float | None]:
    values = [r[key] for r in rows if r[key] is not None]
    if not values:
        return None, None
    return float(np.mean(values)), float(np.std(values))


def summarise(rows: list[dict[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {
        "trials": len(rows),
        "stable_contact_rate": float(np.mean([r["stable"] for r in rows])),
        "bounce_rate": float(np.mean([r["impacts"] > 1 for r in rows])),
        "no_contact_rate": float(np.mean([r["impacts"] == 0 for r in rows])),
        "impacts_mean": float(np.mean([r["impacts"] for r in rows])),
    }
    for key in ("pre_contact_normal_speed", "pre_transition_normal_speed", "contact_error_m",
                "leave_or_stop_error_m"):  # fmt: skip
        mean, std = _stats(rows, key)
        out[f"{key}_mean"] = mean
        out[f"{key}_std"] = std
    return out


def assess(
    trials: int, seed: int = 0, modes: Sequence[str] = ("leave", "stop"), modulated: bool = True,
    eta_bar: float = 0.0, workers: int = 2, progress: bool = True,
) -> dict[str, Any]:  # fmt: skip
    if trials < 1:
        raise ValueError("need at least one trial")
    jobs = [(seed + i, mode, modulated, eta_bar) for mode in modes for i in range(trials)]
    rows = run_trials(_run, jobs, workers, "contact trials", progress)
    summary = {mode: summarise([r for r in rows if r["mode"] == mode]) for mode in modes}
    return {"summary": summary, "trials": rows}


def format_table(result: dict[str, Any]) -> str:
    """Per scenario: the rows of Tables 5.2 and 5.3."""

    def cell(s: dict[str, Any], key: str, unit: str = "") -> str:
        mean, std = s[f"{key}_mean"], s[f"{key}_std"]
        return "—" if mean is None else f"{mean:.3f} ± {std:.3f}{unit}"

    lines = []
    for mode, s in result["summary"].items():
        rows = [r for r in result["trials"] if r["mode"] == mode]
        start = np.array([r["initial_position"] for r in rows])
        spread = "  ".join(
            f"{m:+.2f} ± {d:.2f}" for m, d in zip(start.mean(0), start.std(0), strict=True)
        )
        lines += [
            f"Scenario: {mode} ({s['trials']} trials)",
            f"  Initial position (m)     {spread}",
            f"  Contact error (m)        {cell(s, 'contact_error_m')}",
            f"  Leaving/stopping error   {cell(s, 'leave_or_stop_error_m')}",
            f"  Pre-contact velocity     {cell(s, 'pre_contact_normal_speed', ' m/s')}",
            f"  Pre-transition velocity  {cell(s, 'pre_transition_normal_speed', ' m/s')}",
            f"  Stable contacts          {100 * s['stable_contact_rate']:.1f} %",
            f"  Impacts per trial        {s['impacts_mean']:.2f} (bounced in "
            f"{100 * s['bounce_rate']:.1f} %, never touched in {100 * s['no_contact_rate']:.1f} %)",
        ]
    return "\n".join(lines)
