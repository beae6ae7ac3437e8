"""The public mission format ``auv-mission/1`` (SPEC 3) as pydantic v2 models.

Frames and units (SPEC 2): positions ``[north_m, east_m]`` in the local NED frame, depth positive
down, headings degrees clockwise from north in [0, 360), speeds m/s, times s, angles degrees (only
here: ``missions.compile`` turns them into radians). Unknown keys, NaN/Infinity and out-of-range
values are errors, each reported with its JSON path (:func:`validation_errors`).

``python -m missions.schema`` regenerates the committed ``mission.schema.json``
(``--check`` only compares).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import Field, ValidationError, model_validator

from missions.environment import Environment
from missions.errors import ErrorItem, Loc, MissionError, located_error, validation_errors
from missions.loading import parse_mission_source
from missions.navigation import Navigation
from missions.planner_settings import PlannerSettings
from missions.sonar_returns import SonarReturns
from missions.task import CoverageTask, TargetFollowingTask, Task, WallFollowingTask
from missions.types import (
    MAX_DESCRIPTION_CHARS,
    FiniteFloat,
    HeadingDeg,
    MissionModel,
    Name,
    Point2,
    PositiveSpeed,
    Seed,
    SpeedMps,
)
from planner.scenario import MAX_GRID_CELLS, MAX_STEPS, GridParams
from planner.sonar import SCAN_AUTO_SWEEP_S

__all__ = ["Mission", "Vehicle", "Start", "Sonar", "Grid", "AStar", "Route", "Sim", "Origin",
           "MissionError", "ErrorItem", "load_mission", "validation_errors", "estimated_grid_cells",
           "mission_json_schema", "mission_points", "FORMAT", "SCHEMA_PATH", "MAX_WAYPOINTS"]

FORMAT = "auv-mission/1"
SCHEMA_PATH = Path(__file__).with_name("mission.schema.json")
MAX_WAYPOINTS = 2000
GRID_MARGIN_M = GridParams().margin_m

TimeConstant = Annotated[FiniteFloat, Field(ge=0.05, le=600.0)]


class Vehicle(MissionModel):
    """Limits and first-order response of the 3-DOF vehicle; defaults are the paper's 5.5 m AUV."""

    length_m: Annotated[FiniteFloat, Field(ge=0.1, le=50.0)] = 5.5
    max_speed_mps: PositiveSpeed = 2.57
    cruise_speed_mps: PositiveSpeed = 1.5
    max_yaw_rate_dps: Annotated[FiniteFloat, Field(gt=0.0, le=180.0)] = 8.0
    speed_time_constant_s: TimeConstant = 4.0
    yaw_time_constant_s: TimeConstant = 1.5
    safety_radius_m: Annotated[FiniteFloat, Field(gt=0.0, le=50.0)] = 1.5

    @model_validator(mode="after")
    def _cruise_within_max(self) -> Vehicle:
        if self.cruise_speed_mps > self.max_speed_mps:
            raise located_error([(("cruise_speed_mps",), f"must be <= max_speed_mps "
                                  f"({self.max_speed_mps} m/s)")])
        return self


class Start(MissionModel):
    """Initial pose and speed through the water."""

    position_m: Point2
    depth_m: Annotated[FiniteFloat, Field(ge=0.0, le=6000.0)] = 5.0
    heading_deg: HeadingDeg = 0.0
    speed_mps: SpeedMps = 1.0


