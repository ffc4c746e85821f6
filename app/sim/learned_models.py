"""The learned models of the arm, its motion model and its reachable workspace (Chapter 3;
the two-arm scene of Chapter 4 runs them too, `controllers.dual_behaviour`).

`compliant-ds learn catching-ds` runs Table 3.4 on the iiwa model (the palm of the hand,
in the arm's base frame) from the candle posture to random attractors in front of the
robot, then fits the second-order LPV system of Table 3.2b in the attractor's frame and
writes it to ``assets/catching_ds.npz`` with its provenance. The soft-catching controller
loads that file; the committed one is what the command produced.

`compliant-ds learn workspace` samples joint configurations uniformly within the limits,
keeps the palm positions above the mounting plate and away from the arm's own column,
and fits the workspace GMM of Eq. 3.2.1 (``assets/workspace_iiwa7.npz``).
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from app.sim.robot import Arm
from app.sim.robot_models import ASSETS_DIR
from app.sim.scene_builder import ArmPlacement, attach_arm, world_spec
from controllers import lpv
from controllers.demonstrations import (
    Demonstration,
    DemonstrationParams,
    fastest_demonstration,
    random_attractors,
)
from controllers.lpv_learning import direction_error, fit_second_order
from controllers.workspace import WorkspaceModel, fit_workspace, load_workspace

THESIS_DEMONSTRATIONS = 67
"""Demonstrations of the thesis' data set (Fig. 3.8: "The data-set contains 67
demonstrations. The initial point is fixed to the robot's candle position.")."""
MOUNTING_CLEARANCE = 0.05
"""m: the workspace keeps palm positions this far above the base's plane at least (ours: the
palm clear of the mounting plate and the pedestal's top)."""
COLUMN_RADIUS = 0.25
"""m: ... and this far from the base's vertical axis at least (ours: outside the arm's own
column, links 1-3 of radius <= 0.075 m (`app.sim.robot_models`), with the hand beside it)."""
CATCHING_DS_PATH = ASSETS_DIR / "catching_ds.npz"
WORKSPACE_PATH = ASSETS_DIR / "workspace_iiwa7.npz"
# The candle posture, bent slightly at the elbow: the straight candle is a singularity in
# which the palm can move only sideways.
CANDLE = np.array([0.0, 0.3, 0.0, 0.6, 0.0, 0.3, 0.0])
SUBSAMPLE = 5  # learn from every fifth 2 ms sample
# Certified decay margin of the learned model, in the data's time scale (see lpv_learning).
# (ours) 2.5: the smallest of 0.6, 1, 1.5, 2, 2.5, 3 whose rollouts come within 1 cm of the
# attractor as fast as the demonstrations do (1.06 s against 0.96 s; 0.6-2 give 1.5-1.8 s),
# so that the catching DS needs no speed factor κ. The price: its peak speed (2.7 m/s) is
# above the demonstrations' (1.6 m/s); the softness step's joint rows and the IK's bounds
# keep the arm within its limits.
DECAY_RATE = 2.5
# Damping ratio floor of every frozen mode mixture (see lpv.damping_lmi): a hand that
# overshoots its virtual target lunges out at the object and cannot turn back in time.
MIN_DAMPING = 0.9


class ArmKinematics:
    """Forward kinematics and the positional Jacobian of the palm, base at the origin."""

    def __init__(self, variant: str = "iiwa7") -> None:
        spec = world_spec()
        attach_arm(
            spec,
            ArmPlacement(prefix="a/", variant=variant, base_position=(0, 0, 0), tool="hand"),
        )
        self.model = spec.compile()
        self.data = mujoco.MjData(self.model)
        self.arm = Arm(self.model, self.data, "a/")

    def _at(self, q: np.ndarray) -> None:
        self.arm.set_state(q)
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_comPos(self.model, self.data)

    def position(self, q: np.ndarray) -> np.ndarray:
        self._at(q)
        return self.arm.site_pose().position.copy()

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        self._at(q)
        return self.arm.jacobian()[:3].copy()


def in_catching_region(x: np.ndarray) -> bool:
    """Attractors in front of the robot, at catching height, away from its own body."""
    radius = float(np.hypot(x[0], x[1]))
    return bool(x[0] > 0.25 and 0.4 <= radius <= 0.85 and 0.25 <= x[2] <= 1.1)


def generate_demonstrations(
    n: int, seed: int = 0, params: DemonstrationParams | None = None
) -> list[Demonstration]:
    """n fastest feasible demonstrations from the candle posture (those that arrive)."""
    if n < 1:
        raise ValueError(f"need at least one demonstration, got {n}")
    kinematics = ArmKinematics()
    limits = kinematics.arm.limits()
    # Alg-2-1's box: DemonstrationParams' fixed 10 rad/s² (docs/deviations.md: demonstrations
    # in the torque-limit box give a DS the arm cannot follow from the thesis' ready posture).
    params = params or DemonstrationParams()
    rng = np.random.default_rng(seed)
    targets = random_attractors(kinematics.position, limits, rng, n, in_catching_region)
    demos = [
        fastest_demonstration(
            kinematics.position, kinematics.jacobian, CANDLE, target, limits, params
        )
        for target in targets
    ]
    return [d for d in demos if d.reached]


