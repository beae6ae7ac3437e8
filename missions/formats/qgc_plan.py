"""QGroundControl's ``.plan`` (JSON, ``fileType: "Plan"``) and ``QGC WPL 110`` waypoint lists.

``.plan`` as QGC writes it: ``version`` 1, ``groundStation``, ``mission`` (``version`` 2,
``firmwareType`` 3 ArduPilot, ``vehicleType`` 12 submarine, ``cruiseSpeed``, ``hoverSpeed``,
``plannedHomePosition: [lat, lon, alt]``, ``items``), ``geoFence`` (``polygons``, ``circles``;
``version`` 2) and ``rallyPoints``. A ``SimpleItem`` carries ``command``, ``frame``, ``params``
(seven, unused ones ``null``; lat, lon, alt at 5-7), ``autoContinue``, ``doJumpId``; older files put
the position in ``coordinate: [lat, lon, alt]`` with four params; both are read. A ``ComplexItem``
(survey or corridor scan) is refused: QGC expands it only on the vehicle's upload. Exclusion fences
become charted obstacles (polygons, circles) and the mission's static obstacles become exclusion
fences; inclusion fences are skipped with a warning.

``QGC WPL 110``: a header line, then one tab-separated line per item ``INDEX CURRENT FRAME COMMAND
P1 P2 P3 P4 LAT LON ALT AUTOCONTINUE``; item 0 is the home position.

The mapping of items to the start and route is :mod:`missions.formats.mavlink_items`.
"""

from __future__ import annotations

import math
from typing import Any

from missions.errors import MissionError
from missions.formats.assembly import (
    Imported,
    SourceMap,
    base_document,
    check_reach,
    choose_origin,
    fit_grid_cell,
    require_frame,
    validate_assembled,
)
from missions.formats.mavlink_items import FRAME_GLOBAL, MavItem, items_of_mission, place_items
from missions.geodetic import GeoFrame
from missions.loading import parse_json_text
from missions.schema import Mission, Origin

__all__ = ["mission_to_plan", "mission_from_plan", "mission_to_wpl", "mission_from_wpl", "WPL_HEADER"]

WPL_HEADER = "QGC WPL 110"
_FIRMWARE_ARDUPILOT, _VEHICLE_SUBMARINE = 3, 12
_MAX_ITEMS = 2000


# --- .plan export -------------------------------------------------------------------------------


def _simple_item(item: MavItem, jump_id: int) -> dict[str, Any]:
    return {
        "AMSLAltAboveTerrain": None,
        "Altitude": item.params[6],
        "AltitudeMode": 1,
        "autoContinue": True,
        "command": item.command,
        "doJumpId": jump_id,
        "frame": item.frame,
        "params": list(item.params),
        "type": "SimpleItem",
    }


def _fences(mission: Mission, frame: GeoFrame) -> tuple[dict[str, Any], list[str]]:
    polygons, circles, warnings = [], [], []
    for i, obstacle in enumerate(mission.environment.obstacles):
        if obstacle.shape == "circle":
            if obstacle.velocity_mps is not None:
                warnings.append(
                    f"environment.obstacles[{i}] moves: a geofence is fixed, so it is not written"
                )
                continue
            lat, lon = frame.point_to_geodetic(obstacle.center_m)
            circles.append(
                {
                    "circle": {"center": [lat, lon], "radius": obstacle.radius_m},
                    "inclusion": False,
                    "version": 1,
                }
            )
        else:
            lats, lons = frame.to_geodetic(
                [p[0] for p in obstacle.points_m], [p[1] for p in obstacle.points_m]
            )
            polygons.append(
                {
                    "inclusion": False,
                    "polygon": [[a, b] for a, b in zip(lats.tolist(), lons.tolist(), strict=True)],
                    "version": 1,
                }
            )
    return {"circles": circles, "polygons": polygons, "version": 2}, warnings


def _lost_in_export(mission: Mission, format_name: str) -> list[str]:
    lost = []
    if mission.environment.walls:
        lost.append(
            f"{len(mission.environment.walls)} walls are not written: {format_name} has no polylines "
            "(export GeoJSON to keep them)"
        )
    if mission.task.kind != "waypoints":
        lost.append(f"the {mission.task.kind} task is not written: {format_name} holds the route only")
    if not mission.route.waypoints_m:
        lost.append(
            "the route is generated when the mission compiles (coverage lanes): only the start is written"
        )
    return lost


