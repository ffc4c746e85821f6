"""The `compliant-ds` command line."""

from __future__ import annotations

import argparse
import importlib
import ipaddress
import json
import logging
import os
import re
import secrets
import shlex
import sys
from collections.abc import Callable
from pathlib import Path

from app.registry import ASSESSMENTS, HEADLESS_TRIALS, SCENES
from app.runtime.pacing import SPEED_MAX, SPEED_MIN
from app.sim.learned_models import THESIS_DEMONSTRATIONS
from app.web.server import MAX_CLIENTS, DemoServer
from controllers.box_ik_kernel import KERNEL_ENV, KERNELS, selected_kernel


def _port(text: str) -> int:
    port = int(text)
    if not 0 <= port <= 65535:
        raise argparse.ArgumentTypeError(f"port must be in 0..65535, got {port}")
    return port


def _scene(text: str) -> str:
    if text not in SCENES:
        raise argparse.ArgumentTypeError(f"unknown scene {text!r}; choose one of {sorted(SCENES)}")
    return text


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="compliant-ds",
        description="Interactive demonstrator of compliant robot control with dynamical systems.",
    )
    parser.add_argument(
        "--kernel",
        choices=KERNELS,
        default=None,
        help=(
            "the one-arm IK's kernel in this process and its workers: numpy (default, the "
            "reference every committed result used) or compiled (numba; the same answers to "
            f"rounding, several times faster); also {KERNEL_ENV}"
        ),
    )
    sub = parser.add_subparsers(dest="command", required=True)

    serve = sub.add_parser(
        "serve",
        help="start the browser demo (viser server)",
        description=(
            "Serve the live simulation to browsers. Play/Pause/Step, the speed "
            f"({SPEED_MIN:g}x to {SPEED_MAX:g}x) and every scene parameter are in the page."
        ),
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    serve.add_argument(
        "--scene", type=_scene, default="reach", help=f"the scene shown first: {sorted(SCENES)}"
    )
    serve.add_argument(
        "--host",
        type=_host,
        default="127.0.0.1",
        help="address to bind (0.0.0.0: every network interface)",
    )
    serve.add_argument("--port", type=_port, default=8080, help="TCP port (0: any free port)")
    serve.add_argument("--seed", type=_seed, default=0, help="seed of the simulation's noise")
    serve.add_argument(
        "--presenter-token",
        type=_token,
        default=argparse.SUPPRESS,
        help="only browsers that enter this token drive, the others watch (default: none on "
        "a loopback host; a printed random token on any other host; '' lets everyone drive)",
    )
    serve.add_argument(
        "--max-clients", type=_positive_int, default=MAX_CLIENTS, help="browsers served at once"
    )
    serve.add_argument(
        "--in-process",
        action="store_true",
        help="run the simulation on a thread of the server's process (default: in a worker "
        "process of its own, so that serving many browsers does not slow the physics)",
    )

    bench = sub.add_parser("bench", help="benchmarks: IK speed, LASA learning quality")
    bench.add_argument(
        "what",
        choices=[
            "ik",
            "lasa",
            "catch",
            "contact",
            "reach",
            "multiarm-ik",
            "sca",
            "sweep",
            "load",
            "dual",
            "dual-coordination",
            "record",
        ],
    )
    bench.add_argument("--json", type=_output_path, help="write the figures to this JSON file")
    bench.add_argument(
        "--repeats", type=_positive_int, default=5, help="ik, catch, contact, reach, record: passes"
    )
    bench.add_argument(
        "--order", choices=["1", "2", "both"], default="both", help="lasa: which learner"
    )
    bench.add_argument(
        "--png", type=_output_path, help="lasa: save learned streamlines to this PNG"
    )
    bench.add_argument("--shapes", nargs="+", help="lasa: only these shapes (default: all)")
    bench.add_argument("--throws", type=_positive_int, default=3, help="catch: headless throws")
    bench.add_argument("--clients", type=_client_count, default=8, help="load: websocket clients")
    bench.add_argument("--seconds", type=_seconds, default=60.0, help="load: seconds measured")
    bench.add_argument("--scene", type=_scene, default="catch", help="load: the scene served")
    bench.add_argument(
        "--in-process",
        action="store_true",
        help="load: the simulation on a thread of the server's process (default: a worker)",
    )

    assess = sub.add_parser("assess", help="systematic headless experiments")
    assess.add_argument("what", choices=list(ASSESSMENTS))
    assess.add_argument(
        "--scenario", choices=["box", "rod", "handover", "ball", "fig_4_20"], default="box",
        help="dual: which study of §4.6",
    )  # fmt: skip
    assess.add_argument(
        "--png",
        type=_output_path,
        help="dual ball/fig_4_20: the error plot; catch: Fig. 3.11",
    )
    assess.add_argument(
        "--speed-factor", type=_dual_number("speed_factor"), default=1.0, metavar="KAPPA",
        help="dual: the learned arm DS run κ times faster (1: as learned; the scene's range)",
    )  # fmt: skip
    assess.add_argument(
        "--vo-gain", type=_dual_number("vo_gain"), metavar="G",
        help="dual: the virtual object's gain g in A^V (default: VirtualObjectParams.gain)",
    )  # fmt: skip
    assess.add_argument(
        "--model", choices=["physics", "kinematic"], default="physics",
        help="dual: the arms in MuJoCo through the IK, or following their desired motion",
    )  # fmt: skip
    assess.add_argument("--trials", type=_positive_int, default=20, help="trials per case")
    assess.add_argument("--seed", type=_seed, default=0)
    assess.add_argument("--object", choices=["ball", "brick", "toy", "all"], default="all")
    assess.add_argument(
        "--mode",
        choices=["soft", "hard", "leave", "stop", "both"],
        default="both",
        help="catch: soft|hard|both; contact: leave|stop|both",
    )
    assess.add_argument("--no-modulation", action="store_true", help="contact: the M = I baseline")
    assess.add_argument(
        "--uncertainty", type=_uncertainty, default=0.0, help="contact: η̄, surface offset (m)"
    )
    assess.add_argument("--noise", type=_noise, help="motion-capture noise (m, uniform ±)")
    assess.add_argument(
        "--protocol", choices=["sensed", "thesis", "ours"],
        help="contact: thesis (Tables 5.2-5.3 set-up, no touch sensing) or sensed (ours, the "
        "default); catch: thesis (§3.5, Table 3.5's throws; the default) or ours",
    )  # fmt: skip
    assess.add_argument(
        "--cor-trials", type=_count_or_zero, metavar="N",
        help="catch: throws per object and mode of the COR sensitivity (default: --trials)",
    )  # fmt: skip
    assess.add_argument(
        "--compare", action="store_true", help="contact: modulated and M = I on the same seeds"
    )
    assess.add_argument("--workers", type=_workers, default=2)
    assess.add_argument("--json", type=_output_path, help="write summary and trials to this file")

    learn = sub.add_parser("learn", help="learn a motion model and write it under assets/")
    learn.add_argument("what", choices=["catching-ds", "workspace", "sca-boundary"])
    learn.add_argument(
        "--demos", type=_positive_int, default=THESIS_DEMONSTRATIONS,
        help=f"demonstrations ({THESIS_DEMONSTRATIONS}, as the thesis' Fig. 3.8)",
    )  # fmt: skip
    learn.add_argument(
        "--samples",
        type=_positive_int,
        help="workspace: sampled postures (20000); sca-boundary: configurations (80000)",
    )
    learn.add_argument("--seed", type=_seed, default=0)
    learn.add_argument(
        "--out", type=_output_path, help="where to write the model (default: assets/)"
    )

    rec = sub.add_parser("record", help="record a screencast offscreen (OSMesa) to MP4")
    rec.add_argument("--scene", type=_scene, required=True, help=f"one of {sorted(SCENES)}")
    rec.add_argument(
        "--seconds", type=float, help="simulated seconds to record (not with --compare)"
    )
    rec.add_argument("--out", type=_output_path, required=True, help="the .mp4 file to write")
    rec.add_argument("--width", type=int, default=640)
    rec.add_argument("--height", type=int, default=480)
    rec.add_argument("--fps", type=int, default=30)
    rec.add_argument("--script", type=Path, help="JSON list of timed actions")
    rec.add_argument("--shadows", action="store_true", help="shadows and multisampling")
    rec.add_argument(
        "--camera", help="a camera preset of the scene (default: the browser's default view)"
    )
    rec.add_argument(
        "--speed", type=_playback_speed, default=1.0,
        help="simulated seconds per video second (0.25: slow motion, the video 4x as long)",
    )  # fmt: skip
    rec.add_argument(
        "--caption", action="store_true", help="burn in the scene, mode, verdict and figures"
    )
    rec.add_argument(
        "--compare", action="store_true",
        help="record the side-by-side view (catch: soft vs hard; contact: modulated vs M = I) "
        "of the --seed trial, for its whole length",
    )  # fmt: skip
    rec.add_argument("--seed", type=_seed, default=0)
    rec.add_argument("--png", type=_output_path, help="also save the last frame as a PNG picture")

    sweep = sub.add_parser(
        "sweep",
        help="parameter sweep over a scene's headless trials (local pool or Ray)",
        description=(
            "The Cartesian product of the --set values, N seeded trials per cell, the scene's "
            "success rates with Wilson 95 % intervals. Re-running with the same --json "
            "resumes: finished cells are kept."
        ),
    )
    sweep.add_argument(
        "scene", type=_scene, help=f"a scene with a headless trial: {', '.join(HEADLESS_TRIALS)}"
    )
    sweep.add_argument(
        "--set", dest="axes", action="append", required=True, metavar="NAME=V1,V2,...",
        help="a parameter of the scene's table and its values (repeat for a grid)",
    )  # fmt: skip
    sweep.add_argument("--trials", type=_positive_int, default=20, help="trials per cell")
    sweep.add_argument("--seed", type=_seed, default=0)
    sweep.add_argument(
        "--json", type=_output_path, help="results, resumed if present (default: sweeps/)"
    )
    sweep.add_argument("--png", type=_output_path, help="the plot (default: the JSON's name, .png)")
    sweep.add_argument(
        "--workers", type=_positive_int, default=2, help="local workers (or local Ray CPUs)"
    )
    sweep.add_argument(
        "--ray", nargs="?", const="local", metavar="ADDRESS",
        help="run on Ray: alone, a local instance; with ADDRESS, the cluster there",
    )  # fmt: skip

    sub.add_parser("build-assets", help="regenerate the MJCF models in assets/")
    shots = sub.add_parser(
        "screenshots",
        help="the README's pictures: each scene's telling moment in headless Chromium",
    )
    shots.add_argument("--out", type=Path, default=Path("docs"), help="where the PNGs go")
    shots.add_argument(
        "--scene", action="append", choices=list(SCENES), help="one scene (repeatable; all)"
    )
    report = sub.add_parser(
        "report", help="write docs/results/*.md and the README's headline rows from the JSONs"
    )
    report.add_argument(
        "--check", action="store_true", help="write nothing; exit 1 naming each stale page"
    )
    report.add_argument("--root", type=Path, default=Path("."), help="the checkout")
    return parser


def _client_count(text: str) -> int:
    value = _positive_int(text)
    if value > 256:  # (ours) beyond a lecture hall; each client is a thread and a socket
        raise argparse.ArgumentTypeError(f"must be at most 256, got {value}")
    return value


def _seconds(text: str) -> float:
    value = float(text)
    if not 0.0 < value <= 86400.0:  # (ours) a day bounds any soak
        raise argparse.ArgumentTypeError(f"must be a number of seconds in (0, 86400], got {text}")
    return value


MAX_COUNT = 10_000_000
"""Largest count any option takes (ours: above every run here; a typo's 10^12 trials would
exhaust memory listing its jobs before the first trial)."""


def _positive_int(text: str) -> int:
    value = int(text)
    if not 1 <= value <= MAX_COUNT:
        raise argparse.ArgumentTypeError(f"must be in 1..{MAX_COUNT}, got {value}")
    return value


def _count_or_zero(text: str) -> int:
    value = int(text)
    if not 0 <= value <= MAX_COUNT:
        raise argparse.ArgumentTypeError(f"must be in 0..{MAX_COUNT}, got {value}")
    return value


def _playback_speed(text: str) -> float:
    """`record --speed`, in the range RecordingParams accepts (its one source)."""
    from app.recording.screencast import SPEED_RANGE

    low, high = SPEED_RANGE
    value = float(text)
    if not low <= value <= high:
        raise argparse.ArgumentTypeError(f"must lie in [{low:g}, {high:g}], got {text}")
    return value


def _dual_number(key: str) -> Callable[[str], float]:
    """A number checked by the dual scene's table entry ``key`` (its range and source)."""
    entry = SCENES["dual"].table.entry(key)

    def parse(text: str) -> float:
        try:
            return float(entry.check(float(text)))
        except ValueError as error:
            raise argparse.ArgumentTypeError(str(error)) from None

    return parse


def _workers(text: str) -> int:
    value = _positive_int(text)
    cores = os.cpu_count() or 1
    if value > cores:  # (ours) more processes than cores add memory, not speed
        raise argparse.ArgumentTypeError(f"must be at most the {cores} cores, got {value}")
    return value


def _seed(text: str) -> int:
    value = int(text)
    if not 0 <= value < 2**32:  # (ours) numpy takes any n >= 0; 32 bits keep seeds portable
        raise argparse.ArgumentTypeError(f"must be an integer in [0, 2^32), got {value}")
    return value


HOST_LABEL = re.compile(r"[A-Za-z0-9](?:[A-Za-z0-9-]{0,61}[A-Za-z0-9])?")
"""One label of a host name (RFC 1123: letters, digits, inner hyphens, 63 at most)."""


def _host(text: str) -> str:
    """An IP address or a host name (RFC 1123, 253 characters at most); not resolved."""
    try:
        return str(ipaddress.ip_address(text))
    except ValueError:
        pass
    labels = text.split(".")
    # RFC 3696 §2: the last label (the top-level domain) is not all digits.
    if 0 < len(text) <= 253 and all(map(HOST_LABEL.fullmatch, labels)) and not labels[-1].isdigit():
        return text
    raise argparse.ArgumentTypeError(f"must be an IP address or a host name, got {text[:80]!r}")


def _output_path(text: str) -> Path:
    """A file to write, checked before any work: named, not a directory, within Linux's
    NAME_MAX (255 bytes a name) and PATH_MAX (4096 bytes)."""
    if not text or "\0" in text:
        raise argparse.ArgumentTypeError(f"must name a file, got {text[:80]!r}")
    path = Path(text)
    if len(text.encode()) >= 4096 or any(len(part.encode()) > 255 for part in path.parts):
        raise argparse.ArgumentTypeError(f"the path is too long: {text[:80]!r}...")
    if path.is_dir():
        raise argparse.ArgumentTypeError(f"{text!r} is a directory, not a file")
    return path


def _noise(text: str) -> float:
    value = float(text)
    if not 0.0 <= value <= 0.1:
        raise argparse.ArgumentTypeError(f"noise must lie in [0, 0.1] m, got {value}")
    return value


def _uncertainty(text: str) -> float:
    value = float(text)
    if not 0.0 <= value < 0.2:
        raise argparse.ArgumentTypeError(f"η̄ must lie in [0, 0.2) m (below ρ), got {value}")
    return value


def _assess(args: argparse.Namespace) -> int:
    assessment = ASSESSMENTS[args.what]
    if args.protocol is None:  # each assessment's own default
        args.protocol = {"contact": "sensed", "catch": "thesis"}.get(args.what)
    try:
        result = assessment.run(args)
    except ValueError as error:
        print(f"compliant-ds assess {args.what}: error: {error}", file=sys.stderr)
        return 2
    print(assessment.format_table(result))
    # Where the figures came from (catch and dual write their canonical command themselves).
    result.setdefault("command", shlex.join(["compliant-ds", *args.argv]))
    _write_json(args.json, result)
    return 0


def _assess_keeping_partial(args: argparse.Namespace) -> int:
    """`_assess`; on Ctrl-C the rows finished so far go to ``--json``, marked partial."""
    from app.experiments.trial_runner import report_rows

    finished: list[dict] = []
    try:
        with report_rows(finished.append):
            return _assess(args)
    except KeyboardInterrupt:
        partial = {"partial": True, "trials_finished": len(finished), "rows": finished}
        _write_json(args.json, partial)
        where = "" if args.json is None else f"; the finished rows are in {args.json}"
        print(
            f"compliant-ds assess: interrupted after {len(finished)} trials{where}", file=sys.stderr
        )
        return 130


def _is_loopback(host: str) -> bool:
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return host == "localhost"


def _token(text: str) -> str:
    """A presenter token: '' (everyone drives) or text that is not only blanks."""
    if text and not text.strip():
        raise argparse.ArgumentTypeError("must not be only blanks ('' lets everyone drive)")
    return text


def _presenter_token(host: str, given: str | None) -> str | None:
    """The token in force: as given ('' for none); else none on loopback, random otherwise."""
    if given is not None:
        return given or None
    return None if _is_loopback(host) else secrets.token_urlsafe(8)


def _serve(args: argparse.Namespace) -> int:
    token = _presenter_token(args.host, getattr(args, "presenter_token", None))
    if token is None and not _is_loopback(args.host):
        print(
            f"compliant-ds: warning: {args.host} is reachable from other machines and every "
            "browser may drive the simulation (no presenter token)",
            file=sys.stderr,
        )
    server = DemoServer(
        scene=args.scene, host=args.host, port=args.port, seed=args.seed,
        presenter_token=token, max_clients=args.max_clients, worker=not args.in_process,
    )  # fmt: skip
    server.serve_forever()
    return 0


def _record(args: argparse.Namespace) -> int:
    from app.recording.screencast import (
        RecordingParams,
        load_script,
        record,
        record_side_by_side,
    )

    try:
        if args.compare == (args.seconds is not None):
            raise ValueError("give --seconds, or --compare (which records the runs' length)")
        if args.compare and args.script is not None:
            raise ValueError("--compare records the comparison; it takes no --script")
        seconds = 1.0 if args.seconds is None else args.seconds  # --compare: replaced
        params = RecordingParams(
            seconds, args.width, args.height, args.fps, args.shadows, args.camera,
            args.speed, args.caption,
        )  # fmt: skip
        if args.compare:
            path, stats = record_side_by_side(args.scene, params, args.out, args.seed, args.png)
        else:
            script = None if args.script is None else load_script(args.script)
            path, stats = record(args.scene, params, args.out, script, args.seed, args.png)
    except ValueError as error:
        print(f"compliant-ds record: error: {error}", file=sys.stderr)
        return 2
    print(
        f"wrote {path} ({stats.frames} frames, {params.width}x{params.height}): "
        f"{stats.fps:.0f} frames/s in all, {stats.render_fps:.0f} frames/s rendering alone"
    )
    return 0


def _write_json(path: Path | None, figures: dict) -> None:
    if path is not None:
        from app.report.provenance import code_commit

        figures = {**figures, "commit": figures.get("commit") or code_commit()}
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(figures, indent=2) + "\n")


