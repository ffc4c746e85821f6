"""Which JSON of benchmarks/results/ goes on which results page, and how each is drawn.

A page is a list of sections; a section names its JSON files and a renderer (a function
of their `Result` objects returning Markdown). A new JSON is one entry in `PAGES` (often
with an existing renderer); a JSON no section names still appears, drawn generically, on
the page its name's prefix picks (`PREFIX_PAGES`). Renderers print every summary key they
do not know in a generic table, so a new key needs no new code.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from app.catch.assessment import THESIS_OVERALL, THESIS_TABLE_3_5
from app.registry import SCENES
from app.report.markdown import Result, columns, entry, key_values, number, percent, table

Renderer = Callable[..., str]


@dataclasses.dataclass(frozen=True)
class Section:
    title: str
    sources: tuple[str, ...]
    """JSON file names (without .json) the renderer takes, in order."""
    render: Renderer
    text: str = ""
    """What the section shows, in words (no figures: those come from the JSON)."""


@dataclasses.dataclass(frozen=True)
class Page:
    slug: str
    """docs/results/<slug>.md"""
    title: str
    intro: str
    sections: tuple[Section, ...]


# -- catching (Chapter 3) --------------------------------------------------------------------

_IMPACT_KEYS = (
    "trials", "success_rate", "gamma_at_intercept_mean", "intercept_error_m_median",
    "relative_speed_at_first_contact_median", "normal_speed_at_first_contact_median",
    "speed_ratio_at_first_contact_median", "gamma_at_first_contact_median", "bounces_mean",
    "peak_force_N_median", "impulse_Ns_median", "closure_s_after_first_contact_median",
)  # fmt: skip


def catch_assessment(result: Result) -> str:
    """Table 3.5 beside the thesis, the impact at first contact, the failure causes."""
    summary = result.data["summary"]
    modes = [mode for mode in ("soft", "hard") if mode in summary]
    rows = []
    for name, thesis in THESIS_TABLE_3_5.items():
        cells = [summary[mode]["objects"].get(name, {}) for mode in modes]
        rows.append(
            [name]
            + [percent(c.get("success_rate"), c.get("success_rate_ci95")) for c in cells]
            + [number(cells[0].get("gamma_at_intercept_mean"), 2)]
            + [f"{100 * thesis['soft']:.0f} / {100 * thesis['hard']:.0f} % ({thesis['gamma']})"]
        )
    overall = [percent(summary[m]["success_rate"], summary[m]["success_rate_ci95"]) for m in modes]
    thesis_all = " / ".join(f"{100 * THESIS_OVERALL[m]:.1f}" for m in modes) + " %"
    rows.append(["all", *overall, "", thesis_all])
    header = ["object", *(f"{m} [95 %]" for m in modes), "γ at interception (soft)",
              "thesis soft / hard (γ)"]  # fmt: skip
    causes = sorted({cause for m in modes for cause in summary[m].get("failure_causes", {})})
    failures = [[cause, *(summary[m]["failure_causes"].get(cause, 0) for m in modes)]
                for cause in causes]  # fmt: skip
    return "\n\n".join(
        [
            table(header, rows),
            "At interception and first contact (all objects; medians and means as named):",
            columns({m: summary[m] for m in modes}, _IMPACT_KEYS),
            "Failures:",
            table(["cause", *modes], failures),
        ]
    )


def cor_sensitivity(result: Result) -> str:
    """Success per object and mode over the coefficients of restitution around each object's
    value (the thesis gives none): how much Table 3.5 hangs on that assumption."""
    data = result.data
    rows = []
    for name, modes in data.get("cor_sensitivity", {}).items():
        for mode, cells in modes.items():
            rows.append([name, mode, *(f"{c['restitution']:g}: "
                                       f"{percent(c['success_rate'], c['success_rate_ci95'])}"
                                       for c in cells)])  # fmt: skip
    if not rows:
        return "No COR sensitivity in this run."
    width = max(len(r) for r in rows) - 2
    header = ["object", "mode", *(f"COR {i + 1}: success [95 %]" for i in range(width))]
    trials = data.get("cor_sensitivity_trials")
    count = f" ({len(trials)} throws in all)" if isinstance(trials, list) else ""
    return f"Protocol `{data.get('protocol')}`{count}.\n\n" + table(header, rows)


def fig_3_11(result: Result) -> str:
    """Fig. 3.11: one throw's hand path against the predicted object path, with γ(t)."""
    fig = result.data.get("fig_3_11")
    if not fig:
        return "No Fig. 3.11 throw in this run."
    return (
        f"The {fig['object']} of seed {fig['seed']} (protocol `{fig['protocol']}`): γ at "
        f"interception {number(fig['gamma_at_intercept'], 2)}, "
        f"{number(fig['intercept_time_s'], 2)} s after the first point.\n\n"
        "![Fig. 3.11](../catch_fig_3_11.png)"
    )


