"""The softness step of Table 3.1 compiled with numba: its rows and their intersection in one
call (issue 25), for `controllers.soft_catching.maximise_softness` with ``kernel="compiled"``.

The same problem and the same algorithm as the numpy path (`softness_rows`, then
`softness_bounds`): ξ̈[i+1] = a + bγ̈ from Eq. 3.3.5 at γ[i+1] = γ + γ̇Δt, γ̇[i+1] = γ̇, the
rows lo <= c + dγ̈ <= hi of Alg-1-1, Alg-1-2 and each joint's Alg-1-6/7, each row's γ̈
interval, their intersection in the same order, and, when the joints' rows cannot all be
met, the least largest relative violation (`ViolationLines`). Only rounding differs (sums in
index order where numpy calls BLAS), so the numpy path stays the default and the reference,
and the tests compare the two. The scheduled matrices A_1(θ), A_2(θ) of Eq. 3.3.3 (the
GMM's posteriors θ at [ξ, ξ̇/κ], Eq. 3.4.6, then κ²A_1, κA_2 for the speed factor κ of
`SoftCatchingDS`) are computed in the same call, and so is, for a `WorkspaceRegion`, the
workspace test (Alg-1-8) of ξ[i+1] at the largest γ̈; the line search when it fails stays in
Python.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from controllers import gmm_kernel
from controllers.box_ik_kernel import jit

if TYPE_CHECKING:
    from controllers.soft_catching import (
        KinematicLimits,
        ObjectState,
        SoftCatchingDS,
        SoftnessParams,
    )
    from controllers.workspace import WorkspaceRegion

CONSTANT_SLOPE = 1e-15
"""|d| below this: the row does not depend on γ̈ (as `soft_catching._intervals`)."""


@functools.cache
def compiled_softness() -> Callable:
    """`_softness` compiled."""
    global _least_violation, _softness  # the compiled caller sees compiled callees
    gmm_kernel.compile_densities()
    _least_violation = jit(_least_violation)
    _softness = jit(_softness)
    return _softness


@functools.cache
def compiled_softness_in_region() -> Callable:
    """`_softness_in_region` compiled."""
    compiled_softness()
    return jit(_softness_in_region)


def scheduled_matrices(
    ds: SoftCatchingDS, xi: np.ndarray, xi_dot: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """`SoftCatchingDS.matrices` in one compiled call (the same matrices to rounding)."""
    means, whitening_t, log_norm = ds.model.scheduling.whitened
    gmm_kernel.compile_densities()
    return gmm_kernel.scheduled_matrices(
        means, whitening_t, log_norm, ds.model.stacked_modes, ds.speed_factor, xi, xi_dot
    )


def rows_and_bounds(
    ds: SoftCatchingDS,
    xi: np.ndarray,
    xi_dot: np.ndarray,
    obj: ObjectState,
    gamma: float,
    gamma_dot: float,
    limits: KinematicLimits,
    params: SoftnessParams,
    region: WorkspaceRegion | None = None,
) -> tuple[
    np.ndarray, np.ndarray, tuple[float, float, int, int, bool, tuple[int, ...]], bool | None
]:
    """a, b of ξ̈[i+1] = a + bγ̈ and the fields of the rows' `SoftnessBounds` (lo, hi, the
    binding rows, whether the joints' rows were violated, the rows dropped), in one compiled
    call (the caller builds the bounds: this module does not import `soft_catching`); with a
    ``region``, whether ξ[i+1] at γ̈ = hi lies in it (Alg-1-8, tested in the same call), else
    None."""
    means, whitening_t, log_norm = ds.model.scheduling.whitened
    dim, joints = xi.shape[0], limits.velocity_gain.shape[0]
    a, b = np.empty(dim), np.empty(dim)
    dropped = np.zeros(2 + 2 * joints, np.bool_)
    arguments = (
        means, whitening_t, log_norm, ds.model.stacked_modes, ds.speed_factor, xi, xi_dot,
        obj.position, obj.velocity, obj.acceleration, float(gamma), float(gamma_dot),
        params.dt, params.gamma_min, params.gamma_max, params.upsilon, limits.velocity_gain,
        limits.velocity_offset, limits.velocity_low, limits.velocity_high,
        limits.acceleration_gain, limits.acceleration_offset, limits.acceleration_max,
        a, b, dropped,
    )  # fmt: skip
    inside = None
    if region is None:
        lo, hi, low_row, high_row, violated = compiled_softness()(*arguments)
    else:
        ws_means, ws_whitening_t, ws_log_norm = region.model.gmm.whitened
        lo, hi, low_row, high_row, violated, inside = compiled_softness_in_region()(
            *arguments, ws_means, ws_whitening_t, ws_log_norm, region.model.log_threshold,
            region.origin, region.base,
        )  # fmt: skip
    rows = tuple(np.flatnonzero(dropped).tolist())
    return a, b, (lo, hi, low_row, high_row, violated, rows), inside


@functools.cache
def compiled_joint_offsets() -> Callable:
    """`_joint_offsets` compiled."""
    return jit(_joint_offsets)


def joint_offsets(
    ik: np.ndarray, jacobian_dot: np.ndarray, qd: np.ndarray, angular_velocity: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The offsets of `soft_catching.joint_space_limits`' rows in one compiled call:
    M_ang ω (Alg-1-6) and -M_lin J̇q̇ (Alg-1-7), the same to rounding."""
    velocity_offset, acceleration_offset = np.empty(ik.shape[0]), np.empty(ik.shape[0])
    compiled_joint_offsets()(ik, jacobian_dot, qd, angular_velocity, velocity_offset,
                             acceleration_offset)  # fmt: skip
    return velocity_offset, acceleration_offset


