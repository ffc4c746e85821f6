"""The catch scene headless, through the server, and its assessment and benchmark."""

from __future__ import annotations

import json
import multiprocessing
import os
import signal

import numpy as np
import pytest

from app.bench.catch import CATCHING_PARTS
from app.catch.assessment import run_trial
from app.catch.impact import FAILURE_CAUSES
from app.catch.objects import OBJECTS
from app.catch.task import CatchTask
from app.catch.trial import MODES, catch_task, replay, settle
from app.cli import main
from app.experiments.worker_process import WorkerProcess
from app.web.server import DemoServer
from controllers.trajectory_prediction import ballistic_throw
from tests.helpers import wait_for
from tests.web.viser_client import ViserTestClient


@pytest.mark.parametrize("protocol", ["thesis", "ours"])
@pytest.mark.parametrize("name", list(OBJECTS))
def test_a_seeded_soft_throw_is_met_and_judged_for_each_object(name: str, protocol: str) -> None:
    """Whatever the outcome (the physics decides it), the arm goes for the object, touches
    it, and a failure has one of the thesis' causes; in our set-up it meets the object within
    10 cm (at the thesis' ready palm the toy's seed 0 is met 13 cm off: the assessment says
    why)."""
    row = run_trial(seed=0, object_name=name, mode="soft", protocol_name=protocol).as_json()
    assert row["protocol"] == protocol
    assert row["success"] or row["failure_cause"] in FAILURE_CAUSES, row
    assert 0.05 < row["gamma_at_intercept"] <= 1.0
    assert row["intercept_error_m"] < (0.1 if protocol == "ours" else 0.2)
    assert row["intercept_updates"] > 20
    assert row["relative_speed_at_first_contact"] > 0 and row["bounces"] >= 0


def test_a_throw_that_misses_the_workspace_leaves_the_arm_still() -> None:
    scene = CatchTask(seed=0)
    q0 = scene.sim.arms[0].q.copy()
    base = scene.base
    # Far to the side of the robot, well outside its reach.
    scene.throw(ballistic_throw(base + [1.8, 2.5, 0.5], base + [0.0, 3.5, 0.2], 0.5))
    for _ in range(600):
        scene.sim.step()
    assert scene.catcher.telemetry.intercept is None
    assert np.max(np.abs(scene.sim.arms[0].q - q0)) < 0.02
    assert scene.sim.is_finite()


def test_bad_throws_are_refused_and_absurd_speeds_clamped() -> None:
    scene = CatchTask(seed=0)
    palm = scene.sim.arms[0].site_pose().position
    with pytest.raises(ValueError, match="finite"):
        scene.throw(
            ballistic_throw(palm + [1.5, 0, 0], palm, 0.4)._replace(
                velocity=np.array([np.nan, 0, 0])
            )
        )
    with pytest.raises(ValueError, match=r"inside the robot|away from the hand"):
        scene.throw(ballistic_throw(scene.base + [0.02, 0.0, 0.3], palm, 0.4))
    scene.throw(
        ballistic_throw(palm + [1.5, 0, 0], palm, 0.4)._replace(velocity=np.array([-90.0, 0, 0]))
    )
    _, velocity = scene.object_state()
    assert np.linalg.norm(velocity) <= 8.0 + 1e-9
    assert "clamped" in scene.message
    for _ in range(400):
        scene.sim.step()
    assert scene.sim.is_finite()


def test_catch_scene_through_the_server() -> None:
    server = DemoServer(scene="catch", port=0).start()
    client = ViserTestClient(server.port)
    try:
        assert wait_for(lambda: len(server.server.get_clients()) == 1)
        scene = server.app.task
        assert isinstance(scene, CatchTask)
        widgets = server.panel.widgets
        client.set_gui_value(widgets["gamma0"], 1.5)  # outside (0, 1): refused
        client.click(server.panel.buttons["Throw"])
        assert wait_for(lambda: scene.throw_time is not None)
        assert wait_for(lambda: scene.outcome is not None, timeout=30.0)
        assert scene.caught + scene.missed == 1
        assert scene.catcher.params.softness.gamma0 == pytest.approx(0.2)
        client.set_gui_value(widgets["object"], "toy")
        assert wait_for(lambda: scene.object_name == "toy")
        assert scene.sim.is_finite()
    finally:
        client.close()
        server.stop()


def test_assess_catch_writes_the_summary(tmp_path, capsys) -> None:
    out = tmp_path / "catch.json"
    args = ["assess", "catch", "--trials", "1", "--object", "ball", "--json", str(out)]
    assert main([*args, "--workers", "1"]) == 0
    result = json.loads(out.read_text())
    for mode in ("soft", "hard"):
        summary = result["summary"][mode]
        for key in (
            "success_rate",
            "gamma_at_intercept_mean",
            "intercept_error_m_median",
            "relative_speed_at_intercept_median",
        ):
            assert key in summary
        assert "ball" in summary["objects"]
    assert len(result["trials"]) == 2
    assert "Soft catching success" in capsys.readouterr().out


def test_bench_catch_reports_the_step_costs(tmp_path) -> None:
    out = tmp_path / "bench.json"
    assert main(["bench", "catch", "--throws", "1", "--json", str(out)]) == 0
    figures = json.loads(out.read_text())
    for key in (
        "controller_step_us_median",
        "softness_step_us_median",
        "cobyla_softness_step_us_median",
    ):
        assert figures[key] > 0
    # The ratios are of the medians the same file reports, and the file says what ran.
    ratio = figures["controller_step_us_median"] / figures["physics_step_us_median"]
    assert figures["controller_over_physics"] == pytest.approx(ratio)
    speedup = figures["cobyla_softness_step_us_median"] / figures["softness_step_us_median"]
    assert figures["speedup_vs_cobyla"] == pytest.approx(speedup)
    assert figures["softness_problems"] >= 1 and figures["kernel"] == "numpy"
    assert figures["command"].startswith("compliant-ds bench catch --throws 1 --json")
    # Where a catching step's µs go: every part was timed, the γ̈ step and the IK in each.
    parts = {key for key in figures if key.startswith("catching_us_median_")}
    assert parts == {f"catching_us_median_{p}" for p in [*CATCHING_PARTS, "rest"]}
    assert figures["catching_us_median_softness"] > 0 and figures["catching_us_median_ik_solve"] > 0


def test_replays_in_a_worker_process_give_the_rows_of_a_replay_here() -> None:
    task = catch_task(seed=3, object_name="toy")
    settle(task)
    task.run_throw(task.random_throw())
    throw, params = task.last_throw, task.params
    calls = [(throw, "toy", mode, 3, params) for mode in MODES]
    worker = WorkerProcess()
    assert worker.worker_pid() != os.getpid()
    rows = worker.map(replay, calls)
    assert rows == [replay(*call) for call in calls]
    os.kill(worker.worker_pid(), signal.SIGKILL)  # a worker that dies ...
    with pytest.raises(RuntimeError, match="replay process died"):
        worker.map(replay, calls)
    assert worker.map(replay, calls) == rows  # ... is replaced
    pid = worker.worker_pid()
    worker.close()
    assert not any(child.pid == pid for child in multiprocessing.active_children())