def _bench_arguments(args: argparse.Namespace) -> dict:
    """The keyword arguments of the benchmark ``args.what`` from the command line."""
    if args.what in ("ik", "contact", "reach", "record"):
        return {"repeats": args.repeats}
    if args.what == "catch":
        return {"n_throws": args.throws, "repeats": args.repeats}
    if args.what == "load":
        from app.bench.load import LoadParams

        return {
            "params": LoadParams(args.clients, args.seconds, args.scene, in_process=args.in_process)
        }
    if args.what == "lasa":
        return {"orders": (1, 2) if args.order == "both" else (int(args.order),),
                "shapes": args.shapes}  # fmt: skip
    return {}


def _bench(args: argparse.Namespace) -> int:
    """Run ``app.bench.<name>``'s ``run_*_benchmark``; print its table (or the JSON)."""
    module = importlib.import_module(f"app.bench.{args.what.replace('-', '_')}")
    run = getattr(module, f"run_{args.what.replace('-', '_')}_benchmark")
    load_before = os.getloadavg()[0]
    figures = run(**_bench_arguments(args))
    # Where the figures came from, so that a committed JSON can be traced and rerun.
    figures.update(kernel=selected_kernel(), command=shlex.join(["compliant-ds", *args.argv]))
    figures.setdefault("load_average_1min", [round(load_before, 2), round(os.getloadavg()[0], 2)])
    formatter = getattr(module, "format_table", None)
    print(formatter(figures) if formatter is not None else json.dumps(figures, indent=2))
    if args.what == "lasa" and args.png is not None:
        module.plot_streamlines(("Angle", "CShape", "Sshape", "Snake"), args.png)
    _write_json(args.json, figures)
    return 0


