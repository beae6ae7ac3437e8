"""A studio served for a benchmark: ``auv-studio serve`` as a subprocess on a free loopback port with a
temporary data folder, and a tiny JSON client for it (standard library only, so the load the
benchmarks generate is theirs, not a client library's)."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

CANAL = Path(__file__).resolve().parents[1] / "missions" / "examples" / "canal_wall_following.json"


@dataclass(frozen=True)
class ServedStudio:
    port: int
    pid: int

    def api(self, method: str, path: str, body: object = None) -> dict:
        """``method path`` with a JSON body (bytes are sent as they are); the parsed JSON answer."""
        data = None if body is None else (body if isinstance(body, bytes) else json.dumps(body).encode())
        req = urllib.request.Request(
            f"http://127.0.0.1:{self.port}{path}",
            data=data,
            method=method,
            headers={"content-type": "application/json"},
        )
        with urllib.request.urlopen(req, timeout=60) as response:
            return json.loads(response.read())


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@contextmanager
def served_studio() -> Iterator[ServedStudio]:
    """A started studio (one uvicorn worker, local executor); killed with its workers on exit."""
    port = _free_port()
    data = tempfile.mkdtemp(prefix="auv-studio-bench-")
    server = subprocess.Popen(
        [sys.executable, "-m", "server", "serve", "--port", str(port), "--data", data],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    studio = ServedStudio(port, server.pid)
    try:
        deadline = time.monotonic() + 60
        while True:
            try:
                studio.api("GET", "/api/health")
                break
            except OSError:
                if time.monotonic() > deadline:
                    raise SystemExit("the service did not start") from None
                time.sleep(0.1)
        yield studio
    finally:
        os.killpg(server.pid, signal.SIGKILL)
        server.wait()
