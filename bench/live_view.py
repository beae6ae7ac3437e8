"""The live view under a streaming run: scene updates per second delivered to one client, and the
server's CPU while a run plays at 20 frames/s with the evidential grid changing.

Starts ``auv-studio serve`` in a subprocess, flies the canal example (650 s of mission) on it, opens
one websocket through the app's relay (``/viser``, as the browser does), then for ``--seconds`` each:

- idle: the client connected, nothing playing (the baseline);
- playing at 1x and at 10x (at 10x the grid gains new evidence ten times a second);
- a live run of the canal at 10x shown in the same scene (flown by the service as it streams).

"updates/s" counts the vehicle's pose updates the client received (one per rendered frame), "grid
tiles/s" the grid images, "MB/s" the bytes; "server CPU" is the service process's user + system time
over the wall time (viser's thread included), in % of one core.

    .venv/bin/python bench/live_view.py [--seconds 10]
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import time
from pathlib import Path

import msgspec
import zstandard
from served_studio import CANAL, ServedStudio, served_studio
from websockets.asyncio.client import connect


def _cpu_s(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _decode(frame: bytes) -> list[dict]:
    inner_size = int.from_bytes(frame[0:8], "little")
    compressed = int.from_bytes(frame[8:16], "little")
    inner = zstandard.ZstdDecompressor().decompress(frame[16 : 16 + compressed], max_output_size=inner_size)
    return msgspec.msgpack.decode(inner)["messages"]


async def _measure(ws, seconds: float, pid: int) -> tuple[float, float, float, float]:
    updates = tiles = 0
    nbytes = 0
    cpu0, started = _cpu_s(pid), time.perf_counter()
    deadline = started + seconds
    while (left := deadline - time.perf_counter()) > 0:
        try:
            frame = await asyncio.wait_for(ws.recv(), timeout=left)
        except TimeoutError:
            break
        nbytes += len(frame)
        for m in _decode(frame):
            name = str(m.get("name", ""))
            if name == "/run/vehicle" and m.get("type") == "SetPositionMessage":
                updates += 1
            elif name.startswith("/run/grid/"):
                tiles += 1
    wall = time.perf_counter() - started
    return updates / wall, tiles / wall, nbytes / wall / 1e6, 100.0 * (_cpu_s(pid) - cpu0) / wall


async def _run(studio: ServedStudio, run_id: str, seconds: float) -> None:
    port, pid = studio.port, studio.pid
    async with connect(
        f"ws://127.0.0.1:{port}/viser", subprotocols=["viser-v1.1.1"], max_size=None, compression=None
    ) as ws:
        # a browser's viser client sends its camera first: from then on viser (and the studio) count it
        await ws.send(msgspec.msgpack.encode({
            "type": "ViewerCameraMessage", "wxyz": [1.0, 0.0, 0.0, 0.0], "position": [0.0, 0.0, 50.0],
            "fov": 1.0, "near": 0.01, "far": 1000.0, "image_height": 480, "image_width": 640,
            "look_at": [0.0, 0.0, 0.0], "up_direction": [0.0, 0.0, 1.0]}))
        await asyncio.sleep(1.0)
        while True:  # drain the initial scene
            try:
                await asyncio.wait_for(ws.recv(), timeout=0.5)
            except TimeoutError:
                break
        print(f"{'phase':<22}{'updates/s':>11}{'grid tiles/s':>14}{'MB/s':>8}{'server CPU %':>14}")
        rate, tiles, mb, cpu = await _measure(ws, seconds, pid)
        print(f"{'idle (baseline)':<22}{rate:>11.1f}{tiles:>14.1f}{mb:>8.2f}{cpu:>14.1f}")
        for speed in (1, 10):
            studio.api("POST", "/api/live/play", {"run_id": run_id, "speed": speed})
            await asyncio.sleep(0.5)
            rate, tiles, mb, cpu = await _measure(ws, seconds, pid)
            print(f"{f'playing at {speed}x':<22}{rate:>11.1f}{tiles:>14.1f}{mb:>8.2f}{cpu:>14.1f}")
        live = studio.api("POST", "/api/runs", {"mission": json.loads(CANAL.read_text()), "live": True,
                                                "speed": 10, "session_id": "default"})
        await asyncio.sleep(0.5)
        rate, tiles, mb, cpu = await _measure(ws, seconds, pid)
        print(f"{'live run at 10x':<22}{rate:>11.1f}{tiles:>14.1f}{mb:>8.2f}{cpu:>14.1f}")
        studio.api("POST", f"/api/runs/{live['id']}/stop")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=10.0)
    args = parser.parse_args()
    with served_studio() as studio:
        run_id = studio.api("POST", "/api/runs", {"mission": json.loads(CANAL.read_text())})["id"]
        while (status := studio.api("GET", f"/api/runs/{run_id}")["status"]) in ("queued", "running"):
            time.sleep(0.2)
        if status != "succeeded":
            raise SystemExit(f"the canal run {status}")
        print(
            f"canal example run {run_id}; one client through /viser; {args.seconds:g} s per phase; "
            f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f}"
        )
        asyncio.run(_run(studio, run_id, args.seconds))


if __name__ == "__main__":
    main()
