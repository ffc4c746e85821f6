"""`bench load` end to end: a real server, real websocket clients, a few of them driving."""

from __future__ import annotations

import json
import math

import msgspec
import pytest
import zstandard

from app.bench import viser_protocol
from app.bench.load import SAMPLE_PERIOD, _slope_per_minute
from app.cli import main

KEYS = (
    "clients",
    "rtf_min",
    "rtf_p5",
    "rtf_median",
    "update_interval_ms_p99",
    "rss_growth_mb",
    "errors",
)


def test_bench_load_with_four_clients_reports_finite_figures_and_no_error(tmp_path) -> None:
    out = tmp_path / "load.json"
    argv = ["bench", "load", "--clients", "4", "--seconds", "20", "--json", str(out)]
    assert main(argv) == 0
    figures = json.loads(out.read_text())
    assert all(math.isfinite(figures[key]) for key in KEYS)
    assert figures["clients"] == 4 and figures["drivers"] == 3
    assert figures["errors"] == 0, figures["error_messages"]
    # Every client kept receiving scene updates (30 Hz nominal; more than 1 Hz each even on a
    # machine whose cores are taken by other work, where a frozen server sends none).
    assert figures["updates_received"] > 4 * 1 * 20
    # At most one real-time-factor sample per window; a loaded machine's sleeps overrun, so
    # fewer windows fit in the run, but never none.
    assert 1 <= figures["rtf_samples"] <= 20 / SAMPLE_PERIOD + 1


def test_the_rss_trend_is_the_least_squares_slope_per_minute() -> None:
    # 12 MB/min with a replay's 21 MB in the last sample: the trend, not the end value.
    timeline = [[30.0 * i, 250.0 + 6.0 * i, 1.0] for i in range(10)]
    assert _slope_per_minute(timeline) == pytest.approx(12.0)
    timeline[-1][1] += 21.0
    assert _slope_per_minute(timeline) == pytest.approx(12.0 + 21.0 * 4.5 / 82.5 * 2.0)
    assert _slope_per_minute(timeline[:2]) is None


def _frame(messages: list[dict]) -> bytes:
    """A server->client frame in viser's wire format (two sizes, zstd of msgpack)."""
    inner = msgspec.msgpack.encode({"messages": messages})
    packed = zstandard.ZstdCompressor().compress(inner)
    return len(inner).to_bytes(8, "little") + len(packed).to_bytes(8, "little") + packed


def test_the_clients_decode_each_distinct_frame_once_between_them(monkeypatch) -> None:
    decoded: list[bytes] = []
    real = viser_protocol.decode_window

    def counting(frame: bytes) -> list[dict]:
        decoded.append(frame)
        return real(frame)

    monkeypatch.setattr(viser_protocol, "decode_window", counting)
    decode = viser_protocol.SharedDecoder()
    frames = [_frame([{"type": "Window", "index": i}]) for i in range(decode.FRAMES + 1)]
    # Every client receives its own bytes object of the same frame.
    assert decode(bytes(frames[0])) == decode(bytes(frames[0])) == [{"type": "Window", "index": 0}]
    assert len(decoded) == 1
    for frame in frames[1:]:
        decode(frame)
    assert len(decoded) == len(frames)
    decode(frames[0])  # the oldest was let go: decoded again
    assert len(decoded) == len(frames) + 1
