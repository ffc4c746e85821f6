"""The real browser drives the GUI and draws every scene (issue 26 items 1, 6 and 10), in
headless Debian Chromium (tests/web/browser.py): the Play/Pause toggle, Step, the speed
slider and a camera preset; a setting another decides, disabled and refused by name; plot
lines in their series' colours in every scene, without a console error; a clean scene switch.

One server and one page for the module. Each test switches to the scene it needs if the page
shows another, and the tests come in the order that needs the fewest scene loads (reach,
catch, contact, dual-reach, dual, then one more round through all). The 3-D canvas is drawn
at half its CSS resolution (viser's ``fixedDpr``): none of these checks reads the 3-D
picture's detail, and software WebGL's cost falls by four.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest

from app.registry import SCENES
from app.runtime.state import State
from tests.helpers import notifications
from tests.web.browser import BrowserPage, requires_chromium, served_page
from tests.web.viser_client import ViserTestClient

pytestmark = requires_chromium

DPR = 0.5
"""3-D canvas pixels per CSS px (ours: see the module's docstring)."""
PLAY_SECONDS = 3.0
"""Simulated seconds of play before the plots are read (issue 26)."""
PLAY_TIMEOUT = 120.0
"""s of wall time for those 3 s of play (ours: a loaded 2-core machine)."""
PLOT_TIMEOUT = 60.0
"""s of wall time for every plot to draw its lines after that (ours: a loaded machine)."""
FRAMES_PLAYED = 10
"""Frames the server sends a scene before its console is read (ours: updates flowed)."""


@pytest.fixture(scope="module")
def demo_page(chromium: Any) -> Iterator[BrowserPage]:
    """The module's server (reach scene, playing) and page."""
    with served_page(chromium, "reach", DPR) as page:
        yield page


def _on(page: BrowserPage, name: str) -> None:
    if page.demo.app.scene.name != name:
        page.select_scene(name)


def _played(page: BrowserPage, frames: int = FRAMES_PLAYED) -> bool:
    """Wait until the server has sent the page ``frames`` more frames."""
    shown = page.demo.pump.frames_rendered
    return page.wait_for(lambda: page.demo.pump.frames_rendered >= shown + frames, 60)


def _every_plot_draws_its_lines(page: BrowserPage, name: str) -> None:
    """In scene ``name``, after 3 s of play: every series draws its line, and the console
    stayed clean."""
    _on(page, name)
    assert page.demo.app.state is State.RUNNING, "the plots need the simulation running"
    errors = len(page.console_errors)
    start = page.demo.task.sim.time
    assert page.wait_for(lambda: page.demo.task.sim.time >= start + PLAY_SECONDS, PLAY_TIMEOUT)
    drawn: dict[str, int | str] = {}
    if page.demo.panel.plots:
        assert page.wait_for(lambda: page.every_series_drawn(drawn), PLOT_TIMEOUT, poll=0.5), drawn
    assert page.errors_since(errors) == []


def test_reach_plays_with_a_clean_console(demo_page: BrowserPage) -> None:
    _every_plot_draws_its_lines(demo_page, "reach")


def test_browser_drives_the_simulation(demo_page: BrowserPage) -> None:
    _on(demo_page, "reach")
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


@pytest.mark.parametrize("name", [name for name in SCENES if name != "reach"])
def test_every_plot_draws_its_lines(demo_page: BrowserPage, name: str) -> None:
    _every_plot_draws_its_lines(demo_page, name)


def test_a_setting_another_decides_is_disabled_and_refused_by_name(
    demo_page: BrowserPage,
) -> None:
    page, demo = demo_page.page, demo_page.demo
    _on(demo_page, "dual")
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


def test_coming_back_to_every_scene_gives_no_console_error(demo_page: BrowserPage) -> None:
    """The module's tests above have shown every scene once; a second round through all of
    them shows each scene again after every other."""
    errors = len(demo_page.console_errors)
    for name in SCENES:
        _on(demo_page, name)
        assert _played(demo_page)
    assert demo_page.errors_since(errors) == []
