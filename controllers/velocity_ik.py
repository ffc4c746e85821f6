"""Velocity-level inverse kinematics as a quadratic programme (thesis Eq. 4.5.2a-d, 4.5.3).

The thesis writes the IK of N_R arms as

    min_q̇  q̇ᵀ W q̇ / 2                                  (4.5.2a)
    s.t.   J(q) q̇ = ξ̇^R                                  (4.5.2b)
           θ̇⁻ <= q̇ <= θ̇⁺                                 (4.5.2c)
           -∇Γ(q)ᵀ q̇ <= log(Γ(q) - 1)                     (4.5.2d)

and says that the limits and the collision rows outrank the task. We keep the limits
hard (a box on q̇, Xia and Wang's bounds 4.5.3) and penalise the task instead of forcing
it, so the QP is always feasible; inequality rows such as (4.5.2d) are hard up to a slack
that carries a much larger penalty than the task:

    min  q̇ᵀ W q̇ / 2 + Σ_i |S_i (J_i q̇_i - ξ̇_i^R)|² / 2 + ρ |s|² / 2
    s.t. θ̇⁻ <= q̇ <= θ̇⁺,  C q̇ - s <= u,  s >= 0.

One arm is the case N_R = 1 without inequality rows; the centralized multi-arm IK stacks
arms (block-diagonal J) and adds self-collision rows through `LinearInequalities`.

Who solves it (``solver="auto"``, the default): the box QP without the rows, by
`controllers.box_qp` (exact active set, warm-started from the previous solution: tens of
microseconds). That is also the whole answer whenever its solution already satisfies every
row, because it then is feasible for the full problem with zero slack and optimal for a
relaxation of it; this holds at most steps, when the arms are far apart, so inactive rows
cost one matrix-vector product rather than a dense solve. Only when a row would be violated
does proxsuite's dense solver run (kept between calls, warm-started). The problem has a
fixed number of rows, ``n_inequalities``; fewer may be passed, the others are padded as
0 <= +inf (inactive) so that proxsuite's problem never changes size.
``solver="proxsuite"`` always uses proxsuite (for comparisons).

With ``kernel="compiled"`` (or ``COMPLIANT_DS_KERNEL=compiled``) the box QP runs in one numba
call, `controllers.box_ik_kernel` (the arms' tasks stacked block-diagonally): the same answer
to rounding, about 5 µs instead of about 40 for one arm; rows it violates go to proxsuite as
on the numpy path. numpy stays the default.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Sequence
from typing import Literal, NamedTuple

import numpy as np
import proxsuite

from controllers import box_ik_kernel
from controllers.box_qp import MAX_ITERATIONS, TOLERANCE, solve_box_qp


@dataclasses.dataclass(frozen=True)
class JointLimits:
    """Joint position limits (rad) and speed limits (rad/s) of one arm.

    ``margin`` shrinks the position limits to the conservative bounds q⁻, q⁺ of Eq. 4.5.3.
    """

    q_min: np.ndarray
    q_max: np.ndarray
    qd_max: np.ndarray
    margin: float = 0.02

    def __post_init__(self) -> None:
        q_min, q_max, qd_max = (
            np.asarray(a, dtype=float) for a in (self.q_min, self.q_max, self.qd_max)
        )
        if not (q_min.shape == q_max.shape == qd_max.shape) or q_min.ndim != 1:
            raise ValueError("q_min, q_max and qd_max must be 1-D arrays of one length")
        if not (
            np.all(np.isfinite(q_min))
            and np.all(np.isfinite(q_max))
            and np.all(np.isfinite(qd_max))
        ):
            raise ValueError("joint limits must be finite")
        if np.any(q_max - q_min <= 2 * self.margin):
            raise ValueError("every joint needs q_max - q_min > 2 * margin")
        if np.any(qd_max <= 0):
            raise ValueError("joint speed limits must be positive")
        object.__setattr__(self, "q_min", q_min)
        object.__setattr__(self, "q_max", q_max)
        object.__setattr__(self, "qd_max", qd_max)

    @property
    def n(self) -> int:
        return self.q_min.size

    @functools.cached_property
    def lower(self) -> np.ndarray:
        """Conservative lower position bound q⁻."""
        return self.q_min + self.margin

    @functools.cached_property
    def upper(self) -> np.ndarray:
        """Conservative upper position bound q⁺."""
        return self.q_max - self.margin

    @functools.cached_property
    def position_bounds(self) -> np.ndarray:
        """[q⁻; q⁺] as rows of one array (Eq. 4.5.3 computes both bounds at once)."""
        return np.stack([self.lower, self.upper])

    @functools.cached_property
    def qd_min(self) -> np.ndarray:
        """The lower speed limit q̇⁻ = -q̇⁺."""
        return -self.qd_max

    def minimum_intensify_coefficient(self) -> float:
        """Xia and Wang's lower bound on μ: max_i (q̇_i⁺ - q̇_i⁻) / (q_i⁺ - q_i⁻)."""
        return float(np.max(2 * self.qd_max / (self.upper - self.lower)))

    @staticmethod
    def stack(limits: Sequence[JointLimits]) -> JointLimits:
        """The limits of several arms as one vector (for the centralized IK)."""
        return JointLimits(
            np.concatenate([lim.q_min for lim in limits]),
            np.concatenate([lim.q_max for lim in limits]),
            np.concatenate([lim.qd_max for lim in limits]),
            margin=min(lim.margin for lim in limits),
        )


