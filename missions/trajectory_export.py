"""A run's trajectory in user units (degrees, as the mission JSON): columns and CSV text."""

from __future__ import annotations

import csv
import io
import json
import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from planner.angles import heading_deg_from_yaw_rad
from planner.simulator import SimResult
from planner.state import HISTORY_COLUMNS

if TYPE_CHECKING:
    from missions.schema import Mission

__all__ = ["TRAJECTORY_COLUMNS", "trajectory_table", "history_table", "trajectory_csv", "trajectory_records",
           "table_csv", "trajectory_file"]

_HEADINGS = {"yaw_rad": "heading_deg", "course_cmd_rad": "course_cmd_deg",
             "heading_cmd_rad": "heading_cmd_deg", "nav_yaw_rad": "nav_heading_deg"}
_RATES = {"yaw_rate_rad_s": "yaw_rate_dps"}
TRAJECTORY_COLUMNS = tuple(_HEADINGS.get(c, _RATES.get(c, c)) for c in HISTORY_COLUMNS)


def trajectory_table(result: SimResult, b: int = 0) -> NDArray[np.float64]:
    """Rows ``(T, len(TRAJECTORY_COLUMNS))`` of vehicle ``b`` with angles in degrees."""
    return history_table(result.trajectory(b))


def history_table(history_rows: NDArray[np.float64]) -> NDArray[np.float64]:
    """History rows ``(T, N_HISTORY)`` of one vehicle as trajectory rows (angles in degrees)."""
    rows = np.array(history_rows, dtype=np.float64)
    for k, name in enumerate(HISTORY_COLUMNS):
        if name in _HEADINGS:
            col = rows[:, k]
            finite = np.isfinite(col)
            col[finite] = heading_deg_from_yaw_rad(col[finite])
        elif name in _RATES:
            rows[:, k] = np.degrees(rows[:, k])
    return rows


def trajectory_records(result: SimResult, b: int = 0) -> list[dict[str, float | None]]:
    """The table as JSON-safe records (NaN becomes None)."""
    table = trajectory_table(result, b)
    return [{name: (float(v) if math.isfinite(v) else None) for name, v in zip(TRAJECTORY_COLUMNS, row,
                                                                            strict=True)}
            for row in table]


def trajectory_csv(result: SimResult, b: int = 0) -> str:
    """The table as CSV text with a header row; missing values are empty cells."""
    return table_csv(trajectory_table(result, b))


def table_csv(table: NDArray[np.float64], columns: tuple[str, ...] = TRAJECTORY_COLUMNS) -> str:
    """A :func:`trajectory_table` (or a table of ``columns``) as CSV text with a header row; missing
    values are empty cells."""
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(columns)
    for row in table:
        writer.writerow(["" if not math.isfinite(v) else repr(float(v)) for v in row])
    return out.getvalue()


def trajectory_file(mission: Mission, result: SimResult, geojson: bool, b: int = 0) -> str:
    """Vehicle ``b``'s track as a file's text: CSV (``lat_deg``, ``lon_deg`` columns when the mission
    has an origin) or, with ``geojson``, a GeoJSON LineString Feature (which needs the origin).

    Raises:
        MissionError: GeoJSON asked for a mission without an origin.
    """
    from missions.formats.assembly import require_frame
    from missions.formats.trajectory_geo import geo_table_csv, trajectory_geojson
    from missions.geodetic import GeoFrame

    table = trajectory_table(result, b)
    if geojson:
        frame = require_frame(mission, "A GeoJSON trajectory")
        feature = trajectory_geojson(table, frame, mission=mission.name)
        return json.dumps(feature, allow_nan=False) + "\n"
    return geo_table_csv(table, GeoFrame.from_origin(mission.origin) if mission.origin else None)
