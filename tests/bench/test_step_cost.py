"""The step-cost benchmarks' measurement: physics timed on a copy, controller calls counted."""

from __future__ import annotations

import json

import numpy as np
import pytest

from app.bench.step_cost import (
    PHASE_SNAPSHOT_STEP,
    phase_figures,
    phase_snapshots,
    physics_by_phase,
    physics_step_us,
    ratio_figures,
    replaced,
    timed,
    timed_control,
    timed_steps,
)
from app.cli import main
from app.registry import SCENES


def test_physics_is_timed_on_a_copy_and_the_controller_on_every_step() -> None:
    task = SCENES["reach"].create(seed=0)
    times = timed_control(task.sim)
    for _ in range(25):
        task.sim.step()
    qpos, t = task.sim.data.qpos.copy(), task.sim.time
    physics = physics_step_us(task.sim, repeats=50)
    np.testing.assert_array_equal(task.sim.data.qpos, qpos)
    assert task.sim.time == t
    assert len(times) == 25 and physics.shape == (50,) and np.all(physics > 0)


def test_ratio_figures_divide_the_medians() -> None:
    figures = ratio_figures(np.array([10.0, 30.0, 20.0]), np.array([4.0, 5.0, 6.0]))
    assert figures["controller_step_us_median"] == 20.0
    assert figures["physics_step_us_median"] == 5.0
    assert figures["controller_over_physics"] == pytest.approx(4.0)


def test_bench_reach_writes_the_ratio(tmp_path) -> None:
    out = tmp_path / "reach.json"
    assert main(["bench", "reach", "--repeats", "2", "--json", str(out)]) == 0
    figures = json.loads(out.read_text())
    assert figures["controller_steps"] == 2000 and figures["passes"] == 2
    ratio = figures["controller_step_us_median"] / figures["physics_step_us_median"]
    assert figures["controller_over_physics"] == pytest.approx(ratio)


def test_timed_steps_label_each_step_with_the_phase_it_began_in() -> None:
    class Counter:
        phase = "before"

        def step(self, n: int) -> int:
            self.phase = "after"  # the phase changes during the step
            return n + 1

    controller = Counter()
    times = timed_steps(controller, lambda: controller.phase)
    assert [controller.step(1), controller.step(2)] == [2, 3]
    assert [phase for phase, _ in times] == ["before", "after"]
    assert all(t > 0 for _, t in times)


def test_phase_figures_take_the_median_of_the_passes_medians() -> None:
    passes = [[("a", 10.0), ("a", 30.0), ("b", 50.0)], [("a", 20.0), ("a", 40.0), ("b", 70.0)]]
    figures = phase_figures(passes, np.array([4.0, 5.0, 6.0]))
    assert figures["controller_step_us_median"] == 35.0  # medians 30 and 40
    assert figures["controller_step_us_median_a"] == 25.0  # 20 and 30
    assert figures["controller_step_us_median_b"] == 60.0
    assert figures["controller_over_physics_b"] == pytest.approx(12.0)
    assert figures["controller_over_physics"] == pytest.approx(7.0)
    assert figures["controller_step_us_p99"] == pytest.approx(np.percentile([10, 30, 50], 99))
    alone = phase_figures(passes, np.array([5.0]), per_phase=False)
    assert not [key for key in alone if key.endswith(("_a", "_b"))]
    with pytest.raises(ValueError, match="at least one pass"):
        phase_figures([], np.array([5.0]))


def test_phase_snapshots_copy_the_state_inside_each_phase() -> None:
    task = SCENES["reach"].create(seed=0)
    times: list[tuple[str, float]] = []
    snapshots = phase_snapshots(task.sim, times)
    for i in range(PHASE_SNAPSHOT_STEP + 10):
        times.append(("first" if i < 30 else "second", 1.0))  # as timed_steps would
        task.sim.step()
        if i == PHASE_SNAPSHOT_STEP - 1:
            expected = task.sim.data.qpos.copy()
    assert list(snapshots) == ["first"]  # "second" ran 5 steps only
    np.testing.assert_array_equal(snapshots["first"].qpos, expected)
    physics = physics_by_phase(task.sim, snapshots, repeats=20)
    assert physics["first"].shape == (20,)
    figures = phase_figures([times], np.array([2.0]), phase_physics_us=[{"first": np.array([4.0])}])
    assert figures["physics_step_us_median_first"] == 4.0
    assert figures["controller_over_physics_first"] == 0.25  # its own physics
    assert figures["controller_over_physics_second"] == 0.5  # the overall physics


def test_a_timed_call_returns_its_result_and_replaced_attributes_come_back() -> None:
    class Owner:
        def double(self, x: int) -> int:
            return 2 * x

    owner, took = Owner(), []
    assert timed(owner.double, took.append)(3) == 6
    assert len(took) == 1 and took[0] >= 0
    with pytest.raises(RuntimeError), replaced((owner, "double", timed(owner.double, took.append))):
        assert owner.double(4) == 8 and len(took) == 2
        raise RuntimeError("a measurement that fails")
    assert owner.double(5) == 10 and len(took) == 2  # the original again: not timed
