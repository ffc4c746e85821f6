"""The centralized two-arm IK of thesis §4.5: one QP over both arms' 14 joint velocities.

`DualArmIK.solve` is called once per 500 Hz control step with each hand's desired twist
ξ̇^R_i (from the task DS) and returns q̇ for both arms with telemetry. It couples the arms
only through the self-collision rows of `app.sca.rows` (source ``off``, ``learned``,
``exact`` or ``pairs``), and solves with one of:

- ``"proxsuite"`` — `controllers.velocity_ik.VelocityIK`: the task softened into the cost,
  joint limits hard (Eq. 4.5.3), collision rows hard up to a heavily penalised slack; the
  box QP answers alone whenever it already satisfies the rows (exact), proxsuite otherwise.
- ``"projection"`` — `controllers.projection_qp`: the primal-dual projection DS (4.5.5) on
  the thesis' hard form of (4.5.2) (Jq̇ = ξ̇^R an equality, W = I: for a hard task the
  minimiser does not depend on W's scale), warm-started from the previous step's primal-dual
  state. When that hard problem is infeasible (a row against the limits and the task) the
  DS has no equilibrium and stops at its iteration cap: the telemetry says so.

The caller keeps MuJoCo's kinematics current (``mj_step`` or ``mj_kinematics`` +
``mj_comPos``) before each call.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Sequence
from typing import Literal, NamedTuple

import mujoco
import numpy as np
import scipy.linalg

from app.sca.geometry import ArmArmGeometry, PairDistances
from app.sca.rows import (
    BarrierParams,
    CollisionRowBuilder,
    CollisionRows,
    CollisionSource,
    PairRowParams,
)
from app.sim.robot import Arm
from controllers.projection_qp import HardQP, ProjectionDSParams, solve_projection_ds
from controllers.sca_boundary import SCABoundary
from controllers.velocity_ik import IKWeights, VelocityIK, joint_velocity_bounds

IKSolver = Literal["proxsuite", "projection"]
IK_SOLVERS: tuple[IKSolver, ...] = ("proxsuite", "projection")


@dataclasses.dataclass(frozen=True)
class DualArmIKParams:
    source: CollisionSource = "learned"
    solver: IKSolver = "proxsuite"
    weights: IKWeights = dataclasses.field(default_factory=IKWeights)
    barrier: BarrierParams = dataclasses.field(default_factory=BarrierParams)
    pairs: PairRowParams = dataclasses.field(default_factory=PairRowParams)
    projection: ProjectionDSParams = dataclasses.field(default_factory=ProjectionDSParams)
    box_first: bool = True
    """proxsuite path: try the box QP first (exact, `VelocityIK` ``solver="auto"``); False
    always runs proxsuite's dense solve (for comparisons)."""
    task_dims: tuple[int, int] = (6, 6)
    """Per hand: 3 (position) or 6 (position and orientation) task rows."""
    telemetry: bool = True
    """Also compute the Γ the source does not use (learned and exact both), after timing."""

    def __post_init__(self) -> None:
        if self.solver not in IK_SOLVERS:
            raise ValueError(f"unknown IK solver {self.solver!r}; choose one of {IK_SOLVERS}")


class DualArmTelemetry(NamedTuple):
    source: str
    solver: str
    rows: int
    """Collision rows handed to the QP this step."""
    slack: float
    """Largest slack of a collision row (proxsuite; 0 when all rows hold)."""
    gamma_learned: float
    """Γ = 1 + d̂ / d_safe of the learned clearance (nan without a boundary)."""
    gamma_exact: float
    """Γ = 1 + d / d_safe of the exact minimum distance (nan when not computed)."""
    clearance_exact: float
    """Exact minimum arm-to-arm distance (m; nan when not computed)."""
    solve_us: float
    """Row building (Γ, gradients, Jacobians) plus the QP solve (µs)."""
    iterations: int
    task_error: float
    """|J q̇ - ξ̇^R| over both hands, unweighted."""
    converged: bool


class DualArmStep(NamedTuple):
    qdot: np.ndarray
    """(14,) joint velocities, arm 0 first, within both arms' velocity bounds."""
    telemetry: DualArmTelemetry
    closest: PairDistances | None = None
    """The pair realising the exact minimum distance at this state when the step measured it
    (telemetry on, or source ``exact``), else None: callers that show it need not measure
    it again (`ArmArmGeometry.closest`)."""


