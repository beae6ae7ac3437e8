"""QGroundControl ``.plan`` and ``QGC WPL 110``: files as QGC writes them import at pymap3d's points,
with skipped commands listed; exports read back to the same start and route."""

from __future__ import annotations

import json
import math
from typing import Any

import pymap3d
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from missions.errors import MissionError
from missions.formats import export_mission, import_mission
from missions.schema import Mission, Origin, load_mission
from tests.missions.formats.conftest import EXAMPLES, SAMPLES
from tests.missions.formats.test_geojson import assert_same_document

HOME = (47.632, -122.26)


def _local(lat: float, lon: float, origin: tuple[float, float] = HOME) -> tuple[float, float]:
    n, e, _ = pymap3d.geodetic2ned(lat, lon, 0.0, origin[0], origin[1], 0.0)
    return float(n), float(e)


def test_a_plan_as_qgc_writes_it() -> None:
    imported = import_mission(
        (SAMPLES / "ardusub_inspection.plan").read_bytes(), "qgc-plan", name="inspection"
    )
    mission = imported.mission
    assert mission.origin == Origin(lat_deg=HOME[0], lon_deg=HOME[1])  # plannedHomePosition
    assert math.dist(mission.start.position_m, _local(47.63205, -122.25995)) < 1e-5  # the takeoff item
    assert mission.start.depth_m == 2.0  # ArduSub: altitude -2 m is 2 m deep
    expected = [_local(47.6335, -122.259), _local(47.6341, -122.2565), _local(47.6362, -122.255)]
    for point, want in zip(
        mission.route.waypoints_m or [], expected, strict=True
    ):  # params form, coordinate form, land
        assert math.dist(point, want) < 1e-5
    assert mission.route.goal_tolerance_m == 4.0  # the waypoints' acceptance radius (param 2)
    skipped = next(w for w in imported.warnings if w.startswith("skipped"))
    assert (
        "mission.items[1].params (command 178)" in skipped
        and "mission.items[4].params (command 205)" in skipped
    )
    assert any("inclusion geofences skipped" in w and "geoFence.polygons[0]" in w for w in imported.warnings)
    assert any("depths range over 2 to 5 m" in w for w in imported.warnings)
    polygon, circle = mission.environment.obstacles
    assert polygon.shape == "polygon" and polygon.charted and len(polygon.points_m) == 3
    assert math.dist(polygon.points_m[0], _local(47.635, -122.26)) < 1e-5
    assert circle.shape == "circle" and circle.radius_m == 6.5 and circle.charted
    north, east = mission.route.waypoints_m[0]  # type: ignore[index]
    n0, e0 = mission.start.position_m
    assert mission.start.heading_deg == pytest.approx(
        math.degrees(math.atan2(east - e0, north - n0)) % 360, abs=1e-6
    )


def test_an_origin_given_wins_over_the_home_position() -> None:
    origin = Origin(lat_deg=47.63, lon_deg=-122.258)
    mission = import_mission(
        (SAMPLES / "ardusub_inspection.plan").read_bytes(), "qgc-plan", origin=origin
    ).mission
    assert mission.origin == origin
    assert math.dist(mission.route.waypoints_m[0], _local(47.6335, -122.259, (47.63, -122.258))) < 1e-5  # type: ignore[index]


def _plan(*items: dict[str, Any], home: Any = (47.632, -122.26, 0)) -> str:
    return json.dumps(
        {
            "fileType": "Plan",
            "version": 1,
            "groundStation": "QGroundControl",
            "mission": {
                "version": 2,
                "firmwareType": 3,
                "vehicleType": 12,
                "plannedHomePosition": list(home) if home else None,
                "items": list(items),
            },
            "geoFence": {"circles": [], "polygons": [], "version": 2},
            "rallyPoints": {"points": [], "version": 2},
        }
    )


