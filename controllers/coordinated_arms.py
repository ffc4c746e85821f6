"""One step of the arms' dynamical systems around the virtual object (thesis Eq. 4.4.1,
4.4.8, 4.4.9), given τ_i, γ and the object's motion (`app.dual.coordination` computes those):

1. each arm's reaching point offset ξ_i^V - ξ_i^d = ξ^V + o_i - ξ_i^d, its attractor p_i, ṗ_i
   (`dual_behaviour.attractor_motion`) and its A_1(θ), A_2(θ) scheduled once at the error of
   its desired state;
2. U_i (4.4.9) from the arm's measured motion (`virtual_object.interaction`);
3. ξ̈^V of Eq. 4.4.8 (`VirtualObject.acceleration`);
4. p̈_i (`dual_behaviour.attractor_acceleration`), ξ̈_i^R of Eq. 4.4.1 at the desired state,
   and one semi-implicit Euler step of it.

With a `DualBehaviourDS` of kernel "compiled" the step runs the same arithmetic in one numba
call (the scheduling of `gmm_kernel.scheduled_matrices`; sums in index order where numpy
calls BLAS, so only rounding differs); "numpy" is the reference, the functions named above in
this order.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from typing import NamedTuple

import numpy as np

from controllers import gmm_kernel
from controllers.box_ik_kernel import jit
from controllers.dual_behaviour import (
    Allocation,
    Attractor,
    DualBehaviourDS,
    attractor_acceleration,
    attractor_motion,
)
from controllers.virtual_object import (
    ArmMotion,
    Coordination,
    ObjectMotion,
    VirtualObject,
    interaction,
)


class DesiredState(NamedTuple):
    """An arm's desired end-effector state ξ_i^R, ξ̇_i^R (world frame)."""

    position: np.ndarray
    velocity: np.ndarray


class CoordinatedStep(NamedTuple):
    """The step's results: ξ̈^V, each arm's p_i and U_i (rows, telemetry) and its next
    desired state with the acceleration that led there."""

    virtual_acceleration: np.ndarray  # (3,)
    attractors: np.ndarray  # (arms, 3): p_i
    interactions: np.ndarray  # (arms, 3): U_i
    positions: np.ndarray  # (arms, 3)
    velocities: np.ndarray  # (arms, 3)
    accelerations: np.ndarray  # (arms, 3)


def coordinated_step(
    ds: DualBehaviourDS,
    virtual: VirtualObject,
    origin: np.ndarray,
    obj: ObjectMotion,
    coordination: Coordination,
    offsets: np.ndarray,
    own_targets: np.ndarray,
    allocations: Sequence[Allocation],
    desired: Sequence[DesiredState],
    arms: Sequence[ArmMotion],
    dt: float,
) -> CoordinatedStep:
    """The module's steps 1-4 for every arm, by ``ds``'s kernel; ``origin``: the intercept
    point (world), in whose frame ``obj`` is; ``offsets``: o_i per arm; ``own_targets``:
    ξ_i^d per arm."""
    if ds.kernel == "compiled":
        return _compiled_step(ds, virtual, origin, obj, coordination, offsets, own_targets,
                              allocations, desired, arms, dt)  # fmt: skip
    # A_i(θ) scheduled once per arm, at the error of its desired state (4.4.1); U_i (4.4.9)
    # is what the same DS does not explain of the measured motion. p_i and ṗ_i do not depend
    # on ξ̈^V, which needs the U_i: p̈_i follows once 4.4.8 gave it.
    scheduled, interactions, reaches, goals = [], [], [], []
    for i, (arm, state) in enumerate(zip(arms, desired, strict=True)):
        reach = virtual.position + offsets[i] - own_targets[i]  # ξ_i^V - ξ_i^d
        goal = attractor_motion(own_targets[i], reach, virtual.velocity, allocations[i])
        matrices = ds.matrices(state.position - goal[0], state.velocity - goal[1])
        scheduled.append(matrices)
        interactions.append(
            interaction(arm, goal, matrices, allocations[i], virtual.velocity, reach)
        )
        reaches.append(reach)
        goals.append(goal)
    taus = [a.tau for a in allocations]
    acc_v = virtual.acceleration(origin, obj, coordination, taus, interactions)
    positions, velocities, accelerations = [], [], []
    for i, state in enumerate(desired):
        goal = Attractor(
            *goals[i],
            attractor_acceleration(reaches[i], virtual.velocity, acc_v, allocations[i]),
        )
        acc = ds.acceleration(state.position, state.velocity, goal, scheduled[i])
        velocity = state.velocity + dt * acc
        positions.append(state.position + dt * velocity)
        velocities.append(velocity)
        accelerations.append(acc)
    return CoordinatedStep(
        acc_v, np.array([goal[0] for goal in goals]), np.array(interactions),
        np.array(positions), np.array(velocities), np.array(accelerations),
    )  # fmt: skip


