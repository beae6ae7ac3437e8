"""A mission as a GeoJSON FeatureCollection (RFC 7946: WGS-84, ``[lon, lat]`` order), in and out.

Each placed thing is a Feature whose ``properties.kind`` says what it is:

| kind | geometry | properties |
|---|---|---|
| ``start`` | Point | ``depth_m``, ``heading_deg``, ``speed_mps`` |
| ``wall`` | LineString | ``name``, ``charted`` |
| ``obstacle`` | Point (disc) or Polygon | ``radius_m``, ``velocity_mps`` (Point), ``name``, ``charted`` |
| ``route`` | LineString, or Point for one waypoint | |
| ``target_track`` | LineString, or Point for one sample | ``times_s`` (one per vertex), ``radius_m`` |
| ``coverage_area`` | Polygon | |

The rest of the mission (vehicle, sonar, task, planner, ...) travels in the collection's foreign
member ``properties.mission``, without the geometry the features carry; ``properties.format`` is
``auv-mission/1``. A third-party file without them imports as a waypoints mission. Anything the
mission cannot represent (another kind, a MultiPolygon, a hole, an unknown property) is refused
with the feature's index and the property named. simplestyle keys (``stroke``, ``fill``, ...),
``title`` and ``description`` are ignored.
"""

from __future__ import annotations

from typing import Any

from geojson_pydantic import Feature, FeatureCollection, LineString, Point, Polygon
from geojson_pydantic.geometries import Geometry
from pydantic import ValidationError

from missions.errors import MissionError, describe_errors
from missions.formats.assembly import (
    Imported,
    SourceMap,
    base_document,
    bearing_deg,
    check_reach,
    choose_origin,
    fit_grid_cell,
    require_frame,
    validate_assembled,
)
from missions.geodetic import GeoFrame
from missions.loading import parse_json_text
from missions.schema import FORMAT, Mission, Origin

__all__ = ["mission_to_geojson", "mission_from_geojson", "KINDS"]

KINDS = ("start", "wall", "obstacle", "route", "target_track", "coverage_area")
_ALLOWED = {
    "start": {"depth_m", "heading_deg", "speed_mps"},
    "wall": {"name", "charted"},
    "obstacle": {"shape", "name", "charted", "radius_m", "velocity_mps"},
    "route": set(),
    "target_track": {"times_s", "radius_m"},
    "coverage_area": set(),
}
_GEOMETRIES = {
    "start": ("Point",),
    "wall": ("LineString",),
    "obstacle": ("Point", "Polygon"),
    "route": ("LineString", "Point"),
    "target_track": ("LineString", "Point"),
    "coverage_area": ("Polygon",),
}
_Feature = Feature[Geometry, dict[str, Any]]
_Collection = FeatureCollection[_Feature]
_IGNORED = {
    "kind",
    "title",
    "description",
    "stroke",
    "stroke-width",
    "stroke-opacity",
    "fill",
    "fill-opacity",
    "marker-color",
    "marker-size",
    "marker-symbol",
}


# --- export -----------------------------------------------------------------------------------


def _positions(frame: GeoFrame, points_m: list[list[float]]) -> list[list[float]]:
    lat, lon = frame.to_geodetic([p[0] for p in points_m], [p[1] for p in points_m])
    return [[float(x), float(y)] for x, y in zip(lon.tolist(), lat.tolist(), strict=True)]


def _line_or_point(frame: GeoFrame, points_m: list[list[float]]) -> dict[str, Any]:
    coordinates = _positions(frame, points_m)
    if len(coordinates) == 1:
        return {"type": "Point", "coordinates": coordinates[0]}
    return {"type": "LineString", "coordinates": coordinates}


def _polygon(frame: GeoFrame, points_m: list[list[float]]) -> dict[str, Any]:
    ring = _positions(frame, points_m)
    return {"type": "Polygon", "coordinates": [ring + [ring[0]]]}


def _feature(geometry: dict[str, Any], kind: str, **properties: Any) -> dict[str, Any]:
    return {"type": "Feature", "geometry": geometry, "properties": {"kind": kind, **properties}}


