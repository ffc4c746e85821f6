"""What a student reads and sees, in a real browser, at 1280 × 800 and 1920 × 1080: each scene's
"What you see" at the top of its panel, the verdicts in words, result tables (the contact
scene's runs, the side-by-side views' figures) that fit the panel, and the side-by-side views
(the catch scene's Soft vs hard, the contact scene's Modulated vs M = I) framed so that both
lanes' labels, verdicts and figures stand in the part of the 3-D view the panel leaves open.

One server and one page for the module: the catch scene (a throw, then its Soft vs hard),
then the contact scene (its runs, while its Modulated vs M = I runs elsewhere); each size is
the same page resized."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import pytest

from app.core.side_by_side import SideBySide
from app.runtime import commands as cmd
from app.runtime.state import State
from app.web.side_by_side import ROOT
from tests.web.browser import CLICK_TIMEOUT, VIEWPORT, BrowserPage, requires_chromium, served_page

pytestmark = requires_chromium

VIEWPORTS = ({"width": 1280, "height": 800}, {"width": 1920, "height": 1080})
RUN_TIMEOUT = 240.0
"""s to wait for a contact run to be filed (ours: up to 28 s simulated, slower than real
time on a loaded 2-core machine)."""
COMPARISON_TIMEOUT = 300.0
"""s to wait for a comparison's two headless runs (ours: a loaded 2-core machine)."""
DPR = 0.5
"""3-D canvas pixels per CSS px (ours: labels keep their size in CSS px, which is what the
checks read, and software WebGL draws a quarter of the pixels)."""
MARGIN = 2
"""px a label keeps from the open view's edges (ours: a label cut at an edge ends there)."""


@pytest.fixture(scope="module")
def demo_page(chromium: Any) -> Iterator[BrowserPage]:
    """The module's server (catch scene, playing) and page."""
    with served_page(chromium, "catch", DPR) as page:
        yield page


def _at_each_size(page: BrowserPage) -> Iterator[dict]:
    """Resizes the page to each of VIEWPORTS in turn (its panel moved into the new top-right
    corner), back to the harness's size after."""
    try:
        for viewport in VIEWPORTS:
            page.page.set_viewport_size(viewport)
            assert page.wait_for(page.panel_settled), f"the panel did not settle at {viewport}"
            yield viewport
    finally:
        page.page.set_viewport_size(VIEWPORT)


def _press_compare(page: BrowserPage) -> None:
    """Press the scene's side-by-side button (its two runs go on elsewhere)."""
    label = page.demo.scene_view.side_by_side.comparison.label
    page.page.get_by_role("button", name=label, exact=True).click(timeout=CLICK_TIMEOUT * 1000)


def _compared(page: BrowserPage) -> SideBySide:
    """The comparison pressed, once shown."""
    view = page.demo.scene_view.side_by_side
    shown = page.wait_for(lambda: isinstance(view.shown, SideBySide), COMPARISON_TIMEOUT)
    assert shown, view.shown
    return view.shown


@pytest.fixture(scope="module")
def soft_vs_hard(demo_page: BrowserPage) -> BrowserPage:
    """The catch scene after its first throw, judged, with that throw's Soft vs hard shown."""
    page, demo = demo_page, demo_page.demo
    if demo.app.scene.name != "catch":
        page.select_scene("catch")
    page.page.get_by_role("button", name="Throw", exact=True).click(timeout=CLICK_TIMEOUT * 1000)
    assert page.wait_for(lambda: demo.task.last_row is not None, timeout=120.0)
    _press_compare(page)
    _compared(page)
    return page


def test_catch_guide_verdict_and_soft_vs_hard_table_fit_the_panel(
    soft_vs_hard: BrowserPage,
) -> None:
    page = soft_vs_hard.page
    assert page.get_by_text("What you see.", exact=False).count() > 0
    assert page.get_by_text("How often each object is caught", exact=False).count() > 0
    assert soft_vs_hard.wait_for(
        lambda: page.get_by_text("throw 1 (ball, soft):", exact=False).count() > 0
    )
    # The view's table: a column per mode, each with its verdict, under the caption that
    # says which throw it is.
    row = page.get_by_text("palm / object speed at first contact", exact=True)
    assert soft_vs_hard.wait_for(lambda: row.count() > 0, timeout=60.0)
    assert page.get_by_text("throw 1, launched at t =", exact=False).count() > 0
    for viewport in _at_each_size(soft_vs_hard):
        assert soft_vs_hard.tables_that_do_not_fit() == [], viewport
    assert soft_vs_hard.errors_since(0) == []


