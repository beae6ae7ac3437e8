"""MAVLink mission items, as QGroundControl's ``.plan`` and ``QGC WPL 110`` both hold them.

A mission item is a command (MAV_CMD) with seven parameters; navigation commands carry latitude,
longitude and altitude in parameters 5-7. For ArduSub a negative altitude is depth. The reading
here (shared by both file kinds):

- 16 NAV_WAYPOINT (and the loiters 17, 18, 19, 31 and 82 SPLINE_WAYPOINT, with a warning) become
  route waypoints; 22 NAV_TAKEOFF is the start; 21 NAV_LAND the last waypoint; 20 RETURN_TO_LAUNCH
  a last waypoint at home.
- Without a takeoff item the vehicle starts at the first waypoint (which stays in the route); the
  start heading points at the first waypoint ahead, unless the start is where the base mission's was.
- Commands without a position (178 DO_CHANGE_SPEED, 205 DO_MOUNT_CONTROL, ...) are skipped; one
  warning lists them by item.
- The start depth is the first positioned item's depth; auv-mission/1 flies one depth, so other
  depths are reported, not kept.

Writing is the reverse: a takeoff at the start only when the start is not the first waypoint (so a
plan read back gives the same mission), then one NAV_WAYPOINT per route point with the goal
tolerance as its acceptance radius (parameter 2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from missions.errors import MissionError
from missions.formats.assembly import SourceMap, bearing_deg, check_reach
from missions.geodetic import GeoFrame
from missions.schema import Mission

__all__ = [
    "MavItem",
    "NAV_WAYPOINT",
    "NAV_TAKEOFF",
    "NAV_LAND",
    "NAV_RETURN_TO_LAUNCH",
    "FRAME_GLOBAL_RELATIVE_ALT",
    "place_items",
    "items_of_mission",
]

NAV_WAYPOINT, NAV_RETURN_TO_LAUNCH, NAV_LAND, NAV_TAKEOFF = 16, 20, 21, 22
_LOITERS = {
    17: "LOITER_UNLIM",
    18: "LOITER_TURNS",
    19: "LOITER_TIME",
    31: "LOITER_TO_ALT",
    82: "SPLINE_WAYPOINT",
}
FRAME_GLOBAL, FRAME_MISSION, FRAME_GLOBAL_RELATIVE_ALT = 0, 2, 3
_POSITION_FRAMES = {0, 3, 5, 6, 10, 11}  # GLOBAL, GLOBAL_RELATIVE_ALT, *_INT, TERRAIN_ALT(_INT)
_SAME_POINT_M = 1e-5  # 10 um: above the micrometre rounding of imports, far below 1 mm


@dataclass(frozen=True)
class MavItem:
    """One mission item; ``path`` is where it sits in the source file (for messages)."""

    command: int
    frame: int
    params: tuple[float | None, ...]  # 7 values: param1 .. param7 (lat, lon, alt at 5-7)
    path: str = ""

    @property
    def position(self) -> tuple[float, float, float] | None:
        lat, lon, alt = self.params[4], self.params[5], self.params[6]
        if self.frame not in _POSITION_FRAMES or lat is None or lon is None:
            return None
        if not (math.isfinite(lat) and math.isfinite(lon)) or (lat == 0.0 and lon == 0.0):
            return None  # "no position": QGC writes 0, 0 and MAVLink NaN for "where the vehicle is"
        return lat, lon, (alt if alt is not None and math.isfinite(alt) else 0.0)


@dataclass
class _Reading:
    start: tuple[list[float], float] | None = None  # position, depth
    waypoints: list[list[float]] = field(default_factory=list)
    depths_m: list[float] = field(default_factory=list)
    acceptance_m: float | None = None


_NAVIGATION = (NAV_WAYPOINT, NAV_TAKEOFF, NAV_LAND, NAV_RETURN_TO_LAUNCH, *_LOITERS)


def _positioned(
    items: list[MavItem], frame: GeoFrame, home: tuple[float, float] | None
) -> tuple[list[tuple[MavItem, list[float], float]], list[str]]:
    """The navigation items with their local points (one vectorised conversion) and depths; the
    other items, for the warning."""
    kept: list[tuple[MavItem, tuple[float, float, float]]] = []
    skipped: list[str] = []
    for item in items:
        position = item.position
        if item.command == NAV_RETURN_TO_LAUNCH and home is not None:
            position = (home[0], home[1], kept[-1][1][2] if kept else 0.0)
        if position is None or item.command not in _NAVIGATION:
            skipped.append(f"{item.path} (command {item.command})")
            continue
        kept.append((item, position))
    north, east = frame.to_local([p[0] for _, p in kept], [p[1] for _, p in kept])
    out = []
    for (item, position), north_m, east_m in zip(kept, north.tolist(), east.tolist(), strict=True):
        check_reach((north_m, east_m), item.path)
        out.append((item, [north_m, east_m], max(0.0, -position[2])))
    return out, skipped


def _read(
    items: list[MavItem], frame: GeoFrame, home: tuple[float, float] | None, source: SourceMap
) -> tuple[_Reading, list[str]]:
    reading, loiters = _Reading(), []
    positioned, skipped = _positioned(items, frame, home)
    for item, point, depth_m in positioned:
        if item.command == NAV_TAKEOFF:
            reading.start = (point, depth_m)
            source.coordinates("start.position_m", item.path)
            continue
        if item.command in _LOITERS:
            loiters.append(f"{item.path} ({_LOITERS[item.command]})")
        source.part(f"route.waypoints_m[{len(reading.waypoints)}]", item.path)
        reading.waypoints.append(point)
        reading.depths_m.append(depth_m)
        radius = item.params[1]
        if item.command == NAV_WAYPOINT and radius is not None and math.isfinite(radius) and radius > 0.0:
            reading.acceptance_m = radius
    warnings = []
    if skipped:
        warnings.append("skipped items without a position or not a navigation command: " + ", ".join(skipped))
    if loiters:
        warnings.append("loiters flown as plain waypoints: " + ", ".join(loiters))
    return reading, warnings


def place_items(
    document: dict[str, Any],
    items: list[MavItem],
    frame: GeoFrame,
    home: tuple[float, float] | None,
    source: SourceMap,
) -> list[str]:
    """Put the items' start and route into ``document`` (replacing the base's); the warnings."""
    reading, warnings = _read(items, frame, home, source)
    list_path = items[0].path.rsplit("[", 1)[0] if items else "items"
    source.part("route.waypoints_m", list_path)
    if not reading.waypoints and reading.start is None:
        raise MissionError.at(
            list_path, "holds no waypoint with a position (commands 16, 21 or 22): nothing to fly"
        )
    start = document.setdefault("start", {})
    before = start.get("position_m")
    if reading.start is not None:
        start["position_m"], start["depth_m"] = reading.start
    else:
        start["position_m"], start["depth_m"] = reading.waypoints[0], reading.depths_m[0]
        source.coordinates("start.position_m", source.prefixes["route.waypoints_m[0]"])
    ahead = next((w for w in reading.waypoints if math.dist(w, start["position_m"]) > _SAME_POINT_M), None)
    if ahead is not None and (
        before is None or math.dist(before, start["position_m"]) > _SAME_POINT_M or "heading_deg" not in start
    ):
        start["heading_deg"] = bearing_deg(
            (start["position_m"][0], start["position_m"][1]), (ahead[0], ahead[1])
        )
    depths = [start["depth_m"], *reading.depths_m]
    if max(depths) - min(depths) > 0.01:
        warnings.append(
            f"waypoint depths range over {min(depths):g} to {max(depths):g} m; auv-mission/1 flies at "
            f"one depth, the start's ({start['depth_m']:g} m)"
        )
    route = document.setdefault("route", {})
    route.pop("waypoints_m", None)
    if reading.waypoints:
        route["waypoints_m"] = reading.waypoints
    if reading.acceptance_m is not None:
        route["goal_tolerance_m"] = reading.acceptance_m
    return warnings


def items_of_mission(mission: Mission, frame: GeoFrame) -> list[MavItem]:
    """The start (as a takeoff, when it is not the first waypoint) and the route as mission items."""
    depth_alt_m = -mission.start.depth_m
    waypoints = list(mission.route.waypoints_m or [])
    takeoff = not waypoints or math.dist(mission.start.position_m, waypoints[0]) > _SAME_POINT_M
    points = ([mission.start.position_m] if takeoff else []) + waypoints
    lats, lons = frame.to_geodetic([p[0] for p in points], [p[1] for p in points])
    places = list(zip(lats.tolist(), lons.tolist(), strict=True))
    items = []
    if takeoff:
        lat, lon = places.pop(0)
        items.append(
            MavItem(NAV_TAKEOFF, FRAME_GLOBAL_RELATIVE_ALT, (0.0, None, None, None, lat, lon, depth_alt_m))
        )
    for lat, lon in places:
        items.append(
            MavItem(
                NAV_WAYPOINT,
                FRAME_GLOBAL_RELATIVE_ALT,
                (0.0, mission.route.goal_tolerance_m, 0.0, None, lat, lon, depth_alt_m),
            )
        )
    return items