def joint_velocity_bounds(
    q: np.ndarray, limits: JointLimits, mu: float
) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 4.5.3: θ̇⁻ = max(μ(q⁻ - q), q̇⁻), θ̇⁺ = min(μ(q⁺ - q), q̇⁺).

    Both bounds are also clipped into [q̇⁻, q̇⁺], so that a joint already beyond its
    position limit is driven back at most at its speed limit and θ̇⁻ <= θ̇⁺ always holds.
    With an explicit Euler step of length dt <= 1/μ the next joint position stays inside
    [q⁻, q⁺] whenever the current one is.
    """
    # Both bounds as the rows of one array, clipped in place: four array operations instead
    # of ten (this runs at 500 Hz); elementwise, so the same bits as bound by bound.
    bounds = mu * (limits.position_bounds - q)
    np.minimum(np.maximum(bounds, limits.qd_min, out=bounds), limits.qd_max, out=bounds)
    return bounds[0], bounds[1]


DEFAULT_INTENSIFY = 10.0
"""μ of Eq. 4.5.3 (1/s) unless given (ours): a joint nears its position limit with a 0.1 s
time constant; the authors' code uses 20. Never below Xia and Wang's lower bound."""


@dataclasses.dataclass(frozen=True)
class LinearInequalities:
    """Rows C q̇ <= u, hard up to a heavily penalised slack (e.g. Eq. 4.5.2d)."""

    C: np.ndarray
    u: np.ndarray


class QPObjective(NamedTuple):
    """The joint-velocity part of the IK QP, as any QP solver would take it."""

    H: np.ndarray
    g: np.ndarray
    lower: np.ndarray
    """θ̇⁻ of Eq. 4.5.3."""
    upper: np.ndarray
    """θ̇⁺ of Eq. 4.5.3."""
    tasks: list[tuple[slice, np.ndarray, np.ndarray, np.ndarray]]
    """Per arm: (its slice of the joint vector, J, ξ̇^R, task weights S)."""


class IKSolution(NamedTuple):
    """Result of one IK solve."""

    qdot: np.ndarray
    """Joint velocities within the limits' velocity bounds."""
    task_error: float
    """|J q̇ - ξ̇^R| of the weighted, stacked task (how much tracking was given up)."""
    slack: np.ndarray
    """Violation of each inequality row (zero when all rows hold)."""
    iterations: int
    """proxsuite's iterations (0 when the box QP alone gave the answer)."""
    solved: bool
    by_box_qp: bool = False
    """The box QP's solution was the answer (it met every row, or there were none)."""


@dataclasses.dataclass(frozen=True)
class IKWeights:
    """Weights of the QP: regularisation W = damping·I, task and slack penalties."""

    damping: float = 1e-3
    position: float = 1.0
    orientation: float = 0.5
    slack: float = 1e4

    def __post_init__(self) -> None:
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            if not np.isfinite(value) or value < 0:
                raise ValueError(f"IK weight {field.name} must be finite and >= 0, got {value}")
        if self.damping <= 0:
            raise ValueError("IK damping must be > 0 so that the QP is strictly convex")