def sweep(*medians: str) -> Renderer:
    """A sweep's cells: the settings, the success rate with its interval, chosen medians."""

    def render(result: Result) -> str:
        data = result.data
        axes = [axis["key"] for axis in data["axes"]]
        metric = data["metrics"][0]["key"] if data.get("metrics") else None
        rows = []
        for cell in data["cells"]:
            summary = cell.get("summary", {})
            score = summary.get(metric, {}) if metric else {}
            rows.append(
                [*(cell["settings"][a] for a in axes), summary.get("trials"),
                 percent(score.get("rate"), score.get("ci95"))]
                + [summary.get("medians", {}).get(key) for key in medians]
            )  # fmt: skip
        labels = [f"{axis['label']}" for axis in data["axes"]]
        header = [*labels, "trials", f"{metric} [95 %]", *(f"{k} (median)" for k in medians)]
        axes_text = "; ".join(f"{axis['label']}: {axis['source']}" for axis in data["axes"])
        return (
            f"Seed {data.get('seed')}, {data.get('trials')} trials per cell. {axes_text}.\n\n"
            + (table(header, rows))
        )

    return render


# -- contact (Chapter 5) ---------------------------------------------------------------------

_CONTACT_KEYS = (
    "trials", "stable_contact_rate", "impacts_mean", "reached_target_rate",
    "pre_contact_normal_speed_mean", "pre_contact_normal_speed_std",
    "pre_transition_normal_speed_mean", "pre_transition_normal_speed_std",
    "contact_error_m_mean", "contact_error_m_std", "leave_or_stop_error_m_mean",
    "leave_or_stop_error_m_std", "peak_force_N_mean", "peak_force_N_max",
)  # fmt: skip


def _thesis_column(values: Mapping[str, Any]) -> dict[str, Any]:
    """The thesis' (mean, std) pairs spread onto our _mean / _std rows."""
    column: dict[str, Any] = {}
    for key, value in values.items():
        if isinstance(value, Sequence) and not isinstance(value, str) and len(value) == 2:
            column[f"{key}_mean"], column[f"{key}_std"] = value
        else:
            column[key] = value
    return column


def contact_table(result: Result) -> str:
    """Each mode's summary beside the thesis' column of the same table."""
    data = result.data
    groups = dict(data["summary"])
    for table_name, modes in data.get("thesis", {}).items():
        for mode, values in modes.items():
            label = table_name.replace("table_", "Table ").replace("_", ".")
            groups[f"thesis {label}, {mode}"] = _thesis_column(values)
    setup = ", ".join(f"{k} {number(v)}" for k, v in data.get("setup", {}).items())
    return f"Setup: {setup}.\n\n" + columns(groups, _CONTACT_KEYS)


# -- two arms (Chapter 4) --------------------------------------------------------------------


def groups_side_by_side(result: Result) -> str:
    """A summary of named groups (e.g. the collision sources), a column each."""
    return columns(result.data["summary"])


