"""Centralized two-arm IK solvers side by side (thesis Fig. 4.19 and more).

Run: ``compliant-ds bench multiarm-ik --json benchmarks/results/multiarm_ik.json``.

The protocol of §4.6 ("IK Solver Performance"): a box moves on a straight line towards the
arms from [-3.5 ± 0.05, -0.45 ± 0.05, 0.8 ± 0.05] m (the thesis' robots face -x, ours +x:
x is mirrored; the point is relative to arm 0's base), both hands track it, 5 runs. Ours
where the thesis is silent: the box (60 × 60 × 40 cm, §4.6) travels for BOX_TRAVEL_SECONDS
to the arms' shared space (`app.sca.assessment.shared_space`) and stays there until
RUN_SECONDS; each hand tracks the middle of its own side face (the box's half-width along
the line between the shoulders) through the position part of
`controllers.task_space_ds.pose_ds_twist`, a 3-D task per hand.

Every solver runs its own closed loop q ← q + q̇ dt on the same model (kinematics only, as
the thesis' kuka-rviz simulation), same box paths and seeds, all solvers in lockstep (step
k of each in turn), with the same pinned thread pools and after an untimed warm-up
(`run_multiarm_ik_benchmark`):

- ``qp_learned``, ``qp_exact``, ``qp_pairs``: `app.sca.two_arm_ik.DualArmIK` with proxsuite and
  collision source A, B or C (box QP first, proxsuite when a row would be violated);
- ``qp_learned_dense``: source A with proxsuite's dense solve at every step (what the
  box-first path saves);
- ``box_qp``: no collision rows, the exact box QP (where it applies);
- ``projection_ds``: source A with the projection DS of Eq. 4.5.5 (hard task, W = I);
- ``slsqp``: scipy's SLSQP on the proxsuite path's QP with source A's row as a hard
  inequality (standing in for the authors' Nlopt), warm-started;
- ``mink``: mink 1.3's ``solve_ik`` (proxqp) with a position `FrameTask` per hand whose
  target is the hand moved by the same DS twist over one step, `ConfigurationLimit`,
  `VelocityLimit` and `CollisionAvoidanceLimit` on `app.sca.geometry`'s arm-to-arm pairs
  (gain 0.85, d_min = `app.sca.rows.CLEARANCE_KEPT`, detection 0.1 m as source C).

The model is `app.sim.scene_builder.two_arms` with the hands' finger joints removed (fingers
rigid, straight) so that every solver, mink included, works on exactly the 14 arm DoFs.
Timing per solve includes building the rows (Γ, gradients, Jacobians, distances) but not
the kinematics update every solver shares. Each solve is timed twice: by the wall clock
(each solver's own figure: `DualArmIK`'s ``solve_us``, mink and SLSQP around their call) and
by the CPU time of the calling thread around the same call for every solver alike
(``cpu_*`` keys; the pools are held at one thread, so no solver's work runs elsewhere). On
this shared 2-core machine the wall clock also counts the time a solve waits for a core,
which grows with the load and with the solve's length; the CPU time counts the solve's
own work only (a loaded machine still slows that through shared caches and cores).
Smoothness S = std(L̇)/mean(L̇) (Fig. 4.19b) with L the joint-space path length, L̇ = |q̇|,
per run; task error |J q̇ - ξ̇^R| per step; penetrations are steps with an exact arm-to-arm
distance below zero.
"""

from __future__ import annotations

import importlib.metadata
import math
import os
import pathlib
import platform
import time
from collections.abc import Callable

import mink
import mujoco
import numpy as np
import threadpoolctl
from scipy.optimize import minimize

from app.sca.assessment import shared_space
from app.sca.geometry import ArmArmGeometry
from app.sca.learning import SCA_BOUNDARY_PATH
from app.sca.rows import CLEARANCE_KEPT, CollisionRowBuilder, PairRowParams
from app.sca.two_arm_ik import DualArmIK, DualArmIKParams
from app.sim.robot import Arm
from app.sim.scene_builder import two_arms
from controllers.projection_qp import ProjectionDSParams
from controllers.sca_boundary import SCABoundary
from controllers.task_space_ds import PoseDSParams, pose_ds_twist
from controllers.timing import CONTROL_PERIOD as CONTROL_DT
from controllers.velocity_ik import VelocityIK

