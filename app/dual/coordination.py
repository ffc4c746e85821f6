"""One control step of two arms reaching for one object together (thesis §4.3-4.4, Fig. 4.3).

`DualCoordinator.step` takes both arms' measured end-effector motion and the latest
motion-capture measurement of the object's markers (or None) and returns each arm's desired
end-effector position, velocity and acceleration (ξ^R, ξ̇^R, ξ̈^R) for the centralized IK
(`app.sca.two_arm_ik`, wired by the scene) and the telemetry to draw and plot. In order:

1. Perception: the object's centre is the mean of its markers (ξ^O = mean ξ_j^O, 4.3.3) and
   o_j = ξ_j^O - ξ^O. Its current state comes from a sliding least-squares fit over the last
   ``estimate_window_s`` (a Savitzky-Golay-like local fit, §4.6.2; constant velocity for
   carried objects, ballistic for thrown ones); when the window holds too few measurements
   the prediction stands in for the measurement (§4.6.1).
2. Prediction (§4.3): thrown objects by `BallisticPredictor` (fitted from the first
   measurement, as in Chapter 3), carried ones at constant velocity from a sliding fit
   (`CarriedPredictor`), started after 0.4 m (rod, §4.6.1.3) or 0.2 m (box, §4.6.1.2) of
   travel; the reaching points along the predicted path are the predicted centre plus the
   latest offsets; the joint workspace (4.3.1-4.3.3) picks the intercept and assigns the
   points to the arms.
3. τ_i (4.4.7, or held), γ (4.4.14), U_i from the MEASURED arms (4.4.9), the virtual
   object (4.4.8) and both arms' DS (4.4.1) at their desired states; one semi-implicit
   Euler step of every state (`controllers.coordinated_arms`).

Before any intercept exists the virtual object rests where it started (the hands' mean),
its reaching points where the hands were (so held τ = 1 keeps the arms put until pushed,
Fig. 4.7) and τ stays at τ(0): each arm stays with its own target.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Literal, NamedTuple

import numpy as np

from app.dual.objects import MarkerMeasurement
from app.sim.robot import Arm
from controllers.box_ik_kernel import selected_kernel
from controllers.coordinated_arms import coordinated_step
from controllers.dual_behaviour import (
    Allocation,
    DualBehaviourDS,
    SynchronisationAllocation,
    SynchronisationParams,
    coupling,
)
from controllers.joint_workspace import JointIntercept, JointWorkspace
from controllers.lpv import SecondOrderLPV
from controllers.so3 import norm3
from controllers.trajectory_prediction import GRAVITY, BallisticPredictor, PredictionParams
from controllers.virtual_object import (
    ArmMotion,
    Coordination,
    CoordinationParameter,
    ObjectMotion,
    VirtualObject,
    VirtualObjectParams,
)

LEFT_INTERCEPT_M = 0.3
"""m: an object this far from its intercept after the intercept's time has left it
unmet (ours: beyond a carrier's sway, Fig. 4.20's noise of up to ±5 cm and the 10 cm under
which ε counts the object as arrived; see `DualCoordinator._new_approach`)."""

DRAWN_PATH_POINTS = 60
"""Points of the predicted path drawn (ours, issue 25: the carried box's 15 s on a 20 ms
grid are 750 points on a straight line, sent to every browser 30 times a second; the
thrown rod's 1 s on a 5 ms grid are drawn as 51 points 20 ms apart, whose chords stay
within g(20 ms)²/8 = 0.5 mm of its parabola)."""

Motion = Literal["carried", "thrown"]
TauMode = Literal["auto", "held"]


def prediction_params(motion: Motion) -> PredictionParams:
    """§4.6.1.2: a carried box is predicted after 0.2 m; §4.6.1.3: a thrown rod after 0.4 m.
    Carried (ours): a 15 s horizon (3.5 m at 0.25 m/s takes 14 s) on a 20 ms grid, the
    intercept re-chosen every 40 ms (a person's path bends over tenths of a second; the
    thrown rod keeps Chapter 3's 8 ms)."""
    if motion == "carried":
        return PredictionParams(
            start_distance=0.2, horizon=15.0, resolution=0.02, reselect_interval=0.04
        )
    if motion == "thrown":
        return PredictionParams(start_distance=0.4)
    raise ValueError(f"motion must be 'carried' or 'thrown', got {motion!r}")


@dataclasses.dataclass(frozen=True)
class DualParams:
    motion: Motion = "carried"
    tau_mode: TauMode = "auto"
    tau_held: tuple[float, float] = (1.0, 1.0)  # τ_1, τ_2 when held
    synchronisation: SynchronisationParams = dataclasses.field(
        default_factory=SynchronisationParams
    )
    virtual_object: VirtualObjectParams = dataclasses.field(default_factory=VirtualObjectParams)
    speed_factor: float = 1.0  # κ of the learned arm DS: 1 is the model as learned
    # (ours) the local fit's window: 24 samples at 240 Hz, long enough to average the noise,
    # short enough that a walking person's sway is followed.
    estimate_window_s: float = 0.1
    # (ours) the carried object's prediction window: about half a stride of the walker, so the
    # sway of the gait averages out, and the prediction turns when the person turns.
    prediction_window_s: float = 0.5

    def __post_init__(self) -> None:
        prediction_params(self.motion)  # validates the motion
        if self.tau_mode not in ("auto", "held"):
            raise ValueError(f"tau_mode must be 'auto' or 'held', got {self.tau_mode!r}")
        if len(self.tau_held) != 2 or not all(0.0 <= t <= 1.0 for t in self.tau_held):
            raise ValueError(f"held τ must be two numbers in [0, 1], got {self.tau_held}")
        if not (np.isfinite(self.speed_factor) and self.speed_factor > 0):
            raise ValueError(f"speed_factor must be positive, got {self.speed_factor}")
        for name in ("estimate_window_s", "prediction_window_s"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be positive, got {value}")


def measured_motion(arm: Arm, jacobian: np.ndarray | None = None) -> ArmMotion:
    """An arm's measured end-effector motion from the simulator: ξ, ξ̇ = Jq̇ and
    ξ̈ = Jq̈ + J̇q̇ with q̈ the joint accelerations of the last physics step (MuJoCo's qacc);
    ``jacobian``: the site's (6, 7) `Arm.jacobian` if already computed at this state."""
    jacobian = (arm.jacobian() if jacobian is None else jacobian)[:3]
    qd = arm.qd
    qdd = arm.data.qacc[arm.dof_adr]
    return ArmMotion(
        arm.data.site_xpos[arm.tool_site].copy(),
        jacobian @ qd,
        jacobian @ qdd + arm.jacobian_dot()[:3] @ qd,
    )


class ArmCommand(NamedTuple):
    """One arm's desired end-effector motion (world frame)."""

    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray


@dataclasses.dataclass
class DualTelemetry:
    """The coordination after its latest step. The per-arm arrays derived from it (virtual
    points, attractors, interactions, reaching points, hand distances) are built when read
    (ours, issue 25: the scene reads a few at its frame rate, a headless run none of them)."""

    time: float = 0.0
    taus: tuple[float, float] = (0.0, 0.0)
    gamma: float = 0.0
    intercept: JointIntercept | None = None
    first_intercept_time: float | None = None  # when the first feasible intercept was found
    virtual_position: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(3))
    virtual_velocity: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(3))
    object_position: np.ndarray | None = None  # the estimated centre ξ^O
    intercept_updates: int = 0
    offsets: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((2, 3)))
    """o_i of each arm's reaching point on the virtual object."""
    arm_attractors: Sequence[np.ndarray] = (np.zeros(3), np.zeros(3))  # p_i
    arm_interactions: Sequence[np.ndarray] = (np.zeros(3), np.zeros(3))  # U_i
    reaching_offsets: np.ndarray | None = None
    """The markers' offsets from ξ^O in the arms' order (with ``object_position``)."""
    hand_positions: Sequence[np.ndarray] | None = None  # ξ_i^R when ξ^O was last estimated

    @property
    def virtual_points(self) -> np.ndarray:
        return self.virtual_position + self.offsets

    @property
    def attractors(self) -> np.ndarray:
        return np.array(self.arm_attractors)

    @property
    def interactions(self) -> np.ndarray:
        return np.array(self.arm_interactions)

    @property
    def reaching_points(self) -> np.ndarray | None:
        """Each arm's perceived point on the object."""
        if self.object_position is None or self.reaching_offsets is None:
            return None
        return self.object_position + self.reaching_offsets

    @property
    def hand_distances(self) -> np.ndarray | None:
        """‖ξ_i^R - its perceived reaching point‖."""
        points = self.reaching_points
        if points is None or self.hand_positions is None:
            return None
        return np.linalg.norm(np.stack(self.hand_positions) - points, axis=1)


