"""A small, exact and bitwise reproducible solver for box-constrained convex QPs.

    min_x  xᵀHx / 2 + gᵀx    s.t.  lower <= x <= upper,    H ≻ 0

A primal active-set method: solve on the free variables with the others fixed at their
bounds, walk towards that solution until a bound blocks, and release a bound whose
multiplier has the wrong sign. It terminates in finitely many steps for H ≻ 0.

We use it where reproducibility matters more than raw speed (generating demonstrations
that are then learned): proxsuite's results differ in the last bits from one process to
the next, and EM amplifies such differences into different models.
"""

from __future__ import annotations

import numpy as np


def solve_box_qp(
    H: np.ndarray,
    g: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    max_iter: int = 200,
    tol: float = 1e-12,
) -> np.ndarray:
    """The minimiser of xᵀHx/2 + gᵀx on the box [lower, upper] (H symmetric positive definite)."""
    n = g.shape[0]
    if np.any(lower > upper):
        raise ValueError("empty box: some lower bound exceeds its upper bound")
    x = np.clip(np.zeros(n), lower, upper)
    at_lower = x <= lower
    at_upper = (x >= upper) & ~at_lower
    pinned = lower == upper
    for _ in range(max_iter):
        free = ~(at_lower | at_upper)
        target = x.copy()
        if np.any(free):
            rhs = -(g[free] + H[np.ix_(free, ~free)] @ x[~free])
            target[free] = np.linalg.solve(H[np.ix_(free, free)], rhs)
        step = target - x
        # Ratio test: the largest t in [0, 1] keeping x + t * step inside the box.
        with np.errstate(divide="ignore", invalid="ignore"):
            limits = np.where(
                step < -tol, (lower - x) / step, np.where(step > tol, (upper - x) / step, np.inf)
            )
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
        gradient = H @ x + g
        # Multipliers: at a lower bound the gradient must be >= 0, at an upper one <= 0.
        wrong = np.where(at_lower, -gradient, 0.0) + np.where(at_upper, gradient, 0.0)
        wrong[pinned] = 0.0  # a variable with lower == upper has nowhere to go
        worst = int(np.argmax(wrong))
        if wrong[worst] <= tol * max(1.0, float(np.abs(gradient).max())):
            return x
        at_lower[worst] = at_upper[worst] = False
    raise RuntimeError("box QP active set did not converge")
