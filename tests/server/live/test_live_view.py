"""The live view through the app's origin: a played run streams scene updates over ``/viser``; edits
made in 3-D come back as a draft; the relay refuses other origins, other protocols, missing tokens."""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import msgspec
import numpy as np
import pytest
import zstandard
from fastapi.testclient import TestClient
from starlette.websockets import WebSocketDisconnect

from tests.server.api_helpers import short_target, wait_until_over

PROTOCOL = "viser-v1.1.1"


def decode_frame(frame: bytes) -> list[dict[str, Any]]:
    """viser's wire format: two little-endian uint64 sizes, zstd msgpack, then raw buffers."""
    inner_size = int.from_bytes(frame[0:8], "little")
    compressed_size = int.from_bytes(frame[8:16], "little")
    inner = zstandard.ZstdDecompressor().decompress(
        frame[16 : 16 + compressed_size], max_output_size=inner_size
    )
    messages: list[dict[str, Any]] = msgspec.msgpack.decode(inner)["messages"]
    return messages


def hello(ws: Any) -> None:
    """What a browser's viser client sends first, its camera: viser counts a client as connected (and
    the studio binds it to its session's scene) from then on."""
    ws.send_bytes(msgspec.msgpack.encode({
        "type": "ViewerCameraMessage", "wxyz": [1.0, 0.0, 0.0, 0.0], "position": [0.0, 0.0, 50.0], "fov": 1.0,
        "near": 0.01, "far": 1000.0, "image_height": 480, "image_width": 640, "look_at": [0.0, 0.0, 0.0],
        "up_direction": [0.0, 0.0, 1.0]}))


def _finished_run(client: TestClient, doc: dict[str, Any]) -> str:
    run_id = str(client.post("/api/runs", json={"mission": doc, "seed": 2}).json()["id"])
    assert wait_until_over(client, f"/api/runs/{run_id}")["status"] == "succeeded"
    return run_id


def _collect(
    ws: Any, done: Callable[[list[dict[str, Any]]], bool], max_frames: int = 2000
) -> list[dict[str, Any]]:
    """Frames until ``done(messages so far)`` (each receive blocks until the next frame)."""
    messages: list[dict[str, Any]] = []
    for _ in range(max_frames):
        messages += decode_frame(ws.receive_bytes())
        if done(messages):
            return messages
    raise AssertionError(f"not done after {max_frames} frames")


