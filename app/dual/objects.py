"""The objects two arms reach for together (thesis §4.6, Table 4.2, Figs 4.12, 4.20), their
motions, and the motion-capture stream of their markers.

Frames. The thesis' robots face -x; this project's face +x (`app.sim.learned_models`'s
workspace: in front is x > 0). Thesis positions and base offsets are mapped by mirroring x,
``thesis_to_project`` (y and z kept), relative to the first arm's base as Table 4.2 states.

Objects (every one a mocap body, moved along its path by the scene, with one marker per
reaching point; the thesis tracked the feasible reaching points with OptiTrack at 240 Hz):

- box 60 × 60 × 40 cm (§4.6.1), reaching points in the middle of its two side faces (the
  "two points on the edges of the box"), the palms pressed on those faces from outside;
- rod 150 cm long, 1 cm thick (§4.6.1.3), reaching points 55 cm either side of its middle
  (ours: one hand in front of each base, 1.26 m apart), the palms facing the incoming rod;
- bumper 2.2 kg, front panel 2.9 kg, fender 2.4 kg (Table 4.2) as boxes of our sizes (the
  thesis shows them only in Fig. 4.15), reaching points at their two ends, the palms
  pressed on the end faces from outside as on the box (ours: measured, palms on the face
  turned to the arms put the elbows into the part, which the arms then pushed);
- ball Ø 1.2 m (Fig. 4.12), reaching points on its two sides facing the arms; it does not
  collide (that study assumed the end-effectors perfectly tracked).

Hands and reaching points. A marker sits on the object's surface; the hand's point (the
palm site, `app.sim.robot_models.PALM_SITE_HEIGHT` above the palm: the centre of a small ball
held on it) lies inside an object whose surface the open hand touches, by that height less
the rise of the open hand's slightly curled fingers above the palm (`open_hand_rise`,
measured on the hand's model: the fingertips touch a flat face first). Each reaching
point therefore has an approach direction (the outward normal n of the surface it lies
on: "the reaching orientation for each robot is specified [...] with respect to the
orientation of the hands", §4.6.2.2) and the hand's goal is the marker moved in along -n
by the object's ``site_depth``, with the palm normal along -n (`hand_goals`): a site at its
goal means the open hand resting on the surface with the palm centred on the point. The
object's frame comes from the measured markers (their line is the object's y axis for every
object here; the vertical completes it), so no more is measured than the markers.

Motions: a person carrying an object walks a straight path at a given speed with the sway
of human gait (lateral at the stride frequency, vertical at the step frequency, and a slow
random drift), then stands; thrown objects fly ballistically; Fig. 4.12's ball and
Fig. 4.20's box move on straight lines at constant velocity.

Motion capture (`MarkerCapture`): 240 Hz ticks and i.i.d. dropout from `app.sim.perception`,
uniform noise of ±noise per axis on each marker, and occlusions: bursts in which the whole
object is unmeasured (a pose needs all its markers, §4.6.2.2), lasting ``gap_s`` on average
and covering ``unmeasured_share`` of the time (a two-state Markov chain).
"""

from __future__ import annotations

import bisect
import dataclasses
import functools
import math
from collections.abc import Sequence
from typing import NamedTuple, Protocol

import mujoco
import numpy as np

from app.sim.perception import MotionCapture, MotionCaptureParams
from app.sim.robot import hand_joint_targets
from app.sim.robot_models import PALM_SITE_HEIGHT, PALM_SURFACE, hand_mjcf
from app.sim.scene_builder import PEDESTAL_HEIGHT
from controllers.so3 import cross3, norm3, yaw_matrix
from controllers.trajectory_prediction import GRAVITY, ballistic_throw

MIRROR_X = np.array([-1.0, 1.0, 1.0])
_UP_LIST = (0.0, 0.0, 1.0)


