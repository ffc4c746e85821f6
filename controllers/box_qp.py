"""A small, exact and bitwise reproducible solver for box-constrained convex QPs.

    min_x  xᵀHx / 2 + gᵀx    s.t.  lower <= x <= upper,    H ≻ 0

A primal active-set method: solve on the free variables with the others fixed at their
bounds, walk towards that solution until a bound blocks, and release a bound whose
multiplier has the wrong sign. It terminates in finitely many steps for H ≻ 0.

We use it where the QP has only a box: generating demonstrations that are then learned
(proxsuite's results differ in the last bits from one process to the next, and EM
amplifies such differences into different models) and the one-arm velocity IK, where a
warm start from the previous control step's solution usually finishes in one
factorisation of a 7x7 matrix.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg.lapack import dposv

MAX_ITERATIONS = 200
"""Active-set changes before giving up (ours: a 7- or 14-joint box changes far fewer)."""
TOLERANCE = 1e-12
"""Steps and multipliers below this (relative to the gradient) count as zero (ours)."""


def solve_box_qp(
    H: np.ndarray,
    g: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    max_iter: int = MAX_ITERATIONS,
    tol: float = TOLERANCE,
    start: np.ndarray | None = None,
) -> np.ndarray:
    """The minimiser of xᵀHx/2 + gᵀx on the box [lower, upper] (H symmetric positive definite).

    ``start`` (e.g. the previous solution of a slowly changing problem) is clipped into the
    box and its bounds are the first active set tried; the minimiser is unique, so only
    rounding depends on it.
    """
    n = g.shape[0]
    if (lower > upper).any():
        raise ValueError("empty box: some lower bound exceeds its upper bound")
    x = np.minimum(np.maximum(np.zeros(n) if start is None else start, lower), upper)
    at_lower = x <= lower
    at_upper = (x >= upper) & ~at_lower
    pinned = lower == upper  # a variable with lower == upper has nowhere to go
    for _ in range(max_iter):
        bound = at_lower | at_upper
        n_free = n - np.count_nonzero(bound)
        if n_free == n:
            target = _solve_spd(H, -g)
        else:
            target = x.copy()
            if n_free:
                free = ~bound
                rows = H[free]
                rhs = -(g[free] + rows[:, bound] @ x[bound])
                target[free] = _solve_spd(rows[:, free], rhs)
        if not ((target >= lower).all() and (target <= upper).all()):
            # Ratio test: the largest t in [0, 1) keeping x + t * step inside the box.
            step = target - x
            limits = np.full(n, np.inf)
            np.divide(lower - x, step, out=limits, where=step < -tol)
            np.divide(upper - x, step, out=limits, where=step > tol)
            blocking = int(np.argmin(limits))
            if limits[blocking] < 1.0:
                x = x + limits[blocking] * step
                if step[blocking] < 0:
                    x[blocking] = lower[blocking]
                    at_lower[blocking] = True
                else:
                    x[blocking] = upper[blocking]
                    at_upper[blocking] = True
                continue
        x = target
        if n_free == n:
            return x
        gradient = H @ x + g
        # Multipliers: at a lower bound the gradient must be >= 0, at an upper one <= 0.
        wrong = np.where(at_lower, -gradient, np.where(at_upper, gradient, 0.0))
        wrong[pinned] = 0.0
        worst = int(np.argmax(wrong))
        if wrong[worst] <= tol * max(1.0, float(np.abs(gradient).max())):
            return x
        at_lower[worst] = at_upper[worst] = False
    raise RuntimeError("box QP active set did not converge")


def _solve_spd(matrix: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """matrix⁻¹ rhs by LAPACK's Cholesky solver (a third of np.linalg.solve's overhead)."""
    _, solution, info = dposv(matrix, rhs)
    if info != 0:
        raise ValueError("the QP's Hessian must be symmetric positive definite")
    return solution
