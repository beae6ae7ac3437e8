"""Ground truth of a mission (``environment``): walls, obstacles, the current, and timed changes.

``changes`` are what an operator did during a live run (or what a mission scripts): from ``t_s`` on
a new uniform current (``current``), a new circle obstacle (``add_obstacle``), or a circle obstacle
somewhere else (``move_obstacle``: by index among ``obstacles`` and then those added, in order).
A run of the mission with its changes is the live run that made them, step for step.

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
           "MAX_OBSTACLES", "Change", "CurrentChange", "AddObstacle", "MoveObstacle", "MAX_CHANGES"]

MAX_WALLS = 50
MAX_OBSTACLES = 500
MAX_CHANGES = 500
ChangeTime = Annotated[FiniteFloat, Field(ge=0.0, le=20_000.0, description="mission time of the change, s")]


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


class CurrentChange(MissionModel):
    """From ``t_s`` on, a uniform current of ``velocity_mps`` (the gust goes on as it was)."""

    kind: Literal["current"]
    t_s: ChangeTime
    velocity_mps: Velocity2


class AddObstacle(MissionModel):
    """At ``t_s`` a circle obstacle appears at ``obstacle.center_m`` (and moves on from there with its
    ``velocity_mps``, if any)."""

    kind: Literal["add_obstacle"]
    t_s: ChangeTime
    obstacle: CircleObstacle


class MoveObstacle(MissionModel):
    """At ``t_s`` circle obstacle ``index`` (of ``obstacles``, then those added, in order) is at
    ``center_m`` (keeping its radius and velocity)."""

    kind: Literal["move_obstacle"]
    t_s: ChangeTime
    index: Annotated[int, Field(strict=True, ge=0, lt=MAX_OBSTACLES + MAX_CHANGES)]
    center_m: Point2


Change = Annotated[CurrentChange | AddObstacle | MoveObstacle, Field(discriminator="kind")]


class Environment(MissionModel):
    """Walls, obstacles (in mission order) and the water current (default: none)."""

    walls: Annotated[list[Wall], Field(max_length=MAX_WALLS)] = []
    obstacles: Annotated[list[Obstacle], Field(max_length=MAX_OBSTACLES)] = []
    current: Current = UniformCurrent(kind="uniform")
    changes: Annotated[list[Change], Field(max_length=MAX_CHANGES)] = []

    @model_validator(mode="after")
    def _unique_wall_names(self) -> Environment:
        seen: set[str] = set()
        problems: list[tuple[Loc, str]] = []
        for i, wall in enumerate(self.walls):
            if wall.name is not None:
                if wall.name in seen:
                    problems.append((("walls", i, "name"), "wall names must be unique"))
                seen.add(wall.name)
        problems += self._change_problems()
        if problems:
            raise located_error(problems)
        return self

    def _change_problems(self) -> list[tuple[Loc, str]]:
        """Changes in time order; a moved obstacle a circle there by then."""
        problems: list[tuple[Loc, str]] = []
        shapes = [obstacle.shape for obstacle in self.obstacles]
        for i, change in enumerate(self.changes):
            if i and change.t_s < self.changes[i - 1].t_s:
                problems.append((("changes", i, "t_s"), f"changes must be in time order: {change.t_s} s "
                                 f"comes after {self.changes[i - 1].t_s} s"))
            if isinstance(change, AddObstacle):
                shapes.append("circle")
            elif isinstance(change, MoveObstacle):
                if change.index >= len(shapes):
                    problems.append((("changes", i, "index"), f"there are {len(shapes)} obstacles by then"))
                elif shapes[change.index] != "circle":
                    problems.append((("changes", i, "index"), "only a circle obstacle can be moved"))
        return problems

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
