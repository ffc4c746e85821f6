"""What a student reads, in a real browser: each scene's "What you see" at the top of its
panel, the verdicts in words, and result tables (the catch scene's Soft vs hard, the
contact scene's runs) that fit the panel at 1280 × 800 and 1920 × 1080."""

from __future__ import annotations

from typing import Any

import pytest

from app.catch.soft_vs_hard import SOFT_VS_HARD
from app.core.side_by_side import SideBySide
from app.web.server import DemoServer
from tests.web.browser import CLICK_TIMEOUT, BrowserPage, requires_chromium

pytestmark = requires_chromium

VIEWPORTS = ({"width": 1280, "height": 800}, {"width": 1920, "height": 1080})


def _tables(page: BrowserPage) -> int:
    return page.page.locator("table").count()


@pytest.fixture(params=VIEWPORTS, ids=lambda v: f"{v['width']}x{v['height']}")
def catch_page(chromium: Any, request) -> Any:
    demo = DemoServer(scene="catch", port=0).start()
    try:
        page = BrowserPage.open(chromium, demo, viewport=request.param)
        try:
            yield page
        finally:
            page.close()
    finally:
        demo.stop()


def test_catch_guide_verdict_and_soft_vs_hard_table_fit_the_panel(catch_page: BrowserPage) -> None:
    page, demo = catch_page, catch_page.demo
    task = demo.app.task
    assert page.page.get_by_text("What you see.", exact=False).count() > 0
    assert page.page.get_by_text("How often each object is caught", exact=False).count() > 0
    page.page.get_by_role("button", name="Throw", exact=True).click(timeout=CLICK_TIMEOUT * 1000)
    assert page.wait_for(lambda: task.last_row is not None, timeout=120.0)
    assert page.wait_for(
        lambda: page.page.get_by_text("throw 1 (ball, soft):", exact=False).count() > 0
    )
    view = demo.scene_view.side_by_side
    page.page.get_by_role("button", name=SOFT_VS_HARD.label, exact=True).click(
        timeout=CLICK_TIMEOUT * 1000
    )
    assert page.wait_for(lambda: isinstance(view.shown, SideBySide), timeout=300.0), view.shown
    # The view's table: a column per mode, each with its verdict, under the caption that
    # says which throw it is.
    row = page.page.get_by_text("palm / object speed at first contact", exact=True)
    assert page.wait_for(lambda: row.count() > 0, timeout=60.0)
    assert page.page.get_by_text("throw 1, launched at t =", exact=False).count() > 0
    assert page.tables_that_do_not_fit() == []
    assert page.errors_since(0) == []


def test_contact_run_table_fits_the_panel(chromium: Any) -> None:
    demo = DemoServer(scene="contact", port=0).start()
    try:
        for viewport in VIEWPORTS:
            page = BrowserPage.open(chromium, demo, viewport=viewport)
            try:
                assert page.wait_for(lambda page=page: _tables(page) > 0, timeout=60.0)
                assert page.page.get_by_text("What you see.", exact=False).count() > 0
                assert page.tables_that_do_not_fit() == []
            finally:
                page.close()
    finally:
        demo.stop()
