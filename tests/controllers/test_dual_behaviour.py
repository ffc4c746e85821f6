"""The dual-behaviour DS and τ (thesis Eq. 4.4.1-4.4.7, Theorem 2): golden values and properties."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from app.sim.learned_models import load_catching_ds
from controllers.dual_behaviour import (
    Allocation,
    DualBehaviourDS,
    SynchronisationAllocation,
    SynchronisationParams,
    VirtualPoint,
    attractor,
    coupling,
    tau_closed_form,
)
from controllers.lpv import certify
from tests.finite_differences import numeric_jacobian

MODEL = load_catching_ds()


def _path(t: float, start: np.ndarray, bend: float, speed: float) -> np.ndarray:
    """A curved approach to the origin and beyond, with varying speed (intercept frame)."""
    s = speed * t + 0.1 * math.sin(2.0 * t)
    return start * (1.0 - s) + bend * np.array([0.0, math.sin(math.pi * s), 0.0])


@settings(max_examples=8, deadline=None)
@given(
    k=st.floats(0.05, 2.0),
    tau0=st.floats(1e-4, 0.5),
    bend=st.floats(-0.5, 0.5),
    speed=st.floats(0.3, 1.0),
)
def test_tau_follows_its_closed_form_along_any_path(k, tau0, bend, speed) -> None:
    """logit τ = logit τ₀ + ln[(ε + r₀²)/(ε + r²)]/(2k): it depends on r only, rising while the
    object approaches the intercept point and falling back as it leaves."""
    params = SynchronisationParams(k=k, tau0=tau0, epsilon=1e-3)
    start = np.array([1.5, 0.3, 0.2])
    allocation = SynchronisationAllocation(params)
    dt, t, r0 = 5e-4, 0.0, float(np.linalg.norm(start))
    peak = allocation.tau
    while t < 1.8 / speed:
        x = _path(t, start, bend, speed)
        v = (_path(t + 1e-6, start, bend, speed) - _path(t - 1e-6, start, bend, speed)) / 2e-6
        g, _ = coupling(x, v, np.zeros(3), params.epsilon)
        allocation.step(g, dt)  # explicit Euler in logit τ
        t += dt
        peak = max(peak, allocation.tau)
        expected = tau_closed_form(r0, float(np.linalg.norm(_path(t, start, bend, speed))), params)
        assert allocation.tau == pytest.approx(expected, rel=5e-2, abs=1e-6)
    assert peak > allocation.tau  # it fell once the object went past


def test_tau_golden_value() -> None:
    """k = 0.1, τ₀ = ε = 1e-4: from 2.5 m to 0.5 m, logit τ = -9.2102 + 5 ln(6.2501/0.2501)."""
    params = SynchronisationParams(k=0.1, tau0=1e-4, epsilon=1e-4)
    expected = 1.0 / (
        1.0 + math.exp(-(math.log(1e-4 / (1 - 1e-4)) + 5 * math.log(6.2501 / 0.2501)))
    )
    assert tau_closed_form(2.5, 0.5, params) == pytest.approx(expected, rel=1e-12)
    assert expected == pytest.approx(0.998975, abs=1e-6)


def test_tau_rates_are_the_derivatives_of_tau() -> None:
    """τ̇ and τ̈ of Eq. 4.4.7, against central differences of τ along a path."""
    params = SynchronisationParams(k=0.5, tau0=0.01, epsilon=1e-3)
    start = np.array([1.2, -0.4, 0.3])

    def state(t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        h = 1e-4
        p = [_path(t + d, start, 0.2, 0.6) for d in (-h, 0.0, h)]
        return p[1], (p[2] - p[0]) / (2 * h), (p[2] - 2 * p[1] + p[0]) / h**2

    def tau_at(t: float) -> float:
        r0 = float(np.linalg.norm(state(0.0)[0]))
        return tau_closed_form(r0, float(np.linalg.norm(state(t)[0])), params)

    for t in (0.2, 0.6, 1.0):
        allocation = SynchronisationAllocation(params)
        allocation._logit = math.log(tau_at(t) / (1 - tau_at(t)))
        rates = allocation.rates(*coupling(*state(t), params.epsilon))
        tau_dot = numeric_jacobian(lambda s: tau_at(float(s[0])), np.array([t]), 1e-4)[0]
        tau_ddot = (tau_at(t + 1e-3) - 2 * tau_at(t) + tau_at(t - 1e-3)) / 1e-6
        assert rates.tau_dot == pytest.approx(tau_dot, rel=1e-4, abs=1e-7)
        assert rates.tau_ddot == pytest.approx(tau_ddot, rel=1e-3, abs=1e-5)


def test_params_reject_bad_values() -> None:
    with pytest.raises(ValueError, match="k must be positive"):
        SynchronisationParams(k=0.0)
    with pytest.raises(ValueError, match=r"τ\(0\)"):
        SynchronisationParams(tau0=1.0)


@pytest.mark.parametrize("speed_factor", [1.0, 5.0])
def test_each_arm_a_i_is_certified(speed_factor: float) -> None:
    """Eq. 4.4.4 for both arms' A_i (the same learned model at each base), also κ-fast: the
    companions are κ times faster (eigenvalues scale by κ) and D P D certifies them."""
    for _arm in range(2):
        ds = DualBehaviourDS(MODEL, speed_factor)
        assert ds.certificate().certified, ds.certificate()
        slow = np.sort_complex(np.linalg.eigvals(MODEL.companions()[0]))
        fast = np.sort_complex(np.linalg.eigvals(ds.companions()[0]))
        np.testing.assert_allclose(fast, speed_factor * slow, rtol=1e-9)
    if speed_factor != 1.0:  # the unscaled P is not a certificate of the fast model in general
        wrong = certify(DualBehaviourDS(MODEL, speed_factor).companions(), MODEL.P)
        assert wrong.max_lyapunov_eigenvalue != pytest.approx(
            ds.certificate().max_lyapunov_eigenvalue
        )


def _virtual(t: float, amplitude: np.ndarray, omega: float, centre: np.ndarray) -> VirtualPoint:
    s, c = math.sin(omega * t), math.cos(omega * t)
    return VirtualPoint(centre + amplitude * s, amplitude * omega * c, -amplitude * omega**2 * s)


def _tau_profile(t: float, tau_start: float, tau_end: float, rate: float) -> Allocation:
    """A smooth logistic τ(t) between two values with its exact derivatives."""
    sigma = 1.0 / (1.0 + math.exp(-rate * (t - 1.0)))
    d1 = rate * sigma * (1 - sigma)
    d2 = rate * rate * sigma * (1 - sigma) * (1 - 2 * sigma)
    span = tau_end - tau_start
    return Allocation(tau_start + span * sigma, span * d1, span * d2)


@settings(max_examples=8, deadline=None)
@given(
    tau_start=st.floats(0.0, 1.0),
    tau_end=st.floats(0.0, 1.0),
    error0=st.lists(st.floats(-0.4, 0.4), min_size=6, max_size=6),
    omega=st.floats(0.5, 3.0),
)
def test_theorem_2_the_error_to_the_blend_is_the_learned_rollout(
    tau_start, tau_end, error0, omega
) -> None:
    """Theorem 2 (4.4.3): with any C² τ(t) and a moving virtual point, ξ - p(t) follows the
    learned LPV rollout from the initial error exactly, so it converges to the blend
    τξ^V + (1 - τ)ξ^d; τ = 0 reaches ξ^d (4.4.5), τ = 1 tracks ξ^V (4.4.6)."""
    ds = DualBehaviourDS(MODEL)
    target = np.array([0.5, -0.3, 0.6])
    amplitude, centre = np.array([0.1, 0.25, -0.05]), np.array([0.6, 0.2, 0.4])
    e0 = np.asarray(error0)

    def goal(t: float):
        alloc = _tau_profile(t, tau_start, tau_end, 3.0)
        return attractor(target, _virtual(t, amplitude, omega, centre), alloc)

    def flow(t: float, z: np.ndarray) -> np.ndarray:
        return np.concatenate([z[3:], ds.acceleration(z[:3], z[3:], goal(t))])

    g0 = goal(0.0)
    z = np.concatenate([g0.position + e0[:3], g0.velocity + e0[3:]])
    dt, n = 2e-3, 1500
    reference, reference_dot = MODEL.rollout(e0[:3], e0[3:], dt, n)
    for i in range(n):
        t = i * dt
        k1 = flow(t, z)
        k2 = flow(t + dt / 2, z + dt / 2 * k1)
        k3 = flow(t + dt / 2, z + dt / 2 * k2)
        k4 = flow(t + dt, z + dt * k3)
        z = z + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    g = goal(n * dt)
    np.testing.assert_allclose(z[:3] - g.position, reference[-1], atol=1e-6)
    np.testing.assert_allclose(z[3:] - g.velocity, reference_dot[-1], atol=1e-6)
    assert np.linalg.norm(reference[-1]) < 0.5 * np.linalg.norm(e0[:3]) + 0.02


def test_asynchronous_and_synchronous_limits() -> None:
    """τ held at 0: the arm's attractor is its own target whatever the virtual object does;
    τ held at 1: it is the reaching point on the virtual object (4.4.5, 4.4.6)."""
    target = np.array([0.5, -0.3, 0.6])
    virtual = VirtualPoint(np.array([0.9, 0.1, 0.2]), np.array([0.3, 0, 0]), np.ones(3))
    asynchronous = attractor(target, virtual, Allocation(0.0, 0.0, 0.0))
    np.testing.assert_array_equal(asynchronous.position, target)
    np.testing.assert_array_equal(asynchronous.velocity, np.zeros(3))
    synchronous = attractor(target, virtual, Allocation(1.0, 0.0, 0.0))
    for got, want in zip(synchronous, virtual, strict=True):
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-15)


def test_model_of_the_wrong_dimension_is_refused() -> None:
    from controllers import lpv

    planar = lpv.linear(A1=-np.eye(2), A2=-2 * np.eye(2))
    with pytest.raises(ValueError, match="3-D"):
        DualBehaviourDS(planar)


@pytest.mark.parametrize("speed_factor", [1.0, 1.6])
def test_compiled_scheduling_agrees_with_the_numpy_path(speed_factor: float) -> None:
    """`softness_kernel.scheduled_matrices`: each arm's A_1(θ), A_2(θ) (4.4.2) to rounding,
    near the attractor and far from it, also κ-fast; a kernel not offered is refused."""
    rng = np.random.default_rng(3)
    numpy_ds = DualBehaviourDS(MODEL, speed_factor)
    compiled_ds = DualBehaviourDS(MODEL, speed_factor, kernel="compiled")
    for scale in (1e-3, 0.1, 1.0):
        for _ in range(50):
            error, error_dot = rng.normal(0.0, scale, 3), rng.normal(0.0, scale, 3)
            expected = numpy_ds.matrices(error, error_dot)
            for got, want in zip(compiled_ds.matrices(error, error_dot), expected, strict=True):
                np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-12)
    with pytest.raises(ValueError, match="kernel must be one of"):
        DualBehaviourDS(MODEL, kernel="fortran")