class VelocityIK:
    """The IK QP for one or several arms, solved by a warm-started proxsuite dense QP."""

    def __init__(
        self,
        limits: Sequence[JointLimits],
        task_dims: Sequence[int] | None = None,
        n_inequalities: int = 0,
        weights: IKWeights | None = None,
        mu: float | None = None,
        eps_abs: float = 1e-7,
        solver: Literal["auto", "proxsuite"] = "auto",
        kernel: Literal["numpy", "compiled"] | None = None,
    ) -> None:
        """``solver="auto"`` solves box-only QPs with `controllers.box_qp` and the others
        with proxsuite; ``"proxsuite"`` always uses proxsuite (for comparisons). ``kernel``
        (default: `box_ik_kernel.selected_kernel`) "compiled" solves a one-arm box-only
        QP in one numba call (`controllers.box_ik_kernel`), the same answer to rounding."""
        if not limits:
            raise ValueError("VelocityIK needs the limits of at least one arm")
        self.arm_limits = list(limits)
        self.limits = JointLimits.stack(self.arm_limits)
        self.task_dims = list(task_dims) if task_dims is not None else [6] * len(self.arm_limits)
        if len(self.task_dims) != len(self.arm_limits) or any(
            d not in (3, 6) for d in self.task_dims
        ):
            raise ValueError("each arm's task must be 3-D (position) or 6-D (position+orientation)")
        self.weights = weights or IKWeights()
        self.mu = max(mu or DEFAULT_INTENSIFY, self.limits.minimum_intensify_coefficient())
        self.n_q = self.limits.n
        self.n_in = n_inequalities
        if solver not in ("auto", "proxsuite"):
            raise ValueError(f"solver must be 'auto' or 'proxsuite', got {solver!r}")
        self.solver = solver
        self.box_only = solver == "auto" and not self.n_in
        self.kernel = box_ik_kernel.checked_kernel(kernel or box_ik_kernel.selected_kernel())
        # The kernel solves the box QP, the whole answer for box-only problems and, as on
        # the numpy path, whenever its solution meets every row (proxsuite otherwise).
        self._compiled = (
            box_ik_kernel.compiled_box_ik()
            if self.kernel == "compiled" and solver == "auto"
            else None
        )
        task_ends = np.cumsum(self.task_dims)
        self._task_rows = [
            slice(int(e - d), int(e)) for e, d in zip(task_ends, self.task_dims, strict=True)
        ]
        n = self.n_q + self.n_in
        self._previous: np.ndarray | None = None  # the box-only path's warm start
        self._initialised = False
        if not self.box_only:  # proxsuite's solver is built only where it may be used
            self._qp = proxsuite.proxqp.dense.QP(n, 0, self.n_in, True)
            self._qp.settings.eps_abs = eps_abs
            self._qp.settings.eps_rel = 0.0
            self._qp.settings.verbose = False
            # proxsuite's problem in buffers built once (it copies what it is given): each
            # solve writes the joints' part; the slacks' part is fixed (`_solve_proxsuite`).
            self._qp_H = np.zeros((n, n))
            self._qp_H[self.n_q :, self.n_q :] = self.weights.slack * np.eye(self.n_in)
            self._qp_g = np.zeros(n)
            self._qp_l_box = np.zeros(n)
            self._qp_u_box = np.full(n, _INACTIVE)
            self._qp_C = np.hstack([np.zeros((self.n_in, self.n_q)), -np.eye(self.n_in)])
            self._qp_c_lower = np.full(self.n_in, -_INACTIVE)
        # `_rows`' padding: rows not passed stay 0 <= +inf (inactive).
        self._padded_C = np.zeros((self.n_in, self.n_q))
        self._padded_u = np.full(self.n_in, _INACTIVE)
        ends = np.cumsum([lim.n for lim in self.arm_limits])
        self._blocks = [
            slice(int(e - lim.n), int(e)) for e, lim in zip(ends, self.arm_limits, strict=True)
        ]
        w = self.weights
        self._task_weights = [
            np.array([w.position] * 3 + [w.orientation] * (dim - 3)) for dim in self.task_dims
        ]
        self._task_weight_columns = [S[:, None] for S in self._task_weights]
        self._stacked_weights = np.concatenate(self._task_weights)
        self._stacked_jacobian = np.zeros((self._stacked_weights.size, self.n_q))
        self._arm_sizes = [lim.n for lim in self.arm_limits]
        self._regularisation = w.damping * np.eye(self.n_q)
        self._no_slack = np.zeros(self.n_in)
        self._no_slack.flags.writeable = False  # shared by every box-QP answer

    def objective(
        self, q: np.ndarray, jacobians: Sequence[np.ndarray], twists: Sequence[np.ndarray]
    ) -> QPObjective:
        """The joint-velocity part of the QP: ½ q̇ᵀHq̇ + gᵀq̇ within [θ̇⁻, θ̇⁺] (validated input).

        Args:
            q: stacked joint positions of all arms, shape (n_q,).
            jacobians: per arm, its (task_dim, n_i) Jacobian (linear rows first).
            twists: per arm, its desired task velocity ξ̇^R (linear first), shape (task_dim,).
        """
        q = np.asarray(q, dtype=float)
        if q.shape != (self.n_q,) or not np.isfinite(q).all():
            raise ValueError(f"q must be {self.n_q} finite joint positions")
        if len(jacobians) != len(self.arm_limits) or len(twists) != len(self.arm_limits):
            raise ValueError("give one Jacobian and one twist per arm")
        H = self._regularisation.copy()
        g = np.zeros(self.n_q)
        tasks = []
        for idx, J, xi, S, S_column, n in zip(
            self._blocks, jacobians, twists, self._task_weights, self._task_weight_columns,
            self._arm_sizes, strict=True,
        ):  # fmt: skip
            J = np.asarray(J, dtype=float)
            xi = np.asarray(xi, dtype=float)
            if J.shape != (S.size, n) or xi.shape != (S.size,):
                raise ValueError(f"expected a ({S.size}, {n}) Jacobian and a ({S.size},) twist")
            if not (np.isfinite(J).all() and np.isfinite(xi).all()):
                raise ValueError("Jacobian and twist must be finite")
            weighted = S_column * J
            H[idx, idx] += weighted.T @ weighted
            g[idx] -= weighted.T @ (S * xi)
            tasks.append((idx, J, xi, S))
        lower, upper = joint_velocity_bounds(q, self.limits, self.mu)
        return QPObjective(H, g, lower, upper, tasks)

    def solve(
        self,
        q: np.ndarray,
        jacobians: Sequence[np.ndarray],
        twists: Sequence[np.ndarray],
        inequalities: LinearInequalities | None = None,
    ) -> IKSolution:
        """Joint velocities that best realise each arm's task twist within the limits.

        Arguments as for `objective`, plus the rows C q̇ <= u (shape (m, n_q) with
        m <= n_inequalities; missing rows are inactive) if any were declared.
        """
        rows = self._declared_rows(inequalities)
        if self._compiled is not None:
            return self._solve_compiled(q, jacobians, twists, rows)
        objective = self.objective(q, jacobians, twists)
        lower, upper = objective.lower, objective.upper
        C_q, u_q = rows if rows is not None else (None, None)
        if self.solver == "auto":
            qdot = solve_box_qp(objective.H, objective.g, lower, upper, start=self._previous)
            self._previous = qdot
            if not self.n_in or (C_q @ qdot <= u_q).all():
                return IKSolution(qdot, _task_error(objective, qdot), self._no_slack, 0, True, True)
        return self._solve_proxsuite(objective, C_q, u_q)

    def _solve_compiled(
        self,
        q: np.ndarray,
        jacobians: Sequence[np.ndarray],
        twists: Sequence[np.ndarray],
        rows: tuple[np.ndarray, np.ndarray] | None,
    ) -> IKSolution:
        """`solve` by `box_ik_kernel` (the arms' tasks stacked block-diagonally), then, if
        one of the ``rows`` (`_declared_rows`) is violated, by proxsuite as on the numpy path
        (same checks)."""
        if len(jacobians) != len(self.arm_limits) or len(twists) != len(self.arm_limits):
            raise ValueError("give one Jacobian and one twist per arm")
        q = np.ascontiguousarray(q, dtype=float)
        if q.shape != (self.n_q,):
            raise ValueError(f"q must be {self.n_q} finite joint positions")
        for J, xi, S, n in zip(jacobians, twists, self._task_weights, self._arm_sizes, strict=True):
            if np.shape(J) != (S.size, n) or np.shape(xi) != (S.size,):
                raise ValueError(f"expected a ({S.size}, {n}) Jacobian and a ({S.size},) twist")
        if len(jacobians) == 1:
            J = np.ascontiguousarray(jacobians[0], dtype=float)
            xi = np.ascontiguousarray(twists[0], dtype=float)
        else:  # the arms' blocks into the stacked Jacobian, whose other entries stay zero
            J = self._stacked_jacobian
            for task_rows, block, J_arm in zip(
                self._task_rows, self._blocks, jacobians, strict=True
            ):
                J[task_rows, block] = J_arm
            xi = np.concatenate(twists).astype(float, copy=False)
        start = self._previous
        qdot = np.empty(self.n_q)
        status, error = self._compiled(
            q, J, xi, self._stacked_weights, self.weights.damping, self.limits.position_bounds,
            self.limits.qd_min, self.limits.qd_max, self.mu, qdot if start is None else start,
            start is not None, MAX_ITERATIONS, TOLERANCE, qdot,
        )  # fmt: skip
        if status == box_ik_kernel.NOT_FINITE:
            if not np.isfinite(q).all():
                raise ValueError(f"q must be {self.n_q} finite joint positions")
            raise ValueError("Jacobian and twist must be finite")
        if status == box_ik_kernel.NOT_CONVERGED:
            raise RuntimeError("box QP active set did not converge")
        if status == box_ik_kernel.NOT_POSITIVE_DEFINITE:
            raise ValueError("the QP's Hessian must be symmetric positive definite")
        self._previous = qdot
        if rows is not None and not np.all(rows[0] @ qdot <= rows[1]):
            return self._solve_proxsuite(self.objective(q, jacobians, twists), *rows)
        return IKSolution(qdot, error, self._no_slack, 0, True, True)

    def _declared_rows(
        self, inequalities: LinearInequalities | None
    ) -> tuple[np.ndarray, np.ndarray] | None:
        """The rows `_rows` makes of ``inequalities``, which are required exactly when the IK
        was built with rows."""
        if self.n_in:
            if inequalities is None:
                raise ValueError(f"this IK was built with {self.n_in} inequality rows: pass them")
            return self._rows(inequalities)
        if inequalities is not None:
            raise ValueError("this IK was built without inequality rows")
        return None

    def _rows(self, inequalities: LinearInequalities) -> tuple[np.ndarray, np.ndarray]:
        """The rows as a validated (n_inequalities, n_q) block, padded with inactive rows."""
        C_q = np.asarray(inequalities.C, dtype=float)
        u_q = np.asarray(inequalities.u, dtype=float)
        if (
            C_q.ndim != 2
            or C_q.shape[1] != self.n_q
            or C_q.shape[0] > self.n_in
            or u_q.shape != (C_q.shape[0],)
        ):
            raise ValueError(
                f"inequalities must be (m, {self.n_q}) and (m,) with m <= {self.n_in}, "
                f"got {C_q.shape} and {u_q.shape}"
            )
        if not (np.isfinite(C_q).all() and np.isfinite(u_q).all()):
            raise ValueError("inequality rows must be finite")
        m = C_q.shape[0]
        if m == self.n_in:
            return C_q, u_q
        padded_C, padded_u = self._padded_C, self._padded_u  # (the next call overwrites)
        padded_C[:m] = C_q
        padded_C[m:] = 0.0
        padded_u[:m] = u_q
        padded_u[m:] = _INACTIVE
        return padded_C, padded_u

    def _solve_proxsuite(
        self, objective: QPObjective, C_q: np.ndarray | None, u_q: np.ndarray | None
    ) -> IKSolution:
        lower, upper, n = objective.lower, objective.upper, self.n_q
        H, g, l_box, u_box = self._qp_H, self._qp_g, self._qp_l_box, self._qp_u_box
        H[:n, :n] = objective.H
        g[:n] = objective.g
        l_box[:n] = lower
        u_box[:n] = upper
        C = c_lower = c_upper = None
        if C_q is not None:
            C = self._qp_C
            C[:, :n] = C_q
            c_lower, c_upper = self._qp_c_lower, u_q
        if self._initialised:
            self._qp.update(H=H, g=g, C=C, l=c_lower, u=c_upper, l_box=l_box, u_box=u_box)
            self._qp.solve()
        else:
            self._qp.init(H, g, None, None, C, c_lower, c_upper, l_box, u_box)
            self._qp.solve()
            # Warm starts need a previous result: proxsuite crashes if asked for one earlier.
            self._qp.settings.initial_guess = (
                proxsuite.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
            )
            self._initialised = True
        x = np.asarray(self._qp.results.x, dtype=float)
        solved = self._qp.results.info.status == proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED
        if not np.all(np.isfinite(x)):
            x = np.zeros_like(x)
            solved = False
        # The solver meets the box to eps_abs; clip so the limits hold exactly.
        qdot = np.clip(x[: self.n_q], lower, upper)
        self._previous = qdot
        slack = np.maximum(x[self.n_q :], 0.0)
        return IKSolution(
            qdot, _task_error(objective, qdot), slack, int(self._qp.results.info.iter), bool(solved)
        )


_INACTIVE = 1e20
"""A bound proxsuite treats as absent (padding rows, the slack's upper bound)."""


def _task_error(objective: QPObjective, qdot: np.ndarray) -> float:
    """|S (J q̇ - ξ̇^R)| over all arms' tasks."""
    total = 0  # summed as ``sum`` would: the same bits as before this loop was unrolled
    for i, J, xi, S in objective.tasks:
        residual = S * (J @ qdot[i] - xi)
        total = total + (residual * residual).sum()
    return math.sqrt(total)
