"""`compliant-ds screenshots`: the README's pictures, taken from the real demo page.

Starts the server, opens the page in headless Debian Chromium (playwright, the test extra)
at 1280 x 800, and for each scene: switches to it, presses the scene's own buttons (through
the same commands the page sends), pauses at the scene's telling moment (`MOMENTS`), brings
the scene's plots into the panel's view, and writes ``<out>/<scene>.png`` (a dash in a
scene's name becomes an underscore, the README's names). The camera is each scene's default
view, as a new user sees it. A scene with a side-by-side comparison (`SIDE_BY_SIDE`) gets a
second picture, ``<out>/<scene>_<comparison>.png``: its button pressed after the first
picture's action (the catch throw played to its verdict), the two runs played to their last
frame, each lane with its verdict and figures. Each picture is reduced to PNG_COLOURS colours.
"""

from __future__ import annotations

import dataclasses
import io
import re
import shutil
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image

from app.core.side_by_side import SideBySide
from app.registry import SCENES, SIDE_BY_SIDE
from app.runtime import commands as cmd
from app.runtime.state import State
from app.web.server import DemoServer

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_FLAGS = (
    "--no-sandbox",
    "--disable-gpu",
    "--no-first-run",
    "--disable-background-networking",
    "--enable-unsafe-swiftshader",
)
VIEWPORT = {"width": 1280, "height": 800}
"""The page size of the pictures (ours: a common laptop screen)."""
FIRST_FRAME_TIMEOUT = 120.0
"""s to wait for the page's first 3-D frame (software WebGL's first frames are slow)."""
COMPARISON_WALL_TIMEOUT = 600.0
"""s of wall time a side-by-side comparison may take to run and play (ours: two headless
runs of up to 28 simulated s each on a loaded machine)."""
MOMENT_WALL_TIMEOUT = 900.0
"""s of wall time a scene may take to reach its moment (ours: a loaded machine runs the
simulation far below real time)."""
SETTLE_FRAMES = 15
"""Frames sent after the pause before the picture (ours: the browser has drawn the last)."""
PNG_COLOURS = 256
"""Colours a picture is reduced to (ours: a README picture stays near 100 kB instead of
300 kB; the page's flat panel and shaded meshes show no banding at 256)."""


@dataclasses.dataclass(frozen=True)
class Moment:
    """A scene's telling moment: the buttons' actions pressed in order at the start, then
    the simulation paused as soon as ``reached(task)`` holds (or after ``timeout``
    simulated seconds), played at ``speed`` times real time meanwhile."""

    actions: tuple[str, ...]
    reached: Callable[[Any], bool]
    timeout: float
    what: str
    speed: float = 1.0
    compare_when: Callable[[Any], bool] | None = None
    """When the scene's side-by-side button is pressed, played at 1x after the picture
    (None: the scene has no side-by-side picture)."""


def _history(task: Any) -> np.ndarray:
    return np.array(task.history) if task.history else np.zeros((0, 1))


def _ball_near_the_hand(task: Any) -> bool:
    # catch history: (t, γ, hand-object distance, relative speed); in flight, 40 cm to go.
    history = _history(task)
    return len(history) > 0 and task.phase.value == "catching" and history[-1, 2] < 0.4


def _tool_on_the_board(task: Any) -> bool:
    # contact history: (t, normal distance, normal velocity, force); in contact.
    history = _history(task)
    return len(history) > 0 and history[-1, 3] > 0.0 and history[-1, 1] < 0.01


def _arms_passing(task: Any) -> bool:
    # dual-reach history: (t, Γ learned, Γ exact, clearance, QP time); past the closest
    # approach by 1 cm after the swap.
    history = _history(task)
    if len(history) < 10:
        return False
    clearance = history[:, 3]
    return clearance[-1] > clearance.min() + 0.01 and clearance.argmin() > 0


def _box_between_the_hands(task: Any) -> bool:
    # dual history: (t, τ1, τ2, γ, hand 1 gap, hand 2 gap); both hands within 10 cm.
    history = _history(task)
    return len(history) > 0 and bool(np.all(history[-1, 4:6] < 0.1))


