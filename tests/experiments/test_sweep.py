"""Parameter sweeps (`app.experiments.sweep`): the grid and its checks, the same JSON on the local
pool and on Ray, resuming an interrupted sweep, Wilson intervals, the plots.

The trials are the catch scene's (the cheapest: ~2 s of one core each)."""

from __future__ import annotations

import io
import json
from pathlib import Path

import matplotlib.image
import pytest

from app.cli import main
from app.experiments.statistics import wilson_interval
from app.experiments.sweep import (
    Axis,
    grid,
    parse_axes,
    run_sweep,
    summarise_cell,
    trial_seeds,
    without_timings,
)
from app.experiments.sweep_executors import LocalPool, RayExecutor
from app.experiments.sweep_plot import sweep_figure_png, sweep_png

GRID = ["noise=0,0.01", "dropout=0,0.3"]


class CountingPool(LocalPool):
    """The local pool, counting the trials it was given."""

    def __init__(self, workers: int) -> None:
        super().__init__(workers)
        self.trials = 0

    def run(self, batches, on_result) -> None:
        self.trials += sum(len(b) for b in batches)
        super().run(batches, on_result)


def test_a_2x2_sweep_gives_the_same_json_on_the_local_pool_and_on_ray(tmp_path: Path) -> None:
    axes = parse_axes("catch", GRID)
    with LocalPool(2) as pool:
        local = run_sweep("catch", axes, 2, 7, pool, tmp_path / "local.json", progress=False)
    with RayExecutor(None, workers=2) as ray:
        assert ray.workers == 2
        remote = run_sweep("catch", axes, 2, 7, ray, tmp_path / "ray.json", progress=False)
    assert remote["timing"]["executor"] == "ray" and local["timing"]["executor"] == "local"
    assert without_timings(remote) == without_timings(local)
    written = json.loads((tmp_path / "ray.json").read_text())
    assert without_timings(written) == json.loads(json.dumps(without_timings(local)))

    assert local["complete"] and [c["settings"] for c in local["cells"]] == grid(axes)
    seeds = [s for c in local["cells"] for s in c["seeds"]]
    assert len(set(seeds)) == 8  # every trial its own throw
    for cell in local["cells"]:
        assert (
            [r["seed"] for r in cell["rows"]]
            == cell["seeds"]
            == trial_seeds(7, cell["settings"], 2)
        )
        summary = cell["summary"]["success"]
        assert summary["successes"] == sum(r["success"] for r in cell["rows"])
        assert summary["ci95"] == wilson_interval(summary["successes"], 2)


def test_the_command_prints_the_grid_and_writes_json_and_png(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "sweep.json"
    args = ["sweep", "catch", "--set", "dropout=0,0.3", "--trials", "1", "--workers", "1"]
    assert main([*args, "--json", str(out)]) == 0
    printed = capsys.readouterr().out
    table = printed.splitlines()[:3]
    assert "dropout" in table[0] and "success" in table[0]
    for line, dropout in zip(table[1:], ("0", "0.3"), strict=True):  # one trial per cell
        assert line.split()[0] == dropout and ("[0, 79]" in line or "[21, 100]" in line)
    result = json.loads(out.read_text())
    assert result["complete"] and [c["settings"] for c in result["cells"]] == [
        {"dropout": 0.0},
        {"dropout": 0.3},
    ]
    assert out.with_suffix(".png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize(
    ("setting", "message"),
    [
        ("noies=0,0.01", "unknown parameter 'noies'"),
        ("noise=0,0.5", "Motion-capture noise (m) must be a number in [0, 0.02], got 0.5"),
        ("mode=soft,gentle", "Catching mode must be one of ['soft', 'hard'], got 'gentle'"),
        ("noise=0,,0.01", "give one or more comma-separated values"),
        ("noise", "--set takes name=value1,value2,..."),
    ],
)
def test_a_wrong_name_or_value_is_refused_before_any_trial(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], setting: str, message: str
) -> None:
    out = tmp_path / "sweep.json"
    code = main(["sweep", "catch", "--set", setting, "--trials", "1", "--json", str(out)])
    assert code == 2
    assert message in capsys.readouterr().err
    assert not out.exists()


def test_a_setting_that_another_decides_is_refused_before_any_trial(tmp_path: Path) -> None:
    pool = CountingPool(1)
    decided = r"cell \{'omega': 10.0\}: .* is decided by ρ, ω from the robot's limits = on"
    with pytest.raises(ValueError, match=decided):
        run_sweep("contact", parse_axes("contact", ["omega=10"]), 1, 0, pool, tmp_path / "s.json")
    assert pool.trials == 0 and not (tmp_path / "s.json").exists()
    # With ρ and ω freed from the robot's limits, first, the same value is accepted.
    axes = parse_axes("contact", ["limits_from_robot=false", "omega=10,20"])
    assert grid(axes) == [
        {"limits_from_robot": False, "omega": 10.0},
        {"limits_from_robot": False, "omega": 20.0},
    ]


