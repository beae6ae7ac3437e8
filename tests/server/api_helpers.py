"""Helpers of the service tests: short example missions and polling until work is over."""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from concurrent.futures import Executor, Future
from pathlib import Path
from typing import Any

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
