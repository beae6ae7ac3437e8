"""What the vehicle is asked to do (``task``), told apart by ``kind``."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, model_validator

from missions.errors import located_error
from missions.types import MAX_SAMPLES, FiniteFloat, MissionModel, Name, Point2, Polygon, TimeS

__all__ = ["WallFollowingTask", "TrackSample", "Target", "TargetFollowingTask", "WaypointsTask",
           "CoverageTask", "Task", "MAX_LANES"]

MAX_LANES = 1000


class WallFollowingTask(MissionModel):
    """Keep ``wall_distance_m`` from the wall on ``wall_side`` until the route's last point.

    ``wall_name`` names the wall the metrics score against (default: the wall nearest the start on
    that side).
    """

    kind: Literal["wall_following"]
    wall_side: Literal["port", "starboard"]
    wall_distance_m: Annotated[FiniteFloat, Field(gt=0.0, le=100.0)]
    wall_name: Name | None = None


class TrackSample(MissionModel):
    """The target's position at time ``t_s``."""

    t_s: TimeS
    position_m: Point2


class Target(MissionModel):
    """A disc moving along ``track``: linear between samples, holding its last position."""

    track: Annotated[list[TrackSample], Field(min_length=1, max_length=MAX_SAMPLES)]
    radius_m: Annotated[FiniteFloat, Field(gt=0.0, le=50.0)] = 1.0
    target_strength_db: Annotated[FiniteFloat, Field(
        ge=-100.0, le=100.0, description="what its echoes say of it (sonar.returns), dB")] = -15.0

    @model_validator(mode="after")
    def _times_increase(self) -> Target:
        problems = [(("track", i, "t_s"), f"times must be strictly increasing: {self.track[i].t_s} s "
                     f"does not follow {self.track[i - 1].t_s} s")
                    for i in range(1, len(self.track)) if self.track[i].t_s <= self.track[i - 1].t_s]
        if problems:
            raise located_error(problems)
        return self


class TargetFollowingTask(MissionModel):
    """Follow ``target`` at ``follow_distance_m``; done when its track ends."""

    kind: Literal["target_following"]
    target: Target
    follow_distance_m: Annotated[FiniteFloat, Field(gt=0.0, le=200.0)]
    tracker_timeout_s: Annotated[FiniteFloat, Field(
        gt=0.0, le=3600.0,
        description="no contact this long means the track is lost; default (null): 12 s or 1.5 times the "
                    "sonar's longest gap between passes over a bearing, whichever is longer")] | None = None


class WaypointsTask(MissionModel):
    """Visit the route's waypoints in order."""

    kind: Literal["waypoints"]


class CoverageTask(MissionModel):
    """Survey ``area_m`` in parallel lanes ``lane_spacing_m`` apart (a generated lawnmower route)."""

    kind: Literal["coverage"]
    area_m: Polygon
    lane_spacing_m: Annotated[FiniteFloat, Field(ge=0.5, le=1000.0)]

    @model_validator(mode="after")
    def _lane_count(self) -> CoverageTask:
        norths, easts = zip(*self.area_m, strict=True)
        lanes = max(max(norths) - min(norths), max(easts) - min(easts)) / self.lane_spacing_m
        if lanes > MAX_LANES:
            raise located_error([(("lane_spacing_m",), f"gives up to {lanes:.0f} lanes over area_m; "
                                  f"at most {MAX_LANES} are allowed")])
        return self


Task = Annotated[WallFollowingTask | TargetFollowingTask | WaypointsTask | CoverageTask,
                 Field(discriminator="kind")]
