"""Driving the demo in a real headless browser: Debian's Chromium through playwright.

One Chromium per test module (the `chromium` fixture in tests/web/conftest.py) and one server
and page reused by the module's tests (each module's `demo_page`, resized where a check needs
another size): viser's first frames in software WebGL take 6-8 s, a cost paid once.
`BrowserPage` records every console error and page error, waits on conditions while the page
keeps running (playwright delivers the page's events only inside its own calls, so waiting
polls with ``page.wait_for_timeout``), switches scenes with the Scene dropdown as a user does,
reads what a plot canvas draws, and finds where the 3-D view draws a scene node (viser draws
its labels in WebGL, not as page elements: `drawn_boxes` hides the nodes and compares).
"""

from __future__ import annotations

import contextlib
import io
import shutil
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from app.web.server import DemoServer

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
FLAGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--enable-unsafe-swiftshader",
]
VIEWPORT = {"width": 1280, "height": 800}
FIRST_FRAME_TIMEOUT = 90.0
"""s to wait for the first drawn frame (ours: software WebGL on a loaded 2-core machine)."""

LINE_PIXELS = 20
"""Pixels of a series' colour that make a drawn line (ours: a 2 px line across a ~300 px
plot has hundreds; axes, ticks and labels are grey)."""
SERIES_TOLERANCE = 40
"""Per-channel difference within which a pixel has a series' colour (ours: uPlot's
antialiased 2 px lines stay within it; the grey axes do not)."""
CLICK_TIMEOUT = 90.0
"""s a click may wait for its element to be ready (ours: a loaded 2-core machine)."""

TABLES_THAT_DO_NOT_FIT = """() => [...document.querySelectorAll("table")].map((table) => {
    const cells = [...table.querySelectorAll("th, td")];
    return {
        overflow: Math.max(table.getBoundingClientRect().width, table.scrollWidth)
            - table.parentElement.clientWidth,
        clipped: cells.filter((c) => c.scrollWidth > c.clientWidth + 1).map((c) => c.innerText),
        text: table.innerText.slice(0, 60),
    };
}).filter((t) => t.overflow > 1 || t.clipped.length > 0)"""
"""`BrowserPage.tables_that_do_not_fit` (1 px of rounding allowed)."""

SERIES_PIXELS = """([colours, tol]) => [...document.querySelectorAll(".uplot-container canvas")]
    .map((canvas, i) => {
        const wanted = colours[i] ?? [];
        if (canvas.width === 0 || canvas.height === 0) return wanted.map(() => 0);
        const d = canvas.getContext("2d").getImageData(0, 0, canvas.width, canvas.height).data;
        return wanted.map(([r, g, b]) => {
            let n = 0;
            for (let k = 0; k < d.length; k += 4) {
                if (d[k + 3] > 0 && Math.abs(d[k] - r) <= tol
                    && Math.abs(d[k + 1] - g) <= tol && Math.abs(d[k + 2] - b) <= tol) n++;
            }
            return n;
        });
    })"""
"""`BrowserPage.every_series_drawn`: for each uPlot canvas on the page, in panel order, how
many pixels it draws in each of its series' colours. One evaluation for all plots: a page
busy with software WebGL answers each call seconds late (2-3.5 s measured on the two-arm
scene), so one call per series did not finish in time; reading the canvases themselves, a
panel scrolled away or a notification over it does not matter; a canvas without a size yet
(a plot just added, before uPlot's first layout) draws 0."""

PANEL = '[data-testid="floating-panel"]'
"""viser's control panel (the test id its client gives it, ControlPanelDock.tsx)."""

OPEN_VIEW_AREA = f"""() => {{
    const canvas = [...document.querySelectorAll("canvas")]
        .filter((c) => !c.closest(".uplot-container"))
        .map((c) => c.getBoundingClientRect())
        .sort((a, b) => b.width * b.height - a.width * a.height)[0];
    const panel = document.querySelector('{PANEL}').getBoundingClientRect();
    const right = panel.left > canvas.left ? Math.min(canvas.right, panel.left) : canvas.right;
    return [canvas.left, canvas.top, right, canvas.bottom];
}}"""
"""`BrowserPage.open_view_area`: the 3-D canvas (the page's largest canvas outside the plots)
left of the control panel."""

OVERLAYS_HIDDEN = f"""(hidden) => {{
    for (const element of document.querySelectorAll(
        '{PANEL}, .mantine-Notifications-root, .mantine-Notification-root'
    )) element.style.visibility = hidden ? "hidden" : "";
}}"""
"""Hides (true) or shows again (false) the control panel and the notifications."""

PANEL_SETTLED = f"""() => {{
    const panel = document.querySelector('{PANEL}').getBoundingClientRect();
    return panel.right <= window.innerWidth && panel.right > window.innerWidth - 40;
}}"""
"""`BrowserPage.panel_settled` (ours: viser's panel keeps ~15 px from the right edge)."""

