"""The page a student gets from `compliant-ds serve` (the simulation in a worker process,
`app.runtime.worker`), in headless Debian Chromium: a throw ends with its verdict in words,
every plot draws its lines, a scene switch shows the new scene, and the console stays clean.

The other browser modules drive an in-process server (they read the task's state); this one
reads only what the page shows, as the server process itself does not hold the task.
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from typing import Any

import pytest

from app.registry import scene_named
from tests.web.browser import CLICK_TIMEOUT, BrowserPage, requires_chromium, served_page

pytestmark = requires_chromium

DPR = 0.5
"""3-D canvas pixels per CSS px (ours: as tests/web/test_browser.py, no check reads detail)."""
VERDICT_TIMEOUT = 180.0
"""s of wall time for a throw to be judged (ours: ~2 s simulated on a loaded machine)."""
TALLY = re.compile(r"Caught (\d+) · missed (\d+)")


@pytest.fixture(scope="module")
def worker_page(chromium: Any) -> Iterator[BrowserPage]:
    with served_page(chromium, "catch", DPR, worker=True) as page:
        yield page


def _throws_judged(page: BrowserPage) -> int:
    """Caught plus missed, as the catch status on the page says (0 before one is shown)."""
    match = TALLY.search(page.page.inner_text("body"))
    return 0 if match is None else int(match[1]) + int(match[2])


def test_a_throw_through_the_worker_ends_with_a_verdict_and_drawn_plots(
    worker_page: BrowserPage,
) -> None:
    page = worker_page
    assert page.demo.app is None, "the simulation runs in the worker process"
    assert page.wait_for(lambda: TALLY.search(page.page.inner_text("body")) is not None, 60)
    judged = _throws_judged(page)
    page.page.get_by_role("button", name="Throw", exact=True).click(timeout=CLICK_TIMEOUT * 1000)
    assert page.wait_for(lambda: _throws_judged(page) == judged + 1, VERDICT_TIMEOUT, poll=0.5)
    body = page.page.inner_text("body")
    assert re.search(r": (caught|missed: [a-z_ ]+)", body), body
    drawn: dict[str, int | str] = {}
    assert page.wait_for(lambda: page.every_series_drawn(drawn), 60, poll=0.5), drawn
    assert page.console_errors == []


def test_a_scene_switch_through_the_worker_shows_the_new_scene(worker_page: BrowserPage) -> None:
    page = worker_page
    errors = len(page.console_errors)
    page.page.get_by_role("combobox", name="Scene").click(timeout=CLICK_TIMEOUT * 1000)
    page.page.get_by_role("option", name="dual", exact=True).click(timeout=CLICK_TIMEOUT * 1000)
    title = scene_named("dual").title
    assert page.wait_for(lambda: page.page.get_by_text(title, exact=True).count() > 0, 120)
    drawn: dict[str, int | str] = {}
    assert page.wait_for(lambda: page.every_series_drawn(drawn), 120, poll=0.5), drawn
    assert page.errors_since(errors) == []
