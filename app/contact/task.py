"""Task ``contact``: the arm touches a rigid board without bouncing, slides, then leaves or stops.

Move and tilt the board with its gizmo while the arm runs; drag the markers for the
contact point x^c, the leaving (or stopping) point and the nominal target x^t. The
modulated DS of Chapter 5 (`app.contact.controller`) slows the normal approach inside the
transition region (drawn as a translucent slab of thickness ρ) so that the tool touches
once, at x^c. Plots: normal distance, normal velocity (with δ), contact force.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np

from app.contact.controller import (
    AFTER_CONTACT_SECONDS,
    SETTLE_SECONDS,
    TRIAL_SECONDS,
    UNCERTAIN_TRIAL_SECONDS,
    ContactController,
    ContactParams,
    RunFigures,
    random_posture,
)
from app.core.parameters import finite_vector
from app.core.task import CameraPreset, Task
from app.sim.restitution import restitution_solref
from app.sim.scene_builder import (
    BOARD_CENTRE,
    BOARD_HALF_SIZE,
    BOARD_RESTITUTION,
    ArmPlacement,
    arm_facing_surface,
)
from app.sim.simulation import Simulation
from controllers.so3 import matrix_quaternion, rotation_x, rotation_y

BOARD_HOME = np.array(BOARD_CENTRE)
BOARD_REACH = 1.2  # m: the board's centre stays within this distance of the base (ours)
MARKER_INSET = 0.02  # m: the markers stay this far inside the board's edges (ours)


def run_verdict(figures: RunFigures, objective: str) -> str:
    """One line on a finished run, by the assessment's rules: a stable contact is exactly
    one impact (`stable_contact`, §5.4.1); the leave (stop) point counts as reached within
    REACHED_TOLERANCE."""
    mode = "modulated" if figures.modulated else "M = I"
    point = "the leave point x^l" if objective == "leave" else "the stop point x^s"
    force = f"peak force {figures.peak_force:.0f} N"
    if figures.impacts == 0:
        return f"**missed** ({mode}): the tool never touched the board"
    if not figures.stable:
        return (
            f"**bounced** ({mode}): {figures.impacts} impacts, {force} — not a stable "
            "contact (one impact, §5.4.1)"
        )
    error = figures.leave_or_stop_error_m
    if figures.reached_target:
        done = "left at" if objective == "leave" else "stopped at"
        return f"**held** ({mode}): one impact (stable contact, §5.4.1), {force}, {done} {point}"
    off = "" if error is None else f" ({100 * error:.1f} cm off)"
    return (
        f"**held, off target** ({mode}): one impact (stable contact, §5.4.1), {force}, "
        f"but missed {point}{off}"
    )


class SurfaceContactTask(Task):
    name = "contact"
    # §5.4 ran "in the joint position level" on a real fender and tool with their own give;
    # on the rigid simulated surface the stiff position mode presses 340 N and sticks short of
    # x^s, so the arm runs in joint impedance mode here (docs/deviations.md, issue 23).
    joint_control = "impedance"
    title = "Touching a surface without bouncing"
    description = (
        "Move and tilt the board with its gizmo: the tool touches it once at the green "
        "marker, slides, and leaves at the blue one (or stops there). Switch the modulation "
        "off to compare: it comes in faster, hits harder and misses the marker."
    )

    def build(self) -> tuple[mujoco.MjSpec, list[ArmPlacement]]:
        return arm_facing_surface()

    def setup(self) -> None:
        model = self.sim.model
        self.board_body = model.body("surface").id
        self.board_geom = model.geom("surface").id
        self.board_mocap = int(model.body_mocapid[self.board_body])
        self.restitution = BOARD_RESTITUTION
        self.controller = ContactController(
            self.sim.arms[0], self.board_body, self.board_geom, self.sim.rng
        )
        self.history = self.telemetry_history(4)  # t, normal distance, normal speed, force

    def on_reset(self) -> None:
        self.set_board(BOARD_HOME, np.eye(3))
        self.set_restitution(self.restitution)
        self.controller.rng = self.sim.rng
        self.controller.reset()
        self.controller.last_runs.clear()
        self.history.clear()
        self.runs = 0
        self._run_start, self._finished_at = self.sim.time, None
        self.run_captions: dict[bool, str] = {}
        """Which run each mode's filed figures are (by modulated)."""
        self.verdict = ""
        """How the last finished run went, in words (`run_verdict`)."""

    @property
    def params(self) -> ContactParams:
        return self.controller.params

    def set_params(self, params: ContactParams) -> None:
        self.controller.set_params(params)

    # -- the board ------------------------------------------------------------------------
    def set_board(self, position: np.ndarray, rotation: np.ndarray) -> None:
        """Move the board (clamped to the arm's reach); a board moved through the tool is
        pushed by physics like any rigid contact, the simulation stays finite."""
        position = finite_vector(position, 3, "board position")
        base = np.asarray(self.placements[0].base_position)
        offset = position - base
        if np.linalg.norm(offset) > BOARD_REACH:
            position = base + offset * (BOARD_REACH / np.linalg.norm(offset))
        data = self.sim.data
        data.mocap_pos[self.board_mocap] = position
        data.mocap_quat[self.board_mocap] = matrix_quaternion(rotation)
        mujoco.mj_forward(self.sim.model, data)

    def set_restitution(self, e: float) -> None:
        self.sim.model.geom_solref[self.board_geom] = restitution_solref(e)
        self.restitution = e

    def set_marker(self, which: str, world_point: np.ndarray) -> None:
        """Place x^c, x^l / x^s (projected onto the board) or x^t, given in world axes."""
        point = finite_vector(world_point, 3, f"{which} marker")
        p, R = self.controller.board_frame()
        local = R.T @ (point - p)
        if which in ("contact", "leave"):
            local[2] = 0.0
            inside = np.array(BOARD_HALF_SIZE[:2]) - MARKER_INSET
            local[:2] = np.clip(local[:2], -inside, inside)  # the markers stay on the board
            setattr(self.controller, f"{which}_local", local)
        elif which == "target":
            local[2] = max(local[2], 0.05)  # the nominal target stays above the surface
            self.controller.target_local = local
        else:
            raise ValueError(f"unknown marker {which!r}")

    # -- control -----------------------------------------------------------------------------
    def control(self, sim: Simulation) -> None:
        controller = self.controller
        qdot = controller.step(sim.time, sim.control_dt)
        self.command_joint_velocities(0, qdot)
        tel = controller.telemetry
        self.history.append((sim.time, tel.distance, tel.normal_speed, tel.force))
        if not controller.filed and self._run_over(sim.time):
            self._end_run()

    def _run_over(self, now: float) -> bool:
        """The assessment's end of a run (`app.contact.assessment`): SETTLE_SECONDS after the
        task is over (late bounces counted), AFTER_CONTACT_SECONDS after the first touch, or
        TRIAL_SECONDS (UNCERTAIN_TRIAL_SECONDS with η̄ > 0) after the start."""
        controller = self.controller
        if self._finished_at is None and controller.finished():
            self._finished_at = now
        touched = controller.telemetry.first_contact_time
        limit = UNCERTAIN_TRIAL_SECONDS if controller.params.eta_bar > 0 else TRIAL_SECONDS
        return (
            (self._finished_at is not None and now - self._finished_at >= SETTLE_SECONDS)
            or (touched is not None and now - touched >= AFTER_CONTACT_SECONDS)
            or now - self._run_start >= limit
        )

    def _end_run(self) -> None:
        """File the run under the mode it ran in (`ContactController.file_run`) and say
        how it went (`run_verdict`)."""
        controller = self.controller
        figures = controller.file_run()
        objective = controller.params.modulation.objective
        self.runs += 1
        if figures is None:
            self.verdict = (
                f"run {self.runs}: the modulation was switched during the run, so it is "
                "neither mode's and is not filed"
            )
        else:
            self.verdict = f"run {self.runs}: " + run_verdict(figures, objective)
            self.run_captions[figures.modulated] = (
                f"run {self.runs}, ended at t = {self.sim.time:.1f} s, seed {self.sim.seed}"
            )

    def view_centre(self) -> np.ndarray:
        return BOARD_HOME + np.array([0.0, 0.0, 0.15])

    view_distance = 1.3  # m (ours: the board fills the view)

    def scene_camera_presets(self) -> dict[str, CameraPreset]:
        centre = self.view_centre()  # across the approach, a little from above (ours)
        return {"Oblique": CameraPreset(tuple(centre + [0.7, -1.0, 0.5]), tuple(centre))}

    def script_actions(self) -> dict:
        return {
            **super().script_actions(),
            "tilt": self.tilt_board,
            "mode": self.set_mode,
            "run_again": self.run_again,
        }

    def run_again(self) -> None:
        """Button and script action: a new approach from a random posture around home
        (§5.4); this run's figures are kept beside the next one's."""
        if not self.controller.filed and (
            self.controller.telemetry.impacts or self.controller.entered_transition
        ):
            self._end_run()  # cut short: filed with its figures so far
        q0 = random_posture(np.asarray(self.placements[0].home), self.sim.rng)
        self.controller.restart(q0)
        self._run_start, self._finished_at = self.sim.time, None
        self.joint_refs[0].reset(q0)
        self.history.clear()

    def default_script(self) -> list[dict[str, object]]:
        # (ours) once the tool slides, tilt the board a little: the contact follows it
        return [{"t": 1.5, "action": "tilt", "roll_deg": 8.0, "pitch_deg": -5.0}]

    def tilt_board(self, roll_deg: float = 0.0, pitch_deg: float = 0.0, dz: float = 0.0) -> None:
        """Script action: tilt the board about its centre (degrees) and raise it by dz (m)."""
        roll, pitch = np.radians(roll_deg), np.radians(pitch_deg)
        rotation = rotation_y(pitch) @ rotation_x(roll)  # roll about x first
        position, _ = self.controller.board_frame()
        self.set_board(position + [0.0, 0.0, dz], rotation)

    def set_mode(self, objective: str) -> None:
        params = self.controller.params
        modulation = dataclasses.replace(params.modulation, objective=objective)
        self.controller.set_params(dataclasses.replace(params, modulation=modulation))