def open_hand_rise() -> float:
    """m: how far the open hand rises above its palm surface: the highest point of its
    fingers at `app.sim.robot.hand_joint_targets` (0), measured on the hand's own model
    (`app.sim.robot_models.hand_mjcf`, palm surface at z = PALM_SURFACE, normal +z)."""
    model = mujoco.MjModel.from_xml_string(hand_mjcf())
    data = mujoco.MjData(model)
    targets = hand_joint_targets(0.0)
    for joint in range(model.njnt):  # finger i's proximal, distal: as the targets
        data.qpos[model.jnt_qposadr[joint]] = targets[joint]
    mujoco.mj_kinematics(model, data)
    top = -np.inf
    for g in range(model.ngeom):
        if model.geom_bodyid[g] == model.body("palm").id:
            continue
        radius, centre = model.geom_size[g][0], data.geom_xpos[g]
        if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_CAPSULE:
            axis = data.geom_xmat[g].reshape(3, 3)[:, 2] * model.geom_size[g][1]
            top = max(top, centre[2] + abs(axis[2]) + radius)
        else:
            top = max(top, centre[2] + radius)
    return float(top - PALM_SURFACE)


PALM_SITE_DEPTH = PALM_SITE_HEIGHT - open_hand_rise()
"""m: an open hand resting on a flat surface has its palm site this far inside it."""
_SIDE_OUT = ((0.0, -1.0, 0.0), (0.0, 1.0, 0.0))  # the two side faces' outward normals
_NEAR_OUT = (-1.0, 0.0, 0.0)  # the face turned to the arms (objects come from +x)


def thesis_to_project(vector: Sequence[float]) -> np.ndarray:
    """A thesis position or offset (robots facing -x) in this project's frame (facing +x)."""
    return np.asarray(vector, dtype=float) * MIRROR_X


@dataclasses.dataclass(frozen=True)
class DualObject:
    name: str
    label: str
    geom: str  # "box", "cylinder" (axis along local y) or "sphere"
    size: tuple[float, ...]  # MuJoCo half-sizes (m)
    mass: float  # kg
    reaching_points: tuple[tuple[float, float, float], ...]  # local (m), one per arm
    approach: tuple[tuple[float, float, float], ...]  # local outward unit normal at each point
    site_depth: float  # m from a reaching point in to the palm site when the palm touches
    rgba: tuple[float, float, float, float]
    collides: bool = True

    @property
    def body(self) -> str:
        return f"dual_{self.name}"

    @functools.cached_property
    def _local_points(self) -> np.ndarray:
        return np.asarray(self.reaching_points, dtype=float)

    @functools.cached_property
    def _local_normals(self) -> np.ndarray:
        return np.asarray(self.approach, dtype=float)

    def points(self, position: np.ndarray, rotation: np.ndarray) -> np.ndarray:
        """World reaching points (markers) at a pose: (N, 3)."""
        return np.asarray(position) + self._local_points @ np.asarray(rotation).T

    def hand_points(
        self, position: np.ndarray, rotation: np.ndarray, points: np.ndarray | None = None
    ) -> np.ndarray:
        """World goals of the palm sites at a pose (the true ones, for scoring): (N, 3);
        ``points``: the pose's `points` if already computed."""
        normals = self._local_normals @ np.asarray(rotation).T
        points = self.points(position, rotation) if points is None else points
        return points - self.site_depth * normals


OBJECTS: dict[str, DualObject] = {
    o.name: o
    for o in (
        # mass (ours): a cardboard box with some content; the thesis gives none.
        DualObject("box", "box 60 × 60 × 40 cm", "box", (0.3, 0.3, 0.2), 2.0,
                   ((0.0, -0.3, 0.0), (0.0, 0.3, 0.0)), _SIDE_OUT, PALM_SITE_DEPTH,
                   (0.75, 0.6, 0.4, 1.0)),
        # mass (ours): a 1.5 m aluminium tube of 1 cm, about 0.15 kg. The palm site on the
        # rod's axis leaves the palm 2.5 cm from its surface, inside the closing fingers.
        DualObject("rod", "rod 150 × 1 cm", "cylinder", (0.005, 0.75), 0.15,
                   ((0.0, -0.55, 0.0), (0.0, 0.55, 0.0)), (_NEAR_OUT, _NEAR_OUT), 0.0,
                   (0.85, 0.2, 0.2, 1.0)),
        DualObject("bumper", "bumper (2.2 kg, plastic)", "box", (0.12, 0.7, 0.15), 2.2,
                   ((0.0, -0.7, 0.0), (0.0, 0.7, 0.0)), _SIDE_OUT, PALM_SITE_DEPTH,
                   (0.2, 0.2, 0.22, 1.0)),
        DualObject("front_panel", "front panel (2.9 kg, metal)", "box", (0.03, 0.55, 0.3), 2.9,
                   ((0.0, -0.55, 0.0), (0.0, 0.55, 0.0)), _SIDE_OUT, PALM_SITE_DEPTH,
                   (0.7, 0.72, 0.75, 1.0)),
        DualObject("fender", "fender (2.4 kg, metal)", "box", (0.1, 0.5, 0.25), 2.4,
                   ((0.0, -0.5, 0.0), (0.0, 0.5, 0.0)), _SIDE_OUT, PALM_SITE_DEPTH,
                   (0.55, 0.6, 0.68, 1.0)),
        # mass (ours): a light inflatable ball; it never touches anything.
        DualObject("ball", "ball Ø 1.2 m", "sphere", (0.6,), 0.5,
                   ((0.0, -0.6, 0.0), (0.0, 0.6, 0.0)), _SIDE_OUT, 0.0,
                   (0.3, 0.55, 0.9, 0.35), False),
    )
}  # fmt: skip

