"""The chart in a real browser: import a QGroundControl plan, see its waypoints on the chart in
latitude and longitude over an offline basemap, drag one, read a NetCDF current in, run, and export
the mission and the track as GeoJSON."""

from __future__ import annotations

import io
import json
import math
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pymap3d
import pytest
import xarray as xr
from matplotlib import pyplot
from playwright.sync_api import Browser, Page

from tests.browser.session import ARTIFACTS
from tests.server.api_helpers import Service

pytestmark = pytest.mark.slow

SAMPLES = Path(__file__).resolve().parents[1] / "missions" / "formats" / "samples"
HOME = (47.632, -122.26)
ROUTE_ORANGE = (0xE8, 0x59, 0x0C)


def _tile_folder(root: Path) -> Path:
    """One plain 256 px PNG as every Web Mercator tile over the plan's area, at every zoom."""
    buffer = io.BytesIO()
    pyplot.imsave(buffer, np.full((256, 256, 3), 0.8), format="png")
    lat0, lat1, lon0, lon1 = 47.628, 47.640, -122.264, -122.250
    for z in range(0, 20):
        n = 2**z
        tile_x = [int((lon + 180) / 360 * n) for lon in (lon0, lon1)]
        tile_y = [
            int((1 - math.asinh(math.tan(math.radians(lat))) / math.pi) / 2 * n) for lat in (lat1, lat0)
        ]
        for x in range(tile_x[0], tile_x[1] + 1):
            for y in range(tile_y[0], tile_y[1] + 1):
                path = root / str(z) / str(x) / f"{y}.png"
                path.parent.mkdir(parents=True, exist_ok=True)
                path.write_bytes(buffer.getvalue())
    return root


@pytest.fixture
def mapped_service(tmp_path: Path) -> Iterator[Service]:
    tiles = _tile_folder(tmp_path / "tiles")
    started = Service(tmp_path / "data", tmp_path / "service.log", extra_args=["--tiles", str(tiles)])
    yield started
    started.kill_group()


def _waypoint_on_screen(page: Page, index: int) -> tuple[float, float]:
    x, y = page.evaluate(f"window.studioChart.project(...S.doc.route.waypoints_m[{index}])")
    box = page.locator("#chart").bounding_box()
    assert box is not None
    return box["x"] + x, box["y"] + y


def _pixel(page: Page, index: int, dy: float) -> list[int]:
    return page.evaluate(f"""(() => {{
        const chart = window.studioChart, [x, y] = chart.project(...S.doc.route.waypoints_m[{index}]);
        const r = chart.ratio || 1;
        return Array.from(chart.ctx.getImageData(Math.round(x * r), Math.round((y + {dy}) * r), 1, 1).data);
    }})()""")


def _forecast(path: Path) -> None:
    lat, lon = np.linspace(47.62, 47.65, 4), np.linspace(-122.27, -122.24, 5)
    dims = ("latitude", "longitude")
    xr.Dataset(
        {
            "uo": (
                dims,
                np.full((4, 5), 0.2),
                {"standard_name": "eastward_sea_water_velocity", "units": "m s-1"},
            ),
            "vo": (
                dims,
                np.full((4, 5), 0.1),
                {"standard_name": "northward_sea_water_velocity", "units": "m s-1"},
            ),
        },
        coords={
            "latitude": ("latitude", lat, {"units": "degrees_north"}),
            "longitude": ("longitude", lon, {"units": "degrees_east"}),
        },
    ).to_netcdf(path, engine="h5netcdf")