def _joint_offsets(ik, jacobian_dot, qd, angular_velocity, velocity_offset, acceleration_offset):
    dim = jacobian_dot.shape[0]
    drift = np.zeros(dim)  # J̇q̇
    for i in range(dim):
        for j in range(qd.shape[0]):
            drift[i] += jacobian_dot[i, j] * qd[j]
    for k in range(ik.shape[0]):
        turning = accelerating = 0.0
        for i in range(dim):
            turning += ik[k, dim + i] * angular_velocity[i]
            accelerating += ik[k, i] * drift[i]
        velocity_offset[k], acceleration_offset[k] = turning, -accelerating


def _softness_in_region(means, whitening_t, log_norm, stacked, kappa, xi, xi_dot, p, v, acc,
                        gamma, gamma_dot, dt, gamma_min, gamma_max, upsilon, vel_gain,
                        vel_offset, vel_low, vel_high, acc_gain, acc_offset, acc_max, a, b,
                        dropped, ws_means, ws_whitening_t, ws_log_norm, ws_log_threshold,
                        origin, base):  # fmt: skip
    """`_softness`, then whether ξ[i+1] = ξ + Δt(ξ̇ + Δt(a + hi b)) lies in the region
    (`WorkspaceRegion`: ξ[i+1] + origin - base in the workspace, `gmm_kernel.point_inside`)."""
    lo, hi, low_row, high_row, violated = _softness(
        means, whitening_t, log_norm, stacked, kappa, xi, xi_dot, p, v, acc, gamma, gamma_dot,
        dt, gamma_min, gamma_max, upsilon, vel_gain, vel_offset, vel_low, vel_high, acc_gain,
        acc_offset, acc_max, a, b, dropped,
    )  # fmt: skip
    point = np.empty(xi.shape[0])
    for i in range(xi.shape[0]):
        point[i] = (xi[i] + dt * (xi_dot[i] + dt * (a[i] + hi * b[i])) + origin[i]) - base[i]
    inside = gmm_kernel.point_inside(point, ws_means, ws_whitening_t, ws_log_norm,
                                     ws_log_threshold)  # fmt: skip
    return lo, hi, low_row, high_row, violated, inside


