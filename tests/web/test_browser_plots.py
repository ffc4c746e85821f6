"""What the browser draws in every scene: plot lines in their series' colours, no console
error, and a clean scene switch (issue 26 items 1 and 10), in headless Chromium."""

from __future__ import annotations

import pytest

from app.registry import SCENES
from tests.web.browser import BrowserPage, requires_chromium

pytestmark = requires_chromium

LINE_PIXELS = 20
"""Pixels of a series' colour that make a drawn line (ours: a 2 px line across a ~300 px
plot has hundreds; axes, ticks and labels are grey)."""
PLAY_SECONDS = 3.0
"""Simulated seconds of play before the plots are read (issue 26)."""


def _line_pixels(page: BrowserPage) -> dict[str, dict[str, int]]:
    canvases = page.plot_canvases()
    plots = list(page.demo.panel.plots.values())
    assert len(canvases) == len(plots), "one canvas per plot"
    return {
        plot.key: {s.label: page.line_pixels(canvas, s.css_color) for s in plot.series}
        for (plot, _), canvas in zip(plots, canvases, strict=True)
    }


@pytest.mark.parametrize("name", list(SCENES))
def test_every_plot_draws_its_lines_after_three_seconds_of_play(
    demo_page: BrowserPage, name: str
) -> None:
    demo = demo_page.demo
    if demo.app.scene.name != name:
        demo_page.select_scene(name)
    errors = len(demo_page.console_errors)
    start = demo.task.sim.time
    assert demo_page.wait_for(lambda: demo.task.sim.time >= start + PLAY_SECONDS, 120)
    drawn: dict[str, dict[str, int]] = {}

    def every_series_drawn() -> bool:
        drawn.update(_line_pixels(demo_page))
        return all(n >= LINE_PIXELS for series in drawn.values() for n in series.values())

    if demo.panel.plots:
        assert demo_page.wait_for(every_series_drawn, 60, poll=0.5), drawn
    assert demo_page.errors_since(errors) == []


def test_cycling_through_every_scene_twice_gives_no_console_error(
    demo_page: BrowserPage,
) -> None:
    errors = len(demo_page.console_errors)
    for name in [*SCENES, *SCENES]:
        if demo_page.demo.app.scene.name != name:
            demo_page.select_scene(name)
        shown = demo_page.demo.pump.frames_rendered
        assert demo_page.wait_for(
            lambda shown=shown: demo_page.demo.pump.frames_rendered > shown + 10, 60
        )
    assert demo_page.errors_since(errors) == []
