"""``/api/jobs`` and ``/api/rules``: optimisation and sweep jobs in chunks, with progress, SSE, cancel,
idempotent submission and resume after a restart, checked against the same work done in-process."""

from __future__ import annotations

import json
import os
import re
import signal
import time
from typing import Any

import numpy as np
import pytest
from fastapi.testclient import TestClient

from missions.rules_file import inline_rules
from missions.schema import load_mission
from planner.rule_encoding import RuleEncoding
from planner.rule_optimisation import optimise_rules, training_seeds
from server.analysis.comparison import compare_planners
from server.jobs.tasks import optimisation_scenario
from tests.server.api_helpers import example, short_target, wait_until_over
from tests.server.conftest import Clients

SMALL = {"population": 6, "iterations": 4, "episodes": 1, "train_time_s": 20.0, "seed": 5}


def _reference(
    doc: dict[str, Any],
    method: str,
    population: int,
    iterations: int,
    episodes: int,
    train_time_s: float,
    seed: int,
) -> tuple[dict[str, Any], Any]:
    """The same optimisation in-process and uninterrupted."""
    mission = load_mission(doc)
    rules, result = optimise_rules(
        optimisation_scenario(mission, train_time_s),
        method=method,
        population=population,
        iterations=iterations,
        seeds=training_seeds(seed, episodes),
        rng=np.random.default_rng(seed),
    )
    return inline_rules(rules), result


def _optimize(client: TestClient, doc: dict[str, Any], **fields: Any) -> str:
    response = client.post("/api/jobs", json={"kind": "optimize", "mission": doc, **fields})
    assert response.status_code == 202, response.json()
    assert response.headers["location"] == f"/api/jobs/{response.json()['id']}"
    return str(response.json()["id"])


def test_an_optimisation_in_chunks_equals_the_uninterrupted_one(clients: Clients) -> None:
    client = clients.open(chunk_s=0.05)  # about one iteration per chunk: resumed from a checkpoint each time
    doc = short_target()
    job_id = _optimize(client, doc, method="pso", **SMALL)
    job = wait_until_over(client, f"/api/jobs/{job_id}")
    assert job["status"] == "succeeded", job["error"]
    rules, reference = _reference(doc, "pso", **SMALL)
    progress = job["progress"]
    assert progress["evaluations_done"] == progress["evaluations_total"] == 24 == reference.evaluations
    assert progress["history"] == reference.history[5::6].tolist()
    assert job["result"]["best_fitness"] == reference.cost
    stored = client.get(f"/api/rules/{job['result']['rules_id']}").json()
    assert stored["format"] == "auv-rules/1" and stored["rules"] == {**rules, "name": stored["rules"]["name"]}
    assert stored["provenance"]["evaluations"] == 24 and stored["provenance"]["method"] == "pso"
    # named by its method, its mission and when, not "pso-optimised" like every other
    assert re.fullmatch(rf"pso on {re.escape(doc['name'])}, \d{{4}}-\d\d-\d\d \d\d:\d\d UTC", stored["name"])
    listed = client.get("/api/rules").json()["items"]
    assert [r["id"] for r in listed] == [job["result"]["rules_id"]] and listed[0]["job_id"] == job_id

    # the optimised rules fly a run
    run_id = client.post("/api/runs", json={"mission": doc, "rules_id": stored_id(job)}).json()["id"]
    run = wait_until_over(client, f"/api/runs/{run_id}")
    assert (
        run["status"] == "succeeded" and run["planner"] == "pso_fuzzy" and run["rules_id"] == stored_id(job)
    )


def test_a_scoped_trust_region_job_equals_the_same_optimisation_in_process(client: TestClient) -> None:
    doc = short_target()
    job_id = _optimize(client, doc, method="aco_pso", tune="open_water", trust=0.2, **SMALL)
    job = wait_until_over(client, f"/api/jobs/{job_id}")
    assert job["status"] == "succeeded", job["error"]
    mission = load_mission(doc)
    rules, reference = optimise_rules(
        optimisation_scenario(mission, SMALL["train_time_s"]), method="aco_pso",
        population=SMALL["population"], iterations=SMALL["iterations"],
        seeds=training_seeds(SMALL["seed"], SMALL["episodes"]),
        rng=np.random.default_rng(SMALL["seed"]), encoding=RuleEncoding.for_scope("open_water"), trust=0.2)
    assert job["result"]["best_fitness"] == reference.cost
    stored = client.get(f"/api/rules/{stored_id(job)}").json()
    assert stored["rules"]["consequents"] == rules.consequents.tolist()
    assert (stored["provenance"]["tune"], stored["provenance"]["trust"]) == ("open_water", 0.2)
    bad = client.post("/api/jobs", json={"kind": "optimize", "mission": doc, "trust": 0.0, "tune": "most"})
    assert bad.status_code == 422
    assert {e["path"] for e in bad.json()["detail"]} >= {"trust", "tune"}


