"""The job runner: takes queued runs and jobs from the store and drives them on the executor.

One asyncio task in the service's event loop. It keeps at most ``settings.workers`` work items in
flight; each item is driven by its own task that submits work to the executor and records every
outcome in the store:

- a run is one ``fly_run`` call;
- an optimisation is a chain of ``optimise_chunk`` calls of about ``settings.chunk_s`` seconds each;
  after every chunk its progress and checkpoint are committed together, so a crash loses at most
  the chunk in hand and ``resume`` goes on from the last checkpoint;
- a sweep is a set of ``fly_sweep_batch`` calls (mission x planner x batch of seeds), up to
  ``settings.workers`` at once; finished batches are the checkpoint;
- an experiment is its optimisations (in chunks) and evaluation batches, up to ``settings.workers``
  at once (``server.experiment.driver``), checkpointed after each.

Cancelling (DELETE) marks the item over in the store at once and cancels its driver: work not yet
started is withdrawn from the executor; a run a local worker is flying sees its cancel mark (a file
under ``data_dir/cancelled``) within a fraction of a second and stops, freeing the worker; an
optimisation chunk or sweep batch already running finishes in its worker and its result is dropped.
Statuses: ``queued -> running -> succeeded | failed | cancelled``; a service that stops or dies while
an item runs leaves it ``interrupted`` (jobs resume, runs can be submitted again).
"""

from __future__ import annotations

import asyncio
import json
import logging
import shutil
import time
from collections.abc import Callable
from concurrent.futures import Executor
from concurrent.futures.process import BrokenProcessPool
from datetime import UTC, datetime, timedelta
from functools import partial
from pathlib import Path
from typing import Any

from missions.errors import MissionError
from planner.errors import PlannerError
from server.analysis.comparison import headline_metrics, summarise_planners
from server.experiment.driver import drive_experiment, experiment_progress
from server.experiment.report import report_markdown
from server.experiment.results import experiment_results
from server.experiment.reuse import code_fingerprint
from server.jobs.executors import CoreShare, close_executor
from server.jobs.tasks import fly_run, fly_sweep_batch, optimise_chunk
from server.settings import Settings
from server.store import Store

__all__ = ["JobRunner", "describe_failure", "sweep_progress"]

log = logging.getLogger("auv_studio.jobs")
PURGE_EVERY_S = 3600.0  # how often the retention setting is applied (and once at start)


def describe_failure(exc: BaseException) -> str:
    """A user-facing one-line reason (never a traceback)."""
    if isinstance(exc, MissionError | PlannerError):
        return str(exc)[:2000]
    if isinstance(exc, BrokenProcessPool):
        return "a worker process died (out of memory or killed); submit the work again"
    return f"{type(exc).__name__}: {exc}"[:2000]


def sweep_progress(request: dict[str, Any], done: dict[str, list[dict[str, Any]]]) -> dict[str, Any]:
    total = sum(len(batch["seeds"]) for batch in request["batches"])
    finished = sum(len(metrics) for metrics in done.values())
    return {
        "evaluations_done": finished,
        "evaluations_total": total,
        "iteration": None,
        "iterations": None,
        "best_fitness": None,
        "history": [],
    }


def _batch_key(batch: dict[str, Any]) -> str:
    return f"{batch['mission']}:{batch['planner']}:{batch['seeds'][0]}"


