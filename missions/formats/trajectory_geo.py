"""A flown trajectory on the globe: a GeoJSON LineString with per-vertex times, CSV with lat/lon.

The table is :func:`missions.trajectory_export.trajectory_table`'s (user units). The GeoJSON
Feature's ``properties.times_s`` holds one time per vertex (seconds from the mission's start), and
``heading_deg`` and ``speed_mps`` likewise, as GPX-derived GeoJSON holds ``coordTimes``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from missions.geodetic import GeoFrame
from missions.trajectory_export import TRAJECTORY_COLUMNS, table_csv

__all__ = ["trajectory_geojson", "geo_table_csv", "GEO_COLUMNS"]

_T, _N, _E = (TRAJECTORY_COLUMNS.index(c) for c in ("t_s", "north_m", "east_m"))
_HEADING, _SPEED = TRAJECTORY_COLUMNS.index("heading_deg"), TRAJECTORY_COLUMNS.index("speed_mps")
GEO_COLUMNS = (*TRAJECTORY_COLUMNS[: _E + 1], "lat_deg", "lon_deg", *TRAJECTORY_COLUMNS[_E + 1 :])


def _finite(values: NDArray[np.float64], digits: int) -> list[float | None]:
    return [round(float(v), digits) if math.isfinite(v) else None for v in values]


def trajectory_geojson(table: NDArray[np.float64], frame: GeoFrame, **properties: Any) -> dict[str, Any]:
    """The track as a GeoJSON Feature (LineString; a Point for a single row)."""
    lat, lon = frame.to_geodetic(table[:, _N], table[:, _E])
    coordinates = [[round(float(x), 9), round(float(y), 9)] for x, y in zip(lon, lat, strict=True)]
    geometry: dict[str, Any] = (
        {"type": "LineString", "coordinates": coordinates}
        if len(coordinates) > 1
        else {"type": "Point", "coordinates": coordinates[0]}
    )
    return {
        "type": "Feature",
        "geometry": geometry,
        "properties": {
            "kind": "trajectory",
            **properties,
            "times_s": _finite(table[:, _T], 3),
            "heading_deg": _finite(table[:, _HEADING], 3),
            "speed_mps": _finite(table[:, _SPEED], 4),
        },
    }


def geo_table_csv(table: NDArray[np.float64], frame: GeoFrame | None) -> str:
    """CSV of the table; with a frame, ``lat_deg`` and ``lon_deg`` columns follow ``east_m``."""
    if frame is None:
        return table_csv(table)
    lat, lon = frame.to_geodetic(table[:, _N], table[:, _E])
    return table_csv(np.column_stack([table[:, : _E + 1], lat, lon, table[:, _E + 1 :]]), GEO_COLUMNS)