def test_a_repeated_parameter_and_an_unsweepable_scene_are_refused() -> None:
    with pytest.raises(ValueError, match="repeated"):
        parse_axes("catch", ["noise=0", "noise=0.01"])
    with pytest.raises(ValueError, match="no headless trial to sweep"):
        parse_axes("reach", ["noise=0"])
    with pytest.raises(ValueError, match="cannot set 'restitution'"):
        parse_axes("contact", ["restitution=0,0.5"])
    assert parse_axes("contact", ["modulated=off,true"])[0].values == (False, True)


def test_an_interrupted_sweep_resumes_with_only_the_missing_cells(tmp_path: Path) -> None:
    path = tmp_path / "sweep.json"
    axes = [Axis("noise", (0.0, 0.01))]

    def interrupt(_cell: dict) -> None:
        raise KeyboardInterrupt

    first = CountingPool(1)
    with pytest.raises(KeyboardInterrupt):
        run_sweep("catch", axes, 1, 3, first, path, progress=False, on_cell=interrupt)
    halfway = json.loads(path.read_text())
    assert not halfway["complete"] and len(halfway["cells"]) == 1

    again = CountingPool(1)
    resumed = run_sweep("catch", axes, 1, 3, again, path, progress=False)
    assert again.trials == 1  # the missing cell's only
    assert resumed["complete"] and [c["settings"]["noise"] for c in resumed["cells"]] == [0, 0.01]
    assert resumed["cells"][0] == halfway["cells"][0]  # kept as it was, timings and all

    with pytest.raises(ValueError, match="holds another sweep"):
        run_sweep("catch", axes, 2, 3, CountingPool(1), path, progress=False)
    assert json.loads(path.read_text()) == json.loads(json.dumps(resumed))  # left untouched


def test_a_cell_summary_counts_successes_medians_and_errors() -> None:
    rows = [
        {"seed": 1, "success": True, "peak_force_N": 3.0, "first_contact_part": "palm"},
        {"seed": 2, "success": False, "peak_force_N": None},
        {"seed": 9, "success": True, "peak_force_N": 5.0, "bounces": 1},
        {"error": "worker died twice"},
    ]
    from app.registry import HEADLESS_TRIALS

    summary = summarise_cell(rows, HEADLESS_TRIALS["catch"].metrics)
    assert summary["trials"] == 3 and summary["errors"] == 1
    assert summary["success"] == {
        "successes": 2,
        "rate": 2 / 3,
        "ci95": wilson_interval(2, 3),
    }
    assert summary["medians"] == {"peak_force_N": 4.0, "bounces": 1.0}
    dual = summarise_cell(
        [{"penetrated": False}, {"penetrated": True}], HEADLESS_TRIALS["dual-reach"].metrics
    )
    assert dual["no_penetration"]["successes"] == 1


def _result(axes: list[dict], rate) -> dict:
    cells = []
    for settings in grid([Axis(a["key"], tuple(a["values"])) for a in axes]):
        r = rate(settings)
        k = round(10 * r)
        success = {"successes": k, "rate": r, "ci95": wilson_interval(k, 10)}
        summary = {"trials": 10, "errors": 0, "success": success, "medians": {}}
        cells.append({"settings": settings, "complete": True, "summary": summary})
    return {"scene": "catch", "seed": 0, "trials": 10, "axes": axes, "complete": True,
            "metrics": [{"name": "success", "key": "success", "success_when": True}],
            "cells": cells}  # fmt: skip


def _axis(key: str, values: list) -> dict:
    return {"key": key, "label": key, "source": "", "values": values}


@pytest.mark.parametrize("n_axes", [1, 2, 3])
def test_plots_of_one_two_and_three_parameters(tmp_path: Path, n_axes: int) -> None:
    axes = [_axis("noise", [0.0, 0.01, 0.02]), _axis("dropout", [0.0, 0.3]),
            _axis("mode", ["soft", "hard"])][:n_axes]  # fmt: skip
    result = _result(axes, lambda s: 1.0 - 20 * s["noise"] - s.get("dropout", 0.0))
    path = tmp_path / "sweep.json"
    path.write_text(json.dumps(result))
    png = sweep_figure_png(path)
    assert png == sweep_png(result)
    image = matplotlib.image.imread(io.BytesIO(png), format="png")
    height, width = image.shape[:2]
    one_panel = sweep_png(_result(axes[:1], lambda s: 0.5))
    single = matplotlib.image.imread(io.BytesIO(one_panel), format="png")
    if n_axes == 3:  # small multiples: one heatmap per mode, side by side
        assert width > 1.8 * single.shape[1]
    else:
        assert width < 1.5 * single.shape[1] and height == single.shape[0]


def test_the_panel_loader_refuses_a_file_that_is_not_a_sweep(tmp_path: Path) -> None:
    path = tmp_path / "other.json"
    path.write_text(json.dumps({"summary": {}}))
    with pytest.raises(ValueError, match="is not a sweep's JSON"):
        sweep_figure_png(path)
