"""GeoJSON in and out: every example round trips within 1 mm; a third-party file imports at the
points pymap3d gives; what a mission cannot represent is refused at the feature and property."""

from __future__ import annotations

import json
import math
from typing import Any

import pymap3d
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from missions.errors import MissionError
from missions.formats import export_mission, import_mission
from missions.formats.geojson import mission_to_geojson
from missions.schema import Mission, Origin, load_mission
from tests.missions.formats.conftest import EXAMPLES, SAMPLES


def assert_same_document(a: Any, b: Any, path: str = "", tol: float = 1e-3) -> None:
    """Equal JSON documents, numbers within ``tol`` (the 1 mm of the geodetic round trip)."""
    if isinstance(a, dict):
        assert isinstance(b, dict) and set(a) == set(b), f"{path}: keys {sorted(a)} vs {sorted(b)}"
        for key in a:
            assert_same_document(a[key], b[key], f"{path}.{key}", tol)
    elif isinstance(a, list | tuple):
        assert isinstance(b, list | tuple) and len(a) == len(b), f"{path}: lengths differ"
        for k, (x, y) in enumerate(zip(a, b, strict=True)):
            assert_same_document(x, y, f"{path}[{k}]", tol)
    elif isinstance(a, float | int) and not isinstance(a, bool):
        assert isinstance(b, float | int) and abs(a - b) <= tol, f"{path}: {a} vs {b}"
    else:
        assert a == b, f"{path}: {a!r} vs {b!r}"


def _with_origin(mission: Mission) -> Mission:
    if mission.origin is not None:
        return mission
    return mission.model_copy(update={"origin": Origin(lat_deg=43.10, lon_deg=5.93)})


@pytest.mark.parametrize("path", sorted(EXAMPLES.glob("*.json")), ids=lambda p: p.stem)
def test_every_example_round_trips(path: Any) -> None:
    mission = _with_origin(load_mission(path))
    exported = export_mission(mission, "geojson")
    assert exported.media_type == "application/geo+json" and exported.warnings == ()
    imported = import_mission(exported.text, "geojson")
    assert imported.warnings == ()
    assert_same_document(mission.model_dump(mode="json"), imported.mission.model_dump(mode="json"))


def test_features_are_in_lon_lat_order_at_pymap3d_positions() -> None:
    mission = load_mission(EXAMPLES / "canal_wall_following.json")
    assert mission.origin is not None
    collection = mission_to_geojson(mission)
    route = next(f for f in collection["features"] if f["properties"]["kind"] == "route")
    assert route["geometry"]["type"] == "LineString"
    for (lon, lat), (north, east) in zip(
        route["geometry"]["coordinates"], mission.route.waypoints_m or [], strict=True
    ):
        n, e, _ = pymap3d.geodetic2ned(lat, lon, 0.0, mission.origin.lat_deg, mission.origin.lon_deg, 0.0)
        assert math.dist((n, e), (north, east)) < 1e-6
    kinds = [f["properties"]["kind"] for f in collection["features"]]
    assert kinds.count("wall") == len(mission.environment.walls)
    assert collection["properties"]["format"] == "auv-mission/1"
    assert "walls" not in collection["properties"]["mission"]["environment"]  # geometry lives in features


def test_a_third_party_file_imports_as_a_waypoints_mission() -> None:
    imported = import_mission((SAMPLES / "harbour_route.geojson").read_bytes(), "geojson", name="harbour")
    mission = imported.mission
    assert any("origin" in w for w in imported.warnings) and any("start" in w for w in imported.warnings)
    assert mission.origin == Origin(lat_deg=47.632, lon_deg=-122.26)  # the route's first point
    sample = json.loads((SAMPLES / "harbour_route.geojson").read_text())
    coordinates = sample["features"][0]["geometry"]["coordinates"]
    for (lon, lat), point in zip(coordinates, mission.route.waypoints_m or [], strict=True):
        n, e, _ = pymap3d.geodetic2ned(lat, lon, 0.0, 47.632, -122.26, 0.0)
        assert math.dist((n, e), point) < 1e-5
    assert mission.start.position_m == (0.0, 0.0)
    north, east = mission.route.waypoints_m[1]  # type: ignore[index]
    assert mission.start.heading_deg == pytest.approx(math.degrees(math.atan2(east, north)) % 360, abs=1e-6)
    assert mission.task.kind == "waypoints" and mission.name == "harbour"
    assert [w.name for w in mission.environment.walls] == ["east quay"]
    circle, polygon = mission.environment.obstacles
    assert circle.shape == "circle" and circle.radius_m == 3.5
    assert polygon.shape == "polygon" and len(polygon.points_m) == 4  # GeoJSON's closing point dropped


def _collection(*features: dict[str, Any]) -> str:
    route = {
        "type": "Feature",
        "properties": {"kind": "route"},
        "geometry": {"type": "LineString", "coordinates": [[5.93, 43.10], [5.931, 43.101]]},
    }
    return json.dumps({"type": "FeatureCollection", "features": [route, *features]})


def _point(lon: float = 5.9305, lat: float = 43.1005) -> dict[str, Any]:
    return {"type": "Point", "coordinates": [lon, lat]}