PARKING = (-1.5, -2.5, 0.0)
"""Where objects wait, out of the arms' way (world, m): one row along +y, on the floor."""


def resting_height(name: str) -> float:
    """Height (m) of an object's centre when it lies on the floor, level."""
    obj = OBJECTS[name]
    return obj.size[0] if obj.geom == "cylinder" else obj.size[-1]  # the rod lies along y


def parking_position(name: str) -> np.ndarray:
    index = list(OBJECTS).index(name)
    return np.asarray(PARKING) + np.array([0.0, 1.5 * index, resting_height(name)])


def add_dual_objects(spec: mujoco.MjSpec, names: Sequence[str] | None = None) -> None:
    """Every object (or ``names``) as a mocap body, parked; a site per reaching point."""
    for name in names if names is not None else OBJECTS:
        if name not in OBJECTS:
            raise ValueError(f"unknown dual object {name!r}; choose from {sorted(OBJECTS)}")
        obj = OBJECTS[name]
        body = spec.worldbody.add_body(
            name=obj.body, pos=parking_position(name).tolist(), mocap=True
        )
        # A cylinder's axis is its local z; ours lies along y (spanning the two arms).
        quat = (
            [math.sqrt(0.5), math.sqrt(0.5), 0.0, 0.0] if obj.geom == "cylinder" else [1, 0, 0, 0]
        )
        body.add_geom(
            name=obj.body,
            type=getattr(mujoco.mjtGeom, f"mjGEOM_{obj.geom.upper()}"),
            size=list(obj.size) + [0.0] * (3 - len(obj.size)),
            quat=quat,
            mass=obj.mass,
            rgba=list(obj.rgba),
            friction=[1.0, 0.02, 0.002],
            contype=1 if obj.collides else 0,
            conaffinity=3 if obj.collides else 0,
        )
        for i, point in enumerate(obj.reaching_points):
            body.add_site(
                name=f"{obj.body}_reach{i}",
                pos=list(point),
                size=[0.015, 0.0, 0.0],
                rgba=[0.1, 0.8, 0.3, 1.0],
            )


def place_object(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    name: str,
    position: np.ndarray,
    rotation: np.ndarray,
) -> None:
    """Move an object's mocap body to a pose (call before the physics step)."""
    body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, OBJECTS[name].body)
    mocap = model.body_mocapid[body]
    data.mocap_pos[mocap] = position
    mujoco.mju_mat2Quat(data.mocap_quat[mocap], np.asarray(rotation, dtype=float).ravel())


class HandGoals(NamedTuple):
    """Where the palm sites go and which way the palms face (world; one row per point)."""

    points: np.ndarray  # (N, 3)
    palm_normals: np.ndarray  # (N, 3) unit: the palm normal, into the object


def marker_frame(markers: np.ndarray) -> np.ndarray:
    """The object's rotation estimated from its two markers: y along the marker line, z the
    vertical made orthogonal to it, x = y × z (the objects here turn about z only)."""
    markers = np.asarray(markers, dtype=float)
    y = markers[-1] - markers[0]
    y /= max(norm3(y), 1e-12)
    z = np.array([0.0, 0.0, 1.0]) - y[2] * y
    z /= max(norm3(z), 1e-12)
    return np.column_stack([cross3(y, z), y, z])


