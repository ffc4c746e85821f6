"""The real browser drives the GUI: headless Debian Chromium (tests/web/browser.py)."""

from __future__ import annotations

import numpy as np
import pytest

from app.runtime.state import State
from tests.helpers import notifications
from tests.web.browser import CLICK_TIMEOUT, BrowserPage, requires_chromium
from tests.web.viser_client import ViserTestClient

pytestmark = requires_chromium

RUN_TIMEOUT = 240.0
"""s to wait for a contact run to be filed (ours: up to 28 s simulated, slower than real
time on a loaded 2-core machine)."""


def test_browser_drives_the_simulation(demo_page: BrowserPage) -> None:
    page, demo = demo_page.page, demo_page.demo
    assert len(demo.server.get_clients()) == 1

    # One Play/Pause toggle: it says what a click does.
    assert page.get_by_role("button", name="Play", exact=True).count() == 0
    page.get_by_role("button", name="Pause", exact=True).click()
    assert demo_page.wait_for(lambda: demo.app.state is State.PAUSED)
    assert demo_page.wait_for(
        lambda: page.get_by_role("button", name="Play", exact=True).count() == 1
    )
    assert page.get_by_role("button", name="Pause", exact=True).count() == 0
    frozen = demo.app.task.sim.time
    page.get_by_role("button", name="Step", exact=True).click()
    assert demo_page.wait_for(lambda: demo.app.task.sim.time > frozen)
    assert demo.app.task.sim.time == pytest.approx(frozen + demo.app.task.sim.control_dt)
    # ... and back: the module's next tests find the simulation running.
    page.get_by_role("button", name="Play", exact=True).click()
    assert demo_page.wait_for(lambda: demo.app.state is State.RUNNING)
    assert demo_page.wait_for(
        lambda: page.get_by_role("button", name="Pause", exact=True).count() == 1
    )

    # Move the speed slider with the keyboard, as a user would.
    slider = page.get_by_role("slider").first
    slider.focus()
    page.keyboard.press("ArrowRight")
    assert demo_page.wait_for(lambda: demo.app.runtime.speed == 1.25)

    # A typed value outside the range is refused: the box shows the value in force.
    box = page.get_by_role("textbox").first
    box.fill("10")
    box.press("Enter")
    assert demo_page.wait_for(lambda: box.input_value() == "1.25")
    assert demo.app.runtime.speed == 1.25

    # Switch to the catch scene, then pick its own camera preset from this
    # browser's View folder: the presets are rebuilt for the new scene.
    demo_page.select_scene("catch")
    view = next(iter(demo.client_views.views.values()))
    assert demo_page.wait_for(lambda: "Thrower" in view.camera.options)
    page.get_by_role("combobox", name="Camera").click()
    page.get_by_role("option", name="Thrower", exact=True).click()
    assert demo_page.wait_for(lambda: view.camera.value == "Thrower")
    thrower = demo.task.camera_presets()["Thrower"]
    client = next(iter(demo.server.get_clients().values()))
    assert demo_page.wait_for(
        lambda: np.allclose(client.camera.position, thrower.position, atol=1e-3)
    )


def test_a_setting_another_decides_is_disabled_and_refused_by_name(
    demo_page: BrowserPage,
) -> None:
    page, demo = demo_page.page, demo_page.demo
    demo_page.select_scene("dual")
    assert demo.task.params.coordination.tau_mode == "auto"  # the scene's default
    panel = demo.panel
    slider, box = panel.widgets["tau1"], panel.decided_boxes["tau1"]
    # The slider (whose number box viser cannot disable) is not drawn; the box of the
    # same label is, disabled, with the value in force.
    shown = page.get_by_label("τ₁ arm 1 held", exact=True)
    assert demo_page.wait_for(lambda: shown.count() == 1 and shown.is_disabled())
    assert page.locator(f"[id='{slider._impl.uuid}']").count() == 0
    # The τ in force is the automatic one (τ(0) = ε with no object coming), not the held 1.
    in_force = float(demo.task.coordinator.telemetry.taus[0])
    assert float(shown.input_value()) == pytest.approx(in_force, abs=0.05)  # the box's step
    # A value sent anyway, to either, is refused naming the setting that decides it, and
    # the held τ stays as it was.
    held = demo.task.params.coordination.tau_held
    client = ViserTestClient(demo.port)
    try:
        for handle in (slider, box):
            before = len(notifications(client))
            client.set_gui_value(handle, 0.3)
            assert demo_page.wait_for(lambda before=before: len(notifications(client)) > before)
            assert any(
                "decided by τ allocation = auto" in m for m in notifications(client)[before:]
            )
        assert demo.task.params.coordination.tau_held == held and held[0] != 0.3
    finally:
        client.close()


def test_result_tables_fit_the_panel(demo_page: BrowserPage) -> None:
    """The contact scene's lesson as its guide tells it: a modulated run, then one with
    modulation off (Run again); the table of both runs, each filed under its mode, fits."""
    page, demo = demo_page.page, demo_page.demo
    demo_page.select_scene("contact")
    controller = demo.task.controller
    assert demo.app.state is State.RUNNING, "the runs need the simulation running"
    # A run is filed when it ends (the assessment's end of a run, at most ~28 s simulated).
    assert demo_page.wait_for(lambda: True in controller.last_runs, RUN_TIMEOUT, poll=1.0)
    page.get_by_role("checkbox", name="Modulation on").uncheck(timeout=CLICK_TIMEOUT * 1000)
    assert demo_page.wait_for(lambda: not demo.task.params.modulated)
    page.get_by_role("button", name="Run again", exact=True).click(timeout=CLICK_TIMEOUT * 1000)
    assert demo_page.wait_for(lambda: False in controller.last_runs, RUN_TIMEOUT, poll=1.0)
    caption = page.get_by_text("M = I: run 2, ended", exact=False)
    assert demo_page.wait_for(lambda: caption.count() == 1)
    assert demo_page.tables_that_do_not_fit() == []