BOX_START = np.array([3.5, -0.45, 0.8])
"""Fig. 4.19's start [-3.5, -0.45, 0.8] m with x mirrored, relative to arm 0's base."""
BOX_SPREAD = 0.05
"""± per coordinate of the start (§4.6)."""
BOX_SIZE = np.array([0.6, 0.6, 0.4])
"""The box of §4.6 (m)."""
BOX_TRAVEL_SECONDS = 3.0
"""(ours) The thesis gives a fixed initial speed but not its value: ~1.2 m/s here."""
RUN_SECONDS = 4.0
"""(ours) The thesis' runs gave 35000 points each; 2000 steps here keep SLSQP and the
projection DS within minutes."""
RUNS = 5
"""§4.6: 5 runs per solver."""

SOLVERS = (
    "qp_learned",
    "qp_exact",
    "qp_pairs",
    "qp_learned_dense",
    "box_qp",
    "projection_ds",
    "slsqp",
    "mink",
)
WARMUP_STEPS = 100
"""(ours) Steps every solver runs untimed before the timed runs (lazy imports such as
qpsolvers' proxsuite backend, first allocations, caches)."""
SOLVER_THREADS = 1
"""(ours) Threads of every BLAS and OpenMP pool (numpy's and scipy's OpenBLAS, proxsuite's
OpenMP) while the solvers run, the same for all: each solve is one 14-DoF problem, far
below what a second thread speeds up, and the server runs it on one physics thread; a pool
thread only contends with the machine's other processes."""
PEER_PACKAGES = ("mink", "qpsolvers", "proxsuite", "scipy", "numpy", "mujoco")
"""The libraries whose versions the figures depend on (recorded in the JSON)."""
CVXGEN_US = 358.0
"""The thesis' CVXGEN time per solve (Fig. 4.19a, §4.6)."""
PROJECTION_DS_THESIS_US = 920.0
"""The thesis' projection-DS time per solve (§4.6)."""


def bench_model() -> tuple[mujoco.MjModel, mujoco.MjData, list[Arm], list]:
    """`two_arms` without finger joints (and their actuators), at the home posture."""
    spec, placements = two_arms()
    for actuator in list(spec.actuators):
        if "hand/" in actuator.name:
            spec.delete(actuator)
    for joint in list(spec.joints):
        if "hand/" in joint.name:
            spec.delete(joint)
    model = spec.compile()
    data = mujoco.MjData(model)
    arms = [Arm(model, data, p.prefix) for p in placements]
    if model.nv != 14:
        raise RuntimeError(f"the benchmark model must have the 14 arm DoFs only, has {model.nv}")
    return model, data, arms, placements


def _home(data: mujoco.MjData, model: mujoco.MjModel, arms: list[Arm], placements) -> None:
    for arm, placement in zip(arms, placements, strict=True):
        arm.set_state(np.array(placement.home))
    mujoco.mj_forward(model, data)


def box_targets(arms: list[Arm], base: np.ndarray, run: int) -> Callable[[float], list]:
    """The two hands' targets at time t of run ``run`` (its start is seeded by the run)."""
    rng = np.random.default_rng(run)
    start = base + BOX_START + rng.uniform(-BOX_SPREAD, BOX_SPREAD, 3)
    end, across = shared_space(arms)
    half_width = 0.5 * BOX_SIZE[1] * across

    def targets(t: float) -> list[np.ndarray]:
        s = min(t / BOX_TRAVEL_SECONDS, 1.0)
        centre = start + s * (end - start)
        return [centre - half_width, centre + half_width]

    return targets


