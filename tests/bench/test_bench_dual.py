"""`bench dual`'s accounting: the IK's whole call holds its timed solve, the scene's glue is
what is left of the step besides the coordination and that call (per step, so also in the
medians), and the IK's telemetry changes nothing the walk-ins do."""

from __future__ import annotations

from app.bench.dual import format_table, run_dual_benchmark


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
