"""The generic panel and the shared controls, through the server with real websocket clients."""

from __future__ import annotations

import numpy as np
import pytest
import viser

from app.cli import build_parser
from app.core.overlays import Plot, clipped, steady_y_range, y_limits
from app.recording.screencast import ScriptPlayer, parse_script
from app.registry import SCENES
from app.runtime import commands as cmd
from app.runtime.demo_app import MAX_ERRORS_KEPT, DemoApp
from app.runtime.frames import FrameReader
from app.runtime.pacing import STEP_SIZES
from app.web.panel import ScenePanel
from app.web.server import PLOT_WINDOWS
from tests.helpers import FakeClock, connected, notifications, serving, view_of, wait_for
from tests.web.viser_client import ViserTestClient


def _camera_positions(client: ViserTestClient) -> list[tuple[float, ...]]:
    return [tuple(m["position"]) for m in client.of_type("SetCameraPositionMessage")]


def test_each_client_chooses_its_own_camera() -> None:
    with serving("reach") as demo, connected(demo, 2) as (first, second):
        presets = demo.task.camera_presets()
        oblique, top = presets["Oblique"].position, presets["Top"].position
        assert wait_for(lambda: pytest.approx(oblique) in _camera_positions(second))
        first.set_gui_value(view_of(demo, 0).camera, "Top")
        assert wait_for(lambda: pytest.approx(top) in _camera_positions(first))
        wait_for(lambda: False, timeout=0.3)
        assert pytest.approx(top) not in _camera_positions(second)


def test_a_follower_sees_the_presenters_view() -> None:
    with serving("reach") as demo, connected(demo, 2) as (presenter, follower):
        follower.set_gui_value(view_of(demo, 1).follow, True)
        assert wait_for(lambda: view_of(demo, 1).follow.value)
        presenter.set_gui_value(view_of(demo, 0).camera, "Top")
        top = demo.task.camera_presets()["Top"].position
        assert wait_for(lambda: pytest.approx(top) in _camera_positions(presenter))
        assert pytest.approx(top) not in _camera_positions(follower)
        presenter.click(view_of(demo, 0).share)
        assert wait_for(lambda: pytest.approx(top) in _camera_positions(follower))


def test_switching_scenes_rebuilds_every_clients_camera_presets() -> None:
    with serving("reach") as demo, connected(demo) as (client,):
        view = view_of(demo, 0)
        assert "Thrower" not in view.camera.options
        client.set_gui_value(demo.scene_selector, "catch")
        assert wait_for(lambda: demo.app.scene.name == "catch", timeout=20.0)
        assert wait_for(lambda: "Thrower" in view.camera.options)
        assert {"Oblique", "Front", "Side", "Top"} <= set(view.camera.options)
        client.set_gui_value(view.camera, "Thrower")
        thrower = demo.task.camera_presets()["Thrower"].position
        assert wait_for(lambda: pytest.approx(thrower) in _camera_positions(client))


@pytest.mark.parametrize("label", list(STEP_SIZES))
def test_step_advances_the_chosen_amount_and_the_readout_shows_milliseconds(label) -> None:
    with serving("reach", paused=True) as demo, connected(demo) as (client,):
        client.set_gui_value(demo.step_size, label)
        assert wait_for(lambda: demo.step_size.value == label)
        client.click(demo.step_button)
        expected = STEP_SIZES[label]
        assert wait_for(lambda: demo.task.sim.time >= expected - 1e-9)
        assert demo.task.sim.time == pytest.approx(expected)
        assert wait_for(lambda: f"t = {expected:.3f} s · paused" in demo.readout.content)


