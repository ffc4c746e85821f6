"""The `compliant-ds` command line."""

from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path

from app.scenes import SCENES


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
    sub = parser.add_subparsers(dest="command", required=True)

    serve = sub.add_parser("serve", help="start the browser demo (viser server)")
    serve.add_argument("--scene", type=_scene, default="reach", help=f"one of {sorted(SCENES)}")
    serve.add_argument("--host", default="127.0.0.1")
    serve.add_argument("--port", type=_port, default=8080)
    serve.add_argument("--seed", type=int, default=0)

    bench = sub.add_parser("bench", help="speed benchmarks")
    bench.add_argument("what", choices=["ik"])
    bench.add_argument("--json", type=Path, help="write the figures to this JSON file")
    bench.add_argument("--repeats", type=int, default=5)

    sub.add_parser("build-assets", help="regenerate the MJCF models in assets/")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    if args.command == "serve":
        from app.server import DemoServer

        DemoServer(scene=args.scene, host=args.host, port=args.port, seed=args.seed).serve_forever()
        return 0
    if args.command == "bench":
        from benchmarks.ik import run_ik_benchmark

        figures = run_ik_benchmark(repeats=args.repeats)
        print(json.dumps(figures, indent=2))
        if args.json is not None:
            args.json.parent.mkdir(parents=True, exist_ok=True)
            args.json.write_text(json.dumps(figures, indent=2) + "\n")
        return 0
    if args.command == "build-assets":
        from app.robot_models import write_assets

        for path in write_assets():
            print(f"wrote {path}")
        return 0
    return 2


if __name__ == "__main__":
    sys.exit(main())
