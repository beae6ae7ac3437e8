"""What the vehicle is asked to do (SPEC 3, ``task.kind``)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from planner.errors import PlannerError
from planner.world import TargetTrack

__all__ = ["WallFollowingTask", "TargetFollowingTask", "WaypointsTask", "CoverageTask", "Task",
           "TASK_CODES", "TARGET_BAND_BELOW_M", "TARGET_BAND_ABOVE_M"]

# the follow band of a target task: [follow - below, follow + above] (SPEC 3: 7.5 to 10 m for 8.5)
TARGET_BAND_BELOW_M = 1.0
TARGET_BAND_ABOVE_M = 1.5


@dataclass(frozen=True)
class WallFollowingTask:
    """Keep ``wall_distance_m`` from the wall on ``wall_side``; finish at the route's last point.

    ``wall_index`` names the ground-truth wall the metrics score against (the simulator picks the
    wall nearest the start on that side when it is None).
    """

    wall_side: Literal["port", "starboard"] = "starboard"
    wall_distance_m: float = 4.0
    wall_index: int | None = None

    def __post_init__(self) -> None:
        if self.wall_side not in ("port", "starboard"):
            raise PlannerError("task.wall_side must be 'port' or 'starboard'")
        if not self.wall_distance_m > 0.0:
            raise PlannerError("task.wall_distance_m must be > 0")

    @property
    def side_sign(self) -> float:
        """+1 for starboard (right of the travel direction), -1 for port."""
        return 1.0 if self.wall_side == "starboard" else -1.0


@dataclass(frozen=True)
class TargetFollowingTask:
    """Follow ``target`` at ``follow_distance_m``; done when its track ends. The range is kept when
    it is within the follow band (``TARGET_BAND_BELOW_M`` below to ``TARGET_BAND_ABOVE_M`` above)."""

    target: TargetTrack
    follow_distance_m: float = 8.5

    def __post_init__(self) -> None:
        if not self.follow_distance_m > 0.0:
            raise PlannerError("task.follow_distance_m must be > 0")


@dataclass(frozen=True)
class WaypointsTask:
    """Visit the route's waypoints in order."""


@dataclass(frozen=True, eq=False)
class CoverageTask:
    """Survey ``area_m (k, 2)`` in lanes ``lane_spacing_m`` apart; the route is the lawnmower."""

    area_m: NDArray[np.float64]
    lane_spacing_m: float


Task = WallFollowingTask | TargetFollowingTask | WaypointsTask | CoverageTask

# integer codes the compiled kernels switch on
TASK_CODES = {WaypointsTask: 0, CoverageTask: 0, WallFollowingTask: 1, TargetFollowingTask: 2}