_FIT_CAPACITY = 512
"""Rows a `SlidingFit` holds before it compacts (ours: two seconds of a 240 Hz stream, four
times the longest window, so compacting is rare; it grows if a window needs more)."""


class SlidingFit:
    """Least-squares position and velocity over the last ``window_s`` of samples, gravity
    compensated for thrown objects (a Savitzky-Golay-like local fit, §4.6.2)."""

    def __init__(self, window_s: float, gravity: np.ndarray) -> None:
        self.window_s = window_s
        self.gravity = np.asarray(gravity, dtype=float)
        # Without gravity (a carried object) y is the positions themselves: p - 0 is p.
        self._compensated = bool(np.any(self.gravity))
        # The samples in arrival order, rows [_first, _end) of two buffers (ours: a fit at
        # every control step reads them as arrays, without building them from a list).
        self._times = np.empty(_FIT_CAPACITY)
        self._positions = np.empty((_FIT_CAPACITY, 3))
        self.reset()

    def reset(self) -> None:
        self._first = self._end = 0

    def add(self, t: float, position: np.ndarray) -> None:
        if self._end == len(self._times):  # full: the live rows moved to the front, or grown
            live = self._end - self._first
            if live > len(self._times) // 2:
                self._times = np.concatenate([self._times, np.empty(len(self._times))])
                self._positions = np.concatenate([self._positions, np.empty_like(self._positions)])
            self._times[:live] = self._times[self._first : self._end]
            self._positions[:live] = self._positions[self._first : self._end]
            self._first, self._end = 0, live
        self._times[self._end] = t
        self._positions[self._end] = position
        self._end += 1

    def fit(self, now: float) -> tuple[np.ndarray, np.ndarray] | None:
        """Position and velocity at ``now``; None with fewer than three samples in the window."""
        oldest = now - self.window_s
        times = self._times
        while self._first < self._end and times[self._first] < oldest:
            self._first += 1
        if self._end - self._first < 3:
            return None
        tau = times[self._first : self._end] - now
        y = self._positions[self._first : self._end]
        if self._compensated:
            y = y - 0.5 * tau[:, None] ** 2 * self.gravity
        # Normal equations of y = p + vτ.
        n, s1, s2 = float(tau.size), float(tau.sum()), float(tau @ tau)
        sy, sty = y.sum(axis=0), tau @ y
        det = n * s2 - s1 * s1
        if det <= 1e-12:
            return None
        return (s2 * sy - s1 * sty) / det, (n * sty - s1 * sy) / det


