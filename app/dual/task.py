"""Task ``dual``: two arms reach for one object together (thesis §4.3-4.4, §4.6).

Two iiwa 7 with hands at Chapter 4's offset (`app.sim.scene_builder.two_arms`, the layout the
learned self-collision boundary was trained for). The object — the 60 × 60 × 40 cm box,
the 1.5 m rod, a car part of Table 4.2 — is a mocap body (`app.dual.objects`): it rests
where the user drags its gizmo, or follows a motion (Walk in: carried towards the arms
along a swaying path; Throw: the rod's flight; Hand over: a car part along Table 4.2's
path). Its markers are seen by 240 Hz motion capture with noise, dropout and occlusions;
the velocity comes from that stream, never from the gizmo.

Each 500 Hz step: both arms' measured end-effector motion and the latest marker
measurement, turned into the hands' goals (below), go to
`app.dual.coordination.DualCoordinator` (joint workspace, prediction, τ, γ, the virtual
object coupled to the measured arms, both dual-behaviour DS), which returns each hand's
desired motion; the hands track it (ξ̇^R = ξ̇_d + k_p(ξ_d − ξ)) through one centralized
QP with the self-collision row (`app.sca.two_arm_ik`), position and orientation: each palm
turns from its own (home) direction towards the normal of its reaching point as τ_i grows
(§4.6.2.2: "the reaching orientation for each robot is specified [...] with respect to the
orientation of the hands"), so it meets the surface flat instead of edge- or finger-first.

Hands' goals (`app.dual.objects.hand_goals`): the palm site's goal lies inside the surface
by the site's height above the palm less the open hand's finger rise, so a site on its
goal is an open hand resting on the face, centred on the reaching point. Each goal is
approached along the face normal (`approach_goals`, ours): moved out by the hand's
distance from the normal line, so a hand does not land off its point and stay there.

Grasp (§4.6.1.2, §4.6.2.2): both hands close together once both are within
``grasp_distance`` of their goals ("once the end-effectors are less than 2 cm away from the
feasible reaching points, finger closures of the hands are triggered"; the assessment uses
1 cm for the handover, §4.6.2.2). Measured: closing each hand on its own as it arrived
pushed it off the face, so the two were rarely within 2 cm at once. Then the robots stop
("the robots are stopped if the object is not moving or the fingers are closed",
Fig. 4.10): the arms hold their posture, the hands stay closed, and the operator lets go
of the object, which stays where it was grasped (ours: a mocap body, so its weight in the
hands is not simulated). Moving, walking in, throwing or handing over again releases it.

Why the orientation and the goals matter (measured): with position-only tasks the hands
kept their home orientation (palm down, fingers forward), met the box's side faces with the
palm's edge and the finger row, and stopped 15-20 cm short of the reaching points, the
marker on the face itself; the measured-state coupling (Eq. 4.4.9) then dragged the
virtual object with them. Palms turned to the face and goals at the hand's depth fix it;
with the approach along the normal, 12 of 12 seeded walk-ins grasp (11 of 12 without).

Set-ups: the bases stand as in the experiment chosen (`layout_offset`); the learned
self-collision boundary was trained for Chapter 4's first layout only, so every other
layout (rod, Table 4.2) uses the exact-distance row (source B, `app.sca.rows`).

Deviations: both arms carry the same four-digit Allegro-like hand (the thesis' second
set-up used an Allegro hand and a two-finger Robotiq gripper); its fingers close to a fixed
posture rather than the Allegro's grasp; the scene's trigger is 2 cm for every object.
"""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np