class Sonar(MissionModel):
    """Mechanically scanned imaging sonar; ``sector_deg`` is centred on the bow (360 = full circle)."""

    range_m: Annotated[FiniteFloat, Field(ge=1.0, le=500.0)] = 60.0
    horizontal_beam_deg: Annotated[FiniteFloat, Field(gt=0.0, le=90.0)] = 3.0
    vertical_beam_deg: Annotated[FiniteFloat, Field(gt=0.0, le=180.0)] = 20.0
    sector_deg: Annotated[FiniteFloat, Field(gt=0.0, le=360.0)] = 180.0
    step_deg: Annotated[FiniteFloat, Field(gt=0.0, le=90.0)] = 1.8
    range_noise_m: Annotated[FiniteFloat, Field(ge=0.0, le=10.0)] = 0.1
    dropout_prob: Annotated[FiniteFloat, Field(ge=0.0, lt=1.0)] = 0.02
    rays_per_beam: Annotated[int, Field(strict=True, ge=1, le=16)] = 3
    target_scan: Annotated[Literal["auto", "always", "never"], Field(
        description="following a target, sweep only the water between the bow and the tracked target "
                    "(the whole sector while searching): always, never, or auto: where a sweep of the "
                    f"sector takes longer than {SCAN_AUTO_SWEEP_S:g} s")] = "auto"
    returns: SonarReturns = SonarReturns()

    @model_validator(mode="after")
    def _step_within_sector(self) -> Sonar:
        if self.step_deg > self.sector_deg:
            raise located_error([(("step_deg",), f"must be <= sector_deg ({self.sector_deg} deg)")])
        return self


class Grid(MissionModel):
    """Evidential occupancy grid: cell size and Shafer discounting of old evidence per update."""

    cell_m: Annotated[FiniteFloat, Field(ge=0.05, le=50.0)] = 1.0
    discount: Annotated[FiniteFloat, Field(ge=0.0, le=0.5)] = 0.02


class AStar(MissionModel):
    """Plan the route around charted walls and obstacles with A* on a grid of ``cell_m``."""

    cell_m: Annotated[FiniteFloat, Field(ge=0.1, le=50.0)] = 2.0
    clearance_m: Annotated[FiniteFloat, Field(ge=0.0, le=100.0)] = 3.0


class Route(MissionModel):
    """Waypoints to visit in order (the last is the goal). Optional for coverage tasks, where the
    lawnmower is generated (after any waypoints given here), and for target-following tasks, where
    the target leads (the route is then the start alone)."""

    waypoints_m: Annotated[list[Point2], Field(min_length=1, max_length=MAX_WAYPOINTS)] | None = None
    goal_tolerance_m: Annotated[FiniteFloat, Field(gt=0.0, le=1000.0)] = 5.0
    a_star: AStar | None = None


class Sim(MissionModel):
    """Time step, horizon (at most 200 000 steps) and seed of the run's random streams."""

    dt_s: Annotated[FiniteFloat, Field(ge=0.005, le=2.0)] = 0.2
    max_time_s: Annotated[FiniteFloat, Field(gt=0.0, le=20_000.0)] = 1500.0
    seed: Seed = 0

    @model_validator(mode="after")
    def _step_count(self) -> Sim:
        steps = math.ceil(self.max_time_s / self.dt_s - 1e-9)
        if steps > MAX_STEPS:
            raise located_error([(("max_time_s",), f"gives {steps} steps of dt_s = {self.dt_s} s; "
                                  f"at most {MAX_STEPS} are allowed")])
        return self


class Origin(MissionModel):
    """Geodetic position of the local frame's origin (used only at import/export, missions.geodetic)."""

    lat_deg: Annotated[FiniteFloat, Field(ge=-90.0, le=90.0, description="WGS-84 latitude, degrees")]
    lon_deg: Annotated[FiniteFloat, Field(ge=-180.0, le=180.0, description="WGS-84 longitude, degrees")]
    alt_m: Annotated[FiniteFloat, Field(
        ge=-11_000.0, le=9_000.0,
        description="height of the sea surface above the WGS-84 ellipsoid, m (depth is measured down "
                    "from it)")] = 0.0


def mission_points(mission: Mission) -> list[Point2]:
    """Everything placed: walls, obstacles, start, route, target track, coverage area (local, m)."""
    points = mission.environment.points_m() + [mission.start.position_m]
    points += mission.route.waypoints_m or []
    if isinstance(mission.task, TargetFollowingTask):
        points += [sample.position_m for sample in mission.task.target.track]
    elif isinstance(mission.task, CoverageTask):
        points += mission.task.area_m
    return points


