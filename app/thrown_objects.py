"""The objects thrown at the catching arm, and random throws like those of thesis Table 3.5.

Three objects of different stiffness (§3.5): a very stiff small ball, a stiff brick and a
semi-stiff toy. Stiffness and restitution are MuJoCo contact parameters: ``solref`` =
(time constant, damping ratio); a short time constant with little damping bounces, a long
one with critical damping absorbs.

A throw starts 1.5-2 m in front of the arm and passes through a target near the hand, and
its speed is set so that the object needs 0.30-0.35 s from the first point (after
``start_distance`` of flight, where prediction begins) to the target.
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import mujoco
import numpy as np

from controllers.trajectory_prediction import GRAVITY


@dataclasses.dataclass(frozen=True)
class ThrownObject:
    name: str
    label: str
    geom: str  # "sphere", "box" or "ellipsoid"
    size: tuple[float, ...]  # MuJoCo half-sizes (m)
    mass: float  # kg
    solref: tuple[float, float]  # contact time constant (s), damping ratio
    rgba: tuple[float, float, float, float]
    parking: tuple[float, float, float]  # where it rests before a throw (world, m)

    @property
    def body(self) -> str:
        return f"object_{self.name}"


OBJECTS: dict[str, ThrownObject] = {
    o.name: o
    for o in (
        ThrownObject(
            "ball", "small ball (very stiff)", "sphere", (0.03,), 0.05,
            (0.005, 0.2), (0.95, 0.35, 0.1, 1.0), (1.2, -0.9, 0.03),
        ),
        ThrownObject(
            "brick", "fabric brick (stiff)", "box", (0.045, 0.03, 0.025), 0.09,
            (0.008, 0.4), (0.2, 0.45, 0.85, 1.0), (1.2, -1.1, 0.025),
        ),
        ThrownObject(
            "toy", "toy (semi-stiff)", "ellipsoid", (0.045, 0.04, 0.035), 0.07,
            (0.02, 1.0), (0.35, 0.75, 0.3, 1.0), (1.2, -1.3, 0.035),
        ),
    )
}  # fmt: skip


def add_thrown_objects(spec: mujoco.MjSpec) -> None:
    """Every object as a free body, parked on the floor beside the arm."""
    for obj in OBJECTS.values():
        body = spec.worldbody.add_body(name=obj.body, pos=list(obj.parking))
        body.add_freejoint(name=f"{obj.body}_free")
        body.add_geom(
            name=obj.body,
            type=getattr(mujoco.mjtGeom, f"mjGEOM_{obj.geom.upper()}"),
            size=list(obj.size) + [0.0] * (3 - len(obj.size)),
            mass=obj.mass,
            rgba=list(obj.rgba),
            solref=list(obj.solref),
            solmix=100.0,  # the object's stiffness dominates the contact with the hand
            friction=[1.2, 0.02, 0.002],
            condim=4,
            contype=1,
            conaffinity=3,
        )


class Throw(NamedTuple):
    """Initial position and velocity of a throw, and the point it is aimed at."""

    position: np.ndarray
    velocity: np.ndarray
    target: np.ndarray
    flight_time: float  # s from release to the target


def ballistic_throw(start: np.ndarray, target: np.ndarray, flight_time: float) -> Throw:
    """The release velocity that carries the object from start to target in flight_time."""
    start, target = np.asarray(start, dtype=float), np.asarray(target, dtype=float)
    if not (np.all(np.isfinite(start)) and np.all(np.isfinite(target)) and flight_time > 0):
        raise ValueError("a throw needs finite points and a positive flight time")
    velocity = (target - start - 0.5 * GRAVITY * flight_time**2) / flight_time
    return Throw(start, velocity, target, flight_time)


def random_throw(
    rng: np.random.Generator,
    base: np.ndarray,
    aim: np.ndarray,
    start_distance: float = 0.4,
    spread: tuple[float, float, float] = (0.08, 0.2, 0.15),
) -> Throw:
    """A throw from 1.5-2 m in front of the base, aimed within ``spread`` of ``aim``, taking
    0.30-0.35 s from its first point (after ``start_distance`` of flight) to the target."""
    base, aim = np.asarray(base, dtype=float), np.asarray(aim, dtype=float)
    target = aim + rng.uniform(-1.0, 1.0, 3) * np.asarray(spread)
    distance = rng.uniform(1.5, 2.0)
    start = base + np.array([distance, rng.uniform(-0.15, 0.15), 0.0])
    start[2] = target[2] + rng.uniform(-0.1, 0.15)
    horizontal = float(np.linalg.norm((target - start)[:2]))
    flight_from_first_point = rng.uniform(0.30, 0.35)
    # The first point is reached after start_distance of (nearly horizontal) flight.
    total = flight_from_first_point / max(1.0 - start_distance / horizontal, 0.2)
    return ballistic_throw(start, target, total)
