"""What a controller step costs next to the physics it drives, timed in the same run.

`physics_step_us` times the ``mj_step`` calls of one control period (the simulation's
substeps) on a copy of a task's state, so the controller's cost can be read as a ratio
(`controller_over_physics`) that does not depend on how fast the machine is today.
`timed` wraps any call to pass on its µs and `replaced` swaps attributes for a measurement
and restores them; `timed_control` wraps a task's controller to collect its step times;
`timed_steps` wraps a controller object's ``step`` and labels each time with the
controller's phase, and `phase_figures` reports several passes of such times overall and per
phase.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable, Iterator, Sequence
from typing import Any, TypeVar

import mujoco
import numpy as np

from app.sim.simulation import Simulation

Result = TypeVar("Result")


def timed(call: Callable[..., Result], record: Callable[[float], object]) -> Callable[..., Result]:
    """``call``, passing the µs each call takes to ``record``."""

    def timed_call(*args: Any, **kwargs: Any) -> Result:
        start = time.perf_counter_ns()
        out = call(*args, **kwargs)
        record((time.perf_counter_ns() - start) / 1e3)
        return out

    return timed_call


@contextlib.contextmanager
def replaced(*replacements: tuple[object, str, Any]) -> Iterator[None]:
    """Each (owner, attribute, value) set for the block, the originals restored after: a
    measurement harness's timers and recorders, never left behind."""
    # An attribute the owner held itself is set back; one it found on its class (a method)
    # is deleted, so that the class's is found again.
    originals = [(owner, name, vars(owner).get(name, _ABSENT)) for owner, name, _ in replacements]
    for owner, name, value in replacements:
        setattr(owner, name, value)
    try:
        yield
    finally:
        for owner, name, original in reversed(originals):
            if original is _ABSENT:
                delattr(owner, name)
            else:
                setattr(owner, name, original)


_ABSENT = object()
"""`replaced`: an attribute the owner did not hold itself."""


def physics_step_us(
    sim: Simulation, repeats: int = 2000, state: mujoco.MjData | None = None
) -> np.ndarray:
    """µs per control period of physics alone (``sim.substeps`` × ``mj_step``), on a copy
    of the current state (or of ``state``) advancing freely (no controller, servo commands
    held)."""
    data = mujoco.MjData(sim.model)
    mujoco.mj_copyData(data, sim.model, sim.data if state is None else state)
    times = np.empty(repeats)
    for i in range(repeats):
        start = time.perf_counter_ns()
        for _ in range(sim.substeps):
            mujoco.mj_step(sim.model, data)
        times[i] = (time.perf_counter_ns() - start) / 1e3
    return times


def timed_control(sim: Simulation) -> list[float]:
    """Time every later call of ``sim.controller`` (µs, appended to the returned list)."""
    controller: Callable[[Simulation], None] | None = sim.controller
    assert controller is not None, "the simulation has no controller to time"
    times: list[float] = []
    sim.controller = timed(controller, times.append)
    return times


def ratio_figures(controller_us: np.ndarray, physics_us: np.ndarray) -> dict[str, float]:
    """The keys every step benchmark reports: both medians and their ratio."""
    controller, physics = float(np.median(controller_us)), float(np.median(physics_us))
    return {
        "controller_step_us_median": controller,
        "controller_step_us_p99": float(np.percentile(controller_us, 99)),
        "physics_step_us_median": physics,
        "controller_over_physics": controller / physics,
    }


PhaseTimes = list[tuple[str, float]]
"""(phase at the start of the step, µs) of every timed controller step, in order."""


def timed_steps(controller: object, phase: Callable[[], str]) -> PhaseTimes:
    """Time every later call of ``controller.step`` (µs), labelled with ``phase()`` as it
    was when the step began (appended to the returned list)."""
    step = controller.step  # type: ignore[attr-defined]
    times: PhaseTimes = []

    started = ""  # the phase the running step began in
    timed_step = timed(step, lambda us: times.append((started, us)))

    def labelled(*args, **kwargs):
        nonlocal started
        started = phase()
        return timed_step(*args, **kwargs)

    controller.step = labelled  # type: ignore[attr-defined]
    return times


PHASE_SNAPSHOT_STEP = 25
"""The state a phase's physics is timed from: its 25th control step (50 ms into the phase;
ours: past the switch, where the phase's contacts have formed)."""


def phase_snapshots(sim: Simulation, times: PhaseTimes) -> dict[str, mujoco.MjData]:
    """Copies of ``sim``'s state after the PHASE_SNAPSHOT_STEP-th step of each phase of the
    steps `timed_steps` labels in ``times`` (filled as the simulation runs; phases shorter
    than that have none). Chains any ``sim.after_step`` already set."""
    snapshots: dict[str, mujoco.MjData] = {}
    steps: dict[str, int] = {}
    previous = sim.after_step

    def after_step(s: Simulation) -> None:
        if previous is not None:
            previous(s)
        if not times:
            return
        phase = times[-1][0]  # the step just run: its controller ran before the physics
        steps[phase] = steps.get(phase, 0) + 1
        if steps[phase] == PHASE_SNAPSHOT_STEP:
            snapshots[phase] = mujoco.MjData(s.model)
            mujoco.mj_copyData(snapshots[phase], s.model, s.data)

    sim.after_step = after_step
    return snapshots


def phase_figures(
    passes: Sequence[PhaseTimes],
    physics_us: np.ndarray,
    per_phase: bool = True,
    phase_physics_us: Sequence[dict[str, np.ndarray]] = (),
) -> dict[str, float]:
    """`ratio_figures` over several passes of the same run, overall and (``per_phase``)
    per phase.

    A median is the median of the passes' medians (this machine has slow spells); the p99 is
    the first pass's. Phases are named as the first pass met them,
    ``controller_step_us_median_<phase>`` and ``controller_over_physics_<phase>``; a phase
    with its own physics times in any of the runs' ``phase_physics_us`` (timed from a state
    inside it, `physics_by_phase`) is divided by their median,
    ``physics_step_us_median_<phase>``; the others and the overall ratio by the median of
    ``physics_us``.
    """
    if not passes or not passes[0]:
        raise ValueError("phase_figures needs at least one pass with a timed step")
    physics = float(np.median(physics_us))

    def median_over_passes(phase: str | None) -> float:
        medians = [
            np.median([t for p, t in steps if phase is None or p == phase]) for steps in passes
            if any(phase is None or p == phase for p, _ in steps)
        ]  # fmt: skip
        return float(np.median(medians))

    figures = ratio_figures(np.array([t for _, t in passes[0]]), physics_us)
    overall = median_over_passes(None)
    figures.update(controller_step_us_median=overall, controller_over_physics=overall / physics)
    for phase in dict.fromkeys(p for p, _ in passes[0]) if per_phase else ():
        median = median_over_passes(phase)
        figures[f"controller_step_us_median_{phase}"] = median
        own = [run[phase] for run in phase_physics_us if phase in run]
        phase_physics = float(np.median(np.concatenate(own))) if own else physics
        if own:
            figures[f"physics_step_us_median_{phase}"] = phase_physics
        figures[f"controller_over_physics_{phase}"] = median / phase_physics
    return figures


def physics_by_phase(
    sim: Simulation, snapshots: dict[str, mujoco.MjData], repeats: int = 1000
) -> dict[str, np.ndarray]:
    """Each phase's physics times (µs), timed from its snapshot (`phase_snapshots`) on
    ``sim``'s model."""
    return {phase: physics_step_us(sim, repeats, state) for phase, state in snapshots.items()}