def _environment_features(frame: GeoFrame, environment: dict[str, Any]) -> list[dict[str, Any]]:
    features = []
    for wall in environment.pop("walls", []):
        features.append(_feature(_line_or_point(frame, wall.pop("points_m")), "wall", **wall))
    for obstacle in environment.pop("obstacles", []):
        if obstacle["shape"] == "circle":
            center = obstacle.pop("center_m")
            geometry = {"type": "Point", "coordinates": _positions(frame, [center])[0]}
        else:
            geometry = _polygon(frame, obstacle.pop("points_m"))
        features.append(_feature(geometry, "obstacle", **obstacle))
    return features


def _task_features(frame: GeoFrame, task: dict[str, Any]) -> list[dict[str, Any]]:
    if task["kind"] == "target_following":
        target = task["target"]
        track = target.pop("track")
        return [
            _feature(
                _line_or_point(frame, [s["position_m"] for s in track]),
                "target_track",
                times_s=[s["t_s"] for s in track],
            )
        ]
    if task["kind"] == "coverage":
        return [_feature(_polygon(frame, task.pop("area_m")), "coverage_area")]
    return []


def mission_to_geojson(mission: Mission) -> dict[str, Any]:
    """The mission as a FeatureCollection; needs the mission's ``origin``."""
    frame = require_frame(mission, "GeoJSON")
    document = mission.model_dump(mode="json", exclude_unset=True)
    start = document["start"]
    features = [
        _feature(
            {"type": "Point", "coordinates": _positions(frame, [start.pop("position_m")])[0]},
            "start",
            **start,
        )
    ]
    del document["start"]
    features += _environment_features(frame, document.setdefault("environment", {}))
    route = document.setdefault("route", {})
    if route.get("waypoints_m"):
        features.append(_feature(_line_or_point(frame, route.pop("waypoints_m")), "route"))
    features += _task_features(frame, document["task"])
    return {
        "type": "FeatureCollection",
        "properties": {"format": FORMAT, "mission": document},
        "features": features,
    }


# --- import -----------------------------------------------------------------------------------


def _validated_collection(data: Any) -> _Collection:
    if not isinstance(data, dict) or data.get("type") != "FeatureCollection":
        raise MissionError.at(
            "type", 'a mission comes as a GeoJSON FeatureCollection ("type": "FeatureCollection")'
        )
    try:
        return _Collection.model_validate(data)
    except ValidationError as exc:
        errors = describe_errors(exc.errors(include_url=False, include_input=False))
        for error in errors:  # geojson-pydantic's union tags ("geometry.Polygon.coordinates")
            for name in (
                "Point",
                "LineString",
                "Polygon",
                "MultiPoint",
                "MultiLineString",
                "MultiPolygon",
                "GeometryCollection",
            ):
                error["path"] = error["path"].replace(f".{name}.", ".").replace(f".{name}[", "[")
        raise MissionError(errors) from None


def _collection_properties(data: dict[str, Any]) -> tuple[dict[str, Any] | None, Origin | None]:
    properties = data.get("properties")
    if properties is None:
        return None, None
    if not isinstance(properties, dict):
        raise MissionError.at("properties", "must be an object")
    if properties.get("format", FORMAT) != FORMAT:
        raise MissionError.at(
            "properties.format", f"must be {FORMAT!r} (the mission format these properties follow)"
        )
    mission = properties.get("mission")
    if mission is None:
        return None, None
    if not isinstance(mission, dict):
        raise MissionError.at("properties.mission", "must be an auv-mission/1 object without its geometry")
    origin = mission.get("origin")
    try:
        return mission, (Origin.model_validate(origin) if origin is not None else None)
    except ValidationError as exc:
        raise MissionError(
            [
                {"path": "properties.mission.origin." + e["path"], "message": e["message"]}
                for e in describe_errors(exc.errors(include_url=False, include_input=False))
            ]
        ) from None


