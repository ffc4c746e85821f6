"""Catching controller cost: the whole 500 Hz step and the softness step against COBYLA.

The controller step (perception, prediction, intercept choice, Eq. 3.3.5 with the exact
softness step, orientation, fingers and the QP IK) is timed inside real headless throws,
from each throw to its outcome, overall and per phase (waiting for a prediction, catching,
stopping, holding), against the physics of one control period timed after each throw on a
copy of its state (`app.bench.step_cost`; issue 18's target ≤ 4× in every phase); physics is
not inside the step times. A further pass of the same throws times the parts of each
catching step (`CATCHING_PARTS`: where the step's µs go, beside the budget), apart from the
passes whose whole steps are reported (its timers would be inside those). Every softness
problem met on the way is
recorded and solved again by our exact step and by scipy's COBYLA (the thesis' solver,
there with a 1 ms budget) in the same process, so their ratio is fair. Figures are
medians.

Run: ``compliant-ds bench catch --throws 3 --repeats 3 --json benchmarks/results/bench_catch.json``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from scipy.optimize import minimize

import app.catch.controller as catching
from app.bench.step_cost import (
    PhaseTimes,
    phase_figures,
    phase_snapshots,
    physics_by_phase,
    physics_step_us,
    replaced,
    timed,
    timed_steps,
)
from app.catch.objects import OBJECTS
from controllers.soft_catching import maximise_softness, named_rows, softness_rows


def _record_problems(n_throws: int, seed: int) -> tuple[PhaseTimes, list[tuple], np.ndarray]:
    """(phase, controller step time in µs) of every step from each throw to its outcome, the
    softness problems of ``n_throws`` soft throws, and the physics of a control period (µs)
    timed after each throw."""
    from app.catch.trial import SETTLE_STEPS, catch_task

    problems: list[tuple] = []
    original = catching.maximise_softness

    def recording(*args, **kwargs):
        problems.append((args, kwargs))
        return original(*args, **kwargs)

    step_times: PhaseTimes = []
    physics: list[np.ndarray] = []
    by_phase: list[dict[str, np.ndarray]] = []
    with replaced((catching, "maximise_softness", recording)):
        for i in range(n_throws):
            rig = catch_task(seed + i, object_name=list(OBJECTS)[i % len(OBJECTS)])
            for _ in range(SETTLE_STEPS):
                rig.sim.step()
            controller = rig.catcher
            times = timed_steps(controller, lambda c=controller: c.phase.value)
            snapshots = phase_snapshots(rig.sim, times)
            rig.run_throw(rig.random_throw())
            step_times += times
            physics.append(physics_step_us(rig.sim))
            by_phase.append(physics_by_phase(rig.sim, snapshots))
    return step_times, problems, np.concatenate(physics), by_phase


CATCHING_PARTS = {
    "perception": ("controller", "_perceive"),
    "ik_map": ("module", "ik_map"),
    "acceleration_box": ("arm", "acceleration_box"),
    "joint_space_limits": ("module", "joint_space_limits"),
    "softness": ("module", "maximise_softness"),
    "orientation": ("controller", "_omega"),
    "ik_solve": ("ik", "solve"),
}
"""The parts of a catching step timed apart, each by where it is looked up: a method of the
controller, of its arm or of its IK, or a function of `app.catch.controller` (perception:
new marker frames, the prediction's re-fit and the intercept; ik_map: the task-space map
of Eq. 3.3.6; acceleration_box: q̈ bounds from the torque limits; joint_space_limits:
Alg. 1's rows in γ̈; softness: the γ̈ step itself; orientation: ω; ik_solve: the QP IK)."""


def _catching_parts(n_throws: int, seed: int) -> dict[str, float]:
    """Medians over the catching steps of ``n_throws`` throws of each `CATCHING_PARTS`'s µs
    (0 in a step that did not call it) and of the rest of the step
    (``catching_us_median_<part>``, ``catching_us_median_rest``)."""
    from app.catch.trial import SETTLE_STEPS, catch_task

    rows: list[dict[str, float]] = []
    for i in range(n_throws):
        rig = catch_task(seed + i, object_name=list(OBJECTS)[i % len(OBJECTS)])
        for _ in range(SETTLE_STEPS):
            rig.sim.step()
        controller = rig.catcher
        owners = {"controller": controller, "arm": controller.arm, "ik": controller.ik}
        current: dict[str, float] = {}
        timers = []
        for part, (where, name) in CATCHING_PARTS.items():
            owner = catching if where == "module" else owners[where]
            timers.append((owner, name, timed(getattr(owner, name), _adding(current, part))))

        step = _timed_by_parts(controller, current, rows)
        with replaced(*timers, (controller, "step", step)):
            rig.run_throw(rig.random_throw())
    if not rows:
        raise RuntimeError("no catching step in the throws: nothing to break down")
    return {
        f"catching_us_median_{part}": float(np.median([row[part] for row in rows]))
        for part in [*CATCHING_PARTS, "rest"]
    }


def _timed_by_parts(
    controller: Any, current: dict[str, float], rows: list[dict[str, float]]
) -> Callable[..., Any]:
    """``controller.step``, appending to ``rows`` each catching step's part µs (what the
    part timers added to ``current`` during the step) and the rest of the step."""
    catching_step = False  # whether the running step began in the catching phase

    def record(total: float) -> None:
        if catching_step:
            parts = {part: current.get(part, 0.0) for part in CATCHING_PARTS}
            rows.append({**parts, "rest": total - sum(parts.values())})

    step = timed(controller.step, record)

    def timed_step(*args: Any) -> Any:
        nonlocal catching_step
        current.clear()
        catching_step = controller.phase is catching.Phase.CATCHING
        return step(*args)

    return timed_step


def _adding(current: dict[str, float], part: str) -> Callable[[float], None]:
    """A recorder adding each µs it is given to ``current[part]``."""

    def add(us: float) -> None:
        current[part] = current.get(part, 0.0) + us

    return add


def _cobyla(args: tuple, kwargs: dict) -> float:
    """The same step by COBYLA: maximise γ̈ under the affine rows and Alg-1-8."""
    ds, xi, xi_dot, obj, gamma, gamma_dot, limits, params = args[:8]
    feasible = kwargs.get("position_feasible") or (args[8] if len(args) > 8 else None)
    table = softness_rows(ds, xi, xi_dot, obj, gamma, gamma_dot, limits, params)
    rows, a, b = named_rows(table), table.a, table.b
    constraints = []
    for row in rows:
        constraints.append({"type": "ineq", "fun": lambda s, r=row: r.c + r.d * s[0] - r.lo})
        constraints.append({"type": "ineq", "fun": lambda s, r=row: r.hi - r.c - r.d * s[0]})
    if feasible is not None:
        dt = params.dt

        def inside(s):
            return 1.0 if feasible(xi + dt * (xi_dot + dt * (a + b * s[0]))) else -1.0

        constraints.append({"type": "ineq", "fun": inside})
    took: list[float] = []
    timed(minimize, took.append)(lambda s: -s[0], np.zeros(1), method="COBYLA",
                                 constraints=constraints,
                                 options={"maxiter": 200, "rhobeg": 10.0})  # fmt: skip
    return took[0]


def run_catch_benchmark(
    n_throws: int = 3, seed: int = 0, max_problems: int = 300, repeats: int = 1
) -> dict[str, Any]:
    """Controller step medians over ``repeats`` passes of the same throws (the median of the
    passes' medians: this machine has slow spells), and the softness step against COBYLA."""
    if repeats < 1:
        raise ValueError("repeats must be at least 1")
    # Only the first pass keeps its softness problems: holding every pass's would slow
    # the later passes down (memory), and they repeat the first's anyway.
    runs = [_record_problems(n_throws, seed)]
    for _ in range(repeats - 1):
        steps, _, physics, by_phase = _record_problems(n_throws, seed)
        runs.append((steps, [], physics, by_phase))
    problems = runs[0][1][:max_problems]
    exact: list[float] = []
    for args, kwargs in problems:
        timed(maximise_softness, exact.append)(*args, **kwargs)
    cobyla = [_cobyla(args, kwargs) for args, kwargs in problems]
    passes = [steps for steps, *_ in runs]
    physics = np.concatenate([physics for _, _, physics, _ in runs])
    by_phase = [throw for *_, throws in runs for throw in throws]
    return {
        **phase_figures(passes, physics, phase_physics_us=by_phase),
        **_catching_parts(n_throws, seed),
        "softness_step_us_median": float(np.median(exact)),
        "cobyla_softness_step_us_median": float(np.median(cobyla)),
        "speedup_vs_cobyla": float(np.median(cobyla) / np.median(exact)),
        "softness_problems": len(problems),
        "controller_steps": len(passes[0]),
        "passes": repeats,
    }
