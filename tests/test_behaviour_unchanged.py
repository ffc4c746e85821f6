"""Speed-ups change no behaviour (issue 18): the same seeds give the same rows, bit for bit.

The golden file was written before the per-step caching of issue 18 and holds, for a few
seeded contact trials (both protocols, both objectives, modulated and M = I, the uncertain
surface) their assessment rows, for short runs of the reach and contact scenes' default
scripts a SHA-256 of every control step's joint state and command, and the same for the dual
scene's actions as `app.bench.dual` times them (a walk-in, a rod throw; added before the
two-arm step's speed-ups of issue 25). Timings are not in it.

The last bits depend on the libraries and on the SIMD kernels numpy and OpenBLAS pick for
the CPU, so the file holds one entry per platform (`platform`: the libraries' versions and
the CPU's SIMD features) and the test reads this platform's, or is skipped, saying why, on a
platform it has none for. When a change of behaviour is meant (a fidelity fix), write the
file again and say why in the commit:
``UPDATE_GOLDEN=1 .venv/bin/python -m pytest -q tests/test_behaviour_unchanged.py`` keeps
this platform's entry only (the others no longer hold). ``UPDATE_GOLDEN=add`` adds this
platform's entry beside the others: only for a commit whose behaviour another entry's
platform has just checked unchanged (name that commit in the commit message).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import pytest
import scipy

from app.contact.assessment import run_trial
from app.dual.task import DualTask
from app.recording.screencast import ScriptPlayer, parse_script
from app.registry import SCENES

GOLDEN = Path(__file__).parent / "golden" / "behaviour_unchanged.json"

CONTACT_TRIALS: dict[str, dict[str, Any]] = {
    "sensed leave": {"seed": 0, "mode": "leave"},
    "sensed stop": {"seed": 1, "mode": "stop"},
    "sensed leave M = I": {"seed": 2, "mode": "leave", "modulated": False},
    "thesis leave": {"seed": 3, "mode": "leave", "protocol": "thesis"},
    "thesis uncertain leave": {"seed": 4, "mode": "leave", "protocol": "thesis", "eta_bar": 0.15},
    "sensed uncertain stop": {"seed": 5, "mode": "stop", "eta_bar": 0.15},
}
AFTER_CONTACT = 0.4  # s: the impact, its rebounds and the start of the slide
SCENE_RUNS = {"reach": 2.5, "contact": 2.5}  # s of each scene's default script
DUAL_RUNS: dict[str, dict[str, Any]] = {  # s of each action, until then or the grasp
    "walk-in": {"action": "walk_in", "telemetry": False, "seconds": 3.5},  # as the scene runs
    "walk-in with telemetry": {"action": "walk_in", "telemetry": True, "seconds": 3.5, "seed": 1},
    "rod throw with telemetry": {"action": "throw_rod", "telemetry": True, "seconds": 1.2},
}
DUAL_WALK_SPEED = 1.25  # m/s: `app.bench.dual`'s walk-in


def contact_row(name: str) -> dict[str, Any]:
    options = dict(CONTACT_TRIALS[name])
    return run_trial(options.pop("seed"), options.pop("mode"), after_contact=AFTER_CONTACT,
                     **options).as_json()  # fmt: skip


def scene_trace(name: str, seconds: float) -> str:
    """SHA-256 of (qpos, qvel, ctrl) after every control step of the default script."""
    scene = SCENES[name]
    task = scene.create(seed=0)
    digest = hashlib.sha256()

    def record_state(sim) -> None:
        for array in (sim.data.qpos, sim.data.qvel, sim.data.ctrl):
            digest.update(array.tobytes())

    task.sim.after_step = record_state
    ScriptPlayer(scene, task, parse_script(task.default_script(), scene, task)).advance_to(seconds)
    return digest.hexdigest()


def dual_trace(name: str) -> str:
    """SHA-256 of (qpos, qvel, ctrl) and the scene's history row after every control step of
    one dual action (for its seconds or until the grasp), the IK's telemetry on or off."""
    options = DUAL_RUNS[name]
    task = DualTask(seed=options.get("seed", 0))
    task.set_params(dataclasses.replace(task.params, walk_speed=DUAL_WALK_SPEED))
    if options["telemetry"]:
        task.ik.params = dataclasses.replace(task.ik.params, telemetry=True)
    digest = hashlib.sha256()
    sim = task.sim
    getattr(task, options["action"])()
    for _ in range(round(options["seconds"] / sim.control_dt)):
        sim.step()
        for array in (sim.data.qpos, sim.data.qvel, sim.data.ctrl, np.array(task.history[-1])):
            digest.update(array.tobytes())
        if task.grasped:
            break
    return digest.hexdigest()


def platform() -> dict[str, Any]:
    """What the last bits depend on: the numerical libraries and this CPU's SIMD features."""
    config = np.show_config(mode="dicts")
    return {
        "numpy": np.__version__, "scipy": scipy.__version__, "mujoco": mujoco.__version__,
        "simd": config["SIMD Extensions"]["found"],
    }  # fmt: skip


def current() -> dict[str, Any]:
    return {
        "platform": platform(),
        "contact_rows": {name: contact_row(name) for name in CONTACT_TRIALS},
        "scene_traces": {name: scene_trace(name, s) for name, s in SCENE_RUNS.items()},
        "dual_traces": {name: dual_trace(name) for name in DUAL_RUNS},
    }


def golden_entries() -> list[dict[str, Any]]:
    """The golden file's entries, one per platform."""
    return json.loads(GOLDEN.read_text())["platforms"]


def write_golden(update: str) -> None:
    """This platform's entry written: alone (``update`` "1": a change of behaviour meant)
    or beside the other platforms' ("add": the behaviour checked unchanged on one of them)."""
    if update not in ("1", "add"):
        raise ValueError(f"UPDATE_GOLDEN must be 1 or add, got {update!r}")
    others = [e for e in golden_entries() if e["platform"] != platform()] if update == "add" else []
    GOLDEN.write_text(json.dumps({"platforms": [*others, current()]}, indent=1) + "\n")


@pytest.fixture(scope="module")
def golden() -> dict[str, Any]:
    if os.environ.get("UPDATE_GOLDEN"):
        write_golden(os.environ["UPDATE_GOLDEN"])
    entries = golden_entries()
    for entry in entries:
        if entry["platform"] == platform():
            return entry
    pytest.skip(f"golden bits for {[e['platform'] for e in entries]}, this is {platform()}")


@pytest.mark.parametrize("name", sorted(CONTACT_TRIALS))
def test_contact_trial_rows_are_unchanged(golden, name) -> None:
    row = json.loads(json.dumps(contact_row(name)))  # as the assessment's JSON holds it
    assert row == golden["contact_rows"][name]


@pytest.mark.parametrize("name", sorted(SCENE_RUNS))
def test_scene_runs_step_for_step_unchanged(golden, name) -> None:
    assert scene_trace(name, SCENE_RUNS[name]) == golden["scene_traces"][name]


@pytest.mark.parametrize("name", sorted(DUAL_RUNS))
def test_dual_runs_step_for_step_unchanged(golden, name) -> None:
    assert dual_trace(name) == golden["dual_traces"][name]
