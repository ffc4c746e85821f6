"""Finger closing coupled to the hand-object distance (thesis §3.5, after Shukla & Billard 2012).

The hand's motion is generated independently of the fingers; the fingers follow a first-
order DS whose attractor depends on the distance d = |ξ - ξ°| between palm and object:

    ċ = (c*(d) - c) / τ,    c*(d) = 1 for d <= d_closed, 0 for d >= d_open,

smooth (a cubic smoothstep) in between. The fingers close as the object comes into the
hand and reopen if it moves away again; τ sets the closing time (about 0.1 s, §3.5).
"""

from __future__ import annotations

import dataclasses
import math


@dataclasses.dataclass(frozen=True)
class FingerParams:
    # Closing starts when the object is 15 cm from the palm, 40-60 ms before it arrives at
    # catching speeds: fingers that close earlier narrow the opening it must fly through.
    d_closed: float = 0.04  # m: fully closed at or below this distance
    d_open: float = 0.15  # m: fully open at or beyond
    time_constant: float = 0.03  # s: 95 % of a closure in about 0.1 s

    def __post_init__(self) -> None:
        if not 0 <= self.d_closed < self.d_open:
            raise ValueError("need 0 <= d_closed < d_open")
        if not self.time_constant > 0:
            raise ValueError("time_constant must be positive")


def closure_target(distance: float, params: FingerParams) -> float:
    """c*(d): 1 inside the hand, 0 far away, smooth in between."""
    distance = float(distance)
    if not math.isfinite(distance):
        return 0.0
    s = min(max((params.d_open - distance) / (params.d_open - params.d_closed), 0.0), 1.0)
    return s * s * (3.0 - 2.0 * s)


def step_closure(closure: float, distance: float, dt: float, params: FingerParams) -> float:
    """One exact step of ċ = (c* - c)/τ over dt (stable for any dt)."""
    target = closure_target(distance, params)
    return target + (float(closure) - target) * math.exp(-dt / params.time_constant)