def timings(result: Result) -> str:
    """Entries {median, p99} as one table, the other entries generically."""
    data = result.data
    timed = {k: v for k, v in data.items() if isinstance(v, Mapping) and "median" in v}
    rows = [[key, value["median"], value.get("p99")] for key, value in timed.items()]
    rest = {k: v for k, v in data.items() if k not in timed}
    return table(["", "median", "p99"], rows) + "\n\n" + key_values(rest)


def solvers(numpy_result: Result, compiled_result: Result) -> str:
    """Fig. 4.19's solvers: time per step with either IK kernel, and their motion."""
    a, b = numpy_result.data, compiled_result.data
    names = list(a["smoothness"])
    rows = [
        [name, a.get(f"{name}_us_median"), b.get(f"{name}_us_median"),
         a.get(f"{name}_us_p99"), a["task_error_median"][name],
         a["final_position_error_m"][name], a["min_clearance_m"][name],
         a["penetrating_steps"][name]]
        for name in names
    ]  # fmt: skip
    header = ["solver", "µs median (numpy)", "µs median (compiled)", "µs p99 (numpy)",
              "task error (median)", "final position error (m)", "min clearance (m)",
              "penetrating steps"]  # fmt: skip
    per_solver = {"smoothness", "task_error_median", "final_position_error_m", "min_clearance_m",
                  "penetrating_steps"}  # fmt: skip
    skip = per_solver | {k for k in a if k.endswith(("_us_median", "_us_p99"))}
    rest = {"numpy": {k: v for k, v in a.items() if k not in skip},
            "compiled": {k: v for k, v in b.items() if k not in skip}}  # fmt: skip
    return table(header, rows) + "\n\n" + columns(rest)


_DUAL_KEYS = ("trials", "success_rate", "duration_s_mean", "duration_s_std",
              "interception_error_m_mean", "interception_error_m_std", "penetrations")  # fmt: skip


def _model(result: Result) -> str:
    """physics or kinematic (older files say so only in their ``arms`` text)."""
    return result.data.get("model") or result.data.get("arms", "—").split(":")[0]


def dual_studies(*results: Result) -> str:
    """One row per study and model, beside the thesis' figure."""
    rows = []
    for result in results:
        data, summary = result.data, result.data["summary"]
        thesis = data.get("thesis", {})
        causes = ", ".join(f"{k} {v}" for k, v in summary.get("failure_causes", {}).items())
        rows.append(
            [f"`{result.name}`", data["scenario"], _model(result),
             number(data.get("speed_factor")), number(data.get("virtual_object_gain")),
             summary["trials"],
             percent(summary.get("success_rate"), summary.get("success_rate_ci95")),
             summary.get("duration_s_mean"), summary.get("interception_error_m_mean"),
             summary.get("penetrations"), causes or "—",
             percent(thesis["success_rate"]) if "success_rate" in thesis else "—"]
        )  # fmt: skip
    header = ["file", "scenario", "arms", "κ", "g", "runs", "within tolerance [95 %]",
              "duration (s, mean)", "interception error (m, mean)", "penetrations",
              "failures", "thesis"]  # fmt: skip
    return table(header, rows)


def dual_cells(*results: Result) -> str:
    """Each study's cells (speed, noise, unmeasured share ...), a table per file."""
    parts = []
    for result in results:
        cells = result.data.get("cells", [])
        keys = [k for k in cells[0] if not isinstance(cells[0][k], Mapping)] if cells else []
        rows = [[entry(key, cell.get(key)) for key in keys] for cell in cells]
        parts.append(f"`{result.name}` ({_model(result)}):\n\n" + table(keys, rows))
    return "\n\n".join(parts)


# -- performance ----------------------------------------------------------------------------


def side_by_side(*results: Result) -> str:
    """Results of one benchmark (e.g. numpy and compiled kernels), a column each."""
    return columns({f"`{r.name}`": r.data for r in results})


LOAD_TARGETS = {32: (0.97, 0.85, 80.0), 64: (0.95, None, 120.0)}
"""Issue 25's targets by clients: real-time factor median, its 5th percentile, update
interval p99 (ms)."""


