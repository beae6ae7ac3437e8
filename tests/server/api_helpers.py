"""Helpers of the service tests: short example missions and polling until work is over."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from concurrent.futures import Executor, Future
from pathlib import Path
from typing import Any

import httpx
from fastapi.testclient import TestClient

EXAMPLES = Path(__file__).resolve().parents[2] / "missions" / "examples"


def example(stem: str, **sim: float) -> dict[str, Any]:
    """A shipped example as parsed JSON, with ``sim`` fields overridden (e.g. ``max_time_s=40``)."""
    doc: dict[str, Any] = json.loads((EXAMPLES / f"{stem}.json").read_text())
    doc["sim"] = {**doc.get("sim", {}), **sim}
    return doc


def short_target() -> dict[str, Any]:
    """The target-following example cut to 40 s of mission time (a run takes well under a second)."""
    return example("target_following", max_time_s=40.0)


def wait_until_over(client: TestClient, url: str, timeout_s: float = 120.0) -> dict[str, Any]:
    """Poll ``url`` until its status is neither queued nor running; the last body."""
    deadline = time.monotonic() + timeout_s
    while True:
        body: dict[str, Any] = client.get(url).json()
        if body["status"] not in ("queued", "running"):
            return body
        if time.monotonic() > deadline:
            raise AssertionError(f"{url} still {body['status']} after {timeout_s} s")
        time.sleep(0.05)


class IdleExecutor(Executor):
    """Takes work and never starts it: what a saturated cluster looks like to the API."""

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future[Any]:  # noqa: ARG002
        return Future()


class FailingExecutor(Executor):
    """Every piece of work fails, as a worker that hits a bug would."""

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future[Any]:  # noqa: ARG002
        future: Future[Any] = Future()
        future.set_exception(RuntimeError("the worker broke"))
        return future


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Service:
    """One ``auv-studio serve`` process in its own process group."""

    def __init__(self, data: Path, log: Path, extra_args: Sequence[str] = ()) -> None:
        self.port = _free_port()
        self.log = log.open("ab")
        self.process = subprocess.Popen(
            [sys.executable, "-m", "server", "serve", "--port", str(self.port), "--data", str(data),
             *extra_args],
            stdout=self.log,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
        self.http = httpx.Client(base_url=f"http://127.0.0.1:{self.port}", timeout=30.0)
        deadline = time.monotonic() + 90
        while True:
            try:
                if self.http.get("/api/health").status_code == 200:
                    break
            except httpx.TransportError:
                pass
            assert self.process.poll() is None, f"the service exited: see {log}"
            assert time.monotonic() < deadline, "the service did not come up in 90 s"
            time.sleep(0.1)

    def wait_until_over(self, url: str, timeout_s: float = 180.0) -> dict[str, Any]:
        deadline = time.monotonic() + timeout_s
        while True:
            body: dict[str, Any] = self.http.get(url).json()
            if body["status"] not in ("queued", "running"):
                return body
            assert time.monotonic() < deadline, f"{url} still {body['status']}"
            time.sleep(0.1)

    def group_alive(self) -> bool:
        try:
            os.killpg(self.process.pid, 0)
        except ProcessLookupError:
            return False
        return True

    def kill_group(self) -> None:
        if self.group_alive():
            os.killpg(self.process.pid, signal.SIGKILL)
        self.process.wait(timeout=30)
        self.http.close()
        self.log.close()