def _compiled_step(ds, virtual, origin, obj, coordination, offsets, own_targets, allocations,
                   desired, arms, dt) -> CoordinatedStep:  # fmt: skip
    n = len(arms)
    means, whitening_t, log_norm = ds.model.scheduling.whitened
    out = CoordinatedStep(np.empty(3), *(np.empty((n, 3)) for _ in range(5)))
    compiled_coordination()(
        means, whitening_t, log_norm, ds.model.stacked_modes, ds.speed_factor,
        virtual.position, virtual.velocity, virtual.params.gain, np.asarray(origin, dtype=float),
        obj.position, obj.velocity, obj.acceleration, *coordination, np.asarray(offsets),
        np.asarray(own_targets), np.array(allocations, dtype=float),
        np.array([s.position for s in desired]), np.array([s.velocity for s in desired]),
        np.array([a.position for a in arms]), np.array([a.velocity for a in arms]),
        np.array([a.acceleration for a in arms]), dt, *out,
    )  # fmt: skip
    return out


@functools.cache
def compiled_coordination() -> Callable:
    """`_coordination` compiled."""
    gmm_kernel.compile_densities()
    return jit(_coordination)


def _coordination(means, whitening_t, log_norm, stacked, kappa, v_pos, v_vel, gain, origin,
                  o_pos, o_vel, o_acc, gamma, gamma_dot, gamma_ddot, offsets, targets,
                  allocations, d_pos, d_vel, a_pos, a_vel, a_acc, dt, acc_v, attractors,
                  interactions, positions, velocities, accelerations):  # fmt: skip
    """Writes the outputs (the last six arguments, `CoordinatedStep`'s fields)."""
    n = offsets.shape[0]
    reaches, goal_vel = np.empty((n, 3)), np.empty((n, 3))
    a1s, a2s = np.empty((n, 3, 3)), np.empty((n, 3, 3))
    error, error_dot = np.empty(3), np.empty(3)
    for i in range(n):
        tau, tau_dot, tau_ddot = allocations[i, 0], allocations[i, 1], allocations[i, 2]
        for j in range(3):
            reaches[i, j] = v_pos[j] + offsets[i, j] - targets[i, j]
            attractors[i, j] = targets[i, j] + tau * reaches[i, j]
            goal_vel[i, j] = tau * v_vel[j] + tau_dot * reaches[i, j]
            error[j] = d_pos[i, j] - attractors[i, j]
            error_dot[j] = d_vel[i, j] - goal_vel[i, j]
        a1, a2 = gmm_kernel.scheduled_matrices(means, whitening_t, log_norm, stacked, kappa,
                                               error, error_dot)  # fmt: skip
        a1s[i], a2s[i] = a1, a2
        for j in range(3):  # U_i of 4.4.9
            explained = 0.0
            for k in range(3):
                explained += a1[j, k] * (a_pos[i, k] - attractors[i, k])
                explained += a2[j, k] * (a_vel[i, k] - goal_vel[i, k])
            interactions[i, j] = (
                a_acc[i, j] - explained - 2.0 * tau_dot * v_vel[j] - tau_ddot * reaches[i, j]
            )
    tau_sum = 0.0
    for i in range(n):
        tau_sum += allocations[i, 0]
    for j in range(3):  # ξ̈^V of 4.4.8
        q = origin[j] + gamma * o_pos[j]
        q_dot = gamma * o_vel[j] + gamma_dot * o_pos[j]
        q_ddot = gamma * o_acc[j] + 2.0 * gamma_dot * o_vel[j] + gamma_ddot * o_pos[j]
        total = q_ddot - gain * gain * (v_pos[j] - q) - 2.0 * gain * (v_vel[j] - q_dot)
        for i in range(n):
            total += interactions[i, j]
        acc_v[j] = total / (1.0 + tau_sum)
    for i in range(n):  # p̈_i, ξ̈_i^R of 4.4.1, one Euler step
        tau, tau_dot, tau_ddot = allocations[i, 0], allocations[i, 1], allocations[i, 2]
        for j in range(3):
            goal_acc = tau * acc_v[j] + 2.0 * tau_dot * v_vel[j] + tau_ddot * reaches[i, j]
            acc = goal_acc
            for k in range(3):
                acc += a1s[i, j, k] * (d_pos[i, k] - attractors[i, k])
                acc += a2s[i, j, k] * (d_vel[i, k] - goal_vel[i, k])
            accelerations[i, j] = acc
            velocities[i, j] = d_vel[i, j] + dt * acc
            positions[i, j] = d_pos[i, j] + dt * velocities[i, j]
