"""``/api/runs``: a run flies on the process pool and gets the metrics a headless run gets, bit for bit."""

from __future__ import annotations

import csv
import io
import math
import sqlite3
import time
from collections.abc import Callable
from typing import Any

import numpy as np
from fastapi.testclient import TestClient

from missions.bundled_rules import bundled_rules
from missions.compile import compile_mission
from missions.schema import load_mission
from missions.trajectory_export import TRAJECTORY_COLUMNS, trajectory_table
from planner.run_metrics import compute_metrics
from planner.simulator import simulate
from tests.server.api_helpers import FailingExecutor, IdleExecutor, example, short_target, wait_until_over


def _headless(
    doc: dict[str, Any], seed: int, planner: str | None = None
) -> tuple[dict[str, Any], np.ndarray]:
    scenario = compile_mission(load_mission(doc), planner_kind=planner, seed=seed)
    result = simulate(scenario, rngs=[np.random.default_rng(seed)], record_pings=False)
    return compute_metrics(result, 0), trajectory_table(result, 0)


def test_a_run_gets_the_headless_metrics_and_trajectory(client: TestClient) -> None:
    doc = short_target()
    mission_id = client.post("/api/missions", json=doc).json()["id"]
    submitted = client.post("/api/runs", json={"mission_id": mission_id, "seed": 3})
    assert submitted.status_code == 202
    run_id = submitted.json()["id"]
    assert submitted.headers["location"] == f"/api/runs/{run_id}"
    assert submitted.json()["status"] in ("queued", "running")
    run = wait_until_over(client, f"/api/runs/{run_id}")
    assert run["status"] == "succeeded", run["error"]
    assert run["note"] is None  # over: waits for nothing
    metrics, table = _headless(doc, 3)
    assert run["metrics"] == metrics
    assert run["steps"] == table.shape[0] - 1 and run["planner"] == "fixed_fuzzy" and run["seed"] == 3

    as_json = client.get(f"/api/runs/{run_id}/trajectory").json()
    assert as_json["columns"] == list(TRAJECTORY_COLUMNS) and as_json["rows"] == table.shape[0]
    for k, name in enumerate(TRAJECTORY_COLUMNS):
        expected = [None if not math.isfinite(v) else v for v in table[:, k].tolist()]
        assert as_json["series"][name] == expected, name
    as_csv = client.get(f"/api/runs/{run_id}/trajectory", params={"format": "csv"})
    assert as_csv.headers["content-type"].startswith("text/csv")
    rows = list(csv.reader(io.StringIO(as_csv.text)))
    assert tuple(rows[0]) == TRAJECTORY_COLUMNS and len(rows) == table.shape[0] + 1
    assert float(rows[-1][1]) == table[-1, 1]


def test_inline_missions_and_planner_override(client: TestClient) -> None:
    doc = short_target()
    run_id = client.post("/api/runs", json={"mission": doc, "planner": "los", "seed": 1}).json()["id"]
    run = wait_until_over(client, f"/api/runs/{run_id}")
    assert run["status"] == "succeeded" and run["mission_id"] is None and run["planner"] == "los"
    assert run["metrics"] == _headless(doc, 1, "los")[0]
    listed = client.get("/api/runs").json()["items"]
    assert [r["id"] for r in listed] == [run_id]


def test_an_optimised_planner_without_rules_flies_the_bundled_set(client: TestClient) -> None:
    doc = short_target()
    body = {"mission": doc, "planner": "aco_pso_fuzzy", "seed": 2}
    run_id = client.post("/api/runs", json=body).json()["id"]
    run = wait_until_over(client, f"/api/runs/{run_id}")
    assert run["status"] == "succeeded", run["error"]
    assert run["planner"] == "aco_pso_fuzzy" and run["rules_id"] is None
    bundled = bundled_rules("aco_pso_fuzzy", "target_following")
    assert bundled is not None
    scenario = compile_mission(load_mission(doc), seed=2)
    headless = simulate(scenario, rngs=[np.random.default_rng(2)], rules=[bundled], record_pings=False)
    assert run["metrics"] == compute_metrics(headless, 0)
    assert run["metrics"] != _headless(doc, 2)[0]  # not the hand-written rules


def test_bad_run_requests_name_the_field(client: TestClient) -> None:
    doc = short_target()
    cases: list[tuple[dict[str, Any], str]] = [
        ({"mission_id": "m_nope"}, "mission_id"),
        ({}, ""),
        ({"mission": doc, "mission_id": "m_x"}, ""),
        ({"mission": {**doc, "sim": {"dt_s": -1.0}}}, "mission.sim.dt_s"),
        ({"mission": doc, "seed": -1}, "seed"),
        ({"mission": doc, "seed": "3"}, "seed"),
        ({"mission": doc, "planner": "magic"}, "planner"),
        ({"mission": example("cluttered_transit"), "planner": "pso_fuzzy"}, "mission.planner.rules"),
        ({"mission": doc, "rules_id": "rs_missing"}, "rules_id"),
        ({"mission": doc, "colour": 1}, "colour"),
    ]
    for body, path in cases:
        response = client.post("/api/runs", json=body)
        assert response.status_code == 422, body
        assert path in [e["path"] for e in response.json()["detail"]], (path, response.json())
    assert client.get("/api/runs").json()["items"] == []


