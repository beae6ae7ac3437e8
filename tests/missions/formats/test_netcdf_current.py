"""CF-NetCDF currents: CMEMS- and HYCOM-shaped files (written here after the CF conventions and each
provider's product description) resample onto the mission's grid; a field linear in latitude and
longitude comes out exact at every node (bilinear interpolation reproduces it), times and the
depth layer are the ones asked for, land is zero and reported, and bad files say what is wrong."""

from __future__ import annotations

from datetime import UTC, datetime
from typing import Any

import numpy as np
import pymap3d
import pytest
import xarray as xr

from missions.errors import MissionError
from missions.formats.netcdf_current import current_from_netcdf
from missions.schema import Mission, load_mission
from tests.missions.formats.conftest import EXAMPLES

LAT0, LON0 = 37.80, 120.75  # the canal example's origin
TIMES = np.array(["2026-12-01T00:00", "2026-12-01T01:00", "2026-12-01T02:00"], dtype="datetime64[ns]")
DEPTHS = np.array([0.494, 2.646, 5.078, 7.93])


def _u(lat: Any, lon: Any, k: Any = 0, z: Any = 0) -> Any:
    """Eastward m/s: linear in latitude and longitude, steps of 0.1 per hour and 0.01 per layer."""
    return 0.2 + 3.0 * (lat - LAT0) - 2.0 * (lon - LON0) + 0.1 * k + 0.01 * z


def _v(lat: Any, lon: Any, k: Any = 0, z: Any = 0) -> Any:
    return -0.1 + 1.5 * (lon - LON0) - 0.5 * (lat - LAT0) + 0.05 * k - 0.02 * z


def _cmems(land: bool = False, **overrides: Any) -> bytes:
    """A CMEMS-like subset: uo/vo (time, depth, latitude, longitude), NetCDF-4."""
    lat = np.arange(37.70, 37.95, 1.0 / 12.0)
    lon = np.arange(120.60, 121.0, 1.0 / 12.0)
    k, z, la, lo = np.meshgrid(np.arange(3), np.arange(4), lat, lon, indexing="ij")
    u, v = _u(la, lo, k, z), _v(la, lo, k, z)
    if land:
        u[:, :, -1, -1] = np.nan
        v[:, :, -1, -1] = np.nan
    dims = ("time", "depth", "latitude", "longitude")
    dataset = xr.Dataset(
        {
            "uo": (dims, u, {"standard_name": "eastward_sea_water_velocity", "units": "m s-1"}),
            "vo": (dims, v, {"standard_name": "northward_sea_water_velocity", "units": "m s-1"}),
        },
        coords={
            "time": ("time", TIMES, {"standard_name": "time", "axis": "T"}),
            "depth": ("depth", DEPTHS, {"standard_name": "depth", "positive": "down", "units": "m"}),
            "latitude": ("latitude", lat, {"standard_name": "latitude", "units": "degrees_north"}),
            "longitude": ("longitude", lon, {"standard_name": "longitude", "units": "degrees_east"}),
        },
        attrs={
            "Conventions": "CF-1.6",
            "source": "test sample shaped like CMEMS GLOBAL_ANALYSISFORECAST_PHY",
        },
    )
    for name, change in overrides.items():
        dataset = change(dataset) if callable(change) else dataset.drop_vars(name)
    return bytes(dataset.to_netcdf(engine="h5netcdf"))


def _hycom() -> bytes:
    """A HYCOM-like file: water_u/water_v (time, depth, lat, lon), longitudes 0..360, NetCDF-3."""
    lat = np.arange(37.70, 37.95, 0.04)
    lon = np.arange(120.60, 121.0, 0.08)
    la, lo = np.meshgrid(lat, lon, indexing="ij")
    dims = ("time", "depth", "lat", "lon")
    u = (_u(la, lo) * 100.0)[None, None]  # cm/s, as some products give it
    v = (_v(la, lo) * 100.0)[None, None]
    dataset = xr.Dataset(
        {
            "water_u": (dims, u, {"standard_name": "eastward_sea_water_velocity", "units": "cm s-1"}),
            "water_v": (dims, v, {"standard_name": "northward_sea_water_velocity", "units": "cm s-1"}),
        },
        coords={
            "time": ("time", TIMES[:1]),
            "depth": ("depth", [0.0], {"positive": "down"}),
            "lat": ("lat", lat, {"units": "degrees_north"}),
            "lon": ("lon", lon, {"units": "degrees_east"}),
        },
    )
    return bytes(dataset.to_netcdf(engine="scipy"))


