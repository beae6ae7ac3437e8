"""One scene per viewer: each session's scene reaches only the tab bound to it; viser's own port
gives nothing to a client that did not come through the app's relay (issue 28, F2)."""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np
import pytest
from fastapi.testclient import TestClient
from starlette.websockets import WebSocketDisconnect
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

from server.live.view import MAX_SESSIONS
from tests.server.api_helpers import example, short_target, wait_until_over
from tests.server.live.test_live_view import PROTOCOL, decode_frame, hello


def _names(ws: Any, frames: int) -> set[str]:
    """Scene node names in the next ``frames`` frames."""
    names: set[str] = set()
    for _ in range(frames):
        names |= {str(m.get("name", "")) for m in decode_frame(ws.receive_bytes())}
    return names


def _until(ws: Any, wanted: str, max_frames: int = 400) -> set[str]:
    """Node names up to the frame that has ``wanted``."""
    names: set[str] = set()
    for _ in range(max_frames):
        names |= {str(m.get("name", "")) for m in decode_frame(ws.receive_bytes())}
        if wanted in names:
            return names
    raise AssertionError(f"{wanted} never arrived")


def test_two_viewers_see_their_own_missions_and_runs(client: TestClient) -> None:
    a = client.post("/api/live/sessions").json()
    b = client.post("/api/live/sessions").json()
    assert a["id"] != b["id"] and a["viser_socket"] == f"/viser?session={a['id']}"
    canal = example("canal_wall_following")
    target = short_target()
    run = client.post("/api/runs", json={"mission": target, "seed": 1}).json()
    assert wait_until_over(client, f"/api/runs/{run['id']}")["status"] == "succeeded"
    with client.websocket_connect(a["viser_socket"], subprotocols=[PROTOCOL]) as ws_a, \
            client.websocket_connect(b["viser_socket"], subprotocols=[PROTOCOL]) as ws_b:
        hello(ws_a)
        hello(ws_b)
        assert client.post(f"/api/live/show?session={a['id']}", json={"mission": canal}).status_code == 200
        seen_a = _until(ws_a, "/mission/walls/0")
        assert client.post(f"/api/live/play?session={b['id']}",
                           json={"run_id": run["id"], "speed": 10}).status_code == 200
        seen_b = _until(ws_b, "/run/vehicle")
        seen_b |= _names(ws_b, 20)
        # a change in A redraws its mission: whatever reached A's tab meanwhile came before it
        client.post(f"/api/live/mode?session={a['id']}", json={"mode": "add_waypoint"})
        seen_a |= _until(ws_a, "/mission/walls/0")
    assert "/mission/target_track" in seen_b and not any(n.startswith("/mission/walls/") for n in seen_b)
    assert not any(n.startswith("/run/") for n in seen_a), "B's run must not reach A's tab"
    assert "/mission/target_track" not in seen_a
    state_a = client.get(f"/api/live?session={a['id']}").json()
    state_b = client.get(f"/api/live?session={b['id']}").json()
    assert state_a["mission_name"] == canal["name"] and state_a["run_id"] is None
    assert state_a["mode"] == "add_waypoint"
    assert state_b["run_id"] == run["id"] and state_b["playing"]
    listed = {s["id"]: s for s in client.get("/api/live/sessions").json()["sessions"]}
    assert listed[a["id"]] == {"id": a["id"], "mission_name": canal["name"], "run_id": None,
                               "mode": "add_waypoint"}
    assert listed[b["id"]]["run_id"] == run["id"]
    assert listed[b["id"]]["mode"] == "view"  # A's mode change left B's alone


def test_a_reloaded_tab_gets_its_sessions_scene_again(client: TestClient) -> None:
    a = client.post("/api/live/sessions").json()
    client.post(f"/api/live/show?session={a['id']}", json={"mission": example("canal_wall_following")})
    with client.websocket_connect(a["viser_socket"], subprotocols=[PROTOCOL]) as ws:
        hello(ws)
        _until(ws, "/mission/walls/0")  # drawn when the tab connects, though shown before
    # the tab closed: its client is let go (viser hears of the close a moment later, not at once)
    deadline = time.monotonic() + 10.0
    while client.get(f"/api/live?session={a['id']}").json()["clients"] != 0:
        assert time.monotonic() < deadline, "the closed tab's client was never let go"
        time.sleep(0.05)


def test_viser_port_refuses_clients_that_bypass_the_relay(client: TestClient) -> None:
    """F2: viser listens on loopback; a process on the machine that finds its port used to get the
    shared scene and could drag its waypoints. Without the relay's secret it is closed, sceneless."""
    client.post("/api/live/show", json={"mission": short_target()})
    port = client.app.state.studio.live.port  # type: ignore[attr-defined]
    for path in ("/", "/default", "/wrong-secret/default"):
        names: set[str] = set()
        with connect(f"ws://127.0.0.1:{port}{path}", subprotocols=[PROTOCOL], max_size=None,
                     open_timeout=5) as ws:
            hello_bytes = _hello_bytes()
            ws.send(hello_bytes)
            with pytest.raises(ConnectionClosed) as closed:
                for _ in range(200):
                    frame = ws.recv(timeout=10)
                    assert isinstance(frame, bytes)
                    names |= {str(m.get("name", "")) for m in decode_frame(frame)}
        assert closed.value.rcvd is not None and closed.value.rcvd.code == 1008
        assert not any(n.startswith(("/mission/", "/edit/", "/run/")) for n in names), names


