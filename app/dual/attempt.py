"""One attempt of the two arms at an object — a walk-in, a rod throw, a handover, a drag of
the box — measured step by step and judged once, by the one rule of `assess dual`.

The live scene (`app.dual.task.DualTask`) and the assessment's physics trial
(`app.dual.physics_trial`) both keep an `Attempt`: whatever reads "held" in the browser is a
success of the assessment, and the reverse. Measured at each control step (after the
physics):
- each hand's distance to its true goal (its smallest, per arm, and the larger of the two at
  its smallest);
- arm-arm penetrations: steps at which the exact minimum distance between the arms (before
  the step) is negative, and physics contacts between the geoms of one arm and the other's
  (after it);
- contacts between the object and an arm's links (not its hand).

An attempt ends at the grasp (both hands within the tolerance: the fingers close and the
robots stop, §4.6.1.2, Fig. 4.10), when the object has stood still for STILL_S, when a
flying object has passed the arms (PASSED_M behind the nearer base) or lies on the floor,
or when its time is up. Success: grasped, and no penetration. Otherwise the cause, in this
order: ``arm_penetration``, ``no_feasible_intercept`` (the object never entered the joint
workspace), ``one_hand_only`` (one hand within the tolerance, never both at once),
``not_within_tolerance`` (neither).
"""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np

from app.dual.objects import OBJECTS
from app.dual.trial import PASSED_M, STILL_S, STILL_SPEED
from controllers.so3 import norm3

WALK_SETTLE_S = 6.0
"""s a walk-in or handover runs beyond the walk (ours: the hands meet the box well within
it; the assessment's box and handover trials)."""
FLIGHT_S = 1.0
"""s a thrown rod's attempt lasts (ours: the rod's flight, ~0.56 s, and its passing; the
assessment's rod trials)."""

FAILURE_WORDS = {
    "arm_penetration": "the arms touched each other",
    "no_feasible_intercept": "it never came within both arms' reach (the joint workspace)",
    "one_hand_only": "only one hand reached its point",
    "not_within_tolerance": "neither hand reached its point",
}
"""Each failure cause in a student's words."""


@dataclasses.dataclass(frozen=True)
class GeomRoles:
    """Which arm (0, 1; -1 for none) a geom belongs to, whether it is part of a hand, and
    the object's geoms."""

    arm: np.ndarray  # (ngeom,) int
    hand: np.ndarray  # (ngeom,) bool
    objects: np.ndarray  # (ngeom,) bool

    @classmethod
    def of(cls, model: mujoco.MjModel, prefixes: list[str]) -> GeomRoles:
        arm = np.full(model.ngeom, -1)
        hand = np.zeros(model.ngeom, dtype=bool)
        objects = np.zeros(model.ngeom, dtype=bool)
        bodies = {o.body for o in OBJECTS.values()}
        for g in range(model.ngeom):
            body = model.body(model.geom_bodyid[g]).name
            for index, prefix in enumerate(prefixes):
                if body.startswith(prefix) and not body.endswith("pedestal"):
                    arm[g] = index
                    hand[g] = body.startswith(f"{prefix}hand/")
            objects[g] = body in bodies
        return cls(arm, hand, objects)

    def contacts(self, data: mujoco.MjData) -> tuple[int, int]:
        """(arm-arm contacts, object-link contacts) in force now."""
        if data.ncon == 0:
            return 0, 0
        g1, g2 = data.contact.geom1, data.contact.geom2
        a1, a2 = self.arm[g1], self.arm[g2]
        arm_arm = int(np.sum((a1 >= 0) & (a2 >= 0) & (a1 != a2)))
        link1 = (a1 >= 0) & ~self.hand[g1]
        link2 = (a2 >= 0) & ~self.hand[g2]
        object_link = int(np.sum((link1 & self.objects[g2]) | (link2 & self.objects[g1])))
        return arm_arm, object_link


@dataclasses.dataclass(frozen=True)
class Verdict:
    success: bool
    failure_cause: str | None
    ended: str
    """Why the attempt ended: "grasped", "still", "passed", "landed" or "time"."""
    time: float
    """s after the attempt's start."""
    gaps: tuple[float, float]
    """Each hand's distance to its goal when it ended (m)."""


