"""The whole two-arm step of the `dual` scene against real time, on one core.

Headless box walk-ins of `app.dual.task.DualTask` exactly as the scene runs them: each
500 Hz period is the controller (the 240 Hz marker stream, the coordination — joint
workspace, τ, γ, the virtual object, both DS —, the centralized 14-joint QP with the
learned self-collision row and both hands' orientation) followed by the physics substeps.
The process is pinned to one CPU for the run (``os.sched_setaffinity``), as the target
(≥ 2× real time on one core of this machine) asks. A first walk-in is run untimed: with the
compiled kernel it holds numba's compilation of every kernel the step calls (seconds, once a
process), which a timed walk would count as the scene's step.

Figures: the real-time factor (simulated over wall seconds of ``Simulation.step``; the
control period over the median step's wall time; and simulated over the CPU seconds the
run's thread was given: the latter two are what the shared machine's busy moments move
least), once as
the scene runs (without the IK's telemetry, which it does not show) and once with it as
the assessment runs (the Γ of the source not in use and the exact clearance); the
controller's and the physics' medians and their ratio (`app.bench.step_cost`), and the
controller's parts: the coordination, the IK (its rows and QP, `DualArmTelemetry.solve_us`)
and the rest of the scene's step (the object's pose, the marker stream, the hands' goals and
measured motion, the palms' turns, the records, and with telemetry the IK's Γ of the other
source and exact clearance: each step's time less the other two); the IK's whole call
(``ik_call``: its rows and QP, and after them the tracking error and telemetry it reports)
and the scene's own glue (``glue``: each step's time less the coordination and the IK's
call: the object, the markers, the goals, the measured motion, the turns, the records), and
beside them each arm's joint controller (`app.sim.joint_control`, run by the simulation
after the controller; issue 23's budget is 30 µs). The machine is shared: the load average
at the start is reported beside the figures, and only the ratios are comparable between runs.

Targets (issue 25): the controller within 6× its physics step, the whole step at least 3×
real time with the numpy IK kernel and 4× with the compiled one.

Run: ``compliant-ds bench dual --json benchmarks/results/dual_step.json``.
"""

from __future__ import annotations

import dataclasses
import os
import time
from typing import Any

import numpy as np

from app.bench.step_cost import physics_step_us, ratio_figures, timed, timed_control
from app.dual.task import DualTask
from controllers.box_ik_kernel import selected_kernel

TARGET_REAL_TIME_FACTOR = {"numpy": 3.0, "compiled": 4.0}
"""Issue 25's targets: the whole two-arm step at least 3× (numpy IK kernel) or 4× (compiled)
real time on one core."""
TARGET_CONTROLLER_OVER_PHYSICS = 6.0
"""Issue 25's target: the controller step within six physics steps (one control period's)."""


def _walk(seed: int, speed: float, telemetry: bool) -> dict[str, Any]:
    task = DualTask(seed=seed)
    task.set_params(dataclasses.replace(task.params, walk_speed=speed))
    if telemetry:  # as `app.dual.physics_trial` runs it
        task.ik.params = dataclasses.replace(task.ik.params, telemetry=True)
    sim = task.sim
    controller_us = timed_control(sim)
    coordinator_us: list[float] = []
    task.coordinator.step = timed(task.coordinator.step, coordinator_us.append)
    ik_call_us: list[float] = []
    task.ik.solve = timed(task.ik.solve, ik_call_us.append)
    joint_control_us: list[float] = []
    for arm in sim.arms:
        arm.apply_joint_control = timed(arm.apply_joint_control, joint_control_us.append)
    ik_us: list[float] = []
    task.walk_in()
    steps = round((task.motion.duration + 1.0) / sim.control_dt)
    step_us: list[float] = []
    start_time, start, cpu_start = sim.time, time.perf_counter(), time.thread_time()
    for _ in range(steps):
        begin = time.perf_counter_ns()
        sim.step()
        step_us.append((time.perf_counter_ns() - begin) / 1e3)
        if task.grasped:
            break
        ik_us.append(task.ik_telemetry.solve_us)
    wall, cpu = time.perf_counter() - start, time.thread_time() - cpu_start
    controller = np.array(controller_us)
    n = len(ik_us)  # the steps the IK ran in (not after the grasp)
    coordinator = np.array(coordinator_us)
    return {
        "simulated_s": sim.time - start_time,
        "wall_s": wall,
        "cpu_s": cpu,
        "controller_us": controller,
        "coordinator_us": coordinator,
        "ik_us": np.array(ik_us),
        "rest_us": controller[:n] - coordinator[:n] - np.array(ik_us),
        "ik_call_us": np.array(ik_call_us[:n]),
        "glue_us": controller[:n] - coordinator[:n] - np.array(ik_call_us[:n]),
        "joint_control_us": np.array(joint_control_us),
        "step_us": np.array(step_us),
        "control_dt_s": sim.control_dt,
        "physics_us": physics_step_us(sim, repeats=1000),
        "grasped": task.grasped,
    }


