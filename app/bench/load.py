"""`compliant-ds bench load`: the demo server under a lecture hall's load (issue 16).

The server (`DemoServer`, the real one) runs in this process on a loopback port, its
simulation in a worker process as `serve` runs it (``in_process=True``: on a thread of this
process, as before issue 25); N real websocket clients speaking viser's protocol
(`app.bench.viser_protocol`) run in a second process, so that decoding their frames does not
compete with the server for this interpreter's lock (a browser decodes on the student's
laptop, not on the server); they decode each distinct frame once between them
(`SharedDecoder`: the server sends every client the same bytes), and each client's arrival
times are taken before decoding. A few clients drive as a presenter does: they move the scene's
sliders within their ranges, press the scene's buttons (Throw) and drag an arm link with
the mouse spring; the rest watch.

Measured after a warm-up (connections and first scene build are not the steady state):

- real-time factor, sampled from ``server.realtime_factor`` (the simulation's own, as its
  last frame said) every `SAMPLE_PERIOD` (the runtime's own measuring window): min, 5th
  percentile and median, and the min's ratio to the requested speed;
- the interval between scene updates (frames that move the bodies) each client receives:
  median and p99 over every client's intervals, and the worst client's p99;
- this process's CPU (100 % = one core) and RSS at the start and end, from /proc
  (psutil is not a dependency); ``rss_growth_mb`` is end minus after-warm-up; with a
  worker, its CPU and RSS the same way (``worker_*``);
- the machine's 1-minute load average at the start and end (other work on the cores), and
  a timeline of (seconds, RSS, RTF) every 30 s, to read a soak's trend, and the RSS trend
  (``rss_slope_mb_per_min``, least squares over the timeline: the end value alone
  includes whatever the last moment holds, e.g. a side-by-side replay's task);
- refusals: commands the server refused and said so to their sender (``on_refusal``: a
  Soft vs hard pressed while one runs, say), counted apart from
- errors: failures the server reported to its clients (``on_error``), physics-loop
  exceptions logged by the server, connections the server closed, frames a client could
  not decode, client processes that failed.

A 30-minute soak is the same command with ``--seconds 1800``.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import multiprocessing
import os
import queue
import statistics
import threading
import time
from typing import Any

import numpy as np

from app.core.parameters import Number

SAMPLE_PERIOD = 0.5
"""s between real-time-factor samples (the runtime's measuring window, app/runtime/pacing.py)."""
WARMUP_SECONDS = 3.0
"""s after the last client connects before measuring (ours: first scene frames, JIT-free
but cache-cold steps, the connection burst)."""
TIMELINE_SAMPLES = 60
"""RTF samples between two points of the timeline (s, RSS, RTF): one every 30 s (ours: a
soak's trend without a long list)."""
DRIVERS = 3
"""Clients that drive (ours: a teacher and two students invited to the front)."""
DRIVER_PERIOD = 1.0
"""s between a driver's actions (ours: a brisk presenter)."""
DRAG_UPDATES = 10
"""Pointer moves per drag, one per 50 ms (ours: a half-second tug)."""
DRAG_OFFSET = 0.15
"""m the pointer pulls the grabbed link (ours: a visible tug the controller recovers from)."""


@dataclasses.dataclass(frozen=True)
class LoadParams:
    clients: int
    seconds: float
    scene: str = "catch"
    drivers: int = DRIVERS
    seed: int = 0
    in_process: bool = False
    """The simulation on a thread of the server's process instead of a worker process."""

    def __post_init__(self) -> None:
        if self.clients < 1:
            raise ValueError(f"clients must be at least 1, got {self.clients}")
        if not (math.isfinite(self.seconds) and self.seconds > 0):
            raise ValueError(f"seconds must be a positive number, got {self.seconds}")
        if self.drivers < 0:
            raise ValueError(f"drivers must be at least 0, got {self.drivers}")


@dataclasses.dataclass(frozen=True)
class DriverPlan:
    """What a driving client can touch, by wire id (the client process has no handles)."""

    sliders: tuple[tuple[str, float, float], ...]  # (uuid, low, high)
    buttons: tuple[str, ...]
    drag: tuple[str, int, tuple[float, float, float]] | None  # (mesh node, instance, point)


def _rss_mb(pid: int | str = "self") -> float:
    with open(f"/proc/{pid}/status") as status:
        for line in status:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    raise RuntimeError(f"no VmRSS in /proc/{pid}/status")


def _cpu_seconds() -> float:
    times = os.times()
    return times.user + times.system


def _process_cpu_seconds(pid: int) -> float:
    """User + system CPU seconds of process ``pid`` (/proc/PID/stat fields 14 and 15)."""
    with open(f"/proc/{pid}/stat") as stat:
        fields = stat.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _percentile(values: list[float], q: float) -> float | None:
    return float(np.percentile(values, q)) if values else None


def _slope_per_minute(timeline: list[list[float]]) -> float | None:
    """RSS trend of a (s, RSS, RTF) timeline in MB/min (least squares), or None if it has
    fewer than three points."""
    if len(timeline) < 3:
        return None
    seconds, rss = np.array(timeline)[:, 0], np.array(timeline)[:, 1]
    return float(np.polyfit(seconds / 60.0, rss, 1)[0])


def _driver_plan(server: Any) -> DriverPlan:
    from app.registry import scene_named

    scene, panel, task = scene_named(server.scene_name), server.panel, server.shown_task
    sliders = tuple(
        (panel.widgets[entry.key]._impl.uuid, entry.low, entry.high)
        for entry in scene.table
        if isinstance(entry, Number)
    )
    buttons = tuple(button._impl.uuid for button in panel.buttons.values())
    drag = None
    arm = task.sim.arms[0]
    body = arm.body_ids[len(arm.body_ids) // 2]  # a mid-arm link: a tug the whole arm feels
    for group in server.scene_view.mj_scene._mesh_groups:
        ids = [int(b) for b in group.body_ids]
        if body in ids:
            point = tuple(float(x) for x in task.sim.data.xpos[body])
            drag = (group.handle.name, ids.index(body), point)
            break
    return DriverPlan(sliders, buttons, drag)


# -- the client process ----------------------------------------------------------------------
def _drive(client: Any, plan: DriverPlan, rng: np.random.Generator, stop: threading.Event):
    """One presenter: a slider, a button, a drag, in turn, every DRIVER_PERIOD."""
    action = 0
    while not stop.wait(DRIVER_PERIOD):
        kind = ("slider", "button", "drag")[action % 3]
        action += 1
        if kind == "slider" and plan.sliders:
            uuid, low, high = plan.sliders[rng.integers(len(plan.sliders))]
            client.set_gui_value_of(uuid, float(rng.uniform(low, high)))
        elif kind == "button" and plan.buttons:
            client.set_gui_value_of(plan.buttons[rng.integers(len(plan.buttons))], True)
        elif kind == "drag" and plan.drag is not None:
            name, instance, point = plan.drag
            start = np.asarray(point)
            end = start + DRAG_OFFSET * rng.uniform(-1.0, 1.0, 3)
            client.drag(name, instance, "start", start, start)
            for _ in range(DRAG_UPDATES):
                client.drag(name, instance, "update", start, end)
                if stop.wait(0.05):
                    break
            client.drag(name, instance, "end", start, end)


def _client_process(
    port: int, params: LoadParams, plan: DriverPlan, results: multiprocessing.Queue
) -> None:
    """Connect the clients, report, drive and watch for warm-up + seconds, report again."""
    from app.bench.viser_protocol import SharedDecoder, ViserClient, is_pose_update

    measuring = threading.Event()
    arrivals: list[list[float]] = [[] for _ in range(params.clients)]

    def listener(index: int):
        def on_window(now: float, messages: list[dict]) -> None:
            if measuring.is_set() and is_pose_update(messages):
                arrivals[index].append(now)

        return on_window

    decode = SharedDecoder()
    clients = [
        ViserClient(port, keep_messages=False, on_window=listener(i), decode=decode)
        for i in range(params.clients)
    ]
    results.put(("connected", None))
    stop = threading.Event()
    errors: list[str] = []

    def guarded_drive(client: Any, rng: np.random.Generator) -> None:
        try:
            _drive(client, plan, rng, stop)
        except Exception as error:  # a send that failed: the server dropped us
            errors.append(f"driver: {type(error).__name__}: {error}")

    drivers = [
        threading.Thread(
            target=guarded_drive,
            args=(client, np.random.default_rng([params.seed, i])),
            daemon=True,
        )
        for i, client in enumerate(clients[: params.drivers])
    ]
    for thread in drivers:
        thread.start()
    time.sleep(WARMUP_SECONDS)
    cpu0, wall0 = _cpu_seconds(), time.monotonic()
    measuring.set()
    time.sleep(params.seconds)
    measuring.clear()
    cpu_percent = 100.0 * (_cpu_seconds() - cpu0) / (time.monotonic() - wall0)
    stop.set()
    for thread in drivers:
        thread.join(timeout=5.0)
    for i, client in enumerate(clients):
        if client.closed_by_server.is_set():
            errors.append(f"client {i}: the server closed the connection")
        if client.read_error is not None:
            errors.append(f"client {i}: undecodable frame: {client.read_error!r}")
    intervals = [list(np.diff(times) * 1e3) for times in arrivals]
    for client in clients:
        client.close()
    results.put(("done", {"intervals_ms": intervals, "errors": errors, "cpu": cpu_percent}))


# -- the server process (this one) -------------------------------------------------------------
class _ErrorLog(logging.Handler):
    """Counts ERROR records (the physics loop logs its exceptions with log.exception)."""

    def __init__(self) -> None:
        super().__init__(logging.ERROR)
        self.messages: list[str] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.messages.append(record.getMessage())


def run_load_benchmark(params: LoadParams) -> dict[str, Any]:
    """Serve ``params.scene`` to ``params.clients`` clients for ``params.seconds``; the
    figures (keys in the module docstring)."""
    from app.web.server import MAX_CLIENTS, DemoServer

    rss_before = _rss_mb()
    # Served as a teacher would serve a hall of this size: room for every client.
    capacity = max(MAX_CLIENTS, params.clients)
    server = DemoServer(
        params.scene, port=0, seed=params.seed, max_clients=capacity,
        worker=not params.in_process,
    ).start()  # fmt: skip
    reported: list[str] = []
    refused: list[str] = []
    server.on_error.append(reported.append)
    server.on_refusal.append(refused.append)
    error_log = _ErrorLog()
    logging.getLogger("app").addHandler(error_log)
    # spawn: a fresh interpreter, not a fork of one with the server's threads running.
    context = multiprocessing.get_context("spawn")
    results = context.Queue()
    process = context.Process(
        target=_client_process,
        args=(server.port, params, _driver_plan(server), results),
        daemon=True,
    )
    errors: list[str] = []
    rtf: list[float] = []
    try:
        process.start()
        tag, _ = results.get(timeout=60.0 + 0.5 * params.clients)
        assert tag == "connected"
        deadline = time.monotonic() + 60.0  # a worker's first frames (its imports: seconds)
        while server.last_readout.time == 0.0 and time.monotonic() < deadline:
            time.sleep(0.05)
        deadline = time.monotonic() + 10.0  # viser counts a client once its camera arrives
        while len(server.server.get_clients()) < params.clients and time.monotonic() < deadline:
            time.sleep(0.05)
        connected = len(server.server.get_clients())
        if connected != params.clients:
            errors.append(f"{connected} of {params.clients} clients connected")
        time.sleep(WARMUP_SECONDS)
        worker = None if params.in_process else server.link.process
        rss_start, cpu0, wall0 = _rss_mb(), _cpu_seconds(), time.monotonic()
        if worker is not None:
            worker_rss_start, worker_cpu0 = _rss_mb(worker.pid), _process_cpu_seconds(worker.pid)
        load_start = os.getloadavg()[0]  # the machine's other work, for reading the figures
        reported.clear()
        refused.clear()
        end = wall0 + params.seconds
        timeline: list[list[float]] = [[0.0, round(rss_start, 1), server.realtime_factor]]
        while (now := time.monotonic()) < end:
            time.sleep(min(SAMPLE_PERIOD, end - now))
            rtf.append(server.realtime_factor)
            if len(rtf) % TIMELINE_SAMPLES == 0:
                timeline.append([round(time.monotonic() - wall0, 1), round(_rss_mb(), 1), rtf[-1]])
        cpu_percent = 100.0 * (_cpu_seconds() - cpu0) / (time.monotonic() - wall0)
        rss_end = _rss_mb()
        worker_figures: dict[str, Any] = {}
        if worker is not None and worker.is_alive():
            worker_figures = {
                "worker_cpu_percent": 100.0
                * (_process_cpu_seconds(worker.pid) - worker_cpu0)
                / (time.monotonic() - wall0),
                "worker_rss_start_mb": worker_rss_start,
                "worker_rss_end_mb": _rss_mb(worker.pid),
            }
        speed = server.last_readout.speed
        try:
            tag, client_figures = results.get(timeout=60.0)
        except queue.Empty:
            client_figures = {"intervals_ms": [], "errors": ["no figures"], "cpu": None}
        process.join(timeout=30.0)
        if process.exitcode != 0:
            errors.append(f"client process exit code {process.exitcode}")
    finally:
        if process.is_alive():
            process.kill()
        logging.getLogger("app").removeHandler(error_log)
        server.stop()
    errors += client_figures["errors"]
    faults = list(reported)
    for message in refused:  # a refusal is the server answering a request, not a fault
        faults.remove(message)
    errors += [f"server reported: {m}" for m in faults]
    errors += [f"server logged: {m}" for m in error_log.messages]
    pooled = [x for per_client in client_figures["intervals_ms"] for x in per_client]
    per_client_p99 = [_percentile(x, 99) for x in client_figures["intervals_ms"] if x]
    return {
        "scene": params.scene,
        "simulation": "in-process" if params.in_process else "worker",
        "clients": params.clients,
        "drivers": min(params.drivers, params.clients),
        "seconds": params.seconds,
        "requested_speed": speed,
        "rtf_min": min(rtf) if rtf else None,
        "rtf_median": float(statistics.median(rtf)) if rtf else None,
        "rtf_p5": _percentile(rtf, 5),
        "rtf_min_over_requested": min(rtf) / speed if rtf else None,
        "rtf_samples": len(rtf),
        "update_interval_ms_median": _percentile(pooled, 50),
        "update_interval_ms_p99": _percentile(pooled, 99),
        "update_interval_ms_p99_worst_client": max(per_client_p99) if per_client_p99 else None,
        "updates_received": len(pooled) + len(per_client_p99),
        "server_cpu_percent": cpu_percent,
        **worker_figures,
        "client_process_cpu_percent": client_figures["cpu"],
        "rss_before_server_mb": rss_before,
        "rss_start_mb": rss_start,
        "rss_end_mb": rss_end,
        "rss_growth_mb": rss_end - rss_start,
        "errors": len(errors),
        "refusals": len(refused),
        "refusal_messages": sorted(set(refused))[:20],
        "error_messages": errors[:20],
        "cpu_count": os.cpu_count(),
        "load_average_1min": [load_start, os.getloadavg()[0]],
        "rss_slope_mb_per_min": _slope_per_minute(timeline),
        "timeline_s_rss_mb_rtf": timeline,
    }


def format_table(figures: dict[str, Any]) -> str:
    f = figures
    return "\n".join(
        [
            f"{f['clients']} clients ({f['drivers']} driving) on {f['scene']}"
            f" for {f['seconds']:g} s, simulation {f.get('simulation', 'in-process')}",
            f"  real-time factor   min {f['rtf_min']:.3f}  5th percentile {f['rtf_p5']:.3f}"
            f"  median {f['rtf_median']:.3f}"
            f"  (requested {f['requested_speed']:g}x)",
            f"  update interval    median {f['update_interval_ms_median']:.1f} ms"
            f"  p99 {f['update_interval_ms_p99']:.1f} ms"
            f"  (worst client p99 {f['update_interval_ms_p99_worst_client']:.1f} ms)",
            f"  server CPU {f['server_cpu_percent']:.0f} %  RSS {f['rss_start_mb']:.0f} ->"
            f" {f['rss_end_mb']:.0f} MB ({f['rss_growth_mb']:+.1f} MB)",
            f"  errors {f['errors']}" + "".join(f"\n    {m}" for m in f["error_messages"]),
        ]
    )