class DualArmIK:
    """One QP for two arms with switchable collision source and solver."""

    def __init__(
        self,
        model: mujoco.MjModel,
        arms: Sequence[Arm],
        params: DualArmIKParams | None = None,
        boundary: SCABoundary | None = None,
        geometry: ArmArmGeometry | None = None,
    ) -> None:
        """``boundary``: the learned clearance (source A and its telemetry); ``geometry``:
        shared exact distances (built here when not given)."""
        if len(arms) != 2:
            raise ValueError(f"DualArmIK couples two arms, got {len(arms)}")
        self.model = model
        self.arms = list(arms)
        self.params = params or DualArmIKParams()
        self.boundary = boundary
        self.geometry = geometry or ArmArmGeometry(model, self.arms)
        self._limits = [arm.limits() for arm in self.arms]
        self._iks: dict[int, VelocityIK] = {}
        self._projection_start: np.ndarray | None = None
        self._learned_rows: CollisionRowBuilder | None = None  # telemetry of other sources
        self.set_source(self.params.source)

    # -- live switches (the scene's dropdowns) -----------------------------------------------
    def set_source(self, source: CollisionSource) -> None:
        self.rows = CollisionRowBuilder(
            self.model,
            self.arms,
            source,
            geometry=self.geometry,
            boundary=self.boundary,
            barrier=self.params.barrier,
            pair_params=self.params.pairs,
        )
        self.params = dataclasses.replace(self.params, source=source)
        self._projection_start = None

    def set_solver(self, solver: IKSolver) -> None:
        self.params = dataclasses.replace(self.params, solver=solver)
        self._projection_start = None

    def _velocity_ik(self) -> VelocityIK:
        n_in = self.rows.max_rows
        if n_in not in self._iks:
            self._iks[n_in] = VelocityIK(
                self._limits,
                task_dims=self.params.task_dims,
                n_inequalities=n_in,
                weights=self.params.weights,
                solver="auto" if self.params.box_first else "proxsuite",
            )
        return self._iks[n_in]

    # -- the control step ------------------------------------------------------------------
    def solve(
        self,
        data: mujoco.MjData,
        twists: Sequence[np.ndarray],
        site_jacobians: Sequence[np.ndarray] | None = None,
    ) -> DualArmStep:
        """q̇ (14,) for the desired hand twists (per arm ``task_dims[i]`` numbers, linear
        first); ``site_jacobians``: the arms' (6, 7) `Arm.jacobian` if the caller already
        computed them at this state."""
        if len(twists) != 2:
            raise ValueError("give one twist per arm")
        start = time.perf_counter_ns()
        q = np.concatenate([arm.q for arm in self.arms])
        if site_jacobians is None:
            site_jacobians = [arm.jacobian() for arm in self.arms]
        elif len(site_jacobians) != 2:
            raise ValueError("give one site Jacobian per arm")
        jacobians = [J[:dim] for J, dim in zip(site_jacobians, self.params.task_dims, strict=True)]
        rows = self.rows.build(data)
        ik = self._velocity_ik()
        if self.params.solver == "proxsuite":
            solution = ik.solve(q, jacobians, twists, rows.inequalities)
            qdot = solution.qdot
            slack = float(solution.slack.max()) if solution.slack.size else 0.0
            iterations, converged = solution.iterations, solution.solved
        else:
            qdot, iterations, converged = self._solve_projection(ik, q, jacobians, twists, rows)
            slack = 0.0
        solve_us = (time.perf_counter_ns() - start) / 1e3
        n_rows = 0 if rows.inequalities is None else len(rows.inequalities.u)
        gamma_learned = gamma_exact = clearance_exact = math.nan
        if self.params.source == "learned":
            gamma_learned = rows.gamma
        closest = rows.closest  # source B's (the pairs' minimum is exact only when close)
        if self.params.telemetry:
            if math.isnan(gamma_learned) and self.boundary is not None:
                gamma_learned = self.params.barrier.gamma(self._learned(data))
            if closest is None:
                closest = self.geometry.closest(data)
        if closest is not None:
            clearance_exact = float(closest.distance[0])
            gamma_exact = self.params.barrier.gamma(clearance_exact)
        error = math.sqrt(
            sum(
                float(((J @ qdot[7 * i : 7 * i + 7] - np.asarray(t)) ** 2).sum())
                for i, (J, t) in enumerate(zip(jacobians, twists, strict=True))
            )
        )
        telemetry = DualArmTelemetry(
            self.params.source,
            self.params.solver,
            n_rows,
            slack,
            gamma_learned,
            gamma_exact,
            clearance_exact,
            solve_us,
            iterations,
            error,
            converged,
        )
        return DualArmStep(qdot, telemetry, closest)

    def _learned(self, data: mujoco.MjData) -> float:
        if self._learned_rows is None:
            self._learned_rows = CollisionRowBuilder(
                self.model, self.arms, "learned", boundary=self.boundary
            )
        return self._learned_rows.learned_clearance(data)[0]

    def _solve_projection(
        self,
        ik: VelocityIK,
        q: np.ndarray,
        jacobians: list[np.ndarray],
        twists: Sequence[np.ndarray],
        rows: CollisionRows,
    ) -> tuple[np.ndarray, int, bool]:
        lower, upper = joint_velocity_bounds(q, ik.limits, ik.mu)
        n = ik.n_q
        G = np.zeros((self.rows.max_rows, n))
        h = np.full(self.rows.max_rows, _INACTIVE_ROW)
        if rows.inequalities is not None:
            # Each row scaled to unit norm: the same constraint, and M's norm (hence the
            # Euler step, see controllers.projection_qp) no longer grows with 1 / d_safe.
            m = len(rows.inequalities.u)
            norms = np.linalg.norm(rows.inequalities.C, axis=1)
            scale = np.where(norms > 0, norms, 1.0)
            G[:m] = rows.inequalities.C / scale[:, None]
            h[:m] = rows.inequalities.u / scale
        problem = HardQP(
            np.eye(n),
            np.zeros(n),
            scipy.linalg.block_diag(*jacobians),
            np.concatenate([np.asarray(t, dtype=float) for t in twists]),
            G,
            h,
            lower,
            upper,
        )
        result = solve_projection_ds(problem, self.params.projection, self._projection_start)
        self._projection_start = result.u
        return result.x, result.iterations, result.converged


_INACTIVE_ROW = 1e20
"""Right-hand side of a padding row (0 <= 1e20) in the projection DS: its multiplier stays 0."""
