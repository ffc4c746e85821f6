"""The palm's turn while catching (`controllers.palm_turning`): the orientation DS turns R onto
its target, within its speed and its share of the joints' speed; the compiled kernel gives
the numpy path's ω to rounding."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from controllers.palm_turning import turning_velocity

NO_LIMIT = (np.zeros((7, 3)), np.ones(7), 10.0, math.inf, 0.5)  # no map: no share to keep


def _random_rotation(rng: np.random.Generator, largest_angle: float = math.pi) -> np.ndarray:
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    return Rotation.from_rotvec(rng.uniform(0.0, largest_angle) * axis).as_matrix()


def _angle(R: np.ndarray, R_target: np.ndarray) -> float:
    return float(np.linalg.norm(Rotation.from_matrix(R @ R_target.T).as_rotvec()))


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), angle=st.floats(0.05, 3.0))
def test_the_turn_brings_the_palm_onto_its_target(seed: int, angle: float) -> None:
    """Exponential stability on SO(3) away from the antipodal set: integrating Ṙ = [ω]× R
    with ω = -k_R log(R R*ᵀ) shrinks the angle to R* by exp(-k_R Δt) a step."""
    rng = np.random.default_rng(seed)
    target = _random_rotation(rng)
    axis = rng.normal(size=3)
    R = Rotation.from_rotvec(angle * axis / np.linalg.norm(axis)).as_matrix() @ target
    turning_map, bound, gain, _, share = NO_LIMIT
    dt = 0.002
    for _ in range(50):
        before = _angle(R, target)
        omega = turning_velocity(R, target, turning_map, bound, gain, math.inf, share)
        R = Rotation.from_rotvec(omega * dt).as_matrix() @ R
        assert _angle(R, target) == pytest.approx(before * math.exp(-gain * dt), rel=1e-3)


def test_the_turn_keeps_its_speed_and_its_share_of_the_joints() -> None:
    rng = np.random.default_rng(0)
    for _ in range(200):
        R, target = _random_rotation(rng, 2.5), _random_rotation(rng, 2.5)
        turning_map = rng.uniform(-1.0, 1.0, (7, 3))
        bound = rng.uniform(0.5, 2.0, 7)
        omega = turning_velocity(R, target, turning_map, bound, 10.0, 5.0, 0.5)
        assert np.linalg.norm(omega) <= 5.0 + 1e-12
        assert np.max(np.abs(turning_map @ omega) / bound) <= 0.5 + 1e-12
        free = turning_velocity(R, target, np.zeros((7, 3)), bound, 10.0, math.inf, 0.5)
        cosine = omega @ free / (np.linalg.norm(omega) * np.linalg.norm(free))
        assert cosine == pytest.approx(1.0)  # scaled down as a whole: the axis is kept


def test_compiled_turn_agrees_with_the_numpy_path() -> None:
    """To rounding, with the speed saturated or not, the share binding or not, near the
    target and near a half turn (where both take scipy's log map: the same bits)."""
    rng = np.random.default_rng(1)
    for i in range(400):
        target = _random_rotation(rng)
        largest = (1e-6, 0.3, 3.0, math.pi)[i % 4]
        R = _random_rotation(rng, largest) @ target
        turning_map = rng.uniform(-1.0, 1.0, (7, 6))[:, 3:]  # the IK map's angular columns
        bound = rng.uniform(0.1, 2.0, 7)
        args = (R, target, turning_map, bound, 10.0, rng.uniform(0.5, 20.0), 0.5)
        expected = turning_velocity(*args)
        np.testing.assert_allclose(
            turning_velocity(*args, kernel="compiled"), expected, rtol=1e-9, atol=1e-12
        )
    with pytest.raises(ValueError, match="kernel must be one of"):
        turning_velocity(*args, kernel="fortran")