def test_cancel_a_queued_run_and_429_when_the_queue_is_full(make_client: Callable[..., TestClient]) -> None:
    client = make_client(inject=IdleExecutor(), max_active=2, workers=1)
    doc = short_target()
    first = client.post("/api/runs", json={"mission": doc}).json()["id"]
    second = client.post("/api/runs", json={"mission": doc}).json()["id"]
    full = client.post("/api/runs", json={"mission": doc})
    assert full.status_code == 429 and full.headers["retry-after"] == "5"
    assert client.get(f"/api/runs/{first}/trajectory").status_code == 409
    cancelled = client.delete(f"/api/runs/{second}")
    assert cancelled.status_code == 200 and cancelled.json()["status"] == "cancelled"
    assert client.get(f"/api/runs/{second}").json()["status"] == "cancelled"
    assert client.post("/api/runs", json={"mission": doc}).status_code == 202  # room again
    assert client.delete(f"/api/runs/{second}").status_code == 204  # a finished run is removed
    assert client.get(f"/api/runs/{second}").status_code == 404


def test_a_failing_run_says_why_and_the_service_goes_on(make_client: Callable[..., TestClient]) -> None:
    client = make_client(inject=FailingExecutor())
    run_id = client.post("/api/runs", json={"mission": short_target()}).json()["id"]
    run = wait_until_over(client, f"/api/runs/{run_id}")
    assert run["status"] == "failed" and run["error"] == "RuntimeError: the worker broke"
    assert run["metrics"] is None
    assert client.get(f"/api/runs/{run_id}/trajectory").status_code == 409
    assert client.get("/api/health").json()["queued_or_running"] == 0


def test_the_runner_survives_a_store_that_fails_for_a_moment(client: TestClient) -> None:
    """A transient database error while taking work is logged and retried, not the end of the runner."""
    store = client.app.state.studio.store  # type: ignore[attr-defined]
    real_queued = store.queued
    failures = {"left": 3}

    def flaky(limit: int) -> list[tuple[str, str]]:
        if failures["left"] > 0:
            failures["left"] -= 1
            raise sqlite3.OperationalError("database is locked")
        return real_queued(limit)

    store.queued = flaky
    try:
        run_id = client.post("/api/runs", json={"mission": short_target()}).json()["id"]
        assert wait_until_over(client, f"/api/runs/{run_id}")["status"] == "succeeded"
        assert failures["left"] == 0
    finally:
        store.queued = real_queued


def test_a_waiting_run_says_when_it_waits_for_the_compiler(make_client: Callable[..., TestClient],
                                                            tmp_path, monkeypatch) -> None:
    """The note follows the kernel cache: set while the kernels are not compiled, gone once they are."""
    import planner.jit as jit_module

    client = make_client(inject=IdleExecutor(), workers=1)
    run_id = client.post("/api/runs", json={"mission": short_target()}).json()["id"]
    monkeypatch.setattr(jit_module, "_dir", tmp_path)  # an empty cache folder: a fresh install
    monkeypatch.setattr(jit_module, "_marked", set())
    waiting = client.get(f"/api/runs/{run_id}").json()
    assert waiting["status"] in ("queued", "running") and waiting["note"] == jit_module.COMPILE_NOTE
    jit_module.mark_kernels_compiled("serial")
    jit_module.mark_kernels_compiled("parallel")
    assert client.get(f"/api/runs/{run_id}").json()["note"] is None
    client.delete(f"/api/runs/{run_id}")
    assert client.get(f"/api/runs/{run_id}").json()["note"] is None  # cancelled: waits for nothing


def _laps(max_time_s: float = 20_000.0) -> dict[str, Any]:
    """120 laps of a 100 m square: 200 000 steps that no goal ends early (about 10 s to fly here)."""
    square = [[100, 0], [100, 100], [0, 100], [0, 0]]
    return {"format": "auv-mission/1", "name": "laps", "start": {"position_m": [0, 0], "speed_mps": 1.0},
            "route": {"waypoints_m": [[0, 0], *square * 120]}, "task": {"kind": "waypoints"},
            "planner": {"kind": "los"}, "sim": {"dt_s": 0.1, "max_time_s": max_time_s}}


def _fly(client: TestClient, doc: dict[str, Any]) -> dict[str, Any]:
    run_id = client.post("/api/runs", json={"mission": doc}).json()["id"]
    return wait_until_over(client, f"/api/runs/{run_id}")


def test_a_cancelled_run_frees_its_worker_at_once(clients: Any) -> None:
    """F7: a cancelled run kept its worker to the end (the next 1.5 s run finished 208 s later). With
    one worker process, a run cancelled while it flies now lets the next run start at once."""
    client = clients.open(inject=None, workers=1)  # the service's own pool: one process
    assert _fly(client, short_target())["status"] == "succeeded"  # the worker has loaded its kernels
    long_id = client.post("/api/runs", json={"mission": _laps()}).json()["id"]
    deadline = time.monotonic() + 60
    while client.get(f"/api/runs/{long_id}").json()["status"] != "running":
        assert time.monotonic() < deadline
        time.sleep(0.05)
    time.sleep(1.0)  # flying now
    cancelled_at = time.monotonic()
    assert client.delete(f"/api/runs/{long_id}").json()["status"] == "cancelled"
    next_run = _fly(client, short_target())
    waited_s = time.monotonic() - cancelled_at
    assert next_run["status"] == "succeeded"
    assert waited_s < 6.0, waited_s  # the cancelled run had about 9 s of flight and 5 s of encoding left
    assert client.get(f"/api/runs/{long_id}").json()["status"] == "cancelled"
    assert client.get(f"/api/runs/{long_id}/trajectory").status_code == 409
    assert not (clients.data_dir / "cancelled" / long_id).exists()  # its mark went with the flight
