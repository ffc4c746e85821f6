"""One step of the arms around the virtual object (`controllers.coordinated_arms`): arms that
move as their DS says leave the virtual object on its own law (Eq. 4.4.10, Theorem 3's
premise), and the compiled kernel gives the numpy path's step to rounding."""

from __future__ import annotations

import numpy as np
import pytest

from app.sim.learned_models import load_catching_ds
from controllers.coordinated_arms import DesiredState, coordinated_step
from controllers.dual_behaviour import Allocation, DualBehaviourDS
from controllers.virtual_object import (
    ArmMotion,
    Coordination,
    ObjectMotion,
    VirtualObject,
    VirtualObjectParams,
)

MODEL = load_catching_ds()
DT = 0.002


def _problem(rng: np.random.Generator):
    virtual = VirtualObject(rng.uniform(-0.5, 0.5, 3), VirtualObjectParams(gain=5.0))
    virtual.velocity = rng.uniform(-0.5, 0.5, 3)
    obj = ObjectMotion(*(rng.uniform(-1.0, 1.0, 3) for _ in range(3)))
    coordination = Coordination(rng.uniform(0.0, 0.99), rng.uniform(0.0, 2.0), rng.uniform(-5, 5))
    allocations = [Allocation(rng.uniform(0.0, 1.0), rng.uniform(-1, 1), rng.uniform(-5, 5))
                   for _ in range(2)]  # fmt: skip
    desired = [DesiredState(rng.uniform(-0.5, 0.5, 3), rng.uniform(-1, 1, 3)) for _ in range(2)]
    arms = [ArmMotion(*(rng.uniform(-1.0, 1.0, 3) for _ in range(3))) for _ in range(2)]
    origin, offsets, targets = (rng.uniform(-0.5, 0.5, shape) for shape in (3, (2, 3), (2, 3)))
    return virtual, origin, obj, coordination, offsets, targets, allocations, desired, arms


@pytest.mark.parametrize("kernel", ["numpy", "compiled"])
def test_arms_that_follow_their_ds_leave_the_virtual_object_on_its_own_law(kernel) -> None:
    """U_i = τ_i ξ̈^V when arm i moves as its DS (4.4.1) says, so (4.4.8) gives
    ξ̈^V = q̈ - g²(ξ^V - q) - 2g(ξ̇^V - q̇) (4.4.10), and each arm's next acceleration is the
    one it moves with."""
    rng = np.random.default_rng(4)
    ds = DualBehaviourDS(MODEL, kernel=kernel)
    for _ in range(20):
        virtual, origin, obj, coord, offsets, targets, allocations, desired, _ = _problem(rng)
        g = virtual.params.gain
        q = origin + coord.gamma * obj.position
        q_dot = coord.gamma * obj.velocity + coord.gamma_dot * obj.position
        q_ddot = (coord.gamma * obj.acceleration + 2 * coord.gamma_dot * obj.velocity
                  + coord.gamma_ddot * obj.position)  # fmt: skip
        own = q_ddot - g * g * (virtual.position - q) - 2 * g * (virtual.velocity - q_dot)
        arms = []
        for i, state in enumerate(desired):  # each arm at its desired state, moving by 4.4.1
            tau, tau_dot, tau_ddot = allocations[i]
            reach = virtual.position + offsets[i] - targets[i]
            p = targets[i] + tau * reach
            p_dot = tau * virtual.velocity + tau_dot * reach
            p_ddot = tau * own + 2 * tau_dot * virtual.velocity + tau_ddot * reach
            a1, a2 = ds.matrices(state.position - p, state.velocity - p_dot)
            acc = p_ddot + a1 @ (state.position - p) + a2 @ (state.velocity - p_dot)
            arms.append(ArmMotion(state.position, state.velocity, acc))
        step = coordinated_step(ds, virtual, origin, obj, coord, offsets, targets, allocations,
                                desired, arms, DT)  # fmt: skip
        np.testing.assert_allclose(step.virtual_acceleration, own, rtol=1e-9, atol=1e-9)
        taus = np.array([a.tau for a in allocations])[:, None]
        np.testing.assert_allclose(step.interactions, taus * own, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(
            step.accelerations, [a.acceleration for a in arms], rtol=1e-9, atol=1e-9
        )


def test_compiled_step_agrees_with_the_numpy_path() -> None:
    """Any arms' motion, τ, γ, also with the arm DS sped up (κ ≠ 1)."""
    rng = np.random.default_rng(5)
    for speed_factor in (1.0, 1.6):
        numpy_ds = DualBehaviourDS(MODEL, speed_factor)
        compiled_ds = DualBehaviourDS(MODEL, speed_factor, kernel="compiled")
        for _ in range(100):
            problem = _problem(rng)
            expected = coordinated_step(numpy_ds, *problem, DT)
            got = coordinated_step(compiled_ds, *problem, DT)
            for field, want, have in zip(expected._fields, expected, got, strict=True):
                np.testing.assert_allclose(have, want, rtol=1e-9, atol=1e-10, err_msg=field)