def load_matrix(*results: Result) -> str:
    """`bench load` runs, one row each: the real-time factor (median, 5th percentile, min),
    the update interval's p99, CPU, errors and the machine's load, beside the targets."""
    rows = []
    for r in results:
        d = r.data
        median, p5, p99 = LOAD_TARGETS.get(d["clients"], (None, None, None))
        met = [
            median is None or d["rtf_median"] >= median,
            p5 is None or (d.get("rtf_p5") is not None and d["rtf_p5"] >= p5),
            p99 is None or d["update_interval_ms_p99"] <= p99,
            d["errors"] == 0,
        ]
        rows.append(
            [d["scene"], d["clients"], d.get("kernel", "numpy"), d["rtf_median"],
             d.get("rtf_p5"), d["rtf_min"], number(d["update_interval_ms_p99"], 2),
             number(d["update_interval_ms_p99_worst_client"], 2),
             number(d["server_cpu_percent"], 2), number(d.get("worker_cpu_percent"), 2),
             d["errors"], " – ".join(f"{x:.1f}" for x in d["load_average_1min"]),
             "yes" if all(met) else "no"]
        )  # fmt: skip
    header = ["scene", "clients", "kernel", "RTF median", "RTF 5th pct", "RTF min",
              "update p99 (ms)", "worst client p99 (ms)", "server CPU %", "worker CPU %",
              "errors", "load (start – end)", "targets met"]  # fmt: skip
    targets = "; ".join(
        f"{clients} clients: RTF median ≥ {m}"
        + (f", 5th percentile ≥ {p5}" if p5 is not None else "")
        + f", update p99 ≤ {p99:g} ms, no error"
        for clients, (m, p5, p99) in LOAD_TARGETS.items()
    )
    return f"Targets: {targets}.\n\n" + table(header, rows)


def sweep_throughput(result: Result) -> str:
    """Trials per CPU-second and the executors' overheads, per scene."""
    data = result.data
    rows = [
        [scene, s.get("trials_per_cpu_s"), s.get("trial_cpu_s"),
         percent(s.get("ray_overhead_share")), percent(s.get("local_overhead_share")),
         number(s.get("scaling_1_to_2", {}).get("local")),
         number(s.get("scaling_1_to_2", {}).get("ray"))]
        for scene, s in data["scenes"].items()
    ]  # fmt: skip
    header = ["scene", "trials per CPU-s", "CPU-s per trial", "Ray overhead", "pool overhead",
              "1 → 2 workers (pool)", "1 → 2 workers (Ray)"]  # fmt: skip
    return (
        table(header, rows) + "\n\n" + key_values({k: v for k, v in data.items() if k != "scenes"})
    )


def generic(*results: Result) -> str:
    """Any result: a sweep's cells, a summary's groups, or the file's own entries."""
    parts = []
    for result in results:
        data = result.data
        if isinstance(data, Mapping) and "cells" in data and "axes" in data:
            parts.append(sweep()(result))
        elif isinstance(data, Mapping) and isinstance(data.get("summary"), Mapping):
            parts.append(key_values(data["summary"]))
        elif isinstance(data, Mapping):
            parts.append(key_values(data))
        else:
            parts.append(number(data))
    return "\n\n".join(parts)


DUAL_STUDIES = (
    "dual_box_physics", "dual_box_kinematic", "dual_handover_physics", "dual_handover_kinematic",
    "dual_rod_physics", "dual_rod_physics_k5.0_g15", "dual_rod_kinematic_k1.0",
    "dual_rod_kinematic_k1.0_g15", "dual_rod_kinematic_k5.0", "dual_rod_kinematic_k5.0_g15",
    "dual_ball_fig_4_12_physics", "dual_ball_fig_4_12_kinematic", "dual_fig_4_20_physics",
    "dual_fig_4_20_kinematic",
)  # fmt: skip
DUAL_CELLS = tuple(name for name in DUAL_STUDIES if "_rod_" not in name)
"""The studies with more than one cell (the rod has one)."""

