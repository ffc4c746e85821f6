"""The dual-reach scene headless and through the server: the arms pass without touching."""

from __future__ import annotations

import numpy as np
import pytest

from app.registry import SCENES
from app.sca.task import TARGET_RADIUS
from app.web.server import DemoServer
from tests.helpers import connected, serving, wait_for
from tests.web.viser_client import ViserTestClient, move_gizmo


def _min_clearance_over(task, seconds: float) -> float:
    clearance = np.inf
    for _ in range(round(seconds / task.sim.control_dt)):
        task.sim.step()
        clearance = min(clearance, float(task.closest.distance[0]))
    return clearance


@pytest.mark.parametrize("source", ["learned", "exact"])
def test_swapped_targets_make_the_arms_pass_without_touching(source) -> None:
    scene = SCENES["dual-reach"]
    task = scene.create(seed=0)
    scene.table.set(task, "source", source)
    task.swap_targets()
    assert _min_clearance_over(task, 2.5) > 0.0
    arm = task.sim.arms[0]
    assert np.all(arm.q >= arm.q_min - 1e-6) and np.all(arm.q <= arm.q_max + 1e-6)


@pytest.mark.parametrize("source", ["learned", "exact", "pairs"])
def test_the_shown_closest_pair_is_the_current_states(source) -> None:
    """The closest pair the scene shows and plots comes from the IK's own step (measured
    once a step): it is the exact closest pair of the state the controller saw, every step."""
    scene = SCENES["dual-reach"]
    task = scene.create(seed=0)
    scene.table.set(task, "source", source)
    task.swap_targets()
    geometry, control, measured = task.ik.geometry, task.sim.controller, []

    def control_then_measure(sim) -> None:
        control(sim)
        measured.append(geometry.closest(sim.data))  # before the physics moves the arms

    task.sim.controller = control_then_measure
    for _ in range(40):
        task.sim.step()
        for shown, expected in zip(task.closest, measured[-1], strict=True):
            np.testing.assert_array_equal(shown, expected)
        assert task.telemetry.clearance_exact == float(task.closest.distance[0])


def test_without_avoidance_the_swapped_arms_collide() -> None:
    scene = SCENES["dual-reach"]
    task = scene.create(seed=0)
    scene.table.set(task, "source", "off")
    task.swap_targets()
    assert _min_clearance_over(task, 2.5) < 0.0
    assert task.sim.is_finite()


def test_dual_reach_through_the_server_switches_the_source_live() -> None:
    server = DemoServer(scene="dual-reach", port=0).start()
    client = ViserTestClient(server.port)
    try:
        assert wait_for(lambda: len(server.server.get_clients()) == 1)
        task = server.app.task
        widgets = server.panel.widgets
        for source in ("off", "pairs", "learned"):
            client.set_gui_value(widgets["source"], source)
            assert wait_for(lambda source=source: task.ik.params.source == source)
        client.set_gui_value(widgets["solver"], "projection")
        assert wait_for(lambda: task.ik.params.solver == "projection")
        target = task.targets[1][0] + np.array([0.0, 0.0, 0.1])
        move_gizmo(client, "/dual_reach/target1", target)
        assert wait_for(lambda: np.allclose(task.targets[1][0], target))
        t0 = task.sim.time
        assert wait_for(lambda: task.sim.time > t0 + 0.2)
        assert task.telemetry.solver == "projection" and task.sim.is_finite()
    finally:
        client.close()
        server.stop()


def test_the_swap_targets_button_swaps_the_targets() -> None:
    with serving("dual-reach") as demo, connected(demo) as (client,):
        task = demo.app.task
        before = [position.copy() for position, _ in task.targets]
        client.click(demo.panel.buttons["Swap targets"])
        assert wait_for(lambda: not np.allclose(task.targets[0][0], before[0]))
        for index, other in ((0, 1), (1, 0)):  # the other's target, within this arm's reach
            offset = before[other] - task.base(index)
            offset *= min(1.0, TARGET_RADIUS / np.linalg.norm(offset))
            np.testing.assert_allclose(task.targets[index][0], task.base(index) + offset)
        status = demo.panel._status[0][1]
        assert wait_for(lambda: "cm from their targets" in status.content)