def estimated_grid_cells(mission: Mission) -> int:
    """Cells of the occupancy grid: the bounding box of everything placed (walls, obstacles, route,
    start, target track, coverage area), padded by the grid's margin on every side; an upper bound
    of the simulator's own layout (one node more than cells per axis, as it counts them)."""
    norths, easts = zip(*mission_points(mission), strict=True)
    cells = 1
    for axis in (norths, easts):
        cells *= math.ceil((max(axis) - min(axis) + 2.0 * GRID_MARGIN_M) / mission.grid.cell_m) + 1
    return cells


class Mission(MissionModel):
    """One ``auv-mission/1`` document."""

    format: Literal["auv-mission/1"]
    name: Name
    description: Annotated[str, Field(strict=True, max_length=MAX_DESCRIPTION_CHARS)] = ""
    origin: Origin | None = None
    vehicle: Vehicle = Vehicle()
    start: Start
    sonar: Sonar = Sonar()
    navigation: Navigation = Navigation()
    grid: Grid = Grid()
    environment: Environment = Environment()
    route: Route = Route()
    task: Task
    planner: PlannerSettings = PlannerSettings()
    sim: Sim = Sim()

    @model_validator(mode="after")
    def _cross_checks(self) -> Mission:
        problems: list[tuple[Loc, str]] = []
        if self.route.waypoints_m is None and not isinstance(self.task, CoverageTask | TargetFollowingTask):
            problems.append((("route", "waypoints_m"), f"required for a {self.task.kind} task "
                             "(coverage and target-following tasks may omit it)"))
        if isinstance(self.task, WallFollowingTask):
            names = [wall.name for wall in self.environment.walls]
            if not names:
                problems.append((("environment", "walls"), "a wall_following task needs at least one wall"))
            elif self.task.wall_name is not None and self.task.wall_name not in names:
                problems.append((("task", "wall_name"), "names no wall of environment.walls"))
        if self.start.speed_mps > self.vehicle.max_speed_mps:
            problems.append((("start", "speed_mps"), f"must be <= vehicle.max_speed_mps "
                             f"({self.vehicle.max_speed_mps} m/s)"))
        cells = estimated_grid_cells(self)
        if cells > MAX_GRID_CELLS:
            problems.append((("grid", "cell_m"), f"gives about {cells} grid cells over the mission's "
                             f"extent (+ {GRID_MARGIN_M:g} m margins); at most {MAX_GRID_CELLS} are "
                             "allowed: use larger cells"))
        if problems:
            raise located_error(problems)
        return self


def load_mission(source: Any) -> Mission:
    """Validate a mission from a path, JSON text (``str``/``bytes``) or an already parsed mapping.

    Raises:
        MissionError: with every problem's JSON path and message (also for unreadable files and
            invalid JSON; NaN/Infinity literals are reported at their path).
    """
    data = parse_mission_source(source)
    try:
        return Mission.model_validate(data)
    except ValidationError as exc:
        raise MissionError(validation_errors(exc)) from None


def mission_json_schema() -> dict[str, Any]:
    """The JSON schema of ``auv-mission/1`` as committed in ``mission.schema.json``."""
    schema = Mission.model_json_schema()
    return {"$schema": "https://json-schema.org/draft/2020-12/schema", "$id": "auv-mission/1", **schema}


def main(argv: list[str] | None = None) -> int:
    """Write ``mission.schema.json`` (or, with ``--check``, return 1 if it is out of date)."""
    import json

    args = sys.argv[1:] if argv is None else argv
    text = json.dumps(mission_json_schema(), indent=2) + "\n"
    if "--check" in args:
        current = SCHEMA_PATH.read_text(encoding="utf-8") if SCHEMA_PATH.exists() else ""
        if current != text:
            sys.stderr.write(f"{SCHEMA_PATH} is out of date: run python -m missions.schema\n")
            return 1
        return 0
    SCHEMA_PATH.write_text(text, encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