def test_a_job_with_a_clearance_margin_equals_the_same_optimisation_in_process(client: TestClient) -> None:
    """``clearance_margin_m``: the fitness's clearance term, as ``optimise_rules`` gives it in
    process (on a canal, whose banks are within the margin), and said so in the provenance; out of
    bounds refused at its path."""
    doc = example("canal_wall_following", max_time_s=40.0)
    job_id = _optimize(client, doc, method="pso", clearance_margin_m=6.0, **SMALL)
    job = wait_until_over(client, f"/api/jobs/{job_id}")
    assert job["status"] == "succeeded", job["error"]
    scenario = optimisation_scenario(load_mission(doc), SMALL["train_time_s"])
    plain_and_margin = [optimise_rules(scenario, method="pso", population=SMALL["population"],
                                       iterations=SMALL["iterations"],
                                       seeds=training_seeds(SMALL["seed"], SMALL["episodes"]),
                                       rng=np.random.default_rng(SMALL["seed"]), clearance_margin_m=margin)[1]
                        for margin in (None, 6.0)]
    assert job["result"]["best_fitness"] == plain_and_margin[1].cost != plain_and_margin[0].cost
    assert client.get(f"/api/rules/{stored_id(job)}").json()["provenance"]["clearance_margin_m"] == 6.0
    for margin in (-0.5, 20.5, "far"):
        body = {"kind": "optimize", "mission": doc, "clearance_margin_m": margin}
        bad = client.post("/api/jobs", json=body)
        assert bad.status_code == 422 and bad.json()["detail"][0]["path"] == "clearance_margin_m", bad.text


def test_a_job_trains_one_rule_set_on_several_stored_missions(client: TestClient) -> None:
    """``also_mission_ids``: the fitness is the (relative) mean over the missions, as in process; the
    provenance names them all; a mission of another task kind, or an unknown id, is refused at its index."""
    doc = short_target()
    other = {**short_target(), "name": "target-in-a-cross-current"}
    cross_current = {"kind": "uniform", "velocity_mps": [0.0, 0.3]}
    other["environment"] = {**other["environment"], "current": cross_current}
    other_id = client.post("/api/missions", json=other).json()["id"]
    job_id = _optimize(client, doc, method="pso", also_mission_ids=[other_id], **SMALL)
    job = wait_until_over(client, f"/api/jobs/{job_id}")
    assert job["status"] == "succeeded", job["error"]
    scenarios = [optimisation_scenario(load_mission(d), SMALL["train_time_s"]) for d in (doc, other)]
    _, reference = optimise_rules(scenarios, method="pso", population=SMALL["population"],
                                  iterations=SMALL["iterations"],
                                  seeds=training_seeds(SMALL["seed"], SMALL["episodes"]),
                                  rng=np.random.default_rng(SMALL["seed"]))
    assert job["result"]["best_fitness"] == reference.cost
    provenance = client.get(f"/api/rules/{stored_id(job)}").json()["provenance"]
    assert [m["mission_name"] for m in provenance["also_trained_on"]] == ["target-in-a-cross-current"]
    canal_id = client.post("/api/missions", json=example("canal_wall_following")).json()["id"]
    for ids, path in (([other_id, canal_id], "also_mission_ids[1]"), (["m_nope"], "also_mission_ids[0]")):
        bad = client.post("/api/jobs", json={"kind": "optimize", "mission": doc, "also_mission_ids": ids})
        assert bad.status_code == 422, bad.text
        assert path in [e["path"] for e in bad.json()["detail"]]


def stored_id(job: dict[str, Any]) -> str:
    return str(job["result"]["rules_id"])


def test_progress_streams_as_server_sent_events(client: TestClient) -> None:
    job_id = _optimize(client, short_target(), method="aco_pso", **SMALL)
    events: list[tuple[str, dict[str, Any]]] = []
    with client.stream("GET", f"/api/jobs/{job_id}/events") as stream:
        assert stream.headers["content-type"].startswith("text/event-stream")
        kind = ""
        for line in stream.iter_lines():
            if line.startswith("event: "):
                kind = line.removeprefix("event: ")
            elif line.startswith("data: "):
                events.append((kind, json.loads(line.removeprefix("data: "))))
    assert events[-1][0] == "status" and events[-1][1]["status"] == "succeeded"
    assert all(kind == "progress" for kind, _ in events[:-1])
    done = [body["progress"]["evaluations_done"] for _, body in events]
    assert done == sorted(done) and done[-1] == 24
    assert client.get(f"/api/jobs/{job_id}/events").status_code == 200  # over: one status event, then closed
    assert client.get("/api/jobs/j_nope/events").status_code == 404