class _Loop:
    """Shared closed loop: kinematics, DS twists, recording."""

    def __init__(self, run: int) -> None:
        self.model, self.data, self.arms, self.placements = bench_model()
        _home(self.data, self.model, self.arms, self.placements)
        base = np.asarray(self.placements[0].base_position, dtype=float)
        self.targets = box_targets(self.arms, base, run)
        self.geometry = ArmArmGeometry(self.model, self.arms)
        self.ds = PoseDSParams()

    def twists(self, t: float) -> list[np.ndarray]:
        out = []
        for arm, target in zip(self.arms, self.targets(t), strict=True):
            x, R = arm.site_pose()
            out.append(pose_ds_twist(x, R, target, R, self.ds)[:3])
        return out

    def q(self) -> np.ndarray:
        return np.concatenate([arm.q for arm in self.arms])

    def advance(self, qdot: np.ndarray) -> None:
        for i, arm in enumerate(self.arms):
            arm.set_state(arm.q + qdot[7 * i : 7 * i + 7] * CONTROL_DT)
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_comPos(self.model, self.data)


def _dual_arm_solver(loop: _Loop, name: str, boundary: SCABoundary | None):
    settings = {
        "qp_learned": {"source": "learned"},
        "qp_exact": {"source": "exact"},
        "qp_pairs": {"source": "pairs"},
        "qp_learned_dense": {"source": "learned", "box_first": False},
        "box_qp": {"source": "off"},
        "projection_ds": {"source": "learned", "solver": "projection"},
    }[name]
    ik = DualArmIK(
        loop.model,
        loop.arms,
        DualArmIKParams(task_dims=(3, 3), telemetry=False, **settings),
        boundary=boundary,
        geometry=loop.geometry,
    )

    def solve(twists: list[np.ndarray]) -> tuple[np.ndarray, float]:
        step = ik.solve(loop.data, twists)
        return step.qdot, step.telemetry.solve_us

    return solve


def _slsqp_solver(loop: _Loop, boundary: SCABoundary):
    rows = CollisionRowBuilder(loop.model, loop.arms, "learned", boundary=boundary)
    ik = VelocityIK([arm.limits() for arm in loop.arms], task_dims=[3, 3])
    previous = np.zeros(14)

    def solve(twists: list[np.ndarray]) -> tuple[np.ndarray, float]:
        nonlocal previous
        start = time.perf_counter_ns()
        jacobians = [arm.jacobian()[:3] for arm in loop.arms]
        qp = ik.objective(loop.q(), jacobians, twists)
        row = rows.build(loop.data).inequalities
        C, u = row.C[0], float(row.u[0])
        result = minimize(
            lambda x, H=qp.H, g=qp.g: 0.5 * x @ H @ x + g @ x,
            np.clip(previous, qp.lower, qp.upper),
            jac=lambda x, H=qp.H, g=qp.g: H @ x + g,
            bounds=list(zip(qp.lower, qp.upper, strict=True)),
            constraints=[{"type": "ineq", "fun": lambda x: u - C @ x, "jac": lambda x: -C}],
            method="SLSQP",
            options={"ftol": 1e-10, "maxiter": 200},
        )
        qdot = np.clip(result.x, qp.lower, qp.upper)
        previous = qdot
        return qdot, (time.perf_counter_ns() - start) / 1e3

    return solve


