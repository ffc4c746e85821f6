"""The box-constrained velocity IK of `controllers.velocity_ik`, compiled with numba (issue 18).

The same problem and the same algorithm as the numpy path, in one compiled call instead of
some forty small numpy calls a control step:

    H = W + (S J)ᵀ (S J),   g = -(S J)ᵀ S ξ̇^R                      (the penalised 4.5.2a-b)
    θ̇⁻ = max(μ(q⁻ - q), q̇⁻),  θ̇⁺ = min(μ(q⁺ - q), q̇⁺)            (4.5.3, both clipped)
    q̇ = argmin q̇ᵀHq̇/2 + gᵀq̇ on [θ̇⁻, θ̇⁺]

(J and ξ̇^R the arms' tasks stacked, block-diagonal for several arms) by the primal active
set of `controllers.box_qp` (same warm start, same ratio test, same release rule and
tolerances), then the task error |S (J q̇ - ξ̇^R)|.

The minimiser is unique, so the two paths agree to rounding; the last bits differ (a
Cholesky factorisation written out here and sums in index order, where the numpy path calls
LAPACK and OpenBLAS). A simulation run amplifies such bits, so the numpy path stays the
default and the reference every committed result was computed with, and the tests compare
the two; ``COMPLIANT_DS_KERNEL=compiled`` (the CLI's ``--kernel compiled``) selects this
one. numba is an optional dependency (``pip install compliant-ds[fast]``).
"""

from __future__ import annotations

import functools
import importlib.util
import os
from collections.abc import Callable

import numpy as np

KERNEL_ENV = "COMPLIANT_DS_KERNEL"
"""Environment variable choosing the IK kernel of every process started after it is set
(assessment workers inherit it)."""
KERNELS = ("numpy", "compiled")

OK, NOT_FINITE, NOT_CONVERGED, NOT_POSITIVE_DEFINITE = 0, 1, 2, 3
"""Status codes of `box_ik` (a compiled function cannot raise with a message)."""


def selected_kernel() -> str:
    """The kernel ``COMPLIANT_DS_KERNEL`` names ("numpy" when unset), checked."""
    value = os.environ.get(KERNEL_ENV, "numpy")
    if value not in KERNELS:
        raise ValueError(f"{KERNEL_ENV} must be one of {KERNELS}, got {value!r}")
    if value == "compiled" and importlib.util.find_spec("numba") is None:
        raise ValueError(NEEDS_NUMBA)
    return value


NEEDS_NUMBA = "the compiled IK kernel needs numba: pip install 'compliant-ds[fast]'"


def checked_kernel(kernel: str) -> str:
    """``kernel``, or the error naming the choices (every function with a ``kernel``)."""
    if kernel not in KERNELS:
        raise ValueError(f"kernel must be one of {KERNELS}, got {kernel!r}")
    return kernel


def jit(function: Callable) -> Callable:
    """``function`` compiled by numba (``njit``, its machine code cached in ``__pycache__``),
    or the error naming the optional dependency. numba is imported only here, so the numpy
    path never loads it."""
    try:
        import numba
    except ImportError:
        raise ValueError(NEEDS_NUMBA) from None
    return numba.njit(cache=True)(function)


@functools.cache
def _compile_helpers() -> None:
    """Rebinds this module's helpers to their compiled selves: the compiled callers must see
    compiled callees."""
    global _cholesky_factor, _cholesky_substitute, _cholesky_solve, _solve_box
    _cholesky_factor = jit(_cholesky_factor)
    _cholesky_substitute = jit(_cholesky_substitute)
    _cholesky_solve = jit(_cholesky_solve)
    _solve_box = jit(_solve_box)


@functools.cache
def compiled_box_ik() -> Callable:
    """`_box_ik` compiled (the machine code is cached in ``__pycache__`` after the first
    compilation, ~7 s)."""
    _compile_helpers()
    return jit(_box_ik)


@functools.cache
def _compiled_ik_map() -> Callable:
    _compile_helpers()
    return jit(_ik_map)


