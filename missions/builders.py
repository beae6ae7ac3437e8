"""Mission builders: a valid canal or target mission from a few numbers, to edit from there.

``build_canal``: banks ``width_m`` apart either side of a centreline (mitred at its bends, extended
``BANK_OVERRUN_M`` beyond both ends), the vehicle starting on the centreline's first point moved
across so that it is ``wall_distance_m`` from the bank it follows, heading along the first leg, its
route the same offset line to the last point. ``build_target``: a target that starts
``start_distance_m`` ahead of the vehicle and moves at ``speed_mps``, turning at ``turn_rate_dps``
(the turn's sense reversed every ``weave_period_s / 2`` when given: an S-curve like the paper's
Figure 7), sampled every ``TRACK_STEP_S``. Both leave every other section at its default and give the
mission enough time: the route or track at cruise speed, twice over, plus a minute.

The specs are the builders' one description of their inputs: the CLI (``auv-studio new``) and the API
(``POST /api/missions/build``) both validate through them, so a bad number is named by its field.
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal

import numpy as np
from numpy.typing import NDArray
from pydantic import Field, model_validator

from missions import builder_defaults as D
from missions.errors import located_error
from missions.schema import Mission, load_mission
from missions.types import FiniteFloat, MissionModel, Name, Point2, Velocity2

__all__ = ["CanalSpec", "TargetSpec", "build_canal", "build_target", "BANK_OVERRUN_M", "TRACK_STEP_S"]

BANK_OVERRUN_M = 30.0  # banks run on past the start and the goal, so the sonar sees a canal, not an end
TRACK_STEP_S = 5.0
MAX_BUILT_SAMPLES = 2000
MITRE_LIMIT = 4.0  # a bank's corner is cut at this many half-widths from the centreline (hairpins)


class CanalSpec(MissionModel):
    """A canal to follow a bank of: centreline (north, east) points in metres, in order of travel."""

    kind: Literal["canal"] = "canal"
    name: Name = "canal"
    centreline_m: Annotated[list[Point2], Field(min_length=2, max_length=500)]
    width_m: Annotated[FiniteFloat, Field(gt=2.0, le=1000.0)] = D.CANAL_WIDTH_M
    wall_side: Literal["port", "starboard"] = D.CANAL_WALL_SIDE
    wall_distance_m: Annotated[FiniteFloat, Field(gt=0.0, le=200.0)] = D.CANAL_WALL_DISTANCE_M
    cruise_speed_mps: Annotated[FiniteFloat, Field(gt=0.0, le=10.0)] = D.CANAL_CRUISE_SPEED_MPS
    current_mps: Velocity2 = (0.0, 0.0)

    @model_validator(mode="after")
    def _fits(self) -> CanalSpec:
        problems: list[tuple[tuple[str | int, ...], str]] = []
        if self.wall_distance_m >= self.width_m:
            problems.append((("wall_distance_m",), f"must be less than width_m ({self.width_m} m): the "
                                                   "vehicle would start on or past the other bank"))
        points = np.asarray(self.centreline_m, dtype=np.float64)
        lengths = np.hypot(*np.diff(points, axis=0).T)
        problems += [(("centreline_m", int(i) + 1), "repeats the point before it")
                     for i in np.flatnonzero(lengths < 0.1)]
        if problems:
            raise located_error(problems)
        return self


class TargetSpec(MissionModel):
    """A target to follow: its speed and turn rate, how long it moves, and the range to hold."""

    kind: Literal["target"] = "target"
    name: Name = "target"
    speed_mps: Annotated[FiniteFloat, Field(gt=0.0, le=5.0)] = D.TARGET_SPEED_MPS
    turn_rate_dps: Annotated[FiniteFloat, Field(ge=-30.0, le=30.0)] = D.TARGET_TURN_RATE_DPS
    # half a period holds two track samples at least
    weave_period_s: Annotated[FiniteFloat, Field(ge=4.0 * TRACK_STEP_S, le=10_000.0)] | None = None
    duration_s: Annotated[FiniteFloat, Field(ge=10.0, le=9_000.0)] = D.TARGET_DURATION_S
    heading_deg: Annotated[FiniteFloat, Field(ge=-360.0, le=360.0)] = D.TARGET_HEADING_DEG
    start_distance_m: Annotated[FiniteFloat, Field(gt=0.0, le=200.0)] = D.TARGET_START_DISTANCE_M
    follow_distance_m: Annotated[FiniteFloat, Field(gt=0.0, le=200.0)] = D.TARGET_FOLLOW_DISTANCE_M
    current_mps: Velocity2 = (0.0, 0.0)


def _unit_normals(points: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Each leg's direction and its starboard normal (north, east: the right of north is east)."""
    legs = np.diff(points, axis=0)
    direction = legs / np.hypot(*legs.T)[:, None]
    return direction, np.column_stack([-direction[:, 1], direction[:, 0]])


def offset_line(points: NDArray[np.float64], offset_m: float) -> NDArray[np.float64]:
    """``points`` moved ``offset_m`` to starboard (negative: to port), mitred at the bends."""
    _, normals = _unit_normals(points)
    vertex_normals = np.vstack([normals[:1], normals[:-1] + normals[1:], normals[-1:]])
    vertex_normals /= np.maximum(np.hypot(*vertex_normals.T), 1e-12)[:, None]
    leg_normals = np.vstack([normals[:1], normals])  # the leg arriving at each vertex (the first: leaving)
    cosines = np.maximum(np.einsum("ij,ij->i", vertex_normals, leg_normals), 1.0 / MITRE_LIMIT)
    return points + vertex_normals * (offset_m / cosines)[:, None]