def _mink_solver(loop: _Loop):
    model, data = loop.model, loop.data
    configuration = mink.Configuration(model)
    configuration.data = data  # one state for every solver's loop: mink reads ours
    geometry = loop.geometry
    pairs = [([int(a)], [int(b)]) for a, b in zip(geometry.geom_a, geometry.geom_b, strict=True)]
    detection = PairRowParams().detection_distance
    velocities = {
        f"{arm.prefix}joint{i + 1}": float(v) for arm in loop.arms for i, v in enumerate(arm.qd_max)
    }
    limits = [
        mink.ConfigurationLimit(model),
        mink.VelocityLimit(model, velocities),
        mink.CollisionAvoidanceLimit(
            model,
            pairs,
            gain=PairRowParams().gain,
            minimum_distance_from_collisions=CLEARANCE_KEPT,
            collision_detection_distance=detection,
        ),
    ]
    tasks = [
        mink.FrameTask(
            mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_SITE, arm.tool_site),
            "site",
            position_cost=1.0,
            orientation_cost=0.0,
        )
        for arm in loop.arms
    ]
    damping = DualArmIKParams().weights.damping

    def solve(twists: list[np.ndarray]) -> tuple[np.ndarray, float]:
        start = time.perf_counter_ns()
        for task, arm, twist in zip(tasks, loop.arms, twists, strict=True):
            x = data.site_xpos[arm.tool_site]
            task.set_target(mink.SE3.from_translation(x + twist * CONTROL_DT))
        qdot = mink.solve_ik(configuration, tasks, CONTROL_DT, "proxqp", damping, limits=limits)
        return qdot, (time.perf_counter_ns() - start) / 1e3

    return solve


class SolverRun:
    """One solver's closed-loop run, advanced a step at a time (so that runs interleave)."""

    def __init__(
        self, name: str, run: int, boundary: SCABoundary | None, seconds: float = RUN_SECONDS
    ) -> None:
        self.loop = _Loop(run)
        if name == "slsqp":
            self.solve = _slsqp_solver(self.loop, boundary)
        elif name == "mink":
            self.solve = _mink_solver(self.loop)
        else:
            self.solve = _dual_arm_solver(self.loop, name, boundary)
        self.seconds = seconds
        self.steps = round(seconds / CONTROL_DT)
        self.times = np.empty(self.steps)
        self.cpu_times = np.empty(self.steps)
        self.speed = np.empty(self.steps)
        self.task_error = np.empty(self.steps)
        self.clearance = np.empty(self.steps)

    def step(self, k: int) -> None:
        loop = self.loop
        twists = loop.twists(k * CONTROL_DT)
        start = time.thread_time_ns()
        qdot, us = self.solve(twists)
        self.cpu_times[k] = (time.thread_time_ns() - start) / 1e3
        self.times[k] = us
        self.speed[k] = np.linalg.norm(qdot)
        self.task_error[k] = math.sqrt(
            sum(
                float(np.sum((arm.jacobian()[:3] @ qdot[7 * i : 7 * i + 7] - tw) ** 2))
                for i, (arm, tw) in enumerate(zip(loop.arms, twists, strict=True))
            )
        )
        loop.advance(qdot)
        self.clearance[k] = loop.geometry.minimum(loop.data)

    def figures(self) -> dict:
        hands = [arm.site_pose().position for arm in self.loop.arms]
        final = self.loop.targets(self.seconds)
        return {
            "qdot_norm": self.speed,
            "times_us": self.times,
            "cpu_times_us": self.cpu_times,
            "smoothness": float(np.std(self.speed) / np.mean(self.speed)),
            "task_error": self.task_error,
            "final_position_error_m": float(
                np.mean([np.linalg.norm(h - t) for h, t in zip(hands, final, strict=True)])
            ),
            "penetrating_steps": int(np.sum(self.clearance < 0)),
            "min_clearance_m": float(np.min(self.clearance)),
        }


def run_solver(
    name: str, run: int, boundary: SCABoundary | None, seconds: float = RUN_SECONDS
) -> dict:
    """One closed-loop run of one solver: per-step times and the run's figures."""
    solver = SolverRun(name, run, boundary, seconds)
    for k in range(solver.steps):
        solver.step(k)
    return solver.figures()


def run_interleaved(
    solvers: tuple[str, ...], run: int, boundary: SCABoundary | None, seconds: float
) -> dict[str, dict]:
    """Every solver's run of box path ``run`` in lockstep: step k of each in turn (the order
    rotating with k), so that the machine's state at any moment weighs on all alike."""
    active = [SolverRun(name, run, boundary, seconds) for name in solvers]
    for k in range(active[0].steps):
        shift = k % len(active)
        for solver in active[shift:] + active[:shift]:
            solver.step(k)
    return {name: solver.figures() for name, solver in zip(solvers, active, strict=True)}


