"""Fixtures for the service tests: an app on a fresh data folder, a real process pool, short missions."""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable, Iterator
from concurrent.futures import Executor, ProcessPoolExecutor
from pathlib import Path
from typing import Any, Literal

import pytest
from fastapi.testclient import TestClient

from server.api.app import create_app
from server.jobs.tasks import prepare_worker
from server.settings import Settings


@pytest.fixture(scope="session")
def pool() -> Iterator[Executor]:
    """One real process pool (forkserver, as the service makes it) shared by the API tests."""
    executor = ProcessPoolExecutor(
        max_workers=2,
        mp_context=multiprocessing.get_context("forkserver"),
        initializer=prepare_worker,
        initargs=(0, os.getpid()),
    )
    yield executor
    executor.shutdown(wait=True, cancel_futures=True)


class Clients:
    """Opens started apps on one data folder (a restart is ``close`` then ``open`` again)."""

    def __init__(self, data_dir: Path, pool: Executor) -> None:
        self.data_dir = data_dir
        self.pool = pool
        self.opened: list[TestClient] = []

    def open(self, inject: Executor | None | Literal["pool"] = "pool", **overrides: Any) -> TestClient:
        """A started app; ``inject`` is the executor it uses (None: the one its settings make)."""
        settings = Settings(**{"data_dir": self.data_dir, "chunk_s": 0.2, "allowed_hosts": ("testserver",),
                               **overrides})
        client = TestClient(create_app(settings, executor=self.pool if inject == "pool" else inject))
        client.__enter__()
        self.opened.append(client)
        return client

    def close(self, client: TestClient) -> None:
        """Stop the app as a shutdown would (running work is left interrupted)."""
        self.opened.remove(client)
        client.__exit__(None, None, None)


@pytest.fixture
def clients(tmp_path: Path, pool: Executor) -> Iterator[Clients]:
    made = Clients(tmp_path / "data", pool)
    yield made
    for client in reversed(made.opened):
        client.__exit__(None, None, None)


@pytest.fixture
def make_client(clients: Clients) -> Callable[..., TestClient]:
    """``make_client(inject="pool", **settings)``: a started app on this test's data folder."""
    return clients.open


@pytest.fixture
def client(clients: Clients) -> TestClient:
    return clients.open()
