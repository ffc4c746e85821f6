"""The viser server on port 0 with real websocket clients (no browser)."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest

from app.bench.viser_protocol import is_pose_update
from app.web import fanout
from app.web.server import DemoServer
from tests.helpers import connected, serving, wait_for
from tests.web.viser_client import ViserTestClient, move_gizmo


@pytest.fixture
def client(server) -> Iterator[ViserTestClient]:
    c = ViserTestClient(server.port)
    assert wait_for(lambda: len(server.server.get_clients()) == 1)
    yield c
    c.close()


def _mesh_of(server: DemoServer, body_id: int) -> tuple[str, int]:
    for group in server.scene_view.mj_scene._mesh_groups:
        ids = [int(b) for b in group.body_ids]
        if body_id in ids:
            return group.handle.name, ids.index(body_id)
    raise AssertionError(f"body {body_id} has no mesh")


def _hand_error(server: DemoServer) -> float:
    scene = server.app.task
    return float(np.linalg.norm(scene.sim.arms[0].site_pose().position - scene.target_position))


def test_client_receives_the_scene_and_time_advances(server, client) -> None:
    assert wait_for(lambda: client.received > 10)
    t0 = server.app.task.sim.time
    assert wait_for(lambda: server.app.task.sim.time > t0 + 0.5)
    assert server.pump.frames_rendered > 0


def test_mouse_drag_perturbs_the_arm_and_it_recovers(server, client) -> None:
    sim = server.app.task.sim
    body = sim.arms[0].body_ids[6]
    name, instance = _mesh_of(server, body)
    grab = sim.data.xpos[body].copy()
    client.drag(name, instance, "start", grab, grab)
    for _ in range(10):  # updates spread over 0.05 s of simulated time each
        client.drag(name, instance, "update", grab, grab + np.array([0.0, 0.3, 0.0]))
        assert wait_for(lambda t=sim.time: sim.time > t + 0.05)
    assert wait_for(lambda: _hand_error(server) > 0.05)
    client.drag(name, instance, "end", grab, grab + np.array([0.0, 0.3, 0.0]))
    assert wait_for(lambda: sim.spring is None)
    assert wait_for(lambda: _hand_error(server) < 2e-3)


def test_two_clients_watch_and_drive_one_simulation(server, client) -> None:
    second = ViserTestClient(server.port)
    try:
        assert wait_for(lambda: len(server.server.get_clients()) == 2)
        second.set_gui_value(server.speed, 2.0)
        assert wait_for(lambda: server.app.runtime.speed == 2.0)
        target = server.app.task.target_position + np.array([0.1, -0.1, 0.05])
        move_gizmo(client, "/reach/target", target)
        assert wait_for(lambda: np.allclose(server.app.task.target_position, target))
        assert wait_for(lambda: _hand_error(server) < 2e-3)
        before = second.received
        assert wait_for(lambda: second.received > before + 5)
    finally:
        second.close()


def test_bad_input_is_refused_and_the_server_keeps_running(server, client) -> None:
    scene = server.app.task
    target_before = scene.target_position.copy()
    # A NaN target from the gizmo.
    move_gizmo(client, "/reach/target", (float("nan"), 0.0, 1.0))
    # An out-of-range slider value and an unknown scene name sent by the client.
    client.set_gui_value(server.speed, 100.0)
    client.set_gui_value(server.scene_selector, "no-such-scene")
    assert wait_for(lambda: server.speed.value == 1.0)
    assert wait_for(lambda: server.scene_selector.value == "reach")
    t0 = scene.sim.time
    assert wait_for(lambda: scene.sim.time > t0 + 0.3)  # the loop ran its commands since
    assert server.app.runtime.speed == 1.0
    assert server.app.task is scene
    np.testing.assert_array_equal(scene.target_position, target_before)
    assert scene.sim.is_finite()


def test_a_client_that_disconnects_mid_drag_releases_the_spring(server) -> None:
    leaving = ViserTestClient(server.port)
    assert wait_for(lambda: len(server.server.get_clients()) == 1)
    sim = server.app.task.sim
    body = sim.arms[0].body_ids[4]
    name, instance = _mesh_of(server, body)
    grab = sim.data.xpos[body].copy()
    leaving.drag(name, instance, "start", grab, grab)
    leaving.drag(name, instance, "update", grab, grab + np.array([0.2, 0.0, 0.0]))
    assert wait_for(lambda: sim.spring is not None)
    leaving.close()
    assert wait_for(lambda: sim.spring is None)
    assert wait_for(lambda: _hand_error(server) < 2e-3)
    assert sim.is_finite()


def test_record_button_offers_the_live_session_as_an_mp4(server, client) -> None:
    live = server.app.recording
    client.click(server.record.button)
    assert wait_for(lambda: live.recorder is not None)
    assert wait_for(lambda: server.record.button.label == "Stop recording")
    assert wait_for(lambda: len(live.recorder.frames) >= 10)
    client.click(server.record.button)
    assert wait_for(lambda: live.recorder is None)
    # An MP4 file, once the loop has heard of it.
    assert wait_for(lambda: server.record.last_recording[4:8] == b"ftyp")
    # The loop relabels the button after the encoding (a loaded machine took longer).
    assert wait_for(lambda: server.record.button.label == "Record")


def test_clients_are_sent_one_encoding_of_each_broadcast_window() -> None:
    with serving("reach") as demo, connected(demo, 3) as clients:
        shared, before = fanout.ENCODER.shared, [c.received for c in clients]
        assert wait_for(
            lambda: all(c.received > n + 10 for c, n in zip(clients, before, strict=True))
        )
        assert fanout.ENCODER.shared > shared
        for client in clients:  # and every client decodes the moving scene from them
            assert client.read_error is None
            assert wait_for(lambda client=client: is_pose_update(client.messages[-50:]))
