"""The centralized two-arm IK with self-collision rows (thesis §4.5, Eq. 4.5.2d)."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from app.sca.assessment import run_trial, scripts
from app.sca.geometry import ArmArmGeometry
from app.sca.rows import (
    COLLISION_SOURCES,
    SOFT_MINIMUM_CUTOFF,
    SOFT_MINIMUM_SHARPNESS,
    BarrierParams,
    CollisionRowBuilder,
    PairRowParams,
)
from app.sca.two_arm_ik import DualArmIK, DualArmIKParams
from app.sim.scene_builder import two_arms
from app.sim.simulation import Simulation
from controllers.projection_qp import ProjectionDSParams
from controllers.velocity_ik import JointLimits, LinearInequalities, VelocityIK
from tests.finite_differences import numeric_jacobian

CROSSING_SECONDS = 2.0
"""Long enough for every script of the fixed set to bring the arms into contact without
avoidance (measured: contact within about 1 s)."""


@pytest.fixture(scope="module")
def close_arms() -> Simulation:
    """Two arms whose hands are 0.35 m apart in the shared space (kinematics only)."""
    spec, placements = two_arms()
    sim = Simulation(spec, placements)
    targets = [np.array([0.45, 0.575, 1.0]), np.array([0.45, 0.925, 1.0])]
    for _ in range(400):
        for arm, target in zip(sim.arms, targets, strict=True):
            x = arm.site_pose().position
            J = arm.jacobian()[:3]
            qdot = np.linalg.lstsq(J, np.clip(3.0 * (target - x), -0.5, 0.5), rcond=None)[0]
            arm.set_state(arm.q + qdot * 0.01)
        mujoco.mj_kinematics(sim.model, sim.data)
        mujoco.mj_comPos(sim.model, sim.data)
    return sim


def _set_q(sim: Simulation, q: np.ndarray) -> None:
    for i, arm in enumerate(sim.arms):
        arm.set_state(q[7 * i : 7 * i + 7])
    mujoco.mj_kinematics(sim.model, sim.data)
    mujoco.mj_comPos(sim.model, sim.data)


def test_barrier_keeps_the_level_gamma_two_at_the_kept_clearance() -> None:
    barrier = BarrierParams(safe_distance=0.05, gain=10.0)
    assert barrier.gamma(0.0) == 1.0  # contact is the thesis' boundary Γ = 1 (Eq. 4.5.1)
    assert barrier.gamma(0.05) == 2.0
    assert barrier.right_hand_side(2.0) == 0.0  # the row forbids approach exactly there
    assert barrier.right_hand_side(3.0) == pytest.approx(10 * math.log(2))
    # Inside the boundary the right-hand side is the clamped large negative number.
    assert barrier.right_hand_side(0.5) == pytest.approx(10 * math.log(0.2))
    assert barrier.right_hand_side(0.5) == barrier.right_hand_side(1.2)


def test_exact_row_is_the_gradient_of_the_soft_minimum_distance(close_arms, rng) -> None:
    """Source B: the row is -∇Γᵀ of the soft minimum d_β of the exact pair distances, which
    lies between d_min - ln(k)/β (k pairs kept) and d_min; the reported clearance is d_min."""
    sim = close_arms
    geometry = ArmArmGeometry(sim.model, sim.arms)
    builder = CollisionRowBuilder(sim.model, sim.arms, "exact", geometry=geometry)
    q0 = np.concatenate([arm.q for arm in sim.arms])
    checked = 0
    for _ in range(10):
        q = q0 + rng.uniform(-0.1, 0.1, 14)
        _set_q(sim, q)
        rows = builder.build(sim.data)
        if not 0.0 < rows.clearance < 0.3:
            continue
        closest, soft, _ = builder.soft_minimum(sim.data)
        minimum = float(closest.distance[0])
        assert rows.clearance == minimum == pytest.approx(geometry.minimum(sim.data))
        for field, expected in zip(rows.closest, closest, strict=True):  # the row's own pair
            np.testing.assert_array_equal(field, expected)
        pairs = geometry.distances(sim.data, exact_within=minimum + SOFT_MINIMUM_CUTOFF)
        kept = int(np.sum(pairs.exact & (pairs.distance < minimum + SOFT_MINIMUM_CUTOFF)))
        assert minimum - math.log(kept) / SOFT_MINIMUM_SHARPNESS - 1e-12 <= soft <= minimum
        assert rows.gamma == pytest.approx(1 + soft / builder.barrier.safe_distance)

        def soft_distance(x: np.ndarray) -> float:
            _set_q(sim, x)
            return builder.soft_minimum(sim.data)[1]

        numeric = numeric_jacobian(soft_distance, q, step=1e-6)
        _set_q(sim, q)
        # The row is -∇Γᵀ = -∇d_β / d_safe.
        analytic = -rows.inequalities.C[0] * builder.barrier.safe_distance
        np.testing.assert_allclose(analytic, numeric, atol=1e-5)
        checked += 1
    assert checked >= 5


def test_pair_rows_are_mink_rows_of_the_closest_pairs_within_the_cap(close_arms) -> None:
    sim = close_arms
    _set_q(sim, np.concatenate([arm.q for arm in sim.arms]))
    params = PairRowParams(max_rows=4, detection_distance=0.2)
    builder = CollisionRowBuilder(sim.model, sim.arms, "pairs", pair_params=params)
    rows = builder.build(sim.data)
    pairs = builder.geometry.distances(sim.data, exact_within=0.25)
    close = np.sort(pairs.distance[pairs.distance < 0.25])
    assert len(close) > 4, "the fixture must have more close pairs than the cap"
    C, u = rows.inequalities.C, rows.inequalities.u
    assert C.shape == (4, 14)
    np.testing.assert_allclose(u, 0.85 * np.maximum(close[:4] - 0.05, 0) / 0.002, rtol=1e-9)
    assert rows.clearance == pytest.approx(close[0])


def test_box_first_path_equals_proxsuite_with_rows(rng) -> None:
    """Where the box QP already meets the rows its answer is optimal for the full QP."""
    limits = JointLimits(-np.ones(14) * 3, np.ones(14) * 3, np.ones(14) * 1.5)
    auto = VelocityIK([limits], task_dims=[6], n_inequalities=3)
    prox = VelocityIK([limits], task_dims=[6], n_inequalities=3, solver="proxsuite")
    rho = auto.weights.slack
    by_box = 0
    for _ in range(100):
        q = rng.uniform(-2.5, 2.5, 14)
        J, twist = rng.normal(size=(6, 14)), rng.normal(size=6)
        rows = LinearInequalities(rng.normal(size=(3, 14)), rng.uniform(-1.0, 2.0, 3))
        qp = auto.objective(q, [J], [twist])
        costs = []
        for ik in (auto, prox):
            solution = ik.solve(q, [J], [twist], rows)
            by_box += solution.by_box_qp
            x, s = solution.qdot, solution.slack
            assert np.all(x >= qp.lower) and np.all(x <= qp.upper)
            assert np.all(rows.C @ x - s <= rows.u + 1e-6)
            costs.append(0.5 * x @ qp.H @ x + qp.g @ x + 0.5 * rho * s @ s)
        # proxsuite stops at eps_abs (see test_velocity_ik): equal up to its tolerance.
        assert costs[0] == pytest.approx(costs[1], rel=1e-3, abs=1e-5)
    assert 10 < by_box < 90, "both paths must be exercised"


def test_fewer_rows_than_declared_are_inactive(rng) -> None:
    limits = JointLimits(-np.ones(7) * 3, np.ones(7) * 3, np.ones(7) * 1.5)
    ik = VelocityIK([limits], n_inequalities=8, solver="proxsuite")
    free = VelocityIK([limits])
    J, twist = rng.normal(size=(6, 7)), rng.normal(size=6)
    none = LinearInequalities(np.zeros((0, 7)), np.zeros(0))
    np.testing.assert_allclose(
        ik.solve(np.zeros(7), [J], [twist], none).qdot,
        free.solve(np.zeros(7), [J], [twist]).qdot,
        atol=1e-4,
    )
    with pytest.raises(ValueError, match="m <= 8"):
        ik.solve(np.zeros(7), [J], [twist], LinearInequalities(np.zeros((9, 7)), np.zeros(9)))


@pytest.fixture(scope="module")
def crossing_runs() -> list[dict]:
    """The fixed set: one script of each kind with every source."""
    return [
        run_trial(kind, seed, source, seconds=CROSSING_SECONDS).as_json()
        for kind, seed in scripts(4, 0)
        for source in COLLISION_SOURCES
    ]


def test_without_avoidance_most_crossing_scripts_penetrate(crossing_runs) -> None:
    off = [r for r in crossing_runs if r["source"] == "off"]
    assert sum(r["penetrated"] for r in off) >= len(off) / 2


@pytest.mark.parametrize("source", ["learned", "exact", "pairs"])
def test_with_avoidance_no_crossing_script_penetrates(crossing_runs, source) -> None:
    runs = [r for r in crossing_runs if r["source"] == source]
    assert runs and not any(r["penetrated"] for r in runs), runs
    assert all(r["finite"] for r in runs)


def test_the_qp_never_leaves_the_joint_limits(crossing_runs) -> None:
    assert all(r["min_joint_limit_margin_rad"] >= 0.0 for r in crossing_runs)


def test_projection_solver_and_live_switches(close_arms) -> None:
    sim = close_arms
    _set_q(sim, np.concatenate([arm.q for arm in sim.arms]))
    ik = DualArmIK(
        sim.model,
        sim.arms,
        DualArmIKParams(
            source="exact",
            solver="projection",
            task_dims=(3, 3),
            pairs=PairRowParams(detection_distance=0.2),
            projection=ProjectionDSParams(max_iterations=50_000),
        ),
    )
    twists = [np.array([0.0, 0.0, 0.1]), np.array([0.0, 0.0, 0.1])]  # both hands up
    step = ik.solve(sim.data, twists)
    tel = step.telemetry
    assert tel.rows == 1 and tel.converged
    # The hard task holds at the KKT point of the feasible problem.
    assert tel.task_error < 1e-3
    ik.set_solver("proxsuite")
    ik.set_source("pairs")
    step = ik.solve(sim.data, twists)
    assert step.telemetry.source == "pairs" and step.telemetry.solver == "proxsuite"
    assert 1 <= step.telemetry.rows <= PairRowParams().max_rows
    ik.set_source("off")
    assert ik.solve(sim.data, twists).telemetry.rows == 0
    with pytest.raises(ValueError, match="collision source"):
        ik.set_source("magic")