LOAD_MATRIX = tuple(
    f"load_{clients}_{scene}_{kernel}"
    for clients, scenes in ((32, tuple(SCENES)), (64, ("catch", "dual")))
    for kernel in ("numpy", "compiled")
    for scene in scenes
)  # fmt: skip
"""`bench load` on every scene at 32 clients, and on catch and dual at 64 (issue 25's
matrix, the lecture-hall page's)."""

PAGES: tuple[Page, ...] = (
    Page(
        "catching",
        "Catching (Chapter 3)",
        "Headless throws of the `catch` scene (`app.catch`): the soft-catching DS of Eq. 3.3.5 "
        "on the learned LPV model against the hard baseline, three objects, the impact measured "
        "at first contact (`app.catch.impact`). Seeds are the trial indices.",
        (
            Section(
                "Table 3.5: soft against hard, the thesis' set-up (protocol thesis)",
                ("catch_assessment",),
                catch_assessment,
                "The ready palm at [−0.05, 0, 1.134] m (Fig. 3.10), throws drawn from Table 3.5, "
                "the hard baseline waiting at the intercept (`app.catch.protocol`, "
                "`controllers.hard_catching`).",
            ),
            Section(
                "Object restitution: how much the result hangs on it",
                ("catch_assessment",),
                cor_sensitivity,
                "Each object's COR is ours (the thesis gives none); the same throws over a range "
                "around it.",
            ),
            Section("Fig. 3.11: one throw", ("catch_assessment",), fig_3_11),
            Section(
                "Table 3.5: soft against hard, our earlier set-up (protocol ours)",
                ("catch_assessment_ours",),
                catch_assessment,
                "The ready palm 0.48 m forward and 0.83 m up, throws aimed there.",
            ),
            Section(
                "Υ at the thesis' set-up",
                ("catch_upsilon_sweep_thesis",),
                sweep("speed_ratio_at_first_contact", "gamma_at_first_contact"),
                "The default Υ = (0.67 − 0.2)/0.32 s lets γ reach Table 3.5's 0.67 within the "
                "flight.",
            ),
            Section(
                "The same throws with Υ = 100/s (protocol ours, the PD servo)",
                ("catch_assessment_upsilon100",),
                catch_assessment,
                "Table 3.1 gives Υ no value; with a large Υ the one-step maximisation raises γ "
                "in the last steps before the intercept ([deviations](../deviations.md)).",
            ),
            Section(
                "Υ: the softness rate bound (protocol ours, the PD servo)",
                ("catch_upsilon_sweep",),
                sweep("speed_ratio_at_first_contact", "gamma_at_first_contact"),
                "Proposition 1's check: at first contact the palm/object speed ratio should "
                "equal γ.",
            ),
            Section(
                "κ: the DS speed factor (protocol ours, the PD servo)",
                ("catch_kappa_sweep",),
                sweep("intercept_error_m", "speed_ratio_at_first_contact"),
                "A change of the DS's time scale, the same for both modes.",
            ),
        ),
    ),
    Page(
        "contact",
        "Contact (Chapter 5)",
        "Headless runs of the `contact` scene (`app.contact.assessment`): approach from random "
        "initial postures at the thesis' speeds, touch, slide, leave or stop; the modulated DS "
        "against M = I (the same DS unmodulated, the same seeds). `thesis` protocol: the "
        "surface as the thesis models it; `sensed` (ours): the first touch measures the board.",
        (
            Section("Table 5.2, thesis protocol", ("contact_table_5_2_thesis",), contact_table),
            Section("Table 5.2, touch sensing", ("contact_table_5_2_sensed",), contact_table),
            Section("Table 5.3, thesis protocol", ("contact_table_5_3_thesis",), contact_table),
            Section("Table 5.3, touch sensing", ("contact_table_5_3_sensed",), contact_table),
        ),
    ),
    Page(
        "two-arms",
        "Two arms (Chapter 4)",
        "Self-collision avoidance (`app.sca`), the QP solvers of Fig. 4.19, and the coordinated "
        "reach in physics (`assess dual`, the `dual` scene itself) beside the same trials with "
        "kinematic arms (the arms follow their desired motion, the assumption of Fig. 4.12).",
        (
            Section(
                "Self-collision avoidance: crossing scripts × collision sources",
                ("sca_assessment",),
                groups_side_by_side,
                "MuJoCo with arm-to-arm contact on; one column per collision source.",
            ),
            Section("The learned boundary Γ: cost of a query", ("sca",), timings),
            Section(
                "QP solvers on Fig. 4.19's moving box",
                ("multiarm_ik", "multiarm_ik_compiled"),
                solvers,
            ),
            Section("Coordination: every study", DUAL_STUDIES, dual_studies),
            Section("Coordination: the cells of each study", DUAL_CELLS, dual_cells),
        ),
    ),
    Page(
        "performance",
        "Speed of a step, a recording and a sweep",
        "Each step benchmark times the controller inside headless runs and, in the same run, "
        "the `mj_step` calls of one control period on a copy of the state; compare the ratio, "
        "not the µs (they move with the machine's load, `load_average_1min` in each file). Each "
        "ran with the default numpy IK and with the compiled kernel (`--kernel compiled`).",
        (
            Section("Reach step", ("bench_reach", "bench_reach_compiled"), side_by_side),
            Section("Contact step", ("bench_contact", "bench_contact_compiled"), side_by_side),
            Section("Catch step", ("bench_catch", "bench_catch_compiled"), side_by_side),
            Section("Two-arm step", ("dual_step", "dual_step_compiled"), side_by_side),
            Section("The coordination alone", ("dual_coordination_step",), side_by_side),
            Section(
                "Recording the catch scene (OSMesa)",
                ("bench_record", "bench_record_compiled"),
                side_by_side,
            ),
            Section("Sweep throughput, local pool and Ray", ("sweep",), sweep_throughput),
        ),
    ),
    Page(
        "lecture-hall",
        "A lecture hall",
        "Websocket clients speaking viser's protocol on the catch scene (`bench load`): a few "
        "drive (drag, move sliders, press the scene's buttons: at the recorded commits Compare "
        "too, the last throw replayed in both modes, now the Soft vs hard view's), the others "
        "watch; the clients run in a second process.",
        (
            Section(
                "Clients, real-time factor, update interval, memory",
                ("load", "load_compiled", "load_soak", "load_soak_dual", "load_replays_in_server"),
                side_by_side,
                "`load_replays_in_server` ran with Compare's replays in the server's own "
                "interpreter (at its recorded commit); the others with the replays in their "
                "worker process (`app.catch.trial.REPLAYS`). `load_soak_dual` is the two-arm "
                "scene for 30 min with its simulation in a worker process (`worker_rss_*`: "
                "its memory), run while other work shared the 2 cores (its `load_average_1min`).",
            ),
            Section(
                "Every scene, 32 and 64 clients, the simulation in its worker",
                LOAD_MATRIX,
                load_matrix,
                "What `serve` runs: the simulation in a worker process; each scene served to "
                "32 clients (3 driving) for 60 s with the numpy IK and with the compiled "
                "kernel, then 64 clients on catch and dual; on 2 cores, the clients' process "
                "on the same machine, each file's commit below. In the files of commit "
                "143cf64 and later the clients decode each distinct frame once between them "
                "(`app.bench.viser_protocol.SharedDecoder`); in the earlier files each client "
                "decoded its own copy, which took more of the cores the server shares.",
            ),
            Section(
                "The simulation in a worker process or in the server's (issue 25)",
                (
                    "load_worker_dual",
                    "load_in_process_dual",
                    "load_worker_catch",
                    "load_in_process_catch",
                ),
                side_by_side,
                "Run back to back, 32 clients for 60 s each: `simulation` says where the "
                "physics ran (`worker`: its own process, what `serve` does; `in-process`: a "
                "thread of the server's). `load_average_1min` is the machine's other work "
                "on its 2 cores at the start and end of each run; `worker_cpu_percent` the "
                "worker's CPU beside the server's.",
            ),
        ),
    ),
)