def _hello_bytes() -> bytes:
    class _Socket:
        sent: bytes = b""

        def send_bytes(self, data: bytes) -> None:
            self.sent = data

    socket = _Socket()
    hello(socket)
    return socket.sent


def test_unknown_and_malformed_sessions(client: TestClient) -> None:
    missing = client.get("/api/live?session=nope")
    assert missing.status_code == 404 and "POST /api/live/sessions" in missing.json()["detail"]
    bad = client.get("/api/live", params={"session": "../x"})
    assert bad.status_code == 422 and bad.json()["detail"][0]["path"] == "session"
    with pytest.raises(WebSocketDisconnect):
        with client.websocket_connect("/viser?session=nope", subprotocols=[PROTOCOL]) as ws:
            ws.receive_bytes()


def test_idle_sessions_make_room_for_new_ones(client: TestClient) -> None:
    made = [client.post("/api/live/sessions") for _ in range(MAX_SESSIONS + 8)]
    assert all(r.status_code == 201 for r in made)
    listed = client.get("/api/live/sessions").json()["sessions"]
    assert len(listed) == MAX_SESSIONS
    assert made[-1].json()["id"] in {s["id"] for s in listed}
    assert made[0].json()["id"] not in {s["id"] for s in listed}  # the least recently used went


def _messages_until(ws: Any, done: Any, max_frames: int = 400) -> list[dict[str, Any]]:
    messages: list[dict[str, Any]] = []
    for _ in range(max_frames):
        messages += decode_frame(ws.receive_bytes())
        if done(messages):
            return messages
    raise AssertionError("not done")


def _camera(messages: list[dict[str, Any]]) -> tuple[np.ndarray, np.ndarray]:
    look = [m["look_at"] for m in messages if m.get("type") == "SetCameraLookAtMessage"][-1]
    position = [m["position"] for m in messages if m.get("type") == "SetCameraPositionMessage"][-1]
    return np.asarray(look, dtype=float), np.asarray(position, dtype=float)


def test_the_view_opens_framed_from_above_with_grid_scale_north_and_legend(client: TestClient) -> None:
    """Issue 29 item 1: framed on the mission's bounds, top-down by default (orbit on request), a
    metre grid, scale bar, north arrow, numbered waypoints, the grid's legend; a run's vehicle carries
    a label and range rings, and the camera can follow it."""
    session = client.post("/api/live/sessions").json()
    canal = example("canal_wall_following")
    with client.websocket_connect(session["viser_socket"], subprotocols=[PROTOCOL]) as ws:
        hello(ws)
        client.post(f"/api/live/show?session={session['id']}", json={"mission": canal})
        messages = _messages_until(ws, lambda m: any(x.get("type") == "SetCameraLookAtMessage" for x in m))
        names = {m.get("name") for m in messages}
        assert {"/view/grid", "/view/scale_bar", "/view/north_arrow", "/view/north_label",
                "/mission/waypoint_labels/0", "/mission/waypoint_labels/1"} <= names
        look, position = _camera(messages)
        # centred on the canal's bounds (east -164.47..4, north -30..1030), from straight above
        assert abs(look[1] - 500.0) < 1.0 and abs(look[0] - (-80.235)) < 1.0 and abs(look[2]) < 1e-6
        assert position[2] > 1000.0 and abs(position[0] - look[0]) < 1e-6
        assert abs(position[1] - look[1]) < 0.05 * position[2]
        state = client.post(f"/api/live/camera?session={session['id']}", json={"view": "orbit"}).json()
        assert state["view"] == "orbit"
        # the same point looked at from elsewhere: viser sends only what changed, the position
        messages += _messages_until(ws, lambda m: any(x.get("type") == "SetCameraPositionMessage" for x in m))
        look, position = _camera(messages)
        tilt = math.degrees(math.atan2(position[2] - look[2], look[1] - position[1]))
        assert abs(tilt - 50.0) < 0.5
        # a run: the vehicle's label and range rings, and a camera that follows it
        run = client.post("/api/runs", json={"mission": short_target(), "seed": 1}).json()
        assert wait_until_over(client, f"/api/runs/{run['id']}")["status"] == "succeeded"
        client.post(f"/api/live/camera?session={session['id']}", json={"follow": True})
        client.post(f"/api/live/play?session={session['id']}", json={"run_id": run["id"], "speed": 10})
        messages = _messages_until(ws, lambda m: sum(x.get("name") == "/run/vehicle"
                                                     and x.get("type") == "SetPositionMessage"
                                                     for x in m) > 20)
    names = {m.get("name") for m in messages}
    assert {"/run/vehicle/label", "/run/vehicle/range_ring_0", "/run/vehicle/range_ring_1"} <= names
    vehicle = [m["position"] for m in messages if m.get("name") == "/run/vehicle"
               and m.get("type") == "SetPositionMessage"][-1]
    look, _ = _camera(messages)
    assert np.allclose(look[:2], vehicle[:2], atol=1e-3)  # the camera looks at the vehicle
