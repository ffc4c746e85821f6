"""Scene ``catch``: throw an object at the arm; it meets it on its path and catches it softly.

The Throw button throws the chosen object from 1.5-2 m away so that it passes near the
hand (Table 3.5); dragging the object with the mouse and letting go throws it with the
drag's velocity. The arm runs the pipeline of `app.catching`: soft mode maximises the
softness γ under the joint limits, hard mode sends the hand to the intercept point to
wait. Drawn in the scene: the predicted path, the intercept point and the virtual target
γξ°. Plots: γ, hand-object distance, relative speed. A counter keeps caught / missed.
"""

from __future__ import annotations

import dataclasses
from collections import deque

import mujoco
import numpy as np
from viser.uplot import Scale, Series

from app.catching import (
    SUCCESS_DELAY,
    CatchingController,
    Phase,
    catch_succeeded,
)
from app.catching_model import load_catching_ds, load_catching_workspace
from app.commands import finite_vector, in_range
from app.scene_builder import ArmPlacement, attach_arm, world_spec
from app.scenes.base import CameraPreset, Scene, SceneChange, SceneGui
from app.simulation import Simulation
from app.thrown_objects import OBJECTS, Throw, add_thrown_objects, random_throw

# The ready posture: palm 0.47 m in front of the base, 0.83 m up, facing the thrower (+x).
READY = (0.0, -0.2, 0.0, -1.5, 0.0, 0.3, 0.0)
MAX_THROW_SPEED = 8.0  # m/s: faster drag-throws are clamped (and the user is told)
MIN_THROW_CLEARANCE = 0.35  # m between a thrown object's start and the palm
PLOT_SECONDS = 2.0


