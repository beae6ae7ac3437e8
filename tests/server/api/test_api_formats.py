"""The formats over REST: import a file (422 at its path), export a stored or inline mission, read a
NetCDF current into a stored mission, and a run's track as GeoJSON and CSV with lat/lon."""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path

import numpy as np
import pymap3d
import xarray as xr
from fastapi.testclient import TestClient

from tests.server.api_helpers import example, wait_until_over

SAMPLES = Path(__file__).resolve().parents[2] / "missions" / "formats" / "samples"


def _stored(client: TestClient, doc: dict) -> str:
    response = client.post("/api/missions", json=doc)
    assert response.status_code == 201, response.text
    return str(response.json()["id"])


def test_import_a_plan_then_store_it(client: TestClient) -> None:
    body = (SAMPLES / "ardusub_inspection.plan").read_bytes()
    response = client.post(
        "/api/missions/import?format=qgc-plan&name=lake",
        content=body,
        headers={"Content-Type": "application/octet-stream"},
    )
    assert response.status_code == 200, response.text
    report = response.json()
    assert report["mission"]["name"] == "lake" and len(report["mission"]["route"]["waypoints_m"]) == 3
    assert any("command 178" in w for w in report["warnings"])
    assert client.post("/api/missions", json=report["mission"]).status_code == 201


def test_import_over_a_stored_mission_and_with_an_origin(client: TestClient) -> None:
    canal_id = _stored(client, example("canal_wall_following"))
    plan = client.get(f"/api/missions/{canal_id}/export?format=qgc-plan")
    assert plan.status_code == 200 and plan.headers["content-disposition"].endswith('.plan"')
    assert "walls are not written" in json.loads(plan.headers["x-export-warnings"])[0]
    back = client.post(
        f"/api/missions/import?format=qgc-plan&base_mission_id={canal_id}&origin=37.8,120.75",
        content=plan.content,
    ).json()["mission"]
    assert back["task"]["kind"] == "wall_following" and len(back["environment"]["walls"]) == 2


def test_bad_imports_are_422_at_the_path_in_the_file(client: TestClient) -> None:
    cases = [
        (
            "qgc-plan",
            b'{"fileType": "Plan", "mission": {"items": [{"type": "ComplexItem"}]}}',
            "mission.items[0].type",
        ),
        (
            "geojson",
            b'{"type": "FeatureCollection", "features": [{"type": "Feature", "properties": {"kind": "x"}, '
            b'"geometry": {"type": "Point", "coordinates": [1, 2]}}]}',
            "features[0].properties.kind",
        ),
        ("qgc-wpl", b"\xff\xfe not text", "line 1"),
        ("geojson", b"{not json", ""),
    ]
    for format_name, body, path in cases:
        response = client.post(f"/api/missions/import?format={format_name}&origin=1,2", content=body)
        assert response.status_code == 422, response.text
        assert response.json()["detail"][0]["path"] == path
    assert client.post("/api/missions/import?format=kml", content=b"x").status_code == 422
    bad_origin = client.post("/api/missions/import?format=geojson&origin=north", content=b"{}").json()
    assert bad_origin["detail"][0] == {
        "in": "query",
        "path": "origin",
        "message": bad_origin["detail"][0]["message"],
    }
    assert (
        client.post("/api/missions/import?format=geojson&base_mission_id=nope", content=b"{}").status_code
        == 422
    )


def test_export_inline_and_without_an_origin(client: TestClient) -> None:
    geojson = client.post("/api/missions/export?format=geojson", json=example("canal_wall_following"))
    assert geojson.status_code == 200 and geojson.headers["content-type"].startswith("application/geo+json")
    assert geojson.json()["type"] == "FeatureCollection"
    missing = client.post("/api/missions/export?format=moos", json=example("cluttered_transit"))
    assert missing.status_code == 422 and missing.json()["detail"][0]["path"] == "mission.origin"
    assert client.get("/api/missions/nope/export?format=geojson").status_code == 404


def test_a_netcdf_current_into_a_stored_mission(client: TestClient) -> None:
    canal_id = _stored(client, example("canal_wall_following"))
    lat, lon = np.linspace(37.7, 37.95, 4), np.linspace(120.6, 121.0, 5)
    dims = ("latitude", "longitude")
    data = bytes(
        xr.Dataset(
            {
                "u": (
                    dims,
                    np.full((4, 5), 0.25),
                    {"standard_name": "eastward_sea_water_velocity", "units": "m/s"},
                ),
                "v": (
                    dims,
                    np.full((4, 5), 0.05),
                    {"standard_name": "northward_sea_water_velocity", "units": "m/s"},
                ),
            },
            coords={
                "latitude": ("latitude", lat, {"units": "degrees_north"}),
                "longitude": ("longitude", lon, {"units": "degrees_east"}),
            },
        ).to_netcdf(engine="scipy")
    )
    response = client.post(f"/api/missions/{canal_id}/current", content=data)
    assert response.status_code == 200, response.text
    current = response.json()["mission"]["environment"]["current"]
    assert current["kind"] == "grid" and np.allclose(current["v_east_mps"], 0.25)
    bad = client.post(f"/api/missions/{canal_id}/current", content=b"CDF\x01broken")
    assert bad.status_code == 422 and "cannot read the NetCDF file" in bad.json()["detail"][0]["message"]
    assert client.post(f"/api/missions/{canal_id}/current?start_time=soon", content=data).status_code == 422


def test_a_runs_track_as_geojson_and_csv_with_lat_lon(client: TestClient) -> None:
    run = client.post("/api/runs", json={"mission": example("canal_wall_following", max_time_s=20.0)}).json()
    assert wait_until_over(client, f"/api/runs/{run['id']}")["status"] == "succeeded"
    feature = client.get(f"/api/runs/{run['id']}/trajectory?format=geojson")
    assert feature.status_code == 200 and feature.headers["content-type"].startswith("application/geo+json")
    rows = list(csv.DictReader(io.StringIO(client.get(f"/api/runs/{run['id']}/trajectory?format=csv").text)))
    coordinates = feature.json()["geometry"]["coordinates"]
    assert len(coordinates) == len(rows) == len(feature.json()["properties"]["times_s"])
    for row in rows[::25]:
        n, e, _ = pymap3d.geodetic2ned(float(row["lat_deg"]), float(row["lon_deg"]), 0.0, 37.8, 120.75, 0.0)
        assert math.dist((n, e), (float(row["north_m"]), float(row["east_m"]))) < 1e-3
    local = client.post("/api/runs", json={"mission": example("cluttered_transit", max_time_s=5.0)}).json()
    assert wait_until_over(client, f"/api/runs/{local['id']}")["status"] == "succeeded"
    assert client.get(f"/api/runs/{local['id']}/trajectory?format=geojson").status_code == 422
    header = client.get(f"/api/runs/{local['id']}/trajectory?format=csv").text.splitlines()[0]
    assert "lat_deg" not in header