def learned_gamma_times(boundary: SCABoundary, run: int = 0, steps: int = 2000) -> np.ndarray:
    """µs of the learned clearance with its joint gradient (features, Jacobians, MLP)."""
    loop = _Loop(run)
    rows = CollisionRowBuilder(loop.model, loop.arms, "learned", boundary=boundary)
    ik = DualArmIK(
        loop.model,
        loop.arms,
        DualArmIKParams(source="learned", task_dims=(3, 3), telemetry=False),
        boundary=boundary,
        geometry=loop.geometry,
    )
    times = np.empty(steps)
    for k in range(steps):
        start = time.perf_counter_ns()
        rows.learned_clearance(loop.data)
        times[k] = (time.perf_counter_ns() - start) / 1e3
        loop.advance(ik.solve(loop.data, loop.twists(k * CONTROL_DT)).qdot)
    return times


def _machine() -> dict:
    """What the figures depend on besides the code: the CPU, the libraries, the thread pools."""
    cpuinfo = pathlib.Path("/proc/cpuinfo")
    lines = cpuinfo.read_text().splitlines() if cpuinfo.exists() else []
    cpu = next(
        (line.split(":", 1)[1].strip() for line in lines if line.startswith("model name")),
        platform.processor(),
    )
    versions = {name: importlib.metadata.version(name) for name in PEER_PACKAGES}
    pools = [
        {"library": p["internal_api"], "prefix": p["prefix"], "threads": p["num_threads"]}
        for p in threadpoolctl.threadpool_info()
    ]
    return {"cpu": cpu, "cpus": os.cpu_count(), "versions": versions, "thread_pools": pools}


def _quartiles(values: np.ndarray) -> list[float]:
    return [float(np.percentile(values, 25)), float(np.percentile(values, 75))]


