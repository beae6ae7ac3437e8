"""``auv-studio import``, ``export``, ``import-current`` and ``run --out`` on the globe: files in and
out, warnings and errors on stderr with exit code 2, never a traceback."""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path

import numpy as np
import pymap3d
import pytest
import xarray as xr

from missions.schema import load_mission
from server.cli import main

ROOT = Path(__file__).resolve().parents[3]
EXAMPLES = ROOT / "missions" / "examples"
SAMPLES = ROOT / "tests" / "missions" / "formats" / "samples"
CANAL = EXAMPLES / "canal_wall_following.json"


def test_import_a_plan_then_validate_it(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "inspection.json"
    assert main(["import", str(SAMPLES / "ardusub_inspection.plan"), "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert "warning: skipped items" in err and "3 waypoints, 2 obstacles" in err
    mission = load_mission(out)
    assert mission.name == "ardusub_inspection" and mission.origin is not None
    assert main(["validate", str(out)]) == 0


def test_import_over_a_base_mission_keeps_its_task(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    plan = tmp_path / "canal.plan"
    assert main(["export", str(CANAL), "--format", "qgc-plan", "--out", str(plan)]) == 0
    assert "walls are not written" in capsys.readouterr().err
    out = tmp_path / "again.json"
    assert main(["import", str(plan), "--into", str(CANAL), "--out", str(out)]) == 0
    again, canal = load_mission(out), load_mission(CANAL)
    assert again.task == canal.task and again.environment.walls == canal.environment.walls
    for a, b in zip(again.route.waypoints_m or [], canal.route.waypoints_m or [], strict=True):
        assert math.dist(a, b) < 1e-3


def test_import_with_an_origin_and_a_format(tmp_path: Path) -> None:
    out = tmp_path / "route.json"
    args = [
        "import",
        str(SAMPLES / "ardusub_route.waypoints"),
        "--format",
        "qgc-wpl",
        "--origin",
        "47.63,-122.258",
        "--name",
        "lake route",
        "--out",
        str(out),
    ]
    assert main(args) == 0
    mission = load_mission(out)
    assert (mission.origin.lat_deg, mission.origin.lon_deg) == (47.63, -122.258)  # type: ignore[union-attr]
    assert mission.name == "lake route"


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["import", "{samples}/ardusub_inspection.plan", "--format", "geojson"], "FeatureCollection"),
        (["import", "{samples}/ardusub_inspection.plan", "--origin", "95,0"], "--origin: origin latitude"),
        (["import", "{samples}/missing.plan"], "cannot read"),
        (["import", "{samples}/notes.kml"], "--format"),
        (["export", str(EXAMPLES / "cluttered_transit.json"), "--format", "geojson"], "no origin"),
    ],
)
def test_bad_input_is_one_clear_message(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], args: list[str], words: str
) -> None:
    argv = [a.replace("{samples}", str(SAMPLES)) for a in args] + ["--out", str(tmp_path / "x.out")]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert words in err and "Traceback" not in err
    assert not (tmp_path / "x.out").exists()


def test_export_to_stdout(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["export", str(CANAL), "--format", "moos"]) == 0
    assert "Behavior = BHV_Waypoint" in capsys.readouterr().out


def _forecast(path: Path) -> None:
    lat, lon = np.linspace(37.7, 37.95, 4), np.linspace(120.6, 121.0, 5)
    shape = (2, 4, 5)
    dims = ("time", "latitude", "longitude")
    xr.Dataset(
        {
            "uo": (
                dims,
                np.full(shape, 0.3),
                {"standard_name": "eastward_sea_water_velocity", "units": "m s-1"},
            ),
            "vo": (
                dims,
                np.full(shape, -0.2),
                {"standard_name": "northward_sea_water_velocity", "units": "m s-1"},
            ),
        },
        coords={
            "time": np.array(["2026-12-01T00", "2026-12-01T06"], dtype="datetime64[ns]"),
            "latitude": ("latitude", lat, {"units": "degrees_north"}),
            "longitude": ("longitude", lon, {"units": "degrees_east"}),
        },
    ).to_netcdf(path, engine="h5netcdf")


def test_import_current(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    forecast, out = tmp_path / "cmems.nc", tmp_path / "canal_forecast.json"
    _forecast(forecast)
    argv = [
        "import-current",
        str(forecast),
        "--mission",
        str(CANAL),
        "--start-time",
        "2026-12-01T03:00:00Z",
        "--out",
        str(out),
    ]
    assert main(argv) == 0
    current = load_mission(out).environment.current
    assert current.kind == "grid" and current.times_s == [0.0, 10800.0]
    assert np.allclose(current.u_north_mps, -0.2) and np.allclose(current.v_east_mps, 0.3)
    assert main([*argv[:4], "--start-time", "yesterday", "--out", str(out)]) == 2
    assert "--start-time must be an ISO 8601 time" in capsys.readouterr().err
    assert (
        main(
            [
                "import-current",
                str(forecast),
                "--mission",
                str(EXAMPLES / "cluttered_transit.json"),
                "--out",
                str(tmp_path / "y.json"),
            ]
        )
        == 2
    )
    assert "cannot import cmems.nc" in capsys.readouterr().err


def _short_canal(tmp_path: Path) -> Path:
    doc = json.loads(CANAL.read_text())
    doc["sim"]["max_time_s"] = 20.0
    path = tmp_path / "canal.json"
    path.write_text(json.dumps(doc))
    return path


def test_run_writes_the_track_on_the_globe(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    mission = _short_canal(tmp_path)
    csv_path, geojson_path = tmp_path / "track.csv", tmp_path / "track.geojson"
    assert main(["run", str(mission), "--quiet", "--out", str(csv_path)]) == 0
    capsys.readouterr()
    assert main(["run", str(mission), "--quiet", "--json", "--out", str(geojson_path)]) == 0
    assert json.loads(capsys.readouterr().out)["trajectory_geojson"] == str(geojson_path)
    rows = list(csv.DictReader(io.StringIO(csv_path.read_text())))
    feature = json.loads(geojson_path.read_text())
    assert feature["geometry"]["type"] == "LineString" and len(feature["geometry"]["coordinates"]) == len(
        rows
    )
    assert feature["properties"]["times_s"] == pytest.approx([float(r["t_s"]) for r in rows], abs=1e-3)
    for row, (lon, lat) in zip(rows[::20], feature["geometry"]["coordinates"][::20], strict=True):
        n, e, _ = pymap3d.geodetic2ned(float(row["lat_deg"]), float(row["lon_deg"]), 0.0, 37.8, 120.75, 0.0)
        assert math.dist((n, e), (float(row["north_m"]), float(row["east_m"]))) < 1e-3
        assert (lat, lon) == pytest.approx((float(row["lat_deg"]), float(row["lon_deg"])), abs=1e-8)