def mission_to_plan(mission: Mission) -> tuple[dict[str, Any], list[str]]:
    """The mission as a QGC ``.plan`` document, and what it could not hold."""
    frame = require_frame(mission, "A QGroundControl plan")
    items = items_of_mission(mission, frame)
    fence, warnings = _fences(mission, frame)
    cruise = mission.vehicle.cruise_speed_mps
    plan = {
        "fileType": "Plan",
        "geoFence": fence,
        "groundStation": "AUV Mission Studio",
        "mission": {
            "cruiseSpeed": cruise,
            "firmwareType": _FIRMWARE_ARDUPILOT,
            "globalPlanAltitudeMode": 1,
            "hoverSpeed": cruise,
            "items": [_simple_item(item, k + 1) for k, item in enumerate(items)],
            "plannedHomePosition": [frame.lat0_deg, frame.lon0_deg, frame.alt0_m],
            "vehicleType": _VEHICLE_SUBMARINE,
            "version": 2,
        },
        "rallyPoints": {"points": [], "version": 2},
        "version": 1,
    }
    return plan, _lost_in_export(mission, "a QGC plan") + warnings


# --- .plan import -------------------------------------------------------------------------------


def _number(value: Any, path: str) -> float | None:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise MissionError.at(path, "must be a number or null")
    return float(value)


def _params(raw: dict[str, Any], path: str) -> tuple[float | None, ...]:
    params = raw.get("params")
    if not isinstance(params, list) or not 4 <= len(params) <= 7:
        raise MissionError.at(f"{path}.params", "must be a list of 7 parameters (or 4 beside a coordinate)")
    values = [_number(v, f"{path}.params[{k}]") for k, v in enumerate(params)]
    if len(values) == 7:
        return tuple(values)
    coordinate = raw.get("coordinate")
    if not isinstance(coordinate, list) or len(coordinate) != 3:
        raise MissionError.at(
            f"{path}.coordinate", "an item with 4 params gives its position as [lat, lon, alt]"
        )
    return (*values, *(_number(v, f"{path}.coordinate[{k}]") for k, v in enumerate(coordinate)))


def _plan_item(raw: Any, path: str) -> MavItem:
    if not isinstance(raw, dict):
        raise MissionError.at(path, "must be a mission item object")
    kind = raw.get("type")
    if kind == "ComplexItem":
        pattern = str(raw.get("complexItemType", "survey"))[:40]
        raise MissionError.at(
            f"{path}.type",
            f"a ComplexItem ({pattern!r}) cannot be imported: QGC expands it only "
            "when it uploads to the vehicle; give its lanes as waypoints, or use a coverage task",
        )
    if kind != "SimpleItem":
        raise MissionError.at(f"{path}.type", 'must be "SimpleItem" or "ComplexItem"')
    command, frame = raw.get("command"), raw.get("frame", FRAME_GLOBAL)
    for key, value in (("command", command), ("frame", frame)):
        if isinstance(value, bool) or not isinstance(value, int):
            raise MissionError.at(f"{path}.{key}", "must be an integer")
    return MavItem(int(command), int(frame), _params(raw, path), f"{path}.params")  # type: ignore[arg-type]


def _plan_origin(mission: dict[str, Any]) -> Origin | None:
    home = mission.get("plannedHomePosition")
    if home is None:
        return None
    if not (
        isinstance(home, list)
        and len(home) == 3
        and all(isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v) for v in home)
    ):
        raise MissionError.at("mission.plannedHomePosition", "must be [lat, lon, alt]")
    if not (-90.0 <= home[0] <= 90.0 and -180.0 <= home[1] <= 180.0):
        raise MissionError.at(
            "mission.plannedHomePosition", "latitude must be in [-90, 90], longitude in [-180, 180]"
        )
    return Origin(lat_deg=float(home[0]), lon_deg=float(home[1]))


