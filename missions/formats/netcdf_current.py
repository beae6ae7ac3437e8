"""Ocean currents from CF-NetCDF forecasts (CMEMS, HYCOM, ROMS on a regular grid) into a mission.

The velocity components are found by their CF ``standard_name`` (``eastward_sea_water_velocity``
and ``northward_sea_water_velocity``, or their ``surface_`` forms), whatever the variables are
called (``uo``/``vo``, ``u``/``v``, ``water_u``/``water_v``). Their dimensions are told apart by
the coordinate variables' ``standard_name``, ``axis``, ``units`` or usual names: time, depth (the
layer nearest the mission's start depth is taken), latitude and longitude (1-D: a regular grid).

The mission's ``grid`` current is a square-cell grid in the local frame, so the forecast is
resampled onto one covering the mission's extent (plus ``margin_m``), bilinearly in latitude and
longitude, at about the forecast's own spacing (never finer than needed, at most 256 nodes a side
and :data:`MAX_GRID_VALUES` values per component). Time 0 of the mission is ``start_time`` (UTC;
default the file's first time); the maps kept are the mission's start (interpolated in time) and
every forecast time up to the first one after the mission's end. Non-finite cells (land) become
zero current and are reported.
"""

from __future__ import annotations

import io
import math
from dataclasses import dataclass
from datetime import UTC, datetime
from typing import Any

import numpy as np
from numpy.typing import NDArray

from missions.errors import MissionError
from missions.formats.assembly import Imported, SourceMap, require_frame, validate_assembled
from missions.geodetic import GeoFrame
from missions.schema import Mission, mission_points

__all__ = ["current_from_netcdf", "MAX_GRID_VALUES", "MAX_NETCDF_BYTES"]

MAX_GRID_VALUES = 100_000  # per component, all times: keeps the mission JSON under ~2 MB
MAX_NETCDF_BYTES = 4 * 1024 * 1024
_MAX_SIDE = 256
_MAX_TIMES = 100
_EAST = ("eastward_sea_water_velocity", "surface_eastward_sea_water_velocity")
_NORTH = ("northward_sea_water_velocity", "surface_northward_sea_water_velocity")
_UNIT_SCALE = {
    "m s-1": 1.0,
    "m/s": 1.0,
    "m.s-1": 1.0,
    "meter second-1": 1.0,
    "meters/second": 1.0,
    "m s**-1": 1.0,
    "cm s-1": 0.01,
    "cm/s": 0.01,
}


@dataclass(frozen=True)
class _Axes:
    """Which dimension of the velocity arrays is which (None: absent)."""

    time: str | None
    depth: str | None
    lat: str
    lon: str


def _open(data: bytes) -> Any:
    import xarray as xr  # ~0.3 s: only when a file comes in

    if data[:3] == b"CDF":
        engine = "scipy"  # NetCDF-3 classic and 64-bit offset
    elif data[:8] == b"\x89HDF\r\n\x1a\n":
        engine = "h5netcdf"  # NetCDF-4 / HDF5
    else:
        raise MissionError.at("", "not a NetCDF file (neither NetCDF-3 'CDF' nor NetCDF-4/HDF5 signature)")
    try:
        return xr.open_dataset(io.BytesIO(data), engine=engine, decode_times=True)
    except Exception as exc:  # a damaged file: the readers raise many kinds
        raise MissionError.at(
            "", f"cannot read the NetCDF file: {type(exc).__name__}: {str(exc)[:200]}"
        ) from None


def _component(dataset: Any, names: tuple[str, ...]) -> Any:
    for variable in dataset.data_vars.values():
        if variable.attrs.get("standard_name") in names:
            return variable
    found = (
        ", ".join(
            f"{k} ({v.attrs.get('standard_name', 'no standard_name')})"
            for k, v in list(dataset.data_vars.items())[:12]
        )
        or "none"
    )
    raise MissionError.at(names[0], f"no variable has standard_name {names[0]!r}; the file holds: {found}")


def _axis_of(dataset: Any, dim: str) -> str | None:
    coord = dataset[dim] if dim in dataset.variables else None
    attrs = coord.attrs if coord is not None else {}
    name, units = dim.lower(), str(attrs.get("units", "")).lower()
    standard, axis = attrs.get("standard_name"), str(attrs.get("axis", "")).upper()
    if coord is not None and np.issubdtype(coord.dtype, np.datetime64) or standard == "time" or axis == "T":
        return "time"
    if (
        standard == "latitude"
        or axis == "Y"
        or units in ("degrees_north", "degree_north", "degrees_n")
        or name in ("lat", "latitude", "nav_lat", "y")
    ):
        return "lat"
    if (
        standard == "longitude"
        or axis == "X"
        or units in ("degrees_east", "degree_east", "degrees_e")
        or name in ("lon", "longitude", "nav_lon", "x")
    ):
        return "lon"
    if (
        standard == "depth"
        or axis == "Z"
        or attrs.get("positive") in ("down", "up")
        or name in ("depth", "deptht", "depthu", "lev", "z", "s_rho")
    ):
        return "depth"
    return None