def ik_map(jacobian: np.ndarray, task_weights: np.ndarray, damping: float) -> np.ndarray:
    """`controllers.soft_catching.ik_map` in one compiled call: M = (λI + JᵀS²J)⁻¹JᵀS²
    (n x m) by the Cholesky factorisation of `_box_ik`, the same map to rounding."""
    jacobian = np.ascontiguousarray(jacobian, dtype=float)
    out = np.empty((jacobian.shape[1], jacobian.shape[0]))
    if not _compiled_ik_map()(jacobian, task_weights, float(damping), out):
        raise ValueError("the IK's Hessian is not positive definite (damping must be > 0)")
    return out


def _box_ik(q, J, xi, S, damping, position_bounds, qd_min, qd_max, mu, start, has_start,
            max_iter, tol, qdot):  # fmt: skip
    """Writes q̇ into ``qdot``; returns (status, task error). Arrays as in `VelocityIK`."""
    n, m = q.shape[0], J.shape[0]
    for i in range(n):
        if not np.isfinite(q[i]):
            return NOT_FINITE, 0.0
    for k in range(m):
        if not np.isfinite(xi[k]):
            return NOT_FINITE, 0.0
        for i in range(n):
            if not np.isfinite(J[k, i]):
                return NOT_FINITE, 0.0
    weighted = np.empty((m, n))
    weighted_twist = np.empty(m)
    for k in range(m):
        weighted_twist[k] = S[k] * xi[k]
        for i in range(n):
            weighted[k, i] = S[k] * J[k, i]
    H = np.empty((n, n))
    g = np.zeros(n)
    for i in range(n):
        for k in range(m):
            g[i] -= weighted[k, i] * weighted_twist[k]
        for j in range(i, n):  # H is symmetric: each product once, mirrored
            total = 0.0
            for k in range(m):
                total += weighted[k, i] * weighted[k, j]
            H[i, j] = H[j, i] = total
        H[i, i] += damping
    lower, upper = np.empty(n), np.empty(n)
    for i in range(n):
        lower[i] = min(max(mu * (position_bounds[0, i] - q[i]), qd_min[i]), qd_max[i])
        upper[i] = min(max(mu * (position_bounds[1, i] - q[i]), qd_min[i]), qd_max[i])
    status = _solve_box(H, g, lower, upper, start, has_start, max_iter, tol, qdot)
    if status != OK:
        return status, 0.0
    error = 0.0
    for k in range(m):
        residual = -xi[k]
        for i in range(n):
            residual += J[k, i] * qdot[i]
        residual *= S[k]
        error += residual * residual
    return OK, np.sqrt(error)