def _waypoint(lat: float, lon: float, command: int = 16) -> dict[str, Any]:
    return {
        "type": "SimpleItem",
        "command": command,
        "frame": 3,
        "autoContinue": True,
        "doJumpId": 1,
        "params": [0, 0, 0, None, lat, lon, -3],
    }


@pytest.mark.parametrize(
    ("text", "path", "words"),
    [
        (
            _plan({"type": "ComplexItem", "complexItemType": "survey", "version": 5}),
            "mission.items[0].type",
            "ComplexItem ('survey') cannot be imported",
        ),
        (
            _plan(
                _waypoint(47.633, -122.26),
                {"type": "SimpleItem", "command": "16", "frame": 3, "params": [0] * 7},
            ),
            "mission.items[1].command",
            "integer",
        ),
        (
            _plan({"type": "SimpleItem", "command": 16, "frame": 3, "params": [0, 0, 0]}),
            "mission.items[0].params",
            "7 parameters",
        ),
        (_plan(_waypoint(47.633, -122.26), home=None), "mission.plannedHomePosition", "--origin"),
        (
            _plan({"type": "SimpleItem", "command": 178, "frame": 2, "params": [1, 1, -1, 0, 0, 0, 0]}),
            "mission.items",
            "nothing to fly",
        ),
        (_plan(_waypoint(48.9, -122.26)), "mission.items[0].params", "km from the mission's origin"),
        (json.dumps({"fileType": "KML"}), "fileType", '"Plan"'),
    ],
)
def test_bad_plans_are_refused_at_their_item(text: str, path: str, words: str) -> None:
    with pytest.raises(MissionError) as caught:
        import_mission(text, "qgc-plan")
    assert any(e["path"] == path and words in e["message"] for e in caught.value.errors), caught.value.errors


def test_rtl_returns_home_and_loiters_fly_as_waypoints() -> None:
    imported = import_mission(
        _plan(
            _waypoint(47.633, -122.26),
            _waypoint(47.634, -122.259, command=19),
            {"type": "SimpleItem", "command": 20, "frame": 2, "params": [0] * 7},
        ),
        "qgc-plan",
    )
    waypoints = imported.mission.route.waypoints_m or []
    assert len(waypoints) == 3 and math.dist(waypoints[-1], (0.0, 0.0)) < 1e-6
    assert any("LOITER_TIME" in w for w in imported.warnings)


def test_a_wpl_list_as_qgc_writes_it() -> None:
    imported = import_mission((SAMPLES / "ardusub_route.waypoints").read_text(), "qgc-wpl")
    mission = imported.mission
    assert mission.origin == Origin(lat_deg=HOME[0], lon_deg=HOME[1])  # item 0, the home position
    expected = [_local(47.6335, -122.259), _local(47.6341, -122.2565), _local(47.6362, -122.255)]
    for point, want in zip(mission.route.waypoints_m or [], expected, strict=True):
        assert math.dist(point, want) < 1e-5
    assert mission.start.position_m == mission.route.waypoints_m[0]  # type: ignore[index]
    assert mission.start.depth_m == 4.0 and mission.route.goal_tolerance_m == 3.0
    assert any("line 4 (command 178)" in w for w in imported.warnings)


@pytest.mark.parametrize(
    ("text", "path"),
    [
        ("QGC WPL 120\n", "line 1"),
        ("waypoints\n", "line 1"),
        ("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t47.6\t-122.2\t0\n", "line 2"),
        (
            "QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t47.6\t-122.2\t0\t1\n"
            "1\t0\t3\tX\t0\t0\t0\t0\t47.6\t-122.2\t0\t1\n",
            "line 3",
        ),
    ],
)
def test_bad_wpl_lists_are_refused_at_their_line(text: str, path: str) -> None:
    with pytest.raises(MissionError) as caught:
        import_mission(text, "qgc-wpl")
    assert caught.value.errors[0]["path"] == path


