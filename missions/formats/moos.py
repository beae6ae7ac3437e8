"""MOOS-IvP out: a pHelmIvP behaviour file that flies the route, and the ``.moos`` origin block.

MOOS-IvP's local frame is x east, y north, in metres from ``LatOrigin``/``LongOrigin`` (its
MOOSGeodesy). Ours is ``[north_m, east_m]`` from the mission's origin, so a point is written
``x = east_m, y = north_m``. MOOSGeodesy projects through UTM (or, in old releases, a flat local
grid) where ours is the tangent plane of WGS-84 at the origin; the two agree to centimetres within a
few kilometres of the origin, which is where a MOOS mission lives (say so beside the numbers).

The behaviour file holds a ``BHV_Waypoint`` (the route, ``capture_radius`` the goal tolerance,
``speed`` the cruise speed, ``repeat = 0``) and a ``BHV_ConstantDepth`` at the start depth, both
conditioned on ``DEPLOY = true`` as in the MOOS-IvP examples; the ``.moos`` block gives the origin
and starts pHelmIvP on that behaviour file.
"""

from __future__ import annotations

import re

from missions.formats.assembly import require_frame
from missions.schema import Mission

__all__ = ["mission_to_moos_behaviour", "mission_to_moos_config"]

_SAFE = re.compile(r"[^A-Za-z0-9_.-]+")


def _number(value: float) -> str:
    text = f"{value:.3f}".rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text


def behaviour_name(mission: Mission) -> str:
    """A MOOS-safe name from the mission's name (MOOS names are single tokens)."""
    return _SAFE.sub("_", mission.name).strip("_")[:60] or "route"


def mission_to_moos_behaviour(mission: Mission) -> tuple[str, list[str]]:
    """The ``.bhv`` text and what it leaves out."""
    require_frame(mission, "MOOS-IvP's local frame (LatOrigin, LongOrigin)")
    waypoints = list(mission.route.waypoints_m or [])
    warnings = []
    if not waypoints:
        warnings.append(
            "the route is generated when the mission compiles (coverage lanes): no waypoints written"
        )
    points = ":".join(f"{_number(east)},{_number(north)}" for north, east in waypoints)
    name = behaviour_name(mission)
    lines = [
        f"// {name}: written by AUV Mission Studio from auv-mission/1 (x = east m, y = north m)",
        "initialize DEPLOY = false",
        "initialize RETURN = false",
        "",
        "Behavior = BHV_Waypoint",
        "{",
        f"  name           = {name}_route",
        "  pwt            = 100",
        "  condition      = DEPLOY = true",
        "  endflag        = RETURN = true",
        f"  speed          = {_number(mission.vehicle.cruise_speed_mps)}",
        f"  capture_radius = {_number(mission.route.goal_tolerance_m)}",
        "  slip_radius    = " + _number(2.0 * mission.route.goal_tolerance_m),
        "  repeat         = 0",
        f"  points         = {points}",
        "}",
        "",
        "Behavior = BHV_ConstantDepth",
        "{",
        f"  name      = {name}_depth",
        "  pwt       = 100",
        "  condition = DEPLOY = true",
        f"  depth     = {_number(mission.start.depth_m)}",
        "}",
    ]
    if mission.environment.walls or mission.environment.obstacles:
        warnings.append(
            "walls and obstacles are not written: pHelmIvP learns them from its own sensors "
            "(or BHV_AvoidObstacle with pObstacleMgr)"
        )
    if mission.task.kind != "waypoints":
        warnings.append(f"the {mission.task.kind} task is not written: the behaviour file flies the route")
    return "\n".join(lines) + "\n", warnings


def mission_to_moos_config(mission: Mission) -> tuple[str, list[str]]:
    """The ``.moos`` lines a MOOS community needs to share the mission's frame, and a helm block."""
    frame = require_frame(mission, "MOOS-IvP's local frame (LatOrigin, LongOrigin)")
    name = behaviour_name(mission)
    lines = [
        f"// {name}: the local frame of the AUV Mission Studio mission (x = east m, y = north m)",
        f"LatOrigin  = {frame.lat0_deg:.9f}",
        f"LongOrigin = {frame.lon0_deg:.9f}",
        "",
        "ProcessConfig = pHelmIvP",
        "{",
        "  AppTick    = 4",
        "  CommsTick  = 4",
        f"  behaviors  = {name}.bhv",
        "  domain     = course:0:359:360",
        "  domain     = speed:0:" + _number(mission.vehicle.max_speed_mps) + ":26",
        "  domain     = depth:0:" + _number(max(100.0, 2.0 * mission.start.depth_m)) + ":101",
        "}",
    ]
    return "\n".join(lines) + "\n", []
