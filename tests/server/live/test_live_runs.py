"""Live runs (issue 28 item 1): flown in step with the clock and streamed as server-sent events and
into a viewer's scene; paused, resumed and stopped; a finished live run is the batch run of its
mission and seed, bit for bit."""

from __future__ import annotations

import json
import logging
import time
from typing import Any

import numpy as np
import pytest
from fastapi.testclient import TestClient

from server.jobs.tasks import decode_table
from tests.server.api_helpers import example, short_target, wait_until_over
from tests.server.live.test_live_sessions import _until
from tests.server.live.test_live_view import PROTOCOL, hello


def _events(client: TestClient, run_id: str, max_events: int = 100_000) -> list[tuple[str, dict[str, Any]]]:
    """The run's events to its ``end``."""
    events: list[tuple[str, dict[str, Any]]] = []
    kind = ""
    with client.stream("GET", f"/api/runs/{run_id}/events") as response:
        assert response.status_code == 200
        assert response.headers["content-type"].startswith("text/event-stream")
        for line in response.iter_lines():
            if line.startswith("event: "):
                kind = line.removeprefix("event: ")
            elif line.startswith("data: "):
                events.append((kind, json.loads(line.removeprefix("data: "))))
                if kind == "end" or len(events) >= max_events:
                    break
    return events


def _trajectory(client: TestClient, run_id: str) -> np.ndarray:
    store = client.app.state.studio.store  # type: ignore[attr-defined]
    blob = store.run_trajectory(run_id)
    assert blob is not None
    return decode_table(blob)


@pytest.mark.parametrize("speed", [10, "max"])
def test_a_live_run_streams_its_steps_and_equals_the_batch_run(client: TestClient, speed: int | str) -> None:
    mission = short_target()
    live = client.post("/api/runs", json={"mission": mission, "seed": 3, "live": True, "speed": speed})
    assert live.status_code == 202, live.text
    record = live.json()
    assert record["status"] == "running" and record["live"]["speed"] == speed
    events = _events(client, record["id"])
    steps = [data for kind, data in events if kind == "step"]
    assert events[-1][0] == "end" and events[-1][1]["status"] == "succeeded"
    assert not events[-1][1]["stopped"]
    times = [s["t_s"] for s in steps]
    # a reader starts from where the run is: at "max" the 40 s run may be over before it connects;
    # at 10x it takes 4 s, so a reader who connects at once sees most of its 40 frames
    if speed == 10:
        assert len(steps) >= 20
    assert times == sorted(times)
    if steps:
        assert times[-1] == mission["sim"]["max_time_s"]
        assert set(steps[-1]) >= {"t_s", "position_m", "heading_deg", "speed_mps", "metrics"}
        assert steps[-1]["metrics"]["path_length_m"] > 10.0
    batch = client.post("/api/runs", json={"mission": mission, "seed": 3}).json()
    assert wait_until_over(client, f"/api/runs/{batch['id']}")["status"] == "succeeded"
    done = client.get(f"/api/runs/{record['id']}").json()
    assert done["status"] == "succeeded" and done["metrics"] == client.get(f"/api/runs/{batch['id']}").json()[
        "metrics"]
    flown, queued = _trajectory(client, record["id"]), _trajectory(client, batch["id"])
    assert flown.shape == queued.shape and np.array_equal(flown, queued, equal_nan=True)
    # the streamed position is where the trajectory was at that time
    rows = {round(float(t), 3): (n, e) for t, n, e in flown[:, :3]}
    for step in steps:
        n, e = rows[round(step["t_s"], 3)]
        assert np.allclose(step["position_m"], [n, e], atol=1e-3)
    # the metrics streamed last are the final ones (but those only known at the end)
    for last in steps[-1:]:
        for name in ("path_length_m", "target_band_frac", "collisions"):
            assert last["metrics"][name] == done["metrics"][name]


