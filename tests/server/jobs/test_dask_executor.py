"""The Dask executor against a real ``dask.distributed`` LocalCluster: the same sweep, the same metrics
as on the local process pool; an optimisation job and a run go through it too."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
from distributed import LocalCluster
from fastapi.testclient import TestClient

from tests.server.api_helpers import example, short_target, wait_until_over
from tests.server.conftest import Clients


@pytest.fixture(scope="module")
def cluster() -> Iterator[LocalCluster]:
    with LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None, host="127.0.0.1"
    ) as local:
        yield local


def _sweep(client: TestClient) -> dict[str, object]:
    body = {
        "kind": "sweep",
        "missions": [short_target(), example("canal_wall_following", max_time_s=60.0)],
        "planners": ["fixed_fuzzy", "apf", "los"],
        "seeds": [3, 11, 12, 40, 41, 42, 43, 44, 45, 46],
    }
    response = client.post("/api/jobs", json=body)
    assert response.status_code == 202, response.json()
    job = wait_until_over(client, f"/api/jobs/{response.json()['id']}")
    assert job["status"] == "succeeded", job["error"]
    return job


def test_a_sweep_on_dask_matches_the_local_pool(clients: Clients, cluster: LocalCluster) -> None:
    on_dask = clients.open(None, executor="dask", dask_scheduler=cluster.scheduler_address)
    assert on_dask.get("/api/health").json()["executor"] == "dask"
    dask_job = _sweep(on_dask)
    local_job = _sweep(clients.open())
    assert dask_job["result"] == local_job["result"]
    assert dask_job["progress"] == local_job["progress"]

    run_id = on_dask.post("/api/runs", json={"mission": short_target(), "seed": 5}).json()["id"]
    local_run_id = (
        clients.opened[1].post("/api/runs", json={"mission": short_target(), "seed": 5}).json()["id"]
    )
    dask_run = wait_until_over(on_dask, f"/api/runs/{run_id}")
    local_run = wait_until_over(clients.opened[1], f"/api/runs/{local_run_id}")
    assert dask_run["status"] == "succeeded" and dask_run["metrics"] == local_run["metrics"]


def test_an_optimisation_on_dask_runs_in_chunks(clients: Clients, cluster: LocalCluster) -> None:
    client = clients.open(None, chunk_s=0.05, executor="dask", dask_scheduler=cluster.scheduler_address)
    body = {
        "kind": "optimize",
        "mission": short_target(),
        "method": "pso",
        "population": 6,
        "iterations": 4,
        "episodes": 1,
        "train_time_s": 20.0,
        "seed": 5,
    }
    job_id = client.post("/api/jobs", json=body).json()["id"]
    job = wait_until_over(client, f"/api/jobs/{job_id}")
    assert job["status"] == "succeeded", job["error"]
    local = clients.open(chunk_s=10.0)
    local_job = wait_until_over(local, f"/api/jobs/{local.post('/api/jobs', json=body).json()['id']}")
    assert job["result"]["best_fitness"] == local_job["result"]["best_fitness"]
    assert job["progress"]["history"] == local_job["progress"]["history"]


def test_an_experiment_on_dask_is_the_one_on_the_local_pool(tmp_path: Path, cluster: LocalCluster) -> None:
    """``auv-studio experiment --dask-scheduler``: the same plan, the same results.json."""
    import json

    from server.cli import main
    from tests.server.experiment.test_experiment import _without_clock, _write_plan

    plan = _write_plan(tmp_path / "plan", ablations=[], optimiser={"methods": ["aco_pso"], "seeds": 1,
                                                                   "population": 4, "iterations": 1,
                                                                   "episodes": 1})
    assert main(["experiment", str(plan), "--out", str(tmp_path / "dask"), "--quiet",
                 "--dask-scheduler", cluster.scheduler_address]) == 0
    assert main(["experiment", str(plan), "--out", str(tmp_path / "local"), "--quiet", "--workers", "2"]) == 0
    on_dask, local = (json.loads((tmp_path / side / "results.json").read_text())
                      for side in ("dask", "local"))
    assert _without_clock(on_dask) == _without_clock(local)