@pytest.mark.parametrize(
    ("feature", "path", "words"),
    [
        (
            {"type": "Feature", "properties": {"kind": "buoy"}, "geometry": _point()},
            "features[1].properties.kind",
            "one of start, wall",
        ),
        (
            {"type": "Feature", "properties": None, "geometry": _point()},
            "features[1].properties.kind",
            "must say",
        ),
        (
            {"type": "Feature", "properties": {"kind": "obstacle"}, "geometry": _point()},
            "features[1].properties.radius_m",
            "radius_m",
        ),
        (
            {
                "type": "Feature",
                "properties": {"kind": "obstacle", "colour": "red", "radius_m": 2},
                "geometry": _point(),
            },
            "features[1].properties.colour",
            "no property 'colour'",
        ),
        (
            {
                "type": "Feature",
                "properties": {"kind": "wall"},
                "geometry": {"type": "MultiLineString", "coordinates": [[[5.93, 43.1], [5.931, 43.1]]]},
            },
            "features[1].geometry.type",
            "LineString, not MultiLineString",
        ),
        (
            {
                "type": "Feature",
                "properties": {"kind": "obstacle"},
                "geometry": {
                    "type": "Polygon",
                    "coordinates": [
                        [[5.93, 43.1], [5.932, 43.1], [5.932, 43.102], [5.93, 43.1]],
                        [[5.9305, 43.1005], [5.931, 43.1005], [5.931, 43.101], [5.9305, 43.1005]],
                    ],
                },
            },
            "features[1].geometry.coordinates[1]",
            "holes",
        ),
        (
            {
                "type": "Feature",
                "properties": {"kind": "target_track", "times_s": [0]},
                "geometry": {"type": "LineString", "coordinates": [[5.93, 43.1], [5.931, 43.1]]},
            },
            "features[1].properties.times_s",
            "one time",
        ),
        (
            {"type": "Feature", "properties": {"kind": "obstacle", "radius_m": -1}, "geometry": _point()},
            "features[1].properties.radius_m",
            "greater than 0",
        ),
        (
            {"type": "Feature", "properties": {"kind": "start"}, "geometry": _point(7.5, 43.1)},
            "features[1].geometry.coordinates[0]",
            "km from the mission's origin",
        ),
        (
            {
                "type": "Feature",
                "properties": {"kind": "wall"},
                "geometry": {"type": "LineString", "coordinates": [[5.93, 43.1]]},
            },
            "features[1].geometry.coordinates",
            "at least 2",
        ),
    ],
)
def test_what_cannot_be_represented_is_refused_at_its_feature(
    feature: dict[str, Any], path: str, words: str
) -> None:
    with pytest.raises(MissionError) as caught:
        import_mission(_collection(feature), "geojson", origin=Origin(lat_deg=43.10, lon_deg=5.93))
    assert any(e["path"] == path and words in e["message"] for e in caught.value.errors), caught.value.errors


def test_a_mission_property_error_points_into_the_collection_properties() -> None:
    doc = json.loads(export_mission(load_mission(EXAMPLES / "canal_wall_following.json"), "geojson").text)
    doc["properties"]["mission"]["vehicle"]["length_m"] = -3
    with pytest.raises(MissionError) as caught:
        import_mission(json.dumps(doc), "geojson")
    assert caught.value.errors[0]["path"] == "properties.mission.vehicle.length_m"


def test_export_without_an_origin_says_so() -> None:
    mission = load_mission(EXAMPLES / "cluttered_transit.json")
    assert mission.origin is None
    with pytest.raises(MissionError) as caught:
        export_mission(mission, "geojson")
    assert caught.value.errors[0]["path"] == "origin" and "no origin" in caught.value.errors[0]["message"]


_coordinate = st.floats(-9_000.0, 9_000.0, allow_nan=False)
_point_m = st.tuples(_coordinate, _coordinate)


@st.composite
def _missions(draw: st.DrawFn) -> Mission:
    waypoints = draw(st.lists(_point_m, min_size=1, max_size=8))
    walls = draw(st.lists(st.lists(_point_m, min_size=2, max_size=5), max_size=3))
    circles = draw(st.lists(st.tuples(_point_m, st.floats(0.5, 50.0)), max_size=4))
    return Mission.model_validate(
        {
            "format": "auv-mission/1",
            "name": "random",
            "origin": {"lat_deg": draw(st.floats(-75.0, 75.0)), "lon_deg": draw(st.floats(-180.0, 180.0))},
            "start": {
                "position_m": draw(_point_m),
                "heading_deg": draw(st.floats(0.0, 359.0)),
                "depth_m": 3.0,
            },
            "environment": {
                "walls": [{"points_m": w} for w in walls],
                "obstacles": [{"shape": "circle", "center_m": c, "radius_m": r} for c, r in circles],
            },
            "route": {"waypoints_m": waypoints},
            "task": {"kind": "waypoints"},
            "grid": {"cell_m": 50.0},
        }
    )


@settings(max_examples=60, deadline=None)
@given(mission=_missions())
def test_random_missions_round_trip_within_a_millimetre(mission: Mission) -> None:
    back = import_mission(export_mission(mission, "geojson").text, "geojson").mission
    assert_same_document(mission.model_dump(mode="json"), back.model_dump(mode="json"))
