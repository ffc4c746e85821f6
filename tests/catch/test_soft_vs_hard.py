"""Soft vs hard side by side: the same throw in both modes, in the browser and headless."""

from __future__ import annotations

import multiprocessing

import pytest

from app.catch.assessment import run_trial
from app.catch.protocol import PROTOCOLS
from app.catch.soft_vs_hard import SOFT_VS_HARD, lane_figures, verdict
from app.catch.task import CatchTask
from app.catch.trial import MODES, REPLAYS, replay
from app.core.side_by_side import SideBySide
from tests.helpers import connected, serving, wait_for


@pytest.mark.parametrize("protocol", list(PROTOCOLS))
def test_the_lanes_of_a_seed_are_the_trials_assess_catch_runs_for_it(protocol: str) -> None:
    """`record --compare`'s comparison of seed 2: both lanes' rows are `assess catch`'s,
    under the scene's protocol."""
    try:
        shown = SOFT_VS_HARD.run_now(CatchTask(seed=2, protocol_name=protocol))
    finally:
        REPLAYS.close()
    assert [lane.label for lane in shown.lanes] == list(MODES)
    assert f"{protocol} protocol" in shown.caption
    for lane in shown.lanes:
        assert lane.row == run_trial(2, "ball", lane.label, protocol_name=protocol).as_json()
        assert lane.verdict == verdict(lane.row) and lane.figures == lane_figures(lane.row)
        assert lane.frames.duration > 0.5  # the flight, the impact and what followed


def test_a_press_before_any_throw_is_refused() -> None:
    with pytest.raises(ValueError, match="throw something first"):
        SOFT_VS_HARD.start(CatchTask(seed=0))


def test_the_browser_shows_two_arms_and_two_verdicts_with_the_figures_of_a_replay() -> None:
    with serving("catch") as demo, connected(demo) as (client,):
        task = demo.app.task
        client.click(demo.panel.buttons["Throw"])
        assert wait_for(lambda: task.outcome is not None, timeout=60.0)
        view = demo.scene_view.side_by_side
        assert view is not None
        client.click(view.start)
        assert wait_for(lambda: isinstance(view.shown, SideBySide), timeout=240.0), view.shown
        shown = view.shown
        assert isinstance(shown, SideBySide)
        assert wait_for(lambda: view.frames_shown > 5)  # the lanes play
        throw, name, seed, params = task.last_throw, task.object_name, task.sim.seed, task.params
        assert throw is not None
        for lane in shown.lanes:  # the figures are a headless replay's of that throw
            assert lane.row == replay(throw, name, lane.label, seed, params)
        # What the browser was sent: an arm per lane, each lane's verdict and figures.
        arms = {
            message["name"].split("/")[2]
            for message in client.of_type("BatchedGlbMessage")
            if message["name"].startswith("/side_by_side/") and "link" in message["name"]
        }
        assert arms == {"lane0", "lane1"}
        labels = {message["props"]["text"] for message in client.of_type("LabelMessage")}
        for lane in shown.lanes:
            assert f"{lane.label}: {lane.verdict}" in labels
            assert {f"{n}: {v}" for n, v in lane.figures} <= labels
        assert wait_for(lambda: shown.figures_table() in view.text.content)
        assert client.of_type("SetCameraLookAtMessage")  # the camera was moved to the lanes
        client.click(view.back)
        assert task.sim.is_finite()
    assert not multiprocessing.active_children()  # the replay worker stopped with the server