def _softness(means, whitening_t, log_norm, stacked, kappa, xi, xi_dot, p, v, acc, gamma,
              gamma_dot, dt, gamma_min, gamma_max, upsilon, vel_gain, vel_offset, vel_low,
              vel_high, acc_gain, acc_offset, acc_max, a, b, dropped):  # fmt: skip
    """Writes a, b and the dropped rows; returns (lo, hi, low_row, high_row, violated) with
    the row codes of `SoftnessBounds` (-1 no row, -2 γ̇ held)."""
    dim, joints = xi.shape[0], vel_gain.shape[0]
    n = 2 + 2 * joints
    a1, a2 = gmm_kernel.scheduled_matrices(means, whitening_t, log_norm, stacked, kappa, xi, xi_dot)
    g_pred = gamma + gamma_dot * dt
    for i in range(dim):  # Eq. 3.3.5 at γ̈ = 0, and its slope in γ̈
        position_term = velocity_term = a1p = a2p = a2v = 0.0
        for j in range(dim):
            position_term += a1[i, j] * (xi[j] - g_pred * p[j])
            velocity_term += a2[i, j] * (xi_dot[j] - (g_pred * v[j] + gamma_dot * p[j]))
            a1p += a1[i, j] * p[j]
            a2p += a2[i, j] * p[j]
            a2v += a2[i, j] * v[j]
        feedforward = g_pred * acc[i] + 2.0 * gamma_dot * v[i]
        a[i] = feedforward + position_term + velocity_term
        b[i] = p[i] + dt * (2.0 * v[i] - a2p) + dt * dt * (acc[i] - a1p - a2v)
    c, d, lo_r, hi_r = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    c[0], d[0], lo_r[0], hi_r[0] = g_pred, dt * dt, gamma_min, gamma_max
    c[1], d[1], lo_r[1], hi_r[1] = gamma_dot, dt, -upsilon, upsilon
    for k in range(joints):  # each joint's Alg-1-6 row, then its Alg-1-7 row
        cv = dv = ca = da = 0.0
        for j in range(dim):
            cv += vel_gain[k, j] * (xi_dot[j] + dt * a[j])
            dv += vel_gain[k, j] * (dt * b[j])
            ca += acc_gain[k, j] * a[j]
            da += acc_gain[k, j] * b[j]
        r = 2 + 2 * k
        c[r], d[r], lo_r[r], hi_r[r] = cv + vel_offset[k], dv, vel_low[k], vel_high[k]
        c[r + 1], d[r + 1] = ca + acc_offset[k], da
        lo_r[r + 1], hi_r[r + 1] = -acc_max[k], acc_max[k]
    row_lo, row_hi = np.empty(n), np.empty(n)
    for r in range(n):
        if abs(d[r]) < CONSTANT_SLOPE:
            holds = lo_r[r] <= c[r] <= hi_r[r]
            row_lo[r] = -math.inf if holds else math.inf
            row_hi[r] = math.inf if holds else -math.inf
        else:
            first, second = (lo_r[r] - c[r]) / d[r], (hi_r[r] - c[r]) / d[r]
            row_lo[r], row_hi[r] = min(first, second), max(first, second)
    lo, hi = -math.inf, math.inf
    low_row = high_row = -1
    for r in range(2):  # Alg-1-1, then Alg-1-2 (given up if the two conflict)
        if max(lo, row_lo[r]) > min(hi, row_hi[r]):
            dropped[r] = True
            continue
        lo, hi = max(lo, row_lo[r]), min(hi, row_hi[r])
        low_row = high_row = r
    if not math.isfinite(hi):  # only possible if Alg-1-1 itself was dropped: hold γ̇
        lo = hi = -gamma_dot / dt
        high_row = -2
    if joints == 0:
        return lo, hi, low_row, high_row, False
    i_lo, i_hi = 2, 2
    for r in range(3, n):  # first largest lower end, first smallest upper end
        if row_lo[r] > row_lo[i_lo]:
            i_lo = r
        if row_hi[r] < row_hi[i_hi]:
            i_hi = r
    k_lo, k_hi, k_low_row, k_high_row = row_lo[i_lo], row_hi[i_hi], i_lo, i_hi
    if not k_lo >= lo:
        k_lo, k_low_row = lo, low_row
    if not k_hi <= hi:
        k_hi, k_high_row = hi, high_row
    if k_lo <= k_hi:
        return k_lo, k_hi, k_low_row, k_high_row, False
    # the arm cannot follow whatever γ̈: violate its rows the least
    m = n - 2
    lp, lq = np.empty(2 * m), np.empty(2 * m)
    for k in range(m):
        r = 2 + k
        scale = max(0.5 * (hi_r[r] - lo_r[r]), 1e-9)
        lp[k], lq[k] = (c[r] - hi_r[r]) / scale, d[r] / scale
        lp[m + k], lq[m + k] = (lo_r[r] - c[r]) / scale, -d[r] / scale
    s = _least_violation(lp, lq, lo, hi)
    worst_row, worst = 2, -1.0
    for k in range(m):
        violation = max(max(lp[k] + lq[k] * s, lp[m + k] + lq[m + k] * s), 0.0)
        if violation > 1e-12:
            dropped[2 + k] = True
        if violation > worst:
            worst_row, worst = 2 + k, violation
    return s, s, worst_row, worst_row, True


def _least_violation(p, q, lo, hi):
    """`ViolationLines.least_violation` on the lines (p, q)."""
    crossing = math.inf
    rising = falling = False
    for i in range(p.shape[0]):
        if q[i] > 0.0:
            rising = True
            largest = -math.inf
            for j in range(p.shape[0]):
                if q[j] < 0.0:
                    largest = max(largest, (p[j] - p[i]) / (q[i] - q[j]))
            crossing = min(crossing, largest)
        elif q[i] < 0.0:
            falling = True
    if rising and falling:  # where the rising envelope overtakes the falling one
        crossing = min(max(crossing, lo), hi)
    best = crossing if rising and falling else (lo if rising else hi)
    least = 0.0
    for i in range(p.shape[0]):
        least = max(least, p[i] + q[i] * best)
    least += 1e-12
    left, right = lo, hi
    for i in range(p.shape[0]):
        if q[i] < 0.0:
            left = max(left, (least - p[i]) / q[i])
        elif q[i] > 0.0:
            right = min(right, (least - p[i]) / q[i])
    return min(max(0.0, left), right) if left <= right else best