MOMENTS: dict[str, Moment] = {
    "reach": Moment(("target_demo",), lambda task: task.sim.time > 1.2, 3.0, "the hand on its way"),
    # In slow motion (the speed slider's 0.25): the last 40 cm of a throw take ~0.1 s, less
    # than a loaded machine's polls, which at 1x found the throw over.
    "catch": Moment(
        ("throw",),
        _ball_near_the_hand,
        4.0,
        "a throw in flight",
        0.25,
        compare_when=lambda task: task.last_row is not None,  # Soft vs hard of the throw judged
    ),
    "contact": Moment(
        (), _tool_on_the_board, 8.0, "the tool on the board", compare_when=lambda task: True
    ),
    "dual-reach": Moment(("swap",), _arms_passing, 8.0, "the arms passing each other"),
    "dual": Moment(("walk_in",), _box_between_the_hands, 12.0, "the box between the hands"),
}
"""Each scene's picture (ours: the moment its lesson shows; reach plays its own script's
first target move)."""


def _wait(page: Any, condition: Callable[[], bool], timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise TimeoutError(f"screenshots: {what} did not happen within {timeout:.0f} s")
        page.wait_for_timeout(100)


def _press(demo: DemoServer, name: str, action: str) -> None:
    task = demo.task
    if action == "target_demo":  # reach: its scripted first move of the target
        step = task.default_script()[0]
        point = tuple(float(step[k]) for k in ("x", "y", "z"))

        def call(task: Any) -> None:
            task.script_actions()["target"](*point)

    else:

        def call(task: Any) -> None:
            task.script_actions()[action]()

    demo.app.submit(cmd.SceneCall(call, name))


def _scene_is_drawn(png: bytes) -> bool:
    image = np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=float)
    h, w = image.shape[:2]
    middle = image[int(0.3 * h) : int(0.9 * h), int(0.3 * w) : int(0.7 * w)]
    return middle.std() > 8.0 and len(np.unique(middle.reshape(-1, 3), axis=0)) > 200


def take(out: Path, scenes: Sequence[str] = tuple(SCENES), seed: int = 0) -> list[Path]:
    """Write one PNG per scene under ``out``; the paths written."""
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        raise SystemExit("screenshots need playwright: pip install -e '.[test]'") from None
    chromium = shutil.which("chromium") or CHROMIUM
    if not Path(chromium).exists():
        raise SystemExit("screenshots need Debian's Chromium: apt-get install chromium")
    unknown = [name for name in scenes if name not in MOMENTS]
    if unknown:
        raise SystemExit(f"no telling moment for {unknown}; choose from {sorted(MOMENTS)}")
    out.mkdir(parents=True, exist_ok=True)
    written = []
    demo = DemoServer(scene=scenes[0], port=0, seed=seed).start()
    try:
        with sync_playwright() as p:
            browser = p.chromium.launch(
                executable_path=chromium, headless=True, args=list(CHROMIUM_FLAGS)
            )
            page = browser.new_page(viewport=VIEWPORT)
            page.goto(f"http://127.0.0.1:{demo.port}/")
            _wait(
                page,
                lambda: _scene_is_drawn(page.screenshot(timeout=FIRST_FRAME_TIMEOUT * 1000)),
                FIRST_FRAME_TIMEOUT,
                "the first 3-D frame",
            )
            for name in scenes:
                written.append(_picture(page, demo, name, out))
                if MOMENTS[name].compare_when is not None:
                    written.append(_comparison_picture(page, demo, name, out))
            browser.close()
    finally:
        demo.stop()
    return written


def _shown(demo: DemoServer) -> bool:
    """The browser's view shows the live task (its panel and side-by-side view built)."""
    view = demo.scene_view.side_by_side
    return demo.panel is not None and (view is None or view.task is demo.task)


