"""Cost of the two-arm coordination step alone (no physics, no IK), against its 2 ms period.

Runs box walk-ins (kinematic arms, as `app.dual.assessment`) and times every
`DualCoordinator.step`: medians before the first intercept, while tracking, and over the
steps that re-chose the intercept point.

Run: ``compliant-ds bench dual-coordination --json benchmarks/results/dual_coordination_step.json``.
"""

from __future__ import annotations

import statistics
import time
from typing import Any

import numpy as np

from app.dual.assessment import DT, _home_palm, _models
from app.dual.coordination import DualCoordinator, DualParams
from app.dual.objects import OBJECTS, MarkerCapture, MarkerCaptureParams, box_walk, setup_bases
from app.sim.perception import MotionCaptureParams
from controllers.joint_workspace import place_workspaces
from controllers.virtual_object import ArmMotion


def run_dual_coordination_benchmark(
    walks: int = 3, speed: float = 1.25, seed: int = 0
) -> dict[str, Any]:
    """``walks`` box walk-ins at ``speed`` m/s (seeded by ``seed``): the coordination step's
    medians overall and by what it did (waiting, tracking, re-choosing the intercept)."""
    model, workspace = _models()
    rng = np.random.default_rng(seed)
    waiting, tracking, reselecting = [], [], []
    for _ in range(walks):
        bases = setup_bases("box")
        hands = bases + _home_palm()
        coordinator = DualCoordinator(
            model, place_workspaces(workspace, bases), hands, DualParams()
        )
        capture = MarkerCapture(MarkerCaptureParams(MotionCaptureParams()), rng)
        walk = box_walk(rng, bases, speed)
        arms = [ArmMotion(h.copy(), np.zeros(3), np.zeros(3)) for h in hands]
        for k in range(round((walk.duration + 2.0) / DT)):
            t = k * DT
            pose = walk.pose(t)
            measurement = capture.observe(t, OBJECTS["box"].points(pose.position, pose.rotation))
            updates = coordinator.telemetry.intercept_updates
            start = time.perf_counter()
            commands = coordinator.step(t, DT, arms, measurement)
            elapsed = time.perf_counter() - start
            arms = [ArmMotion(c.position, c.velocity, c.acceleration) for c in commands]
            if coordinator.telemetry.intercept_updates != updates:
                reselecting.append(elapsed)
            elif coordinator.telemetry.intercept is None:
                waiting.append(elapsed)
            else:
                tracking.append(elapsed)
    every = waiting + tracking + reselecting

    def us(values: list[float]) -> float | None:
        return 1e6 * statistics.median(values) if values else None

    return {
        "walks": walks,
        "speed_m_s": speed,
        "seed": seed,
        "steps": len(every),
        "median_us": us(every),
        "mean_us": 1e6 * statistics.fmean(every),
        "median_us_waiting": us(waiting),
        "median_us_tracking": us(tracking),
        "median_us_reselecting": us(reselecting),
        "reselecting_share": len(reselecting) / len(every),
        "fraction_of_control_period": statistics.fmean(every) / DT,
    }