def _learn(args: argparse.Namespace) -> int:
    from app.sim import learned_models as catching_model

    if args.what == "sca-boundary":
        from app.sca.learning import SCA_BOUNDARY_PATH, learn_sca_boundary

        path = args.out or SCA_BOUNDARY_PATH
        _, provenance = learn_sca_boundary(args.samples or 80_000, args.seed, path)
        print(json.dumps(provenance, indent=2))
    elif args.what == "catching-ds":
        path = args.out or catching_model.CATCHING_DS_PATH
        model, report = catching_model.learn_catching_ds(args.demos, args.seed, path)
        print(json.dumps({**report, "n_components": model.n_components}, indent=2))
    else:
        path = args.out or catching_model.WORKSPACE_PATH
        workspace = catching_model.learn_workspace(args.samples or 20_000, args.seed, path)
        print(json.dumps(dict(workspace.provenance), indent=2))
    print(f"wrote {path}")
    return 0


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    args.argv = list(sys.argv[1:] if argv is None else argv)
    if args.kernel is not None:  # workers inherit the environment
        os.environ[KERNEL_ENV] = args.kernel
    try:
        selected_kernel()
    except ValueError as error:
        print(f"compliant-ds: {error}", file=sys.stderr)
        return 2
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    if args.command == "serve":
        return _serve(args)
    if args.command == "bench":
        return _bench(args)
    if args.command == "learn":
        return _learn(args)
    if args.command == "assess":
        return _assess_keeping_partial(args)
    if args.command == "sweep":
        from app.experiments.sweep_command import sweep_command

        return sweep_command(
            args.scene, args.axes, args.trials, args.seed, args.json, args.png, args.workers,
            args.ray,
        )  # fmt: skip
    if args.command == "record":
        return _record(args)
    if args.command == "build-assets":
        from app.sim.robot_models import write_assets

        for path in write_assets():
            print(f"wrote {path}")
        return 0
    if args.command == "screenshots":
        from app.web.screenshots import take

        take(args.out, args.scene or tuple(SCENES))
        return 0
    if args.command == "report":
        from app.report.build import report_command

        return report_command(args.root, args.check)
    return 2


if __name__ == "__main__":
    sys.exit(main())