def _axes(dataset: Any, variable: Any) -> _Axes:
    found: dict[str, str] = {}
    for dim in variable.dims:
        kind = _axis_of(dataset, dim)
        if kind is None or kind in found:
            raise MissionError.at(
                variable.name,
                f"dimension {dim!r} is not time, depth, latitude or longitude "
                "(CF standard_name, axis or units)",
            )
        found[kind] = dim
    for kind, label in (("lat", "latitude"), ("lon", "longitude")):
        if kind not in found:
            raise MissionError.at(
                variable.name,
                f"has no {label} dimension: a regular lat/lon grid is needed "
                "(curvilinear grids: regrid first, e.g. cdo remapbil)",
            )
        if dataset[found[kind]].ndim != 1:
            raise MissionError.at(found[kind], "must be 1-D (a regular grid)")
    return _Axes(found.get("time"), found.get("depth"), found["lat"], found["lon"])


def _scale(variable: Any, warnings: list[str]) -> float:
    units = str(variable.attrs.get("units", "")).strip()
    if units in _UNIT_SCALE:
        return _UNIT_SCALE[units]
    warnings.append(f"{variable.name}: units {units[:30]!r} not recognised, read as m/s")
    return 1.0


def _depth_index(dataset: Any, axes: _Axes, depth_m: float, warnings: list[str]) -> int | None:
    if axes.depth is None:
        return None
    depths = np.abs(np.asarray(dataset[axes.depth].values, dtype=np.float64))
    k = int(np.nanargmin(np.abs(depths - depth_m)))
    if depths.size > 1:
        warnings.append(
            f"took the layer at {depths[k]:g} m ({axes.depth}[{k}]), the nearest to the mission's "
            f"depth of {depth_m:g} m"
        )
    return k


def _times(
    dataset: Any, axes: _Axes, start: datetime | None, horizon_s: float, warnings: list[str]
) -> tuple[NDArray[np.float64], datetime] | tuple[None, datetime | None]:
    """Forecast times in seconds from the mission's start, and that start."""
    if axes.time is None:
        return None, start
    stamps = np.asarray(dataset[axes.time].values)
    if not np.issubdtype(stamps.dtype, np.datetime64):
        raise MissionError.at(axes.time, "times must decode as dates (CF units 'seconds since ...')")
    epoch = np.datetime64("1970-01-01T00:00:00", "ns")
    seconds = (stamps.astype("datetime64[ns]") - epoch).astype(np.int64) / 1e9
    if start is None:
        start = datetime.fromtimestamp(float(seconds[0]), UTC)
        warnings.append(
            f"mission time 0 is the file's first time, {start.isoformat()} (give a start time to choose)"
        )
    relative = seconds - start.timestamp()
    if relative.size > 1 and np.any(np.diff(relative) <= 0):
        raise MissionError.at(axes.time, "times must increase")
    if relative[-1] < 0.0 and relative.size > 1 or relative[0] > horizon_s:
        first = datetime.fromtimestamp(float(seconds[0]), UTC).isoformat()
        last = datetime.fromtimestamp(float(seconds[-1]), UTC).isoformat()
        raise MissionError.at(
            axes.time,
            f"no overlap in time: the file covers {first} .. {last}, the mission flies "
            f"{start.isoformat()} + {horizon_s:g} s",
        )
    return relative, start


def _window(
    relative: NDArray[np.float64], horizon_s: float
) -> tuple[NDArray[np.float64], list[tuple[int, int, float]]]:
    """Mission times of the maps to keep, and for each the two forecast indices and weight to blend."""
    if relative.size == 1:
        return np.zeros(1), [(0, 0, 0.0)]
    after = np.flatnonzero(relative >= horizon_s)
    last = int(after[0]) if after.size else relative.size - 1
    inside = [k for k in range(relative.size) if 0.0 < relative[k] and k <= last]
    times = [0.0] + [float(relative[k]) for k in inside]
    blends = []
    for t in times:
        k = int(np.clip(np.searchsorted(relative, t, side="right") - 1, 0, relative.size - 2))
        weight = float(np.clip((t - relative[k]) / (relative[k + 1] - relative[k]), 0.0, 1.0))
        blends.append((k, k + 1, weight))
    return np.asarray(times), blends


