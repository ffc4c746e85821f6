"""Task ``catch``: throw an object at the arm; it meets it on its path and catches it softly.

The one headless catch: the browser scene, `record`, the assessment (`app.catch.assessment`)
and the sweeps all drive this object. Its protocol (`app.catch.protocol`: the thesis' by
default, or ours) sets the ready posture and how the Throw button throws the chosen object
(Table 3.5's throws in the thesis' one); dragging the object with the mouse and letting go
throws it with the drag's velocity. The arm runs the pipeline of
`app.catch.controller`: soft mode maximises the softness γ under the joint limits, hard mode sends
the hand to the intercept point to wait. After each throw the hand lets go and the arm
returns to its ready posture; a throw asked for meanwhile waits until the arm is ready.
The impact is measured at first contact (`app.catch.impact.ImpactMeter`) and each throw
judged once, SUCCESS_DELAY after the intercept time.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import mujoco
import numpy as np

from app.catch.controller import (
    MISS_TIMEOUT,
    SUCCESS_DELAY,
    CatchingController,
    CatchingParams,
    Phase,
)
from app.catch.impact import ImpactMeter, Outcome
from app.catch.objects import OBJECTS, ObjectHandle, add_thrown_objects
from app.catch.protocol import DEFAULT_PROTOCOL, CatchProtocol, protocol
from app.core.parameters import finite_vector
from app.core.task import CameraPreset, Task
from app.sim.learned_models import load_catching_ds, load_catching_workspace
from app.sim.scene_builder import ArmPlacement, attach_arm, world_spec
from app.sim.simulation import Simulation
from controllers.trajectory_prediction import Throw

MAX_THROW_SPEED = 8.0  # m/s: faster drag-throws are clamped, and the user is told (ours)
MIN_THROW_CLEARANCE = 0.35  # m between a thrown object's start and the palm (ours)
MAX_TRIAL_TIME = 4.0  # s of simulated time after a throw; still undecided then is a miss


class CatchTask(Task):
    name = "catch"
    title = "Soft catching of a thrown object"
    description = (
        "Press Throw (or drag the object and let go): the arm meets it on its path and "
        "moves with it while the fingers close. Switch to hard mode to compare: the hand waits "
        "at the intercept point and the object arrives at full speed."
    )
    joint_leash = 0.2  # a catch needs the servos' full authority, not a compliant leash

    def __init__(self, seed: int = 0, protocol_name: str = DEFAULT_PROTOCOL) -> None:
        self.protocol: CatchProtocol = protocol(protocol_name)
        super().__init__(seed)

    def build(self) -> tuple[mujoco.MjSpec, list[ArmPlacement]]:
        spec = world_spec()
        placement = ArmPlacement(prefix="arm0/", tool="hand", home=self.protocol.ready)
        attach_arm(spec, placement)
        add_thrown_objects(spec)
        return spec, [placement]

    def setup(self) -> None:
        arm = self.sim.arms[0]
        self.catcher = CatchingController(
            arm, load_catching_ds(), load_catching_workspace(), self.base, self.sim.rng,
            self.protocol.params(), self.protocol.ready,
        )  # fmt: skip
        self.sim.after_step = self._judge
        self.obj = ObjectHandle(self.sim.model, self.sim.data, "ball")
        self.restitution = self.obj.spec.restitution
        """The current object's COR (its own, unless `set_restitution` changed it)."""
        self.meter = ImpactMeter(self.sim.model, self.sim.data, arm, self.obj)
        self.caught = 0
        self.missed = 0
        self.throws = 0
        self.last_row: dict[str, Any] | None = None
        """The last judged throw's row (`throw_row`): the status and `run_throw` both show
        it."""
        self.softness_steps = self.violated_steps = 0
        """The last throw's softness steps, and those in which no γ̈ kept every joint row
        (Alg-1-6/7) and the least violation was taken."""
        self.message = ""
        self.last_throw: Throw | None = None
        self.history = self.telemetry_history(4)  # t, γ, hand-object distance, relative speed

    def on_reset(self) -> None:
        self.catcher.rng = self.sim.rng
        self.catcher.capture.rng = self.sim.rng
        self.catcher.reset()
        self.throw_time: float | None = None
        self.outcome: Outcome | None = None
        self._waiting_throw: Throw | None = None
        self._held = False
        self.history.clear()

    @property
    def base(self) -> np.ndarray:
        return np.asarray(self.placements[0].base_position, dtype=float)

    @property
    def params(self) -> CatchingParams:
        return self.catcher.params

    def set_params(self, params: CatchingParams) -> None:
        self.catcher.set_params(params)

    def set_protocol(self, name: str) -> None:
        """Switch protocol (`app.catch.protocol`): its ready posture becomes the home
        keyframe and the return DS's attractor, its prediction start the predictor's; the
        scene is reset there."""
        self.protocol = protocol(name)
        arm = self.sim.arms[0]
        home = self.sim.model.key("home").id
        self.sim.model.key_qpos[home, arm.qpos_adr] = self.protocol.ready
        self.catcher.q_ready = np.array(self.protocol.ready, dtype=float)
        self.set_params(
            dataclasses.replace(self.catcher.params, prediction=self.protocol.prediction)
        )
        self.reset()

    @property
    def object_name(self) -> str:
        return self.obj.spec.name

    # -- the object ------------------------------------------------------------------------
    def object_state(self) -> tuple[np.ndarray, np.ndarray]:
        """Position and linear velocity of the current object (world)."""
        return self.obj.state()

    def set_object(self, name: str) -> None:
        if name not in OBJECTS:
            raise ValueError(f"unknown object {name!r}; choose one of {sorted(OBJECTS)}")
        self.obj.park()
        self.obj = ObjectHandle(self.sim.model, self.sim.data, name)
        self.restitution = self.obj.spec.restitution
        self.meter = ImpactMeter(self.sim.model, self.sim.data, self.sim.arms[0], self.obj)

    def set_restitution(self, restitution: float, dampratio: float) -> None:
        """Give the current object another COR, with its calibrated contact damping
        (`app.catch.objects.calibrated_dampratio`): the COR sensitivity's throws."""
        self.obj.set_dampratio(dampratio)
        self.restitution = float(restitution)

    def throw(self, throw: Throw) -> None:
        """Launch the current object now; refuses non-finite throws and starts inside the
        hand or the robot, clamps absurd speeds (and says so)."""
        position = finite_vector(throw.position, 3, "throw position")
        velocity = finite_vector(throw.velocity, 3, "throw velocity")
        palm, _ = self.sim.arms[0].site_pose()
        if np.linalg.norm(position - palm) < MIN_THROW_CLEARANCE:
            raise ValueError("the object must start at least 35 cm away from the hand")
        if position[0] - self.base[0] < 0.15 and np.hypot(*(position - self.base)[:2]) < 0.3:
            raise ValueError("the object cannot start inside the robot")
        self._clamp_speed(velocity)
        self.obj.place(position, velocity)
        mujoco.mj_forward(self.sim.model, self.sim.data)
        self._started(throw._replace(position=position, velocity=velocity))

    def _started(self, throw: Throw) -> None:
        self.catcher.start_throw(self.sim.time)
        self.meter.start()
        self.last_throw = throw
        self.throw_time = self.sim.time
        self.outcome = None
        self.throws += 1
        self.throw_mode = self.catcher.params.mode
        self.softness_steps = self.violated_steps = 0

    def request_throw(self, throw: Throw | None = None) -> None:
        """Button: a throw now if the arm is ready, else once it is (`waiting_message`)."""
        throw = throw or self.random_throw()
        if self.catcher.request_throw():
            self.throw(throw)
        else:
            self._waiting_throw = throw

    def view_centre(self) -> np.ndarray:
        return self.base + np.array([0.8, 0.0, 0.75])  # (ours) between hand and throws

    view_distance = 2.6  # m (ours: hand and thrower in one view)

    def scene_camera_presets(self) -> dict[str, CameraPreset]:
        # The throw comes along -x from the thrower: look across its path, and from behind
        # the thrower (offsets ours, framed by eye).
        centre = self.view_centre()
        return {
            "Oblique": CameraPreset(tuple(centre + [-0.3, -1.5, 0.8]), tuple(centre)),
            "Thrower": CameraPreset(tuple(centre + [2.2, -0.6, 0.4]), tuple(centre)),
        }

    def script_actions(self) -> dict:
        return {
            **super().script_actions(),
            "throw": self.scripted_throw,
            "object": self.set_object,
            "mode": self.set_mode,
        }

    def default_script(self) -> list[dict[str, object]]:
        return [{"t": 0.4, "action": "throw"}]  # (ours) after the arm has settled

    def scripted_throw(self, position=None, velocity=None) -> None:
        """Button and script action: a random throw (waiting for the arm to be ready), or
        one from ``position`` with ``velocity``."""
        if position is None and velocity is None:
            self.request_throw()
            return
        p = finite_vector(position, 3, "throw position")
        self.request_throw(Throw(p, finite_vector(velocity, 3, "throw velocity"), p, 0.0))

    def set_mode(self, mode: str) -> None:
        if mode not in ("soft", "hard"):
            raise ValueError(f"mode must be 'soft' or 'hard', got {mode!r}")
        self.catcher.set_params(dataclasses.replace(self.catcher.params, mode=mode))

    def random_throw(self) -> Throw:
        """A throw of the protocol at the current object."""
        return self.protocol.throw(self.sim.rng, self.base, self.aim, self.object_name)

    @property
    def aim(self) -> np.ndarray:
        """Where random throws are aimed: the palm of the ready posture."""
        return self.catcher.x_ready

    # -- control -----------------------------------------------------------------------------
    def control(self, sim: Simulation) -> None:
        self._detect_drag_throw(sim)
        if self._waiting_throw is not None and self.catcher.throw_due():
            throw, self._waiting_throw = self._waiting_throw, None
            self.throw(throw)
        position, velocity = self.obj.state()
        qdot = self.catcher.step(sim.time, sim.control_dt, position, velocity)
        self.command_joint_velocities(0, qdot)
        tel = self.catcher.telemetry
        self.history.append((sim.time, tel.gamma, tel.distance, tel.relative_speed))
        if self.catcher.phase is Phase.CATCHING and self.outcome is None:
            self.softness_steps += 1
            self.violated_steps += tel.binding.endswith("(violated)")

    def _clamp_speed(self, velocity: np.ndarray) -> None:
        """Scale an absurd throw velocity (in place) down to MAX_THROW_SPEED, and say so."""
        speed = float(np.linalg.norm(velocity))
        if speed > MAX_THROW_SPEED:
            velocity *= MAX_THROW_SPEED / speed
            self.message = f"throw speed {speed:.1f} m/s clamped to {MAX_THROW_SPEED:.0f} m/s"

    def _detect_drag_throw(self, sim: Simulation) -> None:
        """Letting go of the dragged object throws it with the velocity the drag gave it."""
        held = sim.spring is not None and sim.spring.body_id == self.obj.body_id
        if self._held and not held:
            dof = self.obj.dof_adr
            self._clamp_speed(sim.data.qvel[dof : dof + 3])  # a view: clamps in place
            position, velocity = self.obj.state()
            self._started(Throw(position, velocity, position, 0.0))
        self._held = held

    def _judge(self, sim: Simulation) -> None:
        """After each physics step while a throw is under way: measure the impact, and
        apply the success rule once, SUCCESS_DELAY after the intercept time."""
        if self.throw_time is None or self.outcome is not None:
            return
        t, catcher = sim.time, self.catcher
        self.meter.sample(t, catcher.closure, catcher.gamma)
        intercept = catcher.telemetry.intercept
        if intercept is None:
            if t - self.throw_time > MISS_TIMEOUT:
                self._count(Outcome(False, "late or missed interception"))
        elif t >= intercept.time + SUCCESS_DELAY:
            self._count(self.meter.judge(catcher.closure, True))

    def _count(self, outcome: Outcome) -> None:
        self.outcome = outcome
        if outcome.success:
            self.caught += 1
        else:
            self.missed += 1
        assert self.last_throw is not None
        self.last_row = self.throw_row(self.last_throw)

    # -- one throw, headless (assessments, replays, tests) ---------------------------------
    def run_throw(self, throw: Throw) -> dict[str, Any]:
        """Throw, run until judged (or MAX_TRIAL_TIME), and return the throw's row."""
        self.throw(throw)
        assert self.throw_time is not None
        while self.outcome is None and self.sim.time - self.throw_time < MAX_TRIAL_TIME:
            self.sim.step()
        if self.outcome is None:
            self._count(Outcome(False, "late or missed interception"))
        assert self.last_row is not None
        return self.last_row

    def throw_row(self, throw: Throw) -> dict[str, Any]:
        """The assessment's figures of the last throw."""
        tel, imp = self.catcher.telemetry, self.meter.impact
        flight = None
        if tel.intercept is not None and tel.first_point_time is not None:
            flight = float(tel.intercept.time - tel.first_point_time)
        intercept_time = None if tel.intercept is None else tel.intercept.time
        first_contact = None
        if imp.first_contact_time is not None and intercept_time is not None:
            first_contact = imp.first_contact_time - intercept_time
        outcome = self.outcome
        assert outcome is not None
        return {
            "protocol": self.protocol.name,
            "object": self.object_name,
            "restitution": self.restitution,
            "mode": self.throw_mode,  # the mode the throw was launched in
            "success": outcome.success,
            "failure_cause": outcome.failure_cause,
            "throwing_position": (throw.position - self.base).tolist(),
            "throw_velocity": np.asarray(throw.velocity).tolist(),
            "first_point": None
            if tel.first_point is None
            else (tel.first_point - self.base).tolist(),
            "time_of_flight_s": flight,
            "gamma_at_intercept": tel.gamma_at_intercept,
            "binding_at_intercept": tel.binding_at_intercept,
            "intercept_error_m": tel.distance_at_intercept,
            "relative_speed_at_intercept": tel.relative_speed_at_intercept,
            "tracking_error_at_intercept_m": tel.tracking_error_at_intercept,
            "intercept_updates": tel.intercept_updates,
            "first_contact_s_after_intercept": first_contact,
            "first_contact_part": imp.first_contact_part,
            "relative_speed_at_first_contact": imp.relative_speed,
            "normal_speed_at_first_contact": imp.normal_speed,
            "speed_ratio_at_first_contact": imp.speed_ratio,
            "gamma_at_first_contact": imp.gamma,
            "contact_episodes": imp.contact_episodes,
            "bounces": imp.bounces,
            "rebound_speed": imp.rebound_speed,
            "peak_force_N": imp.peak_force if imp.first_contact_time is not None else None,
            "impulse_Ns": imp.impulse,
            "closure_s_after_first_contact": imp.closure_time,
        }

    @property
    def phase(self) -> Phase:
        return self.catcher.phase