def _kind_of(index: int, feature: _Feature) -> tuple[str, dict[str, Any]]:
    where = f"features[{index}]"
    properties = dict(feature.properties or {})
    kind = properties.get("kind")
    if kind not in KINDS:
        raise MissionError.at(
            f"{where}.properties.kind",
            f"must say what the feature is: one of {', '.join(KINDS)}"
            + (f" (got {str(kind)[:40]!r})" if kind is not None else ""),
        )
    geometry = feature.geometry
    if geometry is None or geometry.type not in _GEOMETRIES[kind]:
        got = "no geometry" if geometry is None else geometry.type
        raise MissionError.at(
            f"{where}.geometry.type", f"a {kind} is a {' or '.join(_GEOMETRIES[kind])}, not {got}"
        )
    for key in properties:
        if key not in _ALLOWED[kind] and key not in _IGNORED:
            raise MissionError.at(
                f"{where}.properties.{key}",
                f"a {kind} feature has no property {key!r} "
                f"(it may carry: {', '.join(sorted(_ALLOWED[kind])) or 'none'})",
            )
    return kind, {k: v for k, v in properties.items() if k in _ALLOWED[kind]}


class _Reader:
    """Turns features into mission parts in the local frame, recording where each came from."""

    def __init__(self, frame: GeoFrame, source: SourceMap) -> None:
        self.frame, self.source = frame, source

    def points(self, positions: Any, path: str) -> list[list[float]]:
        lon = [float(p[0]) for p in positions]
        lat = [float(p[1]) for p in positions]
        north, east = self.frame.to_local(lat, lon)
        points = [[float(n), float(e)] for n, e in zip(north.tolist(), east.tolist(), strict=True)]
        for k, point in enumerate(points):
            check_reach((point[0], point[1]), f"{path}[{k}]")
        return points

    def geometry_points(self, index: int, geometry: Any) -> list[list[float]]:
        path = f"features[{index}].geometry.coordinates"
        if isinstance(geometry, Point):
            return self.points([geometry.coordinates], path)
        if isinstance(geometry, LineString):
            return self.points(geometry.coordinates, path)
        assert isinstance(geometry, Polygon)
        if len(geometry.coordinates) > 1:
            raise MissionError.at(
                f"{path}[1]", "a polygon with holes cannot be represented: give its outer ring only"
            )
        ring = self.points(geometry.coordinates[0], f"{path}[0]")
        return ring[:-1]  # GeoJSON closes the ring; the mission does not repeat the first point


def _place(
    document: dict[str, Any],
    reader: _Reader,
    index: int,
    kind: str,
    properties: dict[str, Any],
    geometry: Any,
) -> None:
    where = f"features[{index}]"
    points = reader.geometry_points(index, geometry)
    coordinates = f"{where}.geometry.coordinates" + ("[0]" if isinstance(geometry, Polygon) else "")
    environment = document.setdefault("environment", {})
    if kind == "start":
        document["start"] = {**properties, "position_m": points[0]}
        reader.source.part("start", f"{where}.properties")
        reader.source.coordinates("start.position_m", f"{where}.geometry.coordinates")
    elif kind == "wall":
        walls = environment.setdefault("walls", [])
        path = f"environment.walls[{len(walls)}]"
        walls.append({**properties, "points_m": points})
        reader.source.part(path, f"{where}.properties")
        reader.source.coordinates(f"{path}.points_m", coordinates)
    elif kind == "obstacle":
        obstacles = environment.setdefault("obstacles", [])
        path = f"environment.obstacles[{len(obstacles)}]"
        if isinstance(geometry, Point):
            if "radius_m" not in properties:
                raise MissionError.at(
                    f"{where}.properties.radius_m", "a Point obstacle is a disc: give its radius_m"
                )
            obstacles.append({**properties, "shape": "circle", "center_m": points[0]})
            reader.source.coordinates(f"{path}.center_m", coordinates)
        else:
            if "radius_m" in properties or "velocity_mps" in properties:
                key = "radius_m" if "radius_m" in properties else "velocity_mps"
                raise MissionError.at(
                    f"{where}.properties.{key}",
                    "only a Point obstacle (a disc) has this; a polygon "
                    "obstacle is static and shaped by its ring",
                )
            obstacles.append({**properties, "shape": "polygon", "points_m": points})
            reader.source.coordinates(f"{path}.points_m", coordinates)
        reader.source.part(path, f"{where}.properties")
    elif kind == "route":
        document.setdefault("route", {})["waypoints_m"] = points
        reader.source.coordinates("route.waypoints_m", coordinates)
    elif kind == "target_track":
        _place_target(document, reader, where, properties, points)
    else:
        document.setdefault("task", {})["area_m"] = points
        reader.source.coordinates("task.area_m", coordinates)