def run_dual_benchmark(walks: int = 3, speed: float = 1.25, seed: int = 0) -> dict[str, Any]:
    """``walks`` box walk-ins at ``speed`` m/s as the scene runs and with the IK's telemetry
    (joint controller: µs per arm and control step)."""
    affinity = os.sched_getaffinity(0)
    os.sched_setaffinity(0, {min(affinity)})
    load = os.getloadavg()[0]
    try:
        _walk(seed, speed, telemetry=True)  # warm-up: JIT compilation, caches (untimed)
        runs = {
            telemetry: [_walk(seed + i, speed, telemetry) for i in range(walks)]
            for telemetry in (False, True)
        }
    finally:
        os.sched_setaffinity(0, affinity)
    figures: dict[str, Any] = {
        "command": "compliant-ds bench dual",
        "walks": walks,
        "speed_m_s": speed,
        "seed": seed,
        "cpus": 1,
        "load_average_1min_at_start": load,
        "target_real_time_factor": TARGET_REAL_TIME_FACTOR[selected_kernel()],
        "target_controller_over_physics": TARGET_CONTROLLER_OVER_PHYSICS,
    }
    for telemetry, chosen in runs.items():
        suffix = "_with_telemetry" if telemetry else ""
        simulated = sum(r["simulated_s"] for r in chosen)
        wall = sum(r["wall_s"] for r in chosen)
        controller = np.concatenate([r["controller_us"] for r in chosen])
        physics = np.concatenate([r["physics_us"] for r in chosen])
        figures[f"real_time_factor{suffix}"] = simulated / wall
        # Over the CPU time the run's thread was given: what an uncontended core gives.
        figures[f"real_time_factor_cpu{suffix}"] = simulated / sum(r["cpu_s"] for r in chosen)
        # The same at the median step (controller, joint controllers, physics, the scene's
        # after-step measurements): what a quiet core gives, where the whole run's wall time
        # also holds every moment the shared machine took the core away.
        step = np.median(np.concatenate([r["step_us"] for r in chosen]))
        figures[f"real_time_factor_median_step{suffix}"] = chosen[0]["control_dt_s"] * 1e6 / step
        figures[f"simulated_s{suffix}"] = simulated
        figures[f"grasps{suffix}"] = sum(bool(r["grasped"]) for r in chosen)
        for key, value in ratio_figures(controller, physics).items():
            figures[f"{key}{suffix}"] = value
        figures[f"coordinator_us_median{suffix}"] = float(
            np.median(np.concatenate([r["coordinator_us"] for r in chosen]))
        )
        for part in ("ik", "rest", "ik_call", "glue", "joint_control"):
            figures[f"{part}_us_median{suffix}"] = float(
                np.median(np.concatenate([r[f"{part}_us"] for r in chosen]))
            )
    return figures


def format_table(figures: dict[str, Any]) -> str:
    lines = [
        f"{figures['command']}: {figures['walks']} box walk-ins at {figures['speed_m_s']} m/s, "
        f"one CPU, load {figures['load_average_1min_at_start']:.1f} at the start",
        f"{'':<22}{'RTF':>7}{'median':>8}{'CPU':>6}{'control µs':>12}{'physics µs':>12}"
        f"{'ctrl/phys':>11}{'coord µs':>10}{'IK µs':>9}{'rest µs':>9}{'IK call µs':>12}"
        f"{'glue µs':>9}{'joint ctrl µs':>15}",
    ]
    for label, suffix in (("as the scene runs", ""), ("with telemetry", "_with_telemetry")):
        lines.append(
            f"{label:<22}{figures[f'real_time_factor{suffix}']:>7.2f}"
            f"{figures[f'real_time_factor_median_step{suffix}']:>8.2f}"
            f"{figures[f'real_time_factor_cpu{suffix}']:>6.2f}"
            f"{figures[f'controller_step_us_median{suffix}']:>12.0f}"
            f"{figures[f'physics_step_us_median{suffix}']:>12.0f}"
            f"{figures[f'controller_over_physics{suffix}']:>11.2f}"
            f"{figures[f'coordinator_us_median{suffix}']:>10.0f}"
            f"{figures[f'ik_us_median{suffix}']:>9.0f}"
            f"{figures[f'rest_us_median{suffix}']:>9.0f}"
            f"{figures[f'ik_call_us_median{suffix}']:>12.0f}"
            f"{figures[f'glue_us_median{suffix}']:>9.0f}"
            f"{figures[f'joint_control_us_median{suffix}']:>15.0f}"
        )
    lines.append(
        f"targets: real-time factor ≥ {figures['target_real_time_factor']:.0f}, "
        f"controller ≤ {figures['target_controller_over_physics']:.0f}× physics"
    )
    return "\n".join(lines)
