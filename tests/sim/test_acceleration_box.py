"""The acceleration box from KUKA's torque limits, checked through MuJoCo's inverse dynamics."""

from __future__ import annotations

import itertools

import mujoco
import numpy as np
import pytest

from app.sim.scene_builder import one_arm_with_hand
from app.sim.simulation import Simulation
from controllers.torque_limits import ACCELERATION_SAFETY, acceleration_box

CORNERS = np.array(list(itertools.product((-1.0, 1.0), repeat=7)))


@pytest.fixture(scope="module")
def real_robot() -> Simulation:
    """One iiwa 7 with its hand whose motors carry gravity (no gravcomp), without joint
    damping or contacts: mj_inverse's torque is then exactly M q̈ + bias, as on the robot."""
    spec, placements = one_arm_with_hand()
    sim = Simulation(spec, placements)
    sim.model.body_gravcomp[:] = 0.0
    sim.model.dof_damping[:] = 0.0
    sim.model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONSTRAINT
    return sim


def corner_torques(sim: Simulation, box: np.ndarray) -> np.ndarray:
    """|τ| / τ_max of every corner of ``box`` at the current state, shape (128, 7)."""
    arm = sim.arms[0]
    ratios = []
    for signs in CORNERS:
        sim.data.qacc[:] = 0.0
        sim.data.qacc[arm.dof_adr] = signs * box
        mujoco.mj_inverse(sim.model, sim.data)
        ratios.append(np.abs(sim.data.qfrc_inverse[arm.dof_adr]) / arm.torque_limits)
    return np.array(ratios)


def test_box_corners_need_torques_within_the_limits_and_a_larger_box_does_not(real_robot):
    sim, rng = real_robot, np.random.default_rng(3)
    arm = sim.arms[0]
    for _ in range(12):
        arm.set_state(rng.uniform(arm.q_min, arm.q_max), rng.uniform(-1, 1, 7) * arm.qd_max)
        mujoco.mj_forward(sim.model, sim.data)
        tight = arm.acceleration_box(safety=1.0)
        assert np.all(tight > 0)
        assert np.max(corner_torques(sim, tight)) <= 1.0 + 1e-9
        assert np.max(corner_torques(sim, 1.1 * tight)) > 1.0  # at least one joint
        planned = arm.acceleration_box()
        np.testing.assert_allclose(planned, ACCELERATION_SAFETY * tight)
        assert np.max(corner_torques(sim, planned)) < 1.0


def test_bad_input_is_named():
    with pytest.raises(ValueError, match="must agree"):
        acceleration_box(np.eye(3), np.zeros(2), np.ones(3))
    with pytest.raises(ValueError, match="safety"):
        acceleration_box(np.eye(2), np.zeros(2), np.ones(2), safety=1.5)
    # A bias beyond a limit leaves no feasible box.
    assert np.all(acceleration_box(np.eye(2), np.array([0.0, 3.0]), np.ones(2)) == 0.0)


def test_compiled_box_agrees_with_the_numpy_path(real_robot):
    """`acceleration_box` with ``kernel="compiled"``: the same box to rounding at random
    postures and velocities, and no box where the bias exceeds a limit."""
    sim, rng = real_robot, np.random.default_rng(4)
    arm = sim.arms[0]
    for _ in range(12):
        arm.set_state(rng.uniform(arm.q_min, arm.q_max), rng.uniform(-1, 1, 7) * arm.qd_max)
        mujoco.mj_forward(sim.model, sim.data)
        args = arm.mass_matrix(), sim.data.qfrc_bias[arm.dof_adr], arm.torque_limits
        np.testing.assert_allclose(acceleration_box(*args, kernel="compiled"),
                                   acceleration_box(*args), rtol=1e-12)  # fmt: skip
    over = np.eye(2), np.array([0.0, 3.0]), np.ones(2)
    assert np.all(acceleration_box(*over, kernel="compiled") == 0.0)
    with pytest.raises(ValueError, match="kernel must be"):
        acceleration_box(*over, kernel="fast")
