"""Where the work runs: one ``concurrent.futures.Executor`` seam, two implementations.

- ``local`` (default): a process pool on this machine (``forkserver`` start method: no inherited
  locks or threads from the service), workers niced and watching their parent.
- ``dask``: the executor of a ``dask.distributed`` client connected to an existing scheduler, the
  path for users who outgrow one machine. Dask is an optional extra (``pip install
  'auv-mission-studio[dask]'``); every task is submitted impure, so a repeated request is recomputed
  rather than served from the cluster's memory.
"""

from __future__ import annotations

import multiprocessing
import os
import threading
from collections.abc import Callable
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from typing import Any

from server.jobs.tasks import prepare_worker, with_threads
from server.settings import Settings

__all__ = ["make_executor", "ExecutorError", "close_executor", "CoreShare"]


class CoreShare:
    """Submits work to a local pool with this machine's cores shared between the tasks it runs at
    once: each task's kernels get ``cores // tasks`` threads (at least one), so that two workers do
    not each run a thread per core (see ``server.jobs.tasks.with_threads``). Work for a Dask cluster
    goes as it is: its workers' cores are their own."""

    def __init__(self, settings: Settings) -> None:
        self.local = settings.executor == "local"
        self.workers = settings.workers
        self.cores = len(os.sched_getaffinity(0))
        self.running = 0
        self._lock = threading.Lock()

    def submit(self, executor: Executor, fn: Callable[..., Any], *args: Any) -> Future[Any]:
        if not self.local:
            return executor.submit(fn, *args)
        with self._lock:
            self.running += 1
            threads = max(1, self.cores // min(self.running, self.workers))
        try:
            future = executor.submit(with_threads, threads, fn, *args)
        except BaseException:
            self._done()
            raise
        future.add_done_callback(self._done)
        return future

    def _done(self, _: object = None) -> None:
        with self._lock:
            self.running -= 1


class ExecutorError(RuntimeError):
    """The configured executor cannot be made (missing extra, unreachable scheduler)."""


def make_executor(settings: Settings) -> Executor:
    """The executor ``settings`` asks for (blocking: connecting to Dask may take a few seconds)."""
    if settings.executor == "local":
        context = multiprocessing.get_context("forkserver")
        return ProcessPoolExecutor(
            max_workers=settings.workers,
            mp_context=context,
            initializer=prepare_worker,
            initargs=(settings.worker_nice, os.getpid()),
        )
    try:
        from distributed import Client
    except ImportError:
        raise ExecutorError(
            "the dask executor needs dask.distributed: pip install 'auv-mission-studio[dask]'"
        ) from None
    try:
        client = Client(settings.dask_scheduler, timeout=10, set_as_default=False)
    except (OSError, TimeoutError) as exc:
        raise ExecutorError(f"cannot reach the Dask scheduler {settings.dask_scheduler}: {exc}") from None
    executor: Any = client.get_executor(pure=False)
    executor.auv_studio_client = client  # closed with the executor
    return executor  # type: ignore[no-any-return]


def close_executor(executor: Executor) -> None:
    """Stop taking work; drop what has not started (running work is abandoned, not awaited)."""
    client = getattr(executor, "auv_studio_client", None)
    if client is None:
        executor.shutdown(wait=False, cancel_futures=True)
        return
    executor.shutdown(wait=False)  # the Dask executor cancels whatever it holds
    client.close()