class CatchScene(Scene):
    name = "catch"
    title = "Soft catching of a thrown object"
    description = (
        "Press Throw (or drag the object and let go): the arm meets it on its path and "
        "moves with it while the fingers close. Switch to hard mode to compare: the hand waits "
        "at the intercept point and the object arrives at full speed."
    )
    joint_leash = 0.2  # a catch needs the servos' full authority, not a compliant leash

    def build(self) -> tuple[mujoco.MjSpec, list[ArmPlacement]]:
        spec = world_spec()
        placement = ArmPlacement(prefix="arm0/", tool="hand", home=READY)
        attach_arm(spec, placement)
        add_thrown_objects(spec)
        return spec, [placement]

    def setup(self) -> None:
        arm = self.sim.arms[0]
        self.catcher = CatchingController(
            arm, load_catching_ds(), load_catching_workspace(), self.base, self.sim.rng
        )
        self.object_name = "ball"
        self.caught = 0
        self.missed = 0
        self.message = ""
        self.history: deque[tuple[float, float, float, float]] = deque(maxlen=500)

    def on_reset(self) -> None:
        self.catcher.rng = self.sim.rng
        self.catcher.capture.rng = self.sim.rng
        self.catcher.reset()
        self.throw_time: float | None = None
        self.outcome: bool | None = None
        self._held = False
        self.history.clear()

    @property
    def base(self) -> np.ndarray:
        return np.asarray(self.placements[0].base_position, dtype=float)

    # -- the object ------------------------------------------------------------------------
    def _object_ids(self, name: str) -> tuple[int, int, int]:
        body = self.sim.model.body(OBJECTS[name].body)
        joint = self.sim.model.joint(f"{OBJECTS[name].body}_free")
        return body.id, int(joint.qposadr[0]), int(joint.dofadr[0])

    def object_state(self) -> tuple[np.ndarray, np.ndarray]:
        """Position and linear velocity of the current object (world)."""
        body_id, _, dof = self._object_ids(self.object_name)
        return self.sim.data.xpos[body_id].copy(), self.sim.data.qvel[dof : dof + 3].copy()

    def set_object(self, name: str) -> None:
        if name not in OBJECTS:
            raise ValueError(f"unknown object {name!r}; choose one of {sorted(OBJECTS)}")
        self._park(self.object_name)
        self.object_name = name

    def _park(self, name: str) -> None:
        _, qadr, dof = self._object_ids(name)
        data = self.sim.data
        data.qpos[qadr : qadr + 3] = OBJECTS[name].parking
        data.qpos[qadr + 3 : qadr + 7] = (1.0, 0.0, 0.0, 0.0)
        data.qvel[dof : dof + 6] = 0.0
        mujoco.mj_forward(self.sim.model, data)

    def throw(self, throw: Throw) -> None:
        """Launch the current object; refuses non-finite throws and starts inside the hand."""
        position = finite_vector(throw.position, 3, "throw position")
        velocity = finite_vector(throw.velocity, 3, "throw velocity")
        palm, _ = self.sim.arms[0].site_pose()
        if np.linalg.norm(position - palm) < MIN_THROW_CLEARANCE:
            raise ValueError("the object must start at least 35 cm away from the hand")
        if position[0] - self.base[0] < 0.15 and np.hypot(*(position - self.base)[:2]) < 0.3:
            raise ValueError("the object cannot start inside the robot")
        self._clamp_speed(velocity)
        _, qadr, dof = self._object_ids(self.object_name)
        data = self.sim.data
        data.qpos[qadr : qadr + 3] = position
        data.qpos[qadr + 3 : qadr + 7] = (1.0, 0.0, 0.0, 0.0)
        data.qvel[dof : dof + 3] = velocity
        data.qvel[dof + 3 : dof + 6] = 0.0
        mujoco.mj_forward(self.sim.model, data)
        self.catcher.start_throw()
        self.throw_time = self.sim.time
        self.outcome = None

    def camera_presets(self) -> dict[str, CameraPreset]:
        # The throw comes along +x: look across its path at the hand.
        centre = self.base + np.array([0.8, 0.0, 0.75])
        return {
            "Oblique": CameraPreset(tuple(centre + [-0.3, -1.5, 0.35]), tuple(centre)),
            "Side": CameraPreset(tuple(centre + [0.0, -2.6, 0.1]), tuple(centre)),
            "Thrower": CameraPreset(tuple(centre + [2.2, -0.6, 0.4]), tuple(centre)),
            "Top": CameraPreset(tuple(centre + [0.01, 0.0, 2.8]), tuple(centre)),
        }

    def script_actions(self) -> dict:
        return {
            **super().script_actions(),
            "throw": self.scripted_throw,
            "object": self.set_object,
            "mode": self.set_mode,
        }

    def default_script(self) -> list[dict[str, object]]:
        return [{"t": 0.4, "action": "throw"}]

    def scripted_throw(self, position=None, velocity=None) -> None:
        """Script action: a random throw, or one from ``position`` with ``velocity``."""
        if position is None and velocity is None:
            self.throw(self.random_throw())
            return
        p = finite_vector(position, 3, "throw position")
        self.throw(Throw(p, finite_vector(velocity, 3, "throw velocity"), p, 0.0))

    def set_mode(self, mode: str) -> None:
        if mode not in ("soft", "hard"):
            raise ValueError(f"mode must be 'soft' or 'hard', got {mode!r}")
        self.catcher.set_params(dataclasses.replace(self.catcher.params, mode=mode))

    def random_throw(self) -> Throw:
        return random_throw(self.sim.rng, self.base, self.aim)

    @property
    def aim(self) -> np.ndarray:
        """Where random throws are aimed: the palm of the ready posture."""
        return self.catcher.x_ready

    # -- control -----------------------------------------------------------------------------
    def control(self, sim: Simulation) -> None:
        self._detect_drag_throw(sim)
        position, velocity = self.object_state()
        qdot = self.catcher.step(sim.time, sim.control_dt, position, velocity)
        self.command_joint_velocities(0, qdot)
        tel = self.catcher.telemetry
        self.history.append((sim.time, tel.gamma, tel.distance, tel.relative_speed))
        self._judge(sim.time, position, velocity)

    def _clamp_speed(self, velocity: np.ndarray) -> None:
        """Scale an absurd throw velocity (in place) down to MAX_THROW_SPEED, and say so."""
        speed = float(np.linalg.norm(velocity))
        if speed > MAX_THROW_SPEED:
            velocity *= MAX_THROW_SPEED / speed
            self.message = f"throw speed {speed:.1f} m/s clamped to {MAX_THROW_SPEED:.0f} m/s"

    def _detect_drag_throw(self, sim: Simulation) -> None:
        """Letting go of the dragged object throws it with the velocity the drag gave it."""
        body_id, _, dof = self._object_ids(self.object_name)
        held = sim.spring is not None and sim.spring.body_id == body_id
        if self._held and not held:
            self._clamp_speed(sim.data.qvel[dof : dof + 3])  # a view: clamps in place
            self.catcher.start_throw()
            self.throw_time = sim.time
            self.outcome = None
        self._held = held

    def _judge(self, t: float, position: np.ndarray, velocity: np.ndarray) -> None:
        """Apply the success rule once, SUCCESS_DELAY after the intercept time."""
        if self.throw_time is None or self.outcome is not None:
            return
        intercept = self.catcher.telemetry.first_intercept
        if intercept is None:
            if t - self.throw_time > 2.0:  # never predicted a feasible intercept: a miss
                self._count(False)
            return
        deadline = self.catcher.telemetry.intercept.time + SUCCESS_DELAY
        if t < deadline:
            return
        arm = self.sim.arms[0]
        palm, _ = arm.site_pose()
        palm_velocity = arm.jacobian()[:3] @ arm.qd
        self._count(catch_succeeded(palm, palm_velocity, position, velocity, self.catcher.closure))

    def _count(self, success: bool) -> None:
        self.outcome = success
        if success:
            self.caught += 1
        else:
            self.missed += 1

    @property
    def phase(self) -> Phase:
        return self.catcher.phase

    # -- browser ---------------------------------------------------------------------------
    def add_gui(self, gui: SceneGui) -> None:
        server = gui.server
        params = self.catcher.params
        throw = server.gui.add_button("Throw")
        obj = server.gui.add_dropdown("Object", tuple(OBJECTS), initial_value=self.object_name)
        mode = server.gui.add_dropdown("Catching", ("soft", "hard"), initial_value=params.mode)
        sliders = {
            "gamma0": server.gui.add_slider("Initial γ", 0.05, 0.95, 0.05, params.softness.gamma0),
            "upsilon": server.gui.add_slider("Υ (1/s)", 0.2, 5.0, 0.1, params.softness.upsilon),
            "noise": server.gui.add_slider("Noise (m)", 0.0, 0.02, 0.001, params.capture.noise_m),
            "dropout": server.gui.add_slider("Dropout", 0.0, 0.8, 0.05, params.capture.dropout),
            "start": server.gui.add_slider(
                "Prediction start (m)", 0.1, 0.8, 0.05, params.prediction.start_distance
            ),
            "speed": server.gui.add_slider("DS speed κ", 1.0, 8.0, 0.5, params.speed_factor),
        }  # fmt: skip
        self.controls = {"throw": throw, "object": obj, "mode": mode, **sliders}
        self._status = server.gui.add_markdown(self._status_text())
        self._plots = {
            key: server.gui.add_uplot(
                data=(np.zeros(1), np.zeros(1)),
                series=(Series(label="t (s)"), Series(label=label, stroke=color, width=2)),
                scales={"x": Scale(time=False, auto=True), "y": Scale(range=y_range)},
                aspect=2.2,
            )
            for key, label, color, y_range in (
                ("gamma", "γ", "#1f77b4", (0.0, 1.0)),
                ("distance", "hand-object (m)", "#d62728", (0.0, 2.0)),
                ("speed", "relative speed (m/s)", "#2ca02c", (0.0, 6.0)),
            )
        }
        self._path = server.scene.add_line_segments(
            "/catch/predicted_path", np.zeros((1, 2, 3)), (90, 90, 220), thickness=0.006,
            visible=False,
        )  # fmt: skip
        self._intercept = server.scene.add_icosphere(
            "/catch/intercept", radius=0.025, color=(30, 200, 90), opacity=0.6, visible=False
        )
        self._virtual = server.scene.add_icosphere(
            "/catch/virtual_target", radius=0.018, color=(250, 160, 30), visible=False
        )
        self._plot_tick = 0

        throw.on_click(lambda event: gui.submit(event, lambda: CatchScene._throw_change))
        obj.on_update(lambda event: gui.submit(event, lambda: _object_change(obj.value)))

        def params_change() -> SceneChange:
            softness = dataclasses.replace(
                params.softness,
                gamma0=in_range(sliders["gamma0"].value, 0.05, 0.95, "initial γ"),
                upsilon=in_range(sliders["upsilon"].value, 0.2, 5.0, "Υ"),
            )
            new = dataclasses.replace(
                self.catcher.params,
                mode=mode.value if mode.value in ("soft", "hard") else "soft",
                softness=softness,
                speed_factor=in_range(sliders["speed"].value, 1.0, 8.0, "DS speed"),
                capture=dataclasses.replace(
                    params.capture,
                    noise_m=in_range(sliders["noise"].value, 0.0, 0.02, "noise"),
                    dropout=in_range(sliders["dropout"].value, 0.0, 0.8, "dropout"),
                ),
                prediction=dataclasses.replace(
                    params.prediction,
                    start_distance=in_range(sliders["start"].value, 0.1, 0.8, "start distance"),
                ),
            )
            return lambda scene: scene.catcher.set_params(new)

        def restore() -> None:
            """After a refused value, show the parameters that are really in use."""
            current = self.catcher.params
            for key, value in (("gamma0", current.softness.gamma0),
                               ("upsilon", current.softness.upsilon),
                               ("noise", current.capture.noise_m),
                               ("dropout", current.capture.dropout),
                               ("start", current.prediction.start_distance),
                               ("speed", current.speed_factor)):  # fmt: skip
                sliders[key].value = value

        def changed(event) -> None:
            if not gui.submit(event, params_change):
                restore()

        for handle in (mode, *sliders.values()):
            handle.on_update(changed)

    @staticmethod
    def _throw_change(scene: Scene) -> None:
        assert isinstance(scene, CatchScene)
        scene.throw(scene.random_throw())

    def _status_text(self) -> str:
        tel = self.catcher.telemetry
        last = {None: "—", True: "caught", False: "missed"}[self.outcome]
        gamma = "—" if tel.gamma_at_intercept is None else f"{tel.gamma_at_intercept:.2f}"
        lines = [
            f"**Caught {self.caught} · missed {self.missed}** (last: {last})",
            f"phase: {self.catcher.phase.value} · γ at interception: {gamma} · "
            f"intercept updates: {tel.intercept_updates} · γ̈ bound by: {tel.binding or '—'}",
        ]
        if self.message:
            lines.append(f"⚠ {self.message}")
        return "\n\n".join(lines)

    def update_view(self, server: object) -> None:
        if not hasattr(self, "_status"):
            return
        tel = self.catcher.telemetry
        self._status.content = self._status_text()
        predictor = self.catcher.predictor
        if predictor.ready and self.catcher.tracking:
            _, points = predictor.path(self.sim.time)
            self._path.points = np.stack([points[:-1], points[1:]], axis=1)
            self._path.visible = True
        else:
            self._path.visible = False
        self._intercept.visible = tel.intercept is not None
        if tel.intercept is not None:
            self._intercept.position = tuple(tel.intercept.position)
        self._virtual.visible = tel.virtual_target is not None and self.phase is Phase.CATCHING
        if tel.virtual_target is not None:
            self._virtual.position = tuple(tel.virtual_target)
        self._plot_tick += 1
        if self._plot_tick % 3 == 0 and self.history:  # the plots at 10 Hz are plenty
            data = np.array(self.history)
            recent = data[data[:, 0] >= data[-1, 0] - PLOT_SECONDS]
            recent = np.where(np.isfinite(recent), recent, 0.0)
            for column, key in ((1, "gamma"), (2, "distance"), (3, "speed")):
                self._plots[key].data = (recent[:, 0], recent[:, column])


def _object_change(name: str) -> SceneChange:
    if name not in OBJECTS:
        raise ValueError(f"unknown object {name!r}")
    return lambda scene: scene.set_object(name)
