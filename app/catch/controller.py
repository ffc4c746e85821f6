"""The catching pipeline of thesis Fig. 3.2 on one simulated arm: perception, prediction,
the soft-catching DS with its softness step, orientation, fingers, IK.

Each 500 Hz step:

1. the motion capture samples the object (240 Hz, noise, dropout); the ballistic predictor
   refits and the intercept point is re-chosen near the previous one (inside the
   workspace model);
2. while the object flies, soft mode integrates Eq. 3.3.5 for the desired hand state
   (x_d, ẋ_d) in the intercept frame, maximising γ each step (Table 3.1, with Alg-1-6/7 as
   the joint rows of `controllers.soft_catching` at the current posture, the IK's map, the
   arm's q̇_max and the joint-acceleration box KUKA's torque limits allow at the current
   posture and velocity, `Arm.acceleration_box`); hard mode (Kim et al. 2014,
   `controllers.hard_catching`) moves every joint by the time-optimal law within the same
   q̇_max and box to the posture that puts the palm at the intercept point facing the
   object (`PoseSolver`, re-solved at each intercept update), and waits there at rest;
3. at the intercept time soft mode's desired velocity falls linearly to zero over 0.3 s
   (Fig. 3.11); hard mode's hand is already at rest;
4. the palm turns to face the incoming object: its normal is driven towards -v̂° at the
   intercept point by the first-order orientation DS ω = -k_R log(R R_dᵀ) (exponentially
   stable on SO(3) away from the antipodal set), saturated at max_angular_speed and so
   that turning takes at most turning_share of any joint's speed bound
   (`controllers.palm_turning`);
5. the fingers close with the coupled DS of `controllers.fingers`;
6. soft mode: the QP IK turns ẋ_d + k_p (x_d - x) and ω into joint velocities within the
   limits.

Before the first prediction, and when a throw misses the workspace, the arm stays put.

Throw after throw (ours; the thesis resets by hand): hold_time after the intercept time
(after the success rule was applied, SUCCESS_DELAY after it) the hand opens and drops the
object and the arm returns to the ready posture through the joint-space DS
q̇ = -k_r (q - q_ready), saturated at a fraction of the joint speed limits; a throw that
misses the workspace returns too. A throw requested meanwhile waits (`request_throw`) and
is due once the arm is ready (`throw_due`); `waiting_message` says so.
"""

from __future__ import annotations

import dataclasses
import enum
import math
from typing import Literal

import numpy as np

from app.catch.hard_catching import PoseSolver
from app.sim.perception import MotionCapture, MotionCaptureParams
from app.sim.robot import Arm
from controllers.box_ik_kernel import selected_kernel
from controllers.fingers import FingerParams, step_closure
from controllers.hard_catching import time_optimal_acceleration
from controllers.lpv import SecondOrderLPV
from controllers.palm_turning import turning_velocity
from controllers.so3 import aligning_rotation
from controllers.soft_catching import (
    ObjectState,
    SoftCatchingDS,
    SoftnessParams,
    ik_map,
    joint_space_limits,
    maximise_softness,
)
from controllers.trajectory_prediction import BallisticPredictor, Intercept, PredictionParams
from controllers.velocity_ik import VelocityIK, joint_velocity_bounds
from controllers.workspace import WorkspaceModel, WorkspaceRegion

Mode = Literal["soft", "hard"]

READY = (0.0, -0.105, 0.0, -1.746, 0.0, -0.851, 0.0)
"""The `ours` protocol's ready posture (rad): palm 0.48 m in front of the base, 0.83 m up,
facing the thrower (+x) tilted up by 45° as a catch aims it (ours: a palm that starts
facing the thrower vertically spends half the joints' speed on turning during the 0.3 s
flight). The thesis protocol's is `app.catch.protocol.THESIS_READY`."""

CATCH_RADIUS = 0.08  # m between palm site and object centre
CATCH_RELATIVE_SPEED = 0.3  # m/s
CATCH_CLOSURE = 0.8
SUCCESS_DELAY = 1.0  # s after the intercept time (issue 14: held 1 s after it)
MISS_TIMEOUT = 2.0  # s after a throw without any feasible intercept: a miss
READY_TOLERANCE = 0.01  # rad: every joint this close to the ready posture (ours)
READY_SPEED = 0.05  # rad/s: and this slow (ours)


