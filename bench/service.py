"""The service under load: req/s and latency percentiles with 16 concurrent clients on loopback.

Starts ``auv-studio serve`` (one uvicorn worker, local executor, a temporary data folder) as a
subprocess, stores the canal example, then drives keep-alive HTTP/1.1 connections from this process
for a few seconds per case:

- ``GET /api/health``: the baseline, the cheapest route through the same stack;
- ``GET /api/missions/{id}`` of the canal example;
- ``POST /api/missions/validate`` of the canal example (parse, validate, compile).

Each case is measured idle and again while optimisation jobs keep every worker busy. The load
generator is a minimal asyncio client (raw sockets, no HTTP library) so it takes as little of the two
cores as possible from the server; it shares the machine with it, as a local browser or script does.

    .venv/bin/python bench/service.py [--seconds 5] [--clients 16]
"""

from __future__ import annotations

import argparse
import asyncio
import os
import time
from pathlib import Path

import numpy as np
from served_studio import CANAL, served_studio


async def _client(port: int, request: bytes, until: float, latencies: list[float], errors: list[int]) -> None:
    reader, writer = await asyncio.open_connection("127.0.0.1", port)
    try:
        while time.perf_counter() < until:
            started = time.perf_counter()
            writer.write(request)
            head = await reader.readuntil(b"\r\n\r\n")
            status = int(head[9:12])
            length = 0
            for line in head.split(b"\r\n"):
                if line[:15].lower() == b"content-length:":
                    length = int(line[15:])
            await reader.readexactly(length)
            latencies.append(time.perf_counter() - started)
            if status >= 400:
                errors.append(status)
    finally:
        writer.close()


def _group_cpu_s(pgid: int, exclude: int) -> float:
    """CPU seconds (user + system) used so far by the processes of group ``pgid`` except ``exclude``."""
    total = 0.0
    tick = os.sysconf("SC_CLK_TCK")
    for entry in os.listdir("/proc"):
        if not entry.isdigit() or int(entry) == exclude:
            continue
        try:
            fields = Path(f"/proc/{entry}/stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[2]) == pgid:  # field 5 of stat: the process group
            total += (int(fields[11]) + int(fields[12])) / tick
    return total


def _http(method: str, path: str, body: bytes = b"") -> bytes:
    head = f"{method} {path} HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: keep-alive\r\n"
    if body:
        head += f"Content-Type: application/json\r\nContent-Length: {len(body)}\r\n"
    return head.encode() + b"\r\n" + body


async def _drive(port: int, request: bytes, clients: int, seconds: float) -> tuple[float, float, float, int]:
    latencies: list[float] = []
    errors: list[int] = []
    warm_until = time.perf_counter() + 0.5
    await asyncio.gather(*(_client(port, request, warm_until, [], []) for _ in range(clients)))
    started = time.perf_counter()
    until = started + seconds
    await asyncio.gather(*(_client(port, request, until, latencies, errors) for _ in range(clients)))
    elapsed = time.perf_counter() - started
    ms = np.array(latencies) * 1e3
    return len(latencies) / elapsed, float(np.percentile(ms, 50)), float(np.percentile(ms, 99)), len(errors)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=5.0)
    parser.add_argument("--clients", type=int, default=16)
    args = parser.parse_args()
    try:
        import uvloop

        uvloop.install()
        client_loop = "uvloop"
    except ImportError:
        client_loop = "asyncio"

    with served_studio() as studio:
        port = studio.port
        canal = CANAL.read_bytes()
        mission_id = studio.api("POST", "/api/missions", canal)["id"]
        cases = {
            "GET /api/health (baseline)": _http("GET", "/api/health"),
            "GET /api/missions/{id}": _http("GET", f"/api/missions/{mission_id}"),
            "POST /api/missions/validate": _http("POST", "/api/missions/validate", canal),
        }
        print(
            f"{args.clients} concurrent keep-alive clients on loopback, {args.seconds:g} s per case, "
            f"{os.cpu_count()} cores, client loop {client_loop}, load average {os.getloadavg()[0]:.2f}"
        )
        print(
            f"{'case':<32}{'load':<10}{'req/s':>9}{'p50 ms':>9}{'p99 ms':>9}{'errors':>8}{'worker cores':>14}"
        )
        for phase in ("idle", "job load"):
            if phase == "job load":
                job = {
                    "kind": "optimize",
                    "mission_id": mission_id,
                    "method": "aco_pso",
                    "population": 60,
                    "iterations": 150,
                    "episodes": 2,
                }
                for seed in range(2):  # one per worker
                    studio.api("POST", "/api/jobs", {**job, "seed": seed})
                deadline = time.monotonic() + 60
                while len(studio.api("GET", "/api/jobs?status=running")["items"]) < 2:
                    if time.monotonic() > deadline:
                        raise SystemExit("the jobs did not start")
                    time.sleep(0.2)
                time.sleep(3.0)  # workers past their start-up, kernels loaded, cores busy
            for name, request in cases.items():
                workers_before, started = _group_cpu_s(studio.pid, studio.pid), time.perf_counter()
                rate, p50, p99, errors = asyncio.run(_drive(port, request, args.clients, args.seconds))
                workers = (_group_cpu_s(studio.pid, studio.pid) - workers_before) / (
                    time.perf_counter() - started
                )
                print(f"{name:<32}{phase:<10}{rate:>9.0f}{p50:>9.2f}{p99:>9.2f}{errors:>8}{workers:>14.2f}")
        running = studio.api("GET", "/api/jobs?status=running")["items"]
        print(
            f"jobs still running at the end: {len(running)}; "
            f"evaluations done: {[j['progress']['evaluations_done'] for j in running]}; "
            f"load average {os.getloadavg()[0]:.2f}"
        )


if __name__ == "__main__":
    main()