def attractor_frame_data(demos: list[Demonstration]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(ξ - r_D, ξ̇, ξ̈) of every demonstration, stacked (every SUBSAMPLE-th sample)."""
    x = np.vstack([d.x[::SUBSAMPLE] - d.attractor for d in demos])
    xd = np.vstack([d.xd[::SUBSAMPLE] for d in demos])
    xdd = np.vstack([d.xdd[::SUBSAMPLE] for d in demos])
    return x, xd, xdd


def learn_catching_ds(
    n_demos: int = THESIS_DEMONSTRATIONS, seed: int = 0, path: Path | None = CATCHING_DS_PATH
) -> tuple[lpv.SecondOrderLPV, dict[str, Any]]:
    """Generate the demonstrations, learn the second-order LPV system and save it."""
    start = time.perf_counter()
    demos = generate_demonstrations(n_demos, seed)
    generation_time = time.perf_counter() - start
    x, xd, xdd = attractor_frame_data(demos)
    model = fit_second_order(x, xd, xdd, seed=seed, decay_rate=DECAY_RATE, min_damping=MIN_DAMPING)
    report = {
        "command": f"compliant-ds learn catching-ds --demos {n_demos} --seed {seed}",
        "demos_requested": n_demos,
        "demos_used": len(demos),
        "start_posture": CANDLE.tolist(),
        "demonstration_params": {
            **vars(DemonstrationParams()),
            "qdd_max": [DemonstrationParams().qdd_max] * 7,
        },
        "generation_time_s": generation_time,
        "direction_error": direction_error(model.acceleration(x, xd), xdd),
        "demo_peak_speed_m_s_mean": float(
            np.mean([np.linalg.norm(d.xd, axis=1).max() for d in demos])
        ),
        "demo_duration_s_mean": float(np.mean([d.t[-1] for d in demos])),
        "demo_time_to_1cm_s_mean": float(
            np.mean(
                [d.t[np.argmax(np.linalg.norm(d.x - d.attractor, axis=1) < 0.01)] for d in demos]
            )
        ),
        **rollout_metrics(model, demos),
    }
    model = lpv.SecondOrderLPV(
        model.scheduling, model.P, {**model.provenance, **report}, A1=model.A1, A2=model.A2
    )
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        model.save(path)
    return model, report


def rollout_metrics(
    model: lpv.SecondOrderLPV, demos: list[Demonstration], seconds: float = 3.0
) -> dict[str, float]:
    """Rollouts of the model from every demonstration's start, at rest, in the attractor's
    frame: time-aligned RMSE to the demonstration, time to come within 1 cm, peak speed and
    the largest distance to the attractor after ``seconds``."""
    dt = demos[0].t[1] - demos[0].t[0]
    x0 = np.stack([d.x[0] - d.attractor for d in demos])
    x, v = model.rollout(x0, np.zeros_like(x0), dt, int(seconds / dt))
    distance = np.linalg.norm(x, axis=2)
    rmse = [
        np.sqrt(np.mean(np.sum((x[: len(d.t), i] - (d.x - d.attractor)) ** 2, axis=1)))
        for i, d in enumerate(demos)
    ]
    within = distance < 0.01
    return {
        "rollout_rmse_m_mean": float(np.mean(rmse)),
        "rollout_time_to_1cm_s_mean": float(
            np.mean(np.where(within.any(0), within.argmax(0), len(x)) * dt)
        ),
        "rollout_peak_speed_m_s_mean": float(np.linalg.norm(v, axis=2).max(axis=0).mean()),
        "rollout_final_distance_max_m": float(distance[-1].max()),
    }


def load_catching_ds(path: Path = CATCHING_DS_PATH) -> lpv.SecondOrderLPV:
    """The committed catching model (run `compliant-ds learn catching-ds` to rebuild it)."""
    if not path.exists():
        raise FileNotFoundError(f"{path} is missing: run `compliant-ds learn catching-ds`")
    model = lpv.load(path)
    if not isinstance(model, lpv.SecondOrderLPV):
        raise ValueError(f"{path} holds a first-order model; the catching DS is second order")
    return model


def learn_workspace(
    n_samples: int = 20_000, seed: int = 0, path: Path | None = WORKSPACE_PATH
) -> WorkspaceModel:
    """Sample postures, map them through the forward kinematics, fit Eq. 3.2.1, save."""
    start = time.perf_counter()
    kinematics = ArmKinematics()
    arm = kinematics.arm
    rng = np.random.default_rng(seed)
    postures = rng.uniform(arm.q_min, arm.q_max, size=(n_samples, arm.q_min.size))
    points = np.array([kinematics.position(q) for q in postures])
    keep = (points[:, 2] > MOUNTING_CLEARANCE) & (
        np.hypot(points[:, 0], points[:, 1]) > COLUMN_RADIUS
    )
    model = fit_workspace(
        points[keep],
        seed=seed,
        provenance={
            "command": f"compliant-ds learn workspace --samples {n_samples} --seed {seed}",
            "samples": n_samples,
            "frame": "arm base, palm site",
        },
    )
    model = WorkspaceModel(
        model.gmm,
        model.log_threshold,
        {**model.provenance, "training_time_s": time.perf_counter() - start},
    )
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        model.save(path)
    return model


def load_catching_workspace(path: Path = WORKSPACE_PATH) -> WorkspaceModel:
    if not path.exists():
        raise FileNotFoundError(f"{path} is missing: run `compliant-ds learn workspace`")
    return load_workspace(path)