PREFIX_PAGES = {
    "catch": "catching", "contact": "contact", "dual": "two-arms", "sca": "two-arms",
    "multiarm": "two-arms", "bench": "performance", "sweep": "performance",
    "load": "lecture-hall",
}  # fmt: skip
"""The page of a JSON no section names, by the start of its name."""

OMITTED = {
    "bench_contact_before_after": "an A/B of two commits' trees",
    "bench_record_before_after": "an A/B of two commits' trees",
}
"""JSON files no page shows, with the reason."""


# -- the README's headline rows ---------------------------------------------------------------


def _catch_headline(results: Mapping[str, Result]) -> list[str]:
    s = results["catch_assessment"].data["summary"]
    return [
        "3 Catching",
        f"soft {percent(s['soft']['success_rate'], s['soft']['success_rate_ci95'])}, "
        f"hard {percent(s['hard']['success_rate'], s['hard']['success_rate_ci95'])} "
        f"of {s['soft']['trials']} throws each",
        f"soft {100 * THESIS_OVERALL['soft']:.1f} %, hard {100 * THESIS_OVERALL['hard']:.1f} %",
        "catch_assessment",
    ]


def _dual_headline(results: Mapping[str, Result]) -> list[str]:
    data = results["dual_box_physics"].data
    s = data["summary"]
    return [
        "4 Two arms",
        f"box walked in, both hands within {100 * data['thesis']['tolerance_m']:.0f} cm: "
        f"{percent(s['success_rate'], s['success_rate_ci95'])} of {s['trials']} (physics)",
        percent(data["thesis"]["success_rate"]),
        "dual_box_physics",
    ]


