"""Systematic assessment of catching: `compliant-ds assess catch` (the shape of Table 3.5).

Each trial builds the catch scene with its own seed, lets the arm settle, throws the
object (`app.thrown_objects.random_throw`) and runs until the success rule of
`app.catching.catch_succeeded` has been applied, SUCCESS_DELAY after the intercept time.
Soft and hard catching get the same throws (the same seeds). Trials run in worker
processes; the results do not depend on how many.
"""

from __future__ import annotations

import dataclasses
import statistics
from collections.abc import Sequence
from typing import Any

import numpy as np

from app.thrown_objects import OBJECTS
from app.trial_runner import run_trials

SETTLE_STEPS = 250  # 0.5 s at 500 Hz before the throw
MAX_TRIAL_TIME = 4.0  # s of simulated time; a trial still undecided then is a miss
MODES = ("soft", "hard")


def run_trial(seed: int, object_name: str, mode: str, noise: float | None = None) -> dict[str, Any]:
    """One throw, headless: the row of the assessment."""
    from app.scenes.catch import CatchScene

    scene = CatchScene(seed=seed)
    params = scene.catcher.params
    capture = (
        params.capture if noise is None else dataclasses.replace(params.capture, noise_m=noise)
    )
    scene.catcher.set_params(dataclasses.replace(params, mode=mode, capture=capture))
    scene.set_object(object_name)
    for _ in range(SETTLE_STEPS):
        scene.sim.step()
    throw = scene.random_throw()
    scene.throw(throw)
    while scene.outcome is None and scene.sim.time < MAX_TRIAL_TIME:
        scene.sim.step()
    tel = scene.catcher.telemetry
    base = scene.base
    flight = None
    if tel.intercept is not None and tel.first_point_time is not None:
        flight = float(tel.intercept.time - tel.first_point_time)
    return {
        "seed": seed,
        "object": object_name,
        "mode": mode,
        "success": bool(scene.outcome),
        "throwing_position": (throw.position - base).tolist(),
        "first_point": None if tel.first_point is None else (tel.first_point - base).tolist(),
        "time_of_flight_s": flight,
        "gamma_at_intercept": tel.gamma_at_intercept,
        "intercept_error_m": tel.distance_at_intercept,
        "relative_speed_at_intercept": tel.relative_speed_at_intercept,
        "intercept_updates": tel.intercept_updates,
    }


def _run(job: tuple[int, str, str, float | None]) -> dict[str, Any]:
    return run_trial(*job)


def _values(rows: list[dict[str, Any]], key: str) -> list[float]:
    return [r[key] for r in rows if r[key] is not None]


def _summary(rows: list[dict[str, Any]]) -> dict[str, Any]:
    def median(key: str) -> float | None:
        values = _values(rows, key)
        return float(statistics.median(values)) if values else None

    gammas = _values(rows, "gamma_at_intercept")
    return {
        "trials": len(rows),
        "success_rate": float(np.mean([r["success"] for r in rows])) if rows else 0.0,
        "gamma_at_intercept_mean": float(np.mean(gammas)) if gammas else None,
        "intercept_error_m_median": median("intercept_error_m"),
        "relative_speed_at_intercept_median": median("relative_speed_at_intercept"),
        "time_of_flight_s_median": median("time_of_flight_s"),
    }


def assess(
    trials: int,
    seed: int = 0,
    objects: Sequence[str] = tuple(OBJECTS),
    modes: Sequence[str] = MODES,
    noise: float | None = None,
    workers: int = 2,
    progress: bool = True,
) -> dict[str, Any]:
    """``trials`` throws per object, each in every mode; summaries per mode and object."""
    if trials < 1:
        raise ValueError("need at least one trial")
    for name in objects:
        if name not in OBJECTS:
            raise ValueError(f"unknown object {name!r}; choose from {sorted(OBJECTS)}")
    for mode in modes:
        if mode not in MODES:
            raise ValueError(f"unknown mode {mode!r}; choose from {MODES}")
    jobs = [
        (seed + i, name, mode, noise) for name in objects for i in range(trials) for mode in modes
    ]
    rows = run_trials(_run, jobs, workers, "catch trials", progress)
    summary: dict[str, Any] = {}
    for mode in modes:
        mode_rows = [r for r in rows if r["mode"] == mode]
        summary[mode] = _summary(mode_rows)
        summary[mode]["objects"] = {
            name: _summary([r for r in mode_rows if r["object"] == name]) for name in objects
        }
    return {"summary": summary, "trials": rows}


def _mean_std(rows: list[dict[str, Any]], key: str, axis: int | None = None) -> str:
    values = [r[key] if axis is None else r[key][axis] for r in rows if r[key] is not None]
    if not values:
        return "—"
    return f"{np.mean(values):+.2f} ± {np.std(values):.2f}"


def format_table(result: dict[str, Any]) -> str:
    """Per object: throwing position, first point, time of flight, γ, success rates."""
    rows = result["trials"]
    objects = sorted({r["object"] for r in rows}, key=list(OBJECTS).index)
    modes = [m for m in MODES if m in result["summary"]]
    lines = []
    for name in objects:
        obj_rows = [r for r in rows if r["object"] == name]
        soft = [r for r in obj_rows if r["mode"] == modes[0]]
        lines.append(f"{OBJECTS[name].label}")
        for label, key in (
            ("Throwing position (m)", "throwing_position"),
            ("First point (m)", "first_point"),
        ):
            cells = "  ".join(_mean_std(soft, key, axis) for axis in range(3))
            lines.append(f"  {label:24s} {cells}")
        lines.append(f"  {'Time of flight (s)':24s} {_mean_std(soft, 'time_of_flight_s')}")
        if "soft" in modes:
            soft_rows = [r for r in obj_rows if r["mode"] == "soft"]
            lines.append(f"  {'Softness γ':24s} {_mean_std(soft_rows, 'gamma_at_intercept')}")
        for mode in modes:
            rate = result["summary"][mode]["objects"][name]["success_rate"]
            lines.append(f"  {mode.capitalize() + ' catching success':24s} {100 * rate:.1f} %")
    for mode in modes:
        s = result["summary"][mode]
        lines.append(f"overall {mode}: {100 * s['success_rate']:.1f} % of {s['trials']} throws")
    return "\n".join(lines)
