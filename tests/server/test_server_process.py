"""The real thing: ``auv-studio serve`` as a process, killed with SIGKILL mid-job and started again.

Missions and finished runs must survive intact, the job must say ``interrupted``, resuming it must
finish it with exactly the result an uninterrupted job gets, and the killed service must not leave
worker processes behind.
"""

from __future__ import annotations

import math
import signal
import socket
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.server.api_helpers import Service, example, short_target

# about ten seconds of work: long enough to be killed in the middle of it
JOB = {
    "kind": "optimize",
    "method": "aco_pso",
    "population": 10,
    "iterations": 200,
    "episodes": 1,
    "train_time_s": 120.0,
    "seed": 4,
}
TOTAL = 10 * 200


@pytest.fixture
def services() -> Iterator[list[Service]]:
    started: list[Service] = []
    yield started
    for service in started:
        service.kill_group()


@pytest.mark.slow
def test_kill_9_mid_job_then_restart_and_resume(tmp_path: Path, services: list[Service]) -> None:
    data, log = tmp_path / "data", tmp_path / "service.log"
    first = Service(data, log)
    services.append(first)
    mission = first.http.post("/api/missions", json=short_target()).json()
    run_id = first.http.post("/api/runs", json={"mission_id": mission["id"], "seed": 7}).json()["id"]
    run = first.wait_until_over(f"/api/runs/{run_id}")
    assert run["status"] == "succeeded"
    canal = first.http.post("/api/missions", json=example("canal_wall_following")).json()
    job_id = first.http.post("/api/jobs", json={**JOB, "mission_id": canal["id"]}).json()["id"]
    deadline = time.monotonic() + 120
    while True:
        job = first.http.get(f"/api/jobs/{job_id}").json()
        if job["progress"]["evaluations_done"] > 0:
            break
        assert job["status"] in ("queued", "running") and time.monotonic() < deadline
        time.sleep(0.05)
    assert job["status"] == "running"

    first.process.send_signal(signal.SIGKILL)  # the service alone: its workers must notice and go
    first.process.wait(timeout=30)
    deadline = time.monotonic() + 15
    while first.group_alive():
        assert time.monotonic() < deadline, "worker processes outlived the killed service"
        time.sleep(0.2)

    second = Service(data, log)
    services.append(second)
    assert second.http.get(f"/api/missions/{mission['id']}").json() == mission
    assert second.http.get(f"/api/runs/{run_id}").json() == run
    interrupted = second.http.get(f"/api/jobs/{job_id}").json()
    assert interrupted["status"] == "interrupted"
    assert 0 < interrupted["progress"]["evaluations_done"] < TOTAL
    assert second.http.post(f"/api/jobs/{job_id}/resume").status_code == 202
    resumed = second.wait_until_over(f"/api/jobs/{job_id}")
    assert resumed["status"] == "succeeded", resumed["error"]
    assert resumed["progress"]["evaluations_done"] == TOTAL

    fresh_id = second.http.post("/api/jobs", json={**JOB, "mission_id": canal["id"]}).json()["id"]
    fresh = second.wait_until_over(f"/api/jobs/{fresh_id}")
    assert fresh["status"] == "succeeded"
    assert resumed["result"]["best_fitness"] == fresh["result"]["best_fitness"]
    assert resumed["progress"]["history"] == fresh["progress"]["history"]
    rules = [
        second.http.get(f"/api/rules/{job['result']['rules_id']}").json()["rules"] for job in (resumed, fresh)
    ]
    # the same rules; their names say when each job finished (the two may straddle a minute)
    assert [{k: v for k, v in r.items() if k != "name"} for r in rules] == [
        {k: v for k, v in rules[1].items() if k != "name"}] * 2
    assert all(r["name"].startswith("aco_pso on ") for r in rules)

    second.process.send_signal(signal.SIGTERM)  # a clean stop (uvicorn re-raises the signal once done)
    assert second.process.wait(timeout=30) in (0, -signal.SIGTERM)
    deadline = time.monotonic() + 15
    while second.group_alive():
        assert time.monotonic() < deadline, "worker processes outlived the stopped service"
        time.sleep(0.2)


def _closed_after_s(sock: socket.socket, trickle: list[bytes], every_s: float) -> float:
    """Send ``trickle`` a piece every ``every_s``; seconds until the service closes the socket."""
    started = time.monotonic()
    sock.settimeout(every_s)
    for piece in trickle:
        try:
            sock.sendall(piece)
            if sock.recv(4096) == b"":
                return time.monotonic() - started
        except TimeoutError:
            continue
        except (BrokenPipeError, ConnectionResetError):
            return time.monotonic() - started
    return math.inf


@pytest.mark.slow
def test_headers_sent_too_slowly_are_cut_off(tmp_path: Path, services: list[Service]) -> None:
    """F10: a connection could take forever over its headers (slowloris). Now it has
    ``--header-timeout`` seconds for them; a slow body and normal requests are not affected."""
    service = Service(tmp_path / "data", tmp_path / "service.log", ["--header-timeout", "1.5"])
    services.append(service)
    with socket.create_connection(("127.0.0.1", service.port)) as sock:  # a header line every 0.4 s
        trickle = [b"GET /api/health HTTP/1.1\r\nHost: 127.0.0.1\r\n", *[b"X-Slow: yes\r\n"] * 20]
        closed_s = _closed_after_s(sock, trickle, 0.4)
    assert 1.4 < closed_s < 3.5, closed_s
    with socket.create_connection(("127.0.0.1", service.port)) as sock:  # headers at once, a slow body
        sock.sendall(b"POST /api/missions/validate HTTP/1.1\r\nHost: 127.0.0.1\r\n"
                     b"Content-Type: application/json\r\nContent-Length: 2\r\n\r\n")
        time.sleep(2.5)
        sock.sendall(b"{}")
        sock.settimeout(10)
        assert sock.recv(4096).startswith(b"HTTP/1.1 422")  # answered, not cut off
    assert service.http.get("/api/health").status_code == 200
    assert b"no request headers within 1.5 s" in (tmp_path / "service.log").read_bytes()