def _fence_obstacles(
    fence: Any, frame: GeoFrame, source: SourceMap, first: int
) -> tuple[list[dict[str, Any]], list[str]]:
    obstacles: list[dict[str, Any]] = []
    skipped: list[str] = []
    if not isinstance(fence, dict):
        return obstacles, skipped
    for i, polygon in enumerate(fence.get("polygons") or []):
        path = f"geoFence.polygons[{i}]"
        if not isinstance(polygon, dict) or not isinstance(polygon.get("polygon"), list):
            raise MissionError.at(path, "must hold a polygon: [[lat, lon], ...]")
        if polygon.get("inclusion", True):
            skipped.append(path)
            continue
        points = []
        for k, vertex in enumerate(polygon["polygon"]):
            if not (
                isinstance(vertex, list)
                and len(vertex) == 2
                and all(isinstance(v, int | float) for v in vertex)
            ):
                raise MissionError.at(f"{path}.polygon[{k}]", "must be [lat, lon]")
            point = list(frame.point_to_local(float(vertex[0]), float(vertex[1])))
            check_reach((point[0], point[1]), f"{path}.polygon[{k}]")
            points.append(point)
        source.coordinates(f"environment.obstacles[{first + len(obstacles)}].points_m", f"{path}.polygon")
        obstacles.append({"shape": "polygon", "points_m": points, "charted": True})
    for i, circle in enumerate(fence.get("circles") or []):
        path = f"geoFence.circles[{i}]"
        body = circle.get("circle") if isinstance(circle, dict) else None
        center = body.get("center") if isinstance(body, dict) else None
        if not (
            isinstance(center, list) and len(center) == 2 and all(isinstance(v, int | float) for v in center)
        ):
            raise MissionError.at(f"{path}.circle.center", "must be [lat, lon]")
        if circle.get("inclusion", True):
            skipped.append(path)
            continue
        point = list(frame.point_to_local(float(center[0]), float(center[1])))
        check_reach((point[0], point[1]), f"{path}.circle.center")
        source.part(f"environment.obstacles[{first + len(obstacles)}].radius_m", f"{path}.circle.radius")
        obstacles.append(
            {
                "shape": "circle",
                "center_m": point,
                "radius_m": circle["circle"].get("radius"),
                "charted": True,
            }
        )
    return obstacles, (
        ["inclusion geofences skipped (the mission has no keep-in area): " + ", ".join(skipped)]
        if skipped
        else []
    )


def _same_shape(a: dict[str, Any], b: dict[str, Any]) -> bool:
    if a["shape"] != b.get("shape"):
        return False
    if a["shape"] == "circle":
        return math.dist(a["center_m"], b["center_m"]) < 1e-3 and abs(a["radius_m"] - b["radius_m"]) < 1e-6
    return len(a["points_m"]) == len(b["points_m"]) and all(
        math.dist(p, q) < 1e-3 for p, q in zip(a["points_m"], b["points_m"], strict=True)
    )


