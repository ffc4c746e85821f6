"""The learned SCA boundary: gradients, persistence, conservativeness, the sampler."""

from __future__ import annotations

import itertools

import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from app.sca.features import N_FEATURES
from app.sca.learning import (
    NEAR_CONTACT,
    SCA_BOUNDARY_PATH,
    ConfigurationSampler,
    SamplerParams,
    TrainingParams,
    asset_digests,
    conservative_margin,
    fit_boundary,
    held_out_report,
    learn_sca_boundary,
)
from controllers.sca_boundary import SCABoundary
from tests.finite_differences import numeric_jacobian


def random_boundary(seed: int, hidden=(12, 9), margin: float = 0.02) -> SCABoundary:
    rng = np.random.default_rng(seed)
    sizes = [N_FEATURES, *hidden, 1]
    weights = [rng.normal(0, 1 / np.sqrt(n), (n, m)) for n, m in itertools.pairwise(sizes)]
    biases = [rng.normal(0, 0.3, m) for m in sizes[1:]]
    mean, scale = rng.normal(0, 0.3, N_FEATURES), rng.uniform(0.2, 1.0, N_FEATURES)
    return SCABoundary(weights, biases, mean, scale, clip=0.3, margin=margin)


@pytest.fixture(scope="module")
def tiny_model(two_arm_model, tmp_path_factory) -> tuple[SCABoundary, dict]:
    """A model trained in seconds on a few hundred samples (CI never trains a full one)."""
    path = tmp_path_factory.mktemp("sca") / "boundary.npz"
    training = TrainingParams(hidden=(16, 16), epochs=40)
    return learn_sca_boundary(600, seed=3, path=path, training=training, scene=two_arm_model)


@settings(max_examples=25, deadline=None, derandomize=True)
@given(st.integers(0, 10_000), arrays(np.float64, N_FEATURES, elements=st.floats(-1.5, 1.5)))
def test_gradient_matches_finite_differences(seed, features) -> None:
    boundary = random_boundary(seed)
    value, gradient = boundary.value_and_gradient(features)
    assert value == pytest.approx(boundary.value(features), abs=1e-12)
    np.testing.assert_allclose(
        gradient, numeric_jacobian(boundary.value, features), rtol=1e-5, atol=1e-8
    )


def test_batch_values_equal_single_values_and_the_margin_shifts_them() -> None:
    boundary = random_boundary(5, margin=0.0)
    shifted = random_boundary(5, margin=0.05)
    batch = np.random.default_rng(0).normal(size=(7, N_FEATURES))
    values = boundary.value(batch)
    np.testing.assert_allclose(values, [boundary.value(f) for f in batch], atol=1e-12)
    np.testing.assert_allclose(shifted.value(batch), values - 0.05, atol=1e-12)
    with pytest.raises(ValueError, match="36 features"):
        boundary.value(np.zeros(35))


def test_save_and_load_round_trip(tmp_path) -> None:
    boundary = random_boundary(9)
    boundary.provenance = {"samples": 12, "seed": 3}
    loaded = SCABoundary.load(boundary.save(tmp_path / "b.npz"))
    features = np.random.default_rng(1).normal(size=(5, N_FEATURES))
    np.testing.assert_allclose(loaded.value(features), boundary.value(features), atol=1e-14)
    assert loaded.provenance == {"samples": 12, "seed": 3}
    assert (loaded.clip, loaded.margin) == (boundary.clip, boundary.margin)
    with pytest.raises(FileNotFoundError, match="learn sca-boundary"):
        SCABoundary.load(tmp_path / "missing.npz")


def test_joint_space_gradient_matches_finite_differences(two_arm_model) -> None:
    """∇_qΓ = (∂F/∂q)ᵀ ∂Γ/∂F (§4.5), checked through the MuJoCo kinematics."""
    scene, boundary = two_arm_model, random_boundary(2)
    rng = np.random.default_rng(4)

    def clearance(q: np.ndarray) -> float:
        scene.set_configuration(q)
        return boundary.value(scene.features.values())

    for _ in range(3):
        q = rng.uniform(-1.5, 1.5, 14)
        scene.set_configuration(q)
        mujoco.mj_comPos(scene.model, scene.data)
        features, jacobian = scene.features()
        _, gradient = boundary.value_and_gradient(features)
        np.testing.assert_allclose(
            jacobian.T @ gradient, numeric_jacobian(clearance, q), rtol=1e-5, atol=1e-7
        )