requires_chromium = [
    pytest.mark.browser,
    pytest.mark.skipif(
        not Path(CHROMIUM).exists(),
        reason="Chromium not found: install it with `sudo apt-get install chromium` (Debian)",
    ),
]
"""The marks of a browser test module: ``pytestmark = requires_chromium``."""


@contextlib.contextmanager
def served_page(
    browser: Any, scene: str, dpr: float, worker: bool = False
) -> Iterator[BrowserPage]:
    """A demo server on ``scene`` (playing; the simulation in a worker process if ``worker``)
    and a page on it once its 3-D scene is drawn; both stopped after."""
    demo = DemoServer(scene=scene, port=0, worker=worker).start()
    try:
        page = BrowserPage.open(browser, demo, dpr=dpr)
        try:
            yield page
        finally:
            page.close()
    finally:
        demo.stop()


def launch_chromium(playwright: Any) -> Any:
    """A headless Debian Chromium (never playwright's own download)."""
    return playwright.chromium.launch(executable_path=CHROMIUM, headless=True, args=FLAGS)


def image_of(png: bytes) -> np.ndarray:
    """An (H, W, 3) uint8 array of a PNG screenshot."""
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"))


def scene_is_drawn(png: bytes) -> bool:
    """The middle of the page (clear of the control panel and of notifications) shows the
    floor, the arm and the sky: many colours, not one."""
    image = image_of(png).astype(float)
    h, w = image.shape[:2]
    canvas = image[int(0.3 * h) : int(0.9 * h), int(0.3 * w) : int(0.7 * w)]
    return canvas.std() > 8.0 and len(np.unique(canvas.reshape(-1, 3), axis=0)) > 200


def _changed_box(before: np.ndarray, after: np.ndarray) -> tuple[int, int, int, int] | None:
    """(left, top, right, bottom), px, of the pixels that differ; None if none do."""
    rows, columns = np.nonzero(np.any(before != after, axis=2))
    if len(rows) == 0:
        return None
    return int(columns.min()), int(rows.min()), int(columns.max()) + 1, int(rows.max()) + 1


def hex_rgb(color: str) -> tuple[int, int, int]:
    """(r, g, b) of a CSS colour ``#rrggbb``."""
    value = color.lstrip("#")
    if len(value) != 6:
        raise ValueError(f"expected a colour #rrggbb, got {color!r}")
    return int(value[0:2], 16), int(value[2:4], 16), int(value[4:6], 16)