def _sweep_result(request: dict[str, Any], done: dict[str, list[dict[str, Any]]]) -> dict[str, Any]:
    missions = []
    for index, entry in enumerate(request["missions"]):
        runs: dict[str, list[dict[str, Any]]] = {}
        for planner in request["planners"]:
            runs[planner] = [
                m
                for batch in request["batches"]
                if batch["mission"] == index and batch["planner"] == planner
                for m in done[_batch_key(batch)]
            ]
        summaries = summarise_planners(runs, entry["task_kind"])
        missions.append(
            {
                "mission_id": entry["mission_id"],
                "mission_name": entry["mission_name"],
                "columns": list(headline_metrics(entry["task_kind"])),  # what a table of it shows
                "planners": [
                    {
                        "planner": s.planner,
                        "median": s.median,
                        "iqr": s.iqr,
                        "p_value_vs_fixed": s.p_value_vs_fixed,
                        "speed_ratio_vs_fixed": s.speed_ratio_vs_fixed,
                        "speed_mismatch": s.speed_mismatch,
                        "per_seed": s.per_seed,
                        # seed k of per_seed; its run: made when first asked for (POST /api/jobs/{id}/runs)
                        "runs": [{"seed": seed, "run_id": None} for seed in request["seeds"]],
                    }
                    for s in summaries
                ],
            }
        )
    return {"seeds": request["seeds"], "missions": missions}