def _place_target(
    document: dict[str, Any],
    reader: _Reader,
    where: str,
    properties: dict[str, Any],
    points: list[list[float]],
) -> None:
    times = properties.get("times_s")
    if not isinstance(times, list) or len(times) != len(points):
        raise MissionError.at(
            f"{where}.properties.times_s",
            f"needs one time (s from the start) per vertex: {len(points)} numbers",
        )
    task = document.setdefault("task", {})
    if task.get("kind") != "target_following":
        task.clear()
        task.update({"kind": "target_following", "follow_distance_m": 8.5})
    target = task.setdefault("target", {})
    target["track"] = [{"t_s": t, "position_m": p} for t, p in zip(times, points, strict=True)]
    if "radius_m" in properties:
        target["radius_m"] = properties["radius_m"]
    reader.source.part("task.target", f"{where}.properties")
    for k in range(len(points)):
        reader.source.part(f"task.target.track[{k}].t_s", f"{where}.properties.times_s[{k}]")
        reader.source.part(f"task.target.track[{k}].position_m", f"{where}.geometry.coordinates[{k}]")


def _first_position(collection: _Collection) -> tuple[float, float]:
    for kind in ("start", "route"):
        for feature in collection.features:
            geometry = feature.geometry
            if (feature.properties or {}).get("kind") != kind or geometry is None:
                continue
            if isinstance(geometry, Point):
                return float(geometry.coordinates[1]), float(geometry.coordinates[0])
            if isinstance(geometry, LineString):
                return float(geometry.coordinates[0][1]), float(geometry.coordinates[0][0])
    raise MissionError.at(
        "features", "needs a start or a route feature (and an origin to place them: --origin)"
    )


def _complete(document: dict[str, Any], warnings: list[str]) -> None:
    """Fill what a third-party file leaves out: the start from the route, its heading, the task."""
    waypoints = document.get("route", {}).get("waypoints_m") or []
    if "start" not in document:
        if not waypoints:
            raise MissionError.at("features", "needs a start Point or a route to start from")
        document["start"] = {"position_m": waypoints[0]}
        warnings.append("no start feature: the vehicle starts at the route's first waypoint")
    start = document["start"]
    if "heading_deg" not in start:
        ahead = next((w for w in waypoints if w != start["position_m"]), None)
        if ahead is not None:
            start["heading_deg"] = round(bearing_deg(tuple(start["position_m"]), tuple(ahead)), 9) % 360.0


def mission_from_geojson(
    text: str | bytes, *, origin: Origin | None = None, base: Mission | None = None, name: str = "imported"
) -> Imported:
    """Read a FeatureCollection into a mission (over ``base`` when given: its features are replaced).

    The origin is ``origin`` if given, else the base mission's, else ``properties.mission.origin``,
    else the start (or first route point), with a warning.
    """
    data = parse_json_text(text)
    collection = _validated_collection(data)
    document_in_file, origin_in_file = _collection_properties(data)
    warnings: list[str] = []
    chosen = choose_origin(origin, base, origin_in_file)
    if chosen is None:
        lat_deg, lon_deg = _first_position(collection)
        chosen = Origin(lat_deg=lat_deg, lon_deg=lon_deg)
        warnings.append(
            f"no origin given: the local frame's origin is placed at the start ({lat_deg:.7f}, {lon_deg:.7f})"
        )
    if document_in_file is not None:
        document = {**base_document(base, name), **document_in_file}
    else:
        document = base_document(base, name)
    document["origin"] = chosen.model_dump(mode="json", exclude_defaults=True)
    source = SourceMap()
    source.part("", "properties.mission")
    reader = _Reader(GeoFrame.from_origin(chosen), source)
    kinds = [_kind_of(i, feature) for i, feature in enumerate(collection.features)]
    for kind in {k for k, _ in kinds} & {"wall", "obstacle"}:
        document.setdefault("environment", {})[f"{kind}s"] = []  # the file's replace the base's
    for index, ((kind, properties), feature) in enumerate(zip(kinds, collection.features, strict=True)):
        _place(document, reader, index, kind, properties, feature.geometry)
    _complete(document, warnings)
    fit_grid_cell(document, warnings)
    return Imported(validate_assembled(document, source), tuple(warnings))
