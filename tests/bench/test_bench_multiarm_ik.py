"""The multi-arm IK benchmark: same problems for every solver, every promised figure."""

from __future__ import annotations

import numpy as np
import pytest

from app.bench.multiarm_ik import (
    BOX_SIZE,
    BOX_SPREAD,
    BOX_START,
    SOLVER_THREADS,
    SOLVERS,
    _Loop,
    run_multiarm_ik_benchmark,
    run_solver,
)
from controllers.sca_boundary import SCABoundary

KEYS = (
    "learned_gamma_us_median",
    "qp_learned_us_median",
    "qp_exact_us_median",
    "qp_pairs_us_median",
    "projection_ds_us_median",
    "slsqp_us_median",
    "mink_us_median",
    "speedup_vs_mink",
)


@pytest.fixture(scope="module")
def far_boundary() -> SCABoundary:
    """A real SCABoundary whose clearance is its clip everywhere (the arms always far)."""
    rng = np.random.default_rng(0)
    return SCABoundary(
        [rng.normal(size=(36, 8)), np.zeros((8, 1))],
        [np.zeros(8), np.ones(1)],
        np.zeros(36),
        np.ones(36),
        clip=0.3,
        margin=0.0,
    )


def test_box_path_starts_at_the_thesis_point_and_holds_the_box_sides() -> None:
    loop = _Loop(run=3)
    base = np.asarray(loop.placements[0].base_position)
    left, right = loop.targets(0.0)
    centre = 0.5 * (left + right)
    assert np.all(np.abs(centre - base - BOX_START) <= BOX_SPREAD)
    assert np.linalg.norm(right - left) == pytest.approx(BOX_SIZE[1])


def test_inactive_collision_rows_change_nothing(far_boundary) -> None:
    """Far apart, every source's rows hold at the box QP's answer: identical motion."""
    reference = run_solver("box_qp", 0, None, seconds=0.2)["qdot_norm"]
    for name in ("qp_exact", "qp_pairs", "qp_learned"):
        np.testing.assert_array_equal(
            run_solver(name, 0, far_boundary, seconds=0.2)["qdot_norm"], reference
        )


def test_every_figure_is_produced(far_boundary) -> None:
    figures = run_multiarm_ik_benchmark(runs=1, seconds=0.04, boundary=far_boundary, progress=False)
    for key in KEYS:
        assert figures[key] > 0, key
    assert set(figures["smoothness"]) == set(SOLVERS)
    assert figures["speedup_vs_mink"] == pytest.approx(
        figures["mink_us_median"] / figures["qp_learned_us_median"]
    )
    assert all(steps == 0 for steps in figures["penetrating_steps"].values())
    # The spread and the conditions are reported: every pool held at the same threads.
    assert {p["threads"] for p in figures["machine"]["thread_pools"]} == {SOLVER_THREADS}
    assert set(figures["quartiles_us"]) == set(figures["run_medians_us"]) == set(SOLVERS)
    lower, upper = figures["speedup_vs_mink_per_step"]["quartiles"]
    assert lower <= figures["speedup_vs_mink_per_step"]["median"] <= upper
    assert len(figures["load_average_1min"]) == 2  # before, and after the one run
    # Every solver also timed by its thread's CPU clock around the same call.
    cpu = figures["cpu_us_median"]
    assert set(cpu) == set(figures["cpu_quartiles_us"]) == set(SOLVERS)
    assert all(value > 0 for value in cpu.values())
    assert figures["speedup_vs_mink_cpu"] == pytest.approx(cpu["mink"] / cpu["qp_learned"])
    lower, upper = figures["speedup_vs_mink_cpu_per_step"]["quartiles"]
    assert lower <= figures["speedup_vs_mink_cpu_per_step"]["median"] <= upper
