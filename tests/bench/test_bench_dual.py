"""`bench dual`'s accounting: the IK's whole call holds its timed solve, the scene's glue is
what is left of the step besides the coordination and that call (per step, so also in the
medians), and the IK's telemetry changes nothing the walk-ins do; `bench dual-coordination`
times the coordination step alone."""

from __future__ import annotations

import json

from app.bench.dual import format_table, run_dual_benchmark
from app.cli import main


def test_the_step_is_split_into_its_parts() -> None:
    figures = run_dual_benchmark(walks=1, speed=3.75)
    for suffix in ("", "_with_telemetry"):
        assert figures[f"ik_call_us_median{suffix}"] >= figures[f"ik_us_median{suffix}"]
        assert figures[f"glue_us_median{suffix}"] <= figures[f"rest_us_median{suffix}"]
        assert (
            0
            < figures[f"coordinator_us_median{suffix}"]
            < figures[f"controller_step_us_median{suffix}"]
        )
    assert figures["simulated_s"] == figures["simulated_s_with_telemetry"] > 0
    assert figures["grasps"] == figures["grasps_with_telemetry"] <= 1
    assert "IK call µs" in format_table(figures)


def test_the_coordination_alone_is_a_bench_command_with_its_json(tmp_path) -> None:
    out = tmp_path / "coordination.json"
    assert main(["bench", "dual-coordination", "--json", str(out)]) == 0
    figures = json.loads(out.read_text())
    assert figures["command"].startswith("compliant-ds bench dual-coordination")
    assert figures["commit"] and figures["steps"] > 0
    # Every step is one of the three it can be; the medians of those it met are positive.
    assert 0 < figures["reselecting_share"] < 1
    for key in ("median_us", "median_us_tracking", "median_us_reselecting"):
        assert figures[key] > 0, key