def test_sampler_concentrates_near_contact(two_arm_model) -> None:
    """Uniform sampling puts ~1 % within 0.2 m; the sampler at least a fifth (issue 12)."""
    rng = np.random.default_rng(11)
    sampler = ConfigurationSampler(two_arm_model)
    _, distances, features = sampler.sample(200, rng)
    uniform = ConfigurationSampler(two_arm_model, SamplerParams(uniform_share=1.0))
    _, uniform_distances, _ = uniform.sample(200, rng)
    assert np.mean(distances < NEAR_CONTACT) >= 0.2
    assert np.mean(uniform_distances < NEAR_CONTACT) < 0.05
    assert np.mean(distances < 0.0) > 0.05  # colliding examples for the margin
    # Labels are the exact distances of the returned configurations' features.
    assert features.shape == (200, N_FEATURES) and np.all(np.isfinite(features))


def test_margin_makes_every_colliding_sample_of_its_set_non_clear() -> None:
    boundary = random_boundary(3, margin=0.0)
    features = np.random.default_rng(2).normal(size=(300, N_FEATURES))
    raw = boundary.value(features)
    distances = raw - 0.05 + np.random.default_rng(3).normal(0, 0.1, 300)  # a noisy labeller
    margin = conservative_margin(boundary, distances, features)
    shifted = SCABoundary(
        boundary.weights,
        boundary.biases,
        boundary.feature_mean,
        boundary.feature_scale,
        boundary.clip,
        margin,
    )
    clearance = shifted.value(features)
    colliding = distances <= 0
    assert np.all(clearance[colliding] <= 1e-12)
    assert np.max(clearance[colliding]) == pytest.approx(0.0, abs=1e-12)  # tight, not padded
    assert held_out_report(shifted, distances, features)["false_clear"] == 0


def test_tiny_training_writes_a_conservative_model_with_provenance(tiny_model, tmp_path) -> None:
    boundary, provenance = tiny_model
    assert provenance["samples"] == 600 and provenance["seed"] == 3
    assert provenance["near_contact_share"] >= 0.2
    assert provenance["margin_m"] == boundary.margin >= 0.0
    test = provenance["test"]
    assert test["samples"] == 60 and test["colliding"] > 0
    for key in ("fit_seconds", "sampling_seconds", "epochs", "mae_below_15cm_m"):
        assert key in provenance or key in test
    loaded = SCABoundary.load(boundary.save(tmp_path / "again.npz"))
    assert loaded.provenance["command"].startswith("compliant-ds learn sca-boundary")


@pytest.mark.skipif(not SCA_BOUNDARY_PATH.is_file(), reason="assets/sca_boundary.npz not built")
def test_shipped_boundary_is_conservative_on_fresh_configurations(two_arm_model) -> None:
    """The committed model on configurations it never saw (another seed), trained for this
    scene. The margin is the largest calibration prediction among collisions, so a fresh
    collision comes out clear with a probability of about 1/(calibration collisions + 1):
    at most 1 % here, never deep; the error below 15 cm as in the model's provenance."""
    boundary = SCABoundary.load(SCA_BOUNDARY_PATH)
    assert boundary.provenance["base_offset_m"] == list(two_arm_model.base_offset)
    assert boundary.provenance["assets_sha256"] == asset_digests("iiwa7"), (
        "the arm or hand geometry changed: retrain with `compliant-ds learn sca-boundary`"
    )
    _, distances, features = ConfigurationSampler(two_arm_model).sample(
        1000, np.random.default_rng(2026)
    )
    report = held_out_report(boundary, distances, features)
    assert report["colliding"] > 100
    assert report["false_clear"] <= 0.01 * report["colliding"]
    clear = boundary.value(features) > 0
    assert np.all(distances[clear] > -0.005)  # a configuration called clear never overlaps deeply
    assert report["mae_below_15cm_m"] < 0.03


def test_training_params_reject_bad_schedules_and_weights() -> None:
    for bad in ({"fine_epochs": -1}, {"far_weight": 0.0}, {"far_weight": 1.5}, {"epochs": 0}):
        with pytest.raises(ValueError):
            TrainingParams(**bad)
    with pytest.raises(ValueError, match="most data"):
        TrainingParams(calibration_share=0.4, test_share=0.1)


def test_fine_stage_continues_the_fit_and_lowers_the_held_out_error() -> None:
    """The second Adam stage starts from the first stage's weights (a warm start, not a
    refit): on a smooth synthetic clearance it must lower the held-out error."""
    rng = np.random.default_rng(7)
    features = rng.normal(size=(3000, N_FEATURES))
    distances = 0.1 * np.tanh(features[:, 0] * features[:, 1]) + 0.05 * features[:, 2] + 0.05
    coarse, coarse_report = fit_boundary(
        distances, features, TrainingParams(hidden=(16,), epochs=15, fine_epochs=0), seed=1
    )
    fine, fine_report = fit_boundary(
        distances, features, TrainingParams(hidden=(16,), epochs=15, fine_epochs=15), seed=1
    )
    assert fine_report["epochs"] == 30 and coarse_report["epochs"] == 15
    assert fine_report["test"]["mae_below_15cm_m"] < coarse_report["test"]["mae_below_15cm_m"]
    assert not np.allclose(fine.weights[0], coarse.weights[0])
