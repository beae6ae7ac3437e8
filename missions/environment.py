"""Ground truth of a mission (``environment``): walls, obstacles and the current.

The planner never reads these directly: it perceives walls and obstacles through the simulated
sonar. ``charted`` marks what is on the chart, i.e. what the global planner (``route.a_star``) may
plan around before the mission starts.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, StrictBool, model_validator

from missions.current import Current, UniformCurrent
from missions.errors import Loc, located_error
from missions.types import FiniteFloat, MissionModel, Name, Point2, Polygon, Polyline, Velocity2

__all__ = ["Wall", "CircleObstacle", "PolygonObstacle", "Obstacle", "Environment", "MAX_WALLS",
           "MAX_OBSTACLES"]

MAX_WALLS = 50
MAX_OBSTACLES = 500


class Wall(MissionModel):
    """A solid polyline (a quay wall, a canal bank), open at both ends."""

    name: Name | None = None
    points_m: Polyline
    charted: StrictBool = False


class CircleObstacle(MissionModel):
    """A disc; with ``velocity_mps`` it moves in a straight line from ``center_m`` at t = 0."""

    shape: Literal["circle"]
    name: Name | None = None
    center_m: Point2
    radius_m: Annotated[FiniteFloat, Field(gt=0.0, le=500.0)]
    velocity_mps: Velocity2 | None = None
    charted: StrictBool = False


class PolygonObstacle(MissionModel):
    """A static solid polygon (closed: the last point joins the first)."""

    shape: Literal["polygon"]
    name: Name | None = None
    points_m: Polygon
    charted: StrictBool = False


Obstacle = Annotated[CircleObstacle | PolygonObstacle, Field(discriminator="shape")]


class Environment(MissionModel):
    """Walls, obstacles (in mission order) and the water current (default: none)."""

    walls: Annotated[list[Wall], Field(max_length=MAX_WALLS)] = []
    obstacles: Annotated[list[Obstacle], Field(max_length=MAX_OBSTACLES)] = []
    current: Current = UniformCurrent(kind="uniform")

    @model_validator(mode="after")
    def _unique_wall_names(self) -> Environment:
        seen: set[str] = set()
        problems: list[tuple[Loc, str]] = []
        for i, wall in enumerate(self.walls):
            if wall.name is not None:
                if wall.name in seen:
                    problems.append((("walls", i, "name"), "wall names must be unique"))
                seen.add(wall.name)
        if problems:
            raise located_error(problems)
        return self

    def points_m(self) -> list[Point2]:
        """Every wall point, polygon point and circle extreme (for the mission's bounding box)."""
        points: list[Point2] = [p for wall in self.walls for p in wall.points_m]
        for obstacle in self.obstacles:
            if isinstance(obstacle, CircleObstacle):
                (n, e), r = obstacle.center_m, obstacle.radius_m
                points += [(n - r, e - r), (n + r, e + r)]
            else:
                points += obstacle.points_m
        return points