class JobRunner:
    """Drives queued work on an executor (see the module docstring)."""

    def __init__(
        self,
        store: Store,
        settings: Settings,
        executor_factory: Callable[[], Executor],
        executor: Executor | None = None,
    ) -> None:
        self.store = store
        self.settings = settings
        self._factory = executor_factory
        self._owns_executor = executor is None
        self.executor: Executor | None = executor
        self._cores = CoreShare(settings)  # the tasks running at once share the machine's cores
        self._drivers: dict[str, asyncio.Task[None]] = {}
        self._wake = asyncio.Event()
        self._loop_task: asyncio.Task[None] | None = None
        self._loop: asyncio.AbstractEventLoop | None = None

    async def start(self) -> None:
        self._loop = asyncio.get_running_loop()
        shutil.rmtree(self.settings.data_dir / "cancelled", ignore_errors=True)  # marks of a past service
        if self.executor is None:
            self.executor = await asyncio.to_thread(self._factory)
        self._loop_task = asyncio.create_task(self._take_work(), name="auv-studio-runner")

    async def stop(self) -> None:
        """Stop driving; whatever was running is left ``interrupted`` for a later resume."""
        tasks = [t for t in (self._loop_task, *self._drivers.values()) if t is not None]
        for task in tasks:
            task.cancel()
        await asyncio.gather(*tasks, return_exceptions=True)
        self.store.mark_interrupted()
        if self._owns_executor and self.executor is not None:
            close_executor(self.executor)

    def notify(self) -> None:
        """New work was queued (or a slot freed): look now rather than at the next poll.

        Safe to call from any thread (the app's handlers may run outside the runner's loop)."""
        self._call_in_loop(self._wake.set)

    def cancel_mark(self, item_id: str) -> Path:
        """The file whose appearance tells a local worker flying ``item_id`` to stop (F7: a cancelled
        run used to keep its worker to the end)."""
        return self.settings.data_dir / "cancelled" / item_id

    def cancel(self, item_id: str) -> None:
        """Stop driving ``item_id`` (its status was already set in the store); any thread. A run a
        worker is flying stops there within a fraction of a second (its cancel mark)."""
        if item_id in self._drivers:
            mark = self.cancel_mark(item_id)
            try:
                mark.parent.mkdir(parents=True, exist_ok=True)
                mark.touch()
            except OSError:  # a read-only data folder: the worker finishes the run, which is dropped
                log.warning("could not mark %s cancelled for its worker", item_id)

        def cancel_driver() -> None:
            task = self._drivers.get(item_id)
            if task is not None:
                task.cancel()

        self._call_in_loop(cancel_driver)

    def _call_in_loop(self, fn: Callable[[], None]) -> None:
        loop = self._loop
        if loop is None or loop.is_closed():
            return
        try:
            running = asyncio.get_running_loop()
        except RuntimeError:
            running = None
        if running is loop:
            fn()
        else:
            loop.call_soon_threadsafe(fn)

    @property
    def in_flight(self) -> int:
        return len(self._drivers)

    def purge_expired(self) -> tuple[int, int]:
        """Delete the finished runs and jobs older than ``settings.retention_days`` (none when it is
        None): ``(runs, jobs)`` deleted."""
        days = self.settings.retention_days
        if days is None:
            return 0, 0
        cutoff = (datetime.now(UTC) - timedelta(days=days)).strftime("%Y-%m-%dT%H:%M:%S.%f")[:-3] + "Z"
        purged = self.store.purge_finished(cutoff)
        if any(purged):
            log.info("retention (%g days): deleted %d finished runs and %d jobs", days, *purged)
        return purged

    async def _take_work(self) -> None:
        next_purge = 0.0
        while True:
            if time.monotonic() >= next_purge:
                next_purge = time.monotonic() + PURGE_EVERY_S
                try:
                    await asyncio.to_thread(self.purge_expired)
                except Exception:  # the store busy: the next round tries again
                    log.exception("could not apply the retention setting")
            try:
                self._start_queued()
            except Exception:  # e.g. the database locked for longer than its timeout: try again soon
                log.exception("could not take queued work; retrying")
            try:
                await asyncio.wait_for(self._wake.wait(), timeout=0.5)
            except TimeoutError:
                pass
            self._wake.clear()

    def _start_queued(self) -> None:
        free = self.settings.workers - len(self._drivers)
        if free <= 0:
            return
        for table, item_id in self.store.queued(free + len(self._drivers)):
            if item_id in self._drivers or len(self._drivers) >= self.settings.workers:
                continue
            drive = self._drive_run if table == "runs" else self._drive_job
            task = asyncio.create_task(drive(item_id), name=f"auv-studio-{item_id}")
            self._drivers[item_id] = task
            task.add_done_callback(partial(self._finished, item_id))

    def _finished(self, item_id: str, _: object = None) -> None:
        self._drivers.pop(item_id, None)
        self._wake.set()

    async def _submit(
        self, fn: Callable[..., Any], *args: Any, when_done: Callable[[], None] | None = None
    ) -> Any:
        """``fn(*args)`` on the executor; ``when_done`` runs once the executor is done with it (also
        after this await was cancelled: the worker may still be flying it)."""
        executor = self.executor
        assert executor is not None
        try:
            future = self._cores.submit(executor, fn, *args)
        except BrokenProcessPool:
            self._replace_executor(executor)
            assert self.executor is not None
            executor = self.executor
            future = self._cores.submit(executor, fn, *args)
        if when_done is not None:
            future.add_done_callback(lambda _: when_done())
        try:
            return await asyncio.wrap_future(future)
        except BrokenProcessPool:
            self._replace_executor(executor)
            raise

    def _replace_executor(self, broken: Executor) -> None:
        """A local worker died: the pool is unusable, so make a new one for the work that follows
        (once: every piece of work in flight on the broken pool reports it)."""
        if not self._owns_executor or self.executor is not broken:
            return
        log.error("a worker process died; starting a new process pool")
        old, self.executor = self.executor, self._factory()
        if old is not None:
            close_executor(old)

    async def _drive_run(self, run_id: str) -> None:
        if not self.store.start_run(run_id):
            return
        work = self.store.run_work(run_id)
        assert work is not None
        mark = self.cancel_mark(run_id)
        try:
            out = await self._submit(
                fly_run, work["mission"], work["planner"], work["seed"], work["rules"], str(mark),
                when_done=partial(mark.unlink, missing_ok=True),
            )
        except asyncio.CancelledError:
            raise
        except BrokenProcessPool:  # a worker died under it (kill -9, out of memory): not the run's fault
            log.error("run %s lost its worker: interrupted", run_id)
            self.store.interrupt("runs", run_id)
            return
        except Exception as exc:
            log.exception("run %s failed", run_id)
            self.store.finish_run(run_id, "failed", error=describe_failure(exc))
            return
        if out.get("cancelled"):
            return  # its status says so already
        self.store.finish_run(
            run_id,
            "succeeded",
            metrics=out["metrics"],
            summary=out["summary"],
            trajectory=out["trajectory"],
            replay=out["replay"],
        )

    async def _drive_job(self, job_id: str) -> None:
        if not self.store.start_job(job_id):
            return
        work = self.store.job_work(job_id)
        assert work is not None
        try:
            if work["kind"] == "optimize":
                await self._drive_optimisation(job_id, work["request"], work["checkpoint"])
            elif work["kind"] == "experiment":
                await self._drive_experiment(job_id, work["request"], work["checkpoint"])
            else:
                await self._drive_sweep(job_id, work["request"], work["checkpoint"])
        except asyncio.CancelledError:
            raise
        except BrokenProcessPool:  # a worker died under it: resumable from its last checkpoint
            log.error("job %s lost its worker: interrupted (POST /api/jobs/%s/resume)", job_id, job_id)
            self.store.interrupt("jobs", job_id)
        except Exception as exc:
            log.exception("job %s failed", job_id)
            self.store.finish_job(job_id, "failed", error=describe_failure(exc))

    async def _drive_optimisation(
        self, job_id: str, request: dict[str, Any], checkpoint: bytes | None
    ) -> None:
        while True:
            out = await self._submit(
                optimise_chunk, request["mission"], request, checkpoint, self.settings.chunk_s
            )
            checkpoint = out["checkpoint"]
            if out["done"]:
                self.store.finish_job(
                    job_id,
                    "succeeded",
                    progress=out["progress"],
                    result=out["result"],
                    rules_document=out["rules_document"],
                )
                return
            if not self.store.save_checkpoint(job_id, out["progress"], checkpoint):
                return  # cancelled meanwhile

    async def _drive_sweep(self, job_id: str, request: dict[str, Any], checkpoint: bytes | None) -> None:
        done: dict[str, list[dict[str, Any]]] = {} if checkpoint is None else json.loads(checkpoint)
        pending = [b for b in request["batches"] if _batch_key(b) not in done]
        in_flight: dict[asyncio.Task[Any], dict[str, Any]] = {}
        try:
            while pending or in_flight:
                while pending and len(in_flight) < self.settings.workers:
                    batch = pending.pop(0)
                    entry = request["missions"][batch["mission"]]
                    rules = entry["rules"].get(batch["planner"])
                    task = asyncio.create_task(
                        self._submit(
                            fly_sweep_batch, entry["mission"], batch["planner"], batch["seeds"], rules
                        )
                    )
                    in_flight[task] = batch
                finished, _ = await asyncio.wait(in_flight, return_when=asyncio.FIRST_COMPLETED)
                for task in finished:
                    batch = in_flight.pop(task)
                    done[_batch_key(batch)] = task.result()
                blob = json.dumps(done, allow_nan=False).encode()
                if pending or in_flight:
                    if not self.store.save_checkpoint(job_id, sweep_progress(request, done), blob):
                        return  # cancelled meanwhile
        finally:
            for task in in_flight:
                task.cancel()
        self.store.finish_job(
            job_id, "succeeded", progress=sweep_progress(request, done), result=_sweep_result(request, done)
        )

    async def _drive_experiment(self, job_id: str, request: dict[str, Any], checkpoint: bytes | None) -> None:
        """An experiment (``server.experiment.driver``): its checkpoint after every piece of work."""

        def save(progress: dict[str, Any], blob: bytes) -> bool:
            return self.store.save_checkpoint(job_id, progress, blob)

        # the code's fingerprint in the checkpoint: a later job can take this one's pieces ("reuse")
        code = await asyncio.to_thread(code_fingerprint)
        state = await drive_experiment(request, self._submit, save, workers=self.settings.workers,
                                       checkpoint=checkpoint, chunk_s=self.settings.chunk_s, code=code)
        if state is None:
            return  # cancelled meanwhile
        results = experiment_results(request, state)
        results["report_md"] = report_markdown(results)
        progress = experiment_progress(request, state)
        self.store.finish_job(job_id, "succeeded", progress=progress, result=results)
