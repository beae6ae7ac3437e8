"""Work flown at once on a local pool shares the machine's cores: each task's kernels get
``cores // tasks`` of numba's threads, and the flight is the same on any number of them."""

from __future__ import annotations

import os
import time
from concurrent.futures import Executor, ThreadPoolExecutor
from pathlib import Path

import numpy as np

from server.jobs.executors import CoreShare
from server.settings import Settings

ROOT = Path(__file__).resolve().parents[3]


def _threads_after(pause_s: float) -> int:
    """How many threads numba's kernels may use in this worker, after a pause."""
    import numba

    time.sleep(pause_s)
    return int(numba.get_num_threads())


def _canal_batch_digest() -> str:
    """A digest of the canal example's history for a batch of four seeds."""
    import hashlib

    from missions import load_mission
    from missions.compile import compile_mission
    from planner.simulator import simulate

    scenario = compile_mission(load_mission(ROOT / "missions" / "examples" / "canal_wall_following.json"))
    result = simulate(scenario, rngs=[np.random.default_rng(s) for s in range(4)], record_pings=False)
    return hashlib.sha256(np.ascontiguousarray(result.history).tobytes()).hexdigest()


def test_tasks_running_at_once_split_the_cores_between_them(pool: Executor) -> None:
    import numba

    cores = len(os.sched_getaffinity(0))
    share = CoreShare(Settings(workers=2))
    busy = share.submit(pool, time.sleep, 1.0)  # a worker taken
    beside = share.submit(pool, numba.get_num_threads)  # the other: half of the cores
    assert beside.result() == max(1, cores // 2)
    busy.result()
    time.sleep(0.1)  # the done callbacks have run
    assert share.running == 0
    assert share.submit(pool, numba.get_num_threads).result() == cores  # alone: every core


def test_a_flight_is_the_same_on_one_thread_or_all() -> None:
    share = CoreShare(Settings(workers=2))
    with ThreadPoolExecutor(max_workers=2) as threads:
        blocker = share.submit(threads, time.sleep, 2.0)
        on_one = share.submit(threads, _canal_batch_digest)  # beside the blocker: one thread if 2 cores
        alone = _canal_batch_digest()
        assert on_one.result() == alone
        blocker.result()


def test_work_for_a_dask_cluster_goes_as_it_is() -> None:
    share = CoreShare(Settings(executor="dask", dask_scheduler="tcp://127.0.0.1:1", workers=2))
    with ThreadPoolExecutor(max_workers=1) as threads:
        assert share.submit(threads, _threads_after, 0.0).result() == _threads_after(0.0)
    assert share.running == 0
