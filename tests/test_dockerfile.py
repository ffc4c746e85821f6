"""The Dockerfile's command line and healthcheck work outside Docker (no engine here)."""

from __future__ import annotations

import json
import re
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_dockerfile_basics() -> None:
    text = (ROOT / "Dockerfile").read_text()
    assert text.startswith("#") and "FROM python:3.11-slim" in text
    for needed in ("libosmesa6", "USER app", "EXPOSE 8080", "HEALTHCHECK", "pip install"):
        assert needed in text, needed


def test_the_image_command_serves_and_passes_its_healthcheck() -> None:
    text = (ROOT / "Dockerfile").read_text()
    command = json.loads(re.search(r"^CMD (\[.*\])$", text, re.MULTILINE).group(1))
    assert command[:4] == ["compliant-ds", "serve", "--host", "0.0.0.0"]
    port = _free_port()
    command = [str(Path(sys.executable).parent / command[0]), *command[1:]]
    command[command.index("--port") + 1] = str(port)
    health = re.search(r'CMD python -c "(.*)"', text).group(1).replace("8080", str(port))
    server = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            try:
                urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=2)
                break
            except OSError:
                assert server.poll() is None, server.stdout.read().decode()
                time.sleep(0.5)
        check = subprocess.run([sys.executable, "-c", health], timeout=30)
        assert check.returncode == 0
    finally:
        server.terminate()
        server.wait(timeout=10)