@pytest.fixture
def canal() -> Mission:
    return load_mission(EXAMPLES / "canal_wall_following.json")


def _node_lat_lon(current: Any) -> tuple[np.ndarray, np.ndarray]:
    rows, cols = np.shape(current.u_north_mps)[-2:]
    north = current.origin_m[0] + current.cell_m * np.arange(rows)
    east = current.origin_m[1] + current.cell_m * np.arange(cols)
    n, e = np.meshgrid(north, east, indexing="ij")
    lat, lon, _ = pymap3d.ned2geodetic(n, e, np.zeros_like(n), LAT0, LON0, 0.0)
    return lat, lon


def test_a_cmems_subset_resamples_exactly_in_space_and_time(canal: Mission) -> None:
    start = datetime(2026, 12, 1, 0, 30, tzinfo=UTC)
    imported = current_from_netcdf(_cmems(), canal, start=start)
    current = imported.mission.environment.current
    assert current.kind == "grid"
    assert current.times_s == [0.0, 1800.0]  # the start, then the first forecast after the mission's end
    u_north = np.asarray(current.u_north_mps)
    v_east = np.asarray(current.v_east_mps)
    lat, lon = _node_lat_lon(current)
    layer = 2  # 5.078 m, nearest the mission's 5 m
    np.testing.assert_allclose(v_east[0], _u(lat, lon, 0.5, layer), atol=2e-6)  # half-way 00:00 .. 01:00
    np.testing.assert_allclose(v_east[1], _u(lat, lon, 1, layer), atol=2e-6)
    np.testing.assert_allclose(u_north[1], _v(lat, lon, 1, layer), atol=2e-6)
    assert any("5.078 m" in w for w in imported.warnings)
    assert current.gust == canal.environment.current.gust  # the mission's gusts stay
    assert "2026-12-01T00:30:00+00:00" in imported.mission.description
    # the grid covers everything placed, with the margin
    rows, cols = u_north.shape[-2:]
    assert current.origin_m[0] <= -30.0 - 50.0 + 1e-6
    assert current.origin_m[0] + current.cell_m * (rows - 1) >= 1030.0


def test_a_hycom_file_in_0_360_longitudes_and_cm_per_s(canal: Mission) -> None:
    imported = current_from_netcdf(_hycom(), canal)
    current = imported.mission.environment.current
    assert current.times_s is None  # one forecast time: a steady map
    lat, lon = _node_lat_lon(current)
    np.testing.assert_allclose(np.asarray(current.v_east_mps), _u(lat, lon), atol=2e-6)
    np.testing.assert_allclose(np.asarray(current.u_north_mps), _v(lat, lon), atol=2e-6)
    assert any("file's first time" in w for w in imported.warnings)


def test_land_cells_are_zero_and_reported(canal: Mission) -> None:
    imported = current_from_netcdf(_cmems(land=True), canal, start=datetime(2026, 12, 1, tzinfo=UTC))
    assert any("not finite (land or fill)" in w and w.startswith("3 of") for w in imported.warnings)
    assert np.isfinite(np.asarray(imported.mission.environment.current.u_north_mps)).all()


@pytest.mark.parametrize(
    ("data", "start", "path", "words"),
    [
        (lambda: _cmems(vo=None), None, "northward_sea_water_velocity", "no variable has standard_name"),
        (lambda: b"GRIB2 data", None, "", "not a NetCDF file"),
        (lambda: _cmems(), datetime(2027, 1, 1, tzinfo=UTC), "time", "no overlap in time"),
        (lambda: _cmems(), datetime(2026, 11, 1, tzinfo=UTC), "time", "no overlap in time"),
        (
            lambda: _cmems(shift=lambda d: d.assign_coords(latitude=d.latitude + 10.0)),
            None,
            "latitude",
            "no overlap in area",
        ),
    ],
)
def test_bad_files_say_what_is_wrong(canal: Mission, data: Any, start: Any, path: str, words: str) -> None:
    with pytest.raises(MissionError) as caught:
        current_from_netcdf(data(), canal, start=start)
    assert caught.value.errors[0]["path"] == path and words in caught.value.errors[0]["message"]


def test_a_mission_without_an_origin_is_refused() -> None:
    with pytest.raises(MissionError) as caught:
        current_from_netcdf(_cmems(), load_mission(EXAMPLES / "cluttered_transit.json"))
    assert caught.value.errors[0]["path"] == "origin"
