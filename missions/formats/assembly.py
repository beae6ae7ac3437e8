"""What every importer shares: the base document, the origin, validation with paths in the source.

An importer builds an ``auv-mission/1`` document as JSON data and records, for each part it placed,
where in the source file that part came from (:class:`SourceMap`); a validation error of the
assembled mission is then reported at the source's path (``features[3].properties.radius_m``),
not the mission's, since the user has only the source file in hand.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field
from typing import Any

from pydantic import ValidationError

from missions.errors import ErrorItem, MissionError, validation_errors
from missions.geodetic import GeoFrame
from missions.schema import FORMAT, GRID_MARGIN_M, Mission, Origin
from missions.types import COORDINATE_LIMIT_M
from planner.scenario import MAX_GRID_CELLS

__all__ = [
    "Imported",
    "SourceMap",
    "base_document",
    "choose_origin",
    "validate_assembled",
    "require_frame",
    "bearing_deg",
    "check_reach",
    "source_error",
]


@dataclass(frozen=True)
class Imported:
    """An imported mission and what the import had to skip, choose or guess (one line each)."""

    mission: Mission
    warnings: tuple[str, ...] = ()


@dataclass
class SourceMap:
    """Mission JSON path prefixes -> the source file's paths they came from (longest prefix wins)."""

    prefixes: dict[str, str] = field(default_factory=dict)
    geometry: set[str] = field(default_factory=set)

    def part(self, mission_path: str, source_path: str) -> None:
        self.prefixes[mission_path] = source_path

    def coordinates(self, mission_path: str, source_path: str) -> None:
        """``mission_path`` (a point list) came from the coordinate list at ``source_path``."""
        self.prefixes[mission_path] = source_path
        self.geometry.add(mission_path)

    def locate(self, mission_path: str) -> str:
        best = max(
            (
                p
                for p in self.prefixes
                if p == "" or mission_path == p or mission_path.startswith((p + ".", p + "["))
            ),
            key=len,
            default=None,
        )
        if best is None:
            return mission_path
        rest = mission_path[len(best) :]
        if best in self.geometry and rest.startswith("["):
            rest = rest[: rest.index("]") + 1]  # the point, not its north/east component
        if best == "" and rest and not rest.startswith("["):
            rest = "." + rest
        return self.prefixes[best] + rest


def source_error(path: str, message: str) -> MissionError:
    return MissionError.at(path, message)


def base_document(base: Mission | None, name: str) -> dict[str, Any]:
    """The document an import fills in: the base mission's own fields, or a fresh waypoints mission."""
    if base is not None:
        return copy.deepcopy(base.model_dump(mode="json", exclude_unset=True))
    return {"format": FORMAT, "name": name, "task": {"kind": "waypoints"}}


def choose_origin(given: Origin | None, base: Mission | None, in_file: Origin | None) -> Origin | None:
    """The origin the import uses: the one asked for, else the base mission's, else the file's."""
    if given is not None:
        return given
    if base is not None and base.origin is not None:
        return base.origin
    return in_file


def require_frame(mission: Mission, format_name: str) -> GeoFrame:
    """The mission's geodetic frame, or a clear error: a geodetic format needs an origin."""
    if mission.origin is None:
        raise MissionError.at(
            "origin",
            f"{format_name} holds latitudes and longitudes, and this mission has no "
            "origin to place its local frame on the globe: add origin {lat_deg, lon_deg} "
            "(or export a local-frame format: the trajectory CSV/JSON)",
        )
    return GeoFrame.from_origin(mission.origin)


def check_reach(point_m: tuple[float, float], path: str) -> None:
    """A point farther than the local frame reaches (SPEC: +/- 100 km) is refused at its source path."""
    north_m, east_m = point_m
    if (
        not (math.isfinite(north_m) and math.isfinite(east_m))
        or max(abs(north_m), abs(east_m)) > COORDINATE_LIMIT_M
    ):
        raise MissionError.at(
            path,
            f"lies {math.hypot(north_m, east_m) / 1000.0:.1f} km from the mission's origin; "
            f"the local frame reaches {COORDINATE_LIMIT_M / 1000.0:g} km: choose an origin nearer "
            "(--origin LAT,LON)",
        )


def bearing_deg(from_m: tuple[float, float], to_m: tuple[float, float]) -> float:
    """Heading in [0, 360) from one local point to another (0 when they coincide)."""
    north_m, east_m = to_m[0] - from_m[0], to_m[1] - from_m[1]
    if math.hypot(north_m, east_m) < 1e-9:
        return 0.0
    heading = math.degrees(math.atan2(east_m, north_m)) % 360.0
    return 0.0 if heading >= 360.0 else heading


_CELL_LADDER_M = (1.0, 2.0, 5.0, 10.0, 20.0, 50.0)


def _placed_points(document: dict[str, Any]) -> list[list[float]]:
    points = [document.get("start", {}).get("position_m") or [0.0, 0.0]]
    points += document.get("route", {}).get("waypoints_m") or []
    environment = document.get("environment", {})
    for wall in environment.get("walls", []):
        points += wall.get("points_m", [])
    for obstacle in environment.get("obstacles", []):
        points += obstacle.get("points_m", []) or [obstacle.get("center_m") or [0.0, 0.0]]
    task = document.get("task", {})
    points += [s.get("position_m") for s in task.get("target", {}).get("track", [])] + (
        task.get("area_m") or []
    )
    return [
        p
        for p in points
        if isinstance(p, list) and len(p) == 2 and all(isinstance(v, float | int) for v in p)
    ]


def fit_grid_cell(document: dict[str, Any], warnings: list[str]) -> None:
    """Without a ``grid`` of its own, give an imported mission the finest cell (1, 2, 5, ... m) whose
    evidential grid fits the mission's extent (a 10 km route has too many 1 m cells)."""
    if "grid" in document:
        return
    points = _placed_points(document)
    if not points:
        return
    extents = [max(p[k] for p in points) - min(p[k] for p in points) + 2.0 * GRID_MARGIN_M for k in (0, 1)]
    for cell_m in _CELL_LADDER_M:
        if math.prod(math.ceil(extent / cell_m) + 1 for extent in extents) <= MAX_GRID_CELLS:
            break
    if cell_m > 1.0:
        document["grid"] = {"cell_m": cell_m}
        warnings.append(
            f"the mission spans {extents[0] / 1000:.1f} x {extents[1] / 1000:.1f} km: its evidential "
            f"grid takes {cell_m:g} m cells (grid.cell_m) to stay within {MAX_GRID_CELLS} cells"
        )


def validate_assembled(document: dict[str, Any], source: SourceMap) -> Mission:
    """Validate the assembled document; errors point into the source file where they came from."""
    try:
        return Mission.model_validate(document)
    except (ValidationError, MissionError) as exc:
        located: list[ErrorItem] = [
            {"path": source.locate(e["path"]), "message": e["message"]} for e in validation_errors(exc)
        ]
        raise MissionError(located) from None