def test_cancel_stops_a_running_job_within_two_seconds(client: TestClient) -> None:
    job_id = _optimize(
        client, short_target(), method="aco_pso", population=6, iterations=500, episodes=1, train_time_s=20.0
    )
    deadline = time.monotonic() + 60
    while client.get(f"/api/jobs/{job_id}").json()["progress"]["evaluations_done"] == 0:
        assert time.monotonic() < deadline
        time.sleep(0.05)
    cancelled = client.delete(f"/api/jobs/{job_id}")
    assert cancelled.status_code == 200 and cancelled.json()["status"] == "cancelled"
    frozen = client.get(f"/api/jobs/{job_id}").json()
    time.sleep(2.0)
    later = client.get(f"/api/jobs/{job_id}").json()
    assert later["status"] == "cancelled" and later["progress"] == frozen["progress"]
    assert later["progress"]["evaluations_done"] < later["progress"]["evaluations_total"]
    assert client.post(f"/api/jobs/{job_id}/resume").status_code == 409
    assert client.delete(f"/api/jobs/{job_id}").status_code == 204
    assert client.get(f"/api/jobs/{job_id}").status_code == 404


def test_an_interrupted_job_resumes_and_finishes_as_if_never_stopped(clients: Clients) -> None:
    doc = short_target()
    fields = {"population": 6, "iterations": 40, "episodes": 1, "train_time_s": 20.0, "seed": 2}
    first = clients.open(chunk_s=0.05)
    job_id = _optimize(first, doc, method="aco", **fields)
    deadline = time.monotonic() + 60
    while first.get(f"/api/jobs/{job_id}").json()["progress"]["evaluations_done"] == 0:
        assert time.monotonic() < deadline
        time.sleep(0.02)
    clients.close(first)  # the service stops mid-job

    second = clients.open(chunk_s=0.05)
    job = second.get(f"/api/jobs/{job_id}").json()
    assert job["status"] == "interrupted"
    assert 0 < job["progress"]["evaluations_done"] < 240
    assert second.post(f"/api/jobs/{job_id}/resume").status_code == 202
    job = wait_until_over(second, f"/api/jobs/{job_id}")
    assert job["status"] == "succeeded"
    _, reference = _reference(doc, "aco", **fields)
    assert job["progress"]["evaluations_done"] == reference.evaluations == 240
    assert job["result"]["best_fitness"] == reference.cost
    assert job["progress"]["history"] == reference.history[5::6].tolist()


@pytest.mark.slow  # its own process pool, killed and rebuilt
def test_a_killed_worker_leaves_its_job_interrupted_and_resumable(clients: Clients) -> None:
    """F5: kill -9 of one worker broke the pool and failed every job in flight (resume: 409). Now
    the job is left interrupted, the pool is rebuilt, and the resumed job ends as if never stopped."""
    doc = short_target()
    fields = {"population": 6, "iterations": 40, "episodes": 1, "train_time_s": 20.0, "seed": 2}
    client = clients.open(inject=None, chunk_s=0.05)  # the service's own pool, as `serve` makes it
    job_id = _optimize(client, doc, method="aco", **fields)
    deadline = time.monotonic() + 120
    while client.get(f"/api/jobs/{job_id}").json()["progress"]["evaluations_done"] == 0:
        assert time.monotonic() < deadline
        time.sleep(0.02)
    runner = client.app.state.studio.runner  # type: ignore[attr-defined]
    broken = runner.executor
    for pid in list(broken._processes):  # every worker of the pool: whichever flies the chunk
        os.kill(pid, signal.SIGKILL)
    job = wait_until_over(client, f"/api/jobs/{job_id}")
    assert job["status"] == "interrupted", job
    assert runner.executor is not broken  # a new pool for the work that follows
    assert client.post(f"/api/jobs/{job_id}/resume").status_code == 202
    job = wait_until_over(client, f"/api/jobs/{job_id}")
    assert job["status"] == "succeeded"
    _, reference = _reference(doc, "aco", **fields)
    assert job["result"]["best_fitness"] == reference.cost