def catch_succeeded(
    palm: np.ndarray, palm_velocity: np.ndarray, obj: np.ndarray, obj_velocity: np.ndarray,
    closure: float,
) -> bool:  # fmt: skip
    """The success rule, the same for soft and hard catching: evaluated SUCCESS_DELAY after
    the intercept time, the object is inside the closed hand (within CATCH_RADIUS of the
    palm, with the fingers commanded closed beyond CATCH_CLOSURE: an object in the hand
    stops the fingers short of their target, so the measured angles are not the test) and
    moves with the palm (relative speed below CATCH_RELATIVE_SPEED)."""
    inside = np.linalg.norm(np.asarray(obj) - palm) < CATCH_RADIUS
    with_palm = np.linalg.norm(np.asarray(obj_velocity) - palm_velocity) < CATCH_RELATIVE_SPEED
    return bool(inside and with_palm and closure >= CATCH_CLOSURE)


class Phase(enum.Enum):
    READY = "ready"  # at the ready posture, no throw under way
    WAITING = "waiting"  # no prediction yet (or the throw misses the workspace)
    CATCHING = "catching"  # Eq. 3.3.5 runs towards the intercept point
    STOPPING = "stopping"  # after the intercept time: velocity ramps down over 0.3 s
    HOLDING = "holding"
    RETURNING = "returning"  # hand open, back to the ready posture