def test_a_refused_value_is_told_to_its_sender_and_the_widget_restored() -> None:
    with serving("catch") as demo, connected(demo, 2) as (sender, other):
        sender.set_gui_value(demo.speed, 10.0)
        sender.set_gui_value(demo.panel.widgets["gamma0"], 1.5)
        assert wait_for(lambda: len(notifications(sender)) >= 2)
        messages = notifications(sender)
        assert any("speed must be between 0.25x and 4.0x, got 10.0" in m for m in messages)
        assert any("γ(0) initial softness" in m and "[0.05, 0.95]" in m for m in messages)
        assert not notifications(other)
        assert wait_for(lambda: demo.speed.value == 1.0)
        assert wait_for(lambda: demo.panel.widgets["gamma0"].value == pytest.approx(0.2))
        assert demo.app.runtime.speed == 1.0
        assert demo.task.params.softness.gamma0 == pytest.approx(0.2)


def test_omega_and_rho_from_the_robot_show_the_values_in_force_and_are_disabled() -> None:
    with serving("contact") as demo, connected(demo) as (client,):
        widgets = demo.panel.widgets
        client.set_gui_value(widgets["limits_from_robot"], False)  # whatever the default is
        assert wait_for(lambda: not widgets["omega"].disabled and not widgets["rho"].disabled)
        client.set_gui_value(widgets["limits_from_robot"], True)
        assert wait_for(lambda: widgets["omega"].disabled and widgets["rho"].disabled)
        table, task = demo.app.scene.table, demo.task
        assert wait_for(
            lambda: widgets["rho"].value == pytest.approx(table.entry("rho").get(task), abs=1e-9)
        )
        # The slider hides; a disabled box of the same label shows the value in force.
        box = demo.panel.decided_boxes["omega"]
        assert wait_for(lambda: box.visible and box.disabled and not widgets["omega"].visible)
        assert box.value == pytest.approx(table.entry("omega").get(task), abs=1e-9)
        assert box.label == widgets["omega"].label
        decided = "ω modulation rate (1/s) is decided by ρ, ω from the robot's limits = on"
        assert box.hint == "decided by ρ, ω from the robot's limits = on"
        for handle in (widgets["omega"], box):  # a value sent anyway is refused, named
            before = len(notifications(client))
            client.set_gui_value(handle, 2.0)
            assert wait_for(lambda before=before: len(notifications(client)) > before)
            assert any(decided in m for m in notifications(client)[before:])
            assert all("SetParameter" not in m for m in notifications(client))
        client.set_gui_value(widgets["limits_from_robot"], False)
        assert wait_for(lambda: not widgets["omega"].disabled and widgets["omega"].visible)
        assert not box.visible


def test_the_same_script_gives_the_same_telemetry_headless_and_through_the_server() -> None:
    scene = SCENES["catch"]
    headless = scene.create(seed=4)
    script = [
        {"t": 0.0, "action": "set", "name": "gamma0", "value": 0.5},
        {"t": 0.0, "action": "throw"},
    ]
    ScriptPlayer(scene, headless, parse_script(script, scene, headless)).advance_to(0.6)
    with serving("catch", paused=True, seed=4) as demo, connected(demo) as (client,):
        task = demo.task
        client.set_gui_value(demo.panel.widgets["gamma0"], 0.5)
        assert wait_for(lambda: task.params.softness.gamma0 == 0.5)
        client.click(demo.panel.buttons["Throw"])
        assert wait_for(lambda: task.throw_time is not None)
        client.set_gui_value(demo.step_size, "100 ms")
        assert wait_for(lambda: demo.step_size.value == "100 ms")
        for k in range(1, 7):
            client.click(demo.step_button)
            assert wait_for(lambda k=k: task.sim.time >= 0.1 * k - 1e-9, timeout=20.0)
        np.testing.assert_array_equal(np.array(task.history), np.array(headless.history))
        np.testing.assert_array_equal(task.sim.data.qpos, headless.sim.data.qpos)


