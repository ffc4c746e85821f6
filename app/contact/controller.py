"""Touching, sliding on and leaving (or stopping on) a rigid board with the modulated DS of
thesis Chapter 5, on one simulated arm with a wiping tool.

Each 500 Hz step the tool tip's desired state (x_d, ẋ_d) integrates ẍ = M f (Eq. 5.2.1)
and the QP IK tracks ẋ_d + k_p(x_d - x) while the tool points into the board. The nominal
DS f is the fast approach of `controllers.approach_ds` aimed at x^c (speed cap
``approach.speed``, 2 m/s by default; the thesis' robot entered the transition region at
2.4 ± 1.4 m/s, Table 5.2); after the tool has left the board at x^l it aims at x^t above
the board. With ``limits_from_robot`` (the default) ρ and ω come from Proposition 2 with
N ᵀẋ_max = min(approach speed, the joints' speed limits mapped along N) and N ᵀẍ_max = the
joint-acceleration box KUKA's torque limits allow (`Arm.acceleration_box`) mapped along N,
both through the tool's Jacobian at the posture the approach starts from (`normal_bound`);
ωρ = N ᵀẋ_max, so Eq. 5.3.3 holds for any approach the DS commands. For a board known to
±η̄ only (ours, from Propositions 2 and 5): the region grows by η̄, ρ = ρ₂ + η̄, so that the
stopping distance ρ₂ lies before the nearest place the board may be, and ω is Proposition 5's
(δ - N ᵀẋ₀)/(ρ - η̄) at N ᵀẋ₀ = -N ᵀẋ_max, about Proposition 2's ω₂ again.

The plane the controller uses is the board's top face as perceived: offset by a random η
(Proposition 5's uncertainty, `ContactParams.eta_bar`). Two protocols (`for_protocol`):
"thesis" runs the law of Theorem 6 with Proposition 5's ν, ω and no touch sensing (§5.4.3:
"as a force/tactile sensor has not been used, there is no way to realize that a contact has
happened", so x* stays x^c); "sensed" (ours) regulates the approach to δ/2 while the board
is uncertain, then the first touch measures the board: from then on the plane passes through
the point of contact and the known-surface law runs. Contact (which switches x*, Props. 3
and 4) is what MuJoCo reports between the tool and the board when sensing, the perceived
plane otherwise. When the arm is pushed more than 5 cm off its desired state the DS restarts
from the measured state (the closed loop of §5.4).

Leaving: the reshaped Γ of Eq. 5.3.10 equals ρ at x^l and exceeds it only by a fraction of
σ just beyond, so on a real arm pressing on the board the modulation hardly lets go. Once
the tool slides within LEAVE_TOLERANCE of x^l the task is therefore handed to the nominal
DS (aimed at x^t above the board), which lifts the tool off there.

Impacts are counted as the starts of tool-board contact separated by more than 50 ms of
free flight; a contact is stable when the tool touches once and stays in contact until it
is meant to leave (`stable_contact`). `RunFigures` are one run's figures for the panel and
the assessment; `restart` begins a new approach from a given posture (`random_posture`).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from typing import Literal, NamedTuple

import mujoco
import numpy as np

from app.sim.robot import Arm
from controllers.approach_ds import ApproachDS
from controllers.contact_modulation import (
    ContactPoints,
    ModulationParams,
    Plane,
    modulate,
    normal_bound,
    nu_omega_for_uncertainty,
    rho_omega_from_limits,
)
from controllers.so3 import aligning_rotation, norm3, rotation_error
from controllers.velocity_ik import VelocityIK

Protocol = Literal["sensed", "thesis"]
EtaDraw = Literal["symmetric", "above"]

SEPARATION_TIME = 0.05  # s of free flight that makes the next touch a new impact
SEPARATION_HEIGHT = 0.003  # m: and the tool must have risen this far off the surface
REPLAN_DISTANCE = 0.05  # m: pushed further than this, the DS restarts from the arm
PRESS_DEPTH = 0.003  # m: the DS aims this far into the board, so sliding keeps a light force
MAX_SLIDING_SPEED = 0.2  # m/s: faster, the tool hops along the board
LEAVE_TOLERANCE = 0.005  # m: in leave mode, this close to x^l the nominal DS takes over
TRIAL_SECONDS = 20.0  # s: the longest a run lasts (ours: the slowest modulated task ends)
UNCERTAIN_TRIAL_SECONDS = 30.0  # s: with η̄ > 0 the sensed approach crawls at δ/2
SETTLE_SECONDS = 0.5  # s run on after the task is over, so late bounces are counted
AFTER_CONTACT_SECONDS = 8.0  # s: at the latest, a run ends this long after the first touch
REACHED_TOLERANCE = 0.01  # m: x^l or x^s counts as reached this close (ours: the 1 cm)
RESTING_SPEED = 0.005
"""m/s: below this tool speed the arm rests at x^s, its stop task over (ours: a tenth of the
regulated contact speed |δ + ν| = 0.05 m/s, so a tool still sliding or rebounding is not)."""

# The thesis' experiment (Tables 5.2, 5.3; §5.4.3).
THESIS_RHO = 0.2  # m
THESIS_DELTA = -0.1  # m/s
THESIS_NU = 0.1  # m/s (§5.4.3, = -δ as Proposition 5 sets it)
THESIS_NORMAL_SPEED_MAX = 4.0  # m/s: |N ᵀẋ_max| of §5.4.3
SENSED_APPROACH_FRACTION = 0.5  # ours: while the board is uncertain, approach at δ/2

POSTURE_SPREAD = np.array([0.25, 0.15, 0.25, 0.2, 0.2, 0.15, 0.0])
"""rad per joint: initial postures are drawn uniformly within ± this of the home posture
(ours: shoulder, elbow and wrist perturbed, which spreads the tool over about ±0.15 m;
the thesis drew its initial states at random, Table 5.2: ±0.1-0.4 m)."""


def random_posture(home: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """A random initial joint configuration around ``home`` (POSTURE_SPREAD), seeded by rng."""
    return np.asarray(home, dtype=float) + rng.uniform(-1.0, 1.0, 7) * POSTURE_SPREAD


@dataclasses.dataclass(frozen=True)
class ContactParams:
    """The contact controller's set-up: the modulation (ρ, σ, ω, ν, δ, impact law, task),
    whether it is on (off: M = I), Proposition 2 from the arm's limits, the surface's
    uncertainty η̄ and how η is drawn, touch sensing, and the approach DS (speed cap s)."""

    modulation: ModulationParams = dataclasses.field(
        default_factory=lambda: ModulationParams(
            rho=THESIS_RHO,
            omega=THESIS_NORMAL_SPEED_MAX / THESIS_RHO,  # Eq. 5.3.3 at N ᵀẋ_max = -4 m/s
            nu=THESIS_NU,
            delta=THESIS_DELTA,
        )
    )
    modulated: bool = True
    limits_from_robot: bool = True  # ρ, ω from Proposition 2 (module doc)
    eta_bar: float = 0.0  # m: bound of the perceived surface offset (Proposition 5)
    eta_draw: EtaDraw = "symmetric"  # η in [-η̄, η̄], or in [0, η̄] (the board nearer)
    touch_sensing: bool = True  # the first touch measures the board (ours)
    approach: ApproachDS = dataclasses.field(default_factory=ApproachDS)
    tracking_gain: float = 30.0  # k_p
    orientation_gain: float = 6.0

    def __post_init__(self) -> None:
        if not (np.isfinite(self.eta_bar) and 0.0 <= self.eta_bar < self.modulation.rho):
            raise ValueError("η̄ must lie in [0, ρ)")
        if self.eta_draw not in ("symmetric", "above"):
            raise ValueError(f"eta_draw must be 'symmetric' or 'above', got {self.eta_draw!r}")
        for name in ("tracking_gain", "orientation_gain"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be positive")

    @classmethod
    def for_protocol(
        cls, protocol: Protocol, eta_bar: float = 0.0, approach_speed: float = ApproachDS.speed,
        objective: str = "leave",
    ) -> ContactParams:  # fmt: skip
        """The set-up of one protocol, for a surface known to ±η̄ and an approach speed.

        "thesis" (Tables 5.2, 5.3): ρ = 0.2 m, δ = -0.1 m/s, ν = 0.1 m/s, the inelastic law
        of Theorem 6, no touch sensing. ω: with η̄ = 0, ω = |N ᵀẋ_max|/ρ = 20 1/s (Eq. 5.3.3,
        equivalently Proposition 2 with ρ given); with η̄ > 0, Proposition 5 (5.3.16) at
        N ᵀẋ₀ = -4 m/s, N ᵀx₀ = ρ: ω = 78 1/s for η̄ = 0.15 m as in §5.4.3. η is drawn in
        [0, η̄]: Table 5.3 reports η = 0.06 ± 0.04 m, the mean and spread of a uniform draw
        on [0, 0.15] (0.075 ± 0.043), and Proposition 5's proof covers the board nearer than
        believed (a board further away is never met: x* and the normal law stop above it).
        "sensed" (ours, the default): ρ, ω from Proposition 2 and the robot's limits; with
        η̄ > 0 the approach is regulated to δ/2 (Eq. 5.3.12 in the whole region) until the
        first touch measures the board, with η in [-η̄, η̄].
        """
        speed = ApproachDS(speed=approach_speed)
        if protocol == "thesis":
            if eta_bar > 0:
                nu, omega = nu_omega_for_uncertainty(
                    THESIS_DELTA, -THESIS_NORMAL_SPEED_MAX, THESIS_RHO, eta_bar
                )
            else:
                nu, omega = THESIS_NU, THESIS_NORMAL_SPEED_MAX / THESIS_RHO
            modulation = ModulationParams(
                rho=THESIS_RHO, omega=omega, nu=nu, delta=THESIS_DELTA, objective=objective
            )
            return cls(modulation, limits_from_robot=False, eta_bar=eta_bar, eta_draw="above",
                       touch_sensing=False, approach=speed)  # fmt: skip
        if protocol != "sensed":
            raise ValueError(f"protocol must be 'thesis' or 'sensed', got {protocol!r}")
        modulation = ModulationParams(rho=THESIS_RHO, nu=THESIS_NU, delta=THESIS_DELTA,
                                      objective=objective)  # fmt: skip
        if eta_bar > 0:
            modulation = dataclasses.replace(
                modulation, impact="uncertain", nu=-THESIS_DELTA * SENSED_APPROACH_FRACTION
            )
        return cls(modulation, limits_from_robot=True, eta_bar=eta_bar, approach=speed)


@dataclasses.dataclass
class ContactTelemetry:
    distance: float = 0.0  # N ᵀx - b of the tool tip (true surface), m
    normal_speed: float = 0.0  # N ᵀẋ, m/s
    force: float = 0.0  # normal contact force, N
    peak_force: float = 0.0  # largest normal contact force of this run, N
    impacts: int = 0
    in_contact: bool = False
    first_contact: np.ndarray | None = None  # where the tool first touched (world)
    first_contact_time: float | None = None  # s, simulation time of the first touch
    pre_contact_normal_speed: float | None = None
    pre_transition_normal_speed: float | None = None
    departure: np.ndarray | None = None
    activation: float = 0.0


class RunFigures(NamedTuple):
    """One run's figures (Tables 5.2, 5.3 and the baseline's), for the panel and assessment."""

    modulated: bool
    impacts: int
    stable: bool
    peak_force: float  # largest normal contact force, N
    pre_contact_normal_speed: float | None  # |N ᵀẋ| just before the first touch, m/s
    pre_transition_normal_speed: float | None  # |N ᵀẋ| on entering Γ <= ρ, m/s
    contact_error_m: float | None  # ‖first touch - x^c‖
    leave_or_stop_error_m: float | None  # ‖departure (leave) or tool (stop) - x^l / x^s‖
    reached_target: bool  # left at x^l / stopped at x^s, within REACHED_TOLERANCE


class BoardGeometry(NamedTuple):
    """The board's geometry in one step, built once and passed on (`ContactController.geometry`)."""

    true_plane: Plane  # the board's top face
    perceived_plane: Plane  # the plane the DS works with: offset by η, lowered by PRESS_DEPTH
    points: ContactPoints  # x^c and x^l on the board as perceived
    contact: np.ndarray  # x^c on the board (world)
    leave: np.ndarray  # x^l or x^s on the board (world)
    target: np.ndarray  # x^t above the board (world)


