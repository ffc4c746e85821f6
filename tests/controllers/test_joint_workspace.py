"""The joint workspace of the two arms and the feasible intercept point (thesis Eq. 4.3.1-4.3.3)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from app.sim.learned_models import load_catching_workspace
from app.sim.scene_builder import DEFAULT_TWO_ARM_OFFSET, PEDESTAL_HEIGHT
from controllers.joint_workspace import (
    REACH_MARGIN,
    ArmWorkspace,
    JointWorkspace,
    place_workspaces,
)

MODEL = load_catching_workspace()
BASES = [np.array([0.0, 0.0, PEDESTAL_HEIGHT]), np.array([0.0, 0.0, PEDESTAL_HEIGHT])]
BASES[1] = BASES[0] + np.asarray(DEFAULT_TWO_ARM_OFFSET)
JOINT = place_workspaces(MODEL, BASES)
# Reaching points on the sides of a box between the arms, 55 cm in front of them.
CENTRE = (BASES[0] + BASES[1]) / 2 + np.array([0.55, 0.0, 0.1])
SIDES = np.array([[0.0, -0.3, 0.0], [0.0, 0.3, 0.0]])


@settings(max_examples=30, deadline=None)
@given(
    local=st.lists(st.floats(-0.8, 0.8), min_size=3, max_size=3),
    yaw=st.floats(-math.pi, math.pi),
)
def test_each_model_is_evaluated_in_its_base_frame(local, yaw) -> None:
    """p_j(ʲξ) (4.3.1): a world point base + R(yaw)ξ has the likelihood of ξ in the model."""
    base = (0.3, -1.2, 0.6)
    arm = ArmWorkspace(MODEL, base, yaw)
    c, s = math.cos(yaw), math.sin(yaw)
    rotation = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    world = np.asarray(base) + rotation @ np.asarray(local)
    assert float(arm.log_likelihood(world[None])[0]) == pytest.approx(
        MODEL.log_likelihood(np.asarray(local)), rel=1e-9, abs=1e-9
    )


def test_joint_likelihood_is_the_product_and_the_best_assignment() -> None:
    """4.3.2: log Π_j p_j = Σ_j log p_j of each arm's point; the assignment is the permutation
    with the highest joint likelihood, so listing the points the other way round swaps it."""
    points = CENTRE + SIDES
    best, joint, feasible = JOINT.evaluate(points[None])
    per_arm = [float(JOINT.arms[j].log_likelihood(points[None])[0, i]) for j, i in ((0, 0), (1, 1))]
    crossed = [float(JOINT.arms[j].log_likelihood(points[None])[0, i]) for j, i in ((0, 1), (1, 0))]
    assert joint[0] == pytest.approx(max(sum(per_arm), sum(crossed)), rel=1e-12)
    assert JOINT.assignments()[best[0]] == (0, 1)  # each arm takes the side nearer its base
    best_swapped, joint_swapped, _ = JOINT.evaluate(points[None, ::-1])
    assert JOINT.assignments()[best_swapped[0]] == (1, 0)
    assert joint_swapped[0] == pytest.approx(joint[0], rel=1e-12)
    assert feasible[0]
    assert JOINT.log_threshold == pytest.approx(2 * MODEL.log_threshold)


def test_the_product_alone_accepts_what_one_arm_cannot_reach() -> None:
    """4.3.3 read literally (Π p_j > Π δ_j) lets a high likelihood for one arm cover a point
    outside the other arm's model; ``require_each`` refuses such a point."""
    rng = np.random.default_rng(3)
    candidates = BASES[0] + rng.uniform([-1.2, -1.2, -0.4], [1.2, 1.2, 1.2], size=(20000, 3))
    log_p = JOINT.arms[0].log_likelihood(candidates)
    outside = candidates[(log_p < MODEL.log_threshold) & (log_p > MODEL.log_threshold - 0.5)]
    assert outside.size
    local = BASES[1] + rng.uniform([-0.8, -0.8, -0.2], [0.8, 0.8, 1.0], size=(20000, 3))
    best_for_two = local[np.argmax(JOINT.arms[1].log_likelihood(local))]
    points = np.stack([outside[0], best_for_two])[None]
    literal = JointWorkspace(JOINT.arms, require_each=False)
    assert literal.evaluate(points)[2][0]
    assert not JOINT.evaluate(points)[2][0]


def _straight_path(start: np.ndarray, velocity: np.ndarray, times: np.ndarray) -> np.ndarray:
    return (start + velocity * times[:, None])[:, None, :] + SIDES[None]


def test_intercept_is_the_feasible_point_nearest_the_hands() -> None:
    """Among feasible predicted times the one whose assigned points are closest to the hands
    (4.3.3); with a previous intercept, the one nearest it (§4.6.1.3)."""
    times = np.arange(0.0, 6.0, 0.01)
    start = CENTRE + np.array([2.5, 0.0, 0.0])
    points = _straight_path(start, np.array([-0.5, 0.0, 0.0]), times)
    hands = CENTRE + SIDES + np.array([-0.2, 0.0, -0.1])
    chosen = JOINT.choose_intercept(times, points, hands)
    assert chosen is not None
    _, _, feasible = JOINT.evaluate(points)
    cost = np.linalg.norm(points - hands, axis=-1).sum(axis=-1)
    expected = int(np.flatnonzero(feasible)[np.argmin(cost[feasible])])
    assert chosen.time == pytest.approx(times[expected])
    np.testing.assert_allclose(chosen.centre, points[expected].mean(axis=0))
    np.testing.assert_allclose(chosen.points, points[expected])
    assert chosen.assignment == (0, 1)
    anchor = chosen._replace(centre=points[feasible][0].mean(axis=0))
    near_previous = JOINT.choose_intercept(times, points, hands, anchor)
    assert near_previous is not None
    np.testing.assert_allclose(near_previous.centre, anchor.centre)


