"""A sweep's seeds as runs and as a table (``/api/jobs/{id}/runs``, ``/seeds``), job titles, and renaming
a stored rule set (``PATCH /api/rules/{id}``)."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path
from typing import Any

from fastapi.testclient import TestClient

from tests.server.api_helpers import example, short_target, wait_until_over

RULES = Path(__file__).resolve().parents[3] / "missions" / "rules"


def _sweep(client: TestClient, missions: list[Any], planners: list[str], seeds: list[int]) -> dict[str, Any]:
    response = client.post("/api/jobs", json={"kind": "sweep", "missions": missions, "planners": planners,
                                              "seeds": seeds})
    assert response.status_code == 202, response.json()
    job = wait_until_over(client, f"/api/jobs/{response.json()['id']}")
    assert job["status"] == "succeeded", job["error"]
    return job


def test_a_sweep_seed_flown_again_is_a_run_with_the_sweeps_metrics(client: TestClient) -> None:
    canal = example("canal_wall_following", max_time_s=60.0)
    canal["name"] = "canal-short"
    canal_id = client.post("/api/missions", json=canal).json()["id"]
    job = _sweep(client, [canal_id, short_target()], ["fixed_fuzzy", "los"], [3, 7])
    assert job["title"] == "sweep of fixed_fuzzy, los on canal-short, target-following: 2 seeds"
    for mission in job["result"]["missions"]:
        for entry in mission["planners"]:
            assert entry["runs"] == [{"seed": 3, "run_id": None}, {"seed": 7, "run_id": None}]

    # seed 7 of los on the canal, flown alone as a stored run: the sweep flew it in a batch of two
    asked = client.post(f"/api/jobs/{job['id']}/runs", json={"mission": 0, "planner": "los", "seed": 7})
    assert asked.status_code == 202, asked.json()
    run = wait_until_over(client, f"/api/runs/{asked.json()['id']}")
    assert run["status"] == "succeeded" and run["mission_id"] == canal_id
    assert (run["planner"], run["seed"]) == ("los", 7)
    los = job["result"]["missions"][0]["planners"][1]
    assert los["planner"] == "los" and run["metrics"] == los["per_seed"][1]
    trajectory = client.get(f"/api/runs/{run['id']}/trajectory").json()
    assert trajectory["rows"] == run["steps"] + 1

    again = client.post(f"/api/jobs/{job['id']}/runs", json={"mission": 0, "planner": "los", "seed": 7})
    assert again.status_code == 200 and again.json()["id"] == run["id"]
    named = client.get(f"/api/jobs/{job['id']}").json()["result"]["missions"][0]["planners"][1]["runs"]
    assert named == [{"seed": 3, "run_id": None}, {"seed": 7, "run_id": run["id"]}]

    table = client.get(f"/api/jobs/{job['id']}/seeds").json()
    assert len(table["rows"]) == 2 * 2 * 2
    assert table["columns"][:6] == ["mission", "mission_id", "mission_name", "planner", "seed", "run_id"]
    flown = [r for r in table["rows"] if r["run_id"] is not None]
    assert len(flown) == 1 and flown[0]["wall_distance_rmse_m"] == run["metrics"]["wall_distance_rmse_m"]

    response = client.get(f"/api/jobs/{job['id']}/seeds?format=csv")
    assert response.headers["content-type"].startswith("text/csv")
    assert f'filename="sweep-{job["id"]}.csv"' in response.headers["content-disposition"]
    rows = list(csv.DictReader(io.StringIO(response.text)))
    assert len(rows) == len(table["rows"]) and list(rows[0]) == table["columns"]
    for got, want in zip(rows, table["rows"], strict=True):
        for key, value in want.items():
            if value is None:
                assert got[key] == ""
            elif isinstance(value, bool):
                assert got[key] == str(value)
            elif isinstance(value, float):
                assert float(got[key]) == value  # every digit kept
            else:
                assert got[key] == str(value)


def test_bad_seed_requests_name_the_field(client: TestClient) -> None:
    job = _sweep(client, [short_target()], ["los"], [0, 1])
    url = f"/api/jobs/{job['id']}/runs"
    for body, path in (
        ({"planner": "apf", "seed": 0}, "planner"),
        ({"planner": "los", "seed": 5}, "seed"),
        ({"mission": 3, "planner": "los", "seed": 0}, "mission"),
        ({"planner": "los", "seed": -1}, "seed"),
        ({"planner": "los", "seed": 0, "extra": 1}, "extra"),
    ):
        response = client.post(url, json=body)
        assert response.status_code == 422, (body, response.json())
        assert response.json()["detail"][0]["path"] == path, response.json()
    assert client.post("/api/jobs/j_nope/runs", json={"planner": "los", "seed": 0}).status_code == 404
    assert client.get("/api/jobs/j_nope/seeds").status_code == 404
    optimisation = client.post("/api/jobs", json={"kind": "optimize", "mission": short_target(),
                                                  "population": 4, "iterations": 1, "episodes": 1})
    job_id = optimisation.json()["id"]
    assert client.post(f"/api/jobs/{job_id}/runs", json={"planner": "los", "seed": 0}).status_code == 409
    assert client.get(f"/api/jobs/{job_id}/seeds?format=csv").status_code == 409
    over = wait_until_over(client, f"/api/jobs/{job_id}")
    assert over["title"].startswith("aco_pso rules for target-following: population 4 x 1 iterations")


def test_a_rule_set_is_renamed_in_its_list_and_its_document(client: TestClient) -> None:
    document = json.loads((RULES / "wall_following.aco_pso.json").read_text())
    rules_id = client.post("/api/rules", json=document).json()["id"]
    before = client.get(f"/api/rules/{rules_id}").json()
    response = client.patch(f"/api/rules/{rules_id}", json={"name": "canal rules, tuned 24 Dec"})
    assert response.status_code == 200
    assert response.json()["name"] == "canal rules, tuned 24 Dec"
    listed = {item["id"]: item["name"] for item in client.get("/api/rules").json()["items"]}
    assert listed[rules_id] == "canal rules, tuned 24 Dec"
    stored = client.get(f"/api/rules/{rules_id}").json()
    assert stored == {**before, "name": "canal rules, tuned 24 Dec"}  # the rest as it was
    for bad in ("", "a\u202eb", "x" * 10_000):
        response = client.patch(f"/api/rules/{rules_id}", json={"name": bad})
        assert response.status_code in (413, 422) and response.json()["detail"][0]["path"] == "name"
    assert client.patch("/api/rules/rs_nope", json={"name": "x"}).status_code == 404