def test_import_a_plan_see_it_on_the_chart_run_and_export(
    mapped_service: Service, browser: Browser, tmp_path: Path
) -> None:
    http = mapped_service.http
    page = browser.new_page(viewport={"width": 1600, "height": 1000}, accept_downloads=True, bypass_csp=True)
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(f"http://127.0.0.1:{mapped_service.port}/")
    page.wait_for_function("document.getElementById('examples').children.length > 0")

    page.set_input_files("#import-file", str(SAMPLES / "ardusub_inspection.plan"))
    page.wait_for_function("S.doc && S.doc.route.waypoints_m.length === 3")
    page.wait_for_selector("#warnings li:has-text('command 178')")
    assert page.input_value("#field-name") == "ardusub_inspection"
    # on the chart: three numbered waypoints, a lat/lon graticule, the basemap's tiles
    page.wait_for_function("document.getElementById('chart').dataset.waypoints === '3'")
    page.wait_for_function("Number(document.getElementById('chart').dataset.tiles) > 0")
    assert page.get_attribute("#chart", "data-geodetic") == "true"
    for k in range(3):
        assert _pixel(page, k, -6)[:3] == list(ROUTE_ORANGE)  # the waypoint's marker is drawn where it is
    # the waypoint sits where the plan put it: its screen position, read back in the cursor's lat/lon
    north, east = page.evaluate("S.doc.route.waypoints_m[0]")
    lat, lon, _ = pymap3d.ned2geodetic(north, east, 0.0, *HOME, 0.0)
    assert (lat, lon) == pytest.approx((47.6335, -122.259), abs=1e-7)

    # drag the last waypoint 60 px east on the chart
    x, y = _waypoint_on_screen(page, 2)
    before = page.evaluate("S.doc.route.waypoints_m[2].slice()")
    page.mouse.move(x, y)
    page.mouse.down()
    page.mouse.move(x + 30, y, steps=3)
    page.mouse.move(x + 60, y, steps=3)
    page.mouse.up()
    after = page.evaluate("S.doc.route.waypoints_m[2]")
    scale = page.evaluate("window.studioChart.scale")
    assert (
        after[1] - before[1] == pytest.approx(60 / scale, rel=0.05) and abs(after[0] - before[0]) < 2 / scale
    )
    assert float(page.input_value("#wp-2-east")) == pytest.approx(after[1], abs=0.01)
    page.wait_for_selector("#save-state[data-state=unsaved]")

    page.select_option("#field-navigation-model", "dead_reckoning")  # the DVL and AHRS, not the truth
    page.wait_for_function("S.doc.navigation && S.doc.navigation.model === 'dead_reckoning'")
    page.fill("#field-sim-max_time_s", "60")
    page.dispatch_event("#field-sim-max_time_s", "change")
    page.wait_for_function("S.doc.sim && S.doc.sim.max_time_s === 60")
    page.click("#save")
    page.wait_for_selector("#save-state[data-state=saved]")
    stored = http.get("/api/missions").json()["items"]
    assert [m["name"] for m in stored] == ["ardusub_inspection"]

    # a NetCDF forecast becomes the mission's current, drawn as arrows
    forecast = tmp_path / "cmems.nc"
    _forecast(forecast)
    page.set_input_files("#import-current", str(forecast))
    page.wait_for_function("S.doc.environment?.current?.kind === 'grid'")
    page.wait_for_function("Number(document.getElementById('chart').dataset.arrows) > 10")
    page.click("#save")
    page.wait_for_selector("#save-state[data-state=saved]")

    page.click("#run")
    page.wait_for_function(
        "document.getElementById('run-status').textContent.startsWith('succeeded')", timeout=120_000
    )
    run_id = page.get_attribute("#run-status", "data-run-id")
    steps = http.get(f"/api/runs/{run_id}").json()["steps"]
    page.wait_for_function("document.getElementById('chart').dataset.tracks === '1'")
    # dead reckoning: the chart shows where the vehicle believed it was beside the truth
    assert page.get_attribute("#chart", "data-believed") == "1"

    with page.expect_download() as track_download:
        page.click("#export-track")
    track = json.loads(Path(track_download.value.path()).read_text())
    assert track["geometry"]["type"] == "LineString" and len(track["geometry"]["coordinates"]) == steps + 1

    page.select_option("#export-format", "geojson")
    with page.expect_download() as mission_download:
        page.click("#export")
    assert mission_download.value.suggested_filename == "ardusub_inspection.geojson"
    collection = json.loads(Path(mission_download.value.path()).read_text())
    route = next(f for f in collection["features"] if f["properties"]["kind"] == "route")
    lon, lat = route["geometry"]["coordinates"][2]
    moved = pymap3d.geodetic2ned(lat, lon, 0.0, *HOME, 0.0)
    assert math.dist(moved[:2], after) < 1e-3  # the dragged waypoint, exported where it was dropped
    # plot ticks carry the digits their step needs (0.61, 0.61, 0.61 was the optimise panel's axis)
    assert page.evaluate("[0.6100, 0.6105, 0.6110].map((t, _, a) => tickLabel(t, a))") == ["0.6100", "0.6105",
                                                                                            "0.6110"]
    assert page.evaluate("[0, 20, 40].map((t, _, a) => tickLabel(t, a))") == ["0", "20", "40"]
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    page.screenshot(path=str(ARTIFACTS / "studio-chart.png"))
    assert errors == []


def test_a_bad_file_is_listed_not_opened(service: Service, browser: Browser, tmp_path: Path) -> None:
    page = browser.new_page(viewport={"width": 1600, "height": 1000}, bypass_csp=True)
    page.goto(f"http://127.0.0.1:{service.port}/")
    page.wait_for_function("document.getElementById('examples').children.length > 0")
    bad = tmp_path / "survey.plan"
    bad.write_text(
        json.dumps(
            {"fileType": "Plan", "mission": {"items": [{"type": "ComplexItem", "complexItemType": "survey"}]}}
        )
    )
    page.set_input_files("#import-file", str(bad))
    page.wait_for_selector("#errors li:has-text('mission.items[0].type')")
    assert page.evaluate("S.doc") is None
    # a mission without an origin charts in metres
    page.click("li[data-example=cluttered_transit]")
    page.wait_for_function("document.getElementById('chart').dataset.geodetic === 'false'")
    assert int(page.get_attribute("#chart", "data-waypoints") or 0) > 0
    # giving it an origin in the editor puts it on the globe; clearing both takes it off again
    for field, value in (("#field-origin-lat_deg", "43.1"), ("#field-origin-lon_deg", "5.93")):
        page.fill(field, value)
        page.dispatch_event(field, "change")
    page.wait_for_function("document.getElementById('chart').dataset.geodetic === 'true'")
    assert page.evaluate("S.doc.origin") == {"lat_deg": 43.1, "lon_deg": 5.93}
    for field in ("#field-origin-lat_deg", "#field-origin-lon_deg"):
        page.fill(field, "")
        page.dispatch_event(field, "change")
    page.wait_for_function("document.getElementById('chart').dataset.geodetic === 'false'")
    assert page.evaluate("S.doc.origin === undefined")