from app.core.parameters import finite_vector
from app.core.task import CameraPreset, Task
from app.dual.attempt import FLIGHT_S, WALK_SETTLE_S, Attempt, GeomRoles
from app.dual.coordination import DualCoordinator, DualParams, measured_motion
from app.dual.objects import (
    OBJECTS,
    SETUPS,
    Flight,
    MarkerCapture,
    MarkerCaptureParams,
    MarkerMeasurement,
    Motion,
    Pose,
    add_dual_objects,
    box_walk,
    front_point,
    hand_goals,
    handover,
    parking_position,
    place_object,
    resting_height,
    rod_throw,
)
from app.sca.learning import BOUNDARY_MISSING, default_collision_source, shipped_boundary
from app.sca.rows import CollisionSource
from app.sca.two_arm_ik import DualArmIK, DualArmIKParams, IKSolver
from app.sim.learned_models import load_catching_ds, load_catching_workspace
from app.sim.scene_builder import DEFAULT_TWO_ARM_OFFSET, PEDESTAL_HEIGHT, ArmPlacement, two_arms
from app.sim.simulation import Simulation
from controllers.joint_workspace import place_workspaces
from controllers.so3 import cross3, norm3

GRASP_DISTANCE = 0.02
"""m: a hand closes within this distance of its reaching point (§4.6.1: success within 2 cm)."""
TRACKING_GAIN = 30.0
"""k_p (1/s) of the hands' tracking of their desired state (ours: as the contact task's)."""
APPROACH_MAX = 0.1
"""m: the largest approach offset (ours: a hand more than 10 cm off its normal line is still
far from the object; see `approach_goals`)."""
ORIENTATION_GAIN = 10.0
"""k_R (1/s) turning a palm normal towards its goal (ours: a 0.1 s time constant, a third
of the position's, so the hand turns while it travels and the position leads)."""
WALK_SPEEDS = (0.25, 1.25, 3.75)
"""m/s: the carrying speeds of §4.6.2.2 (Fig. 4.20)."""
HANDOVER_PARTS = ("bumper", "front_panel", "fender")
REST_DISTANCE = 2.5
"""m in front of the arms' meeting point where a resting object waits (ours: in view,
outside the joint workspace, so the arms stay at their own targets until it comes)."""


HISTORY_COLUMNS = 6
"""The history's row: t, τ₁, τ₂, γ and each hand's distance to its reaching point."""


LEARNED_LAYOUT_SETUPS = ("box", "ball")
"""The set-ups of §4.6.1 run on the project's Chapter 4 layout (`DEFAULT_TWO_ARM_OFFSET`,
the one the learned self-collision boundary was trained for). Note: that offset is the
thesis' [0.25, 1.5, -0.1] m unmirrored, so the second arm stands 0.25 m ahead of the first
where `app.dual.objects.SETUPS` (mirrored, the kinematic assessment) puts it 0.25 m behind."""


def layout_offset(setup: str) -> tuple[float, float, float]:
    """The second base relative to the first in the physics scene for a set-up (m)."""
    if setup not in SETUPS:
        raise ValueError(f"unknown set-up {setup!r}; choose from {sorted(SETUPS)}")
    if setup in LEARNED_LAYOUT_SETUPS:
        return tuple(float(v) for v in DEFAULT_TWO_ARM_OFFSET)
    return SETUPS[setup].base_offset


def layout_bases(setup: str) -> np.ndarray:
    """Both bases (world, m) of the physics scene for a set-up."""
    base = np.array([0.0, 0.0, PEDESTAL_HEIGHT])
    return np.stack([base, base + np.asarray(layout_offset(setup))])


def layout_collision_source(setup: str) -> CollisionSource:
    """The learned row on the layout it was trained for, the exact row (B) on any other."""
    if setup in LEARNED_LAYOUT_SETUPS:
        return default_collision_source()
    return "exact"


def approach_goals(
    goals: np.ndarray, normals: np.ndarray, hands: np.ndarray, assignment: list[int]
) -> np.ndarray:
    """Each goal moved out along its surface's outward normal by its hand's distance from the
    normal line through it (at most APPROACH_MAX): the palm arrives along the normal, inside
    a 45° cone, as a hand laid on a face (ours: a hand that lands off its point stays there,
    held by friction — measured: 3-4 cm off on the box at 0.25 m/s — so it must not land
    until it is in line). The offset vanishes as the hand comes into line."""
    moved = np.array(goals, dtype=float)
    for arm, point in enumerate(assignment):
        error = hands[arm] - goals[point]
        along = float(error @ normals[point])
        off_line = norm3(error - along * normals[point])
        moved[point] += min(off_line, APPROACH_MAX) * normals[point]
    return moved


