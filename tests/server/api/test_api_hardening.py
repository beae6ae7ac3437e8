"""What the service refuses before routing (issue 28: F1, F3, F9, F10), each finding's regression test:
a page's text/plain POST cannot plant a mission (415), a rebound host name reaches nothing (400),
oversized bodies are a JSON 413 whether declared or chunked, every answer says nosniff and who may
frame it, the studio page has a policy without inline script, names refuse hidden characters, and
the studio's Python files are not served."""

from __future__ import annotations

import dataclasses
import json
import re
from collections.abc import Callable, Iterator

import pytest
from fastapi.testclient import TestClient
from starlette.websockets import WebSocketDisconnect

from server.settings import Settings
from tests.server.api_helpers import example, short_target, wait_until_over


def _body(doc: dict) -> bytes:
    return json.dumps(doc).encode()


@pytest.mark.parametrize("path", ["/api/missions", "/api/missions/validate", "/api/runs", "/api/jobs"])
@pytest.mark.parametrize("content_type", ["text/plain", "application/x-www-form-urlencoded", None])
def test_json_bodies_need_a_json_content_type(
    client: TestClient, path: str, content_type: str | None
) -> None:
    doc = example("cluttered_transit")
    payload = {"mission": doc} if path in ("/api/runs",) else doc
    headers = {"content-type": content_type} if content_type else {}
    response = client.post(path, content=_body(payload), headers=headers)
    assert response.status_code == 415
    assert "Content-Type: application/json" in response.json()["detail"]
    assert client.get("/api/missions").json()["items"] == []  # nothing was planted
    assert client.post(
        path if path != "/api/jobs" else "/api/missions/validate",
        content=_body(payload if path != "/api/jobs" else doc),
        headers={"content-type": "application/json; charset=utf-8"},
    ).status_code in (200, 201, 202)


def test_file_uploads_take_their_own_types(client: TestClient) -> None:
    plan = b'{"fileType": "Plan", "mission": {"plannedHomePosition": [47.6, -122.2, 0], "items": []}}'
    response = client.post(
        "/api/missions/import?format=qgc-plan",
        content=plan,
        headers={"content-type": "application/octet-stream"},
    )
    assert response.status_code == 422  # read, and refused for what it holds (no waypoint), not its type


def test_other_host_names_reach_nothing(make_client: Callable[..., TestClient]) -> None:
    client = make_client(allowed_hosts=("testserver", "studio.lan"))
    for host in ("evil.example", "127.0.0.1.evil.example", "localhost.evil.example:8000"):
        response = client.get("/api/health", headers={"host": host})
        assert response.status_code == 400 and "own host names" in response.json()["detail"]
        assert (
            client.post(
                "/api/missions", json=example("cluttered_transit"), headers={"host": host}
            ).status_code
            == 400
        )
    for host in ("studio.lan", "studio.lan:8000", "localhost:8000", "127.0.0.1", "[::1]:8000"):
        assert client.get("/api/health", headers={"host": host}).status_code == 200, host
    with (
        pytest.raises(WebSocketDisconnect),
        client.websocket_connect("/viser", headers={"host": "evil.example"}),
    ):
        pass