def test_the_plot_window_selects_how_much_history_is_shown() -> None:
    server = viser.ViserServer(port=0, verbose=False)
    try:
        scene = SCENES["contact"]
        task = scene.create(seed=0)
        panel = ScenePanel(server, scene, task, lambda event, make: True, lambda *a: None)
        for _ in range(round(6.0 / task.sim.control_dt)):
            task.sim.step()
        spans, reader = {}, FrameReader(scene)
        for label, seconds in PLOT_WINDOWS.items():
            panel.show_plots(reader.read_plots(task, seconds))
            t = panel.plots["distance"][1].data[0]
            spans[label] = t[-1] - t[0]
        assert spans["2 s"] == pytest.approx(2.0, abs=0.05)
        assert spans["5 s"] == pytest.approx(5.0, abs=0.05)
        assert spans["10 s"] == pytest.approx(6.0, abs=0.05)  # all there is after 6 s
        low, high = panel.plots["distance"][1].scales["y"]["range"]
        assert high - low >= 0.05
        # The x axis is the time before the newest sample, on a fixed range: the window.
        assert t[-1] == 0.0
        assert panel.plots["distance"][1].scales["x"]["range"] == (-10.0, 0.0)
    finally:
        server.stop()


def test_a_y_axis_is_rounded_and_changes_only_when_the_data_leave_or_shrink_in_it() -> None:
    plot = Plot("p", (), lambda task: np.zeros((0, 2)), min_span=0.1)
    axis = steady_y_range(plot, np.array([0.13, 0.87]), None)
    assert axis == (0.0, 1.0)
    assert steady_y_range(plot, np.array([0.2, 0.6]), axis) == axis  # fits: kept
    assert steady_y_range(plot, np.array([0.2, 1.3]), axis) == (0.0, 1.5)  # beyond: grows
    assert steady_y_range(plot, np.array([0.40, 0.45]), axis) == pytest.approx((0.35, 0.5))
    # A clipped plot's axis stays inside its clip; samples beyond are drawn on the edge.
    far = Plot("d", (), lambda task: np.zeros((0, 2)), min_span=0.1, y_range=(0.0, 0.5),
               y_clip=(0.0, 3.0))  # fmt: skip
    drawn = clipped(far, np.array([29.0, 30.0]))
    assert drawn.tolist() == [3.0, 3.0]
    assert steady_y_range(far, drawn, None) == (0.0, 3.0)


def _gui_updates(client: ViserTestClient, uuid: str, key: str) -> int:
    return sum(
        1 for m in client.of_type("GuiUpdateMessage") if m["uuid"] == uuid and key in m["updates"]
    )


def test_plots_send_their_scales_only_when_the_axes_change() -> None:
    with serving("contact") as demo, connected(demo) as (client,):
        uuids = [handle._impl.uuid for _, handle in demo.panel.plots.values()]
        assert wait_for(lambda: all(_gui_updates(client, u, "data") >= 30 for u in uuids), 30)
        for uuid in uuids:
            assert _gui_updates(client, uuid, "scales") <= _gui_updates(client, uuid, "data") / 3


def test_no_update_reaches_a_component_removed_by_a_scene_switch() -> None:
    with serving("catch") as demo, connected(demo) as (client,):
        for scene in ("contact", "dual", "catch"):
            assert wait_for(lambda: _gui_updates(client, _first_plot(demo), "data") >= 3, 30)
            demo.app.submit(cmd.LoadScene(scene))
            assert wait_for(lambda scene=scene: demo.app.scene.name == scene, 60)
        assert wait_for(lambda: _gui_updates(client, _first_plot(demo), "data") >= 3, 30)
        removed, late, hurried = set(), [], []
        messages = list(client.messages)
        last_update: dict[str, int] = {}
        for i, m in enumerate(messages):
            if m.get("type") == "GuiRemoveMessage":
                removed.add(m["uuid"])
                # Removed only once the next scene's plots have been sent frames: viser's
                # client applies a batch's updates after its removals, so an update of a
                # component just before its removal would find it gone in the browser.
                if (
                    m["uuid"] in last_update
                    and _plot_frames(messages, last_update[m["uuid"]], i) < 3
                ):
                    hurried.append(m["uuid"])
            elif m.get("type") == "GuiUpdateMessage":
                if m["uuid"] in removed:
                    late.append(m)
                last_update[m["uuid"]] = i
        assert removed, "a scene switch removes the old panel (at the switch after)"
        assert late == []
        assert hurried == []


