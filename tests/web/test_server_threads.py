"""The server writes to viser only on viser's event loop, and frees cyclic garbage promptly."""

from __future__ import annotations

import asyncio
import dataclasses
import gc
import threading
import weakref

import numpy as np
import pytest
import viser
from viser.infra import _async_message_buffer

from app.runtime import commands as cmd
from app.runtime.state import State
from app.web.memory import GC_PERIOD
from tests.helpers import connected, notifications, serving, view_of, wait_for


@dataclasses.dataclass
class Pushes:
    """Messages pushed into viser's buffers, as (thread, message type)."""

    all: list[tuple[str, str]] = dataclasses.field(default_factory=list)
    off_loop: list[tuple[str, str]] = dataclasses.field(default_factory=list)


@pytest.fixture
def pushes(monkeypatch) -> Pushes:
    """Records from the moment viser's constructor returns (it pushes its defaults from the
    constructing thread, before any client can wait on the buffer)."""
    push = _async_message_buffer.AsyncMessageBuffer.push
    construct = viser.ViserServer.__init__
    seen = Pushes()
    constructed = threading.Event()

    def constructing(server, *args, **kwargs) -> None:
        construct(server, *args, **kwargs)
        constructed.set()

    def recording_push(buffer, message) -> None:
        if not constructed.is_set():
            return push(buffer, message)
        try:
            on_loop = asyncio.get_running_loop() is buffer.event_loop
        except RuntimeError:
            on_loop = False
        entry = (threading.current_thread().name, type(message).__name__)
        seen.all.append(entry)
        if not on_loop:
            seen.off_loop.append(entry)
        push(buffer, message)

    monkeypatch.setattr(_async_message_buffer.AsyncMessageBuffer, "push", recording_push)
    monkeypatch.setattr(viser.ViserServer, "__init__", constructing)
    return seen


class Failing:
    """A command whose bug reaches every client through the physics thread's on_error."""

    def apply(self, app) -> None:
        raise RuntimeError("a bug in a command")


def test_every_viser_write_happens_on_the_event_loop(pushes: Pushes) -> None:
    """viser's AsyncMessageBuffer.push sets an asyncio.Event from the caller's thread; from
    the physics thread or viser's callback pool that races the loop ("deque mutated during
    iteration"). Everything a lecture does must push from the loop."""
    with serving("catch") as demo, connected(demo, 2) as (presenter, student):
        sim = demo.task.sim
        presenter.set_gui_value(demo.speed, 2.0)  # accepted
        presenter.set_gui_value(demo.speed, 100.0)  # refused: a notification, a restore
        presenter.set_gui_value(demo.panel.widgets["gamma0"], 0.4)
        presenter.click(demo.panel.buttons["Throw"])
        presenter.set_gui_value(demo.plot_window, "5 s")
        presenter.click(view_of(demo, 0).share)
        student.set_gui_value(view_of(demo, 1).follow, True)
        student.set_gui_value(view_of(demo, 1).camera, "no such camera")
        body = sim.arms[0].body_ids[4]
        groups = demo.scene_view.mj_scene._mesh_groups
        group = next(g for g in groups if body in [int(b) for b in g.body_ids])
        instance = [int(b) for b in group.body_ids].index(body)
        grab = sim.data.xpos[body].copy()
        presenter.drag(group.handle.name, instance, "start", grab, grab)
        presenter.drag(group.handle.name, instance, "update", grab, grab + [0.0, 0.2, 0.0])
        assert wait_for(lambda: sim.spring is not None)
        presenter.drag(group.handle.name, instance, "end", grab, grab + [0.0, 0.2, 0.0])
        demo.app.submit(Failing())
        assert wait_for(lambda: any("a bug in a command" in m for m in notifications(student)))
        presenter.click(demo.record.button)
        live = demo.app.recording
        assert wait_for(lambda: live.recorder is not None and len(live.recorder.frames) >= 3)
        presenter.click(demo.record.button)
        assert wait_for(lambda: live.recorder is None)
        presenter.set_gui_value(demo.scene_selector, "reach")
        assert wait_for(lambda: demo.app.scene.name == "reach")
        frames = demo.pump.frames_rendered
        assert wait_for(lambda: demo.pump.frames_rendered > frames + 10)
        demo.app.submit(cmd.Step(demo.step_seconds))
        assert wait_for(lambda: demo.app.state is State.PAUSED)
    assert len(pushes.all) > 500  # the scene, its poses, the panel, notifications
    assert pushes.off_loop == [], pushes.off_loop


def test_cyclic_garbage_is_freed_within_a_collection_period() -> None:
    """A task in a reference cycle holds MuJoCo's native memory; the server must not wait
    for Python's rare full collection to free it."""

    class Holder:
        pass

    with serving("reach"):
        holder = Holder()
        holder.cycle = holder  # type: ignore[attr-defined]
        holder.native = np.ones(1_000_000)  # type: ignore[attr-defined]
        gone = weakref.ref(holder)
        gc.collect()  # the holder survives into the oldest generation, as a task does
        del holder
        assert wait_for(lambda: gone() is None, timeout=3 * GC_PERIOD + 2.0)
        # The long-lived objects are frozen: a full collection visits a small share.
        assert len(gc.get_objects()) < 0.2 * gc.get_freeze_count()
    assert gc.get_freeze_count() == 0  # stopped: everything may be freed again


def test_a_busy_event_loop_does_not_stop_the_simulation() -> None:
    """The physics thread reads each frame and hands it over without waiting: a loop busy
    with the network drops frames, the simulation goes on."""
    with serving("reach") as demo:
        assert wait_for(lambda: demo.pump.frames_rendered > 3)
        busy, release = threading.Event(), threading.Event()

        def hold_the_loop() -> None:
            busy.set()
            release.wait(10.0)

        demo.server.get_event_loop().call_soon_threadsafe(hold_the_loop)
        try:
            assert busy.wait(5.0)
            t0, dropped = demo.task.sim.time, demo.pump.frames_dropped
            assert wait_for(lambda: demo.task.sim.time > t0 + 0.3)
            assert demo.pump.frames_dropped > dropped
        finally:
            release.set()
        frames = demo.pump.frames_rendered
        assert wait_for(lambda: demo.pump.frames_rendered > frames + 3)


def test_stopping_a_server_leaves_no_task_pending_on_its_loop(caplog) -> None:
    # The catch scene's side-by-side view plays on viser's loop; a server stopped under it
    # left that task pending ("Task was destroyed but it is pending!" once collected).
    with serving("catch") as demo:
        assert demo.scene_view.side_by_side is not None
        player = demo.scene_view.side_by_side._player
    with caplog.at_level("ERROR", logger="asyncio"):
        gc.collect()
    assert player.done()
    assert not [r for r in caplog.records if "destroyed but it is pending" in r.getMessage()]
