"""The simulation in a worker process (issue 25, item 1), driven by real websocket clients.

The worker starts a fresh interpreter (its imports take seconds on a loaded machine), so the
waits here are long; none is a timing assertion.
"""

from __future__ import annotations

import os
import signal
from collections.abc import Iterator
from multiprocessing import resource_tracker

import numpy as np
import pytest

from app.runtime.state import State
from app.web.server import DemoServer
from tests.helpers import connected, notifications, wait_for

STARTUP = 90.0
"""s a test waits for a worker's first frames (ours: imports on a machine shared by others)."""
STEPS = 5
"""100 ms Steps of the scripted run (ours: the throw's flight has begun, its plots move)."""


def _children_of(pid: int) -> list[int]:
    """Every live process whose parent is ``pid`` (/proc; psutil is not a dependency), but
    multiprocessing's resource tracker (started with the first spawned process, it serves
    this interpreter until it exits)."""
    tracker = resource_tracker._resource_tracker._pid
    children = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat") as stat:
                fields = stat.read().rsplit(")", 1)[1].split()
        except OSError:  # it ended meanwhile
            continue
        if int(fields[1]) == pid and fields[0] != "Z" and int(entry) != tracker:
            children.append(int(entry))
    return children


@pytest.fixture
def worker_demo() -> Iterator[DemoServer]:
    demo = DemoServer("catch", port=0, worker=True).start()
    try:
        assert wait_for(lambda: demo.last_readout.time > 0.0, STARTUP)
        yield demo
    finally:
        demo.stop()


def _scripted_run(worker: bool) -> dict[str, list[np.ndarray]]:
    """Paused catch scene: Throw, then STEPS Steps of 100 ms from a client; the plots'
    series the server last sent, once a plot frame read after the last step was shown."""
    demo = DemoServer("catch", port=0, seed=3, worker=worker, paused=True).start()
    try:
        with connected(demo) as (client,):
            client.set_gui_value(demo.step_size, "100 ms")
            assert wait_for(lambda: demo.step_seconds == 0.1)
            assert wait_for(lambda: demo.pump.frames_rendered > 0, STARTUP)
            client.click(demo.panel.buttons["Throw"])
            for k in range(1, STEPS + 1):
                client.click(demo.step_button)
                assert wait_for(lambda k=k: demo.last_readout.time >= 0.1 * k - 1e-9, 60.0)
            assert demo.last_readout.time == pytest.approx(0.1 * STEPS, abs=1e-9)
            assert demo.last_readout.state is State.PAUSED
            frames = demo.pump.frames_rendered
            assert wait_for(lambda: demo.pump.frames_rendered > frames + 10, 60.0)
            return {key: [np.array(s) for s in handle.data] for key, (_, handle) in
                    demo.panel.plots.items()}  # fmt: skip
    finally:
        demo.stop()


def test_the_same_scripted_run_gives_the_same_telemetry_in_a_worker_and_in_process() -> None:
    in_process, in_worker = _scripted_run(worker=False), _scripted_run(worker=True)
    assert in_process.keys() == in_worker.keys() and in_process
    for key, series in in_process.items():
        assert len(series[0]) > 10, key  # the run has telemetry to compare
        for mine, theirs in zip(series, in_worker[key], strict=True):
            np.testing.assert_array_equal(mine, theirs)


def test_a_killed_worker_is_reported_and_reset_brings_the_scene_back(worker_demo) -> None:
    demo = worker_demo
    with connected(demo) as (client,):
        killed = demo.link.process
        assert killed is not None
        os.kill(killed.pid, signal.SIGKILL)
        assert wait_for(
            lambda: any("simulation process stopped" in m for m in notifications(client)), 30.0
        )
        assert wait_for(lambda: "killed by signal 9" in demo.fault_text.content)
        assert demo.last_readout.state is State.FAULTED
        client.click(demo.step_button)  # refused until Reset, and the sender is told why
        assert wait_for(lambda: any("press Reset" in m for m in notifications(client)))
        client.click(demo.reset_button)
        assert wait_for(lambda: demo.link.process is not killed and demo.link.fault is None)
        assert demo.scene_name == "catch"
        assert wait_for(lambda: demo.fault_text.content == "", STARTUP)
        client.click(demo.play_button)
        assert wait_for(lambda: demo.last_readout.time > 0.2, STARTUP)
        assert demo.last_readout.state is State.RUNNING


def test_mouse_perturbation_a_scene_switch_and_a_recording_work_through_the_worker(
    worker_demo,
) -> None:
    demo = worker_demo
    with connected(demo) as (client,):
        body = demo.shown_task.sim.arms[0].body_ids[6]
        group = next(
            g for g in demo.scene_view.mj_scene._mesh_groups if body in [int(b) for b in g.body_ids]
        )
        instance, grab = [int(b) for b in group.body_ids].index(body), np.zeros(3)
        grab[:] = demo.shown_task.sim.data.xpos[body]
        spring = demo.scene_view._spring_line
        client.drag(group.handle.name, instance, "start", grab, grab)
        client.drag(group.handle.name, instance, "update", grab, grab + [0.0, 0.2, 0.0])
        assert wait_for(lambda: spring.visible, 60.0)  # the worker's frames carry the spring
        client.drag(group.handle.name, instance, "end", grab, grab + [0.0, 0.2, 0.0])
        assert wait_for(lambda: not spring.visible, 60.0)
        client.set_gui_value(demo.scene_selector, "contact")
        assert wait_for(lambda: demo.panel is not None and demo.panel.scene.name == "contact", 60)
        assert demo.scene_name == "contact"
        frames = demo.pump.frames_rendered
        assert wait_for(lambda: demo.pump.frames_rendered > frames + 5, 60.0)
        assert wait_for(lambda: demo.last_readout.time > 0.2, 60.0)
        client.click(demo.record.button)
        assert wait_for(lambda: demo.record.button.label == "Stop recording", 60.0)
        started = demo.last_readout.time
        assert wait_for(lambda: demo.last_readout.time > started + 0.5, 60.0)
        client.click(demo.record.button)
        assert wait_for(lambda: demo.record.last_recording[4:8] == b"ftyp", 60.0)  # an MP4
        assert demo.record.button.label == "Record"


def test_no_child_process_is_left_after_the_server_stops() -> None:
    demo = DemoServer("reach", port=0, worker=True).start()
    try:
        assert wait_for(lambda: demo.last_readout.time > 0.0, STARTUP)
        worker = demo.link.process
        assert worker is not None and worker.pid in _children_of(os.getpid())
    finally:
        demo.stop()
    assert not worker.is_alive()
    assert _children_of(os.getpid()) == []


def test_a_stopped_dual_worker_frees_its_scene_before_it_exits(capfd) -> None:
    # Its frozen objects and cycles alive at the interpreter's exit made nanobind (proxsuite's
    # bindings) print "nanobind: leaked 1 instances! ... proxqp.dense.QP" in the terminal.
    demo = DemoServer("dual", port=0, worker=True).start()
    try:
        with connected(demo):
            assert wait_for(lambda: demo.pump.frames_rendered > 10, STARTUP)
    finally:
        demo.stop()
    assert demo.link.process is None or not demo.link.process.is_alive()
    assert "leaked" not in capfd.readouterr().err