def hand_goals(obj: DualObject, markers: np.ndarray) -> HandGoals:
    """The hands' goals from measured markers: each marker moved in against its approach
    normal by the site depth, the palm facing into the object (module docstring)."""
    normals = obj._local_normals @ marker_frame(markers).T
    return HandGoals(np.asarray(markers, dtype=float) - obj.site_depth * normals, -normals)


# -- set-ups ---------------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class Setup:
    """The second arm's base relative to the first, for one experiment (project frame)."""

    name: str
    base_offset: tuple[float, float, float]
    source: str


def _setup(name: str, thesis_offset: Sequence[float], source: str) -> Setup:
    return Setup(name, tuple(float(v) for v in thesis_to_project(thesis_offset)), source)


SETUPS: dict[str, Setup] = {
    s.name: s
    for s in (
        _setup("box", (0.25, 1.5, -0.1), "§4.6.1"),
        _setup("ball", (0.25, 1.5, -0.1), "§4.6.1 (Fig. 4.12)"),
        _setup("rod", (0.25, 1.26, -0.1), "§4.6.1.3"),
        _setup("bumper", (0.2, -1.4, 0.1), "Table 4.2"),
        _setup("front_panel", (0.2, -1.4, 0.1), "Table 4.2"),
        _setup("fender", (0.0, -1.3, 0.1), "Table 4.2"),
        _setup("fig_4_20", (0.2, -1.4, 0.1), "§4.6.2.2: the second set-up, a bumper-sized box"),
    )
}


def setup_bases(setup: str) -> np.ndarray:
    """The two arms' base positions (2, 3) of a thesis set-up: arm 0 on its pedestal at the
    origin, arm 1 at the set-up's offset from it."""
    base = np.array([0.0, 0.0, PEDESTAL_HEIGHT])
    return np.stack([base, base + SETUPS[setup].base_offset])


# -- motions ---------------------------------------------------------------------------------
class Pose(NamedTuple):
    position: np.ndarray
    rotation: np.ndarray
    velocity: np.ndarray


class Motion(Protocol):
    def pose(self, t: float) -> Pose: ...


@dataclasses.dataclass(frozen=True)
class Sway:
    """The sway of a carrying person's hands (ours, typical of human gait: the body's centre
    of mass sways about ±3 cm sideways at the stride frequency (~0.9 Hz) and bobs about ±1.5 cm
    at the step frequency (twice that), plus a slow drift of a few cm)."""

    lateral: float = 0.03  # m
    vertical: float = 0.015  # m
    stride_hz: float = 0.9
    drift: float = 0.03  # m, amplitude of the slow random drift
    drift_hz: float = 0.25


