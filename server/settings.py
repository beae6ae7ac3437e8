"""The service's settings: where data lives, which executor runs the work, and the limits.

Embedded defaults: a SQLite file in the data folder, the local process pool, loopback only, no token,
no CORS. ``Settings.from_env`` reads ``AUV_STUDIO_TOKEN`` (and ``AUV_STUDIO_DATA``) so a secret never
has to appear on a command line.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

__all__ = ["Settings", "ExecutorKind", "default_data_dir"]

ExecutorKind = Literal["local", "dask"]


def default_data_dir() -> Path:
    """``$AUV_STUDIO_DATA``, else ``$XDG_DATA_HOME/auv-studio`` (``~/.local/share/auv-studio``)."""
    if os.environ.get("AUV_STUDIO_DATA"):
        return Path(os.environ["AUV_STUDIO_DATA"])
    base = os.environ.get("XDG_DATA_HOME") or str(Path.home() / ".local" / "share")
    return Path(base) / "auv-studio"


@dataclass(frozen=True)
class Settings:
    """How one studio service runs.

    Attributes:
        data_dir: folder of the SQLite store (``studio.sqlite3``), created if missing.
        host, port: where ``auv-studio serve`` listens (loopback by default).
        executor: ``local`` (a process pool on this machine) or ``dask`` (a dask.distributed cluster).
        dask_scheduler: the scheduler address for ``executor="dask"`` (e.g. ``tcp://10.0.0.5:8786``).
        workers: local worker processes (each niced by ``worker_nice``), and the number of work items
            (runs, job chunks) kept in flight on any executor.
        token: when set, every write (POST/PUT/DELETE) needs ``Authorization: Bearer <token>``.
        cors_origins: origins allowed by CORS; none by default (no CORS headers at all).
        max_body_bytes: request bodies above this get 413.
        max_active: queued + running runs and jobs above this get 429.
        max_missions, max_rules: stored documents above this get 409.
        max_runs, max_jobs: stored runs (jobs) above this: a new one gets 409 (delete finished ones,
            or let ``retention_days`` do it).
        retention_days: finished runs and jobs older than this are deleted (at start and hourly);
            None keeps them all.
        chunk_s: seconds of work per job chunk (checkpoint, progress and cancel granularity).
        live_view: run the 3-D live view (a viser server on a free loopback port).
        allowed_hosts: host names the service answers to besides the loopback names and ``host``
            (``serve --allowed-host``; a request for any other ``Host`` gets 400).
        tiles_dir: an offline basemap for the chart, XYZ tiles as ``DIR/{z}/{x}/{y}.png`` (Web Mercator,
            as OpenStreetMap tile servers and tile downloaders lay them out), served at ``/tiles``.
    """

    data_dir: Path = field(default_factory=default_data_dir)
    host: str = "127.0.0.1"
    port: int = 8000
    executor: ExecutorKind = "local"
    dask_scheduler: str | None = None
    workers: int = 2
    worker_nice: int = 19
    token: str | None = None
    cors_origins: tuple[str, ...] = ()
    max_body_bytes: int = 4 * 1024 * 1024
    max_active: int = 32
    max_missions: int = 10_000
    max_rules: int = 10_000
    max_runs: int = 10_000
    max_jobs: int = 2_000
    retention_days: float | None = None
    chunk_s: float = 1.0
    live_view: bool = True
    tiles_dir: Path | None = None
    allowed_hosts: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.retention_days is not None and not 0.0 < self.retention_days <= 100_000.0:
            raise ValueError("--retention-days must be more than 0 and at most 100000")
        if not 1 <= self.workers <= 64:
            raise ValueError("workers must be in 1 .. 64")
        if self.executor == "dask" and not self.dask_scheduler:
            raise ValueError("the dask executor needs a scheduler address (--dask-scheduler)")
        if self.token is not None and len(self.token) < 8:
            raise ValueError("AUV_STUDIO_TOKEN must be at least 8 characters")
        if not 0.05 <= self.chunk_s <= 60.0:
            raise ValueError("chunk_s must be in 0.05 .. 60 s")
        if self.tiles_dir is not None and not self.tiles_dir.is_dir():
            raise ValueError(f"--tiles: {self.tiles_dir} is not a folder of z/x/y.png tiles")

    @property
    def database_path(self) -> Path:
        return self.data_dir / "studio.sqlite3"

    @classmethod
    def from_env(cls, **overrides: object) -> Settings:
        """Settings with the token from ``AUV_STUDIO_TOKEN`` (empty means none) and ``overrides``."""
        token = os.environ.get("AUV_STUDIO_TOKEN") or None
        values: dict[str, object] = {"token": token}
        values.update({k: v for k, v in overrides.items() if v is not None})
        return cls(**values)  # type: ignore[arg-type]