@pytest.mark.parametrize("format_name", ["qgc-plan", "qgc-wpl"])
@pytest.mark.parametrize("path", sorted(EXAMPLES.glob("*.json")), ids=lambda p: p.stem)
def test_examples_read_back_over_themselves_unchanged(format_name: str, path: Any) -> None:
    mission = load_mission(path)
    if mission.origin is None:
        mission = mission.model_copy(update={"origin": Origin(lat_deg=-33.86, lon_deg=151.21)})
    exported = export_mission(mission, format_name)
    back = import_mission(exported.text, format_name, base=mission)
    assert_same_document(mission.model_dump(mode="json"), back.mission.model_dump(mode="json"))


def test_the_exported_plan_has_qgcs_shape() -> None:
    mission = load_mission(EXAMPLES / "cluttered_transit.json").model_copy(
        update={"origin": Origin(lat_deg=47.632, lon_deg=-122.26)}
    )
    plan = json.loads(export_mission(mission, "qgc-plan").text)
    assert (plan["fileType"], plan["version"], plan["mission"]["version"]) == ("Plan", 1, 2)
    assert (plan["mission"]["firmwareType"], plan["mission"]["vehicleType"]) == (3, 12)
    assert plan["mission"]["plannedHomePosition"] == [47.632, -122.26, 0.0]
    items = plan["mission"]["items"]
    assert all(item["type"] == "SimpleItem" and len(item["params"]) == 7 for item in items)
    assert [item["doJumpId"] for item in items] == list(range(1, len(items) + 1))
    waypoints = [item for item in items if item["command"] == 16]
    assert len(waypoints) == len(mission.route.waypoints_m or [])
    lat, lon = waypoints[-1]["params"][4:6]
    assert math.dist(_local(lat, lon), mission.route.waypoints_m[-1]) < 1e-3  # type: ignore[index]
    assert waypoints[0]["params"][6] == -mission.start.depth_m
    static = [o for o in mission.environment.obstacles if getattr(o, "velocity_mps", None) is None]
    fences = plan["geoFence"]
    assert len(fences["polygons"]) + len(fences["circles"]) == len(static)
    assert all(not f["inclusion"] for f in fences["polygons"] + fences["circles"])


_point_m = st.tuples(st.floats(-9_000.0, 9_000.0), st.floats(-9_000.0, 9_000.0))


@settings(max_examples=60, deadline=None)
@given(
    start=_point_m,
    waypoints=st.lists(_point_m, min_size=1, max_size=10),
    lat0=st.floats(-75.0, 75.0),
    lon0=st.floats(-180.0, 180.0),
    depth=st.floats(0.0, 300.0),
    format_name=st.sampled_from(["qgc-plan", "qgc-wpl"]),
)
def test_random_routes_round_trip_within_a_millimetre(
    start: tuple[float, float],
    waypoints: list[tuple[float, float]],
    lat0: float,
    lon0: float,
    depth: float,
    format_name: str,
) -> None:
    assume(abs(lat0) > 0.5 or abs(lon0) > 0.5)  # QGC writes (0, 0) for "no position": Null Island stays out
    mission = Mission.model_validate(
        {
            "format": "auv-mission/1",
            "name": "r",
            "origin": {"lat_deg": lat0, "lon_deg": lon0},
            "start": {"position_m": start, "depth_m": depth},
            "route": {"waypoints_m": waypoints},
            "task": {"kind": "waypoints"},
            "grid": {"cell_m": 50.0},
        }
    )
    back = import_mission(export_mission(mission, format_name).text, format_name).mission
    assert math.dist(back.start.position_m, start) < 1e-3
    assert back.start.depth_m == pytest.approx(depth, abs=1e-9)
    assert len(back.route.waypoints_m or []) == len(waypoints)
    for got, want in zip(back.route.waypoints_m or [], waypoints, strict=True):
        assert math.dist(got, want) < 1e-3