def _layout(
    mission: Mission, margin_m: float, spacing_m: float, n_times: int
) -> tuple[tuple[float, float], float, tuple[int, int]]:
    """Origin, cell and node counts of the local grid over the mission's extent."""
    norths, easts = zip(*mission_points(mission), strict=True)
    south, west = min(norths) - margin_m, min(easts) - margin_m
    extent_n, extent_e = max(norths) + margin_m - south, max(easts) + margin_m - west
    extent = max(extent_n, extent_e, 1.0)
    budget_side = math.sqrt(MAX_GRID_VALUES / max(n_times, 1))
    nodes = min(_MAX_SIDE, max(2, math.ceil(extent / spacing_m) + 1), max(2, int(budget_side)))
    cell_m = extent / (nodes - 1)
    shape = (math.ceil(extent_n / cell_m - 1e-9) + 1, math.ceil(extent_e / cell_m - 1e-9) + 1)
    return (south, west), cell_m, shape


def _spacing_m(lat: NDArray[np.float64], lon: NDArray[np.float64]) -> float:
    """The forecast's finest grid step in metres near its middle latitude."""
    metres_per_deg = 111_320.0
    dlat = np.min(np.abs(np.diff(lat))) * metres_per_deg if lat.size > 1 else math.inf
    mid = math.radians(float(np.mean(lat)))
    dlon = np.min(np.abs(np.diff(lon))) * metres_per_deg * math.cos(mid) if lon.size > 1 else math.inf
    spacing = float(min(dlat, dlon))
    return spacing if math.isfinite(spacing) and spacing > 0 else 1000.0


def _plane(variable: Any, axes: _Axes, depth_index: int | None) -> NDArray[np.float64]:
    """The component as ``[time][lat][lon]`` at the chosen depth."""
    picked = variable.isel({axes.depth: depth_index}) if axes.depth is not None else variable
    order = [d for d in (axes.time, axes.lat, axes.lon) if d is not None]
    values = np.asarray(picked.transpose(*order).values, dtype=np.float64)
    return values if axes.time is not None else values[np.newaxis]


def _sample(
    field: NDArray[np.float64],
    lat: NDArray[np.float64],
    lon: NDArray[np.float64],
    query_lat: NDArray[np.float64],
    query_lon: NDArray[np.float64],
) -> NDArray[np.float64]:
    """Bilinear values of each map at the query points (clamped to the grid's edges)."""
    from scipy.interpolate import RegularGridInterpolator

    lat_order, lon_order = np.argsort(lat), np.argsort(lon)
    grid_lat, grid_lon = lat[lat_order], lon[lon_order]
    points = np.stack(
        [np.clip(query_lat, grid_lat[0], grid_lat[-1]), np.clip(query_lon, grid_lon[0], grid_lon[-1])],
        axis=-1,
    )
    out = np.empty((field.shape[0], *query_lat.shape))
    for t in range(field.shape[0]):
        values = field[t][np.ix_(lat_order, lon_order)]
        if grid_lat.size == 1 or grid_lon.size == 1:
            out[t] = values.mean()
            continue
        out[t] = RegularGridInterpolator((grid_lat, grid_lon), values, method="linear")(points)
    return out


def _area_check(
    lat: NDArray[np.float64],
    lon: NDArray[np.float64],
    query_lat: NDArray[np.float64],
    query_lon: NDArray[np.float64],
    warnings: list[str],
) -> None:
    inside = (
        (query_lat >= lat.min())
        & (query_lat <= lat.max())
        & (query_lon >= lon.min())
        & (query_lon <= lon.max())
    )
    if not inside.any():
        raise MissionError.at(
            "latitude",
            f"no overlap in area: the file covers latitude {lat.min():g} .. {lat.max():g}, "
            f"longitude {lon.min():g} .. {lon.max():g}; the mission lies near "
            f"({float(np.mean(query_lat)):.4f}, {float(np.mean(query_lon)):.4f})",
        )
    if not inside.all():
        warnings.append(
            f"{int((~inside).sum())} of {inside.size} grid nodes lie outside the file's area: they take "
            "the nearest edge's current"
        )


def _land(u: NDArray[np.float64], v: NDArray[np.float64], warnings: list[str]) -> None:
    land = ~(np.isfinite(u) & np.isfinite(v))
    if land.any():
        warnings.append(
            f"{int(land.sum())} of {land.size} forecast cells are not finite (land or fill): their "
            "current is 0"
        )
        u[land] = 0.0
        v[land] = 0.0


@dataclass(frozen=True)
class _Field:
    lat: NDArray[np.float64]
    lon: NDArray[np.float64]
    u_east: NDArray[np.float64]  # [time][lat][lon], m/s
    v_north: NDArray[np.float64]
    times_s: NDArray[np.float64] | None
    start: datetime | None