class ContactController:
    """The whole pipeline for one arm and the board; `step` returns joint velocities."""

    def __init__(
        self, arm: Arm, board_body: int, board_geom: int, rng: np.random.Generator,
        params: ContactParams | None = None,
    ) -> None:  # fmt: skip
        self.arm = arm
        self.model, self.data = arm.model, arm.data
        self.board_body, self.board_geom = board_body, board_geom
        self.tool_geoms = {
            g for g in range(self.model.ngeom) if self.model.geom_bodyid[g] in self._tool_bodies()
        }
        self.rng = rng
        self.params = params or ContactParams()
        self.ik = VelocityIK([arm.limits()])
        # Markers in the board's frame (m): where to touch, where to leave or stop, target.
        self.contact_local = np.array([-0.12, -0.12, 0.0])
        self.leave_local = np.array([0.12, 0.12, 0.0])
        self.target_local = np.array([0.12, 0.12, 0.12])
        self.last_runs: dict[bool, RunFigures] = {}  # the latest finished run per modulated
        self._geometry_key: tuple | None = None  # what `geometry` was last built from
        self.reset()

    def _tool_bodies(self) -> set[int]:
        prefix = self.arm.prefix + "tool/"
        return {b for b in range(self.model.nbody) if self.model.body(b).name.startswith(prefix)}

    def set_params(self, params: ContactParams) -> None:
        """Take ``params``; a set Proposition 2 refuses (ValueError) changes nothing."""
        limits_modulation = self._modulation_from_limits(params)
        if not self.filed and params.modulated != self.run_modulated:
            self.switched = True  # this run is no longer one mode's: it is not filed
        self.params = params
        self._draw_offset()
        self._limits_modulation = limits_modulation

    def _draw_offset(self) -> None:
        # η > 0: the board is believed η above where it is; "above" draws the board nearer.
        high = 0.0 if self.params.eta_draw == "above" else 1.0
        self.eta = float(self.rng.uniform(-1.0, high) * self.params.eta_bar)
        self.surface_correction = 0.0  # what the first touch taught about the offset

    def reset(self) -> None:
        x = self.arm.site_pose().position
        self.x_d, self.v_d = x.copy(), np.zeros(3)
        self.done = False
        self.was_in_contact = False
        self.free_since = -np.inf
        self.peak_height = np.inf
        self.approach_speed = 0.0
        self.left_at = x.copy()
        self.entered_transition = False
        # Contact as the DS sees it (Props. 3, 4): latched, so contact flicker while sliding
        # does not switch x* back and forth.
        self.on_surface = False
        self._draw_offset()
        self.telemetry = ContactTelemetry()
        # The run's mode is the one it starts in; switching it before the run is over makes
        # the run neither's (`file_run` then keeps it out of `last_runs`).
        self.run_modulated = self.params.modulated
        self.switched = False
        self.filed = False
        self._limits_modulation = self._modulation_from_limits(self.params)

    def restart(self, q0: np.ndarray) -> None:
        """Run again: keep this run's figures in `last_runs`, put the arm at rest at ``q0``
        and begin a new approach (the caller resets its joint reference to ``q0``)."""
        if self.telemetry.impacts or self.entered_transition:
            self.file_run()
        self.arm.set_state(np.asarray(q0, dtype=float), np.zeros(7))
        self.arm.command(np.asarray(q0, dtype=float), np.zeros(7))
        mujoco.mj_forward(self.model, self.data)
        self.reset()

    # -- geometry ------------------------------------------------------------------------
    def board_frame(self) -> tuple[np.ndarray, np.ndarray]:
        return self.data.xpos[self.board_body].copy(), self.data.xmat[self.board_body].reshape(3, 3)

    def world(self, local: np.ndarray) -> np.ndarray:
        p, R = self.board_frame()
        return p + R @ local

    def geometry(self) -> BoardGeometry:
        """This step's board geometry, rebuilt only when the board, η, the correction the
        first touch measured or a marker changed since it was last built."""
        body = self.board_body
        key = (
            self.data.xpos[body].tobytes(), self.data.xmat[body].tobytes(), self.eta,
            self.surface_correction, self.contact_local.tobytes(), self.leave_local.tobytes(),
            self.target_local.tobytes(),
        )  # fmt: skip
        if key != self._geometry_key:
            self._geometry = self._build_geometry()
            self._geometry_key = key
        return self._geometry

    def _build_geometry(self) -> BoardGeometry:
        p, R = self.board_frame()
        R = R.copy()  # kept between steps: not a view on the live data
        true_plane = Plane(R[:, 2], float(R[:, 2] @ p))
        # The DS's plane: the board as perceived (offset by η), lowered by PRESS_DEPTH so
        # that the tool presses lightly while it slides.
        offset = true_plane.offset + self.eta + self.surface_correction
        perceived = Plane(true_plane.normal, offset - PRESS_DEPTH)
        contact, leave = p + R @ self.contact_local, p + R @ self.leave_local
        normal_shift = (self.eta + self.surface_correction) * true_plane.normal
        points = ContactPoints(contact + normal_shift, leave + normal_shift)
        return BoardGeometry(true_plane, perceived, points, contact, leave,
                             p + R @ self.target_local)  # fmt: skip

    def true_plane(self) -> Plane:
        return self.geometry().true_plane

    def perceived_plane(self) -> Plane:
        """The plane the DS works with (`BoardGeometry.perceived_plane`)."""
        return self.geometry().perceived_plane

    def task(self) -> ContactPoints:
        """x^c and x^l on the board as perceived (shifted with it along the normal)."""
        return self.geometry().points

    def _modulation_from_limits(self, p: ContactParams) -> ModulationParams | None:
        """Proposition 2 for ``p`` at the current posture (module doc); None when not asked
        for."""
        if not p.limits_from_robot:
            return None
        position_rows = self.arm.jacobian()[:3]
        normal = self.true_plane().normal
        speed_max = min(p.approach.speed, normal_bound(normal, position_rows, self.arm.qd_max))
        accel_max = normal_bound(normal, position_rows, self.arm.acceleration_box())
        rho, omega = rho_omega_from_limits(normal, speed_max * normal, accel_max * normal)
        if p.eta_bar > 0:  # a board known to ±η̄ (module doc)
            rho = rho + p.eta_bar
            omega = nu_omega_for_uncertainty(p.modulation.delta, -speed_max, rho, p.eta_bar)[1]
        return dataclasses.replace(p.modulation, rho=rho, omega=omega)

    def modulation_params(self) -> ModulationParams:
        modulation = self._limits_modulation or self.params.modulation
        touched = self.telemetry.first_contact is not None and self.params.touch_sensing
        if modulation.impact == "uncertain" and touched:
            modulation = _known_surface_law(modulation)
        return modulation

    def contact_force(self) -> tuple[bool, float]:
        touching, force = False, 0.0
        wrench = np.zeros(6)
        for i in range(self.data.ncon):
            c = self.data.contact[i]
            pair = {int(c.geom1), int(c.geom2)}
            if self.board_geom in pair and pair & self.tool_geoms:
                touching = True
                mujoco.mj_contactForce(self.model, self.data, i, wrench)
                force += abs(wrench[0])
        return touching, force

    # -- one control step ------------------------------------------------------------------
    def step(self, t: float, dt: float) -> np.ndarray:
        arm, p = self.arm, self.params
        x, R = arm.site_pose()
        jac = arm.jacobian()
        xd_measured = jac[:3] @ arm.qd
        touching, force = self.contact_force()
        board = self._track_impacts(t, x, xd_measured, touching, self.geometry())
        plane, task = board.perceived_plane, board.points
        if norm3(x - self.x_d) > REPLAN_DISTANCE:  # pushed: restart from the arm
            self.x_d, self.v_d = x.copy(), xd_measured.copy()
        aim = board.target if self.done else task.contact
        f = p.approach.acceleration(self.x_d, self.v_d, aim)
        if p.modulated and not self.done:
            out = modulate(
                self.x_d, self.v_d, f, plane, task, self.modulation_params(),
                in_contact=self._believes_contact(plane),
            )  # fmt: skip
            acceleration, self.telemetry.activation = out.acceleration, out.activation
        else:
            acceleration, self.telemetry.activation = f, 0.0
        self.v_d = self.v_d + dt * acceleration
        if p.modulated and self.on_surface and not self.done:  # a wiping speed at most
            normal_part = float(plane.normal @ self.v_d) * plane.normal
            sliding = self.v_d - normal_part
            speed = norm3(sliding)
            if speed > MAX_SLIDING_SPEED:
                self.v_d = normal_part + sliding * (MAX_SLIDING_SPEED / speed)
        self.x_d = self.x_d + dt * self.v_d
        # Never plan through the board: the modulated DS's desired point stays on or above
        # it (above the lowest place it may be, while its location is uncertain and
        # unmeasured). The baseline is the nominal DS alone (M = I, Fig. 5.4).
        unmeasured = self.telemetry.first_contact is None or not p.touch_sensing
        margin = 2.0 * p.eta_bar if unmeasured else 0.0
        below = plane.distance(self.x_d) + margin
        if p.modulated and below < 0.0:
            self.x_d = self.x_d - below * plane.normal
            self.v_d = self.v_d - min(0.0, float(plane.normal @ self.v_d)) * plane.normal
        tool_down = self._tool_orientation(plane.normal, R)
        w = -p.orientation_gain * rotation_error(R, tool_down)
        twist = np.concatenate([self.v_d + p.tracking_gain * (self.x_d - x), w])
        tel = self.telemetry
        true_plane = board.true_plane
        tel.distance = true_plane.distance(x)
        tel.normal_speed = float(true_plane.normal @ xd_measured)
        tel.force, tel.in_contact = force, touching
        tel.peak_force = max(tel.peak_force, force)
        return self.ik.solve(arm.q, [jac], [twist]).qdot

    def _believes_contact(self, plane: Plane) -> bool:
        """Contact as the DS knows it: the touch sensed (latched), or without sensing the
        desired point on the perceived plane."""
        if self.params.touch_sensing:
            return self.on_surface
        return plane.distance(self.x_d) <= 1e-6

    def _at_leave(self, x: np.ndarray, board: BoardGeometry) -> bool:
        """Has the sliding tool reached x^l: within LEAVE_TOLERANCE of it along the sliding
        direction x^l - x^c (or beyond), and within 2 cm of it sideways?"""
        x_c, x_l = board.contact, board.leave
        along = x_l - x_c
        length = norm3(along)
        if length < 1e-6:
            return float(np.linalg.norm(x - x_l)) < LEAVE_TOLERANCE
        u = along / length
        offset = x - x_l
        ahead = float(offset @ u)
        normal = board.true_plane.normal
        sideways = norm3(offset - ahead * u - (offset @ normal) * normal)
        return ahead >= -LEAVE_TOLERANCE and sideways < 0.02

    def _tool_orientation(self, normal: np.ndarray, R: np.ndarray) -> np.ndarray:
        """The tool's z axis along -N, keeping its current heading (minimal rotation)."""
        return aligning_rotation(R[:, 2], -normal) @ R

    def _track_impacts(
        self, t: float, x: np.ndarray, v: np.ndarray, touching: bool, board: BoardGeometry
    ) -> BoardGeometry:
        """Count impacts, latch contact, note the first touch (which may measure the board)
        and the arrival at x^l; returns the board's geometry after what the touch taught."""
        tel = self.telemetry
        plane, true_plane = board.perceived_plane, board.true_plane
        normal = true_plane.normal
        height = true_plane.distance(x)
        if not self.entered_transition and height <= self.modulation_params().rho:
            self.entered_transition = True
            tel.pre_transition_normal_speed = float(normal @ v)
        if touching and not self.was_in_contact:
            separated = (
                t - self.free_since > SEPARATION_TIME and self.peak_height > SEPARATION_HEIGHT
            )
            if separated or tel.impacts == 0:
                tel.impacts += 1
                if tel.first_contact is None:
                    tel.first_contact = x.copy()
                    tel.first_contact_time = t
                    tel.pre_contact_normal_speed = self.approach_speed
                    if self.params.eta_bar > 0 and self.params.touch_sensing:
                        # the touch measures where the board is
                        self.surface_correction += plane.distance(x) - PRESS_DEPTH
                        board = self.geometry()  # the perceived plane moved with it
        if not touching and self.was_in_contact:
            self.free_since, self.peak_height, self.left_at = t, height, x.copy()
        if touching:
            self.on_surface = True
        else:
            self.peak_height = max(self.peak_height, height)
            if t - self.free_since > SEPARATION_TIME and self.peak_height > SEPARATION_HEIGHT:
                self.on_surface = False  # a real separation, not a flicker of the contact
            # The fastest approach over the last few steps (the step of contact is braked).
            self.approach_speed = min(float(normal @ v), 0.9 * self.approach_speed + 0.0)
        leaving = self.params.modulation.objective == "leave" and not self.done
        if (
            leaving
            and touching
            and self._believes_contact(board.perceived_plane)
            and (self._at_leave(x, board))
        ):
            # Arrived at x^l: hand over to the nominal DS, which lifts the tool away
            # (the bump of Eq. 5.3.10 alone barely lifts Γ above ρ; see module doc).
            self.done = True
            tel.departure = x.copy()
        self.was_in_contact = touching
        return board

    # -- figures -------------------------------------------------------------------------------
    def figures(self) -> RunFigures:
        """This run's figures so far (final once the run is over)."""
        tel = self.telemetry
        objective = self.params.modulation.objective
        contact_error = (
            None
            if tel.first_contact is None
            else float(np.linalg.norm(tel.first_contact - self.world(self.contact_local)))
        )
        end = tel.departure if objective == "leave" else self.arm.site_pose().position
        goal = self.world(self.leave_local)
        end_error = None if end is None else float(np.linalg.norm(end - goal))
        if objective == "stop" and tel.first_contact is None:
            end_error = None  # never touched: nothing stopped on the board
        reached = end_error is not None and end_error <= REACHED_TOLERANCE
        if objective == "stop":
            reached = reached and tel.in_contact
        return RunFigures(
            modulated=self.run_modulated,
            impacts=tel.impacts,
            stable=stable_contact(tel),
            peak_force=tel.peak_force,
            pre_contact_normal_speed=_magnitude(tel.pre_contact_normal_speed),
            pre_transition_normal_speed=_magnitude(tel.pre_transition_normal_speed),
            contact_error_m=contact_error,
            leave_or_stop_error_m=end_error,
            reached_target=bool(reached),
        )

    def file_run(self) -> RunFigures | None:
        """Keep this run's figures in `last_runs` under the mode it ran in (once; the
        caller files a run when it is `finished`, or when it is cut short by a restart);
        a run whose modulation was switched midway is not filed. The filed figures."""
        if self.filed or self.switched:
            return None
        self.filed = True
        figures = self.figures()
        self.last_runs[self.run_modulated] = figures
        return figures

    def finished(self) -> bool:
        """Nothing left to happen: left the board at x^l, or resting on it at x^s."""
        if self.params.modulation.objective == "leave":
            return self.done
        x = self.arm.site_pose().position
        resting = math.hypot(*(self.arm.jacobian()[:3] @ self.arm.qd)) < RESTING_SPEED
        close = float(np.linalg.norm(x - self.geometry().leave)) < REACHED_TOLERANCE / 2
        return self.telemetry.in_contact and resting and close


def _magnitude(value: float | None) -> float | None:
    return None if value is None else abs(value)


@functools.lru_cache(maxsize=8)
def _known_surface_law(modulation: ModulationParams) -> ModulationParams:
    """After the first touch the board is where the tool is, so the known-surface
    (inelastic) law of Theorem 6 takes over from Proposition 5's speed regulation, which
    would keep sinking the desired point into the board at δ + ν."""
    return dataclasses.replace(modulation, impact="inelastic", nu=THESIS_NU)


def stable_contact(telemetry: ContactTelemetry) -> bool:
    """The stability rule: exactly one impact (the tool touched once and stayed in contact
    until it left at the leaving point, or until the end in stop mode)."""
    return telemetry.impacts == 1