class ObjectEstimate:
    """The object's centre (short sliding fit) and marker offsets from the stream."""

    def __init__(self, window_s: float, gravity: np.ndarray) -> None:
        self._fit = SlidingFit(window_s, gravity)
        self.reset()

    def reset(self) -> None:
        self._fit.reset()
        self.offsets: np.ndarray | None = None

    def add(self, measurement: MarkerMeasurement) -> np.ndarray:
        """Store a measurement; returns its centre."""
        markers = np.asarray(measurement.markers, dtype=float)
        centre = markers.mean(axis=0)
        self.offsets = markers - centre
        self._fit.add(measurement.time, centre)
        return centre

    def state(self, now: float) -> tuple[np.ndarray, np.ndarray] | None:
        return self._fit.fit(now)


class CarriedPredictor:
    """Constant-velocity prediction of a carried object from a sliding fit (§4.3: "a linear
    model predicts its progress"); a fit over the whole walk would keep predicting the mean
    velocity after the person turns or stops. Same interface as `BallisticPredictor`."""

    def __init__(self, params: PredictionParams, window_s: float) -> None:
        self.params = params
        self.gravity = np.zeros(3)
        self._fit = SlidingFit(window_s, self.gravity)
        self.reset()

    def reset(self) -> None:
        self._fit.reset()
        self._first: np.ndarray | None = None
        self._line: tuple[float, np.ndarray, np.ndarray] | None = None

    @property
    def ready(self) -> bool:
        return self._line is not None

    def add(self, t: float, position: np.ndarray) -> bool:
        """Add a measurement; True when the prediction was (re)computed."""
        position = np.asarray(position, dtype=float)
        self._fit.add(t, position)
        if self._first is None:
            self._first = position.copy()
        # Predicted once the object has moved start_distance from where its track began,
        # and from then on (a box brought back near its start is still predicted).
        if self._line is None and (norm3(position - self._first) < self.params.start_distance):
            return False
        fitted = self._fit.fit(t)
        if fitted is None:
            return False
        self._line = (t, *fitted)
        return True

    def state(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if self._line is None:
            raise RuntimeError("no prediction yet: the object has not moved far enough")
        t0, p0, v0 = self._line
        return p0 + v0 * (t - t0), v0.copy(), np.zeros(3)

    def path(self, now: float) -> tuple[np.ndarray, np.ndarray]:
        if self._line is None:
            raise RuntimeError("no prediction yet: the object has not moved far enough")
        t0, p0, v0 = self._line
        times = now + np.arange(0.0, self.params.horizon, self.params.resolution)
        return times, p0 + v0 * (times - t0)[:, None]


class DualCoordinator:
    """Eq. 4.3.1-4.4.14 for two arms; `step` at every control period."""

    def __init__(
        self,
        model: SecondOrderLPV,
        workspace: JointWorkspace,
        hands: np.ndarray,
        params: DualParams | None = None,
        own_targets: np.ndarray | None = None,
    ) -> None:
        if len(workspace.arms) != 2:
            raise ValueError("the coordinator drives two arms")
        self.model = model
        self.workspace = workspace
        self.params = params or DualParams()
        self._build()
        self.reset(hands, own_targets)

    def _build(self) -> None:
        p = self.params
        self.ds = DualBehaviourDS(self.model, p.speed_factor, selected_kernel())
        if p.motion == "thrown":
            self.predictor = BallisticPredictor(prediction_params(p.motion), GRAVITY)
        else:
            self.predictor = CarriedPredictor(prediction_params(p.motion), p.prediction_window_s)
        self.estimate = ObjectEstimate(p.estimate_window_s, self.predictor.gravity)
        self.allocations = [SynchronisationAllocation(p.synchronisation) for _ in range(2)]
        self.coordination = CoordinationParameter(p.virtual_object)

    def set_params(self, params: DualParams) -> None:
        """New parameters; the arms keep their desired states, the object's track restarts."""
        self.params = params
        self._build()
        self.virtual.params = params.virtual_object
        self._new_track()

    def reset(self, hands: np.ndarray, own_targets: np.ndarray | None = None) -> None:
        """Desired states at the hands, at rest; own targets ξ^d (default: the hands)."""
        hands = np.asarray(hands, dtype=float)
        if hands.shape != (2, 3) or not np.all(np.isfinite(hands)):
            raise ValueError(f"hands must be two finite 3-D points, got shape {hands.shape}")
        targets = hands.copy() if own_targets is None else np.asarray(own_targets, dtype=float)
        if targets.shape != (2, 3) or not np.all(np.isfinite(targets)):
            raise ValueError("own targets must be two finite 3-D points")
        self.own_targets = targets
        self.desired = [ArmCommand(h.copy(), np.zeros(3), np.zeros(3)) for h in hands]
        self.virtual = VirtualObject(hands.mean(axis=0), self.params.virtual_object)
        self.rest = self.virtual.position.copy()
        self.hand_offsets = hands - self.rest
        self._new_track()

    def _new_track(self) -> None:
        self.predictor.reset()
        self.estimate.reset()
        for allocation in self.allocations:
            allocation.reset()
        self.coordination.reset()
        self._last_choice = -np.inf
        self.telemetry = DualTelemetry()

    def set_own_targets(self, targets: np.ndarray) -> None:
        targets = np.asarray(targets, dtype=float)
        if targets.shape != (2, 3) or not np.all(np.isfinite(targets)):
            raise ValueError("own targets must be two finite 3-D points")
        self.own_targets = targets

    def predicted_path(self, now: float) -> np.ndarray | None:
        """The predicted centre over the horizon (for drawing: at most DRAWN_PATH_POINTS of
        the prediction's grid, the last included), or None before prediction."""
        if not self.predictor.ready:
            return None
        path = self.predictor.path(now)[1]
        stride = -(-(len(path) - 1) // (DRAWN_PATH_POINTS - 1))  # ceil: at most the maximum
        return np.concatenate([path[:-1:stride], path[-1:]]) if stride > 1 else path

    # -- the step ----------------------------------------------------------------------------
    def step(
        self,
        t: float,
        dt: float,
        arms: Sequence[ArmMotion],
        measurement: MarkerMeasurement | None,
    ) -> list[ArmCommand]:
        if len(arms) != 2:
            raise ValueError("need the measured motion of both arms")
        tel = self.telemetry
        if measurement is not None:
            self._perceive(t, measurement, arms)
        intercept = tel.intercept
        fitted = self.estimate.state(t)
        obj = self._object_motion(t, intercept, fitted)
        coupled = intercept is not None and self.params.tau_mode == "auto"
        # G and Ġ of Eq. 4.4.7 once a step: the rates of τ now and its step at the end.
        g, g_dot = (
            coupling(obj.position, obj.velocity, obj.acceleration,
                     self.params.synchronisation.epsilon)
            if coupled else (0.0, 0.0)
        )  # fmt: skip
        allocations = self._allocations(g, g_dot)
        coordination = (
            self.coordination.rates(obj.position, obj.velocity)
            if intercept is not None
            else Coordination(self.coordination.gamma, 0.0, 0.0)
        )
        offsets = self._offsets(intercept)
        origin = intercept.centre if intercept is not None else self.rest
        vo = self.virtual
        step = coordinated_step(self.ds, vo, origin, obj, coordination, offsets,
                                self.own_targets, allocations, self.desired, arms, dt)  # fmt: skip
        commands = [
            ArmCommand(*state)
            for state in zip(step.positions, step.velocities, step.accelerations, strict=True)
        ]
        self.desired = commands
        self._record(t, arms, fitted, allocations, coordination, offsets, step)
        acc_v = step.virtual_acceleration
        vo.step(acc_v, dt)
        if intercept is not None:
            if coupled:
                for allocation in self.allocations:
                    allocation.step(g, dt)
            self.coordination.step(norm3(obj.position), dt)
        return commands

    def _perceive(self, t: float, measurement: MarkerMeasurement, arms: Sequence[ArmMotion]):
        markers = np.asarray(measurement.markers, dtype=float)
        if markers.shape != (2, 3) or not np.all(np.isfinite(markers)):
            raise ValueError(f"a measurement needs two finite markers, got {markers.shape}")
        centre = self.estimate.add(measurement)
        if not self.predictor.add(measurement.time, centre):
            return
        tel, p = self.telemetry, self.predictor.params
        previous = tel.intercept
        if (
            previous is not None
            and previous.time < t
            and norm3(centre - previous.centre) > LEFT_INTERCEPT_M
        ):
            self._new_approach()
            previous = None
        if previous is not None and (
            previous.time < t + p.min_time_to_go or t - self._last_choice < p.reselect_interval
        ):
            return
        self._last_choice = t
        times, centres = self.predictor.path(t + p.min_time_to_go)
        hands = np.stack([a.position for a in arms])
        chosen = None
        if previous is not None:  # near the previous time first (as in Chapter 3's search)
            near = np.abs(times - previous.time) <= p.search_window
            chosen = self._choose(times[near], centres[near], hands, previous)
        if chosen is None:
            chosen = self._choose(times, centres, hands, None)
        if chosen is None:
            return
        if previous is None:
            tel.first_intercept_time = t
        tel.intercept = chosen
        tel.intercept_updates += 1

    def _new_approach(self) -> None:
        """The object left its intercept after the intercept's time without being met (a box
        dragged away, a rod that flew by): the intercept is dropped, and τ starts again from
        τ(0) (Eq. 4.4.7), so the arms return to their own targets until the object comes
        into the joint workspace again and approaches its new intercept."""
        self.telemetry.intercept = None
        for allocation in self.allocations:
            allocation.reset()

    def _choose(self, times, centres, hands, previous) -> JointIntercept | None:
        if times.size == 0:
            return None
        points = centres[:, None, :] + self.estimate.offsets[None]
        return self.workspace.choose_intercept(times, points, hands, previous)

    def _object_motion(
        self,
        t: float,
        intercept: JointIntercept | None,
        fitted: tuple[np.ndarray, np.ndarray] | None,
    ) -> ObjectMotion:
        """x^O in the intercept frame (zero before an intercept exists)."""
        if intercept is None:
            return ObjectMotion(np.zeros(3), np.zeros(3), np.zeros(3))
        if fitted is None:
            position, velocity, _ = self.predictor.state(float(t))
        else:
            position, velocity = fitted
        return ObjectMotion(position - intercept.centre, velocity, self.predictor.gravity.copy())

    def _allocations(self, g: float, g_dot: float) -> list[Allocation]:
        """τ_i and its rates, from G and Ġ (4.4.7) while an intercept exists."""
        if self.params.tau_mode == "held":
            return [Allocation(tau, 0.0, 0.0) for tau in self.params.tau_held]
        if self.telemetry.intercept is None:
            return [Allocation(a.tau, 0.0, 0.0) for a in self.allocations]
        return [a.rates(g, g_dot) for a in self.allocations]

    def _offsets(self, intercept: JointIntercept | None) -> np.ndarray:
        """o_i for arm i: its assigned marker's offset, or where the hands started."""
        if intercept is None or self.estimate.offsets is None:
            return self.hand_offsets
        return self.estimate.offsets[list(intercept.assignment)]

    def _record(self, t, arms, fitted, allocations, coordination, offsets, step) -> None:
        tel, vo = self.telemetry, self.virtual
        tel.time = t
        tel.taus = (allocations[0].tau, allocations[1].tau)
        tel.gamma = coordination.gamma
        tel.virtual_position = vo.position.copy()
        tel.virtual_velocity = vo.velocity.copy()
        tel.offsets = offsets
        tel.arm_attractors = step.attractors
        tel.arm_interactions = step.interactions
        if fitted is not None and self.estimate.offsets is not None:
            tel.object_position = fitted[0]
            order = list(tel.intercept.assignment) if tel.intercept is not None else [0, 1]
            tel.reaching_offsets = self.estimate.offsets[order]
            tel.hand_positions = [a.position for a in arms]