def run_multiarm_ik_benchmark(
    runs: int = RUNS,
    solvers: tuple[str, ...] = SOLVERS,
    seconds: float = RUN_SECONDS,
    boundary: SCABoundary | None = None,
    progress: bool = True,
) -> dict:
    """Every solver over the same ``runs`` box paths, in one process (``boundary``: the
    learned clearance, `assets/sca_boundary.npz` by default).

    Robust to the machine as far as one process can be: every BLAS and OpenMP pool is held
    at `SOLVER_THREADS` for all solvers alike, from the `WARMUP_STEPS` every solver first
    runs untimed (lazy imports, first allocations) to the last timed step; the runs
    interleave step by step (`run_interleaved`); each step is timed by the wall clock and
    by the thread's CPU time; and the spread is reported: quartiles of the step times, each
    run's median, and the speedup over mink step by step (both solved within the same
    control step of the same box path), with the load average after each run."""
    boundary = boundary or SCABoundary.load(SCA_BOUNDARY_PATH)
    loads = [os.getloadavg()[0]]  # reported: the 2-core machine is shared
    figures: dict = {
        "runs": runs,
        "steps_per_run": round(seconds / CONTROL_DT),
        "warmup_steps": WARMUP_STEPS,
        "solver_threads": SOLVER_THREADS,
        "cvxgen_thesis_us": CVXGEN_US,
        "projection_ds_thesis_us": PROJECTION_DS_THESIS_US,
        "projection_ds_settings": vars(ProjectionDSParams()),
        "smoothness": {},
        "task_error_median": {},
        "final_position_error_m": {},
        "penetrating_steps": {},
        "min_clearance_m": {},
        "quartiles_us": {},
        "run_medians_us": {},
        "cpu_us_median": {},
        "cpu_quartiles_us": {},
        "cpu_run_medians_us": {},
    }
    results: dict[str, list[dict]] = {name: [] for name in solvers}
    with threadpoolctl.threadpool_limits(limits=SOLVER_THREADS):
        run_interleaved(solvers, 0, boundary, WARMUP_STEPS * CONTROL_DT)  # same pools as timed
        figures["machine"] = _machine()
        gamma = learned_gamma_times(boundary, steps=round(seconds / CONTROL_DT))
        for run in range(runs):
            for name, result in run_interleaved(solvers, run, boundary, seconds).items():
                results[name].append(result)
            loads.append(os.getloadavg()[0])
            if progress:
                print(f"run {run + 1}/{runs} done (load {loads[-1]:.1f})", flush=True)
    figures["learned_gamma_us_median"] = float(np.median(gamma))
    figures["learned_gamma_us_p99"] = float(np.percentile(gamma, 99))
    for name, rows in results.items():
        times = np.concatenate([r["times_us"] for r in rows])
        figures[f"{name}_us_median"] = float(np.median(times))
        figures[f"{name}_us_p99"] = float(np.percentile(times, 99))
        figures["quartiles_us"][name] = _quartiles(times)
        figures["run_medians_us"][name] = [float(np.median(r["times_us"])) for r in rows]
        cpu = np.concatenate([r["cpu_times_us"] for r in rows])
        figures["cpu_us_median"][name] = float(np.median(cpu))
        figures["cpu_quartiles_us"][name] = _quartiles(cpu)
        figures["cpu_run_medians_us"][name] = [float(np.median(r["cpu_times_us"])) for r in rows]
        figures["smoothness"][name] = float(np.median([r["smoothness"] for r in rows]))
        figures["task_error_median"][name] = float(
            np.median(np.concatenate([r["task_error"] for r in rows]))
        )
        figures["final_position_error_m"][name] = float(
            np.median([r["final_position_error_m"] for r in rows])
        )
        figures["penetrating_steps"][name] = int(sum(r["penetrating_steps"] for r in rows))
        figures["min_clearance_m"][name] = float(min(r["min_clearance_m"] for r in rows))
    figures["load_average_1min"] = [round(load, 2) for load in loads]
    if "qp_learned" in solvers:
        learned = figures["qp_learned_us_median"]
        if "mink" in solvers:
            figures["speedup_vs_mink"] = figures["mink_us_median"] / learned
            figures["speedup_vs_mink_per_step"] = _paired_speedup(results, "times_us")
            cpu = figures["cpu_us_median"]
            figures["speedup_vs_mink_cpu"] = cpu["mink"] / cpu["qp_learned"]
            figures["speedup_vs_mink_cpu_per_step"] = _paired_speedup(results, "cpu_times_us")
        figures["speedup_vs_cvxgen"] = CVXGEN_US / learned
    return figures


def _paired_speedup(results: dict[str, list[dict]], times: str) -> dict:
    """mink's time over the learned-row QP's, step by step (both solved within the same
    control step of the same box path): median, quartiles and each run's median."""
    pairs = list(zip(results["mink"], results["qp_learned"], strict=True))
    paired = np.concatenate([m[times] / q[times] for m, q in pairs])
    return {
        "median": float(np.median(paired)),
        "quartiles": _quartiles(paired),
        "run_medians": [float(np.median(m[times] / q[times])) for m, q in pairs],
    }


def format_table(figures: dict) -> str:
    lines = [
        f"{'solver':18} {'median µs':>9} {'p99 µs':>8} {'S':>6} {'task err':>9} "
        f"{'final (m)':>9} {'pen. steps':>10} {'min clear':>9}"
    ]
    for name in figures["smoothness"]:
        lines.append(
            f"{name:18} {figures[f'{name}_us_median']:>9.0f} {figures[f'{name}_us_p99']:>8.0f} "
            f"{figures['smoothness'][name]:>6.2f} {figures['task_error_median'][name]:>9.2e} "
            f"{figures['final_position_error_m'][name]:>9.3f} "
            f"{figures['penetrating_steps'][name]:>10d} {figures['min_clearance_m'][name]:>9.3f}"
        )
    return "\n".join(lines)
