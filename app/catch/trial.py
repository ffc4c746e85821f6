"""One catch trial, headless: the catch task with a trial's parameters and object, settled
at the ready posture, then one throw run until judged.

The assessment (`app.catch.assessment`), the catch benchmark and the scene's "Soft vs hard"
view (`app.catch.soft_vs_hard`: the same throw again in each mode, `replay`) share these, and
the row (`CatchRow`).
"""

from __future__ import annotations

import dataclasses
from typing import Any

from app.catch.controller import CatchingParams
from app.catch.protocol import DEFAULT_PROTOCOL, protocol
from app.catch.task import CatchTask
from app.experiments.worker_process import WorkerProcess
from app.sim.tracking import TrackingFigures, flattened
from controllers.trajectory_prediction import Throw

SETTLE_STEPS = 250  # 0.5 s at 500 Hz before the throw (ours: the arm is still by then)
MODES = ("soft", "hard")


@dataclasses.dataclass(frozen=True)
class CatchRow:
    """One throw's row (`app.catch.task.CatchTask.throw_row`'s figures and the seed).
    Positions are in the robot's base frame (m), speeds m/s, times s."""

    seed: int
    protocol: str  # app.catch.protocol
    object: str
    restitution: float  # the object's COR in this throw (the COR sensitivity varies it)
    mode: str  # soft or hard
    success: bool
    failure_cause: str | None  # one of FAILURE_CAUSES
    throwing_position: list[float]
    throw_velocity: list[float]
    first_point: list[float] | None
    time_of_flight_s: float | None
    gamma_at_intercept: float | None
    binding_at_intercept: str | None
    intercept_error_m: float | None
    relative_speed_at_intercept: float | None
    tracking_error_at_intercept_m: float | None  # soft: |x_d - palm| (§3.5); hard: None
    intercept_updates: int
    first_contact_s_after_intercept: float | None
    first_contact_part: str | None
    relative_speed_at_first_contact: float | None
    normal_speed_at_first_contact: float | None
    speed_ratio_at_first_contact: float | None
    gamma_at_first_contact: float | None
    contact_episodes: int
    bounces: int
    rebound_speed: float | None
    peak_force_N: float | None  # noqa: N815 (the JSON key: N is the unit)
    impulse_Ns: float | None  # noqa: N815 (the JSON key: N s is the unit)
    closure_s_after_first_contact: float | None
    tracking: TrackingFigures | None = None  # over the throw (`app.sim.tracking`)

    def as_json(self) -> dict[str, Any]:
        return flattened(dataclasses.asdict(self))


def trial_params(
    mode: str,
    noise: float | None = None,
    base: CatchingParams | None = None,
    protocol_name: str = DEFAULT_PROTOCOL,
) -> CatchingParams:
    """``base`` (default: the protocol's parameters) in ``mode``, with the capture noise if
    given."""
    if mode not in MODES:
        raise ValueError(f"unknown mode {mode!r}; choose from {MODES}")
    params = base or protocol(protocol_name).params()
    capture = (
        params.capture if noise is None else dataclasses.replace(params.capture, noise_m=noise)
    )
    return dataclasses.replace(params, mode=mode, capture=capture)


def catch_task(
    seed: int = 0,
    params: CatchingParams | None = None,
    object_name: str = "ball",
    protocol_name: str = DEFAULT_PROTOCOL,
) -> CatchTask:
    """The catch scene's headless task in this protocol with these parameters (default:
    the protocol's) and this object."""
    task = CatchTask(seed, protocol_name)
    if params is not None:
        task.set_params(params)
    task.set_object(object_name)
    return task


def settle(task: CatchTask) -> None:
    for _ in range(SETTLE_STEPS):
        task.sim.step()


def settled_task(
    object_name: str,
    mode: str,
    seed: int = 0,
    params: CatchingParams | None = None,
    protocol_name: str = DEFAULT_PROTOCOL,
) -> CatchTask:
    """A replay's task: ``params`` (default: the protocol's) in ``mode``, settled, and the
    assessment's random throw drawn (and not thrown): the capture noise that follows comes
    from the same point of the seed's generator as in `assess catch`, so a replay of the
    throw `assess catch` makes for this seed is that trial, figure for figure."""
    params = trial_params(mode, None, params, protocol_name)
    task = catch_task(seed, params, object_name, protocol_name)
    settle(task)
    task.random_throw()
    return task


def replay(
    throw: Throw,
    object_name: str,
    mode: str,
    seed: int = 0,
    params: CatchingParams | None = None,
    protocol_name: str = DEFAULT_PROTOCOL,
) -> dict[str, Any]:
    """The same throw again, headless, in ``mode`` (the live scene's last throw, say): the
    row, as in the assessment. ``params`` default to the protocol's."""
    task = settled_task(object_name, mode, seed, params, protocol_name)
    return thrown_row(task, throw, seed).as_json()


def thrown_row(task: CatchTask, throw: Throw, seed: int) -> CatchRow:
    """The row of ``throw`` from a settled task, with the arm's tracking over the throw."""
    tracking = task.sim.start_tracking()
    row = task.run_throw(throw)
    return CatchRow(seed=seed, **row, tracking=tracking.figures())


REPLAYS = WorkerProcess()
"""The catch scene's replay worker (Soft vs hard)."""