def _reach(page: Any, demo: DemoServer, name: str, moment: Moment) -> None:
    """A fresh task of scene ``name``, playing, its actions pressed, at its moment."""
    old = demo.task
    demo.app.submit(cmd.LoadScene(name))  # a fresh task (a scene change builds a new one)
    _wait(page, lambda: demo.task is not old and _shown(demo), 60, name)
    title = SCENES[name].title
    _wait(page, lambda: page.get_by_text(title, exact=True).count() > 0, 60, f"{name}'s panel")
    demo.app.submit(cmd.SetSpeed(moment.speed))
    demo.app.submit(cmd.Play())
    for action in moment.actions:
        _press(demo, name, action)
    start = demo.task.sim.time
    _wait(
        page,
        lambda: moment.reached(demo.task) or demo.task.sim.time > start + moment.timeout,
        MOMENT_WALL_TIMEOUT,
        f"{name}: {moment.what}",
    )


def _snap(page: Any, demo: DemoServer, path: Path, shown_in_panel: Any) -> None:
    """Pause, close the notifications, bring ``shown_in_panel`` (a locator) into the panel's
    view, and write the page's picture once the browser has drawn the last frames."""
    demo.app.submit(cmd.Pause())
    _wait(page, lambda: demo.app.state is not State.RUNNING, 30, "paused")
    # Notifications (viser's "Software WebGL rendering detected" in headless Chromium) are
    # not part of the demo: closed before the picture.
    page.evaluate(
        "() => document.querySelectorAll('.mantine-Notification-closeButton')"
        ".forEach((button) => button.click())"
    )
    if shown_in_panel.count() > 0:  # (the page's own scroll: playwright's waits for a still page)
        shown_in_panel.first.evaluate("(element) => element.scrollIntoView({block: 'center'})")
    shown = demo.pump.frames_rendered
    _wait(page, lambda: demo.pump.frames_rendered > shown + SETTLE_FRAMES, 60, "frames")
    png = page.screenshot(timeout=FIRST_FRAME_TIMEOUT * 1000)
    Image.open(io.BytesIO(png)).convert("RGB").quantize(PNG_COLOURS).save(path, optimize=True)


def _picture(page: Any, demo: DemoServer, name: str, out: Path) -> Path:
    moment = MOMENTS[name]
    _reach(page, demo, name, moment)
    path = out / f"{_slug(name)}.png"
    _snap(page, demo, path, page.locator(".uplot-container canvas"))
    print(f"screenshots: {path} ({moment.what}, t = {demo.task.sim.time:.2f} s)")
    return path


def _slug(label: str) -> str:
    """A file name's part: "dual-reach" → "dual_reach", "Soft vs hard" → "soft_vs_hard"."""
    return re.sub(r"[^a-z0-9]+", "_", label.lower()).strip("_")


def _comparison_picture(page: Any, demo: DemoServer, name: str, out: Path) -> Path:
    """The scene's side-by-side view after its picture: played at 1x until the moment's
    ``compare_when``, its button pressed as a student does, the two runs played to their
    last frame (labels, verdicts and figures drawn), the view's figures in the panel."""
    moment, comparison = MOMENTS[name], SIDE_BY_SIDE[name]
    demo.app.submit(cmd.SetSpeed(1.0))
    demo.app.submit(cmd.Play())
    _wait(page, lambda: moment.compare_when(demo.task), MOMENT_WALL_TIMEOUT, f"{name}: judged")
    button = page.get_by_role("button", name=comparison.label, exact=True)
    button.click(timeout=FIRST_FRAME_TIMEOUT * 1000)
    view = demo.scene_view.side_by_side
    _wait(
        page,
        lambda: isinstance(view.shown, SideBySide) and not view.playing,
        COMPARISON_WALL_TIMEOUT,
        f"{name}: {comparison.label} run and played",
    )
    path = out / f"{_slug(name)}_{_slug(comparison.label)}.png"
    _snap(page, demo, path, page.get_by_role("button", name="Play again", exact=True))
    print(f"screenshots: {path} ({comparison.label}: {view.shown.caption})")
    return path