def test_idempotency_key_returns_the_same_job(client: TestClient) -> None:
    body = {"kind": "optimize", "mission": short_target(), **SMALL}
    key = {"Idempotency-Key": "try-1"}
    first = client.post("/api/jobs", json=body, headers=key)
    again = client.post("/api/jobs", json=body, headers=key)
    assert first.status_code == again.status_code == 202
    assert again.json()["id"] == first.json()["id"] and again.headers["idempotent-replayed"] == "true"
    other = client.post("/api/jobs", json={**body, "seed": 9}, headers=key)
    assert other.status_code == 409
    assert len(client.get("/api/jobs").json()["items"]) == 1
    wait_until_over(client, f"/api/jobs/{first.json()['id']}")


def test_a_sweep_equals_the_comparison_done_in_process(client: TestClient) -> None:
    target = short_target()
    canal = example("canal_wall_following", max_time_s=60.0)
    canal_id = client.post("/api/missions", json=canal).json()["id"]
    planners = ["fixed_fuzzy", "apf", "los"]
    response = client.post(
        "/api/jobs", json={"kind": "sweep", "missions": [canal_id, target], "planners": planners, "seeds": 10}
    )
    assert response.status_code == 202
    job = wait_until_over(client, f"/api/jobs/{response.json()['id']}")
    assert job["status"] == "succeeded", job["error"]
    assert job["progress"]["evaluations_done"] == job["progress"]["evaluations_total"] == 2 * 3 * 10
    result = job["result"]
    assert result["seeds"] == list(range(10))
    for entry, doc, mission_id in zip(result["missions"], (canal, target), (canal_id, None), strict=True):
        assert entry["mission_id"] == mission_id
        expected = compare_planners(load_mission(doc), planners, list(range(10)))
        for got, want in zip(entry["planners"], expected, strict=True):
            assert got["planner"] == want.planner
            assert got["per_seed"] == want.per_seed
            assert got["median"] == want.median and got["p_value_vs_fixed"] == want.p_value_vs_fixed


def test_bad_job_requests_name_the_field(client: TestClient) -> None:
    doc = short_target()
    cases: list[tuple[dict[str, Any], str]] = [
        ({"kind": "optimize", "mission": doc, "population": 2}, "population"),
        ({"kind": "optimize", "mission": doc, "method": "ga"}, "method"),
        ({"kind": "optimize", "mission": doc, "population": 200, "iterations": 1000, "episodes": 10}, ""),
        ({"kind": "optimize", "mission_id": "m_nope"}, "mission_id"),
        ({"kind": "optimize", "mission": doc, "train_time_s": float("nan")}, "train_time_s"),
        ({"kind": "sweep", "missions": [], "planners": ["los"], "seeds": 2}, "missions"),
        ({"kind": "sweep", "missions": [doc], "planners": ["los", "los"], "seeds": 2}, ""),
        (  # no bundled rule set for route tasks
            {"kind": "sweep", "missions": [example("cluttered_transit")], "planners": ["pso_fuzzy"],
             "seeds": 2},
            "missions[0].planner.rules",
        ),
        ({"kind": "sweep", "missions": [doc], "planners": ["los"], "seeds": 0}, "seeds"),
        (
            {"kind": "sweep", "missions": [doc], "planners": ["los"], "seeds": 2, "rules": {"los": "rs_x"}},
            "rules.los",
        ),
        ({"kind": "dance"}, ""),  # the object whose discriminator is wrong, as for missions
    ]
    for body, path in cases:
        response = client.post(
            "/api/jobs", content=json.dumps(body).encode(), headers={"content-type": "application/json"}
        )
        assert response.status_code == 422, (body, response.text)
        assert path in [e["path"] for e in response.json()["detail"]], (path, response.json())
    assert client.get("/api/jobs").json()["items"] == []


def test_rule_sets_upload_and_validation(client: TestClient) -> None:
    job_id = _optimize(client, short_target(), method="pso", **SMALL)
    job = wait_until_over(client, f"/api/jobs/{job_id}")
    document = client.get(f"/api/rules/{stored_id(job)}").json()
    uploaded = client.post("/api/rules", json=document)
    assert uploaded.status_code == 201 and uploaded.json()["planner_kind"] == "pso_fuzzy"
    assert client.get(f"/api/rules/{uploaded.json()['id']}").json() == document
    broken = json.loads(json.dumps(document))
    broken["rules"]["widths"][0][0] = -1.0
    response = client.post("/api/rules", json=broken)
    assert response.status_code == 422 and response.json()["detail"][0]["path"] == "rules.widths[0][0]"
    assert client.delete(f"/api/rules/{uploaded.json()['id']}").status_code == 204
    assert client.get(f"/api/rules/{uploaded.json()['id']}").status_code == 404