def _merge_fences(base_obstacles: list[dict[str, Any]], fences: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The base's moving obstacles and those its fences read back (in the base's order, with their names
    and ``charted`` flags), then the new fences."""
    merged, used = [], set()
    for obstacle in base_obstacles:
        match = next(
            (k for k, fence in enumerate(fences) if k not in used and _same_shape(fence, obstacle)), None
        )
        if match is not None:
            used.add(match)
        if match is not None or obstacle.get("velocity_mps") is not None:
            merged.append(obstacle)
    return merged + [fence for k, fence in enumerate(fences) if k not in used]


def _origin_or_error(origin: Origin | None) -> Origin:
    if origin is None:
        raise MissionError.at(
            "mission.plannedHomePosition",
            "the plan has no home position and no origin was given: give --origin LAT,LON",
        )
    return origin


def mission_from_plan(
    text: str | bytes, *, origin: Origin | None = None, base: Mission | None = None, name: str = "imported"
) -> Imported:
    """Read a QGC ``.plan`` into a mission (over ``base``: its start and route are replaced, and its
    static obstacles by the plan's exclusion fences when it has any; a fence that is one of them read
    back keeps its name and ``charted`` flag). The origin: ``origin``, else the base's, else
    ``plannedHomePosition``."""
    data = parse_json_text(text)
    if not isinstance(data, dict) or data.get("fileType") != "Plan":
        raise MissionError.at("fileType", 'must be "Plan" (a QGroundControl plan file)')
    plan_mission = data.get("mission")
    if not isinstance(plan_mission, dict) or not isinstance(plan_mission.get("items"), list):
        raise MissionError.at("mission.items", "must be the list of mission items")
    raw_items = plan_mission["items"]
    if len(raw_items) > _MAX_ITEMS:
        raise MissionError.at("mission.items", f"holds {len(raw_items)} items; at most {_MAX_ITEMS} are read")
    items = [_plan_item(raw, f"mission.items[{k}]") for k, raw in enumerate(raw_items)]
    chosen = _origin_or_error(choose_origin(origin, base, _plan_origin(plan_mission)))
    frame = GeoFrame.from_origin(chosen)
    document = base_document(base, name)
    document["origin"] = chosen.model_dump(mode="json", exclude_defaults=True)
    source = SourceMap()
    home = (frame.lat0_deg, frame.lon0_deg)
    warnings = place_items(document, items, frame, home, source)
    environment = document.setdefault("environment", {})
    base_obstacles = environment.get("obstacles", [])
    kept = [o for o in base_obstacles if o.get("velocity_mps") is not None]
    obstacles, fence_warnings = _fence_obstacles(data.get("geoFence"), frame, source, len(kept))
    if obstacles:
        environment["obstacles"] = _merge_fences(base_obstacles, obstacles)
    fit_grid_cell(document, warnings)
    return Imported(validate_assembled(document, source), tuple(warnings + fence_warnings))


# --- QGC WPL 110 ----------------------------------------------------------------------------------


def _wpl_number(value: float | None) -> str:
    return "0" if value is None else repr(float(value))


def mission_to_wpl(mission: Mission) -> tuple[str, list[str]]:
    """The start and route as a ``QGC WPL 110`` list (item 0: home at the origin)."""
    frame = require_frame(mission, "A QGC WPL waypoint list")
    home = MavItem(16, FRAME_GLOBAL, (0.0, 0.0, 0.0, 0.0, frame.lat0_deg, frame.lon0_deg, frame.alt0_m))
    lines = [WPL_HEADER]
    for k, item in enumerate([home, *items_of_mission(mission, frame)]):
        fields = [
            str(k),
            "1" if k == 0 else "0",
            str(item.frame),
            str(item.command),
            *(_wpl_number(v) for v in item.params),
            "1",
        ]
        lines.append("\t".join(fields))
    lost = _lost_in_export(mission, "a waypoint list")
    if mission.environment.obstacles:
        lost.append(
            f"{len(mission.environment.obstacles)} obstacles are not written: a waypoint list has no fences"
        )
    return "\n".join(lines) + "\n", lost


def _wpl_item(line: str, number: int) -> tuple[int, MavItem]:
    path = f"line {number}"
    fields = line.split("\t") if "\t" in line else line.split()
    if len(fields) != 12:
        raise MissionError.at(
            path,
            f"has {len(fields)} fields; a QGC WPL 110 item has 12 (INDEX CURRENT FRAME "
            "COMMAND P1 P2 P3 P4 LAT LON ALT AUTOCONTINUE)",
        )
    try:
        index, _current, frame, command = (int(v) for v in fields[:4])
        params = tuple(float(v) for v in fields[4:11])
    except ValueError:
        raise MissionError.at(path, "fields 1-4 must be integers and 5-11 numbers") from None
    return index, MavItem(command, frame, tuple(None if math.isnan(v) else v for v in params), path)


def mission_from_wpl(
    text: str | bytes, *, origin: Origin | None = None, base: Mission | None = None, name: str = "imported"
) -> Imported:
    """Read a ``QGC WPL 110`` list; item 0 is home (the origin unless one is given or the base has one)."""
    if isinstance(text, bytes):
        text = text.decode("utf-8-sig", errors="replace")
    lines = text.splitlines()
    if not lines or not lines[0].strip().startswith("QGC WPL"):
        raise MissionError.at("line 1", f"must be the header {WPL_HEADER!r}")
    if lines[0].split()[-1] != "110":
        raise MissionError.at("line 1", f"only version 110 is read ({lines[0].strip()[:30]!r})")
    numbered = [(n, line) for n, line in enumerate(lines[1:], start=2) if line.strip()]
    if len(numbered) > _MAX_ITEMS:
        raise MissionError.at(
            "line 2", f"the list holds {len(numbered)} items; at most {_MAX_ITEMS} are read"
        )
    items = [_wpl_item(line, n) for n, line in numbered]
    if not items or items[0][0] != 0:
        raise MissionError.at("line 2", "item 0 (the home position) must come first")
    home_item = items[0][1]
    home_position = home_item.position
    in_file = Origin(lat_deg=home_position[0], lon_deg=home_position[1]) if home_position else None
    chosen = _origin_or_error(choose_origin(origin, base, in_file))
    frame = GeoFrame.from_origin(chosen)
    document = base_document(base, name)
    document["origin"] = chosen.model_dump(mode="json", exclude_defaults=True)
    source = SourceMap()
    home = home_position[:2] if home_position else (frame.lat0_deg, frame.lon0_deg)
    warnings = place_items(document, [item for _, item in items[1:]], frame, home, source)
    fit_grid_cell(document, warnings)
    return Imported(validate_assembled(document, source), tuple(warnings))
