"""Geodetic round trips and import/export latency (``--doc`` rewrites the table in docs/formats.md).

Round trips: random points within 10 km of random origins, local -> lat/lon -> local, by
``missions.geodetic`` beside two baselines: exporting on the tangent plane (pymap3d's
``ned2geodetic`` with down = 0, the obvious one-liner) and a flat-earth shortcut (degrees per metre
at the origin). Latency: median wall time of an export and of an import, beside parsing and
validating the same mission from its own JSON. It asserts nothing.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pymap3d
import xarray as xr

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench.doc_table import replace_between  # noqa: E402
from missions.formats import export_mission, import_mission  # noqa: E402
from missions.formats.netcdf_current import current_from_netcdf  # noqa: E402
from missions.geodetic import GeoFrame  # noqa: E402
from missions.schema import Mission, load_mission  # noqa: E402

DOC = ROOT / "docs" / "formats.md"
DOC_BEGIN, DOC_END = "<!-- table: bench/formats.py --doc -->", "<!-- end of table -->"


def _round_trips(rng: np.random.Generator, n_origins: int, n_points: int) -> dict[str, list[float]]:
    errors: dict[str, list[float]] = {"ours": [], "tangent plane": [], "flat earth": []}
    for _ in range(n_origins):
        lat0, lon0 = rng.uniform(-70, 70), rng.uniform(-180, 180)
        frame = GeoFrame(lat0, lon0)
        radius = 10_000.0 * np.sqrt(rng.uniform(0, 1, n_points))
        bearing = rng.uniform(0, 2 * np.pi, n_points)
        north, east = radius * np.cos(bearing), radius * np.sin(bearing)
        lat, lon = frame.to_geodetic(north, east)
        back = frame.to_local(lat, lon)
        errors["ours"] += np.hypot(back[0] - north, back[1] - east).tolist()
        lat_t, lon_t, _ = pymap3d.ned2geodetic(north, east, np.zeros_like(north), lat0, lon0, 0.0)
        back_t = frame.to_local(lat_t, lon_t)
        errors["tangent plane"] += np.hypot(back_t[0] - north, back_t[1] - east).tolist()
        m_per_deg_lat = 111_132.954 - 559.822 * math.cos(2 * math.radians(lat0))
        m_per_deg_lon = 111_412.84 * math.cos(math.radians(lat0))
        truth = frame.to_local(lat0 + north / m_per_deg_lat, lon0 + east / m_per_deg_lon)
        errors["flat earth"] += np.hypot(truth[0] - north, truth[1] - east).tolist()
    return errors


def _median_s(work: Callable[[], object], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        started = time.perf_counter()
        work()
        times.append(time.perf_counter() - started)
    return statistics.median(times)


def _long_plan_mission(n: int) -> Mission:
    theta = np.linspace(0, 6 * np.pi, n)
    waypoints = [[float(400 * t * math.cos(t)), float(400 * t * math.sin(t))] for t in theta]
    return Mission.model_validate(
        {
            "format": "auv-mission/1",
            "name": "spiral",
            "origin": {"lat_deg": 43.1, "lon_deg": 5.93},
            "start": {"position_m": [0, 0]},
            "route": {"waypoints_m": waypoints},
            "task": {"kind": "waypoints"},
            "grid": {"cell_m": 20.0},
        }
    )


def _forecast_bytes(times: int, side: int) -> bytes:
    lat, lon = np.linspace(37.5, 38.1, side), np.linspace(120.4, 121.1, side)
    rng = np.random.default_rng(0)
    dims = ("time", "depth", "latitude", "longitude")
    shape = (times, 3, side, side)
    stamps = np.datetime64("2026-12-01T00:00", "ns") + np.arange(times) * np.timedelta64(1, "h")
    return bytes(
        xr.Dataset(
            {
                "uo": (
                    dims,
                    rng.normal(0, 0.2, shape),
                    {"standard_name": "eastward_sea_water_velocity", "units": "m s-1"},
                ),
                "vo": (
                    dims,
                    rng.normal(0, 0.2, shape),
                    {"standard_name": "northward_sea_water_velocity", "units": "m s-1"},
                ),
            },
            coords={
                "time": stamps,
                "depth": ("depth", [0.5, 5.0, 10.0], {"positive": "down"}),
                "latitude": ("latitude", lat, {"units": "degrees_north"}),
                "longitude": ("longitude", lon, {"units": "degrees_east"}),
            },
        ).to_netcdf(engine="h5netcdf")
    )


def _latencies(repeats: int) -> list[tuple[str, float, float]]:
    """(what, seconds, baseline seconds: the same mission parsed and validated from its own JSON)."""
    rows = []
    canal = load_mission(ROOT / "missions" / "examples" / "canal_wall_following.json")
    spiral = _long_plan_mission(2000)
    for label, mission, format_name in (
        ("canal example, GeoJSON", canal, "geojson"),
        ("2000-waypoint route, QGC .plan", spiral, "qgc-plan"),
    ):
        own = json.dumps(mission.model_dump(mode="json", exclude_unset=True))
        baseline = _median_s(lambda own=own: load_mission(own), repeats)
        text = export_mission(mission, format_name).text
        rows.append(
            (
                f"export {label}",
                _median_s(lambda m=mission, f=format_name: export_mission(m, f), repeats),
                baseline,
            )
        )
        rows.append(
            (
                f"import {label}",
                _median_s(lambda t=text, f=format_name: import_mission(t, f), repeats),
                baseline,
            )
        )
    data = _forecast_bytes(24, 60)
    own = json.dumps(canal.model_dump(mode="json", exclude_unset=True))
    rows.append(
        (
            f"NetCDF current into the canal ({len(data) / 2**20:.1f} MB, 24 h x 3 depths x 60 x 60)",
            _median_s(lambda: current_from_netcdf(data, canal), repeats),
            _median_s(lambda: load_mission(own), repeats),
        )
    )
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--origins", type=int, default=20)
    parser.add_argument("--points", type=int, default=5000)
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--doc", action="store_true", help="rewrite the table in docs/formats.md")
    args = parser.parse_args()
    errors = _round_trips(np.random.default_rng(1), args.origins, args.points)
    lines = ["| round trip within 10 km | median | p99 | max |", "|---|---|---|---|"]
    for name, values in errors.items():
        p50, p99, top = np.percentile(values, [50, 99, 100])
        lines.append(f"| {name} | {p50:.2e} m | {p99:.2e} m | {top:.2e} m |")
    lines += [
        "",
        "| conversion | median | baseline: parse + validate the mission JSON | ratio |",
        "|---|---|---|---|",
    ]
    for label, seconds, baseline in _latencies(args.repeats):
        lines.append(
            f"| {label} | {1000 * seconds:.1f} ms | {1000 * baseline:.1f} ms | {seconds / baseline:.1f} |"
        )
    print("\n".join(lines))
    if args.doc:
        machine = (
            f"{platform.machine()}, {len(os.sched_getaffinity(0))} cores, {args.origins} origins x "
            f"{args.points} points, median of {args.repeats}"
        )
        replace_between(DOC, DOC_BEGIN, DOC_END, [f"Measured by `bench/formats.py --doc` ({machine}):", "",
                                                  *lines])
        print(f"wrote {DOC.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