def test_a_live_run_keeps_to_the_clock_pauses_resumes_and_stops(client: TestClient) -> None:
    mission = example("canal_wall_following")
    record = client.post("/api/runs", json={"mission": mission, "live": True, "speed": 10}).json()
    run_id = record["id"]
    deadline = time.monotonic() + 120.0
    while (first_s := client.get(f"/api/runs/{run_id}").json()["live"]["t_s"]) == 0.0:
        assert time.monotonic() < deadline, "no frame in 2 minutes"
        time.sleep(0.01)  # the first frame (the kernel may still be loading)
    started = time.monotonic()
    time.sleep(1.5)
    flown_s = client.get(f"/api/runs/{run_id}").json()["live"]["t_s"] - first_s
    wall_s = time.monotonic() - started
    assert 5.0 <= flown_s <= 10.0 * wall_s + 2.0, (flown_s, wall_s)  # 10x real time, 1 s frames
    paused = client.post(f"/api/runs/{run_id}/pause").json()
    assert paused["live"]["paused"] and paused["status"] == "running"
    time.sleep(0.3)
    held = client.get(f"/api/runs/{run_id}").json()["live"]["t_s"]
    time.sleep(1.0)
    assert client.get(f"/api/runs/{run_id}").json()["live"]["t_s"] == held  # time stands still
    assert not client.post(f"/api/runs/{run_id}/resume").json()["live"]["paused"]
    time.sleep(1.0)
    assert client.get(f"/api/runs/{run_id}").json()["live"]["t_s"] > held
    stopped = client.post(f"/api/runs/{run_id}/stop").json()
    assert stopped["status"] == "succeeded" and stopped["stopped"] is True
    assert stopped["steps"] < mission["sim"]["max_time_s"] / 0.2 / 4  # far from the goal
    table = _trajectory(client, run_id)
    assert table.shape[0] == stopped["steps"] + 1
    assert client.post(f"/api/runs/{run_id}/pause").status_code == 409  # over
    events = _events(client, run_id)
    assert events == [("end", {"status": "succeeded", "error": None, "metrics": stopped["metrics"],
                               "stopped": True})]


def test_a_live_run_flies_in_its_viewers_scene(client: TestClient, caplog: pytest.LogCaptureFixture) -> None:
    session = client.post("/api/live/sessions").json()
    with client.websocket_connect(session["viser_socket"], subprotocols=[PROTOCOL]) as ws:
        hello(ws)
        record = client.post("/api/runs", json={"mission": short_target(), "live": True, "speed": 10,
                                                "session_id": session["id"]}).json()
        state = client.get(f"/api/live?session={session['id']}").json()
        assert state["run_id"] == record["id"] and state["live"]
        names = _until(ws, "/run/grid/0_0")  # the grid as the sonar fills it
        names |= _until(ws, "/run/trail/0")
        control = client.post(f"/api/live/control?session={session['id']}", json={"playing": False})
        assert control.status_code == 409 and "/pause" in control.json()["detail"]
        assert wait_until_over(client, f"/api/runs/{record['id']}")["status"] == "succeeded"
    assert {"/run/vehicle", "/run/pings"} <= names
    # 40 s of mission in 1 s frames: the scene was drawn at (nearly) every one, without an error
    assert client.get(f"/api/live?session={session['id']}").json()["frames_sent"] >= 20
    assert not [r for r in caplog.records if r.levelno >= logging.ERROR], caplog.text


def test_bad_live_requests(client: TestClient) -> None:
    mission = short_target()
    missing = client.post("/api/runs", json={"mission": mission, "live": True, "session_id": "nope"})
    assert missing.status_code == 422 and missing.json()["detail"][0]["path"] == "session_id"
    bad_speed = client.post("/api/runs", json={"mission": mission, "live": True, "speed": 3})
    assert bad_speed.status_code == 422
    queued = client.post("/api/runs", json={"mission": mission}).json()
    assert client.post(f"/api/runs/{queued['id']}/pause").status_code == 409
    assert client.post("/api/runs/r_nope/stop").status_code == 404
    events = _events(client, queued["id"])  # a queued run's events: its status, then its end
    assert events[-1][0] == "end" and events[-1][1]["status"] == "succeeded"
    assert client.get("/api/runs/r_nope/events").status_code == 404