def build_canal(spec: CanalSpec) -> Mission:
    """A wall-following mission along the canal ``spec`` describes (see the module docstring)."""
    points = np.asarray(spec.centreline_m, dtype=np.float64)
    direction, _ = _unit_normals(points)
    extended = points.copy()
    extended[0] -= BANK_OVERRUN_M * direction[0]
    extended[-1] += BANK_OVERRUN_M * direction[-1]
    half_m = spec.width_m / 2.0
    sign = 1.0 if spec.wall_side == "starboard" else -1.0
    followed = f"{spec.wall_side} bank"
    other = f"{'port' if spec.wall_side == 'starboard' else 'starboard'} bank"
    track = offset_line(points, sign * (half_m - spec.wall_distance_m))
    route_m = float(np.hypot(*np.diff(track, axis=0).T).sum())
    heading_deg = math.degrees(math.atan2(direction[0][1], direction[0][0])) % 360.0
    document: dict[str, Any] = {
        "format": "auv-mission/1",
        "name": spec.name,
        "description": f"Follow the {followed} of a {spec.width_m:g} m wide canal at "
                       f"{spec.wall_distance_m:g} m over {route_m:.0f} m (made by auv-studio new canal).",
        "vehicle": {"cruise_speed_mps": spec.cruise_speed_mps,
                    "max_speed_mps": max(spec.cruise_speed_mps * 1.7, 2.57)},
        "start": {"position_m": _rounded(track[0]), "heading_deg": round(heading_deg, 2), "speed_mps": 1.0},
        "environment": {
            "walls": [{"name": followed, "points_m": _rounded_all(offset_line(extended, sign * half_m))},
                      {"name": other, "points_m": _rounded_all(offset_line(extended, -sign * half_m))}],
            "current": {"kind": "uniform", "velocity_mps": list(spec.current_mps)},
        },
        "route": {"waypoints_m": _rounded_all(track), "goal_tolerance_m": 8.0},
        "task": {"kind": "wall_following", "wall_side": spec.wall_side,
                 "wall_distance_m": spec.wall_distance_m, "wall_name": followed},
        "sim": {"dt_s": 0.2, "max_time_s": _mission_time_s(route_m, spec.cruise_speed_mps), "seed": 0},
    }
    return load_mission(document)


def target_track(spec: TargetSpec) -> list[tuple[float, float, float]]:
    """``(t_s, north_m, east_m)`` of the target every ``TRACK_STEP_S`` (the turn integrated exactly)."""
    step_s = max(TRACK_STEP_S, spec.duration_s / (MAX_BUILT_SAMPLES - 1))
    times = np.arange(0.0, spec.duration_s + 1e-9, step_s)
    yaw_rad, rate_rad_s = math.radians(spec.heading_deg), math.radians(spec.turn_rate_dps)
    north_m = spec.start_distance_m * math.cos(yaw_rad)
    east_m = spec.start_distance_m * math.sin(yaw_rad)
    samples = [(0.0, north_m, east_m)]
    for t0_s, t1_s in zip(times[:-1], times[1:], strict=True):
        rate = rate_rad_s
        if spec.weave_period_s is not None and math.floor(t0_s / (spec.weave_period_s / 2.0)) % 2 == 1:
            rate = -rate
        dt_s = t1_s - t0_s
        if abs(rate) < 1e-12:  # straight
            north_m += spec.speed_mps * dt_s * math.cos(yaw_rad)
            east_m += spec.speed_mps * dt_s * math.sin(yaw_rad)
        else:  # an arc of radius v / r
            radius_m = spec.speed_mps / rate
            north_m += radius_m * (math.sin(yaw_rad + rate * dt_s) - math.sin(yaw_rad))
            east_m -= radius_m * (math.cos(yaw_rad + rate * dt_s) - math.cos(yaw_rad))
            yaw_rad += rate * dt_s
        samples.append((float(t1_s), north_m, east_m))
    return samples


def build_target(spec: TargetSpec) -> Mission:
    """A target-following mission in open water (see the module docstring)."""
    track = target_track(spec)
    shape = (f"turning at {spec.turn_rate_dps:g} deg/s" if spec.turn_rate_dps else "in a straight line")
    if spec.weave_period_s is not None and spec.turn_rate_dps:
        shape += f", the turn reversed every {spec.weave_period_s / 2.0:g} s"
    document: dict[str, Any] = {
        "format": "auv-mission/1",
        "name": spec.name,
        "description": f"Follow a target moving at {spec.speed_mps:g} m/s {shape} for {spec.duration_s:g} s, "
                       f"starting {spec.start_distance_m:g} m ahead, at {spec.follow_distance_m:g} m "
                       "(made by auv-studio new target).",
        "start": {"position_m": [0.0, 0.0], "heading_deg": spec.heading_deg % 360.0, "speed_mps": 1.0},
        "sonar": {"range_m": min(500.0, max(30.0, 3.0 * spec.follow_distance_m)), "sector_deg": 120},
        "environment": {"current": {"kind": "uniform", "velocity_mps": list(spec.current_mps)}},
        "task": {"kind": "target_following", "follow_distance_m": spec.follow_distance_m,
                 "target": {"track": [{"t_s": t, "position_m": [round(n, 2), round(e, 2)]}
                                      for t, n, e in track]}},
        "sim": {"dt_s": 0.2, "max_time_s": spec.duration_s + 20.0, "seed": 0},
    }
    return load_mission(document)


def _mission_time_s(route_m: float, cruise_mps: float) -> float:
    return float(min(20_000.0, math.ceil((2.0 * route_m / cruise_mps + 60.0) / 10.0) * 10.0))


def _rounded(point: NDArray[np.float64]) -> list[float]:
    return [round(float(point[0]), 2), round(float(point[1]), 2)]


def _rounded_all(points: NDArray[np.float64]) -> list[list[float]]:
    return [_rounded(p) for p in points]