def _lane_label_boxes(page: BrowserPage) -> dict[str, tuple[int, int, int, int] | None]:
    """Where each lane's labels (its variant and verdict, its figures) are drawn, px."""
    view = page.demo.scene_view.side_by_side
    shows = []
    for i, lane in enumerate(view.shown.lanes):
        mine = [
            label
            for label in view.labels
            if label.name == f"{ROOT}/label{i}" or label.name.startswith(f"{ROOT}/label{i}_")
        ]
        assert len(mine) == 1 + len(lane.figures)

        def show(visible: bool, mine=mine) -> None:
            for label in mine:
                label.visible = visible

        shows.append(show)
    boxes = page.drawn_boxes(shows)
    return {lane.label: box for lane, box in zip(view.shown.lanes, boxes, strict=True)}


def _labels_stand_in_the_open_view(page: BrowserPage) -> None:
    """At each size, every lane's labels lie inside the 3-D view left of the panel (the
    simulation paused meanwhile so that only the labels change; played again after)."""
    demo, view = page.demo, page.demo.scene_view.side_by_side
    assert page.wait_for(lambda: not view.playing, timeout=120.0), "the view is still playing"
    demo.app.submit(cmd.Pause())
    assert page.wait_for(lambda: demo.app.state is State.PAUSED)
    try:
        for viewport in _at_each_size(page):
            left, top, right, bottom = page.open_view_area()
            for lane, box in _lane_label_boxes(page).items():
                assert box is not None, f"{lane}: no label drawn at {viewport}"
                inside = (
                    box[0] >= left + MARGIN
                    and box[1] >= top + MARGIN
                    and box[2] <= right - MARGIN
                    and box[3] <= bottom - MARGIN
                )
                assert inside, f"{lane}'s labels at {box}, open view {left, top, right, bottom}"
    finally:
        demo.app.submit(cmd.Play())
        assert page.wait_for(lambda: demo.app.state is State.RUNNING)


def test_soft_vs_hard_labels_stand_in_the_open_view(soft_vs_hard: BrowserPage) -> None:
    _labels_stand_in_the_open_view(soft_vs_hard)


@pytest.fixture(scope="module")
def contact_page(demo_page: BrowserPage) -> BrowserPage:
    """The module's page on the contact scene, playing, its Modulated vs M = I pressed (its
    two trials run in their worker process while the live runs go on)."""
    if demo_page.demo.app.scene.name != "contact":
        demo_page.select_scene("contact")
    assert demo_page.demo.app.state is State.RUNNING, "the runs need the simulation running"
    _press_compare(demo_page)
    return demo_page


def test_contact_runs_are_filed_by_mode_in_a_table_that_fits(contact_page: BrowserPage) -> None:
    """The contact scene's lesson as its guide tells it: a modulated run, then one with
    modulation off (Run again); the table of both runs, each filed under its mode with its
    own impact count, fits at both sizes."""
    page, demo = contact_page.page, contact_page.demo
    assert page.get_by_text("What you see.", exact=False).count() > 0
    controller = demo.task.controller
    # A run is filed when it ends (the assessment's end of a run, at most ~28 s simulated).
    assert contact_page.wait_for(lambda: True in controller.last_runs, RUN_TIMEOUT, poll=1.0)
    page.get_by_role("checkbox", name="Modulation on").uncheck(timeout=CLICK_TIMEOUT * 1000)
    assert contact_page.wait_for(lambda: not demo.task.params.modulated)
    page.get_by_role("button", name="Run again", exact=True).click(timeout=CLICK_TIMEOUT * 1000)
    assert contact_page.wait_for(lambda: False in controller.last_runs, RUN_TIMEOUT, poll=1.0)
    caption = page.get_by_text("M = I: run 2, ended", exact=False)
    assert contact_page.wait_for(lambda: caption.count() == 1)
    # The impacts row: each column the impacts of the run filed under its mode.
    row = page.locator("tr", has_text="impacts (1 = stable contact")
    filed = [str(controller.last_runs[m].impacts) for m in (True, False)]
    assert contact_page.wait_for(lambda: row.locator("td").all_inner_texts()[1:] == filed)
    for viewport in _at_each_size(contact_page):
        assert contact_page.tables_that_do_not_fit() == [], viewport


def test_modulated_vs_identity_labels_stand_in_the_open_view(contact_page: BrowserPage) -> None:
    _compared(contact_page)
    _labels_stand_in_the_open_view(contact_page)
    for viewport in _at_each_size(contact_page):
        assert contact_page.tables_that_do_not_fit() == [], viewport
