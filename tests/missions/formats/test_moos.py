"""MOOS-IvP out: the behaviour file flies the route in MOOS's x-east/y-north frame, the .moos block
ties that frame to the mission's origin."""

from __future__ import annotations

import re

import pytest

from missions.errors import MissionError
from missions.formats import export_mission
from missions.schema import load_mission
from tests.missions.formats.conftest import EXAMPLES


def _blocks(text: str) -> dict[str, dict[str, str]]:
    """``Behavior = NAME { key = value ... }`` blocks, parsed the way pHelmIvP reads them."""
    blocks = {}
    for kind, body in re.findall(r"Behavior\s*=\s*(\w+)\s*\{(.*?)\}", text, flags=re.S):
        pairs = [line.split("=", 1) for line in body.strip().splitlines() if "=" in line]
        blocks[kind] = {k.strip(): v.strip() for k, v in pairs}
    return blocks


def test_the_waypoint_behaviour_flies_the_route_in_x_east_y_north() -> None:
    mission = load_mission(EXAMPLES / "canal_wall_following.json")
    exported = export_mission(mission, "moos")
    assert exported.filename.endswith(".bhv")
    blocks = _blocks(exported.text)
    waypoint = blocks["BHV_Waypoint"]
    points = [tuple(float(v) for v in p.split(",")) for p in waypoint["points"].split(":")]
    assert len(points) == len(mission.route.waypoints_m or [])
    for (x, y), (north, east) in zip(points, mission.route.waypoints_m or [], strict=True):
        assert (x, y) == pytest.approx((east, north), abs=1e-3)
    assert float(waypoint["speed"]) == mission.vehicle.cruise_speed_mps
    assert float(waypoint["capture_radius"]) == mission.route.goal_tolerance_m
    assert float(blocks["BHV_ConstantDepth"]["depth"]) == mission.start.depth_m
    assert "initialize DEPLOY = false" in exported.text
    assert any("walls and obstacles are not written" in w for w in exported.warnings)


def test_the_moos_block_gives_the_origin_and_starts_the_helm_on_the_behaviours() -> None:
    mission = load_mission(EXAMPLES / "canal_wall_following.json")
    assert mission.origin is not None
    text = export_mission(mission, "moos-config").text
    lat0 = float(re.search(r"^LatOrigin\s*=\s*(\S+)", text, flags=re.M).group(1))  # type: ignore[union-attr]
    lon0 = float(re.search(r"^LongOrigin\s*=\s*(\S+)", text, flags=re.M).group(1))  # type: ignore[union-attr]
    assert (lat0, lon0) == pytest.approx((mission.origin.lat_deg, mission.origin.lon_deg), abs=1e-9)
    assert "behaviors  = canal-wall-following.bhv" in text


def test_moos_needs_an_origin() -> None:
    with pytest.raises(MissionError) as caught:
        export_mission(load_mission(EXAMPLES / "cluttered_transit.json"), "moos")
    assert caught.value.errors[0]["path"] == "origin"