def _moves(messages: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The vehicle's pose updates (small messages, not the node re-sent)."""
    return [m for m in messages if m.get("name") == "/run/vehicle" and m.get("type") == "SetPositionMessage"]


def _named(messages: list[dict[str, Any]], prefix: str) -> list[dict[str, Any]]:
    return [m for m in messages if str(m.get("name", "")).startswith(prefix)]


def test_a_played_run_streams_scene_updates_through_the_app(client: TestClient) -> None:
    doc = short_target()
    run_id = _finished_run(client, doc)
    with client.websocket_connect("/viser", subprotocols=[PROTOCOL]) as ws:
        assert ws.accepted_subprotocol == PROTOCOL
        hello(ws)
        state = client.post("/api/live/play", json={"run_id": run_id, "speed": 10}).json()
        assert state["run_id"] == run_id and state["playing"] and state["speed"] == 10
        # 40 s of mission at 10x: frames for 4 s; read those of the first 30 s of mission time
        messages = _collect(ws, lambda m: len(_moves(m)) >= 50)
    positions = {tuple(np.round(np.asarray(m["position"], dtype=float), 3)) for m in _moves(messages)}
    assert len(positions) > 20, "the vehicle must move"
    assert _named(messages, "/run/grid/"), "grid tiles must arrive as images"
    assert _named(messages, "/run/pings"), "raw pings must arrive as a point cloud"
    assert _named(messages, "/run/trail/"), "the trail must grow"
    assert _named(messages, "/run/target_estimate"), "the tracker's estimate must be shown"
    # the example's current varies in time: its arrows are redrawn as the replay goes (every 2 s)
    assert len([m for m in messages if m.get("name") == "/mission/current"]) >= 5
    trail_nodes = {m["name"] for m in _named(messages, "/run/trail/")}
    assert len(trail_nodes) <= 2  # 40 s at 5 Hz = 200 samples: chunks of 200, not a node per sample
    state = client.get("/api/live").json()
    assert state["frames_sent"] >= 50 and state["t_s"] > 0


def test_replay_pause_seek_and_the_trajectory_it_shows(client: TestClient) -> None:
    doc = short_target()
    run_id = _finished_run(client, doc)
    assert client.post("/api/live/control", json={"playing": False}).status_code in (200, 409)
    client.post("/api/live/play", json={"run_id": run_id, "speed": 1})
    paused = client.post("/api/live/control", json={"playing": False}).json()
    assert paused["playing"] is False
    sought = client.post("/api/live/control", json={"t_s": 30.0}).json()
    assert sought["t_s"] == 30.0
    time.sleep(0.3)
    assert client.get("/api/live").json()["t_s"] == 30.0  # paused: time stands still
    resumed = client.post("/api/live/control", json={"playing": True, "speed": 10}).json()
    assert resumed["playing"] and resumed["speed"] == 10
    time.sleep(0.5)
    assert client.get("/api/live").json()["t_s"] > 30.0


def test_compare_overlays_runs(client: TestClient) -> None:
    doc = short_target()
    runs = [
        _finished_run(client, doc),
        str(client.post("/api/runs", json={"mission": doc, "planner": "los"}).json()["id"]),
    ]
    wait_until_over(client, f"/api/runs/{runs[1]}")
    with client.websocket_connect("/viser", subprotocols=[PROTOCOL]) as ws:
        hello(ws)
        state = client.post("/api/live/compare", json={"run_ids": runs}).json()
        assert state["compare_run_ids"] == runs and state["run_id"] is None
        messages = _collect(ws, lambda m: {"/compare/0", "/compare/1"} <= {x.get("name") for x in m})
    assert _named(messages, "/mission/")  # on the runs' mission


@dataclass
class _Control:
    position: tuple[float, float, float]


@dataclass
class _Click:
    ray_origin: tuple[float, float, float]
    ray_direction: tuple[float, float, float]


def test_edits_in_3d_come_back_as_a_draft(client: TestClient) -> None:
    doc = short_target()
    shown = client.post("/api/live/show", json={"mission": doc}).json()
    draft = client.get("/api/live/draft").json()
    assert draft["revision"] == shown["draft_revision"] and not draft["edited_in_3d"]
    live = client.app.state.studio.live.session(None)  # type: ignore[attr-defined]
    # drag waypoint 0 to (east 12, north 34): the view is x east, y north
    live._dragged(("waypoint", 0), _Control((12.0, 34.0, 0.0)), None)
    draft = client.get("/api/live/draft").json()
    assert draft["edited_in_3d"] and draft["revision"] == shown["draft_revision"] + 1
    assert draft["mission"]["route"]["waypoints_m"][0] == [34.0, 12.0]
    # click the sea surface in add-waypoint mode: a ray from above hits z = 0 at (east 5, north -7)
    client.post("/api/live/mode", json={"mode": "add_waypoint"})
    live._on_scene_click(_Click((5.0, -7.0 - 10.0, 20.0), (0.0, 10.0 / 20.0, -1.0)))
    waypoints = client.get("/api/live/draft").json()["mission"]["route"]["waypoints_m"]
    assert waypoints[-1] == [-7.0, 5.0]
    client.post("/api/live/mode", json={"mode": "add_obstacle"})
    live._on_scene_click(_Click((0.0, 0.0, 10.0), (0.0, 0.0, -1.0)))
    obstacles = client.get("/api/live/draft").json()["mission"]["environment"]["obstacles"]
    assert obstacles[-1] == {"shape": "circle", "center_m": [0.0, 0.0], "radius_m": 2.0}
    client.post("/api/live/mode", json={"mode": "delete"})
    live._clicked("obstacle", len(obstacles) - 1, None)
    assert client.get("/api/live/draft").json()["mission"]["environment"]["obstacles"] == obstacles[:-1]
    # the edited draft is a valid mission the API accepts
    assert (
        client.post(
            "/api/missions/validate", json=client.get("/api/live/draft").json()["mission"]
        ).status_code
        == 200
    )


def test_the_relay_refuses_other_origins_and_protocols(client: TestClient) -> None:
    with pytest.raises(WebSocketDisconnect):
        with client.websocket_connect("/viser", subprotocols=["chat"]) as ws:
            ws.receive_bytes()
    with pytest.raises(WebSocketDisconnect):
        with client.websocket_connect(
            "/viser", subprotocols=[PROTOCOL], headers={"origin": "http://evil.example"}
        ) as ws:
            ws.receive_bytes()


def test_the_relay_needs_the_token_when_the_studio_has_one(make_client: Callable[..., TestClient]) -> None:
    client = make_client(token="s3cret-token")
    with pytest.raises(WebSocketDisconnect):
        with client.websocket_connect("/viser", subprotocols=[PROTOCOL]) as ws:
            ws.receive_bytes()
    client.cookies.set("auv_studio_token", "s3cret-token")
    with client.websocket_connect("/viser", subprotocols=[PROTOCOL]) as ws:
        assert decode_frame(ws.receive_bytes())  # the scene's first messages


def test_bad_live_requests(client: TestClient) -> None:
    assert client.post("/api/live/play", json={"run_id": "r_nope"}).json()["detail"][0]["path"] == "run_id"
    assert client.post("/api/live/play", json={"run_id": "r_x", "speed": 3}).status_code == 422
    assert client.post("/api/live/compare", json={"run_ids": []}).status_code == 422
    assert client.post("/api/live/mode", json={"mode": "fly"}).status_code == 422
    bad = short_target()
    bad["sim"]["dt_s"] = -1.0
    response = client.post("/api/live/show", json={"mission": bad})
    assert response.status_code == 422 and response.json()["detail"][0]["path"] == "mission.sim.dt_s"
    assert client.get("/viser/").headers["content-type"].startswith("text/html")
    assert b"/studio/viser_panel.js" in client.get("/viser/").content
    assert json.loads(client.get("/api/live").text)["clients"] == 0


@pytest.mark.slow  # a real service process
def test_a_tab_that_vanishes_leaves_no_traceback(tmp_path: Path) -> None:
    """A browser tab closed mid-stream drops its connection; the relay ends quietly (F10: it logged
    a traceback each time)."""
    import socket

    from websockets.sync.client import connect

    from tests.server.api_helpers import Service, example

    service = Service(tmp_path / "data", tmp_path / "service.log")
    try:
        url = f"ws://127.0.0.1:{service.port}/viser"
        origin = f"http://127.0.0.1:{service.port}"
        mission = example("target_following", max_time_s=40.0)
        run = service.http.post("/api/runs", json={"mission": mission}).json()
        assert service.wait_until_over(f"/api/runs/{run['id']}")["status"] == "succeeded"
        for _ in range(3):
            ws = connect(url, subprotocols=[PROTOCOL], origin=origin, max_size=None)
            service.http.post("/api/live/play", json={"run_id": run["id"], "speed": 10})
            ws.recv(timeout=10)
            ws.socket.shutdown(socket.SHUT_RDWR)  # gone, no closing handshake
            ws.socket.close()
        time.sleep(2.0)
        assert service.http.get("/api/health").status_code == 200
    finally:
        service.kill_group()
    log = (tmp_path / "service.log").read_text()
    assert "Traceback" not in log, log[-2000:]