def test_an_object_that_never_enters_has_no_intercept() -> None:
    """A path far above the arms: no feasible time, no intercept."""
    times = np.arange(0.0, 6.0, 0.01)
    start = CENTRE + np.array([2.5, 0.0, 1.5])
    points = _straight_path(start, np.array([-0.5, 0.0, 0.0]), times)
    assert not JOINT.evaluate(points)[2].any()
    assert JOINT.choose_intercept(times, points, CENTRE + SIDES) is None


def test_no_point_beyond_the_reach_radius_is_feasible() -> None:
    """The sphere and the box bound the model (`ArmWorkspace.reach_radius`, `reach_box`):
    every point just beyond either and farther lies below the level by the margin, and the
    feasible set lies inside both."""
    arm = JOINT.arms[1]
    rng = np.random.default_rng(0)
    directions = rng.normal(size=(20000, 3))
    directions /= np.linalg.norm(directions, axis=1)[:, None]
    for scale in (1.0 + 1e-9, 1.05, 1.5, 3.0):
        points = np.asarray(arm.base_position) + scale * arm.reach_radius * directions
        assert not arm.within_reach(points).any()
        assert arm.log_likelihood(points).max() < MODEL.log_threshold - REACH_MARGIN
    lower, upper = arm.reach_box
    for axis in range(3):  # every face of the box and beyond it
        for side, face in ((-1.0, lower[axis]), (1.0, upper[axis])):
            local = rng.uniform(lower, upper, size=(20000, 3))
            local[:, axis] = face + side * rng.uniform(1e-9, 1.0, 20000)
            points = np.asarray(arm.base_position) + local
            assert not arm.within_reach(points).any()
            assert arm.log_likelihood(points).max() < MODEL.log_threshold - REACH_MARGIN
    inside = np.asarray(arm.base_position) + rng.uniform(-2.0, 2.0, size=(100000, 3))
    assert arm.within_reach(inside[arm.log_likelihood(inside) > MODEL.log_threshold]).all()


@pytest.mark.parametrize("seed", range(8))
def test_the_search_chooses_what_every_time_evaluated_chooses(seed) -> None:
    """Only the times within every arm's reach are evaluated (`searched_times`), and the
    intercept is the one chosen over all times, to the bit (first choice and near a previous
    one); without ``require_each`` every time is searched."""
    rng = np.random.default_rng(seed)
    times = np.arange(0.0, 15.0, 0.02)
    start = CENTRE + np.array([3.5, 0.0, 0.0]) + rng.uniform(-0.5, 0.5, 3)
    velocity = (CENTRE - start) / rng.uniform(2.0, 12.0) + rng.uniform(-0.05, 0.05, 3)
    points = _straight_path(start, velocity, times)
    hands = CENTRE + SIDES + np.array([-0.2, 0.0, -0.1])
    searched = JOINT.searched_times(points)
    assert 0 < len(searched) < len(times)
    best, joint, feasible = JOINT.evaluate(points)
    assert set(np.flatnonzero(feasible)) <= set(searched)
    perms = np.array(JOINT.assignments())
    candidates = np.flatnonzero(feasible)
    if candidates.size == 0:
        assert JOINT.choose_intercept(times, points, hands) is None
        return
    for previous in (None, JOINT.choose_intercept(times, points, hands)):
        chosen = JOINT.choose_intercept(times, points, hands, previous)
        assigned = points[candidates[:, None], perms[best[candidates]]]
        if previous is None:
            cost = np.linalg.norm(assigned - hands, axis=-1).sum(axis=-1)
        else:
            cost = np.linalg.norm(assigned.mean(axis=1) - previous.centre, axis=-1)
        t = candidates[int(np.argmin(cost))]
        assert chosen is not None and chosen.time == times[t]
        assert chosen.log_likelihood == joint[t] and chosen.assignment == tuple(perms[best[t]])
        assert np.array_equal(chosen.centre, points[t].mean(axis=0))
    product_only = JointWorkspace(JOINT.arms, require_each=False)
    assert np.array_equal(product_only.searched_times(points), np.arange(len(times)))


def test_bad_shapes_are_refused() -> None:
    with pytest.raises(ValueError, match="reaching points"):
        JOINT.evaluate(np.zeros((4, 3, 3)))
    with pytest.raises(ValueError, match="hands"):
        JOINT.choose_intercept(np.zeros(2), np.zeros((2, 2, 3)), np.zeros(3))
    with pytest.raises(ValueError, match="base_position"):
        ArmWorkspace(MODEL, (0.0, math.nan, 0.0))