@dataclasses.dataclass(frozen=True)
class CatchingParams:
    mode: Mode = "soft"
    softness: SoftnessParams = dataclasses.field(default_factory=SoftnessParams)
    speed_factor: float = 1.0  # κ of SoftCatchingDS (a teaching slider; the DS is fast enough)
    tracking_gain: float = 120.0  # k_p (1/s)
    orientation_gain: float = 10.0  # k_R (1/s)
    max_angular_speed: float = 5.0  # rad/s
    # At most this share of each joint's speed bound goes to turning the palm (ours): the
    # rest is left for the catching motion (Alg-1-6 sees the turning too).
    turning_share: float = 0.5
    palm_up_tilt: float = 1.0  # weight of "up" in the palm's aim direction (1: about 45°)
    stop_duration: float = 0.3  # s (Fig. 3.11)
    hold_time: float = 1.2  # s after the intercept time before the hand lets go (ours)
    return_gain: float = 3.0  # k_r (1/s) of the return DS (ours)
    return_speed_fraction: float = 0.5  # of the joint speed limits while returning (ours)
    fingers: FingerParams = dataclasses.field(default_factory=FingerParams)
    prediction: PredictionParams = dataclasses.field(default_factory=PredictionParams)
    capture: MotionCaptureParams = dataclasses.field(default_factory=MotionCaptureParams)

    def __post_init__(self) -> None:
        if self.mode not in ("soft", "hard"):
            raise ValueError(f"mode must be 'soft' or 'hard', got {self.mode!r}")
        if not 0.0 < self.return_speed_fraction <= 1.0:
            raise ValueError("return_speed_fraction must lie in (0, 1]")
        if not 0.0 < self.turning_share < 1.0:
            raise ValueError("turning_share must lie in (0, 1)")
        if not self.hold_time > SUCCESS_DELAY:
            raise ValueError(f"hold_time must exceed the success delay ({SUCCESS_DELAY} s)")
        for name in ("speed_factor", "tracking_gain", "stop_duration", "return_gain"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be positive, got {value}")


@dataclasses.dataclass
class CatchTelemetry:
    """What the plots and the assessment read after each step."""

    time: float = 0.0
    gamma: float = 0.0
    distance: float = np.inf  # |palm - object| (m)
    relative_speed: float = 0.0  # |ẋ_palm - ẋ_object| (m/s)
    binding: str = ""  # the constraint that set γ̈ in the last softness step
    dropped: tuple[str, ...] = ()  # constraints the last softness step had to give up
    generated_qdot: np.ndarray | None = None  # M(ξ̇_d; ω): joint velocities of the DS motion
    qdot_bounds: tuple[np.ndarray, np.ndarray] | None = None  # the IK's bounds (Eq. 4.5.3)
    ik_task_error: float = 0.0  # |S(J q̇ - twist)| of the last IK solve
    joint_speed_ratio: float = 0.0  # max_j |q̇_j| / q̇_max,j of the last IK solve
    intercept: Intercept | None = None
    first_point: np.ndarray | None = None  # measured position at the first prediction
    first_point_time: float | None = None
    first_intercept: Intercept | None = None
    first_intercept_time: float | None = None  # when it was chosen: the arm starts moving
    intercept_updates: int = 0
    gamma_at_intercept: float | None = None
    binding_at_intercept: str | None = None
    distance_at_intercept: float | None = None
    relative_speed_at_intercept: float | None = None
    # |x_d - x| at the intercept time: soft mode's desired hand (Eq. 3.3.5) against the palm
    # (the thesis' tracking error, §3.5); None in hard mode (no desired hand path)
    tracking_error_at_intercept: float | None = None
    virtual_target: np.ndarray | None = None  # γξ° + intercept point (world)


class CatchingController:
    """The whole pipeline for one arm; `step` returns the joint velocities to command.

    Build it with the arm at the ready posture ``ready`` (the task's home keyframe and the
    return DS's attractor; `reset` reads the ready palm pose there).
    """

    def __init__(
        self,
        arm: Arm,
        model: SecondOrderLPV,
        workspace: WorkspaceModel,
        base: np.ndarray,
        rng: np.random.Generator,
        params: CatchingParams | None = None,
        ready: tuple[float, ...] = READY,
    ) -> None:
        self.arm = arm
        self.workspace = workspace
        self.base = np.asarray(base, dtype=float)
        self.params = params or CatchingParams()
        self.ds = SoftCatchingDS(model, self.params.speed_factor)
        self.ik = VelocityIK([arm.limits()])
        weights = self.ik.weights
        self._task_weights = np.array([weights.position] * 3 + [weights.orientation] * 3)
        self.q_ready = np.array(ready, dtype=float)
        self.pose_solver = PoseSolver(arm.model, arm.prefix)
        margin = self.ik.limits.margin
        self._q_low, self._q_high = arm.q_min + margin, arm.q_max - margin
        self.rng = rng
        # of the IK map, the softness step, the palm's turn, the workspace test
        self._kernel = selected_kernel()
        self.capture = MotionCapture(self.params.capture, rng)
        self.predictor = BallisticPredictor(self.params.prediction)
        self.reset()

    def set_params(self, params: CatchingParams) -> None:
        self.params = params
        self.ds = SoftCatchingDS(self.ds.model, params.speed_factor)
        self.capture = MotionCapture(params.capture, self.rng)
        self.predictor.params = params.prediction

    def reset(self) -> None:
        """After the simulation was reset to the ready posture: ready, no throw."""
        x, R = self.arm.site_pose()
        self.x_d = x.copy()
        self.v_d = np.zeros(3)
        self.x_ready = x.copy()
        self.R_ready = R.copy()
        self.R_d = R.copy()
        self.phase = Phase.READY
        self.tracking = False
        self.throw_pending = False
        self.throw_start: float | None = None
        self.closure = 0.0
        self.q_goal: np.ndarray | None = None  # hard mode's goal posture
        self._goal_for: Intercept | None = None  # the intercept it was solved for
        self._qd_command: np.ndarray | None = None
        self.stop_start = 0.0
        self.stop_velocity = np.zeros(3)
        self.predictor.reset()
        self.capture.reset()
        self.last_seen: np.ndarray | None = None
        self._new_throw_gamma()
        self.telemetry = CatchTelemetry()

    def _new_throw_gamma(self) -> None:
        soft = self.params.mode == "soft"
        self.gamma = self.params.softness.gamma0 if soft else 0.0
        self.gamma_dot = self.params.softness.gamma_dot0 if soft else 0.0

    # -- throw after throw -------------------------------------------------------------------
    @property
    def ready(self) -> bool:
        return self.phase is Phase.READY

    def request_throw(self) -> bool:
        """A throw is asked for: True if the arm is ready (launch it now, then call
        `start_throw`); otherwise it waits, and `throw_due` turns True once the arm is."""
        if self.ready:
            self.throw_pending = False
            return True
        self.throw_pending = True
        return False

    def throw_due(self) -> bool:
        """True once, when a waiting throw may be launched (the arm is ready again)."""
        if self.throw_pending and self.ready:
            self.throw_pending = False
            return True
        return False

    @property
    def waiting_message(self) -> str:
        """What the panel shows while a requested throw waits ("" when none does)."""
        if not self.throw_pending:
            return ""
        doing = {
            Phase.HOLDING: "holding the object",
            Phase.RETURNING: "returning to its ready posture",
        }.get(self.phase, "still catching the last throw")
        return f"the arm is {doing}: the throw waits until it is ready"

    def start_throw(self, t: float | None = None) -> None:
        """A throw has been launched at time ``t`` (default: the next step's time): the arm
        holds where it is until the first prediction (also from any other phase: a
        drag-throw does not wait)."""
        x, _ = self.arm.site_pose()
        self.x_d, self.v_d = x.copy(), np.zeros(3)
        self.R_d = self.R_ready.copy()
        self.phase = Phase.WAITING
        self.tracking = True
        self.throw_start = t
        self.predictor.reset()
        self.capture.reset()
        self.last_seen = None
        self.q_goal, self._goal_for = None, None
        self._qd_command: np.ndarray | None = None  # hard mode's commanded joint velocities
        self._new_throw_gamma()
        self.telemetry = CatchTelemetry()

    def feasible(self, points: np.ndarray) -> np.ndarray:
        """Whether each hand position (N, 3; world) lies in the arm's workspace (Alg-1-8)."""
        local = np.atleast_2d(points) - self.base
        return self.workspace.contains(local, kernel=self._kernel)

    # -- one control step --------------------------------------------------------------------
    def step(
        self, t: float, dt: float, obj_position: np.ndarray, obj_velocity: np.ndarray
    ) -> np.ndarray:
        arm, p = self.arm, self.params
        x, R = arm.site_pose()
        jac = arm.jacobian()
        palm_velocity = jac[:3] @ arm.qd
        if self.tracking:
            self._perceive(t, x, obj_position)
        self._advance_phase(t)
        if self.phase in (Phase.READY, Phase.RETURNING):
            qdot = self._return_step()
            self.closure = step_closure(self.closure, math.inf, dt, p.fingers)
            arm.set_hand_closure(self.closure)
            self._record(t, x, palm_velocity, obj_position, obj_velocity)
            return qdot
        if p.mode == "hard" and self.phase is not Phase.WAITING:
            qdot = self._hard_step(t, dt)
            seen = self.last_seen if self.last_seen is not None else obj_position
            self.closure = step_closure(self.closure, _norm(seen - x), dt, p.fingers)
            arm.set_hand_closure(self.closure)
            self.telemetry.joint_speed_ratio = float(np.max(np.abs(qdot) / arm.qd_max))
            self._record(t, x, palm_velocity, obj_position, obj_velocity)
            return qdot
        ik = ik_map(jac, self._task_weights, self.ik.weights.damping, self._kernel)
        low, high = joint_velocity_bounds(arm.q, self.ik.limits, self.ik.mu)
        omega = self._omega(R, ik[:, 3:], np.minimum(-low, high))
        if self.phase is Phase.CATCHING:
            self._catch_step(t, dt, ik, low, high, omega)
        elif self.phase is Phase.STOPPING:
            ramp = max(0.0, 1.0 - (t - self.stop_start) / p.stop_duration)
            self.v_d = self.stop_velocity * ramp
            self.x_d = self.x_d + dt * self.v_d
            if ramp == 0.0:
                self.phase = Phase.HOLDING
        seen = self.last_seen if self.last_seen is not None else obj_position
        self.closure = step_closure(self.closure, _norm(seen - x), dt, p.fingers)
        arm.set_hand_closure(self.closure)
        twist = np.concatenate([self.v_d + p.tracking_gain * (self.x_d - x), omega])
        solution = self.ik.solve(arm.q, [jac], [twist])
        self.telemetry.ik_task_error = solution.task_error
        self.telemetry.joint_speed_ratio = float(np.max(np.abs(solution.qdot) / arm.qd_max))
        self._record(t, x, palm_velocity, obj_position, obj_velocity)
        return solution.qdot

    def _advance_phase(self, t: float) -> None:
        """The throw-after-throw transitions: let go, return, be ready."""
        intercept = self.telemetry.intercept
        if self.phase is Phase.WAITING and intercept is None:
            if self.throw_start is None:
                self.throw_start = t
            if t - self.throw_start > MISS_TIMEOUT:  # no feasible intercept: a miss
                self._start_return()
        elif self.phase in (Phase.STOPPING, Phase.HOLDING) and intercept is not None:
            if t >= intercept.time + self.params.hold_time:
                self._start_return()
        elif self.phase is Phase.RETURNING:
            arm = self.arm
            near = np.max(np.abs(arm.q - self.q_ready)) < READY_TOLERANCE
            if near and np.max(np.abs(arm.qd)) < READY_SPEED:
                self.phase = Phase.READY

    def _start_return(self) -> None:
        self.phase = Phase.RETURNING
        self.tracking = False
        self.v_d = np.zeros(3)

    def _return_step(self) -> np.ndarray:
        """q̇ = -k_r (q - q_ready), scaled down as a whole to stay within the speed share."""
        p = self.params
        qdot = -p.return_gain * (self.arm.q - self.q_ready)
        limit = p.return_speed_fraction * self.arm.qd_max
        scale = float(np.max(np.abs(qdot) / limit))
        return qdot / scale if scale > 1.0 else qdot

    def _perceive(self, t: float, hand: np.ndarray, obj_position: np.ndarray) -> None:
        """New measurement → new prediction → new intercept point."""
        p_up_tilt = self.params.palm_up_tilt
        measurement = self.capture.observe(t, obj_position)
        if measurement is None:
            return
        self.last_seen = measurement.position
        if self.phase in (Phase.STOPPING, Phase.HOLDING):
            return  # past the intercept: only the fingers still need the measurements
        if not self.predictor.add(measurement.time, measurement.position):
            return
        if self.telemetry.first_point is None:
            self.telemetry.first_point = measurement.position.copy()
            self.telemetry.first_point_time = measurement.time
        previous = self.telemetry.intercept
        intercept = self.predictor.choose_intercept(t, self.feasible, hand, previous)
        if intercept is None:
            return  # the path misses the workspace: stay put
        if self.phase is Phase.WAITING:
            self.phase = Phase.CATCHING
            self.telemetry.first_intercept = intercept
            self.telemetry.first_intercept_time = t
            _, v_obj, _ = self.predictor.state(intercept.time)
            # Face the object, tilted up so that the palm cradles it against gravity.
            self._aim_palm(-v_obj / np.linalg.norm(v_obj) + p_up_tilt * np.array([0, 0, 1.0]))
        self.telemetry.intercept = intercept
        self.telemetry.intercept_updates += 1

    def _aim_palm(self, direction: np.ndarray) -> None:
        """R_d: the ready orientation turned (minimally) so the palm normal points along
        ``direction``."""
        norm = np.linalg.norm(direction)
        if norm < 1e-9:
            return
        self.R_d = aligning_rotation(self.R_ready[:, 2], direction / norm) @ self.R_ready

    def _omega(self, R: np.ndarray, turning: np.ndarray, qd_bound: np.ndarray) -> np.ndarray:
        """ω = -k_R log(R R_dᵀ), saturated at max_angular_speed and scaled down so that the
        joint velocities ``turning`` ω (the IK's map) use at most turning_share of each
        joint's speed bound ``qd_bound`` (`controllers.palm_turning`)."""
        p = self.params
        return turning_velocity(R, self.R_d, turning, qd_bound, p.orientation_gain,
                                p.max_angular_speed, p.turning_share, self._kernel)  # fmt: skip

    def _hard_step(self, t: float, dt: float) -> np.ndarray:
        """Hard catching (Kim et al. 2014; `controllers.hard_catching`): every joint moves by
        the time-optimal law within q̇_max, q̈_max to the posture that puts the palm at the
        intercept point facing the object (R_d's normal), re-solved from the last goal whenever the
        intercept point is updated; at the intercept time the hand waits there at rest."""
        intercept = self.telemetry.intercept
        assert intercept is not None
        arm = self.arm
        if self.phase is Phase.CATCHING and self._goal_for is not intercept:
            start = arm.q if self.q_goal is None else self.q_goal
            goal, _ = self.pose_solver.solve(intercept.position, self.R_d[:, 2], start)
            self.q_goal = np.clip(goal, self._q_low, self._q_high)
            self._goal_for = intercept
        if self.phase is Phase.CATCHING and t >= intercept.time:
            self.phase = Phase.STOPPING  # the hand is at rest: holding from the next step
            self.telemetry.gamma_at_intercept = self.gamma
            self.telemetry.binding_at_intercept = self.telemetry.binding
        elif self.phase is Phase.STOPPING:
            self.phase = Phase.HOLDING
        if self._qd_command is None:
            self._qd_command = arm.qd
        assert self.q_goal is not None
        qdd = time_optimal_acceleration(
            self.q_goal - arm.q, self._qd_command, arm.qd_max, arm.acceleration_box(), dt
        )
        self._qd_command = self._qd_command + dt * qdd
        return self._qd_command

    def _catch_step(
        self,
        t: float,
        dt: float,
        ik: np.ndarray,
        qd_low: np.ndarray,
        qd_high: np.ndarray,
        omega: np.ndarray,
    ) -> None:
        intercept = self.telemetry.intercept
        assert intercept is not None
        p = self.params
        if t >= intercept.time:  # the object is at the intercept point: stop (Fig. 3.11)
            self.phase = Phase.STOPPING
            self.stop_start = t
            self.stop_velocity = self.v_d.copy()
            self.telemetry.gamma_at_intercept = self.gamma
            self.telemetry.binding_at_intercept = self.telemetry.binding
            return
        origin = intercept.position
        pos, vel, acc = self.predictor.state(t)
        obj = ObjectState(pos - origin, vel, acc)
        xi, xi_dot = self.x_d - origin, self.v_d
        arm = self.arm
        limits = joint_space_limits(
            ik, arm.jacobian_dot()[:3], arm.qd, omega, qd_low, qd_high, arm.acceleration_box(),
            self._kernel,
        )  # fmt: skip
        region = WorkspaceRegion(self.workspace, origin, self.base, self._kernel)
        step = maximise_softness(
            self.ds, xi, xi_dot, obj, self.gamma, self.gamma_dot, limits, p.softness, region,
            kernel=self._kernel,
        )  # fmt: skip
        self.gamma, self.gamma_dot = step.gamma, step.gamma_dot
        xi_ddot = step.xi_ddot
        self.telemetry.binding = step.binding
        self.telemetry.dropped = step.dropped
        self.v_d = self.v_d + dt * xi_ddot
        self.x_d = self.x_d + dt * self.v_d
        self.telemetry.virtual_target = origin + self.gamma * obj.position
        self.telemetry.generated_qdot = ik @ np.concatenate([self.v_d, omega])
        self.telemetry.qdot_bounds = (qd_low, qd_high)

    def _record(self, t, x, palm_velocity, obj_position, obj_velocity) -> None:
        tel = self.telemetry
        tel.time = t
        tel.gamma = self.gamma
        tel.distance = _norm(obj_position - x)
        tel.relative_speed = _norm(obj_velocity - palm_velocity)
        if self.phase is Phase.STOPPING and tel.distance_at_intercept is None:
            tel.distance_at_intercept = tel.distance
            tel.relative_speed_at_intercept = tel.relative_speed
            if self.params.mode == "soft":
                tel.tracking_error_at_intercept = _norm(self.x_d - x)


def _norm(v: np.ndarray) -> float:
    """|v| of a 3-vector in scalar arithmetic (np.linalg.norm costs more at 500 Hz)."""
    return math.hypot(*v.tolist())