def _chunks(total: int) -> Iterator[bytes]:
    for _ in range(total // 65536 + 1):
        yield b" " * 65536


def test_oversized_bodies_are_a_json_413(make_client: Callable[..., TestClient]) -> None:
    client = make_client(max_body_bytes=100_000)
    declared = client.post(
        "/api/missions", content=b" " * 200_000, headers={"content-type": "application/json"}
    )
    chunked = client.post(
        "/api/missions", content=_chunks(200_000), headers={"content-type": "application/json"}
    )
    for response in (declared, chunked):
        assert response.status_code == 413
        assert response.headers["content-type"].startswith("application/json")
        assert "larger than 100000 bytes" in response.json()["detail"]
    assert client.post("/api/missions", json=example("cluttered_transit")).status_code == 201


def test_every_answer_says_nosniff_and_who_may_frame_it(client: TestClient) -> None:
    page = client.get("/")
    policy = page.headers["content-security-policy"]
    assert (
        "script-src 'self'" in policy and "unsafe-inline" not in policy and "frame-ancestors 'none'" in policy
    )
    for url in ("/", "/studio/studio.js", "/api/health", "/api/missions/nope"):
        response = client.get(url)
        assert response.headers["x-content-type-options"] == "nosniff"
        assert response.headers["x-frame-options"] == "DENY"
    assert client.get("/viser/").headers["x-frame-options"] == "SAMEORIGIN"  # the studio frames it


def test_the_studio_serves_its_page_assets_only(client: TestClient) -> None:
    assert client.get("/studio/__init__.py").status_code == 404
    assert client.get("/studio/chart.js").status_code == 200


@pytest.mark.parametrize(
    "name", ["evil\u202eexe.txt", "nul\x00byte", "line\nbreak", "bell\x07", "\u2066isolate"]
)
def test_names_refuse_hidden_characters(client: TestClient, name: str) -> None:
    response = client.post("/api/missions", json={**example("cluttered_transit"), "name": name})
    assert response.status_code == 422
    problem = response.json()["detail"][0]
    assert problem["path"] == "name" and "control or bidirectional-override" in problem["message"]
    assert (
        client.post(
            "/api/missions", json={**example("cluttered_transit"), "name": "Ålesund kai 3 – nord"}
        ).status_code
        == 201
    )


def test_the_api_docs_load_nothing_from_elsewhere(client: TestClient) -> None:
    page = client.get("/docs")
    assert page.status_code == 200
    sources = re.findall(r'(?:src|href)="([^"]+)"', page.text)
    assert sources and all(s.startswith("/") for s in sources), sources  # no CDN
    for source in sources:
        assert client.get(source).status_code == 200, source
    assert "SwaggerUIBundle" in client.get("/docs-assets/swagger-ui-bundle.js").text


def test_a_405_names_every_method_the_path_answers(client: TestClient) -> None:
    """F9: Starlette's ``Allow`` named only the first route of a path (``GET`` for
    ``/api/runs/{id}``, which also answers ``DELETE``). Now, on every documented path, a method is in
    ``Allow`` exactly when sending it gets an answer other than 405."""
    paths = client.get("/openapi.json").json()["paths"]
    for template in paths:
        url = re.sub(r"\{[^/]+?\}", "x1", template)
        unused = next(m for m in ("PATCH", "PUT", "DELETE", "POST") if m.lower() not in paths[template])
        refused = client.request(unused, url)
        assert refused.status_code == 405 and "not allowed" in refused.json()["detail"], url
        allowed = set(refused.headers["allow"].split(", "))
        assert {method.upper() for method in paths[template]} <= allowed, url
        for method in ("GET", "POST", "PUT", "PATCH", "DELETE"):
            answered = client.request(method, url, headers={"content-type": "application/json"},
                                      content=b"{}")
            assert (answered.status_code != 405) == (method in allowed), (method, url, answered.status_code)


def test_stored_runs_and_jobs_have_a_cap_and_a_retention(make_client: Callable[..., TestClient]) -> None:
    """F8: the store grew without bound (a long run keeps ~9 MB). A cap refuses new work with a
    clear 409; the retention setting deletes finished work older than it, and nothing else."""
    client = make_client(max_runs=2, max_jobs=1)
    mission = short_target()
    first = client.post("/api/runs", json={"mission": mission}).json()
    client.post("/api/runs", json={"mission": mission})
    refused = client.post("/api/runs", json={"mission": mission})
    assert refused.status_code == 409 and "limit of 2 runs" in refused.json()["detail"]
    assert wait_until_over(client, f"/api/runs/{first['id']}")["status"] == "succeeded"
    studio = client.app.state.studio  # type: ignore[attr-defined]
    store = studio.store
    # retention: a finished run dated 10 days back goes, a fresh one and active work stay
    with store.transaction() as db:
        db.execute("UPDATE runs SET finished_at = '2000-01-01T00:00:00.000Z' WHERE id = ?", (first["id"],))
    assert studio.runner.purge_expired() == (0, 0)  # no retention set: everything kept
    studio.settings = dataclasses.replace(studio.settings, retention_days=5.0)
    studio.runner.settings = studio.settings
    assert studio.runner.purge_expired() == (1, 0)
    assert client.get(f"/api/runs/{first['id']}").status_code == 404
    assert client.post("/api/runs", json={"mission": mission}).status_code == 202  # room again
    with pytest.raises(ValueError, match="retention-days"):
        Settings(retention_days=0.0)
