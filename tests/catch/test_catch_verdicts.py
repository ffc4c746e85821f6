"""Every throw of the catch scene ends with a verdict in words, from the throw's own row —
the row the assessment makes of it — and the scene is ready for the next throw without
Reset."""

from __future__ import annotations

import json

from app.catch.controller import Phase
from app.catch.scene import CATCH, _status, binding_words, caught_rates
from app.catch.trial import catch_task, settle
from app.runtime import commands as cmd
from app.runtime.pacing import SPEED_MAX
from tests.helpers import connected, serving, wait_for


def test_ten_throws_in_a_row_without_reset_each_end_with_a_verdict() -> None:
    with serving("catch") as demo, connected(demo) as (client,):
        task = demo.app.task
        demo.app.submit(cmd.SetSpeed(SPEED_MAX))  # ten throws in less wall time
        status = demo.panel._status[0][1]
        for n in range(1, 11):
            client.click(demo.panel.buttons["Throw"])
            assert wait_for(lambda n=n: task.throws == n, timeout=60.0), f"throw {n} waits"
            assert wait_for(lambda n=n: task.last_row is not None and task.outcome is not None,
                            timeout=60.0)  # fmt: skip
            row = task.last_row
            verdict = "caught" if row["success"] else f"missed: {row['failure_cause']}"
            assert wait_for(lambda n=n, v=verdict: f"throw {n} (ball, soft): {v}" in status.content)
            assert "−" not in status.content and " -" not in status.content  # no negative count
        assert task.caught + task.missed == 10
        assert task.sim.is_finite()


def test_a_throw_pressed_while_busy_says_what_the_arm_is_doing() -> None:
    task = catch_task(seed=0)
    settle(task)
    task.request_throw()
    while task.phase is not Phase.CATCHING:
        task.sim.step()
    task.request_throw()  # while catching
    assert "still catching" in _status(task)
    while task.phase is not Phase.RETURNING:
        task.sim.step()
    assert "returning to its ready posture" in _status(task)
    while task.throws < 2:
        task.sim.step()  # the waiting throw starts once the arm is ready


def test_the_status_shows_the_live_throw_s_own_row() -> None:
    """The status's verdict and figures are the throw's row (`CatchTask.last_row`), in
    words: no code identifiers."""
    task = catch_task(seed=0)
    settle(task)
    row = task.run_throw(task.random_throw())
    assert task.last_row is row
    status = _status(task)
    verdict = "caught" if row["success"] else f"missed: {row['failure_cause']}"
    assert f"throw 1 (ball, soft): {verdict}" in status
    assert f"softness γ at interception {row['gamma_at_intercept']:.2f}" in status
    assert "gamma_at_intercept" not in status and "False" not in status
    if row["bounces"] is not None and row["relative_speed_at_first_contact"] is not None:
        assert f"{row['bounces']} bounce(s)" in status
        assert f"peak contact force {row['peak_force_N']:.0f} N" in status


def test_binding_in_words() -> None:
    assert binding_words("alg-1-7 joint 4") == (
        "softness γ limited by joint 4's acceleration (Table 3.1, Alg-1-7)"
    )
    assert "no softness step keeps joint 4 within its acceleration limit" in binding_words(
        "alg-1-7 joint 4 (violated)"
    )
    assert "Alg-1-2" in binding_words("alg-1-2")


def test_the_catch_rates_are_read_from_the_assessment(tmp_path) -> None:
    result = {"command": "x", "summary": {
        mode: {"objects": {name: {"success_rate": rate, "trials": 7}
                           for name in ("ball", "brick", "toy")}}
        for mode, rate in (("soft", 0.5), ("hard", 0.25))}}  # fmt: skip
    path = tmp_path / "catch.json"
    path.write_text(json.dumps(result))
    text = caught_rates(path)
    assert "7 throws" in text and "ball soft 50 % / hard 25 %" in text
    assert "no committed assessment" in caught_rates(tmp_path / "missing.json")
    assert "How often each object is caught" in CATCH.guide()