def _plot_frames(messages: list[dict], start: int, end: int) -> int:
    """Plot data updates in ``messages[start + 1 : end]`` to plots created after ``start``
    (the next scene's)."""
    created = {m["uuid"] for m in messages[start + 1 : end] if m.get("type") == "GuiUplotMessage"}
    return sum(
        1
        for m in messages[start + 1 : end]
        if m.get("type") == "GuiUpdateMessage" and m["uuid"] in created and "data" in m["updates"]
    )


def _first_plot(demo) -> str:
    return next(iter(demo.panel.plots.values()))[1]._impl.uuid


def test_plot_limits_span_at_least_the_minimum_so_ticks_differ() -> None:
    assert y_limits(np.array([0.1, 0.1, np.nan]), 0.05, None) == pytest.approx((0.075, 0.125))
    assert y_limits(np.array([-1.0, 3.0]), 0.05, None) == (-1.0, 3.0)
    assert y_limits(np.array([0.4, 0.5]), 0.1, (0.0, 1.0)) == (0.0, 1.0)
    assert y_limits(np.array([np.nan]), 1.0, None) == (-0.5, 0.5)


def test_the_server_runs_on_the_injected_clock() -> None:
    clock = FakeClock()
    with serving("reach", clock=clock) as demo:
        assert wait_for(lambda: demo.pump.frames_rendered > 0)
        frozen = demo.task.sim.time
        wait_for(lambda: False, timeout=0.3)
        assert demo.task.sim.time == frozen
        clock.now += 0.05
        assert wait_for(lambda: demo.task.sim.time >= frozen + 0.05 - 1e-9)
        assert demo.task.sim.time == pytest.approx(frozen + 0.05, abs=0.0021)


def test_errors_reach_subscribers_and_only_the_latest_are_kept() -> None:
    app = DemoApp("reach")
    heard: list[str] = []
    app.on_error.append(heard.append)
    for i in range(MAX_ERRORS_KEPT + 10):
        app.report(f"error {i}")
    assert len(heard) == MAX_ERRORS_KEPT + 10
    assert app.errors[0] == "error 10" and len(app.errors) == MAX_ERRORS_KEPT


def test_reset_and_scene_loading_are_events() -> None:
    app = DemoApp("reach")
    resets, loads = [], []
    app.on_reset.append(resets.append)
    app.on_scene_loaded.append(lambda scene, task: loads.append((scene.name, task)))
    app.reset()
    app.load_scene("contact")
    assert len(resets) == 1 and resets[0].name == "reach"
    assert len(loads) == 1 and loads[0] == ("contact", app.task)


def test_serve_help_documents_every_option_and_its_default() -> None:
    commands = next(a for a in build_parser()._actions if a.dest == "command")
    serve = commands.choices["serve"]
    text = " ".join(serve.format_help().split())
    for option, default in (("--scene", "reach"), ("--host", "127.0.0.1"), ("--port", "8080"),
                            ("--seed", "0")):  # fmt: skip
        assert option in text and f"(default: {default})" in text


def test_a_command_that_raises_is_reported_and_the_next_ones_still_apply() -> None:
    app = DemoApp("reach")
    heard: list[str] = []
    app.on_error.append(heard.append)

    def bug(task) -> None:
        raise RuntimeError("scene bug")

    app.submit(cmd.SceneCall(bug, "reach"))
    app.submit(cmd.SetSpeed(2.0))
    app.process_commands()
    assert app.runtime.speed == 2.0
    assert heard and "RuntimeError: scene bug" in heard[0]


@pytest.mark.parametrize("seconds", [np.array([0.01, 0.1]), np.float64(0.5), [0.01]])
def test_a_step_that_is_not_one_number_is_refused_clearly(seconds) -> None:
    with pytest.raises(ValueError, match="a step is one of"):
        cmd.Step(seconds)