def _live_t_s(client: TestClient, run_id: str, at_least_s: float) -> dict[str, Any]:
    deadline = time.monotonic() + 60
    while True:
        record: dict[str, Any] = client.get(f"/api/runs/{run_id}").json()
        if record["live"] is not None and record["live"]["t_s"] >= at_least_s:
            return record
        assert record["status"] == "running" and time.monotonic() < deadline, record
        time.sleep(0.05)


def test_changes_during_a_live_run_are_recorded_and_a_rerun_reproduces_them(client: TestClient) -> None:
    """Issue 28 item 1: while it flies, the operator sets a current, adds an obstacle ahead and
    moves it; each change is recorded at its time in the run. The stored mission holds them, and a
    batch run of it is the live run bit for bit; until the first change the run is the one without
    changes, and after it is not."""
    mission = example("canal_wall_following", max_time_s=60.0)
    body = {"mission": mission, "seed": 2, "live": True, "speed": 10}
    run_id = client.post("/api/runs", json=body).json()["id"]
    shown = _live_t_s(client, run_id, 15.0)
    north, east = _trajectory_so_far(client, run_id)
    current = client.post(f"/api/runs/{run_id}/changes", json={"kind": "current", "velocity_mps": [0.0, 0.3]})
    assert current.status_code == 200, current.text
    first = current.json()["live"]["changes"][0]
    assert first["kind"] == "current" and shown["live"]["t_s"] < first["t_s"] < shown["live"]["t_s"] + 2.0
    added = client.post(f"/api/runs/{run_id}/changes", json={"kind": "add_obstacle", "obstacle": {
        "shape": "circle", "center_m": [north + 25.0, east], "radius_m": 1.5}})
    assert added.status_code == 200, added.text
    _live_t_s(client, run_id, first["t_s"] + 5.0)
    moved = client.post(f"/api/runs/{run_id}/changes",
                        json={"kind": "move_obstacle", "index": 0, "center_m": [north + 45.0, east - 2.0]})
    assert moved.status_code == 200, moved.text
    bad = client.post(f"/api/runs/{run_id}/changes",
                      json={"kind": "move_obstacle", "index": 4, "center_m": [0, 0]})
    assert bad.status_code == 422 and bad.json()["detail"][0]["path"] == "index", bad.text
    assert client.post(f"/api/runs/{run_id}/changes", json={"kind": "teleport"}).status_code == 422
    done = wait_until_over(client, f"/api/runs/{run_id}")
    assert done["status"] == "succeeded"
    store = client.app.state.studio.store  # type: ignore[attr-defined]
    recorded = json.loads(store.run_work(run_id)["mission"])
    changes = recorded["environment"]["changes"]
    assert [c["kind"] for c in changes] == ["current", "add_obstacle", "move_obstacle"]
    assert changes[0]["t_s"] == first["t_s"] and changes[2]["t_s"] > changes[1]["t_s"]
    rerun = client.post("/api/runs", json={"mission": recorded, "seed": 2}).json()["id"]
    assert wait_until_over(client, f"/api/runs/{rerun}")["metrics"] == done["metrics"]
    flown, again = _trajectory(client, run_id), _trajectory(client, rerun)
    assert np.array_equal(flown, again, equal_nan=True)
    plain = client.post("/api/runs", json={"mission": mission, "seed": 2}).json()["id"]
    wait_until_over(client, f"/api/runs/{plain}")
    unchanged = _trajectory(client, plain)
    before = flown[:, 0] < first["t_s"]
    assert np.array_equal(flown[before], unchanged[before], equal_nan=True)
    assert not np.array_equal(flown[~before][:50], unchanged[~before][:50], equal_nan=True)
    assert client.post(f"/api/runs/{run_id}/changes",
                       json={"kind": "current", "velocity_mps": [0, 0]}).status_code == 409  # over


def _trajectory_so_far(client: TestClient, run_id: str) -> tuple[float, float]:
    """Where the live run's vehicle is now (its last streamed step)."""
    for kind, data in _events(client, run_id, max_events=1):
        if kind == "step":
            return data["position_m"][0], data["position_m"][1]
    raise AssertionError("no step streamed")