def _sca_headline(results: Mapping[str, Result]) -> list[str]:
    a = results["multiarm_ik"].data
    return [
        "4.5 Self-collision QP",
        f"learned-row QP {a['qp_learned_us_median']:.0f} µs per step",
        f"CVXGEN {a['cvxgen_thesis_us']:.0f} µs (on its own machine)",
        "multiarm_ik",
    ]


def _contact_headline(results: Mapping[str, Result]) -> list[str]:
    data = results["contact_table_5_2_thesis"].data
    s = data["summary"]
    mean, std = data["thesis"]["table_5_2"]["leave"]["pre_contact_normal_speed"]
    return [
        "5 Contact",
        f"stable contacts {percent(s['leave']['stable_contact_rate'])} "
        f"(M = I: {percent(s['leave (M = I)']['stable_contact_rate'])}), "
        f"pre-contact speed {s['leave']['pre_contact_normal_speed_mean']:.2g} m/s",
        f"all stable, {mean:g} ± {std:g} m/s",
        "contact_table_5_2_thesis",
    ]


def _load_headline(results: Mapping[str, Result]) -> list[str]:
    runs = [results[name].data for name in LOAD_MATRIX if name.startswith("load_32_")]
    scenes = sorted({d["scene"] for d in runs})
    return [
        "Lecture hall",
        f"32 clients on each of {len(scenes)} scenes, either kernel: real-time factor median "
        f"{min(d['rtf_median'] for d in runs):.3f}–{max(d['rtf_median'] for d in runs):.3f}, "
        f"5th percentile {min(d['rtf_p5'] for d in runs):.2f}–"
        f"{max(d['rtf_p5'] for d in runs):.2f}, update interval p99 "
        f"{min(d['update_interval_ms_p99'] for d in runs):.0f}–"
        f"{max(d['update_interval_ms_p99'] for d in runs):.0f} ms, "
        f"{sum(d['errors'] for d in runs)} errors",
        "—",
        "load_32_dual_numpy",
    ]


HEADLINES: tuple[tuple[str, Callable[[Mapping[str, Result]], list[str]]], ...] = (
    ("catching", _catch_headline),
    ("two-arms", _dual_headline),
    ("two-arms", _sca_headline),
    ("contact", _contact_headline),
    ("lecture-hall", _load_headline),
)
"""The README's rows: (page, row of chapter, ours, thesis, source JSON)."""