@dataclasses.dataclass
class Attempt:
    """One action's attempt at the object, measured per control step until judged."""

    action: str
    """What the student did, in words ("walk-in", "rod throw", "handover", "drag")."""
    object_name: str
    start: float
    """Simulation time (s) of the action."""
    tolerance: float
    """m: the grasp distance of the scene (the assessment's tolerance)."""
    time_limit: float | None = None
    """s after the start at which the attempt ends undecided (None: never)."""
    flying: bool = False
    """A flight (not a walk): it can pass the arms."""
    closest: np.ndarray = dataclasses.field(default_factory=lambda: np.full(2, np.inf))
    both_within: float = math.inf
    negative_clearance_steps: int = 0
    arm_arm_contacts: int = 0
    object_link_contacts: int = 0
    first_intercept_time: float | None = None
    verdict: Verdict | None = None
    _still_since: float | None = None

    @property
    def penetrations(self) -> int:
        return int(self.negative_clearance_steps + self.arm_arm_contacts)

    def add_step(self, gaps: np.ndarray, clearance_exact: float, contacts: tuple[int, int]) -> None:
        """One control step's measurements (after its physics)."""
        if math.isfinite(clearance_exact):
            self.negative_clearance_steps += clearance_exact < 0.0
        self.arm_arm_contacts += contacts[0]
        self.object_link_contacts += contacts[1]
        self.closest = np.minimum(self.closest, gaps)
        self.both_within = min(self.both_within, float(np.max(gaps)))

    def check_end(
        self,
        now: float,
        grasped: bool,
        position: np.ndarray,
        velocity: np.ndarray,
        bases: np.ndarray,
        landed: bool,
        gaps: np.ndarray,
    ) -> Verdict | None:
        """Judge the attempt if it is over now (once); its verdict, or None."""
        if self.verdict is not None:
            return self.verdict
        t = now - self.start
        ended = None
        if grasped:
            ended = "grasped"
        elif self.flying and position[0] < float(np.min(bases[:, 0])) - PASSED_M:
            ended = "passed"
        elif landed:
            ended = "landed"
        else:
            if norm3(velocity) < STILL_SPEED:
                self._still_since = t if self._still_since is None else self._still_since
                if t - self._still_since > STILL_S:
                    ended = "still"
            else:
                self._still_since = None
            if ended is None and self.time_limit is not None and t >= self.time_limit - 1e-9:
                ended = "time"
        if ended is not None:
            self.verdict = self.judge(grasped, ended, t, gaps)
        return self.verdict

    def judge(self, grasped: bool, ended: str, t: float, gaps: np.ndarray) -> Verdict:
        """The assessment's rule (module docstring)."""
        success = grasped and self.penetrations == 0
        if success:
            failure = None
        elif self.penetrations:
            failure = "arm_penetration"
        elif self.first_intercept_time is None:
            failure = "no_feasible_intercept"
        elif float(self.closest.min()) < self.tolerance:
            failure = "one_hand_only"
        else:
            failure = "not_within_tolerance"
        return Verdict(success, failure, ended, t, (float(gaps[0]), float(gaps[1])))


ENDINGS = {
    "still": "it stood still out of reach for 4 s",
    "passed": "it flew past the arms",
    "landed": "it fell to the floor",
    "time": "time was up",
}


def verdict_text(attempt: Attempt) -> str:
    """One line for the student: held, or missed and why (the assessment's cause)."""
    verdict = attempt.verdict
    name = OBJECTS[attempt.object_name].label.split(" (")[0]
    if verdict is None:
        return f"{attempt.action}: under way"
    gaps = " / ".join(f"{100 * g:.1f}" for g in verdict.gaps)
    if verdict.success:
        return (
            f"**held** ({attempt.action}): both hands closed on the {name}, {gaps} cm from "
            f"their reaching points when they closed (within {100 * attempt.tolerance:.0f} cm)"
        )
    if verdict.ended == "grasped":  # grasped, but the arms touched on the way
        return f"**missed** ({attempt.action}): {FAILURE_WORDS[verdict.failure_cause]}"
    cause = FAILURE_WORDS[verdict.failure_cause or "not_within_tolerance"]
    return f"**missed** ({attempt.action}): {cause}; {ENDINGS[verdict.ended]}"