@dataclasses.dataclass(frozen=True)
class DualSceneParams:
    coordination: DualParams = dataclasses.field(default_factory=DualParams)
    capture: MarkerCaptureParams = dataclasses.field(default_factory=MarkerCaptureParams)
    walk_speed: float = WALK_SPEEDS[0]
    part: str = HANDOVER_PARTS[0]
    source: CollisionSource = "learned"
    solver: IKSolver = "proxsuite"
    grasp_distance: float = GRASP_DISTANCE

    def __post_init__(self) -> None:
        if not (np.isfinite(self.grasp_distance) and 0 < self.grasp_distance <= 0.1):
            raise ValueError(f"grasp distance must lie in (0, 0.1] m, got {self.grasp_distance}")
        if self.part not in HANDOVER_PARTS:
            raise ValueError(f"part must be one of {HANDOVER_PARTS}, got {self.part!r}")
        if not (np.isfinite(self.walk_speed) and self.walk_speed > 0):
            raise ValueError(f"walk speed must be positive, got {self.walk_speed}")


class DualTask(Task):
    name = "dual"
    joint_control = "impedance"  # §4.6.2: FRI joint impedance mode
    title = "Two arms reach for one object together"
    description = (
        "Drag the box, or press Walk in (carried towards the arms), Throw (the rod) or Hand "
        "over (a car part): both arms reach for it together through a virtual object "
        "(Chapter 4). Hold τ at 1 and push one arm: the other follows; at τ = 0 it does not."
    )

    def __init__(self, seed: int = 0, setup: str = "box") -> None:
        layout_offset(setup)  # validates the name
        self.setup_name = setup
        super().__init__(seed)

    def build(self) -> tuple[mujoco.MjSpec, list[ArmPlacement]]:
        spec, placements = two_arms(base_offset=layout_offset(self.setup_name))
        add_dual_objects(spec)
        return spec, placements

    def setup(self) -> None:
        self.boundary = shipped_boundary()
        source = layout_collision_source(self.setup_name)
        self.params = DualSceneParams(source=source)
        self.bases = np.array([p.base_position for p in self.placements], dtype=float)
        self.model_ds, workspace = load_catching_ds(), load_catching_workspace()
        self.workspace = place_workspaces(workspace, self.bases)
        hands = self._hands()
        self.coordinator = DualCoordinator(
            self.model_ds, self.workspace, hands, self.params.coordination
        )
        self.ik = DualArmIK(
            self.sim.model,
            self.sim.arms,
            # No IK telemetry (the Γ of the other sources, the exact clearance: a tenth to a
            # fifth of the step): the scene shows none of it; the assessment turns it on.
            DualArmIKParams(
                source=source, solver=self.params.solver, task_dims=(6, 6), telemetry=False
            ),
            boundary=self.boundary,
        )
        # t, τ₁, τ₂, γ and each hand's gap per step, in an array the plots copy at once.
        self.history = self.telemetry_history(HISTORY_COLUMNS)
        self.captures = 0
        self.roles = GeomRoles.of(self.sim.model, [p.prefix for p in self.placements])
        self.sim.after_step = self._watch
        self.ik_telemetry = None

    def _hands(self) -> np.ndarray:
        return np.array([arm.site_pose().position for arm in self.sim.arms])

    def on_reset(self) -> None:
        self.capture = MarkerCapture(self.params.capture, self.sim.rng)
        self.coordinator.reset(self._hands())
        self.own_palm_normals = np.array([arm.site_pose().rotation[:, 2] for arm in self.sim.arms])
        self.palm_normals: np.ndarray | None = None  # from the latest measurement
        self.grasped = False
        self.grasp_time: float | None = None
        self.object_name = "box"
        self.motion: Motion | None = None
        self.motion_start = 0.0
        self._pose_memo: tuple[Motion, float, Pose] | None = None
        self.landed = False
        for name in OBJECTS:
            place_object(self.sim.model, self.sim.data, name, parking_position(name), np.eye(3))
        rest = front_point(self.bases) + np.array([REST_DISTANCE, 0.0, 0.0])
        self.object_pose = Pose(rest, np.eye(3), np.zeros(3))
        self.closed = [False, False]
        self.gaps = np.full(2, np.nan)
        """Each hand's distance to its reaching point at the latest step (`hand_gaps`)."""
        self.attempt: Attempt | None = None
        """The latest action's attempt at the object, judged once (`app.dual.attempt`)."""
        self.history.clear()

    def set_params(self, params: DualSceneParams) -> None:
        if params.source == "learned" and self.boundary is None:
            raise ValueError(BOUNDARY_MISSING)
        if params.coordination != self.params.coordination:
            self.coordinator.set_params(params.coordination)
        if params.capture != self.params.capture:
            self.capture = MarkerCapture(params.capture, self.sim.rng)
        if params.source != self.ik.params.source:
            self.ik.set_source(params.source)
        if params.solver != self.ik.params.solver:
            self.ik.set_solver(params.solver)
        self.params = params

    # -- the object ------------------------------------------------------------------------
    def _release(self) -> None:
        """The hands open and the arms move again (a new object, motion or drag)."""
        if self.grasped:
            self.coordinator.reset(self._hands(), self.coordinator.own_targets)
        self.grasped, self.grasp_time = False, None
        self.closed = [False, False]
        for arm in self.sim.arms:
            arm.set_hand_closure(0.0)
        self.palm_normals = None

    def start_motion(
        self, name: str, motion: Motion, thrown: bool, time_limit: float | None = None,
        action: str = "trial",
    ) -> None:  # fmt: skip
        """Send object ``name`` along ``motion`` from now (the assessments' entry point);
        its attempt ends undecided ``time_limit`` s from now (None: never)."""
        if name not in OBJECTS:
            raise ValueError(f"unknown dual object {name!r}; choose from {sorted(OBJECTS)}")
        self._switch_object(name, motion, thrown)
        self._attempt(action, time_limit, isinstance(motion, Flight))

    def _attempt(self, action: str, time_limit: float | None, flying: bool = False) -> None:
        self.attempt = Attempt(
            action, self.object_name, self.sim.time, self.params.grasp_distance,
            time_limit, flying,
        )  # fmt: skip

    def _switch_object(self, name: str, motion: Motion | None, thrown: bool) -> None:
        self._release()
        if name != self.object_name:
            place_object(
                self.sim.model, self.sim.data, self.object_name,
                parking_position(self.object_name), np.eye(3),
            )  # fmt: skip
            self.object_name = name
        kind = "thrown" if thrown else "carried"
        if kind != self.params.coordination.motion:
            coordination = dataclasses.replace(self.params.coordination, motion=kind)
            self.set_params(dataclasses.replace(self.params, coordination=coordination))
        else:
            self.coordinator.set_params(self.params.coordination)  # a new track
        self.motion, self.motion_start = motion, self.sim.time
        self.landed = False

    def move_object(self, position: np.ndarray, rotation: np.ndarray) -> None:
        """The user's gizmo: the box rests where it is dragged (the arms see it move)."""
        position = finite_vector(position, 3, "object position")
        if self.motion is not None or self.object_name != "box":
            self._switch_object("box", None, thrown=False)
        self._release()
        self.object_pose = Pose(position, np.asarray(rotation, dtype=float), np.zeros(3))
        self._attempt("drag", None)

    def walk_in(self) -> None:
        """Button and script action: the box carried towards the arms (§4.6.1.2)."""
        motion = box_walk(self.sim.rng, self.bases, self.params.walk_speed)
        self.start_motion("box", motion, False, motion.duration + WALK_SETTLE_S, "walk-in")

    def throw_rod(self) -> None:
        """Button and script action: the rod thrown from 2.5 m (§4.6.1.3)."""
        self.start_motion("rod", rod_throw(self.sim.rng, self.bases), True, FLIGHT_S, "rod throw")

    def hand_over(self) -> None:
        """Button and script action: the chosen car part handed over (Table 4.2)."""
        part = self.params.part
        motion = handover(self.sim.rng, part, self.bases)
        self.start_motion(part, motion, False, motion.duration + WALK_SETTLE_S, "handover")

    def script_actions(self) -> dict:
        return {
            **super().script_actions(),
            "walk_in": self.walk_in,
            "throw": self.throw_rod,
            "hand_over": self.hand_over,
        }

    def default_script(self) -> list[dict[str, object]]:
        return [{"t": 0.3, "action": "walk_in"}]  # (ours) the box walks in at once

    def current_pose(self) -> Pose:
        if self.motion is None:
            return self.object_pose
        t = self.sim.time - self.motion_start
        # The pose after a period's physics (`_watch`) is the next control step's: computed
        # once (ours: the motion is a function of time alone).
        memo = self._pose_memo
        if memo is not None and memo[0] is self.motion and memo[1] == t:
            return memo[2]
        pose = self.motion.pose(t)
        self._pose_memo = (self.motion, t, pose)
        return pose

    def _land(self, pose: Pose) -> Pose:
        """A flying object that reaches the floor stops there, at rest (ours: the mocap
        object has no physics of its own; without this the rod fell for ever). Its
        motion ends; the object then rests like a dragged one."""
        if not isinstance(self.motion, Flight):
            return pose
        height = resting_height(self.object_name)
        if pose.position[2] > height:
            return pose
        position = np.array([pose.position[0], pose.position[1], height])
        self.object_pose = Pose(position, pose.rotation, np.zeros(3))
        self.motion, self.landed = None, True
        return self.object_pose

    def _watch(self, sim: Simulation) -> None:
        """After each control period: the attempt's measurements, and its end."""
        attempt = self.attempt
        if attempt is None or attempt.verdict is not None or not self.history:
            return
        gaps = self.gaps
        clearance = self.ik_telemetry.clearance_exact if self.ik_telemetry else np.nan
        attempt.add_step(gaps, clearance, self.roles.contacts(sim.data))
        first = self.coordinator.telemetry.first_intercept_time
        if first is not None and attempt.first_intercept_time is None:
            attempt.first_intercept_time = first
        pose = self.current_pose()
        attempt.check_end(
            sim.time, self.grasped, pose.position, pose.velocity, self.bases, self.landed, gaps
        )

    # -- control ---------------------------------------------------------------------------
    def control(self, sim: Simulation) -> None:
        t, dt = sim.time, sim.control_dt
        pose = self._land(self.current_pose())
        obj = OBJECTS[self.object_name]
        place_object(sim.model, sim.data, self.object_name, pose.position, pose.rotation)
        markers = obj.points(pose.position, pose.rotation)
        goals = obj.hand_points(pose.position, pose.rotation, markers)
        if self.grasped:  # the robots stop once the fingers are closed (Fig. 4.10)
            for index in range(2):
                self.command_joint_velocities(index, np.zeros(7))
            self._record(t, goals)
            return
        measurement = self.capture.observe(t, markers)
        # Each site's Jacobian once a step: the measured motion and the IK read the same.
        jacobians = [arm.jacobian() for arm in sim.arms]
        arms = [measured_motion(arm, J) for arm, J in zip(sim.arms, jacobians, strict=True)]
        hands = np.array([a.position for a in arms])
        if measurement is not None:
            seen = hand_goals(obj, measurement.markers)
            self.palm_normals = seen.palm_normals
            points = approach_goals(seen.points, -seen.palm_normals, hands,
                                    self._assignment())  # fmt: skip
            measurement = MarkerMeasurement(measurement.time, points)
        commands = self.coordinator.step(t, dt, arms, measurement)
        turns = self._palm_turns()
        twists = [
            np.concatenate([c.velocity + TRACKING_GAIN * (c.position - a.position), turn])
            for c, a, turn in zip(commands, arms, turns, strict=True)
        ]
        step = self.ik.solve(sim.data, twists, jacobians)
        for index in range(2):
            self.command_joint_velocities(index, step.qdot[7 * index : 7 * index + 7])
        self.ik_telemetry = step.telemetry
        gaps = self._record(t, goals, hands)
        if float(gaps.max()) < self.params.grasp_distance:  # both end-effectors (§4.6.1.2)
            for arm in sim.arms:
                arm.set_hand_closure(1.0)
            self.closed = [True, True]
            self.grasped, self.grasp_time = True, t
            self.object_pose = Pose(pose.position, pose.rotation, np.zeros(3))
            self.motion = None  # the operator lets go: the object stays where it was grasped

    def _assignment(self) -> list[int]:
        intercept = self.coordinator.telemetry.intercept
        return list(intercept.assignment) if intercept is not None else [0, 1]

    def _palm_turns(self) -> list[np.ndarray]:
        """Each palm's angular velocity goal: its normal turned towards the mix of its own
        direction and its reaching point's, weighted by τ_i (the dual behaviour, Eq. 4.4.1,
        for the orientation); no roll about the normal."""
        taus = self.coordinator.telemetry.taus
        order = self._assignment()
        turns = []
        site_xmat = self.sim.data.site_xmat
        # The goal mixed in floats (ours, issue 25): numpy's products, sums and quotients one
        # by one in the same order (the same bits; the norm by numpy's dot, as `norm3`).
        for index, arm in enumerate(self.sim.arms):
            normal = site_xmat[arm.tool_site, 2::3]  # the palm normal: the rotation's z column
            goal = self.own_palm_normals[index]
            if self.palm_normals is not None:
                tau, towards = taus[index], self.palm_normals[order[index]]
                g0, g1, g2 = goal.tolist()
                t0, t1, t2 = towards.tolist()
                keep = 1 - tau
                mixed = np.array([keep * g0 + tau * t0, keep * g1 + tau * t1, keep * g2 + tau * t2])
                norm = norm3(mixed)
                goal = mixed / norm if norm > 1e-6 else towards
            turns.append(ORIENTATION_GAIN * cross3(normal, goal))
        return turns

    def _record(self, t: float, goals: np.ndarray, hands: np.ndarray | None = None) -> np.ndarray:
        tel = self.coordinator.telemetry
        gaps = self.hand_gaps(goals, hands)
        self.history.append((t, *tel.taus, tel.gamma, *gaps))
        self.gaps = gaps
        return gaps

    def hand_gaps(self, goals: np.ndarray, hands: np.ndarray | None = None) -> np.ndarray:
        """Each palm site's distance to its true goal (the assignment in force); ``hands``:
        the sites' positions if already read this step."""
        hands = (self._hands() if hands is None else hands).tolist()
        goals = goals.tolist()
        # np.linalg.norm(hands - goals[order], axis=1) in floats: its squares summed in the
        # same order (the same bits), without numpy's dispatch on two rows (ours, issue 25).
        gaps = []
        for hand, point in zip(hands, self._assignment(), strict=True):
            d0, d1, d2 = (h - g for h, g in zip(hand, goals[point], strict=True))
            gaps.append(math.sqrt(d0 * d0 + d1 * d1 + d2 * d2))
        return np.array(gaps)

    def view_centre(self) -> np.ndarray:
        # (ours) between the arms and the incoming object
        return front_point(self.bases) + np.array([0.6, 0.0, 0.0])

    view_distance = 3.2  # m (ours: both arms and the walk-in path in view)

    def scene_camera_presets(self) -> dict[str, CameraPreset]:
        centre = self.view_centre()  # behind the arms, looking at the object coming in
        return {"Behind": CameraPreset(tuple(centre + [-2.8, 0.0, 1.4]), tuple(centre))}
