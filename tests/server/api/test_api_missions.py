"""``/api/missions``, ``/api/examples``, ``/api/health``: CRUD, paging, revisions, bad input, the token."""

from __future__ import annotations

import json
from collections.abc import Callable
from typing import Any

from fastapi.testclient import TestClient

from missions.schema import load_mission
from tests.server.api_helpers import EXAMPLES, example, short_target


def _post(client: TestClient, url: str, text: str, **headers: str) -> Any:
    return client.post(url, content=text.encode(), headers={"content-type": "application/json", **headers})


def test_health_names_the_executor_and_the_queue(client: TestClient) -> None:
    body = client.get("/api/health").json()
    assert body["status"] == "ok" and body["executor"] == "local" and body["queued_or_running"] == 0


def test_create_read_replace_delete(client: TestClient) -> None:
    doc = short_target()
    created = client.post("/api/missions", json=doc)
    assert created.status_code == 201
    mission_id = created.json()["id"]
    assert created.headers["location"] == f"/api/missions/{mission_id}"
    read = client.get(f"/api/missions/{mission_id}")
    assert read.status_code == 200 and read.headers["etag"] == '"1"'
    body = read.json()
    assert body["revision"] == 1 and body["task_kind"] == "target_following"
    # what comes back is what was stored: the same mission
    assert load_mission(body["mission"]) == load_mission(doc)

    doc["name"] = "renamed"
    replaced = client.put(f"/api/missions/{mission_id}", json=doc, headers={"If-Match": '"1"'})
    assert replaced.status_code == 200 and replaced.json()["revision"] == 2
    assert replaced.json()["name"] == "renamed"
    # a save based on the old revision is refused, and changes nothing
    stale = client.put(
        f"/api/missions/{mission_id}", json={**doc, "name": "lost"}, headers={"If-Match": '"1"'}
    )
    assert stale.status_code == 412
    assert client.get(f"/api/missions/{mission_id}").json()["name"] == "renamed"

    assert client.delete(f"/api/missions/{mission_id}").status_code == 204
    assert client.get(f"/api/missions/{mission_id}").status_code == 404
    assert client.delete(f"/api/missions/{mission_id}").status_code == 404


def test_listing_pages_through_every_mission_once(client: TestClient) -> None:
    doc = short_target()
    made = []
    for k in range(7):
        made.append(client.post("/api/missions", json={**doc, "name": f"m{k}"}).json()["id"])
    seen: list[str] = []
    cursor = None
    pages = 0
    while True:
        params: dict[str, Any] = {"limit": 3} | ({"cursor": cursor} if cursor else {})
        page = client.get("/api/missions", params=params).json()
        seen += [item["id"] for item in page["items"]]
        pages += 1
        cursor = page["next_cursor"]
        if cursor is None:
            break
    assert seen == made and pages == 3
    bad = client.get("/api/missions", params={"cursor": "nonsense"})
    assert bad.status_code == 422 and bad.json()["detail"][0] == {
        "in": "query",
        "path": "cursor",
        "message": "cursor is not one this service issued",
    }


def test_invalid_missions_get_422_at_their_path_and_are_not_stored(client: TestClient) -> None:
    doc = short_target()
    doc["vehicle"] = {"max_speed_mps": -1.0}
    response = client.post("/api/missions", json=doc)
    assert response.status_code == 422
    assert {
        "in": "body",
        "path": "vehicle.max_speed_mps",
        "message": "Input should be greater than 0",
    } in response.json()["detail"]
    unknown = client.post("/api/missions", json={**short_target(), "colour": "red"})
    assert unknown.status_code == 422 and unknown.json()["detail"][0]["path"] == "colour"
    assert client.get("/api/missions").json()["items"] == []


def test_nan_infinity_and_broken_json_are_422_not_500(client: TestClient) -> None:
    text = json.dumps(short_target())
    for literal in ("NaN", "Infinity", "-Infinity", "1e999"):
        bad = text.replace('"max_time_s": 40.0', f'"max_time_s": {literal}')
        assert bad != text
        response = _post(client, "/api/missions/validate", bad)
        assert response.status_code == 422, literal
        detail = response.json()["detail"]
        assert detail == [
            {
                "in": "body",
                "path": "sim.max_time_s",
                "message": "must be a finite number (NaN and Infinity are not allowed)",
            }
        ], literal
    broken = _post(client, "/api/missions/validate", text[:-5])
    assert broken.status_code == 422 and broken.json()["detail"][0]["path"] == ""
    assert broken.json()["detail"][0]["message"].startswith("invalid JSON")


def test_validate_reports_compile_time_problems(client: TestClient) -> None:
    ok = client.post("/api/missions/validate", json=short_target())
    assert ok.status_code == 200 and ok.json() == {
        "valid": True,
        "name": "target-following",
        "task_kind": "target_following",
        "planner_kind": "fixed_fuzzy",
    }
    doc = short_target()
    doc["planner"] = {"kind": "pso_fuzzy"}  # no rules named: the bundled target-following set flies
    assert client.post("/api/missions/validate", json=doc).status_code == 200
    doc = example("cluttered_transit")
    doc["planner"] = {"kind": "pso_fuzzy"}  # no bundled set for route tasks: it cannot fly
    response = client.post("/api/missions/validate", json=doc)
    assert response.status_code == 422 and response.json()["detail"][0]["path"] == "planner.rules"


def test_a_body_over_the_limit_gets_413(make_client: Callable[..., TestClient]) -> None:
    client = make_client(max_body_bytes=2000)
    text = json.dumps(short_target())
    assert len(text) > 2000
    assert _post(client, "/api/missions", text).status_code == 413
    assert client.get("/api/missions").json()["items"] == []


def test_writes_need_the_token_when_one_is_set(make_client: Callable[..., TestClient]) -> None:
    client = make_client(token="s3cret-token")
    doc = short_target()
    assert client.post("/api/missions", json=doc).status_code == 401
    wrong = client.post("/api/missions", json=doc, headers={"Authorization": "Bearer nope-nope"})
    assert wrong.status_code == 401 and wrong.headers["www-authenticate"] == "Bearer"
    assert client.get("/api/missions").status_code == 200  # reads stay open
    made = client.post("/api/missions", json=doc, headers={"Authorization": "Bearer s3cret-token"})
    assert made.status_code == 201
    assert client.delete(f"/api/missions/{made.json()['id']}").status_code == 401


def test_the_store_limit_is_a_409(make_client: Callable[..., TestClient]) -> None:
    client = make_client(max_missions=2)
    doc = short_target()
    assert [client.post("/api/missions", json=doc).status_code for _ in range(3)] == [201, 201, 409]


def test_no_cors_headers_unless_configured(make_client: Callable[..., TestClient]) -> None:
    plain = make_client()
    assert (
        "access-control-allow-origin"
        not in plain.get("/api/health", headers={"Origin": "http://x.test"}).headers
    )


def test_examples_are_the_shipped_files(client: TestClient) -> None:
    items = client.get("/api/examples").json()["items"]
    stems = sorted(p.stem for p in EXAMPLES.glob("*.json"))
    assert [item["name"] for item in items] == stems
    for stem in stems:
        body = client.get(f"/api/examples/{stem}").json()
        assert body == json.loads((EXAMPLES / f"{stem}.json").read_text())
    assert client.get("/api/examples/nope").status_code == 404


def test_unknown_routes_and_methods_answer_json(client: TestClient) -> None:
    missing = client.get("/api/nothing-here")
    assert missing.status_code == 404 and missing.json() == {"detail": "Not Found"}
    assert client.patch("/api/missions").status_code == 405
