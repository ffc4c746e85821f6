"""The learned self-collision boundary: clearance of two arms from 36 features (Eq. 4.5.1).

The thesis' Γ(q) separates collided (Γ < 1) from free (Γ > 1) two-arm configurations and
must be continuous and differentiable (§4.5). The authors learned it as an RBF SVM on
collided/boundary labels (SPEC.md: a day to three days of training, 0.84–4.36 ms per
evaluation). Deviation (ours, issue 12): we regress the exact minimum arm-to-arm distance,
clipped at `SCABoundary.clip`, with a small tanh MLP — minutes to train, microseconds to
evaluate, and a value in metres, so a distance margin has a meaning. This module only
*evaluates* (pure numpy); `app.sca.learning` samples, labels and fits.

The model returns a *conservative* clearance: the network's prediction minus ``margin``, a
distance learned on held-out data (the calibration split) so that none of its colliding
configurations comes out positive (see `app.sca.learning`). Mapping the clearance to Γ
and to the QP row (4.5.2d) is the IK's business.

Network: x̂ = (F − mean) / scale; h₁ = tanh(W₁x̂ + b₁); …; y = clip · (W_L h + b_L);
clearance = y − margin. The gradient is back-propagated analytically.

Measured for the shipped ``assets/sca_boundary.npz`` (its provenance holds the rest, the
figures in `app.sca.learning`): test error below 15 cm 2.48 cm mean (p95 6.0 cm), margin
10.6 cm, none of the 1226 test collisions called clear. On 200k fresh configurations
(sampler seed 12): 2.59 cm, and 12 of 31 157 collisions called clear (0.04 %, the deepest
1.0 cm; the model shipped before: 2.71 cm, 107 = 0.34 %, 2.0 cm): a margin learned on a
finite set bounds the rate, it cannot make it zero. Value and gradient: 11.6 µs median
(`bench sca`, load 5.1; 2×128 would cost ~15 µs).

Where the error comes from (the shipped model on those 200k fresh configurations, issue 12):
it is flat across clearance bands (2.5 cm when colliding, 2.5, 2.5 and 2.8 cm from 0 to 5,
10 and 15 cm) and across the pair types that realise the minimum (hand–hand 2.7 cm,
hand–link 2.5, link–link 2.4), and in every trial below (40k samples, 4k held out) the
training error equalled the held-out one (2.3–2.5 cm): the fit, not generalisation, sets the
floor. None of the authors' six points moves with q₇ (the end-effector point, the palm
centre, lies on joint 7's axis) and turning both hands alone changes the clearance by 3.4 cm
on average, yet a seventh point per arm on the palm's finger edge (42-D, all of q visible)
lowered the error only from 2.63 to 2.54 cm (40 epochs), 2.60 to 2.46 cm (150). Neither did
width or depth (2×128, 3×128, 2×256: 2.42–2.54 cm), pairwise point distances as extra inputs
(2.39–2.54 cm), full-batch L-BFGS (2.36 cm, 6 min) nor more data (50k → 180k: 2.54 → 2.47
cm; with 2×128 2.46 cm). What did: a second Adam stage at a tenth of the rate and a quarter
weight on the far samples (2.63 → 2.46 cm). The 36 features stay, so every reader of
`app.sca.features` keeps working.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

import numpy as np


class SCABoundary:
    """A tanh MLP from the (36,) SCA features to a conservative clearance (m)."""

    def __init__(
        self,
        weights: Sequence[np.ndarray],
        biases: Sequence[np.ndarray],
        feature_mean: np.ndarray,
        feature_scale: np.ndarray,
        clip: float,
        margin: float,
        provenance: dict | None = None,
    ) -> None:
        if len(weights) != len(biases) or len(weights) < 1:
            raise ValueError("weights and biases must be non-empty lists of the same length")
        self.weights = [np.ascontiguousarray(w, dtype=float) for w in weights]
        self.biases = [np.asarray(b, dtype=float).ravel() for b in biases]
        for i, (w, b) in enumerate(zip(self.weights, self.biases, strict=True)):
            if w.ndim != 2 or w.shape[1] != b.size:
                raise ValueError(f"layer {i}: weight {w.shape} does not match bias {b.shape}")
            if i and w.shape[0] != self.weights[i - 1].shape[1]:
                raise ValueError(
                    f"layer {i} takes {w.shape[0]} inputs, the one before gives "
                    f"{self.weights[i - 1].shape[1]}"
                )
        if self.weights[-1].shape[1] != 1:
            raise ValueError("the last layer must have one output")
        self.feature_mean = np.asarray(feature_mean, dtype=float).ravel()
        self.feature_scale = np.asarray(feature_scale, dtype=float).ravel()
        n_in = self.weights[0].shape[0]
        if self.feature_mean.size != n_in or self.feature_scale.size != n_in:
            raise ValueError(f"feature mean and scale must have {n_in} entries")
        if not np.all(self.feature_scale > 0):
            raise ValueError("feature scales must be positive")
        if not (np.isfinite(clip) and clip > 0 and np.isfinite(margin) and margin >= 0):
            raise ValueError(f"clip must be positive and margin non-negative, got {clip}, {margin}")
        self.clip = float(clip)
        self.margin = float(margin)
        self.provenance = dict(provenance or {})
        # Fold the input standardisation into the first layer: one product less per call.
        self._w_in = self.weights[0] / self.feature_scale[:, None]
        self._b_in = self.biases[0] - self.feature_mean @ self._w_in
        self._w_out = self.clip * self.weights[-1][:, 0]
        self._b_out = self.clip * float(self.biases[-1][0]) - self.margin

    @property
    def n_features(self) -> int:
        return self.weights[0].shape[0]

    def _check(self, features: np.ndarray) -> np.ndarray:
        x = np.asarray(features, dtype=float)
        if x.shape[-1] != self.n_features:
            raise ValueError(f"expected {self.n_features} features, got shape {x.shape}")
        return x

    def value(self, features: np.ndarray) -> np.ndarray | float:
        """Conservative clearance (m) for one (36,) feature vector or a (N, 36) batch."""
        h = np.tanh(self._check(features) @ self._w_in + self._b_in)
        for w, b in zip(self.weights[1:-1], self.biases[1:-1], strict=True):
            h = np.tanh(h @ w + b)
        out = h @ self._w_out + self._b_out
        return float(out) if np.ndim(out) == 0 else out

    def value_and_gradient(self, features: np.ndarray) -> tuple[float, np.ndarray]:
        """Clearance (m) and its gradient wrt the (36,) features (m/m)."""
        x = self._check(features)
        if x.ndim != 1:
            raise ValueError("value_and_gradient takes one feature vector")
        activations = [np.tanh(self._w_in.T @ x + self._b_in)]
        for w, b in zip(self.weights[1:-1], self.biases[1:-1], strict=True):
            activations.append(np.tanh(w.T @ activations[-1] + b))
        value = float(self._w_out @ activations[-1] + self._b_out)
        # Back-propagation: d tanh(z)/dz = 1 − tanh².
        grad = self._w_out * (1.0 - activations[-1] ** 2)
        for w, h in zip(self.weights[-2:0:-1], activations[-2::-1], strict=True):
            grad = (w @ grad) * (1.0 - h**2)
        return value, self._w_in @ grad

    # -- persistence ----------------------------------------------------------------------
    def save(self, path: Path | str) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        arrays = {f"weight_{i}": w for i, w in enumerate(self.weights)}
        arrays |= {f"bias_{i}": b for i, b in enumerate(self.biases)}
        np.savez(
            path,
            **arrays,
            feature_mean=self.feature_mean,
            feature_scale=self.feature_scale,
            clip=self.clip,
            margin=self.margin,
            provenance=json.dumps(self.provenance),
        )
        return path

    @classmethod
    def load(cls, path: Path | str) -> SCABoundary:
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(
                f"no SCA boundary at {path}; train one with `compliant-ds learn sca-boundary`"
            )
        with np.load(path) as data:
            n_layers = sum(1 for key in data.files if key.startswith("weight_"))
            return cls(
                [data[f"weight_{i}"] for i in range(n_layers)],
                [data[f"bias_{i}"] for i in range(n_layers)],
                data["feature_mean"],
                data["feature_scale"],
                float(data["clip"]),
                float(data["margin"]),
                json.loads(str(data["provenance"])),
            )
