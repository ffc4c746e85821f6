"""The arms' joint controllers: the two modes the thesis ran its KUKA iiwa arms in.

Both modes take the IK's joint reference (q_ref, q̇_ref) at 500 Hz through a critically damped
filter (§3.5 and §4.6.1: "the resultant joint angles are filtered by a critically damped
filter"), a second-order tracking filter with the characteristic polynomial (s + ω_f)²:

    q̈_f = ω_f² (q_ref − q_f) + 2 ω_f (q̇_ref − q̇_f),


its speed held inside the published speed limits and each joint's acceleration inside what
its own actuator can give with the other joints at rest, min_i (τ_max,i − |h_i|) / |M_ij|
(the shape a⁰ of `controllers.torque_limits`). It is not clipped to the joint box of that
module (every joint at its bound at once): the planners bound what they ask for by that box,
and clipping the filter there made the catch's IK, closed on the measured hand, wind up
against a reference that could not follow it (measured, issue 23). The actuators clamp the
torques as the drives would. Then, per mode:

- ``position`` (§3.5: "controlled in the joint position level at a rate of 500 Hz … a high
  gain perfect tracking controller"; §5.4: "in the joint position level"): computed torque,
  τ = M(q) [q̈_f + ω_c² (q_f − q) + 2 ω_c (q̇_f − q̇)] + h(q, q̇), the error critically damped
  at ω_c on every joint. A push meets the stiffness M ω_c²: the real robot was stiff.
- ``impedance`` (§4.6.2: "controlled via Fast Research Interface (FRI) at the joint impedance
  mode"): FRI's law τ = k_j (q_cmd − q) + D(d_j) + f_dynamics(q, q̇, q̈) (Schreiber et al.,
  ICRA 2010), here τ = K (q_f − q) + D (q̇_f − q̇) + M(q) q̈_f + h(q, q̇) with the damping
  D_j = 2 d (K_j M_jj)^½ from a damping ratio d, as Sunrise's joint impedance mode states
  its damping (Lehr's ratio, 0.1 … 1). A push meets K: the mouse spring moves the arm and the
  spring K brings it back to the reference.

Both modes hold the published speed limits: the commanded acceleration is clipped so that
no joint's speed passes its limit within the period (the impedance law's torque is written
as an acceleration for this near a limit).

h is the torque the actuators need besides M q̈: MuJoCo's bias (Coriolis, centrifugal,
gravity) minus its passive forces (joint damping, and the links' gravity compensation, which
stands for the robot compensating its own weight). The model is the simulated robot's own,
so the feed-forward is exact up to the 2 ms zero-order hold and the contacts. The actuators
clamp the torques to KUKA's published limits (their ``forcerange``); `JointController`
counts the control steps in which any joint's command reached its limit.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Literal

import numpy as np

from controllers.torque_limits import single_joint_bounds

JointControlMode = Literal["position", "impedance"]
JOINT_CONTROL_MODES: tuple[JointControlMode, ...] = ("position", "impedance")

_SPEED_GUARD_SHARE = 0.9
"""Impedance mode: the speed guard needs the law's acceleration (one 7×7 solve), so it runs
once a joint is above this share of its speed limit (ours: from below, a joint needs more
than 0.1 q̇_max / dt ≥ 85 rad/s² to pass its limit within one 2 ms period)."""


@dataclasses.dataclass(frozen=True)
class JointControlGains:
    """Gains of both modes (rad/s, rad, dimensionless)."""

    filter_frequency: float = 100.0
    """ω_f of the critically damped reference filter (ours: the thesis gives none; it settles
    a step of the IK's reference in 5/ω_f = 50 ms, 25 control periods (ω_f·dt = 0.2), and lags
    a 1 Hz motion by (2π/ω_f)² ≈ 0.4 %)."""
    tracking_frequency: float = 60.0
    """ω_c of the position mode's error dynamics (ours: "high gain" is all the thesis says;
    60 rad/s is a 10 Hz bandwidth, well inside the 250 Hz Nyquist rate of the 500 Hz loop)."""
    full_torque_deflection: float = 0.1
    """Impedance mode: K_j = τ_max,j / this (rad), so a joint meets its published torque
    limit 0.1 rad (6°) away from its reference (ours: KUKA leaves the stiffness to the user;
    the mouse's 400 N at half a metre deflects the shoulder by about 0.1 rad, visibly)."""
    damping_ratio: float = 0.7
    """Impedance mode: d of D_j = 2 d (K_j M_jj)^½ (ours, inside Sunrise's 0.1 … 1 range)."""

    def __post_init__(self) -> None:
        for name in ("filter_frequency", "tracking_frequency", "full_torque_deflection"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be finite and > 0, got {value}")
        if not 0.0 < self.damping_ratio <= 2.0:
            raise ValueError(f"damping_ratio must be in (0, 2], got {self.damping_ratio}")


class JointController:
    """One arm's joint controller: the reference filter, then the mode's torque law."""

    def __init__(
        self,
        q: np.ndarray,
        speed_limits: np.ndarray,
        torque_limits: np.ndarray,
        mode: JointControlMode = "position",
        gains: JointControlGains | None = None,
    ) -> None:
        if mode not in JOINT_CONTROL_MODES:
            raise ValueError(f"unknown joint control mode {mode!r}; choose one of "
                             f"{JOINT_CONTROL_MODES}")  # fmt: skip
        self.mode: JointControlMode = mode
        self.gains = gains or JointControlGains()
        self.speed_limits = np.asarray(speed_limits, dtype=float)
        self.torque_limits = np.asarray(torque_limits, dtype=float)
        g = self.gains
        self.stiffness = self.torque_limits / g.full_torque_deflection
        # Per-step constants: ω_f², 2ω_f, ω_c², 2ω_c and D_j / (M_jj)^½ = 2 d K_j^½.
        self._w2, self._2w = g.filter_frequency**2, 2.0 * g.filter_frequency
        self._wc2, self._2wc = g.tracking_frequency**2, 2.0 * g.tracking_frequency
        self._damping_gain = 2.0 * g.damping_ratio * np.sqrt(self.stiffness)
        self._lowest_speeds = -self.speed_limits
        self._guard_speeds = _SPEED_GUARD_SHARE * self.speed_limits
        self.steps = 0
        self.saturated_steps = 0
        self.reset(q)

    def reset(self, q: np.ndarray) -> None:
        """Hold ``q`` at rest: reference and filter state there, counters cleared."""
        self.q_ref = np.array(q, dtype=float)
        self.qd_ref = np.zeros_like(self.q_ref)
        self.q_f = self.q_ref.copy()
        self.qd_f = np.zeros_like(self.q_ref)
        self.qdd_f = np.zeros_like(self.q_ref)
        self.steps = 0
        self.saturated_steps = 0

    def set_reference(self, q_ref: np.ndarray, qd_ref: np.ndarray) -> None:
        """The IK's joint reference (rad, rad/s), held until the next one."""
        self.q_ref = np.asarray(q_ref, dtype=float)
        self.qd_ref = np.asarray(qd_ref, dtype=float)

    def torques(
        self,
        q: np.ndarray,
        qd: np.ndarray,
        mass_matrix: np.ndarray,
        rigid_body_bias: np.ndarray,
        passive: np.ndarray,
        dt: float,
    ) -> np.ndarray:
        """Advance the filter by ``dt`` and return the joint torques (N m) of the mode.

        ``rigid_body_bias`` is b(q, q̇) of M q̈ + b (MuJoCo's ``qfrc_bias``), ``passive`` the
        passive joint forces (``qfrc_passive``).
        """
        limits = self.speed_limits
        h = rigid_body_bias - passive
        reserve = np.maximum(self.torque_limits - np.abs(h), 0.0)
        single = single_joint_bounds(mass_matrix, reserve)
        # The reference is for the end of the control period (JointReference integrates q̇
        # over it), the filter's state is at its start: the reference is taken back by dt.
        accel = self._w2 * (self.q_ref - dt * self.qd_ref - self.q_f) + self._2w * (
            self.qd_ref - self.qd_f
        )
        qd_next = self.qd_f + dt * np.minimum(np.maximum(accel, -single), single)
        qd_next = np.minimum(np.maximum(qd_next, self._lowest_speeds), limits)
        self.qdd_f = (qd_next - self.qd_f) / dt
        # The feedback compares the filter's state now with the measured state now; the
        # feed-forward is the filter's acceleration over the coming period.
        error, error_rate = self.q_f - q, self.qd_f - qd
        self.qd_f = qd_next
        self.q_f = self.q_f + dt * qd_next
        if self.mode == "position":
            accel = self.qdd_f + self._wc2 * error + self._2wc * error_rate
        else:
            spring = self.stiffness * error + self._damping_gain * np.sqrt(
                mass_matrix.diagonal()
            ) * error_rate  # fmt: skip
            if not (np.abs(qd) > self._guard_speeds).any():
                return self._counted(spring + mass_matrix @ self.qdd_f + h)
            # Near a speed limit: the same torque through its acceleration, for the guard.
            accel = self.qdd_f + np.linalg.solve(mass_matrix, spring)
        # The published speed limits held: no joint is driven past its limit in this period.
        accel = np.minimum(np.maximum(accel, (-limits - qd) / dt), (limits - qd) / dt)
        return self._counted(mass_matrix @ accel + h)

    def _counted(self, tau: np.ndarray) -> np.ndarray:
        self.steps += 1
        if (np.abs(tau) >= self.torque_limits).any():
            self.saturated_steps += 1
        return tau

    @property
    def saturation_share(self) -> float:
        """Share of the control steps since the last reset with a joint at its torque limit."""
        return self.saturated_steps / self.steps if self.steps else 0.0
