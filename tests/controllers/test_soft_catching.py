"""Soft catching (thesis Chapter 3): Theorem 1, Proposition 1, the softness step,
prediction, workspace and fingers."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import linprog

from app.sim.learned_models import load_catching_ds, load_catching_workspace
from controllers import lpv
from controllers.fingers import FingerParams, closure_target, step_closure
from controllers.soft_catching import (
    KinematicLimits,
    ObjectState,
    SoftCatchingDS,
    SoftnessParams,
    ViolationLines,
    ik_map,
    joint_space_limits,
    maximise_softness,
    named_rows,
    smallest_upsilon,
    softness_rows,
)
from controllers.trajectory_prediction import GRAVITY, BallisticPredictor, PredictionParams
from controllers.velocity_ik import IKWeights, JointLimits, VelocityIK
from controllers.workspace import WorkspaceRegion, fit_workspace


@pytest.fixture(scope="module")
def catching_ds() -> SoftCatchingDS:
    return SoftCatchingDS(load_catching_ds())


def _gamma_profile(kind: str, t: float) -> tuple[float, float, float]:
    if kind == "constant":
        return 0.6, 0.0, 0.0
    s = np.tanh(t - 2.0)
    sech2 = 1.0 - s * s
    return 0.5 + 0.3 * s, 0.3 * sech2, -0.6 * sech2 * s


@pytest.mark.parametrize("kind", ["constant", "varying"])
def test_theorem_1_hand_converges_to_the_virtual_target(catching_ds, rng, kind) -> None:
    for _ in range(5):
        xi, xi_dot = rng.uniform(-0.5, 0.5, 3), rng.uniform(-0.5, 0.5, 3)
        p0, v0, acc = rng.uniform(-1, 1, 3), rng.uniform(-1, 1, 3), rng.uniform(-0.3, 0.3, 3)
        dt = 0.0005
        for i in range(int(8.0 / dt)):
            t = i * dt
            obj = ObjectState(p0 + v0 * t + 0.5 * acc * t * t, v0 + acc * t, acc)
            gamma, gamma_dot, gamma_ddot = _gamma_profile(kind, t)
            xi_ddot = catching_ds.acceleration(xi, xi_dot, obj, gamma, gamma_dot, gamma_ddot)
            xi_dot = xi_dot + dt * xi_ddot
            xi = xi + dt * xi_dot
        np.testing.assert_allclose(xi, gamma * obj.position, atol=2e-3)
        np.testing.assert_allclose(
            xi_dot, gamma * obj.velocity + gamma_dot * obj.position, atol=5e-3
        )


@pytest.mark.parametrize("kind", ["constant", "varying"])
def test_proposition_1_on_the_1d_example_of_eq_3_3_10(kind) -> None:
    ds = SoftCatchingDS(lpv.linear(A1=-36.0, A2=-12.0))
    t_star = (-1.0 + np.sqrt(1.0 + 4 * 0.05 * 3.0)) / (2 * 0.05)  # ξ°(T*) = 0
    for gamma_scale in (0.2, 0.5, 0.8):
        xi, xi_dot = np.array([2.0]), np.array([0.0])
        dt = 1e-4
        steps = round(t_star / dt)
        for i in range(steps):
            t = i * dt
            obj = ObjectState(
                np.array([-3.0 + t + 0.05 * t * t]), np.array([1.0 + 0.1 * t]), np.array([0.1])
            )
            g, gd, gdd = _gamma_profile(kind, t)
            if kind == "constant":
                g = gamma_scale
            xi_dot = xi_dot + dt * ds.acceleration(xi, xi_dot, obj, g, gd, gdd)
            xi = xi + dt * xi_dot
        object_speed = 1.0 + 0.1 * t_star
        assert abs(xi[0]) < 5e-3, "the hand meets the object at the origin on time"
        assert xi_dot[0] == pytest.approx(g * object_speed, abs=2e-2)


def _random_problem(rng: np.random.Generator, catching_ds: SoftCatchingDS):
    xi, xi_dot = rng.uniform(-0.4, 0.4, 3), rng.uniform(-1.5, 1.5, 3)
    obj = ObjectState(rng.uniform(-1, 1, 3), rng.uniform(-4, 4, 3), GRAVITY.copy())
    gamma, gamma_dot = rng.uniform(0.05, 0.95), rng.uniform(-0.9, 0.9)
    qd_max = rng.uniform(1.0, 3.0, 7)
    limits = KinematicLimits(
        rng.uniform(-0.7, 0.7, (7, 3)), rng.uniform(-0.5, 0.5, 7), -qd_max, qd_max,
        rng.uniform(-0.7, 0.7, (7, 3)), rng.uniform(-5.0, 5.0, 7), rng.uniform(5.0, 60.0, 7),
    )  # fmt: skip
    radius = rng.uniform(0.3, 1.0)
    return xi, xi_dot, obj, gamma, gamma_dot, limits, radius


def _worst_violation(rows, s: float) -> float:
    return max(
        max(r.c + r.d * s - r.hi, r.lo - r.c - r.d * s, 0.0) / (0.5 * (r.hi - r.lo)) for r in rows
    )


def test_softness_step_matches_brute_force_or_violates_the_arm_least(catching_ds, rng) -> None:
    """Where the joints' rows can be met: every row holds and γ̈ is the largest feasible one
    (Table 3.1). Where they cannot: no γ̈ of Alg-1-1/1-2 violates them less."""
    params = SoftnessParams(upsilon=5.0)
    dt = params.dt
    feasible_cases = infeasible_cases = 0
    for _ in range(150):
        xi, xi_dot, obj, gamma, gamma_dot, limits, radius = _random_problem(rng, catching_ds)

        def feasible(x, radius=radius):
            return np.linalg.norm(x, axis=-1) <= radius

        step = maximise_softness(
            catching_ds, xi, xi_dot, obj, gamma, gamma_dot, limits, params, feasible
        )
        table = softness_rows(catching_ds, xi, xi_dot, obj, gamma, gamma_dot, limits, params)
        rows, a, b = named_rows(table), table.a, table.b
        assert params.gamma_min - 1e-12 <= step.gamma <= params.gamma_max + 1e-12
        assert abs(step.gamma_dot) <= params.upsilon + 1e-9
        np.testing.assert_allclose(step.xi_ddot, a + b * step.gamma_ddot)
        # ξ̈[i+1] = a + bγ̈ is Eq. 3.3.5 evaluated at the updated γ, γ̇ and γ̈.
        trial = rng.uniform(-300.0, 300.0)
        direct = catching_ds.acceleration(
            xi, xi_dot, obj, gamma + gamma_dot * dt + dt * dt * trial, gamma_dot + dt * trial, trial
        )
        np.testing.assert_allclose(a + b * trial, direct, rtol=1e-10, atol=1e-9)
        # Brute force over γ̈ on a fine grid of the Alg-1-1/1-2 interval.
        lo = max(
            (params.gamma_min - gamma - gamma_dot * dt) / dt**2, (-params.upsilon - gamma_dot) / dt
        )
        hi = min(
            (params.gamma_max - gamma - gamma_dot * dt) / dt**2, (params.upsilon - gamma_dot) / dt
        )
        grid = np.linspace(lo, hi, 4001)
        kinematic = rows[2:]
        ok = np.ones_like(grid, dtype=bool)
        for row in kinematic:
            values = row.c + row.d * grid
            ok &= (values >= row.lo - 1e-9) & (values <= row.hi + 1e-9)
        if not step.dropped:
            feasible_cases += 1
            for row in rows:
                value = row.c + row.d * step.gamma_ddot
                assert row.lo - 1e-6 <= value <= row.hi + 1e-6, row.name
            positions = xi + dt * (xi_dot[None] + dt * (a[None] + np.outer(grid, b)))
            inside = np.linalg.norm(positions, axis=1) <= radius
            if np.any(ok & inside):
                best = grid[ok & inside].max()
                assert step.gamma_ddot == pytest.approx(best, abs=2 * (hi - lo) / 4000 + 1e-6)
        elif not np.any(ok) and step.binding.endswith("(violated)"):
            infeasible_cases += 1
            chosen = _worst_violation(kinematic, step.gamma_ddot)
            assert chosen <= min(_worst_violation(kinematic, s) for s in grid[::10]) + 1e-9
    assert feasible_cases > 10 and infeasible_cases > 10


def test_softness_step_is_the_solution_of_the_general_linear_program(catching_ds, rng) -> None:
    """The interval intersection solves Table 3.1 as a general LP solver (HiGHS) does: where
    every row can be met, the largest γ̈ that meets them; where the joints' rows cannot, the
    least largest relative violation over Alg-1-1/1-2's interval (min t s.t. p + qγ̈ <= t,
    t >= 0, the lines of `ViolationLines`)."""
    params = SoftnessParams(upsilon=5.0)
    feasible_cases = infeasible_cases = 0
    for _ in range(300):
        xi, xi_dot, obj, gamma, gamma_dot, limits, _ = _random_problem(rng, catching_ds)
        step = maximise_softness(catching_ds, xi, xi_dot, obj, gamma, gamma_dot, limits, params)
        table = softness_rows(catching_ds, xi, xi_dot, obj, gamma, gamma_dot, limits, params)
        if not step.dropped:
            feasible_cases += 1
            upper = np.concatenate([table.d, -table.d])[:, None]
            bound = np.concatenate([table.hi - table.c, table.c - table.lo])
            lp = linprog([-1.0], A_ub=upper, b_ub=bound, bounds=[(None, None)], method="highs")
            assert lp.status == 0
            assert step.gamma_ddot == pytest.approx(lp.x[0], rel=1e-9, abs=1e-9)
            continue
        infeasible_cases += 1
        assert step.binding.endswith("(violated)")
        two = slice(0, 2)
        with np.errstate(divide="ignore"):
            ends = np.sort([(table.lo[two] - table.c[two]) / table.d[two],
                            (table.hi[two] - table.c[two]) / table.d[two]], axis=0)  # fmt: skip
        interval = (ends[0].max(), ends[1].min())
        lines = ViolationLines.of(table, slice(2, None))
        # variables (γ̈, t): minimise t with p + q γ̈ - t <= 0
        upper = np.column_stack([lines.q, -np.ones_like(lines.q)])
        lp = linprog([0.0, 1.0], A_ub=upper, b_ub=-lines.p, bounds=[interval, (0.0, None)],
                     method="highs")  # fmt: skip
        assert lp.status == 0
        worst = float(lines.row_violations(step.gamma_ddot).max())
        assert worst == pytest.approx(lp.fun, rel=1e-9, abs=1e-9)
    assert feasible_cases > 20 and infeasible_cases > 20


def test_compiled_softness_step_agrees_with_the_numpy_path(catching_ds, rng) -> None:
    """`controllers.softness_kernel`: the same γ̈ to rounding, the same binding constraint and
    dropped rows, where the rows can be met and where the arm's cannot, with the workspace
    binding or not, without joint rows, and with the DS sped up (κ ≠ 1: the scheduled
    matrices the kernel computes itself)."""
    params = SoftnessParams(upsilon=5.0)
    none = np.zeros((0, 3)), np.zeros(0), np.zeros(0), np.zeros(0)
    no_joints = KinematicLimits(*none, *none[:2], np.zeros(0))
    faster = SoftCatchingDS(catching_ds.model, speed_factor=1.6)
    bindings = set()
    for i in range(300):
        xi, xi_dot, obj, gamma, gamma_dot, limits, radius = _random_problem(rng, catching_ds)
        ds = faster if i % 4 == 1 else catching_ds
        if i % 20 == 0:
            limits = no_joints
        if i % 3 == 0:  # the workspace's edge through ξ[i+1] at γ̈ = 0: Alg-1-8 may bind
            a = softness_rows(ds, xi, xi_dot, obj, gamma, gamma_dot, limits, params).a
            radius = np.linalg.norm(xi + params.dt * (xi_dot + params.dt * a))

        def feasible(x, radius=radius):
            return np.linalg.norm(x, axis=-1) <= radius

        problem = (ds, xi, xi_dot, obj, gamma, gamma_dot, limits, params, feasible)
        reference = maximise_softness(*problem)
        compiled = maximise_softness(*problem, kernel="compiled")
        assert compiled.binding == reference.binding
        assert compiled.dropped == reference.dropped
        assert compiled.gamma_ddot == pytest.approx(reference.gamma_ddot, rel=1e-9, abs=1e-9)
        np.testing.assert_allclose(compiled.xi_ddot, reference.xi_ddot, rtol=1e-9, atol=1e-9)
        bindings.add(reference.binding.split(" joint")[0].split(" (")[0])
        bindings.add("violated" if reference.binding.endswith("(violated)") else "met")
    assert {"alg-1-6", "alg-1-7", "workspace", "violated", "met"} <= bindings, bindings


def test_compiled_softness_step_tests_a_workspace_region_in_its_call(catching_ds, rng) -> None:
    """With a `WorkspaceRegion` (the arm's workspace seen from the intercept point) the
    compiled step tests ξ[i+1] at the largest γ̈ in its own call: the same choice and binding
    as the numpy path with the same region, the workspace binding or not."""
    workspace = load_catching_workspace()
    base = np.array([0.1, -0.2, 0.3])
    params = SoftnessParams(upsilon=5.0)
    bindings = set()
    for _ in range(200):
        xi, xi_dot, obj, gamma, gamma_dot, limits, _ = _random_problem(rng, catching_ds)
        direction = rng.normal(size=3)
        # intercept points inside the workspace and out to its edge, so Alg-1-8 may bind
        centre = workspace.gmm.means[rng.integers(len(workspace.gmm.means))]
        origin = base + centre + rng.uniform(0.0, 0.6) * direction / np.linalg.norm(direction)
        problem = (catching_ds, xi, xi_dot, obj, gamma, gamma_dot, limits, params)
        reference = maximise_softness(*problem, WorkspaceRegion(workspace, origin, base))
        region = WorkspaceRegion(workspace, origin, base, "compiled")
        compiled = maximise_softness(*problem, region, kernel="compiled")
        assert compiled.binding == reference.binding
        assert compiled.gamma_ddot == pytest.approx(reference.gamma_ddot, rel=1e-7, abs=1e-7)
        points = rng.uniform(-1.0, 1.0, (5, 3))
        np.testing.assert_array_equal(region(points), workspace.contains(points + origin - base))
        bindings.add("workspace" if "workspace" in reference.binding else "rows")
    assert bindings == {"workspace", "rows"}


def test_compiled_joint_rows_agree_with_the_numpy_path(rng) -> None:
    """`joint_space_limits` with ``kernel="compiled"``: the same rows to rounding."""
    for _ in range(50):
        args = (rng.uniform(-1, 1, (7, 6)), rng.uniform(-2, 2, (3, 7)), rng.uniform(-2, 2, 7),
                rng.uniform(-5, 5, 3), -np.ones(7), np.ones(7), np.full(7, 40.0))  # fmt: skip
        expected = joint_space_limits(*args)
        for got, want in zip(joint_space_limits(*args, "compiled"), expected, strict=True):
            np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)


def test_compiled_ik_map_agrees_with_the_numpy_path(rng) -> None:
    """`box_ik_kernel.ik_map`: the same map to rounding, near-singular Jacobians included;
    no damping is refused."""
    task = np.array([1.0] * 3 + [0.3] * 3)
    for i in range(50):
        jac = rng.uniform(-1.0, 1.0, (6, 7))
        if i % 5 == 0:  # two rows almost parallel: the damping carries the Hessian
            jac[1] = jac[0] + 1e-9
        reference = ik_map(jac, task, 1e-3)
        np.testing.assert_allclose(ik_map(jac, task, 1e-3, "compiled"), reference,
                                   rtol=1e-7, atol=1e-9 * np.abs(reference).max())  # fmt: skip
    with pytest.raises(ValueError, match="positive definite"):
        ik_map(np.zeros((6, 7)), task, 0.0, "compiled")
    with pytest.raises(ValueError, match="kernel must be"):
        ik_map(jac, task, 1e-3, "fast")


def test_ik_map_is_the_ik_solution_when_no_bound_is_active(rng) -> None:
    weights = IKWeights()
    ik = VelocityIK(
        [JointLimits(np.full(7, -3.0), np.full(7, 3.0), np.full(7, 50.0))], weights=weights
    )
    task = np.array([weights.position] * 3 + [weights.orientation] * 3)
    for _ in range(20):
        jac = rng.uniform(-1.0, 1.0, (6, 7))
        twist = rng.uniform(-0.3, 0.3, 6)
        expected = ik.solve(np.zeros(7), [jac], [twist]).qdot
        np.testing.assert_allclose(ik_map(jac, task, weights.damping) @ twist, expected, atol=1e-8)


def test_joint_rows_are_the_joint_motion_of_the_generated_motion(rng) -> None:
    """Alg-1-6/7 rows evaluate to M(ξ̇; ω) and M_lin(ξ̈ - J̇q̇): the joint velocities the IK
    would command for the generated motion and their accelerations."""
    ik = rng.uniform(-1.0, 1.0, (7, 6))
    jdot, qd, omega = rng.uniform(-1, 1, (3, 7)), rng.uniform(-1, 1, 7), rng.uniform(-1, 1, 3)
    bound = np.full(7, 2.0)
    limits = joint_space_limits(ik, jdot, qd, omega, -bound, bound, np.full(7, 10.0))
    xi_dot, xi_ddot = rng.uniform(-1, 1, 3), rng.uniform(-5, 5, 3)
    np.testing.assert_allclose(
        limits.velocity_gain @ xi_dot + limits.velocity_offset,
        ik @ np.concatenate([xi_dot, omega]),
    )
    np.testing.assert_allclose(
        limits.acceleration_gain @ xi_ddot + limits.acceleration_offset,
        ik[:, :3] @ (xi_ddot - jdot @ qd),
    )


def test_softness_params_refuse_gamma_outside_the_open_unit_interval() -> None:
    for bad in (0.0, 1.0, 1.5, -0.2, float("nan")):
        with pytest.raises(ValueError):
            SoftnessParams(gamma0=bad)
    with pytest.raises(ValueError):
        SoftnessParams(upsilon=0.0)


def _ballistic(p0: np.ndarray, v0: np.ndarray, t: np.ndarray) -> np.ndarray:
    return p0 + np.outer(t, v0) + 0.5 * np.outer(t * t, GRAVITY)


def test_prediction_of_a_noiseless_throw_is_exact() -> None:
    p0, v0 = np.array([2.0, 0.1, 1.4]), np.array([-3.5, -0.2, 1.8])
    predictor = BallisticPredictor(PredictionParams(start_distance=0.4))
    times = np.arange(0, 0.2, 1 / 240)
    ready = [predictor.add(t, p) for t, p in zip(times, _ballistic(p0, v0, times), strict=True)]
    assert not ready[0] and ready[-1] and predictor.ready
    future = np.linspace(0.2, 0.6, 20)
    np.testing.assert_allclose(predictor.state(future)[0], _ballistic(p0, v0, future), atol=1e-3)


def test_noisy_prediction_keeps_the_intercept_point_within_a_centimetre(rng) -> None:
    p0, v0 = np.array([2.0, 0.1, 1.4]), np.array([-3.5, -0.2, 1.8])

    def feasible(points):
        return np.linalg.norm(points - np.array([0.5, 0.0, 1.5]), axis=-1) < 0.35

    exact, noisy = BallisticPredictor(), BallisticPredictor()
    previous_exact = previous_noisy = None
    hand = np.array([0.5, 0.0, 1.5])
    for t in np.arange(0, 0.35, 1 / 240):
        position = _ballistic(p0, v0, np.array([t]))[0]
        noise = rng.uniform(-0.002, 0.002, 3)
        if exact.add(t, position):
            previous_exact = exact.choose_intercept(t, feasible, hand, previous_exact)
        if noisy.add(t, position + noise):
            previous_noisy = noisy.choose_intercept(t, feasible, hand, previous_noisy)
    assert previous_exact is not None and previous_noisy is not None
    assert noisy.updates > 25  # re-predicted at every measurement
    truth = _ballistic(p0, v0, np.array([previous_noisy.time]))[0]
    assert np.linalg.norm(previous_noisy.position - truth) < 0.01
    assert np.linalg.norm(previous_noisy.position - previous_exact.position) < 0.01


def test_windowed_intercept_search_equals_the_whole_horizon(rng) -> None:
    """Re-choosing near the previous intercept time finds what a search of the whole path
    finds, on random noisy throws through a ball-shaped workspace."""
    centre = np.array([0.5, 0.0, 1.2])

    def feasible(points):
        return np.linalg.norm(points - centre, axis=-1) < 0.4

    for _ in range(20):
        p0 = np.array([2.0, 0.0, 1.2]) + rng.uniform(-0.2, 0.2, 3)
        aim = centre + rng.uniform(-0.3, 0.3, 3)
        flight = rng.uniform(0.35, 0.5)
        v0 = (aim - p0 - 0.5 * GRAVITY * flight**2) / flight
        windowed, whole = (
            BallisticPredictor(),
            BallisticPredictor(PredictionParams(search_window=5.0)),
        )
        a = b = None
        for t in np.arange(0, flight, 1 / 240):
            position = _ballistic(p0, v0, np.array([t]))[0] + rng.uniform(-0.004, 0.004, 3)
            if windowed.add(t, position) & whole.add(t, position):
                a = windowed.choose_intercept(t, feasible, centre, a)
                b = whole.choose_intercept(t, feasible, centre, b)
                assert (a is None) == (b is None)
                if a is not None:
                    np.testing.assert_allclose(a.position, b.position, atol=1e-9)


def test_prediction_refuses_bad_measurements() -> None:
    predictor = BallisticPredictor()
    with pytest.raises(ValueError):
        predictor.add(0.0, np.array([np.nan, 0.0, 0.0]))
    predictor.add(0.1, np.zeros(3))
    with pytest.raises(ValueError, match="increasing"):
        predictor.add(0.05, np.zeros(3))


def test_workspace_threshold_keeps_99_percent_of_its_points(rng) -> None:
    points = rng.uniform([-0.5, -0.5, 0.0], [0.5, 0.5, 1.0], size=(3000, 3))
    model = fit_workspace(points, seed=0, max_components=4)
    assert np.mean(model.contains(points)) == pytest.approx(0.99, abs=0.002)
    assert not model.contains(np.array([3.0, 0.0, 0.5]))
    assert not model.contains(np.array([np.nan, 0.0, 0.5]))
    with pytest.raises(ValueError):
        fit_workspace(points[:, :2])


def test_compiled_workspace_test_agrees_with_the_numpy_path(rng) -> None:
    """`controllers.gmm_kernel`: the catching arm's workspace (Alg-1-8) gives the same answer
    for points all around it, one point or a batch, and refuses the same bad input; the
    log-likelihoods of the points it might disagree on lie within rounding of log δ."""
    model = load_catching_workspace()
    points = rng.uniform([-1.2, -1.2, -0.4], [1.2, 1.2, 1.6], size=(4000, 3))
    points[:3] = [np.nan, 0.0, 0.5], [np.inf, 0.0, 0.5], [-np.inf, np.inf, 0.0]
    compiled = model.contains(points, kernel="compiled")
    with np.errstate(invalid="ignore"):  # inf - inf in the numpy path's matmul
        reference = model.contains(points)
    assert 0.1 < reference.mean() < 0.9  # both sides of the boundary are sampled
    differing = np.flatnonzero(compiled != reference)
    gap = np.abs(np.asarray(model.log_likelihood(points[differing])) - model.log_threshold)
    assert np.all(gap < 1e-9), gap
    assert not compiled[:3].any()
    assert model.contains(points[10], kernel="compiled") is bool(reference[10])
    with pytest.raises(ValueError, match="3 coordinates"):
        model.contains(np.zeros((2, 2)), kernel="compiled")
    with pytest.raises(ValueError, match="kernel must be"):
        model.contains(points, kernel="fast")


def test_fingers_close_as_the_object_arrives_in_about_a_tenth_and_reopen() -> None:
    params = FingerParams()
    assert closure_target(0.01, params) == 1.0 and closure_target(params.d_open, params) == 0.0
    closure = 0.0
    for distance in np.linspace(0.6, params.d_open, 100):  # approaching: still open
        closure = step_closure(closure, distance, 0.002, params)
    assert closure == 0.0
    for _ in range(25):  # 0.05 s with the object in the hand: closing, not closed
        closure = step_closure(closure, 0.02, 0.002, params)
    assert 0.3 < closure <= 0.5 + 1e-12
    for _ in range(50):  # 0.15 s in all: closed
        closure = step_closure(closure, 0.02, 0.002, params)
    assert closure > 0.95
    for _ in range(100):
        closure = step_closure(closure, 0.6, 0.002, params)
    assert closure < 0.05
    assert step_closure(0.5, float("nan"), 0.002, params) < 0.5


def test_a_ballistic_throw_reaches_its_target_after_its_flight_time(rng) -> None:
    from controllers.trajectory_prediction import ballistic_throw

    for _ in range(50):
        start, target = rng.uniform(-3.0, 3.0, (2, 3))
        flight = float(rng.uniform(0.1, 1.5))
        throw = ballistic_throw(start, target, flight)
        landed = throw.position + throw.velocity * flight + 0.5 * GRAVITY * flight**2
        np.testing.assert_allclose(landed, target, atol=1e-12)
        assert throw.flight_time == flight
    with pytest.raises(ValueError, match="positive flight time"):
        ballistic_throw(np.zeros(3), np.ones(3), 0.0)
    with pytest.raises(ValueError, match="finite points"):
        ballistic_throw(np.array([np.nan, 0.0, 0.0]), np.ones(3), 0.5)


def test_default_upsilon_lets_gamma_reach_table_3_5_in_the_thesis_flight_time() -> None:
    """With no joint row (none binds), the softness step from γ(0) = 0.2, γ̇(0) = 0 is set
    by Alg-1-2 alone: γ reaches 0.67 after 0.32 s and not a step sooner."""
    params = SoftnessParams()
    assert params.upsilon == pytest.approx(smallest_upsilon(0.2, 0.67, 0.32))
    ds = SoftCatchingDS(lpv.linear(A1=-36.0, A2=-12.0))
    none = np.zeros((0, 1)), np.zeros(0), np.zeros(0), np.zeros(0)
    limits = KinematicLimits(*none, *none[:2], np.zeros(0))
    xi, xi_dot, gamma, gamma_dot = np.array([0.5]), np.array([0.0]), 0.2, 0.0
    steps = round(0.32 / params.dt)
    for i in range(steps):
        t = i * params.dt
        obj = ObjectState(np.array([-1.3 + 4.0 * t]), np.array([4.0]), np.array([0.0]))
        step = maximise_softness(ds, xi, xi_dot, obj, gamma, gamma_dot, limits, params)
        assert step.binding == "alg-1-2" and not step.dropped
        if i == steps - 2:
            assert step.gamma < 0.67
        gamma, gamma_dot = step.gamma, step.gamma_dot
        xi_dot = xi_dot + params.dt * step.xi_ddot
        xi = xi + params.dt * xi_dot
    assert gamma == pytest.approx(0.67, abs=1e-9)