def _solve_box(H, g, lower, upper, start, has_start, max_iter, tol, x):
    """`controllers.box_qp.solve_box_qp` step for step, into ``x``; returns a status."""
    n = g.shape[0]
    at_lower = np.zeros(n, np.bool_)
    at_upper = np.zeros(n, np.bool_)
    for i in range(n):
        x[i] = min(max(start[i] if has_start else 0.0, lower[i]), upper[i])
        at_lower[i] = x[i] <= lower[i]
        at_upper[i] = x[i] >= upper[i] and not at_lower[i]
    target = np.empty(n)
    free = np.empty(n, np.int64)
    for _ in range(max_iter):
        n_free = 0
        for i in range(n):
            if not (at_lower[i] or at_upper[i]):
                free[n_free] = i
                n_free += 1
        target[:] = x
        if n_free:
            block = np.empty((n_free, n_free))
            rhs = np.empty(n_free)
            for a in range(n_free):
                row = free[a]
                total = g[row]
                for j in range(n):
                    if at_lower[j] or at_upper[j]:
                        total += H[row, j] * x[j]
                rhs[a] = -total
                for b in range(n_free):
                    block[a, b] = H[row, free[b]]
            if not _cholesky_solve(block, rhs):
                return NOT_POSITIVE_DEFINITE
            for a in range(n_free):
                target[free[a]] = rhs[a]
        inside = True
        for i in range(n):
            if target[i] < lower[i] or target[i] > upper[i]:
                inside = False
        if not inside:
            # Ratio test: the largest t in [0, 1) keeping x + t * step inside the box.
            blocking, limit = -1, np.inf
            for i in range(n):
                step = target[i] - x[i]
                if step < -tol:
                    ratio = (lower[i] - x[i]) / step
                elif step > tol:
                    ratio = (upper[i] - x[i]) / step
                else:
                    continue
                if ratio < limit:
                    blocking, limit = i, ratio
            if blocking >= 0 and limit < 1.0:
                downwards = target[blocking] - x[blocking] < 0
                for i in range(n):
                    x[i] = x[i] + limit * (target[i] - x[i])
                if downwards:
                    x[blocking] = lower[blocking]
                    at_lower[blocking] = True
                else:
                    x[blocking] = upper[blocking]
                    at_upper[blocking] = True
                continue
        x[:] = target
        if n_free == n:
            return OK
        # Multipliers: at a lower bound the gradient must be >= 0, at an upper one <= 0.
        worst, worst_value, largest = 0, -np.inf, 1.0
        for i in range(n):
            gradient = g[i]
            for j in range(n):
                gradient += H[i, j] * x[j]
            largest = max(largest, abs(gradient))
            wrong = 0.0
            if lower[i] != upper[i]:
                if at_lower[i]:
                    wrong = -gradient
                elif at_upper[i]:
                    wrong = gradient
            if wrong > worst_value:
                worst, worst_value = i, wrong
        if worst_value <= tol * largest:
            return OK
        at_lower[worst] = at_upper[worst] = False
    return NOT_CONVERGED


def _ik_map(jacobian, task_weights, damping, out):
    """Writes (λI + JᵀS²J)⁻¹JᵀS² into ``out`` (n x m); False if not positive definite."""
    m, n = jacobian.shape
    squared = task_weights * task_weights
    hessian = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            total = damping if i == j else 0.0
            for k in range(m):
                total += jacobian[k, i] * squared[k] * jacobian[k, j]
            hessian[i, j] = total
    if not _cholesky_factor(hessian):
        return False
    column = np.empty(n)
    for k in range(m):
        for i in range(n):
            column[i] = squared[k] * jacobian[k, i]
        _cholesky_substitute(hessian, column)
        for i in range(n):
            out[i, k] = column[i]
    return True


def _cholesky_solve(matrix, rhs):
    """rhs ← matrix⁻¹ rhs by Cholesky (matrix is overwritten); False if not positive definite."""
    if not _cholesky_factor(matrix):
        return False
    _cholesky_substitute(matrix, rhs)
    return True


def _cholesky_factor(matrix):
    """The Cholesky factor L into the lower triangle of ``matrix``; False if not positive
    definite."""
    n = matrix.shape[0]
    for j in range(n):
        pivot = matrix[j, j]
        for k in range(j):
            pivot -= matrix[j, k] * matrix[j, k]
        if not pivot > 0.0:
            return False
        pivot = np.sqrt(pivot)
        matrix[j, j] = pivot
        for i in range(j + 1, n):
            total = matrix[i, j]
            for k in range(j):
                total -= matrix[i, k] * matrix[j, k]
            matrix[i, j] = total / pivot
    return True


def _cholesky_substitute(factor, rhs):
    """rhs ← (L Lᵀ)⁻¹ rhs for the factor L of `_cholesky_factor`."""
    n = rhs.shape[0]
    for i in range(n):  # L y = rhs
        total = rhs[i]
        for k in range(i):
            total -= factor[i, k] * rhs[k]
        rhs[i] = total / factor[i, i]
    for i in range(n - 1, -1, -1):  # Lᵀ x = y
        total = rhs[i]
        for k in range(i + 1, n):
            total -= factor[k, i] * rhs[k]
        rhs[i] = total / factor[i, i]