@dataclasses.dataclass(frozen=True)
class Walk:
    """A person carrying an object along waypoints at a constant speed, then standing."""

    waypoints: np.ndarray  # (W, 3)
    speed: float  # m/s
    yaw: float  # rad, the object's orientation about z (constant)
    sway: Sway
    phases: np.ndarray  # (5,) random phases of the sway and drift terms

    def __post_init__(self) -> None:
        w = np.asarray(self.waypoints, dtype=float)
        if w.ndim != 2 or w.shape[1] != 3 or len(w) < 2 or not np.all(np.isfinite(w)):
            raise ValueError("a walk needs at least two finite 3-D waypoints")
        if not (math.isfinite(self.speed) and self.speed > 0):
            raise ValueError(f"walking speed must be positive, got {self.speed}")

    @functools.cached_property
    def lengths(self) -> np.ndarray:
        return np.linalg.norm(np.diff(self.waypoints, axis=0), axis=1)

    @functools.cached_property
    def duration(self) -> float:
        """Time until the person stands at the last waypoint (s)."""
        return float(self.lengths.sum() / self.speed)

    @functools.cached_property
    def _segments(self) -> tuple[float, list[float], list[float], np.ndarray]:
        """What every `pose` reads: the path's length, each leg's end and start along it
        (m) and each leg's unit direction (a row each)."""
        ends = np.cumsum(self.lengths)
        directions = np.diff(self.waypoints, axis=0) / self.lengths[:, None]
        starts = ends - self.lengths
        return float(self.lengths.sum()), ends.tolist(), starts.tolist(), directions

    @functools.cached_property
    def _side(self) -> np.ndarray:
        """The horizontal unit vector across the walk (the lateral sway's direction)."""
        heading = self.waypoints[-1] - self.waypoints[0]
        side = np.array([-heading[1], heading[0], 0.0])
        side /= max(np.linalg.norm(side), 1e-12)
        return side

    def _line(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        total, ends, starts, directions = self._segments
        s = min(max(t, 0.0) * self.speed, total)
        k = min(bisect.bisect_left(ends, s), len(ends) - 1)  # np.searchsorted's "left"
        direction = directions[k]
        moving = 0.0 <= t < self.duration
        return self.waypoints[k] + (s - starts[k]) * direction, direction * self.speed * moving

    def pose(self, t: float) -> Pose:
        centre, velocity = self._line(t)
        sw, p = self.sway, self.phases.tolist()
        w_stride, w_drift = 2 * math.pi * sw.stride_hz, 2 * math.pi * sw.drift_hz
        walking = 1.0 if t < self.duration else 0.3  # standing, the hands still sway a little
        # The sway along the side and up directions, written per coordinate (3-vectors: a
        # dozen numpy calls less a step, the same products and sums in the same order).
        lateral = sw.lateral * math.sin(w_stride * t + p[0])
        vertical = sw.vertical * math.sin(2 * w_stride * t + p[1])
        drift_side, drift_up = math.sin(w_drift * t + p[2]), math.sin(w_drift * t + p[3])
        lateral_rate = sw.lateral * w_stride * math.cos(w_stride * t + p[0])
        vertical_rate = sw.vertical * 2 * w_stride * math.cos(2 * w_stride * t + p[1])
        drift_gain = sw.drift * w_drift
        rate_side, rate_up = math.cos(w_drift * t + p[2]), math.cos(w_drift * t + p[3])
        offset, offset_rate = [], []
        for side, up in zip(self._side.tolist(), _UP_LIST, strict=True):
            offset.append(walking * (lateral * side + vertical * up)
                          + sw.drift * (drift_side * side + drift_up * up))  # fmt: skip
            offset_rate.append(walking * (lateral_rate * side + vertical_rate * up)
                               + drift_gain * (rate_side * side + rate_up * up))  # fmt: skip
        return Pose(centre + offset, yaw_matrix(self.yaw + 0.03 * math.sin(w_drift * t + p[4])),
                    velocity + offset_rate)  # fmt: skip


@dataclasses.dataclass(frozen=True)
class Flight:
    """Constant velocity (``gravity`` zero) or ballistic motion with a constant spin about z."""

    start: np.ndarray
    velocity: np.ndarray
    yaw: float = 0.0
    spin: float = 0.0  # rad/s
    gravity: np.ndarray = dataclasses.field(default_factory=lambda: GRAVITY.copy())

    def pose(self, t: float) -> Pose:
        tau = max(t, 0.0)
        position = self.start + self.velocity * tau + 0.5 * self.gravity * tau * tau
        return Pose(
            position, yaw_matrix(self.yaw + self.spin * tau), self.velocity + self.gravity * tau
        )


def _random_sway_phases(rng: np.random.Generator) -> np.ndarray:
    return rng.uniform(0.0, 2 * math.pi, 5)


def front_point(bases: np.ndarray) -> np.ndarray:
    """Where two arms meet an object together (ours): 55 cm in front of the midpoint of the
    bases, 35 cm above them (inside both workspaces for every set-up above)."""
    return np.asarray(bases, dtype=float).mean(axis=0) + np.array([0.55, 0.0, 0.35])


def box_walk(rng: np.random.Generator, bases: np.ndarray, speed: float) -> Walk:
    """§4.6.1.2: the box carried towards the arms from 3.5 ± 0.1 m in front of them (the
    distance of Fig. 4.20) to where they meet it, at 0.25 / 1.25 / 3.75 m/s."""
    stop = front_point(bases) + rng.uniform(-0.05, 0.05, 3)
    start = stop + np.array([3.5 - 0.55, 0.0, 0.0]) + rng.uniform(-0.1, 0.1, 3) * [1, 1, 0.5]
    return Walk(np.stack([start, stop]), speed, rng.uniform(-0.1, 0.1), Sway(),
                _random_sway_phases(rng))  # fmt: skip


ROD_FLIGHT_S = 0.56  # §4.6.1.3
ROD_DISTANCE_M = 2.5  # §4.6.1.3


def rod_throw(rng: np.random.Generator, bases: np.ndarray) -> Flight:
    """§4.6.1.3: a rod thrown from 2.5 m, flying about 0.56 s, spinning a little (ours:
    ±1 rad/s about z; the thesis says it sometimes rotates rapidly)."""
    target = front_point(bases) + rng.uniform(-0.05, 0.05, 3)
    start = target + np.array([ROD_DISTANCE_M, 0.0, -0.2]) + rng.uniform(-0.1, 0.1, 3)
    throw = ballistic_throw(start, target, ROD_FLIGHT_S * rng.uniform(0.95, 1.05))
    return Flight(throw.position, throw.velocity, rng.uniform(-0.1, 0.1), rng.uniform(-1.0, 1.0))


class HandoverRow(NamedTuple):
    """One column of Table 4.2 (thesis frame; ± are the table's spreads)."""

    initial: tuple[tuple[float, float, float], tuple[float, float, float]]  # mean, spread
    first_point: tuple[tuple[float, float, float], tuple[float, float, float]]
    duration_s: tuple[float, float]
    success_rate: float


TABLE_4_2: dict[str, HandoverRow] = {
    "bumper": HandoverRow(((-3.6, -0.9, 0.6), (0.2, 0.4, 0.2)),
                          ((-2.4, -1.0, 0.7), (0.3, 0.2, 0.1)), (3.4, 1.6), 0.85),
    "front_panel": HandoverRow(((-4.1, -0.9, 0.4), (0.3, 0.2, 0.2)),
                               ((-2.7, -0.8, 0.6), (0.4, 0.3, 0.1)), (3.2, 1.3), 0.85),
    "fender": HandoverRow(((-3.8, -0.7, 0.6), (0.5, 0.3, 0.1)),
                          ((-2.7, -0.7, 0.7), (0.4, 0.2, 0.1)), (2.3, 1.2), 0.90),
}  # fmt: skip


def handover(rng: np.random.Generator, part: str, bases: np.ndarray) -> Walk:
    """Table 4.2: from a random initial position through a random first point to where the
    arms meet the part, the last leg lasting the table's duration (mean ± sd, at least 1 s);
    positions drawn uniformly within the table's ± around its means."""
    if part not in TABLE_4_2:
        raise ValueError(f"no handover row for {part!r}; choose from {sorted(TABLE_4_2)}")
    row = TABLE_4_2[part]
    base = np.asarray(bases, dtype=float)[0]

    def draw(mean_spread) -> np.ndarray:
        mean, spread = (np.asarray(v) for v in mean_spread)
        return base + thesis_to_project(mean + rng.uniform(-1.0, 1.0, 3) * spread)

    initial, first = draw(row.initial), draw(row.first_point)
    stop = front_point(bases) + rng.uniform(-0.05, 0.05, 3)
    duration = max(1.0, rng.normal(*row.duration_s))
    speed = float(np.linalg.norm(stop - first)) / duration
    return Walk(np.stack([initial, first, stop]), speed, rng.uniform(-0.15, 0.15), Sway(),
                _random_sway_phases(rng))  # fmt: skip


BALL_SPEEDS = {"fast": 8.94, "slow": 1.63}  # m/s, Fig. 4.12 (± 0.173)
BALL_START = (-3.5, -1.0, 0.0)  # m, Fig. 4.12 (± 0.1), thesis frame, first arm's base


def ball_throw(rng: np.random.Generator, bases: np.ndarray, speed_class: str) -> Flight:
    """Fig. 4.12: a Ø 1.2 m ball on a straight line at 8.94 or 1.63 ± 0.173 m/s from
    [-3.5, -1.0, 0] ± 0.1 m, aimed through the arms' joint workspace (the thesis keeps only
    such runs), without gravity (a simulated ball that keeps its speed)."""
    if speed_class not in BALL_SPEEDS:
        raise ValueError(f"speed class must be one of {sorted(BALL_SPEEDS)}")
    base = np.asarray(bases, dtype=float)[0]
    start = base + thesis_to_project(np.asarray(BALL_START) + rng.uniform(-0.1, 0.1, 3))
    aim = front_point(bases) + rng.uniform(-0.05, 0.05, 3)
    speed = BALL_SPEEDS[speed_class] + rng.uniform(-0.173, 0.173)
    direction = (aim - start) / np.linalg.norm(aim - start)
    return Flight(start, speed * direction, gravity=np.zeros(3))


FIG_4_20_START = (-3.5, -0.45, 0.8)  # m, ± 0.1 (also in Fig. 4.19's study: ± 0.05)
FIG_4_20_SPEEDS = (0.25, 1.25, 3.75)  # m/s
FIG_4_20_NOISE = (0.05, 0.005, 0.0005)  # m


def fig_4_20_box(rng: np.random.Generator, bases: np.ndarray, speed: float) -> Flight:
    """Fig. 4.20: the bumper-sized box on a straight line at a constant speed from
    [-3.5, -0.45, 0.8] ± 0.1 m towards the arms' meeting point."""
    base = np.asarray(bases, dtype=float)[0]
    start = base + thesis_to_project(np.asarray(FIG_4_20_START) + rng.uniform(-0.1, 0.1, 3))
    aim = front_point(bases)
    direction = (aim - start) / np.linalg.norm(aim - start)
    return Flight(start, speed * direction, gravity=np.zeros(3))


# -- motion capture ----------------------------------------------------------------------------
class MarkerMeasurement(NamedTuple):
    time: float
    markers: np.ndarray  # (N, 3)


@dataclasses.dataclass(frozen=True)
class MarkerCaptureParams:
    """The stream's rate, noise and i.i.d. dropout (`MotionCaptureParams`) and occlusions."""

    capture: MotionCaptureParams = dataclasses.field(default_factory=MotionCaptureParams)
    unmeasured_share: float = 0.0  # long-run share of time in occlusion (Figs 4.12, 4.20)
    gap_s: float = 0.1  # mean occlusion length (s) (ours: an arm or the operator passing)

    def __post_init__(self) -> None:
        if not 0.0 <= self.unmeasured_share < 1.0:
            raise ValueError(f"unmeasured share must be in [0, 1), got {self.unmeasured_share}")
        if not (math.isfinite(self.gap_s) and self.gap_s > 0):
            raise ValueError(f"gap_s must be positive, got {self.gap_s}")


class MarkerCapture:
    """240 Hz measurements of an object's markers, each lost to dropout or occlusion."""

    def __init__(self, params: MarkerCaptureParams, rng: np.random.Generator) -> None:
        self.params = params
        self.rng = rng
        # The tick clock of app.sim.perception (noise and dropout are drawn here, per marker set).
        self._clock = MotionCapture(
            dataclasses.replace(params.capture, noise_m=0.0, dropout=0.0), rng
        )
        ticks_per_gap = max(1.0, params.gap_s * params.capture.rate_hz)
        share = params.unmeasured_share
        self._p_recover = 1.0 / ticks_per_gap
        self._p_occlude = share / (1.0 - share) * self._p_recover
        self.reset()

    def reset(self) -> None:
        self._clock.reset()
        self.occluded = bool(self.rng.random() < self.params.unmeasured_share)
        self.ticks = 0
        self.delivered = 0

    def observe(self, time: float, markers: np.ndarray) -> MarkerMeasurement | None:
        """The measurement of the tick ``time`` reached, unless it is lost."""
        if self._clock.observe(time, np.zeros(3)) is None:
            return None  # no new tick
        self.ticks += 1
        flip = self._p_recover if self.occluded else self._p_occlude
        if self.rng.random() < flip:
            self.occluded = not self.occluded
        dropped = self.rng.random() < self.params.capture.dropout
        if self.occluded or dropped:
            return None
        self.delivered += 1
        noise = self.params.capture.noise_m
        points = np.asarray(markers, dtype=float)
        return MarkerMeasurement(time, points + self.rng.uniform(-noise, noise, points.shape))