class BrowserPage:
    """One Chromium page showing a served demo."""

    def __init__(self, page: Any, demo: DemoServer) -> None:
        self.page, self.demo = page, demo
        self.console_errors: list[str] = []
        page.on("console", self._on_console)
        page.on("pageerror", lambda error: self.console_errors.append(f"page error: {error}"))

    def _on_console(self, message: Any) -> None:
        if message.type == "error":
            self.console_errors.append(message.text)

    @classmethod
    def open(
        cls, browser: Any, demo: DemoServer, viewport: dict | None = None, dpr: float = 1.0
    ) -> BrowserPage:
        """A new page on ``demo``, returned once its 3-D scene is drawn; ``dpr``, the 3-D
        canvas's pixels per CSS px (viser's ``fixedDpr``: fixed, not lowered under load)."""
        context = browser.new_context(viewport=viewport or VIEWPORT)
        page = cls(context.new_page(), demo)
        page.page.goto(f"http://127.0.0.1:{demo.port}/?fixedDpr={dpr}")
        assert page.wait_for(page.scene_is_drawn, FIRST_FRAME_TIMEOUT, poll=1.0), (
            "the 3-D scene was not drawn"
        )
        return page

    def scene_is_drawn(self) -> bool:
        """The page's 3-D scene shows (`scene_is_drawn`); false while a screenshot cannot be
        taken yet (software WebGL's first frames can take longer than playwright's 30 s)."""
        from playwright.sync_api import TimeoutError as PlaywrightTimeout

        try:
            return scene_is_drawn(self.page.screenshot(timeout=FIRST_FRAME_TIMEOUT * 1000))
        except PlaywrightTimeout:
            return False

    def close(self) -> None:
        self.page.context.close()

    def wait_for(self, condition: Callable[[], bool], timeout: float = 30.0, poll=0.2) -> bool:
        """Poll ``condition`` until it holds or ``timeout`` s pass, letting the page run
        (and its console events arrive) in between; the condition's last value."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if condition():
                return True
            self.page.wait_for_timeout(poll * 1000)
        return condition()

    def select_scene(self, name: str, timeout: float = 60.0) -> None:
        """Choose ``name`` in the Scene dropdown; return once the server shows it and the
        page lists its panel."""
        # Long timeouts: a page busy with a scene's first frames answers clicks slowly.
        self.page.get_by_role("combobox", name="Scene").click(timeout=CLICK_TIMEOUT * 1000)
        self.page.get_by_role("option", name=name, exact=True).click(timeout=CLICK_TIMEOUT * 1000)
        scene = self._scene(name)
        assert self.wait_for(
            lambda: (
                self.demo.app.scene.name == name
                and self.page.get_by_text(scene.title, exact=True).count() > 0
            ),
            timeout,
        ), f"the page did not switch to the {name} scene"

    @staticmethod
    def _scene(name: str):
        from app.registry import scene_named

        return scene_named(name)

    def every_series_drawn(self, drawn: dict[str, int | str]) -> bool:
        """Whether every series of the panel's plots draws its line (`LINE_PIXELS` of its
        colour on its plot's canvas); what each draws is put in ``drawn``, keyed
        "<plot>/<series>". False while the page does not (yet) show one canvas per plot (a
        scene's plots still being built, or a canvas replaced when its axis changed)."""
        plots = [plot for plot, _ in self.demo.panel.plots.values()]
        colours = [[[*hex_rgb(series.css_color)] for series in plot.series] for plot in plots]
        counts = self.page.evaluate(SERIES_PIXELS, [colours, SERIES_TOLERANCE])
        if len(counts) != len(plots):
            drawn["canvases"] = f"{len(counts)} on the page for {len(plots)} plots"
            return False
        drawn.pop("canvases", None)
        for plot, plot_counts in zip(plots, counts, strict=True):
            for series, pixels in zip(plot.series, plot_counts, strict=True):
                drawn[f"{plot.key}/{series.label}"] = pixels
        return all(n >= LINE_PIXELS for n in drawn.values())

    def open_view_area(self) -> tuple[float, float, float, float]:
        """(left, top, right, bottom), CSS px: the part of the 3-D canvas the control panel
        does not cover (the panel floats over the canvas's right side)."""
        return tuple(self.page.evaluate(OPEN_VIEW_AREA))

    def screenshot(self) -> np.ndarray:
        """The page as an (H, W, 3) array, one pixel per CSS px (the page's scale is 1)."""
        return image_of(self.page.screenshot(timeout=FIRST_FRAME_TIMEOUT * 1000))

    def still_screenshot(self, timeout: float = 60.0) -> np.ndarray:
        """A screenshot equal to the one before it: the page has drawn what it was sent."""
        shots = [self.screenshot()]

        def still() -> bool:
            shots.append(self.screenshot())
            return bool(np.array_equal(shots[-2], shots[-1]))

        assert self.wait_for(still, timeout, poll=0.3), "the page kept changing"
        return shots[-1]

    def drawn_boxes(
        self, shows: list[Callable[[bool], None]], timeout: float = 60.0
    ) -> list[tuple[int, int, int, int] | None]:
        """(left, top, right, bottom), px, for each of ``shows``: where the page draws what
        ``show(True)`` shows and ``show(False)`` hides (scene nodes, changed in one atomic
        message; the page must be still otherwise). Hidden one after the other, each
        compared with the picture before it, then all shown again; measured with the control
        panel and notifications hidden, so that what they would cover counts. None where
        nothing is drawn."""
        server = self.demo.server
        self.page.evaluate(OVERLAYS_HIDDEN, True)
        boxes = []
        try:
            shown = before = self.still_screenshot(timeout)
            for show in shows:
                with server.atomic():  # the page applies the change in one frame
                    show(False)
                after = self._next_screenshot(
                    lambda shot, before=before: not np.array_equal(shot, before), timeout
                )
                boxes.append(_changed_box(before, after))
                before = after
            with server.atomic():
                for show in shows:
                    show(True)
            self._next_screenshot(lambda shot: np.array_equal(shot, shown), timeout)
        finally:
            self.page.evaluate(OVERLAYS_HIDDEN, False)
        return boxes

    def _next_screenshot(self, wanted: Callable[[np.ndarray], bool], timeout: float) -> np.ndarray:
        """The first screenshot that is ``wanted``."""
        shot: list[np.ndarray] = []

        def came() -> bool:
            shot[:] = [self.screenshot()]
            return wanted(shot[0])

        assert self.wait_for(came, timeout, poll=0.3), "the page did not draw the change"
        return shot[0]

    def panel_settled(self) -> bool:
        """The control panel stands in the page's top-right corner (after a resize, viser's
        client moves it there on a later frame)."""
        return bool(self.page.evaluate(PANEL_SETTLED))

    def tables_that_do_not_fit(self) -> list[dict]:
        """The page's tables wider than the panel box that holds them, or with a clipped
        cell (a column cut: "har", "bounc"): their overflow (px), clipped cells and text."""
        return self.page.evaluate(TABLES_THAT_DO_NOT_FIT)

    def errors_since(self, mark: int) -> list[str]:
        """Console errors after the first ``mark`` (``mark = len(page.console_errors)``)."""
        return self.console_errors[mark:]