def _read_field(data: bytes, mission: Mission, start: datetime | None, warnings: list[str]) -> _Field:
    dataset = _open(data)
    with dataset:
        east, north = _component(dataset, _EAST), _component(dataset, _NORTH)
        axes = _axes(dataset, east)
        if tuple(north.dims) != tuple(east.dims):
            raise MissionError.at(
                str(north.name), f"has dimensions {north.dims}, {east.name} has {east.dims}"
            )
        depth_index = _depth_index(dataset, axes, mission.start.depth_m, warnings)
        u = _plane(east, axes, depth_index) * _scale(east, warnings)
        v = _plane(north, axes, depth_index) * _scale(north, warnings)
        relative, start = _times(dataset, axes, start, mission.sim.max_time_s, warnings)
        lat = np.asarray(dataset[axes.lat].values, dtype=np.float64)
        lon = np.asarray(dataset[axes.lon].values, dtype=np.float64)
    _land(u, v, warnings)
    return _Field(lat, lon, u, v, relative, start)


def _maps(
    field: _Field, mission: Mission, frame: GeoFrame, margin_m: float
) -> tuple[dict[str, Any], list[str]]:
    times, blends = (
        _window(field.times_s, mission.sim.max_time_s) if field.times_s is not None else (None, [(0, 0, 0.0)])
    )
    if len(blends) > _MAX_TIMES:
        raise MissionError.at(
            "time", f"{len(blends)} forecast times fall within the mission; at most {_MAX_TIMES}"
        )
    (south, west), cell_m, shape = _layout(mission, margin_m, _spacing_m(field.lat, field.lon), len(blends))
    north_m = south + cell_m * np.arange(shape[0])
    east_m = west + cell_m * np.arange(shape[1])
    grid_n, grid_e = np.meshgrid(north_m, east_m, indexing="ij")
    query_lat, query_lon = frame.to_geodetic(grid_n, grid_e)
    if field.lon.max() > 180.0:
        query_lon = np.mod(query_lon, 360.0)  # a 0..360 file
    warnings: list[str] = []
    _area_check(field.lat, field.lon, query_lat, query_lon, warnings)
    u = _sample(field.u_east, field.lat, field.lon, query_lat, query_lon)
    v = _sample(field.v_north, field.lat, field.lon, query_lat, query_lon)
    u_maps = np.stack([(1 - w) * u[a] + w * u[b] for a, b, w in blends])
    v_maps = np.stack([(1 - w) * v[a] + w * v[b] for a, b, w in blends])
    current: dict[str, Any] = {
        "kind": "grid",
        "origin_m": [float(south), float(west)],
        "cell_m": float(cell_m),
    }
    if times is not None and times.size > 1:
        current.update(
            times_s=[round(float(t), 3) for t in times],
            u_north_mps=np.round(v_maps, 6).tolist(),
            v_east_mps=np.round(u_maps, 6).tolist(),
        )
    else:
        current.update(
            u_north_mps=np.round(v_maps[0], 6).tolist(), v_east_mps=np.round(u_maps[0], 6).tolist()
        )
    return current, warnings


def current_from_netcdf(
    data: bytes,
    mission: Mission,
    *,
    start: datetime | None = None,
    margin_m: float = 50.0,
    source_name: str = "NetCDF",
) -> Imported:
    """``mission`` with its current replaced by the forecast in ``data`` (its gust kept).

    Raises:
        MissionError: the mission has no origin; the file is not CF-NetCDF; a velocity component,
            the latitude or longitude is missing; the file does not overlap the mission in area or time.
    """
    frame = require_frame(mission, "A NetCDF current (latitude, longitude)")
    if len(data) > MAX_NETCDF_BYTES:
        raise MissionError.at(
            "",
            f"the file is {len(data) / 2**20:.1f} MB; at most {MAX_NETCDF_BYTES // 2**20} MB "
            "are read: cut it to the mission's area and days first (e.g. copernicusmarine subset)",
        )
    if start is not None and start.tzinfo is None:
        start = start.replace(tzinfo=UTC)
    warnings: list[str] = []
    field = _read_field(data, mission, start, warnings)
    current, grid_warnings = _maps(field, mission, frame, margin_m)
    warnings += grid_warnings
    document = mission.model_dump(mode="json", exclude_unset=True)
    old = mission.environment.current
    if old.gust is not None:
        current["gust"] = old.gust.model_dump(mode="json")
    document.setdefault("environment", {})["current"] = current
    if field.start is not None:
        note = f"Current: {source_name[:120]}, mission time 0 = {field.start.isoformat()}."
        document["description"] = (document.get("description", "") + "\n" + note).strip()[:10_000]
    return Imported(validate_assembled(document, SourceMap()), tuple(warnings))
