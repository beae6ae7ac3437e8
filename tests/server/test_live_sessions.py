"""One scene per viewer: each session's scene reaches only the tab bound to it; viser's own port
gives nothing to a client that did not come through the app's relay (issue 28, F2)."""

from __future__ import annotations

from typing import Any

import pytest
from fastapi.testclient import TestClient
from starlette.websockets import WebSocketDisconnect
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

from server.live_view import MAX_SESSIONS
from tests.server.api_helpers import example, short_target, wait_until_over
from tests.server.test_live_view import PROTOCOL, decode_frame, hello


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
    assert client.get(f"/api/live?session={a['id']}").json()["clients"] == 0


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
